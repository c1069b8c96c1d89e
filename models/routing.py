"""FIG-OP in the OR-Tools routing library (``pywrapcp``): an anytime solver.

One vehicle starts at the root and ends at the sink (the fixed end, a copy of the root
for a closed tour, a zero-cost dummy for a free end).  A cost dimension accumulates the
action costs, **rounded up** to integers of ``1 / scale`` so that every route the
library accepts is within the true budget, with capacity ``floor(budget * scale)``.

The frontloading reward becomes a step function by duplicating each node into one
copy per arrival-cost interval ``[a_k, a_{k+1})`` (3 by default; intervals placed with
equal drops of ``F``); all copies of a node are in one disjunction (at most one is
visited), each copy's cumul is allowed only inside its interval and it is paid
``r_v * F((a_k + a_{k+1}) / 2)``, ``F`` at the interval's middle.  The library
minimises arc costs plus the penalties of dropped disjunctions, so a node's penalty is
``r_v * F(0)`` and entering copy ``k`` costs the reward lost against ``F(0)``.  Each arc
also costs its integer cost units, about 1e-4 of the reward scale: among routes of one
step reward the search prefers the shorter (which leaves budget for insertions), and
the metaheuristics have arcs to tell apart when ``F`` is constant.  Fewer, coarser
copies searched better than finer ones (``benchmarks/study_peers.py``): the search is
the bottleneck, not the step function, since every route is re-scored exactly.

The search is a plan of rounds (``first_solution="PORTFOLIO"``, the default): a fresh
start from each of seven first-solution strategies with tabu search, which often stops
at a local optimum well before its time (the seven share half of the limit, at least
0.1 s each), then guided local search and tabu search again from the best route found,
until the limit, or until each of them has ended early without improving the route
(status CONVERGED: the searches are deterministic but for their time limits).  Another
``metaheuristic`` replaces tabu search in both places, with no guided local search.
A closed model keeps its first search's operators, so every round builds a fresh
``RoutingModel`` from the same matrices (C++-side, no Python callback).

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
from numpy.typing import NDArray
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from figop_opt.instance import Instance
from figop_opt.interrupts import on_interrupt, stoppable
from figop_opt.models._common import (
    best_of,
    build_graph,
    check_scale,
    infeasible,
    over_reach,
    reward_scale_for,
    trivial_path,
)
from figop_opt.models._incumbent import begin
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import DEFAULT_TIME_LIMIT, AnyOf, StoppingCriterion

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
#: The ``first_solution`` that runs the searches of :data:`_PORTFOLIO` in turn.
PORTFOLIO = "PORTFOLIO"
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
        Whether the first search started from the given path.
    rounds
        Searches run: the fresh starts of the plan, then searches from the best path.
    """

    first_solution: str | None = None
    metaheuristic: str | None = None
    status: str | None = None
    copies: int | None = None
    scale: float | None = None
    warm_start: bool | None = None
    rounds: int | None = None


@dataclass(frozen=True)
class RoutingParams(Params):
    """Parameters of the routing model.

    Attributes
    ----------
    first_solution
        ``PORTFOLIO`` (the default: the plan of rounds of the module's docstring) or
        one ``FirstSolutionStrategy`` name (one search from it, then searches from the
        best route).
    metaheuristic
        A ``LocalSearchMetaheuristic`` name (default ``TABU_SEARCH``).
    copies
        Arrival-cost intervals per node (1 to 10: the model has a node per copy, and a
        dense arc matrix over them); 1 with a constant ``F``.
    scale
        Integer units per cost unit, or None for ``10**k`` with the budget near ``1e5``;
        the budget in those units must stay below 2**53.
    distance_weight
        Weight of a hop's cost units in the arc cost, beside the reward it loses (0: the
        reward alone; at most 10**6, so that arc costs stay 64-bit integers).
    log
        The library's search log.
    """

    first_solution: str = "PORTFOLIO"
    metaheuristic: str = "TABU_SEARCH"
    copies: int = 3
    scale: float | None = None
    distance_weight: int = 1
    log: bool = False

    TOML_TABLE: ClassVar[str] = "routing"

    def __post_init__(self) -> None:
        self._choice("first_solution", [PORTFOLIO, *_FIRST_NAMES])
        self._choice("metaheuristic", list(_META_NAMES))
        self._int("copies", 1, most=10)
        self._number("scale", 0.0, open_low=True, optional=True)
        self._int("distance_weight", 0, most=10**6)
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


