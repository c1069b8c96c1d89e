"""The evaluator: hand-checked values, every infeasibility reason, and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import instance_and_path
from hypothesis import given, settings
from numpy.testing import assert_allclose

from figop_opt import BUDGET_RTOL, Constant, Exponential, Instance, Logistic, evaluate

COSTS = [[0, 10, 20, 30], [10, 0, 15, 25], [20, 15, 0, 12], [30, 25, 12, 0]]
REWARDS = [5, 4, 6, 8]


def inst(**kw) -> Instance:  # type: ignore[no-untyped-def]
    args = {"costs": COSTS, "rewards": REWARDS, "budget": 50.0, "frontload": Logistic(1, 50, 10)}
    args.update(kw)
    return Instance(**args)


def test_objective_by_hand() -> None:
    """0 -> 1 -> 2: arrivals 10 and 25, objective 4 F(10) + 6 F(25); the root earns nothing."""
    ev = evaluate(inst(), [0, 1, 2])
    f = Logistic(1, 50, 10)
    assert ev.feasible and ev.reasons == ()
    assert_allclose(ev.arrival, [0, 10, 25])
    assert ev.total_cost == 25
    assert ev.objective == pytest.approx(4 * f(10.0) + 6 * f(25.0), rel=1e-15)


def test_root_only_path() -> None:
    """[root] is feasible with objective 0 and cost 0 for a free end and a closed tour."""
    for end in (None, 0):
        ev = evaluate(inst(end=end), [0])
        assert ev.feasible and ev.objective == 0 and ev.total_cost == 0


def test_closed_tour_counts_return_cost_not_root_reward() -> None:
    """A closed tour pays the return edge and never collects the root's reward."""
    ev = evaluate(inst(end=0, frontload=Constant(), budget=100), [0, 1, 2, 0])
    assert ev.feasible
    assert ev.total_cost == 10 + 15 + 20
    assert ev.objective == 4 + 6


def test_fixed_end_collects_end_reward() -> None:
    """A fixed-end path ends at the end node and collects its reward at its arrival."""
    ev = evaluate(inst(end=3, frontload=Constant()), [0, 2, 3])
    assert ev.feasible and ev.objective == 6 + 8 and ev.total_cost == 32


@pytest.mark.parametrize(
    ("kw", "path", "fragment"),
    [
        ({}, [], "path is empty"),
        ({}, [1, 2], "path starts at node 1, not at the root 0"),
        ({}, [0, 1, 1], "node 1 is visited twice (positions 1 and 2)"),
        ({}, [0, 1, 0], "node 0 is visited twice"),
        ({}, [0, 3, 2, 1], "total cost 57.0 exceeds the budget 50.0"),
        ({}, [0, 4], "path[1] = 4 is not a node index in [0, 3]"),
        ({}, [0, -1], "path[1] = -1 is not a node index in [0, 3]"),
        ({"end": 3}, [0, 1], "path ends at node 1, not at the fixed end 3"),
        ({"end": 3}, [0], "path ends at node 0, not at the fixed end 3"),
        ({"end": 0}, [0, 1, 2], "closed tour ends at node 2, not back at the root 0"),
        ({"end": 0}, [0, 1, 0, 1, 0], "node 0 is visited twice (positions 0 and 2)"),
    ],
)
def test_infeasibility_reasons(kw, path, fragment) -> None:  # type: ignore[no-untyped-def]
    """Every rule broken is reported in words naming the node, position or cost."""
    ev = evaluate(inst(**kw), path)
    assert not ev.feasible
    assert any(fragment in r for r in ev.reasons), ev.reasons


def test_out_of_range_index_gives_nan_objective() -> None:
    """An index out of range cannot be scored: NaN objective and cost."""
    ev = evaluate(inst(), [0, 9])
    assert math.isnan(ev.objective) and math.isnan(ev.total_cost)


@pytest.mark.parametrize("bad", [[0, 1.0], [0, "1"], "012", None, [0, True]])
def test_non_integer_path_is_type_error(bad) -> None:  # type: ignore[no-untyped-def]
    """A path that is not a sequence of ints raises TypeError naming the position."""
    with pytest.raises(TypeError, match="path"):
        evaluate(inst(), bad)


