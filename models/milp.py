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

import heapq
import itertools
import logging
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib.metadata import version
from typing import Any, ClassVar, Literal

import highspy
import numpy as np
import pyomo.environ as pyo
from pyomo.contrib.solver.common.factory import SolverFactory
from pyomo.contrib.solver.common.results import SolutionStatus as PyoSolutionStatus
from pyomo.contrib.solver.common.results import TerminationCondition as TC  # noqa: N817
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

from figop_opt.evaluate import budget_limit
from figop_opt.frontload import Exponential, Frontload, Logistic
from figop_opt.instance import Instance
from figop_opt.interrupts import interrupted, on_interrupt, passed, stoppable
from figop_opt.models._common import (
    Graph,
    build_graph,
    conflicting_pairs,
    decode_successors,
    earliest_bound,
    finish,
    infeasible,
    over_reach,
)
from figop_opt.models._incumbent import SHARES, begin, clock, first_incumbent
from figop_opt.models._rounds import Rounds
from figop_opt.models.pwl import PiecewiseOverEstimator
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import TOLERANCE, Result, Termination, solver_version
from figop_opt.stats import ExactStats
from figop_opt.stop import StoppingCriterion
from figop_opt.threads import threads_capped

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

Formulation = Literal["auto", "mtz", "flow", "dfj"]

#: Every Pyomo termination condition and what it means here.  ``None`` marks the
#: conditions after which the round's solution and bound are used as they are.
_TERMINATION: dict[TC, Termination] = {
    TC.convergenceCriteriaSatisfied: Termination.OPTIMAL,
    TC.maxTimeLimit: Termination.TIME_LIMIT,
    TC.iterationLimit: Termination.ITERATION_LIMIT,
    TC.objectiveLimit: Termination.ITERATION_LIMIT,
    TC.minStepLength: Termination.ERROR,
    TC.unbounded: Termination.ERROR,
    TC.provenInfeasible: Termination.INFEASIBLE,
    TC.locallyInfeasible: Termination.INFEASIBLE,
    TC.infeasibleOrUnbounded: Termination.INFEASIBLE,
    TC.error: Termination.ERROR,
    TC.interrupted: Termination.INTERRUPTED,
    TC.licensingProblems: Termination.ERROR,
    TC.emptyModel: Termination.ERROR,
    TC.unknown: Termination.ERROR,
}


def map_termination(condition: Any) -> Termination:
    """The Result vocabulary's name for a Pyomo termination condition.

    Raises
    ------
    RuntimeError
        For a condition this module does not know, naming it.
    """
    try:
        return _TERMINATION[condition]
    except (KeyError, TypeError):
        raise RuntimeError(f"unknown Pyomo/HiGHS termination condition {condition!r}") from None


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
        Curvature-placed segments of the first over-estimator (``>= 1``).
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
        for name, least in (("cut_rounds", 0), ("prefixes", 0), ("max_rounds", 1), ("beam", 0),
                            ("segments", 1)):  # fmt: skip
            self._int(name, least)
        self._int("threads", 1, optional=True)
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


def _zero_cycles(graph: Graph) -> bool:
    nodes = set(graph.nodes)
    return any(graph.cost[a] <= 0.0 for a in graph.arcs if a[0] in nodes and a[1] in nodes)


@dataclass(frozen=True)
class Prefixes:
    """The enumerated path prefixes: every elementary path from the root whose nodes
    all arrive by ``horizon``.

    Attributes
    ----------
    horizon
        ``H``: every path's nodes arriving by ``H`` form one of the prefixes.
    nodes, arrivals
        Per prefix, its optional nodes in order and their arrival costs (the first
        prefix is the empty one, the root alone).
    """

    horizon: float
    nodes: tuple[tuple[int, ...], ...]
    arrivals: tuple[tuple[float, ...], ...]

    def last(self, p: int, root: int) -> tuple[int, float]:
        """Prefix ``p``'s last node (the root for the empty prefix) and its arrival."""
        return (self.nodes[p][-1], self.arrivals[p][-1]) if self.nodes[p] else (root, 0.0)

    def maximal(self, graph: Graph, path: Sequence[int]) -> int | None:
        """The index of ``path``'s maximal prefix, or None if it is not enumerated."""
        nodes: list[int] = []
        acc = 0.0
        optional = set(graph.nodes)
        for i, j in graph.hops(path):
            acc += graph.cost[i, j]
            if j not in optional or acc > self.horizon:
                break
            nodes.append(j)
        key = tuple(nodes)
        return next((p for p, ns in enumerate(self.nodes) if ns == key), None)


