"""A staircase over-estimate of a frontloading ``F``, which turns FIG-OP's bound into a
sum of orienteering bounds with a constant ``F``.

For levels ``0 = T_0 < T_1 < ... < T_m``, a node ``k`` first reachable at ``e_k`` (its
shortest path from the root) and reached at ``a_k`` in ``(T_{i-1}, T_i]`` earns at most
``r_k g_k(T_{i-1})`` with ``g_k(t) = F(max(t, e_k))``, because ``F`` never increases and
``a_k >= e_k``.  Telescoped,

    r_k F(a_k) <= r_k g_k(T_m) + sum over the j >= i of r_k (g_k(T_{j-1}) - g_k(T_j)),

so a path's objective is at most its value under the profits ``r_k g_k(T_m)`` on the
whole budget (the **base layer**), plus, for every level ``j``, the value of its prefix
of arrivals up to ``T_j`` under the profits ``p^j_k = r_k (g_k(T_{j-1}) - g_k(T_j))``.
That prefix is a free-end path of cost at most ``T_j`` from the root, so the **layer**
``j``, an orienteering problem of budget ``T_j`` with those profits, bounds it.  The sum
of the layers' orienteering bounds is therefore a certified bound on every path, and a
node unreachable by ``T_j`` has no profit in layer ``j``.  With one level it is the
bound of the profits ``r_k F(e_k)``; finer levels over-estimate ``F`` by less, at the
price of one orienteering problem each.  The levels are spaced evenly in the value of
``F`` between the first reachable node's ``F(e)`` and ``F(a_max)``.

The bound is not exact even with infinitely many levels: each layer takes its own best
prefix, where one path must serve all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from figop_opt.frontload import Constant
from figop_opt.instance import Instance

__all__ = ["Layer", "layers"]

#: Points of the grid on which a level's cost is looked up.
GRID = 4097


@dataclass(frozen=True, eq=False)
class Layer:
    """One orienteering problem of the staircase.

    Attributes
    ----------
    budget
        Its budget: the instance's for the base layer, a level ``T_j`` otherwise.
    instance
        The instance with the layer's profits as rewards, a constant ``F`` and, but for
        the base layer, a free end.
    base
        Whether this is the base layer (the whole path, the instance's end).
    """

    budget: float
    instance: Instance
    base: bool


def _levels(instance: Instance, first: NDArray[np.float64], count: int) -> list[float]:
    """``T_1 < ... < T_m``: the least grid costs at which ``F`` falls to ``count - 1``
    evenly spaced values between ``F`` of the first reachable node and ``F(a_max)``."""
    if count <= 1 or first.size == 0:
        return []
    lo = float(first.min())
    hi = float(instance.budget)
    if not lo < hi:
        return []
    grid = np.linspace(lo, hi, GRID)
    values = np.asarray(instance.frontload(grid), dtype=float)
    targets = np.linspace(values[0], values[-1], count + 1)[1:-1]
    out: list[float] = []
    for target in targets:
        at = int(np.argmax(values <= target))  # F never increases: the first such point
        cost = float(grid[at])
        if lo < cost < hi and (not out or cost > out[-1]):
            out.append(cost)
    return out


def layers(instance: Instance, count: int) -> list[Layer]:
    """The staircase of ``count`` levels of ``instance`` (see the module docstring): the
    base layer first, then the levels in increasing budget, without those whose
    profits are all zero.

    Parameters
    ----------
    instance
        The instance; its ``F`` never increases (every family does).
    count
        The number of levels ``m + 1`` asked for (1: the base layer alone); levels that
        coincide on the grid are merged, so there may be fewer.

    Returns
    -------
    list of Layer
    """
    n = instance.n
    first = np.asarray(instance.shortest_paths[instance.root], dtype=float)
    rewards = np.asarray(instance.rewards, dtype=float).copy()
    rewards[instance.root] = 0.0
    optional = np.ones(n, dtype=bool)
    optional[instance.root] = False
    reach = optional & (first <= instance.budget)
    levels = _levels(instance, first[reach], count)

    def g(t: float) -> NDArray[np.float64]:
        return np.asarray(instance.frontload(np.maximum(first, t)), dtype=float)

    top = levels[-1] if levels else 0.0
    out = [
        Layer(
            float(instance.budget),
            instance.replace(rewards=np.maximum(rewards * g(top), 0.0), frontload=Constant()),
            True,
        )
    ]
    below = g(0.0)
    for level in levels:
        at = g(level)
        profit = np.where(reach, np.maximum(rewards * (below - at), 0.0), 0.0)
        below = at
        if not profit.any():
            continue
        sub = instance.replace(rewards=profit, frontload=Constant(), budget=level, end=None)
        out.append(Layer(level, sub, False))
    return out