@stoppable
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
    params: RoutingParams | Mapping[str, Any] | None = None,
) -> Result:
    """The work of :func:`solve`, whose docstring gives the arguments and the result."""
    params = RoutingParams.coerce(params)
    if (least := over_reach(instance, MAX_NODES)) is not None:
        raise TooLargeError(
            f"instance.n: routing models at most {MAX_NODES} reachable optional nodes, got "
            f"at least {least}"
        )
    crit, t0, _ = begin(instance, stop, time_limit, initial, seed=seed, warm=False)
    graph = build_graph(instance)
    version = _version()
    stats: dict[str, Any] = {
        "first_solution": params.first_solution,
        "metaheuristic": params.metaheuristic,
    }
    if not graph.arcs:
        return infeasible(instance, "routing", version, t0, stats, RoutingStats)
    model = _Model(instance, graph, params)
    warm, _ = best_of(instance, initial)
    best, value = best_of(instance, warm, trivial_path(instance))
    total = crit.seconds_left()
    if math.isinf(total):
        # The library runs on a clock: without one of the criterion's (an empty AnyOf,
        # an iteration count alone) the solve takes the default limit, not forever.
        logger.info("routing: no time limit given; it runs at most %g s", DEFAULT_TIME_LIMIT)
        total = DEFAULT_TIME_LIMIT
    search = _Search(instance, model, params, crit, total, best, value)
    search.run(warm, Progress(logger, "routing", start=t0))
    stats.update(
        {
            "status": search.done[-1].split(":")[-1] if search.done else None,
            "copies": len(model.ends) - 1,
            "scale": model.scale,
            "warm_start": search.warm_used,
            "rounds": len(search.done),
        }
    )
    # The searches run until the time is up (an interrupt included: the registry reads
    # it) or converge; the library proves nothing, so no bound and never OPTIMAL.
    status = Termination.CONVERGED if search.converged else Termination.TIME_LIMIT
    if search.best is None and search.term is Termination.INFEASIBLE:
        status = Termination.INFEASIBLE
    return Result.build(
        instance, search.best, bound=None, status=status, runtime=time.perf_counter() - t0,
        solver="routing", solver_version=version, stats=RoutingStats.from_dict(stats),
    )  # fmt: skip


class _Search:
    """The rounds of the routing search: fresh starts, each with a first-solution
    strategy and a metaheuristic, sharing half of the time (each at least 0.1 s, a
    search often ends sooner), then rounds from the best path, in turn, for the rest.
    A search is deterministic but for its time limit, so once every kind of round from
    the best path has ended early without improving it, the next ones would too: the
    solve has converged."""

    def __init__(
        self,
        instance: Instance,
        model: _Model,
        params: RoutingParams,
        crit: AnyOf,
        total: float,
        best: list[int] | None,
        value: float,
    ) -> None:
        self.instance, self.model, self.crit = instance, model, crit
        self.best, self.value = best, value
        self.end = time.perf_counter() + total
        self.fresh, self.cycle = _rounds(params)
        self.slice = max(0.1, 0.5 * total / max(len(self.fresh), 1))
        self.done: list[str] = []
        self.term = Termination.TIME_LIMIT
        self.warm_used = False
        self.stale = 0

    @property
    def converged(self) -> bool:
        return self.stale >= len(self.cycle)

    def run(self, warm: list[int] | None, progress: Progress) -> None:
        """Rounds until the criterion, the time or convergence ends them."""
        while not self.converged:
            left = min(self.crit.seconds_left(), self.end - time.perf_counter())
            if self.crit(self.value) or left < 0.01:
                break
            if not self._round(warm, left, progress):
                break

    def _round(self, warm: list[int] | None, left: float, progress: Progress) -> bool:
        """One round; False when the model says there is no route."""
        i = len(self.done)
        from_scratch = i < len(self.fresh)
        first, meta = (
            self.fresh[i] if from_scratch else self.cycle[(i - len(self.fresh)) % len(self.cycle)]
        )
        start = None if from_scratch else self.best
        if i == 0 and warm is not None:
            start, self.warm_used = warm, True
        seconds = min(left, self.slice) if from_scratch else left
        t_round = time.perf_counter()
        path, code = self.model.run(first, meta, seconds, start)
        early = time.perf_counter() - t_round < 0.9 * seconds
        self.done.append(f"{first}/{meta}:{_STATUS_NAMES.get(code, str(code))}")
        found, found_value = best_of(self.instance, path)
        improved = found is not None and found_value > self.value
        if improved:
            self.best, self.value = found, found_value
        if not from_scratch:
            self.stale = 0 if improved or not early else self.stale + 1
        progress.update(self.value if self.best is not None else None,
                        note=f"round {len(self.done)}: {first}")  # fmt: skip
        self.term, _ = map_status(code)
        return self.term is not Termination.INFEASIBLE