def flat_horizon(f: Frontload, budget: float, share: float = 0.99) -> float:
    """The cost by which ``F`` has made ``share`` of its drop on ``[0, budget]``."""
    lo_f, hi_f = f.value_range(0.0, budget)
    target = hi_f - share * (hi_f - lo_f)
    lo, hi = 0.0, float(budget)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if f(mid) <= target:
            hi = mid
        else:
            lo = mid
    return hi


def enumerate_prefixes(graph: Graph, most: int, horizon: float) -> Prefixes:
    """Path prefixes in order of their last arrival, up to ``most`` of them and up to
    ``horizon``; the returned horizon is the largest at which the set is complete.

    A prefix is extended only by arcs of the (budget-pruned) graph to optional nodes it
    does not hold, arriving no later than the node's latest possible arrival.
    """
    inst = graph.instance
    root = inst.root
    optional = set(graph.nodes)
    succ: dict[int, list[int]] = {}
    for i, j in graph.arcs:
        if j in optional:
            succ.setdefault(i, []).append(j)
    heap: list[tuple[float, int, tuple[int, ...], tuple[float, ...]]] = [(0.0, 0, (), ())]
    count = 1
    nodes: list[tuple[int, ...]] = []
    times: list[tuple[float, ...]] = []
    limit = float(horizon)
    while heap:
        t, _, ns, ts = heapq.heappop(heap)
        if len(nodes) >= most:
            # Complete up to (not including) t: drop the ties of t already taken.
            while len(nodes) > 1 and times[-1][-1] >= t:
                nodes.pop()
                times.pop()
            limit = math.nextafter(t, -math.inf)
            break
        nodes.append(ns)
        times.append(ts)
        v = ns[-1] if ns else root
        held = set(ns)
        for j in succ.get(v, []):
            tj = t + graph.cost[v, j]
            if j not in held and tj <= horizon and tj <= graph.ub[j]:
                heapq.heappush(heap, (tj, count, (*ns, j), (*ts, tj)))
                count += 1
    return Prefixes(limit, tuple(nodes), tuple(times))


#: Most reachable optional nodes the model is built for (as CP-SAT's): beyond, the
#: instance is refused, counted in O(n^2) before any other work.
MAX_NODES = 400


class TooLargeError(ValueError):
    """The instance has more reachable optional nodes than the model is built for."""


#: The time Pyomo takes to hand a model to HiGHS, as a multiple of the time it took to
#: build it, with a margin (measured: 15 s after 6 s at n = 320).
_HANDOVER = 3.0


class BuildTimeout(BaseException):
    """The model's building passed its deadline.

    A BaseException, so that Pyomo's ``except Exception`` around a rule lets it through.
    """


class _QuietTimeout(logging.Filter):
    """Drops Pyomo's "Constructing component ... failed" record of a BuildTimeout: the
    stop is planned, not an error."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "BuildTimeout" not in record.getMessage()


logging.getLogger("pyomo.core").addFilter(_QuietTimeout())


class _QuietCancel(logging.Filter):
    """Drops Pyomo's "unhandled status kInterrupt" warning after an interrupt cancelled
    HiGHS (:func:`_canceller`): the stop is asked for, and the result says so."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not (interrupted() and "kInterrupt" in record.getMessage())


logging.getLogger("pyomo.contrib.solver.solvers.highs").addFilter(_QuietCancel())


def _constraints(deadline: float) -> Callable[..., pyo.Constraint]:
    """``pyo.Constraint`` whose rule checks ``deadline`` at every index it generates
    (and whose expression form checks it once)."""

    def check() -> None:
        if passed(deadline):
            raise BuildTimeout

    def con(*index: Any, rule: Callable[..., Any] | None = None, expr: Any = None) -> Any:
        check()
        if rule is None:
            return pyo.Constraint(*index, expr=expr)

        def timed(*args: Any) -> Any:
            check()
            return rule(*args)

        return pyo.Constraint(*index, rule=timed)

    return con


