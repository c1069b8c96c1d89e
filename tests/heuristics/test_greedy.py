"""Greedy: the paper's nearest-frontier planner as a path."""

from __future__ import annotations

import numpy as np

from figop_opt.generate import random_euclidean
from figop_opt.heuristics import (
    greedy,
)


def test_greedy_moves_to_the_nearest_node_first() -> None:
    """Greedy's first move is the cheapest node from the root that fits the budget."""
    inst = random_euclidean(15, seed=9)
    res = greedy.solve(inst)
    first = res.path[1]
    costs = inst.costs[inst.root].copy()
    costs[inst.root] = np.inf
    assert first == int(np.argmin(costs))
