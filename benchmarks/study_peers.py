"""Study: the package's solvers against their peers at equal time limits, in one run.

Every method runs on every instance at every time limit, side by side in one process
(the machine's load is the same for all), and every path is scored by
:func:`figop_opt.evaluate` on the instance's true ``F``:

- ``FIG-GLS``: ``gls.solve`` with its default parameters, the limit a cap (it stops by
  itself when its search ends);
- ``FIG-GLS until``: the same with ``until_limit`` (the default run, then restarts
  from the best until the limit);
- ``routing``: the package's OR-Tools formulation (``figop_opt.models.routing``);
- ``OR-Tools plain``: a prize-collecting routing model as the OR-Tools guide builds one
  (``benchmarks/_peers.py``);
- ``PyVRP``: PyVRP's prize-collecting model, when it is installed
  (``pip install -e ".[bench]"``).

The reference of an instance is the best of its set's certificate
(``instances/SET/solutions.json``, proved optima for the classic sets and random-v1)
and of every run here; a *hit* is a gap below 1e-9.  Writes ``peers.csv`` (a row per
run), ``table.md`` and ``profile.png`` (a performance profile per limit: the share of
instances within a gap) to ``--out``.

``--random 50,100,200`` adds generated FIG-OP instances (``figop random``, budgets 150
and 250, ``--seeds``), whose reference is the best run: the sizes where FIG-GLS's
quality at a robot's replanning budget (0.1 s) is measured.  ``--shape clustered``
draws them shaped as a robot's (``figop random --shape clustered``, budget 200).

A run writes ``peers.csv`` after every instance; ``--resume`` keeps its rows and runs
only the instances, limits and methods they lack (the same command line again after an
interruption).  The kept rows take their set's certificate as it is now, so a resumed
run with nothing left to run re-scores the study against the best known paths.

Run:  python benchmarks/study_peers.py --out peers
      python benchmarks/study_peers.py --limits 1 --every 2 --out peers-quick
      python benchmarks/study_peers.py --sets "" --random 50,100,200 --limits 0.1,1,5
      python benchmarks/study_peers.py --sets "" --random 50,100,200 --shape clustered \
          --seeds 0,1,2,3,4,5 --out peers-clustered
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _common import BUDGETS, machine, median, shaped
from _peers import ortools_plain, pyvrp_available, pyvrp_solve

from figop_opt import Instance, evaluate
from figop_opt.heuristics import gls
from figop_opt.io import read_instance
from figop_opt.models import routing

ROOT = Path(__file__).resolve().parents[1] / "instances"
SETS = ("tsiligirides-v1", "chao-v1", "oplib-v1", "random-v1", "generated")


def _gls(inst: Instance, seconds: float) -> list[int] | None:
    return gls.solve(inst, time_limit=seconds).path


def _gls_until(inst: Instance, seconds: float) -> list[int] | None:
    return gls.solve(inst, time_limit=seconds, params={"until_limit": True}).path


def _routing(inst: Instance, seconds: float) -> list[int] | None:
    return routing.solve(inst, time_limit=seconds).path


def methods() -> dict[str, Callable[[Instance, float], list[int] | None]]:
    found: dict[str, Callable[[Instance, float], list[int] | None]] = {
        "FIG-GLS": _gls,
        "FIG-GLS until": _gls_until,
        "routing": _routing,
        "OR-Tools plain": ortools_plain,
    }
    if pyvrp_available():
        found["PyVRP"] = pyvrp_solve
    return found


def load(name: str, every: int) -> list[tuple[str, Instance, float]]:
    certs = json.loads((ROOT / name / "solutions.json").read_text())
    out = []
    for i, (file, rec) in enumerate(sorted(certs.items())):
        if i % every == 0:
            out.append((file, read_instance(ROOT / name / file), float(rec["objective"])))
    return out


def generated(
    sizes: list[int], seeds: list[int], shape: str = "uniform"
) -> list[tuple[str, Instance, float]]:
    """Generated FIG-OP instances (free end) of the given sizes, as the anytime study
    draws them (``_common.shaped``: ``figop random``, budgets 150 and 250, or ``figop
    random --shape clustered``, budget 200, asymmetric costs on odd seeds); they have
    no certificate (reference: the best run)."""
    prefix = {"uniform": "rand", "clustered": "clus"}[shape]
    return [
        (f"{prefix}-n{n:03d}-b{budget:g}-s{seed}", shaped(shape, n, budget, seed), 0.0)
        for n in sizes
        for budget in BUDGETS[shape]
        for seed in seeds
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sets", default=",".join(SETS[:-1]), help="instance sets under instances/")
    ap.add_argument("--limits", default="0.1,1,5", help="time limits in seconds")
    ap.add_argument("--every", type=int, default=1, help="every k-th instance of each set")
    ap.add_argument("--methods", default=None, help="a subset of the methods, by name")
    ap.add_argument("--out", default="peers", help="output folder")
    ap.add_argument("--random", default="", help="also generated FIG-OP sizes, e.g. 50,100,200")
    ap.add_argument("--seeds", default="0,1,2", help="seeds of the generated instances")
    ap.add_argument("--shape", default="uniform", choices=("uniform", "clustered"),
                    help="the generated instances' shape")  # fmt: skip
    ap.add_argument("--resume", action="store_true", help="keep --out's rows, run the rest")
    args = ap.parse_args(argv)
    limits = [float(x) for x in args.limits.split(",")]
    run = methods()
    if args.methods:
        run = {k: v for k, v in run.items() if k in args.methods.split(",")}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = _kept(out / "peers.csv") if args.resume else []
    have = {(r["set"], r["instance"], r["limit"], r["method"]) for r in rows}
    print(f"# machine: {machine()}", flush=True)
    gls.warm_up()  # FIG-GLS's compiled kernels load off the clock (0.5 s on a first call)
    sets = [(name, load(name, args.every)) for name in args.sets.split(",") if name]
    if args.random:
        sizes = [int(x) for x in args.random.split(",")]
        seeds = [int(x) for x in args.seeds.split(",")]
        sets.append(("generated", generated(sizes, seeds, args.shape)))
    certs = {(name, file): cert for name, items in sets for file, _, cert in items}
    for r in rows:  # a certificate may have improved since the rows were written
        r["certificate"] = certs.get((str(r["set"]), str(r["instance"])), r["certificate"])
    for name, items in sets:
        for file, inst, cert in items:
            if all((name, file, lim, m) in have for lim in limits for m in run):
                continue
            for limit in limits:
                for method, solve in run.items():
                    if (name, file, limit, method) in have:
                        continue
                    t0 = time.perf_counter()
                    path = solve(inst, limit)
                    seconds = time.perf_counter() - t0
                    ev = evaluate(inst, path) if path is not None else None
                    if ev is not None and not ev.feasible:
                        raise AssertionError(f"{method} returned an infeasible path on {file}")
                    rows.append({"set": name, "instance": file, "limit": limit,
                                 "method": method, "objective": ev.objective if ev else 0.0,
                                 "seconds": seconds, "certificate": cert})  # fmt: skip
            _write(rows, out / "peers.csv")  # after each instance: a long run keeps its rows
            print(f"{name} {file} done", file=sys.stderr, flush=True)
    if not rows:
        print("study_peers: no instances selected (--sets, --every, --random)", file=sys.stderr)
        return 2
    _write(rows, out / "peers.csv")  # the gaps, also when every row was kept
    table = _table(rows, machine())
    (out / "table.md").write_text(table)
    print(table)
    _profile(rows, limits, list(run), out / "profile.png")
    return 0


def _kept(path: Path) -> list[dict[str, object]]:
    """The rows of an earlier run's ``peers.csv`` (none if there is no such file)."""
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        rows: list[dict[str, object]] = []
        for r in csv.DictReader(fh):
            rows.append({"set": r["set"], "instance": r["instance"], "limit": float(r["limit"]),
                         "method": r["method"], "objective": float(r["objective"]),
                         "seconds": float(r["seconds"]),
                         "certificate": float(r["certificate"])})  # fmt: skip
    return rows


