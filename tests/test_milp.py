"""The Pyomo + HiGHS MILP: exact within its certified tolerance, valid bounds, options."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from figop_opt import Constant, Logistic, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import dp, milp
from figop_opt.models.pwl import overestimator


def test_overestimator_is_above_f_and_exact_at_points() -> None:
    """Every segment's line lies above F on its segment and touches it at added points."""
    import numpy as np

    for f in (Logistic(1, 50, 10), Logistic(3, 20, 2)):
        est = overestimator(f, 0.0, 250.0, 12, points=[17.3, 49.0, 88.8])
        for k in range(est.segments):
            a = np.linspace(est.q[k], est.q[k + 1], 400)
            assert (est.alpha[k] + est.beta[k] * a >= f(a) - 1e-13).all()
        for p in (17.3, 49.0, 88.8):
            assert abs(float(est(p)) - f(p)) < 1e-10
    with pytest.raises(ValueError, match="segments"):
        overestimator(Logistic(), 0.0, 10.0, 0)


def test_warm_start_is_never_worse() -> None:
    """Given a feasible path and almost no time, the result is at least that path."""
    inst = random_euclidean(14, seed=3, budget=150.0)
    start = [0, *range(1, 4)]
    while not evaluate(inst, start).feasible:
        start.pop()
    base = evaluate(inst, start).objective
    res = milp.solve(inst, time_limit=0.5, initial=start, params=milp.MILPParams(beam=0))
    assert res.objective is not None and res.objective >= base


def test_time_limit_respected_and_bound_valid() -> None:
    """A short limit is kept within 10 % plus model building, with a valid bound."""
    inst = random_euclidean(20, seed=1, budget=250.0)
    ref = dp.solve(inst)
    t0 = time.perf_counter()
    res = milp.solve(inst, time_limit=2.0)
    wall = time.perf_counter() - t0
    assert wall <= 2.0 * 1.1 + res.stats["build_time"] + 1.0  # behaviour, generous slack
    assert res.path is not None and evaluate(inst, res.path).feasible
    if res.bound is not None:
        assert res.bound >= ref.objective * (1 - 1e-12)


def test_write_model(tmp_path: Path) -> None:
    """write_model exports the model as LP text for other solvers."""
    out = tmp_path / "model.lp"
    milp.solve(
        random_euclidean(5, seed=0), time_limit=30, params=milp.MILPParams(write_model=str(out))
    )
    text = out.read_text()
    assert text.lstrip().startswith("\\* Source Pyomo model") and "max" in text and "x(0_1)" in text


def test_constant_f_needs_no_pieces() -> None:
    """With F = 1 the model has no segment variables and one round proves it."""
    inst = random_euclidean(8, seed=2, budget=150.0, frontload=Constant())
    res = milp.solve(inst, time_limit=30)
    assert res.status is Termination.OPTIMAL and len(res.stats["rounds"]) == 1
    assert res.stats["rounds"][0]["segments"] is None


def test_flow_formulation_agrees() -> None:
    """The time-flow formulation proves the same optimum as the big-M one."""
    inst = random_euclidean(7, seed=4, budget=150.0, end_mode="fixed")
    a = milp.solve(inst, time_limit=60, params=milp.MILPParams(formulation="mtz"))
    b = milp.solve(inst, time_limit=60, params=milp.MILPParams(formulation="flow"))
    assert a.is_optimal and b.is_optimal
    assert a.objective == pytest.approx(b.objective, rel=1e-4)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"segments": 0}, "segments"),
        ({"formulation": "sos2"}, "formulation"),
        ({"tolerance": -1.0}, "tolerance"),
        ({"max_rounds": 0}, "max_rounds"),
        ({"threads": 0}, "threads"),
    ],
)
def test_bad_params(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad MILP parameters raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=fragment):
        milp.MILPParams(**kwargs)


def test_bad_time_limit() -> None:
    """A negative time limit is refused."""
    with pytest.raises(ValueError, match="time_limit"):
        milp.solve(random_euclidean(4, seed=0), time_limit=-1)


def test_every_pyomo_termination_is_mapped() -> None:
    """Each Pyomo termination condition maps onto the Result vocabulary; an unknown one
    is an error naming it."""
    from pyomo.contrib.solver.common.results import TerminationCondition

    for cond in TerminationCondition:
        assert isinstance(milp.map_termination(cond), Termination)
    with pytest.raises(RuntimeError, match="unknown Pyomo/HiGHS termination condition 'banana'"):
        milp.map_termination("banana")


@pytest.mark.parametrize("formulation", ["mtz", "flow"])
@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_optimal_path_is_feasible_in_the_model(formulation: str, mode: str) -> None:
    """The relaxation is a relaxation: the DP's optimal path, with its arrival costs and
    true rewards, satisfies every constraint and bound of the model, so the model's
    optimum (and its bound) can never fall below the true optimum."""
    import pyomo.environ as pyo
    from test_dp import random_instance

    from figop_opt.models._common import build_graph

    for family in ("logistic", "exponential", "constant"):
        for seed in range(4):
            inst = random_instance(8, mode, family, 104729 * 8 + seed)
            ref = dp.solve(inst)
            if ref.path is None:
                continue
            graph = build_graph(inst)
            f = inst.frontload
            pwl = None if f.is_constant else overestimator(f, 0.0, inst.budget * 1.000001, 16)
            model = milp.build_model(graph, pwl, formulation)  # type: ignore[arg-type]
            assert milp._set_path_values(model, graph, pwl, ref.path)
            for con in model.component_data_objects(pyo.Constraint, active=True):
                body = pyo.value(con.body)
                if con.lower is not None:
                    assert body >= pyo.value(con.lower) - 1e-6, con.name
                if con.upper is not None:
                    assert body <= pyo.value(con.upper) + 1e-6, con.name
            for var in model.component_data_objects(pyo.Var):
                if var.value is not None:
                    assert var.lb is None or var.value >= var.lb - 1e-6, var.name
                    assert var.ub is None or var.value <= var.ub + 1e-6, var.name
            assert pyo.value(model.obj) >= ref.objective * (1 - 1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_pair_cuts_keep_the_optimum(seed: int) -> None:
    """With the conflicting-pair cuts on, the MILP still proves the DP's optimum on
    tight-budget instances (where the cuts exist)."""
    inst = random_euclidean(9, seed=seed, budget=70.0)
    ref = dp.solve(inst)
    res = milp.solve(inst, time_limit=60, params=milp.MILPParams(pair_cuts=True))
    assert res.is_optimal and res.objective == pytest.approx(ref.objective, rel=1e-4)
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-9)
