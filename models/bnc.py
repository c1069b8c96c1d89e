"""Branch-and-cut for the orienteering problem on HiGHS's LP, with FIG-OP's profits.

The relaxation is :mod:`figop_opt.models.lp_bound`'s: the arc/visit formulation with
generalized subtour and conflict cuts, separated at every node and kept for all of
them (each cut is valid for every path).  The search is our own loop over HiGHS's dual
simplex, warm-started from the last basis, since HiGHS takes no cuts from a callback:

- **nodes** are bound fixings of visit and arc columns; a node's LP is re-solved and cut
  for at most :attr:`BnCParams.cut_rounds` rounds, and its certified bound (from the
  duals, as in :mod:`~figop_opt.models.lp_bound`) is at most its parent's;
- a node is **pruned** when its bound cannot beat the incumbent (rounded down to the
  objective's grain, for integer rewards and a constant ``F``), or when HiGHS finds its
  LP infeasible;
- **reduced-cost fixing**: the multipliers of the root's certified bound give every
  column a reduced cost, and a path with the column at its other end is worth at most
  the bound less that cost; a column for which that is no better than the incumbent is
  fixed for the whole search (every :data:`ROOT_FIX_EVERY` of the root's cut rounds, and
  again whenever the incumbent improves), and the LP is
  rebuilt without the arcs so fixed once they are :data:`SHRINK_SHARE` of its arcs
  (HiGHS's simplex pays for every column of the cuts, fixed or not).  Each node fixes
  its children's columns the same way by its own multipliers.  What a fixing cuts off
  is bounded as a pruned subtree;
- **branching** on the fractional visit of the best product of its two sides'
  pseudocosts (the bound's fall per unit of change, learnt from the children branched
  so far; the mean where a visit has none yet, so the first choice is the visit nearest
  one half), then (all visits integral but a route fractional) on the arc nearest one
  half; the visit branch first; each child's LP starts from its parent's last basis;
- **best bound first**, so that the open nodes' largest bound is the global bound at
  every moment;
- an **integral point** that violates no cut is a path: the evaluator scores it, and it
  becomes the incumbent if better; the first incumbent is the best of the path given,
  FIG-GLS's (:func:`~figop_opt.models._incumbent.first_incumbent`: a tenth of the time,
  at most 2 s) and the trivial path; a search running beside (``incumbents``: the
  exact portfolio's FIG-GLS) hands over its better paths before every LP solve.

With a constant ``F`` (the classic OP) the profits are the rewards and the search
closes the gap.  With a frontloaded ``F`` the objective is split by a staircase of ``F``
(:mod:`figop_opt.models._staircase`, :attr:`BnCParams.levels`): one orienteering
problem on the whole budget (the base layer) and one for each level ``T_j`` of ``F``,
whose profits are each node's drop of ``F`` across the level.  Each is searched as
above; the sum of their bounds bounds every path, and the base layer's paths are
scored with the true ``F``.  The levels below the whole budget come first, on
:attr:`BnCParams.level_share` of the time, then the base layer on the rest; while every
layer closes with time left, the steps are split and the levels searched again; with
time left and layers of the pass that stands still open (one stopped by its part of
the time, the others closed early), their searches go on from where they stopped.  A
level is the root and the nodes first reachable within it.  The levels within which
at most 62 nodes are reachable are replaced, when the label-setting DP proves it in
its time, by one FIG-OP on the true ``F`` (the **head**,
:func:`~figop_opt.models._staircase.head`): one prefix serves all of them.  The staircase is not
exact in general: each level takes its own best prefix where one path must serve them
all.

The result's bound is the largest of the incumbent's objective, the bounds of what
fixings and the tolerance closed, and the leaves' and open nodes' bounds (these never
above the root's).  A node the clock stops goes back to the queue with its bound.
Status ``OPTIMAL`` when that is within :data:`~figop_opt.result.TOLERANCE` of the
incumbent; ``CONVERGED`` when every node is closed short of that (a frontloaded
``F``); ``ITERATION_LIMIT`` at :attr:`BnCParams.node_limit`; else the criterion's.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from figop_opt.instance import Instance
from figop_opt.models import dp
from figop_opt.models._common import arrivals, best_of, decode_successors, reachable_at_least
from figop_opt.models._incumbent import begin, first_incumbent
from figop_opt.models._staircase import Layer, head, layers, levels_of, refine
from figop_opt.models.bounds import grain_floor, value_grain
from figop_opt.models.lp_bound import (
    CLOSURE_MAX_NODES,
    LP_MAX_NODES,
    MARGIN,
    _graph,
    _Relaxation,
    _Separator,
    knapsack_bound,
    tails_off,
)
from figop_opt.params import Params
from figop_opt.result import TOLERANCE, Result, Termination, certified_gap, solver_version
from figop_opt.stats import ExactStats
from figop_opt.stop import AnyOf, StoppingCriterion
from figop_opt.threads import MAX_THREADS

__all__ = ["BnCParams", "BnCStats", "run", "solve"]

logger = logging.getLogger(__name__)

#: A column within this of 0 or 1 counts as integral.
INTEGRAL = 1e-6

#: The share of the LP's arcs fixed at 0 (by reduced costs) that has it rebuilt.
SHRINK_SHARE = 0.3

#: The root's cut rounds between two fixings by its reduced costs.
ROOT_FIX_EVERY = 5

#: The staircase's levels by default, and the most it takes (each is a search).
LEVELS = 32
MAX_LEVELS = 1_000

#: The refinements of the staircase stop once a pass takes less than this share of the
#: gap it started from.
REFINE_GAIN = 0.1

#: The share of the levels' time the exact head's DP may take.
HEAD_SHARE = 0.5


@dataclass(frozen=True)
class BnCParams(Params):
    """Parameters of the branch-and-cut.

    Attributes
    ----------
    cut_rounds
        The most LP solves (with cuts between them) at a node other than the root.
    root_rounds
        The most at the root.
    node_limit
        The most nodes processed (None: no limit), by each layer's search with a
        frontloaded ``F``; an iteration limit that makes a run independent of the
        machine's speed.
    threads
        HiGHS's threads.
    levels
        With a frontloaded ``F``: the levels of its staircase (1: the profits
        ``r_v F(e_v)`` alone), each an orienteering problem of its own
        (:mod:`figop_opt.models._staircase`).
    level_share
        The share of the time the levels below the whole budget get together, the
        base layer the rest.
    max_levels
        The most levels the refinements reach: while every layer closes short of a
        proof with time left, each step of the staircase is split in two.
    exact_head
        Whether the levels within which at most 62 nodes are reachable are replaced by
        one FIG-OP on them, proved by the label-setting DP
        (:func:`~figop_opt.models._staircase.head`), when it proves in its time.
    """

    TOML_TABLE: ClassVar[str] = "bnc"

    cut_rounds: int = 5
    root_rounds: int = 400
    node_limit: int | None = None
    threads: int = 1
    levels: int = LEVELS
    level_share: float = 0.5
    max_levels: int = 128
    exact_head: bool = True

    def __post_init__(self) -> None:
        self._int("cut_rounds", 1)
        self._int("root_rounds", 1)
        self._int("node_limit", 0, optional=True)
        self._int("threads", 1, most=MAX_THREADS)
        self._int("levels", 1, most=MAX_LEVELS)
        self._int("max_levels", 1, most=MAX_LEVELS)
        self._bool("exact_head")
        self._number("level_share", 0.0, 1.0, open_low=True, open_high=True)


@dataclass(frozen=True, eq=False)
class BnCStats(ExactStats):
    """What the branch-and-cut reports in ``Result.stats`` (besides ExactStats's).

    Attributes
    ----------
    nodes, open_nodes
        Nodes processed, and those left open at the end.
    cuts
        Cuts added over the search.
    root_bound
        The root's certified bound (with a frontloaded ``F``: the sum of the layers').
    fixed
        Columns (arcs and visits) fixed for a whole search by the root's reduced costs.
    layers
        With a frontloaded ``F``, each layer's ``budget``, ``bound``, ``nodes``,
        ``open_nodes`` and ``runtime``, the base layer first (of the pass whose bound
        stands).
    passes
        With a frontloaded ``F``, the passes over the levels (1 without a refinement).
    """

    nodes: int | None = None
    open_nodes: int | None = None
    cuts: int | None = None
    root_bound: float | None = None
    fixed: int | None = None
    layers: list[dict[str, Any]] | None = None
    passes: int | None = None


@dataclass(order=True)
class _Node:
    key: float  # minus the parent's bound: the heap pops the largest bound first
    order: int
    bound: float = field(compare=False)
    fix: tuple[tuple[int, float], ...] = field(compare=False, default=())
    basis: Any = field(compare=False, default=None)  # the parent's last LP basis
    # The visit branched on (its place in the visit columns), its side, the change of
    # its value: for the pseudocosts.
    branched: tuple[int, int, float] | None = field(compare=False, default=None)


#: :func:`solve`'s ``incumbents``: the best path another search holds, or None.
Feed = Callable[[], Sequence[int] | None]


class _Search:
    """The tree, the incumbent and the bounds of one run."""

    def __init__(
        self, instance: Instance, prm: BnCParams, stop: AnyOf, feed: Feed | None = None
    ) -> None:
        self.instance = instance
        self.prm = prm
        self.stop = stop
        self.feed = feed
        self.fed: Sequence[int] | None = None  # the feed's last path
        g = _graph(instance)
        self.lp = _Relaxation(g, prm.threads)
        self.sep = _Separator(self.lp, conflicts=len(g.nodes) <= CLOSURE_MAX_NODES)
        self.grain = value_grain(instance)
        self.path: list[int] | None = None
        self.value = -math.inf
        self.leaf_bound = -math.inf
        self.lost = -math.inf  # the largest bound of a subtree left unsearched
        self.pruned = -math.inf  # the largest bound of a subtree closed by the tolerance
        self.node_limit_hit = False
        self.nodes = self.cuts = self.order = 0
        self.open: list[_Node] = []
        self.root_bound = math.inf
        self.base_lo, self.base_hi = self.lp.col_lo.copy(), self.lp.col_hi.copy()
        self.y_cols = np.asarray(
            [c for v, c in self.lp.y_col.items() if v != g.sink], dtype=np.intp
        )
        # The root's best certified bound and the reduced costs of its multipliers.
        self.root_cert = math.inf
        self.root_reduced: np.ndarray | None = None
        self.fixed = 0
        self.dropped_since = 0  # arcs fixed at 0 since the LP was last rebuilt
        self.last_cert = math.inf  # the last certified bound and its reduced costs
        self.last_reduced: NDArray[np.float64] | None = None
        # Pseudocosts of the visits (row 0: the 0-side, row 1: the 1-side).
        self.pc_sum = np.zeros((2, self.y_cols.size))
        self.pc_count = np.zeros((2, self.y_cols.size))

    def poll(self) -> None:
        """Offer the feed's path (:func:`solve`'s ``incumbents``) when it is a new one."""
        if self.feed is None:
            return
        path = self.feed()
        if path is not None and path is not self.fed:
            self.fed = path
            try:
                self.offer(path)
            except (TypeError, ValueError, IndexError) as e:
                raise type(e)(f"incumbents() must return a path or None: {e}") from e

    def offer(self, path: Sequence[int] | None) -> None:
        """Take ``path`` as the incumbent if it is feasible and better."""
        best, value = best_of(self.instance, self.path, path)
        if best is not None and value > self.value:
            self.path, self.value = best, value
            self.fix_by_reduced_costs()

    def fixings(
        self, cert: float, rc: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
    ) -> list[tuple[int, float, float]]:
        """The columns free in ``[lo, hi]`` whose move from their end in an LP of
        certified bound ``cert`` and reduced costs ``rc`` would take that bound down to
        the incumbent's value: by the same multipliers, every path of the box with the
        column at its other end is worth at most ``cert - |rc|``.  Each as ``(column,
        the value it is fixed at, the bound of the other side)``."""
        if self.path is None or rc.size != lo.size:
            return []
        free = lo < hi
        slack = 1.0 - 1e-7  # the certificate's margin, on the side of a larger bound
        up = cert + np.minimum(rc, 0.0) * slack  # the column at 1
        down = cert - np.maximum(rc, 0.0) * slack  # the column at 0
        near = self.value + abs(self.value) * 10 * TOLERANCE + (self.grain or 0.0)
        out = [
            (int(col), 0.0, float(up[col]))
            for col in np.flatnonzero(free & (rc < 0.0) & (up <= near))
            if not self.beats(float(up[col]))
        ]
        out += [
            (int(col), 1.0, float(down[col]))
            for col in np.flatnonzero(free & (rc > 0.0) & (down <= near))
            if not self.beats(float(down[col]))
        ]
        return out

    def fix_by_reduced_costs(self) -> None:
        """Fix, for the whole search, the columns :meth:`fixings` finds by the root's
        multipliers; the largest bound of what they cut off counts as pruned."""
        if self.root_reduced is None:
            return
        for col, value, bound in self.fixings(
            self.root_cert, self.root_reduced, self.base_lo, self.base_hi
        ):
            self.base_lo[col] = self.base_hi[col] = value
            self.pruned = max(self.pruned, bound)
            self.fixed += 1
            self.dropped_since += int(col < self.lp.m and value == 0.0)

    def beats(self, bound: float) -> bool:
        """Whether a subtree of this bound can hold a path better than the incumbent."""
        if self.grain is not None:
            bound = grain_floor(bound, self.grain)
        if self.path is None:
            return True
        return bound > self.value + TOLERANCE * max(abs(self.value), abs(bound), 1e-300)

    def process(self, node: _Node, rounds: int) -> float:
        """Bound ``node`` (re-solving and cutting for at most ``rounds``, fewer once ten
        rounds gain less than a relative 1e-4); branch or close it.  Returns its bound
        (``-inf`` when its LP is infeasible)."""
        lo, hi = self.base_lo.copy(), self.base_hi.copy()
        for col, value in node.fix:
            lo[col] = hi[col] = value
        self.lp.set_bounds(lo, hi)
        if node.basis is not None:
            self.lp.restore(node.basis)
        bound = node.bound
        history: list[float] = []
        for _ in range(rounds):
            self.poll()
            got = self.lp.run(self.stop.seconds_left())
            if got is None:
                if self.lp.status() == "infeasible":
                    return -math.inf
                if self.stop(-math.inf):  # the clock: back to the queue, for a resume
                    self._requeue(node, bound)
                    return bound
                self.lost = max(self.lost, bound)  # unsolved: its subtree keeps its bound
                return bound
            if node.order == 0 and got <= self.root_cert:
                self.root_cert, self.root_reduced = got, self.lp.reduced.copy()
            self.last_cert, self.last_reduced = got, self.lp.reduced
            bound = min(bound, got)
            history.append(bound)
            if not self.beats(bound):
                self.pruned = max(self.pruned, bound)
                return bound
            if self.stop(-math.inf):
                self._requeue(node, bound)
                return bound
            if self.lp.status() != "optimal":
                self.lost = max(self.lost, bound)  # no point to go on from
                return bound
            if tails_off(history, self.lp.scale):
                break
            if node.order == 0 and len(history) % ROOT_FIX_EVERY == 0 and self._fix_at_root():
                continue  # the LP was rebuilt: solve it again before cutting
            rows, rlo, rhi = self.sep.cuts()
            if not rows:
                self._leaf_or_branch(node, bound)
                return bound
            self.lp.add(rows, rlo, rhi)
            self.cuts += len(rows)
        self._branch(node, bound)
        return bound

    def _requeue(self, node: _Node, bound: float) -> None:
        """Put a node the clock stopped back in the queue, with the bound it reached."""
        heapq.heappush(self.open, replace(node, key=-bound, bound=bound))

    def _fix_at_root(self) -> bool:
        """Fix columns by the root's best multipliers so far, between its cut rounds;
        rebuild the LP if that drops enough arcs (True: its point is gone)."""
        self.fix_by_reduced_costs()
        rebuilt = self._shrink_if_due()
        self.lp.set_bounds(self.base_lo.copy(), self.base_hi.copy())
        return rebuilt

    def _shrink_if_due(self) -> bool:
        """Rebuild the LP once the arcs fixed at 0 since the last rebuild are
        :data:`SHRINK_SHARE` of its arcs (True if it was rebuilt)."""
        if self.dropped_since < SHRINK_SHARE * self.lp.m:
            return False
        self.shrink()
        return True

    def _leaf_or_branch(self, node: _Node, bound: float) -> None:
        x = self.lp.x
        frac = np.abs(x - np.round(x))
        if float(frac.max(initial=0.0)) <= INTEGRAL:
            succ = decode_successors(self.lp.graph.arcs, x[: self.lp.m])
            self.offer(self.lp.graph.to_path(succ))
            self.leaf_bound = max(self.leaf_bound, bound)
            return
        self._branch(node, bound)

    def learn(self, node: _Node, bound: float) -> None:
        """Record the bound's fall per unit of change at a child of a visit branch."""
        if node.branched is None:
            return
        t, side, change = node.branched
        floor = self.value if self.path is not None else 0.0
        fall = max(0.0, node.bound - (bound if bound > -math.inf else min(floor, node.bound)))
        self.pc_sum[side, t] += fall / max(change, INTEGRAL)
        self.pc_count[side, t] += 1

    def _choose(self) -> tuple[int, tuple[int, int, float] | None, float]:
        """The column to branch on: among the fractional visits, the best product of
        the falls of the two sides their pseudocosts predict (the mean pseudocost where
        a side has none yet); else the arc nearest one half.  With the visit's place
        and its value."""
        x = self.lp.x
        ys = self.y_cols
        f = x[ys] if ys.size else np.zeros(0)
        frac = np.flatnonzero((f > INTEGRAL) & (f < 1.0 - INTEGRAL))
        if frac.size:
            count = self.pc_count[:, frac]
            seen = self.pc_count.sum(axis=1)
            mean = np.where(seen > 0, self.pc_sum.sum(axis=1) / np.maximum(seen, 1), 1.0)
            pc = np.where(count > 0, self.pc_sum[:, frac] / np.maximum(count, 1), mean[:, None])
            fv = f[frac]
            with np.errstate(over="ignore"):  # rewards near 1e300: inf ranks first, valid
                score = np.maximum(pc[0] * fv, 1e-9) * np.maximum(pc[1] * (1.0 - fv), 1e-9)
            t = int(frac[int(np.argmax(score))])
            return int(ys[t]), (t, 0, 0.0), float(f[t])
        arcs = np.abs(x[: self.lp.m] - 0.5)
        return int(np.argmin(arcs)), None, 0.0

    def _branch(self, node: _Node, bound: float) -> None:
        """Two children on the column :meth:`_choose` picks; the 1-branch first."""
        col, visit, value_now = self._choose()
        basis = self.lp.basis()
        local: tuple[tuple[int, float], ...] = ()
        if node.order != 0 and self.last_reduced is not None:
            found = self.fixings(self.last_cert, self.last_reduced, self.lp.col_lo, self.lp.col_hi)
            local = tuple((c, v) for c, v, _ in found if c != col)
            self.pruned = max([self.pruned, *(b for _, _, b in found)])
        for value in (1.0, 0.0):
            self.order += 1
            branched = None
            if visit is not None:
                branched = (visit[0], int(value), abs(value - value_now))
            fix = (*node.fix, *local, (col, value))
            heapq.heappush(self.open, _Node(-bound, self.order, bound, fix, basis, branched))

    def shrink(self) -> None:
        """Rebuild the LP without the arcs fixed at 0 for the whole search, once they
        are :data:`SHRINK_SHARE` of its arcs: HiGHS's simplex pays for every column of
        the cuts, fixed or not.  The cuts, the fixings, the open nodes and the root's
        reduced costs carry over; an open node that needs a dropped arc is pruned (its
        region is within the fixing's bound, already counted)."""
        old = self.lp
        keep_arcs = np.flatnonzero(self.base_hi[: old.m] > 0.0)
        self.dropped_since = 0
        if keep_arcs.size == old.m:
            return
        keep = np.concatenate([keep_arcs, np.arange(old.m, old.c.size)])
        new_of = np.full(old.c.size, -1, dtype=np.intp)
        new_of[keep] = np.arange(keep.size)
        graph = replace(old.graph, arcs=tuple(old.graph.arcs[int(a)] for a in keep_arcs))
        lp = _Relaxation(graph, self.prm.threads)
        first = len(lp.rows)  # the rows every relaxation starts with
        rows: list[tuple[NDArray[np.int32], NDArray[np.float64]]] = []
        for cols, vals in old.rows[first:]:
            mapped = new_of[cols]
            live = mapped >= 0
            rows.append((mapped[live].astype(np.int32), vals[live]))
        lp.add(rows, old.lo[first:], old.hi[first:])
        self.sep.lp = lp
        self.sep.pairs = new_of[self.sep.pairs] if self.sep.pairs.size else self.sep.pairs
        self.lp = lp
        self.base_lo, self.base_hi = self.base_lo[keep], self.base_hi[keep]
        self.y_cols = new_of[self.y_cols]
        if self.root_reduced is not None:
            self.root_reduced = self.root_reduced[keep]
        kept: list[_Node] = []
        for node in self.open:
            if any(value > 0.0 and new_of[col] < 0 for col, value in node.fix):
                continue
            fix = tuple((int(new_of[col]), value) for col, value in node.fix if new_of[col] >= 0)
            basis = None
            if node.basis is not None:
                basis = ([node.basis[0][int(c)] for c in keep], node.basis[1])
            kept.append(replace(node, fix=fix, basis=basis))
        self.open = kept
        heapq.heapify(self.open)
        logger.debug("bnc: LP rebuilt on %d of %d arcs", keep_arcs.size, old.m)

    def global_bound(self) -> float:
        """The largest bound of what is left to search, of the leaves, of the subtrees
        closed within the tolerance (not by the incumbent's value: a pruned bound up to
        a relative :data:`~figop_opt.result.TOLERANCE` above it still counts) and the
        incumbent."""
        top = -self.open[0].key if self.open else -math.inf
        searched = min(self.root_bound, max(top, self.leaf_bound, self.lost))
        # The root's bound is of the box its fixings left (the rest is pruned): the
        # pruned bounds and the incumbent stand beside it, not under it.
        return max(searched, self.pruned, self.value)

    def run(self) -> None:
        root = _Node(0.0, 0, math.inf)
        self.root_bound = self.process(root, self.prm.root_rounds)
        self.nodes = 1
        self.fix_by_reduced_costs()
        self.shrink()
        logger.debug("bnc: root %.6g, %d columns fixed by reduced costs", self.root_bound,
                     self.fixed)  # fmt: skip
        if self.root_bound == -math.inf:  # the LP is infeasible: no path at all
            self.root_bound = self.value if self.path is not None else 0.0
        self.explore()

    def resume(self, stop: AnyOf) -> None:
        """Search on from where the last stop left the tree, until ``stop``."""
        self.stop = stop
        self.explore()

    def explore(self) -> None:
        """Process the open nodes, best bound first, until none is left or the stop."""
        while self.open and not self.stop(-math.inf):
            if self.prm.node_limit is not None and self.nodes >= self.prm.node_limit:
                self.node_limit_hit = True
                break
            self._shrink_if_due()
            node = heapq.heappop(self.open)
            if not self.beats(node.bound):
                self.pruned = max(self.pruned, node.bound)
                continue
            self.learn(node, self.process(node, self.prm.cut_rounds))
            self.nodes += 1
        # Whatever stays open keeps its parent's bound: still valid.
        closed = [n.bound for n in self.open if not self.beats(n.bound)]
        self.pruned = max([self.pruned, *closed])
        self.open = [n for n in self.open if self.beats(n.bound)]
        heapq.heapify(self.open)


