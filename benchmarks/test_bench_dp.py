"""pytest-benchmark timings of the DP on fixed ``figop random`` instances.

Run:  pytest benchmarks/test_bench_dp.py --benchmark-columns=min,median,max,rounds
"""

from __future__ import annotations

import pytest

from figop_opt.generate import random_euclidean
from figop_opt.models import dp


@pytest.mark.parametrize(("n", "budget", "seed"), [(16, 150.0, 0), (20, 150.0, 0), (20, 250.0, 0)])
def test_dp_to_optimum(benchmark, n: int, budget: float, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Wall time of dp.solve to a proven optimum."""
    inst = random_euclidean(n, seed=seed, budget=budget)
    res = benchmark.pedantic(dp.solve, args=(inst,), rounds=5, iterations=1, warmup_rounds=1)
    assert res.is_optimal
