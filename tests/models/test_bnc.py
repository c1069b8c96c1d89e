"""``figop_opt.models.bnc``: the branch-and-cut's bound is never below the optimum and
its path never above it (the brute force's on every end mode, cost kind and ``F``); on
the classic OP it proves the DP's optimum; its limits and bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import FAMILIES, MODES, brute_force, random_instance

from figop_opt import Constant, evaluate
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.models import _staircase, bnc, dp, portfolio
from figop_opt.result import Termination
from figop_opt.stop import AnyOf, MaxIterations

CASES = [(mode, family, seed) for mode in MODES for family in FAMILIES for seed in range(5)]


@pytest.mark.parametrize(("mode", "family", "seed"), CASES)
def test_bound_and_path_hold_against_the_brute_force(mode: str, family: str, seed: int) -> None:
    inst = random_instance(7, mode, family, 7 * seed + 1)
    optimum, path = brute_force(inst)
    res = bnc.solve(inst, params={"node_limit": 5000, "max_levels": 32}, time_limit=600)
    if path is None:
        assert res.path is None
        return
    tol = 1e-9 * max(1.0, abs(optimum))
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.objective <= optimum + tol
    assert res.bound is not None and res.bound >= optimum - tol
    if res.status is Termination.OPTIMAL:
        assert res.objective >= optimum * (1 - 1e-4) - tol


@pytest.mark.parametrize("seed", range(12))
def test_it_proves_the_dps_optimum_on_the_classic_op(seed: int) -> None:
    """F = 1, uniform or clustered (asymmetric on every fourth), every end mode, n =
    10-15: proved within a generous limit, at the DP's optimum."""
    mode = MODES[seed % 3]
    make = random_clustered if seed % 2 else random_euclidean
    kw = {"asymmetry": 0.3} if seed % 4 == 1 else {}
    inst = make(10 + seed % 6, seed=seed, budget=90.0 + 12 * seed, frontload=Constant(),
                end_mode=mode, **kw)  # type: ignore[operator]  # fmt: skip
    ref = dp.solve(inst, time_limit=600)
    res = bnc.solve(inst, time_limit=600)
    if ref.objective is None:
        assert res.path is None
        return
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, rel=1e-6)
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-9)


def test_a_node_limit_stops_it_with_a_valid_bound() -> None:
    inst = random_euclidean(40, seed=4, budget=200.0, frontload=Constant())
    res = bnc.solve(inst, stop=MaxIterations(10**9), params={"node_limit": 3})
    assert res.stats["nodes"] <= 3 and res.path is not None
    assert res.bound is not None and res.bound >= res.objective
    assert res.stats["root_bound"] >= res.bound
    assert res.status is Termination.ITERATION_LIMIT


@pytest.mark.parametrize("seed", [*range(10), 54, 153, 252, 297, 351, 353, 366])
def test_rewards_over_six_decades_keep_the_bound_above_the_optimum(seed: int) -> None:
    """A node whose bound is within the tolerance of the incumbent is closed, but its
    bound still counts: before, the result's bound fell to the incumbent's value, below
    the optimum, on rewards spread over six decades (seeds 54-366 here, 2 of 300 in the
    fuzz)."""
    inst = random_instance(8, MODES[seed % 3], "logistic-steep", 11 * seed + 5)
    rng = np.random.default_rng(seed)
    inst = replace(inst, rewards=inst.rewards * 10.0 ** rng.uniform(0, 6, inst.n))
    optimum, path = brute_force(inst)
    res = bnc.solve(inst, params={"node_limit": 5000}, time_limit=600)
    if path is None:
        assert res.path is None and res.status is Termination.INFEASIBLE
        return
    assert res.bound is not None and res.bound >= optimum * (1 - 1e-9)
    assert res.objective <= optimum * (1 + 1e-9)


