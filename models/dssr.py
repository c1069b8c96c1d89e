"""Exact label search with ng-route relaxation and decremental state-space relaxation.

An exact combinatorial search on the true costs and the true ``F`` (no rounding, no
approximation of ``F``), for every end mode and every frontload family.  It is the
method of choice for the classic OP at 30 to 64 optional nodes, where the MILP's and
CP-SAT's linear relaxations stay well above the optimum (the exact-solver studies of
``benchmarks/README.md``).

The relaxation
--------------
A *label* is a partial route from the root: its last node, its cost, its value
(``sum r_v F(arrival of v)``) and a *memory*, the set of nodes it may not visit next.
An ng-route (Baldacci, Mingozzi and Roberti 2011) remembers a node only while it stays
among the ``ng_size`` nearest nodes of every node visited since: extending to ``k``
keeps ``memory & N(k)`` and adds ``k``.  Every elementary path is an ng-route, so the
best ng-route within the budget bounds the optimum; the relaxation lets a route revisit
a node once it has gone far enough away.  Decremental state-space relaxation (Righini
and Salani 2008) then adds the nodes a best route revisits to a set ``Theta`` that
every memory keeps, and searches again; a round whose best route is elementary has
found the optimum, and ``Theta`` grows in every other round, so there are at most as
many rounds as nodes.

The label search
----------------
Labels are settled in buckets of their exact cost (bucket width: the smallest
positive arc cost), so a label is extended after every label that could dominate it
among cheaper ones.  Label ``A`` dominates ``B`` at the same node when ``A`` costs no
more, is worth no less and remembers a subset of ``B``'s memory: every ng-completion
of ``B`` completes ``A`` and earns at least as much, since ``F`` is non-increasing.
(The check is made on equal memories, which is exact but not exhaustive.)

**Bounding.** A dynamic programme over walks (any node sequence, revisits allowed) on a
grid of ``bound_steps`` cost steps gives ``W(t, v)``, the most a walk from ``v`` at time
step ``t`` can earn before the end; costs are floored onto the grid and ``F`` is taken at
the floored arrival, so ``W`` bounds every completion.  A label whose value plus ``W``
does not exceed the pruning threshold is dropped: the incumbent times
``1 + tolerance``, or, when every path's value is a multiple of a grain ``g`` (a
constant ``F`` and integer rewards, as in the classic OP sets), the incumbent plus
``g``.

The bound need only hold for *elementary* completions: following an elementary path
``P`` through the search, each of its prefixes is either kept, or dominated by a label
that ``P``'s (elementary) suffix completes at least as well, or pruned by a bound on
that suffix.  So the walk bound may price every visit: with ``lambda >= 0``, an
elementary path earns at most ``W_lambda + sum(lambda)``, and subgradient steps on the
root's bound set the prices (:func:`lagrangian_bound`).  The same forward and backward
tables bound every elementary path through an arc; arcs whose bound does not exceed
the threshold are dropped.  Both are computed when a first round with the plain walk
bound makes more than ``probe`` labels (small instances never pay for them).

**Certificate.** After a round, every path is either an ng-route the round kept
(at most its best value) or was pruned (at most the threshold), so the larger of the
two bounds the optimum.  With a grain, a bound is rounded down to a multiple of it.
Stopped by time, the bound also covers the labels still open (their value plus ``W``).

The memory of a label is a 64-bit set: the search holds at most 64 optional nodes.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from figop_opt.instance import Instance
from figop_opt.interrupts import passed, stoppable
from figop_opt.models._common import (
    Graph,
    best_of,
    build_graph,
    certified_gap,
    check_common,
    finish,
    infeasible,
    over_reach,
)
from figop_opt.models._incumbent import beam_applies, begin, first_incumbent, improve
from figop_opt.models.bounds import (
    WalkDP,
    arc_arrays,
    arc_filter,
    eliminate_arcs,
    grain_floor,
    lagrangian_bound,
    value_grain,
    walk_bound,
)
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import TOLERANCE, Result, Termination, solver_version
from figop_opt.stats import ExactStats
from figop_opt.stop import StoppingCriterion

__all__ = [
    "MAX_NODES",
    "DSSRParams",
    "DSSRStats",
    "TooManyNodesError",
    "eliminate_arcs",
    "grain_floor",
    "lagrangian_bound",
    "solve",
    "value_grain",
    "walk_bound",
]

logger = logging.getLogger(__name__)

#: Most optional nodes a label's memory (one 64-bit word) holds.
MAX_NODES = 64
#: Labels extended at a time (between two looks at the clock).
_CHUNK = 20_000

_ONE = np.uint64(1)


class TooManyNodesError(ValueError):
    """The instance has more reachable optional nodes than a label's memory holds."""


