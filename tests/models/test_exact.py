"""Every exact model against the DP reference on seeded random instances (the full
300-instance study is benchmarks/study_exact_vs_dp.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from helpers import random_instance

from figop_opt import Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import cpsat, dp, milp

SOLVERS = {"milp": milp.solve, "cpsat": cpsat.solve}

CASES = [
    (name, n, mode, family, seed)
    for name in SOLVERS
    for n in (4, 5, 7)
    for mode in ("free", "fixed", "closed")
    for family in ("logistic", "exponential", "constant")
    for seed in (0, 1)
]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "n", "mode", "family", "seed"), CASES)
def test_exact_matches_dp(name: str, n: int, mode: str, family: str, seed: int) -> None:
    """OPTIMAL answers equal the DP optimum within the certified tolerance (1e-4), every
    bound is at least the optimum, paths are feasible and scored by the evaluator."""
    instance = random_instance(n, mode, family, 7919 * n + seed)
    ref = dp.solve(instance)
    res = SOLVERS[name](instance, time_limit=60)
    if ref.path is None:
        assert res.path is None and res.status is Termination.INFEASIBLE
        return
    assert res.path is not None and res.objective is not None and res.bound is not None
    assert evaluate(instance, res.path).feasible
    assert res.objective == evaluate(instance, res.path).objective
    assert res.bound >= ref.objective * (1 - 1e-12)
    assert res.objective <= ref.objective * (1 + 1e-12) + 1e-12
    assert res.status is Termination.OPTIMAL
    assert res.gap is not None and res.gap <= 1e-4
    assert res.objective >= ref.objective * (1 - 1e-4)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_warm_start_never_worse(name: str) -> None:
    """Given a feasible path and almost no time, the result is at least that path."""
    inst = random_euclidean(16, seed=3, budget=150.0)
    start = [0, 1, 2, 3]
    while not evaluate(inst, start).feasible:
        start.pop()
    base = evaluate(inst, start).objective
    res = SOLVERS[name](inst, time_limit=0.3, initial=start)
    assert res.objective is not None and res.objective >= base


@pytest.mark.parametrize("name", list(SOLVERS))
def test_short_time_limit_gives_valid_bound(name: str) -> None:
    """Stopped by time: a feasible path and a bound at least the true optimum."""
    inst = random_euclidean(20, seed=1, budget=250.0)
    ref = dp.solve(inst)
    res = SOLVERS[name](inst, time_limit=1.0)
    assert res.status in (Termination.TIME_LIMIT, Termination.OPTIMAL)
    assert res.path is not None and evaluate(inst, res.path).feasible
    assert res.bound is None or res.bound >= ref.objective * (1 - 1e-12)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_negative_time_limit(name: str) -> None:
    """A negative time limit raises ValueError naming it."""
    with pytest.raises(ValueError, match="time_limit"):
        SOLVERS[name](random_euclidean(4, seed=0), time_limit=-1.0)


@pytest.mark.parametrize("name", ["milp", "cpsat", "dssr", "exact"])
def test_compile_time_reported_apart(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every exact solver that may run FIG-GLS makes its kernels ready first, without
    waiting for a compile (:func:`gls.prepare` at once), and reports the seconds in
    ``stats["compile_time"]`` (here a stand-in's 12.5)."""
    from figop_opt.heuristics import gls
    from figop_opt.models import dssr, solve_exact

    calls: list[float] = []

    def fake_prepare(deadline: float) -> tuple[bool, float]:
        calls.append(deadline)
        return True, 12.5

    monkeypatch.setattr(gls, "prepare", fake_prepare)
    solve = {"milp": milp.solve, "cpsat": cpsat.solve, "dssr": dssr.solve}.get(name)
    inst = random_euclidean(6, seed=2, budget=150.0)
    res = solve(inst, time_limit=10) if solve else solve_exact(inst, 10)
    assert res.stats["compile_time"] == 12.5
    assert calls and calls[0] <= time.perf_counter()  # no wait: the deadline is now


@pytest.mark.parametrize("scale", [1e-20, 1e-200, 1e20])
def test_proofs_are_relative_at_every_reward_scale(scale: float) -> None:
    """A proof means a relative gap within the tolerance whatever the rewards' scale: a
    zero objective under a bound of 1e-18 is no proof (an absolute floor made it one),
    and a generous run proves the optimum the DP finds."""
    from figop_opt.models import dssr, solve_exact
    from figop_opt.result import certified_gap

    assert certified_gap(0.0, 2.4e-18) == 1.0 and certified_gap(0.0, 0.0) == 0.0
    base = random_euclidean(10, seed=2)
    inst = base.replace(rewards=np.asarray(base.rewards) * scale)
    quick = solve_exact(inst, 0.0)
    assert quick.status is not Termination.OPTIMAL or quick.gap <= 1e-4
    truth = dp.solve(inst, time_limit=600).objective
    for res in (solve_exact(inst, 600.0), dssr.solve(inst, time_limit=600)):
        assert res.status is Termination.OPTIMAL and res.gap <= 1e-4
        assert res.objective == pytest.approx(truth, rel=1e-4)
