"""FIG-GLS: feasible, never above the DP's proven optimum, optimal on most small
instances, deterministic, warm-started correctly; its parameters and bad arguments."""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import MODES, keyed_instance, random_instance

from figop_opt import Constant, Exponential, Instance, Logistic, Termination, evaluate
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.heuristics import (
    GLSParams,
    WarmStart,
    exp,
    gls,
    greedy,
    op,
    path_keys,
)
from figop_opt.heuristics._common import problem_of, to_path
from figop_opt.heuristics._gls_search import perturbations
from figop_opt.heuristics._gls_state import SearchState
from figop_opt.models import dp
from figop_opt.orchestration.planning import plan

CASES = [
    (n, mode, family, seed)
    for n in range(4, 13)
    for mode in MODES
    for family in ("logistic", "logistic-steep", "exponential", "constant")
    for seed in range(5)
]


@functools.cache
def _optimum(n: int, mode: str, family: str, seed: int) -> tuple[Instance, float | None]:
    instance = random_instance(n, mode, family, 7 * n + 1000 * seed + 13)
    ref = dp.solve(instance, time_limit=120)
    assert ref.status in (Termination.OPTIMAL, Termination.INFEASIBLE)
    return instance, ref.objective


def _check(instance: Instance, result, optimum: float | None) -> None:  # type: ignore[no-untyped-def]
    if optimum is None:  # no feasible path at all (fixed end out of reach)
        assert result.path is None
        assert result.status is Termination.INFEASIBLE
        return
    assert result.path is not None
    ev = evaluate(instance, result.path)
    assert ev.feasible, ev.reasons
    assert result.objective == pytest.approx(ev.objective, rel=1e-12, abs=1e-12)
    assert result.objective <= optimum * (1 + 1e-9) + 1e-9
    assert result.bound is None


def test_case_count() -> None:
    """At least 500 instances, n 4 to 12, every end mode and frontload family."""
    assert len(CASES) >= 500


@pytest.mark.parametrize(("n", "mode", "family", "seed"), CASES)
def test_gls_feasible_and_never_above_the_optimum(
    n: int, mode: str, family: str, seed: int
) -> None:
    """FIG-GLS and greedy: feasible path, the evaluator's objective, at most the DP optimum;
    OP and EXP (every fifth case): the same, also on their own F against its optimum."""
    instance, optimum = _optimum(n, mode, family, seed)
    _check(instance, gls.solve(instance), optimum)
    _check(instance, greedy.solve(instance), optimum)
    if seed == 0:
        for module, f in ((op, Constant()), (exp, Exponential(0.7, 50.0))):
            res = module.solve(instance)
            _check(instance, res, optimum)
            own = instance.replace(frontload=f)
            own_opt = dp.solve(own).objective
            if own_opt is not None:
                assert res.stats["own_objective"] <= own_opt * (1 + 1e-9) + 1e-9
                assert res.stats["own_objective"] == pytest.approx(
                    evaluate(own, res.path).objective, rel=1e-12
                )


def test_gls_is_optimal_on_most_small_instances() -> None:
    """A regression guard on quality: FIG-GLS finds the proven optimum (1e-6 relative)
    on at least 95 % of the small cases (the full study is in benchmarks/)."""
    hits = total = 0
    for n, mode, family, seed in CASES[::3]:
        instance, optimum = _optimum(n, mode, family, seed)
        if optimum is None:
            continue
        res = gls.solve(instance)
        total += 1
        hits += res.objective >= optimum - 1e-6 * max(1.0, abs(optimum))
    assert hits / total >= 0.95, f"{hits}/{total}"


@pytest.mark.parametrize("mode", MODES)
def test_warm_start_from_the_optimum_returns_the_optimum(mode: str) -> None:
    """Given the optimum as ``initial``, the result is the optimum (B never worsens)."""
    for seed in range(4):
        instance = random_instance(11, mode, "logistic", 500 + seed)
        ref = dp.solve(instance)
        if ref.path is None:
            continue
        res = gls.solve(instance, initial=list(ref.path), params={"max_alg": 1})
        assert res.objective == pytest.approx(ref.objective, rel=1e-9)


def test_warm_start_maps_keys_across_changed_instances() -> None:
    """A previous path given by keys maps onto a new instance: vanished keys are dropped,
    the order of the others kept, new nodes put at the front, the tail cut to budget."""
    old = keyed_instance(10, 3, list(range(100, 110)))
    prev = gls.solve(old)
    keys = path_keys(old, prev.path)
    assert keys[0] == 100
    # New instance: node keys 103 and 105 vanished, 200 and 201 appeared.
    new_keys = [100, 101, 102, 104, 106, 107, 108, 109, 200, 201]
    new = keyed_instance(10, 4, new_keys)
    from figop_opt.heuristics._common import initial_sequence, problem_of

    problem = problem_of(new)
    start = initial_sequence(new, problem, WarmStart(keys, new=[200, 201]))
    mapped = [new.keys[v] for v in start]
    kept = [k for k in keys[1:] if k in new_keys]
    fresh = [k for k in mapped if k in (200, 201)]
    assert mapped[: len(fresh)] == fresh  # new nodes first...
    assert [k for k in mapped if k not in (200, 201)] == kept[: len(mapped) - len(fresh)]
    assert evaluate(new, [0, *start]).feasible
    # ... and "new" also follows from the previous instance's key set.
    start2 = initial_sequence(new, problem, WarmStart(keys, known=old.keys))
    assert start2 == start
    res = plan(new, "gls", keys, new_nodes=[200, 201])
    assert evaluate(new, res.path).feasible
    assert res.stats["initial_nodes"] == len(start)


