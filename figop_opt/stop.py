"""Stopping criteria: small objects that follow one protocol, combine, and split a budget.

Every solver takes ``stop=`` (a criterion) and ``time_limit=`` (a shorthand for
:class:`MaxRuntime`); :func:`criterion` turns the two into the one criterion the solver
runs under.  A solver calls its criterion once per iteration of its outer loop (a
local search of FIG-GLS, a refinement round of the MILP or CP-SAT, a DSSR round) with
the best objective so far, and asks :meth:`~StoppingCriterion.seconds_left` what to
pass to a third-party engine that runs on a clock of its own (HiGHS, CP-SAT, the
routing library).  A solver that runs others for parts of its time (the exact
portfolio, an exact solver's heuristic start) gives each part
``stop.share(fraction)``: a fresh criterion for that fraction of what is left.

An *interrupt* (:mod:`figop_opt.interrupts`, which Ctrl-C raises) is a time limit that
comes now: every criterion says stop and has no seconds left.  The interrupt's names
(:func:`interrupt`, :func:`stoppable`, :class:`Interrupted`, ...) live in that module
and are importable from this one too.

The design follows PyVRP's and ALNS's stopping criteria; :meth:`share` and
:meth:`seconds_left` are what an exact solver needs beyond them.

When neither ``stop`` nor ``time_limit`` is given, every solver runs under
``MaxRuntime(DEFAULT_TIME_LIMIT)``: a heuristic that ends by itself sooner is not
affected, and an exact solver never runs unbounded by accident.  Pass
``stop=Deadline(math.inf)`` (or an iteration limit alone) for no time limit.
"""

from __future__ import annotations

import math
import operator
import time
from typing import Protocol, runtime_checkable

from figop_opt._checks import finite, short_repr
from figop_opt.interrupts import INTERRUPTED as _INTERRUPTED
from figop_opt.interrupts import (
    Interrupted,
    clear_interrupt,
    interrupt,
    interrupted,
    on_interrupt,
    passed,
    run_interruptibly,
    stoppable,
)
from figop_opt.result import Termination

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "Interrupted",
    "AnyOf",
    "Deadline",
    "MaxIterations",
    "MaxRuntime",
    "StoppingCriterion",
    "clear_interrupt",
    "criterion",
    "interrupt",
    "interrupted",
    "on_interrupt",
    "passed",
    "run_interruptibly",
    "stoppable",
]

DEFAULT_TIME_LIMIT = 60.0
"""Seconds every solver runs at most when given neither ``stop`` nor ``time_limit``."""


@runtime_checkable
class StoppingCriterion(Protocol):
    """Something that decides, once per iteration, whether the search stops.

    Only ``__call__`` and ``termination`` are required; a criterion without
    ``seconds_left`` is taken to set no time limit, and one without ``share`` is given
    whole to every part of a split budget (see :class:`AnyOf`).
    """

    @property
    def termination(self) -> Termination:
        """The termination reported when this criterion stops the search."""
        ...

    def __call__(self, best: float) -> bool:
        """Whether to stop, given the best objective so far."""
        ...


def _check_fraction(fraction: float) -> float:
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)):
        raise TypeError(f"fraction must be a number, got {fraction!r}")
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"fraction must be in [0, 1], got {fraction!r}")
    return float(fraction)


class Deadline:
    """Stop at the instant ``at`` of :func:`time.perf_counter` (``math.inf``: never),
    or once the next step, expected to take ``reserve`` seconds, would pass it (the
    caller sets ``reserve``, so that the limit is kept rather than overrun).

    Raises
    ------
    TypeError, ValueError
        If ``at`` is not a number or is NaN.
    """

    termination = Termination.TIME_LIMIT

    def __init__(self, at: float) -> None:
        if isinstance(at, bool) or not isinstance(at, (int, float)):
            raise TypeError(f"deadline must be a number (perf_counter seconds), got {at!r}")
        if math.isnan(at):
            raise ValueError(f"deadline must not be NaN, got {at!r}")
        self.deadline = float(at)
        self.reserve = 0.0

    def __call__(self, best: float) -> bool:
        return interrupted() or time.perf_counter() + self.reserve >= self.deadline

    def seconds_left(self) -> float:
        """Seconds until the deadline (0 once past it or after an interrupt;
        ``math.inf`` for none)."""
        if interrupted():
            return 0.0
        return max(0.0, self.deadline - time.perf_counter())

    def share(self, fraction: float, at_most: float | None = None) -> Deadline:
        """A deadline ``fraction`` of the time left from now (and at most ``at_most``
        seconds away)."""
        left = self.seconds_left() * _check_fraction(fraction) if fraction else 0.0
        if at_most is not None:
            left = min(left, float(at_most))
        return Deadline(time.perf_counter() + left if math.isfinite(left) else math.inf)


