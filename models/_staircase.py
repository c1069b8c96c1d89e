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
``j``, an orienteering problem of budget ``T_j`` with those profits, bounds it (on the
nodes first reachable within ``T_j``: no such path passes another).  The sum
of the layers' orienteering bounds is therefore a certified bound on every path, and a
node unreachable by ``T_j`` has no profit in layer ``j``.  With one level it is the
bound of the profits ``r_k F(e_k)``; finer levels over-estimate ``F`` by less, at the
price of one orienteering problem each.  The levels are spaced evenly in the value of
``F`` between the first reachable node's ``F(e)`` and ``F(a_max)`` (or ``F`` of the
dearest path's cost, when no path can spend the budget).

The bound is not exact even with infinitely many levels: each layer takes its own best
prefix, where one path must serve all of them.  The levels up to ``T_h`` are therefore
replaced, where few enough nodes are reachable within ``T_h``, by one FIG-OP (the
head, :func:`head`) that the DP solves exactly.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from figop_opt.frontload import Constant, Frontload
from figop_opt.instance import Instance
from figop_opt.models._common import single_source

__all__ = ["HEAD_NODES", "Layer", "head", "layers", "levels_of", "refine"]

#: The most nodes the exact head holds: the label-setting DP's (``dp.MAX_NODES``).
HEAD_NODES = 62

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
    nodes
        For a level, the instance's index of each of its nodes: the root first, then
        every node whose first arrival is within the level (the only nodes a path of
        that cost can pass), on the instance's costs; None for the base layer, which
        has every node.
    """

    budget: float
    instance: Instance
    base: bool
    nodes: NDArray[np.intp] | None = None

    def path_of(self, path: list[int] | None) -> list[int] | None:
        """``path`` (of the instance) as a path of this layer: its nodes the layer has."""
        if path is None or self.nodes is None:
            return path
        at = {int(v): i for i, v in enumerate(self.nodes)}
        return [at[v] for v in path if v in at]


def _longest(instance: Instance) -> float:
    """The budget, or less when no path can cost as much: a path leaves each node at
    most once, by an arc no dearer than the node's dearest."""
    costs = np.asarray(instance.costs, dtype=float)
    return min(float(instance.budget), float(np.sum(costs.max(axis=1))))