def test_warm_start_by_index_path_is_repaired() -> None:
    """An index path with repeats, the root and an over-budget tail is cleaned: root
    stripped, repeats dropped, tail cut; the result is at least as good as it."""
    inst = random_euclidean(12, seed=2)
    res = gls.solve(inst, initial=[0, 3, 3, 5, 1, 2, 4, 6, 7, 8, 9, 10, 11])
    assert evaluate(inst, res.path).feasible
    assert res.stats["initial_nodes"] >= 1


def test_same_seed_same_result() -> None:
    """Same seed, same path; seeds only steer the disturbances."""
    inst = random_euclidean(40, seed=5, budget=250.0)
    a = gls.solve(inst, seed=3)
    b = gls.solve(inst, seed=3)
    assert a.path == b.path and a.objective == b.objective
    assert a.stats["iterations"] == b.stats["iterations"]
    other = [gls.solve(inst, seed=s).objective for s in range(4)]
    assert all(np.isfinite(other))


@pytest.mark.parametrize(
    ("n", "end", "frontload"),
    [
        (12, None, Logistic(1.0, 50.0, 10.0)),
        (25, "fixed", Exponential(0.7, 50.0)),
        (40, "closed", Constant()),
        (60, None, Logistic(1.0, 50.0, 10.0)),
    ],
)
def test_threads_do_not_change_the_result(n: int, end: str | None, frontload: object) -> None:
    """The chains are part of the algorithm, the threads only run them: one thread and
    two give the same path, objective and counts."""
    inst = random_euclidean(n, seed=n, budget=250.0).replace(frontload=frontload)
    if end == "fixed":
        inst = inst.replace(end=n - 1)
    elif end == "closed":
        inst = inst.replace(end=inst.root)
    one = gls.solve(inst, seed=1, params={"threads": 1})
    two = gls.solve(inst, seed=1, params={"threads": 2})
    assert one.path == two.path and one.objective == two.objective
    for key in ("iterations", "ls_passes", "disturbances", "penalties", "runs"):
        assert one.stats[key] == two.stats[key], key
    assert one.stats["chains"] == two.stats["chains"] == 2
    assert (one.stats["threads"], two.stats["threads"]) == (1, 2)


def test_one_chain_and_iteration_limits() -> None:
    """chains = 1 is the single sequence of restarts; with an iteration limit the chains
    run one after another (one thread), the limit holds and the result repeats."""
    inst = random_euclidean(20, seed=3, budget=250.0)
    single = gls.solve(inst, params={"chains": 1})
    assert single.stats["chains"] == 1 and evaluate(inst, single.path).feasible
    a = gls.solve(inst, max_iterations=30)
    b = gls.solve(inst, max_iterations=30)
    assert a.stats["threads"] == 1 and a.stats["iterations"] <= 30
    assert a.path == b.path and a.status is Termination.ITERATION_LIMIT


