"""A node that acknowledges ticks on behalf of a participant (tests/test_health.py).

Usage: ``python ack_intruder.py PARTICIPANT [UNTIL_S]`` in a paused run's ROS domain (node
``intruder``). For every tick it receives on ``/clock`` (repeats included; up to sim time
UNTIL_S if given, so that the clock has surely handled all it sent before it ends) it publishes
at once a
``gnc_msgs/TickAck`` naming PARTICIPANT (``next_due`` 0: the next tick) and a
``gnc_msgs/TickParked`` naming it, parked on an input of that tick (what would excuse a late
participant). Once its publishers are matched to the clock's subscriptions it resumes the paused
clock (``/clock/resume``), prints ``resumed`` and goes on until SIGINT; at the end it prints
``sent <n> acks, <m> parked``.
"""

from __future__ import annotations

import sys

import rclpy
from intrusion import resume_then_intrude
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# gnc_sim.lockstep's CLOCK_QOS and ACK_QOS (spelled out: a hand-written intruder)
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)


def _matched(node, pub) -> bool:
    """The clock's two readers of the topic are there, and every reader is matched."""
    readers = node.get_subscriptions_info_by_topic(pub.topic_name)
    clock = [r for r in readers if r.node_name == 'sim_clock']
    return len(clock) >= 2 and pub.get_subscription_count() >= len(readers)


def main() -> None:
    from gnc_msgs.msg import TickAck, TickParked
    from rosgraph_msgs.msg import Clock
    participant = sys.argv[1]
    until_ns = round(float(sys.argv[2]) * 1e9) if len(sys.argv) > 2 else None
    rclpy.init()
    node = Node('intruder')
    ack_pub = node.create_publisher(TickAck, '/clock/ack', QOS)
    parked_pub = node.create_publisher(TickParked, '/clock/parked', QOS)
    sent = {'acks': 0, 'parked': 0}

    def on_clock(msg) -> None:
        if until_ns is not None and msg.clock.sec * 1_000_000_000 + msg.clock.nanosec > until_ns:
            return
        parked = TickParked(participant=participant)
        parked.stamp = parked.input_stamp = msg.clock
        parked_pub.publish(parked)
        sent['parked'] += 1
        ack = TickAck(participant=participant)
        ack.stamp = msg.clock
        ack_pub.publish(ack)
        sent['acks'] += 1

    node.create_subscription(Clock, '/clock', on_clock, QOS)
    resume_then_intrude(node, lambda: all(_matched(node, pub) for pub in (ack_pub, parked_pub)),
                        lambda: f"sent {sent['acks']} acks, {sent['parked']} parked")


if __name__ == '__main__':
    main()