def _check_size(graph: Graph) -> None:
    if len(graph.nodes) > MAX_NODES:
        raise TooManyNodesError(
            f"instance.n: the label search holds at most {MAX_NODES} reachable optional "
            f"nodes, got {len(graph.nodes)}"
        )


class _TimeoutError(Exception):
    pass


class _GiveUpError(Exception):
    pass


@dataclass(frozen=True, eq=False)
class DSSRStats(ExactStats):
    """What the label search reports in ``Result.stats`` (besides :class:`ExactStats`'s;
    its ``rounds`` hold each round's ``theta`` size, ``labels``, ``best_route`` and
    whether it ``timed_out``).

    Attributes
    ----------
    ng_size
        Nodes in each ng-neighbourhood.
    grain
        The objective's grain (None when there is none).
    walk_bound, lagrangian_bound
        The plain and the priced walk bound at the root.
    arcs, arcs_kept
        Arcs of the graph, and those the arc elimination kept.
    labels
        Labels made over all rounds.
    theta
        The nodes every memory kept in the last round.
    """

    ng_size: int | None = None
    grain: float | None = None
    walk_bound: float | None = None
    lagrangian_bound: float | None = None
    arcs: int | None = None
    arcs_kept: int | None = None
    labels: int | None = None
    theta: list[int] | None = None


@dataclass(frozen=True)
class DSSRParams(Params):
    """Parameters of the label search.

    Attributes
    ----------
    ng_size
        Nearest nodes in each node's ng-neighbourhood (``>= 0``; 0 leaves only
        ``Theta`` and the last node in memory).
    tolerance
        Certified relative gap at which the result is OPTIMAL (and the pruning slack).
    max_rounds
        Most DSSR rounds.
    bound_steps
        Cost steps of the walk bound's grid over the budget (1 to 10,000: the grid
        holds a number per step and node).
    beam
        Width of the DP beam search for the first incumbent
        (0: no heuristic start).  With a constant ``F``, or too many nodes for the DP,
        FIG-GLS gives the start instead (:func:`~figop_opt.models._incumbent.first_incumbent`).
    lagrange_iterations
        Most subgradient steps pricing the visits in the completion bound (0: the plain
        walk bound).
    grow
        Nodes added to ``Theta`` per round, at least: the repeated nodes of the best
        routes, best first, until there are this many.
    heuristic
        Improve the first incumbent (whose value sets the pruning threshold) by FIG-GLS
        from its own start (:func:`~figop_opt.models._incumbent.improve`).
    probe
        Labels a first round may make with the plain walk bound and every arc; beyond
        it, the round stops, the Lagrangian bound and the arc elimination are computed
        and the search starts again (0: compute them at once).
    grain
        Use the grain of the objective (a constant ``F`` and integer rewards: every
        value a multiple of ``F * gcd``) to prune and to round the bound down.
    label_limit
        Most labels one round may make, or None for no limit.  A round that would
        make more stops the search (ITERATION_LIMIT, the best path and the bound so
        far): a cheap first try, as the exact portfolio makes one on the classic OP.
    """

    ng_size: int = 8
    tolerance: float = TOLERANCE
    max_rounds: int = 64
    bound_steps: int = 400
    beam: int = 64
    lagrange_iterations: int = 60
    grow: int = 1
    heuristic: bool = True
    probe: int = 50_000
    grain: bool = True
    label_limit: int | None = None

    TOML_TABLE: ClassVar[str] = "dssr"

    def __post_init__(self) -> None:
        for name, least in (("ng_size", 0), ("max_rounds", 1), ("beam", 0),
                            ("lagrange_iterations", 0), ("grow", 1), ("probe", 0)):  # fmt: skip
            self._int(name, least)
        self._int("bound_steps", 1, most=10_000)
        self._number("tolerance", 0.0, 1.0, open_high=True)
        self._int("label_limit", 1, optional=True)
        for flag in ("grain", "heuristic"):
            self._bool(flag)


