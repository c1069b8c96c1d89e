"""Small helpers on single values that every module may use, the instance's included
(so this module imports nothing of the package)."""

from __future__ import annotations

import math
from typing import SupportsFloat

__all__ = ["finite", "short_repr"]


def finite(x: SupportsFloat) -> bool:
    """Whether a number is finite as a float (an int too large for one is not)."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def short_repr(x: object) -> str:
    """``repr(x)``, cut to its first 20 characters past 40 (a 400-digit int, a long
    string), for error messages that stay one short line."""
    text = repr(x)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"
