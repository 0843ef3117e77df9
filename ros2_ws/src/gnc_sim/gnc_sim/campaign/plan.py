"""What a campaign runs: seeds x a grid of swept parameter values, one graph run each (no rclpy, no Dask).

A run is named by its seed and swept values; its folder is ``DIR/runs/<seed>-<values>`` (``runs/3``
without sweeps, ``runs/3-first_order-0.5`` with two). Each run is exactly the command line
``python -m gnc_sim.orchestrator run SCENARIO --seed S --set ... --out FOLDER`` (``./gnc run``),
the fixed ``--set`` overrides first, then the swept ones, so that a swept value wins.
"""

from __future__ import annotations

import hashlib
import itertools
import re
import sys
from dataclasses import dataclass, field

import yaml

from gnc_sim.orchestrator.scenario import load_yaml

DEFAULT_SEED_NAME = 'default'     # the run's seed is the scenario's own (no --seed)
_UNSAFE = re.compile(r'[^A-Za-z0-9._+=-]+')
MAX_NAME = 80                     # longest folder name before a hash shortens it


class PlanError(ValueError):
    """A --seeds or --sweep that cannot be read (names the option)."""


def parse_seeds(text: str) -> list[int]:
    """'1-1000', '1,5,7', '1-3,10,20-22' -> the seeds in the order given, each once."""
    seeds: list[int] = []
    for part in str(text).split(','):
        part = part.strip()
        match = re.fullmatch(r'(\d+)(?:\s*-\s*(\d+))?', part)
        if not match:
            raise PlanError(f"--seeds {text!r}: expected seeds like 1-1000, 1,5,7 or 1-3,10 (bad part {part!r})")
        first, last = int(match[1]), int(match[2] if match[2] is not None else match[1])
        if last < first:
            raise PlanError(f'--seeds {text!r}: range {part!r} runs backwards')
        seeds.extend(s for s in range(first, last + 1) if s not in seeds)
    return seeds


def _split_top_level(raw: str) -> list[str]:
    """Split at commas outside brackets and quotes, so YAML list values ('[1, 2],[3, 4]') survive."""
    parts, depth, quote, current = [], 0, None, ''
    for char in raw:
        if quote:
            quote = None if char == quote else quote
        elif char in '\'"':
            quote = char
        elif char in '[{':
            depth += 1
        elif char in ']}':
            depth -= 1
        elif char == ',' and depth == 0:
            parts.append(current.strip())
            current = ''
            continue
        current += char
    parts.append(current.strip())
    return parts


@dataclass(frozen=True)
class Sweep:
    """One --sweep: a NODE.PARAM and its values, each kept as the YAML text the user wrote."""

    key: str
    texts: tuple[str, ...]

    @property
    def values(self) -> tuple:
        return tuple(load_yaml(t) for t in self.texts)


def parse_sweep(text: str) -> Sweep:
    """'guidance.process_model=paper,first_order' -> Sweep('guidance.process_model', ('paper', 'first_order'))."""
    key, sep, raw = str(text).partition('=')
    key = key.strip()
    if not sep or '.' not in key or not raw.strip():
        raise PlanError(f"--sweep {text!r}: expected NODE.PARAM=v1,v2,..., e.g. controller.gain=1.0e-4,2.0e-4")
    texts = tuple(_split_top_level(raw))
    for item in texts:
        if not item:
            raise PlanError(f'--sweep {text!r}: an empty value')
        try:
            load_yaml(item)
        except yaml.YAMLError:
            raise PlanError(f'--sweep {text!r}: value {item!r} is not valid YAML') from None
    if len(set(texts)) != len(texts):
        raise PlanError(f'--sweep {text!r}: a value is given twice')
    return Sweep(key, texts)


@dataclass(frozen=True)
class RunSpec:
    """One graph run of the campaign: a seed (None: the scenario's) and one value per sweep."""

    seed: int | None
    swept: tuple[tuple[str, str], ...] = ()      # (NODE.PARAM, YAML text) per sweep, in sweep order
    name: str = field(default='', compare=False)

    def overrides(self, fixed: tuple[str, ...] | list[str]) -> list[str]:
        """The --set strings of this run: the fixed ones, then the swept ones (which win)."""
        return list(fixed) + [f'{key}={text}' for key, text in self.swept]

    def swept_values(self) -> dict:
        return {key: load_yaml(text) for key, text in self.swept}

    def combination(self) -> str:
        """The sweep value combination as one label ('guidance.process_model=paper'; '' without sweeps)."""
        return ', '.join(f'{key}={text}' for key, text in self.swept)


def run_name(seed: int | None, swept: tuple[tuple[str, str], ...]) -> str:
    """Folder name '<seed>-<value>-<value>'; characters unsafe in a file name become '_', and an
    over-long name is cut and given a hash of the whole so that two runs never share a folder."""
    parts = [DEFAULT_SEED_NAME if seed is None else str(seed)] + [text for _, text in swept]
    name = _UNSAFE.sub('_', '-'.join(parts)).strip('_') or 'run'
    if len(name) > MAX_NAME:
        digest = hashlib.sha1('\0'.join(parts).encode()).hexdigest()[:10]
        name = f'{name[:MAX_NAME - 11]}-{digest}'
    return name


def plan(seeds: list[int | None], sweeps: list[Sweep]) -> list[RunSpec]:
    """Every seed times the grid of sweep values (the first sweep varies slowest, seeds fastest)."""
    keys = [s.key for s in sweeps]
    if len(set(keys)) != len(keys):
        raise PlanError(f'--sweep: a parameter is swept twice ({", ".join(keys)})')
    grid = list(itertools.product(*[s.texts for s in sweeps])) if sweeps else [()]
    runs, names = [], {}
    for values in grid:
        swept = tuple(zip(keys, values))
        for seed in seeds:
            name = run_name(seed, swept)
            if name in names:     # two value texts that sanitize alike ('a b' and 'a_b')
                name = f'{name}-{hashlib.sha1(repr((seed, swept)).encode()).hexdigest()[:8]}'
            names[name] = True
            runs.append(RunSpec(seed, swept, name))
    return runs


def run_command(scenario: str, spec: RunSpec, fixed: list[str] | tuple[str, ...], out: str,
                in_process: bool = False, python: str | None = None) -> list[str]:
    """The ``./gnc run`` command line of one run (``python -m gnc_sim.orchestrator run ...``)."""
    command = [python or sys.executable, '-m', 'gnc_sim.orchestrator', 'run', scenario]
    if spec.seed is not None:
        command += ['--seed', str(spec.seed)]
    command += ['--out', out, '--no-progress']
    if in_process:
        command.append('--in-process')
    for override in spec.overrides(fixed):
        command += ['--set', override]
    return command
