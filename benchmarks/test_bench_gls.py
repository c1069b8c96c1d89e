"""pytest-benchmark timings of FIG-GLS with default params on ``figop random`` instances.

Run:  pytest benchmarks/test_bench_gls.py --benchmark-columns=min,median,max,rounds

Targets (heuristics issue, this 2-core machine, median): n = 20 at most 20 ms, n = 50 at
most 100 ms, n = 200 at most 2 s; a warm-started replan at n = 50 (the previous plan
plus 3 new nodes) at most 30 ms.  Each case runs on seeds 0-4 (one benchmark per seed),
so the table shows the spread over instances as well as over repeats.
"""

from __future__ import annotations

import numpy as np
import pytest

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import WarmStart, gls, path_keys

SEEDS = range(5)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("n", [20, 50, 200])
def test_gls_cold(benchmark, n: int, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Wall time of gls.solve from scratch (default params, budget 150)."""
    inst = random_euclidean(n, seed=seed)
    rounds = 3 if n == 200 else 10
    res = benchmark.pedantic(gls.solve, args=(inst,), rounds=rounds, iterations=1, warmup_rounds=1)
    assert evaluate(inst, res.path).feasible


def _replan_case(seed: int) -> tuple[object, WarmStart]:
    """Episode t-1 has 47 of the 50 nodes; episode t adds 3 new keys (and moves no
    node), so the previous plan maps onto it and the 3 new nodes go to the front."""
    full = random_euclidean(50, seed=seed).replace(keys=tuple(range(1000, 1050)))
    rng = np.random.default_rng(seed)
    fresh = sorted(int(v) for v in rng.choice(np.arange(1, 50), size=3, replace=False))
    keep = [v for v in range(50) if v not in fresh]
    old = full.replace(
        costs=full.costs[np.ix_(keep, keep)],
        rewards=full.rewards[keep],
        coords=full.coords[keep],
        keys=tuple(full.keys[v] for v in keep),
    )
    prev = gls.solve(old)
    return full, WarmStart(path_keys(old, prev.path), new=[full.keys[v] for v in fresh])


@pytest.mark.parametrize("seed", SEEDS)
def test_gls_warm_replan(benchmark, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Wall time of a warm-started replan at n = 50 with 3 new nodes."""
    inst, warm = _replan_case(seed)
    res = benchmark.pedantic(
        gls.solve, args=(inst,), kwargs={"initial": warm}, rounds=10, iterations=1, warmup_rounds=1
    )
    assert evaluate(inst, res.path).feasible
