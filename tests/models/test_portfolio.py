"""The exact portfolio: its measured choice, its fallback and its bad input."""

from __future__ import annotations

import math
from typing import Any

import pytest

from figop_opt import Constant, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import cpsat, dp, lp_bound, portfolio, solve_exact


def test_choice_follows_the_measurements() -> None:
    """Frontloaded F: the label search, then the DP; classic OP: the capped label search,
    CP-SAT briefly, the label search, CP-SAT again; beyond the labels' 64 nodes: the
    branch-and-cut, then CP-SAT."""
    assert portfolio.choose(random_euclidean(20, seed=0)) == ["dssr", "dp"]
    big_op = random_euclidean(40, seed=0, budget=300.0, frontload=Constant())
    assert portfolio.choose(big_op) == ["dssr", "cpsat", "dssr", "cpsat"]
    assert portfolio.shares(portfolio.CLASSIC) == pytest.approx([0.2, 0.1, 1 / 3, 1.0])
    assert portfolio.shares(["dssr", "dp"], first_share=0.2) == [0.2, 1.0]
    assert portfolio.shares(["bnc", "cpsat"]) == [portfolio.PortfolioParams().bnc_share, 1.0]
    assert portfolio.shares(["dssr", "cpsat"]) == [portfolio.PortfolioParams().stage_share, 1.0]
    with pytest.raises(ValueError, match="bnc_share"):
        portfolio.PortfolioParams(bnc_share=0.0)
    assert portfolio.choose(random_euclidean(70, seed=0, budget=300.0, frontload=Constant())) == [
        "bnc",
        "cpsat",
    ]


@pytest.mark.parametrize("mode", ["free", "fixed", "closed"])
def test_auto_matches_dp(mode: str) -> None:
    """auto proves the DP's optimum, with a feasible path and a valid bound."""
    inst = random_euclidean(12, seed=2, budget=180.0, end_mode=mode)  # type: ignore[arg-type]
    ref = dp.solve(inst)
    res = solve_exact(inst, 30)
    assert res.status is Termination.OPTIMAL and res.path is not None
    assert evaluate(inst, res.path).feasible
    assert res.objective == pytest.approx(ref.objective, rel=1e-9)
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-12)


def test_fallback_runs_the_second_method() -> None:
    """When the first method stops on time, the second runs warm-started, and the bound
    is the smaller of the two."""
    inst = random_euclidean(24, seed=2, budget=250.0)
    res = solve_exact(inst, 2.0, first_share=0.05)
    runs = res.stats["runs"]
    assert runs[0]["method"] == "dssr"
    if runs[0]["status"] != "optimal":
        assert len(runs) == 2 and runs[1]["method"] == "dp"
        bounds = [r["bound"] for r in runs if r["bound"] is not None]
        assert res.bound == pytest.approx(min(bounds))


def test_classic_stages() -> None:
    """Classic OP: a tight budget is proved by the capped first stage alone; a long one
    runs on past it (the first stage stops on its label limit), and every stage's
    bound stays at or above the optimum."""
    tight = random_euclidean(40, seed=1, budget=60.0, frontload=Constant())
    res = solve_exact(tight, 30)
    assert res.status is Termination.OPTIMAL
    assert [r["method"] for r in res.stats["runs"]] == ["dssr"]
    long = random_euclidean(40, seed=1, budget=400.0, frontload=Constant())
    res = solve_exact(long, 30)
    runs = res.stats["runs"]
    assert res.status is Termination.OPTIMAL and res.objective is not None
    assert runs[0]["method"] == "dssr" and runs[0]["status"] == "iteration_limit"
    assert len(runs) >= 2 and runs[1]["method"] == "cpsat"
    assert all(r["bound"] is None or r["bound"] >= res.objective * (1 - 1e-9) for r in runs)