def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: BnCParams | Mapping[str, Any] | None = None,
) -> Result:
    """Branch-and-cut under the common ``solve`` signature (see the module docstring).

    Parameters
    ----------
    instance
        At most :data:`~figop_opt.models.lp_bound.LP_MAX_NODES` reachable optional nodes.
    stop, time_limit
        When to stop (:func:`figop_opt.stop.criterion`).
    seed
        Unused (the search is deterministic); checked as every solver's.
    initial
        A path to start from (its objective is the first incumbent).
    params
        :class:`BnCParams` or a mapping of its fields.

    Returns
    -------
    Result
        The incumbent and the global bound.

    Raises
    ------
    ValueError
        For more reachable optional nodes than the LP models, or bad arguments.
    """
    return run(instance, stop=stop, time_limit=time_limit, seed=seed, initial=initial,
               params=params)  # fmt: skip


def run(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: BnCParams | Mapping[str, Any] | None = None,
    incumbents: Feed | None = None,
) -> Result:
    """:func:`solve`, with the paths of a search running beside it.

    ``incumbents`` is a callable of no arguments that returns the best path that
    search holds (or None).  It is asked before every LP solve, and a new path is
    offered as the incumbent, so the search prunes and fixes columns against it while
    that search runs (the exact portfolio's FIG-GLS, through
    :func:`figop_opt.heuristics.gls.run`'s ``on_best``).  It is asked only where the
    search is on the instance itself (a constant ``F``, or ``levels`` 1): the
    staircase's layers are other instances.  A path that is infeasible or no better is
    ignored.
    """
    prm = BnCParams.coerce(params)
    if incumbents is not None and not callable(incumbents):
        raise TypeError(f"incumbents must be a callable of no arguments, got {incumbents!r}")
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed)
    least = reachable_at_least(instance)
    if least > LP_MAX_NODES:
        raise ValueError(
            f"instance.n: bnc models at most {LP_MAX_NODES} reachable optional nodes, "
            f"this instance has {least}"
        )
    start, _ = first_incumbent(instance, initial, 1, crit)  # FIG-GLS's, for a few seconds
    if not instance.frontload.is_constant and prm.levels > 1:
        return _staircase(instance, prm, crit, t0, compile_time, start)
    built = time.perf_counter()
    search = _Search(instance, prm, crit, incumbents)
    build = time.perf_counter() - built
    search.offer(start)
    search.run()
    return _result(search, crit, t0, (compile_time, build))


