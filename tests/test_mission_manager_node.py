"""The mission manager node (gnc_mission), real processes: a sim clock and this process as a scripted
attitude plant and guidance. The phase changes come at the ticks the phase logic says (the dwell
restarted by a NaN state and by a state in a wrong frame, both logged and counted); a guidance
status of kind 'match' starts the hold with its stamp and the |omega| of that stamp; a late joiner
(transient-local) gets the phase history, the current phase last; bad parameters exit 2."""

from __future__ import annotations

import math

import pytest

from _attitude_graph import NS, GraphTester, Processes, clock_params

pytestmark = pytest.mark.ros

STEP_NS = NS // 5       # 0.2 s
MATCH_AT_NS = 3 * NS


def rate_at(k: int) -> float:
    """|omega| of the scripted state at tick k: tumbling, then below 1e-3 from k = 2, a NaN at k = 4,
    below again, a wrong frame at k = 7 (see frame_at), below from k = 8 on."""
    return {0: 0.5, 1: 0.01, 4: math.nan}.get(k, 5e-4)


def frame_at(k: int) -> str:
    return 'eci' if k == 7 else 'body'


def test_phases_come_at_the_ticks_the_logic_says_and_bad_states_restart_the_dwell(tmp_path, ros_env,
                                                                                   ros_domain):
    from geometry_msgs.msg import Vector3
    from gnc_msgs.msg import AttitudeState, GuidanceStatus, MissionPhase
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy

    from gnc_sim import lockstep
    phases = []

    def on_tick(t_ns):
        k = t_ns // STEP_NS
        msg = AttitudeState()
        lockstep.time_msg(t_ns, msg.header.stamp)
        msg.header.frame_id = frame_at(k)
        msg.angular_velocity_body_radps = Vector3(x=rate_at(k), y=0.0, z=0.0)
        msg.q_orbit_to_body.w = 1.0
        state_pub.publish(msg)
        if t_ns == MATCH_AT_NS:
            status = GuidanceStatus(kind='match', horizon=5, predicted_miss_m=12.5, fallback=False)
            status.header.frame_id = 'eci'
            lockstep.time_msg(t_ns, status.header.stamp)
            status_pub.publish(status)
        return True

    tester = GraphTester(ros_domain.domain_id, on_tick)
    state_pub = tester.node.create_publisher(AttitudeState, '/attitude/state', lockstep.DATA_QOS)
    status_pub = tester.node.create_publisher(GuidanceStatus, '/guidance/status', lockstep.DATA_QOS)
    tester.node.create_subscription(MissionPhase, '/mission/phase', phases.append, lockstep.DATA_QOS)
    try:
        with Processes(tmp_path, ros_env) as procs:
            procs.start('mission_manager', 'gnc_mission', 'mission_manager',
                        {'rate_threshold_radps': 1e-3, 'dwell_s': 0.4, 'status_sender': 'tester'})
            tester.wait_for_participants(procs)
            clock = procs.start('sim_clock', 'gnc_sim', 'sim_clock',
                                clock_params(4.0, ['mission_manager', 'tester']))
            tester.spin_until(lambda: clock.poll() is not None, 120.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock') + procs.log('mission_manager')
            tester.spin_until(lambda: len(phases) >= 3, 5.0, 'the hold phase')
            late = []                                     # a late joiner
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
            tester.node.create_subscription(MissionPhase, '/mission/phase', late.append, qos)
            tester.spin_until(lambda: len(late) == 3, 5.0, 'the phases for a late joiner')
            log = procs.log('mission_manager')
    finally:
        tester.close()
    assert [p.name for p in phases] == ['detumble', 'rendezvous', 'hold']
    assert [p.phase for p in phases] == [MissionPhase.DETUMBLE, MissionPhase.RENDEZVOUS, MissionPhase.HOLD]
    assert [p.sequence for p in phases] == [0, 1, 2]
    detumble, rendezvous, hold = phases
    assert lockstep.stamp_to_ns(detumble.header.stamp) == 0 and detumble.body_rate_radps == 0.5
    # below from k = 8 (t = 1.6 s) after the wrong frame at k = 7; the dwell of 0.4 s ends at k = 10
    assert lockstep.stamp_to_ns(rendezvous.header.stamp) == 10 * STEP_NS
    assert 'since t = 1.600 s' in rendezvous.reason
    assert lockstep.stamp_to_ns(hold.header.stamp) == MATCH_AT_NS and '12.5 m' in hold.reason
    assert hold.body_rate_radps == 5e-4                   # |omega| of the state stamped 3 s
    assert [p.name for p in late] == ['detumble', 'rendezvous', 'hold']   # the history, the current last
    assert "header.frame_id 'eci', expected 'body'" in log and '[wrong_frame: 1 so far]' in log
    assert '[rejected_state: 1 so far]' in log
    assert 'angular velocity contains NaN or Inf' in log


@pytest.mark.parametrize('params, name, text', [({'rate_threshold_radps': 0.0}, 'rate_threshold_radps', '> 0'),
                                                ({'dwell_s': -1.0}, 'dwell_s', '>= 0'),
                                                ({'dwell_s': 'long'}, 'dwell_s', 'number')])
def test_bad_parameters_exit_2_naming_the_parameter(tmp_path, ros_env, params, name, text):
    with Processes(tmp_path, ros_env) as procs:
        proc = procs.start('mission_manager', 'gnc_mission', 'mission_manager', params)
        assert proc.wait(timeout=120) == 2, procs.log('mission_manager')
        log = procs.log('mission_manager')
        assert f"parameter '{name}'" in log and text in log, log
