"""The OR-Tools routing formulation: feasible, never above the optimum, no false proof."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from helpers import random_instance

from figop_opt import Instance, Logistic, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import dp, routing

CASES = [
    (n, mode, family)
    for n in (5, 8)
    for mode in ("free", "fixed", "closed")
    for family in ("logistic", "exponential", "constant")
]


@pytest.mark.parametrize(("n", "mode", "family"), CASES)
def test_feasible_and_below_optimum(n: int, mode: str, family: str) -> None:
    """Routes are feasible under the true costs, scored by the evaluator, at most the
    DP optimum, and come with no bound and no OPTIMAL status."""
    inst = random_instance(n, mode, family, 31 * n + len(mode))
    ref = dp.solve(inst)
    res = routing.solve(inst, time_limit=0.5)
    assert res.bound is None and res.status is not Termination.OPTIMAL
    if ref.path is None:
        assert res.path is None
        return
    if res.path is not None:
        ev = evaluate(inst, res.path)
        assert ev.feasible and ev.objective == res.objective
        assert res.objective is not None and res.objective <= ref.objective * (1 + 1e-12) + 1e-12


def test_warm_start_never_worse() -> None:
    """Started from the optimum, the result is the optimum."""
    inst = random_euclidean(14, seed=4, budget=200.0)
    ref = dp.solve(inst)
    res = routing.solve(inst, time_limit=0.5, initial=ref.path)
    assert res.objective == pytest.approx(ref.objective, rel=1e-12)
    assert res.stats["warm_start"] is True


def test_reports_strategies() -> None:
    """The first-solution strategy and metaheuristic used are in the stats."""
    res = routing.solve(
        random_euclidean(8, seed=0),
        time_limit=0.3,
        params=routing.RoutingParams(
            first_solution="PARALLEL_CHEAPEST_INSERTION", metaheuristic="TABU_SEARCH"
        ),
    )
    assert res.stats["first_solution"] == "PARALLEL_CHEAPEST_INSERTION"
    assert res.stats["metaheuristic"] == "TABU_SEARCH"


def test_every_routing_status_is_mapped() -> None:
    """Each routing status maps onto the Result vocabulary; an unknown one is an error."""
    for code in range(8):
        term, _ = routing.map_status(code)
        assert isinstance(term, Termination)
    with pytest.raises(RuntimeError, match="unknown OR-Tools routing status 42"):
        routing.map_status(42)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"first_solution": "MAGIC"}, "first_solution"),
        ({"metaheuristic": "X"}, "metaheuristic"),
        ({"copies": 0}, "copies"),
    ],
)
def test_bad_params(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad routing parameters raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=fragment):
        routing.RoutingParams(**kwargs)


def test_too_many_reachable_nodes_are_refused_before_the_model() -> None:
    big = random_euclidean(routing.MAX_NODES + 30, seed=1, budget=150.0)
    with pytest.raises(routing.TooLargeError, match=r"instance\.n: routing models at most"):
        routing.solve(big, time_limit=30.0)


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_rounded_costs_never_give_a_route_over_the_true_budget(mode: str) -> None:
    """Costs with fractions below the model's unit and a budget equal to a tight
    path's exact cost: the integer model rounds hops up, so every route it returns is
    within the budget under the true costs; the default plan ends as CONVERGED or at
    its limit, never OPTIMAL."""
    rng = np.random.default_rng(7)
    n = 12
    xy = rng.uniform(0, 10, (n, 2))
    costs = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) / 3.0 + 1e-7
    np.fill_diagonal(costs, 0.0)
    end = {"free": None, "fixed": n - 1, "closed": 0}[mode]
    tight = [0, 3, 5, 7] + ([n - 1] if mode == "fixed" else [0] if mode == "closed" else [])
    budget = float(sum(costs[a, b] for a, b in itertools.pairwise(tight)))
    inst = Instance(costs, rng.uniform(1, 9, n), budget, root=0, end=end,
                    frontload=Logistic(1.0, budget / 2, budget / 10))  # fmt: skip
    res = routing.solve(inst, time_limit=1.0)
    assert res.path is not None and res.status is not Termination.OPTIMAL
    ev = evaluate(inst, res.path)
    assert ev.feasible and ev.objective == res.objective


def test_a_criterion_without_a_clock_takes_the_default_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An empty AnyOf (or an iteration count alone) gives the library no seconds: the
    solve runs under the default limit (here made 1 s) instead of an OverflowError or
    forever, and returns a feasible path."""
    from figop_opt.stop import AnyOf

    monkeypatch.setattr(routing, "DEFAULT_TIME_LIMIT", 1.0)
    inst = random_euclidean(8, seed=0)
    res = routing.solve(inst, stop=AnyOf())
    assert res.path is not None and evaluate(inst, res.path).feasible
