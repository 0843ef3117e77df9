"""The orbit plant node through real ROS: coast vs DOP853 through the orchestrator (processes and
in-process), a burn commanded over DDS, every bad command rejected while the node keeps running,
and the seeded disturbance through the node. Bad parameters: test_orbit_plant_params.py."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from _processes import NodeProcesses, executable
from _test_node import TestProcessNode
from gnc_core.guidance.table1 import example_states
from gnc_core.orbit import cowell
from gnc_core.orbit.constants import STANDARD
from orbit_plant import core
from orbit_plant.figures import states_from_rows

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
COAST = REPO / 'scenarios' / 'orbit-coast.yaml'
NS = 1_000_000_000
SERVICER, TARGET = example_states()



def coast_scenario(tmp_path: Path, end_s: float, step_s: float = 10.0, name: str = 'coast', **plant) -> Path:
    document = yaml.safe_load(COAST.read_text())
    document['sim_clock']['ros__parameters'].update(end_s=end_s, step_s=step_s)
    params = document['orbit_plant']['ros__parameters']
    for key, value in plant.items():
        if isinstance(value, dict):
            params.setdefault(key, {}).update(value)
        else:
            params[key] = value
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def orchestrate(args, env, timeout=120.0):
    return subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', *args],
                          env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def fast_env(tmp_path, ros_env, monkeypatch):
    """ros_env with the orchestrator's Fast DDS discovery profile (start-up ~1 s, not ~4 s), here too."""
    from gnc_sim.fastdds_profile import profile_xml
    from gnc_sim.orchestrator.rundir import PROFILES_ENV
    profile = tmp_path / 'fastdds.xml'
    profile.write_text(profile_xml(()))
    monkeypatch.setenv(PROFILES_ENV, str(profile))
    return dict(ros_env, **{PROFILES_ENV: str(profile)})


def recorded(run_dir: Path, name: str):
    from gnc_sim.orchestrator.recorder import read_csv
    return states_from_rows(read_csv(run_dir / f'{name}__orbit_state.csv'))


def test_coast_through_the_node_equals_dop853_and_in_process_gives_the_same_numbers(tmp_path, ros_env):
    path = coast_scenario(tmp_path, end_s=3000.0)
    for label, extra in {'processes': [], 'in-process': ['--in-process']}.items():
        proc = orchestrate([str(path), '--out', str(tmp_path / label)] + extra, ros_env)
        assert proc.returncode == 0, (label, proc.stderr[-3000:])
    results = json.loads((tmp_path / 'processes' / 'results.json').read_text())
    assert results['status'] == 'ok' and results['ticks'] == 301
    for name, rv0 in (('servicer', SERVICER), ('target', TARGET)):
        times, states = recorded(tmp_path / 'processes', name)
        assert len(times) == 301 and times[0] == 0.0 and times[-1] == 3000.0
        assert np.allclose(states[0], rv0, rtol=0, atol=1e-9)     # the parameters' initial state
        reference = core.coast_reference(rv0, times)
        assert np.linalg.norm(states[:, :3] - reference[:, :3], axis=-1).max() < 2e-3   # [m]
        assert results['figures'][name]['max_position_error_m'] < 2e-3
        csv = f'{name}__orbit_state.csv'
        assert (tmp_path / 'in-process' / csv).read_bytes() == (tmp_path / 'processes' / csv).read_bytes()
    rows = (tmp_path / 'processes' / 'servicer__orbit_state.csv').read_text().splitlines()
    assert ',eci,servicer,' in rows[1]
    assert (tmp_path / 'processes' / 'orbit_coast_errors.png').stat().st_size > 1000


