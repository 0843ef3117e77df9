"""The sim clock and the lockstep protocol with real processes over DDS (the demo graph).

Every node is its own process, started as ``ros2 run gnc_sim <exe>`` would start it; this test
process joins the graph with a *probe* node (records states and ClockStatus, calls the services
and, where asked, is itself the lockstep participant ``recorder``).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from _processes import executable as node_executable
from _processes import NodeProcesses
from _test_node import TestProcessNode

pytestmark = pytest.mark.ros

NS = 1_000_000_000
STEP_NS = 100_000_000
PLANT_ARGS = ['initial_rate_radps:=0.3', 'disturbance_torque_std_nm:=1.0e-5', 'seed:=5']
CONTROLLER_ARGS = ['gain:=1.0e-3', 'dipole_limit_am2:=5.0']


def executable(name: str) -> str:
    return node_executable('gnc_sim', name)


class Processes(NodeProcesses):
    """The demo graph's processes: ``start(name, exe, 'param:=value', ...)``."""

    def start(self, name: str, exe: str, *params: str):
        args = [executable(exe), '--ros-args', '-r', f'__node:={name.split("#")[0]}',
                '-p', 'use_sim_time:=true']
        for param in params:
            args += ['-p', param]
        return self.spawn(name, args)


class Probe(TestProcessNode):
    """This process's node in the graph (named ``recorder``): states and statuses in, services out."""

    def __init__(self, domain_id: int, participant: bool = False, sim_time: bool = False) -> None:
        from gnc_msgs.msg import AttitudeState, ClockStatus
        from gnc_msgs.srv import StepClock
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger

        from gnc_sim import lockstep
        super().__init__(domain_id, 'recorder', sim_time)
        self.states: dict[int, tuple] = {}
        self.clock_at_tick: list[tuple[int, int]] = []   # (tick, the node's ROS clock then) [ns]
        self.status = None
        self.ticks: list[tuple[int, float]] = []
        self.node.create_subscription(AttitudeState, '/demo/attitude_state', self._on_state,
                                      lockstep.DATA_QOS)
        self.node.create_subscription(ClockStatus, '/clock/status', self._on_status,
                                      lockstep.STATUS_QOS)
        self._clock_sub = self.node.create_subscription(Clock, '/clock', self._on_clock,
                                                        lockstep.CLOCK_QOS)
        self.clients = {name: self.node.create_client(kind, f'/clock/{name}') for name, kind in
                        (('pause', Trigger), ('resume', Trigger), ('step', StepClock))}
        self.participant = lockstep.LockstepParticipant(self.node, self._on_tick) \
            if participant else None

    def _on_state(self, msg) -> None:
        t = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        q, w = msg.q_orbit_to_body, msg.angular_velocity_body_radps
        self.states[t] = (q.x, q.y, q.z, q.w, w.x, w.y, w.z)
        if self.participant is not None and self.participant.pending_ns == t:
            self.participant.ack(t)

    def _on_tick(self, t_ns: int) -> bool:
        self.clock_at_tick.append((t_ns, self.node.get_clock().now().nanoseconds))
        return t_ns in self.states      # the recorder acks a tick once it has its state

    def _on_status(self, msg) -> None:
        self.status = msg

    def _on_clock(self, msg, info) -> None:
        # the clock's time of the publish (DDS source timestamp, system clock): a busy test process
        # takes ticks late and in bursts, which its own reception times would show
        self.ticks.append((msg.clock.sec * NS + msg.clock.nanosec, info['source_timestamp'] / 1e9))

    def clock_publishers(self) -> int:
        return self._clock_sub.get_publisher_count()

    def call(self, service: str, request=None, timeout_s: float = 10.0):
        client = self.clients[service]
        self.spin_until(client.service_is_ready, timeout_s, f'/clock/{service}')
        future = client.call_async(request if request is not None else client.srv_type.Request())
        self.spin_until(future.done, timeout_s, f'the answer of /clock/{service}')
        return future.result()


@pytest.fixture
def probe_factory(ros_domain):
    probes = []

    def make(participant: bool = False) -> Probe:
        probes.append(Probe(ros_domain.domain_id, participant))
        return probes[-1]
    yield make
    for probe in probes:
        probe.close()


def clock_args(end_s: float, participants: str, *more: str) -> list[str]:
    return ['mode:=lockstep', 'step_s:=0.1', f'end_s:={end_s}',
            f'participants:=[{participants}]', *more]


