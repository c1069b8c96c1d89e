"""Study: time to a proven optimum (certified gap <= 1e-4) of the exact methods.

Protocol (exact-solvers issue): ``figop random`` instances (Logistic(1, 50, 10), free
end), seeds 0, 1, 2, budgets 150 and 250; each method with a time limit; median wall
time over the seeds (a run that does not prove counts at the limit) and how many
proved.  With ``--classic`` it runs the Tsiligirides and Chao sets instead (F = 1,
open path from point 1 to point 2); ``--sets`` may also name OPLib folders
(``OPLib/gen1``: closed tours, TSPLIB rounding), whose detail lines add the score
(objective plus the depot's score, as OPLib counts it) and EA4OP's, and
``--max-nodes`` keeps the files with at most that many nodes.

Run:  python benchmarks/study_exact_speed.py --methods exact,milp,cpsat --sizes 10,15,20
      python benchmarks/study_exact_speed.py --classic --methods cpsat,milp
      python benchmarks/study_exact_speed.py --classic --detail --methods exact,cpsat \
          --sets OPLib/gen1,OPLib/gen2,OPLib/gen3 --max-nodes 65
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

from _common import OP_DATA, depot_score, ea4op_score, machine, median

from figop_opt.generate import random_euclidean
from figop_opt.io import read_instance
from figop_opt.models import cpsat, dp, dssr, milp, portfolio, routing

METHODS = {
    "exact": portfolio.solve,
    "dp": dp.solve,
    "dssr": dssr.solve,
    "milp": milp.solve,
    "cpsat": cpsat.solve,
    "routing": routing.solve,
}


def run(name: str, inst, limit: float) -> tuple[float, bool, object]:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    res = METHODS[name](inst, time_limit=limit)
    return time.perf_counter() - t0, res.is_optimal, res


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="exact,milp,cpsat")
    parser.add_argument("--sizes", default="10,15,20,25,30")
    parser.add_argument("--budgets", default="150,250")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--classic", action="store_true")
    parser.add_argument(
        "--detail", action="store_true", help="classic: one comment line per instance"
    )
    parser.add_argument(
        "--sets", default="Tsiligirides_1,Tsiligirides_2,Tsiligirides_3,ChaoSet_64,ChaoSet_66"
    )
    parser.add_argument(
        "--max-nodes", type=int, default=None, help="classic: files with at most this many nodes"
    )
    args = parser.parse_args()
    methods = args.methods.split(",")
    print(f"# exact speed, {datetime.date.today()}, {machine()}, time limit {args.time_limit:g} s")
    if args.classic:
        print(
            "| set | budgets | "
            + " | ".join(f"{m} proved | {m} median s | {m} max s" for m in methods)
            + " |"
        )
        print("|---|---:|" + "---:|---:|---:|" * len(methods))
        for name in args.sets.split(","):
            folder = OP_DATA / name
            files = sorted([*folder.glob("*.txt"), *folder.glob("*.oplib")])
            insts = {f: read_instance(f) for f in files}
            if args.max_nodes is not None:
                files = [f for f in files if insts[f].n <= args.max_nodes]
            if not files:
                print(f"| {name} | 0 | no files |", flush=True)
                continue
            cells = []
            for m in methods:
                times, proved = [], 0
                for f in files:
                    wall, ok, res = run(m, insts[f], args.time_limit)
                    times.append(wall if ok else args.time_limit)
                    proved += ok
                    if args.detail:
                        steps = ", ".join(
                            f"{r['method']} {r['status']} {r['runtime']:.1f} s"
                            for r in res.stats.get("runs", [])  # type: ignore[attr-defined]
                        )
                        print(
                            f"# {name}/{f.name} {m}: {res.status.name} "  # type: ignore[attr-defined]
                            f"{res.objective} bound {res.bound} {wall:.2f} s"  # type: ignore[attr-defined]
                            + _oplib_scores(f, insts[f], res.objective)  # type: ignore[attr-defined]
                            + (f" ({steps})" if steps else ""),
                            flush=True,
                        )
                cells.append(f"{proved}/{len(files)} | {median(times):.2f} | {max(times):.2f}")
            print(f"| {name} | {len(files)} | " + " | ".join(cells) + " |", flush=True)
        return 0
    print("| n | budget | " + " | ".join(f"{m} median s | {m} proved" for m in methods) + " |")
    print("|---:|---:|" + "---:|---:|" * len(methods))
    for budget in [float(b) for b in args.budgets.split(",")]:
        for n in [int(x) for x in args.sizes.split(",")]:
            cells = []
            for m in methods:
                times, proved = [], 0
                for seed in [int(s) for s in args.seeds.split(",")]:
                    wall, ok, _ = run(
                        m, random_euclidean(n, seed=seed, budget=budget), args.time_limit
                    )
                    times.append(wall if ok else args.time_limit)
                    proved += ok
                cells.append(f"{median(times):.2f} | {proved}/3")
            print(f"| {n} | {budget:g} | " + " | ".join(cells) + " |", flush=True)
    return 0


def _oplib_scores(path: Path, inst, objective: float) -> str:  # type: ignore[no-untyped-def]
    """For an OPLib file: the score and EA4OP's (objective plus the depot's score)."""
    if path.suffix != ".oplib":
        return ""
    ref = ea4op_score(path, inst)
    shown = "absent" if ref is None else f"{ref:g}"
    return f", score {objective + depot_score(inst):g} (EA4OP {shown})"


if __name__ == "__main__":
    sys.exit(main())
