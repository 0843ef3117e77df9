"""Command line: ``./gnc run [SCENARIO] [--out DIR] [--seed N] [--in-process] [--paused] [--set NODE.PARAM=VALUE]
[--foxglove [PORT]] [--foxglove-host HOST]``.

Exit codes: 0 ok; 1 the run failed (results.json names the culprit); 2 bad scenario or usage
(nothing was started); 130 / 143 interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import sys

from .live import DEFAULT_HOST, DEFAULT_PORT, LiveViewError
from .rundir import RunDirError
from .scenario import ScenarioError, load_scenario, scenarios_dir

USAGE_ERROR = 2
DEFAULT_SCENARIO = 'mission'   # the main job: detumble, online-designed rendezvous, hold


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog='gnc', description='Launch-free orchestrator of the GNC '
                                  'simulation: runs a scenario through its node graph.')
    verbs = top.add_subparsers(dest='verb', required=True, metavar='{run,check,list}')
    run = verbs.add_parser('run', help='run a scenario', description='Run a scenario: each node '
                           'as its own process (as ros2 run starts it), in a ROS domain of its '
                           'own; writes results.json, one CSV per recorded topic and the logs.')
    run.add_argument('scenario', nargs='?', default=DEFAULT_SCENARIO,
                     help=f'scenario name (scenarios/<name>.yaml) or path (default: {DEFAULT_SCENARIO})')
    run.add_argument('--out', metavar='DIR', help='output folder, must not exist or be empty '
                     '(default: runs/<scenario>-<UTC timestamp>)')
    run.add_argument('--seed', type=int, metavar='N', help="seed for every node's random "
                     "streams (overrides the scenario's)")
    run.add_argument('--in-process', action='store_true',
                     help='all nodes in this one process on one executor (same numbers)')
    run.add_argument('--paused', action='store_true',
                     help='start with the clock paused (everything connected, tick 0 not yet '
                     'published) and wait for a client to resume or step it (the service names '
                     'are printed)')
    run.add_argument('--no-progress', action='store_true', help='no progress lines on stderr')
    _add_set_option(run)
    _add_foxglove_options(run)
    check = verbs.add_parser('check', help='validate a scenario without starting anything: the file, '
                             "and every node's own start-up validation of its parameters (offline)")
    check.add_argument('scenario', nargs='?', default=DEFAULT_SCENARIO)
    _add_set_option(check)
    check.add_argument('--in-process', action='store_true',
                       help='also check that every node can be built in-process')
    verbs.add_parser('list', help='list the scenarios in scenarios/')
    return top


def _add_set_option(verb: argparse.ArgumentParser) -> None:
    verb.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                      help="override a node parameter of the scenario (repeatable; VALUE is YAML with "
                      "YAML 1.2 numbers, e.g. --set guidance.process_model=paper --set sim_clock.end_s=6e2); "
                      "a name the node does not declare is refused")


def _add_foxglove_options(verb: argparse.ArgumentParser) -> None:
    verb.add_argument('--foxglove', nargs='?', type=int, const=DEFAULT_PORT, metavar='PORT',
                      help='serve the run live to the Foxglove app over its WebSocket protocol '
                      f'on PORT (default {DEFAULT_PORT}; 0: any free port); docs/foxglove.md')
    verb.add_argument('--foxglove-host', default=DEFAULT_HOST, metavar='HOST',
                      help=f'address the live view binds to (default {DEFAULT_HOST}: this '
                      'machine only)')


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        if args.verb == 'list':
            return _list()
        if args.verb == 'check':
            return _check(args)
        return _run(args)
    except (ScenarioError, RunDirError, LiveViewError) as exc:
        print(f'gnc {args.verb}: error: {exc}', file=sys.stderr)
        return USAGE_ERROR


def _list() -> int:
    for path in sorted(scenarios_dir().glob('*.yaml')):
        try:
            description = load_scenario(path).description
        except ScenarioError as exc:
            description = f'(invalid: {exc})'
        print(f'{path.stem:20s} {description}')
    return 0


def _check(args) -> int:
    spec = load_scenario(args.scenario, in_process=args.in_process, overrides=args.set)
    for warning in spec.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    print(f"scenario '{spec.name}' ({spec.path}) is valid: nodes "
          f"{', '.join(n.name for n in spec.nodes)}; mode {spec.clock.mode}; "
          f'{spec.clock.ticks} ticks of {spec.clock.step_s} s')
    return 0


def _run(args) -> int:
    from . import results
    from .run import run_scenario
    result = run_scenario(args.scenario, out=args.out, seed=args.seed,
                          in_process=args.in_process, progress=not args.no_progress,
                          overrides=args.set, paused=args.paused, foxglove=args.foxglove,
                          foxglove_host=args.foxglove_host)
    for warning in result.results.get('warnings', []):
        print(f'warning: {warning}', file=sys.stderr)
    print(results.summary(result.results), file=sys.stderr)
    failure = result.results.get('failure')
    if failure and failure.get('log_tail'):
        print(f"last lines of {failure['log']}:", file=sys.stderr)
        for line in failure['log_tail']:
            print(f'  | {line}', file=sys.stderr)
    print(f"results: {result.run_dir / 'results.json'}")
    return result.exit_code
