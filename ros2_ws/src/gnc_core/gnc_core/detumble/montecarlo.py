"""Monte Carlo study of the rate-feedback detumbling gain, Sec. IV.B of Avanzini & Giulietti
(JGCD 2012): for each gain k_w / k-bar_w, the same N random initial conditions, run in one batch
by :func:`gnc_core.detumble.simulate.simulate`; mean and standard deviation of t_95, t_F and E.

Sampling (every quantity its own named random stream, so adding a quantity or changing N of one
never changes the others; the same cases are used for every gain: common random numbers):

- ``rate_direction``: the direction of w_0 uniform on the unit sphere (normalised 3-D Gaussian),
  scaled so that |I w_0| = ``angular_momentum`` (0.37 kg m^2/s in the paper, which states
  |h_0| exactly and |w_0| ~ 1 rad/s);
- ``attitude``: the orbit->body quaternion uniform on SO(3) (normalised 4-D Gaussian, scalar last,
  sign chosen with q4 >= 0). The paper draws the vector part uniformly in |q| <= 1, which is not
  uniform on SO(3); "random attitude" is read as uniform;
- ``beta_m``: the right ascension of the geomagnetic equator's node, uniform in [-pi, pi];
- ``orbit_phase``: the start time t_0 uniform in [-T/2, T/2] (the paper's words), i.e. the
  spacecraft starts at argument of latitude u_0 = Omega t_0 from the node, and the Earth (with the
  dipole) has turned by omega_e t_0 from beta_m: the simulation, which starts at its own t = 0,
  gets ``beta_m + omega_e t_0`` as its beta_m. The orbit's node is at right ascension 0 (only
  beta_m - raan matters to the dipole field (5)).

The nominal gain k-bar_w is eq. (30) with ``gain_xi`` (default: xi_m at the start of each case, as
in the example scenarios; so k-bar_w differs from case to case). The inclination (unstated in the
paper for the Monte Carlo) defaults to 65 deg (the errata's reading: the orbit of cases B and C).

Chunks: the batch of each gain is integrated ``chunk_cases`` cases at a time (default 1000). The
cases are always sampled as one set of N (so case i is the same whatever the chunking), and each
chunk is one independent batch, so the chunks can run anywhere (``gnc_sim.campaign.detumble`` sends
them to Dask workers) and the merged result is the same, bit for bit, as :func:`run` in one
process. The integration step follows the fastest rate of a chunk (``simulate``'s rule), so the
numbers depend on ``chunk_cases`` (it is part of the configuration and of parameters.json), not on
where or in which order the chunks ran; every case still gets at most ``step_angle`` of rotation
per step, the validated accuracy.

Statistics per gain: t_95 over the cases that reach it, t_F and E over the cases that reach t_F
within ``duration_orbits`` (their counts are columns of the table, so a truncated mean is never
hidden), standard deviations with ddof = 1, and the range of the peak sum |m_i|.

Units: SI inside; t_95, t_F in orbits, E in A m^2 s (also in A m^2 orbit), angles in rad.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass, field as dataclass_field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..attitude import field as geomag
from . import paper_cases
from .simulate import simulate
from .streams import stream   # also this module's public name for it (tests, tools)

DEFAULT_GAINS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
STREAMS = ('rate_direction', 'attitude', 'beta_m', 'orbit_phase')
TABLE_COLUMNS = (
    'gain_scale', 'gain_mean_Nms', 'n_cases', 'n_t95', 'n_tF',
    't95_mean_orbits', 't95_std_orbits', 'tF_mean_orbits', 'tF_std_orbits',
    'E_mean_Am2s', 'E_std_Am2s', 'E_mean_Am2orbit', 'E_std_Am2orbit',
    'peak_min_Am2', 'peak_max_Am2', 'wall_s',
)


@dataclass(frozen=True)
class MonteCarloConfig:
    """Every input of the study (the defaults are the paper's data and the errata's readings)."""

    n_cases: int = 1000
    gain_scales: tuple = DEFAULT_GAINS  # k_w / k-bar_w
    seed: int = 2012
    inclination_deg: float = 65.0  # unstated in the paper for the Monte Carlo
    angular_momentum: float = 0.37  # |h_0|, kg m^2/s
    duration_orbits: float = 10.0  # cases not at rest by then count in n_tF as missing
    moments: tuple = tuple(paper_cases.MOMENTS.tolist())  # kg m^2
    max_dipole: float = paper_cases.MAX_DIPOLE  # A m^2 per coil
    radius: float = paper_cases.RADIUS  # m
    period: float = paper_cases.PERIOD  # s
    dipole_moment: float = geomag.PAPER_DIPOLE.moment  # T m^3
    dipole_tilt_deg: float = math.degrees(geomag.PAPER_DIPOLE.tilt)
    earth_rate: float = geomag.PAPER_DIPOLE.earth_rate  # rad/s
    law: str = 'rate'
    saturation: str = 'clip'
    control_period: float | None = None  # None: continuous control (the paper's idealisation)
    gain_xi: str | float = 'initial'
    step_angle: float = 0.1  # rad per RK4 step at the batch's fastest rate (simulate's default)
    max_step: float = 5.0  # s
    chunk_cases: int = 1000  # cases integrated as one batch (see the module docstring: Chunks)

    def __post_init__(self):
        if int(self.n_cases) != self.n_cases or self.n_cases < 2:
            raise ValueError(f'n_cases must be an integer >= 2, got {self.n_cases!r}')
        if isinstance(self.chunk_cases, bool) or int(self.chunk_cases) != self.chunk_cases or self.chunk_cases < 1:
            raise ValueError(f'chunk_cases must be an integer >= 1, got {self.chunk_cases!r}')
        gains = tuple(float(g) for g in self.gain_scales)
        if not gains or not all(math.isfinite(g) and g > 0.0 for g in gains):
            raise ValueError(f'gain_scales must be positive numbers, got {self.gain_scales!r}')
        object.__setattr__(self, 'gain_scales', gains)
        object.__setattr__(self, 'moments', tuple(float(m) for m in self.moments))
        for name in ('angular_momentum', 'duration_orbits', 'max_dipole', 'radius', 'period', 'dipole_moment',
                     'step_angle', 'max_step'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if not (0.0 <= self.inclination_deg <= 180.0):
            raise ValueError(f'inclination_deg must be in [0, 180], got {self.inclination_deg!r}')
        if len(self.moments) != 3 or min(self.moments) <= 0.0:
            raise ValueError(f'moments must be three positive principal moments, got {self.moments!r}')

    @property
    def dipole_model(self) -> geomag.DipoleModel:
        return geomag.DipoleModel(self.dipole_moment, math.radians(self.dipole_tilt_deg), self.earth_rate)

    def as_dict(self) -> dict:
        out = asdict(self)
        out['gain_scales'] = list(self.gain_scales)
        out['moments'] = list(self.moments)
        return out


@dataclass
class Cases:
    """The sampled initial conditions (arrays over the N cases)."""

    omega0: np.ndarray  # (N, 3) absolute body rate, rad/s
    q0: np.ndarray  # (N, 4) orbit->body quaternion, scalar last, unit, q4 >= 0
    beta_m: np.ndarray  # (N,) rad, at the paper's time origin, in [-pi, pi]
    t0: np.ndarray  # (N,) s, start time in [-T/2, T/2]
    arg_lat0: np.ndarray  # (N,) rad, u_0 = Omega t_0
    beta_m_start: np.ndarray  # (N,) rad, beta_m + omega_e t_0 (what the simulation gets), wrapped

    def subset(self, start: int, stop: int) -> 'Cases':
        """Cases start..stop-1 (a chunk), the same arrays sliced."""
        return Cases(**{name: getattr(self, name)[start:stop] for name in self.__dataclass_fields__})

    def as_columns(self) -> dict[str, np.ndarray]:
        cols = {f'omega0_{i + 1}_radps': self.omega0[:, i] for i in range(3)}
        cols.update({f'q0_{a}': self.q0[:, i] for i, a in enumerate('xyzw')})
        cols.update(beta_m_rad=self.beta_m, t0_s=self.t0, arg_lat0_rad=self.arg_lat0,
                    beta_m_start_rad=self.beta_m_start)
        return cols


def _wrap(angle):
    return np.mod(np.asarray(angle) + math.pi, 2.0 * math.pi) - math.pi


def sample_cases(n: int, seed: int, *, moments=paper_cases.MOMENTS, angular_momentum: float = 0.37,
                 period: float = paper_cases.PERIOD, earth_rate: float = geomag.PAPER_DIPOLE.earth_rate) -> Cases:
    """N random initial conditions of the study (see the module docstring)."""
    n = int(n)
    inertia = np.asarray(moments, dtype=float)
    direction = stream(seed, 'rate_direction').standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    omega0 = direction * (angular_momentum / np.linalg.norm(direction * inertia, axis=1, keepdims=True))
    q0 = stream(seed, 'attitude').standard_normal((n, 4))
    q0 /= np.linalg.norm(q0, axis=1, keepdims=True)
    q0 *= np.where(q0[:, 3:4] < 0.0, -1.0, 1.0)
    beta_m = stream(seed, 'beta_m').uniform(-math.pi, math.pi, n)
    t0 = stream(seed, 'orbit_phase').uniform(-0.5 * period, 0.5 * period, n)
    arg_lat0 = 2.0 * math.pi * t0 / period
    return Cases(omega0=omega0, q0=q0, beta_m=beta_m, t0=t0, arg_lat0=arg_lat0,
                 beta_m_start=_wrap(beta_m + earth_rate * t0))


@dataclass
class GainResult:
    """Per-case outcome for one gain (arrays over the N cases; NaN where not reached)."""

    gain_scale: float
    gain_Nms: np.ndarray
    t95_orbits: np.ndarray
    tF_orbits: np.ndarray
    energy_Am2s: np.ndarray
    peak_dipole_sum_Am2: np.ndarray
    final_rate_radps: np.ndarray
    wall_s: float
    n_steps: int


@dataclass
class MonteCarloResult:
    config: MonteCarloConfig
    cases: Cases
    gains: list = dataclass_field(default_factory=list)  # GainResult per gain, in config order
    wall_s: float = 0.0

    def table(self) -> list[dict]:
        return [summarize(g, self.config.period) for g in self.gains]


def _stats(values):
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan, math.nan
    return float(np.mean(finite)), float(np.std(finite, ddof=1)) if finite.size > 1 else math.nan


def summarize(g: GainResult, period: float) -> dict:
    """One row of the table (columns ``TABLE_COLUMNS``) for one gain."""
    t95_mean, t95_std = _stats(g.t95_orbits)
    tf_mean, tf_std = _stats(g.tF_orbits)
    e_mean, e_std = _stats(g.energy_Am2s)
    return {
        'gain_scale': g.gain_scale, 'gain_mean_Nms': float(np.mean(g.gain_Nms)),
        'n_cases': int(g.t95_orbits.size), 'n_t95': int(np.isfinite(g.t95_orbits).sum()),
        'n_tF': int(np.isfinite(g.tF_orbits).sum()),
        't95_mean_orbits': t95_mean, 't95_std_orbits': t95_std, 'tF_mean_orbits': tf_mean, 'tF_std_orbits': tf_std,
        'E_mean_Am2s': e_mean, 'E_std_Am2s': e_std, 'E_mean_Am2orbit': e_mean / period,
        'E_std_Am2orbit': e_std / period,
        'peak_min_Am2': float(np.min(g.peak_dipole_sum_Am2)), 'peak_max_Am2': float(np.max(g.peak_dipole_sum_Am2)),
        'wall_s': g.wall_s,
    }


ProgressCallback = Callable[[float, dict], None]


def chunks(config: MonteCarloConfig) -> list[tuple[int, int]]:
    """(start, stop) of each chunk of cases, in order."""
    n, size = int(config.n_cases), int(config.chunk_cases)
    return [(start, min(start + size, n)) for start in range(0, n, size)]


def sample(config: MonteCarloConfig) -> Cases:
    """The study's N cases (every chunk is a slice of these)."""
    return sample_cases(config.n_cases, config.seed, moments=config.moments,
                        angular_momentum=config.angular_momentum, period=config.period,
                        earth_rate=config.earth_rate)


