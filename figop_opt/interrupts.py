"""Interrupts: a time limit that comes now, for every solve in progress.

:func:`interrupt` (which :func:`run_interruptibly` calls on Ctrl-C) sets one flag that
every stopping criterion of :mod:`figop_opt.stop` reads: each says stop and has no
seconds left, a raw deadline counts as passed (:func:`passed`), and the hooks the
solvers registered with :func:`on_interrupt` stop the engines that run on a clock of
their own (FIG-GLS's kernels, CP-SAT, HiGHS, the routing search).  Each solver then
returns its best path and valid bound as at a time limit; the solver registry
(:mod:`figop_opt.orchestration.solvers`) reports such a result with status ``interrupted``.

Python runs its SIGINT handler only in the main thread, between bytecodes, so a solve
that runs compiled or third-party code in the main thread would not see a Ctrl-C until
that code returned.  :func:`run_interruptibly` and :func:`stoppable` therefore run the
solve in a worker thread while the main thread waits and turns a first Ctrl-C into an
interrupt (a second raises ``KeyboardInterrupt`` at once).  Every solver's ``solve`` is
:func:`stoppable`; a Ctrl-C then surfaces as :class:`Interrupted`, a
``KeyboardInterrupt`` that holds the solve's result.

The names are also importable from :mod:`figop_opt.stop`.
"""

from __future__ import annotations

import functools
import logging
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, ParamSpec, TypeVar

from figop_opt.result import Termination

__all__ = [
    "Interrupted",
    "clear_interrupt",
    "deferred_sigint",
    "interrupt",
    "interrupted",
    "on_interrupt",
    "passed",
    "run_interruptibly",
    "stoppable",
]

logger = logging.getLogger(__name__)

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


#: The criterion :meth:`figop_opt.stop.AnyOf.reason` names after an interrupt.
INTERRUPTED = _Interrupted()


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


@contextmanager
def deferred_sigint() -> Iterator[None]:
    """Within the block, a Ctrl-C is only noted, and acted on when the block ends.

    For imports in the main thread: a ``KeyboardInterrupt`` raised inside an import is
    turned into an ``ImportError`` by an extension module (OR-Tools') or swallowed by
    importlib's own clean-up ("Exception ignored in ... _get_module_lock"), so a Ctrl-C
    there would be lost.  After the block the noted Ctrl-C goes to the handler that was
    in place (``KeyboardInterrupt`` for Python's default).  Outside the main thread, or
    where SIGINT is ignored or not handled from Python, the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):  # SIG_IGN, SIG_DFL or a handler not set from Python
        yield
        return
    seen: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if seen:
        previous(signal.SIGINT, None)
