"""Typed statistics: every solver reports its own documented dataclass, read as a mapping,
written to JSON and read back equal."""

from __future__ import annotations

import dataclasses

import pytest

from figop_opt import Result
from figop_opt.generate import random_euclidean
from figop_opt.orchestration.solvers import SOLVERS
from figop_opt.stats import Stats


@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_solver_reports_typed_stats(name: str) -> None:
    inst = random_euclidean(8, seed=2, budget=120.0)
    # The routing search always runs to its limit; the others stop by themselves.
    res = SOLVERS[name].solve(inst, time_limit=1.0 if name == "routing" else 20.0)
    stats = res.stats
    assert isinstance(stats, Stats) and dataclasses.is_dataclass(stats), type(stats)
    doc = type(stats).__doc__ or ""
    for f in dataclasses.fields(stats):
        documented = f.name in doc or any(
            f.name in (base.__doc__ or "") for base in type(stats).__mro__
        )
        assert documented, f"{type(stats).__name__}.{f.name} is not documented"
    assert dict(stats) == stats.to_dict() and all(v is not None for v in stats.values())
    back = Result.from_json(res.to_json())
    assert back.stats == stats
    assert res.solver_version.startswith("figop-opt ")


def test_a_field_left_none_is_not_in_the_mapping() -> None:
    from figop_opt.heuristics.greedy import GreedyStats

    s = GreedyStats(moves=3)
    assert "reason" not in s and s["moves"] == 3 and s.get("reason") is None
    with pytest.raises(KeyError):
        s["reason"]
    with pytest.raises(ValueError, match="unknown GreedyStats field"):
        GreedyStats.from_dict({"speed": 1})
