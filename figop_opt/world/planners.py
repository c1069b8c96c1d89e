"""Planners for :func:`~figop_opt.world.mission.run_mission`.

A planner is any callable ``planner(instance, previous) -> path``: ``instance`` is the
episode's FIG-OP instance (root = the robot, node keys = cluster keys), ``previous``
the previous plan as node keys (None at a mission's first episode), ``path`` node
indices from the root.  A planner may return a :class:`~figop_opt.result.Result`
instead of a bare path; the mission then records whether the plan was proved optimal.

- :func:`nearest_frontier`: the paper's Greedy baseline (the cluster of smallest action
  cost);
- :func:`method_planner`: the package's solvers (``fig``, ``op``, ``exp``, ``greedy``,
  ``exact``) with the paper's warm start: the previous plan mapped by keys, vanished
  nodes dropped, the clusters new since the previous episode put at its front;
- :func:`exact_planner`: the exact portfolio when the episode's instance is small
  enough to be proved within the planning budget, FIG-GLS otherwise;
- :func:`named_planner`: a planner by its name in :mod:`figop_opt.world.names`;
- :class:`Commitment`: wraps any planner so that the robot keeps its current target
  unless the new plan is better by a margin (see its docstring for what it changes).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from figop_opt.evaluate import evaluate
from figop_opt.heuristics import WarmStart, gls
from figop_opt.instance import Instance, Key
from figop_opt.models import portfolio
from figop_opt.orchestration.planning import Method, canonical_method, plan
from figop_opt.result import Result, SolutionStatus
from figop_opt.stop import StoppingCriterion
from figop_opt.world.names import PLANNERS, Fidelity, planner_name

__all__ = [
    "Commitment",
    "Planner",
    "exact_planner",
    "method_planner",
    "named_planner",
    "nearest_frontier",
]

logger = logging.getLogger(__name__)

#: The Exact planner's budget per episode (s) and its node cap.
EXACT_EPISODE_LIMIT, EXACT_MAX_NODES = 1.0, 25


class Planner(Protocol):
    """``planner(instance, previous) -> path`` (node indices from the root) or a
    :class:`~figop_opt.result.Result`."""

    def __call__(
        self, instance: Instance, previous: Sequence[Key] | None, /
    ) -> Sequence[int] | Result:
        """Plan one episode."""
        ...


def path_of(plan: Sequence[int] | Result, instance: Instance) -> list[int]:
    """The node indices of a planner's answer (``[root]`` when it has no path)."""
    if isinstance(plan, Result):
        return list(plan.path) if plan.path else [instance.root]
    return [int(v) for v in plan] or [instance.root]


def nearest_frontier(instance: Instance, previous: Sequence[Key] | None = None) -> list[int]:
    """The nearest-frontier planner: go to the node of smallest action cost (with a
    positive reward) that fits the budget; ``[root]`` if there is none."""
    del previous
    root = instance.root
    row = np.asarray(instance.costs[root], dtype=float).copy()
    row[root] = np.inf
    row[np.asarray(instance.rewards) <= 0] = np.inf
    row[row > instance.budget] = np.inf
    if not np.isfinite(row).any():
        return [root]
    return [root, int(np.argmin(row))]


@dataclass
class _MethodPlanner:
    """See :func:`method_planner`."""

    method: Method
    time_limit: float | None
    seed: int
    params: Any
    stop: StoppingCriterion | None = None
    #: Keys of the previous episode's instance: the clusters not among them are new.
    known: tuple[Key, ...] | None = field(default=None, repr=False)

    def __call__(self, instance: Instance, previous: Sequence[Key] | None) -> Result:
        start = None
        if previous is not None:
            start = WarmStart(list(previous), known=self.known)
        self.known = instance.keys
        return plan(
            instance,
            self.method,
            start,
            stop=self.stop,
            time_limit=self.time_limit,
            seed=self.seed,
            params=self.params,
        )


def method_planner(
    method: Method = "gls",
    *,
    time_limit: float | None = None,
    seed: int = 0,
    params: Any = None,
    stop: StoppingCriterion | None = None,
) -> Planner:
    """A planner that calls :func:`figop_opt.orchestration.planning.plan` with the paper's warm
    start (its Algorithm 1, line 1): the previous plan by node keys, with the clusters
    that were not in the previous episode's instance put at its front.

    FIG-GLS's kernels are made ready here (:func:`figop_opt.heuristics.gls.warm_up`),
    so that the first episode's planning time is the planner's, not numba's.  The
    planner remembers the previous instance's keys; use one planner per mission.

    ``method`` is a registry name; ``"fig"`` is the deprecated name of ``"gls"``.
    ``stop`` is given to every episode's solve, so it must be one that no call uses up
    (a :class:`~figop_opt.stop.Deadline`; ``Deadline(math.inf)`` for no limit).

    Raises
    ------
    ValueError
        For an unknown method, naming the known ones.
    """
    method = canonical_method(method)
    if method != "greedy":
        gls.warm_up()
    return _MethodPlanner(method, time_limit, seed, params, stop)


