"""``figop_opt.models.lp_bound``: the knapsack and root LP bounds are never below the
optimum (the brute force's on tiny instances of every end mode, cost kind and ``F``;
the DP's and the published certificates' on larger ones), they are tighter than the
reach bound, and the portfolio uses them past the label search's size."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from helpers import FAMILIES, MODES, ROOT, brute_force, random_instance

from figop_opt import Constant, Instance, evaluate
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.io import read_instance
from figop_opt.models import _priced as _priced_lp
from figop_opt.models import dp, lp_bound, portfolio
from figop_opt.models._common import reach_bound
from figop_opt.result import Termination
from figop_opt.stop import MaxIterations, criterion

CASES = [(mode, family, seed) for mode in MODES for family in FAMILIES for seed in range(6)]


@pytest.mark.parametrize(("mode", "family", "seed"), CASES)
def test_both_bounds_are_at_least_the_brute_force_optimum(
    mode: str, family: str, seed: int
) -> None:
    inst = random_instance(7, mode, family, 104729 * seed + 11)
    optimum, path = brute_force(inst)
    res = lp_bound.solve(inst, stop=MaxIterations(100))
    if path is None:
        assert res.path is None and res.status is Termination.TIME_LIMIT
        return
    tol = 1e-9 * max(1.0, abs(optimum))
    assert lp_bound.knapsack_bound(inst) >= optimum - tol
    assert lp_bound.lp_bound(inst, time_limit=60).bound >= optimum - tol
    assert res.bound is not None and res.bound >= optimum - tol
    assert res.bound <= reach_bound(inst) * (1 + 1e-6) + tol


def _shaped(seed: int) -> Instance:
    """Clustered (asymmetric on odd seeds) or uniform, every end mode and F kind."""
    rng = np.random.default_rng(seed)
    mode = MODES[seed % 3]
    family = list(FAMILIES.values())[(seed // 3) % 4]
    n = int(rng.integers(6, 14))
    budget = float(rng.uniform(60, 260))
    if seed % 2:
        asym = 0.3 if seed % 4 == 1 else 0.0
        return random_clustered(
            n, seed=seed, budget=budget, frontload=family, end_mode=mode, asymmetry=asym
        )
    return random_euclidean(n, seed=seed, budget=budget, frontload=family, end_mode=mode)


@pytest.mark.parametrize("seed", range(36))
def test_the_bound_is_at_least_the_dps_optimum_on_every_shape(seed: int) -> None:
    inst = _shaped(seed)
    ref = dp.solve(inst, time_limit=600)
    assert ref.status in (Termination.OPTIMAL, Termination.INFEASIBLE)
    res = lp_bound.solve(inst, stop=MaxIterations(200))
    if ref.objective is None:
        return
    assert res.bound is not None
    assert res.bound >= ref.objective - 1e-9 * max(1.0, abs(ref.objective))
    assert res.path is None or evaluate(inst, res.path).feasible


def test_the_lp_closes_far_below_the_reach_bound_on_an_oplib_tour() -> None:
    """eil76-gen1 (closed tour, unit scores, proved optimum in ``oplib-v1``): the root
    LP's bound lies between the optimum and well below the reach bound."""
    name = "eil76-gen1-50.json"
    inst = read_instance(ROOT / "instances" / "oplib-v1" / name)
    cert = json.loads((ROOT / "instances" / "oplib-v1" / "solutions.json").read_text())[name]
    assert cert["proved"]
    res = lp_bound.solve(inst, stop=MaxIterations(400))
    assert res.bound is not None
    assert cert["objective"] - 1e-9 <= res.bound <= 0.9 * reach_bound(inst)
    assert res.stats["lp_rounds"] > 1 and res.stats["cuts"] > 0
    assert res.bound == math.floor(res.bound)  # integer scores: the bound is floored


def test_past_the_dense_lp_the_priced_lp_bounds_two_thousand_nodes() -> None:
    """Past LP_MAX_NODES, up to PRICED_MAX_NODES: the LP on a priced sparse arc set,
    below the knapsack bound after a few rounds."""
    inst = random_euclidean(2000, seed=5, budget=150.0, frontload=Constant())
    res = lp_bound.solve(inst, stop=MaxIterations(4))
    assert res.stats["lp"] is not None and res.stats["lp_rounds"] >= 1
    assert res.bound is not None and res.bound < 0.8 * res.stats["knapsack"]
    assert res.bound >= 0.0


def test_past_the_priced_lp_only_the_knapsack_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(lp_bound, "LP_MAX_NODES", 20)
    monkeypatch.setattr(lp_bound, "PRICED_MAX_NODES", 30)
    inst = random_euclidean(40, seed=5, budget=150.0)
    res = lp_bound.solve(inst, stop=MaxIterations(5))
    assert res.stats.get("lp") is None
    assert res.bound is not None and res.bound <= reach_bound(inst)


def _priced(inst: Instance, neighbours: int, monkeypatch: pytest.MonkeyPatch) -> Any:
    monkeypatch.setattr(_priced_lp, "NEIGHBOURS", neighbours)
    return _priced_lp.priced_bound(inst, criterion(MaxIterations(2000)))


