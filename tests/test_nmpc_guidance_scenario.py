"""The rendezvous scenario's graph (clock, orbit plant, guidance) through the orchestrator, shortened to
the first two impulses (1 s ticks replaced by 5 s, a short GA): as processes and in-process the
same commands and the same states, byte for byte; every command flown by the plant (none rejected),
its burn starting at the tick of the state it answers. The full run's figures are in the report
(``./gnc run rendezvous``: docs/rendezvous-results.md)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / 'scenarios' / 'rendezvous.yaml'


def short_scenario(tmp_path: Path) -> Path:
    document = yaml.safe_load(SCENARIO.read_text())
    document['sim_clock']['ros__parameters'].update(step_s=5.0, end_s=1700.0, ack_timeout_s=30.0)
    document['guidance']['ros__parameters']['ga'].update(horizon={'population': 10, 'generations': 10})
    path = tmp_path / 'rendezvous-short.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_processes_and_in_process_give_the_same_commands_and_states(tmp_path, ros_env):
    path = short_scenario(tmp_path)
    for label, extra in {'processes': [], 'in-process': ['--in-process']}.items():
        proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path), '--out',
                               str(tmp_path / label), '--no-progress'] + extra,
                              env=ros_env, capture_output=True, text=True, timeout=150)
        assert proc.returncode == 0, (label, proc.stderr[-3000:])
    results = json.loads((tmp_path / 'processes' / 'results.json').read_text())
    assert results['status'] == 'ok' and results['ticks'] == 341
    figures = results['figures']
    assert not figures['completed'] and figures['process_model'] == 'paper'
    assert [h['horizon'] for h in figures['horizons']] == [1, 2]
    assert [h['burn_start_s'] for h in figures['horizons']] == [45.0, 1585.0]
    assert not any(h['fallback'] for h in figures['horizons'])
    for csv in ('servicer__impulse_command.csv', 'servicer__orbit_state.csv', 'target__orbit_state.csv'):
        assert (tmp_path / 'in-process' / csv).read_bytes() == (tmp_path / 'processes' / csv).read_bytes(), csv
    plant_log = (tmp_path / 'processes' / 'logs' / 'orbit_plant.log').read_text()
    assert plant_log.count('burn scheduled for servicer') == 2 and 'rejected' not in plant_log


def test_seed_study_reports_median_and_worst(tmp_path, ros_env):
    """``python -m nmpc_guidance.seeds``: one run per seed; median and worst of the final distance.
    The short scenario commands 2 of 5 impulses, so no final distance: every seed counts as failed
    and the study says so (exit 1); the full scenario's study is in the report."""
    path = short_scenario(tmp_path)
    proc = subprocess.run([sys.executable, '-m', 'nmpc_guidance.seeds', str(path), '--seeds', '1', '--first-seed', '4',
                           '--out', str(tmp_path / 'study'), '--in-process', '--set', 'guidance.process_model=first_order'],
                          env=ros_env, capture_output=True, text=True, timeout=150)
    summary = json.loads((tmp_path / 'study' / 'seeds.json').read_text())
    assert proc.returncode == 1 and summary['failed_seeds'] == [4] and summary['seeds'] == [4]
    assert summary['overrides'] == ['guidance.process_model=first_order']
    results = json.loads((tmp_path / 'study' / 'runs' / '4' / 'results.json').read_text())
    assert results['status'] == 'ok' and results['seed'] == 4
    assert results['figures']['process_model'] == 'first_order'     # the override reached the node (scenario: paper)


def test_seed_summary_statistics(tmp_path, monkeypatch):
    from nmpc_guidance import seeds

    class Done:
        returncode, stderr = 0, ''

    def fake_run(command, **_):
        seed = int(command[command.index('--seed') + 1])
        run_dir = Path(command[command.index('--out') + 1])
        run_dir.mkdir(parents=True)
        figures = dict(final_distance_m=100.0 * seed, final_relative_speed_mps=0.01, total_delta_v_mps=800.0 + seed,
                       reference_delta_v_mps=738.0, delta_v_overhead_mps=62.0 + seed, t_final_s=8800.0,
                       process_model='first_order')
        (run_dir / 'wall').mkdir()
        (run_dir / 'wall' / 'guidance__timing.csv').write_text(
            'horizon,kind,wall_time_s\n0,design,3.0\n1,tracking,0.2\n4,final,0.9\n5,match,0.001\n')
        (run_dir / 'results.json').write_text(json.dumps({'status': 'ok', 'figures': figures, 'wall_time_s': 1.0}))
        return Done()

    monkeypatch.setattr(seeds.subprocess, 'run', fake_run)
    summary = seeds.study('rendezvous', [1, 2, 3, 7], tmp_path / 'study')
    assert summary['median_final_distance_m'] == 250.0 and summary['worst_final_distance_m'] == 700.0
    assert summary['median_delta_v_overhead_mps'] == 64.5 and summary['runs'][0]['max_solve_time_s'] == 0.9
    assert json.loads((tmp_path / 'study' / 'seeds.json').read_text())['failed_seeds'] == []