@pytest.mark.parametrize("factor", [1e-250, 1e-30, 1e30, 1e250])
def test_it_proves_the_same_optimum_at_any_reward_scale(factor: float) -> None:
    """The LP is solved in units of the largest profit: HiGHS holds costs past 1e20
    infinite and entries under 1e-9 zero, and before, such rewards were left unproved."""
    base = random_euclidean(12, seed=3, budget=150.0, frontload=Constant())
    ref = bnc.solve(base, time_limit=600)
    inst = replace(base, rewards=base.rewards * factor)
    res = bnc.solve(inst, time_limit=600)
    assert ref.status is Termination.OPTIMAL and res.status is Termination.OPTIMAL
    assert res.path == ref.path
    assert res.bound is not None and res.bound / factor == pytest.approx(ref.bound, rel=1e-6)


@pytest.mark.parametrize("factor", [1e-8, 1e8])
def test_it_proves_the_same_optimum_at_any_cost_scale(factor: float) -> None:
    base = random_euclidean(12, seed=5, budget=150.0, frontload=Constant(), end_mode="closed")
    ref = bnc.solve(base, time_limit=600)
    inst = replace(base, costs=base.costs * factor, budget=base.budget * factor)
    res = bnc.solve(inst, time_limit=600)
    assert ref.status is Termination.OPTIMAL and res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, rel=1e-9)


@pytest.mark.parametrize("n", [2, 6])
def test_no_path_at_all_is_infeasible_without_a_bound(n: int) -> None:
    """A fixed end out of reach: before, the bound of -inf raised OverflowError."""
    inst = random_euclidean(n, seed=2, budget=1.0, frontload=Constant(), end_mode="fixed")
    res = bnc.solve(inst, time_limit=60)
    assert res.status is Termination.INFEASIBLE and res.path is None and res.bound is None


def test_every_node_closed_short_of_a_proof_is_converged() -> None:
    """A frontloaded F: the profits over-estimate, so the tree can close with a gap."""
    inst = random_euclidean(9, seed=1, budget=150.0)
    res = bnc.solve(inst, time_limit=600)
    assert res.status in (Termination.OPTIMAL, Termination.CONVERGED)
    assert res.bound is not None and res.bound >= brute_force(inst)[0] * (1 - 1e-9)


def test_the_portfolio_hands_the_classic_op_past_64_nodes_to_it() -> None:
    inst = random_euclidean(80, seed=2, budget=150.0, frontload=Constant())
    res = portfolio.solve(inst, stop=MaxIterations(50))
    assert res.stats["runs"][0]["method"] == "bnc"
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.bound is not None and res.bound >= res.objective


def test_bad_input_is_refused_naming_the_field() -> None:
    inst = random_euclidean(8, seed=1)
    with pytest.raises(ValueError, match="cut_rounds"):
        bnc.solve(inst, params={"cut_rounds": 0})
    with pytest.raises(ValueError, match="unknown"):
        bnc.solve(inst, params={"rounds": 3})
    with pytest.raises(TypeError, match="node_limit"):
        bnc.solve(inst, params={"node_limit": "many"})
    big = random_euclidean(700, seed=1, budget=1000.0)
    with pytest.raises(ValueError, match=r"instance\.n: bnc models at most"):
        bnc.solve(big, time_limit=5)
    with pytest.raises(TypeError, match="incumbents must be a callable"):
        bnc.run(inst, incumbents=[0, 1])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"incumbents\(\) must return a path or None"):
        flat = inst.replace(frontload=Constant())  # the feed is asked off the staircase
        bnc.run(flat, time_limit=5, incumbents=lambda: "abc")  # type: ignore[arg-type, return-value]


FRONTLOADED = ("logistic", "logistic-steep", "exponential")
STAIR_CASES = [(MODES[s % 3], FRONTLOADED[s % 3], s) for s in range(36)]


