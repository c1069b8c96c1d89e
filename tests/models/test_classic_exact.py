"""With F = 1 and the fixed end, MILP, CP-SAT and the label search reproduce the
published Tsiligirides set 2 optima, and the label search proves Chao budgets where
CP-SAT's bound stalls (instances/sources/op)."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import TSILIGIRIDES_2

from figop_opt.io import read_instance
from figop_opt.models import cpsat, dssr, milp

#: Budgets left out for the MILP (6-7 s each; the suite's time):
#: ``benchmarks/study_exact_speed.py --classic --methods milp`` runs every budget.
_MILP_SKIPS = (27, 30, 38)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("method", "budget", "optimum"),
    [
        (method, budget, optimum)
        for method in ("cpsat", "milp", "dssr")
        for budget, optimum in sorted(TSILIGIRIDES_2.items())
        if method != "milp" or budget not in _MILP_SKIPS
    ],
)
def test_tsiligirides_set_2(op_data: Path, method: str, budget: int, optimum: int) -> None:
    """The proven optimum equals the published value at every budget."""
    inst = read_instance(op_data / "Tsiligirides_2" / f"tsiligirides_problem_2_budget_{budget}.txt")
    solve = {"cpsat": cpsat.solve, "milp": milp.solve, "dssr": dssr.solve}[method]
    res = solve(inst, time_limit=300)
    assert res.is_optimal
    assert res.objective == pytest.approx(optimum, abs=1e-9)


#: Chao budgets CP-SAT did not prove in 60 s (benchmarks/README.md), with the optima
#: CP-SAT proved given more time (Chao 64, 35) or the label search proved.
CHAO_HARD = {
    ("ChaoSet_64", "set_64_1_35.txt"): 576.0,
    ("ChaoSet_66", "set_66_1_025.txt"): 290.0,
    ("ChaoSet_66", "set_66_1_065.txt"): 980.0,
}


@pytest.mark.slow
@pytest.mark.parametrize(("folder", "name"), sorted(CHAO_HARD))
def test_label_search_proves_hard_chao(op_data: Path, folder: str, name: str) -> None:
    """The label search proves the optimum; its path is feasible, its bound certified."""
    inst = read_instance(op_data / folder / name)
    res = dssr.solve(inst, time_limit=300)
    assert res.is_optimal
    assert res.objective == pytest.approx(CHAO_HARD[folder, name], abs=1e-9)
    assert res.bound == pytest.approx(res.objective, abs=1e-9)