def test_numpy_path_is_accepted() -> None:
    """A numpy integer array is a path like a list."""
    assert evaluate(inst(), np.array([0, 1, 2])).objective == evaluate(inst(), [0, 1, 2]).objective


def test_budget_tolerance_is_relative_1e9() -> None:
    """A path over budget by less than BUDGET_RTOL relative is feasible, by more is not."""
    assert BUDGET_RTOL == 1e-9
    costs = [[0, 1.0], [1.0, 0]]
    ok = Instance(costs, [0, 1], budget=1.0 / (1 + 0.5e-9))
    over = Instance(costs, [0, 1], budget=1.0 / (1 + 2e-9))
    assert evaluate(ok, [0, 1]).feasible
    assert not evaluate(over, [0, 1]).feasible


def test_arrival_is_read_only() -> None:
    """The evaluation's arrays cannot be changed by the caller."""
    ev = evaluate(inst(), [0, 1])
    with pytest.raises(ValueError, match="read-only"):
        ev.arrival[0] = 1


@settings(max_examples=300, deadline=None)
@given(instance_and_path())
def test_objective_never_exceeds_total_reward_times_max_f(data) -> None:  # type: ignore[no-untyped-def]
    """objective <= sum(rewards) * max F on [0, cost], for any path."""
    instance, path = data
    ev = evaluate(instance, path)
    f_max = instance.frontload.value_range(0.0, max(ev.total_cost, 0.0))[1]
    assert ev.objective <= instance.rewards.sum() * f_max * (1 + 1e-12) + 1e-12


@settings(max_examples=300, deadline=None)
@given(instance_and_path())
def test_arrival_costs_nondecreasing(data) -> None:  # type: ignore[no-untyped-def]
    """Arrival costs never decrease along a path, start at 0 and end at the total cost."""
    instance, path = data
    ev = evaluate(instance, path)
    assert ev.arrival[0] == 0
    assert (np.diff(ev.arrival) >= 0).all()
    assert ev.arrival[-1] == ev.total_cost


@settings(max_examples=200, deadline=None)
@given(instance_and_path())
def test_objective_is_what_f_makes_it(data) -> None:  # type: ignore[no-untyped-def]
    """The objective is sum r_i F(a_i); with Constant F it is order-blind (the sum of the
    rewards visited), with a strictly decreasing F it changes with the order as F says."""
    instance, path = data
    ev = evaluate(instance, path)
    nodes = path[1:]
    expected = sum(
        instance.rewards[v] * instance.frontload(float(a))
        for v, a in zip(nodes, ev.arrival[1:], strict=True)
    )
    assert ev.objective == pytest.approx(expected, rel=1e-12, abs=1e-12)
    const = instance.replace(frontload=Constant())
    assert evaluate(const, path).objective == pytest.approx(
        sum(instance.rewards[v] for v in nodes), rel=1e-12, abs=1e-12
    )


def test_order_matters_exactly_as_f_dictates() -> None:
    """Swapping two nodes changes the objective by what F at the new arrivals says;
    with Constant F the objective is the same."""
    costs = [[0, 10, 10], [10, 0, 10], [10, 10, 0]]
    rewards = [0, 1, 9]
    for f in (Logistic(1, 15, 3), Exponential(0.5, 10)):
        a = evaluate(Instance(costs, rewards, 100, frontload=f), [0, 1, 2]).objective
        b = evaluate(Instance(costs, rewards, 100, frontload=f), [0, 2, 1]).objective
        assert a == pytest.approx(1 * f(10.0) + 9 * f(20.0))
        assert b == pytest.approx(9 * f(10.0) + 1 * f(20.0))
        assert b > a  # front-loading the high reward pays under a decreasing F
    c = Instance(costs, rewards, 100, frontload=Constant())
    assert evaluate(c, [0, 1, 2]).objective == evaluate(c, [0, 2, 1]).objective == 10


@pytest.mark.parametrize("path", [{0, 1}, frozenset({0, 1}), {0: 1}])
def test_unordered_paths_are_refused(path: object) -> None:
    inst = Instance(costs=[[0, 1], [1, 0]], rewards=[0, 1], budget=5)
    with pytest.raises(TypeError, match="path must be an ordered sequence"):
        evaluate(inst, path)  # type: ignore[arg-type]
