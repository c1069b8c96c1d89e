"""Published instance sets: a folder of figop-instance JSON files and a manifest.

The manifest (``manifest.json``) lists each file with its size, budget, end mode,
frontloading function, provenance and SHA-256, so that a set can be checked after it has
been copied.  It holds no timestamps: the same arguments give the same bytes.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from figop_opt import __version__
from figop_opt.instance import Instance
from figop_opt.io import (
    FormatError,
    atomic_write_text,
    dumps_instance,
    kept_mode,
    read_instance,
)
from figop_opt.io.reading import confined, load_json_file, read_bytes

__all__ = [
    "MANIFEST",
    "SHIPPED",
    "SOLUTIONS",
    "check_set_texts",
    "is_manifest",
    "load",
    "read_entry",
    "read_instance_set",
    "read_manifest",
    "write_instance_set",
]

MANIFEST = "manifest.json"
#: A set's certificate file, beside its manifest: per instance file the best path, its
#: objective, the best bound, the gap, whether it is proved, the solver and its version.
SOLUTIONS = "solutions.json"


def _shipped() -> Path:
    inside = Path(__file__).resolve().parent / "instances"  # an installed wheel's data
    return inside if inside.is_dir() else Path(__file__).resolve().parent.parent / "instances"


#: Where the project's published sets (and their sources) are: ``figop_opt/instances``
#: in an installed package, ``instances/`` beside ``figop_opt/`` in a clone or an
#: editable install of one.
SHIPPED = _shipped()
_FORMAT = "figop-instance-set"


def is_manifest(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a set: a folder holding a manifest, or a JSON file whose
    ``format`` is a manifest's.  A file that cannot be read as JSON is not one (its
    reader then says why)."""
    p = Path(path)
    if p.is_dir():
        return (p / MANIFEST).is_file()
    if p.suffix.lower() != ".json" or not p.is_file():
        return False
    try:
        data = load_json_file(p)
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and data.get("format") == _FORMAT


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _check_stems(stems: Sequence[str]) -> None:
    """Refuse a stem that is not a plain file name, or one that appears twice."""
    seen: set[str] = set()
    for stem in stems:
        if not stem or Path(stem).name != stem or stem.startswith("."):
            raise ValueError(f"instance name must be a plain file name, got {stem!r}")
        if stem in seen:
            raise ValueError(f"instance name {stem!r} appears twice")
        seen.add(stem)


def _write_entry(folder: Path, stem: str, inst: Instance) -> dict[str, Any]:
    """Write one instance into ``folder``; its manifest entry."""
    text = dumps_instance(inst)
    file = f"{stem}.json"
    atomic_write_text(folder / file, text)
    return {
        "file": file,
        "n": inst.n,
        "budget": inst.budget,
        "end_mode": inst.end_mode,
        "frontload": inst.frontload.to_dict(),
        "meta": dict(inst.meta),
        "sha256": _sha256(text.encode("utf-8")),
    }


