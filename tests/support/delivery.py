"""How long a delivered publish takes (tests/test_fastdds_profile.py).

Usage: ``python delivery.py reader TOPIC`` keeps a reader of ``gnc_msgs/ImpulseCommand`` on TOPIC
(gnc_sim.lockstep.DATA_QOS) until SIGINT, printing ``ready``; ``python delivery.py writer TOPIC N``
waits for one reader, then publishes N messages as ``lockstep.publish_delivered`` does (publish,
then ``wait_for_all_acked``) and prints each wait in milliseconds, one per line. Each is its own
process, so the Fast DDS profile file in the environment is the one its participant loaded.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.duration import Duration
from spin import spin_until_interrupted

from gnc_sim import lockstep


def main() -> None:
    from gnc_msgs.msg import ImpulseCommand
    role, topic = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node(f'delivery_{role}')
    if role == 'reader':
        node.create_subscription(ImpulseCommand, topic, lambda _msg: None, lockstep.DATA_QOS)
        print('ready', flush=True)
        spin_until_interrupted(node)
        return
    try:
        publisher = node.create_publisher(ImpulseCommand, topic, lockstep.DATA_QOS)
        deadline = time.monotonic() + 30.0
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)                   # matched both ways (the reader's ACKNACKs can reach us)
        for _ in range(int(sys.argv[3])):
            start = time.monotonic()
            publisher.publish(ImpulseCommand())
            publisher.wait_for_all_acked(Duration(seconds=10.0))
            print(f'{(time.monotonic() - start) * 1e3:.3f}', flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
