"""What the intruder scripts share (tests/support/intruder.py, ack_intruder.py): join a paused run,
resume its clock once the intruder's publishers are matched, intrude until SIGINT, say what was sent."""

from __future__ import annotations

import signal
import sys
import time
from typing import Callable

import rclpy


def resume_then_intrude(node, ready: Callable[[], bool], report: Callable[[], str]) -> None:
    """Spin ``node`` until ``ready()`` (its publishers matched; 60 s at most), resume the paused
    clock (``/clock/resume``), print ``resumed``, spin until SIGINT or SIGTERM, print ``report()``
    and exit 0."""
    from std_srvs.srv import Trigger
    stop = {'now': False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    client = node.create_client(Trigger, '/clock/resume')
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
        if ready() and client.service_is_ready():
            break
    future = client.call_async(Trigger.Request())
    while not future.done() and not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('resumed', flush=True)
    while not stop['now']:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(report(), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0)
