"""Run health (gnc_sim.health) and command authority (gnc_sim.authority), docs/trust.md.

Without ROS: the counts' summary line and their round trip through DiagnosticStatus values, the
run status (ok / ok_with_warnings / failed) and the end-of-run lines, the commander parameter's
validation, and the campaign treating ok_with_warnings as a finished run.

Real processes: a short detumbling run and a short orbit coast, each clean (status ok, every
node's counts in results.json, nothing warned) and again with a second publisher ("intruder",
tests/support/intruder.py) on /attitude/dipole_command and /servicer/impulse_command, sending
commands other than the commander's (absurd values, a bad frame_id every other one): the
recorded plant states are byte-identical to the clean run, and results.json counts the
rejections as wrong_sender from 'intruder' with status ok_with_warnings. With the plant open
to any sender, the intruder's commands in a wrong frame are still refused (wrong_frame).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gnc_sim import health
from gnc_sim.orchestrator import results as results_mod
from gnc_sim.orchestrator.supervise import Outcome

REPO = Path(__file__).resolve().parent.parent
INTRUDER = Path(__file__).resolve().parent / 'support' / 'intruder.py'
ACK_INTRUDER = Path(__file__).resolve().parent / 'support' / 'ack_intruder.py'


# --- no ROS ---------------------------------------------------------------------------------------

def test_summary_line_names_warnings_and_keeps_information_apart():
    assert health.summary_line({'nan': 0, 'commands': 3}, {}) == 'ok (commands 3)'
    assert health.summary_line({'nan': 2, 'wrong_sender': 1, 'commands': 3},
                               {'nan': 2, 'wrong_sender': 1}) == \
        '3 warnings: nan 2, wrong_sender 1 (commands 3)'


def test_status_values_round_trip_to_the_results_entry():
    values = [('commands', '300'), ('nan', '0'), ('saturated', '12'), ('wrong_sender', '4'),
              ('wrong_sender from intruder', '4'), ('warnings', 'wrong_sender')]
    entry = health.from_status_values(1, values)
    assert entry == {'level': 'warn', 'counts': {'commands': 300, 'nan': 0, 'saturated': 12, 'wrong_sender': 4},
                     'warnings': {'wrong_sender': 4}, 'senders': {'wrong_sender': {'intruder': 4}}}
    clean = health.from_status_values(0, [('saturated', '12'), ('warnings', '')])
    assert clean['level'] == 'ok' and clean['warnings'] == {}


def test_run_status_and_summary_lines():
    warned = {'attitude_plant': health.from_status_values(
        1, [('wrong_sender', '4'), ('wrong_sender from intruder', '4'), ('warnings', 'wrong_sender')])}
    clean = {'detumble_ctrl': health.from_status_values(0, [('saturated', '7'), ('warnings', '')])}
    assert results_mod.status(Outcome.success(), clean) == 'ok'
    assert results_mod.status(Outcome.success(), {**clean, **warned}) == 'ok_with_warnings'
    assert results_mod.status(Outcome(False, 'x', 'why', 'node_exit'), warned) == 'failed'
    document = {'status': 'ok_with_warnings', 'ticks': 3, 'sim_time_s': 0.4, 'wall_time_s': 1.0,
                'summary': {}, 'health': {**clean, **warned}}
    assert results_mod.summary(document).splitlines() == [
        'run ok with warnings: 3 ticks, sim 0.400 s in 1.00 s wall',
        '  warning: attitude_plant: wrong_sender 4 (from intruder 4)']


def test_commander_parameter_is_validated():
    from gnc_sim.authority import check_commander
    from gnc_sim.lockstep import ParameterError
    assert check_commander('command_sender', 'detumble_ctrl') == 'detumble_ctrl'
    assert check_commander('command_sender', '/ns/guidance') == '/ns/guidance'
    assert check_commander('command_sender', '*') == '*'
    for bad in ('', 'two words', 3, 'ns/', '9lives'):
        with pytest.raises(ParameterError, match="parameter 'command_sender'"):
            check_commander('command_sender', bad)


def test_campaign_counts_ok_with_warnings_as_finished():
    from gnc_sim.campaign import report, task
    from gnc_sim.campaign.plan import RunSpec
    results = {'status': 'ok_with_warnings', 'exit_code': 0, 'figures': {'x': 1.0}, 'summary': {'x': 1.0},
               'health': {'attitude_plant': {'warnings': {'nan': 2}}}}
    assert task.failure_reason(results, 0, '', False, None) is None
    rec = task.record(RunSpec(1, (), '1'), results, None, 0, 1.0)
    assert rec['status'] == 'ok_with_warnings' and rec['health_warnings'] == {'attitude_plant': {'nan': 2}}
    clean = task.record(RunSpec(2, (), '2'), {**results, 'status': 'ok', 'health': {}}, None, 0, 1.0)
    document = report.build({'scenario': 's', 'planned': 2}, [rec, clean])
    assert document['counts']['ok'] == 2 and document['counts']['ok_with_warnings'] == 1
    assert document['summary']['all']['figures']['x']['count'] == 2
    text = report.markdown(document)
    assert '2 ok (1 of them with warnings)' in text and '| 1 | attitude_plant: nan 2 |' in text


# --- real processes -------------------------------------------------------------------------------

def _detumble_scenario(folder: Path) -> Path:
    """detumble-b recording the plant's states only (the dipole-command topic also carries the
    intruder's messages, which a recorder takes like any other)."""
    text = (REPO / 'scenarios' / 'detumble-b.yaml').read_text()
    text = text.replace('record: [/attitude/state, /attitude/dipole_command]', 'record: [/attitude/state]')
    text = text.replace('  figures: detumble_ctrl.figures:compute\n', '')
    path = folder / 'detumble-short.yaml'
    path.write_text(text)
    return path


