"""The threads one solve may run on: the machine's CPUs, a cap from the environment,
or the budget a sweep gives each of its tasks.

Solvers that run threads (FIG-GLS's chains, CP-SAT's workers, HiGHS) take their count
from :func:`threads`; a sweep of ``w`` processes on ``c`` cores wraps each task in
``thread_budget(c // w)`` so that two solves never share one core.  The names are also
importable from :mod:`figop_opt.orchestration.sweep`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = [
    "MAX_THREADS",
    "THREADS_ENV",
    "cpus",
    "max_workers",
    "thread_budget",
    "threads",
    "threads_capped",
]


def cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def max_workers() -> int:
    """The most processes a sweep's pool may start: the CPUs, or 64 if fewer.

    Each process holds the solver stack (numpy, numba, HiGHS, OR-Tools: a few hundred
    MB), and processes past the cores only slow each other; a request for thousands
    would exhaust the machine's memory before it solved anything.
    """
    return max(64, cpus())


#: The environment variable that caps the threads of one solve (see :func:`threads`).
THREADS_ENV = "FIGOP_THREADS"

#: The most threads one solve may be given: HiGHS fails (or aborts the process) when
#: asked for tens of thousands, and no machine this package runs on has more cores.
MAX_THREADS = 1024

_budget: list[int] = []


def threads() -> int:
    """The threads one solve may run on: the innermost :func:`thread_budget`, else the
    ``FIGOP_THREADS`` environment variable, else :func:`cpus`.

    Solvers that run threads by default take their count from here: FIG-GLS's chains
    (at most 2), CP-SAT's workers on a frontloaded model (at most 2) and, when a budget
    or the variable is set, HiGHS's threads.  A sweep of ``w`` processes on ``c`` cores
    gives each task ``c // w``, so that two solves never share one core.

    Raises
    ------
    ValueError
        For a ``FIGOP_THREADS`` that is not an integer in [1, :data:`MAX_THREADS`].
    """
    if _budget:
        return _budget[-1]
    given = os.environ.get(THREADS_ENV)
    if given is None or not given.strip():
        return cpus()
    try:
        n = int(given)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_THREADS:
        raise ValueError(f"{THREADS_ENV} must be an integer in [1, {MAX_THREADS}], got {given!r}")
    return n


def threads_capped() -> int | None:
    """The thread cap set by :func:`thread_budget` or ``FIGOP_THREADS``, else None."""
    if _budget or (os.environ.get(THREADS_ENV) or "").strip():
        return threads()
    return None


@contextmanager
def thread_budget(n: int) -> Iterator[int]:
    """Within the block, :func:`threads` is ``n`` (the solves of a sweep's task).

    Raises
    ------
    ValueError
        For an ``n`` that is not an int in [1, :data:`MAX_THREADS`].
    """
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_THREADS:
        raise ValueError(f"threads must be an int in [1, {MAX_THREADS}], got {n!r}")
    _budget.append(n)
    try:
        yield n
    finally:
        _budget.pop()
