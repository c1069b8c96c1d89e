"""Strict checks of TSPLIB-family text (TSPLIB, VRPLIB, OPLib) before vrplib parses it.

vrplib (the PyVRP project's reader) turns the text into arrays; it is lenient where the
package's readers are not: it reads numbers with Python's ``int`` and ``float`` (so
``nan``, ``inf`` and ``1_0`` pass), drops the node ids of a table without looking at
them, does not count rows against ``DIMENSION``, ends the file at the first line that
contains ``EOF`` and names no line in its errors. :func:`check` walks the text once and
refuses, with the file and the line, everything the readers' rules refuse, so what vrplib
then reads is what the file says.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from figop_opt.io.errors import NUMBER, FormatError, parse_integer, parse_number

__all__ = ["TABLES", "Layout", "check"]

_KEY = re.compile(r"^([A-Z_][A-Z0-9_]*)\s*:\s*(.*?)$")
_SECTION = re.compile(r"^([A-Z_][A-Z0-9_]*_SECTION)\s*:?\s*(.*)$")

#: Sections whose rows are a 1-based node id and a fixed number of values, with the word
#: a message uses for one value.
TABLES: Mapping[str, tuple[int, str]] = {
    "NODE_COORD_SECTION": (2, "coord"),
    "DISPLAY_DATA_SECTION": (2, "display coord"),
    "NODE_SCORE_SECTION": (1, "score"),
    "DEMAND_SECTION": (1, "demand"),
}


@dataclass(frozen=True)
class Layout:
    """What :func:`check` found: each keyword's value and line, each section's line and
    row count, and whether the text ends with ``EOF``."""

    header: dict[str, tuple[str, int]] = field(default_factory=dict)
    sections: dict[str, tuple[int, int]] = field(default_factory=dict)
    eof: bool = False

    def line_of(self, key: str) -> int | None:
        """The line of a keyword, or None if the file has none."""
        return self.header[key][1] if key in self.header else None


def check(text: str, source: str, *, numeric_keys: tuple[str, ...] = ()) -> Layout:
    """Walk TSPLIB-family text and refuse, naming the line, what its readers refuse.

    Checked: ``KEY : value`` lines come before every section and each keyword and section
    once; ``DIMENSION`` is an integer >= 1; the values of ``numeric_keys`` and every token
    of a section are plain decimal numbers (:data:`figop_opt.io.errors.NUMBER`); the rows
    of :data:`TABLES` have their id and width, ids counting up from 1, and as many rows as
    ``DIMENSION``; the depots of a ``DEPOT_SECTION`` are nodes ``1..DIMENSION`` ended by
    ``-1``; no line but the last
    mentions ``EOF`` or ``_SECTION`` where vrplib would take it for one.

    Raises
    ------
    FormatError
        On the first problem, with its line (none for a count that does not match).
    """
    walk = _Walk(source, numeric_keys)
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):  # vrplib skips comment lines too
            continue
        if line == "EOF":
            walk.eof = True
            break
        walk.line(line, lineno)
    n = walk.n
    for name, count in walk.rows.items():
        if name in TABLES and n is not None and count != n:
            why = "the file is truncated" if count < n else "rows past DIMENSION"
            raise FormatError(
                f"{name} has {count} node(s), DIMENSION says {n}: {why}", source=source
            )
    sections = {name: (walk.starts[name], walk.rows[name]) for name in walk.starts}
    return Layout(header=walk.header, sections=sections, eof=walk.eof)


class _Walk:
    """The state of :func:`check`'s walk through the lines."""

    def __init__(self, source: str, numeric_keys: tuple[str, ...]) -> None:
        self.source, self.numeric_keys = source, numeric_keys
        self.header: dict[str, tuple[str, int]] = {}
        self.starts: dict[str, int] = {}  # each section's header line
        self.rows: dict[str, int] = {}
        self.current: str | None = None
        self.closed = False  # the DEPOT_SECTION's -1 was seen
        self.n: int | None = None
        self.eof = False

    def line(self, line: str, lineno: int) -> None:
        """One line that is not blank, a comment or the end."""
        source = self.source
        if "EOF" in line:
            raise FormatError(
                f"only the last line may say EOF (vrplib ends the file there), got {line[:40]!r}",
                source=source, line=lineno,
            )  # fmt: skip
        sec = _SECTION.match(line)
        if sec:
            self._section(sec, lineno)
            return
        if "_SECTION" in line:
            raise FormatError(
                f"only a section header may say _SECTION (vrplib reads one there), got "
                f"{line[:40]!r}",
                source=source, line=lineno,
            )  # fmt: skip
        key = _KEY.match(line)
        if key and self.current is not None:
            raise FormatError(
                f"keyword {key.group(1)} after a section (keywords come first)",
                source=source, line=lineno,
            )  # fmt: skip
        if key:
            self._keyword(key.group(1), key.group(2), lineno)
            return
        if self.current is None:
            raise FormatError(
                f"expected 'KEYWORD : value' or a section, got {line[:40]!r}",
                source=source, line=lineno,
            )  # fmt: skip
        current = self.current
        self.closed = _row(current, line.split(), self.rows[current], self.n, self.closed,
                           source, lineno)  # fmt: skip
        self.rows[current] += 1

    def _section(self, sec: re.Match[str], lineno: int) -> None:
        name = sec.group(1)
        if sec.group(2):
            raise FormatError(
                f"{name} must stand on its own line, got {sec.group(2)[:40]!r} after it",
                source=self.source, line=lineno,
            )  # fmt: skip
        if name in self.starts:
            raise FormatError(f"section {name} appears twice", source=self.source, line=lineno)
        self.starts[name] = lineno
        self.rows[name] = 0
        self.current = name

    def _keyword(self, word: str, value: str, lineno: int) -> None:
        source = self.source
        if word in self.header:
            raise FormatError(f"keyword {word} appears twice", source=source, line=lineno)
        self.header[word] = (value, lineno)
        if word in self.numeric_keys:
            parse_number(value, word, source, lineno)
        if word == "DIMENSION":
            self.n = parse_integer(value, "DIMENSION", source, lineno)
            if self.n < 1:
                raise FormatError(f"DIMENSION must be >= 1, got {self.n}", source=source,
                                  line=lineno)  # fmt: skip


