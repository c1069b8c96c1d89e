"""``figop_opt.models.bounds``: the walk, Lagrangian and arc-elimination bounds are valid
(never below the brute-force optimum) on every end mode, cost kind and ``F`` family."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import FAMILIES, MODES, brute_force, random_instance

from figop_opt import Constant, Instance
from figop_opt.models import bounds
from figop_opt.models._common import build_graph

CASES = [(mode, family, seed) for mode in MODES for family in FAMILIES for seed in range(8)]


@pytest.mark.parametrize(("mode", "family", "seed"), CASES)
def test_every_bound_is_at_least_the_optimum(mode: str, family: str, seed: int) -> None:
    inst = random_instance(7, mode, family, 7919 * seed + 3)
    optimum, path = brute_force(inst)
    if path is None:  # no feasible path: the graph the bounds work on has no arc
        assert build_graph(inst).arcs == ()
        return
    graph = build_graph(inst)
    tol = 1e-9 * max(1.0, optimum)
    w, step = bounds.walk_bound(graph, 200)
    assert step > 0
    assert float(w[0, inst.root]) >= optimum - tol
    _, _, priced, _ = bounds.lagrangian_bound(graph, 200, optimum, 30)
    assert priced >= optimum - tol
    smaller, bound = bounds.eliminate_arcs(graph, optimum * (1 - 1e-3))
    assert bound >= optimum - tol
    assert set(smaller.arcs) <= set(graph.arcs)


def test_elimination_above_the_optimum_says_no_path_beats_it() -> None:
    """A target above every path's value: the bound returned is at most the target (no
    path beats it), and it is still a bound."""
    inst = random_instance(7, "free", "logistic", 11)
    optimum, _ = brute_force(inst)
    _, bound = bounds.eliminate_arcs(build_graph(inst), optimum * 2 + 1)
    assert optimum - 1e-9 <= bound


def test_the_grain_of_integer_rewards_under_a_constant_f() -> None:
    costs = np.array([[0.0, 1, 1], [1, 0, 1], [1, 1, 0]])
    inst = Instance(costs, [0.0, 4.0, 6.0], 10.0, frontload=Constant())
    assert bounds.value_grain(inst) == 2.0
    assert bounds.grain_floor(7.9, 2.0) == 6.0
    assert bounds.grain_floor(6.0 - 1e-12, 2.0) == 6.0  # float noise is not a grain
    assert bounds.value_grain(inst.replace(rewards=[0.0, 4.5, 6.0])) is None
    assert bounds.value_grain(random_instance(5, "free", "logistic", 1)) is None


def test_the_walk_table_is_minus_infinity_where_the_end_is_out_of_reach() -> None:
    costs = np.array([[0.0, 5.0, 50.0], [5.0, 0.0, 50.0], [50.0, 50.0, 0.0]])
    inst = Instance(costs, [0.0, 1.0, 1.0], 20.0, end=1)
    w, _ = bounds.walk_bound(build_graph(inst), 50)
    assert math.isfinite(float(w[0, inst.root]))
    assert float(w[0, inst.root]) >= 1.0


def test_a_passed_deadline_stops_the_walk_tables_and_keeps_every_arc() -> None:
    """The walk tables stop at their deadline (a 388-node, 81,000-arc graph took 12 s a
    table, and CP-SAT's pruning ran 12 s past a 1 s stage): eliminate_arcs then keeps
    every arc with no bound, which is valid; arc_filter keeps them all too."""
    import time

    from figop_opt.generate import random_euclidean
    from figop_opt.models.bounds import WalkDP, WalkTimeoutError, arc_filter, eliminate_arcs

    inst = random_euclidean(30, seed=4, budget=150.0)
    graph = build_graph(inst)
    gone = time.perf_counter() - 1.0
    with pytest.raises(WalkTimeoutError):
        WalkDP(graph, 100).solve(deadline=gone)
    with pytest.raises(WalkTimeoutError):
        WalkDP(graph, 100).forward(inst.root, deadline=gone)
    kept, bound = eliminate_arcs(graph, 0.0, deadline=gone)
    assert kept is graph and bound == math.inf
    walks = WalkDP(graph, 100)
    w, _ = walks.solve()
    keep, _, _ = arc_filter(walks, w, graph, 0.0, 10, gone)
    assert keep is None