def build_model(
    graph: Graph,
    pwl: PiecewiseOverEstimator | None,
    formulation: Formulation = "mtz",
    pair_cuts: bool = False,
    prefixes: Prefixes | None = None,
    deadline: float = math.inf,
) -> pyo.ConcreteModel:
    """The Pyomo model of an instance's graph with a given over-estimator of ``F``.

    ``pwl`` None means a constant ``F`` (reward ``r_i y_i``); ``prefixes`` adds the
    path-prefix weights (see the module docstring).  Building stops with
    :class:`BuildTimeout` once ``perf_counter()`` passes ``deadline`` (checked at every
    constraint Pyomo generates).
    """
    con = _constraints(deadline)
    inst = graph.instance
    root, sink = inst.root, graph.sink
    nodes = list(graph.nodes)
    timed = graph.timed
    rewarded = [v for v in timed if inst.rewards[v] > 0]
    arcs = list(graph.arcs)
    m = pyo.ConcreteModel(name="figop")
    m.A = pyo.Set(initialize=arcs, dimen=2, ordered=True)
    m.N = pyo.Set(initialize=nodes, ordered=True)
    m.T = pyo.Set(initialize=timed, ordered=True)
    m.x = pyo.Var(m.A, domain=pyo.Binary)
    m.y = pyo.Var(m.N, domain=pyo.Binary)
    lb, ub, c = graph.lb, graph.ub, graph.cost
    m.t = pyo.Var(m.T, bounds=lambda _, v: (0.0, ub[v]))
    out_arcs: dict[int, list[tuple[int, int]]] = {v: [] for v in [root, sink, *nodes]}
    in_arcs: dict[int, list[tuple[int, int]]] = {v: [] for v in [root, sink, *nodes]}
    for a in arcs:
        out_arcs[a[0]].append(a)
        in_arcs[a[1]].append(a)

    m.leave_root = con(expr=sum(m.x[a] for a in out_arcs[root]) == 1)
    m.enter_sink = con(expr=sum(m.x[a] for a in in_arcs[sink]) == 1)
    m.flow_in = con(m.N, rule=lambda mm, v: sum(mm.x[a] for a in in_arcs[v]) == mm.y[v])
    m.flow_out = con(m.N, rule=lambda mm, v: sum(mm.x[a] for a in out_arcs[v]) == mm.y[v])
    m.budget = con(expr=sum(c[a] * m.x[a] for a in arcs) <= inst.budget)
    m.t_low = con(m.N, rule=lambda mm, v: mm.t[v] >= lb[v] * mm.y[v])
    m.t_high = con(m.N, rule=lambda mm, v: mm.t[v] <= ub[v] * mm.y[v])
    two = [(i, j) for (i, j) in arcs if i in m.N and j in m.N and (j, i) in m.A and i < j]
    m.two_cycle = con(two, rule=lambda mm, i, j: mm.x[i, j] + mm.x[j, i] <= mm.y[i])
    if pair_cuts:
        pairs = conflicting_pairs(graph)
        m.pairs = con(
            range(len(pairs)), rule=lambda mm, k: mm.y[pairs[k][0]] + mm.y[pairs[k][1]] <= 1
        )

    inner = [a for a in arcs if a[1] in m.T]
    if formulation == "dfj":
        if pwl is not None:
            raise ValueError("MILPParams.formulation 'dfj' needs a constant F")
        # Subtours are cut in a loop (see solve); arrival costs are not needed.
        m.gsec = pyo.ConstraintList()
    elif formulation == "mtz":

        def mtz(mm: Any, i: int, j: int) -> Any:
            if i == root:
                return mm.t[j] >= c[i, j] * mm.x[i, j]
            return mm.t[j] >= mm.t[i] + c[i, j] - (ub[i] + c[i, j]) * (1 - mm.x[i, j])

        m.arrival = con(inner, rule=mtz)
    else:
        # f_ij: the arrival cost at j when arc (i, j) is used, else 0.
        # The sink is reached at the path's total cost: at most the budget.
        limit = budget_limit(inst.budget)
        head_ub = {a: ub[a[1]] if a[1] in m.N or a[1] in m.T else limit for a in arcs}
        m.f = pyo.Var(m.A, bounds=lambda _, i, j: (0.0, head_ub[i, j]))
        m.f_root = con(out_arcs[root], rule=lambda mm, i, j: mm.f[i, j] == c[i, j] * mm.x[i, j])
        later = [a for a in arcs if a[0] != root]
        m.f_lo = con(later, rule=lambda mm, i, j: mm.f[i, j] >= (lb[i] + c[i, j]) * mm.x[i, j])
        m.f_hi = con(m.A, rule=lambda mm, i, j: mm.f[i, j] <= head_ub[i, j] * mm.x[i, j])
        m.conserve = con(
            m.N,
            rule=lambda mm, v: (
                sum(mm.f[a] for a in out_arcs[v])
                == sum(mm.f[a] for a in in_arcs[v]) + sum(c[a] * mm.x[a] for a in out_arcs[v])
            ),
        )
        m.t_def = con(m.T, rule=lambda mm, v: mm.t[v] == sum(mm.f[a] for a in in_arcs[v]))

    if formulation != "dfj" and _zero_cycles(graph):
        size = len(nodes)
        m.u = pyo.Var(m.N, bounds=(0.0, float(size)))
        m.u_low = con(m.N, rule=lambda mm, v: mm.u[v] >= mm.y[v])
        zero = [a for a in arcs if a[0] in m.N and a[1] in m.N]
        m.order = con(zero, rule=lambda mm, i, j: mm.u[j] >= mm.u[i] + 1 - size * (1 - mm.x[i, j]))

    f = inst.frontload
    rewards = inst.rewards
    m.R = pyo.Set(initialize=rewarded, ordered=True)
    m.z = pyo.Var(m.R, bounds=(0.0, None))

    def visited(mm: Any, v: int) -> Any:
        return 1 if v == sink else mm.y[v]

    m.cap = con(m.R, rule=lambda mm, v: mm.z[v] <= float(rewards[v] * f(lb[v])) * visited(mm, v))
    if pwl is not None:
        seg = {
            v: [k for k in range(pwl.segments) if pwl.q[k] <= ub[v] and pwl.q[k + 1] >= lb[v]]
            for v in rewarded
        }
        index = [(v, k) for v in rewarded for k in seg[v]]
        m.S = pyo.Set(initialize=index, dimen=2, ordered=True)
        m.w = pyo.Var(m.S, domain=pyo.Binary)
        m.tau = pyo.Var(m.S, bounds=(0.0, None))
        m.pick = con(m.R, rule=lambda mm, v: sum(mm.w[v, k] for k in seg[v]) == visited(mm, v))
        m.split = con(m.R, rule=lambda mm, v: mm.t[v] == sum(mm.tau[v, k] for k in seg[v]))
        m.tau_lo = con(m.S, rule=lambda mm, v, k: mm.tau[v, k] >= float(pwl.q[k]) * mm.w[v, k])
        m.tau_hi = con(m.S, rule=lambda mm, v, k: mm.tau[v, k] <= float(pwl.q[k + 1]) * mm.w[v, k])
        m.gain = con(
            m.R,
            rule=lambda mm, v: (
                mm.z[v]
                <= float(rewards[v])
                * sum(
                    float(pwl.alpha[k]) * mm.w[v, k] + float(pwl.beta[k]) * mm.tau[v, k]
                    for k in seg[v]
                )
            ),
        )
    else:
        value = float(f(0.0))
        m.gain = con(m.R, rule=lambda mm, v: mm.z[v] <= float(rewards[v]) * value * visited(mm, v))
    if prefixes is not None and formulation != "dfj":
        _add_prefixes(m, graph, prefixes, deadline)
        m._prefixes = prefixes
    m.obj = pyo.Objective(expr=sum(m.z[v] for v in m.R), sense=pyo.maximize)
    return m


