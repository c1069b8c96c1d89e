"""Pieces shared by the exact models: argument checks, the arc set, incumbents."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt._checks import check_instance_and_time_limit, check_seed, short_repr
from figop_opt.evaluate import budget_limit, evaluate
from figop_opt.instance import Instance, _is_int
from figop_opt.result import Result, Termination, certified_gap
from figop_opt.stats import Stats

logger = logging.getLogger(__name__)

__all__ = [
    "Graph",
    "arrivals",
    "best_of",
    "build_graph",
    "certified_gap",
    "check_common",
    "check_initial",
    "check_scale",
    "conflicting_pairs",
    "earliest_bound",
    "over_reach",
    "reach_bound",
    "reachable_at_least",
    "single_source",
    "decode_successors",
    "trivial_path",
    "BUDGET_SLACK",
    "infeasible",
    "finish",
]


#: The smallest budget the exact models take: their grids and integer scales divide by it.
MIN_BUDGET = 1e-200


def reward_scale_for(top: float, target: float = 1e9) -> float:
    """The power of ten that maps the largest possible objective ``top`` to about
    ``target`` (for the solvers with integer objectives).

    Raises
    ------
    ValueError
        If ``top`` is too large for a float (the rewards need rescaling).
    """
    if not math.isfinite(top):
        raise ValueError(
            "the rewards times F(0) sum to more than a float holds; rescale the rewards"
        )
    return float(10.0 ** math.floor(math.log10(target / max(top, 1e-9))))


def check_common(instance: object, time_limit: object, initial: object, seed: object = 0) -> None:
    """Validate the arguments every ``solve`` shares.

    Raises
    ------
    TypeError, ValueError, IndexError
        Naming the argument (:func:`check_initial` for ``initial``).
    """
    check_instance_and_time_limit(instance, time_limit)
    check_seed(seed)
    assert isinstance(instance, Instance)
    if instance.budget < MIN_BUDGET:
        raise ValueError(
            f"budget {instance.budget!r} is below {MIN_BUDGET:g}, the smallest the exact "
            "models represent; rescale the costs and the budget"
        )
    check_initial(instance, initial)


def check_scale(budget: float, scale: float, field: str) -> None:
    """Refuse a cost ``scale`` that puts the budget past 2**53 integer units: the
    models' integers are then neither exact in a float nor always 64-bit.

    Raises
    ------
    ValueError
        Naming ``field``, the scale and the budget.
    """
    if not budget * scale < 2.0**53:
        raise ValueError(
            f"{field} must keep the budget below 2**53 units, got {scale:g} (budget {budget:g})"
        )


def check_initial(instance: Instance, initial: object) -> None:
    """Validate a caller's ``initial`` path.

    ``initial`` is a hint: its entries must be node indices of the instance, but a path
    that is infeasible (a repeat, over budget, not from the root) is only logged and
    left out of the incumbents (:func:`best_of`).

    Raises
    ------
    TypeError
        If ``initial`` is not a sequence of int node indices.
    IndexError
        For an entry that is not a node index of the instance.
    """
    if initial is None:
        return
    if isinstance(initial, (str, bytes)) or not isinstance(initial, (Sequence, np.ndarray)):
        raise TypeError(f"initial must be a path (sequence of node indices), got {initial!r}")
    for pos, v in enumerate(initial):
        if not _is_int(v):
            raise TypeError(f"initial[{pos}] must be an int node index, got {v!r}")
        if not 0 <= int(v) < instance.n:
            raise IndexError(
                f"initial[{pos}] = {short_repr(v)} is not a node index in [0, {instance.n - 1}]"
            )
    if len(initial) and not (ev := evaluate(instance, initial)).feasible:
        logger.warning("initial path left out, infeasible: %s", "; ".join(ev.reasons))


@dataclass(frozen=True)
class Graph:
    """The arc set of the exact models, pruned by the budget.

    Node ids are the instance's; ``sink`` is ``instance.end`` for a fixed end and the
    extra id ``n`` (a copy of the root for a closed tour, a zero-cost dummy for a free
    end) otherwise.

    Attributes
    ----------
    nodes
        The optional nodes a path may visit (reachable within the budget), root and
        fixed end excluded.
    sink
        Where every path ends.
    arcs
        ``(i, j)`` pairs, with ``cost[(i, j)]``.
    lb, ub
        Earliest and latest possible arrival cost of each optional node (and the sink).
    """

    instance: Instance
    nodes: tuple[int, ...]
    sink: int
    arcs: tuple[tuple[int, int], ...]
    cost: dict[tuple[int, int], float]
    lb: dict[int, float]
    ub: dict[int, float]

    @property
    def timed(self) -> list[int]:
        """The nodes whose arrival a path pays for: the optional nodes, and the fixed
        end."""
        return [*self.nodes, *([self.sink] if self.instance.end_mode == "fixed" else [])]

    def hops(self, path: Sequence[int]) -> list[tuple[int, int]]:
        """The arcs of an instance path in this graph's sink convention."""
        nodes = list(path)
        if self.instance.end_mode in ("closed", "fixed") and len(nodes) > 1:
            nodes = nodes[:-1]
        return list(zip(nodes, [*nodes[1:], self.sink], strict=True))

    def to_path(self, successor: dict[int, int]) -> list[int] | None:
        """The instance path of a successor map starting at the root, or None if it
        does not reach the sink within the node count."""
        inst = self.instance
        path = [inst.root]
        node = inst.root
        for _ in range(inst.n + 1):
            nxt = successor.get(node)
            if nxt is None:
                return None
            if nxt == self.sink:
                if inst.end_mode == "fixed":
                    path.append(self.sink)
                elif inst.end_mode == "closed" and len(path) > 1:
                    path.append(inst.root)
                return path
            path.append(nxt)
            node = nxt
        return None


