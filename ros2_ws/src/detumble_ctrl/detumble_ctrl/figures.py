"""Figures of the detumbling scenarios for results.json (``scenario.figures:
detumble_ctrl.figures:compute``), with ``gnc_core.detumble.metrics``.

``compute(run_dir, records)`` reads the recorded ``/attitude/state`` rows (|omega|(t)) and the
dipole actually applied (``/attitude/applied_dipole`` if recorded, else ``/attitude/dipole_command``),
and the nodes' parameters from ``params/<node>.yaml`` (the nodes are found in the run's
``scenario.yaml`` by package), and returns:

- ``t95_orbits`` (|omega| first at 5 % of its initial value), ``tF_orbits`` (first below 1e-4 rad/s),
  in orbits of the plant's ``orbit_period_s``; null when not reached within the run;
- ``final_rate_radps``, ``initial_rate_radps``, ``initial_angular_momentum_kgm2ps``;
- ``energy_Am2s``: E = int_0^t_F sum_i |m_i| dt of the applied (zero-order-held) dipole, null if t_F
  is not reached, zero in the plant's duty-cycle off windows (``duty_off_s``); ``energy_total_Am2s``
  over the whole run;
- ``peak_dipole_sum_Am2``: max sum_i |m_i|;
- ``final_omega_body_radps`` and, for a pure spin, the axis it ends on;
- ``parameters``: every parameter the paper leaves unstated as the nodes ran with it (orbit,
  dipole geometry, saturation, control period, gain and the xi_m in it, |b_mean|, step rule), in SI;

``missing`` names what could not be computed and why (fewer than two states, NaN rates: never an
exception, ``gnc_sim.recorded.guarded``), and writes ``omega_norm.csv`` (t [s], t [orbits], |omega| [rad/s]) and ``detumbling.png`` (|omega|
and the applied dipole against orbits, like the paper's Figs. 3 and 4) into the run folder, and
``omega_components.png``: the body rate components w1, w2, w3 (the paper's Fig. 3), |omega| with the
dipole components m1, m2, m3 beside it (Fig. 4 with the commands), and the angle alpha between
omega and b (Fig. 5), all against orbits.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc_core.detumble import metrics, sampled
from gnc_sim.orchestrator.scenario import load_yaml
from gnc_sim.recorded import attempt, guarded, missing, stamp_s, vectors

STATE_TOPIC = '/attitude/state'
COMMAND_TOPIC = '/attitude/dipole_command'
APPLIED_TOPIC = '/attitude/applied_dipole'
NS_PER_S = 1_000_000_000


def _scenario_nodes(run_dir: Path) -> dict[str, dict]:
    path = run_dir / 'scenario.yaml'
    if not path.exists():
        return {}
    document = load_yaml(path.read_text()) or {}
    return (document.get('scenario') or {}).get('nodes') or {}


def node_params(run_dir: Path, package: str, default_name: str) -> dict[str, Any]:
    """``ros__parameters`` the (first) node of ``package`` ran with ({} if not found)."""
    names = [n for n, spec in _scenario_nodes(run_dir).items() if spec.get('package') == package]
    name = names[0] if names else default_name
    path = run_dir / 'params' / f'{name}.yaml'
    if not path.exists():
        return {}
    document = load_yaml(path.read_text()) or {}
    for section in document.values():
        if isinstance(section, dict) and 'ros__parameters' in section:
            return dict(section['ros__parameters'] or {})
    return {}


def history(records: Mapping[str, list]) -> dict[str, np.ndarray]:
    """t (K,) s, omega (K, 3), field (K, 3), and the dipole history t_m (M,), m (M, 3)."""
    states = sorted(records.get(STATE_TOPIC) or [], key=stamp_s)
    out = {'t': np.array([stamp_s(r) for r in states]),
           'omega': vectors(states, 'angular_velocity_body_radps'),
           'field': vectors(states, 'magnetic_field_body_t')}
    commands = records.get(APPLIED_TOPIC) or records.get(COMMAND_TOPIC) or []
    commands = sorted(commands, key=stamp_s)
    out['t_m'] = np.array([stamp_s(r) for r in commands])
    out['m'] = vectors(commands, 'dipole_body_am2')
    return out


def _compute(run_dir: Path, records: Mapping[str, list], figures: dict) -> None:
    from detumble_ctrl import node as ctrl_node
    from gnc_sim.attitude_plant_params import plant_config
    plant = plant_config(node_params(run_dir, 'attitude_plant', 'attitude_plant'))
    ctrl = ctrl_node.controller_config(node_params(run_dir, 'detumble_ctrl', 'detumble_ctrl'))
    period = plant['orbit'].period_s
    h = history(records)
    t, rate = h['t'], np.linalg.norm(h['omega'], axis=-1)
    figures.update({'states': int(t.size), 'commands': int(h['t_m'].size)})
    figures['parameters'] = _parameters(plant, ctrl)
    if t.size < 2:
        missing(figures, 'detumbling', f'{t.size} attitude state(s) recorded: at least two are needed',
                names=('t95_orbits', 'tF_orbits'))
        return
    if attempt(figures, 'detumbling', _metrics, t, rate, h, plant, period, figures, names=('t95_orbits', 'tF_orbits')):
        attempt(figures, 'outputs', _write_outputs, run_dir, t, rate, h, period, figures)


compute = guarded(_compute)


def _metrics(t, rate, h, plant, period, figures) -> bool:
    t95 = float(metrics.reduction_time(t, rate, period))
    t_f = float(metrics.rest_time(t, rate, period))
    figures.update({
        't95_orbits': t95, 'tF_orbits': t_f,
        'initial_rate_radps': float(rate[0]), 'final_rate_radps': float(rate[-1]),
        'final_time_s': float(t[-1]), 'final_time_orbits': float((t[-1] - t[0]) / period),
        'initial_angular_momentum_kgm2ps': float(np.linalg.norm(plant['inertia'] @ h['omega'][0])),
        'final_omega_body_radps': h['omega'][-1].tolist(),
        'final_rate_field_angle_deg': float(np.degrees(metrics.rate_field_angle(
            h['omega'][-1], h['field'][-1]))),
    })
    if h['t_m'].size and (h['t_m'].size > 1 or t[-1] > h['t_m'][-1]):
        # zero-order hold: the last command holds to the end of the record
        t_m, m = h['t_m'], h['m']
        if t[-1] > t_m[-1]:
            t_m, m = np.append(t_m, t[-1]), np.vstack([m, m[-1:]])
        t_m, m = duty_cycled(t_m, m, plant['control_period_ns'], plant['duty_off_ns'])
        end = t[0] + t_f * period if math.isfinite(t_f) else math.nan
        figures['energy_Am2s'] = float(metrics.energy_index(t_m, m, t_end=end)) \
            if math.isfinite(end) else None
        figures['energy_total_Am2s'] = float(metrics.energy_index(t_m, m))
        figures['peak_dipole_sum_Am2'] = float(metrics.peak_dipole_sum(h['m']))
    return True


def duty_cycled(t_m, m, period_ns: int, duty_off_ns: int):
    """The held-dipole history (t_m (M,) s, m (M, 3)) with the coils' off windows
    [t_k - duty_off, t_k) of every control instant t_k inserted as zero-dipole samples."""
    if duty_off_ns <= 0 or t_m.size < 2:
        return t_m, m
    stamps = np.round(t_m * NS_PER_S).astype(np.int64).tolist()
    times, values = [], []
    for (start, end), dipole in zip(zip(stamps[:-1], stamps[1:]), m[:-1]):
        k = start // period_ns + 1
        instants = [start] + list(range(k * period_ns, end, period_ns)) + [end]
        for a, b in zip(instants[:-1], instants[1:]):
            for piece_start, _, on in sampled.duty_split(a, b, (a // period_ns + 1) * period_ns,
                                                         duty_off_ns):
                times.append(piece_start)
                values.append(dipole if on else np.zeros(3))
    times.append(stamps[-1])
    values.append(m[-1])
    return np.array(times) / NS_PER_S, np.array(values)


def _parameters(plant: dict, ctrl: dict) -> dict[str, Any]:
    d = ctrl['design']
    out = {'plant_' + k: v for k, v in plant['orbit'].as_dict().items()}
    out.update({
        # the orbit and dipole the controller designs with; the plant may simulate the IGRF instead
        'controller_orbit_matches_plant': ctrl['orbit'] == dataclasses.replace(plant['orbit'], igrf=None),
        'moments_kgm2': np.linalg.eigvalsh(plant['inertia']).tolist(),
        'inertia_kgm2': plant['inertia'].reshape(-1).tolist(),
        'initial_rate_radps': plant['omega0'].tolist(),
        'initial_quaternion_xyzw': (plant['q0'] / np.linalg.norm(plant['q0'])).tolist(),
        'plant_max_dipole_Am2': plant['max_dipole'], 'plant_saturation': plant['saturation'],
        'plant_control_period_s': plant['control_period_ns'] / NS_PER_S,
        'controller_control_period_s': ctrl['control_period_ns'] / NS_PER_S,
        'step_angle_rad': plant['step_angle'], 'max_step_s': plant['max_step'],
        'law': d.law, 'gain_Nms': d.gain_nms, 'nominal_gain_Nms': d.nominal_gain_nms,
        'gain_scale': d.gain_scale, 'gain_xi': d.gain_xi, 'xi_m_for_gain_rad': d.xi_m_rad,
        'mean_field_T': d.mean_field_t, 'bdot_gain_Am2s_per_T': d.bdot_gain,
        'controller_max_dipole_Am2': d.max_dipole_am2, 'controller_saturation': d.saturation,
        'field_rate_for_bdot': 'backward difference of the control-instant field samples'
                               if d.law != 'rate_feedback' else None,
        'controller_inputs': ctrl['inputs'], 'sensors': plant['sensors'].as_dict(),
        'seed': plant['seed'], 'duty_off_s': plant['duty_off_ns'] / NS_PER_S,
    })
    return out


def _write_outputs(run_dir: Path, t, rate, h, period, figures) -> None:
    orbits = (t - t[0]) / period
    lines = ['t_s,t_orbits,omega_norm_radps'] + [
        f'{a!r},{b!r},{c!r}' for a, b, c in zip(t.tolist(), orbits.tolist(), rate.tolist())]
    (run_dir / 'omega_norm.csv').write_text('\n'.join(lines) + '\n')
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:                       # plots are optional
        return
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(orbits, rate, 'k', lw=1)
    axes[0].set_ylabel('|omega| [rad/s]')
    axes[1].semilogy(orbits, np.maximum(rate, 1e-12), 'k', lw=1)
    axes[1].axhline(metrics.REST_RATE, color='r', ls=':', lw=1)
    axes[1].set_ylabel('|omega| [rad/s] (log)')
    for value, style in ((figures.get('t95_orbits'), '--'), (figures.get('tF_orbits'), ':')):
        if value is not None and math.isfinite(value):
            for ax in axes[:2]:
                ax.axvline(value, color='b', ls=style, lw=1)
    if h['t_m'].size:
        t_m = (h['t_m'] - t[0]) / period
        for i, axis in enumerate('xyz'):
            axes[2].step(t_m, h['m'][:, i], where='post', lw=0.7, label=f'm_{axis}')
        axes[2].legend(loc='upper right', fontsize=8)
    axes[2].set_ylabel('dipole [A m^2]')
    axes[2].set_xlabel('time [orbits]')
    axes[0].set_title(f"{figures['parameters']['law']}: t95 = {figures.get('t95_orbits'):.4g}, "
                      f"tF = {figures.get('tF_orbits'):.4g} orbits")
    fig.tight_layout()
    fig.savefig(run_dir / 'detumbling.png', dpi=110)
    plt.close(fig)
    _write_components_plot(plt, run_dir / 'omega_components.png', orbits, rate, h, period, figures)


def _write_components_plot(plt, path: Path, orbits, rate, h, period, figures) -> None:
    """Fig. 3/4/5-like plot: w_i(t), |omega|(t) with m_i(t), alpha(t), against orbits."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True)
    for i, style in enumerate(('-', '--', '-.')):
        axes[0].plot(orbits, h['omega'][:, i], ls=style, lw=0.8, label=f'omega_{i + 1}')
    axes[0].set_ylabel('body rate [rad/s]')
    axes[0].legend(loc='upper right', fontsize=8)
    axes[1].plot(orbits, rate, 'k', lw=1.2, label='|omega| [rad/s]')
    axes[1].set_ylabel('|omega| [rad/s]')
    if h['t_m'].size:
        twin = axes[1].twinx()
        t_m = (h['t_m'] - h['t'][0]) / period
        for i in range(3):
            twin.step(t_m, h['m'][:, i], where='post', lw=0.4, alpha=0.6, label=f'm_{i + 1}')
        twin.set_ylabel('dipole m_i [A m^2]')
        twin.legend(loc='upper right', fontsize=8)
        axes[1].set_zorder(twin.get_zorder() + 1)   # |omega| drawn over the dipoles
        axes[1].patch.set_visible(False)
    alpha = metrics.rate_field_angle(h['omega'], h['field'])
    axes[2].plot(orbits, alpha, 'k', lw=0.6)
    axes[2].set_ylim(0.0, math.pi)
    axes[2].set_ylabel('alpha (omega, b) [rad]')
    axes[2].set_xlabel('time [orbits]')
    def fmt(value):
        return 'not reached' if value is None or not math.isfinite(value) else f'{value:.4g}'
    axes[0].set_title(f"t95 = {fmt(figures.get('t95_orbits'))}, tF = {fmt(figures.get('tF_orbits'))} orbits, "
                      f"final |omega| = {figures.get('final_rate_radps', float('nan')):.4g} rad/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
