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
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"invalid JSON: {exc.msg}", source=source, line=exc.lineno) from None
    if not isinstance(data, dict):
        raise FormatError("the top level must be a JSON object", source=source)
    if data.get("format") != FORMAT:
        raise FormatError(
            f"field 'format' must be {FORMAT!r}, got {data.get('format')!r}", source=source
        )
    if data.get("version") != VERSION:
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


def instance_from_dict(data: dict[str, Any], source: str = "<string>") -> Instance:
    """Build the instance of a parsed figop-instance dictionary.

    Raises
    ------
    FormatError
        If a field's value is invalid (the message names the field and the value).
    """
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
    if data["n"] != instance.n:
        raise FormatError(
            f"field 'n' is {data['n']!r} but costs has {instance.n} nodes", source=source
        )
    return instance
