"""Time limits held by every solver, model building included (hostile-input issue).

Every registered solver runs on random Euclidean instances of n = 40, 320, 600 and 2,000
nodes, two kinds each: the paper's FIG-OP (free end, ``Logistic(1, 50, 10)``) and the
classic OP as a closed tour (``F = 1``). Each run is a fresh process (so that a run over
its limit can be stopped and one run's memory does not weigh on the next); the wall time
of the ``solve()`` call is measured inside it, after the solver's module is imported
(Pyomo and OR-Tools take a second or two to import, once a process), and includes
making FIG-GLS's compiled kernels ready (loading numba's cache). A run holds its limit
when that wall time is at most ``1.1 * limit + 1`` s, whether it solved the instance or
refused it; the result is re-evaluated by the evaluator (feasible path, objective) and
its bound checked against the objective.

With ``--cold`` every run starts on an empty numba cache (``NUMBA_CACHE_DIR`` a new
folder), as the first run after a fresh install does: FIG-GLS's kernels are then
compiled in a child process while the solve runs (``figop_opt.heuristics._ready``); the
next run starts only once that child is done, so that it does not share the cores.
A run also fails when it returns no path.

Usage::

    python benchmarks/study_limits.py                  # the issue's sizes and limits
    python benchmarks/study_limits.py --sizes 40:10,320:10 --solvers milp,cpsat
    python benchmarks/study_limits.py --cold --sizes 40:5,320:5   # first runs
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

from figop_opt import Constant
from figop_opt.generate import random_euclidean
from figop_opt.io import write_instance
from figop_opt.orchestration.solvers import SOLVERS

#: (n, time limit in s): the issue's sizes.
SIZES = ((40, 10.0), (320, 10.0), (600, 5.0), (2000, 5.0))

CHILD = r"""
import importlib, json, sys, time
from figop_opt.evaluate import evaluate
from figop_opt.io import read_instance
from figop_opt.orchestration.solvers import get_solver
inst = read_instance(sys.argv[1])
solver = get_solver(sys.argv[2])
importlib.import_module(solver.module)  # the one-time import (Pyomo, OR-Tools) apart
t0 = time.perf_counter()
try:
    res = solver.solve(inst, time_limit=float(sys.argv[3]))
except (ValueError, TypeError) as exc:
    out = {"wall": time.perf_counter() - t0, "refused": str(exc)[:160]}
else:
    wall = time.perf_counter() - t0
    ev = None if res.path is None else evaluate(inst, res.path)
    out = {
        "wall": wall, "status": res.status.value, "objective": res.objective,
        "bound": res.bound, "feasible": None if ev is None else ev.feasible,
        "same": None if ev is None
        else abs(ev.objective - res.objective) <= 1e-6 * max(1, abs(ev.objective)),
        "solver": res.solver,
    }
print(json.dumps(out))
"""


def _instances(n: int, folder: Path) -> dict[str, Path]:
    budget = 150.0 if n <= 320 else 100.0
    kinds = {
        "figop": random_euclidean(n, seed=n, budget=budget),
        "classic-closed": random_euclidean(
            n, seed=n + 1, budget=budget, frontload=Constant(), end_mode="closed"
        ),
    }
    out = {}
    for kind, inst in kinds.items():
        path = folder / f"n{n}-{kind}.json"
        write_instance(inst, path)
        out[kind] = path
    return out


def _wait_for_compile_child(cache: Path, cap: float = 300.0) -> None:
    """Until the kernel compile child of that cache (if one started) has ended."""
    end = time.monotonic() + cap
    while time.monotonic() < end and list(cache.glob("figop-kernels-*.lock")):
        time.sleep(0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default=",".join(f"{n}:{t:g}" for n, t in SIZES))
    parser.add_argument("--solvers", default=",".join(SOLVERS))
    parser.add_argument("--cold", action="store_true", help="an empty numba cache each run")
    args = parser.parse_args()
    sizes = [(int(a), float(b)) for a, b in (tok.split(":") for tok in args.sizes.split(","))]
    solvers = args.solvers.split(",")
    print(f"machine: {machine()}\n")
    print("| n | kind | solver | limit s | wall s | held | outcome |")
    print("|---:|---|---|---:|---:|---|---|")
    held = total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for n, limit in sizes:
            for kind, path in _instances(n, Path(tmp)).items():
                for name in solvers:
                    cap = 3 * limit + 60
                    env = dict(os.environ)
                    if args.cold:
                        cache = Path(tmp) / f"numba-{n}-{kind}-{name}"
                        env["NUMBA_CACHE_DIR"] = str(cache)
                    t0 = time.perf_counter()
                    try:
                        proc = subprocess.run(
                            [sys.executable, "-c", CHILD, str(path), name, str(limit)],
                            capture_output=True, text=True, timeout=cap, env=env,
                        )  # fmt: skip
                        lines = proc.stdout.strip().splitlines()
                        row = (
                            json.loads(lines[-1])
                            if proc.returncode == 0 and lines
                            else {"wall": time.perf_counter() - t0, "crash": proc.stderr[-160:]}
                        )
                    except subprocess.TimeoutExpired:
                        row = {"wall": cap, "crash": f"still running after {cap:g} s"}
                    if args.cold:
                        _wait_for_compile_child(cache)
                    ok = row["wall"] <= 1.1 * limit + 1 and "crash" not in row
                    if "refused" in row:
                        outcome = "refused: " + row["refused"]
                    elif "crash" in row:
                        outcome = "CRASH: " + " ".join(row["crash"].split())
                    else:
                        bad = row["feasible"] is False or row["same"] is False
                        low = (
                            row["bound"] is not None
                            and row["objective"] is not None
                            and (
                                row["bound"]
                                < row["objective"] - 1e-6 * max(1, abs(row["objective"]))
                            )
                        )
                        ok = ok and not bad and not low and row["objective"] is not None
                        outcome = (
                            f"{row['status']}, objective {row['objective']}, bound {row['bound']}"
                            + (" INFEASIBLE OR MISEVALUATED" if bad else "")
                            + (" BOUND BELOW OBJECTIVE" if low else "")
                        )
                    held += ok
                    total += 1
                    print(f"| {n} | {kind} | {name} | {limit:g} | {row['wall']:.1f} | "
                          f"{'yes' if ok else '**no**'} | {outcome} |", flush=True)  # fmt: skip
    print(f"\n{held} of {total} runs held their limit (1.1 * limit + 1 s)")


if __name__ == "__main__":
    main()
