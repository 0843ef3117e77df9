"""Figures of the mission scenario (``scenario.figures: gnc_mission.figures:compute``).

From the recorded topics and the guidance parameters (``params/guidance.yaml``), under names scripts
can rely on (SI; times in sim seconds, orbits of the servicer's initial Keplerian period):

- ``phases``: each phase of /mission/phase with ``name``, ``start_s`` and ``reason``;
- detumble: ``t95_orbits`` (|omega| down by 95 %), ``tF_orbits`` (|omega| < 1e-4 rad/s, the
  detumbling paper's t_F), ``detumbled_s`` (start of the rendezvous phase);
- design: ``design_time_s`` (sim time of the online design), ``reference_delta_v_mps``,
  ``reference_t_final_s`` (the reference's transfer time, from the design time), ``reference_arrival_s``;
  the reference is rebuilt from the recorded states at the design time with the node's own designer
  (deterministic, so it is the one guidance flew);
- arrival: ``arrival_s`` (t_N, midpoint of the velocity-matching burn), ``final_distance_m`` and
  ``final_relative_speed_mps`` (the first recorded state at or after the end of that burn);
- Delta v: ``total_delta_v_mps`` (the rendezvous, through the velocity match, as the plant flew it:
  /servicer/applied_burn when recorded, else the commands), ``delta_v_overhead_mps`` (that minus the
  reference's), ``hold_delta_v_mps`` (the hold's burns);
- hold: ``hold_max_distance_m`` (largest servicer-target distance from the end of the matching
  burn to the end of the run), ``hold_radius_m`` (guidance's ``hold.radius_m``), ``hold_within_radius``,
  ``hold_s`` (how long the hold lasted);
- ``completed``: the hold was reached; ``missing``: what could not be computed, and why (a figures
  function never dies on a bad trajectory: it reports what it cannot compute; ``gnc_sim.recorded.guarded``).
Plots: ``mission_rate.png`` (|omega|(t), phase changes marked), ``mission_distance.png`` (distance to the
target), ``mission_transfer_plane.png`` (the transfer in the target's orbit plane, reference dashed),
``mission_transfer_3d.png``, ``mission_commands.png`` (dipole commands and Delta v per burn).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc_core.detumble import metrics
from gnc_core.orbit.constants import constants_by_name
from gnc_sim.offline_params import flatten
from gnc_sim.orchestrator.rundir import node_parameters
from gnc_sim.recorded import attempt, guarded, missing, orbit_states, pyplot, stamp_s, vectors

GUIDANCE_NODE = 'guidance'
DEFAULT_HOLD_RADIUS_M = 100.0


def _note(text: str) -> None:
    """Progress of the figures phase on stderr (it can take a while: the design is rebuilt)."""
    print(f'figures: {text}', file=sys.stderr, flush=True)


def _compute(run_dir: Path, records: Mapping[str, list], figures: dict) -> None:
    figures['missing'] = {}
    params = flatten(node_parameters(run_dir, GUIDANCE_NODE))
    constants = constants_by_name(str(params.get('constants', 'standard')))
    figures['completed'] = False
    figures['phases'] = [dict(name=r['name'], start_s=stamp_s(r), reason=r['reason'])
                         for r in sorted(records.get('/mission/phase', []), key=lambda r: int(r['sequence']))]
    figures['completed'] = any(p['name'] == 'hold' for p in figures['phases'])
    ts, xs = orbit_states(records.get('/servicer/orbit_state', []))
    tt, xt = orbit_states(records.get('/target/orbit_state', []))
    period = _period(xs[0], constants.mu) if ts.size else math.nan
    if not math.isfinite(period):
        missing(figures, 'orbit period', 'no servicer orbit state recorded' if not ts.size else
                "the servicer's first recorded state is not on an elliptic orbit")
    figures['orbit_period_s'] = period
    rate_t, rate = attempt(figures, 'detumble', _detumble, records, period, figures) or (np.zeros(0), np.zeros(0))
    statuses = sorted(records.get('/guidance/status', []), key=stamp_s)
    reference = attempt(figures, 'design', _design, run_dir, statuses, ts, xs, tt, xt, params, figures)
    relative = _relative(ts, xs, tt, xt)
    burns = _burns(records)
    attempt(figures, 'arrival', _arrival, statuses, burns, relative, reference, params, figures)
    _note('plots')
    figures['plots'] = attempt(figures, 'plots', _plots, run_dir, figures, rate_t, rate, relative,
                               (ts, xs, tt, xt), reference, records, burns)


compute = guarded(_compute)


def _semi_major_axis(rv, mu) -> float:
    r, v = np.linalg.norm(rv[:3]), np.linalg.norm(rv[3:])
    return float(1.0 / (2.0 / r - v * v / mu))


def _period(rv, mu) -> float:
    """Keplerian period of the state [s]; NaN when it is not on an elliptic orbit (or not finite)."""
    with np.errstate(divide='ignore', invalid='ignore'):
        a = _semi_major_axis(rv, mu)
    return 2 * math.pi * math.sqrt(a ** 3 / mu) if math.isfinite(a) and a > 0 else math.nan


def _detumble(records, period, figures):
    states = sorted(records.get('/attitude/state', []), key=stamp_s)
    if len(states) < 2 or not math.isfinite(period):
        figures['missing']['detumble'] = 'fewer than two attitude states (or no servicer orbit state)'
        return np.zeros(0), np.zeros(0)
    t = np.array([stamp_s(r) for r in states])
    rate = np.linalg.norm(vectors(states, 'angular_velocity_body_radps'), axis=1)
    figures['t95_orbits'] = float(metrics.reduction_time(t, rate, period))
    figures['tF_orbits'] = float(metrics.rest_time(t, rate, period))
    figures['initial_rate_radps'] = float(rate[0])
    figures['final_rate_radps'] = float(rate[-1])
    detumbled = [p['start_s'] for p in figures['phases'] if p['name'] == 'rendezvous']
    figures['detumbled_s'] = detumbled[0] if detumbled else None
    return t, rate


def _design(run_dir, statuses, ts, xs, tt, xt, params, figures):
    """The reference guidance designed online, rebuilt from the recorded states at the design time."""
    designs = [s for s in statuses if s['kind'] == 'design']
    if not designs:
        figures['missing']['design'] = 'no online design was made (the rendezvous phase never began)'
        return None
    design = designs[0]
    figures['design_time_s'] = t_d = stamp_s(design)
    if str(design['fallback']) == 'True':
        figures['design_failure'] = design['message']
        figures['missing']['design'] = f'the online design failed: {design["message"]}'
        return None
    i, j = np.searchsorted(ts, t_d), np.searchsorted(tt, t_d)
    if i >= ts.size or j >= tt.size or ts[i] != t_d or tt[j] != t_d:
        figures['missing']['design'] = f'no recorded servicer and target state at the design time {t_d} s'
        return None
    _note('rebuilding the online reference design')
    from nmpc_guidance.figures import designer_from_params
    try:
        reference, summary = designer_from_params(run_dir)(xs[i], xt[j])
    except ValueError as exc:
        figures['missing']['design'] = f'the design could not be rebuilt: {exc}'
        return None
    figures['reference_delta_v_mps'] = float(reference.total_delta_v)
    figures['reference_t_final_s'] = float(reference.impulse_times[-1])
    figures['reference_arrival_s'] = t_d + float(reference.impulse_times[-1])
    figures['reference_design'] = summary
    return reference


def _relative(ts, xs, tt, xt):
    """(t, servicer - target (K, 6)) at the stamps both were recorded at."""
    common, i, j = np.intersect1d(ts, tt, assume_unique=True, return_indices=True)
    return common, xs[i] - xt[j]


def _burns(records):
    """(burn_start_s, duration_s, delta_v (3,)) of what the plant flew (applied burns, else commands)."""
    rows = records.get('/servicer/applied_burn') or records.get('/servicer/impulse_command') or []
    return [(stamp_s(r, 'burn_start'), float(r['burn_duration_s']), vectors([r], 'delta_v_eci_mps')[0])
            for r in sorted(rows, key=lambda r: stamp_s(r, 'burn_start'))]


def _arrival(statuses, burns, relative, reference, params, figures):
    matches = [s for s in statuses if s['kind'] == 'match']
    if not matches:
        figures['missing']['arrival'] = 'no velocity-matching impulse was decided'
        return
    match_decided = stamp_s(matches[0])
    # The matching burn: the first burn whose start is at or after its decision (the decision lead)
    index = next((k for k, b in enumerate(burns) if b[0] >= match_decided - 1e-9), None)
    if index is None:
        figures['missing']['arrival'] = 'the velocity-matching burn was not flown'
        return
    start, duration, _ = burns[index]
    arrival, burn_end = start + 0.5 * duration, start + duration
    figures['arrival_s'] = arrival
    dv = [float(np.linalg.norm(b[2])) for b in burns]
    figures['total_delta_v_mps'] = float(sum(dv[:index + 1]))
    figures['hold_delta_v_mps'] = float(sum(dv[index + 1:]))
    if reference is not None:
        figures['delta_v_overhead_mps'] = figures['total_delta_v_mps'] - figures['reference_delta_v_mps']
    t, rel = relative
    distance, speed = np.linalg.norm(rel[:, :3], axis=1), np.linalg.norm(rel[:, 3:], axis=1)
    after = np.nonzero(t >= burn_end - 1e-9)[0]
    figures['hold_radius_m'] = radius = float(params.get('hold.radius_m', DEFAULT_HOLD_RADIUS_M))
    if not after.size:
        figures['missing']['arrival'] = 'no recorded state after the matching burn'
        return
    figures['final_distance_m'] = float(distance[after[0]])
    figures['final_relative_speed_mps'] = float(speed[after[0]])
    figures['hold_max_distance_m'] = float(distance[after].max())
    figures['hold_s'] = float(t[-1] - t[after[0]])
    figures['hold_within_radius'] = bool(figures['hold_max_distance_m'] <= radius)


# --- plots --------------------------------------------------------------------------------------------
def _mark_phases(ax, phases):
    for p in phases[1:]:
        ax.axvline(p['start_s'], color='k', lw=0.7, ls='--')
        ax.annotate(p['name'], (p['start_s'], 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                    va='top', ha='right', fontsize=8)


def _plots(run_dir, figures, rate_t, rate, relative, orbits, reference, records, burns) -> list[str]:
    """Write the plots; returns their file names."""
    plt = pyplot()
    written = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(run_dir / name, dpi=110)
        plt.close(fig)
        written.append(name)

    if rate.size:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.semilogy(rate_t, np.maximum(rate, 1e-9))
        ax.set_xlabel('t [s]')
        ax.set_ylabel('|omega| [rad/s]')
        ax.grid(True, which='both', alpha=0.3)
        _mark_phases(ax, figures['phases'])
        save(fig, 'mission_rate.png')
    t, rel = relative
    if t.size:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.semilogy(t, np.maximum(np.linalg.norm(rel[:, :3], axis=1), 1e-3))
        ax.axhline(figures.get('hold_radius_m', DEFAULT_HOLD_RADIUS_M), color='r', lw=0.7, label='hold radius')
        ax.set_xlabel('t [s]')
        ax.set_ylabel('distance to the target [m]')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(loc='lower left')
        _mark_phases(ax, figures['phases'])
        save(fig, 'mission_distance.png')
    if orbits[0].size and orbits[2].size and figures.get('design_time_s') is not None:
        _plot_transfer(plt, save, figures, orbits, reference)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5))
    commands = sorted(records.get('/attitude/dipole_command', []), key=stamp_s)
    if commands:
        t_m = np.array([stamp_s(r) for r in commands])
        axes[0].plot(t_m, vectors(commands, 'dipole_body_am2'), lw=0.5)
        axes[0].set_xlim(0, figures.get('design_time_s') or t_m[-1])
    axes[0].set_ylabel('dipole, body [A m^2]')
    if burns:
        axes[1].stem([b[0] for b in burns], [np.linalg.norm(b[2]) for b in burns])
        axes[1].set_yscale('log')
    axes[1].set_ylabel('|Delta v| per burn [m/s]')
    axes[1].set_xlabel('t [s]')
    save(fig, 'mission_commands.png')
    return written


def _plot_transfer(plt, save, figures, orbits, reference) -> None:
    """The transfer from the design to the end of the run: in the target's orbit plane and in 3-D."""
    ts, xs, tt, xt = orbits
    t_d = figures['design_time_s']
    t, s, g = ts[ts >= t_d], xs[ts >= t_d], xt[tt >= t_d]
    if not (t.size and g.size):
        return
    r0, v0 = g[0, :3], g[0, 3:]
    e1 = r0 / np.linalg.norm(r0)
    e3 = np.cross(r0, v0) / np.linalg.norm(np.cross(r0, v0))
    e2 = np.cross(e3, e1)
    basis = np.stack([e1, e2, e3])
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(*(s[:, :3] @ basis[:2].T / 1e3).T, label='servicer (flown)')
    ax.plot(*(g[:, :3] @ basis[:2].T / 1e3).T, label='target', alpha=0.6)
    if reference is not None:
        xd = reference.state(np.clip(t - t_d, 0.0, None))
        ax.plot(*(xd[:, :3] @ basis[:2].T / 1e3).T, '--', label='reference X_d', alpha=0.8)
    ax.set_aspect('equal')
    ax.set_xlabel("target's orbit plane, x (target at the design) [km]")
    ax.set_ylabel('y [km]')
    ax.legend()
    save(fig, 'mission_transfer_plane.png')
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection='3d')
    ax.plot(*(s[:, :3] / 1e3).T, label='servicer')
    ax.plot(*(g[:, :3] / 1e3).T, label='target', alpha=0.6)
    ax.set_xlabel('x ECI [km]')
    ax.set_ylabel('y ECI [km]')
    ax.set_zlabel('z ECI [km]')
    ax.legend()
    save(fig, 'mission_transfer_3d.png')
