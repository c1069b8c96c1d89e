"""OP-GLS: the classic-orienteering baseline, GLS with ``F = 1`` (``Constant()``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from figop_opt.frontload import Constant
from figop_opt.heuristics._common import WarmStart
from figop_opt.heuristics.baselines import solve_with
from figop_opt.heuristics.gls import GLSParams
from figop_opt.instance import Instance
from figop_opt.result import Result
from figop_opt.stop import StoppingCriterion, stoppable

__all__ = ["FRONTLOAD", "solve"]

#: The baseline's frontloading function.
FRONTLOAD = Constant()


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator = 0,
    initial: Sequence[int] | WarmStart | None = None,
    params: GLSParams | Mapping[str, Any] | None = None,
) -> Result:
    """The classic-OP solution of the instance by GLS, scored under the instance's ``F``.

    Arguments and result as :func:`figop_opt.heuristics.gls.solve`; the OP objective is
    ``stats["own_objective"]``.
    """
    return solve_with(
        FRONTLOAD, "op", instance, stop=stop, time_limit=time_limit, max_iterations=max_iterations,
        seed=seed, initial=initial, params=params,
    )  # fmt: skip
