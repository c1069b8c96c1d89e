"""Bounds from the first second: a knapsack bound for every size, and the root linear
programme of the orienteering problem with its subtour cuts, solved by HiGHS.

Both bound every path's objective by a sum of per-node profits: a node ``v`` first
reachable at cost ``e_v`` (its shortest path from the root) earns at most ``p_v = r_v
F(e_v)``, because ``F`` never increases.  For ``F = 1`` that is the reward itself, and
the bounds are the orienteering problem's.

- :func:`knapsack_bound`, O(n^2) in numpy: every visited node is entered by an arc of
  its own, so the visited set costs at least the sum of its nodes' cheapest entering
  arcs; and at least the sum of half the cheapest entering and half the cheapest
  leaving arc of each, less half the largest cheapest leaving arc (the last node's).
  The fractional knapsack of the profits under either weight bounds the objective.
- :func:`lp_bound`: the arc/visit formulation of the orienteering problem (Fischetti,
  Salazar and Toth 1998; Kobeaga et al.'s RB&C 2024): the root is left once, every
  visited node entered and left once, the path ends once, the arcs' cost fits the
  budget.  Its linear relaxation is tightened in rounds by

  - generalized subtour elimination constraints ``x(delta-(S)) >= y_k``: a node ``k``
    of a set ``S`` without the root is entered from outside ``S`` as often as it is
    visited.  They are separated exactly, by a maximum flow from the root to each
    visited node on the fractional support; a weak component without the root gives
    its cut without a flow;
  - conflict cuts ``y_i + y_j <= 1`` for the pairs no path within the budget visits
    both (:func:`~figop_opt.models._common.conflicting_pairs`).

  The rounds stop when no cut is violated, when ten rounds in a row raise the bound by
  less than a relative 1e-4, or at the time limit.  Past :data:`LP_MAX_NODES` (up to
  :data:`PRICED_MAX_NODES`) the same LP is solved on a sparse arc set priced against
  every arc, its bound certified on all of them (:mod:`figop_opt.models._priced`).

An LP's bound is read from its dual, not from the solver's objective: for any row
multipliers ``lambda``, ``sum_r lambda_r b_r + sum_j max over the column's bounds of
(c - A^T lambda)_j x_j`` bounds the relaxation, and so every path, whatever the
solver's tolerances did (Neumaier and Shcherbina 2004).  It is certified even when the
rounds stop early; a relative margin covers the rounding of the sum.

:func:`solve` runs the LP as a stage of the exact portfolio: the path it is given
(none: the trivial one) with the smaller of the knapsack and LP bounds.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import highspy
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import breadth_first_order, connected_components, maximum_flow

from figop_opt.evaluate import budget_limit
from figop_opt.instance import Instance
from figop_opt.models._common import (
    Graph,
    _reach,
    best_of,
    build_graph,
    conflicting_pairs,
    reachable_at_least,
    single_source,
    trivial_path,
)
from figop_opt.models._incumbent import begin
from figop_opt.models.bounds import grain_floor, value_grain
from figop_opt.result import TOLERANCE, Result, Termination, certified_gap, solver_version
from figop_opt.stats import ExactStats
from figop_opt.stop import AnyOf, StoppingCriterion, criterion

__all__ = [
    "LP_MAX_NODES",
    "PRICED_MAX_NODES",
    "LPBound",
    "LPStats",
    "arc_arrays",
    "arc_graph",
    "knapsack_bound",
    "tails_off",
    "lp_bound",
    "solve",
]

logger = logging.getLogger(__name__)

#: The most reachable optional nodes :func:`lp_bound` models (its arcs grow as n^2).
LP_MAX_NODES = 600

#: Past :data:`LP_MAX_NODES` and up to this many reachable optional nodes, the root LP is
#: solved on a sparse arc set priced against every arc (:mod:`figop_opt.models._priced`).
PRICED_MAX_NODES = 2000

#: Past this many reachable optional nodes the LP's graph is built without the all-pairs
#: closure (O(n^3)): the arcs are pruned by the distances from the root and to the end
#: alone, and there are no conflict cuts (they need the closure).
CLOSURE_MAX_NODES = 400

#: Relative margin on a certified bound, for the rounding of its sums.
MARGIN = 1e-9

#: A cut is added when violated by more than this; flows are integers in its units.
CUT_EPS = 1e-6

#: The rounds stop when :data:`TAIL_ROUNDS` rounds raise the bound by less than this.
TAILING = 1e-4
TAIL_ROUNDS = 10


def tails_off(history: Sequence[float], scale: float) -> bool:
    """Whether the last :data:`TAIL_ROUNDS` rounds of a bound ``history`` (each at most
    the one before) lowered it by at most :data:`TAILING` of ``scale`` or of the bound."""
    if len(history) <= TAIL_ROUNDS:
        return False
    drop = history[-TAIL_ROUNDS - 1] - history[-1]
    return drop <= TAILING * max(scale, abs(history[-1]))


#: HiGHS's "infinite" row bound.
_INF = highspy.kHighsInf

Row = tuple[NDArray[np.int32], NDArray[np.float64]]


@dataclass(frozen=True)
class LPBound:
    """What :func:`lp_bound` found.

    Attributes
    ----------
    bound
        A certified upper bound on the objective of every feasible path.
    lp_value
        The last relaxation's optimum as HiGHS reports it (not certified; NaN if none).
    rounds, cuts
        Relaxations solved, and cuts added between them.
    closed
        True when the last relaxation violates no cut: ``bound`` is the formulation's
        root bound, not one stopped early.
    runtime
        Wall seconds.
    """

    bound: float
    lp_value: float
    rounds: int
    cuts: int
    closed: bool
    runtime: float


@dataclass(frozen=True, eq=False)
class LPStats(ExactStats):
    """What :func:`solve` reports in ``Result.stats`` (besides :class:`ExactStats`'s).

    Attributes
    ----------
    knapsack, lp
        The knapsack bound and the LP's (None when the LP was not run).
    lp_rounds, cuts, closed
        As :class:`LPBound`.
    """

    knapsack: float | None = None
    lp: float | None = None
    lp_rounds: int | None = None
    cuts: int | None = None
    closed: bool | None = None


def node_profits(
    instance: Instance, nodes: NDArray[np.intp], first: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``r_v F(e_v)`` for the nodes ``nodes`` first reachable at costs ``first``."""
    rewards = np.asarray(instance.rewards, dtype=float)[nodes]
    f = np.asarray([float(instance.frontload(float(a))) for a in first], dtype=float)
    return np.asarray(np.maximum(rewards * f, 0.0), dtype=float)


def _fractional_knapsack(
    profit: NDArray[np.float64], weight: NDArray[np.float64], cap: float
) -> float:
    """The linear relaxation of the 0-1 knapsack (items of weight <= 0 taken whole)."""
    free = weight <= 0.0
    total = float(profit[free].sum())
    p, w = profit[~free], weight[~free]
    if cap <= 0.0 or p.size == 0:
        return total
    order = np.argsort(-(p / w), kind="stable")
    cum = np.cumsum(w[order])
    whole = int(np.searchsorted(cum, cap, side="right"))
    total += float(p[order[:whole]].sum())
    if whole < p.size:
        left = cap - (float(cum[whole - 1]) if whole > 0 else 0.0)
        total += float(p[order[whole]]) * max(0.0, left) / float(w[order[whole]])
    return total


def knapsack_bound(instance: Instance) -> float:
    """An upper bound on the objective in O(n^2) (see the module docstring)."""
    head, keep = _reach(instance, 1e-9)
    items = list(np.flatnonzero(keep))
    if instance.end_mode == "fixed":
        end = int(instance.end)  # type: ignore[arg-type]
        if head[end] <= budget_limit(instance.budget) * (1.0 + 1e-9):
            items.append(np.intp(end))
    if not items:
        return 0.0
    nodes = np.asarray(items, dtype=np.intp)
    profit = node_profits(instance, nodes, head[nodes])
    c = np.asarray(instance.costs, dtype=float)
    # Entering arcs come from the root or another item; leaving arcs go to another item.
    sub = c[np.ix_(np.concatenate([[instance.root], nodes]), nodes)].copy()
    sub[1 + np.arange(nodes.size), np.arange(nodes.size)] = np.inf
    enter = sub.min(axis=0)
    cap = budget_limit(instance.budget)
    best = _fractional_knapsack(profit, enter, cap)
    if nodes.size > 1:
        out = c[np.ix_(nodes, nodes)].copy()
        np.fill_diagonal(out, np.inf)
        leave = out.min(axis=1)
        half = _fractional_knapsack(profit, 0.5 * (enter + leave), cap + 0.5 * float(leave.max()))
        best = min(best, half)
    return best * (1.0 + MARGIN)


def arc_arrays(
    instance: Instance,
) -> tuple[Graph, tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]]:
    """The arcs :func:`light_graph` keeps, as arrays of tails, heads and costs (the
    root's arcs, the nodes' in row order, the arcs into the sink, the root's to the
    sink), and a graph of its nodes, sink and arrival windows without arcs."""
    n, root, mode = instance.n, instance.root, instance.end_mode
    c = np.asarray(instance.costs, dtype=float)
    limit = budget_limit(instance.budget)
    head = single_source(c, root)
    if mode == "free":
        sink, tail, to_sink = n, np.zeros(n), np.zeros(n)
    else:
        end = root if mode == "closed" else int(instance.end)  # type: ignore[arg-type]
        sink = n if mode == "closed" else end
        tail = single_source(c, end, reverse=True)
        to_sink = c[:, end]
    mask = head + tail <= limit
    mask[root] = False
    if mode == "fixed":
        mask[sink] = False
    nodes = np.flatnonzero(mask)
    first = nodes[c[root, nodes] + tail[nodes] <= limit]
    sub = head[nodes, None] + c[np.ix_(nodes, nodes)] + tail[None, nodes] <= limit
    np.fill_diagonal(sub, False)
    ii, jj = np.nonzero(sub)
    last = nodes[head[nodes] + to_sink[nodes] <= limit]
    direct = [root] if to_sink[root] <= limit else []
    tails = np.concatenate([np.full(first.size, root), nodes[ii], last, direct])
    heads = np.concatenate([first, nodes[jj], np.full(last.size, sink), [sink] * len(direct)])
    cost = np.concatenate(
        [c[root, first], c[nodes[ii], nodes[jj]], to_sink[last], to_sink[direct]]
    ).astype(float)
    lb = {int(v): float(head[v]) for v in nodes}
    ub = {int(v): float(limit - tail[v]) for v in nodes}
    if mode == "fixed":
        lb[sink], ub[sink] = float(head[sink]), float(limit)
    shell = Graph(instance, tuple(int(v) for v in nodes), sink, (), {}, lb, ub)
    return shell, (tails.astype(np.intp), heads.astype(np.intp), cost)