@dataclass
class _Round:
    """What one DSSR round found."""

    routes: list[tuple[float, list[int]]]
    labels: int
    open_bound: float


class _Search:
    def __init__(self, graph: Graph, params: DSSRParams, deadline: float) -> None:
        self.graph = graph
        self.inst = graph.instance
        self.params = params
        self.deadline = deadline
        nodes = list(graph.nodes)  # at most MAX_NODES: solve() checks before any work
        self.net = arc_arrays(graph)
        net = self.net
        self.selfbit = np.zeros(net.size, dtype=np.uint64)
        for k, v in enumerate(nodes):
            self.selfbit[v] = _ONE << np.uint64(k)
        # ng-neighbourhoods: the nearest nodes, and every node at zero distance (so that
        # no zero-cost cycle can be walked).
        c = self.inst.costs
        sp = self.inst.shortest_paths
        self.near = np.zeros(net.size, dtype=np.uint64)
        for v in nodes:
            ranked = sorted((u for u in nodes if u != v), key=lambda u: (c[v, u], u))
            mask = self.selfbit[v]
            for u in ranked[: params.ng_size]:
                mask |= self.selfbit[u]
            for u in nodes:
                if sp[v, u] == 0 or sp[u, v] == 0:
                    mask |= self.selfbit[u]
            self.near[v] = mask
        self._use_arcs(np.ones(net.tail_of.size, dtype=bool))
        positive = net.cost_of[net.cost_of > 0]
        floor = net.limit / 1e5 if net.limit > 0 else 1.0
        self.width = max(float(positive.min()) if positive.size else floor, floor)
        self.walks = WalkDP(graph, params.bound_steps, net)
        self.w, _ = self.walks.solve()
        self.step = self.walks.step
        self.lagrangian: float | None = None
        self.labels_total = 0

    def tighten(self, target: float) -> None:
        """Take the smaller of the walk bound and its Lagrangian version (see
        :func:`lagrangian_bound`) as the completion bound, and drop every arc no
        elementary path worth more than ``target`` can use."""
        if not self.root_bound() > target:
            return
        keep, self.w, value = arc_filter(
            self.walks, self.w, self.graph, target, self.params.lagrange_iterations, self.deadline
        )
        if self.params.lagrange_iterations:
            self.lagrangian = value
        if keep is not None:
            self._use_arcs(keep)

    def _use_arcs(self, keep: NDArray[np.bool_]) -> None:
        net = self.net
        tails = net.tail_of[keep]
        order = np.argsort(tails, kind="stable")
        self.head = net.head_of[keep][order]
        self.cost = net.cost_of[keep][order]
        self.deg = np.bincount(tails, minlength=net.size)
        self.ptr = np.r_[0, np.cumsum(self.deg)].astype(np.intp)
        self.arcs_kept = int(keep.sum())

    def root_bound(self) -> float:
        return float(self.w[0, self.inst.root])

    def ub(self, node: NDArray[np.intp], cost: NDArray[np.float64]) -> NDArray[np.float64]:
        t = np.floor(cost / self.step - 1e-9).clip(0, self.w.shape[0] - 1).astype(np.intp)
        return self.w[t, node]

    def run(self, theta: set[int], threshold: float, most: float = math.inf) -> _Round | None:
        """One search with ``theta`` remembered everywhere; keeps the routes worth more
        than ``threshold``.  Past ``most`` labels it gives up and returns None."""
        sink = self.graph.sink
        keep_all = np.uint64(0)
        for v in theta:
            keep_all |= self.selfbit[v]
        near = self.near | keep_all
        near[sink] = 0
        search = _Pass(self.width)
        search.push(
            np.array([self.inst.root], dtype=np.intp),
            np.zeros(1, dtype=np.uint64),
            np.zeros(1),
            np.zeros(1),
            np.array([-1], dtype=np.intp),
        )
        try:
            while search.buckets:
                if passed(self.deadline):
                    raise _TimeoutError
                key, columns = search.pop()
                node, mem, cost, val, parent = search.settle(*columns)
                ids = search.store(node, parent)
                if search.labels > most:
                    raise _GiveUpError
                go = search.finish(node, val, ids, sink)
                if go.any():
                    cols = (node[go], mem[go], cost[go], val[go], ids[go])
                    self._extend_bucket(search, key, cols, near, threshold)
        except _GiveUpError:
            self.labels_total += search.labels
            return None
        except _TimeoutError:
            self.labels_total += search.labels
            return _Round(search.routes(), search.labels, self._open_bound(search))
        self.labels_total += search.labels
        return _Round(search.routes(), search.labels, -np.inf)

    def _extend_bucket(
        self,
        search: _Pass,
        key: int,
        cols: tuple[NDArray[Any], ...],
        near: NDArray[np.uint64],
        threshold: float,
    ) -> None:
        """Extend a settled bucket's labels, in chunks; at the deadline the rest of the
        bucket stays open (settled, not extended) and the bound covers it."""
        node, mem, cost, val, ids = cols
        for lo in range(0, node.size, _CHUNK):
            if lo and passed(self.deadline):
                rest = slice(lo, None)
                search.buckets[key] = [(node[rest], mem[rest], cost[rest], val[rest], ids[rest])]
                raise _TimeoutError
            part = slice(lo, lo + _CHUNK)
            self._extend(node[part], mem[part], cost[part], val[part], ids[part], near,
                         threshold, search.push)  # fmt: skip

    def _open_bound(self, search: _Pass) -> float:
        """The most any label still open (in a bucket) can be worth."""
        open_bound = -np.inf
        for parts in search.buckets.values():
            for node, _mem, cost, val, _parent in parts:
                if node.size:
                    open_bound = max(open_bound, float(np.max(val + self.ub(node, cost))))
        return open_bound

    def _extend(
        self,
        node: NDArray[np.intp],
        mem: NDArray[np.uint64],
        cost: NDArray[np.float64],
        val: NDArray[np.float64],
        ids: NDArray[np.intp],
        near: NDArray[np.uint64],
        threshold: float,
        push: Callable[..., None],
    ) -> None:
        """Extend labels along every arc that keeps them within the budget, off their
        memory and above the threshold."""
        net, sink = self.net, self.graph.sink
        deg = self.deg[node]
        rep = np.repeat(np.arange(node.size), deg)
        offset = np.arange(rep.size) - np.repeat(np.cumsum(deg) - deg, deg)
        arc = self.ptr[node][rep] + offset
        head = self.head[arc]
        new_cost = cost[rep] + self.cost[arc]
        ok = new_cost + net.to_end[head] <= net.limit
        ok &= (mem[rep] & self.selfbit[head]) == 0
        rep, head, new_cost = rep[ok], head[ok], new_cost[ok]
        f = self.inst.frontload
        new_val = val[rep] + net.reward[head] * np.asarray(f(new_cost), dtype=float)
        alive = new_val + self.ub(head, new_cost) > threshold
        rep, head, new_cost, new_val = rep[alive], head[alive], new_cost[alive], new_val[alive]
        new_mem = np.where(head == sink, np.uint64(0), (mem[rep] & near[head]) | self.selfbit[head])
        if head.size:
            push(head, new_mem, new_cost, new_val, ids[rep])


