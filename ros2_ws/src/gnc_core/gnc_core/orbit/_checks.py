"""Input checks shared by the orbit modules: clear ValueErrors that name the offending argument."""

from __future__ import annotations

import numpy as np


def as_vectors(value, name: str, size: int) -> np.ndarray:
    """Return ``value`` as a float array of shape (..., size); raise ValueError naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != size:
        raise ValueError(f'{name} must have shape (..., {size}), got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} contains NaN or Inf')
    return array


def as_finite(value, name: str) -> np.ndarray:
    """Return ``value`` as a float array with only finite entries; raise ValueError naming ``name``."""
    array = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} contains NaN or Inf')
    return array


def require(condition, message: str) -> None:
    """Raise ValueError(message) unless every entry of ``condition`` holds."""
    if not np.all(condition):
        raise ValueError(message)
