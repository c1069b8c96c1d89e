"""Random Euclidean instances: the generator of the tests and benchmarks."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from figop_opt import __version__
from figop_opt._random import SeedLike, as_generator
from figop_opt.frontload import PAPER_FIG, Frontload
from figop_opt.instance import Instance

__all__ = ["random_euclidean"]


def random_euclidean(
    n: int,
    *,
    seed: SeedLike = 0,
    budget: float = 150.0,
    frontload: Frontload | None = None,
    end_mode: Literal["free", "fixed", "closed"] = "free",
    side: float = 100.0,
    reward_range: tuple[float, float] = (1.0, 10.0),
) -> Instance:
    """A random instance on points in a square, with Euclidean action costs.

    Parameters
    ----------
    n
        Number of nodes, the root included (``>= 1``).
    seed
        An int or a ``numpy.random.Generator``.
    budget
        The budget, in the unit of the square's side.
    frontload
        The frontloading function; ``Logistic(1, 50, 10)`` (the paper's) by default.
    end_mode
        ``"free"``, ``"fixed"`` (the path ends at node 1, as in the classic OP sets) or
        ``"closed"`` (the tour returns to the root).
    side
        Side of the square the points are drawn in (100 by default).
    reward_range
        Rewards are uniform in this closed range; the root's reward is 0.

    Returns
    -------
    Instance
        Node 0 is the root; ``meta`` records the generator and its arguments.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an int, got {n!r}")
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if end_mode == "fixed" and n < 2:
        raise ValueError(f"n must be >= 2 for end_mode='fixed', got {n}")
    if end_mode not in ("free", "fixed", "closed"):
        raise ValueError(f"end_mode must be 'free', 'fixed' or 'closed', got {end_mode!r}")
    if not (isinstance(side, (int, float)) and math.isfinite(side) and side > 0):
        raise ValueError(f"side must be positive and finite, got {side!r}")
    lo, hi = (float(x) for x in reward_range)
    if not (0 <= lo <= hi and math.isfinite(hi)):
        raise ValueError(f"reward_range must satisfy 0 <= low <= high, got {reward_range!r}")
    seed_meta = int(seed) if not isinstance(seed, np.random.Generator) else None
    rng = as_generator(seed)
    coords = rng.uniform(0.0, side, size=(int(n), 2))
    rewards = rng.uniform(lo, hi, size=int(n))
    rewards[0] = 0.0
    diff = coords[:, None, :] - coords[None, :, :]
    costs = np.sqrt((diff**2).sum(axis=-1))
    end = {"free": None, "fixed": 1, "closed": 0}[end_mode]
    return Instance(
        costs=costs,
        rewards=rewards,
        budget=budget,
        root=0,
        end=end,
        frontload=PAPER_FIG if frontload is None else frontload,
        coords=coords,
        meta={
            "generator": "figop_opt.generate.random_euclidean",
            "seed": seed_meta,
            "n": int(n),
            "side": float(side),
            "end_mode": end_mode,
            "version": __version__,
        },
    )
