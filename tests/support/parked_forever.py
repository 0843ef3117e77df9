"""A participant that parks its first tick and never acknowledges it (tests/test_lockstep.py).

Usage: ``python parked_forever.py PARTICIPANT [TOPIC ...]`` (node PARTICIPANT): on the first
/clock tick it sends a ``gnc_msgs/TickParked`` naming PARTICIPANT, parked on an input of that tick
on the topics given (any text, valid topic names or not: what a buggy participant might send),
prints ``parked`` and then only spins, until SIGINT.
"""

from __future__ import annotations

import sys

import rclpy
from spin import spin_until_interrupted

from gnc_sim import lockstep


def main() -> None:
    from gnc_msgs.msg import TickParked
    from rosgraph_msgs.msg import Clock
    participant, topics = sys.argv[1], sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node(participant)
    parked = node.create_publisher(TickParked, lockstep.PARKED_TOPIC, lockstep.ACK_QOS)
    sent = []

    def on_clock(msg) -> None:
        if sent:
            return
        note = TickParked(participant=participant, input_topics=topics)
        note.stamp = note.input_stamp = msg.clock
        parked.publish(note)
        sent.append(True)
        print('parked', flush=True)
    node.create_subscription(Clock, lockstep.CLOCK_TOPIC, on_clock, lockstep.CLOCK_QOS)
    spin_until_interrupted(node)


if __name__ == '__main__':
    main()
