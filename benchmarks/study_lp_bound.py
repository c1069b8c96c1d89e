"""The bounds from the first seconds on OPLib: the reach, knapsack and root LP bounds
against the best known scores.

    python benchmarks/study_lp_bound.py [--time-limit 60] [--max-nodes 400]
        [--folders OPLib,OPLib-mid,OPLib-large] [--only NAME,...] [--exact SECONDS]

For every generation 1-3 file of the folders (``instances/sources/op/``), in order of
size: the reach bound (every reachable node's score), the knapsack bound and the root
LP bound (:mod:`figop_opt.models.lp_bound`, ``--time-limit`` seconds, one HiGHS
thread), each as a certified gap to the best known score (EA4OP's, or a better path
FIG-GLS finds in 2 s), ``(bound - best) / bound``; with ``--exact S`` also the exact
portfolio at ``S`` seconds.  Scores are objectives, without the depot's.  Every bound
is checked not to be below the best known path's objective (the script stops if one
is).  Files whose format the reader does not take are listed and skipped.  Prints a
Markdown table per instance and the medians by size.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from _common import OP_DATA, depot_score, ea4op_score, machine

from figop_opt.heuristics import gls
from figop_opt.io import FormatError, read_instance
from figop_opt.models import lp_bound, solve_exact
from figop_opt.models._common import reach_bound


def _gap(bound: float, best: float) -> float:
    return 0.0 if bound <= 0 else max(0.0, (bound - best) / bound)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--folders", default="OPLib,OPLib-mid,OPLib-large")
    ap.add_argument("--max-nodes", type=int, default=400)
    ap.add_argument("--only", default="", help="comma-separated instance names")
    ap.add_argument("--exact", type=float, default=None, help="also the portfolio, seconds")
    args = ap.parse_args(argv)
    only = {s for s in args.only.split(",") if s}
    files = []
    skipped = []
    for folder in args.folders.split(","):
        for path in sorted((OP_DATA / folder).glob("gen[123]/*.oplib")):
            name = path.stem.removesuffix("-50")
            if only and name not in only:
                continue
            try:
                inst = read_instance(path)
            except FormatError as exc:
                skipped.append(f"{name}: {str(exc).split(': ', 1)[-1]}")
                continue
            if inst.n <= args.max_nodes:
                files.append((inst.n, name, path, inst))
    files.sort(key=lambda t: (t[0], t[1]))
    print(f"# {len(files)} instances, LP {args.time_limit:g} s, {machine()}\n", flush=True)
    head = (
        "| instance | n | best | reach gap | knapsack gap | LP bound | LP gap | rounds "
        "| closed | LP s |"
    )
    if args.exact is not None:
        head += " exact objective / bound | exact gap |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    rows = []
    for n, name, path, inst in files:
        rows.append(_one(n, name, path, inst, args))
    _summary(rows)
    for line in skipped:
        print(f"- skipped {line}")
    return 0


def _one(n: int, name: str, path: Path, inst: object, args: argparse.Namespace) -> dict[str, float]:
    ref = ea4op_score(path, inst)
    heur = gls.solve(inst, time_limit=2.0, seed=0)  # type: ignore[arg-type]
    best = max((ref - depot_score(inst)) if ref is not None else 0.0, heur.objective or 0.0)
    reach = reach_bound(inst)  # type: ignore[arg-type]
    knap = lp_bound.knapsack_bound(inst)  # type: ignore[arg-type]
    t = time.perf_counter()
    lp = lp_bound.lp_bound(inst, time_limit=args.time_limit)  # type: ignore[arg-type]
    took = time.perf_counter() - t
    for label, b in (("reach", reach), ("knapsack", knap), ("lp", lp.bound)):
        if b < best - 1e-9 * max(1.0, best):
            sys.exit(f"{name}: the {label} bound {b} is below a known path's {best}")
    row = {"n": n, "reach": _gap(reach, best), "knap": _gap(knap, best), "lp": _gap(lp.bound, best)}
    line = (
        f"| {name} | {n} | {best:g} | {100 * row['reach']:.1f} % | {100 * row['knap']:.1f} % "
        f"| {lp.bound:.1f} | {100 * row['lp']:.2f} % | {lp.rounds} "
        f"| {'yes' if lp.closed else 'no'} | {took:.1f} |"
    )
    if args.exact is not None:
        res = solve_exact(inst, args.exact)  # type: ignore[arg-type]
        gap = _gap(res.bound or 0.0, max(best, res.objective or 0.0))
        row["exact"] = gap
        line += f" {res.objective:g} / {res.bound:.1f} | {100 * gap:.2f} % |"
    print(line, flush=True)
    return row


def _summary(rows: list[dict[str, float]]) -> None:
    print()
    for lo, hi in ((0, 150), (151, 400)):
        group = [r for r in rows if lo <= r["n"] <= hi]
        if not group:
            continue
        med = {k: statistics.median(r[k] for r in group) for k in group[0] if k != "n"}
        text = ", ".join(f"{k} {100 * v:.2f} %" for k, v in med.items())
        print(f"- n = {lo}-{hi} ({len(group)} instances): median gap {text}")


if __name__ == "__main__":
    raise SystemExit(main())
