"""With F = 1 and the fixed end, MILP and CP-SAT reproduce the published Tsiligirides
set 2 optima (../shared/data/op; skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_io import TSILIGIRIDES_2

from figop_opt.io import read_instance
from figop_opt.models import cpsat, milp


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cpsat", "milp"])
@pytest.mark.parametrize(("budget", "optimum"), sorted(TSILIGIRIDES_2.items()))
def test_tsiligirides_set_2(op_data: Path, method: str, budget: int, optimum: int) -> None:
    """The proven optimum equals the published value at every budget."""
    inst = read_instance(op_data / "Tsiligirides_2" / f"tsiligirides_problem_2_budget_{budget}.txt")
    solve = {"cpsat": cpsat.solve, "milp": milp.solve}[method]
    res = solve(inst, time_limit=300)
    assert res.is_optimal
    assert res.objective == pytest.approx(optimum, abs=1e-9)
