"""A second publisher on the command topics of a paused run (tests/test_health.py).

Usage: ``python intruder.py`` in the run's ROS domain (node ``intruder``). It answers every
``/attitude/state`` with a ``gnc_msgs/DipoleCommand`` of the same stamp (what a controller would
send), with an absurd dipole and ``frame_id 'not_a_frame!!'`` on every other one, and every
``/servicer/orbit_state`` with an ``ImpulseCommand`` of 50 m/s starting 20 s later (frame 'eci' or
'not_a_frame!!' alternately). Once its publishers are matched to the plants' subscriptions it
resumes the paused clock (``/clock/resume``), prints ``resumed`` and goes on until SIGINT; at the
end it prints ``sent <n> dipole, <m> impulse``.
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
NS = 1_000_000_000


def main() -> None:
    from gnc_msgs.msg import AttitudeState, DipoleCommand, ImpulseCommand, OrbitState
    from std_srvs.srv import Trigger
    rclpy.init()
    node = Node('intruder')
    dipole_pub = node.create_publisher(DipoleCommand, '/attitude/dipole_command', QOS)
    impulse_pub = node.create_publisher(ImpulseCommand, '/servicer/impulse_command', QOS)
    sent = {'dipole': 0, 'impulse': 0}

    def on_attitude(msg) -> None:
        cmd = DipoleCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'not_a_frame!!' if sent['dipole'] % 2 else 'body'
        cmd.dipole_body_am2.x, cmd.dipole_body_am2.y, cmd.dipole_body_am2.z = 1.5, -1.5, 1.5
        cmd.saturated = [False, False, False]
        dipole_pub.publish(cmd)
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
    node.create_subscription(OrbitState, '/servicer/orbit_state', on_orbit, QOS)
    stop = {'now': False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    client = node.create_client(Trigger, '/clock/resume')
    deadline = time.monotonic() + 60.0
    # matched: each command topic that has a subscriber (the plant) has this publisher matched
    while time.monotonic() < deadline and not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
        wanted = [p for p in (dipole_pub, impulse_pub)
                  if node.get_subscriptions_info_by_topic(p.topic_name)]
        if wanted and all(p.get_subscription_count() > 0 for p in wanted) and client.service_is_ready():
            break
    future = client.call_async(Trigger.Request())
    while not future.done() and not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('resumed', flush=True)
    while not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f"sent {sent['dipole']} dipole, {sent['impulse']} impulse", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0)


if __name__ == '__main__':
    main()