def _prefix(instance: Instance, path: Sequence[int] | None, budget: float) -> list[int] | None:
    """The nodes of ``path`` reached by ``budget``: a path of a layer of that budget."""
    if path is None:
        return None
    reached = arrivals(instance, path)
    keep = 1 + sum(1 for a in reached if a <= budget)
    return list(path[:keep])


class _Settled:
    """A layer answered without a search of its own, in a search's shape: one the clock
    left no time for (its knapsack bound, open: no refinement follows it, no
    CONVERGED), or the head the DP proved (its optimum, closed)."""

    def __init__(
        self,
        instance: Instance,
        bound: float,
        *,
        closed: bool,
        path: list[int] | None = None,
        value: float = -math.inf,
    ) -> None:
        self.instance = instance
        self.bound = bound
        self.path = path
        self.value = value
        self.grain = None
        self.nodes = self.cuts = self.fixed = 0
        self.open: list[None] = [] if closed else [None]
        self.node_limit_hit = False
        self.root_bound = bound

    def global_bound(self) -> float:
        return self.bound


def _head(
    layer: Layer, crit: AnyOf, share: AnyOf, instance: Instance, path: list[int] | None
) -> _Settled | None:
    """The head by the label-setting DP, on :data:`HEAD_SHARE` of ``share``: its optimum
    if proved, else None (the levels it would replace are searched instead)."""
    start = layer.path_of(_prefix(instance, path, layer.budget))
    res = dp.solve(layer.instance, stop=AnyOf(crit, share.share(HEAD_SHARE)), initial=start)
    if res.status is not Termination.OPTIMAL or res.bound is None:
        logger.info("bnc: the head (%.4g) not proved: its levels are searched", layer.budget)
        return None
    found = None if res.path is None else list(res.path)
    value = -math.inf if res.objective is None else float(res.objective)
    return _Settled(layer.instance, float(res.bound), closed=True, path=found, value=value)


