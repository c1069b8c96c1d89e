"""The robot's world model during exploration, and the FIG-OP instance of a moment.

:class:`World` holds the true map (for the simulated LiDAR only), the robot's pose and
mission clock, the rolling :class:`~figop_opt.world.metric.LocalMap`, the frontier
detector, the :class:`~figop_opt.world.topo.TopologicalMap`, the frontier clusters and
the coverage.  :meth:`World.observe` senses and updates the maps after every motion step;
:meth:`World.refresh` updates the frontier nodes and clusters before a planning episode;
:meth:`World.to_instance` builds the episode's :class:`~figop_opt.instance.Instance`.

Multi-fidelity action cost (the paper's equation): between two nodes (the robot and the
clusters' representative frontier nodes) it is ``rho_l`` when both lie on known free
cells of the local map, and ``rho_g`` (shortest path on the topological map) otherwise;
the robot enters the topological map through the nodes near it, by ``rho_l``.  Where
``rho_l`` is infinite although both ends are in the window (the connection runs outside
it), ``rho_g`` is used.  The low-fidelity mode (FIG-LF) uses ``rho_g`` everywhere.  A
cluster the robot cannot reach on its maps is left out of the instance.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path

from figop_opt.frontload import Frontload, Logistic
from figop_opt.instance import Instance
from figop_opt.world.clusters import Cluster, ClusterTracker
from figop_opt.world.frontiers import FrontierDetector
from figop_opt.world.generate import GENERATOR_VERSION
from figop_opt.world.grid import GridMap
from figop_opt.world.metric import RISK_MODELS, LocalMap
from figop_opt.world.names import Fidelity
from figop_opt.world.sensing import Coverage, Lidar
from figop_opt.world.topo import DEFAULT_RADIUS, ROADMAPS, IGMemory, Roadmap, TopologicalMap

__all__ = ["LATER_FIELDS", "LOOKAHEAD", "Fidelity", "World", "WorldParams"]

logger = logging.getLogger(__name__)


#: Distance (m) ahead along the route to which the robot's heading points.
LOOKAHEAD = 1.0
#: The :class:`WorldParams` fields that came after the world model of version 1, with
#: their version-1 values (``risk_correlation`` has no meaning under ``iid``).
LATER_FIELDS: dict[str, Any] = {
    "risk_model": "iid",
    "risk_correlation": 1.0,
    "roadmap": "dense",
    "turn_rate": None,
}


def check_number(name: str, value: object, *, minimum: float = 0.0, strict: bool = True) -> None:
    """TypeError unless ``value`` is a number, ValueError unless it is finite and above
    ``minimum`` (at least, when not ``strict``); both name ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    ok = math.isfinite(value) and (value > minimum if strict else value >= minimum)
    if not ok:
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum:g}, got {value!r}")


