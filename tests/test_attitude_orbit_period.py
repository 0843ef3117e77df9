"""The attitude plant beside an orbit plant on a 1 s period (real processes, the orchestrator).

Case B (scenarios/detumble-b.yaml) for 300 s with the orbit from a J2 orbit plant instead of the
parameters: once with the orbit plant publishing at every 0.2 s tick (today's graph), once with
the orbit plant at ``lockstep_period_s`` 1.0 and the attitude plant at ``orbit_state_period_s``
1.0 (two-body prediction between the orbit states). The attitude states must agree.

Tolerance (derived in tests/test_orbit_prediction.py): the prediction misses J2 by <= 8 mm over
the <= 0.8 s between orbit states, i.e. field errors <= 2e-13 T and an orbit-frame rate error
<= 3e-9 rad/s that the quaternion integrates to <= 1.2e-9 rad per gap before the next orbit
state re-anchors it: <= 3.6e-7 over 300 gaps of one sign; the two orbit plants' RK4 steps (0.2 s
vs 1 s) differ by ~1e-8 m. The closed loop (rate feedback) damps; tolerance 4e-7 on every
quaternion component and rate [rad/s].
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from _attitude_graph import REPO, columns, recorded

pytestmark = pytest.mark.ros

END_S = 300.0
TOLERANCE = 4e-7


def scenario(tmp_path: Path, orbit_period_s: float) -> Path:
    """detumble-b.yaml shortened to END_S, with an orbit plant (servicer on case B's circular
    orbit, J2) as the attitude plant's orbit source at the given period (0 = every tick)."""
    document = yaml.safe_load((REPO / 'scenarios' / 'detumble-b.yaml').read_text())
    document['scenario']['nodes']['orbit_plant'] = {'package': 'orbit_plant',
                                                    'executable': 'orbit_plant'}
    document['scenario']['record'] = ['/attitude/state', '/servicer/orbit_state']
    clock = document['sim_clock']['ros__parameters']
    clock['end_s'] = END_S
    clock['participants'] = list(clock['participants']) + ['orbit_plant']
    document['orbit_plant'] = {'ros__parameters': {
        'spacecraft': ['servicer'], 'servicer.initial_state': 'elements', 'servicer.a_m': 7021.0e3,
        'servicer.e': 0.0, 'servicer.i_deg': 65.0, 'servicer.raan_deg': 0.0,
        'servicer.argp_deg': 0.0, 'servicer.true_anomaly_deg': 0.0,
        'lockstep_period_s': orbit_period_s}}
    document['attitude_plant']['ros__parameters'].update(
        orbit_source='orbit_state', orbit_state_period_s=orbit_period_s)
    path = tmp_path / f'orbit-period-{orbit_period_s}.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def run(tmp_path: Path, env, orbit_period_s: float) -> Path:
    out = tmp_path / f'run-{orbit_period_s}'
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run',
                           str(scenario(tmp_path, orbit_period_s)), '--out', str(out),
                           '--no-progress'], env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def attitude(out: Path) -> tuple[list[float], np.ndarray]:
    stamps, rows = recorded(out, '/attitude/state')
    q = np.array([[float(r[f'q_orbit_to_body.{a}']) for a in 'xyzw'] for r in rows])
    return stamps, np.hstack([q, columns(rows, 'angular_velocity_body_radps')])


def test_attitude_with_a_1s_orbit_plant_matches_the_every_tick_graph(tmp_path, ros_env):
    every = run(tmp_path, ros_env, 0.0)
    sparse = run(tmp_path, ros_env, 1.0)
    stamps, reference = attitude(every)
    stamps_sparse, states = attitude(sparse)
    ticks = round(END_S / 0.2) + 1
    assert stamps == stamps_sparse and len(stamps) == ticks
    orbit_every, _ = recorded(every, '/servicer/orbit_state')
    orbit_sparse, _ = recorded(sparse, '/servicer/orbit_state')
    assert len(orbit_every) == ticks                                 # every tick
    assert orbit_sparse == [float(k) for k in range(int(END_S) + 1)]  # the 1 s ticks only
    difference = np.max(np.abs(states - reference))
    print(f"largest difference {difference:.3e} (tolerance {TOLERANCE:.0e})")
    assert difference < TOLERANCE, difference
    assert difference > 0.0            # the prediction is really used (not the same inputs)
    rates = np.linalg.norm(reference[:, 4:], axis=1)
    assert rates[-1] < 0.97 * rates[0]  # and the controller is really detumbling (-6 % in 300 s)
