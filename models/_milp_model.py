"""The MILP's formulation: the Pyomo model of :mod:`figop_opt.models.milp`, its path
prefixes and connectivity cuts, and the reading of a path back out of it.

The model and why it is built so are described in :mod:`figop_opt.models.milp`; this
module only builds (:func:`build_model`), separates cuts (:func:`connectivity_cuts`)
and translates between paths and variable values.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pyomo.environ as pyo
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

from figop_opt.evaluate import budget_limit
from figop_opt.frontload import Frontload
from figop_opt.interrupts import passed
from figop_opt.models._common import (
    Graph,
    conflicting_pairs,
)
from figop_opt.models.pwl import PiecewiseOverEstimator

__all__ = [
    "BuildTimeout",
    "Formulation",
    "Prefixes",
    "build_model",
    "connectivity_cuts",
    "enumerate_prefixes",
    "flat_horizon",
]

Formulation = Literal["auto", "mtz", "flow", "dfj"]

#: A connectivity cut ``x(in(S)) >= y_u``: the arcs entering ``S`` and ``u``.
Cut = tuple[tuple[tuple[int, int], ...], int]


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


class BuildTimeout(BaseException):
    """The model's building passed its deadline.

    A BaseException, so that Pyomo's ``except Exception`` around a rule lets it through.
    """


class _QuietTimeout(logging.Filter):
    """Drops Pyomo's "Constructing component ... failed" record of a BuildTimeout: the
    stop is planned, not an error."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "BuildTimeout" not in record.getMessage()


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
    b = _Builder(graph, _constraints(deadline))
    b.routing(pair_cuts)
    b.arrivals(formulation, pwl)
    m = b.m
    if formulation != "dfj" and _zero_cycles(graph):
        b.order()
    b.rewards(pwl)
    if prefixes is not None and formulation != "dfj":
        _add_prefixes(m, graph, prefixes, deadline)
        m._prefixes = prefixes
    m.obj = pyo.Objective(expr=sum(m.z[v] for v in m.R), sense=pyo.maximize)
    return m


