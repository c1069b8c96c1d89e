"""Instance sets: manifest with checksums, deterministic bytes, the published random-v1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import ROOT

from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.instance_set import MANIFEST, read_instance_set, write_instance_set

PUBLISHED = ROOT / "instances" / "random-v1"


def test_write_then_read(tmp_path: Path) -> None:
    """A written set reads back to equal instances, with manifest entries that describe them."""
    items = [(f"i{k}", random_euclidean(5 + k, seed=k)) for k in range(3)]
    manifest = write_instance_set(items, tmp_path / "set", name="t", description="d")
    back = read_instance_set(manifest)
    assert [inst for _, inst in back] == [inst for _, inst in items]
    assert [e["n"] for e, _ in back] == [5, 6, 7]


def test_manifest_matches_its_schema(tmp_path: Path) -> None:
    """The manifest the package writes validates against the shipped schema."""
    import jsonschema

    from figop_opt.io import schema

    manifest = write_instance_set([("a", random_euclidean(4, seed=0))], tmp_path, name="t")
    jsonschema.validate(json.loads(manifest.read_text()), schema("instance-set"))
    jsonschema.validate(json.loads((PUBLISHED / MANIFEST).read_text()), schema("instance-set"))


def test_same_arguments_same_bytes(tmp_path: Path) -> None:
    """Two runs of figop random-set with the same arguments write identical files."""
    for d in ("a", "b"):
        assert (
            main(
                ["random-set", str(tmp_path / d), "--nodes", "6,8", "--seeds", "0,1", "--name", "x"]
            )
            == 0
        )
    for f in (tmp_path / "a").iterdir():
        assert f.read_bytes() == (tmp_path / "b" / f.name).read_bytes()


def test_checksum_mismatch_is_detected(tmp_path: Path) -> None:
    """A file changed after publication fails the manifest's SHA-256 check."""
    manifest = write_instance_set([("a", random_euclidean(4, seed=0))], tmp_path, name="t")
    (tmp_path / "a.json").write_text((tmp_path / "a.json").read_text().replace("150.0", "151.0"))
    with pytest.raises(ValueError, match="SHA-256"):
        read_instance_set(manifest)


@pytest.mark.parametrize("stem", ["", "../x", "a/b", ".hidden"])
def test_bad_names(tmp_path: Path, stem: str) -> None:
    """Instance names must be plain file names."""
    with pytest.raises(ValueError, match="plain file name"):
        write_instance_set([(stem, random_euclidean(3, seed=0))], tmp_path, name="t")


def test_duplicate_names(tmp_path: Path) -> None:
    """Two instances with one name are refused."""
    inst = random_euclidean(3, seed=0)
    with pytest.raises(ValueError, match="appears twice"):
        write_instance_set([("a", inst), ("a", inst)], tmp_path, name="t")


def test_published_random_v1_is_intact_and_reproducible(tmp_path: Path) -> None:
    """instances/random-v1 passes its checksums and is exactly what its command makes."""
    entries = read_instance_set(PUBLISHED / MANIFEST)
    assert len(entries) == 66
    data = json.loads((PUBLISHED / MANIFEST).read_text())
    assert data["name"] == "random-v1"
    args = [
        "random-set",
        str(tmp_path / "random-v1"),
        "--nodes",
        "10,12,14,16,18,20,22,24,26,28,30",
        "--budgets",
        "150,250",
        "--seeds",
        "0,1,2",
    ]
    assert main(args) == 0
    for f in PUBLISHED.iterdir():
        if f.suffix == ".json" and f.name != "solutions.json":  # the certificates aside
            assert f.read_bytes() == (tmp_path / "random-v1" / f.name).read_bytes(), f.name


def test_load_opens_a_published_set_by_name() -> None:
    from figop_opt.instance_set import load

    assert len(load("random-v1")) == 66
    assert len(load(PUBLISHED)) == 66
    with pytest.raises(
        FileNotFoundError, match=r"no instance set 'nothing'; published: .*random-v1"
    ):
        load("nothing")
