"""Greedy: the paper's nearest-frontier planner, extended to a path.

From the root, repeatedly move to the unvisited node of smallest action cost from the
current node among those that keep the path within budget (for a fixed end or a closed
tour: that still leave the direct arc to the end or back to the root within budget),
ties broken by the smaller index.  Nodes with zero reward are not frontiers worth a
visit and are skipped.  The first move is what the paper's greedy planner does; the
rest makes a path that can be scored and compared.  Deterministic: the seed is unused.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from figop_opt.heuristics import _kernels as kern
from figop_opt.heuristics._common import WarmStart, check_args, problem_of, reach_end, to_path
from figop_opt.instance import Instance
from figop_opt.interrupts import stoppable
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import StoppingCriterion, criterion

__all__ = ["GreedyStats", "solve"]


@dataclass(frozen=True, eq=False)
class GreedyStats(Stats):
    """What greedy reports in ``Result.stats``.

    Attributes
    ----------
    moves
        Nodes visited.
    reason
        Why the path is not a greedy one: the fixed end out of reach, or the cheapest
        path to it returned instead.
    """

    moves: int | None = None
    reason: str | None = None


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator = 0,
    initial: Sequence[int] | WarmStart | None = None,
    params: Mapping[str, Any] | None = None,
) -> Result:
    """The greedy nearest-node path.

    Parameters
    ----------
    instance
        The instance.
    stop, time_limit, max_iterations
        The stopping criterion, asked before each move (:func:`figop_opt.stop.criterion`;
        ``max_iterations`` caps the number of moves).
    seed, initial
        Accepted for the common signature and unused: greedy starts afresh each time.
    params
        Must be None or empty (greedy has no parameters).

    Returns
    -------
    Result
        Status ``converged`` (or ``iteration_limit``), or ``infeasible`` when a fixed end
        is out of reach of every path within budget (when only the direct
        arc is over budget, the cheapest path to the end is returned); no bound.

    Raises
    ------
    TypeError, ValueError
        For bad arguments, naming them.
    """
    return _solve(
        instance,
        stop=stop,
        time_limit=time_limit,
        max_iterations=max_iterations,
        seed=seed,
        initial=initial,
        params=params,
    )


def _solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator = 0,
    initial: Sequence[int] | WarmStart | None = None,
    params: Mapping[str, Any] | None = None,
) -> Result:
    """The work of :func:`solve`, whose docstring gives the arguments and the result."""
    t0 = time.perf_counter()
    check_args(instance, time_limit, max_iterations, initial)
    crit = criterion(stop, time_limit, max_iterations, start=t0)
    if params:
        raise ValueError(f"greedy has no parameters, got {dict(params)!r}")
    problem = problem_of(instance, metric=False, near=False)  # no local search
    costs, limit, tail = problem.C, problem.par[kern.P_LIMIT], problem.tail
    free = ~problem.used & (problem.R > 0)
    back = costs[:, tail] if tail >= 0 else np.zeros(problem.n)
    seq: list[int] = []
    if back[problem.root] > limit:
        # Non-metric costs: the end may still be reachable through other nodes.
        reach = reach_end(problem)
        if reach is None:
            return Result.build(
                instance, None, bound=None, status=Termination.INFEASIBLE,
                runtime=time.perf_counter() - t0, solver="greedy",
                solver_version=solver_version(), stats=GreedyStats(reason="fixed end out of reach"),
            )  # fmt: skip
        return Result.build(
            instance, to_path(problem, reach), bound=None, status=Termination.CONVERGED,
            runtime=time.perf_counter() - t0, solver="greedy", solver_version=solver_version(),
            stats=GreedyStats(moves=len(reach), reason="cheapest path to the end"),
        )  # fmt: skip
    cur, spent = problem.root, 0.0
    status = Termination.CONVERGED
    while True:
        if crit(spent):
            status = crit.reason() or Termination.ITERATION_LIMIT
            break
        step = costs[cur]
        ok = free & (spent + step + back <= limit)
        if not ok.any():
            break
        nxt = int(np.flatnonzero(ok)[np.argmin(step[ok])])
        seq.append(nxt)
        free[nxt] = False
        spent += float(step[nxt])
        cur = nxt
    return Result.build(
        instance,
        to_path(problem, seq),
        bound=None,
        status=status,
        runtime=time.perf_counter() - t0,
        solver="greedy",
        solver_version=solver_version(),
        stats=GreedyStats(moves=len(seq)),
    )
