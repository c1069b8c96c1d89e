"""The mission study: resumable store (a killed study goes on, no row lost or
duplicated, a cut last line dropped), its figures, and a small study end to end
through the command line."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from figop_opt.cli import main
from figop_opt.world import study
from figop_opt.world.mission import run_mission
from figop_opt.world.planners import nearest_frontier
from figop_opt.world.study import Job, jobs_for, read_rows, run_study


def _jobs(seeds: list[int]) -> list[Job]:
    return jobs_for(["Greedy"], ["maze"], seeds, 16.0, regularization=False)


def test_a_killed_study_goes_on_where_it_stopped(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Run one mission, cut a second line half-way (a kill while writing), run the
    study again: the finished mission is not run again, the cut line is dropped, and
    every mission is in the store once."""
    calls: list[str] = []
    real = study.run_job

    def counting(job: Job) -> dict[str, object]:
        calls.append(job.key)
        return real(job)

    monkeypatch.setattr(study, "run_job", counting)
    first = run_study(tmp_path, _jobs([0]), workers=1, progress=False)
    assert [r["key"] for r in first] == [j.key for j in _jobs([0])]
    store = tmp_path / "missions.jsonl"
    with store.open("a", encoding="utf-8") as fh:
        fh.write('{"key": "table/maze/Greedy/1/16", "rate": 1')  # killed mid-line
    assert len(read_rows(store)) == 1
    calls.clear()
    rows = run_study(tmp_path, _jobs([0, 1]), workers=1, progress=False)
    assert calls == [_jobs([1])[0].key]
    keys = [r["key"] for r in rows]
    assert keys == [j.key for j in _jobs([0, 1])]
    lines = store.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 2 and all(json.loads(line)["key"] in keys for line in lines)
    # Run again: nothing to do, nothing added.
    calls.clear()
    again = run_study(tmp_path, _jobs([0, 1]), workers=1, progress=False)
    assert calls == [] and again == rows


def test_rows_measure_as_the_paper() -> None:
    """A row's rate is the footprint coverage over the time at 95 % (or the duration),
    its 30-min coverage the footprint at min(30 min, duration)."""
    from figop_opt.world import maze

    trace = run_mission(maze(0, size=(40.0, 40.0)), nearest_frontier, duration=60.0)
    row = study.summarize(trace)
    at = row["t95"] if row["t95"] is not None else 60.0
    assert row["rate"] == pytest.approx(60.0 * trace.footprint_at(at) / at)
    assert row["coverage_30"] == trace.footprint_at(60.0)
    assert row["free_coverage_30"] <= row["coverage_30"]
    assert 0 <= row["idle_share"] <= 1 and row["area_per_metre"] > 0
    assert row["reversals"] == trace.reversals()


def test_planners_are_compared_paired_by_seed() -> None:
    """paired() uses only the seeds both planners ran: the ratio of the means, the mean
    and standard error of the per-seed ratios, the seeds ahead; table.md shows it."""
    rates = {("FIG-OP", 0): 120.0, ("FIG-OP", 1): 90.0, ("FIG-OP", 2): 200.0}
    rates |= {("OP", 0): 100.0, ("OP", 1): 100.0, ("Greedy", 0): 100.0}
    rows = [{"planner": p, "seed": s, "rate": v} for (p, s), v in rates.items()]
    pr = study.paired(rows, "FIG-OP", "OP")
    assert pr is not None
    assert pr["seeds"] == 2 and pr["ahead"] == 1
    assert pr["of_means"] == pytest.approx(105.0 / 100.0 - 1.0)
    assert pr["mean"] == pytest.approx(0.05)  # (+20 % - 10 %) / 2
    assert pr["se"] == pytest.approx(0.15)  # stdev of (0.2, -0.1) over sqrt(2)
    assert study.paired(rows, "FIG-OP", "Greedy") is None  # one shared seed
    full = [
        {**r, "kind": "table", "world": "maze", "t95": None, "coverage_30": 1.0,
         "planning_mean": 0.0, "free_coverage_30": 1.0, "reversal_share": 0.0,
         "reached": 0, "vanished": 0, "merged": 0, "replanned": 0,
         "area_per_metre": 1.0, "idle_share": 0.0, "target_cost": 1.0}
        for r in rows
    ]  # fmt: skip
    table = study.table_markdown(full)
    assert "| FIG-OP against OP | 2 | +5.0 % | +5.0 % (15.0 %) | 1 of 2 |" in table
    assert "FIG-OP against Greedy" not in table


