"""Random instances: uniform Euclidean ones (the tests and benchmarks), and clustered,
heavy-tailed, asymmetric ones shaped as a robot's."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from figop_opt import __version__
from figop_opt._checks import check_node_count
from figop_opt._random import SeedLike, as_generator
from figop_opt.frontload import PAPER_FIG, Frontload
from figop_opt.instance import Instance

__all__ = ["random_clustered", "random_euclidean"]


def _check_size(n: object, end_mode: str) -> None:
    """The node count and end mode every generator takes, checked."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an int, got {n!r}")
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if end_mode == "fixed" and n < 2:
        raise ValueError(f"n must be >= 2 for end_mode='fixed', got {n}")
    if end_mode not in ("free", "fixed", "closed"):
        raise ValueError(f"end_mode must be 'free', 'fixed' or 'closed', got {end_mode!r}")
    check_node_count(int(n), "n")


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
    return _random_euclidean(
        n,
        seed=seed,
        budget=budget,
        frontload=frontload,
        end_mode=end_mode,
        side=side,
        reward_range=reward_range,
    )


def _random_euclidean(
    n: int,
    *,
    seed: SeedLike = 0,
    budget: float = 150.0,
    frontload: Frontload | None = None,
    end_mode: Literal["free", "fixed", "closed"] = "free",
    side: float = 100.0,
    reward_range: tuple[float, float] = (1.0, 10.0),
) -> Instance:
    """The work of :func:`random_euclidean`, whose docstring gives the arguments and the result."""
    _check_size(n, end_mode)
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
    with np.errstate(over="ignore"):
        costs = np.sqrt((diff**2).sum(axis=-1))
    if not np.all(np.isfinite(costs)):
        raise ValueError(f"side {side!r} gives costs past a float's range")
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


def _check_clustered(
    n: int,
    end_mode: str,
    side: float,
    spread: float,
    tail: float,
    asymmetry: float,
    clusters: int | None,
) -> None:
    """:func:`random_clustered`'s arguments checked, each error naming its argument."""
    _check_size(n, end_mode)
    for name, value, low in (("side", side, 0.0), ("spread", spread, 0.0), ("tail", tail, 0.0)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{name} must be a number, got {value!r}")
        if not (math.isfinite(value) and value > low):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if isinstance(asymmetry, bool) or not isinstance(asymmetry, (int, float)):
        raise TypeError(f"asymmetry must be a number, got {asymmetry!r}")
    if not (math.isfinite(asymmetry) and asymmetry >= 0):
        raise ValueError(f"asymmetry must be >= 0 and finite, got {asymmetry!r}")
    if clusters is not None and (
        isinstance(clusters, bool) or not isinstance(clusters, (int, np.integer)) or clusters < 1
    ):
        raise ValueError(f"clusters must be an int >= 1 or None, got {clusters!r}")


def _clustered_draw(
    rng: np.random.Generator,
    n: int,
    k: int,
    side: float,
    spread: float,
    tail: float,
    asymmetry: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The coordinates, rewards and costs of :func:`random_clustered`."""
    centres = rng.uniform(0.0, side, size=(k, 2))
    member = rng.integers(0, k, size=n)
    coords = np.clip(centres[member] + rng.normal(0.0, spread, size=(n, 2)), 0.0, side)
    coords[0] = rng.uniform(0.0, side, size=2)
    with np.errstate(over="ignore"):
        rewards = 1.0 + rng.pareto(tail, size=n)
        rewards[0] = 0.0
        diff = coords[:, None, :] - coords[None, :, :]
        costs = np.sqrt((diff**2).sum(axis=-1))
        if asymmetry > 0:
            costs = costs * rng.uniform(1.0, 1.0 + asymmetry, size=costs.shape)
            np.fill_diagonal(costs, 0.0)
    if not (np.all(np.isfinite(costs)) and np.all(np.isfinite(rewards))):
        raise ValueError(
            f"side {side!r}, spread {spread!r}, tail {tail!r} and asymmetry {asymmetry!r} "
            "give costs or rewards past a float's range"
        )
    return coords, rewards, costs


def random_clustered(
    n: int,
    *,
    seed: SeedLike = 0,
    budget: float = 200.0,
    frontload: Frontload | None = None,
    end_mode: Literal["free", "fixed", "closed"] = "free",
    side: float = 100.0,
    clusters: int | None = None,
    spread: float = 10.0,
    tail: float = 1.5,
    asymmetry: float = 0.0,
) -> Instance:
    """A random instance shaped as a robot's: frontier clusters bunched in a few
    regions, information gain heavy-tailed (a few large frontiers, many small), and
    action costs that slopes make asymmetric.

    The root is uniform in the square; the other nodes are drawn around ``clusters``
    centres (uniform in the square) with a Gaussian of standard deviation ``spread``,
    clipped to the square. Rewards are Pareto with shape ``tail`` and minimum 1 (the
    smaller ``tail``, the heavier: 1.5 has a finite mean and no variance); the root's
    is 0. A cost is the Euclidean distance times a factor uniform in ``[1, 1 +
    asymmetry]``, drawn for each direction of each pair (0: symmetric and metric).

    Parameters
    ----------
    n
        Number of nodes, the root included (``>= 1``).
    seed
        An int or a ``numpy.random.Generator``.
    budget, frontload, end_mode, side
        As :func:`random_euclidean` (the budget 200 by default).
    clusters
        Number of clusters; None: 2, 3 or 4, drawn.
    spread
        Standard deviation of a cluster (in the unit of the square's side), ``> 0``.
    tail
        Shape of the Pareto rewards, ``> 0``.
    asymmetry
        Largest relative extra cost of a direction, ``>= 0``.

    Returns
    -------
    Instance
        Node 0 is the root; ``meta`` records the generator and its arguments.

    Raises
    ------
    TypeError, ValueError
        For a bad argument, naming it.
    """
    return _random_clustered(
        n,
        seed=seed,
        budget=budget,
        frontload=frontload,
        end_mode=end_mode,
        side=side,
        clusters=clusters,
        spread=spread,
        tail=tail,
        asymmetry=asymmetry,
    )


def _random_clustered(
    n: int,
    *,
    seed: SeedLike = 0,
    budget: float = 200.0,
    frontload: Frontload | None = None,
    end_mode: Literal["free", "fixed", "closed"] = "free",
    side: float = 100.0,
    clusters: int | None = None,
    spread: float = 10.0,
    tail: float = 1.5,
    asymmetry: float = 0.0,
) -> Instance:
    """The work of :func:`random_clustered`, whose docstring gives the arguments and the result."""
    _check_clustered(n, end_mode, side, spread, tail, asymmetry, clusters)
    seed_meta = int(seed) if not isinstance(seed, np.random.Generator) else None
    rng = as_generator(seed)
    k = int(rng.integers(2, 5)) if clusters is None else int(clusters)
    coords, rewards, costs = _clustered_draw(rng, int(n), k, side, spread, tail, asymmetry)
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
            "generator": "figop_opt.generate.random_clustered",
            "seed": seed_meta,
            "n": int(n),
            "side": float(side),
            "end_mode": end_mode,
            "clusters": k,
            "spread": float(spread),
            "tail": float(tail),
            "asymmetry": float(asymmetry),
            "version": __version__,
        },
    )