def _grid(
    instance: Instance, lo: float, hi: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Costs from ``lo`` to ``hi`` and ``F`` on them."""
    grid = np.linspace(lo, hi, GRID)
    return grid, np.asarray(instance.frontload(grid), dtype=float)


def _at(grid: NDArray[np.float64], values: NDArray[np.float64], target: float) -> float:
    """The least grid cost at which ``F`` has fallen to ``target`` (it never increases)."""
    return float(grid[int(np.argmax(values <= target))])


def _first(instance: Instance) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Each node's first arrival (Dijkstra, O(n^2)), and which optional nodes the
    budget reaches."""
    first = single_source(np.asarray(instance.costs, dtype=float), instance.root)
    reach = first <= instance.budget
    reach[instance.root] = False
    return first, reach


def levels_of(instance: Instance, count: int) -> list[float]:
    """``T_1 < ... < T_m``: the least grid costs at which ``F`` falls to ``count - 1``
    evenly spaced values between ``F`` of the first reachable node and ``F`` of the
    budget (or of the dearest path's cost, if less; fewer where two fall on one grid
    point)."""
    first, reach = _first(instance)
    if count <= 1 or not reach.any():
        return []
    lo, hi = float(first[reach].min()), _longest(instance)
    if not lo < hi:
        return []
    grid, values = _grid(instance, lo, hi)
    out: list[float] = []
    for target in np.linspace(values[0], values[-1], count + 1)[1:-1]:
        cost = _at(grid, values, float(target))
        if lo < cost < hi and (not out or cost > out[-1]):
            out.append(cost)
    return out


def refine(instance: Instance, levels: list[float]) -> list[float]:
    """``levels`` with a level more in each of their steps (from the first reachable
    node to the top level): where ``F`` is halfway between the step's ends.  The top
    level stays, so the base layer does too."""
    first, reach = _first(instance)
    if not levels or not reach.any():
        return list(levels)
    lo = float(first[reach].min())
    grid, values = _grid(instance, lo, max(levels[-1], _longest(instance)))
    ends = [lo, *levels]
    out: set[float] = set(levels)
    for a, b in itertools.pairwise(ends):
        mid = _at(grid, values, 0.5 * (float(instance.frontload(a)) + float(instance.frontload(b))))
        if a < mid < b:
            out.add(mid)
    return sorted(out)


def layers(instance: Instance, count: int, levels: list[float] | None = None) -> list[Layer]:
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
    levels
        The levels ``T_1 < ... < T_m`` themselves instead (``count`` is then unused):
        any increasing costs below the budget give a valid bound.

    Returns
    -------
    list of Layer
    """
    first, reach = _first(instance)
    costs = np.asarray(instance.costs, dtype=float)
    rewards = np.asarray(instance.rewards, dtype=float).copy()
    rewards[instance.root] = 0.0
    steps = levels_of(instance, count) if levels is None else list(levels)

    def g(t: float) -> NDArray[np.float64]:
        return np.asarray(instance.frontload(np.maximum(first, t)), dtype=float)

    top = steps[-1] if steps else 0.0
    out = [
        Layer(
            float(instance.budget),
            instance.replace(rewards=np.maximum(rewards * g(top), 0.0), frontload=Constant()),
            True,
        )
    ]
    below = g(0.0)
    for level in steps:
        at = g(level)
        profit = np.where(reach, np.maximum(rewards * (below - at), 0.0), 0.0)
        below = at
        if not profit.any():
            continue
        within = np.flatnonzero(reach & (first <= level))
        nodes = np.concatenate(([instance.root], within)).astype(np.intp)
        sub = Instance(
            costs=costs[np.ix_(nodes, nodes)], rewards=profit[nodes], budget=level,
            root=0, end=None, frontload=Constant(),
        )  # fmt: skip
        out.append(Layer(level, sub, False, nodes))
    return out


@dataclass(frozen=True)
class _Offset(Frontload):
    """``F(a) - offset``, at least 0: the head's weights (its budget keeps ``F(a)`` at
    least ``offset``).  Used by the DP alone, never written."""

    base: Frontload
    offset: float
    kind: ClassVar[str] = "offset"

    def _value(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        out: NDArray[np.float64] = np.maximum(
            np.asarray(self.base(a), dtype=float) - self.offset, 0.0
        )
        return out

    def derivative(self, a: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(self.base.derivative(a), dtype=float)

    def second_derivative(self, a: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(self.base.second_derivative(a), dtype=float)

    @property
    def inflection(self) -> float | None:
        return self.base.inflection

    def _curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]:
        return self.base.curvature_intervals(lo, hi)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "offset", "base": self.base.to_dict(), "offset": self.offset}


def head(instance: Instance, levels: list[float]) -> Layer | None:
    """The **head**: the levels up to ``T_h`` as one FIG-OP, exact for the DP.

    ``T_h`` is the highest level within which at most :data:`HEAD_NODES` nodes are first
    reachable.  A node reached at ``a <= T_h`` earns ``r F(a) = r F(T_h) + r (F(a) -
    F(T_h))``; the levels above ``T_h`` and the base layer hold its first part, so the
    levels up to ``T_h`` may be replaced by the best prefix of cost at most ``T_h`` under
    the weights ``F(a) - F(T_h)``: a free-end FIG-OP on those nodes, with ``F`` itself
    rather than its steps and one prefix for all of them.  None when no level has so few
    nodes.
    """
    first, reach = _first(instance)
    top = None
    for level in levels:
        if int(np.count_nonzero(reach & (first <= level))) > HEAD_NODES:
            break
        top = level
    if top is None:
        return None
    within = np.flatnonzero(reach & (first <= top))
    nodes = np.concatenate(([instance.root], within)).astype(np.intp)
    rewards = np.asarray(instance.rewards, dtype=float)[nodes]
    rewards[0] = 0.0
    weights = _Offset(instance.frontload, float(instance.frontload(top)))
    sub = Instance(
        costs=np.asarray(instance.costs, dtype=float)[np.ix_(nodes, nodes)], rewards=rewards,
        budget=top, root=0, end=None, frontload=weights,
    )  # fmt: skip
    return Layer(top, sub, False, nodes)
