"""Published sets: a recipe makes the same bytes every time, with provenance in every
instance; its certificates come from the exact portfolio, and every shipped certificate
holds when the evaluator checks it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import ROOT, TSILIGIRIDES_2

from figop_opt import evaluate
from figop_opt.cli import main
from figop_opt.instance_set import read_instance_set
from figop_opt.orchestration.certify import open_set
from figop_opt.result import TOLERANCE
from figop_opt.world.sets import (
    RECIPES,
    SOLUTIONS,
    ClassicRecipe,
    Recipe,
    build_set,
    write_certificates,
)

SHIPPED_SETS = sorted(p.parent for p in (ROOT / "instances").glob("*/manifest.json"))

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
    with pytest.raises(ValueError, match="world must be 'map' or one of"):
        Recipe("bad", "ocean", (0,))
    with pytest.raises(ValueError, match="maps must be given exactly when"):
        Recipe("bad", "map", (0,))
    with pytest.raises(ValueError, match="maps must be given exactly when"):
        Recipe("bad", "maze", (0,), maps=(("nav2_depot.yaml", None),))


def test_every_recipe_is_shipped_with_certificates() -> None:
    """Each recipe's set is in instances/, and every shipped set has a certificate for
    every instance."""
    shipped = {p.name for p in SHIPPED_SETS}
    assert set(RECIPES) <= shipped
    for name in shipped:
        entries = json.loads((ROOT / "instances" / name / "manifest.json").read_text())
        sols = json.loads((ROOT / "instances" / name / SOLUTIONS).read_text())
        assert sorted(sols) == sorted(e["file"] for e in entries["instances"]), name


@pytest.mark.parametrize("folder", SHIPPED_SETS, ids=lambda p: p.name)
def test_shipped_certificates_hold(folder: Path) -> None:
    """Every stored path is feasible and scores its stated objective under the
    evaluator; the bound is never below it; every instance with n <= 40 is proved optimal
    (gap <= 1e-4) and a stated gap is the formula's."""
    sols = json.loads((folder / SOLUTIONS).read_text())
    for entry, inst in read_instance_set(folder / "manifest.json"):
        s = sols[entry["file"]]
        ev = evaluate(inst, s["path"])
        assert ev.feasible, entry["file"]
        assert ev.objective == pytest.approx(s["objective"], rel=1e-9, abs=1e-9), entry["file"]
        assert s["bound"] >= s["objective"] - TOLERANCE * max(1.0, abs(s["objective"]))
        if inst.n <= 40:
            assert s["proved"] and s["gap"] <= 1e-4, entry["file"]
        if s["gap"] == 0.0:
            assert s["proved"], entry["file"]


@pytest.mark.parametrize("name", ["tsiligirides-v1", "chao-v1", "oplib-v1", "oplib-v2"])
def test_a_classic_set_is_rebuilt_byte_for_byte(name: str, tmp_path: Path) -> None:
    """A classic set made again from instances/sources/op equals the shipped files."""
    recipe = RECIPES[name]
    assert isinstance(recipe, ClassicRecipe)
    built = build_set(recipe, tmp_path / "t").parent
    shipped = ROOT / "instances" / name
    names = sorted(p.name for p in built.iterdir())
    assert names == sorted(
        p.name for p in shipped.iterdir() if p.name != SOLUTIONS and not p.name.startswith(".")
    )
    for file in names:
        assert (built / file).read_bytes() == (shipped / file).read_bytes(), file
    meta = json.loads((built / "manifest.json").read_text())["instances"][0]["meta"]
    assert meta["source"].startswith("op/") and len(meta["source_sha256"]) == 64


def test_oplib_v2_holds_every_oplib_tour_with_ea4op_beside_ours() -> None:
    """oplib-v2: the 135 generation 1-3 OPLib files of 48-400 nodes, each with EA4OP's
    score (re-evaluated from its solution file) in meta and in its certificate, never
    above the certificate's bound nor, where ours is proved, above our optimum."""
    entries = json.loads((ROOT / "instances" / "oplib-v2" / "manifest.json").read_text())
    sols = json.loads((ROOT / "instances" / "oplib-v2" / SOLUTIONS).read_text())
    assert len(entries["instances"]) == 135
    assert min(e["n"] for e in entries["instances"]) == 48
    assert max(e["n"] for e in entries["instances"]) == 400
    for e in entries["instances"]:
        s = sols[e["file"]]
        known = e["meta"]["best_known"]
        assert s["best_known"] == known and s["best_known_by"].endswith(".sol")
        assert known <= s["bound"] + TOLERANCE * max(1.0, known), e["file"]
        if s["proved"]:
            assert known <= s["objective"] + TOLERANCE * max(1.0, known), e["file"]


