"""Batch closed-loop detumbling simulation: rigid body (3)-(7) + tilted dipole (5) + a law of
:mod:`gnc_core.detumble.laws`, integrated with classical RK4 on a step scheduled by the rotation
rate, not by an error estimate (Avanzini & Giulietti, JGCD 2012, Sec. IV).

A batch of N spacecraft share the inertia, the dipole model, the law and the time grid; their
initial rates and attitudes, and their orbit geometry (inclination, node, beta_m, initial phase)
may differ. Every parameter the paper leaves unstated is an argument with a documented default
and is returned in ``DetumbleResult.parameters`` so that a run can be recomputed.

Control is either continuous (``control_period=None``: the law is evaluated at every RK4 stage,
the paper's idealisation) or a zero-order hold: the dipole is computed from the state at
``t = k * control_period`` and held until the next sample; the integration step then divides the
control period exactly. With a zero-order hold the controller can also be the flight-like
discrete one of :mod:`gnc_core.detumble.sampled` (the same code the ``detumble_ctrl`` node runs):
``field_rate='sampled'`` (B-dot from the backward difference of the field samples at the control
instants, zero dipole at the first), ``sensors`` (magnetometer and gyro with noise, bias and coil
coupling, noise from the named streams of ``seed``) and ``duty_off`` (coils off for that long
before each sample; the hold interval is split at the switching instant and integrated exactly).

The integration step is ``step_angle / max|w|`` over the batch (at most ``max_step``), i.e. a fixed
rotation per step: the fast initial tumble is resolved at a fixed angular resolution, the slow
tail gets longer steps. Defaults 0.1 rad and 5 s; halving both moves case B's t_95 and t_F by
less than 1e-4 orbit (a test; the errata found ~0.05 rad per step enough for 1e-4 orbit). With
``step_angle=None`` the step is fixed at ``step`` (s). The quaternion is rescaled to unit length
after every step.

Units SI: s, rad, rad/s, T, A m^2, kg m^2. Metrics in orbits (t_95, t_F) and A m^2 s (E).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dataclass_field

import numpy as np

from ..attitude import field as geomag
from ..attitude import igrf as igrf_field
from ..attitude import quaternion as quat
from ..attitude import rigid_body as rb
from ..attitude.checks import finite_array, positive_array
from . import laws, sampled
from .kernel import ClosedLoop
from .metrics import REST_RATE

LAWS = ('rate', 'bdot', 'modified_bdot')
EARTH_MU = 3.986004418e14  # m^3/s^2, for the orbit period when none is given


@dataclass
class DetumbleResult:
    """Outcome of :func:`simulate` for a batch of N spacecraft (arrays of shape (N,) unless noted)."""

    t95_orbits: np.ndarray  # first time |w| <= 0.05 |w0| (NaN if not within the run)
    tF_orbits: np.ndarray  # first time |w| <= rest_rate
    energy_Am2s: np.ndarray  # E = int_0^t_F sum|m_i| dt (NaN if t_F not reached)
    energy_total_Am2s: np.ndarray  # the same integral over the whole run
    peak_dipole_sum_Am2: np.ndarray  # max sum|m_i| over the applied commands
    final_omega_body: np.ndarray  # (N, 3) rad/s
    final_quaternion: np.ndarray  # (N, 4)
    gain: np.ndarray  # k_w used (N m s)
    bdot_gain: np.ndarray  # K used by the standard B-dot (A m^2 s/T), NaN for other laws
    parameters: dict  # every input, unstated-by-the-paper ones included, as plain Python values
    n_steps: int
    history: dict = dataclass_field(default_factory=dict)  # 't' (K,), 'omega', 'q', 'field', 'dipole' (N, K, .)

    @property
    def final_rate_radps(self) -> np.ndarray:
        return np.linalg.norm(self.final_omega_body, axis=-1)


def orbit_period(radius, mu=EARTH_MU) -> float:
    """Keplerian period 2 pi sqrt(r^3 / mu) (s) of a circular orbit of radius r (m)."""
    return 2.0 * math.pi * math.sqrt(float(positive_array('radius', radius)) ** 3 / mu)


def simulate(
    omega0,
    q0,
    moments,
    *,
    duration: float,
    radius: float,
    inclination,
    period: float | None = None,
    raan=0.0,
    beta_m=0.0,
    arg_lat0=0.0,
    dipole_model: geomag.DipoleModel = geomag.IGRF2020_DIPOLE,
    igrf: igrf_field.IgrfModel | None = None,
    neglect_field_rotation: bool = False,
    law: str = 'rate',
    gain=None,
    gain_scale: float = 1.0,
    gain_xi='initial',
    mean_field=None,
    max_dipole: float = 2.0,
    saturation: str = 'clip',
    control_period: float | None = None,
    field_rate: str = 'exact',
    sensors: sampled.SensorConfig | None = None,
    seed: int = 0,
    duty_off: float = 0.0,
    step_angle: float | None = 0.1,
    max_step: float = 5.0,
    step: float = 0.05,
    rest_rate: float = REST_RATE,
    record_interval: float | None = None,
    stop_when_at_rest: bool = False,
    progress=None,
) -> DetumbleResult:
    """Simulate N spacecraft detumbling; see the module docstring.

    omega0 (N, 3) rad/s absolute body rates; q0 (N, 4) orbit->body quaternions (normalised here);
    moments (3,) principal inertia (kg m^2, body axes are principal axes).
    Orbit: ``radius`` (m), ``inclination`` (rad), ``period`` (s, default Keplerian), ``raan``,
    ``beta_m`` (right ascension of the geomagnetic equator's node at t = 0), ``arg_lat0`` (initial
    orbit phase from the node), each scalar or (N,); unstated in the paper, defaults 0.
    ``igrf``: None (the dipole ``dipole_model``, Eq. (5)) or a :class:`gnc_core.attitude.igrf.IgrfModel`:
    the plant's field is then the IGRF tabulated along each member's circular orbit
    (``IgrfCircularOrbitField``; ``beta_m`` unused), while the gain (30) and the B-dot mean field
    are still designed from ``dipole_model`` (as the ``detumble_ctrl`` node does).
    ``neglect_field_rotation``: the paper's case A* (Omega = 0): b_O frozen at its initial value and
    the orbit frame taken as inertial, so b is inertially fixed.
    Law: ``'rate'`` (14), ``'bdot'`` (m = -K db/dt) or ``'modified_bdot'`` (15), with exact db/dt.
    Gain: ``gain`` (k_w, N m s, scalar or (N,)) or, if None, ``gain_scale`` times (30) with
    ``gain_xi``: ``'initial'`` (xi_m at t = 0, default), ``'inclination'`` (xi_m = i) or a value (rad).
    ``mean_field``: |b_mean| (T) for K = k_w / |b_mean|^2; default the orbit mean of |b| for the
    same xi_m (:func:`gnc_core.attitude.field.mean_field_magnitude`).
    Saturation: ``max_dipole`` per coil (A m^2), ``saturation`` 'clip' (default) or 'scale'.
    ``control_period``: None for continuous control (default), else a zero-order hold period (s).
    Discrete controller (each needs ``control_period``): ``field_rate`` ``'exact'`` (default: the
    B-dot laws get the exact db/dt at the sample) or ``'sampled'`` (the backward difference of the
    samples, :class:`gnc_core.detumble.sampled.SampledLaw`); ``sensors`` (a
    :class:`~gnc_core.detumble.sampled.SensorConfig`: the law is fed the measured rate and field,
    one draw per control instant from the named streams of ``seed``; B-dot laws then need
    ``field_rate='sampled'``); ``duty_off`` (s, 0 <= duty_off < control_period): coils off over
    [t_k - duty_off, t_k), the magnetometer sample at t_k taken with them off.
    Step: ``step_angle`` rad of rotation per step at the batch's fastest rate, at most ``max_step`` s
    (defaults 0.1 rad, 5 s: halving both moves case B's t_95 and t_F by < 1e-4 orbit); with
    ``step_angle=None`` a fixed ``step`` (s).
    ``record_interval``: keep a history every so many seconds (None: none).
    ``stop_when_at_rest``: end early once every spacecraft has reached ``rest_rate``.
    ``progress``: None or a callable ``progress(t, duration, n_at_rest)`` called after every step
    (t and duration in s, n_at_rest the members that have reached ``rest_rate``); not recorded.
    """
    setup = _Setup.build(**{k: v for k, v in locals().items()})
    return setup.run()


@dataclass
class _Setup:
    """Validated inputs and derived constants of one simulation (internal)."""

    state: np.ndarray
    loop: ClosedLoop
    gain: np.ndarray
    bdot_gain: np.ndarray
    control_period: float | None
    step: float
    step_angle: float | None
    max_step: float
    duration: float
    period: float
    rest_rate: float
    record_interval: float | None
    stop_when_at_rest: bool
    parameters: dict
    progress: object = None
    discrete: '_Discrete | None' = None
    duty_off: float = 0.0

    @classmethod
    def build(cls, **kw) -> '_Setup':
        omega0 = np.atleast_2d(finite_array('omega0', kw['omega0'], last_dim=3))
        q0 = np.atleast_2d(quat.normalize(kw['q0']))
        if omega0.ndim != 2 or q0.shape[0] != omega0.shape[0]:
            raise ValueError(f'omega0 (N, 3) and q0 (N, 4) must have the same N, got {omega0.shape}, {q0.shape}')
        n = omega0.shape[0]
        inertia = rb.inertia_from_principal(kw['moments'])
        if inertia.shape != (3, 3):
            raise ValueError('moments must be the three principal moments (3,) shared by the batch')
        radius = float(positive_array('radius', kw['radius']))
        period = orbit_period(radius) if kw['period'] is None else float(positive_array('period', kw['period']))
        orbit_rate = 2.0 * math.pi / period
        geometry = {
            name: np.broadcast_to(finite_array(name, kw[name]), (n,)).astype(float)
            for name in ('inclination', 'raan', 'beta_m', 'arg_lat0')
        }
        model = kw['dipole_model']
        frozen = bool(kw['neglect_field_rotation'])
        field_model = geomag.DipoleModel(model.moment, model.tilt, 0.0) if frozen else model
        dynamics_rate = 0.0 if frozen else orbit_rate
        xi_gain = _gain_xi(kw['gain_xi'], geometry, model)
        if kw['gain'] is None:
            gain = float(positive_array('gain_scale', kw['gain_scale'])) * laws.nominal_gain(
                orbit_rate, float(np.min(np.diag(inertia))), xi_gain)
        else:
            gain = np.broadcast_to(positive_array('gain', kw['gain']), (n,)).astype(float)
        law = kw['law']
        if law not in LAWS:
            raise ValueError(f'law must be one of {LAWS}, got {law!r}')
        if law == 'bdot':
            mean_field = (geomag.mean_field_magnitude(radius, xi_gain, model) if kw['mean_field'] is None
                          else np.broadcast_to(positive_array('mean_field', kw['mean_field']), (n,)))
            bdot_gain = laws.bdot_gain(gain, mean_field)
        else:
            mean_field, bdot_gain = None, np.full(n, np.nan)
        if kw['saturation'] not in laws.SATURATION_MODES:
            raise ValueError(f'saturation must be one of {laws.SATURATION_MODES}, got {kw["saturation"]!r}')
        control_period = kw['control_period']
        if control_period is not None:
            control_period = float(positive_array('control_period', control_period))
        if kw['field_rate'] not in ('exact', 'sampled'):
            raise ValueError(f"field_rate must be 'exact' or 'sampled', got {kw['field_rate']!r}")
        duty_off = sampled.check_duty(kw['duty_off'], control_period)
        sensor_config = kw['sensors']
        discrete_wanted = kw['field_rate'] == 'sampled' or sensor_config is not None or duty_off > 0.0
        if discrete_wanted and control_period is None:
            raise ValueError('field_rate sampled, sensors and duty_off need a control_period')
        if sensor_config is not None and law != 'rate' and kw['field_rate'] != 'sampled':
            raise ValueError("B-dot laws fed from sensors need field_rate='sampled' (no exact db/dt)")
        if isinstance(kw['seed'], bool) or not isinstance(kw['seed'], (int, np.integer)) or kw['seed'] < 0:
            raise ValueError(f'seed must be an integer >= 0, got {kw["seed"]!r}')
        step = float(positive_array('step', kw['step']))
        step_angle = None if kw['step_angle'] is None else float(positive_array('step_angle', kw['step_angle']))
        record = kw['record_interval']
        parameters = {
            'radius_m': radius, 'period_s': period, 'orbit_rate_radps': orbit_rate,
            **{f'{k}_rad': v.tolist() for k, v in geometry.items()},
            'dipole_moment_Tm3': model.moment, 'dipole_tilt_rad': model.tilt, 'earth_rate_radps': model.earth_rate,
            'neglect_field_rotation': frozen, 'law': law, 'gain_scale': float(kw['gain_scale']),
            'gain_xi': kw['gain_xi'] if isinstance(kw['gain_xi'], str) else float(kw['gain_xi']),
            'xi_m_for_gain_rad': np.broadcast_to(xi_gain, (n,)).tolist(),
            'gain_Nms': np.broadcast_to(gain, (n,)).tolist(),
            'mean_field_T': None if mean_field is None else np.broadcast_to(mean_field, (n,)).tolist(),
            'max_dipole_Am2': float(kw['max_dipole']), 'saturation': kw['saturation'],
            'control_period_s': control_period, 'step_s': step, 'step_angle_rad': step_angle,
            'max_step_s': float(kw['max_step']), 'rest_rate_radps': float(kw['rest_rate']),
            'duration_s': float(kw['duration']), 'moments_kgm2': np.diag(inertia).tolist(),
            'field_rate': kw['field_rate'], 'duty_off_s': duty_off, 'seed': int(kw['seed']),
            'sensors': None if sensor_config is None else sensor_config.as_dict(),
        }
        max_dipole = float(positive_array('max_dipole', kw['max_dipole']))
        gain = np.broadcast_to(gain, (n,)).astype(float)
        bdot_gain = np.broadcast_to(bdot_gain, (n,)).astype(float)
        loop = ClosedLoop(
            moments=np.diag(inertia), orbit_rate=dynamics_rate, radius_field=geomag.equatorial_field(radius, model),
            inclination=geometry['inclination'], beta0=geometry['beta_m'] - geometry['raan'],
            arg_lat0=geometry['arg_lat0'], tilt=model.tilt, earth_rate=field_model.earth_rate,
            law=law, gain=gain, bdot_gain=bdot_gain, max_dipole=max_dipole, saturation=kw['saturation'],
        )
        if kw['igrf'] is not None:
            if frozen:
                raise ValueError('igrf: neglect_field_rotation (case A*) is defined for the dipole only')
            loop.orbit_field = igrf_field.IgrfCircularOrbitField(
                radius, dynamics_rate, geometry['inclination'], geometry['raan'], geometry['arg_lat0'],
                model=kw['igrf'])
        parameters.update({'field_model': 'dipole'} if kw['igrf'] is None else kw['igrf'].as_dict())
        discrete = None
        if discrete_wanted:
            discrete = _Discrete(sampled.SampledLaw(law, gain, bdot_gain, max_dipole, kw['saturation']),
                                 None if sensor_config is None else sensor_config.build(int(kw['seed'])),
                                 duty_off, n)
        return cls(
            discrete=discrete, duty_off=duty_off,
            state=np.concatenate([omega0, q0], axis=-1), loop=loop, gain=gain, bdot_gain=bdot_gain,
            control_period=control_period, step=step, step_angle=step_angle,
            max_step=float(positive_array('max_step', kw['max_step'])),
            duration=float(positive_array('duration', kw['duration'])), period=period,
            rest_rate=float(positive_array('rest_rate', kw['rest_rate'])),
            record_interval=None if record is None else float(positive_array('record_interval', record)),
            stop_when_at_rest=bool(kw['stop_when_at_rest']), parameters=parameters,
            progress=kw['progress'],
        )

    # --- closed loop (state layout (8, N): w, Q, E rows; see kernel.py) ----------------------
    def next_step(self, t, rate, horizon):
        """Step (s) for the next integration step, not beyond ``horizon``; ``rate`` (N,) is |w| of
        the state (max sqrt = sqrt max: the same bits as the rate of the fastest member)."""
        if self.step_angle is None:
            h = self.step
        else:
            fastest = float(np.maximum.reduce(rate))
            h = min(self.max_step, self.step_angle / max(fastest, 1e-30))
        return min(h, horizon - t)

    def run(self) -> DetumbleResult:
        n = self.state.shape[0]
        y = np.zeros((8, n))
        y[:7] = self.state.T
        spare = np.empty_like(y)               # the next state: two buffers, swapped every step
        tracker = _Crossings(y, lambda rate0: [0.05 * rate0, np.full(n, self.rest_rate)])
        peak = np.zeros(n)
        history = _History(self.record_interval)
        loop = self.loop
        rk4 = rb.Rk4Buffers(y.shape)
        squares = np.empty((4, n))
        norm = np.empty(n)
        t, steps = 0.0, 0
        history.maybe_record(t, y, loop, force=True)
        while t < self.duration * (1 - 1e-12):
            if self.control_period is None:
                # continuous control: land exactly on the history's sample times
                horizon = min(self.duration, history.next_time if history.active else math.inf)
                segments = [(t, t + self.next_step(t, tracker.rate, horizon), None)]
            else:
                held = loop.command(t, y)[0] if self.discrete is None else self.discrete.command(t, y, loop)
                total = np.abs(held[0]) + np.abs(held[1]) + np.abs(held[2])
                np.maximum(peak, total, out=peak)
                horizon = min(t + self.control_period, self.duration)
                off = (np.zeros(n),) * 3
                segments = [(a, b, held if on else off) for a, b, on in
                            sampled.duty_split(t, horizon, t + self.control_period, self.duty_off)]
            for t_start, t_end, held in segments:
                def rhs(time, state, out, held=held):
                    return loop.derivative(time, state, held, peak, out)

                substeps = 1 if held is None else max(
                    1, math.ceil((t_end - t_start) / self.next_step(t_start, tracker.rate, t_end) - 1e-9))
                h = (t_end - t_start) / substeps
                for index in range(substeps):
                    t0 = t_start + index * h
                    y_new = rk4.step(rhs, t0, y, h, spare)
                    # RK4 shrinks |Q| by ~(|w| h / 2)^6 / 144 per step; rescale so T_BO stays orthogonal.
                    np.multiply(y_new[3:7], y_new[3:7], squares)
                    np.add(squares[0], squares[1], norm)
                    np.add(norm, squares[2], norm)
                    np.add(norm, squares[3], norm)
                    np.sqrt(norm, norm)
                    np.divide(y_new[3:7], norm, y_new[3:7])
                    tracker.update(t0, y, t0 + h, y_new)
                    y, spare = y_new, y
                steps += substeps
            t = t_end
            history.maybe_record(t, y, loop)
            if self.progress is not None:
                self.progress(t, self.duration, tracker.reached[1])
            if self.stop_when_at_rest and tracker.reached[1] == n:
                break
        history.maybe_record(t, y, loop, force=True)
        t95, tF = tracker.times
        q_final = (y[3:7] / np.sqrt(np.sum(y[3:7] ** 2, axis=0))).T
        return DetumbleResult(
            t95_orbits=t95 / self.period, tF_orbits=tF / self.period, energy_Am2s=tracker.energies[1],
            energy_total_Am2s=y[7].copy(), peak_dipole_sum_Am2=peak, final_omega_body=y[:3].T.copy(),
            final_quaternion=q_final, gain=self.gain, bdot_gain=self.bdot_gain,
            parameters={**self.parameters, 'end_time_s': t}, n_steps=steps, history=history.arrays(),
        )


class _Discrete:
    """The discrete controller of a zero-order-hold run: sensors (optional), then
    :class:`gnc_core.detumble.sampled.SampledLaw` (internal)."""

    def __init__(self, law: sampled.SampledLaw, sensor_pair, duty_off: float, n: int) -> None:
        self.law, self.sensors, self.duty_off = law, sensor_pair, duty_off
        self.applied = np.zeros((n, 3))   # dipole the coils drive just before the next sample

    def command(self, t, y, loop):
        """Held dipole (3 arrays, A m^2) for [t, t + T) from the (measured) state at t."""
        field = np.stack(loop.field_body(t, y), axis=-1)
        omega = y[:3].T
        if self.sensors is not None:
            magnetometer, gyro = self.sensors
            field = magnetometer.measure(field, None if self.duty_off > 0.0 else self.applied)
            omega = gyro.measure(omega)
        dipole, _, _ = self.law.command(t, omega, field)
        self.applied = dipole
        return dipole[:, 0], dipole[:, 1], dipole[:, 2]


def _gain_xi(choice, geometry, model):
    """xi_m (rad, (N,)) entering the gain (30) and the mean field of the B-dot gain."""
    if isinstance(choice, str):
        if choice == 'initial':
            return geomag.magnetic_geometry(0.0, geometry['inclination'], geometry['beta_m'], geometry['raan'], model)[0]
        if choice == 'inclination':
            return geometry['inclination']
        raise ValueError(f"gain_xi must be 'initial', 'inclination' or an angle in rad, got {choice!r}")
    return np.broadcast_to(finite_array('gain_xi', choice), geometry['inclination'].shape)


class _Crossings:
    """First times |w| falls to each threshold (linear interpolation within the step) and E there.

    Keeps |w| of the current state (``rate``: the next step's start, and what sets its length),
    and per threshold the level still to be crossed (-inf once crossed: one comparison per step
    finds the new crossings) and how many members have crossed it (``reached``)."""

    def __init__(self, y, thresholds_of):
        self.squares, self.rate = np.empty((3, y.shape[1])), np.empty(y.shape[1])
        self._rates(y, self.rate)
        rate0 = self.rate
        self.thresholds = thresholds_of(rate0.copy())
        self.times = [np.where(rate0 <= level, 0.0, np.nan) for level in self.thresholds]
        self.energies = [np.where(rate0 <= level, 0.0, np.nan) for level in self.thresholds]
        self.pending = [np.where(np.isnan(times), level, -np.inf) for times, level in zip(self.times, self.thresholds)]
        self.reached = [int(np.count_nonzero(np.isfinite(times))) for times in self.times]
        self.next_rate = np.empty_like(self.rate)
        self.new = np.empty(y.shape[1], dtype=bool)

    def _rates(self, y, out):
        """|w| = sqrt(w1^2 + w2^2 + w3^2) (rad/s) of the state y (8, N) into out."""
        np.multiply(y[0:3], y[0:3], self.squares)
        np.add(self.squares[0], self.squares[1], out)
        np.add(out, self.squares[2], out)
        return np.sqrt(out, out)

    def update(self, t0, y0, t1, y1):
        """The step from (t0, y0) to (t1, y1); y0 must be the state whose rate is ``rate``."""
        r0, r1 = self.rate, self._rates(y1, self.next_rate)
        for index, level in enumerate(self.thresholds):
            new = np.less_equal(r1, self.pending[index], self.new)
            if new.any():
                new = new.copy()
                fraction = np.clip((r0[new] - level[new]) / np.maximum(r0[new] - r1[new], 1e-300), 0.0, 1.0)
                self.times[index][new] = t0 + fraction * (t1 - t0)
                self.energies[index][new] = y0[7, new] + fraction * (y1[7, new] - y0[7, new])
                self.pending[index][new] = np.where(np.isnan(self.times[index][new]), level[new], -np.inf)
                self.reached[index] = int(np.count_nonzero(np.isfinite(self.times[index])))
        self.rate, self.next_rate = r1, r0


class _History:
    """Samples of t, w, Q, b_B and the law's dipole at the sample (for plots and metrics; the
    continuous law's exact-derivative, truth-fed dipole, also in discrete-controller runs)."""

    def __init__(self, interval):
        self.interval = interval
        self.active = interval is not None
        self.next_time = 0.0
        self.rows = []

    def maybe_record(self, t, y, loop, force=False):
        if self.interval is None or (not force and t < self.next_time - 1e-9):
            return
        if self.rows and abs(self.rows[-1][0] - t) < 1e-9:
            return
        dipole, b_body = loop.command(t, y)
        self.rows.append((t, y[:3].T.copy(), y[3:7].T.copy(), np.stack(b_body, -1), np.stack(dipole, -1)))
        while self.next_time <= t + 1e-9:
            self.next_time += self.interval

    def arrays(self):
        if not self.rows:
            return {}
        names = ('t', 'omega', 'q', 'field', 'dipole')
        columns = list(zip(*self.rows))
        out = {'t': np.asarray(columns[0])}
        for name, column in zip(names[1:], columns[1:]):
            out[name] = np.stack(column, axis=1)  # (N, K, .)
        return out
