"""Seed handling: an int or a ``numpy.random.Generator``, converted once, no global state."""

from __future__ import annotations

import numpy as np

__all__ = ["SeedLike", "as_generator"]

SeedLike = int | np.random.Generator


def as_generator(seed: SeedLike, field: str = "seed") -> np.random.Generator:
    """A ``Generator`` from an int seed (``>= 0``) or the Generator itself.

    Raises
    ------
    TypeError
        If ``seed`` is neither.
    ValueError
        If the int is negative.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{field} must be an int or numpy.random.Generator, got {seed!r}")
    if seed < 0:
        raise ValueError(f"{field} must be >= 0, got {seed}")
    return np.random.default_rng(int(seed))