def single_source(
    costs: NDArray[np.float64], source: int, *, reverse: bool = False
) -> NDArray[np.float64]:
    """Least path costs from ``source`` to every node (``reverse``: from every node to
    ``source``): Dijkstra on the dense matrix, O(n^2), for the size checks that must run
    before the all-pairs closure (O(n^3)) of :attr:`Instance.shortest_paths`."""
    c = costs.T if reverse else costs
    n = c.shape[0]
    dist = np.full(n, np.inf)
    dist[source] = 0.0
    open_ = np.ones(n, dtype=bool)
    for _ in range(n):
        masked = np.where(open_, dist, np.inf)
        u = int(np.argmin(masked))
        if not np.isfinite(masked[u]):
            break
        open_[u] = False
        np.minimum(dist, dist[u] + c[u], out=dist)
    return dist


def _reach(instance: Instance, slack: float) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The least arrival cost at every node (O(n^2)) and the optional nodes some path
    within the budget times ``1 + slack`` could visit."""
    n, root = instance.n, instance.root
    head = single_source(instance.costs, root)
    if instance.end_mode == "free":
        tail = np.zeros(n)
    else:
        sink = root if instance.end_mode == "closed" else int(instance.end)  # type: ignore[arg-type]
        tail = single_source(instance.costs, sink, reverse=True)
    keep = head + tail <= budget_limit(instance.budget) * (1.0 + slack)
    keep[root] = False
    if instance.end_mode == "fixed":
        keep[int(instance.end)] = False  # type: ignore[arg-type]
    return head, keep


def reachable_at_least(instance: Instance) -> int:
    """A lower bound, in O(n^2), on the optional nodes :func:`build_graph` keeps (those
    some path within the budget visits): the count under a budget smaller by a relative
    1e-9, so that a summation order different from the closure's cannot add a node.
    A solver that holds at most ``m`` nodes refuses an instance for which this is over
    ``m`` before any cubic work."""
    return int(_reach(instance, -1e-9)[1].sum())


def over_reach(instance: Instance, most: int) -> int | None:
    """:func:`reachable_at_least` if it is over ``most``, else None; skipped (None) when
    the instance has no more than ``most`` optional nodes at all."""
    if instance.n - 1 <= most:
        return None
    least = reachable_at_least(instance)
    return least if least > most else None


def reach_bound(instance: Instance) -> float:
    """An upper bound on the objective, in O(n^2): every node some path within the
    budget could visit, at its reward times ``F`` of its earliest arrival (``F`` never
    increases).  Loose; the bound an exact solver that cannot model the instance
    states.  The fixed end counts too."""
    head, keep = _reach(instance, 1e-9)
    if instance.end_mode == "fixed":
        end = int(instance.end)  # type: ignore[arg-type]
        keep[end] = head[end] <= budget_limit(instance.budget) * (1.0 + 1e-9)
    if not keep.any():
        return 0.0
    return float(np.sum(instance.rewards[keep] * instance.frontload(head[keep])))


def earliest_bound(graph: Graph, safety: float) -> float:
    """Every node of ``graph`` at its earliest arrival, times ``1 + safety``: a bound
    that holds whatever a model's solver reaches (``F`` never increases)."""
    inst = graph.instance
    return sum(
        float(inst.rewards[v]) * float(inst.frontload(graph.lb[v]))
        for v in graph.timed
        if v in graph.lb
    ) * (1.0 + safety)


