"""The default host of a run's nodes: one process each (see inprocess.py for the other).

A host has this small interface, used by ``run._Run``: ``start(names) -> Outcome | None``,
``spin_once(timeout_s)``, ``exits() -> [(node, how, code)]`` (nodes that ended on their own, in
order), ``exit_code(node)``, ``describe(node)``, ``interrupt(names)``, ``stop()``,
``log_tail(node)``, ``node_records()``.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

from . import processes, rundir
from .processes import NodeProcess
from .results import NodeRecord
from .scenario import Scenario
from .supervise import Outcome


class ProcessHost:
    """Each node is its own process: the executable ``ros2 run`` starts, logs in logs/."""

    IN_PROCESS = False

    def __init__(self, spec: Scenario, out: Path, params: dict[str, Path], context,
                 executor) -> None:
        self.spec = spec
        self.out = out
        self.params = params
        self.executor = executor
        self.env = processes.child_env(dict(os.environ), out / 'logs' / 'ros')
        self.procs: dict[str, NodeProcess] = {}

    def start(self, names: list[str]) -> Outcome | None:
        for name in names:
            self.procs[name] = processes.start(self.spec.node(name), self.params[name],
                                               rundir.log_path(self.out, name), self.env)
        return None

    def sample_cpu(self) -> None:
        """Each node process's CPU time so far (results.json: nodes[].cpu_s)."""
        for proc in self.procs.values():
            if proc.returncode is None:
                proc.sample_cpu()

    def spin_once(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def exits(self) -> list[tuple[str, str, int]]:
        ended = [p for p in self.procs.values() if p.returncode is not None and not p.stopping]
        ended.sort(key=lambda p: p.exit_monotonic)
        return [(p.name, processes.describe_exit(p.returncode), p.returncode) for p in ended]

    def exit_code(self, name: str) -> int | None:
        proc = self.procs.get(name)
        return None if proc is None else proc.returncode

    def describe(self, name: str) -> str | None:
        code = self.exit_code(name)
        return None if code is None else processes.describe_exit(code)

    def interrupt(self, names: list[str]) -> None:
        """SIGINT to these nodes (the first step of a stop; ``stop`` finishes it)."""
        for name in names:
            proc = self.procs.get(name)
            if proc is not None and proc.running():
                proc.stopping = True
                proc.signal(signal.SIGINT)

    def running(self, names: list[str]) -> list[str]:
        """Those of ``names`` whose process still runs."""
        return [n for n in names if n in self.procs and self.procs[n].running()]

    def stop(self) -> None:
        processes.stop_all(list(self.procs.values()))

    def log_tail(self, name: str, lines: int = processes.LOG_TAIL_LINES) -> list[str]:
        """The last lines of the node's log file."""
        return processes.log_tail(rundir.log_path(self.out, name), lines)

    def node_records(self) -> list[NodeRecord]:
        records = []
        for spec in self.spec.nodes:
            proc = self.procs.get(spec.name)
            records.append(NodeRecord(
                name=spec.name, package=spec.package, executable=spec.executable,
                pid=proc.pid if proc else None, exit_code=proc.returncode if proc else None,
                stopped_by_orchestrator=bool(proc and proc.stopping), cpu_s=proc.cpu_s if proc else None,
                log=str(rundir.log_path(self.out, spec.name).relative_to(self.out))))
        return records
