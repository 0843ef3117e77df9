"""Cost of command authority per message: gnc_sim.authority.AuthorizedSubscription (a second
reader taken through rcl with the publisher's gid) against a plain subscription, one process,
the EventsExecutor, gnc_msgs/DipoleCommand over DDS, N messages one at a time (each published
once the previous one was handled, as lockstep does). Prints CPU microseconds per message.

    python bench/authority.py [N]
"""

from __future__ import annotations

import sys
import time


def measure(n: int, allowed: str) -> float:
    import rclpy
    from gnc_msgs.msg import DipoleCommand
    from gnc_sim import authority, lockstep
    context = rclpy.Context()
    rclpy.init(context=context)
    sender = rclpy.create_node('detumble_ctrl', context=context)
    receiver = rclpy.create_node('bench_receiver', context=context)
    got = []
    authority.AuthorizedSubscription(receiver, DipoleCommand, '/bench/dipole_command', lockstep.DATA_QOS, allowed,
                                     lambda msg, ok, who: got.append(ok))
    pub = sender.create_publisher(DipoleCommand, '/bench/dipole_command', lockstep.DATA_QOS)
    executor = lockstep.make_executor(context)
    executor.add_node(sender)
    executor.add_node(receiver)
    while pub.get_subscription_count() < (1 if allowed == '*' else 2):
        executor.spin_once(timeout_sec=0.05)
    msg = DipoleCommand()
    msg.header.frame_id = 'body'
    start = time.process_time()
    for k in range(n):
        msg.header.stamp.sec = k
        pub.publish(msg)
        while len(got) <= k:
            executor.spin_once(timeout_sec=0.1)
    cpu = time.process_time() - start
    assert all(got) and len(got) == n
    authority.release()
    executor.shutdown()
    context.try_shutdown()
    return cpu / n * 1e6


def main() -> None:
    import os
    from gnc_sim.domain import acquire_domain
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    with acquire_domain() as lease:           # a ROS domain of its own
        os.environ.update(lease.env())
        for allowed in ('*', 'detumble_ctrl', '*', 'detumble_ctrl'):
            label = 'plain subscription (any sender)' if allowed == '*' else 'authorized (commander checked)'
            print(f'{label}: {measure(n, allowed):.1f} us CPU per message (publish + take, one process)',
                  flush=True)


if __name__ == '__main__':
    main()