def _add_prefixes(
    m: pyo.ConcreteModel, graph: Graph, pre: Prefixes, deadline: float = math.inf
) -> None:
    """The prefix weights and their links to arcs, rewards and arrival costs."""
    con = _constraints(deadline)
    inst = graph.instance
    f = inst.frontload
    root = inst.root
    horizon = pre.horizon
    optional = set(graph.nodes)
    by_arc: dict[tuple[int, int], list[int]] = {}
    by_node: dict[int, list[tuple[int, float]]] = {}
    by_last: dict[int, list[int]] = {}
    for p, (ns, ts) in enumerate(zip(pre.nodes, pre.arrivals, strict=True)):
        seq = (root, *ns)
        for a in itertools.pairwise(seq):
            by_arc.setdefault(a, []).append(p)
        for v, tv in zip(ns, ts, strict=True):
            by_node.setdefault(v, []).append((p, tv))
        by_last.setdefault(pre.last(p, root)[0], []).append(p)
    m.P = pyo.RangeSet(0, len(pre.nodes) - 1)
    m.lam = pyo.Var(m.P, bounds=(0.0, 1.0))
    m.lam_one = con(expr=sum(m.lam[p] for p in m.P) == 1)
    m.lam_arc = con(
        list(by_arc), rule=lambda mm, i, j: sum(mm.lam[p] for p in by_arc[i, j]) <= mm.x[i, j]
    )
    fh = float(f(horizon))

    def early(mm: Any, v: int) -> Any:
        return sum(mm.lam[p] for p, _ in by_node.get(v, []))

    m.lam_node = con(
        [v for v in graph.nodes if v in by_node], rule=lambda mm, v: early(mm, v) <= mm.y[v]
    )
    m.lam_gain = con(
        [v for v in m.R if v in optional],
        rule=lambda mm, v: (
            mm.z[v]
            <= float(inst.rewards[v])
            * (
                sum(float(f(tv)) * mm.lam[p] for p, tv in by_node.get(v, []))
                + fh * (mm.y[v] - early(mm, v))
            )
        ),
    )
    m.lam_time = con(
        list(graph.nodes),
        rule=lambda mm, v: (
            mm.t[v]
            >= sum(tv * mm.lam[p] for p, tv in by_node.get(v, []))
            + horizon * (mm.y[v] - early(mm, v))
        ),
    )
    # A prefix is maximal: the path leaves its last node by an arc arriving after H.
    leave = []
    for i, j in graph.arcs:
        if j not in optional:
            continue
        bad = [p for p in by_last.get(i, []) if pre.last(p, root)[1] + graph.cost[i, j] <= horizon]
        if bad:
            leave.append(((i, j), bad))
    m.lam_leave = con(
        range(len(leave)),
        rule=lambda mm, k: sum(mm.lam[p] for p in leave[k][1]) <= 1 - mm.x[leave[k][0]],
    )


