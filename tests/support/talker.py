#!/usr/bin/env python3
"""Test talker: publishes gnc_msgs/AttitudeState on a timer, with values a test can predict.

Message k (k = 0, 1, ...) has ``header.stamp`` = k * 50 ms, ``header.frame_id`` = 'body',
``angular_velocity_body_radps`` = (0.1, -0.2, k) rad/s, ``magnetic_field_body_t`` =
(2e-5, 0, -4e-5) T and the identity quaternion. Parameters: ``topic`` (default
``/talker/attitude_state``) and ``rate_hz`` (publish rate [Hz], default 20, > 0).
Standard ``--ros-args`` (remaps, ``__node:=``) work as on any node. Prints ``ready`` on stdout
once its publisher exists; exits 0 on Ctrl-C.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from gnc_msgs.msg import AttitudeState


def attitude_message(k: int) -> AttitudeState:
    """The k-th message of the sequence described in the module docstring."""
    msg = AttitudeState()
    msg.header.stamp.sec, nanosec_ms = divmod(k * 50, 1000)
    msg.header.stamp.nanosec = nanosec_ms * 1_000_000
    msg.header.frame_id = 'body'
    msg.q_orbit_to_body.w = 1.0
    msg.angular_velocity_body_radps.x = 0.1
    msg.angular_velocity_body_radps.y = -0.2
    msg.angular_velocity_body_radps.z = float(k)
    msg.magnetic_field_body_t.x = 2e-5
    msg.magnetic_field_body_t.z = -4e-5
    return msg


class Talker(Node):
    """Publishes ``attitude_message(k)`` at ``rate_hz``."""

    def __init__(self, **kwargs) -> None:
        super().__init__('talker', **kwargs)
        topic = self.declare_parameter('topic', '/talker/attitude_state').value
        rate_hz = self.declare_parameter('rate_hz', 20.0).value
        if not rate_hz > 0.0:
            raise ValueError(f"parameter 'rate_hz' must be > 0 Hz, got {rate_hz}")
        self._count = 0
        self._pub = self.create_publisher(AttitudeState, topic, 10)
        self.create_timer(1.0 / rate_hz, self._publish)

    def _publish(self) -> None:
        if not self.context.ok():  # SIGTERM shut the context down; spin is about to return
            return
        self._pub.publish(attitude_message(self._count))
        self._count += 1


def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = Talker()
        print('ready', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