Columns = tuple[NDArray[np.intp], NDArray[np.uint64], NDArray[np.float64],
                NDArray[np.float64], NDArray[np.intp]]  # fmt: skip


class _Pass:
    """The state of one label search: the buckets of labels by cost, the best label per
    ``(node, memory)`` key, the labels stored for tracing routes back, and the labels
    that reached the end."""

    def __init__(self, width: float) -> None:
        self.width = width
        self.buckets: dict[int, list[tuple[NDArray[Any], ...]]] = {}
        self.table = _Table()
        self.stored_node: list[NDArray[np.intp]] = []
        self.stored_parent: list[NDArray[np.intp]] = []
        self.stored = 0
        self.done_val: list[float] = []
        self.done_id: list[int] = []
        self.labels = 0

    def push(
        self,
        node: NDArray[np.intp],
        mem: NDArray[np.uint64],
        cost: NDArray[np.float64],
        val: NDArray[np.float64],
        parent: NDArray[np.intp],
    ) -> None:
        """Labels into the buckets of their costs."""
        key = np.floor(cost / self.width).astype(np.int64)
        if key.size and key.min() == key.max():
            self.buckets.setdefault(int(key[0]), []).append((node, mem, cost, val, parent))
            return
        order = np.argsort(key, kind="stable")
        key = key[order]
        cuts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        bounds = [*cuts[1:], key.size]
        for lo, hi in zip(cuts, bounds, strict=True):
            sel = order[lo:hi]
            self.buckets.setdefault(int(key[lo]), []).append(
                (node[sel], mem[sel], cost[sel], val[sel], parent[sel])
            )

    def pop(self) -> tuple[int, Columns]:
        """The cheapest bucket's key and its labels, taken out."""
        key = min(self.buckets)
        parts = self.buckets.pop(key)
        node, mem, cost, val, parent = (np.concatenate(col) for col in zip(*parts, strict=True))
        return key, (node, mem, cost, val, parent)

    def settle(
        self,
        node: NDArray[np.intp],
        mem: NDArray[np.uint64],
        cost: NDArray[np.float64],
        val: NDArray[np.float64],
        parent: NDArray[np.intp],
    ) -> Columns:
        """The bucket's labels that no other label dominates: within the bucket, per
        (node, memory), sorted by cost, a label is kept only if it is worth more than
        every cheaper one; then against cheaper labels of earlier buckets and passes."""
        order = np.lexsort((-val, cost, mem, node))
        node, mem, cost, val, parent = (
            node[order], mem[order], cost[order], val[order], parent[order],
        )  # fmt: skip
        first = np.r_[True, (node[1:] != node[:-1]) | (mem[1:] != mem[:-1])]
        keep = val > _previous_max(val, first)
        group = np.cumsum(first) - 1
        cand = np.flatnonzero(keep)
        slots = self.table.find(node[cand], mem[cand])
        known = slots >= 0
        ks = slots[known]
        beaten = (self.table.val[ks] >= val[cand[known]]) & (
            self.table.cost[ks] <= cost[cand[known]]
        )
        keep[cand[known][beaten]] = False
        # Remember each key's most valuable label (the last kept of its group).
        kept = np.flatnonzero(keep)
        if kept.size:
            g = group[kept]
            last = kept[np.r_[g[1:] != g[:-1], True]]
            self.table.offer(node[last], mem[last], val[last], cost[last])
        return node[keep], mem[keep], cost[keep], val[keep], parent[keep]

    def store(self, node: NDArray[np.intp], parent: NDArray[np.intp]) -> NDArray[np.intp]:
        """Store settled labels for tracing; their ids."""
        ids = np.arange(self.stored, self.stored + node.size, dtype=np.intp)
        self.stored += node.size
        self.stored_node.append(node)
        self.stored_parent.append(parent)
        self.labels += node.size
        return ids

    def finish(
        self,
        node: NDArray[np.intp],
        val: NDArray[np.float64],
        ids: NDArray[np.intp],
        sink: int,
    ) -> NDArray[np.bool_]:
        """Record the labels at the end; the mask of those that go on."""
        end = node == sink
        self.done_val.extend(val[end].tolist())
        self.done_id.extend(ids[end].tolist())
        go: NDArray[np.bool_] = ~end
        return go

    def routes(self, most: int = 32) -> list[tuple[float, list[int]]]:
        """The ``most`` most valuable routes that reached the end, traced back."""
        if not self.done_val:
            return []
        nodes = np.concatenate(self.stored_node)
        parents = np.concatenate(self.stored_parent)
        top = np.argsort(-np.asarray(self.done_val), kind="stable")[:most]
        out = []
        for q in top:
            i = self.done_id[q]
            seq = []
            while i >= 0:
                seq.append(int(nodes[i]))
                i = int(parents[i])
            out.append((float(self.done_val[q]), seq[::-1]))
        return out


