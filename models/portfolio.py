"""The exact portfolio: the fastest exact method for an instance, with a fallback.

The choice follows the exact-solver study (``benchmarks/README.md``, "Exact solvers"):

- with a frontloading ``F`` (logistic, exponential) the ng-route / DSSR label search
  (:mod:`figop_opt.models.dssr`) goes first and the DP is the fallback; both need a
  fraction of the time the MILP or CP-SAT need;
- with a constant ``F`` (the classic OP) four stages, none running the DP beam search
  (FIG-GLS in the first stage finds better starts in a fraction of its time):

  1. the label search capped at :data:`PROBE_LABELS` labels a round: it proves the
     tight budgets quickly and gives up quickly on the others;
  2. CP-SAT for a tenth of the time left, hinted with FIG-GLS's path, on every arc:
     it proves the long budgets, where the labels grow too many;
  3. the label search without a cap for a third of the rest: the budgets where
     CP-SAT's bound stalls;
  4. CP-SAT again with all that is left, on the arcs that the walk bounds keep
     (``CPSATParams.prune``);

  when the first stage stops with a certified gap above :data:`LABEL_GAP`, stages 2
  and 3 are skipped and CP-SAT gets all the time left: the uncapped label search has
  not been seen to prove a budget whose capped stage stopped that far from its bound;
- beyond 64 reachable optional nodes (the label search's memory), with a constant ``F``
  the branch-and-cut (:mod:`figop_opt.models.bnc`) for ``bnc_share`` of the time,
  then CP-SAT from its path with the rest; with a frontloaded ``F`` the branch-and-cut
  alone, on the staircase of ``F`` (one orienteering problem a level of ``F``, whose
  bounds add up to FIG-OP's; CP-SAT's bound on that model never left the sum of the
  rewards there); beside them, for the whole of a time limit, FIG-GLS with
  ``until_limit`` on a thread of its own (when the thread budget has two), whose best
  path so far the branch-and-cut takes as its incumbent while it searches
  (:data:`FED`: :func:`figop_opt.models.bnc.run`'s ``incumbents``, fed by
  :func:`figop_opt.heuristics.gls.run`'s ``on_best``), each later stage starts from,
  and the answer takes if it is better;
- beyond :data:`figop_opt.models.cpsat.MAX_NODES` reachable optional nodes (more arcs
  than CP-SAT's model is built for in seconds) no model but the bounds: FIG-GLS's
  default run first, for at most ``1 - bound_share`` of the time (``1 -
  priced_share`` past ``LP_MAX_NODES``; it mostly ends well before), then, up to
  :data:`~figop_opt.models.lp_bound.LP_MAX_NODES` nodes, the root LP (a constant
  ``F``) or the branch-and-cut on the staircase of ``F`` from its path for all the
  time left, and up to
  :data:`~figop_opt.models.lp_bound.PRICED_MAX_NODES` the root LP on a sparse arc set
  priced against every arc (:mod:`figop_opt.models._priced`; of ``r_v F(e_v)`` for a
  frontloaded ``F``); beside the bound stage (on a clock, with two threads) FIG-GLS
  goes on with ``until_limit`` from its path, as the helper above (FIG-GLS on one
  core for the whole limit instead, from the start, found paths 2-26 % worse on 5 of 7
  instances of n = 600-2,000 in 10 s, 2-3 % better on 2); the best path comes with
  the smallest of their bound, the knapsack bound and the reach bound
  (:func:`~figop_opt.models._common.reach_bound`, every reachable node at its earliest
  arrival), status ``TIME_LIMIT``.  The size is counted in O(n^2), before any cubic work.

Each stage gets its share of the time left (:class:`PortfolioParams`, given to it as
``stop.share(fraction)``); if it does not prove the optimum, the next runs warm-started
from the best path so far.  The answer is the best path and the smallest of the valid
bounds.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from figop_opt.heuristics import gls
from figop_opt.instance import Instance
from figop_opt.interrupts import stoppable
from figop_opt.models import bnc, cpsat, dp, dssr, lp_bound, milp
from figop_opt.models._common import (
    best_of,
    build_graph,
    certified_gap,
    over_reach,
    reach_bound,
    reachable_at_least,
)
from figop_opt.models._incumbent import begin
from figop_opt.params import Params
from figop_opt.result import TOLERANCE, Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import AnyOf, Deadline, StoppingCriterion
from figop_opt.threads import threads

logger = logging.getLogger(__name__)

__all__ = [
    "CLASSIC",
    "LABEL_GAP",
    "METHODS",
    "PROBE_LABELS",
    "PortfolioParams",
    "PortfolioStats",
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
    "lp": lp_bound.solve,
    "bnc": bnc.solve,
}

#: The stages that take the FIG-GLS helper's paths while they run, and how: each takes
#: ``incumbents``, a callable that returns the helper's best path so far.
FED: dict[str, Callable[..., Result]] = {"bnc": bnc.run}


CLASSIC = ("dssr", "cpsat", "dssr", "cpsat")
"""The stages of ``auto`` on the classic OP (constant ``F``, at most 64 optional nodes)."""

PROBE_LABELS = 50_000
"""Labels a round of the classic OP's first stage, the capped label search, may make."""

