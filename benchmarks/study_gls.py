"""Solution-quality studies of FIG-GLS and its baselines (heuristics issue).

Protocol, per mode (default params, seed 0, one run per instance unless stated):

- ``quality``: ``figop random`` instances (``random_euclidean``, Logistic(1, 50, 10),
  free end), n in 8, 10, ..., 20, budgets 150 and 250, seeds 0..S-1 (S = 36 gives 504).
  FIG-GLS, OP-GLS and EXP-GLS each on the instance with *its own* F, against the DP's
  proven optimum of that instance.  Gap = (optimum - objective) / optimum; "optimal"
  means a gap under 1e-6.
- ``classic``: the published sets ``tsiligirides-v1`` and ``chao-v1`` (every Tsiligirides
  and Chao file; F = 1, open path from point 1 to point 2), FIG-GLS certified against
  their stored proven optima with :func:`figop_opt.orchestration.certify.certify`.
- ``oplib``: OPLib gen1..gen3 (closed tour, TSPLIB rounding): GLS's score (objective
  plus the depot's score, as OPLib counts it) against the EA4OP score, with a 2 s limit.
- ``routing``: ``figop random`` n = 20, 50, 100 (budget 150 and 250, seeds 0..S-1):
  FIG-GLS and the OR-Tools routing formulation under the same time limit.
- ``anytime``: ``figop random`` n = 50, 100, 200 (budgets 150 and 250, seeds
  0..S-1): FIG-GLS's default run (its time and gap), FIG-GLS with ``until_limit`` at
  each time limit, and the OP baseline, against the best known: the best of every run
  of the study and of ``until_limit`` runs of ``--reference`` seconds on seeds 0-2.
  Then the default run at n = 400.
- ``scatter``: ``figop random`` n = 50, 100, 200 (budgets 150 and 250, seeds
  0..S-1): ``until_limit`` with ``scatter_fraction`` 0 against 0.1, at the default
  run's iterations plus each of ``--extra`` (iteration limits: no clock decides).

Usage::

    python benchmarks/study_gls.py quality --seeds 36
    python benchmarks/study_gls.py classic
    python benchmarks/study_gls.py oplib
    python benchmarks/study_gls.py routing --seeds 10 --time-limit 2
    python benchmarks/study_gls.py anytime --seeds 5 --limits 0.1,0.2,1,2 --reference 10
    python benchmarks/study_gls.py scatter --seeds 6 --extra 300,1500
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from _common import BUDGETS, OP_DATA, depot_score, ea4op_score, machine, shaped

from figop_opt import Constant, Exponential, evaluate
from figop_opt.frontload import PAPER_FIG
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import gls, op
from figop_opt.io import read_instance
from figop_opt.models import dp, routing
from figop_opt.orchestration.certify import certify

TINY = 1e-6
INSTANCES = Path(__file__).resolve().parents[1] / "instances"


def _gap(opt: float, obj: float) -> float:
    return 0.0 if opt <= 0 else max(0.0, (opt - obj) / opt)


def quality(
    seeds: int,
    sizes: list[int],
    methods: list[str],
    params: dict[str, object] | None = None,
    cache: Path | None = None,
) -> None:
    families = {
        "FIG-GLS": PAPER_FIG,
        "OP-GLS": Constant(),
        "EXP-GLS": Exponential(0.7, 50.0),
    }
    families = {k: v for k, v in families.items() if k in methods}
    rows: dict[str, list[tuple[float, float]]] = {k: [] for k in families}
    per_n: dict[tuple[str, int], list[float]] = {}
    worst: list[tuple[float, str, int, float, int]] = []
    count = 0
    # The DP's proven optima, kept between runs when a cache file is given.
    optima: dict[str, float] = {}
    if cache is not None and cache.exists():
        optima = json.loads(cache.read_text())
    for n in sizes:
        for budget in (150.0, 250.0):
            for seed in range(seeds):
                base = random_euclidean(n, seed=seed, budget=budget)
                count += 1
                for name, f in families.items():
                    inst = base.replace(frontload=f)
                    key = f"{name}/{n}/{budget:g}/{seed}"
                    if key not in optima:
                        ref = dp.solve(inst, time_limit=600)
                        assert ref.is_optimal and ref.objective is not None
                        optima[key] = ref.objective
                    opt = optima[key]
                    t0 = time.perf_counter()
                    res = gls.solve(inst, params=params or None)
                    wall = time.perf_counter() - t0
                    assert evaluate(inst, res.path).feasible
                    assert res.objective <= opt * (1 + 1e-9) + 1e-9
                    g = _gap(opt, res.objective)
                    rows[name].append((g, wall))
                    if g >= TINY:
                        worst.append((g, name, n, budget, seed))
                    per_n.setdefault((name, n), []).append(g)
    if cache is not None:
        cache.write_text(json.dumps(optima))
    print(f"machine: {machine()}; GLS params {params or 'default'}")
    print(f"{count} instances (n {sizes}, budgets 150/250, seeds 0..{seeds - 1})\n")
    print("| method | instances | optimal | mean gap | worst gap | median time | max time |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, vals in rows.items():
        g = np.array([v[0] for v in vals])
        t = np.array([v[1] for v in vals])
        print(
            f"| {name} | {len(g)} | {100 * np.mean(g < TINY):.1f} % | {100 * g.mean():.4f} % | "
            f"{100 * g.max():.2f} % | {1e3 * np.median(t):.1f} ms | {1e3 * t.max():.0f} ms |"
        )
    print("\nOptimal share per n:")
    print("| method | " + " | ".join(f"n={n}" for n in sizes) + " |")
    print("|---|" + "---:|" * len(sizes))
    for name in families:
        cells = [f"{100 * np.mean(np.array(per_n[(name, n)]) < TINY):.0f} %" for n in sizes]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\nLargest gaps (method, n, budget, seed):")
    for g, name, n, budget, seed in sorted(worst, reverse=True)[:8]:
        print(f"- {name} n={n} budget={budget:g} seed={seed}: {100 * g:.2f} %")


def classic(work: Path, workers: int | None) -> None:
    """FIG-GLS on the published classic sets, certified against their certificates (every
    Tsiligirides and Chao optimum is proved in ``solutions.json``) by ``figop certify``'s
    machinery: a resumable store in ``work``, a process pool."""
    print(f"machine: {machine()}; FIG-GLS at its default\n")
    print("| set | budgets | proved | GLS equal | worst gap % | median s |")
    print("|---|---:|---:|---:|---:|---:|")
    tot = [0, 0, 0]
    for name in ("tsiligirides-v1", "chao-v1"):
        summary = certify(INSTANCES / name, ["gls"], out=work / name, exact=None,
                          workers=workers, report=False)  # fmt: skip
        row = next(r for r in summary.table if r["solver"].startswith("gls"))
        worst = "-" if row["worst_gap"] is None else f"{100 * row['worst_gap']:.3f}"
        print(f"| {name} | {row['instances']} | {row['proved']} | {row['hits']} of "
              f"{row['proved']} | {worst} | {row['median_s']:.3f} |")  # fmt: skip
        tot = [tot[0] + row["instances"], tot[1] + row["proved"], tot[2] + row["hits"]]
    print(f"| all | {tot[0]} | {tot[1]} | {tot[2]} of {tot[1]} | | |")


def oplib(limit: float, params: dict[str, object], folder: str = "OPLib", seeds: int = 1) -> None:
    print(f"machine: {machine()}, {folder}, params {params}, seeds 0-{seeds - 1}\n")
    print("| instance | n | EA4OP score | GLS score (per seed) | gap | GLS s |")
    print("|---|---:|---:|---:|---:|---:|")
    gaps, times = [], []
    for gen in ("gen1", "gen2", "gen3"):
        for f in sorted((OP_DATA / folder / gen).glob("*.oplib")):
            inst = read_instance(f)
            ref = ea4op_score(f, inst)
            if ref is None:
                raise FileNotFoundError(f"no EA4OP solution for {f.name}")
            depot = depot_score(inst)
            scores = []
            for seed in range(seeds):
                t0 = time.perf_counter()
                res = gls.solve(inst, time_limit=limit, params=params, seed=seed)
                times.append(time.perf_counter() - t0)
                scores.append(res.objective + depot)
                gaps.append((ref - scores[-1]) / ref)
            g = statistics.mean(gaps[-seeds:])
            shown = ", ".join(f"{v:g}" for v in scores)
            print(f"| {f.stem} | {inst.n} | {ref:g} | {shown} | {100 * g:.2f} % | "
                  f"{statistics.median(times[-seeds:]):.2f} |")  # fmt: skip
    wins = sum(g < -1e-9 for g in gaps)
    losses = sum(g > 1e-9 for g in gaps)
    print(
        f"\nagainst EA4OP: {wins} wins, {len(gaps) - wins - losses} ties, {losses} losses; "
        f"{len(gaps)} instances: mean gap {100 * statistics.mean(gaps):.3f} %, "
        f"worst {100 * max(gaps):.2f} %, best {100 * min(gaps):.2f} %, "
        f"median time {statistics.median(times):.2f} s, max {max(times):.2f} s"
    )


def versus_routing(seeds: int, limit: float) -> None:
    print(f"machine: {machine()}\n")
    print("| n | instances | GLS >= routing | GLS better | mean GLS - routing | GLS median s |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in (20, 50, 100):
        ge = better = 0
        diffs, times = [], []
        total = 0
        for budget in (150.0, 250.0):
            for seed in range(seeds):
                inst = random_euclidean(n, seed=seed, budget=budget)
                t0 = time.perf_counter()
                res = gls.solve(inst, time_limit=limit)
                times.append(time.perf_counter() - t0)
                ref = routing.solve(inst, time_limit=limit)
                other = ref.objective if ref.objective is not None else 0.0
                total += 1
                ge += res.objective >= other - 1e-9 * max(1.0, other)
                better += res.objective > other + 1e-9 * max(1.0, other)
                diffs.append(res.objective - other)
        print(
            f"| {n} | {total} | {ge} ({100 * ge / total:.0f} %) | {better} | "
            f"{statistics.mean(diffs):+.3f} | {statistics.median(times):.3f} |"
        )


def anytime(
    seeds: int,
    sizes: list[int],
    limits: list[float],
    reference: float,
    shape: str = "uniform",
    first_seed: int = 0,
) -> None:
    print(f"machine: {machine()}, shape {shape}\n")
    gls.warm_up()
    until = {"until_limit": True}
    rows: list[dict[str, object]] = []
    budgets = BUDGETS[shape]
    count = seeds * (2 // len(budgets))  # as many instances per size for either shape
    for n in sizes:
        for budget in budgets:
            for seed in range(first_seed, first_seed + count):
                inst = shaped(shape, n, budget, seed)
                default = gls.solve(inst)
                row: dict[str, object] = {
                    "n": n, "budget": budget, "seed": seed,
                    "default": default.objective, "default_s": default.runtime,
                    "op": op.solve(inst).objective,
                }  # fmt: skip
                for limit in limits:
                    row[f"t{limit:g}"] = gls.solve(inst, time_limit=limit, params=until).objective
                ref = [
                    gls.solve(inst, time_limit=reference, seed=s, params=until) for s in range(3)
                ]
                values = [v for k, v in row.items() if k in ("default", "op") or k[0] == "t"]
                row["best"] = max([*(float(v) for v in values), *(r.objective for r in ref)])  # type: ignore[arg-type]
                rows.append(row)
                print(json.dumps(row), flush=True)
    print("\n| n | default: mean gap | worst | median s | max s |"
          + "".join(f" {limit:g} s: mean | worst |" for limit in limits)
          + " OP above default |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|" + "---:|---:|" * len(limits) + "---:|")
    for n in sizes:
        mine = [r for r in rows if r["n"] == n]

        def gaps(key: str, rs: list[dict[str, object]] = mine) -> list[float]:
            return [100 * _gap(float(r["best"]), float(r[key])) for r in rs]  # type: ignore[arg-type]

        secs = [float(r["default_s"]) for r in mine]  # type: ignore[arg-type]
        cells = [
            f"{statistics.mean(gaps('default')):.2f} %", f"{max(gaps('default')):.2f} %",
            f"{statistics.median(secs):.2f}", f"{max(secs):.2f}",
        ]  # fmt: skip
        for limit in limits:
            g = gaps(f"t{limit:g}")
            cells += [f"{statistics.mean(g):.2f} %", f"{max(g):.2f} %"]
        above = [r for r in mine if float(r["op"]) > float(r["default"]) * (1 + 1e-9)]  # type: ignore[arg-type]
        worst = max((100 * _gap(float(r["op"]), float(r["default"])) for r in above), default=0.0)  # type: ignore[arg-type]
        cells.append(f"{len(above)} of {len(mine)} (by <= {worst:.2f} %)")
        print(f"| {n} | " + " | ".join(cells) + " |")
    worse = [
        (r["n"], r["budget"], r["seed"], limit)
        for r in rows
        for limit in limits
        if limit >= float(r["default_s"]) and float(r[f"t{limit:g}"]) < float(r["default"]) - 1e-9  # type: ignore[arg-type]
    ]
    print(f"\nuntil_limit below the default run at a limit past its time: {worse or 'never'}")
    for budget in budgets:
        secs = [gls.solve(shaped(shape, 400, budget, s)).runtime for s in range(3)]
        print(f"n = 400, budget {budget:g}: default run {statistics.median(secs):.2f} s median "
              f"(seeds 0-2: {', '.join(f'{t:.2f}' for t in secs)})")  # fmt: skip


def scatter(seeds: int, extra: list[int]) -> None:
    print(f"machine: {machine()}\n")
    gls.warm_up()
    wins = {e: 0 for e in extra}
    losses = {e: 0 for e in extra}
    diffs: dict[int, list[float]] = {e: [] for e in extra}
    for n in (50, 100, 200):
        for budget in (150.0, 250.0):
            for seed in range(seeds):
                inst = random_euclidean(n, seed=seed, budget=budget)
                done = int(gls.solve(inst).stats["iterations"])
                row = []
                for e in extra:
                    off, on = (
                        gls.solve(
                            inst, max_iterations=done + e,
                            params={"until_limit": True, "scatter_fraction": f},
                        ).objective
                        for f in (0.0, 0.1)
                    )  # fmt: skip
                    wins[e] += on > off + 1e-9 * abs(off)
                    losses[e] += on < off - 1e-9 * abs(off)
                    diffs[e].append((on - off) / off)
                    row.append(f"+{e}: {off:.3f} / {on:.3f}")
                print(n, budget, seed, "  ".join(row), flush=True)
    for e in extra:
        print(
            f"default + {e} iterations: scatter_fraction 0.1 better on {wins[e]}, worse on "
            f"{losses[e]} of {len(diffs[e])}; mean {100 * statistics.mean(diffs[e]):+.3f} %"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    q = sub.add_parser("quality")
    q.add_argument("--seeds", type=int, default=36)
    q.add_argument("--sizes", default="8,10,12,14,16,18,20")
    q.add_argument("--methods", default="FIG-GLS,OP-GLS,EXP-GLS")
    q.add_argument("--params", default="{}", help="GLS params as JSON")
    q.add_argument("--dp-cache", type=Path, default=None, help="JSON of the DP optima")
    c = sub.add_parser("classic")
    c.add_argument("--work", type=Path, default=Path("study-gls-classic"), help="the stores")
    c.add_argument("--workers", type=int, default=None)
    o = sub.add_parser("oplib")
    o.add_argument("--time-limit", type=float, default=2.0)
    o.add_argument("--params", default="{}", help="GLS params as JSON")
    o.add_argument("--folder", default="OPLib", choices=("OPLib", "OPLib-large"),
                   help="OPLib: n = 48-101 (27); OPLib-large: n = 200-400 (39)")  # fmt: skip
    o.add_argument("--seeds", type=int, default=1)
    a = sub.add_parser("anytime")
    a.add_argument("--seeds", type=int, default=5)
    a.add_argument("--sizes", default="50,100,200")
    a.add_argument("--limits", default="0.1,0.2,1,2")
    a.add_argument("--reference", type=float, default=10.0, help="seconds of each reference run")
    a.add_argument("--shape", default="uniform", choices=tuple(BUDGETS))
    a.add_argument("--first-seed", type=int, default=0, help="instance seeds from this one")
    sc = sub.add_parser("scatter")
    sc.add_argument("--seeds", type=int, default=6)
    sc.add_argument("--extra", default="300,1500", help="iterations past the default run")
    r = sub.add_parser("routing")
    r.add_argument("--seeds", type=int, default=10)
    r.add_argument("--time-limit", type=float, default=2.0)
    args = parser.parse_args()
    if args.mode == "quality":
        quality(
            args.seeds,
            [int(x) for x in args.sizes.split(",")],
            args.methods.split(","),
            json.loads(args.params),
            args.dp_cache,
        )
    elif args.mode == "classic":
        classic(args.work, args.workers)
    elif args.mode == "anytime":
        anytime(
            args.seeds,
            [int(x) for x in args.sizes.split(",")],
            [float(x) for x in args.limits.split(",")],
            args.reference,
            args.shape,
            args.first_seed,
        )
    elif args.mode == "scatter":
        scatter(args.seeds, [int(x) for x in args.extra.split(",")])
    elif args.mode == "oplib":
        oplib(args.time_limit, json.loads(args.params), args.folder, args.seeds)
    else:
        versus_routing(args.seeds, args.time_limit)
    return 0


if __name__ == "__main__":
    sys.exit(main())