def light_graph(instance: Instance) -> Graph:
    """:func:`~figop_opt.models._common.build_graph`'s arcs and arrival windows from the
    distances from the root and to the end alone, in O(n^2) numpy: the same pruning
    test (``e_i + c_ij + tail_j <= limit``), with no all-pairs closure."""
    return arc_graph(*arc_arrays(instance))


def arc_graph(
    shell: Graph,
    arcs: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]],
    keep: NDArray[np.bool_] | None = None,
) -> Graph:
    """The graph of :func:`arc_arrays`'s arcs (those ``keep`` marks, or all), with the
    nodes, sink and windows of ``shell``."""
    tails, heads, cost = arcs
    idx = np.arange(tails.size) if keep is None else np.flatnonzero(keep)
    pairs = tuple(zip(tails[idx].tolist(), heads[idx].tolist(), strict=True))
    costs = dict(zip(pairs, cost[idx].tolist(), strict=True))
    return Graph(shell.instance, shell.nodes, shell.sink, pairs, costs, shell.lb, shell.ub)


class _Relaxation:
    """The orienteering LP in HiGHS: arcs, then a visit column per timed node."""

    def __init__(self, graph: Graph, threads: int) -> None:
        inst = graph.instance
        self.graph = graph
        self.arcs = np.asarray(graph.arcs, dtype=np.intp).reshape(-1, 2)
        cost = np.asarray([graph.cost[(int(i), int(j))] for i, j in self.arcs], dtype=float)
        timed = np.asarray(graph.timed, dtype=np.intp)
        self.m = self.arcs.shape[0]
        self.y_col = {int(v): self.m + t for t, v in enumerate(timed)}
        ncol = self.m + timed.size
        profits = node_profits(inst, timed, np.asarray([graph.lb[int(v)] for v in timed]))
        # HiGHS holds costs past 1e20 infinite and matrix entries under 1e-9 zero: the LP
        # is solved in units of the largest profit and of the budget, and its bound
        # scaled back, so that rewards and costs of any size give the same LP.
        top = float(np.max(profits, initial=0.0))
        self.scale = top if math.isfinite(top) and top > 0.0 else 1.0
        limit = budget_limit(inst.budget)
        per = limit if math.isfinite(limit) and limit > 0.0 else 1.0
        self.per = per
        self.c = np.zeros(ncol)
        self.c[self.m :] = profits / self.scale
        self.col_lo = np.zeros(ncol)
        if inst.end_mode == "fixed":
            self.col_lo[self.y_col[graph.sink]] = 1.0
        self.col_hi = np.ones(ncol)
        self.rows: list[Row] = []
        self._a: sp.csr_matrix | None = None  # self.rows as a matrix, built as asked
        self.lo: list[float] = []
        self.hi: list[float] = []
        self.h = highspy.Highs()  # type: ignore[no-untyped-call]
        # Without presolve every solve after the first starts from the last basis.
        options = (("output_flag", False), ("threads", int(threads)), ("presolve", "off"))
        for option, value in options:
            self.h.setOptionValue(option, value)
        self.h.addVars(ncol, self.col_lo, np.ones(ncol))
        self.h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32), self.c)
        self.h.changeObjectiveSense(highspy.ObjSense.kMaximize)
        self.add(*self._degree_rows(), [cost / per], [-math.inf], [limit / per])
        self.x = np.zeros(ncol)
        # The reduced costs (in the instance's units) of the multipliers of the last
        # certified bound: a column's move from its better end costs at least that much.
        self.reduced = np.zeros(0)
        # The multipliers of the last certified bound (LP units), and that bound.
        self.lam: NDArray[np.float64] | None = None
        self.bound_of_last = math.inf

    def _degree_rows(self) -> tuple[list[Row], list[float], list[float]]:
        """Out of the root once, into the end once, into and out of each node ``y``;
        each id's out- and in-degree row is kept in :attr:`out_row` and :attr:`in_row`
        (-1: none), the budget row's in :attr:`budget_row`."""
        g, tails, heads = self.graph, self.arcs[:, 0], self.arcs[:, 1]
        size = g.instance.n + 1
        self.out_row = np.full(size, -1, dtype=np.intp)
        self.in_row = np.full(size, -1, dtype=np.intp)
        rows: list[Row] = []

        def into(v: int, y: int | None = None) -> None:
            self.in_row[v] = len(rows)
            rows.append(_row(np.flatnonzero(heads == v), y))

        def out_of(v: int, y: int | None = None) -> None:
            self.out_row[v] = len(rows)
            rows.append(_row(np.flatnonzero(tails == v), y))

        out_of(g.instance.root)
        fixed = g.instance.end_mode == "fixed"
        if not fixed:
            into(g.sink)
        for v in g.nodes:
            into(v, self.y_col[v])
            out_of(v, self.y_col[v])
        if fixed:
            into(g.sink, self.y_col[g.sink])
        self.budget_row = len(rows)  # added next, by __init__
        ones = [1.0, 1.0] if not fixed else [1.0]
        rhs = ones + [0.0] * (len(rows) - len(ones))
        return rows, rhs, list(rhs)

    def add(
        self,
        rows: list[Row],
        lo: list[float],
        hi: list[float],
        more: list[NDArray[np.float64]] | None = None,
        more_lo: list[float] | None = None,
        more_hi: list[float] | None = None,
    ) -> None:
        """Add ``rows`` (and a dense row ``more`` over the arcs: the budget)."""
        if more is not None:
            rows = [*rows, *((np.arange(self.m, dtype=np.int32), v) for v in more)]
            lo, hi = [*lo, *(more_lo or [])], [*hi, *(more_hi or [])]
        if not rows:
            return
        starts = np.cumsum([0] + [len(cols) for cols, _ in rows[:-1]]).astype(np.int32)
        idx = np.concatenate([cols for cols, _ in rows]).astype(np.int32)
        val = np.concatenate([vals for _, vals in rows]).astype(float)
        lo_a = np.asarray([v if math.isfinite(v) else -_INF for v in lo], dtype=float)
        hi_a = np.asarray([v if math.isfinite(v) else _INF for v in hi], dtype=float)
        self.h.addRows(len(rows), lo_a, hi_a, idx.size, starts, idx, val)
        self.rows.extend(rows)
        self.lo.extend(lo)
        self.hi.extend(hi)

    def set_bounds(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        """The columns' bounds (a node of the branch-and-cut)."""
        changed = np.flatnonzero((lo != self.col_lo) | (hi != self.col_hi)).astype(np.int32)
        if changed.size:
            self.h.changeColsBounds(changed.size, changed, lo[changed], hi[changed])
            self.col_lo, self.col_hi = lo.copy(), hi.copy()

    def basis(self) -> tuple[list[Any], list[Any]]:
        """The statuses of the columns and rows in HiGHS's last basis."""
        b = self.h.getBasis()
        return list(b.col_status), list(b.row_status)

    def restore(self, basis: tuple[list[Any], list[Any]]) -> None:
        """Start the next solve from ``basis`` (of this LP, with fewer rows: the rows
        added since are basic); a list of statuses that is not a basis is ignored."""
        cols, rows = basis
        basic = highspy.HighsBasisStatus.kBasic
        rows = [*rows, *[basic] * (len(self.lo) - len(rows))]
        if len(cols) != self.c.size or cols.count(basic) + rows.count(basic) != len(rows):
            return  # not a basis of this LP (a column dropped while basic): start as is
        b = highspy.HighsBasis()
        b.col_status = cols
        b.row_status = rows
        b.valid = True
        self.h.setBasis(b)

    def status(self) -> str:
        """HiGHS's model status of the last run: ``optimal``, ``infeasible`` or ``other``."""
        st = self.h.getModelStatus()
        if st == highspy.HighsModelStatus.kOptimal:
            return "optimal"
        return "infeasible" if st == highspy.HighsModelStatus.kInfeasible else "other"

    def run(self, seconds: float) -> float | None:
        """Solve for at most ``seconds``; the certified bound of its duals (None without
        them, or when HiGHS finds the LP infeasible).  The point ``x`` is taken only
        from an optimal solve."""
        # HiGHS's time limit is on its own clock, which runs on over every solve.
        left = max(0.05, min(seconds, 1e7))
        self.h.setOptionValue("time_limit", float(self.h.getRunTime()) + left)
        self.h.run()
        sol = self.h.getSolution()
        if self.status() == "infeasible" or not sol.dual_valid:
            return None
        if self.status() == "optimal":
            self.x = np.asarray(sol.col_value, dtype=float)
        return self.certified(np.asarray(sol.row_dual, dtype=float))

    @property
    def value(self) -> float:
        """The LP optimum HiGHS reports."""
        return float(self.h.getInfo().objective_function_value)

    def _matrix(self) -> sp.csr_matrix:
        """The rows as one sparse matrix, extended by the rows added since last asked."""
        done = 0 if self._a is None else self._a.shape[0]
        if done < len(self.rows):
            new = self.rows[done:]
            r = np.concatenate([np.full(len(cols), i) for i, (cols, _) in enumerate(new)])
            cols = np.concatenate([cols for cols, _ in new])
            vals = np.concatenate([vals for _, vals in new])
            block = sp.csr_matrix((vals, (r, cols)), shape=(len(new), self.c.size))
            self._a = block if self._a is None else sp.vstack([self._a, block], format="csr")
        assert self._a is not None
        return self._a

    def certified(self, duals: NDArray[np.float64]) -> float:
        """The Lagrangian bound of the multipliers ``duals``, or of ``-duals`` (both are
        valid; the smaller is kept, whichever sign convention the solver has), in the
        instance's units."""
        a = self._matrix()
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        best = math.inf
        self.reduced = np.zeros(0)
        for lam in (duals, -duals):
            lam = np.where(((lam > 0) & ~np.isfinite(hi)) | ((lam < 0) & ~np.isfinite(lo)), 0, lam)
            side = lam * np.where(lam > 0, np.where(np.isfinite(hi), hi, 0.0), 0.0)
            side += lam * np.where(lam < 0, np.where(np.isfinite(lo), lo, 0.0), 0.0)
            reduced = self.c - a.T @ lam
            # Every column lies in [col_lo, col_hi]: each term at the column's better end.
            ends = np.where(reduced > 0, reduced * self.col_hi, reduced * self.col_lo)
            terms = np.concatenate([side, ends])
            got = float(terms.sum()) + MARGIN * (1.0 + float(np.abs(terms).sum()))
            if got < best:
                best, self.reduced, self.lam = got, reduced * self.scale, lam
        self.bound_of_last = best * self.scale
        return self.bound_of_last


def _row(cols: NDArray[np.intp], y: int | None = None) -> Row:
    """``sum of x over cols`` (``- y``, if given)."""
    if y is None:
        return cols.astype(np.int32), np.ones(cols.size)
    return np.append(cols, y).astype(np.int32), np.append(np.ones(cols.size), -1.0)


class _Separator:
    """The cuts a fractional point violates (see the module docstring)."""

    def __init__(self, lp: _Relaxation, conflicts: bool) -> None:
        self.lp = lp
        g = lp.graph
        self.size = g.instance.n + 1
        found = conflicting_pairs(g) if conflicts else []
        pairs = np.asarray(found, dtype=np.intp).reshape(-1, 2)
        self.pairs = np.asarray([[lp.y_col[int(i)], lp.y_col[int(j)]] for i, j in pairs])
        #: The sets of the subtour cuts the last :meth:`cuts` gave, with their nodes.
        self.sets: list[tuple[NDArray[np.bool_], int]] = []

    def cuts(self) -> tuple[list[Row], list[float], list[float]]:
        """The violated subtour and conflict cuts at the LP's point, and their sides."""
        found = self._subtours()
        self.sets = [(inside, k) for _, k, inside in found]
        rows = [_row(entering, self.lp.y_col[k]) for entering, k, _ in found]
        lo = [0.0] * len(rows)
        hi = [math.inf] * len(rows)
        conflicts = self._conflicts()
        rows += conflicts
        lo += [-math.inf] * len(conflicts)
        hi += [1.0] * len(conflicts)
        return rows, lo, hi

    def _conflicts(self) -> list[Row]:
        if self.pairs.size == 0:
            return []
        x = self.lp.x
        over = x[self.pairs[:, 0]] + x[self.pairs[:, 1]] - 1.0
        worst = np.argsort(-over)[: 2 * len(self.lp.graph.nodes)]
        return [(self.pairs[i].astype(np.int32), np.ones(2)) for i in worst if over[i] > CUT_EPS]

    def _subtours(self) -> list[tuple[NDArray[np.intp], int, NDArray[np.bool_]]]:
        """The violated subtour cuts: each one's entering arcs, node and set."""
        lp, g = self.lp, self.lp.graph
        xa = lp.x[: lp.m]
        y = {v: float(lp.x[col]) for v, col in lp.y_col.items() if v != g.sink}
        live = xa > CUT_EPS
        cap = np.floor(xa[live] / CUT_EPS).astype(np.int32)
        support = sp.csr_matrix(
            (cap, (lp.arcs[live, 0], lp.arcs[live, 1])), shape=(self.size, self.size)
        )
        support.sum_duplicates()
        out: list[tuple[NDArray[np.intp], int, NDArray[np.bool_]]] = []
        covered: set[int] = set()

        def take(members: NDArray[np.intp], k: int) -> None:
            # Only a cut violated on the exact values covers its set: one that the
            # flow's rounded capacities alone made look violated covers nothing, or it
            # would hide the violated cuts of the nodes inside it.
            inside = np.zeros(self.size, dtype=bool)
            inside[members] = True
            entering = np.flatnonzero(~inside[lp.arcs[:, 0]] & inside[lp.arcs[:, 1]])
            if float(xa[entering].sum()) < y[k] - CUT_EPS:
                out.append((entering, k, inside))
                covered.update(int(v) for v in members)

        for members, k in self._components(support, y):
            take(members, k)
        for k in sorted((v for v in y if y[v] > CUT_EPS), key=lambda v: -y[v]):
            if k not in covered:
                found = self._min_cut(support, k, y[k])
                if found is not None:
                    take(found, k)
        return out

    def _components(
        self, support: sp.csr_matrix, y: dict[int, float]
    ) -> list[tuple[NDArray[np.intp], int]]:
        """The weak components of the support without the root, each with its most
        visited node."""
        g = self.lp.graph
        root, sink = g.instance.root, g.sink
        _, label = connected_components(support, directed=True, connection="weak")
        found = []
        for comp in set(label.tolist()) - {int(label[root])}:
            members = np.flatnonzero(label == comp)
            members = members[(members != sink) & (members != root)]
            k = max((int(v) for v in members if int(v) in y), key=lambda v: y[v], default=-1)
            if k >= 0 and y[k] > CUT_EPS:
                found.append((members, k))
        return found

    def _min_cut(self, support: sp.csr_matrix, k: int, y_k: float) -> NDArray[np.intp] | None:
        """The side of ``k`` of a minimum root-``k`` cut of flow below ``y_k`` (None if
        the flow reaches ``y_k``); the root and the end are left out of it."""
        g = self.lp.graph
        root = g.instance.root
        flow = maximum_flow(support, root, k)
        if flow.flow_value * CUT_EPS >= y_k - CUT_EPS:
            return None
        residual = (support - flow.flow).tocsr()
        residual.data = np.where(residual.data > 0, residual.data, 0)
        residual.eliminate_zeros()
        reached = breadth_first_order(residual, root, directed=True, return_predecessors=False)
        side = np.ones(self.size, dtype=bool)
        side[reached] = False
        side[[root, g.sink]] = False
        return np.flatnonzero(side) if side[k] else None


def root_bound(
    instance: Instance, stop: AnyOf, *, graph: Graph | None = None, threads: int = 1
) -> LPBound:
    """:func:`lp_bound` under a stopping criterion (its time, an interrupt)."""
    start = time.perf_counter()
    g = _graph(instance) if graph is None else graph
    if len(g.nodes) > LP_MAX_NODES:
        raise ValueError(
            f"lp_bound: {len(g.nodes)} reachable optional nodes, more than {LP_MAX_NODES}"
        )
    lp = _Relaxation(g, threads)
    sep = _Separator(lp, conflicts=len(g.nodes) <= CLOSURE_MAX_NODES)
    history: list[float] = []
    cuts, closed = 0, False
    while not stop(-math.inf):
        bound = lp.run(stop.seconds_left())
        if bound is None:
            break
        history.append(min(bound, history[-1]) if history else bound)
        if tails_off(history, lp.scale):
            break
        rows, lo, hi = sep.cuts()
        if not rows:
            closed = lp.h.getModelStatus() == highspy.HighsModelStatus.kOptimal
            break
        lp.add(rows, lo, hi)
        cuts += len(rows)
    best = history[-1] if history else math.inf
    value = lp.value * lp.scale if history else math.nan
    runtime = time.perf_counter() - start
    logger.info("lp_bound: %d rounds, %d cuts, bound %.6g (%s), %.2f s", len(history), cuts,
                best, "closed" if closed else "open", runtime)  # fmt: skip
    return LPBound(best, value, len(history), cuts, closed, runtime)


def _graph(instance: Instance) -> Graph:
    """The LP's graph: with the all-pairs closure up to :data:`CLOSURE_MAX_NODES`
    reachable optional nodes, without it past them."""
    if reachable_at_least(instance) <= CLOSURE_MAX_NODES:
        return build_graph(instance)
    return light_graph(instance)


def lp_bound(instance: Instance, *, time_limit: float = 10.0, threads: int = 1) -> LPBound:
    """The orienteering LP's root bound with its cuts (see the module docstring).

    Parameters
    ----------
    instance
        The instance; at most :data:`LP_MAX_NODES` reachable optional nodes.
    time_limit
        Seconds for the rounds; the bound of the last relaxation solved is returned,
        certified whether or not the rounds closed (``math.inf`` if none was solved).
    threads
        HiGHS's threads.

    Returns
    -------
    LPBound
        The certified bound and what it took.

    Raises
    ------
    ValueError
        If the instance has more reachable optional nodes than :data:`LP_MAX_NODES`,
        or ``time_limit`` is not a non-negative finite number.
    TypeError
        If ``time_limit`` is not a number.
    """
    return root_bound(instance, criterion(None, time_limit), threads=threads)


def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: Mapping[str, Any] | None = None,
) -> Result:
    """The bound stage of the exact portfolio: ``initial`` (else the trivial path) with
    the smaller of :func:`knapsack_bound` and :func:`lp_bound` (the LP on instances of
    at most :data:`LP_MAX_NODES` reachable optional nodes; up to
    :data:`PRICED_MAX_NODES`, the same LP on a priced sparse arc set), under the common ``solve``
    signature; ``params`` takes no fields.  Status ``OPTIMAL`` when the path meets the
    bound within :data:`~figop_opt.result.TOLERANCE`, else ``TIME_LIMIT``."""
    if params:
        raise ValueError(f"lp_bound.solve takes no params, got {dict(params)!r}")
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed, warm=False)
    path, value = best_of(instance, initial, trivial_path(instance))
    knap = knapsack_bound(instance)
    lp = None
    least = reachable_at_least(instance)
    if least <= LP_MAX_NODES:
        g = _graph(instance)
        lp = root_bound(instance, crit, graph=g) if len(g.nodes) <= LP_MAX_NODES else None
    if lp is None and least <= PRICED_MAX_NODES:
        # Late: _priced builds on this module's relaxation.
        from figop_opt.models import _priced

        arrays = arc_arrays(instance)
        if len(arrays[0].nodes) <= PRICED_MAX_NODES:
            lp = _priced.priced_bound(instance, crit, arrays=arrays)
    bound = min(knap, lp.bound if lp is not None else math.inf)
    grain = value_grain(instance)
    if grain is not None:
        bound = grain_floor(bound, grain)
    if path is not None:
        bound = max(bound, value)
    gap = certified_gap(value, bound) if path is not None else None
    status = Termination.OPTIMAL if gap is not None and gap <= TOLERANCE else Termination.TIME_LIMIT
    stats = LPStats(
        compile_time=compile_time,
        certified_gap=gap,
        knapsack=knap,
        lp=None if lp is None else lp.bound,
        lp_rounds=None if lp is None else lp.rounds,
        cuts=None if lp is None else lp.cuts,
        closed=None if lp is None else lp.closed,
    )
    runtime = time.perf_counter() - t0
    return Result.build(
        instance, path, bound=bound, status=status, runtime=runtime, solver="lp_bound",
        solver_version=solver_version(), stats=stats,
    )  # fmt: skip
