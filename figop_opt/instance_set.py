"""Published instance sets: a folder of figop-instance JSON files and a manifest.

The manifest (``manifest.json``) lists each file with its size, budget, end mode,
frontloading function, provenance and SHA-256, so that a set can be checked after it has
been copied.  It holds no timestamps: the same arguments give the same bytes.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from figop_opt import __version__
from figop_opt.instance import Instance
from figop_opt.io import atomic_write_text, dumps_instance, read_instance

__all__ = ["MANIFEST", "SHIPPED", "load", "read_instance_set", "write_instance_set"]

MANIFEST = "manifest.json"
#: Where the project's published sets are: ``instances/`` beside the package's source
#: (a clone, or an editable install of one).
SHIPPED = Path(__file__).resolve().parent.parent / "instances"
_FORMAT = "figop-instance-set"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_instance_set(
    instances: Iterable[tuple[str, Instance]],
    directory: str | os.PathLike[str],
    *,
    name: str,
    description: str = "",
) -> Path:
    """Write instances and their manifest into ``directory`` (created if missing).

    Parameters
    ----------
    instances
        ``(stem, instance)`` pairs; each is written to ``stem + ".json"``.
    directory
        The set's folder.
    name, description
        Recorded in the manifest.

    Returns
    -------
    Path
        The manifest's path.

    Raises
    ------
    ValueError
        If two instances share a stem, or a stem is not a plain file name.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    seen: set[str] = set()
    for stem, inst in instances:
        if not stem or Path(stem).name != stem or stem.startswith("."):
            raise ValueError(f"instance name must be a plain file name, got {stem!r}")
        if stem in seen:
            raise ValueError(f"instance name {stem!r} appears twice")
        seen.add(stem)
        text = dumps_instance(inst)
        file = f"{stem}.json"
        atomic_write_text(out / file, text)
        entries.append(
            {
                "file": file,
                "n": inst.n,
                "budget": inst.budget,
                "end_mode": inst.end_mode,
                "frontload": inst.frontload.to_dict(),
                "meta": dict(inst.meta),
                "sha256": _sha256(text.encode("utf-8")),
            }
        )
    manifest = {
        "format": _FORMAT,
        "version": 1,
        "name": name,
        "description": description,
        "figop_opt_version": __version__,
        "instances": entries,
    }
    path = out / MANIFEST
    atomic_write_text(path, json.dumps(manifest, indent=1) + "\n")
    return path


def read_instance_set(manifest: str | os.PathLike[str]) -> list[tuple[dict[str, Any], Instance]]:
    """Read every instance a manifest lists, checking each file's SHA-256.

    Raises
    ------
    ValueError
        If the manifest is not a figop instance set, or a file's checksum differs.
    FileNotFoundError
        If a listed file is missing.
    """
    path = Path(manifest)
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        raise ValueError(f"{path}: field 'format' must be {_FORMAT!r}")
    out: list[tuple[dict[str, Any], Instance]] = []
    for entry in data["instances"]:
        file = path.parent / entry["file"]
        digest = _sha256(file.read_bytes())
        if digest != entry["sha256"]:
            raise ValueError(
                f"{file}: SHA-256 {digest} differs from the manifest's {entry['sha256']}"
            )
        out.append((entry, read_instance(file)))
    return out


def load(name: str | os.PathLike[str]) -> list[tuple[dict[str, Any], Instance]]:
    """A published set by name (``"random-v1"``, ``"maze-v1"``, ...: a folder of
    :data:`SHIPPED`) or by its folder, read and checked as :func:`read_instance_set`
    does.

    Raises
    ------
    FileNotFoundError
        If there is no such set, naming the ones there are.
    """
    path = Path(name)
    if not (path / MANIFEST).is_file():
        path = SHIPPED / str(name)
    if not (path / MANIFEST).is_file():
        there = sorted(p.parent.name for p in SHIPPED.glob(f"*/{MANIFEST}"))
        raise FileNotFoundError(
            f"no instance set {str(name)!r}; published: {', '.join(there) or 'none here'}"
        )
    return read_instance_set(path / MANIFEST)
