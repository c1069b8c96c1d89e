"""The Pyomo + HiGHS MILP: exact within its certified tolerance, valid bounds, options."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from helpers import random_instance

from figop_opt import Constant, Logistic, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import _highs, _milp_model, dp, milp
from figop_opt.models.pwl import overestimator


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
    ("kwargs", "error", "fragment"),
    [
        ({"segments": 0}, ValueError, "segments"),
        ({"formulation": "sos2"}, ValueError, "formulation"),
        ({"tolerance": -1.0}, ValueError, "tolerance"),
        ({"max_rounds": 0}, ValueError, "max_rounds"),
        ({"threads": 0}, ValueError, "threads"),
        ({"prefixes": -1}, ValueError, "prefixes"),
        ({"prefixes": 2.5}, TypeError, "prefixes"),
        ({"cut_rounds": -1}, ValueError, "cut_rounds"),
        ({"solver_options": [1]}, TypeError, "solver_options"),
    ],
)
def test_bad_params(kwargs, error, fragment) -> None:  # type: ignore[no-untyped-def]
    """A bad value is a ValueError, a bad type a TypeError, each naming the parameter."""
    with pytest.raises(error, match=fragment):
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


@pytest.mark.parametrize("most", [0, 1, 7, 1000])
@pytest.mark.parametrize("formulation", ["mtz", "flow"])
@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_optimal_path_is_feasible_in_the_model(formulation: str, mode: str, most: int) -> None:
    """The relaxation is a relaxation: the DP's optimal path, with its arrival costs and
    true rewards, satisfies every constraint and bound of the model, so the model's
    optimum (and its bound) can never fall below the true optimum."""
    import pyomo.environ as pyo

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
            pre = None
            if most and pwl is not None:
                pre = milp.enumerate_prefixes(graph, most, milp.flat_horizon(f, inst.budget))
            model = milp.build_model(graph, pwl, formulation, prefixes=pre)  # type: ignore[arg-type]
            if most == 1000:  # with the root LP's connectivity cuts too
                _highs.root_cuts(model, graph, 10, float("inf"))
            assert _milp_model.set_path_values(model, graph, pwl, ref.path)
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


def _all_prefixes(graph, horizon: float) -> set[tuple[int, ...]]:  # type: ignore[no-untyped-def]
    """Brute force: every elementary prefix whose arrivals are all within ``horizon``
    and within each node's latest arrival."""
    inst = graph.instance
    optional = set(graph.nodes)
    found = set()
    stack: list[tuple[tuple[int, ...], int, float]] = [((), inst.root, 0.0)]
    while stack:
        ns, v, t = stack.pop()
        found.add(ns)
        for i, j in graph.arcs:
            if i == v and j in optional and j not in ns:
                tj = t + graph.cost[i, j]
                if tj <= horizon and tj <= graph.ub[j]:
                    stack.append(((*ns, j), j, tj))
    return found


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
@pytest.mark.parametrize("most", [1, 5, 40, 10**6])
def test_prefixes_are_complete_up_to_their_horizon(mode: str, most: int) -> None:
    """At most ``most`` prefixes, and every prefix arriving by the returned horizon is
    among them (the relaxation's validity rests on it); arrivals are the path's."""
    from figop_opt.models._common import build_graph

    for seed in range(3):
        inst = random_euclidean(9, seed=seed, budget=150.0, end_mode=mode)
        graph = build_graph(inst)
        cap = milp.flat_horizon(inst.frontload, inst.budget)
        pre = milp.enumerate_prefixes(graph, most, cap)
        assert 1 <= len(pre.nodes) <= most and pre.nodes[0] == ()
        assert pre.horizon <= cap
        assert set(pre.nodes) == _all_prefixes(graph, pre.horizon)
        assert len(set(pre.nodes)) == len(pre.nodes)
        for ns, ts in zip(pre.nodes, pre.arrivals, strict=True):
            if ns:
                ev = evaluate(inst, [inst.root, *ns])
                assert list(ev.arrival[1:]) == pytest.approx(list(ts))
        if most == 10**6:
            assert pre.horizon == cap


def test_flat_horizon() -> None:
    """The horizon is where F has made 99 % of its drop on the budget."""
    f = Logistic(1, 50, 10)
    h = milp.flat_horizon(f, 150.0)
    lo, hi = f(150.0), f(0.0)
    assert f(h) == pytest.approx(hi - 0.99 * (hi - lo), rel=1e-9)
    assert 50.0 < h < 150.0


@pytest.mark.parametrize("most", [1, 3, 30])
@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_truncated_prefixes_keep_the_optimum(mode: str, most: int) -> None:
    """With few prefixes (a short horizon) the MILP still proves the DP's optimum with
    a valid bound, for every end mode and a non-constant F."""

    for family in ("logistic", "exponential"):
        inst = random_instance(7, mode, family, 31 * most + 7)
        ref = dp.solve(inst)
        res = milp.solve(inst, time_limit=60, params=milp.MILPParams(prefixes=most))
        if ref.path is None:
            assert res.path is None
            continue
        assert res.is_optimal and res.objective == pytest.approx(ref.objective, rel=1e-4)
        assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-12)
        assert res.stats["prefixes"] <= most


def test_prefix_warm_start_is_accepted() -> None:
    """The warm start sets the prefix weights: HiGHS accepts it (the incumbent's value
    is the first round's MILP objective at the least)."""
    inst = random_euclidean(12, seed=5, budget=150.0)
    res = milp.solve(inst, time_limit=30, params=milp.MILPParams(prefixes=50))
    assert res.stats["rounds"][0]["warm_start"] is True
    assert res.is_optimal


