"""``figop_opt.models._rounds``: the refinement rounds every certified model runs through
one :class:`RoundSolver` protocol."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from figop_opt import Logistic, Termination, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models._common import build_graph
from figop_opt.models._rounds import Rounds, RoundSolver
from figop_opt.stop import MaxIterations, criterion


@dataclass
class Scripted:
    """A round solver that hands the rounds a scripted path and bound each round."""

    outcomes: list[tuple[list[int] | None, float | None]]
    seen: list[int] = field(default_factory=list)

    def solve_round(self, rounds: Rounds, round_no: int) -> Termination | None:
        self.seen.append(round_no)
        path, bound = self.outcomes[min(round_no, len(self.outcomes) - 1)]
        info: dict[str, Any] = {}
        status = rounds.settle(Termination.OPTIMAL, path, bound, info)
        if status is not None:
            return status
        return None if rounds.fresh(path) else Termination.ITERATION_LIMIT


def _rounds(**kw: Any) -> tuple[Rounds, list[int]]:
    inst = random_euclidean(8, seed=4, budget=150.0, frontload=Logistic(1, 50, 10))
    graph = build_graph(inst)
    path = [inst.root]
    value = evaluate(inst, path).objective
    return Rounds(inst, graph, kw.pop("stop", criterion(time_limit=60)), 1e-4, path,
                  value, **kw), path  # fmt: skip


def test_a_bound_at_the_incumbent_proves_it() -> None:
    rounds, path = _rounds()
    solver = Scripted([(path, rounds.value)])
    typed: RoundSolver = solver  # the protocol, checked by mypy
    assert rounds.run(10, typed) is Termination.OPTIMAL
    assert solver.seen == [0]
    assert rounds.gap() == 0.0


def test_the_best_path_and_the_smallest_bound_are_kept() -> None:
    rounds, path = _rounds()
    inst = rounds.instance
    better = [inst.root, *sorted(rounds.graph.nodes)[:1]]
    v_better = evaluate(inst, better).objective
    assert v_better > rounds.value
    solver = Scripted([(better, 10 * v_better), (path, 5 * v_better), (None, 20 * v_better)])
    status = rounds.run(3, solver)
    assert rounds.path == better and rounds.value == v_better
    assert rounds.bound == 5 * v_better
    assert status in (Termination.ITERATION_LIMIT,)


def test_breakpoints_grow_with_the_arrival_costs_met() -> None:
    rounds, _ = _rounds()
    inst = rounds.instance
    other = [inst.root, *sorted(rounds.graph.nodes)[:2]]
    before = list(rounds.points)
    new = rounds.fresh(other)
    assert new and set(before) <= set(rounds.points)
    assert rounds.fresh(other) == []  # the same costs again: nothing new
    est = rounds.overestimator(8)
    assert est is not None
    for a in new:
        assert abs(float(est(a)) - inst.frontload(a)) < 1e-9


def test_a_constant_f_needs_no_estimator() -> None:
    rounds, _ = _rounds()
    flat = Rounds(rounds.instance.replace(frontload=Logistic(0.0, 50, 10)), rounds.graph,
                  criterion(time_limit=60), 1e-4, None, -math.inf)  # fmt: skip
    assert (flat.overestimator(8) is None) == flat.instance.frontload.is_constant


def test_the_criterion_stops_the_rounds() -> None:
    rounds, path = _rounds(stop=criterion(MaxIterations(2)))
    seen: list[int] = []

    class Forever:
        def solve_round(self, r: Rounds, round_no: int) -> Termination | None:
            seen.append(round_no)
            r.settle(Termination.OPTIMAL, path, None, {})
            return None

    assert rounds.run(100, Forever()) is Termination.ITERATION_LIMIT
    assert seen == [0, 1]


def test_a_round_limit_ends_with_iteration_limit() -> None:
    rounds, _ = _rounds()

    class Forever:
        calls = 0

        def solve_round(self, r: Rounds, round_no: int) -> Termination | None:
            Forever.calls += 1
            return None

    assert rounds.run(4, Forever()) is Termination.ITERATION_LIMIT
    assert Forever.calls == 4
