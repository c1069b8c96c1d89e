"""Study: every exact method against the DP reference (exact-solvers issue).

Protocol: random instances of three cost kinds (Euclidean, asymmetric without the
triangle inequality, Euclidean with zero-cost edges), n = 4 to 10, every end mode
(free, fixed, closed) and frontload family (logistic, exponential, constant), seeded
(``tests/test_dp.py::random_instance``).  Each exact method runs with a time limit; for
each we count the runs that report OPTIMAL, check that their objective equals the DP
optimum within the certified tolerance (1e-4 relative), that every bound is at least
the DP optimum and that every path is feasible.

Run:  python benchmarks/study_exact_vs_dp.py [--per-cell 4] [--time-limit 60]
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

from _common import machine, median

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from helpers import random_instance  # the tests' instance builder

from figop_opt import Termination, evaluate
from figop_opt.models import cpsat, dp, dssr, milp, portfolio

METHODS = {
    "milp": milp.solve,
    "cpsat": cpsat.solve,
    "dssr": dssr.solve,
    "exact": portfolio.solve,
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-cell", type=int, default=4, help="instances per (n, mode, family)")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--methods", default=",".join(METHODS))
    args = parser.parse_args()
    methods = args.methods.split(",")
    cases = [
        (n, mode, fam, seed)
        for n in range(4, 11)
        for mode in ("free", "fixed", "closed")
        for fam in ("logistic", "exponential", "constant")
        for seed in range(args.per_cell)
    ]
    tally = {
        m: {"runs": 0, "optimal": 0, "wrong": 0, "bad_bound": 0, "infeasible_path": 0, "times": []}
        for m in methods
    }
    missed: list[str] = []
    for n, mode, fam, seed in cases:
        inst = random_instance(n, mode, fam, 104729 * n + seed)
        ref = dp.solve(inst)
        for name in methods:
            t0 = time.perf_counter()
            res = METHODS[name](inst, time_limit=args.time_limit)
            wall = time.perf_counter() - t0
            t = tally[name]
            t["runs"] += 1
            t["times"].append(wall)
            if res.path is not None and not evaluate(inst, res.path).feasible:
                t["infeasible_path"] += 1
            if ref.objective is None:
                if res.path is not None:
                    t["wrong"] += 1
                continue
            if res.bound is not None and res.bound < ref.objective * (1 - 1e-12):
                t["bad_bound"] += 1
            if res.status is not Termination.OPTIMAL:
                missed.append(
                    f"# {name} not OPTIMAL: n = {n}, {mode}, {fam}, seed {seed}: "
                    f"{res.status.name}, gap {res.gap}, {wall:.1f} s"
                )
            if res.status is Termination.OPTIMAL:
                t["optimal"] += 1
                if res.objective is None or res.objective < ref.objective * (1 - 1e-4):
                    t["wrong"] += 1
    print(f"# exact methods vs DP, {datetime.date.today()}, {machine()}")
    print(f"# {len(cases)} instances, time limit {args.time_limit:g} s")
    print(
        "| method | instances | OPTIMAL | wrong optimum | bound below optimum "
        "| infeasible path | median s | max s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in methods:
        t = tally[name]
        print(
            f"| {name} | {t['runs']} | {t['optimal']} | {t['wrong']} | {t['bad_bound']} | "
            f"{t['infeasible_path']} | {median(t['times']):.2f} | {max(t['times']):.2f} |"
        )
    for line in missed:
        print(line)
    bad = sum(t["wrong"] + t["bad_bound"] + t["infeasible_path"] for t in tally.values())
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
