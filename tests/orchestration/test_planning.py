"""plan(): every solver by its registry name, warm-started by keys; the deprecated names."""

from __future__ import annotations

import pytest
from helpers import keyed_instance

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import (
    gls,
    path_keys,
)
from figop_opt.orchestration.planning import plan


@pytest.mark.parametrize("method", ["gls", "op", "exp", "greedy", "exact"])
def test_plan_every_method(method: str) -> None:
    """plan() runs every method and returns a feasible plan on the instance's F."""
    inst = random_euclidean(10, seed=6)
    res = plan(inst, method, time_limit=10)  # type: ignore[arg-type]
    assert evaluate(inst, res.path).feasible


def test_plan_exact_warm_start_by_keys() -> None:
    """plan(..., 'exact') maps a key warm start onto the exact solver's initial path."""
    inst = keyed_instance(9, 2, list(range(50, 59)))
    prev = gls.solve(inst)
    res = plan(inst, "exact", path_keys(inst, prev.path), time_limit=10)
    assert res.objective >= prev.objective - 1e-9


def test_plan_refuses_an_unknown_method() -> None:
    with pytest.raises(ValueError, match="method must be one of"):
        plan(random_euclidean(5, seed=0), "magic")  # type: ignore[arg-type]


def test_the_old_names_still_work_with_a_warning() -> None:
    """``"fig"`` is ``"gls"``, and ``figop_opt.heuristics.plan`` is
    ``figop_opt.orchestration.planning.plan``, each with a DeprecationWarning."""
    from figop_opt import heuristics

    inst = random_euclidean(8, seed=1)
    with pytest.warns(DeprecationWarning, match="'fig' is deprecated"):
        old = plan(inst, "fig")  # type: ignore[arg-type]
    assert old.path == plan(inst, "gls").path
    with pytest.warns(DeprecationWarning, match="import it from figop_opt.planning"):
        assert heuristics.plan is plan