def run_chunk(config: MonteCarloConfig, gain_scale: float, start: int, stop: int,
              cases: Cases | None = None, progress=None) -> GainResult:
    """One chunk (cases start..stop-1) at one gain; a self-contained task (a Dask worker runs it
    from the config alone, sampling the same N cases and taking its slice)."""
    cases = sample(config) if cases is None else cases
    return run_gain(config, cases.subset(start, stop), gain_scale, progress=progress)


def merge(parts: Sequence[GainResult]) -> GainResult:
    """The chunks of one gain, in case order, as one GainResult (wall_s and n_steps: summed)."""
    arrays = ('gain_Nms', 't95_orbits', 'tF_orbits', 'energy_Am2s', 'peak_dipole_sum_Am2', 'final_rate_radps')
    return GainResult(gain_scale=parts[0].gain_scale,
                      **{name: np.concatenate([getattr(p, name) for p in parts]) for name in arrays},
                      wall_s=float(sum(p.wall_s for p in parts)), n_steps=int(sum(p.n_steps for p in parts)))


def run(config: MonteCarloConfig = MonteCarloConfig(), progress: ProgressCallback | None = None) -> MonteCarloResult:
    """Run the study in this process: per gain, its chunks one after another, merged.

    ``progress(fraction, info)``: called after every integration step with the overall fraction
    done in [0, 1] (gains and chunks done plus simulated time of the current one, capped by early
    stopping) and ``info`` = {'gain_index', 'n_gains', 'gain_scale', 't_s', 'duration_s',
    'n_at_rest', 'n_cases'} (n_at_rest and n_cases of the current chunk).
    """
    start = time.perf_counter()
    cases = sample(config)
    result = MonteCarloResult(config=config, cases=cases)
    n_gains, bounds = len(config.gain_scales), chunks(config)
    for index, scale in enumerate(config.gain_scales):
        parts = []
        for number, (a, b) in enumerate(bounds):
            def hook(t, duration, n_at_rest, index=index, scale=scale, number=number, size=b - a):
                if progress is not None:
                    within = min(1.0, max(t / duration, n_at_rest / size))
                    fraction = (index + (number + within) / len(bounds)) / n_gains
                    progress(fraction, {'gain_index': index, 'n_gains': n_gains, 'gain_scale': scale, 't_s': t,
                                        'duration_s': duration, 'n_at_rest': n_at_rest, 'n_cases': size})
            parts.append(run_chunk(config, scale, a, b, cases=cases, progress=hook))
        result.gains.append(merge(parts))
    result.wall_s = time.perf_counter() - start
    if progress is not None:
        progress(1.0, {'gain_index': n_gains - 1, 'n_gains': n_gains, 'gain_scale': config.gain_scales[-1],
                       't_s': None, 'duration_s': None, 'n_at_rest': None, 'n_cases': config.n_cases})
    return result