CASES = {
    'detumble': dict(scenario=None, overrides=['sim_clock.end_s=30.0'], plant='attitude_plant',
                     csv='attitude__state.csv', topic='/attitude/state'),
    'orbit': dict(scenario='orbit-coast', overrides=['sim_clock.end_s=300.0'], plant='orbit_plant',
                  csv='servicer__orbit_state.csv', topic='/servicer/orbit_state'),
}


def _command(scenario, out: Path, overrides, *extra) -> list[str]:
    args = [a for o in overrides for a in ('--set', o)]
    return [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(scenario), '--out', str(out),
            '--no-progress', *args, *extra]


def _run_with_intruder(scenario, out: Path, overrides, env, timeout=300,
                       intruder=(str(INTRUDER),)) -> tuple[subprocess.CompletedProcess, str]:
    """The run started paused; the intruder (a script and its arguments) joins its domain and
    resumes the clock once its publishers are matched; it is stopped when the run ends."""
    run = subprocess.Popen(_command(scenario, out, overrides, '--paused'), env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    script, intruder = intruder, None
    try:
        domain = None
        deadline = time.monotonic() + 120
        lines = []
        while time.monotonic() < deadline:
            line = run.stderr.readline()
            if not line:
                break
            lines.append(line)
            if 'ROS domain' in line and domain is None:
                domain = line.split('ROS domain ')[1].split()[0]
            if 'clock paused' in line:
                break
        assert domain is not None, ''.join(lines)
        intruder_env = dict(env, ROS_DOMAIN_ID=domain, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        intruder = subprocess.Popen([sys.executable, *script], env=intruder_env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
        stdout, stderr = run.communicate(timeout=timeout)
        proc = subprocess.CompletedProcess(run.args, run.returncode, stdout, ''.join(lines) + stderr)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
        said = ''
        if intruder is not None:
            intruder.send_signal(signal.SIGINT)
            try:
                said, _ = intruder.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                intruder.kill()
                said, _ = intruder.communicate()
    return proc, said


@pytest.fixture(scope='module')
def runs(tmp_path_factory, ros_domain_factory):
    base = tmp_path_factory.mktemp('health')
    out = {}
    for case, spec in CASES.items():
        scenario = spec['scenario'] or _detumble_scenario(base)
        with ros_domain_factory() as lease:
            clean = subprocess.run(_command(scenario, base / f'{case}-clean', spec['overrides']), env=lease.env(),
                                   capture_output=True, text=True, timeout=300)
        assert clean.returncode == 0, clean.stderr[-3000:]
        with ros_domain_factory() as lease:
            injected, said = _run_with_intruder(scenario, base / f'{case}-injected', spec['overrides'], lease.env())
        assert injected.returncode == 0, (injected.stderr[-3000:], said)
        out[case] = (base / f'{case}-clean', clean, base / f'{case}-injected', injected, said)
    with ros_domain_factory() as lease:   # the detumbling run again, every node in one process
        spec = CASES['detumble']
        again = subprocess.run(_command(_detumble_scenario(base), base / 'detumble-in-process', spec['overrides'],
                                        '--in-process'), env=lease.env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-3000:]
    out['in-process'] = base / 'detumble-in-process'
    return out


def _results(folder: Path) -> dict:
    return json.loads((folder / 'results.json').read_text())


def _diagnostics(folder: Path) -> list[tuple]:
    """The bag's /diagnostics as (log time, node, level, message, values), sorted. (Compared
    decoded: the CDR of one message may end with alignment padding as processes and not
    in-process, as for any message whose length is not a multiple of 4.)"""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    found = []
    for log_ns, data in _bag_messages(folder, health.DIAGNOSTICS_TOPIC):
        for status in deserialize_message(data, DiagnosticArray).status:
            found.append((log_ns, status.name, ord(status.level), status.message,
                          tuple((kv.key, kv.value) for kv in status.values)))
    return sorted(found)


def _bag_messages(folder: Path, topic: str) -> list[tuple[int, bytes]]:
    from mcap.reader import make_reader
    with open(folder / 'bag' / 'bag_0.mcap', 'rb') as handle:
        return sorted((m.log_time, bytes(m.data)) for _, c, m in make_reader(handle).iter_messages(topics=[topic]))


@pytest.mark.ros
@pytest.mark.timeout(900)
def test_diagnostics_are_deterministic_and_the_same_in_process(runs):
    """/diagnostics in the reproducible bag: the same messages (final counts of each node, the
    clock's too, nothing while a clean run ticks) for the run as processes and in-process;
    results.json's health alike."""
    clean_dir, in_process = runs['detumble'][0], runs['in-process']
    diagnostics = _diagnostics(clean_dir)
    assert len(diagnostics) == 3 and diagnostics == _diagnostics(in_process)
    assert {d[0] for d in diagnostics} == {int(_results(clean_dir)['sim_time_s'] * 1e9)}
    assert [d[1:4] for d in diagnostics] == [('attitude_plant', 0, 'ok'),
                                             ('detumble_ctrl', 0, 'ok (commands 151, saturated 151)'),
                                             ('sim_clock', 0, 'ok')]
    assert _results(in_process)['health'] == _results(clean_dir)['health']
    assert _results(in_process)['status'] == 'ok'
    spec = CASES['detumble']
    assert (in_process / spec['csv']).read_bytes() == (clean_dir / spec['csv']).read_bytes()


@pytest.mark.ros
@pytest.mark.timeout(900)
@pytest.mark.parametrize('case', list(CASES))
def test_a_clean_run_is_ok_with_every_nodes_counts(runs, case):
    clean_dir, clean, _, _, _ = runs[case]
    results = _results(clean_dir)
    plant = CASES[case]['plant']
    assert results['status'] == 'ok', results.get('failure')
    assert plant in results['health'] and results['health'][plant]['level'] == 'ok'
    assert all(not entry['warnings'] for entry in results['health'].values())
    assert results['health'][plant]['counts']['wrong_sender'] == 0
    assert 'warning:' not in clean.stderr and 'run ok:' in clean.stderr
    log = (clean_dir / 'logs' / f'{plant}.log').read_text()
    assert f'configuration of {plant} (' in log and 'command_sender = ' in log
    assert 'health at end: ok' in log
    if case == 'detumble':   # informational counts are there, and not warnings
        ctrl = results['health']['detumble_ctrl']
        assert ctrl['counts']['commands'] == results['ticks'] and ctrl['level'] == 'ok'


@pytest.mark.ros
@pytest.mark.timeout(900)
@pytest.mark.parametrize('case', list(CASES))
def test_an_intruder_is_rejected_counted_named_and_changes_nothing(runs, case):
    clean_dir, _, injected_dir, injected, said = runs[case]
    spec = CASES[case]
    results = _results(injected_dir)
    sent = int(said.split('sent ')[1].split(' dipole' if case == 'detumble' else ' dipole, ')[0]) \
        if case == 'detumble' else int(said.split(', ')[1].split(' impulse')[0])
    assert sent > 10, said
    entry = results['health'][spec['plant']]
    assert results['status'] == 'ok_with_warnings' and results['exit_code'] == 0
    assert entry['level'] == 'warn' and entry['warnings'] == {'wrong_sender': sent}
    assert entry['senders'] == {'wrong_sender': {'intruder': sent}}
    assert f'warning: {spec["plant"]}: wrong_sender {sent} (from intruder {sent})' in injected.stderr
    log = (injected_dir / 'logs' / f"{spec['plant']}.log").read_text()
    assert "from 'intruder' rejected" in log
    # the run's numbers are the clean run's: the recorded states byte for byte, CSV and bag
    assert (injected_dir / spec['csv']).read_bytes() == (clean_dir / spec['csv']).read_bytes()
    assert _bag_messages(injected_dir, spec['topic']) == _bag_messages(clean_dir, spec['topic'])
    assert len(_bag_messages(clean_dir, spec['topic'])) == results['ticks']


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_a_command_in_a_wrong_frame_is_rejected_and_counted(tmp_path, ros_domain):
    """With the plant open to any sender (command_sender '*', as for commands by hand), the
    intruder's commands in frame 'not_a_frame!!' (every other one) are still refused: counted
    wrong_frame, logged with the frame, and the run is ok_with_warnings."""
    spec = CASES['detumble']
    proc, said = _run_with_intruder(_detumble_scenario(tmp_path), tmp_path / 'open',
                                    spec['overrides'] + ["attitude_plant.command_sender='*'"], ros_domain.env())
    assert proc.returncode == 0, (proc.stderr[-3000:], said)
    sent = int(said.split('sent ')[1].split(' dipole')[0])
    results = _results(tmp_path / 'open')
    entry = results['health']['attitude_plant']
    assert results['status'] == 'ok_with_warnings'
    # (a second sender's commands may also come after the plant moved on: stale)
    assert entry['warnings']['wrong_frame'] == sent // 2 and set(entry['warnings']) <= {'wrong_frame', 'stale'}
    assert entry['counts']['wrong_sender'] == 0
    log = (tmp_path / 'open' / 'logs' / 'attitude_plant.log').read_text()
    assert "header.frame_id 'not_a_frame!!', expected 'body'" in log


# --- the clock's acknowledgements and the demo graph (real processes) --------------------------------

# The demo graph, 101 ticks, the controller slowed (0.05 s before each ack): an intruder's ack for
# the controller always comes before the controller's own, the moment it would advance the clock.
DEMO = ['sim_clock.end_s=10.0', 'controller.fault_slowdown_s=0.05']
DEMO_CSVS = ('demo__attitude_state.csv', 'demo__dipole_command.csv')


def _sent(said: str, what: str) -> int:
    """'sent 91 acks, 91 parked' -> 91 for 'acks'."""
    words = said.split('sent ')[1].replace(',', '').split()
    return int(words[words.index(what) - 1])


@pytest.fixture(scope='module')
def demo_runs(tmp_path_factory, ros_domain_factory):
    """The demo graph clean, with an intruder acknowledging (and sending parked notes) as the
    controller up to t = 9 s (the clock has handled all of it before its last tick), and with the
    command intruder on /demo/dipole_command."""
    base = tmp_path_factory.mktemp('demo-health')
    out = {}
    with ros_domain_factory() as lease:
        clean = subprocess.run(_command('demo', base / 'clean', DEMO), env=lease.env(),
                               capture_output=True, text=True, timeout=300)
    assert clean.returncode == 0, clean.stderr[-3000:]
    out['clean'] = (base / 'clean', clean, '')
    for case, intruder in (('acks', (str(ACK_INTRUDER), 'controller', '9.0')), ('commands', (str(INTRUDER),))):
        with ros_domain_factory() as lease:
            proc, said = _run_with_intruder('demo', base / case, DEMO, lease.env(), intruder=intruder)
        assert proc.returncode == 0, (proc.stderr[-3000:], said)
        out[case] = (base / case, proc, said)
    return out


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_a_clean_demo_run_reports_every_nodes_health_the_clocks_too(demo_runs):
    folder, proc, _ = demo_runs['clean']
    results = _results(folder)
    assert results['status'] == 'ok' and 'warning:' not in proc.stderr
    assert set(results['health']) == {'sim_clock', 'plant', 'controller'}
    assert results['health']['sim_clock']['counts'] == {'wrong_sender': 0}
    assert results['health']['plant']['counts'] == {'wrong_frame': 0, 'wrong_sender': 0}
    assert results['health']['controller']['counts']['commands'] == results['ticks'] == 101
    assert all(entry['level'] == 'ok' for entry in results['health'].values())
    assert 'command_sender = ' in (folder / 'logs' / 'plant.log').read_text()


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_acks_in_the_name_of_a_slow_participant_are_rejected_counted_and_change_nothing(demo_runs):
    """Every ack and parked note the intruder sent as 'controller' is refused by the clock, counted
    (wrong_sender from 'intruder as controller') and logged; the run is ok_with_warnings and its
    recordings are the clean run's byte for byte."""
    clean_dir = demo_runs['clean'][0]
    folder, proc, said = demo_runs['acks']
    acks, parked = _sent(said, 'acks'), _sent(said, 'parked')
    assert acks >= 91 and parked == acks, said      # ticks 0 .. 9 s, and any repeats
    results = _results(folder)
    entry = results['health']['sim_clock']
    assert results['status'] == 'ok_with_warnings' and results['exit_code'] == 0
    assert entry['warnings'] == {'wrong_sender': acks + parked}
    assert entry['senders'] == {'wrong_sender': {'intruder as controller': acks + parked}}
    assert f'warning: sim_clock: wrong_sender {acks + parked} (from intruder as controller' in proc.stderr
    log = (folder / 'logs' / 'sim_clock.log').read_text()
    assert "acknowledgement on /clock/ack of tick t=0.000000000 s as participant 'controller' from " \
        "'intruder' rejected" in log
    assert "parked note on /clock/parked of tick t=0.000000000 s as participant 'controller'" in log
    for name in DEMO_CSVS:
        assert (folder / name).read_bytes() == (clean_dir / name).read_bytes(), name
    assert _bag_messages(folder, '/demo/attitude_state') == _bag_messages(clean_dir, '/demo/attitude_state')
    assert results['ticks'] == _results(clean_dir)['ticks'] == 101


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_an_intruder_on_the_demo_plants_commands_is_rejected_counted_and_changes_nothing(demo_runs):
    clean_dir = demo_runs['clean'][0]
    folder, proc, said = demo_runs['commands']
    sent = _sent(said, 'dipole')
    assert sent > 10, said
    results = _results(folder)
    entry = results['health']['plant']
    assert results['status'] == 'ok_with_warnings'
    assert entry['warnings'] == {'wrong_sender': sent}
    assert entry['senders'] == {'wrong_sender': {'intruder': sent}}
    assert f'warning: plant: wrong_sender {sent} (from intruder {sent})' in proc.stderr
    assert "from 'intruder' rejected: only 'controller' commands this plant" in \
        (folder / 'logs' / 'plant.log').read_text()
    # (the command CSV also holds the intruder's commands: a recorder records every message)
    name = 'demo__attitude_state.csv'
    assert (folder / name).read_bytes() == (clean_dir / name).read_bytes()
    assert _bag_messages(folder, '/demo/attitude_state') == _bag_messages(clean_dir, '/demo/attitude_state')


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_acks_in_the_name_of_a_stalled_participant_do_not_advance_the_clock(tmp_path, ros_domain):
    """The controller stops acknowledging at t = 3 s; an intruder goes on acknowledging as the
    controller (and saying it is parked on an input of each tick, which would excuse it). The clock
    takes none of it: the run fails at t = 3 s naming the controller, as without the intruder
    (taken, those acks would have carried the run to its end, ok)."""
    overrides = ['sim_clock.end_s=10.0', 'sim_clock.ack_timeout_s=2.0', 'controller.fault_stall_at_s=3.0']
    proc, said = _run_with_intruder('demo', tmp_path / 'stalled', overrides, ros_domain.env(),
                                    intruder=(str(ACK_INTRUDER), 'controller'))
    assert proc.returncode != 0, (proc.stderr[-3000:], said)
    assert _sent(said, 'acks') > 30, said
    results = _results(tmp_path / 'stalled')
    assert results['status'] == 'failed' and results['failure']['culprit'] == 'controller', results['failure']
    assert "participant 'controller' did not acknowledge tick t=3.000000000 s" in results['failure']['reason']
    assert results['sim_time_s'] == 3.0
    log = (tmp_path / 'stalled' / 'logs' / 'sim_clock.log').read_text()
    assert "as participant 'controller' from 'intruder' rejected" in log
