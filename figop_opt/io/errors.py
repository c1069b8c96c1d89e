"""The error every reader raises on a malformed file."""

from __future__ import annotations

import math

__all__ = ["FormatError", "parse_number"]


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


def parse_number(token: str, what: str, source: str, line: int) -> float:
    """A finite float from a token of a file, or a FormatError naming file and line."""
    try:
        value = float(token)
    except ValueError:
        raise FormatError(
            f"{what} must be a number, got {token!r}", source=source, line=line
        ) from None
    if not math.isfinite(value):
        raise FormatError(f"{what} must be finite, got {token!r}", source=source, line=line)
    return value
