"""Record, or check against a record, what every solver returns on fixed inputs.

A refactoring that is meant to leave behaviour alone is checked with this script: run it
with ``--out before.jsonl`` on the old code, with ``--out after.jsonl --against
before.jsonl`` on the new, and it lists every (instance, solver) whose objective, bound,
path or status changed.

Every run is deterministic: the heuristics are run with their own stopping rule and
with an iteration limit, the routing model with a descent that stops by itself, and
the exact solvers with a time limit far above what they need, so that a proof and not
the clock ends them.  Only the exact solvers' paths may differ between two runs of the
same code when optima tie (CP-SAT runs several workers); a path difference with the
same proven objective is reported as a tie, not a change.

Instances: ``instances/random-v1`` (66 FIG-OP instances) and the Tsiligirides and Chao
classic OP sets (89 budgets, constant ``F``), from ``--classic`` (by default the
project's copy in ``instances/sources/op``).  Missions (``--part missions``, or part of
``all``): the mission study's first seeds, 0 and 1, of every default planner on the
maze, subway and mine worlds, for 300 s of mission time; every measure of the study's
row is compared but the wall-clock ones (its planners end by iteration counts, so the
rest does not depend on the machine's speed).

    python benchmarks/compare_behaviour.py --out before.jsonl
    python benchmarks/compare_behaviour.py --out after.jsonl --against before.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

#: Solver runs: a name, the registry's solver and the keyword arguments.
RUNS: list[tuple[str, str, dict[str, Any]]] = [
    ("gls", "gls", {}),
    ("gls-it50", "gls", {"max_iterations": 50}),
    ("op", "op", {}),
    ("exp", "exp", {}),
    ("greedy", "greedy", {}),
    ("routing-descent", "routing", {"time_limit": 60.0, "params": "descent"}),
    ("dp", "dp", {"time_limit": 600.0}),
    ("dssr", "dssr", {"time_limit": 600.0}),
    ("dssr-capped", "dssr", {"time_limit": 600.0, "params": "capped"}),
    ("exact", "exact", {"time_limit": 600.0}),
    ("milp", "milp", {"time_limit": 600.0}),
    ("cpsat", "cpsat", {"time_limit": 600.0}),
]

#: Largest node count each slow exact solver is run on (the others run on every instance
#: they accept): beyond them a proof takes minutes, and a run the clock ends is not a
#: comparison.
MAX_N = {"milp": 14, "cpsat": 14, "dp": 22, "routing-descent": 30}
EXACT = {"dp", "dssr", "exact", "milp", "cpsat"}
#: The classic OP sets take the heuristics, the label search capped at 50 000 labels a
#: round (uncapped it runs for minutes on the long budgets) and the exact portfolio.
CLASSIC_RUNS = {"gls", "gls-it50", "op", "greedy", "dssr-capped", "exact"}


def instances(classic: Path | None) -> list[tuple[str, Any]]:
    from figop_opt.instance_set import read_instance_set
    from figop_opt.io import read_instance

    out = [
        (f"random-v1/{entry['file']}", inst)
        for entry, inst in read_instance_set(ROOT / "instances" / "random-v1" / "manifest.json")
    ]
    if classic is not None:
        for folder in ("Tsiligirides_1", "Tsiligirides_2", "Tsiligirides_3", "ChaoSet_64",
                       "ChaoSet_66"):  # fmt: skip
            for path in sorted((classic / folder).glob("*.txt")):
                out.append((f"{folder}/{path.name}", read_instance(path)))
    return out


def run_one(name: str, solver: str, kwargs: dict[str, Any], inst: Any) -> dict[str, Any]:
    from figop_opt.orchestration.solvers import get_solver

    kwargs = dict(kwargs)
    if kwargs.get("params") == "descent":
        from figop_opt.models.routing import RoutingParams

        kwargs["params"] = RoutingParams(metaheuristic="GREEDY_DESCENT")
    elif kwargs.get("params") == "capped":
        from figop_opt.models.dssr import DSSRParams

        kwargs["params"] = DSSRParams(label_limit=50_000)
    t0 = time.perf_counter()
    res = get_solver(solver).solve(inst, **kwargs)
    return {
        "objective": res.objective,
        "bound": res.bound,
        "path": None if res.path is None else [int(v) for v in res.path],
        "status": str(res.status),
        "solution": str(res.solution),
        "runtime": time.perf_counter() - t0,
    }


def record(classic: Path | None, only: set[str] | None, out: Path, part: str) -> dict[str, Any]:
    """Run what is not yet in ``out`` (one JSON line a run, so that a stopped run goes
    on where it stopped) and return the whole record."""
    rows = load(out)
    items = [] if part == "missions" else instances(classic)
    with out.open("a") as fh:
        if part in ("all", "missions") and (only is None or "mission" in only):
            record_missions(rows, fh)
        for label, inst in items:
            is_classic = not label.startswith("random-v1/")
            if part != "all" and is_classic != (part == "classic"):
                continue
            for name, solver, kwargs in RUNS:
                key = f"{label} {name}"
                if key in rows or (only is not None and name not in only):
                    continue
                if is_classic and name not in CLASSIC_RUNS:
                    continue
                if not is_classic and inst.n > MAX_N.get(name, 10**9):
                    continue
                rows[key] = run_one(name, solver, kwargs, inst)
                fh.write(json.dumps([key, rows[key]]) + "\n")
                fh.flush()
            print(f"{label}: done", file=sys.stderr, flush=True)
    return rows


#: The mission runs: worlds, seeds and mission seconds.
MISSION_WORLDS = ("maze", "subway", "mine")
MISSION_SEEDS = (0, 1)
MISSION_SECONDS = 300.0
#: The study row's fields that the clock decides.
CLOCK_FIELDS = {"planning_mean", "planning_sd", "wall_time"}


def record_missions(rows: dict[str, Any], fh: Any) -> None:
    """Run the missions not yet in ``rows``; each its study row without clock fields."""
    from figop_opt.world.names import DEFAULT_PLANNERS
    from figop_opt.world.study import Job, run_job

    for world in MISSION_WORLDS:
        for planner in DEFAULT_PLANNERS:
            for seed in MISSION_SEEDS:
                key = f"missions/{world}/{planner}/{seed} mission"
                if key in rows:
                    continue
                row = run_job(Job("table", world, planner, seed, MISSION_SECONDS))
                rows[key] = {k: v for k, v in row.items() if k not in CLOCK_FIELDS}
                fh.write(json.dumps([key, rows[key]]) + "\n")
                fh.flush()
        print(f"missions/{world}: done", file=sys.stderr, flush=True)


def load(path: Path) -> dict[str, Any]:
    """The runs recorded in ``path`` (a last line cut short by a stop is left out)."""
    rows: dict[str, Any] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                try:
                    key, row = json.loads(line)
                except ValueError:
                    continue
                rows[key] = row
    return rows


def _same(a: float | None, b: float | None, tol: float = 1e-9) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)


def wanted(key: str, n: int | None = None) -> bool:
    """Whether the current rules (``RUNS``, ``MAX_N``, ``CLASSIC_RUNS``) run ``key``."""
    label, name = key.rsplit(" ", 1)
    if name == "mission":
        return True
    if not label.startswith("random-v1/"):
        return name in CLASSIC_RUNS
    if n is None:
        n = int(label.split("-n")[1][:3])
    return n <= MAX_N.get(name, 10**9)


def compare(before: dict[str, Any], after: dict[str, Any]) -> list[str]:
    """Lines naming each difference; empty when the two records agree.  Runs in one
    record only are listed too (a part not run on one side)."""
    out: list[str] = []
    old = {k: v for k, v in before.items() if wanted(k)}
    new = {k: v for k, v in after.items() if wanted(k)}
    for key in sorted(set(old) | set(new)):
        if key not in new or key not in old:
            out.append(f"{key}: only in {'before' if key in old else 'after'}")
            continue
        a, b = old[key], new[key]
        name = key.rsplit(" ", 1)[1]
        if name == "mission":
            changed = sorted(f for f in set(a) | set(b) if a.get(f) != b.get(f))
            if changed:
                out.append(f"{key}: " + "; ".join(f"{f} {a.get(f)} -> {b.get(f)}" for f in changed))
            continue
        diffs = []
        if not _same(a["objective"], b["objective"]):
            diffs.append(f"objective {a['objective']} -> {b['objective']}")
        for field in ("status", "solution"):
            if a[field] != b[field]:
                diffs.append(f"{field} {a[field]} -> {b[field]}")
        if not _same(a["bound"], b["bound"], 1e-6):
            diffs.append(f"bound {a['bound']} -> {b['bound']}")
        if a["path"] != b["path"]:
            proven = name in EXACT and a["solution"] == b["solution"] == "optimal"
            if not (proven and _same(a["objective"], b["objective"])):
                diffs.append(f"path {a['path']} -> {b['path']}")
        if diffs:
            out.append(f"{key}: " + "; ".join(diffs))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out", type=Path, required=True, help="the record: JSON lines, resumed if present"
    )
    parser.add_argument(
        "--part",
        choices=("all", "random", "classic", "missions"),
        default="all",
        help="which instances (default: all)",
    )
    parser.add_argument("--against", type=Path, help="an earlier record to compare with")
    parser.add_argument("--classic", type=Path, help="folder of the classic OP sets")
    parser.add_argument("--no-classic", action="store_true", help="random-v1 only")
    parser.add_argument("--runs", help="comma-separated run names (default: all)")
    args = parser.parse_args(argv)
    classic = None
    if not args.no_classic:
        for candidate in (args.classic, ROOT / "instances" / "sources" / "op"):
            if candidate is not None and (candidate / "Tsiligirides_1").is_dir():
                classic = candidate
                break
    only = None if args.runs is None else set(args.runs.split(","))
    rec = record(classic, only, args.out, args.part)
    if args.against is None:
        print(f"{len(rec)} runs recorded in {args.out}")
        return 0
    diffs = compare(load(args.against), rec)
    print(f"{len(rec)} runs compared with {args.against}: {len(diffs)} differ")
    for line in diffs:
        print(line)
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
