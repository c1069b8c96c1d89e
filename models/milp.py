"""Exact MILP for FIG-OP: a Pyomo model solved by HiGHS, with a certified bound.

The MILP model
--------------
Arc binaries ``x_ij`` on the budget-pruned arcs (root to nodes, node to node, node to
the sink: the fixed end, a copy of the root for a closed tour, a zero-cost dummy for a
free end), visit binaries ``y_i``, arrival costs ``t_i``:

- one arc leaves the root and one enters the sink; a visited node has one arc in and
  one out; the path's cost is at most the budget;
- arrival costs follow the arcs, either by big-M constraints (``"mtz"``:
  ``t_j >= t_i + c_ij - (ub_i + c_ij)(1 - x_ij)``) or by a time-flow (``"flow"``:
  arc variables ``f_ij``, the arrival cost at ``j`` when ``x_ij = 1``, conserved at each
  node up to the arc costs); order variables join them when zero-cost cycles exist,
  which arrival costs alone cannot cut;
- ``sp(root, i) y_i <= t_i <= (budget - sp(i, end)) y_i``, 2-cycle cuts
  ``x_ij + x_ji <= y_i``, the reward cap ``z_i <= r_i F(sp(root, i)) y_i``;
- path prefixes (``MILPParams.prefixes``, not for a constant ``F``): every elementary
  path from the root whose nodes all arrive by a horizon ``H`` is enumerated, with a
  weight ``lambda_p`` (they sum to one).  Every path has one *maximal* prefix (its nodes
  arriving by ``H``); the model ties the weights to the arcs
  (``sum_{p uses a} lambda_p <= x_a``), forbids leaving a prefix's last node by an arc
  that arrives by ``H`` (the prefix would not be maximal), and bounds each node's reward
  and arrival by ``z_i <= r_i (sum_{p visits i} lambda_p F(a_p(i)) + F(H) (y_i -
  sum_{p visits i} lambda_p))`` and ``t_i >= sum_{p visits i} lambda_p a_p(i) + H (y_i -
  sum_{p visits i} lambda_p)``: the rewards before ``H``, where ``F`` changes most, are
  exact in the relaxation too, instead of letting fractional nodes arrive early.
  ``H`` is the largest horizon (up to where ``F`` has made 99 % of its drop on the
  budget) with at most ``prefixes`` prefixes;
- the reward ``z_i <= r_i * PWL(t_i)`` by a multiple-choice formulation: a binary per
  segment of a piecewise-linear over-estimator of ``F`` (:mod:`figop_opt.models.pwl`),
  never SOS2 (Pyomo's HiGHS interface has none).  ``Constant`` F needs no segments;
- connectivity cuts ``x(in(S)) >= y_u`` (``u`` in ``S``, the root outside), separated
  on the LP relaxation by max-flow before the branch and bound
  (``MILPParams.cut_rounds``): HiGHS has no lazy-constraint callback, so they are
  added as rows at the root.  Valid for every path, so the model stays a relaxation.

Certification
-------------
The over-estimator lies above ``F`` on ``[0, budget]``, so the MILP's dual bound bounds
the true optimum; the returned path is scored by the evaluator under the true ``F``,
and the certified gap is the difference.  While the gap exceeds ``tolerance`` and time
remains, a refinement round adds breakpoints at the arrival costs of the MILP's path
and of the incumbent (where the estimator then is exact) and solves again, warm-started
from the incumbent.  The bound reported is the smallest of the rounds' bounds, lifted
by ``bound_safety`` (relative) against HiGHS's feasibility tolerances.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pyomo.environ as pyo
from pyomo.contrib.solver.common.factory import SolverFactory

from figop_opt.frontload import Exponential, Logistic
from figop_opt.instance import Instance
from figop_opt.interrupts import interrupted, stoppable
from figop_opt.models._common import (
    Graph,
    build_graph,
    earliest_bound,
    finish,
    infeasible,
    over_reach,
)
from figop_opt.models._highs import (
    HANDOVER,
    HAS_SOLUTION,
    cancellable,
    highs_version,
    map_termination,
    root_cuts,
    set_warm_start,
    start_misread,
    successors,
)
from figop_opt.models._incumbent import SHARES, begin, clock, first_incumbent
from figop_opt.models._milp_model import (
    BuildTimeout,
    Cut,
    Formulation,
    Prefixes,
    add_cuts,
    build_model,
    enumerate_prefixes,
    flat_horizon,
    subtours,
)
from figop_opt.models._rounds import Rounds
from figop_opt.models.pwl import MAX_SEGMENTS, PiecewiseOverEstimator
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import TOLERANCE, Result, Termination
from figop_opt.stats import ExactStats
from figop_opt.stop import StoppingCriterion
from figop_opt.threads import MAX_THREADS, threads_capped

__all__ = [
    "MAX_NODES",
    "BuildTimeout",
    "MILPParams",
    "MILPStats",
    "Prefixes",
    "TooLargeError",
    "build_model",
    "enumerate_prefixes",
    "flat_horizon",
    "map_termination",
    "solve",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class MILPStats(ExactStats):
    """What the MILP reports in ``Result.stats`` (besides :class:`ExactStats`'s; its
    ``rounds`` hold each round's segments, estimator error, HiGHS termination, objective
    and bound, warm start, build time, true objective and certified gap).

    Attributes
    ----------
    formulation
        The formulation solved.
    prefixes, prefix_horizon
        Path prefixes enumerated, and the arrival cost up to which they make the rewards
        exact.
    root_cuts, root_lp, root_cut_time
        Connectivity cuts found at the root LP, its last value, and the seconds spent.
    subtour_rounds
        Subtour-elimination rounds (``dfj``).
    warm_start_misread
        True when HiGHS misread the warm start and the round was solved without it.
    build_stopped
        True when the deadline stopped the building of a round's model.
    tolerance
        The certified gap asked for.
    cost_scale, reward_scale
        The units the model was solved in, when the instance's budget or largest reward
        was outside ``1e-3 .. 1e6`` (the rounds' figures are in those units); None
        otherwise.
    """

    formulation: str | None = None
    prefixes: int | None = None
    prefix_horizon: float | None = None
    root_cuts: int | None = None
    root_lp: float | None = None
    root_cut_time: float | None = None
    subtour_rounds: int | None = None
    cost_scale: float | None = None
    reward_scale: float | None = None
    warm_start_misread: bool | None = None
    build_stopped: bool | None = None
    tolerance: float | None = None


@dataclass(frozen=True)
class MILPParams(Params):
    """Parameters of the MILP.

    Attributes
    ----------
    formulation
        ``"mtz"`` (big-M arrival costs), ``"flow"`` (time-flow), ``"dfj"`` (constant
        ``F`` only: no arrival costs, subtour-elimination cuts added in a loop) or
        ``"auto"``: ``flow``, which proves more instances than ``mtz`` and re-solves
        less than ``dfj``, for a constant ``F`` as for the others.
    segments
        Curvature-placed segments of the first over-estimator (1 to
        :data:`~figop_opt.models.pwl.MAX_SEGMENTS`, 1,000: a line a node each).
    tolerance
        Certified relative gap at which the result is OPTIMAL.
    mip_gap
        HiGHS's relative MIP gap within one round; None for ``tolerance / 2``: the
        estimator is exact at the incumbent's arrival costs, so HiGHS's own gap is
        then nearly the certified one, and closing it further only costs time.
    max_rounds
        Most refinement rounds (``>= 1``).
    threads
        HiGHS threads, or None: the thread budget of a sweep's task or ``FIGOP_THREADS``
        (:func:`figop_opt.threads.threads`) if one is set, else HiGHS's default.
    log
        Show HiGHS's log.
    write_model
        Write the first round's model to this path (``.lp`` or ``.mps``), for other
        solvers.
    warm_start
        Start HiGHS from the incumbent (the initial path, else a DP beam search).
    beam
        Width of the beam search that finds the first incumbent
        (0: no heuristic start).  With a constant ``F``, or too many nodes for the DP,
        FIG-GLS gives the start instead (:func:`~figop_opt.models._incumbent.first_incumbent`).
    bound_safety
        Relative lift of the reported bound, against the solver's tolerances.
    pair_cuts
        Add ``y_i + y_j <= 1`` for each pair no feasible path can hold (see
        :func:`~figop_opt.models._common.conflicting_pairs`).  Off by default: FIG-OP
        budgets leave few such pairs, and the rows cost more than they cut.
    prefixes
        Most path prefixes to enumerate (0: none; see the module docstring).  Ignored
        for a constant ``F``, whose rewards do not depend on arrival.
    cut_rounds
        Rounds of connectivity cuts at the root LP (0: none): the LP relaxation is
        solved, ``x(in(S)) >= y_u`` is added for every node ``u`` of each set ``S``
        (without the root) that a max-flow from the root finds under-supplied, and again
        until none is violated or the rounds are spent.  Kept for the later refinement
        rounds.  Not for ``dfj``, which cuts integer subtours itself.
    """

    formulation: Formulation = "auto"
    segments: int = 16
    tolerance: float = TOLERANCE
    mip_gap: float | None = None
    max_rounds: int = 25
    threads: int | None = None
    log: bool = False
    write_model: str | None = None
    warm_start: bool = True
    beam: int = 64
    bound_safety: float = 1e-9
    solver_options: dict[str, Any] = field(default_factory=dict)
    pair_cuts: bool = False
    prefixes: int = 1000
    cut_rounds: int = 30

    TOML_TABLE: ClassVar[str] = "milp"

    def __post_init__(self) -> None:
        for name, least in (("cut_rounds", 0), ("prefixes", 0), ("max_rounds", 1), ("beam", 0)):
            self._int(name, least)
        self._int("segments", 1, most=MAX_SEGMENTS)
        self._int("threads", 1, optional=True, most=MAX_THREADS)
        for flag in ("pair_cuts", "log", "warm_start"):
            self._bool(flag)
        self._choice("formulation", ("auto", "mtz", "flow", "dfj"))
        self._number("tolerance", 0.0, 1.0, open_high=True)
        self._number("mip_gap", 0.0, 1.0, open_high=True, optional=True)
        self._number("bound_safety", 0.0, 1.0, open_high=True)
        self._text("write_model", optional=True)
        options: object = self.solver_options
        if not isinstance(options, Mapping):
            self._fail("solver_options", "a mapping of HiGHS options", TypeError)


#: Most reachable optional nodes the model is built for (as CP-SAT's): beyond, the
#: instance is refused, counted in O(n^2) before any other work.
MAX_NODES = 400


class TooLargeError(ValueError):
    """The instance has more reachable optional nodes than the model is built for."""


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: MILPParams | Mapping[str, Any] | None = None,
) -> Result:
    """Solve an instance with the MILP and certify the gap under the true ``F``.

    Parameters
    ----------
    instance
        The instance (any end mode, any frontload family).
    stop, time_limit
        The stopping criterion (asked once per refinement round; HiGHS gets the seconds
        left) and a time limit in seconds for the whole call
        (:func:`figop_opt.stop.criterion`).  Model building is reported apart in
        ``stats["build_time"]``.
    seed
        HiGHS's random seed.
    initial
        A path to warm-start from; the result is never worse than it.
    params
        :class:`MILPParams`, or a mapping of its fields.

    Raises
    ------
    TooLargeError
        With more than :data:`MAX_NODES` reachable optional nodes.

    Returns
    -------
    Result
        OPTIMAL when the certified gap is at most ``params.tolerance``; else the best
        path and the best certified bound, with TIME_LIMIT (or what HiGHS reported).
    """
    work, cost_scale, reward_scale = _scale_free(instance)
    res = _solve(work, stop=stop, time_limit=time_limit, seed=seed, initial=initial, params=params)
    if work is instance:
        return res
    # The same paths and the same problem in other units: the result on the instance as
    # given (its objective re-evaluated, the bound in its reward unit).
    bound = None if res.bound is None else res.bound * reward_scale
    stats = {**dict(res.stats), "cost_scale": cost_scale, "reward_scale": reward_scale}
    return Result.build(
        instance, res.path, bound=bound, status=res.status, runtime=res.runtime,
        solver=res.solver, solver_version=res.solver_version, stats=MILPStats.from_dict(stats),
    )  # fmt: skip


#: The range of budgets and largest rewards the model is built in as given; outside it
#: the instance is solved in other units (:func:`_scale_free`), so that HiGHS's absolute
#: tolerances (1e-6 and 1e-9) mean what they mean at scale 1.
_PLAIN = (1e-3, 1e6)


def _scale_free(instance: Instance) -> tuple[Instance, float, float]:
    """``instance`` in units where its budget and largest reward are 1, when either is
    outside :data:`_PLAIN` (else itself), with the cost and reward scales.  ``F`` is
    re-expressed in the new cost unit (``Logistic(k1, k2 / s, k3 / s)``,
    ``Exponential(gamma, k / s)``), so every path has the same objective up to the
    reward scale and the same feasibility."""
    budget = float(instance.budget)
    top = float(np.max(instance.rewards)) if instance.n else 0.0
    lo, hi = _PLAIN
    cost_scale = budget if not lo <= budget <= hi else 1.0
    f = instance.frontload
    lengths = (
        [f.k2, f.k3] if isinstance(f, Logistic) else [f.k] if isinstance(f, Exponential) else []
    )
    if any(x and not 1e-100 <= x / cost_scale <= 1e100 for x in lengths):
        cost_scale = 1.0  # F's own lengths would leave the range its estimator computes in
    reward_scale = top if top > 0 and not lo <= top <= hi else 1.0
    if cost_scale == 1.0 and reward_scale == 1.0:
        return instance, 1.0, 1.0
    if isinstance(f, Logistic):
        f = Logistic(f.k1, f.k2 / cost_scale, f.k3 / cost_scale)
    elif isinstance(f, Exponential):
        f = Exponential(f.gamma, f.k / cost_scale)
    work = instance.replace(
        costs=np.asarray(instance.costs) / cost_scale,
        budget=budget / cost_scale,
        rewards=np.asarray(instance.rewards) / reward_scale,
        frontload=f,
    )
    return work, cost_scale, reward_scale


def _solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None,
    time_limit: float | None,
    seed: int,
    initial: Sequence[int] | None,
    params: MILPParams | Mapping[str, Any] | None,
) -> Result:
    """:func:`solve` on an instance of plain scale."""
    prm = MILPParams.coerce(params)
    if (least := over_reach(instance, MAX_NODES)) is not None:
        raise TooLargeError(
            f"instance.n: milp models at most {MAX_NODES} reachable optional nodes, got "
            f"at least {least} (the exact portfolio gives FIG-GLS's path and a bound)"
        )
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed)
    graph = build_graph(instance)
    formulation: Formulation = "flow" if prm.formulation == "auto" else prm.formulation
    if formulation == "dfj" and not instance.frontload.is_constant:
        raise ValueError("MILPParams.formulation 'dfj' needs a constant F")
    stats: dict[str, Any] = {
        "formulation": formulation,
        "rounds": [],
        "build_time": 0.0,
        "compile_time": compile_time,
    }
    version = highs_version()
    path, value = first_incumbent(instance, initial, prm.beam, crit, graph)
    if not graph.arcs:
        return infeasible(instance, "milp", version, t0, stats, MILPStats)
    # Every node at its earliest arrival: a bound that holds whatever HiGHS reaches.
    first_bound = earliest_bound(graph, prm.bound_safety)
    state = Rounds(instance, graph, crit, prm.tolerance, path, value, first_bound,
                   Progress(logger, "milp", start=t0))  # fmt: skip
    rounds = _MILPRounds(graph, prm, formulation, int(seed), stats)
    rounds.enumerate_prefixes()
    status = state.run(prm.max_rounds, rounds)
    stats["tolerance"] = prm.tolerance
    return finish(
        instance, state.path, state.value, state.bound, status,
        solver="milp", version=version, t0=t0, stats=stats, kind=MILPStats,
    )  # fmt: skip


@dataclass
class _Built:
    """A round's model, ready for HiGHS."""

    model: pyo.ConcreteModel
    pwl: PiecewiseOverEstimator | None
    opt: Any
    warm: bool
    handover: float
    build: float


@dataclass
class _MILPRounds:
    """The MILP's refinement rounds (a :class:`~figop_opt.models._rounds.RoundSolver`):
    each builds the model on the over-estimator so far, adds the root's connectivity
    cuts, solves it by HiGHS (with DFJ's subtour rows added until none is left) and
    hands the path and bound to :class:`~figop_opt.models._rounds.Rounds`.

    Attributes
    ----------
    cuts
        The connectivity cuts found at the first round's root LP, added to every later
        round's model.
    last_build
        The seconds the last model took to build: a round that has less left stops.
    """

    graph: Graph
    prm: MILPParams
    formulation: Formulation
    seed: int
    stats: dict[str, Any]
    prefixes: Prefixes | None = None
    cuts: list[Cut] = field(default_factory=list)
    last_build: float = 0.0

    def enumerate_prefixes(self) -> None:
        """The path prefixes every round's model uses (for a frontloaded ``F``)."""
        inst, prm = self.graph.instance, self.prm
        f = inst.frontload
        if prm.prefixes <= 0 or f.is_constant or self.formulation == "dfj":
            return
        tp = time.perf_counter()
        self.prefixes = enumerate_prefixes(self.graph, prm.prefixes, flat_horizon(f, inst.budget))
        self.stats["build_time"] += time.perf_counter() - tp
        self.stats["prefixes"] = len(self.prefixes.nodes)
        self.stats["prefix_horizon"] = self.prefixes.horizon

    def solve_round(self, state: Rounds, round_no: int) -> Termination | None:
        """One round: build, solve, settle (see :class:`_MILPRounds`)."""
        built = self._build(state, round_no)
        if isinstance(built, Termination):
            return built
        solved = self._run_highs(state, built)
        if solved is None:
            return Termination.TIME_LIMIT
        return self._settle(state, round_no, built, *solved)

    def _build(self, state: Rounds, round_no: int) -> _Built | Termination:
        """The round's model with its cuts and warm start, or TIME_LIMIT when it would
        not be built and handed to HiGHS in time."""
        crit, prm, stats = state.stop, self.prm, self.stats
        if crit.seconds_left() < self.last_build:
            return Termination.TIME_LIMIT  # the round's model would not be built in time
        tb = time.perf_counter()
        pwl = state.overestimator(prm.segments)
        try:
            model = build_model(self.graph, pwl, self.formulation, prm.pair_cuts, self.prefixes,
                                deadline=crit.deadline())  # fmt: skip
        except BuildTimeout:
            stats["build_time"] += time.perf_counter() - tb
            stats["build_stopped"] = True
            return Termination.TIME_LIMIT
        # Pyomo hands the model to HiGHS in up to 3 times the time it took to build
        # (n = 320: 15 s after 6 s), off HiGHS's clock and not to be interrupted: a
        # round that cannot afford it stops here with the incumbent and the bound.
        handover = HANDOVER * (time.perf_counter() - tb)
        if crit.seconds_left() < handover:
            stats["build_time"] += time.perf_counter() - tb
            stats["build_stopped"] = True
            return Termination.TIME_LIMIT
        self._add_connectivity_cuts(state, model, round_no, handover)
        if round_no == 0 and prm.write_model:
            model.write(prm.write_model, io_options={"symbolic_solver_labels": True})
        opt = SolverFactory("highs")
        warm = bool(
            prm.warm_start
            and state.path is not None
            and set_warm_start(opt, model, self.graph, pwl, state.path)
        )
        build = time.perf_counter() - tb - stats.get("root_cut_time", 0.0) * (round_no == 0)
        stats["build_time"] += build
        self.last_build = build
        if crit.seconds_left() <= 0:
            return Termination.TIME_LIMIT
        return _Built(model, pwl, opt, warm, handover, build)

    def _add_connectivity_cuts(
        self, state: Rounds, model: pyo.ConcreteModel, round_no: int, handover: float
    ) -> None:
        """The first round separates cuts at the root LP; later rounds add them."""
        if self.formulation == "dfj" or self.prm.cut_rounds <= 0:
            return
        cut_stop = clock(state.stop).share(SHARES.root_cuts)
        # The LPs hand the model to HiGHS too: no root cuts when that would not leave
        # the LP itself most of their share.
        if round_no == 0 and cut_stop.seconds_left() > 2 * handover:
            tc = time.perf_counter()
            self.cuts, root_lp = root_cuts(model, self.graph, self.prm.cut_rounds,
                                           cut_stop.deadline)  # fmt: skip
            self.stats["root_cuts"] = len(self.cuts)
            self.stats["root_lp"] = root_lp
            self.stats["root_cut_time"] = time.perf_counter() - tc
        elif round_no > 0:
            add_cuts(model, self.cuts)

    def _highs_once(self, state: Rounds, built: _Built, remaining: float) -> Any:
        """One HiGHS run on the round's model, for at most ``remaining`` seconds."""
        prm = self.prm
        options = {"random_seed": self.seed, "mip_feasibility_tolerance": 1e-9,
                   **prm.solver_options}  # fmt: skip
        with cancellable(built.opt):
            return built.opt.solve(
                built.model,
                tee=prm.log,
                load_solutions=False,
                raise_exception_on_nonoptimal_result=False,
                time_limit=None if math.isinf(remaining) else max(remaining, 0.01),
                rel_gap=prm.tolerance / 2 if prm.mip_gap is None else prm.mip_gap,
                threads=prm.threads if prm.threads is not None else threads_capped(),
                solver_options=options,
            )

    def _run_highs(self, state: Rounds, built: _Built) -> tuple[Any, Termination] | None:
        """HiGHS on the round's model until it needs no more subtour rows (DFJ) or time
        is up: its result and termination, or None when HiGHS was never run."""
        crit = state.stop
        cut_rounds = 0
        while True:
            # Pyomo reads HiGHS's answer back off HiGHS's clock (and hands it the model
            # if no warm start did): HiGHS gets the time left less the handover.
            remaining = crit.seconds_left() - (0.0 if built.warm else built.handover)
            if remaining <= 0.01:
                if cut_rounds == 0:
                    return None
                break
            res = self._highs_once(state, built, remaining)
            if built.warm and start_misread(built.model, res):
                # HiGHS mis-mapped the start into its presolved space (its reported
                # incumbent value is not its solution's): solve again without it.
                logger.warning("milp: HiGHS misread the warm start; solving without it")
                self.stats["warm_start_misread"] = True
                built.opt, built.warm = SolverFactory("highs"), False
                if crit.seconds_left() > 0:
                    continue
            cond = map_termination(res.termination_condition)
            if cond is Termination.ERROR and interrupted():
                cond = Termination.TIME_LIMIT  # HiGHS cancelled: its status is "unknown"
            if not self._subtour_rows(state, built.model, res, cond):
                break
            cut_rounds += 1
        self.stats["subtour_rounds"] = self.stats.get("subtour_rounds", 0) + cut_rounds
        return res, cond

    def _subtour_rows(
        self, state: Rounds, model: pyo.ConcreteModel, res: Any, cond: Termination
    ) -> bool:
        """DFJ: the subtour elimination rows of the solution's cycles, added; whether
        there were any (and HiGHS is to run again)."""
        if self.formulation != "dfj" or res.solution_status not in HAS_SOLUTION:
            return False
        cycles = subtours(successors(model, res), self.graph.instance.root)
        if not cycles or cond is not Termination.OPTIMAL or state.stop.seconds_left() <= 0:
            return False
        # Each optimum of the relaxed model bounds the true optimum.
        if res.objective_bound is not None and math.isfinite(res.objective_bound):
            state.tighten(max(float(res.objective_bound), 0.0) * (1.0 + self.prm.bound_safety))
        for cycle in cycles:
            inside = set(cycle)
            entering = [a for a in model.A if a[1] in inside and a[0] not in inside]
            for v in cycle:
                model.gsec.add(sum(model.x[a] for a in entering) >= model.y[v])
        return True

    def _settle(
        self, state: Rounds, round_no: int, built: _Built, res: Any, cond: Termination
    ) -> Termination | None:
        """The round's path and bound handed to the rounds; a status when they end."""
        pwl = built.pwl
        info: dict[str, Any] = {
            "segments": None if pwl is None else pwl.segments,
            "pwl_error": None if pwl is None else pwl.error,
            "termination": res.termination_condition.name,
            "milp_objective": res.incumbent_objective,
            "milp_bound": res.objective_bound,
            "warm_start": built.warm,
            "build_time": built.build,
        }
        self.stats["rounds"].append(info)
        if cond is Termination.INFEASIBLE and state.path is None:
            return Termination.INFEASIBLE
        if cond in (Termination.ERROR, Termination.INTERRUPTED):
            return cond
        milp_path = None
        if res.solution_status in HAS_SOLUTION:
            milp_path = self.graph.to_path(successors(built.model, res))
        raw = res.objective_bound
        if raw is None and cond is Termination.OPTIMAL:
            raw = res.incumbent_objective
        # Rewards are non-negative, so the optimum is >= 0; the lift is relative.
        bound = None if raw is None else max(float(raw), 0.0) * (1.0 + self.prm.bound_safety)
        status = state.settle(cond, milp_path, bound, info)
        logger.debug("milp round %d: %s", round_no, info)
        if status is not None:
            return status
        if self.graph.instance.frontload.is_constant:
            # With F = 1 the model is exact: another round would repeat this one.
            return Termination.ITERATION_LIMIT
        if not state.fresh(milp_path):
            return Termination.ITERATION_LIMIT
        return None
