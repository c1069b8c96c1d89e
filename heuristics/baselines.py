"""The paper's GLS baselines: FIG-GLS run on another frontloading function.

- :data:`OP`, OP-GLS: the classic orienteering problem, ``F = 1`` (``Constant()``);
- :data:`EXP`, EXP-GLS: the exponential discount ``F(a) = 0.7 ** (a / 50)``, the
  paper's setting (its Fig. 4a).

Each solves the instance with its own ``F`` and reports the path's objective under the
instance's true ``F`` (so it can be compared with FIG-GLS on the same instance); the
objective under its own ``F`` is in ``stats["own_objective"]``.  The solver registry
runs them as :mod:`figop_opt.heuristics.op` and :mod:`figop_opt.heuristics.exp`, whose
``solve`` is :meth:`Baseline.solve` of the one here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from figop_opt.frontload import PAPER_EXP, Constant, Frontload
from figop_opt.heuristics import gls
from figop_opt.heuristics._common import WarmStart
from figop_opt.instance import Instance
from figop_opt.interrupts import stoppable
from figop_opt.result import Result
from figop_opt.stop import StoppingCriterion

__all__ = ["EXP", "OP", "Baseline", "solve_with"]


def solve_with(
    frontload: Frontload,
    solver: str,
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None,
    max_iterations: int | None,
    seed: int | np.random.Generator,
    initial: Sequence[int] | WarmStart | None,
    params: gls.GLSParams | Mapping[str, Any] | None,
) -> Result:
    """Run FIG-GLS on ``instance`` with ``frontload`` in place of its own ``F``."""
    if not isinstance(instance, Instance):
        raise TypeError(f"instance must be an Instance, got {type(instance).__name__}")
    prm = gls.GLSParams.coerce(params)
    if prm.op_baseline is None:  # a baseline is its own search, not FIG-GLS's
        prm = replace(prm, op_baseline=False)
    own = gls.run(
        instance.replace(frontload=frontload),
        stop=stop,
        time_limit=time_limit,
        max_iterations=max_iterations,
        seed=seed,
        initial=initial,
        params=prm,
        solver=solver,
    )
    stats = gls.GLSStats.from_dict(
        {**own.stats, "own_frontload": frontload.to_dict(), "own_objective": own.objective}
    )
    return Result.build(
        instance,
        None if own.path is None else list(own.path),
        bound=None,
        status=own.status,
        runtime=own.runtime,
        solver=solver,
        solver_version=own.solver_version,
        stats=stats,
    )


@dataclass(frozen=True)
class Baseline:
    """A GLS baseline: FIG-GLS's search on the frontloading function ``frontload``.

    Attributes
    ----------
    name
        The solver's name in results and in the registry.
    frontload
        The ``F`` it optimises in place of the instance's.
    """

    name: str
    frontload: Frontload

    @stoppable
    def solve(
        self,
        instance: Instance,
        *,
        stop: StoppingCriterion | None = None,
        time_limit: float | None = None,
        max_iterations: int | None = None,
        seed: int | np.random.Generator = 0,
        initial: Sequence[int] | WarmStart | None = None,
        params: gls.GLSParams | Mapping[str, Any] | None = None,
    ) -> Result:
        """The baseline's solution of ``instance`` by GLS, scored under the instance's
        ``F``.

        Arguments and result as :func:`figop_opt.heuristics.gls.solve`; the objective
        under the baseline's own ``F`` is ``stats["own_objective"]``.
        """
        return solve_with(
            self.frontload, self.name, instance, stop=stop, time_limit=time_limit,
            max_iterations=max_iterations, seed=seed, initial=initial, params=params,
        )  # fmt: skip


#: OP-GLS, the classic-orienteering baseline: GLS with ``F = 1``.
OP = Baseline("op", Constant())
#: EXP-GLS, the exponential-discount baseline: GLS with ``F(a) = 0.7 ** (a / 50)``.
EXP = Baseline("exp", PAPER_EXP)
