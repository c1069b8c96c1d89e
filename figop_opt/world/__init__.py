"""The FIG-OP world model: grid maps of true worlds, their generators, readers of real
maps, the LiDAR, the rolling local metric map with its action cost ``rho_l``, frontier
segments with their information gain, the topological map with ``rho_g``, frontier
clusters with stable keys, the :class:`World` that turns a moment of an exploration run
into an :class:`~figop_opt.instance.Instance`, receding-horizon missions and their
pictures."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from figop_opt.world.clusters import Cluster, ClusterTracker
    from figop_opt.world.explorer import World, WorldParams
    from figop_opt.world.frontiers import FrontierDetector, Segment, frontier_cells
    from figop_opt.world.generate import GENERATOR_VERSION, cave, maze, mine, station, subway
    from figop_opt.world.grid import GridMap
    from figop_opt.world.loaders import (
        load_map,
        load_mine24,
        load_movingai,
        load_pgm,
        load_png,
        load_ros_map,
    )
    from figop_opt.world.metric import LocalMap
    from figop_opt.world.mission import (
        Episode,
        MissionTrace,
        method_planner,
        nearest_frontier,
        run_mission,
    )
    from figop_opt.world.render import render_coverage, render_world
    from figop_opt.world.sensing import Coverage, Lidar, Scan
    from figop_opt.world.topo import TopologicalMap

#: Where each public name lives: the package loads a module on first use, so that
#: ``import figop_opt.world`` (and the command line's ``--help``) imports no solver.
_LAZY = {
    "Cluster": "clusters",
    "ClusterTracker": "clusters",
    "Coverage": "sensing",
    "Episode": "mission",
    "FrontierDetector": "frontiers",
    "GENERATOR_VERSION": "generate",
    "GridMap": "grid",
    "Lidar": "sensing",
    "LocalMap": "metric",
    "MissionTrace": "mission",
    "Scan": "sensing",
    "Segment": "frontiers",
    "TopologicalMap": "topo",
    "World": "explorer",
    "WorldParams": "explorer",
    "cave": "generate",
    "frontier_cells": "frontiers",
    "load_map": "loaders",
    "load_mine24": "loaders",
    "load_movingai": "loaders",
    "load_pgm": "loaders",
    "load_png": "loaders",
    "load_ros_map": "loaders",
    "maze": "generate",
    "method_planner": "mission",
    "mine": "generate",
    "nearest_frontier": "mission",
    "render_coverage": "render",
    "render_world": "render",
    "run_mission": "mission",
    "station": "generate",
    "subway": "generate",
}


def __getattr__(name: str) -> Any:
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = [
    "GENERATOR_VERSION",
    "Cluster",
    "ClusterTracker",
    "Coverage",
    "Episode",
    "FrontierDetector",
    "GridMap",
    "Lidar",
    "LocalMap",
    "MissionTrace",
    "Scan",
    "Segment",
    "TopologicalMap",
    "World",
    "WorldParams",
    "cave",
    "frontier_cells",
    "load_map",
    "load_mine24",
    "load_movingai",
    "load_pgm",
    "load_png",
    "load_ros_map",
    "maze",
    "method_planner",
    "mine",
    "nearest_frontier",
    "render_coverage",
    "render_world",
    "run_mission",
    "station",
    "subway",
]
