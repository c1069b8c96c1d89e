"""The first incumbent of an exact solver, from the DP beam search or FIG-GLS, and the time
each may take.

An exact solver prunes with its incumbent (the label search) or starts from it (a MILP
or CP-SAT hint), so a good first path early is worth a small part of the time.  Which
heuristic gives it: the DP beam search for a frontloading ``F`` on instances the DP
holds; FIG-GLS with a constant ``F`` (the classic OP), where it finds better paths in
a fraction of the beam's time, and where the beam cannot run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from figop_opt.heuristics import gls, greedy
from figop_opt.instance import Instance
from figop_opt.models import dp
from figop_opt.models._common import (
    Graph,
    best_of,
    build_graph,
    check_common,
    reachable_at_least,
    trivial_path,
)
from figop_opt.stop import AnyOf, Deadline, StoppingCriterion, criterion

__all__ = [
    "SHARES",
    "TimeShares",
    "beam_applies",
    "clock",
    "first_incumbent",
    "improve",
    "begin",
    "warm_heuristics",
]


@dataclass(frozen=True)
class TimeShares:
    """How an exact solver divides its time between its own search and the steps that
    serve it: each step takes a share of the time *left* when it starts, at most a cap.

    The steps are short by design: each is there to make the exact search faster (a
    better incumbent prunes more, fewer arcs make a smaller model), and none may eat
    the time that the search, which alone proves optimality, needs.  A solver under a
    long limit gets the caps; one under a short limit keeps most of it for the search.

    Attributes
    ----------
    beam_seconds
        The DP beam search for a first path: at most this many seconds (it settles in
        well under a second on the instances the DP holds).
    start_share, start_seconds
        FIG-GLS for a first path: this share of the time left, at most this many
        seconds (it mostly ends by itself sooner).
    improve_share, improve_whole_from
        The label search improves its first path by FIG-GLS, whose value sets its
        pruning threshold: to FIG-GLS's own end when at least ``improve_whole_from``
        seconds are left, else for this share of them.
    root_cuts
        The MILP's connectivity cuts at the root LP: this share of the time left.
    prune
        CP-SAT's arc elimination by walk bounds: this share of the time left.
    """

    beam_seconds: float = 5.0
    start_share: float = 0.1
    start_seconds: float = 2.0
    improve_share: float = 0.25
    improve_whole_from: float = 20.0
    root_cuts: float = 0.25
    prune: float = 0.25


#: The shares every exact solver uses.
SHARES = TimeShares()


def clock(stop: AnyOf) -> Deadline:
    """The time part of ``stop``: a step that serves the search shares its time, not
    its iteration count."""
    return Deadline(stop.deadline())


def beam_applies(instance: Instance, graph: Graph) -> bool:
    """Whether :func:`first_incumbent` starts from the DP beam search (a frontloading
    ``F`` and few enough nodes for the DP) rather than from FIG-GLS."""
    return not instance.frontload.is_constant and len(graph.nodes) <= dp.MAX_NODES


def first_incumbent(
    instance: Instance,
    initial: Sequence[int] | None,
    beam: int,
    stop: AnyOf,
    graph: Graph | None = None,
) -> tuple[list[int] | None, float]:
    """The best of the caller's path, a heuristic start and the trivial path, with its
    objective.

    The heuristic start (none when ``beam`` is 0) is a DP beam search of width ``beam``
    for a frontloading ``F`` (at most :attr:`TimeShares.beam_seconds`), or FIG-GLS
    from its own start (:attr:`TimeShares.start_share` of the time left, at most
    :attr:`TimeShares.start_seconds`) with a constant ``F`` and when the beam search
    cannot run.  ``graph`` is the instance's :func:`build_graph`, if the caller has it.
    """
    start = None
    if beam:
        if graph is None and (
            not instance.frontload.is_constant and reachable_at_least(instance) <= dp.MAX_NODES
        ):  # the closure is cubic: not built when an O(n^2) count rules the beam out
            graph = build_graph(instance)
        if graph is not None and beam_applies(instance, graph):
            start = dp.beam_search(
                instance, beam, time_limit=min(SHARES.beam_seconds, stop.seconds_left())
            )
        if start is None:
            part = clock(stop).share(SHARES.start_share, at_most=SHARES.start_seconds)
            if not gls.ready():  # a fresh install: not waiting for the kernels' compiling
                found = greedy.solve(instance).path
                start = None if found is None else tuple(found)
            elif part.seconds_left() > 0:
                found = gls.solve(instance, stop=part).path
                start = None if found is None else tuple(found)
    return best_of(instance, initial, start, trivial_path(instance))


def improve(
    instance: Instance, path: Sequence[int] | None, stop: AnyOf
) -> tuple[list[int] | None, float]:
    """The better of ``path`` and FIG-GLS's own path, run to its own end when
    :attr:`TimeShares.improve_whole_from` seconds or more are left, else for
    :attr:`TimeShares.improve_share` of them (nothing under 0.01 s).

    FIG-GLS runs from its own start: seeded with a beam's path or the trivial path it
    settles sooner and lower.
    """
    time_part = clock(stop)
    left = time_part.seconds_left()
    part = time_part if left >= SHARES.improve_whole_from else time_part.share(SHARES.improve_share)
    if part.seconds_left() <= 0.01 or not gls.ready():  # not waiting for a compile
        return best_of(instance, path)
    return best_of(instance, path, gls.solve(instance, stop=part).path)


def warm_heuristics() -> float:
    """Make FIG-GLS's compiled kernels ready if that is quick.

    Every exact solver that may run FIG-GLS for a start calls this first, on its clock:
    the kernels are loaded from numba's cache (under a second, once a process) before
    the time is shared out.  On a fresh install, where there is no cache yet, it starts
    their compiling in a child process (:func:`figop_opt.heuristics.gls.prepare`) and
    returns at once: the solver proves without FIG-GLS (:func:`first_incumbent` and
    :func:`improve` then take the greedy path) until they are ready.  The solver reports
    the seconds in ``stats["compile_time"]``.
    """
    return gls.prepare(time.perf_counter())[1]


def begin(
    instance: object,
    stop: StoppingCriterion | None,
    time_limit: float | None,
    initial: object,
    *,
    seed: object = 0,
    warm: bool = True,
) -> tuple[AnyOf, float, float]:
    """Check the arguments every exact ``solve`` shares, start the clock and make FIG-GLS
    ready (``warm``: :func:`warm_heuristics`, on the clock).

    Returns
    -------
    tuple
        The criterion the solver runs under (:func:`figop_opt.stop.criterion`), the
        start instant (perf_counter) and the seconds the warm-up took of it.

    Raises
    ------
    TypeError, ValueError
        Naming the argument.
    """
    check_common(instance, time_limit, initial, seed)
    t0 = time.perf_counter()
    crit = criterion(stop, time_limit, start=t0)
    compile_time = warm_heuristics() if warm else 0.0
    return crit, t0, compile_time
