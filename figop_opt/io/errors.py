"""The error every reader raises on a malformed file."""

from __future__ import annotations

import math
import re

__all__ = ["FormatError", "parse_integer", "parse_number"]


class FormatError(ValueError):
    """A malformed or truncated file.

    Attributes
    ----------
    source
        The file name (or ``"<string>"`` for text parsed directly).
    line
        The 1-based line the problem was found on, or None when it concerns the whole
        file (a missing section, a wrong count).
    """

    def __init__(self, message: str, *, source: str = "<string>", line: int | None = None):
        self.source = source
        self.line = line
        self.message = message
        where = source if line is None else f"{source}, line {line}"
        super().__init__(f"{where}: {message}")

    def with_source(self, source: str) -> FormatError:
        """The same error, naming ``source`` as the file."""
        return FormatError(self.message, source=source, line=self.line)


#: A decimal number as the text formats write one: ASCII digits, an optional sign,
#: fraction and exponent; no ``_`` separators, no ``nan``/``inf``, no other scripts' digits
#: (all of which :class:`float` takes).
NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
#: An integer as the text formats write one (ASCII digits and an optional sign).
INTEGER = re.compile(r"[+-]?\d+", re.ASCII)


def parse_number(token: str, what: str, source: str, line: int) -> float:
    """A finite float from a token of a file, or a FormatError naming file and line.

    Only a plain decimal literal (:data:`NUMBER`) is a number.
    """
    value = float(token) if NUMBER.fullmatch(token) else math.nan
    if math.isnan(value):
        raise FormatError(f"{what} must be a number, got {_token(token)}", source=source, line=line)
    if not math.isfinite(value):
        raise FormatError(f"{what} must be finite, got {_token(token)}", source=source, line=line)
    return value


def parse_integer(token: str, what: str, source: str, line: int) -> int:
    """An integer from a token of a file (:data:`INTEGER`, at most 18 digits), or a
    FormatError naming file and line."""
    if not INTEGER.fullmatch(token) or len(token.lstrip("+-")) > 18:
        raise FormatError(
            f"{what} must be an integer, got {_token(token)}", source=source, line=line
        )
    return int(token)


def _token(token: str, limit: int = 40) -> str:
    """``token`` quoted for a message, cut to ``limit`` characters."""
    return repr(token) if len(token) <= limit else repr(token[:limit]) + f"... ({len(token)} chars)"