def test_refill_bound_prunes_only_what_cannot_win(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Refill skips a removal whose bound cannot beat the best (metric costs only):
    with the bound switched off the searches are the same."""
    from figop_opt.heuristics import _common

    cases = [
        random_euclidean(n, seed=s, budget=b).replace(frontload=f)
        for n, s, b in [(10, 31, 150.0), (20, 2, 250.0), (45, 4, 150.0)]
        for f in (Logistic(1.0, 50.0, 10.0), Exponential(0.7, 50.0), Constant())
    ]
    assert all(_common.problem_of(inst).ip[3] == 1 for inst in cases)
    with_bound = [gls.solve(inst) for inst in cases]
    monkeypatch.setattr(_common, "_is_metric", lambda costs, ip: False)
    assert all(_common.problem_of(inst).ip[3] == 0 for inst in cases)
    without = [gls.solve(inst) for inst in cases]
    for a, b in zip(with_bound, without, strict=True):
        assert a.path == b.path and a.stats["iterations"] == b.stats["iterations"]


@pytest.mark.parametrize(
    ("n", "budget", "seed", "frontload"),
    [
        (10, 150.0, 31, Exponential(0.7, 50.0)),
        (10, 150.0, 31, Logistic(1.0, 50.0, 10.0)),
        (16, 150.0, 27, Logistic(1.0, 50.0, 10.0)),
    ],
)
def test_flip_refill_leaves_a_reversed_start_trap(
    n: int, budget: float, seed: int, frontload: object
) -> None:
    """Instances whose optimum takes the first (or a middle) run of the local optimum
    the other way round and then goes elsewhere: with the reversal-and-refill move
    every seed finds the DP optimum (without it, seeds failed on all three)."""
    inst = random_euclidean(n, seed=seed, budget=budget).replace(frontload=frontload)
    opt = dp.solve(inst).objective
    assert opt is not None
    for s in range(3):
        res = gls.solve(inst, seed=s)
        assert res.stats["params"]["flip_length"] > 0
        assert res.objective == pytest.approx(opt, rel=1e-9)


def test_generator_seed_is_accepted() -> None:
    """A numpy Generator works as the seed, as an int does."""
    inst = random_euclidean(15, seed=5)
    a = gls.solve(inst, seed=np.random.default_rng(7))
    b = gls.solve(inst, seed=np.random.default_rng(7))
    assert a.path == b.path


def test_params_from_toml(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """GLSParams load from TOML, top level or a [gls] table."""
    path = tmp_path / "p.toml"
    path.write_text("[gls]\nmax_alg = 7\nrestarts = 1\nstarts = [0.5]\n")
    p = GLSParams.from_toml(path)
    assert (p.max_alg, p.restarts, p.starts) == (7, 1, (0.5,))
    r = p.resolve(50, warm=False)
    assert r.or_opt_length == 3 and r.restarts == 1


def test_patience_stops_restarts_early_and_stays_feasible() -> None:
    """With patience 1 the restarts stop after the first run that does not improve:
    fewer runs than the default, a feasible path, never above the DP optimum."""
    from figop_opt.models import dp

    inst = random_euclidean(12, seed=4, budget=150.0)
    full = gls.solve(inst)
    quick = gls.solve(inst, params={"patience": 1})
    assert quick.stats["runs"] < full.stats["runs"]
    assert evaluate(inst, quick.path).feasible
    assert quick.objective <= dp.solve(inst).objective * (1 + 1e-9)  # type: ignore[operator]


@pytest.mark.parametrize(
    ("params", "exc", "fragment"),
    [
        ({"max_alg": 0}, ValueError, "GLSParams.max_alg"),
        ({"max_ls": 1.5}, TypeError, "GLSParams.max_ls"),
        ({"restarts": -1}, ValueError, "GLSParams.restarts"),
        ({"patience": 0}, ValueError, "GLSParams.patience"),
        ({"disturb_fraction": 0.0}, ValueError, "GLSParams.disturb_fraction"),
        ({"disturb_fraction": 2}, ValueError, "GLSParams.disturb_fraction"),
        ({"disturb_max": 0}, ValueError, "GLSParams.disturb_max"),
        ({"disturb_max": 2.5}, TypeError, "GLSParams.disturb_max"),
        ({"penalty_weight": -1}, ValueError, "GLSParams.penalty_weight"),
        ({"penalty_weight": float("nan")}, ValueError, "GLSParams.penalty_weight"),
        ({"squeeze": 1}, TypeError, "GLSParams.squeeze"),
        ({"starts": "abc"}, TypeError, "GLSParams.starts"),
        ({"starts": [-1.0]}, ValueError, "GLSParams.starts[0]"),
        ({"chains": 0}, ValueError, "GLSParams.chains"),
        ({"flip_length": -1}, ValueError, "GLSParams.flip_length"),
        ({"flip_length": 1.5}, TypeError, "GLSParams.flip_length"),
        ({"chains": 2.0}, TypeError, "GLSParams.chains"),
        ({"threads": 0}, ValueError, "GLSParams.threads"),
        ({"threads": "2"}, TypeError, "GLSParams.threads"),
        ({"refill_tails": 0}, ValueError, "GLSParams.refill_tails"),
        ({"refill_reach": 0.0}, ValueError, "GLSParams.refill_reach"),
        ({"refill_reach": 1.5}, ValueError, "GLSParams.refill_reach"),
        ({"refill_reach": "half"}, TypeError, "GLSParams.refill_reach"),
        ({"until_limit": 1}, TypeError, "GLSParams.until_limit"),
        ({"op_start": "yes"}, TypeError, "GLSParams.op_start"),
        ({"op_baseline": 1}, TypeError, "GLSParams.op_baseline"),
        ({"scatter_fraction": -0.1}, ValueError, "GLSParams.scatter_fraction"),
        ({"scatter_fraction": "0.1"}, TypeError, "GLSParams.scatter_fraction"),
        ({"implant_max": -1}, ValueError, "GLSParams.implant_max"),
        ({"implant_max": 1.5}, TypeError, "GLSParams.implant_max"),
        ({"implant_max": None}, TypeError, "GLSParams.implant_max"),
        ({"nonsense": 1}, ValueError, "nonsense"),
    ],
)
def test_bad_params(params, exc, fragment) -> None:  # type: ignore[no-untyped-def]
    """Every bad parameter is an error naming it."""
    with pytest.raises(exc, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        gls.solve(random_euclidean(5, seed=0), params=params)


@pytest.mark.parametrize(
    ("kwargs", "exc", "fragment"),
    [
        ({"time_limit": -1}, ValueError, "time_limit"),
        ({"time_limit": "5"}, TypeError, "time_limit"),
        ({"max_iterations": -2}, ValueError, "max_iterations"),
        ({"max_iterations": 2.5}, TypeError, "max_iterations"),
        ({"initial": "012"}, TypeError, "initial"),
        ({"initial": [0, 99]}, IndexError, r"initial\[1\] = 99"),
        ({"initial": [0, 1.5]}, TypeError, r"initial\[1\]"),
        ({"initial": WarmStart([1, 2])}, ValueError, "no keys"),
        ({"params": 3}, TypeError, "params"),
    ],
)
def test_bad_arguments(kwargs, exc, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad arguments are errors naming the argument and the value."""
    with pytest.raises(exc, match=fragment):
        gls.solve(random_euclidean(5, seed=0), **kwargs)


def test_result_json_round_trip() -> None:
    """A heuristic result survives its JSON round trip (stats are JSON-safe)."""
    from figop_opt import Result

    res = gls.solve(random_euclidean(12, seed=0))
    back = Result.from_json(res.to_json())
    assert back.path == res.path and back.objective == res.objective


def test_stopping_by_time_and_iterations() -> None:
    """time_limit=0 and max_iterations=0 stop at once with a feasible constructed path and
    the matching termination."""
    inst = random_euclidean(30, seed=1)
    r0 = gls.solve(inst, time_limit=0)
    assert r0.status is Termination.TIME_LIMIT
    assert evaluate(inst, r0.path).feasible
    r1 = gls.solve(inst, max_iterations=0)
    assert r1.status is Termination.ITERATION_LIMIT
    assert r1.stats["iterations"] == 0
    r2 = gls.solve(inst, max_iterations=3)
    assert r2.stats["iterations"] <= 3


@pytest.mark.parametrize(
    ("n", "budget", "seed"),
    # The OP baseline beat FIG-GLS's default on (100, 250, 0) and (100, 250, 3) before
    # FIG-GLS had its OP start (306.41 against 303.33, 290.68 against 286.06), and on
    # (200, 150, 2) before it ran the OP baseline inside (294.86 against 293.09).
    [
        (20, 250.0, 0), (50, 150.0, 2), (60, 250.0, 1), (100, 250.0, 0), (100, 250.0, 3),
        (200, 150.0, 2),
    ],
)  # fmt: skip
def test_gls_is_never_below_the_op_baseline(n: int, budget: float, seed: int) -> None:
    """On fixed instances FIG-GLS's default run scores at least the OP baseline's path
    on its own objective (the true ``F``); both end by themselves, so no clock decides."""
    inst = random_euclidean(n, seed=seed, budget=budget)
    fig, base = gls.solve(inst), op.solve(inst)
    assert fig.status is base.status is Termination.CONVERGED
    assert fig.objective >= base.objective - 1e-9 * abs(base.objective)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("family", ["logistic", "logistic-steep", "exponential"])
@pytest.mark.parametrize("seed", range(4))
def test_the_op_baseline_inside_is_the_op_baselines_search(
    mode: str, family: str, seed: int
) -> None:
    """FIG-GLS's default run holds the OP baseline's run with the same seed and
    parameters: with it on, FIG-GLS scores at least what ``op.solve`` returns, on every
    end mode, frontloading family and cost kind (non-metric ones too), for each seed and
    for parameters given by hand, and at least what the same search without it scores;
    its counts include the OP baseline's."""
    inst = random_instance(18 + 3 * seed, mode, family, 991 + 37 * seed)
    params = {"restarts": 1, "starts": (0.5,)} if seed % 2 else None
    fig = gls.solve(inst, seed=seed, params=params)
    base = op.solve(inst, seed=seed, params=params)
    assert fig.status is base.status is Termination.CONVERGED
    assert evaluate(inst, fig.path).feasible
    assert fig.objective >= base.objective - 1e-9 * max(1.0, abs(base.objective))
    # The same search without the OP baseline inside: FIG-GLS's part is the same run.
    same = {**(params or {}), "op_baseline": False, "restarts": fig.stats["params"]["restarts"]}
    without = gls.solve(inst, seed=seed, params=same)
    assert fig.objective >= without.objective - 1e-9 * max(1.0, abs(without.objective))
    assert fig.stats["iterations"] >= without.stats["iterations"] + base.stats["iterations"]
    assert fig.stats["params"]["op_baseline"] is True


def test_a_criterion_sees_fig_gls_best_during_the_op_baselines_run() -> None:
    """A stopping criterion is asked with FIG-GLS's best objective under the true ``F``
    throughout, the OP baseline's run inside included (whose own objective, under
    ``F = 1``, is lower here): with one chain the values it sees never go down."""

    class Record:
        termination = Termination.TIME_LIMIT

        def __init__(self) -> None:
            self.seen: list[float] = []

        def __call__(self, best: float) -> bool:
            self.seen.append(best)
            return False

    inst = random_euclidean(40, seed=1, budget=250.0)
    record = Record()
    res = gls.solve(inst, stop=record, params={"chains": 1})
    assert res.status is Termination.CONVERGED and res.stats["params"]["op_baseline"]
    base = op.solve(inst, params={"chains": 1})
    assert len(record.seen) > base.stats["iterations"]
    assert all(b >= a - 1e-12 for a, b in zip(record.seen, record.seen[1:], strict=False))
    assert max(record.seen) <= res.objective + 1e-9


def test_a_cold_start_on_the_classic_op_takes_heavier_penalties() -> None:
    """The automatic penalty weight is 0.3 for a cold start under a constant ``F`` (the
    classic OP, and the OP baseline's run), 0.1 otherwise; a weight given is kept."""
    assert GLSParams().resolve(50, warm=False, constant=True).penalty_weight == 0.3
    assert GLSParams().resolve(50, warm=True, constant=True).penalty_weight == 0.1
    assert GLSParams().resolve(50, warm=False).penalty_weight == 0.1
    given = GLSParams(penalty_weight=0.2)
    assert given.resolve(50, warm=False, constant=True).penalty_weight == 0.2
    assert GLSParams(penalty_weight=0).resolve(50, warm=False).penalty_weight == 0


def test_the_op_baseline_inside_takes_the_place_of_restarts() -> None:
    """A cold start under a frontloading ``F`` runs the OP baseline and half the
    restarts up to 200 nodes (4 instead of 8 from 31 nodes, 2 instead of 4 below);
    without the OP baseline (asked for, or a constant ``F``) it runs them all."""
    on = GLSParams().resolve(50, warm=False)
    assert (on.op_baseline, on.restarts) == (True, 4)
    off = GLSParams(op_baseline=False).resolve(50, warm=False)
    assert (off.op_baseline, off.restarts) == (False, 8)
    flat = GLSParams(op_baseline=True).resolve(50, warm=False, constant=True)
    assert (flat.op_baseline, flat.restarts) == (False, 8)
    warm = GLSParams().resolve(50, warm=True)
    assert (warm.op_baseline, warm.restarts) == (False, 0)
    assert GLSParams().resolve(20, warm=False).restarts == 2
    assert GLSParams(op_baseline=False).resolve(20, warm=False).restarts == 4
    assert GLSParams().resolve(300, warm=False).restarts == 4


def test_the_op_baseline_inside_is_off_for_warm_starts_and_the_baselines() -> None:
    """Warm starts (a replan: the paper's single run) and the baselines run without the
    OP baseline inside: the same search with it asked for and not."""
    inst = random_euclidean(30, seed=3, budget=250.0)
    start = gls.solve(inst, params={"op_baseline": False}).path
    assert start is not None
    warm = gls.solve(inst, initial=start)
    assert warm.stats["params"]["op_baseline"] is False
    assert warm.stats["iterations"] == gls.solve(inst, initial=start, params={
        "op_baseline": False}).stats["iterations"]  # fmt: skip
    for baseline in (exp, op):
        res = baseline.solve(inst)
        assert res.stats["params"]["op_baseline"] is False
        assert res.path == baseline.solve(inst, params={"op_baseline": False}).path


@pytest.mark.parametrize(("n", "budget", "seed"), [(20, 250.0, 0), (50, 250.0, 1)])
def test_a_longer_limit_is_never_worse(n: int, budget: float, seed: int) -> None:
    """With ``until_limit`` the same seed and a longer iteration limit never give less,
    and a limit past the default run gives at least the default run's result (the
    default run comes first, unchanged).  Iteration limits, so that no clock decides."""
    inst = random_euclidean(n, seed=seed, budget=budget)
    default = gls.solve(inst)
    done = int(default.stats["iterations"])
    last = -np.inf
    for limit in (5, 20, done, done + 40, done + 160):
        r = gls.solve(inst, max_iterations=limit, params={"until_limit": True})
        assert r.status is Termination.ITERATION_LIMIT
        assert r.stats["iterations"] <= limit
        assert evaluate(inst, r.path).feasible
        assert r.objective >= last - 1e-12
        last = r.objective
        if limit >= done:
            assert r.objective >= default.objective - 1e-12


def test_until_limit_runs_to_the_time_limit() -> None:
    """With ``until_limit`` a search that would end by itself goes on to its time limit
    and says so; the path stays feasible."""
    inst = random_euclidean(12, seed=4, budget=150.0)
    assert gls.solve(inst).status is Termination.CONVERGED
    r = gls.solve(inst, time_limit=0.3, params={"until_limit": True})
    assert r.status is Termination.TIME_LIMIT
    assert evaluate(inst, r.path).feasible
    assert r.stats["runs"] > gls.solve(inst).stats["runs"]


def test_scatter_removes_nodes_along_the_path_and_keeps_the_rest_in_order() -> None:
    """The scattered removal takes ``ceil(fraction * k)`` visited nodes, keeps the
    others in their order, frees the removed ones and keeps them out of the next local
    search; only the restarts until the limit take it, and only when it is on."""
    inst = random_euclidean(40, seed=2, budget=250.0)
    path = gls.solve(inst).path
    assert path is not None
    state = SearchState(problem_of(inst), path[1:])
    k = state.k
    state.scatter(0.25, np.random.default_rng(3))
    removed = set(state.tabu.tolist())
    assert len(removed) == math.ceil(0.25 * k) and state.k == k - len(removed)
    assert state.seq[: state.k].tolist() == [v for v in path[1:] if v not in removed]
    assert not state.used[list(removed)].any() and state.used[state.seq[: state.k]].all()
    prm = gls.GLSParams().resolve(40, warm=False)
    assert prm.scatter_fraction == 0.0
    assert len(perturbations(state, prm, scatter=True)) == 3  # with the implant
    on = replace(prm, scatter_fraction=0.1)
    assert len(perturbations(state, on, scatter=False)) == 2
    assert len(perturbations(state, on, scatter=True)) == 4
    assert len(perturbations(state, replace(prm, reorder=False), scatter=True)) == 2
    assert len(perturbations(state, replace(prm, implant_max=0), scatter=True)) == 2


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_implant_puts_a_group_in_and_drops_to_the_budget(mode: str, seed: int) -> None:
    """The implant puts unvisited nodes near one another into the path, keeps the other
    visited nodes in their order, and drops visited nodes (freed, kept out of the next
    local search) until the path is within budget, under every end mode and on
    asymmetric costs; the nodes it puts in are dropped last."""
    inst = random_clustered(60, seed=seed, budget=150.0, end_mode=mode, asymmetry=0.3)
    path = gls.solve(inst, max_iterations=30).path
    assert path is not None
    problem = problem_of(inst)
    inner = [v for v in path[1:] if v != problem.tail]
    rng = np.random.default_rng(seed)
    for _ in range(20):
        state = SearchState(problem, inner)
        before = set(inner)
        state.implant(12, rng)
        now = state.seq[: state.k].tolist()
        dropped = set(state.tabu.tolist())
        added = set(now) - before
        group = added | (dropped - before)  # the nodes it put in
        assert len(now) == len(set(now)) and not dropped & set(now)
        assert group and len(group) <= 12 and not group & before
        if dropped - before:  # one it put in is dropped only when no other is left
            assert not set(now) & before
        assert [v for v in now if v in before] == [v for v in inner if v not in dropped]
        assert state.used[now].all() and not state.used[list(dropped)].any()
        assert state.evaluate()[2]
        assert evaluate(inst, to_path(problem, state.seq[: state.k])).feasible


def test_implant_with_nothing_unvisited_leaves_the_path() -> None:
    """With every node visited the implant changes nothing."""
    inst = random_euclidean(8, seed=1, budget=1e6)
    path = gls.solve(inst).path
    assert path is not None and len(path) == 8
    state = SearchState(problem_of(inst), path[1:])
    state.implant(5, np.random.default_rng(0))
    assert state.seq[: state.k].tolist() == list(path[1:]) and state.tabu.size == 0


@pytest.mark.parametrize("seed", range(12))
def test_until_limit_with_the_implant_stays_feasible_and_below_the_optimum(seed: int) -> None:
    """The restarts until the limit (implant included) on small instances of every end
    mode and cost kind: feasible, never above the DP's proven optimum."""
    mode = MODES[seed % 3]
    inst = random_instance(11, mode, "logistic" if seed % 2 else "constant", seed)
    opt = dp.solve(inst)
    r = gls.solve(inst, max_iterations=200, seed=seed, params={"until_limit": True})
    assert r.path is not None and evaluate(inst, r.path).feasible
    assert r.objective <= opt.objective + 1e-9 * max(1.0, abs(opt.objective))


def test_refill_tails_at_least_the_path_tries_every_tail() -> None:
    """``refill_tails`` no smaller than the path is every tail: the same search as the
    automatic choice up to 30 nodes (every tail); a small one is still feasible."""
    inst = random_euclidean(25, seed=4, budget=250.0)
    every = gls.solve(inst)
    assert every.stats["params"]["refill_tails"] is None
    many = gls.solve(inst, params={"refill_tails": 1000})
    assert many.path == every.path and many.stats["iterations"] == every.stats["iterations"]
    few = gls.solve(inst, params={"refill_tails": 1})
    assert evaluate(inst, few.path).feasible


def test_the_whole_tail_removals_reach_half_the_path_where_they_are_sparse() -> None:
    """The automatic ``refill_reach`` is 0.5 where ``refill_tails`` is chosen and sparse
    (a cold start above 30 nodes), else 1: every tail up to 30 nodes and when
    warm-started, and a ``refill_tails`` the caller sets keeps its meaning."""
    assert gls.GLSParams().resolve(40, warm=False).refill_reach == 0.5
    assert gls.GLSParams().resolve(30, warm=False).refill_reach == 1.0
    assert gls.GLSParams().resolve(200, warm=True).refill_reach == 1.0
    assert gls.GLSParams(refill_tails=6).resolve(200, warm=False).refill_reach == 1.0
    assert gls.GLSParams(refill_reach=0.3).resolve(20, warm=False).refill_reach == 0.3
    inst = random_euclidean(60, seed=1, budget=250.0)
    half = gls.solve(inst)
    assert half.stats["params"]["refill_reach"] == 0.5
    whole = gls.solve(inst, params={"refill_reach": 1.0})
    assert evaluate(inst, whole.path).feasible and evaluate(inst, half.path).feasible


_WARM_CHECK = """
import json
from numba.core.registry import CPUDispatcher
from figop_opt import Constant, Exponential, Logistic
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.heuristics import _kernels, exp, gls, op

def signatures():
    return {
        name: len(obj.signatures)
        for name, obj in vars(_kernels).items()
        if isinstance(obj, CPUDispatcher)
    }

first = gls.warm_up()
before = signatures()
again = gls.warm_up()
compile_times = []
for n in (6, 25):
    for mode in ("free", "fixed", "closed"):
        for f in (Constant(), Logistic(1, 50, 10), Exponential(0.5, 50)):
            inst = random_euclidean(n, seed=3, budget=150, frontload=f, end_mode=mode)
            for solver in (gls, op, exp):
                r = solver.solve(inst, max_iterations=60, seed=1)
                compile_times.append(r.stats["compile_time"])
                solver.solve(inst, time_limit=0.05, seed=2, initial=r.path)
print(json.dumps({"first": first, "again": again, "before": before,
                  "after": signatures(), "compile": max(compile_times)}))
"""


def test_warm_up_reaches_every_kernel_a_search_calls() -> None:
    """After :func:`gls.warm_up`, searches in every end mode and family, from scratch and
    warm-started, by iterations and by time, call no kernel that is not ready (a new
    signature would be a compile inside their time limit), and report no compile time.
    Run in a fresh process, so that nothing else has made kernels ready before."""
    import json
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-c", _WARM_CHECK], capture_output=True, text=True, check=True
    )
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["first"] > 0.0
    assert out["again"] == 0.0
    assert out["compile"] == 0.0
    assert out["after"] == out["before"]
    assert any(v > 0 for v in out["before"].values())


