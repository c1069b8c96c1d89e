"""HiGHS through Pyomo for :mod:`figop_opt.models.milp`: its terminations, the root LP
rounds of connectivity cuts, a warm start, and cancelling a run at an interrupt.

Pyomo's ``highs`` interface (``pyomo.contrib.solver``) keeps a persistent
``highspy.Highs`` object; the warm start and the cancelling reach it through Pyomo's
private attributes, and never let a change there break a solve.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib.metadata import version
from typing import Any

import highspy
import numpy as np
import pyomo.environ as pyo
from pyomo.contrib.solver.common.factory import SolverFactory
from pyomo.contrib.solver.common.results import SolutionStatus as PyoSolutionStatus
from pyomo.contrib.solver.common.results import TerminationCondition as TC  # noqa: N817

from figop_opt.interrupts import interrupted, on_interrupt, passed
from figop_opt.models._common import (
    Graph,
    decode_successors,
)
from figop_opt.models._milp_model import (
    Cut,
    add_cuts,
    connectivity_cuts,
    set_path_values,
)
from figop_opt.models.pwl import PiecewiseOverEstimator
from figop_opt.result import Termination, solver_version

__all__ = [
    "HANDOVER",
    "HAS_SOLUTION",
    "cancellable",
    "highs_version",
    "map_termination",
    "root_cuts",
    "set_warm_start",
    "start_misread",
    "successors",
]

logger = logging.getLogger(__name__)


#: Every Pyomo termination condition and what it means here.  ``None`` marks the
#: conditions after which the round's solution and bound are used as they are.
_TERMINATION: dict[TC, Termination] = {
    TC.convergenceCriteriaSatisfied: Termination.OPTIMAL,
    TC.maxTimeLimit: Termination.TIME_LIMIT,
    TC.iterationLimit: Termination.ITERATION_LIMIT,
    TC.objectiveLimit: Termination.ITERATION_LIMIT,
    TC.minStepLength: Termination.ERROR,
    TC.unbounded: Termination.ERROR,
    TC.provenInfeasible: Termination.INFEASIBLE,
    TC.locallyInfeasible: Termination.INFEASIBLE,
    TC.infeasibleOrUnbounded: Termination.INFEASIBLE,
    TC.error: Termination.ERROR,
    TC.interrupted: Termination.INTERRUPTED,
    TC.licensingProblems: Termination.ERROR,
    TC.emptyModel: Termination.ERROR,
    TC.unknown: Termination.ERROR,
}


def map_termination(condition: Any) -> Termination:
    """The Result vocabulary's name for a Pyomo termination condition.

    Raises
    ------
    RuntimeError
        For a condition this module does not know, naming it.
    """
    try:
        return _TERMINATION[condition]
    except (KeyError, TypeError):
        raise RuntimeError(f"unknown Pyomo/HiGHS termination condition {condition!r}") from None


#: The time Pyomo takes to hand a model to HiGHS, as a multiple of the time it took to
#: build it, with a margin (measured: 15 s after 6 s at n = 320).
HANDOVER = 3.0


class _QuietCancel(logging.Filter):
    """Drops Pyomo's "unhandled status kInterrupt" warning after an interrupt cancelled
    HiGHS (:func:`_canceller`): the stop is asked for, and the result says so."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not (interrupted() and "kInterrupt" in record.getMessage())


def root_cuts(
    model: pyo.ConcreteModel, graph: Graph, rounds: int, deadline: float
) -> tuple[list[Cut], float | None]:
    """Separate connectivity cuts on the LP relaxation in rounds; the cuts found and
    the last LP value (None if no LP was solved)."""
    binaries = [v for v in model.component_data_objects(pyo.Var) if v.is_binary()]
    for var in binaries:
        var.domain = pyo.UnitInterval
    found: list[Cut] = []
    value = None
    opt = SolverFactory("highs")  # persistent: later rounds only add the new rows
    try:
        for _ in range(rounds):
            remaining = deadline - time.perf_counter()
            if remaining <= 0 or passed(deadline):
                break
            with cancellable(opt):
                res = opt.solve(
                    model,
                    load_solutions=False,
                    raise_exception_on_nonoptimal_result=False,
                    time_limit=None if math.isinf(remaining) else remaining,
                )
            if res.termination_condition is not TC.convergenceCriteriaSatisfied:
                break
            value = res.incumbent_objective
            res.solution_loader.load_vars([*model.x.values(), *model.y.values()])
            x = {a: float(pyo.value(model.x[a])) for a in model.A}
            y = {v: float(pyo.value(model.y[v])) for v in model.N}
            cuts = connectivity_cuts(graph, x, y)
            if not cuts:
                break
            add_cuts(model, cuts)
            found.extend(cuts)
    finally:
        for var in binaries:
            var.domain = pyo.Binary
    return found, value


