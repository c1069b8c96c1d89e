"""A brute-force FIG-OP enumerator: the independent exact reference of the tests (n <= 9).

It walks every sequence of distinct nodes from the root within the budget and scores
each with its own arithmetic (not the package's evaluator), so that it checks the DP and
the evaluator alike.
"""

from __future__ import annotations

import math

from figop_opt import Instance
from figop_opt.evaluate import BUDGET_RTOL


def brute_force(instance: Instance) -> tuple[float, tuple[int, ...] | None]:
    """The optimum objective and one optimal path (None when no path is feasible)."""
    n = instance.n
    c = instance.costs.tolist()
    r = instance.rewards.tolist()
    f = instance.frontload
    root, end = instance.root, instance.end
    mode = instance.end_mode
    limit = instance.budget * (1.0 + BUDGET_RTOL)
    best = -math.inf
    best_path: tuple[int, ...] | None = None

    def consider(value: float, path: list[int]) -> None:
        nonlocal best, best_path
        if value > best:
            best, best_path = value, tuple(path)

    def walk(path: list[int], used: set[int], cost: float, value: float) -> None:
        u = path[-1]
        if mode == "free":
            consider(value, path)
        elif mode == "closed":
            if len(path) == 1:
                consider(value, path)
            elif cost + c[u][root] <= limit:
                consider(value, [*path, root])
        elif u == end:
            consider(value, path)
            return  # a fixed-end path stops at its end
        for v in range(n):
            if v in used:
                continue
            a = cost + c[u][v]
            if a > limit:
                continue
            used.add(v)
            path.append(v)
            walk(path, used, a, value + r[v] * float(f(a)))
            path.pop()
            used.discard(v)

    walk([root], {root}, 0.0, 0.0)
    return best, best_path