@pytest.mark.parametrize("n", [20, 120])
def test_a_limit_spent_before_the_search_still_returns_the_construction(n: int) -> None:
    """A time limit already over when the search starts (1 ns: spent on building the
    problem, as a first call's is on loading the kernels) still gives Insert's whole
    greedy construction, a feasible path of positive objective, not the root alone;
    the same on any machine (the construction has no clock in it)."""
    inst = random_euclidean(n, seed=n, budget=250.0)
    res = gls.solve(inst, time_limit=1e-9, seed=0)
    assert res.status is Termination.TIME_LIMIT
    assert res.path is not None and len(res.path) > 2
    ev = evaluate(inst, res.path)
    assert ev.feasible and ev.objective == pytest.approx(res.objective)
    assert res.objective == pytest.approx(res.stats.construct_objective)  # type: ignore[union-attr]
    again = gls.solve(inst, time_limit=1e-9, seed=1)
    assert again.path == res.path


def test_a_limit_beyond_threadings_longest_wait_starts_no_failing_timer(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """time_limit=1e12 (past threading.TIMEOUT_MAX, 292 years) runs to convergence with
    no exception in any thread; the halt timer's wait used to fail with OverflowError."""
    import threading

    errors: list[BaseException | None] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: errors.append(args.exc_value))
    inst = random_euclidean(12, seed=4)
    res = gls.solve(inst, time_limit=1e12, seed=0)
    assert res.status is Termination.CONVERGED and errors == []


