"""Certification: the gap arithmetic, the summary on a hand-made store, a sweep on a pool
and on a Dask LocalCluster giving the same certificates, reuse of proved instances, and
the command line's bad input."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from helpers import ROOT

from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.instance_set import write_instance_set
from figop_opt.orchestration.certify import ROWS, certified_gap, certify, open_set, summarize

SOLVERS = ["gls", "greedy"]


def _row(
    instance: str,
    solver: str,
    objective: float | None,
    bound: float | None,
    *,
    exact: bool = False,
    n: int = 10,
    runtime: float = 0.1,
) -> dict[str, object]:
    return {
        "key": f"{instance}|{solver}", "instance": instance, "sha256": instance, "n": n,
        "solver": solver, "exact": exact, "time_limit": None, "objective": objective,
        "bound": bound, "runtime": runtime,
    }  # fmt: skip


def test_gap_arithmetic() -> None:
    assert certified_gap(90.0, 100.0) == pytest.approx(0.1)
    assert certified_gap(100.0, 100.0) == 0.0
    assert certified_gap(0.0, 0.0) == 0.0
    assert certified_gap(None, 100.0) is None and certified_gap(90.0, None) is None
    assert certified_gap(90.0, math.inf) is None
    assert certified_gap(101.0, 100.0) == 0.0  # never negative (a wrong bound is logged)


def test_summary_on_a_hand_made_store() -> None:
    """Two instances: A proved (exact 100 = bound 100), B open (best 80, bound 100).
    The heuristic hits A's optimum and is 20 % off B's bound; greedy is 10 % and 40 %
    off; the best bound of an instance is the smallest any row holds."""
    rows = [
        _row("A", "exact", 100.0, 100.0, exact=True, n=8),
        _row("A", "gls", 100.0, None, n=8, runtime=0.2),
        _row("A", "greedy", 90.0, None, n=8, runtime=0.0),
        _row("B", "exact", 70.0, 120.0, exact=True, n=30),
        _row("B", "dssr", 75.0, 100.0, exact=True, n=30),
        _row("B", "gls", 80.0, None, n=30, runtime=0.4),
        _row("B", "greedy", 60.0, None, n=30, runtime=0.0),
    ]
    s = summarize(rows)
    assert s.instances["A"]["proved"] and not s.instances["B"]["proved"]
    assert s.instances["B"]["best_bound"] == 100.0 and s.instances["B"]["best_objective"] == 80.0
    table = {r["solver"]: r for r in s.table}
    assert set(table) == {"gls", "greedy"}
    g = table["gls"]
    assert (g["instances"], g["proved"], g["hits"]) == (2, 1, 1)
    assert g["mean_gap"] == pytest.approx(0.1) and g["worst_gap"] == pytest.approx(0.2)
    assert g["within_0.1"] == 0.5 and g["within_1"] == 0.5
    assert g["median_s"] == pytest.approx(0.3)
    q = table["greedy"]
    assert q["hits"] == 0 and q["mean_gap"] == pytest.approx(0.25)
    assert s.ratios["gls"] == [1.0, 1.0]
    assert s.ratios["greedy"] == pytest.approx([100 / 90, 80 / 60])
    # The gap to A's proved optimum apart from the gap against B's unproved bound.
    assert g["proved_mean_gap"] == 0.0 and g["proved_worst_gap"] == 0.0
    assert g["unproved"] == 1 and g["unproved_worst_gap"] == pytest.approx(0.2)
    assert q["proved_worst_gap"] == pytest.approx(0.1)
    assert q["unproved_mean_gap"] == pytest.approx(0.4)
    assert s.gaps["gls"] == [(8, 0.0, True), (30, pytest.approx(0.2), False)]
    assert "| gls | 2 | 1/1 | 0.000 | 0.000 | 1 | 20.000 | 20.000 |" in s.markdown()
    header = s.csv().splitlines()[0]
    assert header.startswith("solver,instances,proved,hits") and "unproved_worst_gap" in header


def test_runs_of_several_seeds_are_summarized_apart() -> None:
    """A store that holds two seeds of a solver (a sweep resumed with another --seed)
    gives a row a seed, never one pooled row of twice the instances."""
    rows = [
        _row("A", "exact", 100.0, 100.0, exact=True),
        {**_row("A", "gls", 100.0, None), "seed": 0},
        {**_row("A", "gls", 90.0, None), "seed": 1},
    ]
    table = {r["solver"]: r for r in summarize(rows).table}
    assert set(table) == {"gls (seed 0)", "gls (seed 1)"}
    assert table["gls (seed 0)"]["hits"] == 1 and table["gls (seed 1)"]["hits"] == 0
    assert {r["solver"] for r in summarize(rows[:2]).table} == {"gls"}


def _small_set(tmp_path: Path) -> Path:
    insts = [(f"i{k}", random_euclidean(7 + k, seed=k, budget=120.0)) for k in range(4)]
    return write_instance_set(insts, tmp_path / "set", name="small").parent


def _certificates(out: Path) -> dict[str, tuple[float | None, str]]:
    """Each run's objective and solution status.  (An exact bound is only pinned down to
    the certification tolerance: the portfolio's first path comes from a beam search
    that its clock may cut, and the label search's bound then sits elsewhere within
    the tolerance; compared apart below.)"""
    rows = [json.loads(line) for line in (out / ROWS).read_text().splitlines()]
    return {r["key"]: (r["objective"], r["solution"]) for r in rows}


def _bounds_agree(a: Path, b: Path) -> bool:
    def bounds(out: Path) -> dict[str, float]:
        rows = [json.loads(line) for line in (out / ROWS).read_text().splitlines()]
        return {r["key"]: r["bound"] for r in rows if r["bound"] is not None}

    x, y = bounds(a), bounds(b)
    return x.keys() == y.keys() and all(abs(x[k] - y[k]) <= 1e-4 * abs(x[k]) for k in x)


@pytest.mark.slow
def test_pool_and_dask_give_the_same_certificates(tmp_path: Path) -> None:
    """One process, two processes and a Dask LocalCluster: the same rows (timing
    aside); and a second sweep reuses the proved instances."""
    pytest.importorskip("distributed")
    folder = _small_set(tmp_path)
    one = certify(folder, SOLVERS, out=tmp_path / "one", workers=1, progress=False,
                  exact_time_limit=30.0, report=False)  # fmt: skip
    two = certify(folder, SOLVERS, out=tmp_path / "two", workers=2, progress=False,
                  exact_time_limit=30.0, report=False)  # fmt: skip
    dask = certify(folder, SOLVERS, out=tmp_path / "dask", dask="local", progress=False,
                   exact_time_limit=30.0)  # fmt: skip
    assert all(i["proved"] for i in one.instances.values())
    for other in ("two", "dask"):
        assert _certificates(tmp_path / "one") == _certificates(tmp_path / other)
        assert _bounds_agree(tmp_path / "one", tmp_path / other)
    counts = [(r["solver"], r["instances"], r["proved"], r["hits"]) for r in one.table]
    for other in (two, dask):
        assert [
            (r["solver"], r["instances"], r["proved"], r["hits"]) for r in other.table
        ] == counts
    for name in ("summary.md", "summary.csv", "profile.png", "gap_vs_n.png"):
        assert (tmp_path / "dask" / name).stat().st_size > 0
    again = certify(folder, [*SOLVERS, "op"], out=tmp_path / "one", workers=1,
                    progress=False, exact_time_limit=60.0, report=False)  # fmt: skip
    rows = (tmp_path / "one" / ROWS).read_text().splitlines()
    assert sum('"solver": "exact"' in r for r in rows) == 4  # not solved again
    assert {r["solver"] for r in again.table} == {"gls", "greedy", "op"}


def test_open_set_reads_folders_manifests_files_and_globs(tmp_path: Path) -> None:
    folder = _small_set(tmp_path)
    assert [m.name for m in open_set(str(folder))] == [f"i{k}.json" for k in range(4)]
    assert len(open_set(str(folder / "manifest.json"))) == 4
    assert len(open_set(str(folder / "i*.json"))) == 4
    assert len(open_set([str(folder / "i0.json")])) == 1
    assert len(open_set(str(ROOT / "instances" / "random-v1"))) == 66


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(args)
    return code, capsys.readouterr().err


def test_cli_bad_input_is_one_line_exit_2_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _small_set(tmp_path)
    out = tmp_path / "out"
    code, err = _cli(["certify", str(tmp_path / "missing"), "--out", str(out)], capsys)
    assert code == 2 and "no such folder" in err and len(err.strip().splitlines()) == 1
    code, err = _cli(["certify", str(folder), "--solver", "magic", "--out", str(out)], capsys)
    assert code == 2 and "solver must be one of" in err
    code, err = _cli(["certify", str(folder), "--exact", "gls", "--out", str(out)], capsys)
    assert code == 2 and "exact must name an exact solver" in err
    broken = tmp_path / "broken"
    shutil.copytree(folder, broken)
    (broken / "i1.json").write_text((broken / "i1.json").read_text().replace("120", "121"))
    code, err = _cli(["certify", str(broken), "--out", str(out)], capsys)
    assert code == 2 and "SHA-256" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_certifies_a_glob(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = _small_set(tmp_path)
    args = ["certify", str(folder / "i[01].json"), "--solver", "gls,greedy", "--workers", "1"]
    code = main([*args, "--exact-time-limit", "30", "--out", str(tmp_path / "o")])
    printed = capsys.readouterr().out
    assert code == 0 and "| gls | 2 | 2/2 |" in printed


def test_an_exact_solver_certified_as_a_subject_has_its_line(tmp_path: Path) -> None:
    """``--solver dp`` (an exact solver as the subject) gets its line of the summary,
    beside the bound provider's rows, which still get none."""
    folder = _small_set(tmp_path)
    args = ["certify", str(folder / "i[01].json"), "--solver", "dp,greedy", "--workers", "1"]
    out = tmp_path / "o"
    code = main([*args, "--time-limit", "20", "--exact-time-limit", "30", "--out", str(out)])
    assert code == 0
    summary = (out / "summary.md").read_text()
    assert "| dp (20 s) | 2 | 2/2 | 0.000 |" in summary and "| greedy (20 s) | 2 |" in summary
    assert "| exact" not in summary
    rows = [
        _row("A", "exact", 100.0, 100.0, exact=True),
        {**_row("A", "dp", 100.0, 100.0, exact=True), "time_limit": 5.0},
    ]
    assert summarize(rows).table == []
    lines = summarize(rows, subjects={("dp", 5.0)}).table
    assert [r["solver"] for r in lines] == ["dp (5 s)"] and lines[0]["hits"] == 1