Cut = tuple[tuple[tuple[int, int], ...], int]


def _add_cuts(model: pyo.ConcreteModel, cuts: Sequence[Cut]) -> None:
    if not hasattr(model, "conn"):
        model.conn = pyo.ConstraintList()
    for entering, u in cuts:
        model.conn.add(sum(model.x[a] for a in entering) >= model.y[u])


def connectivity_cuts(
    graph: Graph, x: dict[tuple[int, int], float], y: dict[int, float], tol: float = 1e-4
) -> list[Cut]:
    """Connectivity cuts ``x(in(S)) >= y_u`` that a fractional point violates.

    For each node ``u`` with ``y_u > tol`` a max-flow from the root to ``u`` on the
    capacities ``x`` gives a minimum cut; its far side ``S`` (the nodes the residual
    graph does not reach) yields a cut for each of its nodes that it violates by more
    than ``tol``.
    """
    root = graph.instance.root
    order = [root, *graph.nodes, graph.sink]
    ids = {v: k for k, v in enumerate(order)}
    arcs = list(graph.arcs)
    scale = 1e6
    cap = np.array([max(x[a], 0.0) for a in arcs])
    icap = np.floor(cap * scale).astype(np.int32)
    keep = icap > 0
    tail = np.array([ids[a[0]] for a in arcs], dtype=np.int32)
    head = np.array([ids[a[1]] for a in arcs], dtype=np.int32)
    size = len(order)
    net = csr_matrix((icap[keep], (tail[keep], head[keep])), shape=(size, size))
    found: list[Cut] = []
    seen: set[bytes] = set()
    for u in graph.nodes:
        if y[u] <= tol:
            continue
        flow = maximum_flow(net, ids[root], ids[u])
        if flow.flow_value >= (y[u] - tol) * scale:
            continue
        residual = (net - flow.flow).tocsr()
        residual.data = (residual.data > 0).astype(np.int8)
        residual.eliminate_zeros()
        reach = breadth_first_order(residual, ids[root], directed=True, return_predecessors=False)
        far = np.ones(size, dtype=bool)
        far[reach] = False
        key = far.tobytes()
        if not far[ids[u]] or key in seen:
            continue
        seen.add(key)
        entering = tuple(a for k, a in enumerate(arcs) if far[head[k]] and not far[tail[k]])
        inflow = sum(x[a] for a in entering)
        for v in graph.nodes:
            if far[ids[v]] and inflow < y[v] - tol:
                found.append((entering, v))
    return found


def _root_cuts(
    model: pyo.ConcreteModel, graph: Graph, rounds: int, deadline: float
) -> tuple[list[Cut], float | None]:
    """Separate connectivity cuts on the LP relaxation in rounds; the cuts found and
    the last LP value (None if no LP was solved)."""
    binaries = [v for v in model.component_data_objects(pyo.Var) if v.is_binary()]
    for var in binaries:
        var.domain = pyo.UnitInterval
    found: list[Cut] = []
    value = None
    opt = SolverFactory("highs")  # persistent: later rounds only add the new rows
    try:
        for _ in range(rounds):
            remaining = deadline - time.perf_counter()
            if remaining <= 0 or passed(deadline):
                break
            with _stoppable(opt):
                res = opt.solve(
                    model,
                    load_solutions=False,
                    raise_exception_on_nonoptimal_result=False,
                    time_limit=None if math.isinf(remaining) else remaining,
                )
            if res.termination_condition is not TC.convergenceCriteriaSatisfied:
                break
            value = res.incumbent_objective
            res.solution_loader.load_vars([*model.x.values(), *model.y.values()])
            x = {a: float(pyo.value(model.x[a])) for a in model.A}
            y = {v: float(pyo.value(model.y[v])) for v in model.N}
            cuts = connectivity_cuts(graph, x, y)
            if not cuts:
                break
            _add_cuts(model, cuts)
            found.extend(cuts)
    finally:
        for var in binaries:
            var.domain = pyo.Binary
    return found, value


