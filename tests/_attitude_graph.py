"""Helpers of the attitude node tests: node processes and an in-test lockstep participant.

The nodes under test run as real processes (the executables colcon installed), beside a real sim
clock; this test process joins the graph with a *tester* node that is itself a lockstep
participant and plays the other side (a scripted controller for the plant, a scripted plant for
the controller).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import yaml

from _processes import NodeProcesses, executable

NS = 1_000_000_000


def clock_params(end_s: float, participants: list[str], step_s: float = 0.2) -> dict:
    return {'mode': 'lockstep', 'step_s': step_s, 'start_s': 0.0, 'end_s': end_s,
            'ack_timeout_s': 8.0, 'startup_timeout_s': 30.0, 'participants': participants}


class Processes(NodeProcesses):
    """Node processes of one test, each with a params file and a log in ``directory``."""

    def __init__(self, directory: Path, env: dict[str, str]) -> None:
        super().__init__(directory, env)
        self.directory.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, package: str, exe: str | None, parameters: dict,
              remaps: tuple[str, ...] = ()):
        params = dict(parameters, use_sim_time=True)
        path = self.directory / f'{name}.yaml'
        path.write_text(yaml.safe_dump({name: {'ros__parameters': params}}))
        args = [executable(package, exe), '--ros-args', '-r', f'__node:={name}',
                '--params-file', str(path)]
        for remap in remaps:
            args += ['-r', remap]
        return self.spawn(name, args)


class GraphTester:
    """This process's node: a lockstep participant named ``tester`` with the given callbacks.

    ``on_tick(t_ns) -> bool`` as for ``LockstepParticipant``; subscriptions are added by the
    test through ``node``.
    """

    def __init__(self, domain_id: int, on_tick: Callable[[int], bool]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from gnc_sim import lockstep
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('tester', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.participant = lockstep.LockstepParticipant(self.node, on_tick)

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


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def vec(v) -> list[float]:
    return [v.x, v.y, v.z]