def test_a_glob_or_a_bare_folder_of_a_set_uses_its_certificates(tmp_path: Path) -> None:
    """Files of a published set named by a glob (or one by one) take the certificates
    of the set's solutions.json: no exact run, every instance proved.  A folder of
    instance files without a manifest is a set of its files."""
    folder = ROOT / "instances" / "tsiligirides-v1"
    spec = str(folder / "tsiligirides_problem_1_budget_[01][05].json")
    members = open_set(spec)
    assert len(members) >= 2
    summary = certify(spec, ["greedy"], out=tmp_path / "a", workers=1, progress=False)
    rows = [json.loads(line) for line in (tmp_path / "a" / ROWS).read_text().splitlines()]
    assert {r["solver"] for r in rows} == {"greedy"}  # no exact run
    assert len(summary.instances) == len(members)
    assert all(i["proved"] for i in summary.instances.values())
    assert {i["name"] for i in summary.instances.values()} == {m.name for m in members}
    bare = tmp_path / "bare"
    bare.mkdir()
    for m in members:
        shutil.copy(m.path, bare / Path(m.path).name)
    (bare / "notes.md").write_text("not an instance")
    assert [Path(m.path).name for m in open_set(bare)] == sorted(Path(m.path).name for m in members)
    with pytest.raises(FileNotFoundError, match=r"no manifest\.json and no instance files"):
        open_set(tmp_path / "a")  # rows.jsonl and pictures only


