"""The FIG-OP world model, in progress: grid maps of true worlds, their generators,
readers of real maps and the LiDAR.  The metric and topological maps, frontiers, clusters,
multi-fidelity costs and missions are the remaining parts of the world-model issue.
The LiDAR and its coverage are in :mod:`figop_opt.world.sensing`."""

from figop_opt.world.generate import GENERATOR_VERSION, cave, maze, mine
from figop_opt.world.grid import GridMap
from figop_opt.world.loaders import (
    load_map,
    load_mine24,
    load_movingai,
    load_pgm,
    load_png,
    load_ros_map,
)
from figop_opt.world.sensing import Coverage, Lidar, Scan

__all__ = [
    "GENERATOR_VERSION",
    "Coverage",
    "GridMap",
    "Lidar",
    "Scan",
    "cave",
    "load_map",
    "load_mine24",
    "load_movingai",
    "load_pgm",
    "load_png",
    "load_ros_map",
    "maze",
    "mine",
]
