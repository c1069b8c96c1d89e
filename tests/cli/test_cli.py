"""The figop command line: every subcommand, and bad input met with one line and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from figop_opt import Result, evaluate
from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.io import read_instance, write_instance


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_random_then_solve_then_evaluate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """random writes an instance; solve prints a summary and writes the result JSON;
    evaluate scores a path."""
    inst_path, res_path = tmp_path / "i.json", tmp_path / "r.json"
    code, out, _ = run(
        ["random", "--nodes", "9", "--seed", "3", "--budget", "120", str(inst_path)], capsys
    )
    assert code == 0 and "wrote" in out
    inst = read_instance(inst_path)
    assert inst.n == 9 and inst.budget == 120 and inst.meta["seed"] == 3
    code, out, _ = run(
        ["solve", str(inst_path), "--solver", "dp", "--output", str(res_path)], capsys
    )
    assert code == 0
    for word in ("objective", "bound", "gap", "status", "runtime", "path"):
        assert word in out
    res = Result.from_json(res_path.read_text())
    assert res.is_optimal
    assert res.path is not None
    code, out, _ = run(["evaluate", str(inst_path), "--path", ",".join(map(str, res.path))], capsys)
    assert code == 0 and "feasible    yes" in out and f"objective   {res.objective:.6g}" in out


def test_solve_json_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints the result JSON."""
    p = tmp_path / "i.json"
    run(["random", "-n", "5", str(p)], capsys)
    code, out, _ = run(["solve", str(p), "--json"], capsys)
    assert code == 0 and json.loads(out)["format"] == "figop-result"


