"""The FIG-OP world model, in progress: grid maps of true worlds, their generators,
readers of real maps, the LiDAR and the rolling local metric map with its action cost
``rho_l``.  The topological map, frontiers, clusters, multi-fidelity costs and missions
are the remaining parts of the world-model issue."""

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
from figop_opt.world.metric import LocalMap
from figop_opt.world.sensing import Coverage, Lidar, Scan

__all__ = [
    "GENERATOR_VERSION",
    "Coverage",
    "GridMap",
    "Lidar",
    "LocalMap",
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
