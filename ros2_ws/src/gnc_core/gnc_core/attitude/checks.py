"""Input checks shared by the attitude and detumbling core: each raises ValueError naming the argument."""

from __future__ import annotations

import numpy as np


def finite_array(name: str, value, last_dim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float array; raise if it holds NaN/inf or its last axis is not ``last_dim``."""
    array = np.asarray(value, dtype=float)
    if last_dim is not None and (array.ndim == 0 or array.shape[-1] != last_dim):
        raise ValueError(f'{name} must have a last axis of length {last_dim}, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite (no NaN or inf)')
    return array


def positive_array(name: str, value) -> np.ndarray:
    """Return ``value`` as a finite float array; raise unless every element is > 0."""
    array = finite_array(name, value)
    if np.any(array <= 0.0):
        raise ValueError(f'{name} must be > 0, got {value!r}')
    return array


def nonnegative_array(name: str, value) -> np.ndarray:
    """Return ``value`` as a finite float array; raise unless every element is >= 0."""
    array = finite_array(name, value)
    if np.any(array < 0.0):
        raise ValueError(f'{name} must be >= 0, got {value!r}')
    return array


def nonzero_vectors(name: str, value) -> tuple[np.ndarray, np.ndarray]:
    """Return (vectors, norms) for finite (..., 3) vectors; raise if any has zero length."""
    vectors = finite_array(name, value, last_dim=3)
    norms = np.linalg.norm(vectors, axis=-1)
    if np.any(norms == 0.0):
        raise ValueError(f'{name} must not contain zero vectors')
    return vectors, norms
