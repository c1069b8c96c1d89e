"""Exact reference solver: a label-setting search with Pareto dominance and bounding.

It needs no third-party solver and is exact on the true frontloading function (no
approximation), for every end mode and every frontload family.

The search
----------
A *label* is a partial path from the root: the set of nodes it visited (a bitmask),
its last node, its accumulated cost and its collected reward.  Labels are expanded
layer by layer (layer ``k`` holds the paths through ``k`` nodes), all numpy-vectorised:

- **Feasibility.** A child ``u -> v`` is kept only if ``cost + c[u, v] + sp(v, end)``
  fits the budget (``sp`` the all-pairs shortest path costs; ``sp(v, end) = 0`` for a
  free end), so every label can still be completed.
- **Dominance.** Among labels with the same visited set and last node, one with a cost
  no larger and a reward no smaller dominates: any completion of the other is a
  completion of it, earning at least as much because ``F`` is non-increasing.
- **Bounding.** A label's completion bound is a fractional knapsack over the unvisited
  nodes it can still reach: node ``v`` is worth at most ``r_v * F(cost + sp(u, v))``
  (it cannot be reached earlier) and takes at least ``w_v`` of the remaining budget,
  the cheapest edge into ``v`` from a node that can precede it in a completion (the
  last node or another reachable unvisited node); for a fixed end or a closed tour the
  cheapest edge entering the end is reserved too.  (Label-dependent weights halved the
  run time against one global ``min_i c[i, v]`` per node on n = 25, budget 250.)
  A label whose bound does not exceed the incumbent (relative tolerance ``rtol``) is
  pruned.
- **Incumbent.** A beam pass of the same search (the best ``beam`` labels per layer by
  bound) finds a strong first incumbent; every label met later that closes feasibly
  improves it.  ``initial`` may add a path of the caller's.

When the search exhausts, the incumbent is optimal and the bound is the largest bound
of any pruned label (at most ``incumbent * (1 + rtol)``).  With a time limit, the bound
is the largest bound over the labels still open, which is valid for every path not yet
enumerated.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from figop_opt._checks import check_instance_and_time_limit, check_seed
from figop_opt.evaluate import budget_limit, evaluate
from figop_opt.instance import Instance
from figop_opt.interrupts import passed, stoppable
from figop_opt.models._common import check_initial, over_reach
from figop_opt.params import Params
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import StoppingCriterion, criterion

__all__ = ["MAX_NODES", "DPParams", "DPStats", "TooManyNodesError", "beam_search", "solve"]

logger = logging.getLogger(__name__)

#: Most nodes (besides the root and the end) the bitmask of a label can hold.
MAX_NODES = 62
#: What a size refusal adds: the solvers that take larger instances.
_LARGER = "; the exact portfolio (exact), cpsat or milp take larger instances"


@dataclass(frozen=True, eq=False)
class DPStats(Stats):
    """What the DP reports in ``Result.stats``.

    Attributes
    ----------
    labels, expanded
        Labels made and labels extended.
    peak_layer
        Most labels one layer (path length) held after dominance.
    reachable_nodes
        Optional nodes within the budget.
    rtol
        The pruning tolerance used.
    beam_incumbent
        Objective of the beam pass's path (None without one).
    stopped_in
        ``"beam"`` or ``"exact"``: the phase the time limit stopped.
    """

    labels: int | None = None
    expanded: int | None = None
    peak_layer: int | None = None
    reachable_nodes: int | None = None
    rtol: float | None = None
    beam_incumbent: float | None = None
    stopped_in: str | None = None


@dataclass(frozen=True)
class DPParams(Params):
    """Parameters of the DP.

    Attributes
    ----------
    rtol
        Relative tolerance of pruning: a label is pruned when its bound is at most
        ``incumbent * (1 + rtol)``.  The result is optimal to this tolerance.
    beam
        Width of the incumbent-finding beam pass; 0 skips it.
    chunk
        Labels expanded per vectorised block (memory versus overhead).
    batch
        Children collected before a dominance pass within a layer.
    """

    rtol: float = 1e-10
    beam: int = 256
    chunk: int = 20_000
    batch: int = 2_000_000

    TOML_TABLE: ClassVar[str] = "dp"

    def __post_init__(self) -> None:
        self._number("rtol", 0.0, 1e-3, open_high=True)
        self._int("beam", 0)
        self._int("chunk", 1)
        self._int("batch", 1)


@dataclass
class _Layer:
    mask: NDArray[np.int64]
    last: NDArray[np.intp]
    cost: NDArray[np.float64]
    reward: NDArray[np.float64]
    parent: NDArray[np.intp]
    ub: NDArray[np.float64]

    @staticmethod
    def empty() -> _Layer:
        ints, floats = np.empty(0, dtype=np.intp), np.empty(0)
        return _Layer(np.empty(0, dtype=np.int64), ints, floats, floats, ints, floats)

    def __len__(self) -> int:
        return int(self.mask.shape[0])

    def take(self, keep: NDArray[Any]) -> _Layer:
        return _Layer(
            self.mask[keep],
            self.last[keep],
            self.cost[keep],
            self.reward[keep],
            self.parent[keep],
            self.ub[keep] if self.ub.size else self.ub,
        )


class _TimeoutError(Exception):
    pass


class TooManyNodesError(ValueError):
    """The instance has more reachable nodes than a label's bitmask holds."""


