"""The exact portfolio: the fastest exact method for an instance, with a fallback.

The choice is measured, not guessed (``benchmarks/README.md``, "Exact solvers"):

- with a frontloading ``F`` (logistic, exponential) the DP proves every ``figop random``
  instance up to n = 30 in well under the time the MILP or CP-SAT need at n = 15;
- with a constant ``F`` (the classic OP) and more than about 28 reachable nodes, the
  CP-SAT circuit model beats the DP (Tsiligirides sets 1 and 3 at large budgets,
  Chao); the DP holds at most 62 reachable nodes at all.

The first method gets ``first_share`` of the time; if it does not prove the optimum,
the second runs with the rest, warm-started from the first's path.  The answer is the
better path and the smaller of the two valid bounds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from figop_opt import __version__
from figop_opt.instance import Instance
from figop_opt.models import cpsat, dp, milp
from figop_opt.models._common import build_graph, check_common
from figop_opt.result import GAP_TINY, Result, Termination

__all__ = ["METHODS", "choose", "solve", "solve_exact"]

METHODS: dict[str, Callable[..., Result]] = {
    "dp": dp.solve,
    "cpsat": cpsat.solve,
    "milp": milp.solve,
}

#: Reachable nodes above which the classic OP goes to CP-SAT first (measured).
CONSTANT_F_DP_LIMIT = 28


def choose(instance: Instance) -> list[str]:
    """The methods ``auto`` runs on ``instance``, in order."""
    reachable = len(build_graph(instance).nodes)
    if reachable > dp.MAX_NODES:
        return ["cpsat"]
    if instance.frontload.is_constant and reachable > CONSTANT_F_DP_LIMIT:
        return ["cpsat", "dp"]
    return ["dp", "cpsat"]


def solve_exact(
    instance: Instance,
    time_limit: float | None = 60.0,
    method: str = "auto",
    *,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    first_share: float = 0.6,
) -> Result:
    """Solve exactly with the method fit for the instance.

    Parameters
    ----------
    instance
        The instance.
    time_limit
        Seconds for the whole call, or None.
    method
        ``"auto"`` (see the module docstring) or one of ``dp``, ``cpsat``, ``milp``.
    seed
        Passed to the methods.
    initial
        A warm-start path.
    first_share
        Share of the time the first method of ``auto`` gets, in (0, 1].

    Raises
    ------
    ValueError
        For an unknown method or a bad share or time limit.
    """
    t0 = time.perf_counter()
    check_common(instance, time_limit, initial)
    if method != "auto" and method not in METHODS:
        raise ValueError(f"method must be 'auto' or one of {', '.join(METHODS)}, got {method!r}")
    if not isinstance(first_share, (int, float)) or not 0 < first_share <= 1:
        raise ValueError(f"first_share must be in (0, 1], got {first_share!r}")
    order = choose(instance) if method == "auto" else [method]
    runs: list[dict[str, Any]] = []
    best: Result | None = None
    bound: float | None = None
    path = None if initial is None else list(initial)
    for k, name in enumerate(order):
        left = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
        share = left if left is None or k == len(order) - 1 else left * first_share
        res = METHODS[name](instance, time_limit=share, seed=seed, initial=path)
        runs.append(
            {
                "method": name,
                "status": res.status.value,
                "objective": res.objective,
                "bound": res.bound,
                "runtime": res.runtime,
            }
        )
        if res.objective is not None and (
            best is None or best.objective is None or res.objective > best.objective
        ):
            best = res
        if res.bound is not None:
            bound = res.bound if bound is None else min(bound, res.bound)
        best = best or res
        path = None if best.path is None else list(best.path)
        if res.status in (Termination.OPTIMAL, Termination.INFEASIBLE):
            break
    assert best is not None
    infeasible = any(r["status"] == Termination.INFEASIBLE.value for r in runs)
    gap = None
    if bound is not None and best.objective is not None:
        gap = max(0.0, (bound - best.objective) / max(abs(bound), GAP_TINY))
    if infeasible and best.path is None:
        status, bound = Termination.INFEASIBLE, None
    elif gap is not None and gap <= 1e-4:
        status = Termination.OPTIMAL
    else:
        last = Termination(runs[-1]["status"])
        status = Termination.TIME_LIMIT if last is Termination.OPTIMAL else last
    return Result.build(
        instance,
        best.path,
        bound=bound,
        status=status,
        runtime=time.perf_counter() - t0,
        solver=f"exact[{'+'.join(r['method'] for r in runs)}]",
        solver_version=f"figop-opt {__version__}",
        stats={"runs": runs, "order": order},
    )


def solve(
    instance: Instance,
    *,
    time_limit: float | None = 60.0,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: dict[str, Any] | None = None,
) -> Result:
    """The common ``solve`` signature: ``params`` may hold ``method`` and ``first_share``."""
    opts = dict(params or {})
    unknown = set(opts) - {"method", "first_share"}
    if unknown:
        raise ValueError(f"params: unknown key {sorted(unknown)[0]!r} (method, first_share)")
    return solve_exact(instance, time_limit, seed=seed, initial=initial, **opts)