def test_planners_are_named_in_one_vocabulary() -> None:
    """The paper's names, the registry's as aliases, in any case; repeats dropped."""
    jobs = jobs_for(["gls", "nearest", "fig-lf", "FIG-OP"], ["maze"], [0], regularization=False)
    assert [j.planner for j in jobs] == ["FIG-OP", "Greedy", "FIG-LF"]


def test_bad_study_arguments_are_refused() -> None:
    """Unknown planners, worlds and worker counts raise ValueError naming them."""
    with pytest.raises(ValueError, match=r"planner must be one of .*got 'Best'"):
        jobs_for(["Best"])
    with pytest.raises(ValueError, match=r"world must be one of .*got 'mars'"):
        jobs_for(["Greedy"], ["mars"])
    with pytest.raises(ValueError, match="workers must be an int >= 1, got 0"):
        run_study("unused", [], workers=0)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"planners": []}, ValueError, "planners must name at least one planner"),
        ({"planners": [",", ""]}, ValueError, "planner must be one of"),
        ({"planners": "FIG-OP"}, TypeError, "planners must be a sequence"),
        ({"worlds": []}, ValueError, "worlds must name at least one world"),
        ({"worlds": "maze"}, TypeError, "worlds must be a sequence"),
        ({"seeds": []}, ValueError, "seeds must hold at least one seed"),
        ({"seeds": [-1]}, ValueError, "seeds must be >= 0, got -1"),
        ({"seeds": [1.5]}, TypeError, "seeds must be ints, got 1.5"),
        ({"seeds": [True]}, TypeError, "seeds must be ints"),
        ({"duration": 0.0}, ValueError, "duration must be a positive finite number, got 0.0"),
        ({"duration": float("nan")}, ValueError, "duration must be a positive finite"),
        ({"duration": 10**400}, ValueError, "duration must be a positive finite"),
        ({"duration": "30"}, TypeError, "duration must be a number"),
        ({"threads": 0}, ValueError, "threads must be >= 1, got 0"),
        ({"threads": 1.0}, TypeError, "threads must be an int"),
    ],
)
def test_the_api_refuses_empty_or_bad_study_lists_by_name(
    kwargs: dict[str, object], error: type[Exception], message: str
) -> None:
    """The command line refused ``--planners ,,,``; the API returned the
    regularization missions alone."""
    with pytest.raises(error, match=message):
        jobs_for(**kwargs)  # type: ignore[arg-type]


