"""Small helpers on single values that every module may use, the instance's included
(so this module imports nothing of the package)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, SupportsFloat

__all__ = ["check_field", "finite", "is_real", "short_repr"]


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


def is_real(value: Any) -> bool:
    """Whether ``value`` is an int or float (not a bool) that is finite as a float."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and finite(value)


#: The longest text :func:`check_field` takes (a name, a key).
MAX_TEXT = 1000


def check_field(
    name: str, value: Any, kind: str, *, choices: Sequence[object] = (), where: str = ""
) -> None:
    """Refuse a field read back from a file the package wrote (a trace, a store's row)
    that is not of its ``kind``.

    Parameters
    ----------
    name
        The field's name, for the message.
    value
        Its value, as read from JSON.
    kind
        ``text`` (a printable string of at most :data:`MAX_TEXT` characters),
        ``number`` (finite, >= 0), ``real`` (finite), ``count`` (an int >= 0), ``pose``
        (a list of two finite numbers), ``choice`` (one of ``choices``) or ``flag`` (a
        bool); with ``?`` after it, null too.
    where
        The message's start (the file, the row).

    Raises
    ------
    ValueError
        Naming the field, what it must be and the value.
    """
    if kind.endswith("?"):
        if value is None:
            return
        kind = kind[:-1]
    if kind == "text":
        ok = isinstance(value, str) and len(value) <= MAX_TEXT and value.isprintable()
        want = f"a printable string of at most {MAX_TEXT} characters"
    elif kind == "flag":
        ok, want = isinstance(value, bool), "true or false"
    elif kind == "choice":
        ok = not isinstance(value, (bool, list, dict)) and value in choices
        want = f"one of {', '.join(map(str, choices))}"
    elif kind == "count":
        ok = isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 2**31
        want = "an integer >= 0"
    elif kind == "pose":
        ok = (
            isinstance(value, list) and len(value) == 2
            and all(is_real(v) and abs(v) < 1e12 for v in value)
        )  # fmt: skip
        want = "a list [x, y] of two finite numbers"
    else:
        ok = is_real(value) and (kind == "real" or value >= 0)
        want = "a finite number" + (" >= 0" if kind == "number" else "")
    if not ok:
        raise ValueError(f"{where}field {name!r} must be {want}, got {short_repr(value)}")
