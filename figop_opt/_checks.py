"""Argument checks every solver shares, exact or heuristic (kept free of solver imports)."""

from __future__ import annotations

import math

from figop_opt.instance import Instance

__all__ = ["check_instance_and_time_limit", "finite", "short_repr"]


def check_instance_and_time_limit(instance: object, time_limit: object) -> None:
    """Validate ``instance`` and ``time_limit`` (None or seconds >= 0).

    Raises
    ------
    TypeError, ValueError
        Naming the argument and the value.
    """
    if not isinstance(instance, Instance):
        raise TypeError(f"instance must be an Instance, got {type(instance).__name__}")
    if time_limit is not None:
        if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)):
            raise TypeError(f"time_limit must be a number of seconds, got {time_limit!r}")
        if not (time_limit >= 0 and finite(time_limit)):
            raise ValueError(
                f"time_limit must be >= 0 seconds and finite, got {short_repr(time_limit)}"
            )


def finite(x: float) -> bool:
    """Whether a number is finite as a float (an int too large for one is not)."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def short_repr(x: object) -> str:
    text = repr(x)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"
