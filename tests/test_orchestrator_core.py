"""The orchestrator's ROS-free parts: how a run's end is decided, progress, results, stops."""

from __future__ import annotations

import io
import json
import math
import signal
import subprocess
import sys
import time

from gnc_sim.orchestrator import processes, supervise
from gnc_sim.orchestrator.progress import Progress, format_eta
from gnc_sim.orchestrator.results import json_safe, write
from gnc_sim.orchestrator.supervise import Observation, verdict


def observe(**kwargs) -> Observation:
    base = dict(now=100.0, clock='sim_clock', sim_time_s=3.2, last_progress=99.9)
    base.update(kwargs)
    return Observation(**base)


def test_a_healthy_run_goes_on_and_a_finished_one_is_ok():
    assert verdict(observe()) is None
    assert verdict(observe(status={'finished': True})).ok
    assert verdict(observe(clock_exit='code 0', clock_exit_code=0)).ok


def test_a_node_that_exits_early_is_the_culprit():
    outcome = verdict(observe(exits=[('controller', 'code 7'), ('plant', 'code 1')]))
    assert not outcome.ok and outcome.culprit == 'controller'
    assert outcome.reason == "node 'controller' exited with code 7 at sim time 3.200 s"
    assert supervise.exit_code(outcome) == 1


def test_a_node_exit_reason_line_is_appended_to_the_failure_reason():
    """A node that logs ``lockstep.exit_reason_line(code, why)`` before exiting has ``why`` in the
    run's reason; other codes' lines and other nodes' outcomes are left alone."""
    from gnc_sim.lockstep import exit_reason_line
    line = exit_reason_line(5, 'servicer hit the Earth at sim time 361.000 s: altitude 99.2 km')
    log = ['[INFO] [1.0] [orbit_plant]: truth model cowell',
           '[ERROR] [2.0] [orbit_plant]: ' + exit_reason_line(5, 'an older reason'),
           f'[ERROR] [3.0] [orbit_plant]: {line}',
           '[ERROR] [4.0] [orbit_plant]: ' + exit_reason_line(4, 'another code')]
    assert supervise.exit_reason(log, 5) == 'servicer hit the Earth at sim time 361.000 s: altitude 99.2 km'
    assert supervise.exit_reason(log, 7) is None
    outcome = verdict(Observation(now=0.0, clock='sim_clock', sim_time_s=361.0, exits=[('orbit_plant', 'code 5')]))
    explained = supervise.with_exit_reason(outcome, log, 5)
    assert explained.reason == ("node 'orbit_plant' exited with code 5 at sim time 361.000 s: servicer hit the "
                                'Earth at sim time 361.000 s: altitude 99.2 km')
    assert (explained.culprit, explained.kind, explained.log_node) == ('orbit_plant', supervise.NODE_EXIT, 'orbit_plant')
    assert supervise.with_exit_reason(outcome, log, 7) == outcome
    assert supervise.with_exit_reason(supervise.Outcome.success(), log, 5).ok


def test_the_clock_naming_a_participant_makes_it_the_culprit():
    status = {'error': "participant 'controller' did not acknowledge tick t=3.2 s within 2.0 s",
              'waiting_for': ['controller']}
    outcome = verdict(observe(status=status, clock_exit='code 3', clock_exit_code=3))
    assert (outcome.culprit, outcome.kind) == ('controller', supervise.ACK_TIMEOUT)
    assert 'did not acknowledge' in outcome.reason


def test_the_late_participant_is_the_culprit_not_those_parked_on_its_data():
    status = {'error': "participant 'plant' did not acknowledge tick t=3.2 s within 2.0 s; "
                       "'controller' (an input stamped t=3.2 s) waits for it, parked",
              'waiting_for': ['controller', 'plant'], 'late': ['plant']}
    outcome = verdict(observe(status=status, clock_exit='code 3', clock_exit_code=3))
    assert (outcome.culprit, outcome.kind, outcome.log_node) == \
        ('plant', supervise.ACK_TIMEOUT, 'plant')


def test_a_clock_timeout_without_its_status_waits_for_it_then_blames_the_clock():
    assert verdict(observe(clock_exit='code 3', clock_exit_code=3,
                           status_grace_over=False)) is None
    outcome = verdict(observe(clock_exit='code 3', clock_exit_code=3))
    assert outcome.culprit == 'sim_clock' and outcome.kind == supervise.ACK_TIMEOUT


def test_interrupt_wins_and_gives_the_shell_exit_code():
    outcome = verdict(observe(interrupted='SIGINT', exits=[('plant', 'code 1')]))
    assert outcome.culprit == 'SIGINT' and supervise.exit_code(outcome) == 130


def test_no_progress_is_a_stall_unless_paused():
    stalled = observe(now=120.0, last_progress=100.0, stall_timeout_s=15.0,
                      status={'waiting_for': ['plant']}, status_age_s=0.3)
    outcome = verdict(stalled)
    assert outcome.kind == supervise.STALL and outcome.culprit == 'plant'
    stalled.status_age_s = 20.0      # the clock's own status is stale: the clock is stuck
    outcome = verdict(stalled)
    assert outcome.culprit == 'sim_clock' and 'sent no status for 20.0 s' in outcome.reason
    stalled.status = {'paused': True}
    assert verdict(stalled) is None


def test_progress_lines_on_a_pipe_and_on_a_terminal():
    pipe = io.StringIO()
    progress = Progress(end_s=10.0, stream=pipe, tty=False)
    progress.update(1.0, 11, now=0.0)
    progress.update(2.0, 21, now=1.0)
    progress.finish()
    lines = pipe.getvalue().splitlines()
    assert lines[0].startswith('sim 1.000 / 10.000 s  11 ticks')
    assert lines[-1] == 'sim 2.000 / 10.000 s  21 ticks  10 ticks/s  ETA 8 s'
    tty = io.StringIO()
    progress = Progress(end_s=10.0, stream=tty, tty=True)
    progress.update(1.0, 11, now=0.0)
    progress.finish()
    assert tty.getvalue().startswith('\r') and tty.getvalue().endswith('\n')
    assert format_eta(125) == 'ETA 2 m 05 s' and format_eta(None) == 'ETA ?'


def test_results_json_is_strict_json(tmp_path):
    write(tmp_path / 'results.json', {'a': math.nan, 'b': (1, math.inf), 'c': 2.5})
    back = json.loads((tmp_path / 'results.json').read_text())
    assert back == {'a': None, 'b': [1, None], 'c': 2.5}
    assert json_safe({'x': float('-inf')}) == {'x': None}


def test_stop_all_escalates_to_sigkill_and_leaves_nothing(tmp_path):
    stubborn = 'import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); ' \
               'signal.signal(signal.SIGTERM, signal.SIG_IGN); print("up", flush=True); ' \
               'time.sleep(60)'
    popen = subprocess.Popen([sys.executable, '-c', stubborn], stdout=subprocess.PIPE,
                             start_new_session=True)
    try:
        assert popen.stdout.readline() == b'up\n'
        proc = processes.NodeProcess(name='stubborn', command=[], log_file=tmp_path / 'x.log',
                                     popen=popen, started_monotonic=time.monotonic())
        began = time.monotonic()
        processes.stop_all([proc], sigint_grace_s=0.3, sigterm_grace_s=0.3)
        assert popen.poll() == -signal.SIGKILL and time.monotonic() - began < 3.0
        assert processes.describe_exit(popen.returncode) == 'signal SIGKILL'
    finally:
        if popen.poll() is None:
            popen.kill()
        popen.wait()