def _set_path_values(
    model: pyo.ConcreteModel, graph: Graph, pwl: PiecewiseOverEstimator | None, path: Sequence[int]
) -> bool:
    """Give every model variable its value on ``path``; False if the path uses an arc
    the model does not have."""
    inst = graph.instance
    hops = graph.hops(path)
    nodes = [hop[0] for hop in hops]
    if any(a not in model.A for a in hops):
        return False
    used = set(hops)
    arrival: dict[int, float] = {}
    acc = 0.0
    for i, j in hops:
        acc += graph.cost[i, j]
        arrival[j] = acc
    for a in model.A:
        model.x[a].set_value(1.0 if a in used else 0.0)
        if hasattr(model, "f"):
            model.f[a].set_value(arrival[a[1]] if a in used else 0.0)
    for v in model.N:
        model.y[v].set_value(1.0 if v in arrival else 0.0)
    for v in model.T:
        model.t[v].set_value(arrival.get(v, 0.0))  # unused by dfj, harmless
    if hasattr(model, "u"):
        for pos, v in enumerate(nodes[1:], start=1):
            model.u[v].set_value(float(pos))
        for v in model.N:
            if v not in arrival:
                model.u[v].set_value(0.0)
    if hasattr(model, "lam"):
        pick = model._prefixes.maximal(graph, path)
        if pick is None:
            return False
        for p in model.P:
            model.lam[p].set_value(1.0 if p == pick else 0.0)
    f = inst.frontload
    for v in model.R:
        a = arrival.get(v)
        if hasattr(model, "w"):
            ks = [k for (vv, k) in model.S if vv == v]
            pick = None
            if a is not None and pwl is not None:
                pick = next((k for k in ks if pwl.q[k] - 1e-9 <= a <= pwl.q[k + 1] + 1e-9), None)
                if pick is None:
                    return False
            for k in ks:
                model.w[v, k].set_value(1.0 if k == pick else 0.0)
                model.tau[v, k].set_value(a if k == pick else 0.0)
        if a is None:
            model.z[v].set_value(0.0)
        else:
            model.z[v].set_value(float(inst.rewards[v] * f(a)))
    return True


def _set_warm_start(
    opt: Any,
    model: pyo.ConcreteModel,
    graph: Graph,
    pwl: PiecewiseOverEstimator | None,
    path: Sequence[int],
) -> bool:
    """Hand HiGHS a full starting solution (the path's values of every variable)."""
    try:
        if not _set_path_values(model, graph, pwl, path):
            return False
        opt.set_instance(model)
        highs = opt._solver_model  # the persistent highspy.Highs object (private API)
        var_map = opt._pyomo_var_to_solver_var_map
        full = np.zeros(highs.getNumCol())
        for var in model.component_data_objects(pyo.Var, active=True):
            col = var_map.get(id(var))
            if col is not None and var.value is not None:
                full[col] = float(var.value)
        sol = highspy.HighsSolution()
        sol.col_value = full.tolist()
        sol.value_valid = True
        return bool(highs.setSolution(sol) == highspy.HighsStatus.kOk)
    except Exception as exc:  # a private interface: never let it break a solve
        logger.debug("milp: warm start not set (%s)", exc)
        return False


def _canceller(opt: Any) -> Callable[[], None]:
    """What stops the HiGHS run behind ``opt`` at an interrupt: ``cancelSolve`` of its
    persistent ``highspy.Highs`` object (private API), which Pyomo makes interruptible
    before every run (``HandleKeyboardInterrupt``, HiGHS 1.8 on).  Without that
    interface an interrupt waits for HiGHS's own time limit."""

    def cancel() -> None:
        highs = getattr(opt, "_solver_model", None)
        if highs is not None and hasattr(highs, "cancelSolve"):
            highs.cancelSolve()

    return cancel


