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

An *interrupt* (:func:`interrupt`, which :func:`run_interruptibly` calls on Ctrl-C) is
a time limit that comes now, for every solve in progress: every criterion says stop
and has no seconds left, a raw deadline counts as passed (:func:`passed`), and the
hooks the solvers registered with :func:`on_interrupt` stop the engines that run on a
clock of their own (FIG-GLS's kernels, CP-SAT, HiGHS, the routing search).  Each solver
then returns its best path and valid bound as at a time limit; the solver registry
(:mod:`figop_opt.solvers`) reports such a result with status ``interrupted``.  Every
solver's ``solve`` is :func:`stoppable`: called in the main thread, a Ctrl-C interrupts
it so and is then raised as :class:`Interrupted`, a ``KeyboardInterrupt`` that holds the
solve's result (``exc.result``: the best path and bound it had).

The design follows PyVRP's and ALNS's stopping criteria; :meth:`share` and
:meth:`seconds_left` are what an exact solver needs beyond them.

When neither ``stop`` nor ``time_limit`` is given, every solver runs under
``MaxRuntime(DEFAULT_TIME_LIMIT)``: a heuristic that ends by itself sooner is not
affected, and an exact solver never runs unbounded by accident.  Pass
``stop=Deadline(math.inf)`` (or an iteration limit alone) for no time limit.
"""

from __future__ import annotations

import functools
import logging
import math
import operator
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, ParamSpec, Protocol, TypeVar, runtime_checkable

from figop_opt._checks import finite, short_repr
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

logger = logging.getLogger(__name__)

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
        return _INTERRUPT.is_set() or time.perf_counter() + self.reserve >= self.deadline

    def seconds_left(self) -> float:
        """Seconds until the deadline (0 once past it or after an interrupt;
        ``math.inf`` for none)."""
        if _INTERRUPT.is_set():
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
        if _INTERRUPT.is_set():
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
        if _INTERRUPT.is_set():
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


# -- interrupts ---------------------------------------------------------------------

_INTERRUPT = threading.Event()
_HOOKS: dict[int, Callable[[], object]] = {}
_HOOKS_LOCK = threading.Lock()
_T = TypeVar("_T")
_P = ParamSpec("_P")


class Interrupted(KeyboardInterrupt):
    """The ``KeyboardInterrupt`` of a Ctrl-C during a solve in the main thread, with the
    result the solve returned when it stopped (:func:`stoppable`).

    Attributes
    ----------
    result
        What the solve returned: its best path and valid bound at the interrupt.
    """

    def __init__(self, result: Any) -> None:
        super().__init__("interrupted; the solve's result is in .result")
        self.result = result


class _Interrupted:
    """What :meth:`AnyOf.reason` names after an interrupt."""

    termination = Termination.INTERRUPTED

    def __call__(self, best: float) -> bool:
        return _INTERRUPT.is_set()


_INTERRUPTED = _Interrupted()


def interrupted() -> bool:
    """Whether an interrupt came (and was not cleared since)."""
    return _INTERRUPT.is_set()


def interrupt() -> None:
    """Stop every solve in progress as a time limit would, now, and every solve started
    before :func:`clear_interrupt` at its first check.  Safe from any thread and from a
    signal handler; runs the hooks of :func:`on_interrupt`."""
    _INTERRUPT.set()
    with _HOOKS_LOCK:
        hooks = list(_HOOKS.values())
    for hook in hooks:
        try:
            hook()
        except Exception:  # a hook's failure must not stop the others
            logger.exception("an interrupt hook failed")


def clear_interrupt() -> None:
    """Forget an interrupt, so that later solves run."""
    _INTERRUPT.clear()


@contextmanager
def on_interrupt(hook: Callable[[], object]) -> Iterator[None]:
    """Within the block, call ``hook()`` (from the interrupting thread) when an
    interrupt comes, or at once if one has come: the way a solver stops an engine that
    runs on a clock of its own."""
    key = id(hook)
    with _HOOKS_LOCK:
        _HOOKS[key] = hook
    try:
        if _INTERRUPT.is_set():
            hook()
        yield
    finally:
        with _HOOKS_LOCK:
            _HOOKS.pop(key, None)


def passed(deadline: float) -> bool:
    """Whether the :func:`time.perf_counter` instant ``deadline`` has passed, or an
    interrupt came: the check of a loop that holds a raw deadline."""
    return _INTERRUPT.is_set() or time.perf_counter() > deadline


def _in_worker(
    fn: Callable[..., _T], args: Any, kwargs: Any, level: int
) -> tuple[dict[str, Any], bool]:
    """``fn(*args, **kwargs)`` in a worker thread while the calling (main) thread waits;
    a first Ctrl-C there calls :func:`interrupt` (logged at ``level``) and keeps waiting
    for ``fn`` to return what it has, a second raises ``KeyboardInterrupt``.  Returns
    ``fn``'s value or exception (``"value"`` or ``"error"``) and whether a Ctrl-C
    came."""
    box: dict[str, Any] = {}
    done = threading.Event()

    def target() -> None:
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # carried over to the waiting thread
            box["error"] = exc
        finally:
            done.set()

    hit = False
    # Waited for on an event, not with Thread.join: a join that a KeyboardInterrupt
    # cuts short can leave is_alive() False while the thread still runs.
    worker = threading.Thread(target=target, name="figop-solve", daemon=True)
    worker.start()
    while not done.is_set():
        try:
            done.wait(0.05)
        except KeyboardInterrupt:
            if hit:
                raise
            hit = True
            logger.log(level, "interrupted: stopping the solver (Ctrl-C again to quit now)")
            interrupt()
    return box, hit


def run_interruptibly(fn: Callable[..., _T], /, *args: Any, **kwargs: Any) -> tuple[_T, bool]:
    """``fn(*args, **kwargs)`` in a worker thread, with Ctrl-C turned into an interrupt.

    The calling (main) thread waits; a first Ctrl-C there calls :func:`interrupt` and
    keeps waiting for ``fn`` to return what it has, a second raises
    ``KeyboardInterrupt``.  (A solver running in the main thread would only see the
    Ctrl-C once its compiled or third-party code returned.)  The interrupt is cleared
    before and after.  Returns ``(value, whether it was interrupted)``; an exception
    of ``fn`` is raised here.
    """
    clear_interrupt()
    # A second Ctrl-C leaves the interrupt set.
    box, _ = _in_worker(fn, args, kwargs, logging.WARNING)
    stopped = _INTERRUPT.is_set()
    clear_interrupt()
    if "error" in box:
        raise box["error"]
    return box["value"], stopped


def stoppable(fn: Callable[_P, _T]) -> Callable[_P, _T]:
    """Make a solver's ``solve`` stop at a Ctrl-C when it is called in the main thread.

    Python runs its SIGINT handler only in the main thread and only between bytecodes,
    so a solve in the main thread would go on for as long as the compiled or
    third-party code it is in: the routing library ran to its time limit and returned
    as if nothing had happened, CP-SAT ran to its limit before the
    ``KeyboardInterrupt``, and a local search of FIG-GLS at n = 600 took 23 s to
    return.  Called in the main thread where Python's own SIGINT handler is installed,
    the decorated function runs in a worker thread instead; a Ctrl-C stops it as
    :func:`interrupt` does (every engine, at once) and, once it has returned, is raised
    as :class:`Interrupted` holding its result (``except KeyboardInterrupt as exc:``
    then ``exc.result``); a second Ctrl-C raises a plain ``KeyboardInterrupt`` at once.
    Elsewhere (a worker thread, as under :func:`run_interruptibly`, or where SIGINT is
    handled by someone else) it is called as it is.
    """

    @functools.wraps(fn)
    def solve(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        if (
            threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        ):
            return fn(*args, **kwargs)
        box, hit = _in_worker(fn, args, kwargs, logging.DEBUG)  # the caller sees it raised
        if hit:
            clear_interrupt()
            if "value" in box:
                raise Interrupted(box["value"])
            raise KeyboardInterrupt
        if "error" in box:
            raise box["error"]
        value: _T = box["value"]
        return value

    return solve