@pytest.mark.parametrize(("mode", "family", "seed"), STAIR_CASES)
def test_the_staircase_bound_is_never_below_the_dps_optimum(
    mode: str, family: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A frontloaded F, n = 9-13, every cost kind (asymmetric, zero edges) and end mode,
    uniform and clustered, levels 2-32, the exact head held to 3, 7 or 62 nodes: every
    layer proves, so the bound is the staircase's own, and it is never below the true
    optimum."""
    monkeypatch.setattr(_staircase, "HEAD_NODES", (3, 7, 62)[seed % 3 if seed % 4 else 2])
    n = 9 + seed % 5
    if seed % 4 == 3:
        inst = random_clustered(
            n,
            seed=seed,
            budget=100.0 + 5 * seed,
            frontload=FAMILIES[family],
            end_mode=mode,
            asymmetry=0.3,
        )
    else:
        inst = random_instance(n, mode, family, 13 * seed + 2)  # fmt: skip
    levels = (2, 3, 8, 16, 32)[seed % 5]
    ref = dp.solve(inst, time_limit=600)
    prm = {"levels": levels, "max_levels": levels}
    res = bnc.solve(inst, stop=MaxIterations(10**9), params=prm)
    if ref.objective is None:
        assert res.path is None
        return
    assert ref.status is Termination.OPTIMAL
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.objective <= ref.objective * (1 + 1e-9) + 1e-12
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-9)
    assert len(res.stats["layers"]) >= 1 and res.stats["layers"][0]["budget"] == inst.budget


@pytest.mark.parametrize("family", FRONTLOADED)
def test_the_staircase_telescopes_to_an_over_estimate_of_f(family: str) -> None:
    """Node by node: the base layer's profit plus those of the levels at or above an
    arrival ``a`` is at least ``r F(a)`` for every ``a`` from the node's first arrival
    to the budget, the property the bound rests on."""
    inst = random_clustered(40, seed=3, budget=180.0, frontload=FAMILIES[family])
    parts = _staircase.layers(inst, 24)
    assert parts[0].base and all(not p.base for p in parts[1:])
    budgets = [p.budget for p in parts[1:]]
    assert budgets == sorted(budgets) and len(set(budgets)) == len(budgets)
    first = inst.shortest_paths[inst.root]
    profit = np.zeros((len(parts), inst.n))
    profit[0] = parts[0].instance.rewards
    for i, p in enumerate(parts[1:], start=1):
        assert p.nodes is not None and p.nodes[0] == inst.root
        profit[i, p.nodes] = p.instance.rewards
        assert np.array_equal(p.instance.costs, inst.costs[np.ix_(p.nodes, p.nodes)])
        assert set(p.nodes[1:]) == set(np.flatnonzero(first <= p.budget)) - {inst.root}
    for k in range(1, inst.n):
        for a in np.linspace(first[k], inst.budget, 57):
            total = profit[0, k] + sum(
                profit[i, k] for i, p in enumerate(parts) if i and a <= p.budget
            )
            assert total >= inst.rewards[k] * float(inst.frontload(a)) * (1 - 1e-12)


def test_more_levels_give_a_tighter_bound() -> None:
    """n = 30 under node limits (no clock): 16 levels bound far below the one level of
    ``r F(e)``, and every layer is reported."""
    inst = random_euclidean(30, seed=6, budget=160.0)
    stop = MaxIterations(10**9)
    one = bnc.solve(inst, stop=stop, params={"levels": 1, "node_limit": 200})
    prm = {"levels": 16, "node_limit": 200, "max_levels": 16}
    many = bnc.solve(inst, stop=stop, params=prm)
    optimum = dp.solve(inst, time_limit=600)
    assert optimum.status is Termination.OPTIMAL
    assert one.bound is not None and many.bound is not None
    assert optimum.objective * (1 - 1e-9) <= many.bound < one.bound
    assert (many.bound - optimum.objective) < 0.5 * (one.bound - optimum.objective)
    assert 2 <= len(many.stats["layers"]) <= 16
    assert many.stats["nodes"] == sum(r["nodes"] for r in many.stats["layers"])


@pytest.mark.parametrize("seed", range(3))
def test_refined_levels_tighten_the_bound_and_keep_it_valid(seed: int) -> None:
    """Every layer closes (no clock), so the steps are split while that pays: the
    bound is at most the unrefined one's and never below the optimum (without the
    exact head, which at n = 12 stands for every level)."""
    inst = random_clustered(12, seed=seed, budget=120.0)
    stop = MaxIterations(10**9)
    prm = {"levels": 4, "exact_head": False}
    plain = bnc.solve(inst, stop=stop, params={**prm, "max_levels": 4})
    finer = bnc.solve(inst, stop=stop, params={**prm, "max_levels": 64})
    ref = dp.solve(inst, time_limit=600)
    assert plain.stats["passes"] == 1 and finer.stats["passes"] > 1
    assert plain.bound is not None and finer.bound is not None
    assert ref.objective * (1 - 1e-9) <= finer.bound < plain.bound
    assert finer.status in (Termination.CONVERGED, Termination.OPTIMAL)


def test_the_levels_are_checked_by_name() -> None:
    inst = random_euclidean(8, seed=1)
    with pytest.raises(ValueError, match="levels"):
        bnc.solve(inst, params={"levels": 0})
    with pytest.raises(ValueError, match="levels"):
        bnc.solve(inst, params={"levels": 10**6})
    with pytest.raises(TypeError, match="levels"):
        bnc.solve(inst, params={"levels": 2.5})
    with pytest.raises(ValueError, match="level_share"):
        bnc.solve(inst, params={"level_share": 1.0})
    with pytest.raises(ValueError, match="max_levels"):
        bnc.solve(inst, params={"max_levels": 0})
    with pytest.raises(TypeError, match="exact_head"):
        bnc.solve(inst, params={"exact_head": "yes"})


def test_a_budget_past_every_path_keeps_the_levels_where_paths_arrive() -> None:
    """A budget of 1e300 on costs of about 100: the levels are spread up to the dearest
    path's cost, not to the budget, so the bound is the one of a budget no path
    reaches (before: every level past the last arrival, the bound of ``r F(e)``)."""
    base = random_euclidean(12, seed=3, budget=150.0)
    stop = MaxIterations(10**9)
    prm = {"max_levels": 32}
    huge = bnc.solve(base.replace(budget=1e300), stop=stop, params=prm)
    wide = bnc.solve(base.replace(budget=2000.0), stop=stop, params=prm)
    one = bnc.solve(base.replace(budget=1e300), stop=stop, params={"levels": 1})
    ref = dp.solve(base.replace(budget=1e300), time_limit=600)
    assert huge.bound == pytest.approx(wide.bound, rel=1e-9)
    assert ref.objective * (1 - 1e-9) <= huge.bound < one.bound


@pytest.mark.parametrize("seed", range(6))
def test_the_exact_head_tightens_the_staircase_and_stays_above_the_optimum(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The head held to 8 nodes, so that it, levels above it and the base layer all
    count on n = 22: the DP proves the head, which stands for the levels below it; the
    bound falls below the staircase's own and stays above the optimum."""
    monkeypatch.setattr(_staircase, "HEAD_NODES", 8)
    make = random_clustered if seed % 2 else random_euclidean
    inst = make(22, seed=seed, budget=110.0, end_mode=MODES[seed % 3])  # type: ignore[operator]
    stop = MaxIterations(10**9)
    prm = {"levels": 12, "max_levels": 12}
    plain = bnc.solve(inst, stop=stop, params={**prm, "exact_head": False})
    headed = bnc.solve(inst, stop=stop, params=prm)
    ref = dp.solve(inst, time_limit=600)
    assert ref.status is Termination.OPTIMAL
    heads = [r for r in headed.stats["layers"] if r["head"]]
    assert len(heads) == 1 and headed.stats["layers"][1]["head"]
    above = [r for r in headed.stats["layers"][2:] if r["budget"] > heads[0]["budget"]]
    assert above and len(headed.stats["layers"]) == 2 + len(above)
    assert not any(r["head"] for r in plain.stats["layers"])
    assert headed.bound is not None and plain.bound is not None
    assert ref.objective * (1 - 1e-9) <= headed.bound <= plain.bound * (1 + 1e-9)


