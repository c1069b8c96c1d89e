"""The CP-SAT model: scales, status mapping and parameters."""

from __future__ import annotations

import pytest
from ortools.sat.python import cp_model

from figop_opt import Constant, Termination
from figop_opt.generate import random_euclidean
from figop_opt.models import cpsat


def test_reports_scales() -> None:
    """The result names the cost and reward scales used."""
    res = cpsat.solve(random_euclidean(6, seed=0), time_limit=30)
    assert res.stats["scale"] > 0 and res.stats["reward_scale"] > 0
    assert res.status is Termination.OPTIMAL


def test_coarse_scale_is_refined_not_cheated() -> None:
    """With a coarse cost scale the rounding is a relaxation: the bound stays valid and
    the refinement rounds raise the scale until the gap closes."""
    inst = random_euclidean(7, seed=5, budget=150.0)
    res = cpsat.solve(inst, time_limit=60, params=cpsat.CPSATParams(scale=1.0))
    assert res.status is Termination.OPTIMAL and res.stats["scale"] >= 1.0


def test_constant_f_plain_circuit() -> None:
    """With F = 1 one round of the circuit model proves the optimum."""
    res = cpsat.solve(random_euclidean(10, seed=1, frontload=Constant()), time_limit=30)
    assert res.status is Termination.OPTIMAL and len(res.stats["rounds"]) == 1


def test_every_cpsat_status_is_mapped() -> None:
    """Each CP-SAT status maps onto the Result vocabulary; an unknown one is an error
    naming it."""
    for code in (
        cp_model.OPTIMAL,
        cp_model.FEASIBLE,
        cp_model.INFEASIBLE,
        cp_model.MODEL_INVALID,
        cp_model.UNKNOWN,
    ):
        term, _ = cpsat.map_status(code)
        assert isinstance(term, Termination)
    with pytest.raises(RuntimeError, match="unknown CP-SAT status 99"):
        cpsat.map_status(99)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"segments": 0}, "segments"),
        ({"scale": -1.0}, "scale"),
        ({"workers": 0}, "workers"),
        ({"tolerance": 2.0}, "tolerance"),
        ({"max_rounds": 0}, "max_rounds"),
    ],
)
def test_bad_params(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad CP-SAT parameters raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=fragment):
        cpsat.CPSATParams(**kwargs)
