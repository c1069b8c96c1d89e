"""Study: time of the DP reference to a proven optimum on ``figop random`` instances.

Protocol (issue "The FIG-OP core"): instances from ``random_euclidean`` (the generator of
``figop random``: points in a 100 x 100 square, rewards uniform in [1, 10],
Logistic(1, 50, 10), free end), n = 10 to 30, budgets 150 and 250, seeds 0, 1, 2. Each
instance is solved ``--repeats`` times (runs longer than 5 s once) and the median wall
time kept; the table gives, per (n, budget), the median over the seeds, the slowest
seed, how many were proven optimal and the median number of labels.

Targets: n = 16 under 1 s median and n = 20 under 10 s (budget 150).

Run:  python benchmarks/study_dp_speed.py [--time-limit 300] [--repeats 3]
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time

from _common import machine, median

from figop_opt.generate import random_euclidean
from figop_opt.models import dp


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,12,14,16,18,20,22,24,26,28,30")
    parser.add_argument("--budgets", default="150,250")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--time-limit", type=float, default=300.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None, help="also write the raw runs here")
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    budgets = [float(x) for x in args.budgets.split(",")]
    seeds = [int(x) for x in args.seeds.split(",")]

    print(f"# DP speed study, {datetime.date.today()}, {machine()}")
    print(f"# time limit {args.time_limit:g} s, repeats {args.repeats}")
    print("| n | budget | median s | max s | proven | median labels |")
    print("|---:|---:|---:|---:|---:|---:|")
    runs = []
    for budget in budgets:
        for n in sizes:
            times, labels, proven = [], [], 0
            for seed in seeds:
                inst = random_euclidean(n, seed=seed, budget=budget)
                per = []
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    res = dp.solve(inst, time_limit=args.time_limit)
                    per.append(time.perf_counter() - t0)
                    if per[-1] > 5.0:
                        break
                times.append(median(per))
                labels.append(res.stats["labels"])
                proven += res.is_optimal
                runs.append(
                    {
                        "n": n,
                        "budget": budget,
                        "seed": seed,
                        "times": per,
                        "status": res.status.value,
                        "objective": res.objective,
                        "bound": res.bound,
                        "labels": res.stats["labels"],
                    }
                )
            print(
                f"| {n} | {budget:g} | {median(times):.3f} | {max(times):.3f} | "
                f"{proven}/{len(seeds)} | {int(median(labels))} |",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": machine(), "runs": runs}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