def _layer(layer: Layer, prm: BnCParams, stop: AnyOf, start: list[int] | None) -> Any:
    """One layer's search, from ``start``, run to its end or ``stop`` (not built once
    ``stop`` holds: a :class:`_Settled` with its knapsack bound)."""
    if stop(-math.inf):
        return _Settled(layer.instance, knapsack_bound(layer.instance), closed=False)
    search = _Search(layer.instance, prm, stop)
    search.offer(start)
    search.run()
    return search


def _layer_bound(search: Any) -> float:
    """A layer's certified bound (0 when it has no path at all, its LP infeasible)."""
    bound = min(search.global_bound(), knapsack_bound(search.instance))
    if search.grain is not None and math.isfinite(bound):
        bound = grain_floor(bound, search.grain)
    if search.path is not None:
        bound = max(bound, search.value)
    return max(bound, 0.0)


#: A layer, its search (or what stands for one) and its seconds.
Run = tuple[Layer, Any, float]


def _pass(
    parts: Sequence[Layer],
    prm: BnCParams,
    crit: AnyOf,
    share: AnyOf,
    instance: Instance,
    path: list[int] | None,
) -> list[Run]:
    """The levels ``parts`` in increasing budget, each from the prefix of ``path`` and on
    an equal part of what is left of ``share`` (what one leaves, the next gets)."""
    runs = []
    for k, layer in enumerate(parts):
        began = time.perf_counter()
        part = share.share(1.0 / (len(parts) - k))
        start = layer.path_of(_prefix(instance, path, layer.budget))
        search = _layer(layer, prm, AnyOf(crit, part), start)
        runs.append((layer, search, time.perf_counter() - began))
    return runs


