"""Small-vector kernels for (..., 3) arrays, several times faster than ``np.cross`` for small batches."""

from __future__ import annotations

import numpy as np


def cross(a, b) -> np.ndarray:
    """a x b over the last axis (length 3), broadcasting the leading axes."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def dot(a, b) -> np.ndarray:
    """a . b over the last axis, keeping it as length 1 (for broadcasting against vectors)."""
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1, keepdims=True)
