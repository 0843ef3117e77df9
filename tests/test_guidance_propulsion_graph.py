"""Guidance plans within its onboard model of the servicer's propulsion, through real processes.

The rendezvous graph (sim clock, orbit plant, guidance as processes; ``./gnc run``'s orchestrator),
shortened to the first impulse (5 s ticks, decision at 45 s), with a weak servicer: 500 N, so that a
30 s burn flies at most 500 / 354 x 30 = 42.37 m/s (F = m a), below the reference's first impulse
(69.3 m/s) and far below u_max * burn = 1,200 m/s.

- Onboard model = the spacecraft (both from one value): guidance commands 42.37 m/s, says so in its
  status, and the plant flies it (its applied burn; nothing rejected): the run is ``ok``.
- Guidance believing the default 10 kN (the old behaviour: a bound the spacecraft cannot fly):
  ``check`` passes it with a warning, the plant refuses the burn naming its thrust, and the run is
  ``ok_with_warnings`` with the onboard-model warning in results.json.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / 'scenarios' / 'rendezvous.yaml'
WEAK_N = 500.0
MOST_MPS = WEAK_N / 354.0 * 30.0          # 42.3729 m/s


def short_scenario(tmp_path: Path) -> Path:
    document = yaml.safe_load(SCENARIO.read_text())
    document['sim_clock']['ros__parameters'].update(step_s=5.0, end_s=60.0, ack_timeout_s=30.0)
    document['guidance']['ros__parameters']['ga'].update(horizon={'population': 6, 'generations': 3})
    document['scenario']['record'].append({'topic': '/servicer/applied_burn', 'type': 'gnc_msgs/msg/ImpulseCommand'})
    document['scenario'].pop('figures')
    path = tmp_path / 'rendezvous-first-impulse.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def run(path: Path, out: Path, env, *sets: str) -> dict:
    args = [a for s in sets for a in ('--set', s)]
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path), '--out', str(out),
                           '--no-progress', *args], env=env, capture_output=True, text=True, timeout=150)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((out / 'results.json').read_text())


def rows(path: Path) -> list[dict]:
    with path.open(newline='') as handle:
        return list(csv.DictReader(handle))


def _norm(row: dict, prefix: str) -> float:
    return sum(float(row[f'{prefix}.{c}']) ** 2 for c in 'xyz') ** 0.5


def test_guidance_commands_what_the_weak_servicer_flies_and_a_wrong_model_is_refused(tmp_path, ros_env):
    path = short_scenario(tmp_path)
    results = run(path, tmp_path / 'same', ros_env, f'orbit_plant.servicer.thrust_n={WEAK_N}',
                  f'guidance.propulsion.thrust_n={WEAK_N}')
    assert results['status'] == 'ok', results
    assert not any('onboard model' in w for w in results['warnings']), results['warnings']
    commands = rows(tmp_path / 'same' / 'servicer__impulse_command.csv')
    applied = rows(tmp_path / 'same' / 'servicer__applied_burn.csv')
    assert len(commands) == 1 and len(applied) == 1
    dv = _norm(commands[0], 'delta_v_eci_mps')
    assert abs(dv - MOST_MPS) < 1e-9 * MOST_MPS, dv             # held to the thrust bound (round-off)
    assert abs(_norm(applied[0], 'delta_v_eci_mps') - dv) < 1e-9 * dv   # flown as commanded
    status = rows(tmp_path / 'same' / 'guidance__status.csv')[0]
    assert 'held to the bound 42.3729 m/s' in status['message'], status['message']
    guidance = results['health']['guidance']
    assert guidance['counts']['bounded'] == 1 and 'bounded' not in guidance['warnings'], guidance
    assert 'rejected' not in (tmp_path / 'same' / 'logs' / 'orbit_plant.log').read_text()

    results = run(path, tmp_path / 'believes', ros_env, f'orbit_plant.servicer.thrust_n={WEAK_N}')
    assert results['status'] == 'ok_with_warnings', results
    assert any("guidance's onboard model propulsion/servicer differs from orbit_plant's: thrust_n 10000.0 against "
               "500.0" in w for w in results['warnings']), results['warnings']
    assert results['health']['orbit_plant']['warnings'] == {'rejected': 1}, results['health']
    commands = rows(tmp_path / 'believes' / 'servicer__impulse_command.csv')
    assert len(commands) == 1 and _norm(commands[0], 'delta_v_eci_mps') > MOST_MPS * 1.2
    assert not (tmp_path / 'believes' / 'servicer__applied_burn.csv').exists() or \
        rows(tmp_path / 'believes' / 'servicer__applied_burn.csv') == []
    log = (tmp_path / 'believes' / 'logs' / 'orbit_plant.log').read_text()
    assert "rejected, no thrust: thrust" in log and "servicer.thrust_n = 500 N" in log, log[-2000:]