class _Builder:
    """The model of :func:`build_model` as it is built, one group of constraints a
    method, in the order the model lists them."""

    def __init__(self, graph: Graph, con: Callable[..., pyo.Constraint]) -> None:
        self.graph, self.con = graph, con
        inst = graph.instance
        self.root, self.sink = inst.root, graph.sink
        self.nodes = list(graph.nodes)
        self.arcs = list(graph.arcs)
        m = self.m = pyo.ConcreteModel(name="figop")
        m.A = pyo.Set(initialize=self.arcs, dimen=2, ordered=True)
        m.N = pyo.Set(initialize=self.nodes, ordered=True)
        m.T = pyo.Set(initialize=graph.timed, ordered=True)
        m.x = pyo.Var(m.A, domain=pyo.Binary)
        m.y = pyo.Var(m.N, domain=pyo.Binary)
        ub = graph.ub
        m.t = pyo.Var(m.T, bounds=lambda _, v: (0.0, ub[v]))
        ends = [self.root, self.sink, *self.nodes]
        self.out_arcs: dict[int, list[tuple[int, int]]] = {v: [] for v in ends}
        self.in_arcs: dict[int, list[tuple[int, int]]] = {v: [] for v in ends}
        for a in self.arcs:
            self.out_arcs[a[0]].append(a)
            self.in_arcs[a[1]].append(a)

    def routing(self, pair_cuts: bool) -> None:
        """One arc out of the root and into the sink, a visited node's arc in and out,
        the budget, the arrival windows, the 2-cycle cuts and the pair cuts."""
        m, con, graph = self.m, self.con, self.graph
        out_arcs, in_arcs, arcs = self.out_arcs, self.in_arcs, self.arcs
        lb, ub, c = graph.lb, graph.ub, graph.cost
        m.leave_root = con(expr=sum(m.x[a] for a in out_arcs[self.root]) == 1)
        m.enter_sink = con(expr=sum(m.x[a] for a in in_arcs[self.sink]) == 1)
        m.flow_in = con(m.N, rule=lambda mm, v: sum(mm.x[a] for a in in_arcs[v]) == mm.y[v])
        m.flow_out = con(m.N, rule=lambda mm, v: sum(mm.x[a] for a in out_arcs[v]) == mm.y[v])
        m.budget = con(expr=sum(c[a] * m.x[a] for a in arcs) <= graph.instance.budget)
        m.t_low = con(m.N, rule=lambda mm, v: mm.t[v] >= lb[v] * mm.y[v])
        m.t_high = con(m.N, rule=lambda mm, v: mm.t[v] <= ub[v] * mm.y[v])
        two = [(i, j) for (i, j) in arcs if i in m.N and j in m.N and (j, i) in m.A and i < j]
        m.two_cycle = con(two, rule=lambda mm, i, j: mm.x[i, j] + mm.x[j, i] <= mm.y[i])
        if pair_cuts:
            pairs = conflicting_pairs(graph)
            m.pairs = con(
                range(len(pairs)), rule=lambda mm, k: mm.y[pairs[k][0]] + mm.y[pairs[k][1]] <= 1
            )

    def arrivals(self, formulation: Formulation, pwl: PiecewiseOverEstimator | None) -> None:
        """Arrival costs along the arcs: none for DFJ (its subtours are cut in a loop),
        big-M rows for MTZ, a time-flow otherwise."""
        m, con, graph, root = self.m, self.con, self.graph, self.root
        ub, c = graph.ub, graph.cost
        if formulation == "dfj":
            if pwl is not None:
                raise ValueError("MILPParams.formulation 'dfj' needs a constant F")
            m.gsec = pyo.ConstraintList()
        elif formulation == "mtz":

            def mtz(mm: Any, i: int, j: int) -> Any:
                if i == root:
                    return mm.t[j] >= c[i, j] * mm.x[i, j]
                return mm.t[j] >= mm.t[i] + c[i, j] - (ub[i] + c[i, j]) * (1 - mm.x[i, j])

            m.arrival = con([a for a in self.arcs if a[1] in m.T], rule=mtz)
        else:
            self._time_flow()

    def _time_flow(self) -> None:
        """``f_ij``: the arrival cost at ``j`` when arc ``(i, j)`` is used, else 0; the
        sink is reached at the path's total cost, at most the budget."""
        m, con, graph, root = self.m, self.con, self.graph, self.root
        lb, ub, c = graph.lb, graph.ub, graph.cost
        out_arcs, in_arcs, arcs = self.out_arcs, self.in_arcs, self.arcs
        limit = budget_limit(graph.instance.budget)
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

    def order(self) -> None:
        """Order variables, which cut the zero-cost cycles arrival costs cannot."""
        m, con = self.m, self.con
        size = len(self.nodes)
        m.u = pyo.Var(m.N, bounds=(0.0, float(size)))
        m.u_low = con(m.N, rule=lambda mm, v: mm.u[v] >= mm.y[v])
        zero = [a for a in self.arcs if a[0] in m.N and a[1] in m.N]
        m.order = con(zero, rule=lambda mm, i, j: mm.u[j] >= mm.u[i] + 1 - size * (1 - mm.x[i, j]))

    def rewards(self, pwl: PiecewiseOverEstimator | None) -> None:
        """The reward ``z_i``: capped at its value at the earliest arrival, and at most
        ``r_i * PWL(t_i)`` by one binary a segment (the reward itself for a constant
        ``F``)."""
        m, con, graph, sink = self.m, self.con, self.graph, self.sink
        inst, lb, ub = graph.instance, graph.lb, graph.ub
        f, rewards = inst.frontload, inst.rewards
        rewarded = [v for v in graph.timed if rewards[v] > 0]
        m.R = pyo.Set(initialize=rewarded, ordered=True)
        m.z = pyo.Var(m.R, bounds=(0.0, None))

        def visited(mm: Any, v: int) -> Any:
            return 1 if v == sink else mm.y[v]

        m.cap = con(
            m.R, rule=lambda mm, v: mm.z[v] <= float(rewards[v] * f(lb[v])) * visited(mm, v)
        )
        if pwl is None:
            value = float(f(0.0))
            m.gain = con(
                m.R, rule=lambda mm, v: mm.z[v] <= float(rewards[v]) * value * visited(mm, v)
            )
            return
        seg = {
            v: [k for k in range(pwl.segments) if pwl.q[k] <= ub[v] and pwl.q[k + 1] >= lb[v]]
            for v in rewarded
        }
        m.S = pyo.Set(initialize=[(v, k) for v in rewarded for k in seg[v]], dimen=2, ordered=True)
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


def add_cuts(model: pyo.ConcreteModel, cuts: Sequence[Cut]) -> None:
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


def set_path_values(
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


def subtours(succ: dict[int, int], root: int) -> list[list[int]]:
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


logging.getLogger("pyomo.core").addFilter(_QuietTimeout())
