"""--in-process: every node of the scenario in this process, on one executor.

Each node is built from the ``NODE_CLASS`` of the module behind its console script, with the same
``--ros-args -r __node:=<name> --params-file <file>`` it would get as a process, so the numbers
are the same. All nodes then share this process's stdout and stderr: while the run lasts both go
to ``logs/in-process.log``, which is split by logger name into ``logs/<node>.log`` at the end.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import traceback
from pathlib import Path
from typing import Iterator

from gnc_sim.lockstep import refuse_undeclared

from . import processes, rundir, supervise
from .results import NodeRecord
from .scenario import Scenario, node_class
from .supervise import Outcome

COMBINED_LOG = 'in-process.log'


@contextlib.contextmanager
def captured_output(log_file: Path) -> Iterator[None]:
    """Send this process's fds 1 and 2 to ``log_file`` (C-level output of rcutils included)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(log_file, 'ab', buffering=0) as handle:
        os.dup2(handle.fileno(), 1)
        os.dup2(handle.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def split_log(combined: Path, out: Path, names: list[str]) -> None:
    """Write logs/<node>.log with the lines of ``combined`` whose logger is that node."""
    try:
        lines = combined.read_text(errors='replace').splitlines(keepends=True)
    except OSError:
        lines = []
    for name in names:
        pattern = re.compile(r'\[' + re.escape(name) + r'(\.[^\]]*)?\]')
        mine = [line for line in lines if pattern.search(line)]
        rundir.log_path(out, name).write_text(
            f'# lines of logs/{COMBINED_LOG} from logger {name!r} (--in-process run)\n'
            + ''.join(mine))


class InProcessHost:
    """Every node built from its module's ``NODE_CLASS`` in this process, on one executor."""

    IN_PROCESS = True

    def __init__(self, spec: Scenario, out: Path, params: dict[str, Path], context,
                 executor) -> None:
        self.spec = spec
        self.out = out
        self.params = params
        self.context = context
        self.executor = executor
        self.nodes: dict[str, object] = {}
        self._exits: list[tuple[str, str, int]] = []
        self._exit_codes: dict[str, int] = {}

    def start(self, names: list[str]) -> Outcome | None:
        for name in names:
            spec = self.spec.node(name)
            cls = node_class(spec.package, spec.executable, f'scenario.nodes.{name}')
            cli_args = ['--ros-args', '-r', f'__node:={name}',
                        '--params-file', str(self.params[name])]
            try:
                node = cls(cli_args=cli_args, context=self.context)
                try:
                    refuse_undeclared(node, spec.executable)   # as run_node does in a process
                except ValueError:
                    node.destroy_node()
                    raise
            except SystemExit as exc:
                return self._start_failed(name, f'exited with code {exc.code} at start-up')
            except Exception as exc:  # noqa: BLE001 - a node's bad parameter, reported
                if hasattr(exc, 'parameter'):   # gnc_sim's ParameterError: the message says it
                    print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
                else:
                    traceback.print_exc()
                return self._start_failed(name, f'failed at start-up: {exc}')
            # gnc_sim.lockstep.request_exit: flag the exit instead of raising SystemExit
            # through the executor; spin_once picks the flag up (as lockstep.spin_node does).
            node._gnc_exit_polled = True
            from gnc_sim.lockstep import node_started
            node_started(node)
            self.nodes[name] = node
            self.executor.add_node(node)
        return None

    def _start_failed(self, name: str, what: str) -> Outcome:
        self._exits.append((name, what, 1))
        return Outcome(False, name, f"node '{name}' {what}", supervise.NODE_EXIT, name)

    def sample_cpu(self) -> None:
        """Nothing per node: every node shares this process (results.json: orchestrator_cpu_s)."""

    def spin_once(self, timeout_s: float) -> None:
        try:
            self.executor.spin_once(timeout_sec=timeout_s)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
            self._ended(self._culprit(exc), f'code {code}', code)
        except Exception as exc:  # noqa: BLE001 - a node's callback failed: that node ended
            traceback.print_exc()
            self._ended(self._culprit(exc), f'an exception ({exc!r})', 1)
        for name, node in list(self.nodes.items()):
            code = getattr(node, '_gnc_exit_code', None)
            if code is not None:
                self._ended(name, f'code {code}', code)

    def _ended(self, name: str, how: str, code: int) -> None:
        if name in self._exit_codes:
            return
        self._exit_codes[name] = code
        self._exits.append((name, how, code))
        if name in self.nodes:
            self.interrupt([name])     # its final health counts, as run_node publishes them on exit
        node = self.nodes.pop(name, None)
        if node is not None:
            from gnc_sim import authority
            self.executor.remove_node(node)
            node.destroy_node()
            authority.release(node)

    def _culprit(self, exc: BaseException) -> str:
        """The node whose callback raised: the innermost frame whose ``self`` is (or holds) it."""
        by_id = {id(node): name for name, node in self.nodes.items()}
        found = None
        frame_tb = exc.__traceback__
        while frame_tb is not None:
            owner = frame_tb.tb_frame.f_locals.get('self')
            for candidate in (owner, getattr(owner, 'node', None), getattr(owner, '_node', None)):
                if id(candidate) in by_id:
                    found = by_id[id(candidate)]
                    break
            frame_tb = frame_tb.tb_next
        return found or 'in-process node'

    def exits(self) -> list[tuple[str, str, int]]:
        return list(self._exits)

    def exit_code(self, name: str) -> int | None:
        return self._exit_codes.get(name)

    def describe(self, name: str) -> str | None:
        code = self.exit_code(name)
        return None if code is None else f'code {code}'

    def interrupt(self, names: list[str]) -> None:
        """The end of these nodes' run, as a process's ``run_node`` ends it: each publishes its
        final health counts (``lockstep.node_finished``); ``stop`` then destroys them."""
        from gnc_sim.lockstep import node_finished
        for name in names:
            node = self.nodes.get(name)
            if node is not None and not getattr(node, '_gnc_finished', False):
                node._gnc_finished = True
                try:
                    node_finished(node)
                except Exception:  # noqa: BLE001 - reported, the others still finish
                    traceback.print_exc()

    def running(self, names: list[str]) -> list[str]:
        """Nothing runs on its own in-process (``interrupt`` finished them)."""
        return []

    def stop(self) -> None:
        from gnc_sim import authority
        for name, node in list(self.nodes.items()):
            self.executor.remove_node(node)
            node.destroy_node()
            del self.nodes[name]
        authority.release()

    def log_tail(self, name: str, lines: int = processes.LOG_TAIL_LINES) -> list[str]:
        """The last lines of the combined log (tracebacks carry no logger name)."""
        sys.stdout.flush()
        sys.stderr.flush()
        return processes.log_tail(self.out / 'logs' / COMBINED_LOG, lines)

    def node_records(self) -> list[NodeRecord]:
        return [NodeRecord(name=s.name, package=s.package, executable=s.executable,
                           pid=os.getpid(), exit_code=self._exit_codes.get(s.name),
                           stopped_by_orchestrator=s.name not in self._exit_codes,
                           log=str(rundir.log_path(self.out, s.name).relative_to(self.out)))
                for s in self.spec.nodes]
