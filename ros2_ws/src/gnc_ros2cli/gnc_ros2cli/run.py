"""``ros2 run PKG EXE [args]``: find ``<prefix of PKG>/lib/PKG/EXE`` as ros2run does and exec it.

The executable replaces this process (``os.execv``), so its pid is the one the caller started
and signals (Ctrl-C, SIGTERM from an orchestrator) go straight to the node.
"""

from __future__ import annotations

import argparse
import difflib
import os
import shlex
import signal
import sys

from gnc_ros2cli.errors import CliError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. Command must be wrapped '
             "in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='Pass arbitrary arguments to the executable')


def package_prefix(package: str) -> str:
    """Install prefix of ``package`` from the ament index; CliError naming it if unknown."""
    from ament_index_python.packages import (PackageNotFoundError, get_package_prefix,
                                             get_packages_with_prefixes)
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if not prefixes:
        raise CliError(f"Package '{package}' not found: AMENT_PREFIX_PATH is empty (source "
                       'env.sh or the workspace install/setup.bash first)')
    try:
        return get_package_prefix(package)
    except (PackageNotFoundError, ValueError):
        pass
    known = sorted(get_packages_with_prefixes())
    close = difflib.get_close_matches(package, known, n=3)
    hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ''
    raise CliError(f"Package '{package}' not found{hint}; searched the {len(prefixes)} install "
                   'prefixes on AMENT_PREFIX_PATH')


def executables_in(base: str) -> list[str]:
    """Executable files under ``base`` (recursively, hidden folders skipped), sorted."""
    found = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for name in sorted(filenames):
            path = os.path.join(dirpath, name)
            if os.access(path, os.X_OK):
                found.append(path)
    return found


def find_executable(package: str, executable: str) -> str:
    """Path of ``executable`` in ``package`` (lib/<package>), or a CliError listing the choices."""
    base = os.path.join(package_prefix(package), 'lib', package)
    paths = executables_in(base)
    matches = [p for p in paths if os.path.basename(p) == executable]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise CliError('Multiple executables found:' + ''.join(f'\n- {p}' for p in matches))
    names = [os.path.basename(p) for p in paths]
    listing = ('its executables: ' + ', '.join(names)) if names else 'it has no executables'
    close = difflib.get_close_matches(executable, names, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ''
    raise CliError(f"No executable '{executable}' found in package '{package}'{hint}; "
                   f'{listing} (in {base})')


def exec_command(path: str, argv: list[str], prefix: str | None) -> list[str]:
    """The command line ``ros2 run`` executes: optional prefix, the executable, its args."""
    return (shlex.split(prefix) if prefix else []) + [path] + list(argv)


def restore_default_signals() -> None:
    """Undo what Python ignores at start-up (SIGPIPE, SIGXFSZ): ignored signals survive exec.

    subprocess does the same for its children (``restore_signals``), so the node sees the
    signals it would see under the real ``ros2 run``.
    """
    for name in ('SIGPIPE', 'SIGXFZ', 'SIGXFSZ'):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)


def main(args: argparse.Namespace) -> int:
    path = find_executable(args.package_name, args.executable_name)
    command = exec_command(path, args.argv, args.prefix)
    sys.stdout.flush()
    sys.stderr.flush()
    restore_default_signals()
    try:
        os.execvp(command[0], command)
    except OSError as error:
        raise CliError(f"cannot execute '{command[0]}': {error.strerror}") from None
    return 0  # not reached
