"""Receding-horizon exploration missions and their traces.

:func:`run_mission` drives a robot through a true map for a mission time budget: it
senses after every motion step (``step`` seconds of driving at ``speed``), and replans at
a fixed period or on reaching its target, whichever comes first.  A planning episode
refreshes the frontier clusters, builds the episode's
:class:`~figop_opt.instance.Instance` (:meth:`World.to_instance`) and calls the planner;
the robot then drives along the actual grid path to the plan's first node (the metric
path inside the local map, topological waypoints outside it).  The mission ends when the
time is up, no frontier is left, or no frontier can be reached within the budget.

A planner is any callable ``planner(instance, previous) -> path``: ``previous`` is the
previous plan as node keys (None at the first episode) for warm starts, ``path`` node
indices starting at the root.  :func:`nearest_frontier` is built in;
:func:`method_planner` wraps the package's solvers (``fig``, ``op``, ``exp``,
``greedy``, ``exact``).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from figop_opt.evaluate import evaluate
from figop_opt.frontload import Frontload
from figop_opt.instance import Instance, Key
from figop_opt.world.explorer import Fidelity, World, WorldParams, check_number
from figop_opt.world.grid import GridMap

if TYPE_CHECKING:
    from figop_opt.heuristics.plan import Method

__all__ = [
    "Episode",
    "MissionTrace",
    "Planner",
    "method_planner",
    "nearest_frontier",
    "run_mission",
]

logger = logging.getLogger(__name__)


class Planner(Protocol):
    """``planner(instance, previous) -> path`` (node indices from the root)."""

    def __call__(self, instance: Instance, previous: Sequence[Key] | None, /) -> Sequence[int]:
        """Plan one episode."""
        ...


def nearest_frontier(instance: Instance, previous: Sequence[Key] | None = None) -> list[int]:
    """The nearest-frontier planner: go to the node of smallest action cost (with a
    positive reward) that fits the budget; ``[root]`` if there is none."""
    del previous
    root = instance.root
    row = np.asarray(instance.costs[root], dtype=float).copy()
    row[root] = np.inf
    row[np.asarray(instance.rewards) <= 0] = np.inf
    row[row > instance.budget] = np.inf
    if not np.isfinite(row).any():
        return [root]
    return [root, int(np.argmin(row))]


def method_planner(
    method: Method = "fig", *, time_limit: float | None = None, seed: int = 0, params: Any = None
) -> Planner:
    """A planner that calls :func:`figop_opt.heuristics.plan` with a warm start from the
    previous plan (the paper's receding horizon).  FIG-GLS's kernels are made ready
    here (:func:`figop_opt.heuristics.gls.warm_up`), so that the first episode's
    planning time is the planner's, not numba's."""
    from figop_opt.heuristics import METHODS, gls, plan  # numba: imported only on demand

    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method != "greedy":
        gls.warm_up()

    def planner(instance: Instance, previous: Sequence[Key] | None) -> Sequence[int]:
        result = plan(
            instance,
            method,
            previous,
            time_limit=time_limit,
            seed=seed,
            params=params,
        )
        return list(result.path) if result.path else [instance.root]

    return planner


@dataclass(frozen=True)
class Episode:
    """One planning episode of a mission.

    Attributes
    ----------
    time
        Mission time (s) at the episode.
    pose
        Robot position (m).
    coverage
        Covered area (m^2) so far.
    free_coverage
        Covered area of the true free space (m^2).
    clusters
        Number of clusters in the instance (robot excluded).
    sense_time
        Wall time (s) of the sensing and map updates of the motion steps since the
        previous episode.
    update_time
        Wall time (s) of the world refresh (frontier nodes, clusters) and instance build
        (cost matrix).
    planning_time
        Wall time (s) of the planner call.
    target
        Key of the plan's first node, or None.
    heading
        Direction (rad) from the robot to the first target's centroid, or None.
    objective
        The plan's objective under the instance's F (the evaluator's), or None.
    """

    time: float
    pose: tuple[float, float]
    coverage: float
    free_coverage: float
    clusters: int
    sense_time: float
    update_time: float
    planning_time: float
    target: str | None
    heading: float | None
    objective: float | None


@dataclass
class MissionTrace:
    """A mission's record: its episodes and how it ended.

    Attributes
    ----------
    map_name, map_digest
        The true map.
    reachable_area
        Free area reachable from the start (m^2): the 100 % of coverage figures.
    duration, speed
        Mission time budget (s) and robot speed (m/s).
    episodes
        One :class:`Episode` per planning episode.
    end_time, end_reason
        Mission time at the end and why it ended (``time``, ``no frontier``,
        ``no reachable frontier``, ``stopped``).
    final_free_coverage
        Covered free area at the end (m^2).
    travelled
        Distance driven (m).
    wall_time
        Wall time of the whole mission (s).
    """

    map_name: str
    map_digest: str
    reachable_area: float
    duration: float
    speed: float
    episodes: list[Episode] = field(default_factory=list)
    end_time: float = 0.0
    end_reason: str = ""
    final_free_coverage: float = 0.0
    travelled: float = 0.0
    wall_time: float = 0.0

    def times(self) -> np.ndarray:
        """Episode times and the end time (s)."""
        return np.asarray([e.time for e in self.episodes] + [self.end_time])

    def free_coverages(self) -> np.ndarray:
        """Covered free area (m^2) at each episode and at the end."""
        return np.asarray([e.free_coverage for e in self.episodes] + [self.final_free_coverage])

    def coverage_at(self, t: float) -> float:
        """Covered free area (m^2) at mission time ``t`` (the last record at or before it)."""
        times, cov = self.times(), self.free_coverages()
        k = int(np.searchsorted(times, t, side="right")) - 1
        return float(cov[max(k, 0)])

    def coverage_rate(self) -> float:
        """Mean covered free area per second (m^2/s) over the mission."""
        return self.final_free_coverage / self.end_time if self.end_time > 0 else 0.0

    def time_to(self, fraction: float) -> float | None:
        """First recorded mission time at which the covered free area reached
        ``fraction`` of the reachable free area; None if never."""
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
        hit = np.flatnonzero(self.free_coverages() >= fraction * self.reachable_area)
        return float(self.times()[hit[0]]) if hit.size else None

    def heading_changes(self) -> np.ndarray:
        """Absolute heading change (rad, in [0, pi]) between consecutive plans."""
        h = np.asarray([e.heading for e in self.episodes if e.heading is not None])
        if h.size < 2:
            return np.zeros(0)
        d = np.abs(np.diff(h)) % (2 * math.pi)
        return np.minimum(d, 2 * math.pi - d)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        out = asdict(self)
        out["episodes"] = [asdict(e) for e in self.episodes]
        return out

    def to_json(self) -> str:
        """JSON text."""
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_dict(cls, data: Any) -> MissionTrace:
        """The trace of :meth:`to_dict`'s output.

        Raises
        ------
        ValueError
            Naming the first missing or malformed field.
        """
        if not isinstance(data, dict):
            raise ValueError(f"a mission trace must be a JSON object, got {type(data).__name__}")
        names = [f for f in cls.__dataclass_fields__ if f != "episodes"]
        missing = [f for f in [*names, "episodes"] if f not in data]
        if missing:
            raise ValueError(f"mission trace: field {missing[0]!r} is missing")
        if not isinstance(data["episodes"], list):
            raise ValueError("mission trace: field 'episodes' must be a list")
        fields = list(Episode.__dataclass_fields__)
        episodes = []
        for k, e in enumerate(data["episodes"]):
            if not isinstance(e, dict) or set(fields) - set(e):
                raise ValueError(f"mission trace: episodes[{k}] lacks fields of {fields}")
            row = {f: e[f] for f in fields}
            row["pose"] = tuple(row["pose"])
            episodes.append(Episode(**row))
        return cls(**{f: data[f] for f in names}, episodes=episodes)

    @classmethod
    def from_json(cls, text: str) -> MissionTrace:
        """The trace of :meth:`to_json`'s text (ValueError if it is not one)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"mission trace: not JSON: {exc}") from None
        return cls.from_dict(data)


def _positive(name: str, value: float) -> float:
    check_number(name, value)
    return float(value)


def run_mission(
    true_map: GridMap,
    planner: Planner = nearest_frontier,
    *,
    duration: float = 1800.0,
    speed: float = 1.0,
    replan_period: float = 2.0,
    step: float = 1.0,
    horizon: float = 200.0,
    fidelity: Fidelity = "multi",
    frontload: Frontload | None = None,
    params: WorldParams | None = None,
    seed: int = 0,
    on_episode: Callable[[World, Instance, int], bool | None] | None = None,
) -> MissionTrace:
    """Run one exploration mission.

    Parameters
    ----------
    true_map
        The world; the robot starts at its start pose.
    planner
        ``planner(instance, previous) -> path``; :func:`nearest_frontier` by default.
    duration
        Mission time budget (s).
    speed
        Robot speed (m/s).
    replan_period
        Seconds between planning episodes (also on reaching the target).
    step
        Seconds of driving between two scans.
    horizon
        Planning horizon (the budget's cap, metres of action cost).
    fidelity
        ``multi`` (the paper's FIG-OP) or ``low`` (FIG-LF).
    frontload
        The instances' F (the paper's logistic by default).
    params
        World-model parameters.
    seed
        Seed of the world model's noise.
    on_episode
        Called as ``on_episode(world, instance, episode_index)`` after each instance
        is built (instance generation hooks in here); returning True ends the mission
        (reason ``stopped``).

    Returns
    -------
    MissionTrace

    Raises
    ------
    ValueError
        Naming a bad parameter (or a start inside a wall, from the map).
    """
    duration = _positive("duration", duration)
    speed = _positive("speed", speed)
    replan_period = _positive("replan_period", replan_period)
    step = _positive("step", step)
    horizon = _positive("horizon", horizon)
    if fidelity not in ("multi", "low"):
        raise ValueError(f"fidelity must be 'multi' or 'low', got {fidelity!r}")
    wall0 = time.perf_counter()
    world = World(true_map, params, speed=speed, duration=duration, seed=seed)
    trace = MissionTrace(
        true_map.name, true_map.digest(), true_map.reachable_area(), duration, speed
    )
    previous: list[Key] | None = None
    route = np.zeros((0, 2), dtype=np.intp)
    route_key: str | None = None
    route_node = -1
    sensing = 0.0
    episode = 0
    reason = "time"
    while world.time < duration - 1e-9:
        t0 = time.perf_counter()
        world.refresh()
        inst = world.to_instance(fidelity, horizon, frontload)
        t1 = time.perf_counter()
        if on_episode is not None and on_episode(world, inst, episode):
            reason = "stopped"
            break
        if inst.n == 1:
            path: Sequence[int] = [0]
        else:
            path = planner(inst, previous)
        t2 = time.perf_counter()
        path = [int(v) for v in path]
        target = path[1] if len(path) > 1 else None
        heading = objective = None
        if target is not None:
            objective = evaluate(inst, path).objective
            cx, cy = inst.coords[target]  # type: ignore[index]
            heading = math.atan2(cy - world.pose[1], cx - world.pose[0])
        assert inst.keys is not None
        trace.episodes.append(
            Episode(
                world.time,
                world.pose,
                world.coverage.area,
                world.coverage.free_area,
                inst.n - 1,
                sensing,
                t1 - t0,
                t2 - t1,
                None if target is None else str(inst.keys[target]),
                heading,
                objective,
            )
        )
        episode += 1
        sensing = 0.0
        if target is None:
            if inst.n == 1:
                reason = "no frontier"
            elif inst.budget < horizon:
                reason = "time"  # what is left of the mission reaches no frontier
            else:
                reason = "no reachable frontier"
            break
        previous = [inst.keys[v] for v in path]
        cluster = world.cluster_of(str(inst.keys[target]))
        if cluster.key != route_key or cluster.representative != route_node or len(route) <= 1:
            route = world.route(cluster)
            route_key, route_node = cluster.key, cluster.representative
        # else: same target, keep following the route already being driven (replanning
        # the motion every period makes the robot dither between equal-cost ways).
        if len(route) == 0:
            logger.info("no route to cluster %s; marking it exhausted", cluster.key)
            world.exhausted.update(cluster.members)
            continue
        since = 0.0
        while since < replan_period - 1e-9 and world.time < duration - 1e-9:
            dt = min(step, replan_period - since, duration - world.time)
            route, _ = world.advance(route, speed * dt)
            world.time += dt
            since += dt
            ts = time.perf_counter()
            world.observe()
            sensing += time.perf_counter() - ts
            if len(route) <= 1:
                break
        if len(route) <= 1:
            # Reached: a frontier still there after looking from its own cell cannot be
            # observed from here (the rays cannot see its unknown side).
            world.refresh()
            if cluster.representative in world.topo.graph:
                world.exhausted.add(cluster.representative)
    trace.end_time = world.time
    trace.end_reason = reason
    trace.final_free_coverage = world.coverage.free_area
    trace.travelled = world.travelled
    trace.wall_time = time.perf_counter() - wall0
    return trace
