"""One reading discipline for every file the package reads.

Before a byte is read, the path must name a regular file (not a FIFO, a device or a
socket, which could be read forever) no larger than a stated cap, :data:`MAX_BYTES`
(256 MiB; the environment variable ``FIGOP_MAX_FILE_BYTES`` overrides it). JSON is parsed
strictly: no ``NaN`` or ``Infinity``, no integer of more than :data:`MAX_DIGITS` digits
(such a number would overflow a float), and nesting too deep for the parser is a
:class:`~figop_opt.io.errors.FormatError`, not a ``RecursionError``. Every error names
the file, and none quotes the file's content.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path, PurePath, PureWindowsPath
from typing import Any

from figop_opt.io.errors import FormatError

__all__ = [
    "MAX_BYTES",
    "MAX_DIGITS",
    "confined",
    "load_json_file",
    "loads_json",
    "max_bytes",
    "read_bytes",
    "read_text",
]

#: Largest file read, in bytes, unless ``FIGOP_MAX_FILE_BYTES`` says otherwise.
MAX_BYTES = 256 * 2**20
#: Most digits of a JSON integer (a float holds up to about 1.8e308).
MAX_DIGITS = 300
_ENV = "FIGOP_MAX_FILE_BYTES"


def max_bytes() -> int:
    """The size cap in force: ``FIGOP_MAX_FILE_BYTES`` if set, else :data:`MAX_BYTES`.

    Raises
    ------
    ValueError
        If the variable is not a positive integer.
    """
    raw = os.environ.get(_ENV)
    if raw is None:
        return MAX_BYTES
    try:
        cap = int(raw)
    except ValueError:
        cap = 0
    if cap <= 0:
        raise ValueError(f"{_ENV} must be a positive integer, got {raw!r}")
    return cap


def read_bytes(path: str | os.PathLike[str], *, limit: int | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (default :func:`max_bytes`).

    Raises
    ------
    FileNotFoundError
        If nothing is there.
    FormatError
        If it is a directory, not a regular file, or larger than the cap.
    """
    source = os.fspath(path)
    cap = max_bytes() if limit is None else limit
    try:
        st = os.stat(source)
    except FileNotFoundError:
        raise FileNotFoundError(f"{source}: no such file") from None
    except OSError as exc:
        raise FormatError(f"cannot be read ({exc.strerror})", source=source) from None
    if stat.S_ISDIR(st.st_mode):
        raise FormatError("is a directory, not a file", source=source)
    if not stat.S_ISREG(st.st_mode):
        raise FormatError("is not a regular file (a FIFO, device or socket)", source=source)
    if st.st_size > cap:
        raise FormatError(
            f"is {st.st_size} bytes, over the {cap}-byte cap (set {_ENV} to raise it)",
            source=source,
        )
    try:
        with open(source, "rb") as fh:
            data = fh.read(cap + 1)
    except OSError as exc:
        raise FormatError(f"cannot be read ({exc.strerror})", source=source) from None
    if len(data) > cap:  # it grew since the stat
        raise FormatError(f"is over the {cap}-byte cap (set {_ENV} to raise it)", source=source)
    return data


def read_text(path: str | os.PathLike[str], *, limit: int | None = None) -> str:
    """The UTF-8 text of a file read as :func:`read_bytes`.

    Raises
    ------
    FileNotFoundError, FormatError
        As :func:`read_bytes`; FormatError also if the bytes are not UTF-8.
    """
    data = read_bytes(path, limit=limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(
            f"not a UTF-8 text file (byte {exc.start})", source=os.fspath(path)
        ) from None


def confined(folder: Path, name: object, *, field: str, source: str) -> Path:
    """The file ``name`` inside ``folder``, as a file such as a manifest or a map YAML
    names it: a relative path without ``..`` that, symlinks resolved, stays inside.

    Raises
    ------
    FormatError
        Naming ``field`` and ``source`` (the naming file), for anything else.
    """
    if not isinstance(name, str) or not name.strip():
        raise FormatError(f"field {field!r} must be a file name, got {name!r}", source=source)
    if "\x00" in name or any(ord(c) < 32 for c in name):
        raise FormatError(
            f"field {field!r} must be a file name without control characters, got {name!r}",
            source=source,
        )
    rel = PurePath(name)
    if rel.is_absolute() or ".." in rel.parts or PureWindowsPath(name).drive:
        raise FormatError(
            f"field {field!r} must be a relative path inside the folder, got {name!r}",
            source=source,
        )
    path = folder / rel
    if not path.resolve().is_relative_to(folder.resolve()):
        raise FormatError(
            f"field {field!r}: {name!r} leads outside the folder (a symlink)", source=source
        )
    return path


def _constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _integer(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_DIGITS:
        raise ValueError(f"an integer of {digits} digits is too large")
    return int(text)


def _float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise ValueError(f"number {text[:20]}{'...' if len(text) > 20 else ''} is too large")
    return value


def loads_json(text: str, source: str = "<string>") -> Any:
    """Parse JSON strictly (see the module docstring).

    Raises
    ------
    FormatError
        On invalid JSON (with its line), NaN or Infinity, a number too large for a float,
        nesting too deep, or a string with a lone surrogate.
    """
    try:
        data = json.loads(text, parse_constant=_constant, parse_int=_integer, parse_float=_float)
        if "\\u" in text:  # an escape can name a lone surrogate, which no UTF-8 text holds
            json.dumps(data, ensure_ascii=False).encode("utf-8")
        return data
    except UnicodeEncodeError:
        raise FormatError(
            "a string holds a lone surrogate escape (\\ud800-\\udfff): not Unicode text",
            source=source,
        ) from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"invalid JSON: {exc.msg}", source=source, line=exc.lineno) from None
    except RecursionError:
        raise FormatError("JSON nested too deeply", source=source) from None
    except ValueError as exc:
        raise FormatError(f"invalid JSON: {exc}", source=source) from None


def load_json_file(path: str | os.PathLike[str]) -> Any:
    """A JSON file read as :func:`read_text` and parsed as :func:`loads_json`."""
    return loads_json(read_text(path), os.fspath(Path(path)))
