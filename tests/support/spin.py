"""What the long-running support scripts share: spin a node until told to stop."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException


def spin_until_interrupted(node) -> None:
    """Spin ``node`` until SIGINT (or the context's shutdown), then destroy it and shut rclpy down."""
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