def _classic(seed: int, n: int) -> tuple[object, object]:
    """A classic OP of ``n`` nodes (uniform, or clustered and asymmetric), its mode by
    the seed, with the DP's proven optimum."""
    mode = MODES[seed % 3]
    if seed % 2:
        inst = random_clustered(n, seed=seed, budget=120.0 + 8 * seed, frontload=Constant(),
                                end_mode=mode, asymmetry=0.3)  # fmt: skip
    else:
        inst = random_euclidean(n, seed=seed, budget=100.0 + 8 * seed, frontload=Constant(),
                                end_mode=mode)  # fmt: skip
    return inst, dp.solve(inst, time_limit=600)


@pytest.mark.parametrize("seed", range(8))
def test_reduced_cost_fixing_keeps_the_optimum_from_any_start(seed: int) -> None:
    """With the optimum as its start the root's reduced costs fix columns, and the bound
    stays above the optimum; from a worse start (the optimum's first half) the search
    still finds the optimum: fixing is against the incumbent of its moment."""
    inst, ref = _classic(seed, 18 + seed % 5)
    assert ref.status is Termination.OPTIMAL and ref.path is not None
    best = bnc.solve(inst, initial=ref.path, params={"node_limit": 20000}, time_limit=600)
    assert best.status is Termination.OPTIMAL
    assert best.bound is not None and best.bound >= ref.objective * (1 - 1e-9)
    half = ref.path[: max(1, len(ref.path) // 2)]
    if inst.end_mode == "closed":
        half = [*half, inst.root] if len(half) > 1 else half
    elif inst.end_mode == "fixed":
        half = [*half, inst.end]
    worse = bnc.solve(inst, initial=half, params={"node_limit": 20000}, time_limit=600)
    assert worse.status is Termination.OPTIMAL
    assert worse.objective == pytest.approx(ref.objective, rel=1e-6)
    assert worse.bound is not None and worse.bound >= ref.objective * (1 - 1e-9)


def test_the_roots_reduced_costs_fix_columns_when_its_gap_is_small() -> None:
    inst, ref = _classic(0, 18)
    res = bnc.solve(inst, initial=ref.path, params={"node_limit": 20000}, time_limit=600)
    assert res.stats["fixed"] > 0 and res.status is Termination.OPTIMAL


def _rooted(inst: object, path: object) -> bnc._Search:
    """A search on ``inst`` with ``path`` as its incumbent, its root bounded and its
    columns fixed by the root's reduced costs."""
    crit = AnyOf(MaxIterations(10**9))
    search = bnc._Search(inst, bnc.BnCParams(), crit)  # type: ignore[arg-type]
    search.offer(path)  # type: ignore[arg-type]
    search.root_bound = search.process(bnc._Node(0.0, 0, math.inf), 400)
    search.fix_by_reduced_costs()
    return search


@pytest.mark.parametrize("seed", range(4))
def test_the_lp_rebuilt_without_the_fixed_arcs_has_the_same_optimum(seed: int) -> None:
    inst, ref = _classic(seed, 22)
    search = _rooted(inst, ref.path)
    dropped = int((search.base_hi[: search.lp.m] == 0.0).sum())
    assert dropped > 0
    search.lp.set_bounds(search.base_lo, search.base_hi)
    before = search.lp.run(60.0)
    m = search.lp.m
    search.shrink()
    assert search.lp.m == m - dropped
    assert len(search.base_lo) == search.lp.c.size
    search.lp.set_bounds(search.base_lo, search.base_hi)
    after = search.lp.run(60.0)
    assert before is not None and after is not None
    assert search.lp.value * search.lp.scale == pytest.approx(before, rel=1e-6, abs=1e-6)
    assert after == pytest.approx(before, rel=1e-6)
    # The visits keep their order, so the pseudocosts and the branching stay aligned.
    assert [search.lp.y_col[v] for v in sorted(search.lp.y_col) if v != search.lp.graph.sink] \
        == sorted(search.y_cols.tolist())  # fmt: skip


def test_a_basis_of_another_lp_is_ignored() -> None:
    inst, ref = _classic(0, 16)
    search = _rooted(inst, ref.path)
    cols, rows = search.lp.basis()
    first = search.lp.run(60.0)
    search.lp.restore((cols[:-1], rows))  # a column short: not this LP's
    search.lp.restore((cols, rows[:-1]))  # a row short: the new row is basic, and valid
    again = search.lp.run(60.0)
    assert first is not None and again == pytest.approx(first, rel=1e-9)


def test_pseudocosts_learn_the_fall_of_each_side() -> None:
    inst, ref = _classic(2, 18)
    search = _rooted(inst, ref.path)
    node = bnc._Node(-10.0, 1, 10.0, (), None, (0, 1, 0.5))
    search.learn(node, 9.0)
    assert search.pc_sum[1, 0] == pytest.approx(2.0) and search.pc_count[1, 0] == 1
    search.learn(bnc._Node(-10.0, 2, 10.0, (), None, (0, 0, 0.5)), -math.inf)
    assert search.pc_count[0, 0] == 1 and search.pc_sum[0, 0] >= 0.0


@pytest.mark.parametrize("limit", [3, 12, 40])
def test_a_search_the_clock_stopped_resumes_to_the_proof(limit: int) -> None:
    """An iteration limit stands for the clock: the nodes it stops go back to the queue
    with their bound, the bound meanwhile is valid, and a resume proves the optimum."""
    inst, ref = _classic(4, 22)
    search = bnc._Search(inst, bnc.BnCParams(), AnyOf(MaxIterations(limit)))
    search.offer([inst.root])
    search.run()
    assert search.global_bound() >= ref.objective * (1 - 1e-9)
    if limit == 3:
        assert search.open  # stopped within the root or just past it
    search.resume(AnyOf(MaxIterations(10**9)))
    assert not search.open
    assert search.value == pytest.approx(ref.objective, rel=1e-6)
    assert search.global_bound() >= ref.objective * (1 - 1e-9)
    assert search.global_bound() <= ref.objective * (1 + 2e-4)


@pytest.mark.parametrize("limit", [20, 80, 300, 1500])
def test_the_staircase_under_an_iteration_limit_stays_above_the_optimum(limit: int) -> None:
    """Layers stopped by their part of the iterations, resumed on what the others left:
    the bound never falls below the DP's optimum, the path stays feasible."""
    inst = random_euclidean(13, seed=limit, budget=120.0)
    ref = dp.solve(inst, time_limit=600)
    res = bnc.solve(inst, stop=MaxIterations(limit), params={"exact_head": False})
    assert ref.objective is not None and res.path is not None
    assert evaluate(inst, res.path).feasible
    assert res.objective <= ref.objective * (1 + 1e-9)
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_a_fed_incumbent_is_taken_and_the_optimum_still_proved(seed: int) -> None:
    """``incumbents`` hands the search another search's paths while it runs: it asks
    before every LP solve, takes a new path that is better (its pruning and fixing work
    against it from then on) and ignores one that is infeasible or worse; the DP's
    optimum is proved all the same, from the trivial start and from the optimum fed."""
    mode = MODES[seed % 3]
    inst = random_clustered(14 + seed, seed=seed, budget=110.0, frontload=Constant(),
                            end_mode=mode, asymmetry=0.3 if seed % 2 else 0.0)  # fmt: skip
    ref = dp.solve(inst, time_limit=600)
    assert ref.path is not None and ref.objective is not None
    bad = [inst.root, *range(inst.n)]  # repeats a node: infeasible
    asked: list[int] = []
    for fed in (list(ref.path), bad):
        asked.clear()

        def feed(path: list[int] = fed) -> list[int]:
            asked.append(1)
            return path

        res = bnc.run(inst, stop=MaxIterations(10**9), incumbents=feed,
                      params={"levels": 1})  # fmt: skip
        assert asked  # asked while it ran
        assert res.status is Termination.OPTIMAL
        assert res.objective == pytest.approx(ref.objective, rel=1e-6)
        assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-9)
        assert evaluate(inst, res.path).feasible
    # From the optimum fed, nothing better is ever found: the answer is its value.
    search = bnc._Search(inst, bnc.BnCParams(), AnyOf(MaxIterations(10**9)), lambda: ref.path)
    search.poll()
    assert search.value == pytest.approx(ref.objective, rel=1e-9)
    search.poll()  # the same path again is not offered again
    assert search.fed is ref.path