def test_random_end_modes_and_frontloads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--end and --frontload shape the instance."""
    p = tmp_path / "i.json"
    run(
        ["random", "-n", "6", "--end", "closed", "--frontload", "exponential:0.5,20", str(p)],
        capsys,
    )
    inst = read_instance(p)
    assert inst.end_mode == "closed" and inst.frontload.to_dict() == {
        "type": "exponential",
        "gamma": 0.5,
        "k": 20.0,
    }


def test_validate_and_convert(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """validate reports a valid file; convert turns a classic file into figop JSON."""
    src = tmp_path / "set.txt"
    src.write_text("10 1\n0 0 0\n3 4 0\n6 8 5\n")
    code, out, _ = run(["validate", str(src)], capsys)
    assert code == 0 and "valid, n=3" in out and "end=fixed" in out
    dst = tmp_path / "set.json"
    code, _, _ = run(["convert", str(src), str(dst)], capsys)
    assert code == 0 and read_instance(dst) == read_instance(src)


def test_evaluate_infeasible_path_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An infeasible path is reported with its reasons and exit status 1."""
    p = tmp_path / "i.json"
    run(["random", "-n", "5", str(p)], capsys)
    code, out, _ = run(["evaluate", str(p), "--path", "0,1,1"], capsys)
    assert code == 1 and "visited twice" in out


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["gls", "op", "exp", "greedy"])
def test_solve_with_a_heuristic(
    solver: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """figop solve --solver gls|op|exp|greedy prints a feasible, bound-less result."""
    inst_path = tmp_path / "i.json"
    run(["random", "--nodes", "15", "--seed", "2", str(inst_path)], capsys)
    code, out, _ = run(
        ["solve", str(inst_path), "--solver", solver, "--json", "--max-iterations", "5"], capsys
    )
    assert code == 0
    res = Result.from_json(out)
    assert res.solver == solver and res.bound is None and res.path is not None


def test_demo_runs_every_solver(capsys: pytest.CaptureFixture[str]) -> None:
    """demo prints a row per instance and solver; the DP proves each instance."""
    from figop_opt.cli import DEMO_CASES
    from figop_opt.orchestration.solvers import SOLVERS

    code, out, _ = run(["demo", "--time-limit", "1"], capsys)
    assert code == 0
    rows = [
        line.split()
        for line in out.splitlines()
        if line.split() and line.split()[0] in {c[0] for c in DEMO_CASES}
    ]
    assert len(rows) == len(DEMO_CASES) * len(SOLVERS)
    assert {r[1] for r in rows} == set(SOLVERS)
    assert all(r[5] == "optimal" for r in rows if r[1] == "dp")


BAD_ARGS = [
    (["solve", "missing.json"], "missing.json: no such file"),
    (["solve", "{bad}/i.json"], "no such file"),
    (["random", "--nodes", "0", "x.json"], "--nodes must be >= 1, got '0'"),
    (["random", "--nodes", "five", "x.json"], "--nodes must be an integer, got 'five'"),
    (["random", "--nodes", "4", "--budget", "-1", "x.json"], "--budget must be > 0, got '-1'"),
    (["random", "--nodes", "4", "--budget", "nan", "x.json"], "--budget must be finite, got 'nan'"),
    (
        ["random", "--nodes", "4", "--frontload", "logistic:1,50,0", "x.json"],
        "Logistic.k3 must be > 0",
    ),
    (["random", "--nodes", "4", "--frontload", "sigmoid", "x.json"], "--frontload must be"),
    (
        ["random", "--nodes", "1", "--end", "fixed", "x.json"],
        "--nodes must be >= 2 with --end fixed",
    ),
    (["random", "--nodes", "4", "--seed", "-2", "x.json"], "--seed must be >= 0, got '-2'"),
    (["random", "--nodes", "4", "nodir/x.json"], "directory 'nodir' does not exist"),
    (["solve", "{inst}", "--time-limit", "-3"], "--time-limit must be >= 0, got '-3'"),
    (["solve", "{inst}", "--max-iterations", "-1"], "--max-iterations must be >= 0, got '-1'"),
    (
        ["solve", "{inst}", "--solver", "dp", "--max-iterations", "3"],
        "--max-iterations applies to the heuristics, not to dp",
    ),
    (["solve", "{inst}", "--solver", "magic"], "invalid choice: 'magic'"),
    (["evaluate", "{inst}", "--path", "0,a"], "--path must be comma-separated node indices"),
    (["evaluate", "{inst}", "--path", "0,,3"], "--path must be comma-separated node indices"),
    (["evaluate", "{inst}", "--path", "0,1_0"], "--path must be comma-separated node indices"),
    (["solve", "{inst}", "--time-limit", "1_0"], "--time-limit must be a number, got '1_0'"),
    (["solve", "{inst}", "--time-limit", "nan"], "--time-limit must be finite, got 'nan'"),
    (["solve", "{inst}", "--seed", "\u0663"], "--seed must be an integer"),
    (["random", "-n", "4", "--frontload", "logistic:1,2", "x.json"], "takes 3 parameters"),
    (["random", "-n", "4", "--frontload", "exponential:0.5", "x.json"], "takes 2 parameters"),
    (["certify", "{inst}", "--threads", "0"], "--threads must be >= 1, got '0'"),
    (["validate", "{badfile}"], "line 3"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["random-set", "out", "--nodes", "5,x"], "--nodes must be an integer, got 'x'"),
    (["random-set", "out", "--nodes", "5", "--budgets", "0"], "--budgets must be > 0, got '0'"),
    (["random-set", "{inst}", "--nodes", "5"], "exists and is not a directory"),
]


@pytest.mark.parametrize(("args", "fragment"), BAD_ARGS)
def test_bad_input_one_line_exit_2(
    args: list[str],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Bad input: exactly one line on stderr naming the problem, exit status 2."""
    monkeypatch.chdir(tmp_path)
    inst = tmp_path / "inst.json"
    main(["random", "-n", "4", str(inst)])
    bad = tmp_path / "bad.txt"
    bad.write_text("15 1\n0 0 0\nabc 1 1\n")
    capsys.readouterr()
    args = [a.format(inst=inst, badfile=bad, bad=tmp_path / "nothere") for a in args]
    with pytest.raises(SystemExit) as info:
        code = main(args)
        raise SystemExit(code)
    _, err = capsys.readouterr()
    assert info.value.code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert fragment in lines[0]


def test_failed_solve_does_not_touch_existing_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A solve that fails on bad input leaves an existing --output file as it was."""
    out = tmp_path / "result.json"
    out.write_text("precious")
    code, _, _ = run(["solve", str(tmp_path / "missing.json"), "--output", str(out)], capsys)
    assert code == 2 and out.read_text() == "precious"


def test_convert_refuses_to_overwrite_its_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """convert IN IN is refused: the input is never clobbered."""
    p = tmp_path / "i.json"
    run(["random", "-n", "4", str(p)], capsys)
    before = p.read_bytes()
    code, _, err = run(["convert", str(p), str(p)], capsys)
    assert code == 2 and "overwrite the input" in err and p.read_bytes() == before


def test_console_script_has_no_traceback(tmp_path: Path) -> None:
    """The installed entry point (python -m figop_opt.cli) prints no traceback on bad input."""
    proc = subprocess.run(
        [sys.executable, "-m", "figop_opt.cli", "solve", str(tmp_path / "none.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_evaluate_and_validate_print_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--json``: the evaluation (feasibility, reasons, objective, arrivals) and the
    instance's summary (file SHA-256, content digest, n, end mode, F) as JSON."""
    import hashlib

    from figop_opt.provenance import instance_digest

    path = tmp_path / "i.json"
    inst = random_euclidean(5, seed=0, budget=500.0)
    write_instance(inst, path)
    capsys.readouterr()
    assert main(["evaluate", str(path), "--path", "0,2,1", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["feasible"] is True and ev["path"] == [0, 2, 1] and len(ev["arrival"]) == 3
    assert ev["objective"] == pytest.approx(evaluate(inst, [0, 2, 1]).objective)
    assert main(["evaluate", str(path), "--path", "0,9", "--json"]) == 1
    bad = json.loads(capsys.readouterr().out)
    assert bad["feasible"] is False and bad["objective"] is None and bad["reasons"]
    assert main(["validate", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert info["digest"] == instance_digest(inst) and info["n"] == 5
    assert info["end_mode"] == "free"


def test_validate_checks_every_entry_of_a_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``figop validate`` on a set's folder or manifest reads every listed file: all
    valid gives exit 0 and a line each; a changed file is named (its checksum) with
    exit 2 and one line on stderr; ``--json`` gives a record per entry."""
    folder = tmp_path / "set"
    assert main(["random-set", str(folder), "--nodes", "5,6", "--seeds", "0,1"]) == 0
    capsys.readouterr()
    code, out, _ = run(["validate", str(folder)], capsys)
    assert code == 0 and "4 of 4 instances valid" in out
    code, out, _ = run(["validate", str(folder / "manifest.json"), "--json"], capsys)
    record = json.loads(out)
    assert code == 0 and record["valid"] and len(record["instances"]) == 4
    victim = sorted(folder.glob("rand-*.json"))[1]
    victim.write_text(victim.read_text() + " ")
    code, out, err = run(["validate", str(folder), "--json"], capsys)
    record = json.loads(out)
    assert code == 2 and not record["valid"]
    assert [r["valid"] for r in record["instances"]].count(False) == 1
    assert victim.name in err and "SHA-256" in err and len(err.strip().splitlines()) == 1
    (folder / "manifest.json").write_text('{"format": "figop-instance-set", "version": 9}')
    code, _, err = run(["validate", str(folder)], capsys)
    assert code == 2 and "'version' must be 1" in err


def test_solve_takes_params_from_toml_and_writes_the_milp_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--params FILE.toml`` (the solver's table or the top level) reaches the solver and
    its provenance; ``--write-model`` writes the MILP's model; a bad file, an unknown
    field, a solver without parameters or a wrong extension is one line, exit 2."""
    inst = tmp_path / "i.json"
    write_instance(random_euclidean(8, seed=1), inst)
    good = tmp_path / "p.toml"
    good.write_text("[gls]\nmax_alg = 5\n[dp]\nbeam = 3\n")
    capsys.readouterr()
    code, out, _ = run(["solve", str(inst), "--solver", "gls", "--params", str(good), "--json"],
                       capsys)  # fmt: skip
    record = json.loads(out)
    assert code == 0 and record["stats"]["params"]["max_alg"] == 5
    assert record["provenance"]["params"] == {"max_alg": 5}
    top = tmp_path / "top.toml"
    top.write_text("max_alg = 4\n")
    code, out, _ = run(["solve", str(inst), "--solver", "op", "--params", str(top), "--json"],
                       capsys)  # fmt: skip
    assert code == 0 and json.loads(out)["stats"]["params"]["max_alg"] == 4
    every = tmp_path / "every.toml"  # each solver with parameters reads its own table
    every.write_text("[bnc]\nnode_limit = 1\n[gls]\nmax_alg = 3\n")
    code, out, _ = run(["solve", str(inst), "--solver", "bnc", "--params", str(every), "--json"],
                       capsys)  # fmt: skip
    assert code == 0 and json.loads(out)["provenance"]["params"] == {"node_limit": 1}
    lp = tmp_path / "m.lp"
    code, _, _ = run(["solve", str(inst), "--solver", "milp", "--write-model", str(lp)], capsys)
    assert code == 0 and lp.read_text().rstrip().endswith("end") and "max" in lp.read_text()
    bad_field = tmp_path / "f.toml"
    bad_field.write_text("[gls]\nmax_al = 5\n")
    not_toml = tmp_path / "z.toml"
    not_toml.write_text("x =")
    for argv, fragment in [
        (["--solver", "gls", "--params", str(bad_field)], "max_al"),
        (["--solver", "gls", "--params", str(not_toml)], "not TOML"),
        (["--solver", "gls", "--params", str(tmp_path / "none.toml")], "no such file"),
        (["--solver", "greedy", "--params", str(good)], "no parameters"),
        (["--solver", "gls", "--write-model", str(tmp_path / "m2.lp")], "applies to milp"),
        (["--solver", "milp", "--write-model", str(tmp_path / "m.txt")], ".lp or .mps"),
    ]:
        code, _, err = run(["solve", str(inst), *argv], capsys)
        assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "m2.lp").exists() and not (tmp_path / "m.txt").exists()


def test_solve_help_describes_every_solver(capsys: pytest.CaptureFixture[str]) -> None:
    from figop_opt.orchestration.solvers import SOLVERS

    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    out = capsys.readouterr().out
    for name, info in SOLVERS.items():
        assert f"{name:<8} {info.description}" in out


def test_csv_output_of_solve_evaluate_and_validate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--csv``: a header and a row, the path as space-separated nodes, which reads back
    with the csv module to the same figures as ``--json``."""
    import csv
    import io

    inst = tmp_path / "i.json"
    write_instance(random_euclidean(8, seed=2), inst)
    capsys.readouterr()
    code, out, _ = run(["solve", str(inst), "--solver", "greedy", "--csv"], capsys)
    (row,) = list(csv.DictReader(io.StringIO(out)))
    code_j, out_j, _ = run(["solve", str(inst), "--solver", "greedy", "--json"], capsys)
    res = Result.from_json(out_j)
    assert code == code_j == 0 and row["solver"] == "greedy" and row["time_limit"] == "60.0"
    assert [int(v) for v in row["path"].split()] == list(res.path or [])
    assert float(row["objective"]) == pytest.approx(res.objective)
    code, out, _ = run(["evaluate", str(inst), "--path", "0,3,5", "--csv"], capsys)
    (row,) = list(csv.DictReader(io.StringIO(out)))
    ev = evaluate(read_instance(inst), [0, 3, 5])
    assert row["feasible"] == str(ev.feasible) and float(row["objective"]) == ev.objective
    code, out, _ = run(["validate", str(inst), "--csv"], capsys)
    (row,) = list(csv.DictReader(io.StringIO(out)))
    assert code == 0 and row["n"] == "8" and row["end_mode"] == "free"
    with pytest.raises(SystemExit) as stop:
        main(["evaluate", str(inst), "--path", "0,3", "--json", "--csv"])
    assert stop.value.code == 2 and "not allowed" in capsys.readouterr().err


def test_demo_prints_json_and_csv(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``figop demo --json`` / ``--csv``: a record per run (instance, solver, status,
    objective, bound, gap, runtime, path) and nothing else on stdout."""
    import csv
    import io

    from figop_opt.cli import commands as cli
    from figop_opt.orchestration.solvers import SOLVERS

    monkeypatch.setattr(cli, "DEMO_CASES", cli.DEMO_CASES[:1])
    code, out, _ = run(["demo", "--time-limit", "1", "--json"], capsys)
    records = json.loads(out)
    assert code == 0 and len(records) == len(SOLVERS)
    assert {r["instance"] for r in records} == {cli.DEMO_CASES[0][0]}
    code, out, _ = run(["demo", "--time-limit", "1", "--csv"], capsys)
    rows = list(csv.DictReader(io.StringIO(out)))
    assert code == 0 and len(rows) == len(SOLVERS) and set(rows[0]) == set(records[0])


def test_every_argument_has_help_text() -> None:
    """Each command's every argument says what it is in ``--help``."""
    import argparse

    from figop_opt.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    missing = {
        name: [a.dest for a in command._actions if not a.help]
        for name, command in sub.choices.items()
    }
    assert not {k: v for k, v in missing.items() if v}


def test_every_option_with_a_default_names_it_in_help() -> None:
    """An option that has a default (not None, not a flag) says it in ``--help``."""
    import argparse

    from figop_opt.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    silent = [
        (name, a.option_strings[0])
        for name, command in sub.choices.items()
        for a in command._actions
        if a.option_strings
        and a.default not in (None, False, argparse.SUPPRESS)
        and not isinstance(a, (argparse._CountAction, argparse._HelpAction))
        and "default" not in (a.help or "").lower()
    ]
    assert not silent


def test_long_commands_draw_a_bar_on_a_terminal_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``random-set`` draws a tqdm bar on stderr when it is a terminal, and writes
    nothing there when it is not (a log or a pipe)."""
    assert main(["random-set", str(tmp_path / "quiet"), "--nodes", "5,6"]) == 0
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(["random-set", str(tmp_path / "bar"), "--nodes", "5,6"]) == 0
    assert "6/6" in capsys.readouterr().err


def _readme_commands() -> list[str]:
    """Every ``figop ...`` command line the README and the documentation's pages show,
    in code blocks or inline code, without its trailing comment."""
    import re

    root = Path(__file__).resolve().parents[2]
    pages = [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
    spans: list[str] = []
    for page in pages:
        if "_build" in page.parts:
            continue
        prose, block, inside = [], [], False
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("```"):
                if inside:
                    spans.append("\n".join(block))
                    block = []
                inside = not inside
            elif inside:
                block.append(line)
            else:
                prose.append(line)
        spans += re.findall(r"`([^`\n]+)`", "\n".join(prose))
    lines = [line.split(" #")[0].removeprefix("$ ") for span in spans for line in span.splitlines()]
    return [line[line.index("figop ") :] for line in lines if "figop " in line]


def test_every_flag_the_readme_names_exists() -> None:
    """Each ``--flag`` (or ``-x``) the README or the documentation gives a ``figop``
    command is an option of that command (or of ``figop`` itself, before it)."""
    import argparse
    import re

    from figop_opt.cli import build_parser

    def commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
        found = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        return dict(found[0].choices) if found else {}

    top = build_parser()
    unknown, checked = [], 0
    for line in _readme_commands():
        words = line.split()[1:]
        parser, options = top, set(top._option_string_actions)
        for word in words:
            if word.startswith("-"):
                continue
            sub = commands(parser).get(word.strip("[]|"))
            if sub is None:
                break
            parser = sub
            options |= set(sub._option_string_actions)
        for flag in re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", " ".join(words)):
            checked += 1
            if flag not in options:
                unknown.append(f"{flag} in {line!r}")
    assert checked > 40 and not unknown, unknown


def test_solve_defaults_to_the_exact_portfolio(capsys: pytest.CaptureFixture[str]) -> None:
    """figop solve with no --solver runs the exact portfolio, which takes a Chao file of
    66 points (64 reachable) that the DP refuses; the DP's refusal names the solvers
    that take it."""
    chao = Path(__file__).resolve().parents[2] / "instances/sources/op/ChaoSet_66/set_66_1_130.txt"
    code, out, _ = run(["solve", str(chao), "--json"], capsys)
    res = json.loads(out)
    assert code == 0 and res["solver"].startswith("exact")
    assert res["provenance"]["solver"] == "exact"
    assert evaluate(read_instance(chao), res["path"]).feasible
    code, _, err = run(["solve", str(chao), "--solver", "dp"], capsys)
    assert code == 2 and "exact portfolio (exact)" in err and "instance.n" in err


def test_help_imports_no_solver_backend() -> None:
    """``figop --help`` (and every command's) imports no Pyomo, OR-Tools, HiGHS, numba,
    scikit-learn or matplotlib: the parser needs names only, the commands load the rest."""
    import subprocess

    heavy = ("pyomo", "ortools", "highspy", "numba", "sklearn", "matplotlib")
    code = (
        "import sys\n"
        "from figop_opt.cli import main\n"
        "for argv in (['--help'], ['solve', '--help'], ['mission', '--help'], "
        "['study', '--help'], ['publish', '--help']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"print(','.join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stderr.strip().splitlines()[-1:] in ([], [""])
    assert "usage: figop" in done.stdout