class _Table:
    """An open-addressing hash table from ``(node, memory)`` to the value and cost of
    the most valuable label seen with that key; vectorised lookups and updates."""

    def __init__(self, bits: int = 16) -> None:
        self._alloc(bits)

    def _alloc(self, bits: int) -> None:
        self.bits = bits
        size = 1 << bits
        self.node = np.full(size, -1, dtype=np.int64)
        self.mem = np.zeros(size, dtype=np.uint64)
        self.val = np.zeros(size)
        self.cost = np.zeros(size)
        self.used = 0

    def _home(self, node: NDArray[np.intp], mem: NDArray[np.uint64]) -> NDArray[np.intp]:
        h = mem * np.uint64(0x9E3779B97F4A7C15) ^ (
            node.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
        )
        return (h >> np.uint64(64 - self.bits)).astype(np.intp)

    def find(self, node: NDArray[np.intp], mem: NDArray[np.uint64]) -> NDArray[np.intp]:
        """The slot of each key, -1 where absent."""
        mask = (1 << self.bits) - 1
        slot = self._home(node, mem)
        out = np.full(node.size, -1, dtype=np.intp)
        todo = np.arange(node.size)
        while todo.size:
            at = slot[todo]
            held = self.node[at]
            hit = (held == node[todo]) & (self.mem[at] == mem[todo])
            out[todo[hit]] = at[hit]
            on = ~hit & (held != -1)
            slot[todo[on]] = (at[on] + 1) & mask
            todo = todo[on]
        return out

    def offer(
        self,
        node: NDArray[np.intp],
        mem: NDArray[np.uint64],
        val: NDArray[np.float64],
        cost: NDArray[np.float64],
    ) -> None:
        """Record one label per distinct key: it replaces the key's entry if worth more."""
        slots = self.find(node, mem)
        known = slots >= 0
        ks = slots[known]
        better = val[known] > self.val[ks]
        self.val[ks[better]] = val[known][better]
        self.cost[ks[better]] = cost[known][better]
        new = ~known
        if new.any():
            self._insert(node[new], mem[new], val[new], cost[new])

    def _insert(
        self,
        node: NDArray[np.intp],
        mem: NDArray[np.uint64],
        val: NDArray[np.float64],
        cost: NDArray[np.float64],
    ) -> None:
        if 2 * (self.used + node.size) > (1 << self.bits):
            held = self.node >= 0
            old = (self.node[held], self.mem[held], self.val[held], self.cost[held])
            bits = self.bits + 1
            while 2 * (self.used + node.size) > (1 << bits):
                bits += 1
            self._alloc(bits)
            self._insert(*old)
        mask = (1 << self.bits) - 1
        slot = self._home(node, mem)
        todo = np.arange(node.size)
        while todo.size:
            at = slot[todo]
            free = self.node[at] == -1
            cand, where = todo[free], at[free]
            spots, first = np.unique(where, return_index=True)
            won = cand[first]
            self.node[spots] = node[won]
            self.mem[spots] = mem[won]
            self.val[spots] = val[won]
            self.cost[spots] = cost[won]
            placed = np.zeros(node.size, dtype=bool)
            placed[won] = True
            rest = todo[~placed[todo]]
            slot[rest] = (slot[rest] + 1) & mask
            todo = rest
        self.used += node.size


