"""Speed of the world model (issue 5's targets), measured on whole missions.

Protocol
--------
``episode``: nearest-frontier missions of 1800 s on the default maze (100 x 100 m,
0.2 m/cell) for the given seeds.  Per planning episode, the world-update time is the
sensing and map updates of the motion steps since the previous episode (one scan per
second of driving, two per 2 s replanning period) plus the refresh (frontier segments,
frontier nodes, DBSCAN clusters) and the instance build (multi-fidelity cost matrix).
Reported: median and 90th percentile over all episodes, and medians by cluster count.
Target: median <= 200 ms with up to 40 clusters.

``mission``: wall time of the same 30-minute missions.  Target: <= 120 s.

``scale``: the per-episode world-update time on subways and mines of growing length
(150 to 1000 m), 600 s missions, next to the default maze in the same run.
Target: 1 km within 2x of the default maze.

Usage: ``python benchmarks/study_world.py episode|mission|scale [--seeds 0,1,2]``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from figop_opt.world import GridMap, maze, mine, subway
from figop_opt.world.mission import MissionTrace, run_mission


def _episode_times(trace: MissionTrace) -> tuple[np.ndarray, np.ndarray]:
    eps = trace.episodes[1:]  # the first has no motion steps before it
    total = np.asarray([e.sense_time + e.update_time for e in eps])
    clusters = np.asarray([e.clusters for e in eps])
    return total, clusters


def _timed(
    grid: GridMap, duration: float, seed: int
) -> tuple[np.ndarray, np.ndarray, float, MissionTrace]:
    t0 = time.perf_counter()
    trace = run_mission(grid, duration=duration, seed=seed)
    wall = time.perf_counter() - t0
    total, clusters = _episode_times(trace)
    return total, clusters, wall, trace


def _row(
    name: str, total: np.ndarray, clusters: np.ndarray, wall: float, trace: MissionTrace
) -> str:
    share = 100 * trace.final_free_coverage / trace.reachable_area
    return (
        f"| {name} | {len(total)} | {1000 * np.median(total):.1f} | "
        f"{1000 * np.percentile(total, 90):.1f} | {clusters.max()} | {wall:.1f} | "
        f"{share:.1f} | {trace.end_reason} |"
    )


HEADER = (
    "| map | episodes | median ms | p90 ms | max clusters | mission wall s | covered % | end |\n"
    "|---|---|---|---|---|---|---|---|"
)


def episode_and_mission(seeds: list[int]) -> None:
    print(HEADER)
    all_t, all_c, walls = [], [], []
    for seed in seeds:
        grid = maze(seed)
        total, clusters, wall, trace = _timed(grid, 1800.0, seed)
        all_t.append(total)
        all_c.append(clusters)
        walls.append(wall)
        print(_row(f"maze seed {seed}", total, clusters, wall, trace), flush=True)
    t, c = np.concatenate(all_t), np.concatenate(all_c)
    print(
        f"\nall episodes: median {1000 * np.median(t):.1f} ms, "
        f"p90 {1000 * np.percentile(t, 90):.1f} ms, max {1000 * t.max():.1f} ms; "
        f"median mission wall {statistics.median(walls):.1f} s"
    )
    print("\n| clusters | episodes | median ms | p90 ms |\n|---|---|---|---|")
    for lo, hi in ((0, 10), (11, 20), (21, 30), (31, 40), (41, 10**6)):
        sel = (c >= lo) & (c <= hi)
        if sel.any():
            label = f"{lo}-{hi}" if hi < 10**6 else f">{lo - 1}"
            print(
                f"| {label} | {sel.sum()} | {1000 * np.median(t[sel]):.1f} | "
                f"{1000 * np.percentile(t[sel], 90):.1f} |"
            )


def scale(seeds: list[int]) -> None:
    makers: list[tuple[str, Callable[[int], GridMap]]] = [("maze 100 m (default)", maze)]
    for length in (150.0, 300.0, 600.0, 1000.0):
        makers.append(
            (f"subway {length:g} m", lambda s, length=length: subway(s, size=(length, 80.0)))
        )
    for length in (150.0, 300.0, 600.0, 1000.0):
        makers.append((f"mine {length:g} m", lambda s, length=length: mine(s, size=(length, 90.0))))
    print(HEADER.replace("mission wall s", "600 s mission wall s"))
    base = None
    for name, make in makers:
        ts, cs = [], []
        for seed in seeds:
            grid = make(seed)
            total, clusters, wall, trace = _timed(grid, 600.0, seed)
            ts.append(total)
            cs.append(clusters)
        t, c = np.concatenate(ts), np.concatenate(cs)
        med = float(np.median(t))
        base = med if base is None else base
        print(
            _row(f"{name} ({grid.shape[0]}x{grid.shape[1]} cells)", t, c, wall, trace)
            + f" ratio {med / base:.2f}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("episode", "mission", "scale"))
    parser.add_argument("--seeds", default="0,1,2")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    if args.mode in ("episode", "mission"):
        episode_and_mission(seeds)
    else:
        scale(seeds)


if __name__ == "__main__":
    main()
