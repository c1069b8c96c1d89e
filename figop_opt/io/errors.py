"""The error every reader raises on a malformed file."""

from __future__ import annotations

__all__ = ["FormatError"]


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
