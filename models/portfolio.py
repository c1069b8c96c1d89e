"""The exact portfolio: the fastest exact method for an instance, with a fallback.

The choice is measured, not guessed (``benchmarks/README.md``, "Exact solvers"):

- with a frontloading ``F`` (logistic, exponential) the ng-route / DSSR label search
  (:mod:`figop_opt.models.dssr`) goes first: on ``figop random`` it proves n = 30 in
  0.16 s (budget 150) and 7.9 s (budget 250, where the DP proves 1 of 3 in 30 s); the
  DP, faster only at n = 20, budget 250 (0.5 against 2.7 s), is the fallback; both
  need a fraction of the time the MILP or CP-SAT need at n = 15;
- with a constant ``F`` (the classic OP) four stages, none running the DP beam search
  (FIG-GLS in the first stage finds better starts in a fraction of its time):

  1. the label search capped at :data:`PROBE_LABELS` labels a round: it proves the
     tight budgets (Chao 64 up to 30, Chao 66 up to 60) in 0.01-1.9 s and gives up
     on the others in 0.4-2.3 s;
  2. CP-SAT for a tenth of the time left, hinted with FIG-GLS's path, on every arc:
     it proves the long Tsiligirides and Chao budgets in 1-4 s, where the labels grow
     too many;
  3. the label search without a cap for a third of the rest: Chao 64 budget 35 and
     Chao 66 budgets 65 and 70, where CP-SAT's bound stalls;
  4. CP-SAT again with all that is left, on the arcs that the walk bounds keep
     (``CPSATParams.prune``);

  when the first stage stops with a certified gap above :data:`LABEL_GAP`, stages 2
  and 3 are skipped and CP-SAT gets all the time left.  The uncapped label search
  proved every budget it was run on whose capped stage had stopped with a gap of at
  most 7.7 % (Chao 64 budget 35, Chao 66 budgets 65 and 70), and none of those at
  10.9 % or more (Chao 66 budgets 75 and 120, OPLib's att48, berlin52 and eil51
  tours), on which the two skipped stages cost 18-24 s;
- beyond 64 reachable optional nodes (the label search's memory) CP-SAT alone.

Each stage gets its share of the time left (:func:`shares`); if it does not prove the
optimum, the next runs warm-started from the best path so far.  The answer is the
best path and the smallest of the valid bounds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from figop_opt import __version__
from figop_opt.instance import Instance
from figop_opt.models import cpsat, dp, dssr, milp
from figop_opt.models._common import build_graph, certified_gap, check_common, warm_heuristics
from figop_opt.result import Result, Termination

__all__ = [
    "CLASSIC",
    "LABEL_GAP",
    "METHODS",
    "PROBE_LABELS",
    "choose",
    "shares",
    "solve",
    "solve_exact",
]

METHODS: dict[str, Callable[..., Result]] = {
    "dp": dp.solve,
    "dssr": dssr.solve,
    "cpsat": cpsat.solve,
    "milp": milp.solve,
}


CLASSIC = ("dssr", "cpsat", "dssr", "cpsat")
"""The stages of ``auto`` on the classic OP (constant ``F``, at most 64 optional nodes)."""

PROBE_LABELS = 50_000
"""Labels a round of the classic OP's first stage, the capped label search, may make."""

LABEL_GAP = 0.10
"""Largest certified gap of the classic OP's first stage at which stages 2 and 3 run;
above it CP-SAT gets all the time left (see the module docstring)."""


def _stage_params(order: Sequence[str], k: int) -> Any:
    """The params of stage ``k`` of ``order``, or None for the method's defaults.

    On the classic OP no stage runs the DP beam search for a first path: FIG-GLS, run by
    the first stage, finds a better one in a fraction of its time (Chao 64 budget 60:
    1062 in 0.2 s against 936 in 1.9 s), and each later stage starts from the best path
    so far.
    """
    if tuple(order) != CLASSIC:
        return None
    if k == 0:
        return dssr.DSSRParams(label_limit=PROBE_LABELS, beam=0)
    if k == 2:
        return dssr.DSSRParams(heuristic=False, beam=0)
    # The short CP-SAT stage runs on every arc: its instances take it 0.1-0.2 s, and
    # the arc elimination 0.6-0.8 s more (Tsiligirides).  The last stage drops them.
    return cpsat.CPSATParams(beam=0, prune=False if k == 1 else None)


