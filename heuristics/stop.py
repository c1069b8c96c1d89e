"""Stopping criteria of the heuristics: small callables that follow one protocol and combine.

A criterion is called once per iteration of the outer loop with the best objective so
far and answers whether to stop; :class:`AnyOf` stops when one of its members does and
:meth:`AnyOf.reason` tells which.
"""

from __future__ import annotations

import math
import time
from typing import Protocol, runtime_checkable

from figop_opt.result import Termination

__all__ = ["AnyOf", "MaxIterations", "MaxRuntime", "StoppingCriterion"]


@runtime_checkable
class StoppingCriterion(Protocol):
    """Something that decides, once per iteration, whether the search stops."""

    #: The termination reported when this criterion stops the search.
    termination: Termination

    def __call__(self, best: float) -> bool:
        """Whether to stop, given the best objective so far."""
        ...


class MaxIterations:
    """Stop after ``limit`` iterations (calls).

    Raises
    ------
    ValueError
        If ``limit`` is negative.
    """

    termination = Termination.ITERATION_LIMIT

    def __init__(self, limit: int) -> None:
        if limit < 0:
            raise ValueError(f"max_iterations must be >= 0, got {limit!r}")
        self.limit = int(limit)
        self.count = 0

    def __call__(self, best: float) -> bool:
        if self.count >= self.limit:
            return True
        self.count += 1
        return False


class MaxRuntime:
    """Stop once ``seconds`` of wall time have passed since ``start`` (perf_counter),
    or would have passed after ``reserve`` more seconds (the caller sets it to the
    expected length of its next step, so that the limit is kept rather than overrun).

    Raises
    ------
    ValueError
        If ``seconds`` is negative or not finite.
    """

    termination = Termination.TIME_LIMIT

    def __init__(self, seconds: float, start: float | None = None) -> None:
        if not (seconds >= 0 and math.isfinite(seconds)):
            raise ValueError(f"time_limit must be >= 0 seconds and finite, got {seconds!r}")
        self.deadline = (time.perf_counter() if start is None else start) + float(seconds)
        self.reserve = 0.0

    def __call__(self, best: float) -> bool:
        return time.perf_counter() + self.reserve >= self.deadline


class AnyOf:
    """Stop when any of the criteria does; remembers which one stopped the search."""

    def __init__(self, *criteria: StoppingCriterion) -> None:
        self.criteria = criteria
        self.stopped_by: StoppingCriterion | None = None

    def __call__(self, best: float) -> bool:
        for criterion in self.criteria:
            if criterion(best):
                self.stopped_by = criterion
                return True
        return False

    def reason(self) -> Termination | None:
        """The termination of the criterion that stopped the search, or None."""
        return None if self.stopped_by is None else self.stopped_by.termination