@pytest.mark.slow
def test_small_study_end_to_end_through_the_cli(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """figop study missions with two planners, one seed and short missions writes the
    store, the CSV, Table I and the pictures; bad arguments exit 2 with one line."""
    out = tmp_path / "st"
    argv = [
        "study", "missions", "--out", str(out), "--planners", "FIG-OP,Greedy",
        "--worlds", "maze", "--seeds", "0", "--duration", "20", "--workers", "1",
    ]  # fmt: skip
    assert main(argv) == 0
    with (out / "missions.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    kinds = {(r["kind"], r["planner"]) for r in rows}
    assert ("table", "FIG-OP") in kinds and ("table", "Greedy") in kinds
    assert ("regularization", "EXP") in kinds
    table = (out / "table.md").read_text(encoding="utf-8")
    assert "| FIG-OP | 1 |" in table and "regularization" in table
    # 20 s missions: their own time in the labels, the paper's 30-minute figures not beside
    assert "coverage at 20 s" in table and "at 30 min" not in table
    assert "150.3 (7.4)" not in table and "standard deviation in parentheses" in table
    for name in ("coverage_maze.png", "box_coverage30.png", "box_heading.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "box_t95.png").exists()  # no mission reached 95 %: no empty plot
    capsys.readouterr()
    assert main(["study", "missions", "--out", str(out), "--planners", "Nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Nope" in err[0]
    with pytest.raises(SystemExit) as info:
        main(["study", "missions", "--seeds", "1,1"])
    assert info.value.code == 2
    assert "must not repeat a seed" in capsys.readouterr().err


def test_exact_group_records_proofs_and_gaps(tmp_path: Path) -> None:
    """With exact=True the study runs the exact planner (its episodes flagged proved or
    not) and records, for every episode of a FIG-OP mission, FIG-GLS's plan against the
    exact bound; the table reports both."""
    jobs = [j for j in jobs_for(["FIG-OP"], ["maze"], [0], 12.0, exact=True) if j.kind != "table"]
    jobs = [j for j in jobs if j.kind in ("exact", "gap")]
    rows = run_study(tmp_path, jobs, workers=1, progress=False)
    exact = [r for r in rows if r["kind"] == "exact" and r["planner"] == "Exact"]
    assert exact and exact[0]["proved_share"] is not None and exact[0]["proved_share"] > 0
    gaps = [g for r in rows if r["kind"] == "gap" for g in r["gaps"]]
    assert gaps and all(g["bound"] is None or g["bound"] >= g["objective"] - 1e-9 for g in gaps)
    assert 0 < len(gaps) <= next(r for r in rows if r["kind"] == "gap")["episodes"]
    table = study.table_markdown(rows)
    assert "exact planning in missions" in table and "against the exact bound" in table


@pytest.mark.slow
def test_a_study_on_a_dask_local_cluster_gives_the_pools_rows(tmp_path: Path) -> None:
    """The same missions on the process pool and on a Dask LocalCluster: the same rows
    but for wall times (Greedy's missions are seeded and nothing in them reads the
    clock)."""
    jobs = jobs_for(["Greedy"], ["subway"], [0, 1], 40.0, regularization=False)
    pool = run_study(tmp_path / "pool", jobs, workers=2, progress=False)
    dask = run_study(tmp_path / "dask", jobs, dask="local", progress=False)

    def same(row: dict[str, object]) -> dict[str, object]:
        timing = ("wall_time", "planning_mean", "planning_sd")
        return {k: v for k, v in row.items() if k not in timing}

    # Rows come back as the missions end, in any order: compare them by key.
    assert sorted(r["key"] for r in dask) == sorted(j.key for j in jobs)
    by_key = {r["key"]: same(r) for r in pool}
    assert all(same(r) == by_key[r["key"]] for r in dask)
    assert (tmp_path / "dask" / "missions.jsonl").stat().st_size > 0


def test_the_dense_roadmap_is_its_own_mission(tmp_path: Path) -> None:
    """A study on the dense roadmap keys its rows apart from the default's, records the
    roadmap in each row, and a bad roadmap is refused naming it."""
    jobs = jobs_for(["Greedy"], ["maze"], [0], 8.0, regularization=False, roadmap="dense")
    assert jobs[0].key.endswith("/dense")
    assert jobs_for(["Greedy"], ["maze"], [0], 8.0, regularization=False)[0].key == (
        "table/maze/Greedy/0/8"
    )
    rows = run_study(tmp_path, jobs, workers=1, progress=False)
    assert rows[0]["roadmap"] == "dense"
    with pytest.raises(ValueError, match="roadmap must be 'sparse' or 'dense', got 'grid'"):
        jobs_for(["Greedy"], roadmap="grid")


def test_the_study_command_takes_seed_ranges_and_refuses_empty_lists(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--seeds 0-2,5`` is seeds 0, 1, 2 and 5 (as the help's default ``0-4`` reads);
    a reversed or huge range, a repeat, and a ``--planners`` or ``--worlds`` that names
    nothing are one line, exit 2, with nothing written."""
    from figop_opt.cli.world import _seeds

    assert _seeds("0-2,5") == [0, 1, 2, 5] and _seeds("3") == [3]
    out = tmp_path / "st"
    broken = tmp_path / "broken.yaml"  # its image is missing
    broken.write_text("image: none.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n", "utf-8")
    for bad in (["--seeds", "5-1"], ["--seeds", "0-100000000000"], ["--seeds", "0-2,1"],
                ["--seeds", "-1"], ["--seeds", "3-"], ["--planners", ",,,"],
                ["--worlds", " , "], ["--worlds", str(broken)]):  # fmt: skip
        try:
            code = main(["study", "missions", "--duration", "1", "--out", str(out), *bad])
        except SystemExit as exc:  # argparse's own errors
            code = exc.code  # type: ignore[assignment]
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, (bad, err)
        named = "none.pgm" if bad[1] == str(broken) else bad[0]  # the file it lacks
        assert named in err[0], (bad, err)
        if bad[0] == "--seeds":
            assert repr(bad[1].split(",")[-1]) in err[0] or bad[1] in err[0], (bad, err)
        assert not out.exists()


def _write_map(folder: Path, wall_col: int) -> Path:
    """A 40 x 40 ROS map (PGM and YAML): walls on the border and one column."""
    cells = np.full((40, 40), 254, dtype=np.uint8)
    cells[[0, -1], :] = cells[:, [0, -1]] = 0
    cells[5:30, wall_col] = 0
    (folder / "room.pgm").write_bytes(b"P5\n40 40\n255\n" + cells.tobytes())
    yaml = folder / "room.yaml"
    yaml.write_text(
        "image: room.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
        encoding="utf-8",
    )
    return yaml


def test_a_map_files_missions_run_again_once_the_file_changed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A map file's missions are keyed by its content: resumed with the same file, the
    study runs nothing; after its image changed (the YAML as it was), it runs them
    again under new keys, where it used to take the old rows for the new map."""
    calls: list[str] = []
    real = study.run_job
    monkeypatch.setattr(study, "run_job", lambda job: calls.append(job.key) or real(job))
    yaml = _write_map(tmp_path, wall_col=20)
    first = jobs_for(["Greedy"], [str(yaml)], [0], 16.0, regularization=False)
    assert first[0].digest == study.world_digest(str(yaml)) and len(first[0].digest) == 16
    assert first[0].digest in first[0].key
    assert jobs_for(["Greedy"], ["maze"], [0], 16.0, regularization=False)[0].digest == ""
    out = tmp_path / "st"
    run_study(out, first, workers=1, progress=False)
    run_study(out, jobs_for(["Greedy"], [str(yaml)], [0], 16.0, regularization=False),
              workers=1, progress=False)  # fmt: skip
    assert calls == [first[0].key]
    _write_map(tmp_path, wall_col=25)
    again = jobs_for(["Greedy"], [str(yaml)], [0], 16.0, regularization=False)
    assert again[0].key != first[0].key
    rows = run_study(out, again, workers=1, progress=False)
    assert calls == [first[0].key, again[0].key]
    assert again[0].key in {r["key"] for r in rows}


def test_a_store_that_is_a_symlink_is_one_line_and_the_target_untouched(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``figop study missions --out F`` where ``F/missions.jsonl`` links to another file:
    exit 2 with one line naming the store (it was a traceback), the file unchanged."""
    target = tmp_path / "notes.txt"
    target.write_text("keep me\n", encoding="utf-8")
    out = tmp_path / "st"
    out.mkdir()
    (out / "missions.jsonl").symlink_to(target)
    argv = ["study", "missions", "--out", str(out), "--planners", "Greedy", "--worlds", "maze",
            "--seeds", "0", "--duration", "1", "--no-regularization", "--workers", "1"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missions.jsonl" in err[0] and "symlink" in err[0], err
    assert target.read_text(encoding="utf-8") == "keep me\n"


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("rate", "abc", "field 'rate' must be a finite number >= 0, got 'abc'"),
        ("t95", "x", "field 't95' must be a finite number"),
        ("episodes", -1, "field 'episodes' must be an integer >= 0"),
        ("seed", 3, "field 'seed' is 3, its key's is 0"),
        ("planner", "OP", "field 'planner' is 'OP', its key's is 'Greedy'"),
        ("curve", [[0, "a", 1]], "field 'curve' must be a list"),
        ("final_coverage", None, "field 'final_coverage' must be a finite number"),
    ],
)
def test_a_forged_or_damaged_row_is_refused_naming_it(
    field: str, value: object, fragment: str, tmp_path: Path
) -> None:
    """The stored rows of a study's missions are checked before they count (a string
    for a rate was a TypeError traceback in the report; a row under another planner's
    key was pooled with it): a ValueError naming the store, the row and the field."""
    jobs = _jobs([0])
    run_study(tmp_path, jobs, workers=1, progress=False)
    store = tmp_path / "missions.jsonl"
    row = json.loads(store.read_text(encoding="utf-8"))
    study.check_rows([row], jobs, store)  # as written: it holds
    store.write_text(json.dumps({**row, field: value}) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=re.escape(f"row {jobs[0].key!r}: {fragment}")):
        run_study(tmp_path, jobs, workers=1, progress=False)
