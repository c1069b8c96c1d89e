"""The DP reference is exact: it matches brute force on many random instances."""

from __future__ import annotations

import time

import pytest
from brute import brute_force
from helpers import MODES, instance_and_path, instances, random_instance
from hypothesis import given, settings

from figop_opt import (
    Instance,
    SolutionStatus,
    Termination,
    evaluate,
)
from figop_opt.generate import random_euclidean
from figop_opt.models import dp

CASES = [
    (n, mode, family, seed)
    for n in range(3, 10)
    for mode in MODES
    for family in ("logistic", "exponential", "constant")
    for seed in range(5)
] + [(n, mode, "logistic-steep", seed) for n in (5, 8) for mode in MODES for seed in range(3)]


def test_case_count() -> None:
    """At least 300 instances, n 3 to 9, every end mode and frontload family."""
    assert len(CASES) >= 300


@pytest.mark.parametrize(("n", "mode", "family", "seed"), CASES)
def test_dp_matches_brute_force(n: int, mode: str, family: str, seed: int) -> None:
    """The DP's objective equals brute force to 1e-9 relative, its path is feasible, the
    evaluator agrees with it and its bound is at least the optimum."""
    instance = random_instance(n, mode, family, 1000 * n + seed)
    best, best_path = brute_force(instance)
    result = dp.solve(instance)
    if best_path is None:  # a fixed end out of reach
        assert result.status is Termination.INFEASIBLE and result.path is None
        return
    assert result.status is Termination.OPTIMAL
    assert result.solution is SolutionStatus.OPTIMAL
    assert result.path is not None and result.objective is not None and result.bound is not None
    ev = evaluate(instance, result.path)
    assert ev.feasible
    assert ev.objective == result.objective
    assert result.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
    assert result.bound >= best * (1 - 1e-12)
    assert result.gap is not None and result.gap <= 1e-9


@settings(max_examples=150, deadline=None)
@given(instance_and_path(max_n=8))
def test_dp_never_below_a_feasible_path(data) -> None:  # type: ignore[no-untyped-def]
    """On arbitrary valid instances (degenerate ones too) the DP's optimum is at least the
    objective of any feasible path, and its own path is feasible."""
    instance, path = data
    result = dp.solve(instance)
    if instance.end_mode != "fixed":
        assert result.path is not None
    if result.path is not None:
        assert evaluate(instance, result.path).feasible
    ev = evaluate(
        instance,
        path + ([instance.root] if instance.end_mode == "closed" and len(path) > 1 else []),
    )
    if ev.feasible:
        assert result.objective is not None
        assert result.objective >= ev.objective * (1 - 1e-9) - 1e-12


@settings(max_examples=60, deadline=None)
@given(instances(max_n=7))
def test_dp_equals_brute_force_property(instance: Instance) -> None:
    """Hypothesis-drawn instances (duplicate points, zero rewards, tiny budgets): exact."""
    best, best_path = brute_force(instance)
    result = dp.solve(instance)
    if best_path is None:
        assert result.status is Termination.INFEASIBLE and result.path is None
    else:
        assert result.objective == pytest.approx(best, rel=1e-9, abs=1e-12)


def test_single_node_instance() -> None:
    """One node: the path is the root alone, objective 0, proven optimal."""
    result = dp.solve(Instance([[0.0]], [3.0], 1.0))
    assert result.path == (0,) and result.objective == 0 and result.is_optimal


def test_budget_too_small_to_move() -> None:
    """A budget below every edge: the root alone (free end), or the empty tour."""
    inst = random_euclidean(6, seed=1, budget=0.01)
    assert dp.solve(inst).path == (0,)
    assert dp.solve(inst.replace(end=0)).path == (0,)


def test_unreachable_fixed_end_is_infeasible() -> None:
    """A fixed end beyond the budget: status INFEASIBLE, no path, no bound."""
    inst = random_euclidean(6, seed=1, budget=0.01, end_mode="fixed")
    result = dp.solve(inst)
    assert result.status is Termination.INFEASIBLE
    assert result.path is None and result.objective is None and result.bound is None
    assert result.solution is SolutionStatus.NONE


def test_time_limit_returns_best_path_and_valid_bound() -> None:
    """A time limit that stops the search still gives a feasible path and a bound at
    least the true optimum (the unbounded run's)."""
    inst = random_euclidean(22, seed=4, budget=250.0)
    exact = dp.solve(inst)
    assert exact.is_optimal and exact.objective is not None
    for limit in (0.0, 0.05, 0.3):
        res = dp.solve(inst, time_limit=limit)
        if res.status is Termination.OPTIMAL:
            continue
        assert res.status is Termination.TIME_LIMIT
        assert res.bound is not None and res.bound >= exact.objective * (1 - 1e-12)
        if res.path is not None:
            assert evaluate(inst, res.path).feasible
            assert res.objective is not None and res.objective <= exact.objective * (1 + 1e-12)


def test_zero_time_limit_stops_at_once() -> None:
    """time_limit=0 returns at once with TIME_LIMIT and the root's bound."""
    inst = random_euclidean(20, seed=2, budget=250.0)
    t0 = time.perf_counter()
    res = dp.solve(inst, time_limit=0.0)
    assert time.perf_counter() - t0 < 30  # generous: behaviour, not a timing claim
    assert res.status is Termination.TIME_LIMIT and res.bound is not None


def test_initial_path_is_used_and_never_worsened() -> None:
    """A feasible initial path gives an incumbent; the answer is at least as good."""
    inst = random_euclidean(12, seed=3, budget=150.0)
    opt = dp.solve(inst)
    assert opt.path is not None
    warm = dp.solve(inst, initial=list(opt.path), params=dp.DPParams(beam=0))
    assert warm.objective == pytest.approx(opt.objective, rel=1e-12)
    # An infeasible initial path is ignored, not an error.
    assert dp.solve(inst, initial=[0, 0, 0]).objective == pytest.approx(opt.objective, rel=1e-12)


@pytest.mark.parametrize("beam", [0, 1, 16, 1024])
def test_beam_width_does_not_change_the_optimum(beam: int) -> None:
    """The beam pass only seeds the incumbent: any width gives the same optimum."""
    inst = random_euclidean(14, seed=7, budget=200.0, end_mode="closed")
    ref = dp.solve(inst)
    assert dp.solve(inst, params=dp.DPParams(beam=beam)).objective == pytest.approx(
        ref.objective, rel=1e-12
    )


@pytest.mark.parametrize(
    ("kwargs", "exc", "fragment"),
    [
        ({"time_limit": -1.0}, ValueError, "time_limit must be >= 0"),
        ({"time_limit": "5"}, TypeError, "time_limit must be a number"),
        ({"params": "fast"}, TypeError, "params must be DPParams"),
    ],
)
def test_bad_arguments(kwargs, exc, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad arguments raise naming the parameter."""
    with pytest.raises(exc, match=fragment):
        dp.solve(random_euclidean(4, seed=0), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"rtol": -1.0}, "DPParams.rtol"),
        ({"beam": -2}, "DPParams.beam"),
        ({"chunk": 0}, "DPParams.chunk"),
    ],
)
def test_bad_params(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """DPParams validates each field."""
    with pytest.raises(ValueError, match=fragment):
        dp.DPParams(**kwargs)