#: The fresh starts of the default plan: OR-Tools' first-solution strategies that give
#: a route quickly on orienteering models (``BEST_INSERTION`` is too slow to be one).
_PORTFOLIO = (
    "PARALLEL_CHEAPEST_INSERTION",
    "SAVINGS",
    "LOCAL_CHEAPEST_INSERTION",
    "SEQUENTIAL_CHEAPEST_INSERTION",
    "ALL_UNPERFORMED",
    "PATH_CHEAPEST_ARC",
    "GLOBAL_CHEAPEST_ARC",
)


def _rounds(params: RoutingParams) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """The searches: the fresh starts (first-solution strategy, metaheuristic), each
    once, then the kinds of search from the best path, in turn until the limit."""
    if params.first_solution != PORTFOLIO:
        one = (params.first_solution, params.metaheuristic)
        return [one], [one]
    fresh = [(name, params.metaheuristic) for name in _PORTFOLIO]
    cycle = [("LOCAL_CHEAPEST_INSERTION", params.metaheuristic)]
    if params.metaheuristic == "TABU_SEARCH":  # the default: guided local search first
        cycle.insert(0, ("LOCAL_CHEAPEST_INSERTION", "GUIDED_LOCAL_SEARCH"))
    return fresh, cycle


def _relative_rewards(instance: Instance) -> tuple[NDArray[np.float64], float]:
    """The rewards relative to the largest, and the power of ten that makes their sum
    times ``F(0)`` about 1e9: integer penalties at any reward scale (rewards of 1e-276
    once rounded to penalties of 0, an empty route)."""
    rewards = np.asarray(instance.rewards, dtype=np.float64)
    peak = float(rewards.max(initial=0.0))
    if peak > 0:
        rewards = rewards / peak
    return rewards, reward_scale_for(float(rewards.sum()) * float(instance.frontload(0.0)))


