"""The package's own instance format: ``{"format": "figop-instance", "version": 1, ...}``.

Floats are written with Python's shortest round-trip representation, so reading a
written file gives an equal instance.  The JSON Schema ships as
``figop_opt/schemas/instance-v1.schema.json`` (see :func:`schema`).
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from figop_opt.frontload import frontload_from_dict
from figop_opt.instance import Instance
from figop_opt.io.errors import FormatError
from figop_opt.io.reading import loads_json

__all__ = [
    "FORMAT",
    "VERSION",
    "instance_from_dict",
    "instance_to_dict",
    "parse_json",
    "schema",
]

FORMAT = "figop-instance"
VERSION = 1
_REQUIRED = ("n", "budget", "root", "end", "frontload", "costs", "rewards")


def schema(name: str = "instance") -> dict[str, Any]:
    """The JSON Schema of the package's ``instance``, ``result`` or ``instance-set`` files."""
    text = resources.files("figop_opt").joinpath(f"schemas/{name}-v1.schema.json").read_text()
    data: dict[str, Any] = json.loads(text)
    return data


def instance_to_dict(instance: Instance) -> dict[str, Any]:
    """A JSON-ready dictionary of the instance."""
    out: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "n": instance.n,
        "budget": instance.budget,
        "root": instance.root,
        "end": instance.end,
        "frontload": instance.frontload.to_dict(),
        "costs": instance.costs.tolist(),
        "rewards": instance.rewards.tolist(),
    }
    if instance.coords is not None:
        out["coords"] = instance.coords.tolist()
    if instance.keys is not None:
        out["keys"] = list(instance.keys)
    if instance.meta:
        out["meta"] = dict(instance.meta)
    return out


def parse_json(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse figop-instance JSON text into a dictionary, checking its envelope.

    Raises
    ------
    FormatError
        On invalid JSON (with its line), a wrong ``format`` or ``version``, or a
        missing field.
    """
    data = loads_json(text, source)
    if not isinstance(data, dict):
        raise FormatError("the top level must be a JSON object", source=source)
    if data.get("format") != FORMAT:
        raise FormatError(
            f"field 'format' must be {FORMAT!r}, got {data.get('format')!r}", source=source
        )
    if data.get("version") != VERSION or isinstance(data.get("version"), bool):
        raise FormatError(
            f"field 'version' must be {VERSION}, got {data.get('version')!r}", source=source
        )
    for key in _REQUIRED:
        if key not in data:
            raise FormatError(f"missing field {key!r}", source=source)
    known = {"format", "version", "coords", "keys", "meta", *_REQUIRED}
    extra = sorted(set(data) - known)
    if extra:
        raise FormatError(f"unknown field {extra[0]!r}", source=source)
    return data


def _is_number(x: object) -> bool:
    return type(x) in (int, float)


def _is_integer(x: object) -> bool:
    return type(x) is int


def _check_types(data: dict[str, Any], source: str) -> None:
    """The JSON types of the schema, field by field (the values are the Instance's)."""

    def bad(field: str, value: object, want: str) -> FormatError:
        shown = repr(value) if len(repr(value)) <= 40 else f"a {type(value).__name__}"
        return FormatError(f"field {field!r} must be {want}, got {shown}", source=source)

    for field in ("n", "root"):
        if not _is_integer(data[field]):
            raise bad(field, data[field], "an integer")
    if data["end"] is not None and not _is_integer(data["end"]):
        raise bad("end", data["end"], "null or an integer")
    if not _is_number(data["budget"]):
        raise bad("budget", data["budget"], "a number")
    for field in ("costs", "rewards"):
        if not isinstance(data[field], list):
            raise bad(field, data[field], "an array")
    for i, row in enumerate(data["costs"]):
        if not isinstance(row, list):
            raise bad(f"costs[{i}]", row, "an array of numbers")
        if not all(type(x) in (int, float) for x in row):
            j = next(j for j, x in enumerate(row) if not _is_number(x))
            raise bad(f"costs[{i}][{j}]", row[j], "a number")
    for i, x in enumerate(data["rewards"]):
        if not _is_number(x):
            raise bad(f"rewards[{i}]", x, "a number")
    fl = data["frontload"]
    if not isinstance(fl, dict):
        raise bad("frontload", fl, "an object")
    for key, value in fl.items():
        if key != "type" and not _is_number(value):
            raise bad(f"frontload.{key}", value, "a number")
    coords = data.get("coords")
    if coords is not None:
        if not isinstance(coords, list):
            raise bad("coords", coords, "an array")
        for i, c in enumerate(coords):
            if not isinstance(c, list) or not all(_is_number(x) for x in c):
                raise bad(f"coords[{i}]", c, "an array of numbers")
    keys = data.get("keys")
    if keys is not None:
        if not isinstance(keys, list):
            raise bad("keys", keys, "an array")
        for i, k in enumerate(keys):
            if type(k) not in (int, str):
                raise bad(f"keys[{i}]", k, "an integer or a string")
    meta = data.get("meta")
    if meta is not None and not isinstance(meta, dict):
        raise bad("meta", meta, "an object")


def instance_from_dict(data: dict[str, Any], source: str = "<string>") -> Instance:
    """Build the instance of a parsed figop-instance dictionary.

    Raises
    ------
    FormatError
        If a field's value is invalid (the message names the field and the value); the
        types are the schema's (a number where it says number: not a string, not a
        boolean).
    """
    _check_types(data, source)
    try:
        instance = Instance(
            costs=data["costs"],
            rewards=data["rewards"],
            budget=data["budget"],
            root=data["root"],
            end=data["end"],
            frontload=frontload_from_dict(data["frontload"]),
            coords=data.get("coords"),
            keys=data.get("keys"),
            meta=data.get("meta") or {},
        )
    except (TypeError, ValueError, IndexError) as exc:
        raise FormatError(str(exc), source=source) from None
    if data["n"] != instance.n:  # an int, checked above
        raise FormatError(
            f"field 'n' is {data['n']!r} but costs has {instance.n} nodes", source=source
        )
    return instance