def run_gain(config: MonteCarloConfig, cases: Cases, gain_scale: float, progress=None) -> GainResult:
    """The batch of every case for one gain k_w = gain_scale * k-bar_w."""
    start = time.perf_counter()
    out = simulate(
        cases.omega0, cases.q0, np.asarray(config.moments), duration=config.duration_orbits * config.period,
        radius=config.radius, period=config.period, inclination=math.radians(config.inclination_deg), raan=0.0,
        beta_m=cases.beta_m_start, arg_lat0=cases.arg_lat0, dipole_model=config.dipole_model, law=config.law,
        gain_scale=gain_scale, gain_xi=config.gain_xi, max_dipole=config.max_dipole, saturation=config.saturation,
        control_period=config.control_period, step_angle=config.step_angle, max_step=config.max_step,
        stop_when_at_rest=True, progress=progress,
    )
    return GainResult(gain_scale=float(gain_scale), gain_Nms=np.asarray(out.gain, dtype=float),
                      t95_orbits=out.t95_orbits, tF_orbits=out.tF_orbits, energy_Am2s=out.energy_Am2s,
                      peak_dipole_sum_Am2=out.peak_dipole_sum_Am2, final_rate_radps=out.final_rate_radps,
                      wall_s=time.perf_counter() - start, n_steps=out.n_steps)