def check_set_texts(name: str, description: str = "") -> None:
    """Check a set's name and description as a manifest records them.

    Raises
    ------
    TypeError
        If either is not a string.
    ValueError
        If the name is empty (or blank), or either holds a control character other
        than a tab or a newline.
    """
    for field, text in (("name", name), ("description", description)):
        if not isinstance(text, str):
            raise TypeError(f"{field} must be a string, got {type(text).__name__}")
        if any((ord(c) < 32 and c not in "\n\t") or ord(c) == 127 for c in text):
            raise ValueError(f"{field} must not hold control characters, got {text!r}")
    if not name.strip():
        raise ValueError(f"name must not be empty, got {name!r}")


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
        If two instances share a stem, a stem is not a plain file name, or the name is
        empty or either text holds a control character.
    TypeError
        If the name or the description is not a string.
    """
    check_set_texts(name, description)
    # Normalised first: with a name such as "set/.." the folder's lexical parent would
    # be inside it, and the new set's temporary sibling with it.
    out = Path(os.path.normpath(os.path.abspath(directory)))
    items = list(instances)
    _check_stems([stem for stem, _ in items])  # every name before anything is written
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    new = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".new", dir=out.parent))
    try:
        os.chmod(new, kept_mode(out, folder=True))
        entries = [_write_entry(new, stem, inst) for stem, inst in items]
        manifest = {
            "format": _FORMAT,
            "version": 1,
            "name": name,
            "description": description,
            "figop_opt_version": __version__,
            "instances": entries,
        }
        atomic_write_text(new / MANIFEST, json.dumps(manifest, indent=1) + "\n")
        _swap_in(new, out)
    except BaseException:
        shutil.rmtree(new, ignore_errors=True)
        raise
    return Path(directory) / MANIFEST


def _swap_in(new: Path, out: Path) -> None:
    """Put the set built in ``new`` in the place of ``out`` by renames, keeping the
    files of an old set there that it did not list (its certificates, say)."""
    if not out.exists():
        os.replace(new, out)
        return
    old_listed = {MANIFEST}
    with contextlib.suppress(OSError, ValueError):  # no readable old manifest: keep all
        old_listed |= {e["file"] for e, _ in read_manifest(out / MANIFEST)}
    for f in out.iterdir():
        if f.name in old_listed or (new / f.name).exists():
            continue
        if f.is_dir() and not f.is_symlink():
            shutil.copytree(f, new / f.name, symlinks=True)
        else:
            shutil.copy2(f, new / f.name, follow_symlinks=False)
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
    os.rmdir(old)
    os.replace(out, old)
    os.replace(new, out)
    shutil.rmtree(old, ignore_errors=True)


def read_manifest(manifest: str | os.PathLike[str]) -> list[tuple[dict[str, Any], Path]]:
    """The entries of a manifest, each with its file's path, checked against the schema.

    Every entry's ``file`` must be a relative path inside the manifest's folder (no
    absolute path, no ``..``, no symlink out), named once; ``sha256`` 64 hexadecimal
    digits; ``n`` an integer.

    Raises
    ------
    FormatError
        A ``ValueError`` naming the manifest and the field, for anything else.
    FileNotFoundError
        If the manifest is missing.
    """
    path = Path(manifest)
    source = os.fspath(path)
    data = load_json_file(path)
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        got = data.get("format") if isinstance(data, dict) else None
        raise FormatError(f"field 'format' must be {_FORMAT!r}, got {got!r}", source=source)
    if data.get("version") != 1 or isinstance(data.get("version"), bool):
        raise FormatError(f"field 'version' must be 1, got {data.get('version')!r}", source=source)
    entries = data.get("instances")
    if not isinstance(entries, list):
        raise FormatError("field 'instances' must be a list", source=source)
    out: list[tuple[dict[str, Any], Path]] = []
    seen: dict[object, int] = {}
    for i, entry in enumerate(entries):
        where = f"instances[{i}]"
        if not isinstance(entry, dict):
            raise FormatError(f"field {where!r} must be an object", source=source)
        file = confined(path.parent, entry.get("file"), field=f"{where}.file", source=source)
        # The same file under two names (``a.json``, ``./a.json``, a link) is listed twice.
        keys = _identities(file)
        for key in keys:
            if key in seen:
                raise FormatError(
                    f"field '{where}.file': {entry['file']!r} is listed twice "
                    f"(the file of instances[{seen[key]}])", source=source,
                )  # fmt: skip
        seen.update(dict.fromkeys(keys, i))
        digest = entry.get("sha256")
        if not (isinstance(digest, str) and len(digest) == 64
                and all(c in "0123456789abcdef" for c in digest)):  # fmt: skip
            raise FormatError(f"field '{where}.sha256' must be 64 hexadecimal digits",
                              source=source)  # fmt: skip
        if "n" in entry and type(entry["n"]) is not int:
            raise FormatError(f"field '{where}.n' must be an integer, got {entry['n']!r}",
                              source=source)  # fmt: skip
        out.append((entry, file))
    return out


def _identities(file: Path) -> list[object]:
    """What makes two manifest entries the same file: its resolved path and, when it
    exists, its device and inode (a hard link)."""
    keys: list[object] = [os.path.normcase(os.path.realpath(file))]
    try:
        st = file.stat()
    except OSError:
        return keys
    return [*keys, (st.st_dev, st.st_ino)]


def read_instance_set(manifest: str | os.PathLike[str]) -> list[tuple[dict[str, Any], Instance]]:
    """Read every instance a manifest lists (:func:`read_manifest`), checking each file's
    SHA-256 and that the fields the manifest repeats (n, budget, end mode) agree with
    the instance.

    Raises
    ------
    ValueError
        If the manifest is not a figop instance set, or a file's checksum or a repeated
        field differs (a FormatError naming the file).
    FileNotFoundError
        If a listed file is missing.
    """
    return [(entry, read_entry(entry, file)) for entry, file in read_manifest(manifest)]


def read_entry(entry: dict[str, Any], file: Path) -> Instance:
    """The instance of one manifest entry, its SHA-256 and repeated fields checked.

    Raises
    ------
    FormatError
        Naming the file, if its checksum or a field the manifest repeats (n, budget,
        end mode) differs.
    FileNotFoundError
        If the file is missing.
    """
    digest = _sha256(read_bytes(file))
    if digest != entry["sha256"]:
        raise FormatError(
            f"SHA-256 {digest} differs from the manifest's {entry['sha256']}",
            source=os.fspath(file),
        )
    inst = read_instance(file)
    for field, value in (("n", inst.n), ("budget", inst.budget), ("end_mode", inst.end_mode)):
        if field in entry and entry[field] != value:
            raise FormatError(
                f"the manifest's {field} {entry[field]!r} differs from the file's {value!r}",
                source=os.fspath(file),
            )
    return inst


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
