"""The FIG-OP world model, in progress: grid maps of true worlds, their generators and
readers of real maps.  Sensing, the metric and topological maps, frontiers, clusters,
multi-fidelity costs and missions are the remaining parts of the world-model issue."""

from figop_opt.world.generate import GENERATOR_VERSION, cave, maze
from figop_opt.world.grid import GridMap
from figop_opt.world.loaders import (
    load_map,
    load_mine24,
    load_movingai,
    load_pgm,
    load_png,
    load_ros_map,
)

__all__ = [
    "GENERATOR_VERSION",
    "GridMap",
    "cave",
    "load_map",
    "load_mine24",
    "load_movingai",
    "load_pgm",
    "load_png",
    "load_ros_map",
    "maze",
]