@pytest.mark.parametrize(("label_gap", "skipped"), [(0.0, ["cpsat", "dssr"]), (math.inf, [])])
def test_classic_skips_the_label_stages_after_a_far_probe(  # type: ignore[no-untyped-def]
    monkeypatch, label_gap, skipped
) -> None:
    """A first stage that stops above LABEL_GAP hands all the time left to CP-SAT (the
    last stage, and the only one after it); within it, the stages run in order.  Either
    way the optimum is proved."""
    monkeypatch.setattr(portfolio, "LABEL_GAP", label_gap)
    long = random_euclidean(40, seed=1, budget=400.0, frontload=Constant())
    res = solve_exact(long, 30)
    runs = res.stats["runs"]
    assert res.status is Termination.OPTIMAL
    assert res.stats["skipped"] == skipped
    assert runs[0]["method"] == "dssr" and runs[0]["status"] == "iteration_limit"
    assert runs[0]["bound"] > res.objective
    if skipped:
        assert [r["method"] for r in runs] == ["dssr", "cpsat"]
    else:  # CP-SAT's short stage may or may not prove it on a slow machine
        assert [r["method"] for r in runs] == list(portfolio.CLASSIC)[: len(runs)]


def test_infeasible_instance() -> None:
    """A fixed end out of reach is INFEASIBLE with no path."""
    res = solve_exact(random_euclidean(6, seed=0, budget=0.1, end_mode="fixed"), 10)
    assert res.status is Termination.INFEASIBLE and res.path is None


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"method": "magic"}, "method must be"),
        ({"first_share": 0.0}, "first_share"),
        ({"time_limit": -2}, "time_limit"),
    ],
)
def test_bad_arguments(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad arguments raise ValueError naming the parameter."""
    args = {"time_limit": 5.0, **kwargs}
    with pytest.raises(ValueError, match=fragment):
        solve_exact(random_euclidean(5, seed=0), **args)


def test_common_signature_rejects_unknown_params() -> None:
    """portfolio.solve takes params method and first_share only."""
    with pytest.raises(ValueError, match=r"unknown PortfolioParams field.* speed"):
        portfolio.solve(random_euclidean(5, seed=0), params={"speed": 3})


def test_large_classic_op_beyond_the_dp() -> None:
    """More reachable nodes than the DP holds: the DP refuses with a clear error, its
    beam search steps aside, and CP-SAT, the MILP and the portfolio still answer."""
    from figop_opt.models import cpsat, milp

    inst = random_euclidean(70, seed=0, budget=150.0, frontload=Constant())
    with pytest.raises(ValueError, match="at most 62 reachable nodes"):
        dp.solve(inst)
    assert dp.beam_search(inst) is None
    for solve in (cpsat.solve, milp.solve, portfolio.solve):
        res = solve(inst, time_limit=3.0)
        assert res.path is not None and evaluate(inst, res.path).feasible


def test_an_instance_no_model_holds_gets_fig_gls_and_the_bounds(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Over cpsat.MAX_NODES reachable nodes the portfolio models nothing but the bounds
    (the all-pairs closure never runs): FIG-GLS's path, the root LP's bound (a
    constant F) or the staircase's (a frontloaded F) below the reach bound, status
    TIME_LIMIT; CP-SAT alone refuses the instance, naming its size."""
    import figop_opt.instance
    from figop_opt.models import cpsat
    from figop_opt.models._common import reach_bound
    from figop_opt.stop import MaxIterations

    closure = figop_opt.instance.shortest_path_matrix

    def forbidden(costs: Any) -> Any:
        # On the instance: the staircase's levels, of fewer nodes, may have theirs.
        if len(costs) > lp_bound.CLOSURE_MAX_NODES:
            raise AssertionError("the all-pairs closure ran")
        return closure(costs)

    monkeypatch.setattr(figop_opt.instance, "shortest_path_matrix", forbidden)
    inst = random_euclidean(cpsat.MAX_NODES + 60, seed=2, budget=150.0, frontload=Constant())
    res = portfolio.solve(inst, stop=MaxIterations(3))
    assert res.solver == "exact[gls+lp]" and res.status is Termination.TIME_LIMIT
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.objective <= res.bound < reach_bound(inst)
    assert [r["method"] for r in res.stats["runs"]] == ["gls", "lp"]
    figop = random_euclidean(cpsat.MAX_NODES + 60, seed=2, budget=150.0)  # the paper's F
    res = portfolio.solve(figop, stop=MaxIterations(3))
    assert res.solver == "exact[gls+bnc]" and res.path is not None
    assert res.objective <= res.bound < reach_bound(figop)
    with pytest.raises(cpsat.TooLargeError, match=r"instance\.n: cpsat models at most"):
        cpsat.solve(inst, time_limit=30.0)


def test_past_the_branch_and_cuts_size_the_bound_stage_is_the_priced_lp(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Past LP_MAX_NODES (here lowered to 300; up to PRICED_MAX_NODES) a frontloaded F
    too gets the root LP, on a priced sparse arc set: a bound below the knapsack's."""
    from figop_opt.models import cpsat
    from figop_opt.stop import MaxIterations

    monkeypatch.setattr(lp_bound, "LP_MAX_NODES", 300)
    inst = random_euclidean(cpsat.MAX_NODES + 60, seed=2, budget=150.0)  # the paper's F
    res = portfolio.solve(inst, stop=MaxIterations(6))
    assert res.solver == "exact[gls+lp]" and res.path is not None
    assert evaluate(inst, res.path).feasible
    assert res.objective <= res.bound < lp_bound.knapsack_bound(inst)


def test_past_cpsat_the_bound_stage_starts_from_fig_gls_with_the_time_left(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Past CP-SAT's size FIG-GLS runs first, on at most 1 - bound_share of the
    criterion, and the bound stage then gets the whole criterion that is left, starting
    from FIG-GLS's path (the branch-and-cut prunes against it): a limit is not left
    unused once FIG-GLS's default run has converged."""
    from figop_opt.models import cpsat
    from figop_opt.stop import MaxIterations

    seen: dict[str, Any] = {}
    real = portfolio.METHODS["bnc"]

    def spy(instance: Any, **kwargs: Any) -> Any:
        seen.update(kwargs)
        return real(instance, **kwargs)

    monkeypatch.setitem(portfolio.METHODS, "bnc", spy)
    inst = random_euclidean(cpsat.MAX_NODES + 60, seed=3, budget=150.0)
    res = portfolio.solve(inst, stop=MaxIterations(4))
    runs = res.stats["runs"]
    assert [r["method"] for r in runs] == ["gls", "bnc"]
    start = evaluate(inst, seen["initial"])
    assert start.feasible and start.objective == pytest.approx(runs[0]["objective"])
    # FIG-GLS's share of 4 iterations is 3; the stage's criterion still has all 4.
    assert seen["stop"].criteria[0].limit == 4
    # The answer is the better path of the two, with the stage's bound.
    assert res.objective == pytest.approx(max(r["objective"] for r in runs))
    assert res.objective <= res.bound == pytest.approx(runs[1]["bound"])


def test_past_the_dense_lp_the_bound_stage_has_half_the_time_at_least(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Past ``LP_MAX_NODES`` reachable nodes (the priced root LP) FIG-GLS runs first on
    at most ``1 - priced_share`` of the criterion; up to it, on ``1 - bound_share``;
    the larger of the two shares holds when both are given."""
    from figop_opt.stop import MaxIterations

    class SeenError(Exception):
        pass

    def spy(instance: Any, **kwargs: Any) -> Any:
        raise SeenError(kwargs["stop"])

    monkeypatch.setattr(portfolio.gls, "solve", spy)
    large = random_euclidean(lp_bound.LP_MAX_NODES + 20, seed=3, budget=150.0)
    small = random_euclidean(cpsat.MAX_NODES + 20, seed=3, budget=150.0)
    for inst, params, left in (
        (large, {}, 4), (large, {"priced_share": 0.25}, 6), (large, {"bound_share": 0.75}, 2),
        (small, {}, 6),
    ):  # fmt: skip
        with pytest.raises(SeenError) as got:
            portfolio.solve(inst, stop=MaxIterations(8), params=params)
        assert got.value.args[0].criteria[0].limit == left, params


def test_fig_gls_runs_beside_the_models_past_the_label_search() -> None:
    """Past 64 reachable nodes, under a time limit and a budget of two threads, FIG-GLS
    runs beside the stages; the answer is the best of all, and the helper's thread is
    gone when the call returns.  The figures do not depend on the machine: only that the
    helper ran and that nothing beat the answer."""
    import threading

    from figop_opt.heuristics import gls
    from figop_opt.threads import thread_budget

    gls.warm_up()
    inst = random_euclidean(80, seed=3, budget=150.0, frontload=Constant())
    with thread_budget(2):
        res = portfolio.solve(inst, time_limit=3.0)
    methods = [r["method"] for r in res.stats["runs"]]
    assert methods[0] == "bnc" and methods[-1] == "gls"
    assert res.objective >= max(r["objective"] or -math.inf for r in res.stats["runs"])
    assert evaluate(inst, res.path).objective == pytest.approx(res.objective)
    assert res.bound is not None and res.bound >= res.objective
    assert not [t for t in threading.enumerate() if t.name == "figop-exact-gls"]


@pytest.mark.parametrize("frontload", [Constant(), None])
def test_past_cpsat_fig_gls_goes_on_beside_the_bound_stage(frontload: Any) -> None:
    """Past CP-SAT's size, under a time limit and a budget of two threads, FIG-GLS's
    default run comes first and then goes on from its best path beside the bound stage
    (the root LP for a constant F, the staircase's branch-and-cut, fed the helper's
    paths, for a frontloaded one): the answer is the best path of the three runs, with
    the bound stage's bound, and the helper's thread is gone when the call returns."""
    import threading

    from figop_opt.heuristics import gls
    from figop_opt.models import cpsat
    from figop_opt.threads import thread_budget

    gls.warm_up()
    kw = {} if frontload is None else {"frontload": frontload}
    inst = random_euclidean(cpsat.MAX_NODES + 30, seed=4, budget=150.0, **kw)
    with thread_budget(2):
        res = portfolio.solve(inst, time_limit=3.0)
    runs = res.stats["runs"]
    stage = "lp" if frontload is not None else "bnc"
    assert [r["method"] for r in runs] == ["gls", stage, "gls"]
    assert res.solver == f"exact[gls+{stage}+gls]"
    assert runs[2]["objective"] >= runs[0]["objective"] - 1e-9  # from the first's path
    assert res.objective == pytest.approx(max(r["objective"] for r in runs))
    assert evaluate(inst, res.path).objective == pytest.approx(res.objective)
    assert res.objective <= res.bound == pytest.approx(runs[1]["bound"])
    assert not [t for t in threading.enumerate() if t.name == "figop-exact-gls"]


def test_the_branch_and_cut_takes_the_helpers_paths_while_it_runs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With the helper on, the branch-and-cut is handed the helper's best path so far
    (``incumbents``), and every path it hands over is feasible; CP-SAT after it starts
    from the better of the stages' best and the helper's."""
    from figop_opt.heuristics import gls
    from figop_opt.threads import thread_budget

    gls.warm_up()
    handed: list[Any] = []
    starts: list[Any] = []
    real_bnc, real_cpsat = portfolio.FED["bnc"], portfolio.METHODS["cpsat"]

    def bnc_spy(instance: Any, **kwargs: Any) -> Any:
        feed = kwargs["incumbents"]

        def watched() -> Any:
            path = feed()
            handed.append(path)
            return path

        return real_bnc(instance, **{**kwargs, "incumbents": watched})

    def cpsat_spy(instance: Any, **kwargs: Any) -> Any:
        starts.append(kwargs["initial"])
        return real_cpsat(instance, **kwargs)

    monkeypatch.setitem(portfolio.FED, "bnc", bnc_spy)
    monkeypatch.setitem(portfolio.METHODS, "cpsat", cpsat_spy)
    inst = random_euclidean(90, seed=5, budget=250.0, frontload=Constant())
    with thread_budget(2):
        res = portfolio.solve(inst, time_limit=4.0)
    assert handed  # asked while it ran
    assert all(p is None or evaluate(inst, p).feasible for p in handed)
    assert res.bound is not None and res.bound >= res.objective
    methods = [r["method"] for r in res.stats["runs"]]
    if "cpsat" in methods:  # not when the branch-and-cut proved it first
        assert starts and starts[0] is not None and evaluate(inst, starts[0]).feasible
        bnc_run = res.stats["runs"][0]
        assert evaluate(inst, starts[0]).objective >= bnc_run["objective"] - 1e-9


def test_no_helper_without_a_clock_or_a_second_thread() -> None:
    """An iteration-limited run stays deterministic, and a budget of one thread is kept."""
    from figop_opt.stop import MaxIterations
    from figop_opt.threads import thread_budget

    small = random_euclidean(30, seed=3, budget=150.0, frontload=Constant())
    with thread_budget(2):
        res = portfolio.solve(small, stop=MaxIterations(10**9), params={"method": "bnc"})
    assert [r["method"] for r in res.stats["runs"]] == ["bnc"]
    inst = random_euclidean(80, seed=3, budget=150.0, frontload=Constant())
    with thread_budget(1):
        res = portfolio.solve(inst, time_limit=2.0)
    assert "gls" not in [r["method"] for r in res.stats["runs"]]