LABEL_GAP = 0.10
"""Largest certified gap of the classic OP's first stage at which stages 2 and 3 run;
above it CP-SAT gets all the time left (see the module docstring)."""


@dataclass(frozen=True, eq=False)
class PortfolioStats(Stats):
    """What the exact portfolio reports in ``Result.stats``.

    Attributes
    ----------
    runs
        Each stage run: its ``method``, ``status``, ``objective``, ``bound`` and
        ``runtime``.
    order
        The stages planned.
    skipped
        The methods of the stages skipped after a first stage that stopped above
        :data:`LABEL_GAP`.
    compile_time
        Seconds spent making FIG-GLS ready (on the clock).
    """

    runs: list[dict[str, Any]] | None = None
    order: list[str] | None = None
    skipped: list[str] | None = None
    compile_time: float | None = None


@dataclass(frozen=True)
class PortfolioParams(Params):
    """Parameters of the exact portfolio.

    The shares say how much of the time *left* each stage gets, the last stage all of
    it.  The first stages are short on purpose: each is the fastest proof for one kind
    of instance and a fast failure on the others, so a stage that cannot prove the
    instance must leave the later ones most of the time.

    Attributes
    ----------
    method
        ``"auto"`` (see the module docstring) or one of ``dp``, ``dssr``, ``cpsat``,
        ``milp``, ``bnc`` and ``lp`` (the bounds alone, with the path given).
    first_share
        Share of the time the first stage of ``auto`` gets, in (0, 1], or None for the
        default of its order.
    classic_shares
        The shares of the classic OP's four stages: the capped label search (a cap: it
        mostly stops on its label limit first), the short CP-SAT run, the uncapped label
        search, CP-SAT with the rest.
    stage_share
        The share of every stage but the last otherwise.
    bnc_share
        The share of the branch-and-cut when CP-SAT follows it (the classic OP past 64
        nodes). At n >= 200 its bound is that of its root's cut rounds, and CP-SAT's
        stays at the sum of the rewards there: on OPLib's ts225-gen3 and a280-gen2 at
        60 s, 0.95 gave bounds of 7825 and 8584 where 0.6 gave 8063 and 8809.
    bound_share
        The least share of the bound stage of an instance past CP-SAT's size (the root
        LP for a constant ``F``, the branch-and-cut's staircase for a frontloaded one):
        FIG-GLS before it runs for at most the rest, and the stage has all the time
        FIG-GLS leaves.  Also the share of ``lp`` when it is the first stage.
    priced_share
        The least share of the bound stage past
        :data:`~figop_opt.models.lp_bound.LP_MAX_NODES` reachable nodes, where it is
        the root LP on a priced arc set (the larger of this and ``bound_share``): its
        first certified bound takes 1.5-2.5 s at 2,000 nodes, which a quarter of a 3-5 s
        limit does not hold, and FIG-GLS goes on beside it on the other core.
    tolerance
        Certified relative gap at which the portfolio stops and reports OPTIMAL.
    """

    TOML_TABLE: ClassVar[str] = "exact"

    method: str = "auto"
    first_share: float | None = None
    classic_shares: tuple[float, ...] = (0.2, 0.1, 1 / 3, 1.0)
    stage_share: float = 0.6
    bnc_share: float = 0.9
    bound_share: float = 0.25
    priced_share: float = 0.5
    tolerance: float = TOLERANCE

    def __post_init__(self) -> None:
        self._choice("method", ("auto", *METHODS))
        self._number("first_share", 0.0, 1.0, open_low=True, optional=True)
        self._number("stage_share", 0.0, 1.0, open_low=True)
        self._number("bnc_share", 0.0, 1.0, open_low=True)
        self._number("bound_share", 0.0, 1.0, open_low=True)
        self._number("priced_share", 0.0, 1.0, open_low=True)
        self._number("tolerance", 0.0, 1.0, open_high=True)
        given: object = self.classic_shares
        if isinstance(given, (str, bytes)) or not isinstance(given, Sequence) or len(given) != 4:
            self._fail("classic_shares", "a sequence of 4 shares", TypeError)
        out = []
        for i, v in enumerate(self.classic_shares):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self._fail("classic_shares", f"numbers (item {i} is not)", TypeError)
            if not 0 < v <= 1:
                self._fail("classic_shares", "shares in (0, 1]", ValueError)
            out.append(float(v))
        object.__setattr__(self, "classic_shares", tuple(out))


