"""Named random streams: ``stream(seed, name)`` is the generator of the stream ``name`` of ``seed``,
independent of every other name of the same seed (the name's CRC-32 is the spawn key). Adding a
stream, or drawing more from one, never changes the numbers of another.

Used by the Monte Carlo's sampling (:mod:`gnc_core.detumble.montecarlo`) and the sensor noise
(:mod:`gnc_core.detumble.sampled`); a module of its own so that both import it from below
rather than from each other.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The named random stream ``name`` of ``seed`` (independent of every other name)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(name.encode()),)))
