"""GA solve time per horizon of the rendezvous example (issue 3, Speed: under 1 s per horizon).

    python bench/ga_solve.py [--scenario rendezvous] [--seeds 5] [--variants paper,first_order,...]
                             [--json OUT.json]

The horizon problems are built exactly as the guidance node builds them: the node's own parameter
handling (``nmpc_guidance.node.guidance_config`` on a plain rclpy node given the scenario's
guidance section as its params file; nothing is spun or published) and reference design, then
``GuidancePlan.reference_problems``: each horizon at the reference's planned burn start
t_k - burn/2 (a mid-course re-solve of the scenario at its fraction of the last horizon), from the
reference's own states there (no plant, no graph). Each problem is solved with the node's GA
settings and GA stream (``horizon-k`` of the seed) for several seeds.

Variants: ``paper`` and ``first_order`` (process models, with the scenario's GA settings: the
paper's Z = 20 / D = 100 before the last horizon, Z = 100 / D = 200 in it, stall 50), and
``paper+polish`` / ``first_order+polish`` (``nmpc.FAST_HORIZON`` / ``FAST_FINAL`` + Levenberg-Marquardt
polish, not the paper's). Per horizon it prints the medians over seeds of the CPU and wall time of
``solve()``, the cost reached, generations and evaluations, and the time to build the problem.
``--json`` writes every seed's figures and solved impulse (to compare two versions of the code);
``--save-reference`` / ``--reference-file`` write and fly a given reference (the design's optimum
is degenerate in one impulse time, so round-off moves the designed reference: compare on one).
``uptime`` before and after says how loaded the machine was.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

VARIANTS = ('paper', 'first_order', 'paper+polish', 'first_order+polish')


def load() -> str:
    return ' '.join(f'{x:.2f}' for x in os.getloadavg())


def node_config(scenario: str = 'rendezvous', reference_file: str | None = None):
    """(GuidanceConfig, SmoothReference) of the scenario's guidance node, through the node's own code
    (``reference_file``: load this SmoothReference.summary() JSON instead, the node's reference.source file)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from gnc_sim.domain import acquire_domain
    from gnc_sim.orchestrator import load_scenario
    from nmpc_guidance.node import NmpcGuidanceNode, build_reference, guidance_config

    spec = load_scenario(scenario)
    params = spec.node_params(NmpcGuidanceNode.DEFAULT_NAME)
    if reference_file:
        params['reference'] = dict(params.get('reference', {}), source='file', file=str(Path(reference_file).resolve()))
    with tempfile.TemporaryDirectory() as folder, acquire_domain() as lease:
        path = Path(folder) / 'guidance.yaml'
        path.write_text(yaml.safe_dump({NmpcGuidanceNode.DEFAULT_NAME: {'ros__parameters': params}}))
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        try:
            node = Node(NmpcGuidanceNode.DEFAULT_NAME, context=context,
                        cli_args=['--ros-args', '--params-file', str(path)])
            try:
                config, reference_params = guidance_config(node)
            finally:
                node.destroy_node()
        finally:
            context.try_shutdown()
    return config, build_reference(config, reference_params)


def variant_config(config, variant: str):
    """The scenario's config with the variant's process model (and the fast GA + polish)."""
    from gnc_core.guidance import nmpc
    model_name, _, option = variant.partition('+')
    config = dataclasses.replace(config, model=dataclasses.replace(config.model, name=model_name))
    if option == 'polish':
        config = dataclasses.replace(config, horizon_ga=nmpc.FAST_HORIZON, final_ga=nmpc.FAST_FINAL, polish=True)
    return config


def solve_all(config, reference, seeds):
    """Per horizon k: a list over seeds of dicts (cpu_s, wall_s, build_s, cost, generations, evaluations, dv)."""
    from gnc_core.guidance import ga
    from nmpc_guidance import core

    rows = {}
    for seed in seeds:
        plan = core.GuidancePlan(reference, dataclasses.replace(config, seed=seed))
        build_start = time.perf_counter()
        problems = plan.reference_problems()
        build = (time.perf_counter() - build_start) / len(problems)
        for k, kind, problem, settings, stream in problems:
            cpu, wall = time.process_time(), time.perf_counter()
            solution = problem.solve(settings, rng=ga.make_rng(seed, stream), polish=config.polish)
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            rows.setdefault((k, kind), []).append(dict(
                seed=seed, cpu_s=cpu, wall_s=wall, build_s=build, cost=solution.cost,
                generations=solution.ga.generations, evaluations=solution.ga.evaluations,
                dv=solution.dv.tolist(), horizon_s=solution.horizon))
    return rows


def run(seeds=(1, 2, 3, 4, 5), variants=VARIANTS, scenario: str = 'rendezvous', json_out: str | None = None,
        reference_file: str | None = None, save_reference: str | None = None):
    print(f'load average before: {load()}', flush=True)
    config, reference = node_config(scenario, reference_file)
    if save_reference:
        Path(save_reference).write_text(json.dumps(reference.summary(), indent=1))
    print(f'scenario {scenario}: {reference.n_impulses} impulses at {[round(float(t), 1) for t in reference.impulse_times]} s;'
          f' GA {config.horizon_ga.population}/{config.horizon_ga.generations} then '
          f'{config.final_ga.population}/{config.final_ga.generations}, stall {config.final_ga.stall_generations}; '
          f'seeds {list(seeds)}; medians over seeds', flush=True)
    print(f'{"variant":<19} {"k":>2} {"kind":<8} {"cpu s":>7} {"wall s":>7} {"cost":>12} {"gens":>5} {"evals":>6}'
          f' {"build s":>7}', flush=True)
    everything = {}
    for variant in variants:
        rows = solve_all(variant_config(config, variant), reference, seeds)
        for (k, kind), runs in rows.items():
            med = {key: statistics.median(r[key] for r in runs)
                   for key in ('cpu_s', 'wall_s', 'cost', 'generations', 'evaluations', 'build_s')}
            print(f'{variant:<19} {k:>2} {kind:<8} {med["cpu_s"]:>7.3f} {med["wall_s"]:>7.3f} {med["cost"]:>12.6g} '
                  f'{med["generations"]:>5.0f} {med["evaluations"]:>6.0f} {med["build_s"]:>7.3f}', flush=True)
            everything[f'{variant}/{k}/{kind}'] = runs
        worst = max(statistics.median(r['cpu_s'] for r in runs) for runs in rows.values())
        print(f'{variant:<19} slowest horizon (median CPU): {worst:.3f} s', flush=True)
    print(f'load average after: {load()}', flush=True)
    if json_out:
        Path(json_out).write_text(json.dumps(everything, indent=1))
        print(f'per-seed figures: {json_out}')
    return everything


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='rendezvous')
    parser.add_argument('--seeds', type=int, default=5, help='seeds 1..N (default 5)')
    parser.add_argument('--variants', default=','.join(VARIANTS), help=f'comma-separated, of {VARIANTS}')
    parser.add_argument('--json', dest='json_out', help='write the per-seed figures here')
    parser.add_argument('--reference-file', help='fly this reference (SmoothReference.summary() JSON) instead of '
                        'designing it (to compare two versions of the code on the same problems)')
    parser.add_argument('--save-reference', help='write the reference flown to this JSON file')
    args = parser.parse_args(argv)
    variants = tuple(v for v in args.variants.split(',') if v)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or args.seeds < 1:
        parser.error(f'--variants must be of {VARIANTS} and --seeds >= 1')
    run(seeds=tuple(range(1, args.seeds + 1)), variants=variants, scenario=args.scenario, json_out=args.json_out,
        reference_file=args.reference_file, save_reference=args.save_reference)
    return 0


if __name__ == '__main__':
    sys.exit(main())
