"""Reading a run's recorded rows in a figures function (no rclpy): stamps, vectors, orbit states, plots.

A row is a recorded message as ``msgconv.flatten`` gives it (or as read back from its CSV, where every
value is a string): nested fields joined with ``.``, stamps as integer ``sec`` and ``nanosec``.
"""

from __future__ import annotations

from typing import Any, Mapping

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
