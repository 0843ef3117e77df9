"""Errors the ``ros2`` subset reports as one line on stderr (no traceback) with an exit code."""

from __future__ import annotations

# Exit codes: 1 = the command failed (unknown package, topic, field...), 2 = bad usage, as
# argparse and the real ros2cli use them; 128 + signal number when stopped by SIGINT (130,
# Ctrl-C) or SIGTERM (143), as a shell reports a process killed by these signals.
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

INSTALL_HINT = 'install ros2cli (apt install ros-jazzy-ros2cli) for the full command'


class CliError(Exception):
    """A failure with a message meant for the user and the process exit code."""

    def __init__(self, message: str, code: int = EXIT_FAILURE) -> None:
        super().__init__(message)
        self.code = code


def not_available(command: str) -> CliError:
    """Error for a real ros2cli command or verb this subset does not implement (exit 2)."""
    return CliError(f"'ros2 {command}' is not available in this workspace's ros2 subset; "
                    f'{INSTALL_HINT}', EXIT_USAGE)


class Stopped(Exception):
    """SIGINT or SIGTERM arrived; the command ends with exit code 128 + signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(f'stopped by signal {signum}')
        self.signum = signum
