"""pytest-benchmark timings of the world model on the default maze (0.2 m/cell).

Run:  pytest benchmarks/test_bench_world.py --benchmark-columns=min,median,max,rounds

The state is the robot after 120 s of a nearest-frontier mission (seeds 0-2).  Timed:
one sensing step (scan, local map, coverage, incremental frontiers, breadcrumb) and
one planning episode's refresh plus instance build (frontier nodes, DBSCAN clusters,
multi-fidelity cost matrix).  Target (world-model issue): the two together at most
200 ms with up to 40 clusters; whole-mission figures come from study_world.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from figop_opt.world import maze
from figop_opt.world.explorer import World
from figop_opt.world.mission import run_mission


def _world_at(seed: int, t: float) -> World:
    seen: dict[str, Any] = {}

    def hook(world: World, inst: Any, episode: int) -> bool:
        seen["world"] = world
        return world.time >= t

    run_mission(maze(seed), duration=1800.0, seed=seed, on_episode=hook)
    out: World = seen["world"]
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sensing_step(benchmark, seed: int) -> None:  # type: ignore[no-untyped-def]
    """One scan and its map updates."""
    world = _world_at(seed, 120.0)
    benchmark.pedantic(world.observe, rounds=20, iterations=1, warmup_rounds=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_refresh_and_instance(benchmark, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Frontier nodes, clusters and the episode's instance."""
    world = _world_at(seed, 120.0)

    def episode() -> int:
        world.refresh()
        return world.to_instance().n

    n = benchmark.pedantic(episode, rounds=20, iterations=1, warmup_rounds=1)
    assert n >= 1 and np.isfinite(world.to_instance().costs).all()