def _previous_max(val: NDArray[np.float64], first: NDArray[np.bool_]) -> NDArray[np.float64]:
    """For each entry, the largest ``val`` before it in its group (groups start where
    ``first`` is set), -inf for a group's first entry; exact (integer ranks)."""
    if not val.size:
        return val.copy()
    levels, rank = np.unique(val, return_inverse=True)
    group = np.cumsum(first) - 1
    span = np.int64(levels.size + 1)
    key = group.astype(np.int64) * span + rank.astype(np.int64) + 1
    before = np.r_[np.int64(0), np.maximum.accumulate(key)[:-1]]
    before = before - group.astype(np.int64) * span  # 0 or below: nothing before
    out = np.full(val.size, -np.inf)
    has = (before >= 1) & ~first
    out[has] = levels[before[has] - 1]
    return out


def _repeats(seq: Sequence[int], sink: int) -> list[int]:
    seen: set[int] = set()
    twice: list[int] = []
    for v in seq[1:]:
        if v == sink:
            continue
        if v in seen and v not in twice:
            twice.append(v)
        seen.add(v)
    return twice


def _to_path(graph: Graph, seq: Sequence[int]) -> list[int] | None:
    succ = dict(itertools.pairwise(seq))
    return graph.to_path(succ)


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: DSSRParams | Mapping[str, Any] | None = None,
) -> Result:
    """Solve an instance exactly with the ng-route / DSSR label search.

    Parameters
    ----------
    instance
        The instance (any end mode, any frontload family, at most 64 reachable optional
        nodes).
    stop, time_limit
        The stopping criterion (asked once per DSSR round; the label search checks the
        deadline as it goes) and a time limit in seconds for the whole call
        (:func:`figop_opt.stop.criterion`).
    seed
        Unused (the search is deterministic); kept for the common signature.
    initial
        A path to start from; the result is never worse than it.
    params
        :class:`DSSRParams`, or a mapping of its fields.

    Returns
    -------
    Result
        ``stats`` reports the rounds (size of ``Theta``, labels, best route), the grain,
        the walk and Lagrangian bounds at the root, the arcs kept, and ``build_time``
        (the bound tables and the arc elimination: each of their steps starts only
        before the deadline, but runs to its end).

    Raises
    ------
    TooManyNodesError
        With more than 64 reachable optional nodes.
    """
    return _solve(
        instance, stop=stop, time_limit=time_limit, seed=seed, initial=initial, params=params
    )