def test_a_sets_own_certificates_are_reused_and_checked(tmp_path: Path) -> None:
    """A set with solutions.json is not solved exactly again: its certificates give the
    bounds; a certificate recorded for another file is skipped; one whose path does not
    score its objective is refused; --recertify ignores the file."""
    shutil.copytree(ROOT / "instances" / "tsiligirides-v1", tmp_path / "set")
    folder = tmp_path / "set"
    manifest = json.loads((folder / "manifest.json").read_text())
    keep = manifest["instances"][:3]
    manifest["instances"] = keep
    (folder / "manifest.json").write_text(json.dumps(manifest))
    summary = certify(folder, ["greedy"], out=tmp_path / "a", workers=1, progress=False)
    rows = [json.loads(line) for line in (tmp_path / "a" / ROWS).read_text().splitlines()]
    assert {r["solver"] for r in rows} == {"greedy"}  # no exact run
    assert all(i["proved"] for i in summary.instances.values())
    assert len(summary.instances) == 3

    sols = json.loads((folder / "solutions.json").read_text())
    first = keep[0]["file"]
    sols[first]["sha256"] = "0" * 64  # for another file: skipped, solved exactly
    (folder / "solutions.json").write_text(json.dumps(sols))
    certify(folder, [], out=tmp_path / "b", workers=1, progress=False)
    rows = [json.loads(line) for line in (tmp_path / "b" / ROWS).read_text().splitlines()]
    assert [r["instance"] for r in rows] == [first]

    sols[first]["sha256"] = keep[0]["sha256"]
    sols[first]["objective"] += 1.0  # the path no longer scores it
    (folder / "solutions.json").write_text(json.dumps(sols))
    with pytest.raises(ValueError, match=r"scores .* not"):
        certify(folder, [], out=tmp_path / "c", workers=1, progress=False)
    sols[first]["objective"] -= 1.0
    sols[first]["proved"] = "false"  # a string is not a proof
    (folder / "solutions.json").write_text(json.dumps(sols))
    with pytest.raises(ValueError, match="proved must be true or false, got 'false'"):
        certify(folder, [], out=tmp_path / "e", workers=1, progress=False)
    sols[first]["proved"] = True
    sols[first]["bound"] = sols[first]["objective"] * 1.1  # a proof with a 9 % gap
    (folder / "solutions.json").write_text(json.dumps(sols))
    with pytest.raises(ValueError, match="proved, with a bound of"):
        certify(folder, [], out=tmp_path / "f", workers=1, progress=False)
    certify(folder, [], out=tmp_path / "d", workers=1, progress=False, recertify=True)
    assert len((tmp_path / "d" / ROWS).read_text().splitlines()) == 3


