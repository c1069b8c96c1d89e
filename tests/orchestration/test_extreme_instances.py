"""Extreme but valid instances: every solver of the registry either solves them (a
feasible path, a bound never below it) or refuses them with a ValueError; an
out-of-range seed or time limit is handled or named, never an OverflowError."""

from __future__ import annotations

import numpy as np
import pytest

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.orchestration.solvers import SOLVERS, get_solver

BASE = random_euclidean(7, seed=3)
CASES = {
    "budget 1e12": BASE.replace(budget=1e12),
    "costs x 1e298": BASE.replace(costs=np.asarray(BASE.costs) * 1e298, budget=BASE.budget * 1e298),
    "reward 1e300": BASE.replace(rewards=np.r_[np.asarray(BASE.rewards)[:-1], 1e300]),
    "budget 5e-324": BASE.replace(budget=5e-324),
    "budget 1e-9": BASE.replace(budget=1e-9),
    "costs x 1e-300": BASE.replace(
        costs=np.asarray(BASE.costs) * 1e-300, budget=BASE.budget * 1e-300
    ),
}


def _run(name: str, inst):  # type: ignore[no-untyped-def]
    kwargs = {"time_limit": 30.0}
    if not SOLVERS[name].exact:
        kwargs["max_iterations"] = 20  # an end that no clock decides
    if name == "routing":  # its greedy descent, which ends by itself
        kwargs = {"time_limit": 60.0, "params": {"metaheuristic": "GREEDY_DESCENT"}}
    return get_solver(name).solve(inst, **kwargs)


def test_rewards_whose_objective_can_overflow_are_refused() -> None:
    """Rewards whose total at F's largest value is not a finite float make no instance:
    every objective would risk infinity (and non-standard JSON)."""
    rewards = np.r_[np.asarray(BASE.rewards)[:-1], 1e308]
    with pytest.raises(ValueError, match="rewards: their sum times F's largest value"):
        BASE.replace(rewards=rewards)
    with pytest.raises(ValueError, match="overflows"):
        BASE.replace(rewards=np.full(BASE.n, 1e308) * [0, *[1] * (BASE.n - 1)])


def test_a_result_is_standard_json() -> None:
    """A non-finite number in a result's stats is written as null, never Infinity."""
    import json

    from figop_opt.result import Result, Termination

    stats = {"bound": float("inf"), "rounds": [{"b": float("nan")}]}
    res = Result.build(
        BASE, [0], bound=None, status=Termination.CONVERGED, runtime=0.0, solver="x", stats=stats
    )
    text = res.to_json()
    assert "Infinity" not in text and "NaN" not in text
    assert json.loads(text)["stats"] == {"bound": None, "rounds": [{"b": None}]}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_solved_or_refused(name: str, case: str) -> None:
    inst = CASES[case]
    try:
        res = _run(name, inst)
    except ValueError as exc:
        assert str(exc)  # a refusal says why
        return
    if res.path is not None:
        ev = evaluate(inst, res.path)
        assert ev.feasible and ev.objective == res.objective
        if res.bound is not None:
            assert res.bound >= res.objective * (1 - 1e-9)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_seed_and_time_limit_out_of_range(name: str) -> None:
    get_solver(name).solve(random_euclidean(5, seed=1), seed=2**31, time_limit=5.0)
    with pytest.raises(ValueError, match="time_limit must be >= 0 seconds and finite"):
        get_solver(name).solve(random_euclidean(5, seed=1), time_limit=10**400)


@pytest.mark.parametrize("name", ["dp", "dssr"])
def test_too_many_nodes_is_refused_before_the_cubic_closure(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At n = 400 the DP and the label search refuse from an O(n^2) count, without
    ever computing the all-pairs shortest paths (O(n^3))."""
    import figop_opt.instance

    def forbidden(costs: object) -> None:
        raise AssertionError("the all-pairs closure ran before the size check")

    monkeypatch.setattr(figop_opt.instance, "shortest_path_matrix", forbidden)
    inst = random_euclidean(400, seed=1, budget=150.0)
    with pytest.raises(ValueError, match=r"instance\.n: .* at most \d+ .*got at least \d+"):
        get_solver(name).solve(inst, time_limit=30.0)


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_the_quadratic_reach_count_never_exceeds_the_graphs(mode: str) -> None:
    """``reachable_at_least`` is a lower bound on build_graph's node count (equal on
    these), and ``reach_bound`` an upper bound on every exact optimum."""
    from figop_opt.models import dp
    from figop_opt.models._common import build_graph, reach_bound, reachable_at_least

    for seed in range(25):
        rng = np.random.default_rng(seed)
        inst = random_euclidean(
            int(rng.integers(2, 11)), seed=seed, budget=float(rng.uniform(5, 150)), end_mode=mode
        )
        assert reachable_at_least(inst) == len(build_graph(inst).nodes)
        res = dp.solve(inst)
        if res.objective is not None:
            assert reach_bound(inst) >= res.objective - 1e-9
