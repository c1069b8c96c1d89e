"""Pieces the heuristics share: argument checks, the compiled problem arrays, warm starts."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import csgraph_from_dense, dijkstra

from figop_opt._checks import check_instance_and_time_limit, short_repr
from figop_opt.evaluate import evaluate
from figop_opt.frontload import Constant, Exponential, Frontload, Logistic
from figop_opt.heuristics import _kernels as kern
from figop_opt.instance import Instance, Key, _is_int
from figop_opt.interrupts import on_interrupt

__all__ = [
    "Problem",
    "WarmStart",
    "check_args",
    "halt_at",
    "initial_sequence",
    "path_keys",
    "problem_of",
    "reach_end",
    "to_path",
]

#: The kernels accept a total cost up to this fraction above the budget, a hundred times
#: less than the evaluator's tolerance, so round-off never makes a returned path infeasible.
_KERNEL_RTOL = 1e-11


@dataclass(frozen=True)
class WarmStart:
    """The previous episode's plan, by node keys, for an instance whose nodes changed.

    Attributes
    ----------
    keys
        The previous path's node keys in order (the root's key may lead; it is skipped).
        Keys the instance no longer has are dropped.
    new
        Keys of the nodes that appeared since the previous episode; they are inserted at
        the front of the path (the paper's third change to GLS).  When None, the nodes
        whose keys are absent from ``known`` are new.
    known
        Keys of every node of the previous episode's instance; used only when ``new`` is
        None.  When both are None, no node is treated as new (the search still considers
        every node for insertion).
    """

    keys: Sequence[Key]
    new: Sequence[Key] | None = None
    known: Sequence[Key] | None = field(default=None, repr=False)


def check_args(
    instance: object, time_limit: object, max_iterations: object, initial: object
) -> None:
    """Validate the arguments every heuristic ``solve`` shares.

    Raises
    ------
    TypeError, ValueError
        Naming the argument and the value.
    """
    check_instance_and_time_limit(instance, time_limit)
    if max_iterations is not None:
        if not _is_int(max_iterations):
            raise TypeError(f"max_iterations must be an int, got {max_iterations!r}")
        if max_iterations < 0:
            raise ValueError(f"max_iterations must be >= 0, got {max_iterations!r}")
    if (
        initial is not None
        and not isinstance(initial, WarmStart)
        and (isinstance(initial, (str, bytes)) or not isinstance(initial, (Sequence, np.ndarray)))
    ):
        raise TypeError(
            f"initial must be a path (sequence of node indices) or a WarmStart, got {initial!r}"
        )


def frontload_code(f: Frontload) -> tuple[int, tuple[float, float, float]]:
    """The kernels' code and parameters for a frontload function.

    Raises
    ------
    TypeError
        For a frontload type the kernels do not know.
    """
    if isinstance(f, Constant) or f.is_constant:
        return kern.CONSTANT, (0.0, 0.0, 1.0)
    if isinstance(f, Logistic):
        return kern.LOGISTIC, (f.k1, f.k2, f.k3)
    if isinstance(f, Exponential):
        return kern.EXPONENTIAL, (f.rate, 0.0, 1.0)
    raise TypeError(
        f"frontload must be a Logistic, Exponential or Constant, got {type(f).__name__}"
    )


@dataclass(frozen=True, eq=False)
class Problem:
    """An instance as the compiled kernels see it.

    Attributes
    ----------
    C, R
        Costs and rewards (contiguous float64 copies; the root's reward and, for a fixed
        end, the end's are held apart: they are never inserted).
    par, ip
        The kernels' float and int parameters (see :mod:`figop_opt.heuristics._kernels`).
    used
        True for the nodes that can never be inserted: the root and the tail.
    tail
        The fixed end, the root for a closed tour, -1 for a free end.
    near
        Each node's :data:`NEAREST` nearest nodes by the cheaper direction's cost, for
        Replace's granular neighbourhood on long paths; no rows when the instance has
        too few nodes for a path that long (:data:`~figop_opt.heuristics._kernels.GRANULAR_LENGTH`).
    """

    C: NDArray[np.float64]
    R: NDArray[np.float64]
    par: NDArray[np.float64]
    ip: NDArray[np.int64]
    used: NDArray[np.bool_]
    root: int
    tail: int
    near: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    reward_exp: int = 0

    @property
    def n(self) -> int:
        return int(self.C.shape[0])

    def objective(self, internal: float) -> float:
        """An objective of the kernels (rewards times ``2**reward_exp``) in the
        instance's units."""
        return math.ldexp(float(internal), -self.reward_exp)


def _is_metric(costs: NDArray[np.float64], ip: NDArray[np.int64]) -> bool:
    """Whether ``costs`` obey the triangle inequality (to a relative 1e-12), the refill
    bound's condition; no once the halt flag of ``ip`` is set."""
    return bool(kern.is_metric(costs, ip))


def _set_halt(ip: NDArray[np.int64]) -> None:
    ip[kern.I_HALT] = 1


@contextmanager
def halt_at(ip: NDArray[np.int64], at: float) -> Iterator[None]:
    """Within the block, set the halt flag of ``ip`` at the :func:`time.perf_counter`
    instant ``at`` (``math.inf``: never), from a timer thread, or at an interrupt
    (:func:`figop_opt.stop.interrupt`); cleared on leaving.

    The kernels release the GIL, so the timer runs while one of them works, and the
    kernel returns at its next check (:func:`figop_opt.heuristics._kernels.halted`):
    a time limit then holds inside a local search too, which at n = 2,000 takes tens
    of seconds.
    """
    ip[kern.I_HALT] = 0
    timer = None
    try:
        with on_interrupt(lambda: _set_halt(ip)):
            delay = at - time.perf_counter() if math.isfinite(at) else math.inf
            # A deadline past threading's longest wait (292 years) needs no timer; the
            # timer thread's wait would fail with OverflowError.
            if delay < threading.TIMEOUT_MAX:
                if delay <= 0.0:
                    _set_halt(ip)
                else:
                    timer = threading.Timer(delay, _set_halt, args=(ip,))
                    timer.daemon = True
                    timer.start()
            yield
    finally:
        if timer is not None:
            timer.cancel()
            timer.join()
        ip[kern.I_HALT] = 0


def problem_of(
    instance: Instance,
    *,
    metric: bool = True,
    metric_seconds: float = math.inf,
    near: bool = True,
) -> Problem:
    """Build the kernels' arrays of an instance.

    ``metric``: check the triangle inequality for the local search's refill bound
    (O(n^3), 6 s at n = 2,000; the greedy baseline, which has no such bound, does not
    ask); a check still running after ``metric_seconds`` stops and counts as a no,
    which costs only that bound's pruning, never a result.  ``near``: find each node's
    nearest (:func:`nearest_of`), which only the local search's Replace uses.
    """
    kind, fpar = frontload_code(instance.frontload)
    mode = instance.end_mode
    root = instance.root
    tail = -1 if mode == "free" else (root if mode == "closed" else int(instance.end or 0))
    rewards = np.array(instance.rewards, dtype=np.float64)
    tail_reward = float(rewards[tail]) if mode == "fixed" else 0.0
    rewards[root] = 0.0
    used = np.zeros(instance.n, dtype=np.bool_)
    used[root] = True
    if tail >= 0:
        used[tail] = True
        rewards[tail] = 0.0
    reward_exp = _reward_exp(instance, rewards, tail_reward)
    if reward_exp:
        rewards = np.ldexp(rewards, reward_exp)
        tail_reward = math.ldexp(tail_reward, reward_exp)
    par = np.zeros(len(kern.PAR), dtype=np.float64)
    par[kern.P_F0], par[kern.P_F1], par[kern.P_F2] = fpar
    par[kern.P_LIMIT] = instance.budget * (1.0 + _KERNEL_RTOL)
    par[kern.P_TAIL_REWARD] = tail_reward
    par[kern.P_ALPHA] = 1.0
    par[kern.P_REFILL_TAIL] = np.inf  # every whole-tail removal (GLSParams.refill_tails)
    par[kern.P_REFILL_REACH] = 1.0  # up to the whole path (GLSParams.refill_reach)
    costs = np.ascontiguousarray(instance.costs, dtype=np.float64).copy()
    ip = np.zeros(len(kern.IP), dtype=np.int64)
    ip[kern.I_KIND], ip[kern.I_ROOT], ip[kern.I_TAIL] = kind, root, tail
    # ip[kern.I_METRIC] is set below; ip[kern.I_HALT] is the timer's (halt_at).
    if metric:
        with halt_at(ip, time.perf_counter() + metric_seconds):
            ip[kern.I_METRIC] = int(_is_metric(costs, ip))
    nearest = nearest_of(costs) if near else np.zeros((0, 0), dtype=np.int64)
    return Problem(costs, rewards, par, ip, used, root, tail, nearest, reward_exp)


def _reward_exp(instance: Instance, rewards: NDArray[np.float64], tail_reward: float) -> int:
    """The power of two the kernels' rewards are raised by: so that the largest of
    ``r_v F(c_root,v)`` (a node's reward at its direct arrival, at most what it can
    earn) is in [1, 2) when it is below 1, the largest reward staying under 2**64.

    The kernels' tolerances are relative with an absolute floor of about 1e-10: rewards
    of 1e-12, or an ``F`` of 1e-11 over the budget, made every gain look like rounding
    and the search return the root alone.  A power of two scales exactly, and leaves
    every instance whose rewards earn 1 or more as it was."""
    top_r = max(float(rewards.max(initial=0.0)), tail_reward)
    if not 0.0 < top_r < math.inf:
        return 0
    with np.errstate(all="ignore"):
        reach = np.asarray(instance.frontload(np.asarray(instance.costs)[instance.root]))
        profit = float(np.nan_to_num(rewards * reach, nan=0.0, posinf=0.0).max(initial=0.0))
    top = profit if profit > 0.0 else top_r
    if top >= 1.0:
        return 0
    return max(0, min(1 - math.frexp(top)[1], 64 - math.frexp(top_r)[1]))


#: How many nearest nodes Replace tries a node next to on long paths.
NEAREST = 20


def nearest_of(costs: NDArray[np.float64]) -> NDArray[np.int64]:
    """Each node's :data:`NEAREST` nearest other nodes by ``min(C[u, v], C[v, u])``
    (row by row: no second n x n array); no rows when fewer than
    :data:`~figop_opt.heuristics._kernels.GRANULAR_LENGTH` nodes could be visited."""
    n = costs.shape[0]
    if n - 1 < kern.GRANULAR_LENGTH or n - 1 <= NEAREST:
        return np.zeros((0, 0), dtype=np.int64)
    out = np.empty((n, NEAREST), dtype=np.int64)
    step = max(1, 2**20 // n)  # rows at a time: about 8 MB of costs
    for lo in range(0, n, step):
        hi = min(n, lo + step)
        rows = np.minimum(costs[lo:hi], costs[:, lo:hi].T)
        rows[np.arange(hi - lo), np.arange(lo, hi)] = np.inf
        part = np.argpartition(rows, NEAREST - 1, axis=1)[:, :NEAREST]
        for r in range(hi - lo):  # by cost, then index: deterministic
            out[lo + r] = part[r][np.lexsort((part[r], rows[r, part[r]]))]
    return out


def to_path(problem: Problem, seq: Sequence[int] | NDArray[np.int64]) -> list[int]:
    """The evaluator's path of a visited sequence: root, the sequence, then the tail."""
    path = [problem.root, *(int(v) for v in seq)]
    if problem.tail >= 0:
        path.append(problem.tail)
    return path


def path_keys(instance: Instance, path: Sequence[int]) -> list[Key]:
    """The keys of a path's nodes, to warm-start the next episode with :class:`WarmStart`.

    Raises
    ------
    ValueError
        If the instance has no keys.
    IndexError
        If a node index is out of range.
    """
    if instance.keys is None:
        raise ValueError("instance has no keys: a warm start by keys needs Instance.keys")
    out: list[Key] = []
    for pos, v in enumerate(path):
        if not _is_int(v):
            raise TypeError(f"path[{pos}] must be an int node index, got {v!r}")
        if not 0 <= int(v) < instance.n:
            raise IndexError(
                f"path[{pos}] = {short_repr(v)} is not a node index in [0, {instance.n - 1}]"
            )
        out.append(instance.keys[int(v)])
    return out


def _sequence_from_indices(instance: Instance, problem: Problem, path: Sequence[int]) -> list[int]:
    seq: list[int] = []
    for pos, v in enumerate(path):
        if not _is_int(v):
            raise TypeError(f"initial[{pos}] must be an int node index, got {v!r}")
        if not 0 <= int(v) < instance.n:
            raise IndexError(
                f"initial[{pos}] = {short_repr(v)} is not a node index in [0, {instance.n - 1}]"
            )
        seq.append(int(v))
    return [v for v in seq if not problem.used[v]]


def _dedupe(seq: Sequence[int]) -> list[int]:
    seen: set[int] = set()
    out = []
    for v in seq:
        if v not in seen:
            seen.add(v)
            out.append(v)
    return out


def initial_sequence(
    instance: Instance, problem: Problem, initial: Sequence[int] | WarmStart | None
) -> list[int]:
    """The visited sequence to start from, feasible.

    A path of node indices keeps its nodes in order (root and tail stripped, repeats
    dropped); a :class:`WarmStart` maps keys onto the instance, drops vanished ones and
    puts the new nodes at the front, nearest to the root first (all of them, or the
    nearest few when that keeps a better objective within budget).  Nodes are then cut
    from the end until the path is within budget.

    Raises
    ------
    TypeError, IndexError
        For a path entry that is not a node index of the instance.
    ValueError
        For a WarmStart on an instance without keys.
    """
    if initial is None:
        return []
    if isinstance(initial, WarmStart):
        if instance.keys is None:
            raise ValueError("initial is a WarmStart but the instance has no keys")
        lookup = {key: i for i, key in enumerate(instance.keys)}
        old = [lookup[key] for key in initial.keys if key in lookup]
        if initial.new is not None:
            new = [lookup[key] for key in initial.new if key in lookup]
        elif initial.known is not None:
            known = set(initial.known)
            new = [i for i, key in enumerate(instance.keys) if key not in known]
        else:
            new = []
        new = [v for v in _dedupe(new) if not problem.used[v] and problem.R[v] > 0]
        new.sort(key=lambda v: (problem.C[problem.root, v], v))
        newset = set(new)
        rest = _dedupe([v for v in old if not problem.used[v] and v not in newset])
        # New nodes go to the front; when all of them would push most of the previous
        # plan over the budget, fewer of them (the nearest) go first, whichever keeps
        # the best objective: Insert then places the others where they fit.
        best: list[int] = []
        best_obj = -np.inf
        for j in range(len(new), -1, -1):
            cand = _cut(instance, problem, new[:j] + rest)
            obj = evaluate(instance, to_path(problem, cand)).objective
            if obj > best_obj:
                best, best_obj = cand, obj
        return best
    seq = _sequence_from_indices(instance, problem, list(initial))
    return _cut(instance, problem, _dedupe(seq))


def _cut(instance: Instance, problem: Problem, seq: list[int]) -> list[int]:
    """``seq`` with nodes cut from its end until the path is within budget."""
    seq = list(seq)
    while seq and not evaluate(instance, to_path(problem, seq)).feasible:
        seq.pop()
    return seq


def reach_end(problem: Problem) -> list[int] | None:
    """Intermediate nodes of a cheapest root-to-end path, when the direct arc is over
    budget (non-metric costs), or None when no path reaches the end in budget."""
    graph = csgraph_from_dense(problem.C, null_value=np.inf)
    dist, pred = dijkstra(graph, indices=problem.root, return_predecessors=True)
    if not dist[problem.tail] <= problem.par[kern.P_LIMIT]:
        return None
    seq: list[int] = []
    v = int(pred[problem.tail])
    while v >= 0 and v != problem.root:
        seq.append(v)
        v = int(pred[v])
    return seq[::-1]
