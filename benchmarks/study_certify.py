"""Certification at scale: the targets of ``figop certify`` (certify-and-sets issue).

Modes (each prints a Markdown table and the machine):

- ``collection``: every published set under ``instances/`` solved exactly again
  (``recertify``: the shipped certificates are not reused), the exact portfolio capped at
  ``--exact-time-limit`` seconds an instance, ``--workers`` processes; per set the wall
  time, the instances proved and the uncertified remainder with its worst gap.
- ``speedup``: the first ``--instances`` instances of ``--sets`` (default cave-v1), FIG-GLS
  and the exact portfolio, on 1 worker (in this process) with one thread a run, on 2 (a
  process pool) with one thread a run, and on 1 worker with both cores' threads a run,
  ``--repeats`` times side by side in rotating order; the median wall time of each, the
  time the runs themselves took, and the ratios.
- ``dask``: the first ``--instances`` instances of mine-v1 certified on the process pool
  and on ``--dask local``; per instance the proof, the best objective and the bound
  compared, and every heuristic row's objective and path.
- ``kill``: ``figop certify`` on the first ``--instances`` instances of cave-v1, killed
  (SIGKILL to its process group, workers included) ``--kills`` times at random moments
  and started again each time, against one uninterrupted run: one row per key, the same
  summary.

Usage::

    python benchmarks/study_certify.py collection --exact-time-limit 30 --workers 2
    python benchmarks/study_certify.py speedup --instances 100 --repeats 3 --sets cave-v1
    python benchmarks/study_certify.py dask --instances 50
    python benchmarks/study_certify.py kill --instances 40 --kills 3
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from _common import machine

from figop_opt.instance_set import MANIFEST
from figop_opt.orchestration.certify import ROWS, certify, summarize
from figop_opt.orchestration.sweep import RowStore

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"


def _files(sets: list[str], count: int) -> list[str]:
    out: list[str] = []
    for name in sets:
        manifest = json.loads((INSTANCES / name / MANIFEST).read_text())
        out += [str(INSTANCES / name / e["file"]) for e in manifest["instances"]]
    return out[:count]


def collection(exact_time_limit: float, workers: int, out: Path) -> None:
    print(f"machine: {machine()}; exact portfolio capped at {exact_time_limit:g} s an "
          f"instance, {workers} workers\n")  # fmt: skip
    print("| set | instances | n | proved | uncertified | worst gap % | wall min |")
    print("|---|---:|---|---:|---:|---:|---:|")
    total = 0.0
    counts = [0, 0]
    for folder in sorted(p.parent for p in INSTANCES.glob(f"*/{MANIFEST}")):
        t0 = time.perf_counter()
        s = certify(folder, [], out=out / folder.name, exact_time_limit=exact_time_limit,
                    workers=workers, recertify=True, progress=False)  # fmt: skip
        wall = time.perf_counter() - t0
        total += wall
        inst = list(s.instances.values())
        proved = sum(i["proved"] for i in inst)
        open_ = [i for i in inst if not i["proved"]]
        gaps = [
            (i["best_bound"] - i["best_objective"]) / i["best_bound"]
            for i in open_
            if i["best_bound"] and i["best_objective"] is not None
        ]
        ns = [i["n"] for i in inst]
        worst = f"{100 * max(gaps):.3f}" if gaps else "-"
        print(f"| {folder.name} | {len(inst)} | {min(ns)}-{max(ns)} | {proved} | "
              f"{len(open_)} | {worst} | {wall / 60:.1f} |", flush=True)  # fmt: skip
        counts[0] += len(inst)
        counts[1] += proved
    print(f"\n{counts[0]} instances, {counts[1]} proved, {counts[0] - counts[1]} "
          f"uncertified; {total / 60:.1f} min of wall time")  # fmt: skip


#: The configurations the speed-up mode compares: (label, workers, threads a run).
_CONFIGS = (("1 worker, 1 thread", 1, 1), ("2 workers, 1 thread", 2, 1),
            ("1 worker, 2 threads", 1, 2))  # fmt: skip


def speedup(count: int, repeats: int, exact_time_limit: float, out: Path, sets: list[str]) -> None:
    files = _files(sets, count)
    print(f"machine: {machine()}; {len(files)} instances ({', '.join(sets)}), gls and "
          f"the exact portfolio (at most {exact_time_limit:g} s), {repeats} repeats\n")  # fmt: skip
    walls: dict[str, list[float]] = {c[0]: [] for c in _CONFIGS}
    busy: dict[str, list[float]] = {c[0]: [] for c in _CONFIGS}
    # Untimed: compile (or load) the kernels, so that no configuration pays for it.
    certify(files[:1], ["gls"], out=out / "warm", exact_time_limit=exact_time_limit,
            workers=1, progress=False, report=False)  # fmt: skip
    for r in range(repeats):
        order = _CONFIGS[r % len(_CONFIGS) :] + _CONFIGS[: r % len(_CONFIGS)]  # rotate
        for label, workers, threads in order:
            work = out / f"r{r}-w{workers}-t{threads}"
            shutil.rmtree(work, ignore_errors=True)
            t0 = time.perf_counter()
            certify(files, ["gls"], out=work, exact_time_limit=exact_time_limit,
                    workers=workers, threads=threads, progress=False, report=False)  # fmt: skip
            walls[label].append(time.perf_counter() - t0)
            busy[label].append(sum(row["wall"] for row in RowStore(work / ROWS).rows()))
            print(f"repeat {r}: {label}: {walls[label][-1]:.1f} s "
                  f"(runs {busy[label][-1]:.1f} s)", flush=True)  # fmt: skip
    med = {k: statistics.median(v) for k, v in walls.items()}
    print("\n| configuration | median wall s | runs' own s (median) | walls |\n|---|---:|---:|---|")
    for label, *_ in _CONFIGS:
        runs = ", ".join(f"{t:.1f}" for t in walls[label])
        print(f"| {label} | {med[label]:.1f} | {statistics.median(busy[label]):.1f} | {runs} |")
    one, two, wide = (med[c[0]] for c in _CONFIGS)
    print(f"\nspeed-up of 2 workers over 1, one thread a run: {one / two:.2f}x")
    print(f"speed-up of 2 workers (1 thread) over 1 worker given both threads: {wide / two:.2f}x")


def _certificates(rows: list[dict[str, Any]]) -> dict[str, tuple[bool, float | None]]:
    s = summarize(rows)
    return {k: (v["proved"], v["best_objective"]) for k, v in s.instances.items()}


def _close(x: float | None, y: float | None) -> bool:
    return x is not None and y is not None and abs(x - y) <= 1e-9 * max(1.0, abs(x))


def dask_vs_pool(count: int, exact_time_limit: float, out: Path) -> None:
    files = _files(["mine-v1"], count)
    print(f"machine: {machine()}; {len(files)} instances of mine-v1, gls and greedy and "
          f"the exact portfolio (at most {exact_time_limit:g} s)\n")  # fmt: skip
    rows = {}
    walls = {}
    for how in ("pool", "dask"):
        work = out / how
        shutil.rmtree(work, ignore_errors=True)
        t0 = time.perf_counter()
        certify(files, ["gls", "greedy"], out=work, exact_time_limit=exact_time_limit,
                workers=2, dask="local" if how == "dask" else None, progress=False,
                report=False)  # fmt: skip
        walls[how] = time.perf_counter() - t0
        rows[how] = RowStore(work / ROWS).rows()
    a, b = _certificates(rows["pool"]), _certificates(rows["dask"])
    same_proof = sum(a[k][0] == b[k][0] for k in a)
    same_obj = sum(
        a[k][1] is not None
        and b[k][1] is not None
        and abs(a[k][1] - b[k][1]) <= 1e-9 * max(1, abs(a[k][1]))
        for k in a
    )
    heur = {
        how: {r["key"]: (r["objective"], r["path"]) for r in rs if not r["exact"]}
        for how, rs in rows.items()
    }
    same_heur = sum(heur["pool"][k] == heur["dask"].get(k) for k in heur["pool"])
    print("| | pool | dask local |\n|---|---:|---:|")
    print(f"| rows | {len(rows['pool'])} | {len(rows['dask'])} |")
    print(f"| wall s | {walls['pool']:.1f} | {walls['dask']:.1f} |")
    print(f"\nsame proof: {same_proof}/{len(a)}; same best objective: {same_obj}/{len(a)}")
    print(f"heuristic rows, same objective and path: {same_heur}/{len(heur['pool'])}")


def _command(folder: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "figop_opt.cli", "certify", str(folder),
            "--solver", "gls,greedy", "--exact-time-limit", "30", "--workers", "2",
            "--out", str(out)]  # fmt: skip


def kill(count: int, kills: int, seed: int, out: Path) -> None:
    files = _files(["cave-v1"], count)
    folder = out / "set"
    shutil.rmtree(out, ignore_errors=True)
    folder.mkdir(parents=True)
    for f in files:
        shutil.copy(f, folder / Path(f).name)
    spec = folder / "*.json"
    print(f"machine: {machine()}; {len(files)} instances of cave-v1, gls and greedy and the "
          f"exact portfolio, 2 workers; {kills} kills\n")  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    t0 = time.perf_counter()
    subprocess.run(_command(spec, out / "whole"), check=True, env=env, capture_output=True)
    whole = time.perf_counter() - t0
    rng = random.Random(seed)
    moments = []
    for _ in range(kills):
        moment = rng.uniform(2.0, max(3.0, 0.8 * whole / (kills + 1)))
        p = subprocess.Popen(_command(spec, out / "killed"), env=env, start_new_session=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        try:
            p.wait(timeout=moment)
            moments.append(f"{moment:.1f} s (ended before)")
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            moments.append(f"{moment:.1f} s")
    subprocess.run(_command(spec, out / "killed"), check=True, env=env, capture_output=True)
    raw = (out / "killed" / ROWS).read_text().splitlines()
    keys = Counter(json.loads(line)["key"] for line in raw if line.strip())
    rows_w, rows_k = RowStore(out / "whole" / ROWS).rows(), RowStore(out / "killed" / ROWS).rows()
    expected = {r["key"] for r in rows_w}
    sw, sk = summarize(rows_w), summarize(rows_k)

    def table(s: Any) -> list[tuple[Any, ...]]:
        return [
            (r["solver"], r["instances"], r["proved"], r["hits"], r["mean_gap"]) for r in s.table
        ]

    print(f"uninterrupted run: {whole:.1f} s, {len(rows_w)} rows; kills at {', '.join(moments)}")
    print(f"killed-and-resumed store: {len(raw)} lines, {len(keys)} keys, "
          f"{sum(c > 1 for c in keys.values())} keys twice, "
          f"{len(expected - set(keys))} missing, {len(set(keys) - expected)} extra")  # fmt: skip
    print(f"summary tables equal: {table(sw) == table(sk)}")
    print(f"proofs equal: {_certificates(rows_w) == _certificates(rows_k)}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("mode", choices=("collection", "speedup", "dask", "kill"))
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--kills", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sets", default="cave-v1", help="speedup: comma-separated sets")
    parser.add_argument("--exact-time-limit", type=float, default=30.0)
    parser.add_argument("--out", default=None, help="work folder (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="study-certify-"))
    if args.mode == "collection":
        collection(args.exact_time_limit, args.workers, out)
    elif args.mode == "speedup":
        speedup(args.instances, args.repeats, args.exact_time_limit, out, args.sets.split(","))
    elif args.mode == "dask":
        dask_vs_pool(args.instances, args.exact_time_limit, out)
    else:
        kill(args.instances, args.kills, args.seed, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
