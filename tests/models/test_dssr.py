"""The ng-route / DSSR label search: exact against the DP and a brute force, valid
bounds when stopped, its walk bound and grain, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute import brute_force
from helpers import random_instance

from figop_opt import Instance, Termination, evaluate
from figop_opt.frontload import Constant, Logistic
from figop_opt.generate import random_euclidean
from figop_opt.models import dp, dssr
from figop_opt.models._common import build_graph
from figop_opt.models.dssr import DSSRParams, _previous_max, value_grain, walk_bound

MODES = ("free", "fixed", "closed")
FAMILIES = ("logistic", "exponential", "constant", "logistic-steep")


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("n", [4, 6, 8, 10])
@pytest.mark.parametrize("seed", range(3))
def test_matches_dp(n: int, mode: str, family: str, seed: int) -> None:
    """OPTIMAL and equal to the DP optimum; the bound is at least it; the path feasible
    and scored by the evaluator (three cost kinds, zero-cost arcs among them)."""
    inst = random_instance(n, mode, family, 6007 * n + seed)
    ref = dp.solve(inst)
    res = dssr.solve(inst, time_limit=60)
    if ref.path is None:
        assert res.path is None and res.status is Termination.INFEASIBLE
        return
    assert res.path is not None and res.objective is not None and res.bound is not None
    ev = evaluate(inst, res.path)
    assert ev.feasible and res.objective == ev.objective
    assert res.status is Termination.OPTIMAL
    assert res.bound >= ref.objective * (1 - 1e-12)
    assert res.objective >= ref.objective * (1 - 1e-4)


@pytest.mark.parametrize("ng_size", [0, 1, 3, 64])
@pytest.mark.parametrize("seed", range(4))
def test_any_neighbourhood_is_exact(ng_size: int, seed: int) -> None:
    """The neighbourhood size changes the work, never the answer (brute force)."""
    mode = MODES[seed % 3]
    inst = random_instance(7, mode, "logistic", 313 + seed)
    value, path = brute_force(inst)
    res = dssr.solve(inst, params=DSSRParams(ng_size=ng_size, heuristic=False, beam=0))
    if path is None:
        assert res.status is Termination.INFEASIBLE
        return
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(value, rel=1e-9, abs=1e-9)
    assert res.bound is not None and res.bound >= value * (1 - 1e-12)


def test_rounds_grow_theta() -> None:
    """With a tiny neighbourhood the first relaxed route revisits nodes; the rounds add
    them to Theta until the best route is elementary."""
    inst = random_euclidean(18, seed=4, budget=200.0, frontload=Constant())
    res = dssr.solve(inst, params=DSSRParams(ng_size=0, heuristic=False, beam=0))
    ref = dp.solve(inst)
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, rel=1e-9)
    assert len(res.stats["rounds"]) >= 2 and res.stats["theta"]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("family", ("logistic", "constant"))
def test_walk_bound_is_valid(mode: str, family: str) -> None:
    """``W[0, root]`` is at least the optimum; a finer grid is never looser."""
    for seed in range(6):
        inst = random_instance(8, mode, family, 911 + seed)
        ref = dp.solve(inst)
        if ref.objective is None:
            continue
        graph = build_graph(inst)
        coarse, _ = walk_bound(graph, 50)
        fine, _ = walk_bound(graph, 400)
        assert fine[0, inst.root] >= ref.objective * (1 - 1e-12)
        assert coarse[0, inst.root] >= ref.objective * (1 - 1e-12)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("family", FAMILIES)
def test_arc_elimination_keeps_every_arc_of_a_better_path(mode: str, family: str) -> None:
    """Asked to keep what a path worth a little less than the optimum may use,
    :func:`dssr.eliminate_arcs` keeps every arc of an optimal path, and its bound at the
    root is at least the optimum.  The seeds include zero-cost edges, where walks are
    unbounded on one side of an arc and impossible on the other (an inf + -inf that
    once dropped arcs of optimal paths)."""
    checked = 0
    for seed in range(6):  # 90 instances over the 15 cases; about 0.5 s each
        inst = random_instance(7, mode, family, 4241 + seed)
        ref = dp.solve(inst)
        if ref.path is None or ref.objective is None:
            continue
        graph = build_graph(inst)
        target = ref.objective - 1e-6 * max(1.0, abs(ref.objective))
        smaller, root_bound = dssr.eliminate_arcs(graph, target)
        assert root_bound >= ref.objective * (1 - 1e-12)
        assert set(graph.hops(list(ref.path))) <= set(smaller.arcs)
        checked += len(graph.arcs) > len(smaller.arcs)
    assert checked  # some arcs were dropped, so the check had something to check


def test_walk_bound_zero_cost_cycle_is_unbounded() -> None:
    """Two optional nodes at zero distance: the walk bound may loop between them, so it
    is +inf there rather than a finite, wrong number."""
    costs = np.array([[0, 5, 5], [5, 0, 0], [5, 0, 0]], dtype=float)
    inst = Instance(costs, np.array([0.0, 1.0, 2.0]), 20.0, root=0, frontload=Constant())
    w, _ = walk_bound(build_graph(inst), 10)
    assert math.isinf(w[0, inst.root])
    res = dssr.solve(inst)
    assert res.status is Termination.OPTIMAL and res.objective == pytest.approx(3.0)


def test_previous_max_matches_naive() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        val = np.round(rng.uniform(0, 5, int(rng.integers(1, 40))), 1)
        first = rng.random(val.size) < 0.3
        first[0] = True
        got = _previous_max(val, first)
        run = -np.inf
        for k in range(val.size):
            if first[k]:
                run = -np.inf
            assert got[k] == run
            run = max(run, val[k])


def test_grain() -> None:
    inst = random_euclidean(6, seed=0, frontload=Constant())
    assert value_grain(inst) is None  # uniform random rewards are not integers
    ints = inst.replace(rewards=np.array([0.0, 6.0, 12.0, 18.0, 30.0, 6.0]))
    assert value_grain(ints) == 6.0
    assert value_grain(ints.replace(frontload=Logistic(1, 50, 10))) is None


def test_grain_off_is_exact_too() -> None:
    inst = random_euclidean(12, seed=2, budget=150.0, frontload=Constant())
    inst = inst.replace(rewards=np.rint(inst.rewards * 3))
    ref = dp.solve(inst)
    for grain in (True, False):
        res = dssr.solve(inst, params=DSSRParams(grain=grain))
        assert res.status is Termination.OPTIMAL
        assert res.objective == pytest.approx(ref.objective)


def test_warm_start_never_worse() -> None:
    inst = random_euclidean(30, seed=3, budget=250.0)
    start = [0, 1, 2, 3]
    while not evaluate(inst, start).feasible:
        start.pop()
    res = dssr.solve(inst, time_limit=0.2, initial=start)
    assert res.objective is not None and res.objective >= evaluate(inst, start).objective


def test_short_time_limit_gives_valid_bound() -> None:
    """Stopped by time: a feasible path and a bound at least the true optimum."""
    inst = random_euclidean(20, seed=1, budget=250.0)
    ref = dp.solve(inst)
    res = dssr.solve(inst, time_limit=0.05, params=DSSRParams(heuristic=False))
    assert res.status in (Termination.TIME_LIMIT, Termination.OPTIMAL)
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-12)


@pytest.mark.parametrize("probe", [0, 50, 50_000])
def test_label_limit_stops_with_valid_bound(probe: int) -> None:
    """A round past the label limit stops the search: ITERATION_LIMIT, a feasible path
    and a bound at least the true optimum, whether the limit falls inside the probe
    round or after the Lagrangian step; a generous limit changes nothing."""
    inst = random_euclidean(20, seed=1, budget=250.0)
    ref = dp.solve(inst)
    res = dssr.solve(inst, params=DSSRParams(label_limit=200, probe=probe, heuristic=False))
    assert res.status is Termination.ITERATION_LIMIT
    assert res.stats["rounds"][-1]["label_limit"] == 200
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.bound is not None and res.bound >= ref.objective * (1 - 1e-12)
    full = dssr.solve(inst, params=DSSRParams(label_limit=10**9, probe=probe))
    assert full.status is Termination.OPTIMAL
    assert full.objective == pytest.approx(ref.objective, rel=1e-4)


def test_time_limit_is_kept() -> None:
    """A short limit is kept within 10 % plus the bound tables' build time (generous
    slack for a shared machine), with a valid bound and a feasible path."""
    import time

    inst = random_euclidean(30, seed=0, budget=250.0)
    t0 = time.perf_counter()
    res = dssr.solve(inst, time_limit=1.0)
    wall = time.perf_counter() - t0
    assert wall <= 1.0 * 1.1 + res.stats["build_time"] + 1.0  # behaviour, generous slack
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.bound is not None and res.objective is not None
    assert res.bound >= res.objective


def test_too_many_nodes() -> None:
    inst = random_euclidean(70, seed=0, budget=1e4)
    with pytest.raises(dssr.TooManyNodesError, match=r"instance\.n"):
        dssr.solve(inst, time_limit=1)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("ng_size", -1),
        ("max_rounds", 0),
        ("bound_steps", 0),
        ("beam", -2),
        ("tolerance", 1.5),
        ("probe", -1),
        ("ng_size", 2.5),
        ("label_limit", 0),
        ("label_limit", 3.5),
        ("tolerance", "1e-4"),
    ],
)
def test_bad_params(field: str, value: object) -> None:
    """A wrong value is a ValueError, a wrong type a TypeError, both naming the field."""
    error = TypeError if isinstance(value, (float, str)) and field != "tolerance" else ValueError
    if isinstance(value, str):
        error = TypeError
    with pytest.raises(error, match=rf"DSSRParams\.{field}"):
        DSSRParams(**{field: value})  # type: ignore[arg-type]


def test_bad_input() -> None:
    inst = random_euclidean(5, seed=0)
    with pytest.raises(ValueError, match="time_limit"):
        dssr.solve(inst, time_limit=-1.0)
    with pytest.raises(TypeError, match="params must be DSSRParams or a mapping"):
        dssr.solve(inst, params="fast")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown DSSRParams field"):
        dssr.solve(inst, params={"speed": 3})
    with pytest.raises(TypeError, match="grain"):
        DSSRParams(grain=1)  # type: ignore[arg-type]


def test_classic_start_comes_from_fig_gls_not_the_beam(monkeypatch: pytest.MonkeyPatch) -> None:
    """With a constant F the first path comes from FIG-GLS (better and faster than the DP
    beam on the classic sets); with a frontloading F and few nodes, from the beam."""
    from figop_opt.models import cpsat
    from figop_opt.models._common import build_graph
    from figop_opt.models._incumbent import beam_applies

    classic = random_euclidean(20, seed=4, budget=150.0, frontload=Constant())
    logistic = random_euclidean(20, seed=4, budget=150.0)
    big = random_euclidean(70, seed=4, budget=150.0)
    assert not beam_applies(classic, build_graph(classic))
    assert beam_applies(logistic, build_graph(logistic))
    assert not beam_applies(big, build_graph(big))

    def no_beam(*args: object, **kwargs: object) -> None:
        raise AssertionError("the beam search ran on a constant F")

    monkeypatch.setattr(dp, "beam_search", no_beam)
    ref = dssr.solve(classic, time_limit=30)
    assert ref.status is Termination.OPTIMAL
    res = cpsat.solve(classic, time_limit=30)
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, rel=1e-9)
