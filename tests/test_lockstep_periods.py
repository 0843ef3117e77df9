"""Participant periods with real processes over DDS: a 0.2 s pair beside a 1 s participant.

The demo plant and controller (every tick; the controller with ``lockstep_period_s`` 0.2 = the
clock step) run beside an orbit plant with ``lockstep_period_s`` 1.0 on a 0.2 s clock. This test
process's probe records /clock (with wall times), /clock/ack, the states and the clock's status.
"""

from __future__ import annotations

import subprocess

import pytest

from _processes import executable
from _processes import NodeProcesses
from _test_node import TestProcessNode

pytestmark = pytest.mark.ros

NS = 1_000_000_000
STEP_NS = 200_000_000
SLOWDOWN_S = 0.5        # the slow participant sleeps this long before each of its acks [s wall]


class Processes(NodeProcesses):
    """``start(name, package, exe, 'param:=value', ...)``, node renamed to ``name``."""

    def start(self, name: str, package: str, exe: str, *params: str):
        args = [executable(package, exe), '--ros-args', '-r', f'__node:={name}',
                '-p', 'use_sim_time:=true']
        for param in params:
            args += ['-p', param]
        return self.spawn(name, args)


class Probe(TestProcessNode):
    """Records ticks (t, wall time the clock published it), acks (participant -> [(t, next_due)]),
    states and status."""

    def __init__(self, domain_id: int) -> None:
        from gnc_msgs.msg import AttitudeState, ClockStatus, OrbitState, TickAck
        from rosgraph_msgs.msg import Clock

        from gnc_sim import lockstep
        super().__init__(domain_id, 'probe')
        self.ticks: list[tuple[int, float]] = []
        self.acks: dict[str, list[tuple[int, int]]] = {}
        self.attitude: list[int] = []
        self.orbit: list[int] = []
        self.status = None
        sub = self.node.create_subscription
        sub(Clock, '/clock', self._on_clock, lockstep.CLOCK_QOS)
        sub(TickAck, '/clock/ack', self._on_ack, lockstep.ACK_QOS)
        sub(ClockStatus, '/clock/status', self._on_status, lockstep.STATUS_QOS)
        sub(AttitudeState, '/demo/attitude_state',
            lambda m: self.attitude.append(lockstep.stamp_to_ns(m.header.stamp)), lockstep.DATA_QOS)
        sub(OrbitState, '/servicer/orbit_state',
            lambda m: self.orbit.append(lockstep.stamp_to_ns(m.header.stamp)), lockstep.DATA_QOS)

    def _on_clock(self, msg, info) -> None:
        t_ns = msg.clock.sec * NS + msg.clock.nanosec
        if not self.ticks or self.ticks[-1][0] != t_ns:        # resends are not new ticks
            # the writer's time of the publish (DDS source timestamp, system clock [ns]), not this
            # process's time of reception: a busy test process takes ticks late and in bursts
            self.ticks.append((t_ns, info['source_timestamp'] / 1e9))

    def _on_ack(self, msg) -> None:
        from gnc_sim.lockstep import stamp_to_ns
        entry = (stamp_to_ns(msg.stamp), stamp_to_ns(msg.next_due))
        self.acks.setdefault(msg.participant, [])
        if entry not in self.acks[msg.participant]:            # a re-ack after a resend
            self.acks[msg.participant].append(entry)

    def _on_status(self, msg) -> None:
        self.status = msg


@pytest.fixture
def probe(ros_domain):
    probe = Probe(ros_domain.domain_id)
    yield probe
    probe.close()


def assert_acks(seen, expected):
    """The acks seen are the expected ones; the ack of tick 0 alone may be missing: /clock/ack is
    volatile, and a participant can acknowledge tick 0 before the probe's subscription has matched it."""
    assert seen in (expected, expected[1:]), (seen, expected)


def start_graph(procs: Processes, end_s: float, *orbit_params: str, clock_params=()):
    """Demo pair (every tick) + orbit plant (1 s unless overridden) + clock; returns the clock."""
    procs.start('plant', 'gnc_sim', 'demo_plant')
    procs.start('controller', 'gnc_sim', 'demo_controller', 'lockstep_period_s:=0.2')
    procs.start('orbit_plant', 'orbit_plant', 'orbit_plant', 'lockstep_period_s:=1.0',
                *orbit_params)
    return procs.start('sim_clock', 'gnc_sim', 'sim_clock', 'step_s:=0.2', f'end_s:={end_s}',
                       'participants:=[plant, controller, orbit_plant]', *clock_params)