def run_demo(tmp_path: Path, env, domain_id: int, tag: str, controller=(),
             end_s: float = 3.0) -> dict[int, tuple]:
    """The demo graph with a probe as participant 'recorder'; the states it recorded."""
    probe = Probe(domain_id, participant=True)
    try:
        with Processes(tmp_path / tag, env) as procs:
            procs.directory.mkdir()
            procs.start('plant', 'demo_plant', *PLANT_ARGS)
            procs.start('controller', 'demo_controller', *CONTROLLER_ARGS, *controller)
            clock = procs.start('sim_clock', 'sim_clock',
                                *clock_args(end_s, 'plant,controller,recorder'))
            probe.spin_until(lambda: clock.poll() is not None, 60.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock')
            probe.spin_until(lambda: probe.status is not None and probe.status.finished, 5.0,
                             'the final ClockStatus')
            return dict(probe.states)
    finally:
        probe.close()


def test_lockstep_gives_identical_numbers_twice_and_with_a_slow_controller(tmp_path, ros_env,
                                                                           ros_domain):
    first = run_demo(tmp_path, ros_env, ros_domain.domain_id, 'first')
    again = run_demo(tmp_path, ros_env, ros_domain.domain_id, 'again')
    slow = run_demo(tmp_path, ros_env, ros_domain.domain_id, 'slow',
                    controller=['fault_slowdown_s:=0.02'])
    assert sorted(first) == [k * STEP_NS for k in range(31)]      # every tick, exact stamps
    assert again == first
    assert slow == first
    rates = [first[t][6] for t in sorted(first)]
    assert rates[-1] < 0.8 * rates[0]                              # the controller damps
    assert len(set(rates)) == len(rates)


def test_a_stalled_participant_is_named_and_the_clock_exits_3(tmp_path, ros_env,
                                                               probe_factory):
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        procs.start('plant', 'demo_plant', 'fault_stall_at_s:=0.5')
        procs.start('controller', 'demo_controller')
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(3.0, 'plant,controller', 'ack_timeout_s:=2.0'))
        probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the clock to give up')
        expected = "participant 'plant' did not acknowledge tick t=0.500000000 s within 2.0 s"
        assert clock.returncode == 3
        assert expected in procs.log('sim_clock')
        probe.spin_until(lambda: probe.status is not None and probe.status.error, 5.0,
                         'the final ClockStatus')
        assert probe.status.error == expected and list(probe.status.waiting_for) == ['plant']
        assert not probe.status.finished and probe.status.ticks == 6
        assert 'fault injection: not acknowledging ticks from t=0.500000000 s' in \
            procs.log('plant')


def test_a_crashing_participant_exits_7_and_the_clock_names_it_not_who_waits_for_it(
        tmp_path, ros_env, probe_factory):
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        plant = procs.start('plant', 'demo_plant', 'fault_crash_at_s:=0.3')
        procs.start('controller', 'demo_controller')
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(3.0, 'plant,controller', 'ack_timeout_s:=2.0'))
        probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the clock to give up')
        assert plant.poll() == 7 and clock.returncode == 3
        # The controller waits, parked, for the state the plant never sent: the plant is named.
        assert ("participant 'plant' did not acknowledge tick t=0.300000000 s within 2.0 s; "
                "'controller' (an input stamped t=0.300000000 s) waits for it, parked") in \
            procs.log('sim_clock')
        assert procs.log('plant').rstrip().endswith(
            'exiting with code 7: fault injection: fault_crash_at_s reached at t=0.300000000 s')
        assert 'Traceback' not in procs.log('sim_clock')
        assert procs.log('sim_clock').rstrip().endswith(
            "exiting with code 3: participant 'plant' did not acknowledge tick t=0.300000000 s "
            "within 2.0 s; 'controller' (an input stamped t=0.300000000 s) waits for it, parked")


def test_a_parked_note_with_invalid_topic_names_does_not_break_the_timeout(tmp_path, ros_env):
    """A participant's note naming no valid topic (a bug of its own): at the timeout the clock asks
    the graph for their publishers, which rclpy refuses; those topics count as unknown and the
    clock still ends cleanly, naming the participant."""
    import sys
    script = Path(__file__).resolve().parent / 'support' / 'parked_forever.py'
    with Processes(tmp_path, ros_env) as procs:
        procs.start('plant', 'demo_plant')
        procs.start('controller', 'demo_controller')
        procs.spawn('x', [sys.executable, str(script), 'x', 'not a topic!!', '/a//b', ''])
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(3.0, 'plant,controller,x', 'startup_timeout_s:=3.0'))
        clock.wait(timeout=60)
        log = procs.log('sim_clock')
    assert clock.returncode == 3, log
    assert "participant 'x' did not acknowledge tick t=0.000000000 s within 3.0 s" in log
    assert 'Traceback' not in log and 'parked' in procs.log('x')