def test_disturb_removes_its_share_up_to_disturb_max() -> None:
    """Disturb removes ``ceil(disturb_fraction * k)`` nodes of a path, a contiguous run,
    but never more than ``disturb_max``; the removed ones are the next search's tabu."""
    inst = random_euclidean(120, seed=4, budget=1e6)
    problem = problem_of(inst)
    seq = list(range(1, 101))
    rng = np.random.default_rng(0)
    for most, removed in ((None, 30), (30, 30), (12, 12), (1000, 30)):
        state = SearchState(problem, seq)
        state.disturb(0.3, rng, most)
        assert state.k == 100 - removed and len(state.tabu) == removed
        kept = state.seq[: state.k].tolist()
        gone = sorted(state.tabu.tolist())
        assert gone == list(range(gone[0], gone[0] + removed))  # one contiguous run
        assert kept == [v for v in seq if v not in set(gone)]
        assert not state.used[gone].any() and state.used[kept].all()
    assert GLSParams().resolve(300, warm=False).disturb_max == 30


def test_nearest_lists_are_each_nodes_nearest_by_the_cheaper_direction() -> None:
    """Replace's granular neighbourhood: row u holds u's NEAREST nearest other nodes by
    min(C[u, v], C[v, u]), cheapest first; small instances get none."""
    from figop_opt.generate import random_clustered
    from figop_opt.heuristics._common import NEAREST, nearest_of

    inst = random_clustered(150, seed=3, asymmetry=0.3)
    costs = np.asarray(inst.costs, dtype=np.float64)
    near = nearest_of(costs)
    assert near.shape == (150, NEAREST)
    sym = np.minimum(costs, costs.T)
    for u in (0, 7, 149):
        row = sym[u].copy()
        row[u] = np.inf
        assert u not in near[u]
        assert np.allclose(np.sort(row)[:NEAREST], row[near[u]])
    assert nearest_of(costs[:50, :50]).shape == (0, 0)


