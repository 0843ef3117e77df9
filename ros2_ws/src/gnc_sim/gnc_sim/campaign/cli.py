"""Command line: ``./gnc campaign SCENARIO [--seeds 1-100] [--sweep NODE.PARAM=v1,v2]... [--set ...]``.

Exit codes: 0 every run ok; 1 at least one run failed (campaign.json lists each with its reason);
2 bad options or scenario (nothing was started).
"""

from __future__ import annotations

import argparse
import sys

from gnc_sim.orchestrator.scenario import ScenarioError

from .plan import PlanError, parse_seeds

USAGE_ERROR = 2


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='gnc campaign', description='Many graph runs of a scenario over seeds and '
                                'parameter sweeps, on Dask; each run is one ./gnc run in a ROS domain of its own.')
    p.add_argument('scenario', help='scenario name (scenarios/<name>.yaml) or path')
    p.add_argument('--seeds', type=parse_seeds, metavar='SPEC', default=None,
                   help="seeds: 1-1000, 1,5,7 or mixed 1-3,10 (default: the scenario's own seed, one run)")
    p.add_argument('--sweep', action='append', default=[], metavar='NODE.PARAM=v1,v2,...',
                   help='swept parameter values (YAML each, as --set); several --sweep make a grid')
    p.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                   help='a fixed override for every run (as ./gnc run --set)')
    p.add_argument('--out', metavar='DIR', help='campaign folder; an existing one is resumed '
                   '(runs already ok are skipped); default runs/campaign-<scenario>-<UTC time>')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, metavar='N', help='worker processes of the embedded '
                       'Dask LocalCluster (one thread each; default: one per core)')
    where.add_argument('--scheduler', metavar='ADDRESS', help='use this running Dask scheduler '
                       '(tcp://host:port) and its workers, unchanged')
    where.add_argument('--serial', action='store_true', help='no Dask: every run in this process, one after another')
    p.add_argument('--retries', type=int, default=2, help='resubmissions of a task whose worker died or that '
                   'raised (default 2); a run that fails by itself is not retried')
    p.add_argument('--run-timeout', type=float, metavar='S', help='stop a run after S wall seconds (failed)')
    p.add_argument('--in-process', action='store_true', help='each run with --in-process (same numbers)')
    p.add_argument('--no-progress', action='store_true', help='no progress line on stderr')
    p.add_argument('--no-plots', action='store_true', help='no plots/ (campaign.json and campaign.md only)')
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.workers is not None and args.workers < 1 or args.retries < 0:
        print('gnc campaign: error: --workers must be >= 1 and --retries >= 0', file=sys.stderr)
        return USAGE_ERROR
    from .campaign import run_campaign
    try:
        document = run_campaign(args.scenario, seeds=args.seeds, sweeps=args.sweep, sets=args.set, out=args.out,
                                workers=args.workers, scheduler=args.scheduler, serial=args.serial,
                                retries=args.retries, in_process=args.in_process,
                                run_timeout_s=args.run_timeout, progress=not args.no_progress,
                                make_plots=not args.no_plots)
    except (PlanError, ScenarioError) as exc:
        print(f'gnc campaign: error: {exc}', file=sys.stderr)
        return USAGE_ERROR
    return 0 if document['counts']['failed'] == 0 else 1