def _closed(runs: Sequence[Run]) -> bool:
    return all(not s.open and not s.node_limit_hit for _, s, _ in runs)


def _staircase(
    instance: Instance,
    prm: BnCParams,
    crit: AnyOf,
    t0: float,
    compile_time: float,
    start: list[int] | None,
) -> Result:
    """The staircase of a frontloaded ``F`` (:mod:`figop_opt.models._staircase`): the
    exact head if the DP proves it, the levels above it (``level_share`` of the time),
    then the base layer on all that is left, then the refinements
    (:func:`_refined`).  The answer is the best of ``start`` and the base layer's
    paths, with the sum of the layers' bounds."""
    built = time.perf_counter()
    steps = levels_of(instance, prm.levels)
    base, *parts = layers(instance, prm.levels, steps)
    first = head(instance, steps) if prm.exact_head else None
    build = time.perf_counter() - built
    path, value = best_of(instance, start)
    share = crit.share(prm.level_share) if parts else crit
    covered: Run | None = None
    if first is not None:
        began = time.perf_counter()
        proved = _head(first, crit, share, instance, path)
        if proved is not None:
            covered = (first, proved, time.perf_counter() - began)
    runs = _pass(_above(parts, covered), prm, crit, share, instance, path)
    began = time.perf_counter()
    top = _layer(base, prm, crit, path)
    top_run = (base, top, time.perf_counter() - began)
    path, value = best_of(instance, path, top.path)
    fixed = [top_run] if covered is None else [top_run, covered]
    runs, bound, passes = _refined(instance, prm, crit, steps, fixed, runs, path, value)
    path, value, bound = _resumed(instance, crit, [*fixed, *runs], (path, value), bound)
    return _staircase_result(
        instance, crit, [*fixed, *runs], bound, (path, value), passes,
        (t0, compile_time, build), covered,
    )  # fmt: skip