@contextmanager
def _stoppable(opt: Any) -> Iterator[None]:
    """Within the block (a HiGHS run of ``opt``), an interrupt
    (:func:`figop_opt.stop.interrupt`) cancels HiGHS.

    highspy runs HiGHS in a thread of its own and, called in the main thread, catches
    a Ctrl-C itself: it cancels the run, prints to stdout and returns, so the caller
    (``figop demo``, a script) would never see the Ctrl-C and would go on to its next
    solve.  :func:`solve` is :func:`figop_opt.stop.stoppable`: in the main thread it
    runs in a worker, where the Ctrl-C reaches the caller instead."""
    with on_interrupt(_canceller(opt)):
        yield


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
    crit, t0, compile_time = begin(instance, stop, time_limit, initial)
    graph = build_graph(instance)
    f = instance.frontload
    formulation: Formulation = prm.formulation
    if formulation == "auto":
        formulation = "flow"
    if formulation == "dfj" and not f.is_constant:
        raise ValueError("MILPParams.formulation 'dfj' needs a constant F")
    stats: dict[str, Any] = {
        "formulation": formulation,
        "rounds": [],
        "build_time": 0.0,
        "compile_time": compile_time,
    }
    version = _version()
    path, value = first_incumbent(instance, initial, prm.beam, crit, graph)
    if not graph.arcs:
        return infeasible(instance, "milp", version, t0, stats, MILPStats)
    # Every node at its earliest arrival: a bound that holds whatever HiGHS reaches.
    first_bound = earliest_bound(graph, prm.bound_safety)
    state = Rounds(instance, graph, crit, prm.tolerance, path, value, first_bound,
                   Progress(logger, "milp", start=t0))  # fmt: skip

    prefixes = None
    if prm.prefixes > 0 and not f.is_constant and formulation != "dfj":
        tp = time.perf_counter()
        prefixes = enumerate_prefixes(graph, prm.prefixes, flat_horizon(f, float(instance.budget)))
        stats["build_time"] += time.perf_counter() - tp
        stats["prefixes"] = len(prefixes.nodes)
        stats["prefix_horizon"] = prefixes.horizon
    cuts: list[Cut] = []
    last_build = 0.0

    def one_round(round_no: int) -> Termination | None:
        nonlocal cuts, last_build
        if crit.seconds_left() < last_build:
            return Termination.TIME_LIMIT  # the round's model would not be built in time
        tb = time.perf_counter()
        pwl = state.overestimator(prm.segments)
        try:
            model = build_model(
                graph, pwl, formulation, prm.pair_cuts, prefixes, deadline=crit.deadline()
            )
        except BuildTimeout:
            stats["build_time"] += time.perf_counter() - tb
            stats["build_stopped"] = True
            return Termination.TIME_LIMIT
        # Pyomo hands the model to HiGHS in up to 3 times the time it took to build
        # (n = 320: 15 s after 6 s), off HiGHS's clock and not to be interrupted: a
        # round that cannot afford it stops here with the incumbent and the bound.
        handover = _HANDOVER * (time.perf_counter() - tb)
        if crit.seconds_left() < handover:
            stats["build_time"] += time.perf_counter() - tb
            stats["build_stopped"] = True
            return Termination.TIME_LIMIT
        if formulation != "dfj" and prm.cut_rounds > 0:
            cut_stop = clock(crit).share(SHARES.root_cuts)
            # The LPs hand the model to HiGHS too: no root cuts when that would not leave
            # the LP itself most of their share.
            if round_no == 0 and cut_stop.seconds_left() > 2 * handover:
                tc = time.perf_counter()
                cuts, root_lp = _root_cuts(model, graph, prm.cut_rounds, cut_stop.deadline)
                stats["root_cuts"] = len(cuts)
                stats["root_lp"] = root_lp
                stats["root_cut_time"] = time.perf_counter() - tc
            elif round_no > 0:
                _add_cuts(model, cuts)
        if round_no == 0 and prm.write_model:
            model.write(prm.write_model, io_options={"symbolic_solver_labels": True})
        opt = SolverFactory("highs")
        warm = (
            prm.warm_start
            and state.path is not None
            and _set_warm_start(opt, model, graph, pwl, state.path)
        )
        build = time.perf_counter() - tb - stats.get("root_cut_time", 0.0) * (round_no == 0)
        stats["build_time"] += build
        last_build = build
        if crit.seconds_left() <= 0:
            return Termination.TIME_LIMIT
        options = {"random_seed": int(seed), "mip_feasibility_tolerance": 1e-9,
                   **prm.solver_options}  # fmt: skip
        cut_rounds = 0
        while True:
            # Pyomo reads HiGHS's answer back off HiGHS's clock (and hands it the model
            # if no warm start did): HiGHS gets the time left less the handover.
            remaining = crit.seconds_left() - (0.0 if warm else handover)
            if remaining <= 0.01:
                if cut_rounds == 0:
                    return Termination.TIME_LIMIT
                break
            with _stoppable(opt):
                res = opt.solve(
                    model,
                    tee=prm.log,
                    load_solutions=False,
                    raise_exception_on_nonoptimal_result=False,
                    time_limit=None if math.isinf(remaining) else max(remaining, 0.01),
                    rel_gap=prm.tolerance / 2 if prm.mip_gap is None else prm.mip_gap,
                    threads=prm.threads if prm.threads is not None else threads_capped(),
                    solver_options=options,
                )
            if warm and _start_misread(model, res):
                # HiGHS mis-mapped the start into its presolved space (its reported
                # incumbent value is not its solution's): solve again without it.
                logger.warning("milp: HiGHS misread the warm start; solving without it")
                stats["warm_start_misread"] = True
                opt = SolverFactory("highs")
                warm = False
                if crit.seconds_left() > 0:
                    continue
            cond = map_termination(res.termination_condition)
            if cond is Termination.ERROR and interrupted():
                cond = Termination.TIME_LIMIT  # HiGHS cancelled: its status is "unknown"
            if formulation != "dfj" or res.solution_status not in _HAS_SOLUTION:
                break
            cycles = _subtours(_successors(model, res), instance.root)
            if not cycles or cond is not Termination.OPTIMAL or crit.seconds_left() <= 0:
                break
            # Each optimum of the relaxed model bounds the true optimum.
            if res.objective_bound is not None and math.isfinite(res.objective_bound):
                state.tighten(max(float(res.objective_bound), 0.0) * (1.0 + prm.bound_safety))
            for cycle in cycles:
                inside = set(cycle)
                entering = [a for a in model.A if a[1] in inside and a[0] not in inside]
                for v in cycle:
                    model.gsec.add(sum(model.x[a] for a in entering) >= model.y[v])
            cut_rounds += 1
        stats["subtour_rounds"] = stats.get("subtour_rounds", 0) + cut_rounds
        info: dict[str, Any] = {
            "segments": None if pwl is None else pwl.segments,
            "pwl_error": None if pwl is None else pwl.error,
            "termination": res.termination_condition.name,
            "milp_objective": res.incumbent_objective,
            "milp_bound": res.objective_bound,
            "warm_start": bool(warm),
            "build_time": build,
        }
        stats["rounds"].append(info)
        if cond is Termination.INFEASIBLE and state.path is None:
            return Termination.INFEASIBLE
        if cond in (Termination.ERROR, Termination.INTERRUPTED):
            return cond
        milp_path = None
        if res.solution_status in _HAS_SOLUTION:
            milp_path = graph.to_path(_successors(model, res))
        raw = res.objective_bound
        if raw is None and cond is Termination.OPTIMAL:
            raw = res.incumbent_objective
        # Rewards are non-negative, so the optimum is >= 0; the lift is relative.
        bound = None if raw is None else max(float(raw), 0.0) * (1.0 + prm.bound_safety)
        status = state.settle(cond, milp_path, bound, info)
        logger.debug("milp round %d: %s", round_no, info)
        if status is not None:
            return status
        if f.is_constant:
            # With F = 1 the model is exact: another round would repeat this one.
            return Termination.ITERATION_LIMIT
        if not state.fresh(milp_path):
            return Termination.ITERATION_LIMIT
        return None

    status = state.run(prm.max_rounds, one_round)
    stats["tolerance"] = prm.tolerance
    return finish(
        instance, state.path, state.value, state.bound, status,
        solver="milp", version=version, t0=t0, stats=stats, kind=MILPStats,
    )  # fmt: skip