def test_a_plant_stopped_longer_than_the_timeout_is_named_not_the_controller_waiting_on_it(
        tmp_path, ros_env, probe_factory):
    import os
    import signal
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        plant = procs.start('plant', 'demo_plant')
        procs.start('controller', 'demo_controller')
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(100000.0, 'plant,controller', 'ack_timeout_s:=2.0'))
        probe.spin_until(lambda: probe.status is not None and probe.status.ticks > 20, 60.0,
                         '20 ticks')
        os.kill(plant.pid, signal.SIGSTOP)      # the controller then waits, parked, for its state
        try:
            probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the clock to give up')
            probe.spin_until(lambda: probe.status.error, 5.0, 'the final ClockStatus')
        finally:
            os.kill(plant.pid, signal.SIGCONT)
        assert clock.returncode == 3
        assert list(probe.status.late) == ['plant'], probe.status
        assert probe.status.error.startswith("participant 'plant' did not acknowledge tick t=")
        assert set(probe.status.waiting_for) <= {'plant', 'controller'}
        log = procs.log('sim_clock')
        assert 'Traceback' not in log and log.rstrip().splitlines()[-1].endswith(
            f'exiting with code 3: {probe.status.error}')


def test_a_participant_on_sim_time_has_one_clock_reader_and_its_ros_clock_is_the_tick(tmp_path, ros_env,
                                                                                      ros_domain):
    """rclpy's TimeSource would keep a second, best-effort /clock reader in every use_sim_time node;
    the participant feeds it every tick instead (lockstep._take_over_time_source)."""
    from collections import Counter
    from rclpy.qos import ReliabilityPolicy
    probe = Probe(ros_domain.domain_id, participant=True, sim_time=True)
    try:
        with Processes(tmp_path, ros_env) as procs:
            procs.start('plant', 'demo_plant', *PLANT_ARGS)
            procs.start('controller', 'demo_controller', *CONTROLLER_ARGS)
            clock = procs.start('sim_clock', 'sim_clock', *clock_args(2.0, 'plant,controller,recorder'))
            readers = lambda: probe.node.get_subscriptions_info_by_topic('/clock')   # noqa: E731
            probe.spin_until(lambda: {'plant', 'controller'} <= {r.node_name for r in readers()}, 20.0,
                             'the /clock readers of the plant and the controller')
            probe.spin_for(1.0)       # (a second reader would have been discovered with the first)
            # (the probe 'recorder' has its own reader of every tick beside its participant's)
            assert Counter(r.node_name for r in readers()) == {'plant': 1, 'controller': 1, 'recorder': 2}
            assert all(r.qos_profile.reliability == ReliabilityPolicy.RELIABLE for r in readers())
            probe.spin_until(lambda: clock.poll() is not None, 60.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock')
    finally:
        probe.close()
    assert [t for t, _ in probe.clock_at_tick] == [k * STEP_NS for k in range(21)]
    assert all(now == t for t, now in probe.clock_at_tick), probe.clock_at_tick


def test_pause_step_and_resume(tmp_path, ros_env, probe_factory):
    from gnc_msgs.srv import StepClock
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        procs.start('plant', 'demo_plant')
        procs.start('controller', 'demo_controller', 'fault_slowdown_s:=0.05')
        clock = procs.start('sim_clock', 'sim_clock',
                            *clock_args(4.0, 'plant,controller', 'start_paused:=true'))
        probe.spin_until(lambda: probe.status is not None, 20.0, 'the first ClockStatus')
        assert probe.status.paused and probe.status.ticks == 0
        # started with use_sim_time:=true like every node, the clock keeps its own wall time: it
        # publishes /clock and does not subscribe to it (a callback per tick for nothing)
        topics = lambda get: {name for name, _ in get('sim_clock', '/')}   # noqa: E731
        probe.spin_until(lambda: '/clock' in topics(probe.node.get_publisher_names_and_types_by_node),
                         10.0, "the clock's publishers in the graph")
        assert '/clock' not in topics(probe.node.get_subscriber_names_and_types_by_node)
        assert '/clock/ack' in topics(probe.node.get_subscriber_names_and_types_by_node)
        probe.spin_for(0.3)
        assert probe.states == {}                                  # paused: no tick 0 yet

        answer = probe.call('step', StepClock.Request(ticks=3))
        assert answer.success and (answer.stamp.sec, answer.stamp.nanosec) == (0, 2 * STEP_NS)
        probe.spin_until(lambda: len(probe.states) == 3, 20.0, 'three stepped states')
        probe.spin_for(0.5)
        assert sorted(probe.states) == [0, STEP_NS, 2 * STEP_NS]   # and no more
        assert probe.call('pause').message == 'already paused at t=0.200000000 s'

        assert probe.call('resume').success
        probe.spin_until(lambda: len(probe.states) >= 8, 20.0, 'the run to go on')
        assert probe.call('pause').success
        probe.spin_for(0.4)
        held = len(probe.states)
        probe.spin_for(0.6)
        assert len(probe.states) == held and clock.poll() is None  # paused holds
        assert probe.call('step', StepClock.Request(ticks=2)).success
        probe.spin_until(lambda: len(probe.states) == held + 2, 20.0, 'two more states')
        refused = probe.call('resume') and probe.call('step', StepClock.Request(ticks=1))
        assert not refused.success and 'pause it first' in refused.message

        probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the end of the run')
        assert clock.returncode == 0
        assert sorted(probe.states) == [k * STEP_NS for k in range(41)]


def test_paced_mode_holds_its_real_time_factor(tmp_path, ros_env, probe_factory):
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        clock = procs.start('sim_clock', 'sim_clock', 'mode:=paced', 'step_s:=0.05',
                            'end_s:=4.0', 'real_time_factor:=4.0', 'start_paused:=true')
        probe.spin_until(lambda: probe.status is not None and probe.clock_publishers(), 20.0,
                         'the paused clock')
        assert probe.call('resume').success
        probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the paced run to end')
        assert clock.returncode == 0, procs.log('sim_clock')
    assert [t for t, _ in probe.ticks] == [k * 50_000_000 for k in range(81)]
    (t_first, w_first), (t_last, w_last) = probe.ticks[0], probe.ticks[-1]
    factor = (t_last - t_first) / NS / (w_last - w_first)
    assert 3.0 < factor < 5.0, f'real-time factor {factor:.2f} instead of 4'


def test_fast_mode_runs_to_the_end_without_acks(tmp_path, ros_env, probe_factory):
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        clock = procs.start('sim_clock', 'sim_clock', 'mode:=fast', 'step_s:=0.001',
                            'end_s:=20.0')
        probe.spin_until(lambda: clock.poll() is not None, 30.0, 'the fast run to end')
        assert clock.returncode == 0
        assert 'finished at t=20.000000000 s: 20001 ticks' in procs.log('sim_clock')


@pytest.mark.parametrize('exe, params, parameter', [
    ('sim_clock', ['end_s:=1.0', 'start_s:=1.0', 'participants:=[plant]'], 'end_s'),
    ('sim_clock', ['end_s:=1.0', 'step_s:=0.0', 'participants:=[plant]'], 'step_s'),
    ('sim_clock', ['end_s:=1.0', 'step_s:=1.0e-10', 'participants:=[plant]'], 'step_s'),
    ('sim_clock', ['end_s:=1.0', 'mode:=warp'], 'mode'),
    ('sim_clock', ['end_s:=1.0'], 'participants'),
    ('sim_clock', ['end_s:=.nan', 'participants:=[plant]'], 'end_s'),
    ('sim_clock', ['participants:=[plant]'], 'end_s'),
    ('demo_plant', ['inertia_kgm2:=0.0'], 'inertia_kgm2'),
    ('demo_plant', ['field_body_t:=[1.0,2.0]'], 'field_body_t'),
    ('demo_controller', ['dipole_limit_am2:=-1.0'], 'dipole_limit_am2'),
    ('demo_controller', ['fault_slowdown_s:=-1.0'], 'fault_slowdown_s'),
])
def test_bad_parameters_exit_2_naming_the_parameter(ros_env, exe, params, parameter):
    args = [executable(exe), '--ros-args'] + [a for p in params for a in ('-p', p)]
    result = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"parameter '{parameter}'" in result.stderr


def test_a_participant_refuses_a_clock_that_jumps_backwards(tmp_path, ros_env,
                                                             probe_factory):
    probe = probe_factory()
    with Processes(tmp_path, ros_env) as procs:
        procs.start('plant', 'demo_plant')
        procs.start('controller', 'demo_controller')
        first = procs.start('sim_clock', 'sim_clock', *clock_args(0.2, 'plant,controller'))
        probe.spin_until(lambda: first.poll() is not None, 30.0, 'the first clock')
        assert first.returncode == 0
        probe.spin_until(lambda: len(probe.states) == 3, 5.0, 'three states')
        # A restarted clock from 0.1 s: both participants refuse it and it times out. Its
        # start-up timeout leaves room for discovery of the new clock, which Fast DDS can take
        # up to one announcement period (about 3 s) to complete on a loaded machine.
        second = procs.start('sim_clock#2', 'sim_clock',
                             *clock_args(0.5, 'plant,controller', 'start_s:=0.1',
                                         'ack_timeout_s:=1.0', 'startup_timeout_s:=6.0'))
        probe.spin_until(lambda: second.poll() is not None, 30.0, 'the second clock')
        assert second.returncode == 3
        assert ("clock jumped backwards from t=0.200000000 s to t=0.100000000 s"
                in procs.log('plant'))
        probe.spin_for(0.2)
        assert sorted(probe.states) == [0, STEP_NS, 2 * STEP_NS]   # never integrated back
