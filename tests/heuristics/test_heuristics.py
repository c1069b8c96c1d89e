"""Every heuristic (FIG-GLS, OP, EXP, greedy) returns a feasible path on any valid
instance, meets degenerate and unreachable cases, and refuses bad input."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import FAMILIES, instances
from hypothesis import HealthCheck, given, settings

from figop_opt import Instance, Logistic, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import (
    exp,
    gls,
    greedy,
    op,
)

HEURISTICS = {"gls": gls, "op": op, "exp": exp, "greedy": greedy}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(min_n=1, max_n=9))
def test_heuristics_feasible_on_arbitrary_instances(instance: Instance) -> None:
    """Any valid instance (one node, a budget too small to move, all rewards zero,
    duplicate points, zero-cost edges, asymmetric costs, every end mode): every heuristic
    returns a feasible path scored by the evaluator, or proves a fixed end unreachable."""
    for name, module in HEURISTICS.items():
        res = module.solve(instance, seed=1)
        if res.path is None:
            assert res.status is Termination.INFEASIBLE, name
            assert instance.shortest_paths[instance.root, instance.end] > instance.budget
            continue
        ev = evaluate(instance, res.path)
        assert ev.feasible, (name, ev.reasons)
        assert res.objective == pytest.approx(ev.objective, rel=1e-12, abs=1e-12)


def test_degenerate_instances() -> None:
    """One node; a budget too small to move; all rewards zero: the empty path."""
    one = Instance(np.zeros((1, 1)), [5.0], 10.0)
    assert gls.solve(one).path == (0,)
    inst = random_euclidean(8, seed=1, budget=0.5)
    assert gls.solve(inst).path == (0,)
    assert greedy.solve(inst).path == (0,)
    zero = random_euclidean(8, seed=1).replace(rewards=np.zeros(8))
    assert gls.solve(zero).objective == 0.0


def test_non_metric_fixed_end_reached_through_other_nodes() -> None:
    """When the direct arc to the fixed end is over budget but a path through another
    node is not, the heuristics find a feasible path instead of giving up."""
    costs = np.array([[0, 1, 100.0], [1, 0, 1], [100, 1, 0]])
    inst = Instance(costs, [0, 1, 1], 5.0, root=0, end=2)
    for module in (gls, greedy):
        res = module.solve(inst)
        assert res.path == (0, 1, 2)


def test_unreachable_fixed_end_is_infeasible() -> None:
    """A fixed end beyond every path's reach: no path, status infeasible."""
    costs = np.array([[0, 50, 100.0], [50, 0, 50], [100, 50, 0]])
    inst = Instance(costs, [0, 1, 1], 20.0, root=0, end=2)
    for module in (gls, greedy):
        res = module.solve(inst)
        assert res.path is None
        assert res.status is Termination.INFEASIBLE


def test_all_families_supported() -> None:
    """Every frontload family of the package runs through the kernels."""
    for f in FAMILIES.values():
        inst = random_euclidean(10, seed=0, frontload=f)
        assert evaluate(inst, gls.solve(inst).path).feasible


def test_bad_instance() -> None:
    """A non-instance, greedy's parameters, a frontload the kernels do not know."""
    with pytest.raises(TypeError, match="instance must be an Instance"):
        gls.solve("x")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="greedy has no parameters"):
        greedy.solve(random_euclidean(5, seed=0), params={"x": 1})

    class Odd(Logistic):
        pass

    inst = random_euclidean(5, seed=0).replace(frontload=Odd())
    assert gls.solve(inst).path is not None  # a Logistic subclass is still a Logistic
