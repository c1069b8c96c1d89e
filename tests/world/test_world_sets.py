"""Published map-derived sets: a recipe makes the same bytes every time, with provenance
in every instance, and its certificates come from the exact portfolio."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from figop_opt.certify import open_set
from figop_opt.cli import main
from figop_opt.world.sets import RECIPES, SOLUTIONS, Recipe, build_set, write_certificates

TINY = Recipe("tiny-v1", "maze", (0,), every=3, per_mission=3, duration=60.0)


@pytest.mark.slow
def test_a_recipe_makes_the_same_bytes_twice(tmp_path: Path) -> None:
    a = build_set(TINY, tmp_path / "a").parent
    b = build_set(TINY, tmp_path / "b").parent
    files = sorted(p.name for p in a.iterdir())
    assert files == sorted(p.name for p in b.iterdir()) and len(files) == 4
    for name in files:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    manifest = json.loads((a / "manifest.json").read_text())
    assert manifest["name"] == "tiny-v1" and len(manifest["instances"]) == 3
    meta = manifest["instances"][0]["meta"]
    assert {"generator", "figop_opt_version", "seed", "mission_time", "episode"} <= set(meta)
    assert len(open_set(str(a))) == 3
    path = write_certificates(a, work=tmp_path / "work", exact_time_limit=30.0, workers=1)
    assert path.name == SOLUTIONS
    sols = json.loads(path.read_text())
    assert len(sols) == 3 and all(s["proved"] for s in sols.values())
    for s in sols.values():
        assert s["bound"] >= s["objective"] and s["gap"] <= 1e-4 and s["path"][0] == 0


def test_the_published_recipes_and_bad_names() -> None:
    assert {"maze-v1", "subway-v1", "mine-v1", "cave-v1"} <= set(RECIPES)
    with pytest.raises(ValueError, match="set must be one of"):
        build_set("nothing-v1", "x")
    with pytest.raises(ValueError, match="world must be one of"):
        Recipe("bad", "ocean", (0,))


def test_cli_refuses_an_unknown_set(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["publish", "nothing-v1"])
    assert exc.value.code == 2