def test_long_paths_stay_feasible_and_evaluated() -> None:
    """On dense clusters the path visits over GRANULAR_LENGTH nodes, where Replace is
    granular and Disturb capped: the result is feasible, its objective the evaluator's,
    and never below the OP baseline with the same seed."""
    from figop_opt.generate import random_clustered

    inst = random_clustered(260, seed=11, budget=200.0, clusters=2, spread=5.0)
    res = gls.solve(inst, seed=0, params={"max_alg": 4, "restarts": 1})
    assert len(res.path) - 1 >= 100
    ev = evaluate(inst, res.path)
    assert ev.feasible and ev.objective == pytest.approx(res.objective, rel=1e-12)
    base = op.solve(inst, seed=0, params={"max_alg": 4, "restarts": 1})
    assert res.objective >= base.objective * (1 - 1e-9)


def _note(seen: list[tuple[tuple[int, ...], float]], path: tuple[int, ...], obj: float) -> None:
    seen.append((path, obj))


@pytest.mark.parametrize(("end", "seed"), [("free", 0), ("closed", 1), ("fixed", 2)])
def test_on_best_is_told_of_each_better_path_as_the_search_runs(end: str, seed: int) -> None:
    """``run``'s ``on_best`` gets every new best path while the search runs: each feasible, scored
    as the evaluator scores it, each better than the one before; the result is at least
    the last one, and an iteration limit keeps the calls the same run to run."""
    from figop_opt.generate import random_clustered

    inst = random_clustered(60, seed=seed, budget=150.0, asymmetry=0.3, end_mode=end)  # type: ignore[arg-type]
    calls: list[list[tuple[tuple[int, ...], float]]] = []
    for _ in range(2):
        seen: list[tuple[tuple[int, ...], float]] = []
        res = gls.run(
            inst, max_iterations=60, seed=0, initial=None, params=None, solver="gls",
            on_best=functools.partial(_note, seen),
        )  # fmt: skip
        calls.append(seen)
        assert seen
        for (_, before), (_, after) in itertools.pairwise(seen):
            assert after > before
        for path, objective in seen:
            ev = evaluate(inst, path)
            assert ev.feasible and ev.objective == pytest.approx(objective, rel=1e-9)
        assert res.objective >= seen[-1][1] * (1 - 1e-12)
    assert calls[0] == calls[1]
    with pytest.raises(TypeError, match="on_best must be a callable"):
        gls.run(inst, seed=0, initial=None, params=None, solver="gls", on_best=3)  # type: ignore[arg-type]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("solver", ["gls", "op", "exp"])
