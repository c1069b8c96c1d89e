"""The Result type: objective from the evaluator, gap, statuses and the JSON round trip."""

from __future__ import annotations

import pytest

from figop_opt import Result, SolutionStatus, Termination, evaluate
from figop_opt.generate import random_euclidean


def test_build_takes_objective_from_evaluator() -> None:
    """Result.build scores the path with the evaluator, whatever the solver believed."""
    inst = random_euclidean(6, seed=0, budget=400.0)
    res = Result.build(
        inst, [0, 2, 1], bound=100.0, status=Termination.TIME_LIMIT, runtime=0.5, solver="x"
    )
    assert res.objective == evaluate(inst, [0, 2, 1]).objective
    assert res.solution is SolutionStatus.FEASIBLE
    assert res.gap == pytest.approx((100.0 - res.objective) / 100.0)


def test_build_rejects_an_infeasible_path() -> None:
    """An infeasible path from a solver is a bug: ValueError naming the solver and reason."""
    inst = random_euclidean(6, seed=0, budget=1.0)
    with pytest.raises(ValueError, match="solver 'x' returned an infeasible path"):
        Result.build(
            inst, [0, 1, 2], bound=None, status=Termination.CONVERGED, runtime=0, solver="x"
        )


def test_build_rejects_a_bound_below_its_own_path() -> None:
    """A bound well below the path's own objective is invalid; round-off is absorbed."""
    inst = random_euclidean(6, seed=0, budget=300.0)
    obj = evaluate(inst, [0, 1]).objective
    with pytest.raises(ValueError, match="below the objective"):
        Result.build(inst, [0, 1], bound=obj - 1, status=Termination.OPTIMAL, runtime=0, solver="x")
    res = Result.build(
        inst, [0, 1], bound=obj * (1 - 1e-12), status=Termination.OPTIMAL, runtime=0, solver="x"
    )
    assert res.bound == res.objective and res.gap == 0.0


def test_no_solution() -> None:
    """Without a path: no objective, no gap, solution status NONE."""
    inst = random_euclidean(3, seed=0)
    res = Result.build(inst, None, bound=None, status=Termination.INFEASIBLE, runtime=0, solver="x")
    assert res.objective is None and res.gap is None and res.solution is SolutionStatus.NONE
    assert not res.has_solution


def test_gap_with_zero_bound() -> None:
    """A zero bound and zero objective give a zero gap, not a division error."""
    inst = random_euclidean(3, seed=0, budget=0.001)
    res = Result.build(inst, [0], bound=0.0, status=Termination.OPTIMAL, runtime=0, solver="x")
    assert res.gap == 0.0


def test_json_round_trip() -> None:
    """to_json / from_json gives an equal result, stats included."""
    inst = random_euclidean(6, seed=0)
    res = Result.build(
        inst,
        [0, 3],
        bound=50.0,
        status=Termination.TIME_LIMIT,
        runtime=1.25,
        solver="dp",
        solver_version="0.1",
        stats={"labels": 3, "nested": {"a": [1, 2]}},
    )
    back = Result.from_json(res.to_json())
    assert back == res and back.stats["nested"] == {"a": [1, 2]}
    assert back.to_dict()["gap"] == res.gap


GOOD = {
    "format": "figop-result", "version": 1, "solver": "dp", "status": "optimal",
    "solution": "optimal", "path": [0, 2, 1], "objective": 3.0, "bound": 3.0,
    "runtime": 0.1, "stats": {},
}  # fmt: skip


def test_good_result_dict_reads() -> None:
    assert Result.from_dict(GOOD).path == (0, 2, 1)


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"format": "figop-instance"}, "not a figop result"),
        ({"format": "figop-result", "version": 3}, "field 'version' must be 1, got 3"),
        ({"format": "figop-result", "version": 1}, "lacks field"),
        ({**GOOD, "path": [0, 2.7, -3]}, r"field 'path\[1\]' must be a node index, got 2.7"),
        ({**GOOD, "path": [0, True]}, r"field 'path\[1\]' must be a node index"),
        ({**GOOD, "path": "0,1"}, "field 'path' must be a list"),
        ({**GOOD, "objective": float("nan")}, "field 'objective' must be a finite number"),
        ({**GOOD, "objective": "3"}, "field 'objective' must be a finite number"),
        ({**GOOD, "runtime": -1.0}, "field 'runtime' must be >= 0"),
        ({**GOOD, "status": "done"}, "field 'status' is not a known status"),
        ({**GOOD, "solution": "best"}, "field 'solution' is not a known"),
        ({**GOOD, "bound": None, "solution": "optimal"}, "field 'bound' is missing"),
        ({**GOOD, "path": None}, "disagree"),
        ({**GOOD, "stats": [1]}, "field 'stats' must be an object"),
        ({**GOOD, "solver": 3}, "field 'solver' must be a string"),
    ],
)
def test_from_dict_rejects_bad_data(data, fragment) -> None:  # type: ignore[no-untyped-def]
    """Reading a result validates its envelope and fields."""
    with pytest.raises(ValueError, match=fragment):
        Result.from_dict(data)


def test_stats_must_be_json() -> None:
    """Non-serialisable stats are rejected at construction."""
    with pytest.raises(TypeError, match="stats"):
        Result(
            None,
            None,
            None,
            Termination.ERROR,
            SolutionStatus.NONE,
            0.0,
            "x",
            stats={"f": object()},
        )


def test_summary_mentions_every_field() -> None:
    """The summary shows objective, bound, gap, status, runtime and path."""
    inst = random_euclidean(6, seed=0)
    text = Result.build(
        inst, [0, 3], bound=50.0, status=Termination.TIME_LIMIT, runtime=1.25, solver="dp"
    ).summary()
    for word in ("objective", "bound", "gap", "status", "runtime", "path", "0,3", "time_limit"):
        assert word in text


def test_summary_shows_a_compile_time_only_when_there_was_one() -> None:
    """The numba compile time, part of the runtime, gets its own line when positive."""
    inst = random_euclidean(6, seed=0)

    def summary(stats: dict[str, float]) -> str:
        return Result.build(
            inst, [0, 3], bound=None, status=Termination.CONVERGED, runtime=0.5,
            solver="gls", stats=stats,
        ).summary()  # fmt: skip

    assert "compile    21.500 s" in summary({"compile_time": 21.5})
    assert "compile" not in summary({"compile_time": 0.0})
    assert "compile" not in summary({})


def test_a_forged_result_file_is_refused() -> None:
    """from_dict refuses a bound below the objective, an infeasible result with a path,
    and a status and a solution that disagree about a proof, naming the fields."""
    from figop_opt.generate import random_euclidean
    from figop_opt.models import dp

    good = dp.solve(random_euclidean(8, seed=1)).to_dict()
    Result.from_dict(good)
    forged = [
        ({"bound": good["objective"] * 0.5}, "below field 'objective'"),
        ({"status": "infeasible", "solution": "feasible"}, "'infeasible'"),
        ({"status": "optimal", "solution": "feasible"}, "disagree"),
        ({"status": "time_limit", "solution": "optimal"}, "disagree"),
    ]
    for change, match in forged:
        with pytest.raises(ValueError, match=match):
            Result.from_dict({**good, **change})
