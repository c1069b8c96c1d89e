"""The root LP of :mod:`figop_opt.models.lp_bound` past its dense size: on a sparse arc
set, priced against every arc the budget allows.

Past :data:`~figop_opt.models.lp_bound.LP_MAX_NODES` reachable optional nodes the arc
set of the orienteering LP grows to millions of columns (n^2): HiGHS then takes
gigabytes and more than the time limit to build it.  Here the LP starts with the
:data:`NEIGHBOURS` cheapest arcs into and out of every node (and every arc out of the
root and into the end), and is solved with its subtour cuts (the same separation) as
far as the time allows.  Its bound alone would hold for the sparse graph only, so it is
certified on the whole arc set: for the multipliers ``lambda`` of the last relaxation,
the Lagrangian bound adds, for every arc left out, ``max(0, -sum_r lambda_r a_r)``
over the rows it would have entered (its tail's out-degree row, its head's in-degree
row, the budget row, and each subtour cut whose set it enters).  That term is the
arc's reduced cost, so it also prices: the arcs left out with a positive one join the
LP (at most :data:`PER_NODE` per node at a time), the LP is rebuilt with every cut
found so far, and the rounds go on.  When no arc left out has a positive reduced cost,
the sparse LP's optimum is the full LP's.

The reduced costs of millions of arcs are screened first with a lower bound of each
cut term (``min(0, lambda_c)`` for every cut into the head's sets), which costs one pass;
only the arcs that screening leaves positive get the exact term, the pairwise
membership of their tail and head in the cuts' sets.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import highspy
import numpy as np
from numpy.typing import NDArray

from figop_opt.instance import Instance
from figop_opt.models._common import Graph
from figop_opt.models.lp_bound import (
    MARGIN,
    PRICED_MAX_NODES,
    LPBound,
    _Relaxation,
    _row,
    _Separator,
    arc_arrays,
    arc_graph,
    tails_off,
)
from figop_opt.stop import AnyOf

__all__ = ["MAX_NODES", "NEIGHBOURS", "PER_NODE", "priced_bound"]

logger = logging.getLogger(__name__)

#: The most reachable optional nodes :func:`priced_bound` models (its arc arrays, n^2
#: entries of 24 bytes, are held in memory).
MAX_NODES = PRICED_MAX_NODES

#: The cheapest arcs into and out of every node that the first sparse LP holds.
NEIGHBOURS = 10

#: The most arcs a pricing pass adds, per optional node.
PER_NODE = 2

#: Cutting rounds between pricing passes.
PRICE_EVERY = 20

#: Entries of the cuts x arcs membership block priced at a time (8 bytes each).
_CHUNK = 4_000_000


@dataclass
class _Cut:
    """A subtour cut ``x(delta-(S)) >= y_k`` by its set: membership over ``n + 1`` ids."""

    inside: NDArray[np.bool_]
    k: int


class _Pricer:
    """The reduced costs of the arcs left out of a sparse LP (see the module docstring)."""

    def __init__(
        self, arcs: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]], lp: _Relaxation
    ) -> None:
        self.tails, self.heads, self.cost = arcs
        self.lp = lp
        self.cuts: list[tuple[int, _Cut]] = []  # (row index, its set)

    def reduced(self, lam: NDArray[np.float64], left: NDArray[np.intp]) -> NDArray[np.float64]:
        """The reduced costs (LP units) of the arcs ``left`` under multipliers ``lam``,
        exact where positive and at most 0 elsewhere (screened: see the module)."""
        t, h, lp = self.tails[left], self.heads[left], self.lp
        lam_out = np.where(lp.out_row >= 0, lam[lp.out_row], 0.0)
        lam_in = np.where(lp.in_row >= 0, lam[lp.in_row], 0.0)
        base = -(lam_out[t] + lam_in[h] + lam[lp.budget_row] * self.cost[left] / lp.per)
        # A cut added after ``lam``'s relaxation has no multiplier: 0.
        live = [(r, c) for r, c in self.cuts if r < lam.size and lam[r] != 0.0]
        if not live:
            return np.asarray(base, dtype=float)
        member = np.stack([c.inside for _, c in live]).astype(float)  # cuts x ids
        mult = np.asarray([lam[r] for r, _ in live])
        # cut term of arc (i, j): sum_c lam_c [j in S_c] [i not in S_c] >= low_j.
        low = np.minimum(mult, 0.0) @ member
        upper = base - low[h]
        out = np.minimum(upper, 0.0)
        pos = np.flatnonzero(upper > 0.0)
        into = mult @ member  # sum_c lam_c [j in S_c]
        step = max(1, _CHUNK // len(live))  # the cuts x arcs block in bounded memory
        for k in range(0, pos.size, step):
            at = pos[k : k + step]
            both = (member[:, t[at]] * member[:, h[at]]).T @ mult
            out[at] = base[at] - (into[h[at]] - both)
        return np.asarray(out, dtype=float)


def _initial(arcs: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]],
             root: int, sink: int, size: int) -> NDArray[np.bool_]:  # fmt: skip
    """The first sparse set: every arc out of the root and into the sink, and the
    :data:`NEIGHBOURS` cheapest arcs out of and into every node (picked by a partial
    sort of each row and column of a dense cost matrix: O(n^2), where sorting the arcs
    by node and cost took seconds at n = 2,000)."""
    tails, heads, cost = arcs
    keep: NDArray[np.bool_] = (tails == root) | (heads == sink)
    dense = np.full((size, size), np.inf)
    dense[tails, heads] = cost
    index = np.full((size, size), -1, dtype=np.intp)
    index[tails, heads] = np.arange(tails.size)
    k = min(NEIGHBOURS, size)
    for axis in (1, 0):  # out of every node, then into every node
        near = np.argpartition(dense, k - 1, axis=axis)
        near = near[:, :k] if axis == 1 else near[:k, :]
        rows = np.arange(size)[:, None] if axis == 1 else np.arange(size)[None, :]
        picked = index[rows, near] if axis == 1 else index[near, rows]
        keep[picked[picked >= 0]] = True
    return keep


def priced_bound(
    instance: Instance,
    stop: AnyOf,
    *,
    threads: int = 1,
    arrays: tuple[Graph, tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]]
    | None = None,
) -> LPBound:
    """The root LP's bound with its subtour cuts, on a priced sparse arc set (see the
    module docstring): certified on every arc whenever it is reported.

    ``arrays`` is :func:`~figop_opt.models.lp_bound.arc_arrays`'s answer, if at hand.

    Raises
    ------
    ValueError
        If the instance has more reachable optional nodes than :data:`MAX_NODES`.
    """
    start = time.perf_counter()
    shell, arcs = arc_arrays(instance) if arrays is None else arrays
    if len(shell.nodes) > MAX_NODES:
        raise ValueError(
            f"priced_bound: {len(shell.nodes)} reachable optional nodes, more than {MAX_NODES}"
        )
    size = instance.n + 1
    chosen = _initial(arcs, instance.root, shell.sink, size)
    cuts: list[_Cut] = []
    best, rounds, closed, value, passes = math.inf, 0, False, math.nan, 0
    lp: _Relaxation | None = None
    while not stop(-math.inf):
        if lp is None:
            lp, pricer = _rebuild(shell, arcs, chosen, cuts, threads)
            passes += 1
        got, why = _rounds(lp, pricer, cuts, stop)
        rounds += got
        logger.debug("priced_bound: pass %d, %d rounds (%s), %d arcs, %d cuts, %.2f s", passes,
                     got, why, lp.m, len(cuts), time.perf_counter() - start)  # fmt: skip
        if lp.lam is None:
            break
        left = np.flatnonzero(~chosen)
        rc = pricer.reduced(lp.lam, left)
        positive = rc > 0.0
        logger.debug("priced_bound: sparse LP %.6g; %d arcs left out price in", lp.bound_of_last,
                     int(positive.sum()))  # fmt: skip
        extra = float(rc[positive].sum())
        full = lp.bound_of_last + (extra + MARGIN * (1.0 + extra)) * lp.scale
        best = min(best, full)
        value = lp.value * lp.scale
        if positive.any():  # the arcs of the largest reduced costs join: a new LP
            top = np.argsort(-rc[positive])[: PER_NODE * len(shell.nodes)]
            chosen[left[np.flatnonzero(positive)[top]]] = True
            lp = None
        elif why != "rounds":  # no arc to add, and the cuts are done (or time is)
            closed = why == "closed"
            break
    runtime = time.perf_counter() - start
    logger.info("priced_bound: %d passes, %d rounds, %d cuts, %d of %d arcs, bound %.6g (%s), "
                "%.2f s", passes, rounds, len(cuts), int(chosen.sum()), chosen.size, best,
                "closed" if closed else "open", runtime)  # fmt: skip
    return LPBound(best, value, rounds, len(cuts), closed, runtime)


def _rebuild(
    shell: Graph,
    arcs: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]],
    chosen: NDArray[np.bool_],
    cuts: list[_Cut],
    threads: int,
) -> tuple[_Relaxation, _Pricer]:
    """The sparse LP of the chosen arcs with every cut found so far, and its pricer."""
    lp = _Relaxation(arc_graph(shell, arcs, chosen), threads)
    pricer = _Pricer(arcs, lp)
    _add_cuts(lp, pricer, cuts)
    return lp, pricer


def _add_cuts(lp: _Relaxation, pricer: _Pricer, cuts: list[_Cut]) -> None:
    """Add ``cuts`` to ``lp`` (their entering arcs in its arc set), known to ``pricer``."""
    if not cuts:
        return
    first = len(lp.lo)
    rows = []
    for c in cuts:
        entering = np.flatnonzero(~c.inside[lp.arcs[:, 0]] & c.inside[lp.arcs[:, 1]])
        rows.append(_row(entering, lp.y_col[c.k]))
    lp.add(rows, [0.0] * len(rows), [math.inf] * len(rows))
    pricer.cuts.extend((first + i, c) for i, c in enumerate(cuts))


def _rounds(lp: _Relaxation, pricer: _Pricer, cuts: list[_Cut], stop: AnyOf) -> tuple[int, str]:
    """Cutting rounds on the sparse LP, at most :data:`PRICE_EVERY`; the rounds solved
    and why they ended: ``closed`` (no cut violated), ``tailing`` (the bound tails
    off), ``rounds`` (the most rounds), ``stop`` (the criterion) or ``failed`` (no
    duals)."""
    sep = _Separator(lp, conflicts=False)
    history: list[float] = []
    while len(history) < PRICE_EVERY:
        if stop(-math.inf):
            return len(history), "stop"
        bound = lp.run(stop.seconds_left())
        if bound is None:
            return len(history), "failed"
        history.append(min(bound, history[-1]) if history else bound)
        if tails_off(history, lp.scale):
            return len(history), "tailing"
        rows, lo, hi = sep.cuts()
        if not rows:
            optimal = lp.h.getModelStatus() == highspy.HighsModelStatus.kOptimal
            return len(history), "closed" if optimal else "stop"
        new = [_Cut(inside, k) for inside, k in sep.sets]
        first = len(lp.lo)
        lp.add(rows, lo, hi)
        pricer.cuts.extend((first + i, c) for i, c in enumerate(new))
        cuts.extend(new)
    return len(history), "rounds"
