"""Child processes of a run: start each node as ``ros2 run`` would, watch them, stop them all.

Each node runs in a session of its own (a Ctrl-C in the terminal reaches only the orchestrator,
which then stops the nodes in order) and, where ``setpriv`` exists, with a parent-death signal,
so that no node outlives an orchestrator that was killed outright.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from .scenario import NodeSpec

# Grace periods of a stop [s, wall]: SIGINT, then SIGTERM, then SIGKILL.
SIGINT_GRACE_S = 3.0
SIGTERM_GRACE_S = 2.0
_SETPRIV = shutil.which('setpriv')


def node_command(spec: NodeSpec, params_file: Path) -> list[str]:
    """The command line ``ros2 run <pkg> <exe> --ros-args ...`` amounts to."""
    return [str(spec.path), '--ros-args', '-r', f'__node:={spec.name}',
            '--params-file', str(params_file)]


@dataclass
class NodeProcess:
    """One running node; ``returncode`` None while it runs."""

    name: str
    command: list[str]
    log_file: Path
    popen: subprocess.Popen
    started_monotonic: float
    stopping: bool = False
    exit_monotonic: float | None = None
    cpu_s: float | None = None          # user + system CPU seconds, as last sampled (sample_cpu)

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def returncode(self) -> int | None:
        code = self.popen.poll()
        if code is not None and self.exit_monotonic is None:
            self.exit_monotonic = time.monotonic()
        return code

    def running(self) -> bool:
        return self.returncode is None

    def sample_cpu(self) -> None:
        """Read the process's CPU time so far from /proc (kept once it has exited: the last sample)."""
        try:
            fields = Path(f'/proc/{self.popen.pid}/stat').read_text().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            return
        self.cpu_s = (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS

    def signal(self, signum: int) -> None:
        """Send ``signum`` to the node's whole process group (a no-op once it has exited)."""
        if self.running():
            try:
                os.killpg(self.popen.pid, signum)
            except ProcessLookupError:
                pass


_CLOCK_TICKS = os.sysconf('SC_CLK_TCK')


def start(spec: NodeSpec, params_file: Path, log_file: Path, env: dict[str, str]) -> NodeProcess:
    """Start one node with stdout and stderr going to ``log_file``."""
    command = node_command(spec, params_file)
    wrapped = [_SETPRIV, '--pdeathsig', 'TERM', '--'] + command if _SETPRIV else command
    with open(log_file, 'ab', buffering=0) as handle:
        handle.write(f"$ {' '.join(command)}\n".encode())
        popen = subprocess.Popen(wrapped, stdin=subprocess.DEVNULL, stdout=handle,
                                 stderr=subprocess.STDOUT, env=env, start_new_session=True)
    return NodeProcess(name=spec.name, command=command, log_file=log_file, popen=popen,
                       started_monotonic=time.monotonic())


def child_env(base: dict[str, str], ros_log_dir: Path) -> dict[str, str]:
    """Environment of every node: the run's domain (in ``base``), unbuffered, logs in the run."""
    env = dict(base)
    env['ROS_LOG_DIR'] = str(ros_log_dir)
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def stop_all(processes: list[NodeProcess], sigint_grace_s: float = SIGINT_GRACE_S,
             sigterm_grace_s: float = SIGTERM_GRACE_S) -> None:
    """Stop every process still running: SIGINT, SIGTERM, then SIGKILL after grace periods."""
    for signum, grace_s in ((signal.SIGINT, sigint_grace_s), (signal.SIGTERM, sigterm_grace_s),
                            (signal.SIGKILL, 5.0)):
        alive = [p for p in processes if p.running()]
        if not alive:
            return
        for proc in alive:
            proc.stopping = True
            proc.signal(signum)
            proc.signal(signal.SIGCONT)   # a stopped (SIGSTOP) process must see it too
        _wait(alive, grace_s)


def _wait(processes: list[NodeProcess], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(p.running() for p in processes):
        time.sleep(0.02)


def describe_exit(code: int) -> str:
    """'code 7' or 'signal SIGSEGV' for a Popen return code."""
    if code < 0:
        try:
            return f'signal {signal.Signals(-code).name}'
        except ValueError:
            return f'signal {-code}'
    return f'code {code}'


LOG_TAIL_LINES = 12


def log_tail(path: Path, lines: int = LOG_TAIL_LINES) -> list[str]:
    """The last ``lines`` lines of a log file (empty if there is none)."""
    try:
        text = path.read_text(errors='replace')
    except OSError:
        return []
    return text.rstrip('\n').splitlines()[-lines:]