def _write(rows: list[dict[str, object]], path: Path) -> None:
    """Give every row its gap against its instance's reference (the certificate and
    every run so far) and write them all to ``path``, atomically."""
    ref: dict[tuple[str, str], float] = {}
    for r in rows:
        key = (str(r["set"]), str(r["instance"]))
        ref[key] = max(ref.get(key, 0.0), float(r["objective"]), float(r["certificate"]))  # type: ignore[arg-type]
    for r in rows:
        best = ref[(str(r["set"]), str(r["instance"]))]
        r["gap"] = 0.0 if best <= 0 else max(0.0, (best - float(r["objective"])) / best)  # type: ignore[arg-type]
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def _table(rows: list[dict[str, object]], where: str) -> str:
    lines = [f"Machine: {where}", "",
             "| set | limit (s) | method | instances | hits | mean gap | worst gap | median s |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]  # fmt: skip
    keys = sorted({(str(r["set"]), float(r["limit"]), str(r["method"])) for r in rows},  # type: ignore[arg-type]
                  key=lambda k: (SETS.index(k[0]) if k[0] in SETS else 99, k[1], k[2]))  # fmt: skip
    for s, limit, method in keys:
        mine = [r for r in rows if (r["set"], r["limit"], r["method"]) == (s, limit, method)]
        gaps = [float(r["gap"]) for r in mine]  # type: ignore[arg-type]
        secs = [float(r["seconds"]) for r in mine]  # type: ignore[arg-type]
        lines.append(
            f"| {s} | {limit:g} | {method} | {len(mine)} | {sum(g < 1e-9 for g in gaps)} | "
            f"{100 * float(np.mean(gaps)):.2f} % | {100 * max(gaps):.2f} % | {median(secs):.2f} |"
        )
    return "\n".join(lines) + "\n"


def _profile(rows: list[dict[str, object]], limits: list[float], names: list[str],
             path: Path) -> None:  # fmt: skip
    from figop_opt.plot import figure, save

    fig = figure(width=4.0 * len(limits), height=3.2)
    axes = np.atleast_1d(fig.subplots(1, len(limits), sharey=True))
    taus = np.concatenate(([0.0], np.geomspace(1e-4, 0.5, 200)))
    for ax, limit in zip(axes, limits, strict=True):
        for method in names:
            gaps = np.array([float(r["gap"]) for r in rows  # type: ignore[arg-type]
                             if r["limit"] == limit and r["method"] == method])  # fmt: skip
            if gaps.size:
                ax.step(100 * taus, [(gaps <= t + 1e-12).mean() for t in taus], where="post",
                        label=method)  # fmt: skip
        ax.set_xscale("symlog", linthresh=0.01)
        ax.set_xlabel("gap to the best known (%)")
        ax.set_title(f"{limit:g} s")
        ax.set_ylim(0, 1.02)
    axes[0].set_ylabel("share of instances within the gap")
    axes[-1].legend(loc="lower right")
    save(fig, path)


if __name__ == "__main__":
    raise SystemExit(main())