def test_the_search_does_not_depend_on_the_rewards_scale(mode: str, solver: str) -> None:
    """Rewards of 1e-12 and less were all below the kernels' absolute tolerance floor:
    FIG-GLS and its baselines returned the root alone.  Rewards below 1 are now raised
    by a power of two inside the search, so every scale finds the objective of scale 1
    (the same path exactly for scales that are powers of two), and the statistics the
    search reports are in the instance's units."""
    fn = {"gls": gls.solve, "op": op.solve, "exp": exp.solve}[solver]
    base = random_clustered(40, seed=3, budget=120.0, end_mode=mode, asymmetry=0.2)
    rewards = np.asarray(base.rewards)
    one = fn(base, seed=0, max_iterations=400)
    # Raised to the same rewards inside, whatever power of two they were lowered by.
    small = fn(base.replace(rewards=rewards * 2.0**-40), seed=0, max_iterations=400)
    for scale in (2.0**-40, 2.0**-700, 1e-12, 1e-100, 1e-300):
        inst = base.replace(rewards=rewards * scale)
        got = fn(inst, seed=0, max_iterations=400)
        ev = evaluate(inst, got.path)
        assert ev.feasible and len(got.path) > 2
        assert got.objective == pytest.approx(one.objective * scale, rel=1e-6)
        if math.frexp(scale)[0] == 0.5:  # a power of two: the same arithmetic
            assert got.path == small.path
        assert got.stats["construct_objective"] == pytest.approx(
            one.stats["construct_objective"] * scale, rel=1e-6
        )