@dataclass
class _ExactPlanner:
    """See :func:`exact_planner`."""

    time_limit: float
    max_nodes: int
    fallback: _MethodPlanner

    def __call__(self, instance: Instance, previous: Sequence[Key] | None) -> Result:
        heuristic = self.fallback(instance, previous)
        if instance.n - 1 > self.max_nodes:
            return heuristic
        exact = portfolio.solve(
            instance,
            time_limit=self.time_limit,
            seed=self.fallback.seed,
            initial=list(heuristic.path) if heuristic.path else None,
        )
        if exact.path is not None and (exact.objective or 0.0) >= (heuristic.objective or 0.0):
            return exact
        return heuristic


def exact_planner(*, time_limit: float = 1.0, max_nodes: int = 25, seed: int = 0) -> Planner:
    """Exact planning in low-node-count missions: FIG-GLS's warm-started plan, then the
    exact portfolio (:func:`figop_opt.models.portfolio.solve`, started from that plan)
    when the episode has at most ``max_nodes`` clusters; the portfolio's path when it is
    at least as good.  The mission records per episode whether the plan was proved
    optimal (``Episode.proved``).

    Parameters
    ----------
    time_limit
        Seconds the portfolio may take per episode (the planning budget).
    max_nodes
        Largest number of clusters given to the portfolio.
    seed
        Seed of both solvers.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """
    if not (isinstance(time_limit, (int, float)) and time_limit > 0):
        raise ValueError(f"time_limit must be > 0, got {time_limit!r}")
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, int) or max_nodes < 1:
        raise ValueError(f"max_nodes must be an int >= 1, got {max_nodes!r}")
    fallback = method_planner("gls", seed=seed)
    assert isinstance(fallback, _MethodPlanner)
    return _ExactPlanner(float(time_limit), max_nodes, fallback)


@dataclass
class Commitment:
    """Keep the current target unless the new plan is better by a margin.

    Each episode the wrapped planner plans freely; if its plan's first node is not the
    previous plan's first node (and that cluster is still there), the planner is asked
    again on the same instance with every first move but the one to the current target
    made unaffordable, and that plan is kept unless the free plan's objective exceeds
    its objective by more than ``margin`` (relative).  Both are scored by
    :func:`figop_opt.evaluate` on the true instance.

    What it changes: a robot between two targets of nearly equal value no longer turns
    round at every replan when the noise in the risk estimates tips the balance (the
    A -> B -> A livelock); the price is that a better target that appears is taken only
    once it is better by the margin.  Off (``margin = 0``) in the package's planners;
    The mission study of ``benchmarks/README.md`` runs it on and off.

    Parameters
    ----------
    planner
        The planner to wrap.
    margin
        Relative margin, ``>= 0``.
    """

    planner: Planner
    margin: float = 0.1

    def __post_init__(self) -> None:
        m = self.margin
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not m >= 0:
            raise ValueError(f"margin must be a number >= 0, got {m!r}")

    def __call__(
        self, instance: Instance, previous: Sequence[Key] | None
    ) -> Sequence[int] | Result:
        free = self.planner(instance, previous)
        path = path_of(free, instance)
        keys = instance.keys
        if (
            self.margin <= 0
            or previous is None
            or len(previous) < 2
            or keys is None
            or previous[1] not in keys
        ):
            return free
        target = keys.index(previous[1])
        if len(path) > 1 and path[1] == target:
            return free
        costs = np.array(instance.costs, dtype=float)
        others = np.ones(instance.n, dtype=bool)
        others[[instance.root, target]] = False
        costs[instance.root, others] = 2.0 * instance.budget + 1.0
        kept = path_of(self.planner(instance.replace(costs=costs), previous), instance)
        if len(kept) < 2 or kept[1] != target:
            return free
        ev = evaluate(instance, kept)
        if not ev.feasible:
            return free
        if evaluate(instance, path).objective <= (1.0 + self.margin) * ev.objective:
            return kept
        return free


def proved_optimal(plan: Sequence[int] | Result) -> bool | None:
    """True/False for a Result (whether it is proved optimal), None for a bare path."""
    if isinstance(plan, Result):
        return plan.solution is SolutionStatus.OPTIMAL
    return None


def named_planner(
    name: str, *, seed: int = 0, threads: int | None = None
) -> tuple[Planner, Fidelity]:
    """The planner called ``name`` in :mod:`figop_opt.world.names` (FIG-OP, OP, Greedy,
    FIG-LF, EXP, FIG-OP+commit, Exact, or an alias), and the fidelity of its instances.

    Parameters
    ----------
    name
        The planner's name or alias, in any case.
    seed
        The solver's seed.
    threads
        FIG-GLS's threads per episode (None: its default).

    Raises
    ------
    ValueError
        For an unknown name, naming the known ones.
    """
    method, fidelity, margin = PLANNERS[planner_name(name)]
    planner: Planner
    if method == "nearest":
        planner = nearest_frontier
    elif method == "exact":
        planner = exact_planner(
            time_limit=EXACT_EPISODE_LIMIT, max_nodes=EXACT_MAX_NODES, seed=seed
        )
    else:
        params = None if threads is None else {"threads": threads}
        planner = method_planner(method, seed=seed, params=params)  # type: ignore[arg-type]
    if margin > 0:
        planner = Commitment(planner, margin)
    return planner, fidelity