def test_a_proof_below_a_found_path_is_refused(tmp_path: Path) -> None:
    """A certificate that holds on its own (its path scores its objective, its bound is
    that objective) but proves less than another run's feasible path is a false proof:
    the summary stops, naming both rows, instead of crediting the run with a hit."""
    folder = _small_set(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    sols = {
        e["file"]: {"sha256": e["sha256"], "objective": 0.0, "path": [0], "bound": 0.0,
                    "proved": True, "solver": "forged", "time_limit": 1.0, "runtime": 1.0}
        for e in manifest["instances"]
    }  # fmt: skip
    (folder / "solutions.json").write_text(json.dumps(sols))
    with pytest.raises(ValueError, match=r"the bound 0\.0 of row .*certificate.* is below"):
        certify(folder, ["greedy"], out=tmp_path / "o", workers=1, progress=False)
    rows = [_row("a", "greedy", 5.0, None), _row("a", "exact", 4.0, 4.0, exact=True)]
    with pytest.raises(ValueError, match=r"a: the bound 4\.0 of row 'a\|exact' is below 5\.0"):
        summarize(rows)
    rows[1]["bound"] = 5.0 * (1 - 1e-9)  # round-off of a true proof: holds
    assert summarize(rows).instances["a"]["proved"]


def test_a_forged_store_row_is_refused_when_read_back(tmp_path: Path) -> None:
    """A stored row whose path does not score its objective, whose bound is below its
    objective, that calls a gap of 10 % optimal, that has a field of the wrong kind or
    whose fields are not its key's stops the resumed sweep, named."""
    folder = _small_set(tmp_path)
    out = tmp_path / "o"
    certify(folder, ["greedy"], out=out, workers=1, progress=False, exact_time_limit=30)
    lines = (out / ROWS).read_text().splitlines()
    rows = [json.loads(line) for line in lines]
    k = next(i for i, r in enumerate(rows) if r["exact"] and r["objective"])
    forged = [
        ({"objective": rows[k]["objective"] + 1.0}, "scores"),
        ({"bound": rows[k]["objective"] * 0.5}, "below its objective"),
        ({"bound": rows[k]["objective"] * 1.1, "solution": "optimal"}, "'optimal' with a gap"),
        # Fields of the wrong kind (they were TypeErrors of the summary, or taken) and
        # a row under another run's key (pooled with it):
        ({"runtime": "abc"}, "field 'runtime' must be a finite number >= 0, got 'abc'"),
        ({"runtime": -1}, "field 'runtime' must be a finite number >= 0"),
        ({"time_limit": "5"}, "field 'time_limit' must be a finite number"),
        ({"seed": True}, "field 'seed' must be an integer >= 0"),
        ({"status": "bogus"}, "field 'status' must be one of optimal, "),
        ({"solution": "proved"}, "field 'solution' must be one of none, feasible, optimal"),
        ({"exact": "yes"}, "field 'exact' must be true or false"),
        ({"objective": "1"}, "field 'objective' must be a finite number, got '1'"),
        ({"solver": "gls"}, r"its fields say '.*\|gls\|.*', not its key"),
        ({"seed": 3}, "not its key"),
    ]
    for change, match in forged:
        bad = [*lines[:k], json.dumps({**rows[k], **change}), *lines[k + 1 :]]
        (out / ROWS).write_text("\n".join(bad) + "\n")
        with pytest.raises(ValueError, match=match):
            certify(folder, ["greedy"], out=out, workers=1, progress=False)
    (out / ROWS).write_text("\n".join(lines) + "\n")
    certify(folder, ["greedy"], out=out, workers=1, progress=False)  # the true rows hold
