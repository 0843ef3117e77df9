"""The mission (scenarios/mission.yaml) through the orchestrator, real processes over DDS, shortened:
1 s ticks and a 1 s control period (5 s once the rendezvous begins), a gentler tumble (|omega0| = 0.039 rad/s) and a release phase with
a rendezvous inside 5,000 s (the target 60 deg further back), so the whole story (detumble, online
design, five NMPC impulses, the hold) fits in 6,000 s of sim time. The full mission's figures are in
docs/mission-results.md (``./gnc run``).

Checks: the phases in order with their reasons, guidance silent before the design, the figures'
story (arrival inside the hold radius, the hold keeping it there), and the same run twice as
processes and once in-process giving byte-identical recordings and identical figures. A release
from which no design exists ends the run clearly, naming guidance and why, with the record kept.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

# Three missions of ~1 minute each on an idle machine (a few on a loaded one) in the module's fixture.
pytestmark = [pytest.mark.ros, pytest.mark.heavy, pytest.mark.timeout(1500)]

QUICK = ['sim_clock.step_s=1.0', 'sim_clock.end_s=6000.0', 'attitude_plant.control_period_s=1.0',
         'detumble_ctrl.control_period_s=1.0', 'attitude_plant.initial_rate_radps=[0.02,-0.03,-0.015]',
         'mission_manager.rate_threshold_radps=0.005', 'mission_manager.dwell_s=60.0',
         'orbit_plant.target.true_anomaly_deg=-60.0', 'guidance.reference.max_transfer_time_s=5000.0',
         'attitude_plant.control_period_after_detumble_s=5.0', 'detumble_ctrl.control_period_after_detumble_s=5.0']
NS = 1_000_000_000


def run_mission(out: Path, env, *extra, overrides=QUICK, timeout=400):
    args = [a for o in overrides for a in ('--set', o)]
    return subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'mission', '--out', str(out),
                           '--no-progress'] + args + list(extra), env=env, capture_output=True, text=True,
                          timeout=timeout)


def recorded_files(run_dir: Path) -> dict[str, bytes]:
    """Every reproducible recording of a run (the CSVs; wall-clock ones under wall/ excluded)."""
    return {p.name: p.read_bytes() for p in sorted(run_dir.glob('*.csv'))}


@pytest.fixture(scope='module')
def runs(tmp_path_factory, ros_domain_factory):
    base = tmp_path_factory.mktemp('mission')
    out = {}
    for label, extra in (('first', ()), ('second', ()), ('in-process', ('--in-process',))):
        with ros_domain_factory() as lease:
            proc = run_mission(base / label, lease.env(), *extra)
        assert proc.returncode == 0, (label, proc.stderr[-4000:])
        out[label] = (base / label, proc)
    return out


def test_the_mission_detumbles_then_designs_flies_and_holds(runs):
    run_dir, proc = runs['first']
    results = json.loads((run_dir / 'results.json').read_text())
    figures = results['figures']
    assert results['status'] == 'ok' and figures['missing'] == {}
    names = [p['name'] for p in figures['phases']]
    assert names == ['detumble', 'rendezvous', 'hold']
    detumble, rendezvous, hold = figures['phases']
    assert detumble['start_s'] == 0.0 and 'released tumbling' in detumble['reason']
    assert 'detumbled: |omega| < 0.005 rad/s' in rendezvous['reason']
    assert 'arrived' in hold['reason']
    # guidance designs one tick (design_delay_s = 1 s) after the phase change, and fires nothing before
    assert figures['design_time_s'] == rendezvous['start_s'] + 1.0 == figures['detumbled_s'] + 1.0
    commands = (run_dir / 'servicer__impulse_command.csv').read_text().splitlines()[1:]
    first_stamp = min(int(c.split(',')[0]) for c in commands)
    assert first_stamp >= figures['design_time_s']
    # the detumble: |omega| from 0.039 rad/s to rest (t_F: < 1e-4 rad/s) before the design
    assert figures['initial_rate_radps'] == pytest.approx(0.0391, abs=1e-4)
    assert figures['tF_orbits'] * figures['orbit_period_s'] < figures['design_time_s'] + 3000.0
    # the flight: a 5-impulse reference, arrival near the reference's t_f, inside the hold radius
    assert 200.0 < figures['reference_delta_v_mps'] < 400.0
    assert abs(figures['arrival_s'] - figures['reference_arrival_s']) < 0.5 * figures['reference_t_final_s']
    assert figures['final_distance_m'] < figures['hold_radius_m'] == 100.0
    assert figures['hold_within_radius'] and figures['hold_max_distance_m'] <= 100.0
    assert figures['hold_s'] > 600.0 and 0.0 < figures['hold_delta_v_mps'] < 10.0
    # what the plant flew (applied burns) is what guidance commanded: 5 impulses + 2 mid-course + holds
    applied = (run_dir / 'servicer__applied_burn.csv').read_text().splitlines()[1:]
    assert len(applied) == len(commands) >= 8
    assert 0.0 < figures['delta_v_overhead_mps'] < 200.0
    # the attitude loop: a command every 1 s tick while detumbling, every 5 s from the first multiple
    # of 5 s after the phase change on (control_period_after_detumble_s; plant and controller agree)
    rows = (run_dir / 'attitude__dipole_command.csv').read_text().splitlines()[1:]
    stamps = [int(r.split(',')[0]) + int(r.split(',')[1]) / NS for r in rows]
    switch = (int(rendezvous['start_s']) // 5 + 1) * 5.0
    before = [t for t in stamps if t <= switch]
    assert before == [float(k) for k in range(int(switch) + 1)]
    assert [t for t in stamps if t > switch] == [switch + 5.0 * k for k in range(1, len(stamps) - len(before) + 1)]
    assert stamps[-1] > 5000.0
    # the end-of-run summary names the key figures
    assert 'final_distance_m = ' in proc.stderr and 'hold_within_radius = True' in proc.stderr
    assert 'figures: done in' not in proc.stderr          # --no-progress: no progress lines
    for plot in ('mission_rate.png', 'mission_distance.png', 'mission_transfer_plane.png', 'mission_transfer_3d.png',
                 'mission_commands.png'):
        assert (run_dir / plot).stat().st_size > 10_000, plot


def test_the_same_mission_gives_the_same_recordings_and_figures_every_time(runs):
    first, second, in_process = (runs[k][0] for k in ('first', 'second', 'in-process'))
    files = recorded_files(first)
    assert {'mission__phase.csv', 'attitude__state.csv', 'guidance__status.csv',
            'servicer__applied_burn.csv'} <= set(files)
    for other in (second, in_process):
        theirs = recorded_files(other)
        assert set(theirs) == set(files)
        for name, data in files.items():
            assert theirs[name] == data, (other.name, name)
        ours = json.loads((first / 'results.json').read_text())
        assert json.loads((other / 'results.json').read_text())['figures'] == ours['figures']
    # wall-clock costs are recorded apart
    assert (first / 'wall' / 'guidance__timing.csv').exists()


def test_a_release_with_no_rendezvous_fails_clearly_and_keeps_the_record(tmp_path, ros_env):
    overrides = [o for o in QUICK if not o.startswith('guidance.reference.max_transfer_time_s')]
    overrides += ['guidance.reference.max_transfer_time_s=2500.0']
    proc = run_mission(tmp_path / 'run', ros_env, overrides=overrides)
    assert proc.returncode == 1
    results = json.loads((tmp_path / 'run' / 'results.json').read_text())
    failure = results['failure']
    assert results['status'] == 'failed' and failure['culprit'] == 'guidance'
    assert 'exited with code 4' in failure['reason']
    assert any('mission failed: no reference from the states at t = ' in line for line in failure['log_tail'])
    figures = results['figures']
    assert 'no smooth 5-impulse reference with t_f <= 2500 s' in figures['design_failure']
    assert figures['design_time_s'] == figures['detumbled_s'] + 1.0
    assert (tmp_path / 'run' / 'attitude__state.csv').stat().st_size > 0
    assert (tmp_path / 'run' / 'servicer__impulse_command.csv').read_text().count('\n') <= 1   # nothing fired