def choose(instance: Instance) -> list[str]:
    """The methods ``auto`` runs on ``instance``, in order."""
    reachable = len(build_graph(instance).nodes)
    if reachable > dssr.MAX_NODES:
        return ["cpsat"]
    if instance.frontload.is_constant:
        return list(CLASSIC)
    if reachable > dp.MAX_NODES:
        return ["dssr", "cpsat"]
    return ["dssr", "dp"]


def shares(order: Sequence[str], first_share: float | None = None) -> list[float]:
    """The share of the time left each stage of ``order`` gets (the last: all of it).

    ``first_share`` overrides the first stage's; the measured defaults are 0.2 (a cap:
    the capped label search stops on its label limit first), 0.1, 1/3, 1 for the
    classic OP's four stages and 0.6 for every stage but the last otherwise.
    """
    classic = tuple(order) == CLASSIC
    base = [0.2, 0.1, 1 / 3, 1.0] if classic else [0.6] * (len(order) - 1) + [1.0]
    if first_share is not None and len(base) > 1:
        base[0] = float(first_share)
    base[-1] = 1.0
    return base


def _gap(objective: float | None, bound: float | None) -> float:
    """The certified gap of the best path so far, +inf while there is none."""
    if objective is None or bound is None:
        return math.inf
    gap = certified_gap(objective, bound)
    return math.inf if gap is None else gap


def solve_exact(
    instance: Instance,
    time_limit: float | None = 60.0,
    method: str = "auto",
    *,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    first_share: float | None = None,
) -> Result:
    """Solve exactly with the method fit for the instance.

    Parameters
    ----------
    instance
        The instance.
    time_limit
        Seconds for the whole call, or None.
    method
        ``"auto"`` (see the module docstring) or one of ``dp``, ``dssr``, ``cpsat``,
        ``milp``.
    seed
        Passed to the methods.
    initial
        A warm-start path.
    first_share
        Share of the time the first stage of ``auto`` gets, in (0, 1], or None for the
        measured default (:func:`shares`).

    Returns
    -------
    Result
        The best path and the smallest valid bound of the stages run; ``stats`` holds
        ``runs`` (each stage's method, status, objective, bound and runtime), ``order``
        (the stages planned) and ``skipped`` (the methods of the stages skipped after a
        first stage that stopped above :data:`LABEL_GAP`).

    Raises
    ------
    ValueError
        For an unknown method or a bad share or time limit.
    """
    check_common(instance, time_limit, initial)
    if method != "auto" and method not in METHODS:
        raise ValueError(f"method must be 'auto' or one of {', '.join(METHODS)}, got {method!r}")
    if first_share is not None and (
        not isinstance(first_share, (int, float)) or not 0 < first_share <= 1
    ):
        raise ValueError(f"first_share must be in (0, 1] or None, got {first_share!r}")
    compile_time = warm_heuristics()
    t0 = time.perf_counter()
    order = choose(instance) if method == "auto" else [method]
    portions = shares(order, first_share)
    runs: list[dict[str, Any]] = []
    best: Result | None = None
    bound: float | None = None
    path = None if initial is None else list(initial)
    stages = list(range(len(order)))
    skipped: list[int] = []
    while stages:
        k = stages.pop(0)
        name = order[k]
        left = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
        share = left if left is None else left * portions[k]
        res = METHODS[name](
            instance, time_limit=share, seed=seed, initial=path, params=_stage_params(order, k)
        )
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
        if _gap(best.objective, bound) <= 1e-4:
            break
        if k == 0 and tuple(order) == CLASSIC and _gap(best.objective, res.bound) > LABEL_GAP:
            skipped, stages = stages[:-1], stages[-1:]
    assert best is not None
    infeasible = any(r["status"] == Termination.INFEASIBLE.value for r in runs)
    if infeasible and best.path is None:
        status, bound = Termination.INFEASIBLE, None
    elif _gap(best.objective, bound) <= 1e-4:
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
        stats={
            "runs": runs,
            "order": order,
            "skipped": [order[k] for k in skipped],
            "compile_time": compile_time,
        },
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
