"""The peers the package is measured against in ``study_peers.py``: a plain OR-Tools
routing model and PyVRP (optional: ``pip install -e ".[bench]"``).

Both see the instance with ``F = 1`` (neither models a frontloading reward): costs
rounded up to integers of ``1 / scale`` (so every route they accept is within the true
budget), one vehicle from the root to the end (a dummy end reached at no cost for a
free end), rewards as prizes that outweigh every route's length. Their routes are
scored by :func:`figop_opt.evaluate` on the true ``F``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from figop_opt import Instance, evaluate

__all__ = ["ortools_plain", "pyvrp_available", "pyvrp_solve"]


def _units(inst: Instance) -> tuple[float, np.ndarray, int, int]:
    """Scale, integer cost matrix (with a dummy end for a free end: index n), the
    capacity and the prize scale."""
    scale = 10.0 ** math.floor(math.log10(1e4 / inst.budget))
    n = inst.n
    cost = np.zeros((n + 1, n + 1))
    cost[:n, :n] = inst.costs
    cost[n, :] = 1e9  # nothing leaves the dummy end
    units = np.ceil(cost * scale - 1e-9).astype(np.int64)
    units[:, n] = 0  # the dummy end is reached at no cost
    capacity = math.floor(inst.budget * scale)
    smallest = float(np.min(inst.rewards[inst.rewards > 0], initial=1.0))
    prize = int(10 ** math.ceil(math.log10(10 * (capacity + 1) / smallest)))
    return scale, units, capacity, prize


def _end(inst: Instance) -> int:
    """The route's last node: the fixed end, the root for a closed tour, else the dummy."""
    if inst.end_mode == "fixed":
        assert inst.end is not None
        return int(inst.end)
    return inst.root if inst.end_mode == "closed" else inst.n


def _path(inst: Instance, visits: list[int]) -> list[int] | None:
    """The instance's path through ``visits`` (the clients in order); when that is
    over the budget or empty, the trivial path (the root, then the end if it is fixed),
    or None if that is over the budget too."""
    body = [v for v in visits if v not in (inst.root, inst.n) and v != inst.end]
    path = [inst.root, *body]
    if inst.end_mode == "fixed":
        path.append(int(inst.end))  # type: ignore[arg-type]
    elif inst.end_mode == "closed" and body:
        path.append(inst.root)
    return path if evaluate(inst, path).feasible else (_path(inst, []) if body else None)


def ortools_plain(inst: Instance, seconds: float) -> list[int] | None:
    """A routing model as the OR-Tools guide builds a prize-collecting one: disjunctions
    with penalties (the rewards), arc cost the distance, a distance dimension capped at
    the budget, PATH_CHEAPEST_ARC and guided local search."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    _, units, capacity, prize = _units(inst)
    end = _end(inst)
    nodes = inst.n + 1
    starts, ends = [inst.root], [end]
    manager = pywrapcp.RoutingIndexManager(nodes, 1, starts, ends)
    routing = pywrapcp.RoutingModel(manager)
    matrix = units.tolist()
    transit = routing.RegisterTransitMatrix(matrix)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, capacity, True, "distance")
    for v in range(inst.n):
        if v in (inst.root, end):
            continue
        routing.AddDisjunction([manager.NodeToIndex(v)], int(prize * inst.rewards[v]))
    if end != inst.n:  # the dummy is not a node of this route: leave it out
        routing.AddDisjunction([manager.NodeToIndex(inst.n)], 0)
    search = pywrapcp.DefaultRoutingSearchParameters()
    search.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    search.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    search.time_limit.FromMilliseconds(max(1, int(1000 * seconds)))
    solution = routing.SolveWithParameters(search)
    if solution is None:
        return _path(inst, [])
    visits = []
    index = routing.Start(0)
    while not routing.IsEnd(index):
        visits.append(manager.IndexToNode(index))
        index = solution.Value(routing.NextVar(index))
    return _path(inst, visits)


def pyvrp_available() -> bool:
    try:
        import pyvrp  # noqa: F401
    except ImportError:
        return False
    return True


def pyvrp_solve(inst: Instance, seconds: float, seed: int = 0) -> list[int] | None:
    """PyVRP's prize-collecting model: optional clients with prizes, one vehicle whose
    ``max_distance`` is the budget, explicit edges."""
    import pyvrp
    from pyvrp.stop import MaxRuntime

    _, units, capacity, prize = _units(inst)
    end = _end(inst)
    model = pyvrp.Model()
    count = inst.n + 1 if end == inst.n else inst.n  # the dummy end only for a free end
    locations = [model.add_location(x=0.0, y=0.0) for _ in range(count)]
    start_depot = model.add_depot(locations[inst.root])
    end_depot = start_depot if end == inst.root else model.add_depot(locations[end])
    where: dict[int, Any] = {}
    for v in range(inst.n):
        if v in (inst.root, end):
            continue
        where[v] = model.add_client(
            locations[v], prize=int(prize * inst.rewards[v]), required=False
        )
    model.add_vehicle_type(
        num_available=1, start_depot=start_depot, end_depot=end_depot, max_distance=capacity
    )
    for i, a in enumerate(locations):
        for j, b in enumerate(locations):
            if i != j:
                model.add_edge(a, b, distance=int(units[i, j]))
    # The prizes outweigh every route's length, so a unit of excess distance must be
    # able to cost more than the largest prize: PyVRP's default cap on its penalty
    # (1e5) left every route over the budget on OPLib's kroA100 (prizes up to 1e8).
    top = prize * float(np.max(inst.rewards, initial=1.0))
    params = pyvrp.SolveParams(penalty=pyvrp.PenaltyParams(max_penalty=max(1e5, 10.0 * top)))
    result = model.solve(stop=MaxRuntime(seconds), seed=seed, display=False, params=params)
    best = result.best
    if not best.is_feasible() or not best.routes():
        return _path(inst, [])
    clients = list(where)  # a client activity's idx counts the clients, in this order
    visits = [clients[act.idx] for act in best.routes()[0] if act.is_client()]
    return _path(inst, visits)