def test_same_seed_same_numbers_different_seed_different_through_the_node(tmp_path, ros_env):
    path = coast_scenario(tmp_path, end_s=600.0, servicer={'disturbance_fraction_of_j2': 0.1},
                          target={'disturbance_fraction_of_j2': 0.1})
    # (two runs with one seed giving byte-identical CSVs: the coast test's processes vs in-process runs;
    # here the node equals the seeded core bit for bit, and the core is deterministic)
    for label, seed in (('a', 4), ('c', 5)):
        proc = orchestrate([str(path), '--out', str(tmp_path / label), '--seed', str(seed), '--in-process'],
                           ros_env)
        assert proc.returncode == 0, (label, proc.stderr[-3000:])
    _, a = recorded(tmp_path / 'a', 'servicer')
    _, c = recorded(tmp_path / 'c', 'servicer')
    assert np.linalg.norm(a[-1, :3] - c[-1, :3]) > 0.1       # [m] after 600 s
    expected = core.OrbitPlant(core.PlantConfig(
        (core.SpacecraftConfig('servicer', tuple(SERVICER), 0.1), core.SpacecraftConfig('target', tuple(TARGET), 0.1)),
        seed=4), 0)
    for k in range(1, 61):
        expected.step_to(k * 10 * NS)
    assert np.array_equal(a[-1], expected.state('servicer'))   # the node is the core, bit for bit
    again = core.OrbitPlant(expected.config, 0)
    for k in range(1, 61):
        again.step_to(k * 10 * NS)
    assert np.array_equal(again.states(), expected.states())


