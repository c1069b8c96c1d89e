"""CP-SAT's model of :mod:`figop_opt.models.cpsat`: the circuit, the integer arrival
costs and the reward lines on the over-estimator of ``F``.

Why every coefficient is rounded the way it is (so that the model over-estimates every
path's objective) is described in :mod:`figop_opt.models.cpsat`; this module builds the
model (:func:`build`) and nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ortools.sat.python import cp_model

from figop_opt.evaluate import budget_limit
from figop_opt.models._common import (
    Graph,
    conflicting_pairs,
)
from figop_opt.models.pwl import PiecewiseOverEstimator

#: Divisor of the reward lines' integer coefficients (see :func:`_reward`).
__all__ = ["CPModel", "build"]

_SLOPE_DIV = 1000


@dataclass
class CPModel:
    """A built model and its arc and visit literals."""

    model: cp_model.CpModel
    arcs: dict[tuple[int, int], cp_model.IntVar]
    visit: dict[int, cp_model.IntVar]


def build(
    graph: Graph,
    pwl: PiecewiseOverEstimator | None,
    scale: float,
    reward_scale: float,
    nogoods: list[list[tuple[int, int]]],
    pair_cuts: bool = True,
) -> CPModel:
    """The CP-SAT model of ``graph``: costs scaled by ``scale`` and rounded down, the
    rewards' lines (on ``pwl``, None for a constant ``F``) scaled by ``reward_scale``
    and rounded up, the pair cuts, and a no-good per path in ``nogoods``."""
    m = cp_model.CpModel()
    arcs, visit = _circuit(m, graph)
    icost = {a: math.floor(c * scale) for a, c in graph.cost.items()}
    m.add(
        sum(icost[a] * lit for a, lit in arcs.items())
        <= math.floor(budget_limit(graph.instance.budget) * scale)
    )
    # With a constant F arrival costs play no part: the circuit already excludes
    # subtours and the budget is on the arcs, so the plain circuit model is exact.
    tau = {} if pwl is None else _arrivals(m, graph, arcs, visit, icost, scale)
    objective = [
        _reward(m, graph, v, visit.get(v), tau.get(v), pwl, scale, reward_scale)
        for v in graph.timed
        if float(graph.instance.rewards[v]) > 0
    ]
    if pair_cuts:
        for i, j in conflicting_pairs(graph):
            m.add_bool_or([~visit[i], ~visit[j]])
    for hops in nogoods:
        lits = [arcs[a] for a in hops if a in arcs]
        if len(lits) == len(hops):
            m.add_bool_or([~lit for lit in lits])
    m.maximize(sum(objective))
    return CPModel(m, arcs, visit)


Arcs = dict[tuple[int, int], cp_model.IntVar]


def _circuit(m: cp_model.CpModel, graph: Graph) -> tuple[Arcs, dict[int, cp_model.IntVar]]:
    """The arc and visit literals, joined by ``add_circuit`` (the arc sink -> root
    fixed, a self-loop for a skipped node)."""
    inst = graph.instance
    root, sink = inst.root, graph.sink
    nodes = list(graph.nodes)
    ids = {v: k for k, v in enumerate([root, *nodes, sink])}
    arcs = {a: m.new_bool_var(f"x_{a[0]}_{a[1]}") for a in graph.arcs}
    visit = {v: m.new_bool_var(f"y_{v}") for v in nodes}
    circuit: list[tuple[int, int, Any]] = [(ids[i], ids[j], lit) for (i, j), lit in arcs.items()]
    circuit += [(ids[v], ids[v], ~visit[v]) for v in nodes]
    back = m.new_bool_var("back")
    m.add(back == 1)
    circuit.append((ids[sink], ids[root], back))
    m.add_circuit(circuit)
    return arcs, visit


def _arrivals(
    m: cp_model.CpModel,
    graph: Graph,
    arcs: Arcs,
    visit: dict[int, cp_model.IntVar],
    icost: dict[tuple[int, int], int],
    scale: float,
) -> dict[int, cp_model.IntVar]:
    """The integer arrival costs ``tau_v``, following the arcs."""
    root = graph.instance.root
    tau: dict[int, cp_model.IntVar] = {}
    for v in graph.timed:
        hi = math.floor(graph.ub[v] * scale)
        tau[v] = m.new_int_var(0, max(hi, 0), f"t_{v}")
        lo = math.floor(graph.lb[v] * scale)
        if v in visit:
            m.add(tau[v] >= lo).only_enforce_if(visit[v])
            m.add(tau[v] == 0).only_enforce_if(~visit[v])
        else:
            m.add(tau[v] >= lo)
    for (i, j), lit in arcs.items():
        if j not in tau:
            continue
        if i == root:
            m.add(tau[j] >= icost[i, j]).only_enforce_if(lit)
        else:
            m.add(tau[j] >= tau[i] + icost[i, j]).only_enforce_if(lit)
    return tau


def _reward(
    m: cp_model.CpModel,
    graph: Graph,
    v: int,
    on: cp_model.IntVar | None,
    tau: cp_model.IntVar | None,
    pwl: PiecewiseOverEstimator | None,
    scale: float,
    reward_scale: float,
) -> cp_model.IntVar:
    """Node ``v``'s integer reward ``z_v``, at most its line on the segment its arrival
    falls in (zero when ``on`` is false; ``on`` None: the node is always visited)."""
    inst = graph.instance
    r = float(inst.rewards[v])
    f = inst.frontload
    cap = math.ceil(r * float(f(graph.lb[v])) * reward_scale) + 1
    z = m.new_int_var(0, cap, f"z_{v}")
    if on is not None:
        m.add(z == 0).only_enforce_if(~on)
    if pwl is None or tau is None:
        # F constant: the reward itself, rounded up.
        m.add(z <= math.ceil(r * float(f(0.0)) * reward_scale))
        return z
    picks = []
    for k in range(pwl.segments):
        if not (pwl.q[k] <= graph.ub[v] and pwl.q[k + 1] >= graph.lb[v]):
            continue
        w = m.new_bool_var(f"w_{v}_{k}")
        picks.append(w)
        m.add(tau >= math.ceil(pwl.q[k] * scale - 1e-9)).only_enforce_if(w)
        m.add(tau <= math.floor(pwl.q[k + 1] * scale + 1e-9)).only_enforce_if(w)
        # D * z <= A + B * tau with A, B rounded up: the slope's rounding error,
        # multiplied by tau, is divided by D; the extra D keeps the integer z from
        # being rounded below the line.
        a_int = math.ceil(r * pwl.alpha[k] * reward_scale * _SLOPE_DIV) + _SLOPE_DIV
        b_int = math.ceil(r * pwl.beta[k] * reward_scale * _SLOPE_DIV / scale)
        m.add(_SLOPE_DIV * z <= a_int + b_int * tau).only_enforce_if(w)
    m.add(sum(picks) == (on if on is not None else 1))
    return z
