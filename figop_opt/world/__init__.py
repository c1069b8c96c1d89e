"""The FIG-OP world model, in progress: grid maps of true worlds, their generators,
readers of real maps, the LiDAR, the rolling local metric map with its action cost
``rho_l``, and frontier segments with their information gain.  The topological map,
clusters, multi-fidelity costs and missions are the remaining parts of the world-model
issue."""

from figop_opt.world.frontiers import FrontierDetector, Segment, frontier_cells
from figop_opt.world.generate import GENERATOR_VERSION, cave, maze, mine, subway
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
from figop_opt.world.sensing import Coverage, Lidar, Scan

__all__ = [
    "GENERATOR_VERSION",
    "Coverage",
    "FrontierDetector",
    "GridMap",
    "Lidar",
    "LocalMap",
    "Scan",
    "Segment",
    "cave",
    "frontier_cells",
    "load_map",
    "load_mine24",
    "load_movingai",
    "load_pgm",
    "load_png",
    "load_ros_map",
    "maze",
    "mine",
    "subway",
]