def build_graph(instance: Instance) -> Graph:
    """The budget-pruned arcs, earliest and latest arrival costs."""
    n = instance.n
    root = instance.root
    sp = instance.shortest_paths
    limit = budget_limit(instance.budget)
    mode = instance.end_mode
    c = instance.costs
    if mode == "fixed":
        assert instance.end is not None
        sink = instance.end

        def to_sink(i: int) -> float:
            return float(c[i, sink])

        tail = sp[:, sink]
    elif mode == "closed":
        sink = n

        def to_sink(i: int) -> float:
            return float(c[i, root])

        tail = sp[:, root]
    else:
        sink = n

        def to_sink(i: int) -> float:
            return 0.0

        tail = np.zeros(n)
    nodes = tuple(v for v in range(n) if v != root and v != sink and sp[root, v] + tail[v] <= limit)
    lb = {v: float(sp[root, v]) for v in nodes}
    ub = {v: float(limit - tail[v]) for v in nodes}
    arcs: list[tuple[int, int]] = []
    cost: dict[tuple[int, int], float] = {}
    for j in nodes:
        if c[root, j] + tail[j] <= limit:
            arcs.append((root, j))
            cost[(root, j)] = float(c[root, j])
    for i in nodes:
        for j in nodes:
            if i != j and lb[i] + c[i, j] + tail[j] <= limit:
                arcs.append((i, j))
                cost[(i, j)] = float(c[i, j])
        if lb[i] + to_sink(i) <= limit:
            arcs.append((i, sink))
            cost[(i, sink)] = to_sink(i)
    if to_sink(root) <= limit:
        arcs.append((root, sink))
        cost[(root, sink)] = to_sink(root)
    if mode == "fixed":
        lb[sink] = float(sp[root, sink])
        ub[sink] = float(limit)
    return Graph(instance, nodes, sink, tuple(arcs), cost, lb, ub)


def conflicting_pairs(graph: Graph) -> list[tuple[int, int]]:
    """Pairs of optional nodes no feasible path visits both: in either order, the
    earliest arrival at the first, the shortest path between them and the least cost
    from the second to the end exceed the budget (``lb_i + sp_ij > ub_j`` both ways).
    Valid for every ``F``; tight budgets make many (the classic OP sets)."""
    sp = graph.instance.shortest_paths
    nodes = np.asarray(graph.nodes, dtype=np.intp)
    if nodes.size < 2:
        return []
    lb = np.asarray([graph.lb[v] for v in graph.nodes])
    ub = np.asarray([graph.ub[v] for v in graph.nodes])
    d = sp[np.ix_(nodes, nodes)]
    slack = 1e-9 * max(1.0, float(graph.instance.budget))
    out_of_reach = lb[:, None] + d > ub[None, :] + slack  # i then j impossible
    both = out_of_reach & out_of_reach.T
    rows, cols = np.nonzero(np.triu(both, k=1))
    return [(int(nodes[a]), int(nodes[b])) for a, b in zip(rows, cols, strict=True)]


