"""This test process's own node in a graph under test: a context, a node, an executor."""

from __future__ import annotations

import time


class TestProcessNode:
    """A node of the test process in the leased domain; subclasses add publishers and callbacks.

    Spun only from the test's own thread through ``spin_until``; ``close`` releases everything.
    """

    __test__ = False   # a helper, not a test class (its name starts with "Test")

    def __init__(self, domain_id: int, name: str, sim_time: bool = False) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        overrides = [Parameter('use_sim_time', Parameter.Type.BOOL, True)] if sim_time else []
        self.node = Node(name, context=self.context, parameter_overrides=overrides)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()
