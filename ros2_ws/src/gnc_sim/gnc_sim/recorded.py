"""Reading a run's recorded rows in a figures function (no rclpy): stamps, vectors, orbit states, plots,
and the rule every figures function keeps: it never dies on a bad trajectory.

A figures function that meets data it cannot use (an empty or one-row record, an escaping or
impacting trajectory, NaN) reports it instead of raising: the figure is null and
``figures['missing'][what]`` says why (``missing``, ``attempt``); ``guarded`` turns a figures body
into a ``compute(run_dir, records)`` that keeps what was computed before anything raised.

A row is a recorded message as ``msgconv.flatten`` gives it (or as read back from its CSV, where every
value is a string): nested fields joined with ``.``, stamps as integer ``sec`` and ``nanosec``.
"""

from __future__ import annotations

import functools
import sys
import traceback
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

NS_PER_S = 1_000_000_000


def stamp_s(row: Mapping[str, Any], field: str = 'header.stamp') -> float:
    """The time field ``field`` (a builtin_interfaces/Time) of a row [s], rounded once from exact ns."""
    return (int(row[f'{field}.sec']) * NS_PER_S + int(row[f'{field}.nanosec'])) / NS_PER_S


def vectors(rows, prefix: str) -> np.ndarray:
    """The 3-vector field ``prefix`` (``prefix.x``, ``.y``, ``.z``) of each row, (K, 3)."""
    return np.array([[float(r[f'{prefix}.{a}']) for a in 'xyz'] for r in rows], dtype=float).reshape(-1, 3)


def orbit_states(rows):
    """(t (K,) [s], rv (K, 6) [m, m/s, ECI]) of gnc_msgs/OrbitState rows, in time order."""
    rows = sorted(rows, key=stamp_s)
    t = np.array([stamp_s(r) for r in rows])
    return t, np.hstack([vectors(rows, 'position_eci_m'), vectors(rows, 'velocity_eci_mps')]).reshape(-1, 6)


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (figures are written to files only)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def missing(figures: dict, what: str, why: str, names=()) -> None:
    """Record that ``what`` could not be computed and why (``figures['missing'][what]``); each of
    ``names`` not yet set becomes None."""
    figures.setdefault('missing', {})[what] = why
    for name in names:
        figures.setdefault(name, None)


def _why(exc: BaseException) -> str:
    return f'{type(exc).__name__}: {exc}'


def attempt(figures: dict, what: str, function: Callable, *args, names=(), **kwargs):
    """``function(*args, **kwargs)``, or None with ``missing(figures, what, <the error>, names)`` if it
    raises (the traceback goes to stderr, the run's log)."""
    try:
        return function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - reported in the figures, not raised
        traceback.print_exc(file=sys.stderr)
        missing(figures, what, f'could not be computed: {_why(exc)}', names)
        return None


def guarded(body: Callable[[Path, Mapping[str, list], dict], Any]) -> Callable[[Any, Mapping[str, list]], dict]:
    """``compute(run_dir, records)`` from ``body(run_dir, records, figures)``, which fills ``figures``:
    if the body raises, the figures computed so far are returned with ``missing['figures']`` naming
    the error (and the traceback on stderr), never the exception."""
    @functools.wraps(body)
    def compute(run_dir, records: Mapping[str, list]) -> dict:
        figures: dict = {}
        try:
            body(Path(run_dir), records or {}, figures)
        except Exception as exc:  # noqa: BLE001 - reported in the figures, not raised
            traceback.print_exc(file=sys.stderr)
            missing(figures, 'figures', f'stopped before the end: {_why(exc)}')
        return figures
    return compute
