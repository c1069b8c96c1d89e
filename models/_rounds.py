"""The refinement rounds of the certified models (the MILP and CP-SAT), written once.

Both models replace ``F`` by a piecewise-linear over-estimator, so each model's optimum
bounds the true optimum from above.  A round builds the model with the estimator
exact at the arrival costs seen so far, solves it, scores the model's path with the
evaluator, and keeps the best path and the smallest bound.  The certified gap of the
two decides: at most the tolerance, the answer is OPTIMAL; otherwise the next round
adds the arrival costs of the new paths as breakpoints, which makes the estimator
exact where the search goes.  A solver brings what is its own:
how a model is built and solved, and what to do when a round finds no new arrival
cost (:class:`Rounds` leaves that to it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

from figop_opt.instance import Instance
from figop_opt.models._common import BUDGET_SLACK, Graph, arrivals, best_of, certified_gap
from figop_opt.models.pwl import PiecewiseOverEstimator, overestimator
from figop_opt.progress import Progress
from figop_opt.result import Termination
from figop_opt.stop import AnyOf

__all__ = ["RoundSolver", "Rounds"]

#: Two arrival costs closer than this are one breakpoint.
_SAME_POINT = 1e-9


class RoundSolver(Protocol):
    """What a certified model brings to the rounds: how one round is built and solved.

    :meth:`solve_round` builds the model on ``rounds.overestimator(...)``, solves it,
    and hands the path and bound it found to :meth:`Rounds.settle`; it returns the
    final status when the rounds end (OPTIMAL, a limit, an engine's error) and None to
    go on, typically after :meth:`Rounds.fresh` found new breakpoints.
    """

    def solve_round(self, rounds: Rounds, round_no: int) -> Termination | None:
        """Run round ``round_no``; a status to end the rounds, None to go on."""
        ...


class Rounds:
    """The state of a sequence of refinement rounds: the best path and its objective,
    the best bound, the breakpoints of the over-estimator, and the stopping criterion.

    Parameters
    ----------
    instance, graph
        The instance and its arc set.
    stop
        The solver's criterion: asked once per round.
    tolerance
        The certified gap at which the answer is OPTIMAL.
    path, value
        The first incumbent and its objective.
    bound
        A bound known before the first round (``math.inf``: none).
    progress
        Where the incumbent and bound are reported after every change (INFO lines).
    """

    def __init__(
        self,
        instance: Instance,
        graph: Graph,
        stop: AnyOf,
        tolerance: float,
        path: list[int] | None,
        value: float,
        bound: float = math.inf,
        progress: Progress | None = None,
    ) -> None:
        self.progress = progress
        self.instance = instance
        self.graph = graph
        self.stop = stop
        self.tolerance = tolerance
        self.path = path
        self.value = value
        self.bound = bound
        # The first estimator is already exact at the incumbent's arrival costs.
        self.points: list[float] = arrivals(instance, path)
        if progress is not None:
            progress.update(value if path is not None else None, bound, note="start")

    def overestimator(self, segments: int) -> PiecewiseOverEstimator | None:
        """The over-estimator of ``F`` exact at the breakpoints so far (None for a
        constant ``F``, which the models take as it is)."""
        f = self.instance.frontload
        if f.is_constant:
            return None
        top = max(self.instance.budget * (1.0 + BUDGET_SLACK), 1e-9)
        return overestimator(f, 0.0, top, segments, points=self.points)

    def gap(self) -> float | None:
        """The certified gap of the best path and the best bound (None without both)."""
        return certified_gap(self.value, self.bound)

    def tighten(self, bound: float) -> None:
        """Take a valid bound on the true optimum."""
        self.bound = min(self.bound, bound)
        if self.progress is not None:
            self.progress.update(self.value if self.path is not None else None, self.bound)

    def settle(
        self,
        term: Termination,
        path: Sequence[int] | None,
        bound: float | None,
        info: dict[str, Any],
    ) -> Termination | None:
        """Take a round's outcome: the engine's termination, its path (scored here) and
        its bound (valid for the true optimum, or None).  Returns the final status when
        the rounds end: OPTIMAL once the gap is within the tolerance, else the engine's
        termination when it did not solve the model to optimality; None to go on."""
        self.path, self.value = best_of(self.instance, self.path, path)
        if bound is not None and math.isfinite(bound):
            self.tighten(bound)
        elif self.progress is not None and self.path is not None:
            self.progress.update(self.value)
        gap = self.gap()
        info["true_objective"] = None if self.path is None else self.value
        info["certified_gap"] = gap
        if gap is not None and gap <= self.tolerance:
            return Termination.OPTIMAL
        if term is not Termination.OPTIMAL:
            return term
        return None

    def fresh(self, *paths: Sequence[int] | None) -> list[float]:
        """The arrival costs of ``paths`` and of the best path that are not yet
        breakpoints; they become breakpoints."""
        seen = [a for p in (*paths, self.path) for a in arrivals(self.instance, p)]
        new = [a for a in seen if all(abs(a - q) > _SAME_POINT for q in self.points)]
        self.points.extend(new)
        return new

    def run(self, rounds: int, solver: RoundSolver) -> Termination:
        """Run ``solver.solve_round(self, round_no)`` for at most ``rounds`` rounds, or
        until it returns a status or the criterion stops them (its termination)."""
        status = self._run(rounds, solver)
        if self.progress is not None:
            self.progress.update(self.value if self.path is not None else None, self.bound)
        return status

    def _run(self, rounds: int, solver: RoundSolver) -> Termination:
        for round_no in range(rounds):
            if self.stop(self.value):
                return self.stop.reason() or Termination.TIME_LIMIT
            status = solver.solve_round(self, round_no)
            if status is not None:
                return status
        return Termination.ITERATION_LIMIT
