"""Hostile input: the catalogue of tests/data/hostile (one entry per kind) refused by the
readers and by the command line with one line naming the file, no traceback, no read
outside a folder; FIFOs and oversized files refused before reading; outputs that would
destroy an input, or are of the wrong format, refused before any work; writes keep the
target's mode; an interrupted set rewrite leaves the old set whole."""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
from helpers import DATA

from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.instance_set import read_instance_set, write_instance_set
from figop_opt.io import FormatError, read_instance, read_oplib_solution, write_instance
from figop_opt.world import load_map

HOSTILE = DATA / "hostile"
INSTANCES = sorted(p for p in HOSTILE.glob("*.json") if p.name != "outside.json")
MANIFESTS = sorted(p for p in HOSTILE.glob("manifest_*") if p.is_dir())
MAPS = sorted(p / "map.yaml" for p in HOSTILE.glob("map_*"))
TEXTS = sorted([*HOSTILE.glob("kuleuven_*.txt"), *HOSTILE.glob("oplib_*.oplib")])
GRIDS = sorted(HOSTILE.glob("movingai_*.map"))


def one_line_exit_2(args: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("figop: error:"), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("path", INSTANCES, ids=lambda p: p.name)
def test_every_bad_instance_is_refused_naming_its_file(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(FormatError) as exc:
        read_instance(path)
    assert path.name in str(exc.value)
    assert path.name in one_line_exit_2(["validate", str(path)], capsys)


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: p.name)
def test_text_formats_take_only_plain_decimal_numbers(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``1_0``, ``nan`` and other scripts' digits (all of which Python's float and int
    take) are refused, naming the file, the line and the field."""
    with pytest.raises(FormatError, match=r"line \d+: \w+ must be an? (number|integer)"):
        read_instance(path)
    assert path.name in one_line_exit_2(["validate", str(path)], capsys)


def test_oplib_solution_counts_are_integers() -> None:
    with pytest.raises(FormatError, match=r"line 5: ROUTE_NODES must be an integer, got '3\.9'"):
        read_oplib_solution(HOSTILE / "oplib_route_nodes_float.sol")


@pytest.mark.parametrize("path", GRIDS, ids=lambda p: p.name)
def test_moving_ai_grids_match_their_header(path: Path) -> None:
    """A row beyond the header's height, or a size like ``1_0``, is refused."""
    with pytest.raises(FormatError, match=r"line \d+: (a grid row beyond|expected an integer)"):
        load_map(path)


def test_the_schema_types_are_named() -> None:
    """A number as a string, a bool, n as a float and a nested object name the field."""
    cases = {
        "number_as_string.json": "field 'budget' must be a number, got '150'",
        "bool_as_number.json": "field 'root' must be an integer, got True",
        "n_as_float.json": "field 'n' must be an integer, got 4.0",
        "complex_like_cost.json": "field 'costs[0][1]' must be a number",
        "deep_nesting.json": "nested too deeply",
        "huge_integer.json": "digits is too large",
        "huge_float.json": "too large",
        "nan_budget.json": "NaN is not a JSON number",
    }
    for name, fragment in cases.items():
        with pytest.raises(FormatError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
            read_instance(HOSTILE / name)


@pytest.mark.parametrize("folder", MANIFESTS, ids=lambda p: p.name)
def test_every_bad_manifest_is_refused(
    folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """read_instance_set and figop certify refuse it; certify writes nothing."""
    with pytest.raises(ValueError):
        read_instance_set(folder / "manifest.json")
    out = tmp_path / "out"
    one_line_exit_2(
        ["certify", str(folder), "--solver", "greedy", "--exact", "none", "--out", str(out)],
        capsys,
    )
    assert not out.exists()


def test_manifest_entries_stay_in_their_folder(tmp_path: Path) -> None:
    """An escaping or absolute entry is refused before the file is opened, and the
    message never quotes the file it points at."""
    with pytest.raises(FormatError, match="relative path inside the folder") as exc:
        read_instance_set(HOSTILE / "manifest_escape" / "manifest.json")
    assert '"costs"' not in str(exc.value)
    data = json.loads((HOSTILE / "manifest_escape" / "manifest.json").read_text())
    data["instances"][0]["file"] = str((HOSTILE / "outside.json").resolve())
    (tmp_path / "manifest.json").write_text(json.dumps(data))
    with pytest.raises(FormatError, match="relative path inside the folder"):
        read_instance_set(tmp_path / "manifest.json")
    (tmp_path / "link.json").symlink_to(HOSTILE / "outside.json")
    data["instances"][0]["file"] = "link.json"
    (tmp_path / "manifest.json").write_text(json.dumps(data))
    with pytest.raises(FormatError, match="leads outside the folder"):
        read_instance_set(tmp_path / "manifest.json")


@pytest.mark.parametrize("path", MAPS, ids=lambda p: p.parent.name)
def test_map_images_stay_in_their_folder(path: Path) -> None:
    with pytest.raises(FormatError, match="field 'image'") as exc:
        load_map(path)
    assert "P5" not in str(exc.value)


def test_fifo_and_oversized_files_are_refused_before_reading(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    with pytest.raises(FormatError, match="not a regular file"):
        read_instance(fifo)  # would block forever if it were opened
    one_line_exit_2(["validate", str(fifo)], capsys)
    with pytest.raises(FormatError, match="not a regular file"):
        read_instance("/dev/zero")
    good = tmp_path / "good.json"
    write_instance(random_euclidean(4, seed=0), good)
    monkeypatch.setenv("FIGOP_MAX_FILE_BYTES", "100")
    with pytest.raises(FormatError, match="over the 100-byte cap"):
        read_instance(good)
    monkeypatch.setenv("FIGOP_MAX_FILE_BYTES", "lots")
    with pytest.raises(ValueError, match="FIGOP_MAX_FILE_BYTES must be a positive integer"):
        read_instance(good)


def test_outputs_that_would_destroy_or_mislabel_are_refused_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    inst = tmp_path / "inst.json"
    write_instance(random_euclidean(6, seed=1), inst)
    before = inst.read_bytes()
    assert "overwrite the input" in one_line_exit_2(
        ["solve", str(inst), "--solver", "greedy", "--output", str(inst)], capsys
    )
    assert inst.read_bytes() == before
    assert ".json" in one_line_exit_2(["random", "-n", "4", str(tmp_path / "out.txt")], capsys)
    assert not (tmp_path / "out.txt").exists()
    assert ".json" in one_line_exit_2(
        ["solve", str(inst), "--solver", "greedy", "--output", str(tmp_path / "r.csv")], capsys
    )
    msg = one_line_exit_2(
        ["random-set", str(tmp_path / "set"), "--nodes", "5", "--seeds", "1,1"], capsys
    )
    assert "--seeds: 1 is given twice" in msg and not (tmp_path / "set").exists()
    for solvers, says in (("gls,gls", "gls is given twice"), ("gls,,op", "an empty name")):
        msg = one_line_exit_2(["certify", str(inst), "--solver", solvers, "--out",
                               str(tmp_path / "c")], capsys)  # fmt: skip
        assert says in msg and not (tmp_path / "c").exists()
    msg = one_line_exit_2(["certify", str(inst), "--solver", "", "--exact", "none", "--out",
                           str(tmp_path / "c")], capsys)  # fmt: skip
    assert "nothing to run" in msg and not (tmp_path / "c").exists()
    for name in ("", "  ", "a\x01b"):
        msg = one_line_exit_2(
            ["random-set", str(tmp_path / "set"), "--nodes", "5", "--name", name], capsys
        )
        assert (
            msg.startswith("figop: error: --name: name must not")
            and not (tmp_path / "set").exists()
        )
    with pytest.raises(TypeError, match="name must be a string"):
        write_instance_set([], tmp_path / "set", name=3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="description must not hold control"):
        write_instance_set([], tmp_path / "set", name="s", description="\x1b[31m")
    assert not (tmp_path / "set").exists()


def test_no_picture_overwrites_the_image_a_map_yaml_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A ROS map's YAML may name a PNG: ``figop mission --picture``/``--coverage`` and
    ``figop show --out``/``--coverage`` on that PNG are refused before the mission, one
    line, and the image is the same bytes after."""
    from PIL import Image

    cells = np.full((40, 40), 254, dtype=np.uint8)
    cells[[0, -1], :] = cells[:, [0, -1]] = 0
    image = tmp_path / "room.png"
    Image.fromarray(cells).save(image)
    yaml = tmp_path / "room.yaml"
    yaml.write_text("image: room.png\nresolution: 0.5\norigin: [0, 0, 0]\n", encoding="utf-8")
    before = image.read_bytes()
    trace = str(tmp_path / "t.json")
    common = ["--map", str(yaml), "--planner", "Greedy", "--duration", "5"]
    other = str(tmp_path / "w.png")
    for argv in (["mission", *common, "--out", trace, "--picture", str(image)],
                 ["mission", *common, "--out", trace, "--coverage", str(image)],
                 ["show", *common, "--out", str(image)],
                 ["show", *common, "--out", other, "--coverage", str(image)]):  # fmt: skip
        assert "overwrite the input" in one_line_exit_2(argv, capsys), argv
        assert image.read_bytes() == before
    assert not (tmp_path / "t.json").exists() and not (tmp_path / "w.png").exists()


@pytest.mark.parametrize("link", ["name", "symlink", "hardlink"])
def test_two_outputs_that_are_one_file_are_refused_first(
    link: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--out`` and ``--coverage`` (and ``mission``'s three outputs) are refused when
    they are one file under two names, through a symlink or a hard link, before any
    mission runs; neither file is touched."""
    first = tmp_path / "a.png"
    first.write_bytes(b"kept")
    second = tmp_path / "b.png"
    if link == "name":
        second = tmp_path / "." / "a.png"
    elif link == "symlink":
        second.symlink_to(first)
    else:
        os.link(first, second)
    msg = one_line_exit_2(
        ["show", "--out", str(first), "--coverage", str(second), "--duration", "5"], capsys
    )
    assert "--out" in msg and "--coverage" in msg and "one file" in msg
    msg = one_line_exit_2(
        ["mission", "--out", str(tmp_path / "m.json"), "--picture", str(second),
         "--coverage", str(first), "--duration", "5"], capsys,
    )  # fmt: skip
    assert "--picture" in msg and "--coverage" in msg
    assert first.read_bytes() == b"kept" and not (tmp_path / "m.json").exists()


def test_a_result_whose_path_does_not_score_its_objective_is_not_drawn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``plot --result`` evaluates the result's path on the instance: an edited objective,
    or a path infeasible there, is one line naming the result; the true result is drawn."""
    inst = tmp_path / "inst.json"
    write_instance(random_euclidean(8, seed=3), inst)
    res = tmp_path / "r.json"
    assert main(["solve", str(inst), "--solver", "greedy", "--output", str(res)]) == 0
    capsys.readouterr()
    data = json.loads(res.read_text())
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps({**data, "objective": data["objective"] * 2}))
    msg = one_line_exit_2(["plot", str(inst), "--result", str(edited), "--out",
                           str(tmp_path / "p.png")], capsys)  # fmt: skip
    assert "edited.json" in msg and "not its objective" in msg
    assert not (tmp_path / "p.png").exists()
    assert main(["plot", str(inst), "--result", str(res), "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").exists()


def test_writes_keep_the_targets_mode(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        new = tmp_path / "new.json"
        write_instance(random_euclidean(4, seed=0), new)
        assert stat.S_IMODE(new.stat().st_mode) == 0o644
        kept = tmp_path / "kept.json"
        write_instance(random_euclidean(4, seed=0), kept)
        kept.chmod(0o640)
        write_instance(random_euclidean(5, seed=0), kept)
        assert stat.S_IMODE(kept.stat().st_mode) == 0o640
        folder = write_instance_set([("a", random_euclidean(4, seed=0))], tmp_path / "s",
                                    name="s").parent  # fmt: skip
        assert stat.S_IMODE(folder.stat().st_mode) == 0o755
    finally:
        os.umask(old)


def test_an_interrupted_set_rewrite_leaves_the_old_set_whole(tmp_path: Path) -> None:
    folder = tmp_path / "set"
    write_instance_set([(f"i{k}", random_euclidean(5, seed=k)) for k in range(3)], folder,
                       name="s")  # fmt: skip
    (folder / "solutions.json").write_text("{}")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    def broken():  # type: ignore[no-untyped-def]
        yield "j0", random_euclidean(6, seed=9)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_instance_set(broken(), folder, name="s")
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert len(read_instance_set(folder / "manifest.json")) == 3
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    # A complete rewrite replaces the set and keeps the file it does not list.
    write_instance_set([("j0", random_euclidean(6, seed=9))], folder, name="s")
    assert sorted(p.name for p in folder.iterdir()) == ["j0.json", "manifest.json",
                                                         "solutions.json"]  # fmt: skip
    shutil.rmtree(folder)


def test_a_planner_or_world_given_twice_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "st"
    for option, names, says in (
        ("--planners", "gls,FIG-OP", "--planners: FIG-OP is given twice (gls, FIG-OP)"),
        ("--worlds", "maze,maze", "--worlds: maze is given twice"),
    ):  # fmt: skip
        msg = one_line_exit_2(["study", "missions", option, names, "--out", str(out)], capsys)
        assert says in msg and not out.exists()


def test_a_set_is_never_published_into_its_sources(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """figop publish refuses an --out in the sources the sets are made from, or one
    holding them, before it writes anything."""
    from figop_opt.world import sets

    sources = tmp_path / "instances" / "sources"
    (sources / "op").mkdir(parents=True)
    monkeypatch.setattr(sets, "SOURCES", sources)
    for out in (sources, sources / "op", tmp_path / "instances", tmp_path):
        msg = one_line_exit_2(["publish", "tsiligirides-v1", "--out", str(out)], capsys)
        assert "the sources the sets are made from" in msg, out
    assert [p.name for p in sources.rglob("*")] == ["op"]


def test_a_params_files_write_model_cannot_overwrite_an_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``write_model`` in a ``--params`` file is refused as ``--write-model`` is when it
    names the instance, the params file or the result file; nothing is changed."""
    from figop_opt.generate import random_euclidean
    from figop_opt.io import write_instance

    inst = tmp_path / "inst.lp"  # an instance file whose name a model file could take
    write_instance(random_euclidean(6, seed=1), inst)
    before = inst.read_bytes()
    params = tmp_path / "p.toml"
    for target in (inst, params):
        params.write_text(f'write_model = "{target}"\n')
        one_line_exit_2(["solve", str(inst), "--solver", "milp", "--params", str(params)], capsys)
        assert inst.read_bytes() == before


def test_a_set_folder_named_through_dot_dot(tmp_path: Path) -> None:
    """``figop random-set X/a/..`` writes the set into X (the folder the name means),
    keeps the files already there, and does not copy the folder into itself."""
    folder = tmp_path / "sb"
    (folder / "a").mkdir(parents=True)
    (folder / "note.txt").write_text("keep")
    assert main(["random-set", str(folder / "a" / ".."), "--nodes", "4", "--seeds", "0"]) == 0
    assert (folder / "manifest.json").is_file() and (folder / "note.txt").read_text() == "keep"
    assert sorted(p.name for p in folder.iterdir()) == [
        "a",
        "manifest.json",
        "note.txt",
        "rand-n004-b150-s0.json",
    ]


def test_control_characters_deep_meta_and_rows_without_fields(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A manifest entry with a NUL byte is one line and exit 2 (not a traceback); a meta
    nested deeper than a reader takes back, or referring to itself, makes no instance;
    a store row without its ``sha256`` stops certify with a line naming the field."""
    import figop_opt as fo
    from figop_opt.instance_set import write_instance_set
    from figop_opt.orchestration.certify import certify

    folder = tmp_path / "nul"
    folder.mkdir()
    entry = {"file": "a\u0000b.json", "n": 1, "budget": 1, "sha256": "0" * 64}
    manifest = {"format": "figop-instance-set", "version": 1, "name": "x", "instances": [entry]}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    one_line_exit_2(["validate", str(folder)], capsys)
    deep: dict[str, object] = {}
    cur = deep
    for _ in range(100):
        cur["x"] = {}
        cur = cur["x"]  # type: ignore[assignment]
    cyclic: dict[str, object] = {}
    cyclic["self"] = cyclic
    for meta in (deep, cyclic):
        with pytest.raises(ValueError, match="nested deeper than 64"):
            fo.Instance(costs=[[0]], rewards=[0], budget=1.0, meta=meta)
    set_dir = write_instance_set(
        [("i", random_euclidean(5, seed=0))], tmp_path / "s", name="s"
    ).parent
    out = tmp_path / "out"
    out.mkdir()
    (out / "rows.jsonl").write_text(json.dumps({"key": "k", "instance": "i.json"}) + "\n")
    with pytest.raises(ValueError, match="lacks the field 'sha256'"):
        certify(set_dir, ["greedy"], exact=None, out=out, workers=1, progress=False)


# -- round three: sizes, versions, seeds and the environment ---------------------------


def test_node_counts_past_the_cap_are_refused_before_allocating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A generator, a KU Leuven file and the command line refuse more nodes than
    ``MAX_NODES`` with the count and the cap, before the cost matrix exists."""
    from figop_opt._checks import MAX_NODES
    from figop_opt.generate import random_clustered

    for gen in (random_euclidean, random_clustered):
        with pytest.raises(ValueError, match=f"at most {MAX_NODES} nodes"):
            gen(MAX_NODES + 1)
    points = "\n".join(f"{i % 100} {i // 100} 1" for i in range(MAX_NODES + 1))
    big = tmp_path / "big.txt"
    big.write_text(f"100 1\n{points}\n")
    with pytest.raises(FormatError, match=f"{MAX_NODES + 1} nodes"):
        read_instance(big)
    with pytest.raises(SystemExit) as exit_:  # an option's value: argparse's own exit
        main(["random", str(tmp_path / "r.json"), "-n", "100000"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(err) == 1 and f"at most {MAX_NODES}" in err[0]
    assert not (tmp_path / "r.json").exists()


def test_a_boolean_version_is_not_version_1(tmp_path: Path) -> None:
    """``"version": true`` equals 1 in Python; the reader refuses it all the same."""
    path = tmp_path / "i.json"
    write_instance(random_euclidean(5, seed=1), path)
    data = json.loads(path.read_text())
    data["version"] = True
    path.write_text(json.dumps(data))
    with pytest.raises(FormatError, match="field 'version' must be 1, got True"):
        read_instance(path)


@pytest.mark.parametrize("value", ["lots", "0", "-1"])
def test_a_bad_file_size_cap_is_one_line(
    value: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "i.json"
    write_instance(random_euclidean(5, seed=1), path)
    monkeypatch.setenv("FIGOP_MAX_FILE_BYTES", value)
    assert "FIGOP_MAX_FILE_BYTES" in one_line_exit_2(["solve", str(path), "--solver", "greedy"],
                                                     capsys)  # fmt: skip


@pytest.mark.parametrize("solver", ["dp", "dssr", "cpsat", "milp", "bnc", "routing", "exact"])
@pytest.mark.parametrize(("seed", "error"), [(-1, ValueError), (1.5, TypeError), (True, TypeError)])
def test_every_exact_solver_names_a_bad_seed(solver: str, seed: object, error: type) -> None:
    """Before, the DP accepted any seed silently (it uses none) and CP-SAT took
    ``int(1.5)``."""
    from figop_opt.orchestration.solvers import get_solver

    with pytest.raises(error, match="seed"):
        get_solver(solver).solve(random_euclidean(6, seed=1), seed=seed, time_limit=5.0)


@pytest.mark.parametrize(
    "solver", ["dp", "dssr", "cpsat", "milp", "bnc", "routing", "exact", "gls"]
)
@pytest.mark.parametrize(
    ("initial", "error"),
    [("0 1", TypeError), (5, TypeError), ([0, 1.5], TypeError), ([0, 99], IndexError),
     ([0, -1], IndexError)],
)  # fmt: skip
def test_every_solver_names_a_bad_initial_path(solver: str, initial: object, error: type) -> None:
    """Before, the DP took any ``initial`` without a word, and the exact models took an
    index out of range as an infeasible hint."""
    from figop_opt.orchestration.solvers import get_solver

    with pytest.raises(error, match=r"initial"):
        get_solver(solver).solve(random_euclidean(6, seed=1), initial=initial, time_limit=5.0)


def test_an_infeasible_initial_path_is_a_hint_left_out(caplog: pytest.LogCaptureFixture) -> None:
    """A repeat is a path of node indices, only not a feasible one: the exact solver
    warns, leaves it out and still proves the optimum."""
    from figop_opt.models import dp

    with caplog.at_level("WARNING", logger="figop_opt"):
        res = dp.solve(random_euclidean(6, seed=1), initial=[0, 3, 3], time_limit=30.0)
    assert res.status == "optimal"
    assert "visited twice" in caplog.text


def test_a_yaml_alias_bomb_is_refused_before_it_is_built(tmp_path: Path) -> None:
    """Seven lines that expand to 9**7 strings: refused at the first alias, at once, and
    no message repeats the expansion."""
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdef", "bcdefg", strict=True):
        lines.append(f"{name}: &{name} [{', '.join([f'*{prev}'] * 9)}]")
    lines += ["image: map.pgm", "resolution: *g", "origin: [0, 0, 0]"]
    yaml_file = tmp_path / "map.yaml"
    yaml_file.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match="aliases") as exc:
        load_map(yaml_file)
    assert len(str(exc.value)) < 300


def test_a_lone_surrogate_in_json_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "i.json"
    write_instance(random_euclidean(4, seed=1), path)
    text = path.read_text().replace('"meta": {', '"meta": {"x": "\\ud800", ', 1)
    path.write_text(text)
    with pytest.raises(FormatError, match="lone surrogate"):
        read_instance(path)
    path.write_text(text.replace("\\ud800", "\\ud83d\\ude00"))  # a pair is a character
    assert read_instance(path).meta["x"] == "\U0001f600"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs are POSIX")
def test_a_params_file_that_is_a_fifo_is_refused_without_reading(tmp_path: Path) -> None:
    from figop_opt.models.milp import MILPParams

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    with pytest.raises(FormatError, match="not a regular file"):
        MILPParams.from_toml(fifo)


def test_a_file_under_two_names_is_listed_twice(tmp_path: Path) -> None:
    """A manifest naming one file twice through a symlink or a hard link is refused as
    a duplicate, naming the entry it repeats."""
    import os
    import shutil

    folder = tmp_path / "set"
    shutil.copytree(HOSTILE / "manifest_alias", folder)
    data = json.loads((folder / "manifest.json").read_text())
    for make in ((folder / "b.json").symlink_to, lambda target: os.link(target, folder / "b.json")):
        (folder / "b.json").unlink(missing_ok=True)
        make(folder / "a.json")
        data["instances"][1]["file"] = "b.json"
        (folder / "manifest.json").write_text(json.dumps(data))
        with pytest.raises(
            FormatError, match=r"'b\.json' is listed twice \(the file of instances\[0\]\)"
        ):
            read_instance_set(folder / "manifest.json")


@pytest.mark.parametrize(
    ("solver", "field"), [("bnc", "threads"), ("milp", "threads"), ("cpsat", "workers"),
                          ("gls", "threads"), ("gls", "chains")],
)  # fmt: skip
def test_thread_counts_past_the_cap_are_refused(
    solver: str, field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before, ``threads = 100000`` for the branch-and-cut aborted the process inside
    HiGHS, and ``FIGOP_THREADS=100000`` made the MILP end with status ``error``."""
    inst = tmp_path / "i.json"
    write_instance(random_euclidean(5, seed=1), inst)
    params = tmp_path / "p.toml"
    params.write_text(f"[{solver}]\n{field} = 100000\n")
    line = one_line_exit_2(["solve", str(inst), "--solver", solver, "--params", str(params)],
                           capsys)  # fmt: skip
    assert field in line and "1024" in line


def test_a_thread_cap_past_the_most_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    inst = tmp_path / "i.json"
    write_instance(random_euclidean(5, seed=1), inst)
    monkeypatch.setenv("FIGOP_THREADS", "100000")
    assert "FIGOP_THREADS" in one_line_exit_2(["solve", str(inst), "--solver", "milp"], capsys)


def test_generator_options_past_a_floats_range_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before, ``--asymmetry 1e308`` ended in a traceback from the instance's check."""
    out = tmp_path / "r.json"
    argv = ["random", str(out), "--nodes", "20", "--shape", "clustered", "--asymmetry", "1e308"]
    assert "asymmetry 1e+308" in one_line_exit_2(argv, capsys)
    assert not out.exists()


@pytest.mark.parametrize(
    ("shape", "kwargs"),
    [("uniform", {"side": 1e200}), ("clustered", {"side": 1e200}),
     ("clustered", {"tail": 1e-300}), ("clustered", {"asymmetry": 1e308})],
)  # fmt: skip
def test_generators_name_arguments_past_a_floats_range(shape: str, kwargs: dict) -> None:
    import warnings

    from figop_opt.generate import random_clustered

    make = random_euclidean if shape == "uniform" else random_clustered
    name = next(iter(kwargs))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way either
        with pytest.raises(ValueError, match=re.escape(f"{name} {kwargs[name]!r}")):
            make(20, **kwargs)  # type: ignore[operator]


def test_a_start_too_far_out_for_a_cell_index_is_outside_the_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before, ``--start 1e308,5`` ended in an OverflowError traceback."""
    argv = ["mission", "--out", str(tmp_path / "m.json"), "--start", "1e308,5", "--duration", "5"]
    assert "outside the map" in one_line_exit_2(argv, capsys)


@pytest.mark.parametrize(
    ("resolution", "origin", "fragment"),
    [("1.0e+300", "[0.0, 0.0, 0.0]", "resolution"), ("1.0e-300", "[0.0, 0.0, 0.0]", "resolution"),
     ("0.5", "[1.0e+308, 0.0, 0.0]", "origin")],
)  # fmt: skip
def test_map_scales_past_physical_sense_are_one_line(
    resolution: str, origin: str, fragment: str, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """Before, a resolution of 1e300 m ended in an OverflowError, 1e-300 m in a
    ZeroDivisionError, and an origin at 1e308 m put the start inside a wall."""
    rows = [b"\x00" * 8] + [b"\x00" + b"\xfe" * 6 + b"\x00"] * 6 + [b"\x00" * 8]
    (tmp_path / "m.pgm").write_bytes(b"P5\n8 8\n255\n" + b"".join(rows))
    (tmp_path / "m.yaml").write_text(
        f"image: m.pgm\nresolution: {resolution}\norigin: {origin}\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    argv = ["mission", "--map", str(tmp_path / "m.yaml"), "--out", str(tmp_path / "t.json"),
            "--duration", "5"]  # fmt: skip
    assert fragment in one_line_exit_2(argv, capsys)


@pytest.mark.parametrize("command", [["certify", "SET"], ["study", "missions", "--out", "OUT"]])
def test_a_pool_of_thousands_of_processes_is_refused(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before, ``--workers 100000`` started processes until the machine gave out."""
    folder = tmp_path / "set"
    write_instance_set([("a", random_euclidean(5, seed=1))], folder, name="set")
    argv = [str(folder) if a == "SET" else str(tmp_path / "o") if a == "OUT" else a
            for a in command]  # fmt: skip
    with pytest.raises(SystemExit) as exc:  # an option error: argparse's usage and one line
        main([*argv, "--workers", "100000"])
    assert exc.value.code == 2
    assert "--workers must be at most" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_study_of_missions_too_short_for_an_episode_reports(tmp_path: Path) -> None:
    """Before, the regularization table of missions without a heading change raised
    IndexError (the percentile of nothing)."""
    import io

    from figop_opt.world.study import _regularization

    out = io.StringIO()
    _regularization(out, [{"planner": "FIG-OP", "headings": [], "coverage_30": 1.0}], "30 min")
    assert "| - | - | - |" in out.getvalue()


def test_the_api_refuses_a_pool_past_the_most_workers(tmp_path: Path) -> None:
    from figop_opt.orchestration.certify import certify
    from figop_opt.threads import max_workers

    folder = tmp_path / "set"
    write_instance_set([("a", random_euclidean(5, seed=1))], folder, name="set")
    with pytest.raises(ValueError, match=f"workers must be at most {max_workers()}"):
        certify(folder, ["greedy"], out=tmp_path / "c", workers=max_workers() + 1)


def test_an_int_past_a_floats_range_is_a_short_value_error_in_the_api() -> None:
    """Python's ints have no size: one of 400 digits as a budget, a reward, a frontload
    parameter, a result's number, a root or an initial path's node is a ValueError (or
    an IndexError) naming the field in one short message, not an OverflowError."""
    from figop_opt import Result
    from figop_opt.frontload import Exponential, Logistic
    from figop_opt.heuristics import gls

    big = 10**400
    inst = random_euclidean(6, seed=0)
    rest = inst.costs[1:].tolist()
    saved = Result.build(
        inst, [0, 1], bound=None, status="converged", runtime=0.1, solver="s", solver_version="1"
    ).to_dict()
    cases: list[tuple[object, type[Exception], str]] = [
        (lambda: inst.replace(budget=big), ValueError, "budget"),
        (lambda: inst.replace(rewards=[0, big, 1, 1, 1, 1]), ValueError, "rewards"),
        (lambda: inst.replace(costs=[[0.0] * 5 + [big], *rest]), ValueError, "costs"),
        (lambda: inst.replace(root=big), IndexError, "root"),
        (lambda: Logistic(big, 50, 10), ValueError, "k1"),
        (lambda: Exponential(0.5, big), ValueError, "k"),
        (lambda: gls.solve(inst, initial=[big], max_iterations=5), IndexError, "initial"),
        *[
            (lambda k=k: Result.from_dict({**saved, k: big}), ValueError, k)
            for k in ("objective", "bound", "runtime")
        ],
    ]
    for make, error, field in cases:
        with pytest.raises(error, match=field) as info:
            make()  # type: ignore[operator]
        assert len(str(info.value)) < 200, str(info.value)


def test_parameters_that_would_exhaust_memory_are_refused_or_harmless() -> None:
    """A billion segments, copies or grid steps is refused naming the field before a
    model is built (each once took the machine's memory); a scale that puts the
    budget past 2**53 units is refused by the model that would overflow; a refill of
    a billion nodes is the refill of the whole path."""
    from figop_opt.heuristics import gls
    from figop_opt.models import cpsat, routing
    from figop_opt.models.cpsat import CPSATParams
    from figop_opt.models.dssr import DSSRParams
    from figop_opt.models.milp import MILPParams
    from figop_opt.models.routing import RoutingParams

    for cls, name in [
        (MILPParams, "segments"), (CPSATParams, "segments"), (RoutingParams, "copies"),
        (DSSRParams, "bound_steps"), (RoutingParams, "distance_weight"),
    ]:  # fmt: skip
        with pytest.raises(ValueError, match=rf"{cls.__name__}\.{name} must be an int in"):
            cls.from_dict({name: 10**9})
    inst = random_euclidean(6, seed=0)
    for module, cls_name in ((routing, "RoutingParams"), (cpsat, "CPSATParams")):
        with pytest.raises(ValueError, match=rf"{cls_name}\.scale must keep the budget below"):
            module.solve(inst, time_limit=5, params={"scale": 4.6e18})
    huge = gls.solve(inst, max_iterations=20, params={"refill_length": 10**9})
    whole = gls.solve(inst, max_iterations=20, params={"refill_length": inst.n})
    assert huge.path == whole.path and huge.stats["params"]["refill_length"] <= inst.n