@pytest.mark.parametrize("mode", MODES)
def test_the_first_sparse_set_is_the_cheapest_arcs_of_every_node(mode: str) -> None:
    """The priced LP's first arcs: those out of the root and into the sink, and the
    NEIGHBOURS cheapest out of and into every node, as a plain sort per node picks them
    (asymmetric costs, so no two arcs tie)."""
    inst = random_clustered(60, seed=3, budget=120.0, end_mode=mode, asymmetry=0.3)
    shell, arcs = lp_bound.arc_arrays(inst)
    tails, heads, cost = arcs
    size = inst.n + 1
    got = _priced_lp._initial(arcs, inst.root, shell.sink, size)
    want = (tails == inst.root) | (heads == shell.sink)
    for ends in (tails, heads):
        for v in range(size):
            mine = np.flatnonzero(ends == v)
            want[mine[np.argsort(cost[mine])[: _priced_lp.NEIGHBOURS]]] = True
    assert got.sum() > 0 and np.array_equal(got, want)


@pytest.mark.parametrize(("mode", "family", "seed"), CASES[::2])
def test_the_priced_lp_is_at_least_the_brute_force_optimum(
    mode: str, family: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One neighbour a node at the start: the bound is that of arcs priced in, and holds
    on every end mode, cost kind and F."""
    inst = random_instance(7, mode, family, 104729 * seed + 11)
    optimum, path = brute_force(inst)
    if path is None:
        return
    got = _priced(inst, 1, monkeypatch)
    assert got.bound >= optimum - 1e-9 * max(1.0, abs(optimum))


@pytest.mark.parametrize("seed", range(8))
def test_the_priced_lp_closes_on_the_dense_lps_bound(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where both close (no cut violated; no arc left out of positive reduced cost), the
    sparse LP started from two neighbours a node is the dense LP on every arc (both
    without conflict cuts): the same bound, on uniform and clustered-asymmetric
    instances of every end mode, with a constant and a frontloaded F.  (The separation
    once let a cut that only the flow's rounding made violated hide the others: the two
    closed apart.)"""
    mode = MODES[seed % 3]
    frontload = Constant() if seed % 2 else FAMILIES["logistic"]
    if seed % 4 < 2:
        inst = random_euclidean(40, seed=seed, budget=120.0, frontload=frontload, end_mode=mode)
    else:
        inst = random_clustered(
            40, seed=seed, budget=120.0, frontload=frontload, end_mode=mode, asymmetry=0.3
        )
    got = _priced(inst, 2, monkeypatch)
    monkeypatch.setattr(lp_bound, "CLOSURE_MAX_NODES", 0)  # no conflict cuts, as priced
    dense = lp_bound.root_bound(inst, criterion(MaxIterations(2000)),
                                graph=lp_bound.light_graph(inst))  # fmt: skip
    if not (got.closed and dense.closed):
        pytest.fail(f"not closed in 2000 rounds: priced {got.closed}, dense {dense.closed}")
    assert got.bound == pytest.approx(dense.bound, rel=1e-6, abs=1e-9)


def test_the_portfolio_runs_the_branch_and_cut_past_the_label_search() -> None:
    """Past 64 nodes: a frontloaded F gets the branch-and-cut on its staircase alone, a
    constant F the branch-and-cut then CP-SAT."""
    inst = random_euclidean(90, seed=3, budget=120.0)
    assert portfolio.choose(inst) == ["bnc"]
    classic = random_euclidean(90, seed=3, budget=120.0, frontload=Constant())
    assert portfolio.choose(classic) == ["bnc", "cpsat"]
    assert portfolio.shares(["lp", "cpsat"])[0] == portfolio.PortfolioParams().bound_share


def test_bad_input_is_refused_naming_the_argument() -> None:
    inst = random_euclidean(8, seed=1)
    with pytest.raises(ValueError, match="time_limit"):
        lp_bound.lp_bound(inst, time_limit=-1.0)
    with pytest.raises(TypeError, match="time_limit"):
        lp_bound.lp_bound(inst, time_limit="5")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="params"):
        lp_bound.solve(inst, params={"x": 1})
    with pytest.raises(ValueError, match="bound_share"):
        portfolio.PortfolioParams(bound_share=0.0)


@pytest.mark.parametrize("seed", range(6))
def test_a_closed_separation_leaves_no_subtour_cut_violated(seed: int) -> None:
    """When the separation finds no cut, every visited node gets its visit's worth of
    flow from the root on the LP's point (networkx's max flow on the float values, an
    independent check).  A cut that only the flow's rounded capacities made look violated
    used to cover its whole set and hide the truly violated cuts of the nodes inside."""
    import networkx as nx

    from figop_opt.models.lp_bound import CUT_EPS, _Relaxation, _Separator

    mode = MODES[seed % 3]
    frontload = Constant() if seed % 2 else FAMILIES["logistic"]
    inst = random_euclidean(40, seed=seed, budget=120.0, frontload=frontload, end_mode=mode)
    lp = _Relaxation(lp_bound.light_graph(inst), 1)
    sep = _Separator(lp, conflicts=False)
    for _ in range(500):
        assert lp.run(60.0) is not None and lp.status() == "optimal"
        rows, lo, hi = sep.cuts()
        if not rows:
            break
        lp.add(rows, lo, hi)
    else:
        pytest.fail("no closure in 500 rounds")
    graph = nx.DiGraph()
    for (i, j), x in zip(lp.arcs.tolist(), lp.x[: lp.m].tolist(), strict=True):
        if x > 1e-12:
            graph.add_edge(i, j, capacity=x)
    for v, col in lp.y_col.items():
        y = float(lp.x[col])
        if v == lp.graph.sink or y <= CUT_EPS:
            continue
        flow = nx.maximum_flow_value(graph, inst.root, v) if v in graph else 0.0
        assert flow >= y - 1e-4, (v, y, flow)