def test_a_best_known_route_that_does_not_fit_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A published solution is evaluated before its score is recorded: one over the
    budget is refused naming its file; a file without one records nothing."""
    from figop_opt.io import read_instance
    from figop_opt.world import sets

    src = ROOT / "instances" / "sources" / "op" / "OPLib" / "gen1" / "att48-gen1-50.oplib"
    (tmp_path / "op" / "X" / "gen1").mkdir(parents=True)
    (tmp_path / "op" / "X" / "ea4op" / "gen1").mkdir(parents=True)
    copy = tmp_path / "op" / "X" / "gen1" / src.name
    copy.write_bytes(src.read_bytes())
    monkeypatch.setattr(sets, "SOURCES", tmp_path)
    inst = read_instance(copy)
    assert sets._best_known(copy, inst, "ea4op") == {}
    every = "\n".join(str(v) for v in range(1, 49))
    (tmp_path / "op" / "X" / "ea4op" / "gen1" / "att48-gen1-50.sol").write_text(
        "NAME : att48\nTYPE : OP\nDIMENSION : 48\nCOST_LIMIT : 5314\nROUTE_NODES : 48\n"
        f"ROUTE_SCORE : 48\nROUTE_COST : 1\nNODE_SEQUENCE_SECTION\n{every}\n-1\nEOF\n"
    )
    with pytest.raises(ValueError, match=r"att48-gen1-50\.sol: not a feasible path"):
        sets._best_known(copy, inst, "ea4op")


def test_published_tsiligirides_2_optima() -> None:
    """The certificates of tsiligirides-v1 agree with set 2's published optima."""
    sols = json.loads((ROOT / "instances" / "tsiligirides-v1" / SOLUTIONS).read_text())
    for budget, optimum in TSILIGIRIDES_2.items():
        s = sols[f"tsiligirides_problem_2_budget_{budget}.json"]
        assert s["proved"] and s["objective"] == pytest.approx(optimum)


def test_cli_refuses_an_unknown_set(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["publish", "nothing-v1"])
    assert exc.value.code == 2


@pytest.mark.slow
@pytest.mark.parametrize("name", ["maze-v1", "maze-v2"])
def test_the_published_map_sets_are_made_again_byte_for_byte(name: str, tmp_path: Path) -> None:
    """The first instances of seed 0 of maze-v1 (the version-1 world: no terrain, the
    dense roadmap, iid noise, free turns) and of maze-v2 (the paper's world), made again
    from their recipes, equal the shipped files byte for byte."""
    recipe = RECIPES[name]
    assert isinstance(recipe, Recipe)
    short = Recipe(name, recipe.world, (0,), every=recipe.every, per_mission=2,
                   version=recipe.version)  # fmt: skip
    built = build_set(short, tmp_path / name).parent
    shipped = ROOT / "instances" / name
    files = sorted(p.name for p in built.glob("*.json") if p.name != "manifest.json")
    assert len(files) == 2
    for f in files:
        assert (built / f).read_bytes() == (shipped / f).read_bytes(), f


@pytest.mark.parametrize("name", ["maze-v1", "subway-v1", "maze-v2", "building-v2"])
def test_an_instances_map_is_made_again_from_its_provenance(name: str, tmp_path: Path) -> None:
    """map_of makes the true map of a published instance again (its digest the
    instance's), and figop plot draws it behind the nodes; an instance without that
    provenance has none."""
    from figop_opt.generate import random_euclidean
    from figop_opt.instance_set import load
    from figop_opt.io import write_instance
    from figop_opt.world.sets import map_of

    _, inst = load(name)[3]
    grid = map_of(inst)
    assert grid is not None and grid.digest() == inst.meta["map_digest"]
    assert map_of(random_euclidean(5, seed=0)) is None
    assert map_of(inst.replace(meta={**inst.meta, "map_digest": "0" * 64})) is None
    path = tmp_path / "i.json"
    write_instance(inst, path)
    assert main(["plot", str(path), "--path", "0", "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_publish_writes_only_inside_its_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``figop publish --certify`` keeps its certify store inside the folder asked for
    (``OUT/.certify``); nothing is written beside it."""
    from figop_opt.world import sets

    monkeypatch.setitem(sets.RECIPES, TINY.name, TINY)
    out = tmp_path / "pub"
    args = ["publish", TINY.name, "--out", str(out), "--certify", "--exact-time-limit", "30"]
    assert main([*args, "--workers", "1"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["pub"]
    assert (out / ".certify" / "rows.jsonl").is_file() and (out / SOLUTIONS).is_file()
    assert len(open_set(str(out))) == 3
