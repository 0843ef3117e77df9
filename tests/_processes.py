"""Node processes of one test: started as `ros2 run` starts them, logged, always stopped."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def executable(package: str, name: str | None = None) -> str:
    """The file `ros2 run PACKAGE NAME` executes (NAME defaults to the package's name)."""
    return str(Path(get_package_prefix(package)) / 'lib' / package / (name or package))


class NodeProcesses:
    """Processes of one test, each logging to ``<directory>/<name>.log``.

    On exit every process still running gets SIGINT, and is killed if it has not ended 5 s later,
    so no test leaves a node behind.
    """

    def __init__(self, directory: Path, env: dict[str, str]) -> None:
        self.directory = Path(directory)
        self.env = dict(env, RCUTILS_LOGGING_BUFFERED_STREAM='0')   # logs readable while running
        self.procs: dict[str, subprocess.Popen] = {}

    def spawn(self, name: str, args: list[str]) -> subprocess.Popen:
        with open(self.directory / f'{name}.log', 'w') as log:
            self.procs[name] = subprocess.Popen(args, env=self.env, stdout=log,
                                                stderr=subprocess.STDOUT)
        return self.procs[name]

    def log(self, name: str) -> str:
        return (self.directory / f'{name}.log').read_text()

    def code(self, name: str) -> int | None:
        return self.procs[name].poll()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        alive = [p for p in self.procs.values() if p.poll() is None]
        for proc in alive:
            proc.send_signal(signal.SIGINT)
        for proc in alive:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