_HAS_SOLUTION = (PyoSolutionStatus.feasible, PyoSolutionStatus.optimal)


def _successors(model: pyo.ConcreteModel, res: Any) -> dict[int, int]:
    """The successor map of HiGHS's solution."""
    res.solution_loader.load_vars([model.x[a] for a in model.A])
    return decode_successors(list(model.A), [pyo.value(model.x[a]) for a in model.A])


def _start_misread(model: pyo.ConcreteModel, res: Any) -> bool:
    """Whether HiGHS's incumbent value disagrees with the objective of its solution."""
    if res.solution_status not in (PyoSolutionStatus.feasible, PyoSolutionStatus.optimal):
        return False
    if res.incumbent_objective is None or not math.isfinite(res.incumbent_objective):
        return False
    claimed = float(res.incumbent_objective)
    res.solution_loader.load_vars(list(model.z.values()))
    actual = sum(float(pyo.value(v)) for v in model.z.values())
    return abs(actual - claimed) > 1e-6 * max(abs(claimed), abs(actual))


def _subtours(succ: dict[int, int], root: int) -> list[list[int]]:
    """The cycles of a successor map that the path from the root does not reach."""
    on_path = {root}
    node = root
    while node in succ and succ[node] not in on_path:
        node = succ[node]
        on_path.add(node)
    cycles: list[list[int]] = []
    seen = set(on_path)
    for start in succ:
        if start in seen:
            continue
        cycle = [start]
        seen.add(start)
        node = succ[start]
        while node != start and node not in seen:
            cycle.append(node)
            seen.add(node)
            node = succ.get(node, start)
        cycles.append(cycle)
    return cycles


def _version() -> str:
    return solver_version(f"HiGHS {version('highspy')}", f"Pyomo {version('pyomo')}")
