"""The CP-SAT model: scales, status mapping and parameters."""

from __future__ import annotations

import pytest
from helpers import random_instance
from ortools.sat.python import cp_model

from figop_opt import Constant, Termination
from figop_opt.generate import random_euclidean
from figop_opt.models import _cpsat_model, cpsat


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


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_optimal_path_is_feasible_in_the_model(mode: str) -> None:
    """The integer model is a relaxation: forced onto the DP's optimal path it stays
    feasible and values that path at least at its true objective."""

    from figop_opt.models import dp
    from figop_opt.models._common import build_graph
    from figop_opt.models.pwl import overestimator

    for family in ("logistic", "exponential", "constant"):
        for seed in range(3):
            inst = random_instance(8, mode, family, 104729 * 8 + seed)
            ref = dp.solve(inst)
            if ref.path is None:
                continue
            graph = build_graph(inst)
            f = inst.frontload
            pwl = None if f.is_constant else overestimator(f, 0.0, inst.budget * 1.000001, 16)
            scale, reward_scale = cpsat._scales(inst, cpsat.CPSATParams())
            built = _cpsat_model.build(graph, pwl, scale, reward_scale, [])
            for arc in graph.hops(ref.path):
                built.model.add(built.arcs[arc] == 1)
            solver = cp_model.CpSolver()
            solver.parameters.max_time_in_seconds = 20
            code = solver.solve(built.model)
            assert code in (cp_model.OPTIMAL, cp_model.FEASIBLE)
            assert solver.objective_value / reward_scale >= ref.objective * (1 - 1e-12)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("end", ["free", "fixed", "closed"])
def test_conflicting_pairs_are_never_visited_together(seed: int, end: str) -> None:
    """No feasible path (all enumerated) visits both nodes of a conflicting pair, and
    tight budgets do produce pairs."""
    import itertools

    from figop_opt.evaluate import evaluate
    from figop_opt.generate import random_euclidean
    from figop_opt.models._common import build_graph, conflicting_pairs

    inst = random_euclidean(7, seed=seed, budget=90.0, end_mode=end)  # type: ignore[arg-type]
    pairs = conflicting_pairs(build_graph(inst))
    others = [v for v in range(inst.n) if v != inst.root and v != inst.end]
    for k in range(1, len(others) + 1):
        for order in itertools.permutations(others, k):
            path = [inst.root, *order]
            if inst.end_mode == "fixed":
                path.append(inst.end)  # type: ignore[arg-type]
            elif inst.end_mode == "closed":
                path.append(inst.root)
            if evaluate(inst, path).feasible:
                visited = set(order)
                assert not any(i in visited and j in visited for i, j in pairs)
    if seed == 0 and end == "free":
        tight = random_euclidean(12, seed=seed, budget=60.0)
        assert conflicting_pairs(build_graph(tight))


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
@pytest.mark.parametrize("family", ["constant", "logistic"])
@pytest.mark.parametrize("prune", [True, False])
def test_pruned_model_matches_dp(mode: str, family: str, prune: bool) -> None:
    """With and without the arc elimination (on by default for a constant F), CP-SAT
    proves the DP's optimum, its bound at least the optimum, on every cost kind (zero-cost
    edges included).  With it, the stats give the arcs kept and the threshold's floor."""

    from figop_opt import evaluate
    from figop_opt.models import dp

    for seed in range(6):
        inst = random_instance(7, mode, family, 6007 + seed)
        ref = dp.solve(inst)
        res = cpsat.solve(inst, time_limit=60, params=cpsat.CPSATParams(prune=prune))
        if ref.path is None:
            assert res.path is None and res.status is Termination.INFEASIBLE
            continue
        assert ref.objective is not None and res.objective is not None
        assert res.path is not None and evaluate(inst, res.path).feasible
        assert res.status is Termination.OPTIMAL
        assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-12)
        assert res.objective >= ref.objective * (1 - 1e-4)
        assert ("arcs_kept" in res.stats) is prune
        if prune:
            assert res.stats["arcs_kept"] <= res.stats["arcs"]


def test_pruning_alone_can_prove_the_incumbent() -> None:
    """When no path can beat the first incumbent by the grain, the elimination proves it
    and CP-SAT is not run (no rounds)."""
    proved = []
    for seed in range(20):
        inst = random_euclidean(8, seed=seed, budget=60.0, frontload=Constant())
        res = cpsat.solve(inst, time_limit=30)
        assert res.status is Termination.OPTIMAL
        if not res.stats["rounds"]:
            proved.append(seed)
    assert proved


def test_prune_must_be_a_bool() -> None:
    """``prune`` is None or a bool; anything else is a TypeError naming it."""
    with pytest.raises(TypeError, match="prune"):
        cpsat.CPSATParams(prune="yes")  # type: ignore[arg-type]