def test_prefixes_skipped_for_constant_f() -> None:
    """A constant F gains nothing from exact early rewards: no prefixes are built."""
    inst = random_euclidean(8, seed=2, budget=150.0, frontload=Constant())
    res = milp.solve(inst, time_limit=30)
    assert "prefixes" not in res.stats


def test_connectivity_cuts_cut_a_fractional_cycle() -> None:
    """A point with a cycle fed by too little flow from the root gets the cuts
    ``x(in(S)) >= y_u`` for the cycle's nodes; a path gets none."""
    from figop_opt.models._common import build_graph

    inst = random_euclidean(6, seed=0, budget=1000.0)
    graph = build_graph(inst)
    x = {a: 0.0 for a in graph.arcs}
    y = {v: 0.0 for v in graph.nodes}
    sink = graph.sink
    # 0 -> 1 -> sink with weight 1; the cycle 2 -> 3 -> 2 with weight 1 and no inflow.
    for a in [(0, 1), (1, sink), (2, 3), (3, 2)]:
        x[a] = 1.0
    y.update({1: 1.0, 2: 1.0, 3: 1.0})
    cuts = _milp_model.connectivity_cuts(graph, x, y)
    assert {u for _, u in cuts} == {2, 3}
    for entering, _ in cuts:
        # S: every node the root does not reach (2, 3 and the unused 4, 5).
        assert all(a[0] in (0, 1, sink) and a[1] not in (0, 1, sink) for a in entering)
        assert {a[1] for a in entering} >= {2, 3}
        assert sum(x[a] for a in entering) == 0.0
    y.update({2: 0.0, 3: 0.0})
    x.update({(2, 3): 0.0, (3, 2): 0.0})
    assert _milp_model.connectivity_cuts(graph, x, y) == []


def test_root_cuts_keep_the_optimum_and_report() -> None:
    """With and without the root cuts the MILP proves the DP's optimum; the cuts and
    the root LP value are reported, the LP value at least the optimum."""
    inst = random_euclidean(11, seed=4, budget=150.0)
    ref = dp.solve(inst)
    with_cuts = milp.solve(inst, time_limit=60)
    without = milp.solve(inst, time_limit=60, params=milp.MILPParams(cut_rounds=0))
    for res in (with_cuts, without):
        assert res.is_optimal and res.objective == pytest.approx(ref.objective, rel=1e-4)
    assert "root_cuts" not in without.stats
    assert with_cuts.stats["root_lp"] >= ref.objective * (1 - 1e-9)


def test_warm_start_misread_by_highs_is_solved_again() -> None:
    """HiGHS 1.16 maps this instance's warm start wrongly into its presolved space
    (its incumbent value 19.364 is not its solution's 19.191) and then stops there; the
    round is solved again without the start and proves the DP's optimum."""

    inst = random_instance(5, "fixed", "exponential", 104729 * 5 + 4)
    ref = dp.solve(inst)
    res = milp.solve(inst, time_limit=60)
    assert res.is_optimal and res.objective == pytest.approx(ref.objective, rel=1e-4)


def test_large_instance_gets_a_heuristic_start_and_a_bound() -> None:
    """Beyond the DP beam's 62 nodes FIG-GLS gives the start; stopped by time, the MILP
    still reports a valid bound (at worst every node at its earliest arrival)."""
    import math

    from figop_opt.models._incumbent import first_incumbent
    from figop_opt.stop import criterion

    inst = random_euclidean(70, seed=0, budget=250.0)
    path, value = first_incumbent(inst, None, 64, criterion(time_limit=20.0))
    assert path is not None and len(path) > 2 and value > 0
    # Started from that path the MILP keeps it whatever the time limit lets it do.
    res = milp.solve(inst, time_limit=3.0, initial=path)
    assert res.objective is not None and res.objective >= value * (1 - 1e-12)
    assert res.bound is not None and math.isfinite(res.bound) and res.bound >= res.objective


def test_building_stops_at_its_deadline_and_too_large_is_refused() -> None:
    """build_model raises BuildTimeout once past its deadline (checked at each
    constraint, before HiGHS sees anything); over MAX_NODES reachable nodes milp refuses
    the instance before any model work."""
    from figop_opt.models._common import build_graph

    inst = random_euclidean(12, seed=4, budget=150.0)
    with pytest.raises(milp.BuildTimeout):
        milp.build_model(build_graph(inst), None, "mtz", deadline=time.perf_counter() - 1.0)
    big = random_euclidean(milp.MAX_NODES + 30, seed=1, budget=150.0)
    with pytest.raises(milp.TooLargeError, match=r"instance\.n: milp models at most"):
        milp.solve(big, time_limit=30.0)


@pytest.mark.parametrize(("cost", "reward"), [(1e22, 1.0), (1e-9, 1.0), (1.0, 1e-20), (1.0, 1e12)])
def test_the_milp_proves_at_every_scale(cost: float, reward: float) -> None:
    """Costs or rewards far from 1 (HiGHS's tolerances are absolute) are solved in units
    where the budget and the largest reward are 1: the MILP proves the DP's optimum
    (it returned status 'error' on costs x 1e22)."""
    base = random_euclidean(10, seed=1)
    inst = base.replace(
        costs=np.asarray(base.costs) * cost, budget=base.budget * cost,
        rewards=np.asarray(base.rewards) * reward,
    )  # fmt: skip
    res = milp.solve(inst, time_limit=120)
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(dp.solve(inst).objective, rel=1e-6)
    assert res.bound >= res.objective * (1 - 1e-9)