def set_warm_start(
    opt: Any,
    model: pyo.ConcreteModel,
    graph: Graph,
    pwl: PiecewiseOverEstimator | None,
    path: Sequence[int],
) -> bool:
    """Hand HiGHS a full starting solution (the path's values of every variable)."""
    try:
        if not set_path_values(model, graph, pwl, path):
            return False
        opt.set_instance(model)
        highs = opt._solver_model  # the persistent highspy.Highs object (private API)
        var_map = opt._pyomo_var_to_solver_var_map
        full = np.zeros(highs.getNumCol())
        for var in model.component_data_objects(pyo.Var, active=True):
            col = var_map.get(id(var))
            if col is not None and var.value is not None:
                full[col] = float(var.value)
        sol = highspy.HighsSolution()
        sol.col_value = full.tolist()
        sol.value_valid = True
        return bool(highs.setSolution(sol) == highspy.HighsStatus.kOk)
    except Exception as exc:  # a private interface: never let it break a solve
        logger.debug("milp: warm start not set (%s)", exc)
        return False


def _canceller(opt: Any) -> Callable[[], None]:
    """What stops the HiGHS run behind ``opt`` at an interrupt: ``cancelSolve`` of its
    persistent ``highspy.Highs`` object (private API), which Pyomo makes interruptible
    before every run (``HandleKeyboardInterrupt``, HiGHS 1.8 on).  Without that
    interface an interrupt waits for HiGHS's own time limit."""

    def cancel() -> None:
        highs = getattr(opt, "_solver_model", None)
        if highs is not None and hasattr(highs, "cancelSolve"):
            highs.cancelSolve()

    return cancel


@contextmanager
def cancellable(opt: Any) -> Iterator[None]:
    """Within the block (a HiGHS run of ``opt``), an interrupt
    (:func:`figop_opt.stop.interrupt`) cancels HiGHS.

    highspy runs HiGHS in a thread of its own and, called in the main thread, catches
    a Ctrl-C itself: it cancels the run, prints to stdout and returns, so the caller
    (``figop demo``, a script) would never see the Ctrl-C and would go on to its next
    solve.  :func:`solve` is :func:`figop_opt.stop.stoppable`: in the main thread it
    runs in a worker, where the Ctrl-C reaches the caller instead."""
    with on_interrupt(_canceller(opt)):
        yield


HAS_SOLUTION = (PyoSolutionStatus.feasible, PyoSolutionStatus.optimal)


def successors(model: pyo.ConcreteModel, res: Any) -> dict[int, int]:
    """The successor map of HiGHS's solution."""
    res.solution_loader.load_vars([model.x[a] for a in model.A])
    return decode_successors(list(model.A), [pyo.value(model.x[a]) for a in model.A])


def start_misread(model: pyo.ConcreteModel, res: Any) -> bool:
    """Whether HiGHS's incumbent value disagrees with the objective of its solution."""
    if res.solution_status not in (PyoSolutionStatus.feasible, PyoSolutionStatus.optimal):
        return False
    if res.incumbent_objective is None or not math.isfinite(res.incumbent_objective):
        return False
    claimed = float(res.incumbent_objective)
    res.solution_loader.load_vars(list(model.z.values()))
    actual = sum(float(pyo.value(v)) for v in model.z.values())
    return abs(actual - claimed) > 1e-6 * max(abs(claimed), abs(actual))


def highs_version() -> str:
    return solver_version(f"HiGHS {version('highspy')}", f"Pyomo {version('pyomo')}")


logging.getLogger("pyomo.contrib.solver.solvers.highs").addFilter(_QuietCancel())