def _resumed(
    instance: Instance,
    crit: AnyOf,
    standing: Sequence[Run],
    best: tuple[list[int] | None, float],
    bound: float,
) -> tuple[list[int] | None, float, float]:
    """With time left and layers of the standing pass still open (a layer stopped by
    its part of the time, and the others closed early), their searches go on, each on
    an equal part of what is left (what one leaves, the next gets).  The best path (the
    base layer's are FIG-OP's paths), its value, and the smaller bound."""
    path, value = best
    waiting = [s for _, s, _ in standing if isinstance(s, _Search) and s.open]
    for k, search in enumerate(waiting):
        if crit(-math.inf):
            break
        search.resume(AnyOf(crit, crit.share(1.0 / (len(waiting) - k))))
    if not waiting:
        return path, value, bound
    path, value = best_of(instance, path, standing[0][1].path)
    return path, value, min(bound, _sum_bound(instance, standing))


def _above(levels: Sequence[Layer], covered: Run | None) -> list[Layer]:
    """The levels the head (if proved) does not stand for."""
    return [p for p in levels if covered is None or p.budget > covered[0].budget]


def _sum_bound(instance: Instance, runs: Sequence[Run]) -> float:
    """The sum of the layers' bounds (with a margin for its rounding), at most the
    instance's knapsack bound."""
    total = math.fsum(_layer_bound(s) for _, s, _ in runs)
    return min(total * (1.0 + MARGIN), knapsack_bound(instance))