def test_the_paper_truth_model_through_the_node(tmp_path, ros_env):
    path = coast_scenario(tmp_path, end_s=600.0, truth_model='paper', servicer={'disturbance_fraction_of_j2': 0.1})
    proc = orchestrate([str(path), '--out', str(tmp_path / 'run'), '--seed', '2', '--in-process'], ros_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    times, states = recorded(tmp_path / 'run', 'servicer')
    assert np.allclose(states[0], SERVICER, rtol=0, atol=1e-6)
    expected = core.OrbitPlant(core.PlantConfig(
        (core.SpacecraftConfig('servicer', tuple(SERVICER), 0.1), core.SpacecraftConfig('target', tuple(TARGET))),
        truth_model='paper', seed=2), 0)
    for k in range(1, 61):
        expected.step_to(k * 10 * NS)
    assert np.array_equal(states[-1], expected.state('servicer'))
    figures = json.loads((tmp_path / 'run' / 'results.json').read_text())['figures']
    assert figures['truth_model'] == 'paper'
    assert 1.0 < figures['target']['max_position_error_m'] < 1000.0   # Appendix A vs Cowell over 600 s


class Commander(TestProcessNode):
    """This process's node: a lockstep participant that publishes impulse commands at given ticks."""

    def __init__(self, domain_id: int, plan: dict[int, list]):
        super().__init__(domain_id, 'commander')
        from gnc_msgs.msg import ClockStatus, ImpulseCommand, OrbitState

        from gnc_sim import lockstep
        self.lockstep = lockstep
        self.plan = plan
        self.states: dict[str, dict[int, np.ndarray]] = {'servicer': {}, 'target': {}}
        self.status = None
        self.applied: dict[str, list] = {'servicer': [], 'target': []}   # /<name>/applied_burn messages
        self.ImpulseCommand = ImpulseCommand
        self.pubs = {topic: self.node.create_publisher(ImpulseCommand, topic, lockstep.DATA_QOS)
                     for topic in ('/servicer/impulse_command', '/target/impulse_command')}
        for name in self.states:
            self.node.create_subscription(OrbitState, f'/{name}/orbit_state',
                                          lambda m, n=name: self._on_state(n, m), lockstep.DATA_QOS)
            self.node.create_subscription(ImpulseCommand, f'/{name}/applied_burn',
                                          lambda m, n=name: self.applied[n].append(m), lockstep.DATA_QOS)
        self.node.create_subscription(ClockStatus, '/clock/status', self._on_status, lockstep.STATUS_QOS)
        self.participant = lockstep.LockstepParticipant(self.node, self._on_tick)

    def _on_state(self, name, msg):
        p, v = msg.position_eci_m, msg.velocity_eci_mps
        assert msg.header.frame_id == 'eci' and msg.spacecraft == name
        self.states[name][self.lockstep.stamp_to_ns(msg.header.stamp)] = np.array([p.x, p.y, p.z, v.x, v.y, v.z])

    def _on_status(self, msg):
        self.status = msg

    def _stamp_ns(self, t_ns: int, spacecraft: str, stamp_s) -> int:
        """The command's stamp: the tick, a given time [s], or NEWEST_STATE: the newest state of the
        spacecraft this node has received (as guidance stamps: with the plant state it decided from,
        which the plant has always reached, whereas the tick may be ahead of it under load)."""
        if not stamp_s:
            return t_ns
        if stamp_s[0] == NEWEST_STATE:
            return max(self.states[spacecraft])
        return round(stamp_s[0] * NS)

    def _on_tick(self, t_ns: int) -> bool:
        from rclpy.duration import Duration
        used = set()
        for command in self.plan.get(t_ns, []):
            topic, spacecraft, frame, start_s, duration_s, dv, *stamp_s = command
            msg = self.ImpulseCommand(spacecraft=spacecraft, burn_duration_s=duration_s)
            msg.header.frame_id = frame
            self.lockstep.time_msg(self._stamp_ns(t_ns, spacecraft, stamp_s), msg.header.stamp)
            self.lockstep.time_msg(round(start_s * NS), msg.burn_start)
            msg.delta_v_eci_mps.x, msg.delta_v_eci_mps.y, msg.delta_v_eci_mps.z = dv
            self.pubs[topic].publish(msg)
            used.add(topic)
        for topic in used:      # in the plant's cache before this tick's ack (DDS orders nothing across writers)
            assert self.pubs[topic].wait_for_all_acked(Duration(seconds=10.0)), topic
        return True




GOOD_BURN = (93.7, 30.0, (40.0, -75.0, 30.0))        # start [s], duration [s], dv [m/s]: 3.0 m/s^2
S, T = '/servicer/impulse_command', '/target/impulse_command'
BAD_COMMANDS = {   # published at t = 0 unless said otherwise -> what the error says
    'nan': ((S, 'servicer', 'eci', 150.0, 30.0, (math.nan, 0.0, 0.0)), 'finite'),
    'inf': ((S, 'servicer', 'eci', 150.0, 30.0, (0.0, math.inf, 0.0)), 'finite'),
    'inf duration': ((S, 'servicer', 'eci', 150.0, math.inf, (1.0, 0.0, 0.0)), 'burn_duration_s must be finite'),
    'zero duration': ((S, 'servicer', 'eci', 150.0, 0.0, (1.0, 0.0, 0.0)), 'burn_duration_s must be > 0'),
    'negative duration': ((S, 'servicer', 'eci', 150.0, -30.0, (1.0, 0.0, 0.0)), 'burn_duration_s must be > 0'),
    'above the limit': ((S, 'servicer', 'eci', 150.0, 30.0, (300.0, 0.0, 0.0)), 'above the limit'),
    'unknown spacecraft': ((S, 'chaser', 'eci', 150.0, 30.0, (1.0, 0.0, 0.0)), "unknown spacecraft 'chaser'"),
    'wrong topic': ((T, 'servicer', 'eci', 150.0, 30.0, (1.0, 0.0, 0.0)), "a command for 'servicer' on"),
    'frame': ((S, 'servicer', 'lvlh', 150.0, 30.0, (1.0, 0.0, 0.0)), "frame_id must be 'eci'"),
    'overlap': ((S, 'servicer', 'eci', 100.0, 30.0, (1.0, 0.0, 0.0)), 'overlaps'),
    'future stamp': ((S, 'servicer', 'eci', 150.0, 30.0, (1.0, 0.0, 0.0), 5000.0), 'is after the newest state'),
}
NEWEST_STATE = 'newest state'
# published at t = 200 s, stamped with the newest servicer state the commander has: stamped with the
# tick, it was rejected as ahead of the plant's newest state instead whenever the commander's tick ran
# before the plant's (seen once under load 16)
PAST = ((S, 'servicer', 'eci', 150.0, 30.0, (1.0, 0.0, 0.0), NEWEST_STATE), 'in the past')


ACCELERATION_LIMIT = ('thrust_limit:=acceleration', 'max_acceleration_mps2:=5.0')


def fly(tmp_path, env, domain_id, step_s, plan, end_s=300.0, tag='run', plant_params=ACCELERATION_LIMIT):
    log_dir = tmp_path / tag
    log_dir.mkdir()
    commander = Commander(domain_id, plan)
    commands = {
        'orbit_plant': [executable('orbit_plant', 'orbit_plant'), '--ros-args', '-p', 'use_sim_time:=true',
                        '-p', 'command_sender:=commander']   # this test's node commands the plant
        + [a for p in plant_params for a in ('-p', p)],
        'sim_clock': [executable('gnc_sim', 'sim_clock'), '--ros-args', '-p', 'use_sim_time:=true',
                      '-p', 'mode:=lockstep', '-p', f'step_s:={step_s}', '-p', f'end_s:={end_s}',
                      '-p', 'participants:=[orbit_plant,commander]'],
    }
    try:
        with NodeProcesses(log_dir, env) as procs:
            for name, args in commands.items():
                procs.spawn(name, args)
                if name == 'orbit_plant':   # the plant's command subscriptions matched before the clock starts
                    commander.spin_until(
                        lambda: all(p.get_subscription_count() > 0 for p in commander.pubs.values()),
                        30.0, "the plant's command subscriptions")
            commander.spin_until(lambda: procs.code('sim_clock') is not None, 90.0, 'the clock to finish')
            assert procs.code('sim_clock') == 0, procs.log('sim_clock')
            ticks = round(end_s / step_s) + 1
            commander.spin_until(lambda: len(commander.states['servicer']) == ticks, 10.0, 'every state')
            assert procs.code('orbit_plant') is None, 'the plant keeps running'
            commander.spin_for(0.5)          # any applied burn still in flight (none expected)
            return commander.states, log_dir, commander.applied
    finally:
        commander.close()


def check_applied_burns(applied, burn) -> None:
    """The accepted command, and only it, on /servicer/applied_burn with the values the plant flies
    (core.Burn: duration rounded to ns, delta_v = acceleration x duration); the rejected ones (NaN,
    past burn_start, ... and the one on /target/impulse_command) are not published."""
    start, duration, dv = burn
    assert applied['target'] == [], 'a rejected command was published as applied'
    assert len(applied['servicer']) == 1, [m.burn_start for m in applied['servicer']]
    msg = applied['servicer'][0]
    expected = core.OrbitPlant(core.PlantConfig((core.SpacecraftConfig('servicer', tuple(SERVICER)),)),
                               0).check_command('servicer', round(start * NS), duration, dv)
    assert msg.header.frame_id == 'eci' and msg.spacecraft == 'servicer'
    # accepted at tick 0: the commander publishes before it acknowledges t = 0, so the plant has it
    # before the clock can send t = 10 s
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    assert msg.burn_start.sec * NS + msg.burn_start.nanosec == expected.start_ns
    assert msg.burn_duration_s == expected.duration_s
    flown = (msg.delta_v_eci_mps.x, msg.delta_v_eci_mps.y, msg.delta_v_eci_mps.z)
    assert flown == expected.flown_delta_v          # the plant's numbers, bit for bit
    assert np.allclose(flown, dv, rtol=1e-12, atol=0)


def test_a_commanded_burn_is_flown_whatever_the_tick_phase_and_every_bad_command_is_rejected(
        tmp_path, fast_env, ros_domain):
    good = (S, 'servicer', 'eci') + GOOD_BURN
    plan = {0: [good] + [command for command, _ in BAD_COMMANDS.values()], 200 * NS: [PAST[0]]}
    states, log_dir, applied = fly(tmp_path, fast_env, ros_domain.domain_id, 10.0, plan)
    log = (log_dir / 'orbit_plant.log').read_text()
    for label, (_, words) in list(BAD_COMMANDS.items()) + [('past', PAST)]:
        assert any('rejected, no thrust' in line and words in line for line in log.splitlines()), \
            f"{label}: no rejection saying {words!r}; the plant's rejections:\n" + '\n'.join(
                line for line in log.splitlines() if 'rejected' in line)
    assert log.count('rejected, no thrust') == len(BAD_COMMANDS) + 1
    assert log.count('burn scheduled for servicer') == 1
    check_applied_burns(applied, GOOD_BURN)
    # only the good burn was flown: the servicer equals DOP853 coast - burn arc - coast
    start, duration, dv = GOOD_BURN
    rv = core.coast_reference(SERVICER, [0.0, start])[-1]
    rv = cowell.propagate_dop853(rv, [0.0, duration], STANDARD, acceleration=np.array(dv) / duration)[-1]
    truth = core.coast_reference(rv, [0.0, 300.0 - start - duration])[-1]
    final = states['servicer'][300 * NS]
    assert np.linalg.norm(final[:3] - truth[:3]) < 2e-3 and np.linalg.norm(final[3:] - truth[3:]) < 1e-5
    target = core.coast_reference(TARGET, [0.0, 300.0])[-1]
    assert np.linalg.norm(states['target'][300 * NS][:3] - target[:3]) < 1e-3
    # delta-v at the first tick after the burn's end (130 s; the burn ends at 123.7 s)
    coast = core.coast_reference(SERVICER, [0.0, 130.0])[-1]
    flown = np.linalg.norm(states['servicer'][130 * NS][3:] - coast[3:])
    assert abs(flown - np.linalg.norm(dv)) < 0.05     # finite-burn (gravity-gradient) error [m/s]
    # another tick phase (7.5 s steps), the good burn alone: the same trajectory
    other, _, _ = fly(tmp_path, fast_env, ros_domain.domain_id, 7.5, {0: [good]}, tag='step-7.5')
    assert np.linalg.norm(other['servicer'][300 * NS][:3] - final[:3]) < 1e-3          # [m]


def test_a_1e6_mps_command_is_refused_by_default_and_nothing_is_flown(tmp_path, fast_env, ros_domain):
    """The plant's default limits (the spacecraft configuration): a 1e6 m/s impulse is rejected naming
    the per-burn delta-v limit; the servicer's states equal those of a run without the command, bit for bit."""
    huge = (S, 'servicer', 'eci', 20.0, 30.0, (1e6, 0.0, 0.0))
    states, log_dir, applied = fly(tmp_path, fast_env, ros_domain.domain_id, 10.0, {0: [huge]}, end_s=100.0,
                                   tag='huge', plant_params=())
    clean, _, _ = fly(tmp_path, fast_env, ros_domain.domain_id, 10.0, {}, end_s=100.0, tag='clean', plant_params=())
    log = (log_dir / 'orbit_plant.log').read_text()
    assert log.count('rejected, no thrust') == 1, log
    assert "delta-v 1e+06 m/s exceeds the servicer's per-burn limit 2858" in log, log
    assert 'burn scheduled' not in log and applied == {'servicer': [], 'target': []}
    assert states['servicer'].keys() == clean['servicer'].keys() and len(clean['servicer']) == 11
    for t_ns, rv in clean['servicer'].items():
        assert np.array_equal(states['servicer'][t_ns], rv), t_ns


class Injector(TestProcessNode):
    """This process's node on a paused run's domain: publishes one impulse command (transient local), waits
    until the plant has it, then plays the clock (the standard /set_simulation_state)."""

    def __init__(self, domain_id: int):
        super().__init__(domain_id, 'injector')
        from gnc_msgs.msg import ImpulseCommand
        from simulation_interfaces.srv import SetSimulationState

        from gnc_sim import lockstep
        self.lockstep = lockstep
        self.msg = ImpulseCommand()
        self.pub = self.node.create_publisher(ImpulseCommand, S, lockstep.DATA_QOS)
        self.play_client = self.node.create_client(SetSimulationState, '/set_simulation_state')

    def inject_and_play(self, start_s: float, duration_s: float, dv) -> None:
        from rclpy.duration import Duration
        from simulation_interfaces.msg import Result, SimulationState
        msg = self.msg
        msg.spacecraft, msg.burn_duration_s, msg.header.frame_id = 'servicer', duration_s, 'eci'
        self.lockstep.time_msg(round(start_s * NS), msg.burn_start)
        msg.delta_v_eci_mps.x, msg.delta_v_eci_mps.y, msg.delta_v_eci_mps.z = (float(c) for c in dv)
        self.spin_until(lambda: self.pub.get_subscription_count() > 0, 30.0, "the plant's command subscription")
        self.pub.publish(msg)
        assert self.pub.wait_for_all_acked(Duration(seconds=10)), 'the plant did not acknowledge the command'
        self.spin_until(self.play_client.service_is_ready, 30.0, '/set_simulation_state')
        request = self.play_client.srv_type.Request()
        request.state = SimulationState(state=SimulationState.STATE_PLAYING)
        future = self.play_client.call_async(request)
        self.spin_until(future.done, 30.0, 'the answer of /set_simulation_state')
        assert future.result().result.result == Result.OK, future.result()


def test_a_huge_burn_with_the_limits_off_ends_the_run_at_the_impact(tmp_path, fast_env):
    """Limits off, a burn that stops the servicer: it falls, and at the first tick below 100 km the
    plant logs one line and exits 5; the run fails naming the servicer and the sim time, with
    results.json, the CSVs up to the impact and the figures of what was flown."""
    path = coast_scenario(tmp_path, end_s=2000.0, step_s=5.0, thrust_limit='none', delta_v_limit='none',
                          command_sender='*')     # this test's injector commands the plant by hand
    document = yaml.safe_load(path.read_text())
    document['scenario']['record'].append({'topic': '/servicer/applied_burn', 'type': 'gnc_msgs/msg/ImpulseCommand'})
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    velocity = core.coast_reference(SERVICER, [0.0, 10.0])[-1][3:]
    out, stderr = tmp_path / 'run', tmp_path / 'orchestrator.err'
    with open(stderr, 'w') as err:
        proc = subprocess.Popen([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path), '--out', str(out),
                                 '--no-progress', '--paused'], env=fast_env, stdout=subprocess.DEVNULL, stderr=err,
                                text=True)
    injector = None
    try:
        deadline = time.monotonic() + 90.0
        while 'clock paused at t=' not in stderr.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, stderr.read_text()
            time.sleep(0.05)
        injector = Injector(int(stderr.read_text().split('ROS domain ')[1].split()[0]))
        injector.inject_and_play(10.0, 1.0, -velocity)
        injector.spin_until(lambda: proc.poll() is not None, 150.0, 'the run to end')
    finally:
        if injector is not None:
            injector.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr.read_text()
    results = json.loads((out / 'results.json').read_text())
    failure = results['failure']
    assert results['status'] == 'failed' and failure['culprit'] == 'orbit_plant' and failure['kind'] == 'node_exit'
    sim_time = results['sim_time_s']
    assert 300.0 < sim_time < 450.0            # the free fall from about 7,000 km (test_orbit_plant_limits)
    assert failure['reason'] == (f"node 'orbit_plant' exited with code 5 at sim time {sim_time:.3f} s: servicer hit "
                                 f'the Earth at sim time {sim_time:.3f} s: altitude ' +
                                 failure['reason'].split(': altitude ')[1]), failure['reason']
    assert 'below the floor impact_altitude_m = 100.000 km' in failure['reason']
    log = (out / 'logs' / 'orbit_plant.log').read_text()
    assert log.count('exiting with code 5: ') == 1 and 'burn scheduled for servicer' in log
    assert f"run failed: {failure['reason']}" in stderr.read_text()
    # everything recorded up to the impact is kept, and the figures describe it
    times, states = recorded(out, 'servicer')
    assert times[-1] == sim_time and len(times) == round(sim_time / 5.0) + 1
    altitude = np.linalg.norm(states[:, :3], axis=1) - core.EQUATORIAL_RADIUS_M
    assert altitude[-1] < 100e3 <= altitude[-2]
    figures = results['figures']
    assert figures['servicer']['min_altitude_m'] == altitude[-1] and figures['servicer']['burns_flown'] == 1
    assert figures['target']['max_position_error_m'] < 2e-3 and 'missing' not in figures
    assert (out / 'orbit_coast_orbits.png').stat().st_size > 1000


