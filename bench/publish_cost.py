"""What one rclpy publish costs (issue 8, "where a 0.2 s tick goes"): CPU and wall time of
``Publisher.publish`` of a gnc_msgs/AttitudeState (the attitude plant's state, DATA_QOS) to 0, 1
and 3 subscribers in other processes that only take the messages, over each of Fast DDS's
built-in transport sets (``FASTDDS_BUILTIN_TRANSPORTS``: DEFAULT = shared memory + UDPv4 here,
SHM, UDPv4), in a ROS domain of its own.

    python bench/publish_cost.py [--publishes 3000] [--repeats 3] [--readers 0,1,3] [--transports DEFAULT,SHM,UDPv4]

CPU is the publishing thread's (``time.thread_time``), wall its ``perf_counter`` span, both per
publish; medians over the repeats, run interleaved so that a change of load hits every variant.
A publish whose wall time is far above its CPU time was waiting: on 2 cores, for the readers it
woke. ``uptime`` before and after says how loaded the machine was.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lockstep import uptime  # noqa: E402  (bench/lockstep.py, next to this file)

TOPIC = '/bench/attitude_state'
WARMUP = 200
MATCH_TIMEOUT_S = 20.0
SETTLE_S = 1.0


def reader() -> int:
    """A subscriber process: take every message, do nothing with it."""
    import rclpy
    from rclpy.node import Node
    from gnc_msgs.msg import AttitudeState
    from gnc_sim.lockstep import DATA_QOS, make_executor
    rclpy.init()
    node = Node(f'bench_reader_{os.getpid()}')
    node.create_subscription(AttitudeState, TOPIC, lambda _msg: None, DATA_QOS)
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
    except Exception:        # shut down by SIGTERM at the end of the measurement
        pass
    return 0


def publisher(readers: int, publishes: int) -> tuple[float, float]:
    """(CPU us, wall us) per publish with ``readers`` subscriber processes matched."""
    import rclpy
    from rclpy.node import Node
    from gnc_msgs.msg import AttitudeState
    from gnc_sim.lockstep import DATA_QOS
    procs = [subprocess.Popen([sys.executable, __file__, '--reader']) for _ in range(readers)]
    try:
        rclpy.init()
        node = Node('bench_publisher')
        pub = node.create_publisher(AttitudeState, TOPIC, DATA_QOS)
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while pub.get_subscription_count() < readers:
            if time.monotonic() > deadline:
                raise RuntimeError(f'only {pub.get_subscription_count()} of {readers} readers matched')
            time.sleep(0.05)
        time.sleep(SETTLE_S)
        msg = AttitudeState()
        msg.header.frame_id = 'eci'
        for _ in range(WARMUP):
            pub.publish(msg)
        cpu0, wall0 = time.thread_time(), time.perf_counter()
        for index in range(publishes):
            msg.header.stamp.sec = index
            pub.publish(msg)
        cpu1, wall1 = time.thread_time(), time.perf_counter()
        rclpy.shutdown()
        return 1e6 * (cpu1 - cpu0) / publishes, 1e6 * (wall1 - wall0) / publishes
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=20)


def measure(readers: int, transports: str, publishes: int, env: dict) -> tuple[float, float]:
    """One measurement in a fresh process (its own DDS participant with ``transports``)."""
    env = dict(env, FASTDDS_BUILTIN_TRANSPORTS=transports)
    out = subprocess.run([sys.executable, __file__, '--publisher', str(readers), str(publishes)],
                         env=env, capture_output=True, text=True, timeout=120, check=True).stdout
    cpu, wall = out.split()[-2:]
    return float(cpu), float(wall)


def run(publishes: int = 3000, repeats: int = 3, readers=(0, 1, 3), transports=('DEFAULT', 'SHM', 'UDPv4')) -> dict:
    from gnc_sim.domain import acquire_domain
    print(f'uptime before: {uptime()}', flush=True)
    samples: dict[tuple[int, str], list[tuple[float, float]]] = {}
    with acquire_domain() as lease:
        env = lease.env(dict(os.environ))
        for rep in range(1, repeats + 1):
            for count in readers:
                for kind in transports:
                    cpu, wall = measure(count, kind, publishes, env)
                    samples.setdefault((count, kind), []).append((cpu, wall))
                    print(f'  [{rep}/{repeats}] {count} readers, {kind}: CPU {cpu:.1f} us, wall {wall:.1f} us',
                          flush=True)
    print(f'uptime after: {uptime()}', flush=True)
    medians = {key: (statistics.median(c for c, _ in v), statistics.median(w for _, w in v))
               for key, v in samples.items()}
    print(f'medians of {repeats}, per publish of {publishes}:')
    for (count, kind), (cpu, wall) in medians.items():
        print(f'  {count} readers, {kind:8s} CPU {cpu:6.1f} us   wall {wall:6.1f} us')
    return medians


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['--reader']:
        return reader()
    if argv[:1] == ['--publisher']:
        cpu, wall = publisher(int(argv[1]), int(argv[2]))
        print(f'{cpu:.3f} {wall:.3f}')
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--publishes', type=int, default=3000)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--readers', default='0,1,3', help='comma-separated reader counts')
    parser.add_argument('--transports', default='DEFAULT,SHM,UDPv4', help='FASTDDS_BUILTIN_TRANSPORTS values')
    args = parser.parse_args(argv)
    run(args.publishes, args.repeats, tuple(int(x) for x in args.readers.split(',')),
        tuple(args.transports.split(',')))
    return 0


if __name__ == '__main__':
    sys.exit(main())