def _refined(
    instance: Instance,
    prm: BnCParams,
    crit: AnyOf,
    steps: list[float],
    fixed: list[Run],
    runs: list[Run],
    path: list[int] | None,
    value: float,
) -> tuple[list[Run], float, int]:
    """While every layer closes with time left short of a proof, the levels refined (a
    level more in each step, the top one kept, so the base layer's bound stands) and
    searched again, up to ``max_levels``; the smaller sum stands, and the refinements
    stop once a pass gains less than :data:`REFINE_GAIN` of the gap.  Returns the
    levels' runs that stand, the bound and the passes made."""
    covered = fixed[1] if len(fixed) > 1 else None
    bound, passes = _sum_bound(instance, [*fixed, *runs]), 1
    while (
        _closed([*fixed, *runs]) and not crit(-math.inf) and path is not None
        and (certified_gap(value, max(bound, value)) or 0.0) > TOLERANCE
    ):  # fmt: skip
        finer = refine(instance, steps)
        if len(finer) <= len(steps) or len(finer) > prm.max_levels:
            break
        steps = finer
        parts = _above(layers(instance, prm.levels, steps)[1:], covered)
        again = _pass(parts, prm, crit, crit, instance, path)
        passes += 1
        finer_bound = _sum_bound(instance, [*fixed, *again])
        gain = bound - finer_bound
        if finer_bound < bound:
            runs, bound = again, finer_bound
        if not _closed(again) or gain < REFINE_GAIN * (bound + gain - value):
            break
    return runs, bound, passes