class _Flag:
    """A stopping criterion that stops once its event is set (the helper's end)."""

    def __init__(self, event: threading.Event) -> None:
        self.event = event

    @property
    def termination(self) -> Termination:
        return Termination.TIME_LIMIT

    def __call__(self, best: float) -> bool:
        return self.event.is_set()


class _Helper:
    """FIG-GLS (``until_limit``, one thread) beside the models past the label search's
    size, for the whole of the time: the models' own first paths come from short
    heuristic runs, so without it the answer's path could be below a FIG-GLS run of
    the same time.  Started only under a time limit (an iteration-limited run stays
    deterministic) and with a thread budget of two or more, so that it runs on a
    core of its own; stopped as soon as the portfolio ends."""

    def __init__(self, instance: Instance, crit: AnyOf, seed: int, initial: Sequence[int] | None):
        self.done = threading.Event()
        self.result: Result | None = None
        self.found: tuple[int, ...] | None = None  # its best path so far
        stop = AnyOf(Deadline(crit.deadline()), _Flag(self.done))
        params = gls.GLSParams(until_limit=True, threads=1)
        self._thread = threading.Thread(
            target=self._run, args=(instance, stop, seed, initial, params),
            name="figop-exact-gls", daemon=True,
        )  # fmt: skip
        self._thread.start()

    @staticmethod
    def wanted(crit: AnyOf, order: Sequence[str]) -> bool:
        """Whether a helper runs: past the label search, on a clock, with two threads."""
        return (
            bool(order) and order[0] in ("bnc", "lp") and math.isfinite(crit.deadline())
            and threads() >= 2 and gls.ready()
        )  # fmt: skip

    def _run(self, *args: Any) -> None:
        instance, stop, seed, initial, params = args
        try:
            self.result = gls.run(
                instance, stop=stop, seed=seed, initial=initial, params=params,
                solver="gls", on_best=self._better,
            )  # fmt: skip
        except Exception:  # the models' answer stands without it
            logger.exception("exact: the FIG-GLS helper failed")

    def _better(self, path: tuple[int, ...], objective: float) -> None:
        self.found = path  # one reference, swapped whole: no lock needed to read it

    def latest(self) -> tuple[int, ...] | None:
        """FIG-GLS's best path so far (None before its first local search): the
        branch-and-cut takes it as its incumbent while it searches, and each later
        stage starts from the better of it and the stages' best."""
        return self.found

    def finish(self) -> Result | None:
        """Stop the helper and return its result (None if it failed)."""
        self.done.set()
        self._thread.join()
        return self.result