def test_a_1s_participant_sees_only_the_1s_ticks_and_is_not_waited_for_between(
        tmp_path, ros_env, probe):
    with Processes(tmp_path, ros_env) as procs:
        clock = start_graph(procs, 3.0, f'fault_slowdown_s:={SLOWDOWN_S}')
        probe.spin_until(lambda: clock.poll() is not None, 60.0, 'the clock to finish')
        assert clock.returncode == 0, procs.log('sim_clock')
        probe.spin_until(lambda: probe.status is not None and probe.status.finished, 5.0,
                         'the final ClockStatus')
        probe.spin_for(0.3)
    every_tick = [k * STEP_NS for k in range(16)]
    assert [t for t, _ in probe.ticks] == every_tick
    assert sorted(probe.attitude) == every_tick                     # the 0.2 s pair: every tick
    assert sorted(probe.orbit) == [0, NS, 2 * NS, 3 * NS]           # the 1 s one: its ticks only
    assert_acks(probe.acks['orbit_plant'], [(k * NS, (k + 1) * NS) for k in range(4)])
    assert_acks(probe.acks['plant'], [(t, 0) for t in every_tick])      # period 0: "the next tick"
    assert_acks(probe.acks['controller'], [(t, t + STEP_NS) for t in every_tick])
    # The clock waits for the slow participant (SLOWDOWN_S per ack) only after its own ticks.
    gaps = {t: wall_next - wall for (t, wall), (_, wall_next) in zip(probe.ticks, probe.ticks[1:])}
    waited = sorted(t for t, gap in gaps.items() if gap >= SLOWDOWN_S)
    assert waited == [0, NS, 2 * NS], gaps
    assert max(gap for t, gap in gaps.items() if t % NS) < 0.8 * SLOWDOWN_S, gaps


def test_a_stalled_slow_participant_is_timed_out_and_named(tmp_path, ros_env, probe):
    with Processes(tmp_path, ros_env) as procs:
        # stalls from 1.5 s on: its next due tick, 2.0 s, is never acknowledged
        clock = start_graph(procs, 3.0, 'fault_stall_at_s:=1.5', clock_params=['ack_timeout_s:=2.0'])
        probe.spin_until(lambda: clock.poll() is not None, 40.0, 'the clock to give up')
        expected = "participant 'orbit_plant' did not acknowledge tick t=2.000000000 s within 2.0 s"
        assert clock.returncode == 3, procs.log('sim_clock')
        assert expected in procs.log('sim_clock')
        probe.spin_until(lambda: probe.status is not None and probe.status.error, 5.0,
                         'the final ClockStatus')
        assert probe.status.error == expected
        assert list(probe.status.waiting_for) == ['orbit_plant']
        assert probe.status.ticks == 11                              # 0 .. 2.0 s
    assert sorted(probe.orbit) == [0, NS, 2 * NS]          # it did tick 2.0 s, never acked it


def test_a_period_that_is_not_a_multiple_of_the_step_stops_the_clock_naming_it(
        tmp_path, ros_env, probe):
    with Processes(tmp_path, ros_env) as procs:
        clock = start_graph(procs, 3.0, 'lockstep_period_s:=0.3')
        probe.spin_until(lambda: clock.poll() is not None, 40.0, 'the clock to stop')
        assert clock.returncode == 2, procs.log('sim_clock')
        log = procs.log('sim_clock')
    assert ("participant 'orbit_plant': parameter 'lockstep_period_s' must be 0 or a whole "
            "multiple of the clock's step_s = 0.200000000 s") in log
    assert 'it asks to be waited for next at t=0.300000000 s, which is no tick' in log


@pytest.mark.parametrize('value, words', [('-1.0', 'must be >= 0'),
                                          ('1.0e-10', 'not a whole number of nanoseconds')])
def test_a_bad_period_value_exits_2_naming_the_parameter(ros_env, value, words):
    args = [executable('gnc_sim', 'demo_plant'), '--ros-args', '-p', f'lockstep_period_s:={value}']
    result = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "parameter 'lockstep_period_s'" in result.stderr and words in result.stderr
