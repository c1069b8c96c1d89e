"""Exact CP-SAT model for FIG-OP (OR-Tools), with a certified bound.

The model
---------
``add_circuit`` over the root, the reachable nodes and the sink (the fixed end, or a
dummy for a free end and a closed tour), with a self-loop literal per optional node
(the node is skipped) and the arc sink -> root fixed.  Costs are integers: each action
cost is scaled by ``scale`` and **rounded down**; arrival costs ``tau_v`` follow the
arcs (``tau_j >= tau_i + floor(c_ij * scale)`` when arc ``(i, j)`` is used) and the
budget holds on the rounded costs.  Every truly feasible path is therefore feasible in
the model, and ``tau_v / scale`` is at most its true arrival cost.

The reward of node ``v`` is bounded by ``r_v * PWL(tau_v / scale)`` with one boolean per
segment of the piecewise-linear over-estimator of ``F`` (:mod:`figop_opt.models.pwl`),
its coefficients scaled by ``reward_scale`` and **rounded up**.  Since ``PWL >= F`` and
both are non-increasing, the model over-estimates every path's objective: CP-SAT's
objective bound, divided by ``reward_scale``, bounds the true optimum.

The path CP-SAT returns is scored by the evaluator with the true costs and ``F``; one
that the rounding made look feasible but is over budget is excluded by a no-good cut in
the next round.  Rounds refine the estimator at the arrival costs met, as in the MILP,
until the certified gap is within ``tolerance`` or time runs out.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import version
from typing import Any, ClassVar

from ortools.sat.python import cp_model

from figop_opt.evaluate import evaluate
from figop_opt.instance import Instance
from figop_opt.interrupts import on_interrupt, stoppable
from figop_opt.models._common import (
    Graph,
    build_graph,
    check_scale,
    earliest_bound,
    finish,
    infeasible,
    over_reach,
    reward_scale_for,
)
from figop_opt.models._cpsat_model import CPModel, build
from figop_opt.models._incumbent import SHARES, begin, clock, first_incumbent
from figop_opt.models._rounds import Rounds
from figop_opt.models.bounds import eliminate_arcs, grain_floor, value_grain
from figop_opt.models.pwl import MAX_SEGMENTS
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import TOLERANCE, Result, Termination, solver_version
from figop_opt.stats import ExactStats
from figop_opt.stop import AnyOf, StoppingCriterion
from figop_opt.threads import MAX_THREADS, threads

__all__ = ["MAX_NODES", "CPSATParams", "CPSATStats", "TooLargeError", "map_status", "solve"]

logger = logging.getLogger(__name__)

#: Most reachable optional nodes the model is built for: beyond, its arcs (up to
#: ``MAX_NODES**2``) take longer to build than any time limit of seconds, and
#: :func:`solve` refuses the instance, counting them in O(n^2) before any other work.
MAX_NODES = 400


class TooLargeError(ValueError):
    """The instance has more reachable optional nodes than the model is built for."""


#: Largest budget in integer cost units the refinement may scale to.
_MAX_UNITS = 2e9

_STATUS: dict[Any, tuple[Termination, bool]] = {
    # CP-SAT status -> (termination, has a solution)
    cp_model.OPTIMAL: (Termination.OPTIMAL, True),
    cp_model.FEASIBLE: (Termination.TIME_LIMIT, True),
    cp_model.INFEASIBLE: (Termination.INFEASIBLE, False),
    cp_model.MODEL_INVALID: (Termination.ERROR, False),
    cp_model.UNKNOWN: (Termination.TIME_LIMIT, False),
}


def map_status(status: Any) -> tuple[Termination, bool]:
    """The Result vocabulary's termination for a CP-SAT status, and whether a solution
    comes with it.

    Raises
    ------
    RuntimeError
        For a status this module does not know, naming it.
    """
    try:
        return _STATUS[status]
    except (KeyError, TypeError, ValueError):
        raise RuntimeError(f"unknown CP-SAT status {status!r}") from None


@dataclass(frozen=True, eq=False)
class CPSATStats(ExactStats):
    """What CP-SAT reports in ``Result.stats`` (besides :class:`ExactStats`'s; its
    ``rounds`` hold each round's CP-SAT status, build time, segments, certified gap and
    whether rounding made its path infeasible).

    Attributes
    ----------
    scale, reward_scale
        Integer units per cost unit (the last used) and per objective unit.
    workers, linearization_level
        CP-SAT's search workers and linearization level.
    arcs, arcs_kept, prune_floor
        With ``prune``: the arcs, those kept, and the most a path through a dropped arc
        is worth.
    """

    scale: float | None = None
    reward_scale: float | None = None
    workers: int | None = None
    linearization_level: int | None = None
    arcs: int | None = None
    arcs_kept: int | None = None
    prune_floor: float | None = None


@dataclass(frozen=True)
class CPSATParams(Params):
    """Parameters of the CP-SAT model.

    Attributes
    ----------
    scale
        Integer units per cost unit, or None to choose ``10**k`` so that the budget is
        about ``2e6`` units.  Multiplied by 10 (up to ``max_scale``) in a round that
        finds nothing new to refine, since the rounding of costs is then the gap.
    reward_scale
        Integer units per objective unit, or None to choose one so that the largest
        possible objective is about ``1e9`` units.
    segments
        Curvature-placed segments of the first over-estimator (1 to
        :data:`~figop_opt.models.pwl.MAX_SEGMENTS`, 1,000: a line a node each).
    tolerance
        Certified relative gap at which the result is OPTIMAL.
    max_rounds
        Most refinement rounds.
    workers
        CP-SAT search workers, or None: 8 for a constant ``F`` (the plain circuit model,
        whose bound CP-SAT's portfolio of extra workers closes on the tight classic
        budgets), otherwise 2 or :func:`figop_opt.threads.threads` if fewer (more workers do
        not prove a frontloaded model faster).  The classic model keeps its 8 under a
        thread budget: they are a portfolio of searches, not a speed-up.
    linearization_level
        CP-SAT's ``linearization_level``, or None: 2 (circuit cuts in the LP) for a
        constant ``F``, CP-SAT's default otherwise.
    log
        Show CP-SAT's search log.
    beam
        Width of the DP beam search for the first incumbent and hint
        (0: no heuristic start).  With a constant ``F``, or too many nodes for the DP,
        FIG-GLS gives the start instead (:func:`~figop_opt.models._incumbent.first_incumbent`).
    pair_cuts
        Forbid visiting both nodes of each pair no feasible path can hold (see
        :func:`~figop_opt.models._common.conflicting_pairs`).
    prune
        Drop, before the model is built, the arcs no path better than the first
        incumbent can use (:func:`~figop_opt.models.bounds.eliminate_arcs`: walk bounds
        with visit prices), or None: on for a constant ``F``, where tight budgets leave
        a quarter of the arcs or fewer and the smaller model proves much sooner; off
        otherwise, where a frontloaded ``F``'s walk bounds keep most arcs and the
        pruning costs more than it saves.  The bound is then
        the larger of CP-SAT's and the pruning's threshold, the incumbent plus the
        objective's grain.
    """

    scale: float | None = None
    reward_scale: float | None = None
    segments: int = 16
    tolerance: float = TOLERANCE
    max_rounds: int = 25
    workers: int | None = None
    log: bool = False
    beam: int = 64
    pair_cuts: bool = True
    linearization_level: int | None = None
    prune: bool | None = None

    TOML_TABLE: ClassVar[str] = "cpsat"

    def __post_init__(self) -> None:
        for name in ("scale", "reward_scale"):
            self._number(name, 0.0, open_low=True, optional=True)
        for name, least in (("max_rounds", 1), ("beam", 0)):
            self._int(name, least)
        self._int("segments", 1, most=MAX_SEGMENTS)
        self._int("workers", 1, optional=True, most=MAX_THREADS)
        self._int("linearization_level", 0, optional=True, most=2)
        self._number("tolerance", 0.0, 1.0, open_high=True)
        for flag in ("pair_cuts", "log"):
            self._bool(flag)
        if self.prune is not None:
            self._bool("prune")


def _scales(instance: Instance, params: CPSATParams) -> tuple[float, float]:
    scale = params.scale
    if scale is None:
        scale = 10.0 ** math.floor(math.log10(2e6 / instance.budget))
    check_scale(instance.budget, scale, "CPSATParams.scale")
    reward_scale = params.reward_scale
    if reward_scale is None:
        top = float(instance.rewards.sum()) * float(instance.frontload(0.0))
        reward_scale = reward_scale_for(top)
    return float(scale), float(reward_scale)


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: CPSATParams | Mapping[str, Any] | None = None,
) -> Result:
    """Solve an instance with CP-SAT and certify the gap under the true costs and ``F``.

    Parameters
    ----------
    instance
        The instance (any end mode, any frontload family).
    stop, time_limit
        The stopping criterion (asked once per refinement round; CP-SAT gets the
        seconds left) and a time limit in seconds for the whole call
        (:func:`figop_opt.stop.criterion`).
    seed
        CP-SAT's random seed (taken modulo 2**31, the range CP-SAT accepts).
    initial
        A path to hint; the result is never worse than it.
    params
        :class:`CPSATParams`, or a mapping of its fields.

    Raises
    ------
    TooLargeError
        With more than :data:`MAX_NODES` reachable optional nodes.

    Returns
    -------
    Result
        ``stats`` reports the cost and reward scales used, ``compile_time`` (FIG-GLS's
        kernels made ready, on the clock) and, with ``prune``, ``arcs``,
        ``arcs_kept`` and ``prune_floor`` (the most a path through a dropped arc is
        worth).
    """
    return _solve(
        instance, stop=stop, time_limit=time_limit, seed=seed, initial=initial, params=params
    )


def _solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    initial: Sequence[int] | None = None,
    params: CPSATParams | Mapping[str, Any] | None = None,
) -> Result:
    """The work of :func:`solve`, whose docstring gives the arguments and the result."""
    prm = CPSATParams.coerce(params)
    if (least := over_reach(instance, MAX_NODES)) is not None:
        raise TooLargeError(
            f"instance.n: cpsat models at most {MAX_NODES} reachable optional nodes, got "
            f"at least {least} (the exact portfolio gives FIG-GLS's path and a bound)"
        )
    crit, t0, compile_time = begin(instance, stop, time_limit, initial, seed=seed)
    graph = build_graph(instance)
    rounds = _CPSATRounds.configure(instance, prm, int(seed), compile_time)
    version = _version()
    path, value = first_incumbent(instance, initial, prm.beam, crit, graph)
    if not graph.arcs:
        return infeasible(instance, "cpsat", version, t0, rounds.stats, CPSATStats)
    # Every node at its earliest arrival: a bound that holds whatever CP-SAT reaches
    # (on every arc: computed before the pruning).
    first_bound = earliest_bound(graph, 1e-9)
    proved = False
    if (prm.prune if prm.prune is not None else instance.frontload.is_constant) and path:
        graph, proved = rounds.prune(graph, value, crit)
    rounds.graph = graph
    state = Rounds(instance, graph, crit, prm.tolerance, path, value, first_bound,
                   Progress(logger, "cpsat", start=t0))  # fmt: skip
    if proved:
        # No path beats the pruning's threshold: the incumbent is within it.
        state.tighten(max(rounds.floor, value))
    status = Termination.OPTIMAL if proved else state.run(prm.max_rounds, rounds)
    return finish(
        instance, state.path, state.value, state.bound, status,
        solver="cpsat", version=version, t0=t0, stats=rounds.stats, kind=CPSATStats,
    )  # fmt: skip


@dataclass
class _CPSATRounds:
    """CP-SAT's refinement rounds (a :class:`~figop_opt.models._rounds.RoundSolver`):
    each builds the model on the over-estimator so far, hinted with the incumbent,
    solves it, and hands the path and bound to
    :class:`~figop_opt.models._rounds.Rounds`.  A round that finds no new arrival cost
    refines the cost scale instead.

    Attributes
    ----------
    scale, reward_scale
        The integer units of costs and rewards (``scale`` grows by 10 when a round
        finds nothing new to refine).
    floor
        The most a path through an arc the pruning dropped is worth (-inf: none
        dropped).
    nogoods
        The paths the rounding of costs made look feasible, excluded from later rounds.
    last_build
        The seconds the last model took to build: a round that has less left stops.
    """

    prm: CPSATParams
    seed: int
    workers: int
    linearization: int | None
    scale: float
    reward_scale: float
    stats: dict[str, Any]
    graph: Graph | None = None
    floor: float = -math.inf
    nogoods: list[list[tuple[int, int]]] = field(default_factory=list)
    last_build: float = 0.0

    @classmethod
    def configure(
        cls, instance: Instance, prm: CPSATParams, seed: int, compile_time: float
    ) -> _CPSATRounds:
        """The scales, workers and linearization for ``instance``, and their stats."""
        scale, reward_scale = _scales(instance, prm)
        constant = instance.frontload.is_constant
        workers = prm.workers if prm.workers is not None else (8 if constant else min(2, threads()))
        lin = prm.linearization_level
        if lin is None and constant:
            lin = 2
        stats: dict[str, Any] = {
            "scale": scale,
            "reward_scale": reward_scale,
            "workers": workers,
            "linearization_level": lin,
            "rounds": [],
            "build_time": 0.0,
            "compile_time": compile_time,
        }
        return cls(prm, seed, workers, lin, scale, reward_scale, stats)

    def prune(self, graph: Graph, value: float, crit: AnyOf) -> tuple[Graph, bool]:
        """The graph without the arcs no path worth more than ``value`` uses
        (:func:`_pruned`), and whether that proves the incumbent."""
        tb = time.perf_counter()
        self.stats["arcs"] = len(graph.arcs)
        graph, self.floor, proved = _pruned(graph, value, self.prm.tolerance, crit)
        self.stats["build_time"] += time.perf_counter() - tb
        self.stats["arcs_kept"] = len(graph.arcs)
        self.stats["prune_floor"] = self.floor
        return graph, proved

    def _solver(self, remaining: float) -> cp_model.CpSolver:
        solver = cp_model.CpSolver()
        if math.isfinite(remaining):
            solver.parameters.max_time_in_seconds = max(remaining, 0.01)
        solver.parameters.num_workers = self.workers
        if self.linearization is not None:
            solver.parameters.linearization_level = self.linearization
        solver.parameters.random_seed = self.seed % 2**31  # an int32 there
        solver.parameters.log_search_progress = self.prm.log
        # Ctrl-C is the caller's (figop_opt.stop.interrupt stops the search), not taken
        # by CP-SAT's own handler and lost to the caller.
        solver.parameters.catch_sigint_signal = False
        return solver

    def solve_round(self, state: Rounds, round_no: int) -> Termination | None:
        """One round: build, solve, settle (see :class:`_CPSATRounds`)."""
        graph = state.graph
        if state.stop.seconds_left() < self.last_build:
            return Termination.TIME_LIMIT  # the round's model would not be built in time
        tb = time.perf_counter()
        pwl = state.overestimator(self.prm.segments)
        built = build(graph, pwl, self.scale, self.reward_scale, self.nogoods, self.prm.pair_cuts)
        if state.path is not None:
            for a in graph.hops(state.path):
                if a in built.arcs:
                    built.model.add_hint(built.arcs[a], 1)
        build_time = self.last_build = time.perf_counter() - tb
        self.stats["build_time"] += build_time
        solver = self._solver(state.stop.seconds_left())
        with on_interrupt(solver.stop_search):
            code = solver.solve(built.model)
        info: dict[str, Any] = {
            "status": solver.status_name(code),
            "build_time": build_time,
            "segments": None if pwl is None else pwl.segments,
        }
        self.stats["rounds"].append(info)
        return self._settle(state, built, solver, code, info)

    def _settle(
        self,
        state: Rounds,
        built: CPModel,
        solver: cp_model.CpSolver,
        code: Any,
        info: dict[str, Any],
    ) -> Termination | None:
        """The round's path and bound handed to the rounds; a status when they end."""
        term, has = map_status(code)
        if term is Termination.ERROR:
            return term
        if term is Termination.INFEASIBLE and math.isfinite(self.floor):
            # The pruned model has no path: none beats the pruning's threshold.
            state.tighten(max(self.floor, state.value))
            return Termination.OPTIMAL
        if term is Termination.INFEASIBLE:
            # The relaxation has no feasible path, so the instance has none; with a
            # feasible incumbent in hand that would be a modelling error.
            return Termination.INFEASIBLE if state.path is None else Termination.ERROR
        cp_path = None
        if has:
            succ = {i: j for (i, j), lit in built.arcs.items() if solver.boolean_value(lit)}
            cp_path = state.graph.to_path(succ)
            if cp_path is not None and not evaluate(state.instance, cp_path).feasible:
                self.nogoods.append(state.graph.hops(cp_path))
                info["rounding_infeasible"] = True
        # CP-SAT's bound is trusted only with a solution in hand: stopped before it had
        # one (UNKNOWN) it was seen to report 0, below the optimum.
        bound = solver.best_objective_bound / self.reward_scale if has else math.inf
        status = state.settle(
            term, cp_path, max(bound, 0.0, self.floor) if math.isfinite(bound) else None, info
        )
        if status is not None:
            return status
        if not state.fresh(cp_path) and not info.get("rounding_infeasible"):
            # Nothing new to refine: the rounding of costs is the gap.
            if self.scale * state.instance.budget * 10 > _MAX_UNITS:
                return Termination.ITERATION_LIMIT
            self.scale *= 10.0
            self.stats["scale"] = self.scale
        return None


def _pruned(graph: Graph, value: float, tolerance: float, stop: AnyOf) -> tuple[Graph, float, bool]:
    """The graph without the arcs no path worth more than the incumbent's ``value`` (by
    the grain, or by half the tolerance) can use; the most a path using a dropped arc
    is worth; and whether no path at all is worth more.  The pruning gets
    :attr:`~figop_opt.models._incumbent.TimeShares.prune` of the time left."""
    grain = value_grain(graph.instance)
    if grain is not None:
        target = value + grain * (1 - 1e-6)
        # Paths are worth multiples of the grain: one at most the target is worth at
        # most the incumbent.
        floor = grain_floor(target, grain)
    else:
        # Half the tolerance, in Result.gap's terms (relative at every scale).
        target = floor = value + 0.5 * tolerance * abs(value)
    part = clock(stop).share(SHARES.prune)
    smaller, root_bound = eliminate_arcs(graph, target, deadline=part.deadline)
    return smaller, floor, root_bound <= target or not smaller.arcs


def _version() -> str:
    return solver_version(f"OR-Tools {version('ortools')}")