@dataclass(frozen=True)
class WorldParams:
    """Parameters of the world model (metres, seconds).

    Attributes
    ----------
    lidar
        The sensor (``r_sense`` 10 m, ``r_long`` 30 m, 1 degree).
    local_size
        Side of the rolling local map (m).
    risk_model
        ``step`` (default: the error grows with range, is spatially correlated and
        persists until the cell is seen from closer) or ``iid`` (fresh independent noise
        per cell and scan); see :mod:`figop_opt.world.metric`.
    risk_noise, risk_weight
        Standard deviation of the risk estimate's error (under ``step``: at ``r_sense``;
        0.2, a fifth of the risk scale, for a cell seen at the edge of reliable range)
        and ``w`` of the local planner's ``1 + w * risk``.
    risk_correlation
        Correlation length (m) of the ``step`` error: 1 m, the patch a traversability
        fit is made over, about the robot's size.
    roadmap
        ``sparse`` (default, the paper's Global Information Roadmap) or ``dense``; see
        :mod:`figop_opt.world.topo`.
    spacing, radius, match
        Breadcrumb spacing, neighbourhood radius of the topological map (None: 3 m for
        the sparse roadmap, 10 m for the dense one), frontier matching distance (m).
    turn_rate
        How fast the robot turns (rad/s) in the mission clock; None: turns take no time.
        1 rad/s by default: the paper's Husky could turn in place at 3.6 rad/s with both
        wheels at its 1 m/s (0.555 m track), but skid steering on rough ground and the
        navigation stack's caps keep autonomous turns near 1 rad/s, so a reversal out of
        a dead end costs about 3 s.  The robot turns while it drives
        (:meth:`World.advance`).  Turning is not part of the planner's action cost.
    eps
        DBSCAN neighbourhood of the frontier clusters (m).
    min_frontier, depth_scale
        Shortest frontier segment kept (m) and the depth at which a frontier's IG
        doubles (m).  An opening glimpsed past a corner at a grazing angle shows a
        frontier of two to four 0.2 m cells; with 1 m such exits were dropped and a
        maze could be taken for explored at a quarter of its area (maze seed 2,
        Greedy, t = 732 s).
    ig_memory
        ``peak`` (default): a frontier node keeps the largest IG its segment has had;
        ``latest``: its current one (see :mod:`figop_opt.world.topo`).
    """

    lidar: Lidar = field(default_factory=Lidar)
    local_size: float = 40.0
    risk_model: str = "step"
    risk_noise: float = 0.2
    risk_weight: float = 5.0
    risk_correlation: float = 1.0
    roadmap: Roadmap = "sparse"
    spacing: float = 2.0
    radius: float | None = None
    match: float = 1.0
    eps: float = 3.0
    min_frontier: float = 0.5
    depth_scale: float = 10.0
    ig_memory: IGMemory = "peak"
    turn_rate: float | None = 1.0

    def __post_init__(self) -> None:
        if self.ig_memory not in ("peak", "latest"):
            raise ValueError(f"ig_memory must be 'peak' or 'latest', got {self.ig_memory!r}")
        if self.roadmap not in ROADMAPS:
            raise ValueError(f"roadmap must be 'sparse' or 'dense', got {self.roadmap!r}")
        if self.risk_model not in RISK_MODELS:
            raise ValueError(f"risk_model must be 'step' or 'iid', got {self.risk_model!r}")
        if not isinstance(self.lidar, Lidar):
            raise TypeError(f"lidar must be a Lidar, got {self.lidar!r}")
        for name in ("local_size", "spacing", "eps", "depth_scale"):
            check_number(name, getattr(self, name))
        for name in ("radius", "turn_rate"):
            if getattr(self, name) is not None:
                check_number(name, getattr(self, name))
        for name in ("risk_noise", "risk_weight", "risk_correlation", "match", "min_frontier"):
            check_number(name, getattr(self, name), strict=False)

    @property
    def neighbourhood(self) -> float:
        """The topological map's radius (m): ``radius``, or the roadmap's default."""
        return DEFAULT_RADIUS[self.roadmap] if self.radius is None else float(self.radius)

    @classmethod
    def version1(cls, **changes: Any) -> WorldParams:
        """The world model of generator version 1 (the ``-v1`` sets' and the first mission
        studies'): the dense roadmap, independent risk noise of 0.1, free turns."""
        base: dict[str, Any] = {
            "risk_model": "iid",
            "risk_noise": 0.1,
            "roadmap": "dense",
            "turn_rate": None,
        }
        return cls(**{**base, **changes})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the lidar as its three numbers; ``radius`` None stands for
        the roadmap's default).

        A version-1 world (every field of :data:`LATER_FIELDS` at its version-1 value)
        is written as version 1 wrote it: without those fields and with its radius, so
        that the ``-v1`` sets are made again byte for byte."""
        out: dict[str, Any] = {k: getattr(self, k) for k in self.__dataclass_fields__}
        if all(out[k] == v for k, v in LATER_FIELDS.items() if k != "risk_correlation"):
            out["radius"] = self.neighbourhood
            for k in LATER_FIELDS:
                del out[k]
        lidar = self.lidar
        out["lidar"] = {
            "r_sense": lidar.r_sense,
            "r_long": lidar.r_long,
            "angle_step": lidar.angle_step,
        }
        return out


class World:
    """A robot exploring a true map.

    Parameters
    ----------
    true_map
        The world; the robot starts at ``true_map.start``.
    params
        World-model parameters.
    speed
        Robot speed (m/s), ``> 0``.
    duration
        Mission time budget (s), ``> 0``.
    seed
        Seed of the risk-estimate noise.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """

    def __init__(
        self,
        true_map: GridMap,
        params: WorldParams | None = None,
        *,
        speed: float = 1.0,
        duration: float = 1800.0,
        seed: int = 0,
    ) -> None:
        if not isinstance(true_map, GridMap):
            raise TypeError(f"true_map must be a GridMap, got {type(true_map).__name__}")
        check_number("speed", speed)
        check_number("duration", duration)
        self.params = params if params is not None else WorldParams()
        p = self.params
        self.map = true_map
        self.speed, self.duration, self.seed = float(speed), float(duration), int(seed)
        self.local = LocalMap(
            true_map,
            size=p.local_size,
            risk_noise=p.risk_noise,
            risk_weight=p.risk_weight,
            seed=seed,
            risk_model=p.risk_model,
            risk_correlation=p.risk_correlation,
            r_sense=p.lidar.r_sense,
        )
        self.detector = FrontierDetector(min_length=p.min_frontier, depth_scale=p.depth_scale)
        self.topo = TopologicalMap(
            spacing=p.spacing,
            radius=p.neighbourhood,
            match=p.match,
            ig_memory=p.ig_memory,
            roadmap=p.roadmap,
        )
        self.tracker = ClusterTracker(p.eps)
        self.coverage = Coverage(true_map)
        assert true_map.start is not None
        self.pose: tuple[float, float] = (float(true_map.start[0]), float(true_map.start[1]))
        self.time = 0.0
        self.travelled = 0.0
        #: Heading (rad) and the mission time (s) spent turning so far.
        self.heading = 0.0
        self.turning = 0.0
        self.clusters: list[Cluster] = []
        #: Frontier nodes of clusters the robot found no route to.
        self.exhausted: set[int] = set()
        self.observe()

    # -- sensing and maps ----------------------------------------------------------------
    def observe(self) -> None:
        """Scan at the pose; update coverage, the local map, frontiers and breadcrumbs."""
        x, y = self.pose
        self.local.recentre(x, y)
        scan = self.params.lidar.scan(self.map, x, y)
        self.local.integrate(scan)
        self.coverage.add(scan)
        r0, c0 = self.local.corner
        reach = math.ceil(self.params.lidar.r_sense / self.map.resolution) + 2
        sr, sc = scan.origin[0] - r0, scan.origin[1] - c0
        n = self.local.cells
        region = (
            slice(max(0, sr - reach), min(n, sr + reach + 1)),
            slice(max(0, sc - reach), min(n, sc + reach + 1)),
        )
        self.detector.update(self.local, region, self.coverage.seen)
        self.topo.drop_breadcrumb(self.local, x, y)

    def refresh(self) -> list[Cluster]:
        """Update the frontier nodes from the current segments and re-cluster them."""
        segments = self.detector.segments(self.local)
        self.topo.update_frontiers(self.local, segments)
        g = self.topo.graph
        self.exhausted &= set(g.nodes)
        nodes = [v for v in self.topo.nodes_of("frontier") if v not in self.exhausted]
        self.clusters = self.tracker.update(
            nodes, [g.nodes[v]["pos"] for v in nodes], [g.nodes[v]["ig"] for v in nodes]
        )
        return self.clusters

    # -- costs ------------------------------------------------------------------------------
    def _robot_cell(self) -> tuple[int, int]:
        cell = self.map.cell_of(*self.pose)
        assert cell is not None
        return cell

    def _entry(self) -> dict[int, float]:
        """rho_l from the robot to the topological nodes near it (its way into the map)."""
        here = self.local.from_world(self._robot_cell())
        assert here is not None
        return self.topo.reach(self.local, here, self.pose)

    def cost_matrix(
        self, fidelity: Fidelity = "multi", clusters: list[Cluster] | None = None
    ) -> NDArray[np.float64]:
        """Action costs between the robot (index 0) and the clusters (1..n), metres of
        risk-weighted path; inf where a node is unreachable."""
        if fidelity not in ("multi", "low"):
            raise ValueError(f"fidelity must be 'multi' or 'low', got {fidelity!r}")
        clusters = self.clusters if clusters is None else clusters
        n = len(clusters) + 1
        local = self.local
        cells = [self._robot_cell()] + [self.topo.cell(c.representative) for c in clusters]
        window = [local.from_world(c) for c in cells]
        costs = np.full((n, n), np.inf)
        np.fill_diagonal(costs, 0.0)
        if fidelity == "multi":
            inside = [i for i in range(n) if local.is_free(window[i])]
            for a, i in enumerate(inside):
                rest = inside[a + 1 :]
                if rest:
                    row = local.search(window[i], [window[j] for j in rest])  # type: ignore[arg-type, misc]
                    costs[i, rest] = row
                    costs[rest, i] = row
        missing = ~np.isfinite(costs)
        if missing.any():
            sources = [-1] + [c.representative for c in clusters]
            need = sorted({int(i) for i in np.flatnonzero(missing.any(axis=1))})
            dist, order, _ = self.topo.shortest([sources[i] for i in need], self._entry())
            col = {v: k for k, v in enumerate(order)}
            targets = [col[s] for s in sources]
            for a, i in enumerate(need):
                row = dist[a, targets]
                costs[i, missing[i]] = row[missing[i]]
            # rho_g is symmetric; keep the matrix so whichever side was computed.
            costs = np.minimum(costs, costs.T)
        return costs

    # -- the instance -------------------------------------------------------------------
    def budget(self, horizon: float) -> float:
        """min(horizon, distance the robot can still travel in the remaining time)."""
        return min(float(horizon), self.speed * (self.duration - self.time))

    def to_instance(
        self,
        fidelity: Fidelity = "multi",
        horizon: float = 200.0,
        frontload: Frontload | None = None,
    ) -> Instance:
        """The FIG-OP instance of this moment: root = the robot, nodes = the clusters
        reachable on the maps (unreachable ones left out), rewards = their IG, coords =
        their centroids, keys = their keys (``"robot"`` for the root).

        Raises
        ------
        ValueError
            If ``horizon`` is not positive, the fidelity is unknown, or the mission time is
            over.
        """
        check_number("horizon", horizon)
        if self.time >= self.duration:
            raise ValueError(f"mission time is over: time {self.time} >= duration {self.duration}")
        costs = self.cost_matrix(fidelity)
        keep = [0] + [
            i
            for i in range(1, costs.shape[0])
            if np.isfinite(costs[0, i]) and np.isfinite(costs[i, 0])
        ]
        if len(keep) < costs.shape[0]:
            logger.info(
                "%d cluster(s) unreachable on the maps, left out", costs.shape[0] - len(keep)
            )
        # Every kept cluster is reachable from the robot, so any two are joined through
        # it: the shortest-path closure makes the matrix finite (where rho_l and rho_g
        # left a pair apart, e.g. one end inside the window, the other reached only
        # through the robot's entry) and metric.
        # (null_value=inf: a zero cost between coincident nodes is an edge, not a gap.)
        graph = csgraph_from_dense(costs[np.ix_(keep, keep)], null_value=np.inf)
        costs = shortest_path(graph, method="FW", directed=True)
        chosen = [self.clusters[i - 1] for i in keep[1:]]
        rc = self._robot_cell()
        anchors = [list(self.map.centre_of(*rc))] + [
            list(self.topo.pos(c.representative)) for c in chosen
        ]
        meta = {
            "generator": "figop_opt.world",
            "map": self.map.name,
            "map_meta": dict(self.map.meta),
            "map_digest": self.map.digest(),
            "seed": self.seed,
            "mission_time": self.time,
            "robot_pose": list(self.pose),
            "fidelity": fidelity,
            # The generator that made the map (a loaded map: the package's).
            "generator_version": self.map.meta.get("version", GENERATOR_VERSION),
            "anchors": anchors,
            "world_params": self.params.to_dict(),
        }
        return Instance(
            costs=costs,
            rewards=np.asarray([0.0] + [c.ig for c in chosen]),
            budget=self.budget(horizon),
            root=0,
            end=None,
            frontload=frontload if frontload is not None else Logistic(),
            coords=np.asarray([list(self.pose)] + [list(c.centroid) for c in chosen]),
            keys=("robot", *(c.key for c in chosen)),
            meta=meta,
        )

    # -- motion ---------------------------------------------------------------------------
    def cluster_of(self, key: str) -> Cluster:
        """The current cluster with this key.

        Raises
        ------
        KeyError
            If no current cluster has it.
        """
        for c in self.clusters:
            if c.key == key:
                return c
        raise KeyError(f"no current cluster has key {key!r}")

    def route(self, cluster: Cluster) -> NDArray[np.intp]:
        """World cells from the robot to the cluster's representative frontier node: the
        metric path when it lies on the local map, else topological waypoints joined by
        their stored edge paths.  Empty when the robot cannot reach it."""
        local = self.local
        here = local.from_world(self._robot_cell())
        target = self.topo.cell(cluster.representative)
        there = local.from_world(target)
        assert here is not None
        if local.is_free(there):
            cost = local.search(here, [there])  # type: ignore[list-item]
            if math.isfinite(cost[0]):
                return local.path(there)  # type: ignore[arg-type]
        entry = self._entry()
        if not entry:
            return np.zeros((0, 2), dtype=np.intp)
        _, order, pred = self.topo.shortest([-1], entry)
        nodes = self.topo.route(order, pred[0], cluster.representative)
        if len(nodes) < 2 or nodes[0] != -1:
            return np.zeros((0, 2), dtype=np.intp)
        local.search(here, [local.from_world(self.topo.cell(nodes[1]))])  # type: ignore[list-item]
        parts = [local.path(local.from_world(self.topo.cell(nodes[1])))]  # type: ignore[arg-type]
        if len(nodes) > 2:
            parts.append(self.topo.cells_along(nodes[1:])[1:])
        return np.concatenate(parts)

    def advance(
        self, path: NDArray[np.intp], seconds: float
    ) -> tuple[NDArray[np.intp], float, float]:
        """Drive up to ``seconds`` of mission time along a path of world cells (cell
        centres, the robot's cell first); return the rest of the path, the distance
        driven and the time used.

        The robot is a unicycle that turns while it drives: a stretch between two path
        points takes ``max(length / speed, turn / turn_rate)``, where ``turn`` is the
        change of heading to the direction of the path's point :data:`LOOKAHEAD` metres
        ahead (so a grid path's 45-degree zigzags along a straight line are not turns,
        and a corner is turned while driving round it).  A reversal, or a turn towards a
        target behind, costs ``pi / turn_rate`` with little driving; the time beyond the
        driving is added to :attr:`turning`.  With ``turn_rate`` None, turns take no
        time."""
        res = self.map.resolution
        pts = (path[:, ::-1] + 0.5) * res + np.asarray(self.map.origin)
        rate = self.params.turn_rate
        ahead = max(1, round(LOOKAHEAD / res))
        driven = used = 0.0
        k = 1
        pose = np.asarray(self.pose)
        while k < len(pts) and used < seconds - 1e-12:
            step = float(np.hypot(*(pts[k] - pose)))
            turn = 0.0
            if rate is not None:
                aim = pts[min(k - 1 + ahead, len(pts) - 1)] - pose
                if float(np.hypot(*aim)) > 1e-9:
                    want = math.atan2(float(aim[1]), float(aim[0]))
                    turn = (want - self.heading + math.pi) % (2 * math.pi) - math.pi
            drive_time = step / self.speed
            need = max(drive_time, abs(turn) / rate) if rate is not None else drive_time
            frac = 1.0 if used + need <= seconds else (seconds - used) / need
            self.heading += frac * turn
            self.turning += frac * (need - drive_time)
            used += frac * need
            if frac >= 1.0:
                pose, driven, k = pts[k], driven + step, k + 1
            else:
                pose = pose + frac * (pts[k] - pose)
                driven += frac * step
                used = seconds
        # Stay inside free space: between two centres of an 8-connected free path the
        # segment lies in those two cells (or their shared corner).
        cell = self.map.cell_of(float(pose[0]), float(pose[1]))
        if cell is None or self.map.occupied[cell]:
            pose = pts[k - 1]
        self.pose = (float(pose[0]), float(pose[1]))
        self.travelled += driven
        rest = path[k - 1 :]
        return rest, driven, used
