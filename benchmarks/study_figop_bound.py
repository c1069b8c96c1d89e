"""Certified gaps on FIG-OP past the label search: the exact portfolio at a time limit
on random instances of 100 and 200 nodes, uniform and clustered.

    python benchmarks/study_figop_bound.py [--time-limit 60] [--cases CASES]
        [--solver exact] [--levels L]

``CASES`` is a comma-separated list of ``family:n:seeds`` (seeds ``A-B`` or ``A``), the
families those of ``figop random``: ``uniform`` (``random_euclidean``, rewards uniform
in [1, 10]), ``clustered`` (``random_clustered``: 2-4 Gaussian clusters, Pareto(1.5)
rewards) and ``clustered-asym`` (the same, each direction's cost times a factor in
[1, 1.3]).  Every instance has budget 200, the paper's ``Logistic(1, 50, 10)`` and a
free end.  Each runs alone under ``--solver`` (``exact``: the portfolio, with its
FIG-GLS helper on the second core; ``bnc``: the branch-and-cut alone, one core) for
``--time-limit`` seconds; the path is re-evaluated, and the script stops if it is
infeasible or the bound is below its objective.  Prints a Markdown table (objective,
bound, certified gap ``(bound - objective) / bound``, status, seconds, the staircase's
layers and passes) and the median gap per family and size.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from typing import Any

from _common import machine

from figop_opt import evaluate
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.instance import Instance
from figop_opt.models import bnc, portfolio

#: The cases of the table in benchmarks/README.md.
DEFAULT_CASES = "uniform:100:0-3,clustered:100:0-3,uniform:200:0-2,clustered-asym:200:0-2"


def _instance(family: str, n: int, seed: int) -> Instance:
    if family == "uniform":
        return random_euclidean(n, seed=seed, budget=200.0)
    if family == "clustered":
        return random_clustered(n, seed=seed, budget=200.0)
    if family == "clustered-asym":
        return random_clustered(n, seed=seed, budget=200.0, asymmetry=0.3)
    raise SystemExit(f"--cases: unknown family {family!r}")


def _cases(text: str) -> list[tuple[str, int, int]]:
    out = []
    for part in text.split(","):
        family, n, seeds = part.split(":")
        lo, _, hi = seeds.partition("-")
        out += [(family, int(n), s) for s in range(int(lo), int(hi or lo) + 1)]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--cases", default=DEFAULT_CASES)
    ap.add_argument("--solver", choices=("exact", "bnc"), default="exact")
    ap.add_argument("--levels", type=int, default=None, help="bnc's levels (bnc only)")
    args = ap.parse_args(argv)
    print(f"# {args.solver} at {args.time_limit:g} s, {machine()}\n", flush=True)
    head = "| instance | objective | bound | certified gap | status | s | layers | passes |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    gaps: dict[tuple[str, int], list[float]] = {}
    for family, n, seed in _cases(args.cases):
        inst = _instance(family, n, seed)
        res = _solve(inst, args)
        ev = evaluate(inst, res.path) if res.path is not None else None
        if ev is None or not ev.feasible or res.bound is None:
            sys.exit(f"{family}:{n}:{seed}: no feasible path or no bound")
        if res.bound < ev.objective * (1 - 1e-9):
            sys.exit(f"{family}:{n}:{seed}: bound {res.bound} below the path's {ev.objective}")
        gap = (res.bound - ev.objective) / res.bound
        gaps.setdefault((family, n), []).append(gap)
        stats = _bnc_stats(res)
        print(
            f"| {family}:{n}:{seed} | {ev.objective:.2f} | {res.bound:.2f} | {100 * gap:.2f} % "
            f"| {res.status.value} | {res.runtime:.1f} | {len(stats.get('layers') or []) or '-'} "
            f"| {stats.get('passes') or '-'} |",
            flush=True,
        )
    print()
    for (family, n), values in gaps.items():
        print(f"- {family}, n = {n}: median certified gap {100 * statistics.median(values):.2f} %, "
              f"worst {100 * max(values):.2f} % ({len(values)} instances)")  # fmt: skip
    return 0


def _solve(inst: Instance, args: argparse.Namespace) -> Any:
    if args.solver == "bnc":
        params = {} if args.levels is None else {"levels": args.levels}
        return bnc.solve(inst, time_limit=args.time_limit, params=params)
    return portfolio.solve(inst, time_limit=args.time_limit)


def _bnc_stats(res: Any) -> dict[str, Any]:
    """The branch-and-cut's own stats (empty for the portfolio's, which keep only its
    stages' records)."""
    stats = dict(res.stats)
    return stats if "layers" in stats else {}


if __name__ == "__main__":
    raise SystemExit(main())