class _Search:
    """The layered search on one instance; ``run`` does one pass (beam or exact)."""

    def __init__(self, instance: Instance, params: DPParams, deadline: float | None) -> None:
        self.inst = instance
        self.params = params
        self.deadline = deadline
        n = instance.n
        self.limit = budget_limit(instance.budget)
        self.mode = instance.end_mode
        self.root = instance.root
        self.end = instance.end
        if (least := over_reach(instance, MAX_NODES)) is not None:
            # Before the all-pairs closure below: O(n^3), seconds at n = 1,000.
            raise TooManyNodesError(
                f"instance.n: the DP handles at most {MAX_NODES} reachable nodes besides "
                f"root and end, got at least {least}{_LARGER}"
            )
        sp = instance.shortest_paths
        costs = instance.costs
        others = [v for v in range(n) if v != self.root and (self.mode != "fixed" or v != self.end)]
        if self.mode == "free":
            tail_all = np.zeros(n)
        else:
            assert self.end is not None
            tail_all = sp[:, self.end]
        reach = [v for v in others if sp[self.root, v] + tail_all[v] <= self.limit]
        if len(reach) > MAX_NODES:
            raise TooManyNodesError(
                f"instance.n: the DP handles at most {MAX_NODES} reachable nodes besides "
                f"root and end, got {len(reach)}{_LARGER}"
            )
        self.cand = np.asarray(reach, dtype=np.intp)
        m = self.m = len(reach)
        self.bits = np.left_shift(np.int64(1), np.arange(m, dtype=np.int64))
        self.tail = tail_all[self.cand]
        self.cand_rewards = instance.rewards[self.cand]
        self.step = costs[:, self.cand]  # step[u, j] = c[u, cand[j]]
        self.cand_costs = costs[np.ix_(self.cand, self.cand)] + np.diag(np.full(m, np.inf))
        self.sp_to_cand = sp[:, self.cand]
        # Knapsack weight: the cheapest edge that can enter each candidate.
        off = costs + np.diag(np.full(n, np.inf))
        self.weight = off[:, self.cand].min(axis=0) if n > 1 else np.zeros(m)
        if self.mode == "free":
            self.reserve = 0.0
        else:
            assert self.end is not None
            self.reserve = float(off[:, self.end].min()) if n > 1 else 0.0
        self.best_value = -np.inf
        self.best_path: tuple[int, ...] | None = None
        self.layers: list[_Layer] = []
        self.pruned_ub = -np.inf
        self.root_bound = np.inf
        self.labels = 0
        self.expanded = 0
        self.peak = 0

    # --- pieces -------------------------------------------------------------------------

    def check_time(self) -> None:
        if passed(math.inf if self.deadline is None else self.deadline):
            raise _TimeoutError

    def close_value(
        self, last: NDArray[np.intp], cost: NDArray[np.float64], reward: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Objective of closing each label now (``-inf`` where it cannot)."""
        if self.mode == "free":
            return reward.copy()
        assert self.end is not None
        arrive = cost + self.inst.costs[last, self.end]
        ok = arrive <= self.limit
        value = reward.copy()
        if self.mode == "fixed":
            value = value + self.inst.rewards[self.end] * self.inst.frontload(arrive)
        return np.where(ok, value, -np.inf)

    def upper_bound(
        self,
        layer_mask: NDArray[np.int64],
        last: NDArray[np.intp],
        cost: NDArray[np.float64],
        reward: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Completion bound of each label (fractional knapsack, see the module docstring)."""
        m = self.m
        if m == 0:
            extra = np.zeros_like(cost)
        else:
            visited = (layer_mask[:, None] & self.bits[None, :]) != 0
            arrive = cost[:, None] + self.sp_to_cand[last]
            ok = ~visited & (arrive + self.tail[None, :] <= self.limit)
            value = np.where(ok, self.cand_rewards[None, :] * self.inst.frontload(arrive), 0.0)
            weight = np.where(ok, self.entry_weight(ok, last), 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(ok, np.where(weight > 0, value / weight, np.inf), -1.0)
            order = np.argsort(-ratio, axis=1, kind="stable")
            v_s = np.take_along_axis(value, order, axis=1)
            w_s = np.take_along_axis(weight, order, axis=1)
            cum = np.cumsum(w_s, axis=1)
            cap = np.maximum(self.limit - cost - self.reserve, 0.0)
            full = cum <= cap[:, None]
            extra = np.where(full, v_s, 0.0).sum(axis=1)
            pos = full.sum(axis=1)
            part = pos < m
            if part.any():
                rows = np.flatnonzero(part)
                p = pos[rows]
                before = np.where(p > 0, cum[rows, np.maximum(p - 1, 0)], 0.0)
                w_p = w_s[rows, p]
                frac = np.where(w_p > 0, (cap[rows] - before) / np.where(w_p > 0, w_p, 1.0), 0.0)
                extra[rows] += np.clip(frac, 0.0, 1.0) * v_s[rows, p]
        if self.mode == "fixed":
            assert self.end is not None
            sp = self.inst.shortest_paths
            extra = extra + self.inst.rewards[self.end] * self.inst.frontload(
                cost + sp[last, self.end]
            )
        return np.asarray(reward + extra, dtype=np.float64)

    def entry_weight(self, ok: NDArray[np.bool_], last: NDArray[np.intp]) -> NDArray[np.float64]:
        """Per label, the cheapest edge into each node from a node that can precede it."""
        cc = self.cand_costs  # cc[i, v] = c[cand i, cand v], inf on the diagonal
        w = np.where(ok[:, :, None], cc[None, :, :], np.inf).min(axis=1)
        return np.asarray(np.minimum(w, self.step[last]), dtype=np.float64)

    def threshold(self) -> float:
        if not np.isfinite(self.best_value):
            return -np.inf
        return float(self.best_value + self.params.rtol * abs(self.best_value))

    def path_of(self, depth: int, index: int, last: int) -> list[int]:
        """Nodes of a child ``last`` of label ``index`` of layer ``depth``."""
        nodes = [last]
        while index >= 0:
            layer = self.layers[depth]
            nodes.append(int(layer.last[index]))
            index = int(layer.parent[index])
            depth -= 1
        return nodes[::-1]

    def offer(self, value: float, nodes: list[int]) -> None:
        if value > self.best_value:
            if self.mode == "fixed" or (self.mode == "closed" and len(nodes) > 1):
                assert self.end is not None
                nodes = [*nodes, self.end]
            self.best_value = value
            self.best_path = tuple(nodes)

    def offer_path(self, path: Sequence[int]) -> None:
        ev = evaluate(self.inst, path)
        if ev.feasible and ev.objective > self.best_value:
            self.best_value = ev.objective
            self.best_path = ev.path

    # --- the pass -----------------------------------------------------------------------

    def run(self, beam: int | None) -> None:
        root = self.root
        zero_f = np.zeros(1)
        start = _Layer(
            np.zeros(1, dtype=np.int64),
            np.array([root], dtype=np.intp),
            zero_f.copy(),
            zero_f.copy(),
            np.full(1, -1, dtype=np.intp),
            np.zeros(1),
        )
        start.ub = self.upper_bound(start.mask, start.last, start.cost, start.reward)
        closing = self.close_value(start.last, start.cost, start.reward)
        if np.isfinite(closing[0]):
            self.offer(float(closing[0]), [root])
        self.root_bound = float(start.ub[0])
        self.pruned_ub = -np.inf
        self.layers = [start]
        depth = 0
        while len(self.layers[depth]):
            self.check_time()
            parents = self.layers[depth]
            children = self.expand(parents, depth)
            if beam is not None and len(children) > beam:
                top = np.argpartition(-children.ub, beam - 1)[:beam]
                children = children.take(np.sort(top))
            self.layers.append(children)
            depth += 1
            self.peak = max(self.peak, len(children))

    def reduce(self, parts: list[_Layer]) -> _Layer:
        """The non-dominated labels of the union of ``parts``."""
        layer = _Layer(
            np.concatenate([p.mask for p in parts]),
            np.concatenate([p.last for p in parts]),
            np.concatenate([p.cost for p in parts]),
            np.concatenate([p.reward for p in parts]),
            np.concatenate([p.parent for p in parts]),
            np.empty(0),
        )
        return layer.take(_nondominated(layer, self.inst.n))

    def expand(self, parents: _Layer, depth: int) -> _Layer:
        parts: list[_Layer] = []
        pending = 0
        chunk = self.params.chunk
        for lo in range(0, len(parents), chunk):
            self.check_time()
            hi = min(lo + chunk, len(parents))
            sel = slice(lo, hi)
            alive = parents.ub[sel] > self.threshold()
            if not alive.all():
                dead = parents.ub[sel][~alive]
                if dead.size:
                    self.pruned_ub = max(self.pruned_ub, float(dead.max()))
            idx = np.flatnonzero(alive) + lo
            if idx.size == 0:
                continue
            self.expanded += idx.size
            last = parents.last[idx]
            cost = parents.cost[idx]
            visited = (parents.mask[idx][:, None] & self.bits[None, :]) != 0
            new_cost = cost[:, None] + self.step[last]
            ok = ~visited & (new_cost + self.tail[None, :] <= self.limit)
            pi, j = np.nonzero(ok)
            if pi.size == 0:
                continue
            c_cost = new_cost[pi, j]
            c_last = self.cand[j]
            c_reward = parents.reward[idx][pi] + self.cand_rewards[j] * self.inst.frontload(c_cost)
            c_mask = parents.mask[idx][pi] | self.bits[j]
            c_parent = idx[pi]
            closing = self.close_value(c_last, c_cost, c_reward)
            k = int(np.argmax(closing))
            if closing[k] > self.best_value:
                self.offer(float(closing[k]), self.path_of(depth, int(c_parent[k]), int(c_last[k])))
            parts.append(_Layer(c_mask, c_last, c_cost, c_reward, c_parent, np.empty(0)))
            self.labels += pi.size
            pending += pi.size
            if pending > self.params.batch:
                # Dominance in batches bounds memory and keeps time checks frequent.
                parts = [self.reduce(parts)]
                pending = len(parts[0])
                self.check_time()
        if not parts:
            return _Layer.empty()
        layer = self.reduce(parts)
        ub = np.empty(len(layer))
        # The bound holds an m x m block per label: keep a block near 32 MB.
        chunk = max(64, min(chunk, 4_000_000 // max(1, self.m * self.m)))
        for lo in range(0, len(layer), chunk):
            self.check_time()
            s = slice(lo, min(lo + chunk, len(layer)))
            ub[s] = self.upper_bound(layer.mask[s], layer.last[s], layer.cost[s], layer.reward[s])
        layer.ub = ub
        alive = ub > self.threshold()
        if not alive.all():
            self.pruned_ub = max(self.pruned_ub, float(ub[~alive].max()))
            layer = layer.take(alive)
        return layer

    def open_bound(self) -> float:
        """A valid bound for a search stopped during its exact pass.

        Every earlier layer was fully expanded, so each path not yet enumerated extends
        a label of the last layer or one pruned with a recorded bound.
        """
        bound = self.pruned_ub
        if self.layers and len(self.layers[-1]):
            bound = max(bound, float(self.layers[-1].ub.max()))
        return bound


def _nondominated(layer: _Layer, n: int) -> NDArray[np.intp]:
    """Indices of the labels no other label with the same (set, last) dominates."""
    size = len(layer)
    if size <= 1:
        return np.arange(size)
    # One integer per (set, last); the set's bitmask leaves room for the last node when
    # few nodes are reachable, which is the common case.
    shift = max(1, int(n - 1).bit_length())
    if int(layer.mask.max()).bit_length() + shift <= 62:
        key = (layer.mask << shift) | layer.last.astype(np.int64)
    else:
        _, key = np.unique(
            np.stack([layer.mask, layer.last.astype(np.int64)]), axis=1, return_inverse=True
        )
        key = key.astype(np.int64).ravel()
    by_key = np.argsort(key, kind="stable")
    k_sorted = key[by_key]
    start = np.ones(size, dtype=bool)
    start[1:] = k_sorted[1:] != k_sorted[:-1]
    group = np.cumsum(start) - 1
    counts = np.bincount(group)
    shared = counts[group] > 1
    keep = np.ones(size, dtype=bool)
    if shared.any():
        # Only labels sharing (set, last) with another can be dominated.
        sub = by_key[shared]
        order = sub[np.lexsort((-layer.reward[sub], layer.cost[sub], key[sub]))]
        ks = key[order]
        first = np.ones(order.size, dtype=bool)
        first[1:] = ks[1:] != ks[:-1]
        grp = np.cumsum(first) - 1
        # Exact group-wise running maximum of the reward: integer ranks offset per group.
        _, rank = np.unique(layer.reward[order], return_inverse=True)
        span = int(rank.max()) + 2
        combined = grp.astype(np.int64) * span + rank.astype(np.int64).ravel()
        running = np.maximum.accumulate(combined)
        dominated = np.zeros(order.size, dtype=bool)
        dominated[1:] = combined[1:] <= running[:-1]
        keep[order[dominated]] = False
    return np.flatnonzero(keep)


def beam_search(
    instance: Instance, width: int = 256, *, time_limit: float | None = None
) -> tuple[int, ...] | None:
    """A good feasible path fast: the DP's layered search keeping ``width`` labels per
    layer (those of largest bound).  No optimality claim; the exact models use it as a
    warm start.  None when no feasible path is met (a fixed end out of reach) or the
    instance has more reachable nodes than a label's bitmask holds (``MAX_NODES``)."""
    if isinstance(width, bool) or not isinstance(width, int) or width < 1:
        raise ValueError(f"width must be an int >= 1, got {width!r}")
    deadline = None if time_limit is None else time.perf_counter() + float(time_limit)
    try:
        search = _Search(instance, DPParams(beam=width), deadline)
    except TooManyNodesError:
        return None
    with contextlib.suppress(_TimeoutError):
        search.run(beam=width)
    return search.best_path


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: DPParams | Mapping[str, Any] | None = None,
) -> Result:
    """Solve an instance exactly with the label-setting DP.

    Parameters
    ----------
    instance
        The instance; at most 62 nodes reachable within the budget besides the root
        and the end.
    stop, time_limit
        The stopping criterion and a time limit in seconds
        (:func:`figop_opt.stop.criterion`); the search checks the deadline as it goes
        (it has no outer loop to ask the criterion in).  On time-out the best path
        found and a valid bound are returned with status ``TIME_LIMIT``.
    seed
        Unused (the search is deterministic); accepted for the common signature.
    initial
        A feasible path to start from as incumbent; an infeasible one is ignored.
    params
        :class:`DPParams`, or a mapping of its fields; defaults if None.

    Returns
    -------
    Result
        ``status`` is ``OPTIMAL`` with ``bound`` within ``rtol`` of the objective,
        ``INFEASIBLE`` when no feasible path exists (fixed end out of reach), or
        ``TIME_LIMIT``.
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
    params: DPParams | Mapping[str, Any] | None = None,
) -> Result:
    """The work of :func:`solve`, whose docstring gives the arguments and the result."""
    t0 = time.perf_counter()
    check_instance_and_time_limit(instance, time_limit)
    check_seed(seed)
    assert isinstance(instance, Instance)
    check_initial(instance, initial)
    params = DPParams.coerce(params)
    at = criterion(stop, time_limit, start=t0).deadline()
    deadline = None if math.isinf(at) else at
    search = _Search(instance, params, deadline)
    if initial is not None:
        search.offer_path(initial)
    status = Termination.OPTIMAL
    phase = "beam"
    beam_value: float | None = None
    bound: float | None
    try:
        if params.beam > 0:
            search.run(beam=params.beam)
            beam_value = float(search.best_value)
        phase = "exact"
        search.run(beam=None)
    except _TimeoutError:
        status = Termination.TIME_LIMIT
    if status is Termination.OPTIMAL:
        bound = None if search.best_path is None else max(search.best_value, search.pruned_ub)
        if search.best_path is None:
            status = Termination.INFEASIBLE
    else:
        # The beam pass drops labels without bounding them: only the root's bound is
        # valid if time ran out there.
        open_bound = search.open_bound() if phase == "exact" else search.root_bound
        bound = max(search.best_value, open_bound)
        if not np.isfinite(bound):
            bound = None
    stats = DPStats(
        labels=search.labels,
        expanded=search.expanded,
        peak_layer=search.peak,
        reachable_nodes=search.m,
        rtol=params.rtol,
        beam_incumbent=beam_value if beam_value is not None and np.isfinite(beam_value) else None,
        stopped_in=phase if status is Termination.TIME_LIMIT else None,
    )
    logger.debug("dp: %s", stats)
    return Result.build(
        instance, search.best_path, bound=bound, status=status,
        runtime=time.perf_counter() - t0, solver="dp", solver_version=solver_version(),
        stats=stats,
    )  # fmt: skip