class MaxRuntime(Deadline):
    """Stop once ``seconds`` of wall time have passed since ``start`` (perf_counter,
    default now); see :class:`Deadline` for ``reserve``.

    Raises
    ------
    TypeError, ValueError
        If ``seconds`` is not a number, is negative or is not finite.
    """

    def __init__(self, seconds: float, start: float | None = None) -> None:
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
            raise TypeError(f"time_limit must be a number of seconds, got {seconds!r}")
        if not (seconds >= 0 and finite(seconds)):
            raise ValueError(
                f"time_limit must be >= 0 seconds and finite, got {short_repr(seconds)}"
            )
        super().__init__((time.perf_counter() if start is None else start) + float(seconds))
        self.seconds = float(seconds)


class MaxIterations:
    """Stop after ``limit`` iterations (calls).

    Raises
    ------
    TypeError, ValueError
        If ``limit`` is not an int or is negative.
    """

    termination = Termination.ITERATION_LIMIT

    def __init__(self, limit: int) -> None:
        if isinstance(limit, bool) or not hasattr(limit, "__index__"):
            raise TypeError(f"max_iterations must be an int, got {limit!r}")
        if limit < 0:
            raise ValueError(f"max_iterations must be >= 0, got {limit!r}")
        self.limit = operator.index(limit)
        self.count = 0

    def __call__(self, best: float) -> bool:
        if self.count >= self.limit:
            return True
        self.count += 1
        return False

    def seconds_left(self) -> float:
        return math.inf

    def share(self, fraction: float, at_most: float | None = None) -> MaxIterations:
        """A fresh limit of ``fraction`` of the iterations left (rounded up)."""
        return MaxIterations(math.ceil((self.limit - self.count) * _check_fraction(fraction)))


class AnyOf:
    """Stop when any of the criteria does; remembers which one stopped the search."""

    def __init__(self, *criteria: StoppingCriterion) -> None:
        for c in criteria:
            if not isinstance(c, StoppingCriterion):
                raise TypeError(f"stop must be a stopping criterion, got {c!r}")
        self.criteria = criteria
        self.stopped_by: StoppingCriterion | None = None

    def __call__(self, best: float) -> bool:
        if interrupted():
            self.stopped_by = _INTERRUPTED
            return True
        for c in self.criteria:
            if c(best):
                self.stopped_by = c
                return True
        return False

    def reason(self) -> Termination | None:
        """The termination of the criterion that stopped the search (INTERRUPTED for
        an interrupt), or None."""
        return None if self.stopped_by is None else self.stopped_by.termination

    @property
    def termination(self) -> Termination:
        """The termination of the member that stopped the search (TIME_LIMIT before
        one has), so that an AnyOf is itself a criterion."""
        return self.reason() or Termination.TIME_LIMIT

    def seconds_left(self) -> float:
        """The least of the members' seconds left (``math.inf`` with no time limit; 0
        after an interrupt)."""
        if interrupted():
            return 0.0
        left = [c.seconds_left() for c in self.criteria if hasattr(c, "seconds_left")]
        return min(left, default=math.inf)

    def share(self, fraction: float, at_most: float | None = None) -> AnyOf:
        """Every member's share (a member without ``share`` is passed on whole)."""
        _check_fraction(fraction)
        return AnyOf(
            *(c.share(fraction, at_most) if hasattr(c, "share") else c for c in self.criteria)
        )

    def clock(self) -> Deadline | None:
        """The member with the earliest deadline, or None (the heuristics set its
        ``reserve``)."""
        clocks: list[Deadline] = []
        for c in self.criteria:
            if isinstance(c, Deadline):
                clocks.append(c)
            elif isinstance(c, AnyOf):  # a share of an AnyOf is an AnyOf
                inner = c.clock()
                if inner is not None:
                    clocks.append(inner)
        return min(clocks, key=lambda c: c.deadline, default=None)

    def deadline(self) -> float:
        """The perf_counter instant of the earliest deadline (``math.inf`` for none)."""
        clock = self.clock()
        return math.inf if clock is None else clock.deadline


def criterion(
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    *,
    start: float | None = None,
) -> AnyOf:
    """The one criterion a solver runs under: ``stop``, ``MaxRuntime(time_limit)`` and
    ``MaxIterations(max_iterations)`` for those given, or
    ``MaxRuntime(DEFAULT_TIME_LIMIT)`` when none is.

    Raises
    ------
    TypeError, ValueError
        For a ``stop`` that is not a criterion or a bad limit, naming it.
    """
    members: list[StoppingCriterion] = []
    if stop is not None:
        if not isinstance(stop, StoppingCriterion):
            raise TypeError(f"stop must be a stopping criterion, got {stop!r}")
        members.append(stop)
    if time_limit is not None:
        members.append(MaxRuntime(time_limit, start))
    if max_iterations is not None:
        members.append(MaxIterations(max_iterations))
    if not members:
        members.append(MaxRuntime(DEFAULT_TIME_LIMIT, start))
    return AnyOf(*members)
