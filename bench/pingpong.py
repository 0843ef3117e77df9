"""One side of the raw round-trip benchmark: ``echo`` answers each /bench/ping on /bench/pong;
``ping`` sends the next ping when a pong comes back and prints the rate as JSON.

    python bench/pingpong.py echo|ping EXECUTOR [ROUND_TRIPS]

EXECUTOR is 'single' (rclpy's SingleThreadedExecutor) or 'events' (its EventsExecutor). Same
message type and QoS as /clock (rosgraph_msgs/Clock, reliable, keep-last 100), a lean loop of
``spin_once`` with a timeout (gnc_sim.lockstep.spin_node's loop).
"""

from __future__ import annotations

import json
import sys
import time

WARMUP = 200          # round trips before timing starts
START_TIMEOUT_S = 20.0


def main() -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from gnc_sim.lockstep import CLOCK_QOS, make_executor
    role, kind = sys.argv[1], sys.argv[2]
    count = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    rclpy.init()
    node = Node(f'bench_{role}')
    executor = make_executor(kind=kind)
    executor.add_node(node)
    out, back = ('/bench/ping', '/bench/pong') if role == 'ping' else ('/bench/pong',
                                                                      '/bench/ping')
    pub = node.create_publisher(Clock, out, CLOCK_QOS)
    state = {'n': 0, 't0': None, 'rate': None}

    def on_message(msg) -> None:
        if role == 'echo':
            pub.publish(msg)
            return
        state['n'] += 1
        if state['n'] == WARMUP:
            state['t0'] = time.perf_counter()
        if state['n'] == WARMUP + count:
            state['rate'] = count / (time.perf_counter() - state['t0'])
            return
        msg.clock.nanosec = state['n']
        pub.publish(msg)

    sub = node.create_subscription(Clock, back, on_message, CLOCK_QOS)
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        if role == 'ping':
            while pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    print(json.dumps({'error': 'echo side never connected'}), flush=True)
                    return 1
            time.sleep(0.2)
            pub.publish(Clock())
            while state['rate'] is None and rclpy.ok():
                executor.spin_once(timeout_sec=0.5)
            print(json.dumps({'executor': kind, 'round_trips': count,
                              'round_trips_per_s': state['rate']}), flush=True)
        else:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