def _staircase_result(
    instance: Instance,
    crit: AnyOf,
    runs: list[Run],
    bound: float,
    best: tuple[list[int] | None, float],
    passes: int,
    times: tuple[float, float, float],
    covered: Run | None,
) -> Result:
    """The staircase's answer from its layers' runs (the base layer first): status,
    stats and the result; ``times`` are the start, compile and build seconds."""
    path, value = best
    t0, compile_time, build = times
    if path is not None:
        bound = max(bound, value)
    gap = certified_gap(value, bound) if path is not None else None
    if gap is not None and gap <= TOLERANCE:
        status = Termination.OPTIMAL
    elif any(s.node_limit_hit for _, s, _ in runs):
        status = Termination.ITERATION_LIMIT
    elif _closed(runs) and crit.reason() is None:
        status = Termination.CONVERGED  # every layer closed; the staircase over-estimates
    else:
        status = crit.termination
    head_search = None if covered is None else covered[1]
    records = [
        {"budget": layer.budget, "bound": _layer_bound(s), "nodes": s.nodes,
         "open_nodes": len(s.open), "runtime": seconds, "head": s is head_search}
        for layer, s, seconds in runs
    ]  # fmt: skip
    stats = BnCStats(
        compile_time=compile_time, build_time=build, certified_gap=gap,
        nodes=sum(s.nodes for _, s, _ in runs), open_nodes=sum(len(s.open) for _, s, _ in runs),
        cuts=sum(s.cuts for _, s, _ in runs), fixed=sum(s.fixed for _, s, _ in runs),
        root_bound=math.fsum(s.root_bound for _, s, _ in runs), layers=records, passes=passes,
    )  # fmt: skip
    logger.info("bnc: %d layers, %d passes, %d nodes, objective %s, bound %.6g", len(runs),
                passes, stats.nodes, value, bound)  # fmt: skip
    return Result.build(
        instance, path, bound=bound, status=status, runtime=time.perf_counter() - t0,
        solver="bnc", solver_version=solver_version(), stats=stats,
    )  # fmt: skip


def _result(search: _Search, crit: AnyOf, t0: float, times: tuple[float, float]) -> Result:
    """The run's answer: the incumbent, the global bound (with the knapsack bound, to
    the grain) and the status; ``times`` are the compile and build seconds."""
    instance = search.instance
    bound = min(search.global_bound(), knapsack_bound(instance))
    if search.grain is not None and math.isfinite(bound):  # -inf: no path at all
        bound = grain_floor(bound, search.grain)
    path, value = search.path, search.value
    if path is not None:
        bound = max(bound, value)
    gap = certified_gap(value, bound) if path is not None else None
    if path is None and not search.open:
        status = Termination.INFEASIBLE
    elif gap is not None and gap <= TOLERANCE:
        status = Termination.OPTIMAL
    elif search.node_limit_hit:
        status = Termination.ITERATION_LIMIT
    elif not search.open and crit.reason() is None:
        status = Termination.CONVERGED  # every node closed; the profits over-estimate F
    else:
        status = crit.termination
    stats = BnCStats(
        compile_time=times[0], build_time=times[1], certified_gap=gap, nodes=search.nodes,
        open_nodes=len(search.open), cuts=search.cuts, root_bound=search.root_bound,
        fixed=search.fixed,
    )  # fmt: skip
    logger.info("bnc: %d nodes, %d cuts, objective %s, bound %.6g", search.nodes,
                search.cuts, value, bound)  # fmt: skip
    return Result.build(
        instance, path, bound=None if status is Termination.INFEASIBLE else bound,
        status=status, runtime=time.perf_counter() - t0, solver="bnc",
        solver_version=solver_version(), stats=stats,
    )  # fmt: skip
