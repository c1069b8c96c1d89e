"""The evaluator: the single source of truth for a path's cost, objective and feasibility.

Every solver's :class:`~figop_opt.result.Result` takes its objective from
:func:`evaluate`; nothing else in the package decides whether a path is feasible.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from figop_opt.instance import Instance, _is_int

__all__ = ["BUDGET_RTOL", "Evaluation", "budget_limit", "evaluate"]

#: Relative tolerance on the budget: a path is within budget when its total cost is at
#: most ``budget * (1 + BUDGET_RTOL)``.  It absorbs the rounding of summing float costs
#: in a different order, and nothing larger.
BUDGET_RTOL = 1e-9


def budget_limit(budget: float) -> float:
    """The largest total cost accepted as within ``budget``."""
    return budget * (1.0 + BUDGET_RTOL)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What :func:`evaluate` says of a path.

    Attributes
    ----------
    path
        The path as evaluated, a tuple of node indices.
    feasible
        Whether the path satisfies every rule of the instance.
    objective
        ``sum rewards[i] * F(arrival of i)`` over the nodes the path visits, each node
        counted at its first visit, the root never; NaN when an index is out of range.
    total_cost
        Sum of the action costs along the path; NaN when an index is out of range.
    arrival
        Accumulated cost at each position of the path (``arrival[0] == 0``), read-only.
    reasons
        Why the path is infeasible, empty when it is feasible.
    """

    path: tuple[int, ...]
    feasible: bool
    objective: float
    total_cost: float
    arrival: NDArray[np.float64]
    reasons: tuple[str, ...]

    def scores(self, objective: float | None) -> bool:
        """Whether the path is feasible and earns ``objective``, to 1e-9 relative (at
        every reward scale): the check of a stated objective read back from a file."""
        if not self.feasible or objective is None:
            return False
        return abs(self.objective - objective) <= 1e-9 * max(abs(self.objective), abs(objective))

    def __repr__(self) -> str:
        state = "feasible" if self.feasible else f"infeasible: {'; '.join(self.reasons)}"
        return f"Evaluation(objective={self.objective!r}, total_cost={self.total_cost!r}, {state})"


def _as_path(path: Sequence[int] | NDArray[np.integer]) -> tuple[int, ...]:
    if isinstance(path, (str, bytes)):
        raise TypeError(f"path must be a sequence of node indices, got {path!r}")
    if isinstance(path, (set, frozenset, Mapping)):
        raise TypeError(
            f"path must be an ordered sequence of node indices, got a {type(path).__name__}"
        )
    try:
        items = list(path)
    except TypeError:
        raise TypeError(f"path must be a sequence of node indices, got {path!r}") from None
    out: list[int] = []
    for pos, node in enumerate(items):
        if not _is_int(node):
            raise TypeError(f"path[{pos}] must be an int node index, got {node!r}")
        out.append(int(node))
    return tuple(out)


def evaluate(instance: Instance, path: Sequence[int] | NDArray[np.integer]) -> Evaluation:
    """Evaluate a path on an instance.

    Parameters
    ----------
    instance
        The instance.
    path
        Node indices, starting at the root.  A free-end path visits distinct nodes; a
        fixed-end path finishes at ``instance.end``; a closed tour finishes back at the
        root (``[root]`` alone is the empty tour).

    Returns
    -------
    Evaluation
        Objective, total cost, arrival cost per position, feasibility and its reasons.

    Raises
    ------
    TypeError
        If ``path`` is not a sequence of integers.
    """
    nodes = _as_path(path)
    n = instance.n
    reasons: list[str] = []
    if not nodes:
        return Evaluation(
            nodes,
            False,
            0.0,
            0.0,
            _readonly(np.zeros(0)),
            ("path is empty: it must start at the root",),
        )
    bad = [(pos, v) for pos, v in enumerate(nodes) if not 0 <= v < n]
    if bad:
        pos, v = bad[0]
        reasons.append(f"path[{pos}] = {v} is not a node index in [0, {n - 1}]")
        return Evaluation(
            nodes, False, float("nan"), float("nan"), _readonly(np.zeros(0)), tuple(reasons)
        )

    if nodes[0] != instance.root:
        reasons.append(f"path starts at node {nodes[0]}, not at the root {instance.root}")

    mode = instance.end_mode
    closes = mode == "closed" and len(nodes) >= 2 and nodes[-1] == instance.root
    body = nodes[:-1] if closes else nodes
    seen: dict[int, int] = {}
    repeated: tuple[int, int, int] | None = None
    for pos, v in enumerate(body):
        if v not in seen:
            seen[v] = pos
        elif repeated is None:
            repeated = (v, seen[v], pos)
    if repeated is not None:
        v, p0, p1 = repeated
        reasons.append(f"node {v} is visited twice (positions {p0} and {p1})")

    if mode == "fixed" and nodes[-1] != instance.end:
        reasons.append(f"path ends at node {nodes[-1]}, not at the fixed end {instance.end}")
    elif mode == "closed" and len(nodes) >= 2 and not closes:
        reasons.append(
            f"closed tour ends at node {nodes[-1]}, not back at the root {instance.root}"
        )

    idx = np.asarray(nodes, dtype=np.intp)
    steps = instance.costs[idx[:-1], idx[1:]]
    arrival = np.concatenate(([0.0], np.cumsum(steps)))
    total = float(arrival[-1])
    if total > budget_limit(instance.budget):
        reasons.append(f"total cost {total!r} exceeds the budget {instance.budget!r}")

    first = np.zeros(len(nodes), dtype=bool)
    first[[pos for v, pos in seen.items() if v != instance.root]] = True
    if closes:
        first[-1] = False
    objective = float(np.sum(instance.rewards[idx[first]] * instance.frontload(arrival[first])))
    return Evaluation(nodes, not reasons, objective, total, _readonly(arrival), tuple(reasons))


def _readonly(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.setflags(write=False)
    return arr