def _stage_params(order: Sequence[str], k: int) -> Any:
    """The params of stage ``k`` of ``order``, or None for the method's defaults.

    On the classic OP no stage runs the DP beam search for a first path: FIG-GLS, run by
    the first stage, finds a better one in a fraction of its time, and each later stage
    starts from the best path so far.
    """
    if tuple(order) != CLASSIC:
        return None
    if k == 0:
        return dssr.DSSRParams(label_limit=PROBE_LABELS, beam=0)
    if k == 2:
        return dssr.DSSRParams(heuristic=False, beam=0)
    # The short CP-SAT stage runs on every arc: the instances it proves are the long
    # budgets, solved faster than the arc elimination takes.  The last stage drops arcs.
    return cpsat.CPSATParams(beam=0, prune=False if k == 1 else None)


def choose(instance: Instance) -> list[str]:
    """The methods ``auto`` runs on ``instance``, in order (``["gls"]``: more reachable
    optional nodes than any model holds, :data:`figop_opt.models.cpsat.MAX_NODES`,
    counted in O(n^2) before the all-pairs closure of build_graph)."""
    least = over_reach(instance, dssr.MAX_NODES)
    past_labels = ["bnc", "cpsat"] if instance.frontload.is_constant else ["bnc"]
    if least is not None:
        return ["gls"] if least > cpsat.MAX_NODES else past_labels
    reachable = len(build_graph(instance).nodes)
    if reachable > dssr.MAX_NODES:
        return past_labels
    if instance.frontload.is_constant:
        return list(CLASSIC)
    if reachable > dp.MAX_NODES:
        return ["dssr", "cpsat"]
    return ["dssr", "dp"]


def shares(
    order: Sequence[str], first_share: float | None = None, params: PortfolioParams | None = None
) -> list[float]:
    """The share of the time left each stage of ``order`` gets (the last: all of it):
    ``params.classic_shares`` for the classic OP's four stages, ``params.bnc_share`` for
    the branch-and-cut before CP-SAT, ``params.stage_share`` for every stage but the
    last otherwise; ``first_share`` overrides the first's."""
    prm = PortfolioParams() if params is None else params
    classic = tuple(order) == CLASSIC
    base = list(prm.classic_shares) if classic else [prm.stage_share] * (len(order) - 1) + [1.0]
    if order and order[0] == "lp":
        base[0] = prm.bound_share
    if tuple(order) == ("bnc", "cpsat"):
        base[0] = prm.bnc_share
    first = prm.first_share if first_share is None else first_share
    if first is not None and len(base) > 1:
        base[0] = float(first)
    base[-1] = 1.0
    return base


def _run_record(method: str, res: Result, bound: float | None = None) -> dict[str, Any]:
    """A stage's record in ``PortfolioStats.runs``."""
    return {"method": method, "status": res.status.value, "objective": res.objective,
            "bound": res.bound if bound is None else bound, "runtime": res.runtime}  # fmt: skip


def _unmodelled(
    instance: Instance,
    crit: Any,
    t0: float,
    seed: int,
    initial: Sequence[int] | None,
    compile_time: float,
    prm: PortfolioParams,
) -> Result:
    """FIG-GLS's path (or the bound stage's, if better) with the smallest of the reach,
    knapsack and (up to :data:`~figop_opt.models.lp_bound.PRICED_MAX_NODES` reachable
    nodes) root LP or staircase bounds: the answer on an instance no model holds."""
    logger.warning(
        "exact: over %d reachable optional nodes, more than any model holds; FIG-GLS's "
        "path with the reach, knapsack and root LP bounds",
        cpsat.MAX_NODES,
    )
    bound = min(reach_bound(instance), lp_bound.knapsack_bound(instance))
    least = reachable_at_least(instance)
    dense = least <= lp_bound.LP_MAX_NODES
    modelled = least <= lp_bound.PRICED_MAX_NODES
    # FIG-GLS first, for at most the share of the time the bound stage leaves; its
    # default run mostly ends well before.  The bound stage then has all that is left,
    # and starts from FIG-GLS's path (the branch-and-cut prunes and fixes against it);
    # on a clock with two threads, FIG-GLS goes on beside it from its best path.
    share = prm.bound_share if dense else max(prm.bound_share, prm.priced_share)
    res = gls.solve(
        instance, stop=crit.share(1.0 - share) if modelled else crit, seed=seed,
        initial=initial,
    )  # fmt: skip
    stages = [("gls", res)]
    if modelled:
        # A frontloaded F: the staircase's bound, far below the LP's of r_v F(e_v); past
        # the branch-and-cut's size, the LP on a priced sparse arc set.
        method = "lp" if instance.frontload.is_constant or not dense else "bnc"
        found, helped = _bound_stage(instance, method, crit, seed, res.path)
        bound = min(bound, float(found.bound)) if found.bound is not None else bound
        stages.append((method, found))
        for later in (found, helped):
            if later is not None:
                res = _keep(res, None, later)[0]  # the better path
        if helped is not None:
            stages.append(("gls", helped))
    return _unmodelled_answer(instance, res, bound, stages, t0, compile_time, prm)


