#!/usr/bin/env python3
"""Monte Carlo study of the detumbling gain (Avanzini & Giulietti, JGCD 2012, Sec. IV.B, Fig. 7).

    python tools/detumble_montecarlo.py [--out runs/montecarlo/] [--cases 1000]
        [--gains 0.25,0.5,0.75,1,1.25,1.5,1.75,2] [--seed 2012] [--inclination-deg 65]
        [--orbits 10] [--control-period S] [--saturation clip|scale] [--no-progress]
        [--chunk-cases 1000] [--workers N | --scheduler ADDRESS]

Runs, for each gain k_w / k-bar_w, the same --cases random initial conditions in batches
(gnc_core.detumble.montecarlo: |h0| = 0.37 kg m^2/s, random rate direction and attitude,
beta_m in [-pi, pi], start phase t0 in [-T/2, T/2]); shows a progress bar on stderr; writes into
--out: table.csv and table.md (mean and standard deviation of t95, tF, E per gain, with how many
cases reached each), cases.csv (every case and gain), montecarlo.png (like Fig. 7) and
parameters.json (every input, the sampling, wall times); prints the markdown table.

Each gain's batch is integrated --chunk-cases cases at a time. With --workers N (an embedded Dask
LocalCluster of N processes) or --scheduler ADDRESS (a running Dask cluster) the chunks run on the
workers (gnc_sim.campaign.detumble): the same numbers as without, bit for bit, so 100,000 cases
take the time of 100,000 / (N x 1000) chunks of 1000 (docs/campaigns.md).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gnc_core.detumble import montecarlo as mc

ROOT = Path(__file__).resolve().parent.parent


class ProgressBar:
    """A one-line progress bar on a stream (redrawn at most every 0.2 s)."""

    def __init__(self, stream=sys.stderr, width: int = 30):
        self.stream, self.width = stream, width
        self.start = time.monotonic()
        self.last = -1.0
        self.interval = 0.2 if getattr(stream, 'isatty', lambda: False)() else 5.0  # s between redraws

    def __call__(self, fraction: float, info: dict) -> None:
        now = time.monotonic()
        if fraction < 1.0 and now - self.last < self.interval:
            return
        self.last = now
        filled = int(round(self.width * fraction))
        elapsed = now - self.start
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 1e-3 else float('nan')
        detail = ''
        if info.get('t_s') is not None:
            detail = (f" gain {info['gain_index'] + 1}/{info['n_gains']} (k/k̄ = {info['gain_scale']:g}): "
                      f"t = {info['t_s'] / 5855.0:5.2f} orb, at rest {info['n_at_rest']}/{info['n_cases']}")
        self.stream.write(("\r" if self.interval < 1.0 else "") + f"[{'#' * filled}{'.' * (self.width - filled)}] {100 * fraction:5.1f} % "
                          f"{elapsed:6.0f} s, eta {eta:5.0f} s{detail}   " + ("" if self.interval < 1.0 else "\n"))
        if fraction >= 1.0 and self.interval < 1.0:
            self.stream.write('\n')
        self.stream.flush()


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1], formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument('--out', type=Path, default=ROOT / 'runs' / 'montecarlo', help='output folder')
    parser.add_argument('--cases', type=int, default=1000, help='cases per gain (default 1000)')
    parser.add_argument('--gains', default=','.join(f'{g:g}' for g in mc.DEFAULT_GAINS),
                        help='comma-separated k_w / k-bar_w values')
    parser.add_argument('--seed', type=int, default=2012)
    parser.add_argument('--inclination-deg', type=float, default=65.0, help='orbit inclination (unstated; 65 deg)')
    parser.add_argument('--orbits', type=float, default=10.0, help='simulated orbits per case at most')
    parser.add_argument('--angular-momentum', type=float, default=0.37, help='|h0| [kg m^2/s]')
    parser.add_argument('--control-period', type=float, default=None,
                        help='zero-order-hold control period [s] (default: continuous control)')
    parser.add_argument('--saturation', choices=('clip', 'scale'), default='clip')
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--chunk-cases', type=int, default=1000,
                        help='cases integrated as one batch (part of the numerics; default 1000)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None, help='run the chunks on a Dask LocalCluster of N processes')
    where.add_argument('--scheduler', default=None, help='run the chunks on this running Dask scheduler')
    return parser.parse_args(argv)


def compute(config, args):
    """The study: on Dask when --workers or --scheduler is given, else in this process."""
    if args.workers is None and args.scheduler is None:
        return mc.run(config, progress=None if args.no_progress else ProgressBar())
    from gnc_sim.campaign import detumble
    return detumble.run(config, workers=args.workers, scheduler=args.scheduler,
                        stream=None if args.no_progress else sys.stderr)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        gains = tuple(float(g) for g in args.gains.split(',') if g.strip())
        config = mc.MonteCarloConfig(n_cases=args.cases, gain_scales=gains, seed=args.seed,
                                     inclination_deg=args.inclination_deg, duration_orbits=args.orbits,
                                     angular_momentum=args.angular_momentum, control_period=args.control_period,
                                     saturation=args.saturation, chunk_cases=args.chunk_cases)
        if args.workers is not None and args.workers < 1:
            raise ValueError(f'--workers must be >= 1, got {args.workers}')
    except ValueError as error:
        print(f'detumble_montecarlo: {error}', file=sys.stderr)
        return 2
    result = compute(config, args)
    paths = mc.write_outputs(result, args.out, extra_parameters={'command': ' '.join(sys.argv)})
    print(mc.markdown_table(result.table()))
    print(f'\n{config.n_cases} cases x {len(gains)} gains in {result.wall_s:.1f} s; wrote '
          + ', '.join(str(p) for p in paths.values()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