def _row(
    name: str, parts: list[str], index: int, n: int | None, closed: bool, source: str, line: int
) -> bool:
    """Check one data row of section ``name`` (its ``index``-th, from 0); return whether
    the depot list is closed (``closed`` is whether it was before this row)."""
    if name in TABLES:
        width, word = TABLES[name]
        if len(parts) != width + 1:
            raise FormatError(
                f"{name} line must be 'id' and {width} number(s), got {len(parts)} field(s)",
                source=source, line=line,
            )  # fmt: skip
        ident = parse_integer(parts[0], "node id", source, line)
        if ident != index + 1:
            raise FormatError(
                f"expected node id {index + 1}, got {ident}", source=source, line=line
            )
        for token in parts[1:]:
            parse_number(token, word, source, line)
        return closed
    if name == "DEPOT_SECTION":
        for token in parts:
            depot = parse_integer(token, "depot", source, line)
            if closed:
                raise FormatError(
                    f"depot {depot} after the -1 that ends DEPOT_SECTION", source=source,
                    line=line,
                )  # fmt: skip
            closed = depot == -1
            if not closed and n is not None and not 1 <= depot <= n:
                raise FormatError(
                    f"depot {depot} is not a node in 1..{n}", source=source, line=line
                )
        return closed
    for token in parts:
        if not NUMBER.fullmatch(token):
            raise FormatError(
                f"{name} data must be numbers, got {token[:40]!r}", source=source, line=line
            )
    return closed