def _unmodelled_answer(
    instance: Instance,
    res: Result,
    bound: float,
    stages: list[tuple[str, Result]],
    t0: float,
    compile_time: float,
    prm: PortfolioParams,
) -> Result:
    """:func:`_unmodelled`'s answer: the best path ``res`` with the smallest bound
    (never below its objective), the stages' records (the bound stage's with that
    bound) and OPTIMAL when the gap is within the tolerance."""
    if res.objective is not None:
        bound = max(bound, res.objective)
    gap = _gap(res.objective, bound)
    status = Termination.OPTIMAL if gap <= prm.tolerance else Termination.TIME_LIMIT
    # The bound stage's record carries the answer's bound (the smallest of them all).
    last = 1 if len(stages) > 1 else 0
    runs = [_run_record(m, r, bound if k == last else None) for k, (m, r) in enumerate(stages)]
    order = [m for m, _ in stages]
    return Result.build(
        instance,
        res.path,
        bound=bound,
        status=status,
        runtime=time.perf_counter() - t0,
        solver=f"exact[{'+'.join(order)}]",
        solver_version=solver_version(),
        stats=PortfolioStats(runs=runs, order=order, skipped=[], compile_time=compile_time),
    )


def _bound_stage(
    instance: Instance, method: str, crit: Any, seed: int, start: tuple[int, ...] | None
) -> tuple[Result, Result | None]:
    """The bound stage of an instance no model holds, from FIG-GLS's path ``start``,
    with FIG-GLS going on beside it when a helper may run (the branch-and-cut fed its
    paths); the stage's result and the helper's (None without one)."""
    helper = _Helper(instance, crit, seed, start) if _Helper.wanted(crit, [method]) else None
    stage = METHODS[method]
    if helper is not None and method in FED:
        stage = functools.partial(FED[method], incumbents=helper.latest)
    try:
        found = stage(instance, stop=crit, seed=seed, initial=start)
    finally:  # an interrupt or an error stops the helper too
        if helper is not None:
            helper.done.set()
    return found, helper.finish() if helper is not None else None


def _gap(objective: float | None, bound: float | None) -> float:
    """The certified gap of the best path so far, +inf while there is none."""
    if objective is None or bound is None:
        return math.inf
    gap = certified_gap(objective, bound)
    return math.inf if gap is None else gap


@stoppable
def solve_exact(
    instance: Instance,
    time_limit: float | None = None,
    method: str = "auto",
    *,
    stop: StoppingCriterion | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    first_share: float | None = None,
) -> Result:
    """Solve exactly with the method fit for the instance.

    Parameters
    ----------
    instance
        The instance.
    time_limit, stop
        Seconds for the whole call and a stopping criterion
        (:func:`figop_opt.stop.criterion`); each stage runs under its share of it.
    method, first_share
        As :class:`PortfolioParams`.
    seed
        Passed to the methods.
    initial
        A warm-start path.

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
    return solve(
        instance, stop=stop, time_limit=time_limit, seed=seed, initial=initial,
        params=PortfolioParams(method=method, first_share=first_share),
    )  # fmt: skip


def _keep(best: Result | None, bound: float | None, res: Result) -> tuple[Result, float | None]:
    """The better of ``best`` and a stage's result ``res``, and the smaller bound."""
    if res.objective is not None and (
        best is None or best.objective is None or res.objective > best.objective
    ):
        best = res
    if res.bound is not None:
        bound = res.bound if bound is None else min(bound, res.bound)
    return best or res, bound


