"""File formats: pure ``parse_*(text) -> dict`` apart from reading and writing instances.

Every file is read through :mod:`figop_opt.io.reading` (regular files only, a size cap,
strict JSON).

- the package's JSON format (:mod:`figop_opt.io.json_format`);
- the KU Leuven OP text format of Tsiligirides and Chao (:mod:`figop_opt.io.kuleuven`);
- OPLib ``.oplib`` instances and ``.sol`` solutions (:mod:`figop_opt.io.oplib`);
- TSPLIB ``.tsp`` and VRPLIB ``.vrp`` files, with a budget the caller gives
  (:func:`read_tsplib`, :mod:`figop_opt.io.tsplib`: parsed by vrplib).

Every reader raises :class:`FormatError` (a ``ValueError``) naming the file and line.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO, Literal

from figop_opt.instance import Instance
from figop_opt.io.errors import FormatError
from figop_opt.io.json_format import instance_from_dict, instance_to_dict, parse_json, schema
from figop_opt.io.kuleuven import instance_from_kuleuven, parse_kuleuven
from figop_opt.io.oplib import (
    instance_from_oplib,
    parse_oplib,
    parse_oplib_solution,
    solution_path,
    tsplib_distances,
)
from figop_opt.io.reading import load_json_file, loads_json, read_bytes, read_text
from figop_opt.io.tsplib import read_tsplib

__all__ = [
    "FormatError",
    "InstanceFormat",
    "atomic_write",
    "atomic_write_text",
    "detect_format",
    "dumps_instance",
    "instance_from_dict",
    "instance_to_dict",
    "kept_mode",
    "load_json_file",
    "loads_json",
    "parse_json",
    "parse_kuleuven",
    "parse_oplib",
    "parse_oplib_solution",
    "read_bytes",
    "read_instance",
    "read_oplib_solution",
    "read_text",
    "read_tsplib",
    "schema",
    "solution_path",
    "tsplib_distances",
    "write_instance",
]

InstanceFormat = Literal["json", "kuleuven", "oplib"]
#: The suffixes of the routing files that :func:`read_tsplib` reads (with a budget).
TSPLIB_SUFFIXES = (".tsp", ".vrp")


def detect_format(path: str | os.PathLike[str], text: str) -> InstanceFormat:
    """The format of an instance file, from its suffix, else from its first characters."""
    suffix = Path(path).suffix.lower()
    if suffix == ".json":
        return "json"
    if suffix == ".oplib":
        return "oplib"
    if suffix == ".txt":
        return "kuleuven"
    head = text.lstrip()[:200]
    if head.startswith("{"):
        return "json"
    if "DIMENSION" in head or head.startswith("NAME"):
        return "oplib"
    return "kuleuven"


def _read_text(path: str | os.PathLike[str]) -> str:
    return read_text(path)


def read_instance(path: str | os.PathLike[str], format: InstanceFormat | None = None) -> Instance:
    """Read an instance file in any supported format.

    Parameters
    ----------
    path
        The file.
    format
        ``"json"``, ``"kuleuven"`` or ``"oplib"``; detected from the file if None.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    FormatError
        If it is malformed; the message names the file and, where it can, the line.
    """
    source = os.fspath(path)
    if format is None and Path(path).suffix.lower() in TSPLIB_SUFFIXES:
        raise FormatError(
            "a TSPLIB/VRPLIB file has no budget: read it with "
            "figop_opt.io.read_tsplib(path, budget=...) (on the command line, --budget)",
            source=source,
        )
    text = _read_text(path)
    fmt = format or detect_format(path, text)
    name = Path(path).stem
    if fmt == "json":
        return instance_from_dict(parse_json(text, source), source)
    try:
        if fmt == "kuleuven":
            return instance_from_kuleuven(parse_kuleuven(text, source), name)
        if fmt == "oplib":
            return instance_from_oplib(parse_oplib(text, source), name)
    except FormatError:
        raise
    except (TypeError, ValueError, IndexError) as exc:
        raise FormatError(str(exc), source=source) from None
    raise ValueError(f"format must be 'json', 'kuleuven' or 'oplib', got {format!r}")


def read_oplib_solution(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read an OPLib ``.sol`` file (see :func:`figop_opt.io.oplib.parse_oplib_solution`)."""
    return parse_oplib_solution(_read_text(path), os.fspath(path))


def kept_mode(target: str | os.PathLike[str], *, folder: bool = False) -> int:
    """The mode a write gives ``target``: its own if it exists, else the umask's default
    for a new file (0o666 masked) or, with ``folder``, a new folder (0o777 masked)."""
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        mask = os.umask(0o022)
        os.umask(mask)
        return (0o777 if folder else 0o666) & ~mask


def atomic_write(path: str | os.PathLike[str], write: Callable[[BinaryIO], object]) -> None:
    """Write a file through a temporary sibling and a rename, so that a failure (a full
    disk, a Ctrl-C) never leaves a truncated file behind nor damages one already there.
    The file keeps the mode it had, or gets the umask's default when new.

    Parameters
    ----------
    path
        The target.
    write
        Called with the temporary file, opened for binary writing.
    """
    target = Path(path)
    mode = kept_mode(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text as :func:`atomic_write` does."""
    data = text.encode("utf-8")
    atomic_write(path, lambda fh: fh.write(data))


def dumps_instance(instance: Instance) -> str:
    """The instance as figop-instance JSON text: one field a line, one cost row a line."""
    lines = []
    for key, value in instance_to_dict(instance).items():
        if key == "costs":
            rows = ",\n    ".join(json.dumps(row) for row in value)
            text = f"[\n    {rows}\n  ]"
        else:
            text = json.dumps(value)
        lines.append(f"  {json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def write_instance(instance: Instance, path: str | os.PathLike[str]) -> None:
    """Write an instance in the package's JSON format (atomically: a failure leaves any
    existing file untouched)."""
    atomic_write_text(path, dumps_instance(instance))
