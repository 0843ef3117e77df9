"""A second publisher on the command topics of a paused run (tests/test_health.py).

Usage: ``python intruder.py`` in the run's ROS domain (node ``intruder``). It answers every
``/attitude/state`` with a ``gnc_msgs/DipoleCommand`` of the same stamp (what a controller would
send), with an absurd dipole and ``frame_id 'not_a_frame!!'`` on every other one (and every
``/demo/attitude_state`` likewise on ``/demo/dipole_command``: the demo graph), and every
``/servicer/orbit_state`` with an ``ImpulseCommand`` of 50 m/s starting 20 s later (frame 'eci' or
'not_a_frame!!' alternately). Once its publishers are matched to the plants' subscriptions it
resumes the paused clock (``/clock/resume``), prints ``resumed`` and goes on until SIGINT; at the
end it prints ``sent <n> dipole, <m> impulse``.
"""

from __future__ import annotations

import rclpy
from intrusion import resume_then_intrude
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
NS = 1_000_000_000


def main() -> None:
    from gnc_msgs.msg import AttitudeState, DipoleCommand, ImpulseCommand, OrbitState
    rclpy.init()
    node = Node('intruder')
    dipole_pub = node.create_publisher(DipoleCommand, '/attitude/dipole_command', QOS)
    demo_pub = node.create_publisher(DipoleCommand, '/demo/dipole_command', QOS)
    impulse_pub = node.create_publisher(ImpulseCommand, '/servicer/impulse_command', QOS)
    sent = {'dipole': 0, 'impulse': 0}

    def on_attitude(msg, pub=dipole_pub) -> None:
        cmd = DipoleCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'not_a_frame!!' if sent['dipole'] % 2 else 'body'
        cmd.dipole_body_am2.x, cmd.dipole_body_am2.y, cmd.dipole_body_am2.z = 1.5, -1.5, 1.5
        cmd.saturated = [False, False, False]
        pub.publish(cmd)
        sent['dipole'] += 1

    def on_orbit(msg) -> None:
        cmd = ImpulseCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'not_a_frame!!' if sent['impulse'] % 2 else 'eci'
        cmd.spacecraft = 'servicer'
        start = msg.header.stamp.sec * NS + msg.header.stamp.nanosec + 20 * NS
        cmd.burn_start.sec, cmd.burn_start.nanosec = divmod(start, NS)
        cmd.burn_duration_s = 5.0
        cmd.delta_v_eci_mps.x = 50.0
        impulse_pub.publish(cmd)
        sent['impulse'] += 1

    node.create_subscription(AttitudeState, '/attitude/state', on_attitude, QOS)
    node.create_subscription(AttitudeState, '/demo/attitude_state', lambda msg: on_attitude(msg, demo_pub), QOS)
    node.create_subscription(OrbitState, '/servicer/orbit_state', on_orbit, QOS)

    def matched() -> bool:     # each command topic that has a subscriber (the plant) has this publisher
        wanted = [p for p in (dipole_pub, demo_pub, impulse_pub) if node.get_subscriptions_info_by_topic(p.topic_name)]
        return bool(wanted) and all(p.get_subscription_count() > 0 for p in wanted)
    resume_then_intrude(node, matched, lambda: f"sent {sent['dipole']} dipole, {sent['impulse']} impulse")


if __name__ == '__main__':
    main()