def _status(
    best: Result, bound: float | None, runs: list[dict[str, Any]], tolerance: float
) -> tuple[Termination, float | None]:
    """The portfolio's status (and its bound): infeasible when a stage said so and no
    stage found a path, optimal within the tolerance, else the last stage's limit."""
    infeasible = any(r["status"] == Termination.INFEASIBLE.value for r in runs)
    if infeasible and best.path is None:
        return Termination.INFEASIBLE, None
    if _gap(best.objective, bound) <= tolerance:
        return Termination.OPTIMAL, bound
    last = Termination(runs[-1]["status"])
    return (Termination.TIME_LIMIT if last is Termination.OPTIMAL else last), bound


def _stages(
    instance: Instance,
    order: Sequence[str],
    crit: AnyOf,
    seed: int,
    initial: Sequence[int] | None,
    prm: PortfolioParams,
    helper: _Helper | None = None,
) -> tuple[Result, float | None, list[dict[str, Any]], list[int]]:
    """Run the stages of ``order``, each on its share of the time left and from the best
    path so far (the ``helper``'s too), until one proves or every one has run; the
    branch-and-cut takes the helper's paths while it runs.  Returns the best stage
    result, the smallest bound, the stages' records and the stages skipped."""
    portions = shares(order, params=prm)
    runs: list[dict[str, Any]] = []
    best: Result | None = None
    bound: float | None = None
    path = None if initial is None else list(initial)
    stages = list(range(len(order)))
    skipped: list[int] = []
    while stages:
        k = stages.pop(0)
        method = METHODS[order[k]]
        if helper is not None:
            found = helper.latest()
            if found is not None:
                path = best_of(instance, path, found)[0]
            if order[k] in FED:
                method = functools.partial(FED[order[k]], incumbents=helper.latest)
        res = method(
            instance, stop=crit.share(portions[k]), seed=seed, initial=path,
            params=_stage_params(order, k),
        )  # fmt: skip
        runs.append(_run_record(order[k], res))
        best, bound = _keep(best, bound, res)
        path = None if best.path is None else list(best.path)
        if res.status in (Termination.OPTIMAL, Termination.INFEASIBLE):
            break
        if _gap(best.objective, bound) <= prm.tolerance:
            break
        if k == 0 and tuple(order) == CLASSIC and _gap(best.objective, res.bound) > LABEL_GAP:
            skipped, stages = stages[:-1], stages[-1:]
    assert best is not None
    return best, bound, runs, skipped


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: PortfolioParams | Mapping[str, Any] | None = None,
) -> Result:
    """The exact portfolio under the common ``solve`` signature (see :func:`solve_exact`);
    ``params`` is a :class:`PortfolioParams` or a mapping of its fields."""
    prm = PortfolioParams.coerce(params)
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed)
    order = choose(instance) if prm.method == "auto" else [prm.method]
    if order == ["gls"]:
        return _unmodelled(instance, crit, t0, seed, initial, compile_time, prm)
    helper = _Helper(instance, crit, seed, initial) if _Helper.wanted(crit, order) else None
    try:
        best, bound, runs, skipped = _stages(instance, order, crit, seed, initial, prm, helper)
    finally:  # an interrupt or an error stops the helper too
        if helper is not None:
            helper.done.set()
    helped = helper.finish() if helper is not None else None
    if helped is not None:
        best, bound = _keep(best, bound, helped)
    status, bound = _status(best, bound, runs, prm.tolerance)
    if helped is not None:
        runs.append(_run_record("gls", helped))
    return Result.build(
        instance,
        best.path,
        bound=bound,
        status=status,
        runtime=time.perf_counter() - t0,
        solver=f"exact[{'+'.join(r['method'] for r in runs)}]",
        solver_version=solver_version(),
        stats=PortfolioStats(
            runs=runs,
            order=order,
            skipped=[order[k] for k in skipped],
            compile_time=compile_time,
        ),
    )