def test_an_orbit_that_dips_below_the_floor_ends_the_run_at_perigee_in_process(tmp_path, ros_env):
    """No command at all: an initial orbit with its perigee 80 km up (above the surface, so a valid
    start) ends the run when the servicer goes below impact_altitude_m, in-process too."""
    perigee = core.EQUATORIAL_RADIUS_M + 80e3
    a = 6600e3
    servicer = {'initial_state': 'elements', 'a_m': a, 'e': 1.0 - perigee / a, 'i_deg': 5.0, 'raan_deg': 10.0,
                'argp_deg': 0.0, 'true_anomaly_deg': 300.0}
    path = coast_scenario(tmp_path, end_s=3000.0, step_s=10.0, servicer=servicer)
    proc = orchestrate([str(path), '--out', str(tmp_path / 'run'), '--in-process', '--no-progress'], ros_env)
    assert proc.returncode == 1, proc.stderr[-3000:]
    results = json.loads((tmp_path / 'run' / 'results.json').read_text())
    sim_time = results['sim_time_s']
    assert results['status'] == 'failed' and results['failure']['culprit'] == 'orbit_plant'
    assert f"exited with code 5 at sim time {sim_time:.3f} s: servicer hit the Earth at sim time {sim_time:.3f} s" \
        in results['failure']['reason'], results['failure']
    times, states = recorded(tmp_path / 'run', 'servicer')
    altitude = np.linalg.norm(states[:, :3], axis=1) - core.EQUATORIAL_RADIUS_M
    assert times[-1] == sim_time and altitude[-1] < 100e3 <= altitude[:-1].min()
    assert 80e3 < altitude[-1]                       # before the perigee: it ended at the first tick below
    assert results['figures']['servicer']['min_altitude_m'] == altitude[-1]
