"""The OP and EXP baselines: GLS on their own F, scored on the instance's."""

from __future__ import annotations

import pytest

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import (
    exp,
    op,
)


def test_baselines_use_their_own_frontload() -> None:
    """OP optimizes F = 1 and EXP 0.7 ** (a/50); both are scored on the instance's F."""
    inst = random_euclidean(20, seed=4, budget=250.0)
    res = op.solve(inst)
    assert res.stats["own_frontload"] == {"type": "constant"}
    assert res.objective == pytest.approx(evaluate(inst, res.path).objective)
    res = exp.solve(inst)
    assert res.stats["own_frontload"] == {"type": "exponential", "gamma": 0.7, "k": 50.0}