# --- outputs -----------------------------------------------------------------------------------

def _cell(value) -> str:
    if isinstance(value, float):
        return '' if not math.isfinite(value) else repr(value)
    return str(value)


def write_table_csv(rows: Sequence[dict], path: Path) -> None:
    with open(path, 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(TABLE_COLUMNS)
        for row in rows:
            writer.writerow([_cell(row[c]) for c in TABLE_COLUMNS])


def write_cases_csv(result: MonteCarloResult, path: Path) -> None:
    """Every case and gain: the initial condition and its metrics (blank = not reached)."""
    columns = result.cases.as_columns()
    with open(path, 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(['gain_scale', 'case', 'gain_Nms', 't95_orbits', 'tF_orbits', 'E_Am2s', 'peak_Am2',
                         'final_rate_radps', *columns])
        for g in result.gains:
            for i in range(g.t95_orbits.size):
                writer.writerow([_cell(g.gain_scale), i, _cell(float(g.gain_Nms[i])), _cell(float(g.t95_orbits[i])),
                                 _cell(float(g.tF_orbits[i])), _cell(float(g.energy_Am2s[i])),
                                 _cell(float(g.peak_dipole_sum_Am2[i])), _cell(float(g.final_rate_radps[i])),
                                 *(_cell(float(c[i])) for c in columns.values())])


def markdown_table(rows: Sequence[dict]) -> str:
    """Mean +- standard deviation of t_95, t_F (orbits) and E (A m^2 s) per gain, with the counts."""
    def pm(mean, std, digits):
        if not math.isfinite(mean):
            return 'n/a'
        return f'{mean:.{digits}f} ± {std:.{digits}f}' if math.isfinite(std) else f'{mean:.{digits}f}'
    lines = ['| k/k̄ | t95 [orbits] | tF [orbits] | E [A m² s] | reached t95 / tF | peak Σ|m| [A m²] |',
             '|---:|---:|---:|---:|---:|---:|']
    for r in rows:
        lines.append(f"| {r['gain_scale']:.2f} | {pm(r['t95_mean_orbits'], r['t95_std_orbits'], 3)} | "
                     f"{pm(r['tF_mean_orbits'], r['tF_std_orbits'], 3)} | {pm(r['E_mean_Am2s'], r['E_std_Am2s'], 0)} | "
                     f"{r['n_t95']} / {r['n_tF']} of {r['n_cases']} | "
                     f"{r['peak_min_Am2']:.2f} to {r['peak_max_Am2']:.2f} |")
    return '\n'.join(lines)


def plot(rows: Sequence[dict], path: Path, title: str = '') -> None:
    """Fig. 7-like: a) mean t_95 (dashed) and t_F (solid) with +-1 std bars; b) mean E with bars."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    k = np.array([r['gain_scale'] for r in rows])
    fig, (ax_t, ax_e) = plt.subplots(2, 1, figsize=(6.5, 7.5), sharex=True)
    for key, style, label, shift in (('t95', '--', 't_95', -0.012), ('tF', '-', 't_F', 0.012)):
        mean = np.array([r[f'{key}_mean_orbits'] for r in rows])
        std = np.array([r[f'{key}_std_orbits'] for r in rows])
        ax_t.errorbar(k + shift, mean, yerr=std, fmt='o' + style, color='k', ms=4, capsize=4, lw=1, label=label)
    ax_t.set_ylabel('detumbling time [orbits]')
    ax_t.legend()
    ax_t.grid(alpha=0.3)
    ax_t.set_title(title or 'a) mean detumbling time (bars: ±1 std)')
    mean = np.array([r['E_mean_Am2s'] for r in rows])
    std = np.array([r['E_std_Am2s'] for r in rows])
    ax_e.errorbar(k, mean, yerr=std, fmt='o-', color='k', ms=4, capsize=4, lw=1)
    ax_e.set_ylabel('E = ∫ Σ|m_i| dt to t_F [A m² s]')
    ax_e.set_xlabel('k_ω / k̄_ω')
    ax_e.grid(alpha=0.3)
    ax_e.set_title('b) energy index (bars: ±1 std)')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_outputs(result: MonteCarloResult, out_dir: Path, extra_parameters: dict | None = None) -> dict[str, Path]:
    """table.csv, table.md, cases.csv, montecarlo.png (Fig. 7-like) and parameters.json in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = result.table()
    paths = {name: out_dir / name for name in ('table.csv', 'table.md', 'cases.csv', 'montecarlo.png',
                                                'parameters.json')}
    write_table_csv(rows, paths['table.csv'])
    paths['table.md'].write_text(markdown_table(rows) + '\n')
    write_cases_csv(result, paths['cases.csv'])
    c = result.config
    plot(rows, paths['montecarlo.png'],
         title=f'a) {c.n_cases} cases per gain, i = {c.inclination_deg:g} deg, |h0| = {c.angular_momentum:g} kg m²/s')
    parameters = {
        'config': c.as_dict(),
        'sampling': {
            'streams': list(STREAMS), 'seed': c.seed,
            'rate_direction': 'uniform on the sphere (normalised 3-D Gaussian), |I w0| = angular_momentum',
            'attitude': 'uniform on SO(3) (normalised 4-D Gaussian), scalar last, q4 >= 0',
            'beta_m': 'uniform in [-pi, pi] at the paper time origin',
            'orbit_phase': 't0 uniform in [-T/2, T/2]; u0 = Omega t0, simulation beta_m = beta_m + omega_e t0',
            'raan_rad': 0.0,
        },
        'statistics': 'mean and std (ddof=1) over the cases reaching each level within duration_orbits',
        'nominal_gain': 'eq. (30) k_bar = 2 Omega (1 + sin xi_m) J_min, xi_m per gain_xi (default: at t = 0 per case)',
        'wall_s': result.wall_s,
        'gain_wall_s': {str(g.gain_scale): g.wall_s for g in result.gains},
        'gain_steps': {str(g.gain_scale): g.n_steps for g in result.gains},
        'table': rows,
        **(extra_parameters or {}),
    }
    paths['parameters.json'].write_text(json.dumps(_json_safe(parameters), indent=2, allow_nan=False) + '\n')
    return paths


def _json_safe(value):
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
