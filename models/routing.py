"""FIG-OP in the OR-Tools routing library (``pywrapcp``): an anytime solver.

One vehicle starts at the root and ends at the sink (the fixed end, a copy of the root
for a closed tour, a zero-cost dummy for a free end).  A cost dimension accumulates the
action costs, **rounded up** to integers of ``1 / scale`` so that every route the
library accepts is within the true budget, with capacity ``floor(budget * scale)``.

The frontloading reward becomes a step function by duplicating each node into one
copy per arrival-cost interval ``[a_k, a_{k+1})``; all copies of a node are in one
disjunction (at most one is visited), each copy's cumul is allowed only inside its
interval and it is paid ``r_v * F(a_{k+1})``, the lower ``F`` of the interval.  The
library minimises arc costs plus the penalties of dropped disjunctions, so a node's
penalty is ``r_v * F(0)`` and entering copy ``k`` costs ``r_v * (F(0) - F(a_{k+1}))``:
minimising their sum maximises the step-function reward.  Intervals are placed where
``F`` falls fastest (equal drops of ``F``).

The route found is scored by the evaluator under the true costs and ``F``.  The
library proves nothing, so ``bound`` is None and the status is never OPTIMAL.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import version
from typing import Any, ClassVar

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from figop_opt.evaluate import evaluate
from figop_opt.instance import Instance
from figop_opt.models._common import (
    best_of,
    build_graph,
    infeasible,
    over_reach,
    reward_scale_for,
    trivial_path,
)
from figop_opt.models._incumbent import begin
from figop_opt.params import Params
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import DEFAULT_TIME_LIMIT, StoppingCriterion, on_interrupt

__all__ = ["MAX_NODES", "RoutingParams", "RoutingStats", "TooLargeError", "map_status", "solve"]

logger = logging.getLogger(__name__)

#: Most reachable optional nodes the routing model is built for: its nodes are copies of
#: them (one an arrival interval) and every arc's cost a Python callback, so beyond it
#: the first solution alone outlasts a time limit of seconds.
MAX_NODES = 400


class TooLargeError(ValueError):
    """The instance has more reachable optional nodes than the model is built for."""


_RS = routing_enums_pb2.RoutingSearchStatus
#: Every routing search status and its meaning here: (termination, has a solution).
_STATUS: dict[int, tuple[Termination, bool]] = {
    _RS.ROUTING_NOT_SOLVED: (Termination.ERROR, False),
    _RS.ROUTING_SUCCESS: (Termination.TIME_LIMIT, True),
    _RS.ROUTING_PARTIAL_SUCCESS_LOCAL_OPTIMUM_NOT_REACHED: (Termination.TIME_LIMIT, True),
    _RS.ROUTING_FAIL: (Termination.ERROR, False),
    _RS.ROUTING_FAIL_TIMEOUT: (Termination.TIME_LIMIT, False),
    _RS.ROUTING_INVALID: (Termination.ERROR, False),
    _RS.ROUTING_INFEASIBLE: (Termination.INFEASIBLE, False),
    _RS.ROUTING_OPTIMAL: (Termination.CONVERGED, True),
}

_FIRST = routing_enums_pb2.FirstSolutionStrategy
_META = routing_enums_pb2.LocalSearchMetaheuristic


def _names(enum: Any) -> dict[str, int]:
    """Name -> value of a routing protobuf enum (its nested ``Value`` enum)."""
    return {v.name: v.number for v in enum.DESCRIPTOR.enum_types[0].values}


_FIRST_NAMES = _names(_FIRST)
_META_NAMES = _names(_META)
_STATUS_NAMES = {v: k for k, v in _names(_RS).items()}


def map_status(status: int) -> tuple[Termination, bool]:
    """The Result vocabulary's termination for a routing status, and whether a solution
    comes with it.

    Raises
    ------
    RuntimeError
        For a status this module does not know, naming it.
    """
    try:
        return _STATUS[int(status)]
    except (KeyError, TypeError, ValueError):
        raise RuntimeError(f"unknown OR-Tools routing status {status!r}") from None


@dataclass(frozen=True, eq=False)
class RoutingStats(Stats):
    """What the routing model reports in ``Result.stats``.

    Attributes
    ----------
    first_solution, metaheuristic
        The library's strategies used.
    status
        The library's search status.
    copies
        Arrival-cost intervals per node.
    scale
        Integer units per cost unit.
    warm_start
        Whether the search started from the given path.
    """

    first_solution: str | None = None
    metaheuristic: str | None = None
    status: str | None = None
    copies: int | None = None
    scale: float | None = None
    warm_start: bool | None = None


@dataclass(frozen=True)
class RoutingParams(Params):
    """Parameters of the routing model.

    Attributes
    ----------
    first_solution
        A ``FirstSolutionStrategy`` name (default ``PATH_CHEAPEST_ARC``).
    metaheuristic
        A ``LocalSearchMetaheuristic`` name (default ``GUIDED_LOCAL_SEARCH``).
    copies
        Arrival-cost intervals per node (``>= 1``); 1 with a constant ``F``.
    scale
        Integer units per cost unit, or None for ``10**k`` with the budget near ``1e5``.
    log
        The library's search log.
    """

    first_solution: str = "PATH_CHEAPEST_ARC"
    metaheuristic: str = "GUIDED_LOCAL_SEARCH"
    copies: int = 6
    scale: float | None = None
    log: bool = False

    TOML_TABLE: ClassVar[str] = "routing"

    def __post_init__(self) -> None:
        self._choice("first_solution", list(_FIRST_NAMES))
        self._choice("metaheuristic", list(_META_NAMES))
        self._int("copies", 1)
        self._number("scale", 0.0, open_low=True, optional=True)
        self._bool("log")


def _intervals(instance: Instance, copies: int) -> list[float]:
    """Interval ends ``a_0 = 0 < ... < a_K = budget``, with equal drops of ``F``."""
    f = instance.frontload
    b = instance.budget
    if f.is_constant or copies == 1:
        return [0.0, b]
    grid = np.linspace(0.0, b, 2001)
    drop = f(0.0) - f(grid)
    levels = np.linspace(0.0, drop[-1], copies + 1)
    ends = np.interp(levels, drop, grid)
    ends[0], ends[-1] = 0.0, b
    return [float(x) for x in np.unique(ends)]


def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: RoutingParams | Mapping[str, Any] | None = None,
) -> Result:
    """Search FIG-OP routes with the OR-Tools routing library until the time limit.

    Parameters
    ----------
    instance
        The instance (any end mode, any frontload family).
    stop, time_limit
        The stopping criterion and a time limit in seconds
        (:func:`figop_opt.stop.criterion`); the library searches for the seconds left
        when the model is built (it needs a limit: with none at all, 60 s).
    seed
        Unused by the library's deterministic search; accepted for the signature.
    initial
        A path to start the search from; the result is never worse than it.
    params
        :class:`RoutingParams`, or a mapping of its fields.

    Raises
    ------
    TooLargeError
        With more than :data:`MAX_NODES` reachable optional nodes.

    Returns
    -------
    Result
        ``bound`` None; status TIME_LIMIT (or CONVERGED when the library reports it).
    """
    params = RoutingParams.coerce(params)
    if (least := over_reach(instance, MAX_NODES)) is not None:
        raise TooLargeError(
            f"instance.n: routing models at most {MAX_NODES} reachable optional nodes, got "
            f"at least {least}"
        )
    crit, t0, _ = begin(instance, stop, time_limit, initial, warm=False)
    graph = build_graph(instance)
    version = _version()
    stats: dict[str, Any] = {
        "first_solution": params.first_solution,
        "metaheuristic": params.metaheuristic,
    }
    if not graph.arcs:
        return infeasible(instance, "routing", version, t0, stats, RoutingStats)
    f = instance.frontload
    scale = params.scale or 10.0 ** math.floor(math.log10(1e5 / instance.budget))
    ends = _intervals(instance, params.copies)
    mode = instance.end_mode
    root = instance.root
    # Routing nodes: 0 the root, then (node, interval) copies, then the sink.
    copies: list[tuple[int, int]] = [
        (v, k)
        for v in graph.nodes
        for k in range(len(ends) - 1)
        if ends[k] <= graph.ub[v] and ends[k + 1] >= graph.lb[v]
    ]
    orig = [root] + [v for v, _ in copies] + [graph.sink if mode == "fixed" else -1]
    sink_index = len(orig) - 1
    manager = pywrapcp.RoutingIndexManager(len(orig), 1, [0], [sink_index])
    routing = pywrapcp.RoutingModel(manager)
    costs = instance.costs

    # transit[i, j]: the cost of hop i -> j in integer units (0 into the start, none
    # out of the sink; a copy to another copy of its node costs nothing).
    o = np.asarray(orig[:-1], dtype=np.intp)
    n_r = len(orig)
    hop = np.zeros((n_r, n_r))
    hop[:-1, :-1] = costs[np.ix_(o, o)]
    hop[:-1, :-1][o[:, None] == o[None, :]] = 0.0
    if mode == "fixed":
        hop[:-1, -1] = costs[o, graph.sink]
    elif mode == "closed":
        hop[:-1, -1] = costs[o, root]
    transit = np.ceil(hop * scale - 1e-9).astype(np.int64)
    np.fill_diagonal(transit, 0)
    transit[:, 0] = 0
    transit[-1, :] = 0
    transit = np.maximum(transit, 0)
    transit_list = transit.tolist()

    def transit_cb(i: int, j: int) -> int:
        value: int = transit_list[manager.IndexToNode(i)][manager.IndexToNode(j)]
        return value

    transit_idx = routing.RegisterTransitCallback(transit_cb)
    capacity = math.floor(instance.budget * scale)
    routing.AddDimension(transit_idx, 0, capacity, True, "cost")
    dim = routing.GetDimensionOrDie("cost")
    top = float(instance.rewards.sum()) * float(f(0.0))
    reward_scale = reward_scale_for(top)
    f0 = float(f(0.0))
    loss = np.zeros(n_r, dtype=np.int64)
    for idx, (v, k) in enumerate(copies, start=1):
        r = float(instance.rewards[v])
        loss[idx] = round(r * (f0 - float(f(ends[k + 1]))) * reward_scale)
        dim.CumulVar(manager.NodeToIndex(idx)).SetRange(
            math.floor(ends[k] * scale), math.floor(ends[k + 1] * scale)
        )
    loss_list = loss.tolist()

    def arc_cb(i: int, j: int) -> int:
        value: int = loss_list[manager.IndexToNode(j)]
        return value

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(arc_cb))
    by_node: dict[int, list[int]] = {}
    for idx, (v, _) in enumerate(copies, start=1):
        by_node.setdefault(v, []).append(manager.NodeToIndex(idx))
    for v, indices in by_node.items():
        penalty = round(float(instance.rewards[v]) * f0 * reward_scale)
        routing.AddDisjunction(indices, penalty, 1)

    search = pywrapcp.DefaultRoutingSearchParameters()
    search.first_solution_strategy = _FIRST_NAMES[params.first_solution]
    search.local_search_metaheuristic = _META_NAMES[params.metaheuristic]
    left = crit.seconds_left()
    search.time_limit.FromMilliseconds(
        max(1, int(1000 * (DEFAULT_TIME_LIMIT if math.isinf(left) else left)))
    )
    search.log_search = params.log
    start_assignment = None
    warm, _ = best_of(instance, initial)
    if warm is not None:
        route = _route_of(warm, copies, ends, instance, mode)
        if route:
            routing.CloseModelWithParameters(search)
            start_assignment = routing.ReadAssignmentFromRoutes([route], True)
    with on_interrupt(routing.CancelSearch):
        solution = (
            routing.SolveFromAssignmentWithParameters(start_assignment, search)
            if start_assignment is not None
            else routing.SolveWithParameters(search)
        )
    term, has = map_status(routing.status())
    stats.update(
        {
            "status": _STATUS_NAMES.get(routing.status(), str(routing.status())),
            "copies": len(ends) - 1,
            "scale": scale,
            "warm_start": start_assignment is not None,
        }
    )
    path = None
    if has and solution is not None:
        nodes = [root]
        index = routing.Start(0)
        index = solution.Value(routing.NextVar(index))
        while not routing.IsEnd(index):
            nodes.append(orig[manager.IndexToNode(index)])
            index = solution.Value(routing.NextVar(index))
        if mode == "fixed":
            nodes.append(graph.sink)
        elif mode == "closed" and len(nodes) > 1:
            nodes.append(root)
        path = nodes if evaluate(instance, nodes).feasible else None
    best, _ = best_of(instance, path, warm, trivial_path(instance))
    status = term
    if best is None and term is not Termination.INFEASIBLE:
        status = Termination.TIME_LIMIT if term is Termination.TIME_LIMIT else term
    return Result.build(
        instance,
        best,
        bound=None,
        status=status,
        runtime=time.perf_counter() - t0,
        solver="routing",
        solver_version=version,
        stats=RoutingStats.from_dict(stats),
    )


def _route_of(
    path: Sequence[int],
    copies: list[tuple[int, int]],
    ends: list[float],
    instance: Instance,
    mode: str,
) -> list[int]:
    """Routing node indices of a path's visits (the copy of each node's interval)."""
    body = list(path[1:])
    if mode in ("fixed", "closed") and body:
        body = body[:-1]
    idx = np.asarray(path, dtype=int)
    arrive = np.concatenate(([0.0], np.cumsum(instance.costs[idx[:-1], idx[1:]])))
    where = {(v, k): i for i, (v, k) in enumerate(copies, start=1)}
    route = []
    for pos, v in enumerate(body, start=1):
        k = max(0, int(np.searchsorted(ends, arrive[pos], side="right")) - 1)
        k = min(k, len(ends) - 2)
        if (v, k) not in where:
            return []
        route.append(where[(v, k)])
    return route


def _version() -> str:
    return solver_version(f"OR-Tools {version('ortools')}")
