"""EXP-GLS: the exponential-discount baseline, GLS with ``F(a) = 0.7 ** (a / 50)``
(the paper's setting, its Fig. 4a)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from figop_opt.frontload import Exponential
from figop_opt.heuristics._common import WarmStart
from figop_opt.heuristics.baselines import solve_with
from figop_opt.heuristics.gls import GLSParams
from figop_opt.instance import Instance
from figop_opt.result import Result

__all__ = ["FRONTLOAD", "solve"]

#: The baseline's frontloading function.
FRONTLOAD = Exponential(gamma=0.7, k=50.0)


def solve(
    instance: Instance,
    *,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator = 0,
    initial: Sequence[int] | WarmStart | None = None,
    params: GLSParams | Mapping[str, Any] | None = None,
) -> Result:
    """The exponentially discounted solution by GLS, scored under the instance's ``F``.

    Arguments and result as :func:`figop_opt.heuristics.gls.solve`; the EXP objective is
    ``stats["own_objective"]``.
    """
    return solve_with(
        FRONTLOAD, "exp", instance, time_limit=time_limit, max_iterations=max_iterations,
        seed=seed, initial=initial, params=params,
    )  # fmt: skip