def _solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: DSSRParams | Mapping[str, Any] | None = None,
) -> Result:
    """The work of :func:`solve`, whose docstring gives the arguments and the result."""
    params = DSSRParams.coerce(params)
    check_common(instance, time_limit, initial, seed)  # the seed is unused: checked only
    if (least := over_reach(instance, MAX_NODES)) is not None:
        # Before build_graph's all-pairs closure: O(n^3), seconds at n = 1,000.
        raise TooManyNodesError(
            f"instance.n: the label search holds at most {MAX_NODES} reachable optional "
            f"nodes, got at least {least}"
        )
    graph = build_graph(instance)
    _check_size(graph)  # before any work: the beam search and FIG-GLS take seconds here
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed)
    deadline = crit.deadline()
    stats: dict[str, Any] = {"rounds": [], "ng_size": params.ng_size, "compile_time": compile_time}
    version = solver_version()
    if not graph.arcs:
        return infeasible(instance, "dssr", version, t0, stats, DSSRStats)
    # FIG-GLS runs below; the first incumbent would run the same (deterministic) search
    # where it does not start from the beam.
    beam = params.beam if beam_applies(instance, graph) or not params.heuristic else 0
    best_path, best_value = first_incumbent(instance, initial, beam, crit, graph)
    if params.heuristic:
        best_path, best_value = improve(instance, best_path, crit)
    tb = time.perf_counter()
    search = _Search(graph, params, deadline)
    stats["build_time"] = time.perf_counter() - tb
    stats["walk_bound"] = search.root_bound()
    state = _Proof(instance, graph, params, search, stats, best_path, best_value)
    progress = Progress(logger, "dssr", start=t0)
    progress.update(best_value if best_path is not None else None, state.bound)
    status = Termination.ITERATION_LIMIT
    for _ in range(params.max_rounds):
        if crit(state.value):
            status = crit.reason() or Termination.TIME_LIMIT
            break
        round_status = state.round()
        progress.update(state.value if state.path is not None else None, state.bound)
        if round_status is not None:
            status = round_status
            break
    stats["labels"] = search.labels_total
    stats["theta"] = sorted(state.theta)
    return finish(
        instance, state.path, state.value, state.bound, status,
        solver="dssr", version=version, t0=t0, stats=stats, kind=DSSRStats,
    )  # fmt: skip


