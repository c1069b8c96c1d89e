"""The registry of solvers the command line and the demo can run, by name.

The names are the ones :func:`figop_opt.orchestration.planning.plan` takes.  Each entry names its
module, which is imported when the solver is first run: the models import Pyomo, HiGHS
and OR-Tools and the heuristics numba (about 2 s together), which ``figop --help`` and
the world commands should not pay for.  ``tests/test_floors.py`` checks that every
entry's module exists and follows the one ``solve`` contract.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from figop_opt.instance import Instance
from figop_opt.interrupts import deferred_sigint, interrupted
from figop_opt.progress import line as progress_line
from figop_opt.provenance import provenance
from figop_opt.result import Result, Termination

logger = logging.getLogger(__name__)

__all__ = ["SOLVERS", "SolverInfo", "get_solver"]

SolveFn = Callable[..., Result]


@dataclass(frozen=True)
class SolverInfo:
    """A solver of the package.

    Attributes
    ----------
    name
        The name used on the command line.
    module
        The module whose ``solve`` it is.
    exact
        Whether it proves optimality (and so gives a certified bound).
    description
        One line for ``--help`` and the demo.
    """

    name: str
    module: str
    exact: bool
    description: str

    def solve(self, instance: Instance, **kwargs: Any) -> Result:
        """Run the solver: ``solve(instance, **kwargs)`` of its module, its result with
        its provenance (:func:`figop_opt.provenance.provenance`).

        A solve that an interrupt stopped (:func:`figop_opt.stop.interrupt`: Ctrl-C
        under :func:`figop_opt.stop.run_interruptibly`) has status ``interrupted``,
        with the path and bound the solver had; a proof it completed stays a proof."""
        fn: SolveFn = _import(self.module).solve
        result = fn(instance, **kwargs)
        status = result.status
        if interrupted() and status in _STOPPED:
            status = Termination.INTERRUPTED
        if logger.isEnabledFor(logging.INFO):
            logger.info(
                "%s",
                progress_line(self.name, result.runtime, result.objective, result.bound,
                              status.value),
            )  # fmt: skip
        return replace(result, status=status, provenance=provenance(instance, self.name, **kwargs))


def _import(module: str) -> Any:
    """The solver's module, imported on its first run.  A Ctrl-C during the import is
    acted on once it is over (:func:`figop_opt.interrupts.deferred_sigint`): inside an
    extension module's import (OR-Tools') it would come out as an ``ImportError``, or be
    swallowed by importlib's clean-up.  An ``ImportError`` that a ``KeyboardInterrupt``
    caused all the same is raised as the interrupt it was."""
    try:
        with deferred_sigint():
            return importlib.import_module(module)
    except ImportError as exc:
        if isinstance(exc.__cause__, KeyboardInterrupt) or isinstance(
            exc.__context__, KeyboardInterrupt
        ):
            raise KeyboardInterrupt from exc
        raise


#: The statuses of a solve that stopped before its end: an interrupt turns them into
#: INTERRUPTED (a proof, an infeasibility or an error stays what it is).
_STOPPED = frozenset({Termination.TIME_LIMIT, Termination.ITERATION_LIMIT, Termination.CONVERGED})


SOLVERS: dict[str, SolverInfo] = {
    info.name: info
    for info in (
        SolverInfo(
            "exact",
            "figop_opt.models.portfolio",
            True,
            "exact portfolio: the fastest exact method for the instance, then a fallback",
        ),
        SolverInfo("dp", "figop_opt.models.dp", True, "label-setting DP, exact on the true F"),
        SolverInfo(
            "dssr",
            "figop_opt.models.dssr",
            True,
            "ng-route label search with decremental state-space relaxation, exact",
        ),
        SolverInfo(
            "milp",
            "figop_opt.models.milp",
            True,
            "Pyomo + HiGHS MILP with a piecewise-linear over-estimator of F, certified",
        ),
        SolverInfo(
            "cpsat",
            "figop_opt.models.cpsat",
            True,
            "OR-Tools CP-SAT circuit model, integer-scaled relaxation, certified",
        ),
        SolverInfo(
            "bnc",
            "figop_opt.models.bnc",
            True,
            "branch-and-cut on HiGHS's LP with subtour cuts, certified; F by a staircase",
        ),
        SolverInfo(
            "routing",
            "figop_opt.models.routing",
            False,
            "OR-Tools routing library, node copies per arrival interval (anytime, no bound)",
        ),
        SolverInfo(
            "gls", "figop_opt.heuristics.gls", False, "FIG-GLS, the paper's Algorithm 1 (fast)"
        ),
        SolverInfo("op", "figop_opt.heuristics.op", False, "OP baseline: GLS with F = 1"),
        SolverInfo(
            "exp", "figop_opt.heuristics.exp", False, "EXP baseline: GLS with 0.7 ** (a / 50)"
        ),
        SolverInfo("greedy", "figop_opt.heuristics.greedy", False, "nearest node first"),
    )
}


def get_solver(name: str) -> SolverInfo:
    """The solver called ``name``.

    Raises
    ------
    ValueError
        If there is none, naming the ones there are.
    """
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {name!r}") from None
