"""The paper's GLS baselines: FIG-GLS run on another frontloading function.

Each solves the instance with its own ``F`` and reports the path's objective under the
instance's true ``F`` (so it can be compared with FIG-GLS on the same instance); the
objective under its own ``F`` is in ``stats["own_objective"]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from figop_opt.frontload import Frontload
from figop_opt.heuristics import gls
from figop_opt.heuristics._common import WarmStart
from figop_opt.instance import Instance
from figop_opt.result import Result
from figop_opt.stop import StoppingCriterion

__all__ = ["solve_with"]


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