class _Proof:
    """The rounds of decremental state-space relaxation: each runs the label search with
    the memory set ``theta``, takes the routes it finds, lowers the bound, and grows
    ``theta`` by the nodes the best non-elementary routes repeat.

    Attributes
    ----------
    path, value
        The best path and its objective.
    bound
        The best bound (the walk bound, the priced bound, then each round's).
    theta
        The nodes every label remembers.
    """

    def __init__(
        self,
        instance: Instance,
        graph: Graph,
        params: DSSRParams,
        search: _Search,
        stats: dict[str, Any],
        path: list[int] | None,
        value: float,
    ) -> None:
        self.instance, self.graph, self.params, self.search = instance, graph, params, search
        self.stats = stats
        self.path, self.value = path, value
        self.grain = value_grain(instance) if params.grain else None
        stats["grain"] = self.grain
        self.probed = False
        if not params.probe:
            self._tighten(self.threshold())
        stats["lagrangian_bound"] = search.lagrangian
        stats["arcs"] = len(graph.arcs)
        stats["arcs_kept"] = search.arcs_kept
        self.bound = search.root_bound()
        self.theta: set[int] = set()
        self.limit = math.inf if params.label_limit is None else params.label_limit

    def threshold(self) -> float:
        """What a route must be worth to matter: the incumbent and the tolerance (or
        the grain), -inf without an incumbent."""
        if self.path is None:
            return -math.inf
        value = self.value
        out = value + self.params.tolerance * abs(value)  # relative at every reward scale
        if self.grain is not None:
            out = max(out, value + self.grain * (1 - 1e-6))
        return out

    def _rounded(self, bound: float) -> float:
        if self.grain is None or not math.isfinite(bound):
            return bound
        return grain_floor(bound, self.grain)

    def _tighten(self, threshold: float) -> None:
        """Drop the arcs no route worth more than ``threshold`` uses (once)."""
        tb = time.perf_counter()
        self.search.tighten(threshold)
        self.stats["build_time"] += time.perf_counter() - tb
        self.probed = True

    def _attempt(self, threshold: float) -> _Round | None:
        """A search; first a probe capped at ``params.probe`` labels, and when it gives
        up, the arc elimination and the full search."""
        params = self.params
        probing = not self.probed and params.probe < self.limit
        attempt = self.search.run(self.theta, threshold, params.probe if probing else self.limit)
        if attempt is None and probing:
            self._tighten(threshold)
            self.stats["lagrangian_bound"] = self.search.lagrangian
            self.stats["arcs_kept"] = self.search.arcs_kept
            self.bound = min(self.bound, self.search.root_bound())
            attempt = self.search.run(self.theta, threshold, self.limit)
        return attempt

    def round(self) -> Termination | None:
        """One round; the status when the rounds end, None to go on."""
        threshold = self.threshold()
        found = self._attempt(threshold)
        if found is None:
            self.stats["rounds"].append(
                {"theta": len(self.theta), "label_limit": self.params.label_limit}
            )
            return Termination.ITERATION_LIMIT
        top = found.routes[0][0] if found.routes else -math.inf
        self.bound = min(self.bound, self._rounded(max(threshold, top, found.open_bound)))
        sink = self.graph.sink
        for value, seq in found.routes:
            if value > self.value and not _repeats(seq, sink):
                self.path, self.value = best_of(self.instance, self.path, _to_path(self.graph, seq))
        timed_out = math.isfinite(found.open_bound)
        self.stats["rounds"].append(
            {"theta": len(self.theta), "labels": found.labels,
             "best_route": None if not found.routes else top, "timed_out": timed_out}
        )  # fmt: skip
        logger.debug("dssr round %s", self.stats["rounds"][-1])
        if self.path is None and not found.routes and not timed_out:
            return Termination.INFEASIBLE
        gap = certified_gap(self.value, self.bound)
        if gap is not None and gap <= self.params.tolerance:
            return Termination.OPTIMAL
        if timed_out or passed(self.search.deadline):
            return Termination.TIME_LIMIT
        return self._grow(found)

    def _grow(self, found: _Round) -> Termination | None:
        """Add the nodes the best routes repeat to ``theta``; ITERATION_LIMIT when none
        does."""
        grow: set[int] = set()
        for value, seq in found.routes:
            if value > self.value and len(grow) < self.params.grow:
                grow.update(_repeats(seq, self.graph.sink))
        if not grow:
            # An elementary best route the evaluator did not accept (rounding at the
            # budget's edge): no proof this way.
            logger.warning("dssr: best route not accepted by the evaluator; stopping")
            return Termination.ITERATION_LIMIT
        self.theta |= grow
        return None