def decode_successors(
    arcs: Sequence[tuple[int, int]], values: NDArray[np.float64] | Sequence[float]
) -> dict[int, int]:
    """The successor map of the arcs whose value is above one half."""
    return {i: j for (i, j), v in zip(arcs, values, strict=True) if v > 0.5}


def best_of(instance: Instance, *paths: Sequence[int] | None) -> tuple[list[int] | None, float]:
    """The feasible path of largest objective among ``paths`` and its objective."""
    best: list[int] | None = None
    value = -math.inf
    for path in paths:
        if path is None:
            continue
        ev = evaluate(instance, path)
        if ev.feasible and ev.objective > value:
            best, value = list(ev.path), ev.objective
    return best, value


def arrivals(instance: Instance, path: Sequence[int] | None) -> list[float]:
    """The accumulated cost at each node after the root of ``path`` (empty for None)."""
    if path is None or len(path) < 2:
        return []
    idx = np.asarray(path, dtype=int)
    return [float(a) for a in np.cumsum(instance.costs[idx[:-1], idx[1:]])]


def trivial_path(instance: Instance) -> list[int] | None:
    """The path that visits nothing: the root alone, or root then the fixed end when the
    budget allows; a fallback incumbent so that a stopped solver still has a path."""
    if instance.end_mode == "fixed":
        assert instance.end is not None
        path = [instance.root, instance.end]
        return path if evaluate(instance, path).feasible else None
    return [instance.root]


BUDGET_SLACK = 1e-6
"""Relative amount by which an over-estimator of ``F`` reaches past the budget, so that an
arrival cost that round-off puts just above the budget is still covered."""


def infeasible(
    instance: Instance,
    solver: str,
    version: str,
    t0: float,
    stats: Mapping[str, Any],
    kind: type[Stats],
) -> Result:
    """The result of a solver whose graph has no arc: no path within the budget."""
    return Result.build(
        instance, None, bound=None, status=Termination.INFEASIBLE,
        runtime=time.perf_counter() - t0, solver=solver, solver_version=version,
        stats=kind.from_dict(stats),
    )  # fmt: skip


def finish(
    instance: Instance,
    path: Sequence[int] | None,
    value: float,
    bound: float,
    status: Termination,
    *,
    solver: str,
    version: str,
    t0: float,
    stats: dict[str, Any],
    kind: type[Stats],
) -> Result:
    """The result of an exact solver: the best path, and the best valid bound cleaned up.

    A bound that is not finite is none; one below the path's objective (round-off) is
    raised to it.  INFEASIBLE with a path in hand would be a modelling error (ERROR);
    OPTIMAL without one means no path exists (INFEASIBLE); INFEASIBLE has no bound.
    ``stats["certified_gap"]`` is the gap of the path and the bound as found; the
    statistics are reported as ``kind``.
    """
    out: float | None = bound if math.isfinite(bound) else None
    if path is not None and out is not None and out < value:
        out = value
    if status is Termination.INFEASIBLE and path is not None:
        status = Termination.ERROR
    if status is Termination.OPTIMAL and path is None:
        status = Termination.INFEASIBLE
    if status is Termination.INFEASIBLE:
        out = None
    stats["certified_gap"] = certified_gap(value, bound)
    return Result.build(
        instance, path, bound=out, status=status, runtime=time.perf_counter() - t0,
        solver=solver, solver_version=version, stats=kind.from_dict(stats),
    )  # fmt: skip