class _Model:
    """The routing model's data, built once; :meth:`run` makes a fresh ``RoutingModel``
    of it for each search (a closed model keeps its first search's operators)."""

    def __init__(self, instance: Instance, graph: Any, params: RoutingParams) -> None:
        f = instance.frontload
        self.instance = instance
        self.params = params
        self.scale = params.scale or 10.0 ** math.floor(math.log10(1e5 / instance.budget))
        check_scale(instance.budget, self.scale, "RoutingParams.scale")
        self.ends = ends = _intervals(instance, params.copies)
        self.mode = mode = instance.end_mode
        root = instance.root
        self.sink = graph.sink
        # Routing nodes: 0 the root, then (node, interval) copies, then the sink.
        self.copies = copies = [
            (v, k)
            for v in graph.nodes
            for k in range(len(ends) - 1)
            if ends[k] <= graph.ub[v] and ends[k + 1] >= graph.lb[v]
        ]
        self.orig = orig = [root] + [v for v, _ in copies] + [graph.sink if mode == "fixed" else -1]
        n_r = len(orig)
        transit = self._transit(graph.sink)
        self.capacity = math.floor(instance.budget * self.scale)
        rewards, reward_scale = _relative_rewards(instance)
        f0 = float(f(0.0))
        loss = np.zeros(n_r, dtype=np.int64)
        self.ranges: list[tuple[int, int]] = []
        for idx, (v, k) in enumerate(copies, start=1):
            r = float(rewards[v])
            loss[idx] = round(r * (f0 - float(f(0.5 * (ends[k] + ends[k + 1])))) * reward_scale)
            self.ranges.append(
                (math.floor(ends[k] * self.scale), math.floor(ends[k + 1] * self.scale))
            )
        # The arc cost: the reward lost by entering j late, plus the hop's cost units as
        # a tie-break (about 1e5 against rewards near 1e9): among routes of one reward
        # the search prefers the shorter, which leaves budget to insert more nodes, and
        # the metaheuristics have arcs to tell apart even when F is constant.
        self.transit = transit.tolist()
        self.arc = (loss[None, :] + params.distance_weight * transit).tolist()
        by_node: dict[int, list[int]] = {}
        for idx, (v, _) in enumerate(copies, start=1):
            by_node.setdefault(v, []).append(idx)
        self.disjunctions = [
            (nodes, round(float(rewards[v]) * f0 * reward_scale)) for v, nodes in by_node.items()
        ]

    def _transit(self, sink: int) -> NDArray[np.int64]:
        """transit[i, j]: the cost of hop i -> j in integer units (0 into the start, none
        out of the sink; a copy to another copy of its node costs nothing)."""
        costs, n_r = self.instance.costs, len(self.orig)
        o = np.asarray(self.orig[:-1], dtype=np.intp)
        hop = np.zeros((n_r, n_r))
        hop[:-1, :-1] = costs[np.ix_(o, o)]
        hop[:-1, :-1][o[:, None] == o[None, :]] = 0.0
        if self.mode == "fixed":
            hop[:-1, -1] = costs[o, sink]
        elif self.mode == "closed":
            hop[:-1, -1] = costs[o, self.instance.root]
        transit = np.ceil(hop * self.scale - 1e-9).astype(np.int64)
        np.fill_diagonal(transit, 0)
        transit[:, 0] = 0
        transit[-1, :] = 0
        return np.maximum(transit, 0)

    def run(
        self, first: str, meta: str, seconds: float, start: Sequence[int] | None
    ) -> tuple[list[int] | None, int]:
        """One search of ``seconds`` from ``start`` (or the first-solution strategy):
        the path it ends with (None if none; the caller's ``best_of`` drops it when
        infeasible) and the library's status."""
        manager = pywrapcp.RoutingIndexManager(len(self.orig), 1, [0], [len(self.orig) - 1])
        routing = pywrapcp.RoutingModel(manager)
        routing.AddDimension(
            routing.RegisterTransitMatrix(self.transit), 0, self.capacity, True, "cost"
        )
        dim = routing.GetDimensionOrDie("cost")
        for idx, (low, high) in enumerate(self.ranges, start=1):
            dim.CumulVar(manager.NodeToIndex(idx)).SetRange(low, high)
        routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(self.arc))
        # The library holds the GIL through a solve and gives it up only to call
        # Python; with the matrices C++-side, no other thread (the interrupt's, a
        # timer's, the command line's wait for Ctrl-C) would run until the search
        # ends. A Python call at each solution the search accepts lets them in.
        routing.AddAtSolutionCallback(_let_threads_run)
        for nodes, penalty in self.disjunctions:
            routing.AddDisjunction([manager.NodeToIndex(i) for i in nodes], penalty, 1)
        search = pywrapcp.DefaultRoutingSearchParameters()
        search.first_solution_strategy = _FIRST_NAMES[first]
        search.local_search_metaheuristic = _META_NAMES[meta]
        search.time_limit.FromMilliseconds(max(1, int(1000 * seconds)))
        search.log_search = self.params.log
        assignment = None
        if start is not None:
            route = _route_of(start, self.copies, self.ends, self.instance, self.mode)
            if route:
                routing.CloseModelWithParameters(search)
                assignment = routing.ReadAssignmentFromRoutes([route], True)
        with on_interrupt(routing.CancelSearch):
            solution = (
                routing.SolveFromAssignmentWithParameters(assignment, search)
                if assignment is not None
                else routing.SolveWithParameters(search)
            )
        status = int(routing.status())
        _, has = map_status(status)
        if not has or solution is None:
            return None, status
        nodes = [self.orig[0]]
        index = solution.Value(routing.NextVar(routing.Start(0)))
        while not routing.IsEnd(index):
            nodes.append(self.orig[manager.IndexToNode(index)])
            index = solution.Value(routing.NextVar(index))
        if self.mode == "fixed":
            nodes.append(self.sink)
        elif self.mode == "closed" and len(nodes) > 1:
            nodes.append(self.orig[0])
        return nodes, status


def _let_threads_run() -> None:
    time.sleep(0)  # gives up the GIL for a moment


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
