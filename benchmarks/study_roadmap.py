"""How crude the topological map's costs are: ``rho_g / rho_l`` between clusters inside
the local map, along FIG-OP missions, on the sparse (the paper's) and the dense roadmap.

At every ``--every``-th planning episode of a FIG-OP mission, for each pair of clusters
whose representative frontier nodes both lie on known free cells of the local map and
are joined there (finite ``rho_l`` of at least 1 m), the ratio of ``rho_g`` (shortest
path on the topological map) to ``rho_l`` (the local planner's cost now).  A ratio of 1
means the topological map is as good as the local one, so FIG-LF cannot differ from
FIG-OP; the paper's multi-fidelity gain needs it above 1 (loops the roadmap does not
close, weights that are out of date).  Also the mission time spent turning.

    python benchmarks/study_roadmap.py [--worlds maze,subway] [--seeds 0,1,2]
        [--duration 600] [--every 10]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from figop_opt.instance import Instance
from figop_opt.world import WorldParams
from figop_opt.world.explorer import World
from figop_opt.world.generate import GENERATORS
from figop_opt.world.mission import method_planner, run_mission


def ratios(world: World) -> list[float]:
    """``rho_g / rho_l`` for the cluster pairs inside the local map (see above)."""
    local, topo = world.local, world.topo
    reps = [c.representative for c in world.clusters]
    cells = {v: local.from_world(topo.cell(v)) for v in reps}
    inside = [v for v in reps if local.is_free(cells[v])]
    if len(inside) < 2:
        return []
    dist, order, _ = topo.shortest(inside)
    col = {v: k for k, v in enumerate(order)}
    out = []
    for a, u in enumerate(inside):
        rho_l = local.search(cells[u], [cells[v] for v in inside])  # type: ignore[arg-type, misc]
        for b, v in enumerate(inside):
            if v != u and np.isfinite(rho_l[b]) and rho_l[b] >= 1.0:
                out.append(float(dist[a, col[v]] / rho_l[b]))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--worlds", default="maze,subway")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--duration", type=float, default=600.0)
    parser.add_argument("--every", type=int, default=10)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        "| world | roadmap | pairs | rho_g / rho_l median | 90th percentile | share > 1.1 "
        "| turning s per 1000 s |\n|---|---|---:|---:|---:|---:|---:|"
    )
    for name, roadmap in itertools.product(args.worlds.split(","), ("sparse", "dense")):
        pooled: list[float] = []
        turning = elapsed = 0.0
        for seed in seeds:

            def sample(world: World, inst: Instance, k: int, into: list[float] = pooled) -> bool:
                if k % args.every == 0:
                    into.extend(ratios(world))
                return False

            trace = run_mission(
                GENERATORS[name](seed),
                method_planner("gls", seed=seed),
                duration=args.duration,
                seed=seed,
                params=WorldParams(roadmap=roadmap),  # type: ignore[arg-type]
                on_episode=sample,
            )
            turning += trace.turning
            elapsed += trace.end_time
        r = np.asarray(pooled)
        print(
            f"| {name} | {roadmap} | {r.size} | {np.median(r):.3f} | "
            f"{np.percentile(r, 90):.3f} | {100 * (r > 1.1).mean():.1f} % | "
            f"{1000 * turning / elapsed:.0f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
