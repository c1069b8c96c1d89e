"""Bounds on what paths can earn, and the arcs no good path uses: the building blocks of
the label search (:mod:`figop_opt.models.dssr`) and of CP-SAT's arc elimination.

- :func:`walk_bound`: a dynamic programme over walks (revisits allowed) on a grid of
  cost steps; it bounds every completion from a node at a cost.
- :func:`lagrangian_bound`: the same with a price on every visit, set by subgradient
  steps, which bounds every *elementary* completion more tightly.
- :func:`eliminate_arcs`: drops the arcs that no elementary path worth more than a
  target can use (the best walk to the arc's tail, the arc, the best walk on).
- :func:`value_grain`, :func:`grain_floor`: the grain of a constant ``F`` with integer
  rewards, by which every path's value is a multiple, and rounding a bound down to it.

The method is that of the ng-route / DSSR literature (Baldacci, Mingozzi and Roberti
2011; Righini and Salani 2008); see :mod:`figop_opt.models.dssr` for why the bounds need
only hold for elementary completions.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from figop_opt.evaluate import budget_limit
from figop_opt.instance import Instance
from figop_opt.interrupts import passed
from figop_opt.models._common import Graph

__all__ = [
    "Net",
    "WalkTimeoutError",
    "WalkDP",
    "arc_arrays",
    "arc_filter",
    "eliminate_arcs",
    "grain_floor",
    "lagrangian_bound",
    "priced",
    "value_grain",
    "walk_bound",
]


def value_grain(instance: Instance) -> float | None:
    """The grain of the objective: ``F * gcd(rewards)`` when ``F`` is constant and every
    reward is an integer (so every path's value is a multiple of it), else None."""
    f = instance.frontload
    if not f.is_constant:
        return None
    r = np.asarray(instance.rewards, dtype=float)
    ints = np.rint(r)
    if not np.all(np.abs(r - ints) <= 1e-9 * np.maximum(1.0, np.abs(r))) or np.any(
        np.abs(ints) > 2**52
    ):
        return None
    g = int(np.gcd.reduce(np.abs(ints).astype(np.int64)))
    f0 = float(f(0.0))
    if g == 0 or not f0 > 0:
        return None
    return g * f0


def grain_floor(bound: float, grain: float) -> float:
    """The largest multiple of ``grain`` at most ``bound``: no path is worth more.

    The slack (1e-7 grains) absorbs float noise in a sum of integer rewards; it stays
    below the margin of the pruning thresholds (``value + grain * (1 - 1e-6)``), which
    must round down to ``value``.
    """
    return grain * math.floor(bound / grain + 1e-7)


class WalkTimeoutError(Exception):
    """A walk table's deadline passed before it was done (:meth:`WalkDP.solve`)."""


@dataclass(frozen=True)
class Net:
    """The arc arrays of a graph, with the rewards and the end distances."""

    size: int
    tail_of: NDArray[np.intp]
    head_of: NDArray[np.intp]
    cost_of: NDArray[np.float64]
    reward: NDArray[np.float64]
    to_end: NDArray[np.float64]
    limit: float


def arc_arrays(graph: Graph) -> Net:
    inst = graph.instance
    size = inst.n + 1
    arcs = sorted(graph.arcs)
    reward = np.zeros(size)
    for v in graph.nodes:
        reward[v] = float(inst.rewards[v])
    if inst.end_mode == "fixed":
        reward[graph.sink] = float(inst.rewards[graph.sink])
    limit = budget_limit(inst.budget)
    to_end = np.zeros(size)
    for v in graph.nodes:
        to_end[v] = limit - graph.ub[v]
    return Net(
        size,
        np.array([a[0] for a in arcs], dtype=np.intp),
        np.array([a[1] for a in arcs], dtype=np.intp),
        np.array([graph.cost[a] for a in arcs], dtype=float),
        reward,
        to_end,
        limit,
    )


class WalkDP:
    """Walks to the end on a grid of cost steps (see :func:`walk_bound`)."""

    def __init__(self, graph: Graph, steps: int, net: Net | None = None) -> None:
        net = arc_arrays(graph) if net is None else net
        self.sink = graph.sink
        self.size = net.size
        self.limit = net.limit
        if not net.limit > 0:
            self.step, self.last = 1.0, 0
        else:
            self.step = net.limit / steps
            self.last = math.floor(net.limit / self.step + 1e-6)
        ticks = np.floor(net.cost_of / self.step - 1e-9).clip(min=0).astype(np.intp)
        self.grid = np.asarray(
            graph.instance.frontload(np.arange(self.last + 1) * self.step), dtype=float
        )
        order = np.lexsort((net.head_of, net.tail_of))
        self.order = order
        self.tail_of = net.tail_of[order]
        self.head_of = net.head_of[order]
        self.ticks = ticks[order]
        self.starts = np.flatnonzero(np.r_[True, self.tail_of[1:] != self.tail_of[:-1]])
        self.owners = self.tail_of[self.starts]
        # The segment (tail node's run) of every sorted arc.
        self.segment = np.repeat(
            np.arange(self.starts.size), np.diff(np.r_[self.starts, self.tail_of.size])
        )
        self.gain = net.reward[self.head_of]
        self.by_head = np.lexsort((self.tail_of, self.head_of))
        # Zero-step arcs between optional nodes make a layer depend on itself.
        self.loops = bool(np.any((self.ticks == 0) & (self.head_of != self.sink)))

    def solve(
        self,
        penalty: NDArray[np.float64] | None = None,
        choice: bool = False,
        deadline: float = math.inf,
    ) -> tuple[NDArray[np.float64], NDArray[np.intp] | None]:
        """``W`` with each visit of ``v`` paying ``penalty[v]``; with ``choice``, also the
        arc (index into the sorted arcs) each ``W[t, v]`` takes.  A finite ``deadline``
        (a :func:`time.perf_counter` instant) is checked each step:
        :class:`WalkTimeoutError` once it passes or an interrupt comes."""
        last, sink, owners = self.last, self.sink, self.owners
        w = np.full((last + 1, self.size), -np.inf)
        pick = np.full((last + 1, self.size), -1, dtype=np.intp) if choice else None
        if not self.limit > 0:
            w[:, :] = np.inf
            w[:, sink] = 0.0
            return w, pick
        pen = 0.0 if penalty is None else penalty[self.head_of]
        idx = np.arange(self.head_of.size)
        for t in range(last, -1, -1):
            if deadline < math.inf and passed(deadline):  # (an interrupt too)
                raise WalkTimeoutError
            w[t, sink] = 0.0
            land = t + self.ticks
            ok = land <= last
            at = np.minimum(land, last)
            earn = self.gain * self.grid[at] - pen
            for rounds in range(self.size + 1):
                cand = np.where(ok, earn + w[at, self.head_of], -np.inf)
                best = np.maximum.reduceat(cand, self.starts)
                before = w[t, owners].copy()
                w[t, owners] = np.maximum(before, best)
                w[t, sink] = 0.0
                if pick is not None:
                    hit = np.where(cand == best[self.segment], idx, idx.size)
                    arg = np.minimum.reduceat(hit, self.starts)
                    better = best > before
                    pick[t, owners[better]] = arg[better]
                if not self.loops or np.array_equal(w[t, owners], before):
                    break
                if rounds == self.size:
                    grew = w[t, owners] > before
                    w[t, owners[grew]] = np.inf
        return w, pick

    def forward(
        self, root: int, penalty: NDArray[np.float64] | None = None, deadline: float = math.inf
    ) -> NDArray[np.float64]:
        """``P[t, v]``: the most a walk from the root earns up to and including its
        arrival at ``v`` at step ``t`` (floored arc steps, ``F`` at the floored
        arrivals), each visit paying ``penalty``; +inf where zero-cost cycles make it
        unbounded.  :class:`WalkTimeoutError` once ``deadline`` passes, as :meth:`solve`."""
        last = self.last
        p = np.full((last + 1, self.size), -np.inf)
        p[0, root] = 0.0
        if not self.limit > 0:
            p[:, :] = np.inf
            return p
        order = self.by_head
        tail_of, head_of, ticks = self.tail_of[order], self.head_of[order], self.ticks[order]
        gain = self.gain[order]
        # The price of a visit is paid once, unscaled (as in :meth:`solve`); scaled by
        # F it was too high where F > 1 and dropped arcs of optimal paths.
        pen = 0.0 if penalty is None else penalty[head_of]
        starts = np.flatnonzero(np.r_[True, head_of[1:] != head_of[:-1]])
        owners = head_of[starts]
        for t in range(last + 1):
            if deadline < math.inf and passed(deadline):  # (an interrupt too)
                raise WalkTimeoutError
            src = t - ticks
            ok = src >= 0
            at = np.maximum(src, 0)
            earn = gain * self.grid[t] - pen
            for rounds in range(self.size + 1):
                cand = np.where(ok, p[at, tail_of] + earn, -np.inf)
                best = np.maximum.reduceat(cand, starts)
                before = p[t, owners].copy()
                p[t, owners] = np.maximum(before, best)
                if not self.loops or np.array_equal(p[t, owners], before):
                    break
                if rounds == self.size:
                    grew = p[t, owners] > before
                    p[t, owners[grew]] = np.inf
        return p

    def arc_bounds(
        self,
        root: int,
        penalty: NDArray[np.float64] | None = None,
        w: NDArray[np.float64] | None = None,
        deadline: float = math.inf,
    ) -> NDArray[np.float64]:
        """For every arc (in the order of the graph's sorted arcs), a bound on every
        elementary path that uses it: the best walk to its tail, the arc, and the best
        walk on from its head, with the prices added back (:class:`WalkTimeoutError` past
        ``deadline``)."""
        if w is None:
            w, _ = self.solve(penalty, deadline=deadline)
        p = self.forward(root, penalty, deadline)
        steps = np.arange(self.last + 1)[:, None]
        land = steps + self.ticks[None, :]
        ok = land <= self.last
        land = np.minimum(land, self.last)
        pen = 0.0 if penalty is None else penalty[self.head_of]
        with np.errstate(invalid="ignore"):
            via = p[:, self.tail_of] + self.gain * self.grid[land] - pen + w[land, self.head_of]
        # inf + -inf: a walk that zero-cost cycles make unbounded on one side and no walk
        # on the other; no path there.  Left as nan it would hide every other step's
        # value (the max of a nan is nan) and drop the arc.
        via[np.isnan(via)] = -np.inf
        out: NDArray[np.float64] = np.where(ok, via, -np.inf).max(axis=0)
        if penalty is not None:
            out = out + float(penalty.sum())
        back = np.empty_like(out)
        back[self.order] = out
        return back

    def trace(self, pick: NDArray[np.intp], start: int) -> list[int]:
        """The nodes (after ``start``) of the walk ``pick`` takes from step 0."""
        t, v, seq = 0, start, []
        for _ in range((self.last + 1) * self.size):
            a = int(pick[t, v])
            if a < 0:
                break
            v = int(self.head_of[a])
            t += int(self.ticks[a])
            if v == self.sink:
                break
            seq.append(v)
        return seq


def walk_bound(graph: Graph, steps: int) -> tuple[NDArray[np.float64], float]:
    """The walk bound ``W[t, v]`` and its step.

    ``W[t, v]`` is the most a walk (revisits allowed) from ``v``, standing at time step
    ``t``, earns by the end: arc costs are floored to steps of ``limit / steps``, ``F``
    is taken at the floored arrival, the last step is the budget's.  Every route from a
    label at ``v`` of cost ``a`` earns at most ``W[floor(a / step), v]`` more; -inf
    where the end cannot be reached, +inf where zero-cost cycles make it unbounded.
    """
    dp = WalkDP(graph, steps)
    w, _ = dp.solve()
    return w, dp.step


def lagrangian_bound(
    graph: Graph, steps: int, target: float, iterations: int, deadline: float = math.inf
) -> tuple[NDArray[np.float64], float, float, NDArray[np.float64] | None]:
    """A walk bound with a price on every visit, for elementary completions.

    An elementary path from ``v`` earns at most ``W_lambda[t, v] + sum(lambda)`` for
    any ``lambda >= 0`` (each node it visits pays its price once, and the prices of the
    others are added back).  The prices are set by subgradient steps on the bound at the
    root (Polyak's rule towards ``target``, the pruning threshold), at most
    ``iterations`` of them; the best one is kept.

    Returns
    -------
    tuple
        ``W_lambda + sum(lambda)`` (a table like :func:`walk_bound`'s), its step, its
        value at the root and the prices (None when none were tried).
    """
    dp = WalkDP(graph, steps)
    w0, _ = dp.solve()
    table, value, lam = priced(dp, w0, graph, target, iterations, deadline)
    return table, dp.step, value, lam


def arc_filter(
    walks: WalkDP,
    w: NDArray[np.float64],
    graph: Graph,
    target: float,
    iterations: int,
    deadline: float,
) -> tuple[NDArray[np.bool_] | None, NDArray[np.float64], float | None]:
    """The arcs (in sorted order) some elementary path worth more than ``target`` may
    use, or None when time ran out before any bound; the walk table tightened by visit
    prices; and the priced bound at the root (None without pricing).

    Each table stops at the deadline (:class:`WalkTimeoutError`); keeping an arc is
    always valid, so a table cut short for time only keeps more of them.
    """
    root = graph.instance.root
    bounds = None
    with contextlib.suppress(WalkTimeoutError):  # no time for arc bounds: every arc kept
        bounds = walks.arc_bounds(root, None, w, deadline)
    value = None
    if iterations:
        table, value, lam = priced(walks, w, graph, target, iterations, deadline)
        w = np.minimum(w, table)
        if lam is not None and bounds is not None:
            with contextlib.suppress(WalkTimeoutError):
                bounds = np.minimum(bounds, walks.arc_bounds(root, lam, deadline=deadline))
    return (None if bounds is None else bounds > target), w, value


def eliminate_arcs(
    graph: Graph,
    target: float,
    *,
    deadline: float = math.inf,
    steps: int = 400,
    iterations: int = 60,
) -> tuple[Graph, float]:
    """``graph`` without the arcs that no elementary path worth more than ``target`` can
    use, and a bound on every path's value.

    The test is the label search's (:mod:`figop_opt.models.dssr`): the best walk to an arc's
    tail, the arc, and the best walk on from its head, on a grid of ``steps`` cost
    steps, with and without visit prices set by ``iterations`` subgradient steps
    (:func:`lagrangian_bound`).  Any number of nodes; no label memory is used.  A path
    that uses a dropped arc is worth at most ``target``, so a bound on the paths of the
    smaller graph, raised to ``target``, bounds them all.

    Returns
    -------
    tuple
        The smaller graph (the same object when nothing is dropped or time ran out) and
        the bound at the root (every path is worth at most it; at most ``target`` means
        no path beats ``target``).
    """
    walks = WalkDP(graph, steps)
    try:
        w, _ = walks.solve(deadline=deadline)
    except WalkTimeoutError:
        return graph, math.inf  # no time for a bound: every arc kept
    root_bound = float(w[0, graph.instance.root])
    if not root_bound > target:
        return graph, root_bound
    keep, w, _ = arc_filter(walks, w, graph, target, iterations, deadline)
    root_bound = float(w[0, graph.instance.root])  # the priced bound, where one was set
    if keep is None or keep.all():
        return graph, root_bound
    kept = {a for a, k in zip(sorted(graph.arcs), keep, strict=True) if k}
    arcs = tuple(a for a in graph.arcs if a in kept)  # in the graph's own order
    return replace(graph, arcs=arcs, cost={a: graph.cost[a] for a in arcs}), root_bound


def priced(
    dp: WalkDP,
    w0: NDArray[np.float64],
    graph: Graph,
    target: float,
    iterations: int,
    deadline: float,
) -> tuple[NDArray[np.float64], float, NDArray[np.float64] | None]:
    """:func:`lagrangian_bound` on a built walk DP whose unpriced table is ``w0``."""
    root = graph.instance.root
    free = np.zeros(dp.size, dtype=bool)
    free[list(graph.nodes)] = True
    lam = np.zeros(dp.size)
    best_w = w0
    best = float(best_w[0, root])
    if dp.loops or not math.isfinite(best):
        return best_w, best, None
    best_lam = lam.copy()
    mu = 2.0
    stale = 0
    for _ in range(iterations):
        if best <= target or passed(deadline):
            break
        try:
            w, pick = dp.solve(lam, choice=True, deadline=deadline)
        except WalkTimeoutError:
            break
        total = float(lam.sum())
        value = float(w[0, root]) + total
        if value < best:
            best, best_w, best_lam, stale = value, w + total, lam.copy(), 0
        else:
            stale += 1
            if stale >= 4:
                mu, stale = mu / 2, 0
        assert pick is not None
        visits = np.bincount(np.asarray(dp.trace(pick, root), dtype=np.intp), minlength=dp.size)
        grad = np.where(free, 1.0 - visits, 0.0)
        norm = float(grad @ grad)
        if norm == 0 or mu < 1e-4:
            break
        lam = np.maximum(0.0, lam - mu * (value - target) / norm * grad)
    return best_w, best, best_lam
