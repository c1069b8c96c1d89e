"""FIG-GLS's chains side by side: a thread pool (the kernels release the GIL), the best
of the chains merged into one state, and the restarts until the stopping criterion."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from figop_opt.heuristics import _kernels as kern
from figop_opt.heuristics._gls_params import GLSParams
from figop_opt.heuristics._gls_search import (
    Counts,
    add_counts,
    chain,
)
from figop_opt.heuristics._gls_state import SearchState
from figop_opt.result import Termination
from figop_opt.stop import AnyOf, StoppingCriterion


def until_limit(
    state: SearchState,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    unit: float,
    threads: int,
    stats: dict[str, Any],
) -> Termination:
    """The search after the default run has converged: every chain restarts from the
    best (disturbed, or a run reversed) until the stopping criterion ends it; ``state``
    keeps the best of all.  Returns the criterion's status."""
    assert prm.chains is not None
    forks = [state.fork() for _ in range(prm.chains)]
    rngs = children(rng, prm.chains)
    endless = replace(prm, patience=None)
    tasks = [
        task(chain, fork, (), ENDLESS, endless, stop, r, unit, True)
        for fork, r in zip(forks, rngs, strict=True)
    ]
    return merge(state, forks, in_parallel(tasks, threads), stats)


#: Restarts of a chain that runs until its stopping criterion ends it.
ENDLESS = 2**62


def counts_iterations(stop: StoppingCriterion) -> bool:
    """Whether ``stop`` (or a member of it) limits iterations."""
    if isinstance(stop, AnyOf):
        return any(counts_iterations(c) for c in stop.criteria)
    return stop.termination is Termination.ITERATION_LIMIT


Task = Callable[[], tuple[Termination, Counts]]


def task(fn: Callable[..., tuple[Termination, Counts]], *args: Any) -> Task:
    """``fn(*args)`` as a callable of no arguments."""
    return lambda: fn(*args)


_POOL: tuple[ThreadPoolExecutor, int] | None = None  # the pool and its size


_POOL_LOCK = threading.Lock()


def in_parallel(tasks: list[Task], threads: int) -> list[tuple[Termination, Counts]]:
    """Run ``tasks`` (the first in this thread), on up to ``threads`` threads; the
    kernels release the GIL, so the chains of a search run side by side."""
    global _POOL
    if threads <= 1 or len(tasks) <= 1:
        return [task() for task in tasks]
    with _POOL_LOCK:
        if _POOL is None or _POOL[1] < threads - 1:
            pool = ThreadPoolExecutor(max_workers=threads - 1, thread_name_prefix="figop-gls")
            _POOL = (pool, threads - 1)
        pool = _POOL[0]
    rest = tasks[1:]
    futures = [pool.submit(task) for task in rest[: threads - 1]]
    first = [tasks[0]()] + [task() for task in rest[threads - 1 :]]
    return first[:1] + [f.result() for f in futures] + first[1:]


def merge(
    state: SearchState,
    forks: list[SearchState],
    done: list[tuple[Termination, Counts]],
    stats: dict[str, Any],
) -> Termination:
    """Make ``state``'s best the best of the chains' (the earlier chain on a tie) and
    add up their counts; the first status that is not CONVERGED, else CONVERGED."""
    status = Termination.CONVERGED
    for fork, (st, part) in zip(forks, done, strict=True):
        add_counts(stats, part)
        if status is Termination.CONVERGED:
            status = st
        if fork is not state and kern.better(
            fork.best_objective, fork.best_cost, state.best_objective, state.best_cost
        ):
            state.adopt_best(fork)
    return status


def children(rng: np.random.Generator, count: int) -> list[np.random.Generator]:
    """``count`` independent generators derived from ``rng`` (spawned, so ``rng``'s own
    stream is unchanged; drawn from it when it cannot spawn)."""
    if count <= 0:
        return []
    try:
        return list(rng.spawn(count))
    except (TypeError, ValueError, AttributeError):
        return [np.random.default_rng(int(s)) for s in rng.integers(0, 2**63 - 1, size=count)]
