"""results.json: the documented outcome of a run (schema in docs/results.md; no rclpy)."""

from __future__ import annotations

import datetime as dt
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .scenario import Scenario
from .supervise import Outcome

SCHEMA_VERSION = 1
# The statuses of a run that finished (reached end_s, figures computed): 'ok', or
# 'ok_with_warnings' when a node counted a warning (a rejection or a fallback; ``health``).
FINISHED = ('ok', 'ok_with_warnings')


@dataclass
class NodeRecord:
    """What results.json says about one node."""

    name: str
    package: str
    executable: str
    pid: int | None = None
    exit_code: int | None = None
    stopped_by_orchestrator: bool = False
    log: str = ''
    cpu_s: float | None = None      # CPU seconds of its process (multi-process runs; sampled every flush)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class RunFacts:
    """Everything measured during a run that goes into results.json."""

    run_dir: Path
    domain_id: int
    in_process: bool
    started_utc: dt.datetime
    finished_utc: dt.datetime | None = None
    wall_time_s: float = 0.0
    sim_time_s: float | None = None
    ticks: int = 0
    ticking_wall_s: float | None = None   # from the first tick to the last [s]
    phases_s: dict[str, float | None] = field(default_factory=dict)
    orchestrator_cpu_s: float | None = None   # CPU seconds of the orchestrator process (recorder; every node when in-process)
    nodes: list[NodeRecord] = field(default_factory=list)
    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    bags: dict[str, dict[str, Any]] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    log_tail: list[str] = field(default_factory=list)
    health: dict[str, dict[str, Any]] = field(default_factory=dict)   # node -> gnc_sim.health entry


def iso_utc(moment: dt.datetime | None) -> str | None:
    return None if moment is None else moment.astimezone(dt.timezone.utc).isoformat(
        timespec='milliseconds').replace('+00:00', 'Z')


def build(scenario: Scenario, facts: RunFacts, outcome: Outcome, exit_code: int) -> dict:
    """The results.json document (key order as documented)."""
    clock = scenario.clock
    rate = (facts.ticks - 1) / facts.ticking_wall_s if facts.ticking_wall_s else None
    results: dict[str, Any] = {
        'schema_version': SCHEMA_VERSION,
        'scenario': scenario.name,
        'scenario_file': str(scenario.path),
        'description': scenario.description,
        'status': status(outcome, facts.health),
        'exit_code': exit_code,
        'seed': scenario.seed,
        'mode': clock.mode,
        'in_process': facts.in_process,
        'domain_id': facts.domain_id,
        'started_utc': iso_utc(facts.started_utc),
        'finished_utc': iso_utc(facts.finished_utc),
        'wall_time_s': round(facts.wall_time_s, 6),
        'phases_s': {k: None if v is None else round(v, 6) for k, v in facts.phases_s.items()},
        'orchestrator_cpu_s': facts.orchestrator_cpu_s,
        'sim_time_s': facts.sim_time_s,
        'start_s': clock.start_s,
        'end_s': clock.end_s,
        'step_s': clock.step_s,
        'ticks': facts.ticks,
        'ticks_per_s': None if rate is None else round(rate, 3),
        'nodes': [n.as_dict() for n in facts.nodes],
        'records': facts.records,
        'bags': facts.bags,
        'figures': facts.figures,
        'summary': key_figures(facts.figures, scenario.summary),
        'warnings': facts.warnings,
        'health': {node: facts.health[node] for node in sorted(facts.health)},
    }
    if not outcome.ok:
        results['failure'] = {'culprit': outcome.culprit, 'reason': outcome.reason,
                              'kind': outcome.kind, 'sim_time_s': facts.sim_time_s,
                              'log': _log_of(facts, outcome.log_node),
                              'log_tail': facts.log_tail}
    return results


def status(outcome: Outcome, health: dict[str, dict[str, Any]]) -> str:
    """'failed', else 'ok_with_warnings' when any node counted a warning, else 'ok'."""
    if not outcome.ok:
        return 'failed'
    return 'ok_with_warnings' if health_warnings(health) else 'ok'


def health_warnings(health: dict[str, dict[str, Any]]) -> dict[str, dict[str, int]]:
    """node -> {kind: count} of the warnings only (nodes without any left out)."""
    return {node: dict(entry['warnings']) for node, entry in sorted(health.items())
            if entry.get('warnings')}


def _log_of(facts: RunFacts, node: str | None) -> str | None:
    return next((n.log for n in facts.nodes if n.name == node), None)


def json_safe(value: Any) -> Any:
    """NaN and infinities -> None, numpy scalars -> Python, tuples -> lists (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, 'item') and not isinstance(value, (str, bytes)):
        try:
            value = value.item()
        except (TypeError, ValueError):
            pass
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Path):
        return str(value)
    return repr(value)


def write(path: Path, results: dict) -> None:
    """Write atomically (a reader never sees half a file)."""
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(json_safe(results), indent=2, allow_nan=False) + '\n')
    tmp.replace(path)


SUMMARY_DEFAULT_COUNT = 12   # scalar figures printed when the scenario names none


def key_figures(figures: dict | None, names: tuple[str, ...] | None) -> dict[str, Any]:
    """The figures the end-of-run summary shows: those the scenario names (missing ones as None),
    else the first scalar ones (numbers, booleans, short strings)."""
    figures = figures or {}
    if names is not None:
        return {name: figures.get(name) for name in names}
    scalars = {k: v for k, v in figures.items()
               if isinstance(v, (int, float, bool)) or (isinstance(v, str) and len(v) <= 40)}
    return dict(list(scalars.items())[:SUMMARY_DEFAULT_COUNT])


def _format_figure(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    return 'n/a' if value is None else str(value)


def summary(results: dict) -> str:
    """For the terminal: 'run ok: ...' or 'run failed: <reason>', then the key figures, one per line."""
    if results['status'] in FINISHED:
        word = 'ok' if results['status'] == 'ok' else 'ok with warnings'
        head = (f"run {word}: {results['ticks']} ticks, sim {results['sim_time_s']:.3f} s in "
                f"{results['wall_time_s']:.2f} s wall")
    else:
        head = f"run failed: {results['failure']['reason']}"
    lines = [f'  {name} = {_format_figure(value)}' for name, value in (results.get('summary') or {}).items()]
    return '\n'.join([head] + lines + health_lines(results.get('health') or {}))


def health_lines(health: dict[str, dict[str, Any]]) -> list[str]:
    """The end-of-run summary's warning lines: one per node with warnings, senders named."""
    lines = []
    for node, kinds in health_warnings(health).items():
        senders = health[node].get('senders') or {}
        parts = []
        for kind, n in kinds.items():
            by = senders.get(kind)
            who = f" (from {', '.join(f'{s} {c}' for s, c in sorted(by.items()))})" if by else ''
            parts.append(f'{kind} {n}{who}')
        lines.append(f"  warning: {node}: {', '.join(parts)}")
    return lines
