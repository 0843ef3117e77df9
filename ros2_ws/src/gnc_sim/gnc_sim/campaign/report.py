"""A campaign's results: campaign.json (every run, the statistics), campaign.md (tables) and plots.

Statistics are over the runs that ended ok, per numeric figure and per sweep value combination,
each with the count of runs it is over (a figure missing or null in a run does not count):
count, median, p5 and p95 (p1 and p99 too when count >= 100), min and max (= the worst for a
figure where larger is worse, e.g. a miss distance). Percentiles are numpy's linear ones.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from gnc_sim.orchestrator.results import FINISHED, json_safe

SCHEMA_VERSION = 1
TAIL_PERCENTILES_FROM = 100      # p1 / p99 only when at least this many runs: fewer say nothing
MAX_KEY_FIGURES = 12             # tables and plots of at most this many figures
MAX_HISTOGRAM_SERIES = 8         # combinations overlaid in one histogram


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def statistics(values: list[float]) -> dict:
    """count, median, p5, p95, (p1, p99), min, max of the values."""
    data = np.asarray(values, dtype=float)
    out = {'count': int(data.size)}
    if not data.size:
        return out
    levels = [5, 95] + ([1, 99] if data.size >= TAIL_PERCENTILES_FROM else [])
    out['median'] = float(np.median(data))
    out.update({f'p{p}': float(np.percentile(data, p)) for p in sorted(levels)})
    out.update(min=float(data.min()), max=float(data.max()))
    return out


def combinations(runs: list[dict]) -> dict[str, dict]:
    """label -> {'swept': values, 'runs': [records]}, in the order the runs were planned."""
    groups: dict[str, dict] = {}
    for run in runs:
        groups.setdefault(run['combination'], {'swept': run['swept'], 'runs': []})['runs'].append(run)
    return groups


def summarize(runs: list[dict]) -> dict:
    """campaign.json's ``summary``: per combination, run counts and each numeric figure's statistics."""
    summary = {}
    for label, group in combinations(runs).items():
        ok = [r for r in group['runs'] if r['status'] in FINISHED]
        names = list(dict.fromkeys(k for r in ok for k, v in r['figures'].items() if _numeric(v)))
        summary[label or 'all'] = {
            'swept': group['swept'], 'runs': len(group['runs']), 'ok': len(ok),
            'failed': len(group['runs']) - len(ok),
            'figures': {name: statistics([r['figures'][name] for r in ok if _numeric(r['figures'].get(name))])
                        for name in names},
        }
    return summary


def key_figures(runs: list[dict], summary: dict) -> list[str]:
    """The scenario's summary figures (results.json ``summary``) that are numeric, else every
    numeric figure; at most MAX_KEY_FIGURES."""
    numeric = list(dict.fromkeys(n for s in summary.values() for n in s['figures']))
    named = next((r['summary_figures'] for r in runs if r['status'] in FINISHED and r['summary_figures']), [])
    chosen = [n for n in named if n in numeric] or numeric
    return chosen[:MAX_KEY_FIGURES]


def build(meta: dict, runs: list[dict]) -> dict:
    """The whole campaign.json document."""
    summary = summarize(runs)
    failed = [{'name': r['name'], 'seed': r['seed'], 'swept': r['swept'], 'reason': r['failure_reason']}
              for r in runs if r['status'] not in FINISHED]
    counts = {'planned': meta.get('planned', len(runs)), 'finished': len(runs),
              'ok': sum(r['status'] in FINISHED for r in runs),
              'ok_with_warnings': sum(r['status'] == 'ok_with_warnings' for r in runs), 'failed': len(failed),
              'skipped': sum(bool(r.get('skipped')) for r in runs)}
    return {'schema_version': SCHEMA_VERSION, **meta, 'counts': counts, 'key_figures': key_figures(runs, summary),
            'failed': failed, 'summary': summary, 'runs': runs}


def write_json(path: Path, document: dict) -> None:
    """Strict JSON, written atomically."""
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(json_safe(document), indent=2, allow_nan=False) + '\n')
    tmp.replace(path)


def _fmt(value: Any) -> str:
    if value is None:
        return '-'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def markdown(document: dict) -> str:
    """campaign.md: counts, one table per key figure (a row per sweep combination), failed runs."""
    c = document['counts']
    lines = [f"# Campaign: {document['scenario']}", '',
             f"{c['finished']} of {c['planned']} runs finished: {c['ok']} ok "
             f"({c.get('ok_with_warnings', 0)} of them with warnings), {c['failed']} failed "
             f"({c['skipped']} already done, skipped). Statistics over the ok runs; n = runs each is over.", '']
    if document.get('fixed'):
        lines += [f"Fixed overrides: {', '.join('`' + s + '`' for s in document['fixed'])}", '']
    tails = any(f.get('count', 0) >= TAIL_PERCENTILES_FROM for s in document['summary'].values()
                for f in s['figures'].values())
    stats_columns = ['median', 'p5', 'p95'] + (['p1', 'p99'] if tails else []) + ['min', 'max']
    for name in document['key_figures']:
        lines += [f'## {name}', '', '| sweep values | runs ok / all | n | '
                  + ' | '.join('worst (max)' if s == 'max' else s for s in stats_columns) + ' |',
                  '|---|---:|---:|' + '---:|' * len(stats_columns)]
        for label, group in document['summary'].items():
            stats = group['figures'].get(name, {'count': 0})
            lines.append(f"| {label} | {group['ok']} / {group['runs']} | {stats['count']} | "
                         + ' | '.join(_fmt(stats.get(s)) for s in stats_columns) + ' |')
        lines.append('')
    warned = [r for r in document['runs'] if r['status'] == 'ok_with_warnings']
    if warned:
        lines += ['## Runs with warnings', '', '| run | warnings (node: kind count) |', '|---|---|']
        lines += [f"| {r['name']} | " + '; '.join(f"{node}: " + ', '.join(f'{k} {n}' for k, n in kinds.items())
                                                  for node, kinds in (r.get('health_warnings') or {}).items())
                  + ' |' for r in warned]
        lines.append('')
    if document['failed']:
        lines += ['## Failed runs', '', '| run | reason |', '|---|---|']
        lines += [f"| {f['name']} | {f['reason']} |" for f in document['failed']]
        lines.append('')
    return '\n'.join(lines)


def _file_name(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9._=+-]+', '_', text).strip('_')


def plots(document: dict, out_dir: Path) -> list[Path]:
    """plots/hist-<figure>.png per key figure (one series per combination), and
    plots/<figure>-vs-<param>.png per key figure and swept parameter (runs, median, p5-p95)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out_dir.mkdir(parents=True, exist_ok=True)
    ok = [r for r in document['runs'] if r['status'] in FINISHED]
    params = [s['key'] for s in document.get('sweeps', [])]
    written = []
    for name in document['key_figures']:
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        groups = combinations(ok)
        for label, group in list(groups.items())[:MAX_HISTOGRAM_SERIES]:
            values = [r['figures'][name] for r in group['runs'] if _numeric(r['figures'].get(name))]
            if values:
                ax.hist(values, bins=min(50, max(5, len(values) // 5)), alpha=0.6, label=label or None)
        ax.set_xlabel(name)
        ax.set_ylabel('runs')
        if len(groups) > 1:
            ax.legend(fontsize=7)
        ax.set_title(f"{document['scenario']}: {name}")
        written.append(_save(fig, out_dir / f'hist-{_file_name(name)}.png', plt))
        written += [_versus(ok, name, param, out_dir, plt, document['scenario']) for param in params]
    return written


def _versus(ok: list[dict], name: str, param: str, out_dir: Path, plt, scenario: str) -> Path:
    """A figure against one swept parameter: every run, and median with p5-p95 per value."""
    values = list(dict.fromkeys(json.dumps(r['swept'][param]) for r in ok))
    numeric = all(_numeric(json.loads(v)) for v in values)
    position = {v: (json.loads(v) if numeric else i) for i, v in enumerate(values)}
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xs = [position[json.dumps(r['swept'][param])] for r in ok if _numeric(r['figures'].get(name))]
    ys = [r['figures'][name] for r in ok if _numeric(r['figures'].get(name))]
    ax.plot(xs, ys, '.', alpha=0.4, color='0.5', label='runs')
    for value in values:
        column = [y for x, y in zip(xs, ys) if x == position[value]]
        if column:
            stats = statistics(column)
            ax.errorbar([position[value]], [stats['median']], fmt='o', color='k',
                        yerr=[[stats['median'] - stats['p5']], [stats['p95'] - stats['median']]], capsize=4)
    if not numeric:
        ax.set_xticks(list(position.values()), [json.loads(v) if isinstance(json.loads(v), str) else v
                                                for v in values], rotation=20)
    ax.set_xlabel(param)
    ax.set_ylabel(name)
    ax.set_title(f'{scenario}: {name} (median, p5-p95)')
    return _save(fig, out_dir / f'{_file_name(name)}-vs-{_file_name(param)}.png', plt)


def _save(fig, path: Path, plt) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
