"""Monte Carlo detumbling benchmark (issue 4, Speed): 1000 case-B-like spacecraft (i = 65 deg,
|h0| = 0.37 kg m^2/s, random rate direction, attitude, beta_m and start phase, as in
gnc_core.detumble.montecarlo) for 10 orbits at one gain (k_w = k-bar_w), in one batch, with the
validated integrator settings (RK4, 0.1 rad of rotation per step at the batch's fastest rate, at
most 5 s; continuous control). Target: under 2 minutes on the 2-core machine.

    python bench/detumble_mc.py [--cases 1000] [--orbits 10] [--gain 1.0] [--repeats 1]

The run does not stop early when every case is at rest (the benchmark is of the full 10 orbits);
prints the wall time of each repetition, steps, and the cases' mean t_95 and t_F as a sanity check.
``uptime`` before and after says how loaded the machine was.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

from gnc_core.detumble import montecarlo as mc
from gnc_core.detumble.simulate import simulate


def load() -> str:
    return ' '.join(f'{x:.2f}' for x in os.getloadavg())


def once(cases: int, orbits: float, gain: float, seed: int = 2012) -> tuple[float, object]:
    config = mc.MonteCarloConfig(n_cases=cases, gain_scales=(gain,), seed=seed, duration_orbits=orbits)
    sample = mc.sample_cases(cases, seed)
    start = time.perf_counter()
    out = simulate(
        sample.omega0, sample.q0, np.asarray(config.moments), duration=orbits * config.period, radius=config.radius,
        period=config.period, inclination=math.radians(config.inclination_deg), beta_m=sample.beta_m_start,
        arg_lat0=sample.arg_lat0, dipole_model=config.dipole_model, gain_scale=gain, max_dipole=config.max_dipole,
        saturation=config.saturation, step_angle=config.step_angle, max_step=config.max_step,
    )
    return time.perf_counter() - start, out


def _mean(values) -> float:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else math.nan


def run(cases: int = 1000, orbits: float = 10.0, gain: float = 1.0, repeats: int = 1) -> list[float]:
    print(f'load average before: {load()}', flush=True)
    walls = []
    for index in range(repeats):
        wall, out = once(cases, orbits, gain)
        walls.append(wall)
        print(f'  run {index + 1}: {cases} cases x {orbits:g} orbits, k/k_bar = {gain:g}: {wall:.1f} s wall, '
              f'{out.n_steps} RK4 steps, {cases * out.n_steps / wall:.3g} case-steps/s; '
              f'mean t95 {_mean(out.t95_orbits):.3f}, mean tF {_mean(out.tF_orbits):.3f} orbits, '
              f'{int(np.isfinite(out.tF_orbits).sum())}/{cases} at rest', flush=True)
    median = statistics.median(walls)
    print(f'median wall {median:.1f} s for {cases} cases x {orbits:g} orbits (target < 120 s for 1000 x 10); '
          f'load average after: {load()}', flush=True)
    return walls


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--cases', type=int, default=1000)
    parser.add_argument('--orbits', type=float, default=10.0)
    parser.add_argument('--gain', type=float, default=1.0)
    parser.add_argument('--repeats', type=int, default=1)
    args = parser.parse_args(argv)
    run(args.cases, args.orbits, args.gain, args.repeats)
    return 0


if __name__ == '__main__':
    sys.exit(main())
