"""Receding-horizon exploration missions and their traces.

:func:`run_mission` drives a robot through a true map for a mission time budget.  The
pieces of the loop and what each is for:

- **Sensing** after every motion step (``step`` seconds of driving at ``speed``): the
  LiDAR scan updates the coverage, the rolling local map, the frontier cells and the
  breadcrumbs (:meth:`World.observe`).
- **A planning episode** every ``replan_period`` seconds, or on reaching the target:
  the frontier nodes follow the frontier segments and are clustered, keys kept across
  episodes (:meth:`World.refresh`); the episode's
  :class:`~figop_opt.instance.Instance` is built (:meth:`World.to_instance`: root = the
  robot, multi-fidelity costs, IG per cluster, budget = min(horizon, distance left));
  the planner is called with the previous plan's keys, its warm start.
- **Motion**: the robot drives along the grid path to the plan's first node (the metric
  path inside the local map, topological waypoints outside it), turning at the world's
  ``turn_rate`` where its heading changes (:meth:`World.advance`): turns take mission
  time, though the planner's action cost is distance and risk only.  The route is kept
  while the target stays the same, so that replanning the motion every period does not
  make the robot dither between equal-cost ways.
- **Reaching** a target whose frontier is still there after looking from its own cell
  removes that frontier node and blocks its cell as an anchor
  (:meth:`TopologicalMap.block`): what lies beyond is in the shadow of a corner from
  there, so the frontier gets a node elsewhere along it, until every part of it has
  been tried.  (Marking the node exhausted instead kept the frontier's segment claimed
  by a node no plan could use, and missions ended with "no frontier" with most of the
  world unexplored behind such a shadow.)
- **The end**: the time is up, no frontier is left, or none can be reached within
  what remains of the mission.

Planners are in :mod:`figop_opt.world.planners` (re-exported here).  The trace
(:class:`MissionTrace`) records per episode the pose, the coverage, the plan's first
target and its action cost, why the previous target was left (reached, vanished,
merged into another cluster, or replanned away from), the distance driven and how much
of it added no coverage, and whether the plan was proved optimal.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import MISSING, asdict, dataclass, field
from typing import Any

import numpy as np

from figop_opt._values import check_field
from figop_opt.evaluate import evaluate
from figop_opt.frontload import Frontload
from figop_opt.instance import Instance, Key
from figop_opt.io.errors import FormatError
from figop_opt.io.reading import loads_json
from figop_opt.world.explorer import Fidelity, World, WorldParams, check_number
from figop_opt.world.grid import GridMap
from figop_opt.world.planners import (
    Commitment,
    Planner,
    exact_planner,
    method_planner,
    nearest_frontier,
    path_of,
    proved_optimal,
)

__all__ = [
    "MIN_PERIOD",
    "Commitment",
    "Episode",
    "Mission",
    "MissionSettings",
    "MissionTrace",
    "Planner",
    "exact_planner",
    "method_planner",
    "nearest_frontier",
    "run_mission",
]

#: Shortest replanning period and motion step (s): below it a mission would take
#: millions of scans for a few minutes of mission time.
MIN_PERIOD = 0.1

#: A motion step whose scan adds less than this much coverage (m^2) is driving
#: through space already seen.
IDLE_AREA = 0.5

#: Why the previous plan's first target is not this plan's.
CHANGES = ("reached", "vanished", "merged", "replanned")

logger = logging.getLogger(__name__)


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
    target_cost
        Action cost from the robot to the first target, or None.
    change
        Why the previous episode's target is not this one's: ``reached``, ``vanished``
        (its frontier went), ``merged`` (its frontier nodes are in another cluster now),
        ``replanned`` (it is still there and the plan turned away); None when the target
        stayed, or at the first episode.
    driven
        Metres driven since the previous episode.
    idle_driven
        Of those, metres driven on motion steps whose scan added less than
        :data:`IDLE_AREA` of coverage (driving through space already seen).
    proved
        Whether the plan was proved optimal (None: the planner does not say).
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
    target_cost: float | None = None
    change: str | None = None
    driven: float = 0.0
    idle_driven: float = 0.0
    proved: bool | None = None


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
    final_coverage
        Footprint area at the end (m^2; free cells and walls hit, the paper's measure).
    travelled
        Distance driven (m).
    turning
        Mission time (s) spent turning (:attr:`WorldParams.turn_rate`).
    wall_time
        Wall time of the whole mission (s).
    planner
        The planner's name, as the caller gave it (``""``: not given).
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
    final_coverage: float = 0.0
    travelled: float = 0.0
    turning: float = 0.0
    wall_time: float = 0.0
    planner: str = ""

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

    def footprint_at(self, t: float) -> float:
        """The paper's coverage at mission time ``t``: the area (m^2) that has been
        inside the sensor's footprint (free cells and the walls the rays hit)."""
        times = self.times()
        cov = np.asarray([e.coverage for e in self.episodes] + [self.final_coverage])
        k = int(np.searchsorted(times, t, side="right")) - 1
        return float(cov[max(k, 0)])

    def reversals(self) -> int:
        """Episodes whose first target is the one of two episodes before while the one
        in between differs (A -> B -> A)."""
        t = [e.target for e in self.episodes]
        return sum(1 for i in range(2, len(t)) if t[i] is not None and t[i] == t[i - 2] != t[i - 1])

    def changes(self) -> dict[str, int]:
        """How often the first target changed, by reason (see :attr:`Episode.change`)."""
        out = dict.fromkeys(CHANGES, 0)
        for e in self.episodes:
            if e.change is not None:
                out[e.change] += 1
        return out

    def area_per_metre(self) -> float:
        """Covered free area per metre driven (m^2/m); 0 if the robot did not move."""
        return self.final_free_coverage / self.travelled if self.travelled > 0 else 0.0

    def idle_share(self) -> float:
        """Share of the distance driven that added no coverage (see ``idle_driven``)."""
        idle = sum(e.idle_driven for e in self.episodes)
        return idle / self.travelled if self.travelled > 0 else 0.0

    def proved_share(self) -> float | None:
        """Share of the planned episodes whose plan was proved optimal; None when the
        planner does not say."""
        flags = [e.proved for e in self.episodes if e.proved is not None]
        return sum(flags) / len(flags) if flags else None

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
        optional = {"final_coverage", "turning", "planner"}
        missing = [f for f in [*names, "episodes"] if f not in data and f not in optional]
        if missing:
            raise ValueError(f"mission trace: field {missing[0]!r} is missing")
        if not isinstance(data["episodes"], list):
            raise ValueError("mission trace: field 'episodes' must be a list")
        fields = list(Episode.__dataclass_fields__)
        required = [f for f in fields if Episode.__dataclass_fields__[f].default is MISSING]
        top = {f: data[f] for f in names if f in data}
        for name, value in top.items():
            _check(name, value, _TRACE_FIELDS[name])
        if top["reachable_area"] <= 0:
            raise ValueError(
                f"mission trace: field 'reachable_area' must be > 0, got {top['reachable_area']!r}"
            )
        episodes = []
        last = 0.0
        for k, e in enumerate(data["episodes"]):
            if not isinstance(e, dict) or set(required) - set(e):
                raise ValueError(f"mission trace: episodes[{k}] lacks fields of {required}")
            row = {f: e[f] for f in fields if f in e}
            for name, value in row.items():
                _check(f"episodes[{k}].{name}", value, _EPISODE_FIELDS[name])
            if row["time"] < last or row["time"] > top["end_time"]:
                raise ValueError(
                    f"mission trace: episodes[{k}].time {row['time']!r} is not between the "
                    f"episode before ({last!r}) and end_time ({top['end_time']!r})"
                )
            last = row["time"]
            row["pose"] = (float(row["pose"][0]), float(row["pose"][1]))
            episodes.append(Episode(**row))
        return cls(**top, episodes=episodes)

    @classmethod
    def from_json(cls, text: str) -> MissionTrace:
        """The trace of :meth:`to_json`'s text (ValueError if it is not one)."""
        try:
            data = loads_json(text, "mission trace")
        except FormatError as exc:
            raise ValueError(f"mission trace: not JSON: {exc.message}") from None
        return cls.from_dict(data)


#: The kinds of a trace file's fields (:func:`~figop_opt._values.check_field`; a
#: ``choice`` is one of :data:`CHANGES`).
_TRACE_FIELDS = {
    "map_name": "text", "map_digest": "text", "reachable_area": "number",
    "duration": "number", "speed": "number", "end_time": "number", "end_reason": "text",
    "final_free_coverage": "number", "final_coverage": "number", "travelled": "number",
    "turning": "number", "wall_time": "number", "planner": "text",
}  # fmt: skip
_EPISODE_FIELDS = {
    "time": "number", "pose": "pose", "coverage": "number", "free_coverage": "number",
    "clusters": "count", "sense_time": "number", "update_time": "number",
    "planning_time": "number", "target": "text?", "heading": "real?", "objective": "real?",
    "target_cost": "number?", "change": "choice?", "driven": "number",
    "idle_driven": "number", "proved": "flag?",
}  # fmt: skip


def _check(name: str, value: Any, kind: str) -> None:
    """:func:`~figop_opt._values.check_field` for a trace file (``change``: one of
    :data:`CHANGES`)."""
    check_field(name, value, kind, choices=CHANGES, where="mission trace: ")


def _positive(name: str, value: float, minimum: float = 0.0) -> float:
    check_number(name, value, minimum=minimum, strict=minimum == 0.0)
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
    start: tuple[float, float] | None = None,
    on_episode: Callable[[World, Instance, int], bool | None] | None = None,
    on_plan: Callable[[World, Instance, list[int], int], None] | None = None,
    name: str = "",
) -> MissionTrace:
    """Run one exploration mission.

    Parameters
    ----------
    true_map
        The world; the robot starts at its start pose.
    planner
        ``planner(instance, previous) -> path`` (or a Result); :func:`nearest_frontier`
        by default.
    duration
        Mission time budget (s).
    speed
        Robot speed (m/s).
    replan_period
        Seconds between planning episodes (also on reaching the target), at least
        :data:`MIN_PERIOD`.
    step
        Seconds of driving between two scans, at least :data:`MIN_PERIOD`.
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
    start
        The robot's start ``(x, y)`` in metres; None: the map's.
    on_episode
        Called as ``on_episode(world, instance, episode_index)`` after each instance
        is built (instance generation hooks in here); returning True ends the mission
        (reason ``stopped``).
    on_plan
        Called as ``on_plan(world, instance, path, episode_index)`` once the episode's
        plan is made, before the robot moves (a mission's pictures hook in here).
    name
        The planner's name, recorded in :attr:`MissionTrace.planner`.

    Returns
    -------
    MissionTrace

    Raises
    ------
    ValueError
        Naming a bad parameter (or a start outside the map or inside a wall).
    """
    settings = MissionSettings(
        duration=_positive("duration", duration),
        speed=_positive("speed", speed),
        replan_period=_positive("replan_period", replan_period, MIN_PERIOD),
        step=_positive("step", step, MIN_PERIOD),
        horizon=_positive("horizon", horizon),
        fidelity=fidelity,
        frontload=frontload,
    )
    if fidelity not in ("multi", "low"):
        raise ValueError(f"fidelity must be 'multi' or 'low', got {fidelity!r}")
    if start is not None:
        true_map = true_map.replace(start=start)
    wall0 = time.perf_counter()
    world = World(true_map, params, speed=settings.speed, duration=settings.duration, seed=seed)
    mission = Mission(world, planner, settings, on_episode=on_episode, on_plan=on_plan, name=name)
    return mission.run(wall0)


@dataclass(frozen=True)
class MissionSettings:
    """The settings of a mission (see :func:`run_mission`, which checks them)."""

    duration: float
    speed: float
    replan_period: float
    step: float
    horizon: float
    fidelity: Fidelity
    frontload: Frontload | None


@dataclass
class _Target:
    """The target being driven to: the cluster's key and members, and whether the robot
    reached it (why the next plan left it, :data:`CHANGES`)."""

    key: str | None = None
    members: set[int] = field(default_factory=set)
    reached: bool = False


@dataclass
class _Route:
    """The grid route being driven, and the cluster and cell it leads to."""

    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.intp))
    key: str | None = None
    node: int = -1


@dataclass
class _Tally:
    """What happened since the last episode: seconds of sensing, metres driven and
    metres that added no coverage."""

    sensing: float = 0.0
    driven: float = 0.0
    idle: float = 0.0


class Mission:
    """One receding-horizon mission, step by step: :meth:`sense` (the world's frontier
    nodes and the episode's instance), :meth:`plan`, :meth:`record` (the trace's
    episode), :meth:`route` (the grid path to the target) and :meth:`drive` (motion,
    with a scan after every step).  :meth:`run` loops over them until the end.

    Parameters
    ----------
    world
        The robot's world model, at the mission's start.
    planner, settings, on_episode, on_plan, name
        As :func:`run_mission` takes them.
    """

    def __init__(
        self,
        world: World,
        planner: Planner,
        settings: MissionSettings,
        *,
        on_episode: Callable[[World, Instance, int], bool | None] | None = None,
        on_plan: Callable[[World, Instance, list[int], int], None] | None = None,
        name: str = "",
    ) -> None:
        self.world = world
        self.planner = planner
        self.settings = settings
        self.on_episode = on_episode
        self.on_plan = on_plan
        true_map = world.map
        self.trace = MissionTrace(true_map.name, true_map.digest(), true_map.reachable_area(),
                                  settings.duration, settings.speed, planner=name)  # fmt: skip
        #: The previous plan's node keys: the planner's warm start.
        self.previous: list[Key] | None = None
        self.target = _Target()
        self.route_state = _Route()
        self.tally = _Tally()
        self.episode = 0
        self.reason = "time"

    def _time_left(self) -> bool:
        return self.world.time < self.settings.duration - 1e-9

    def run(self, wall0: float | None = None) -> MissionTrace:
        """Run the mission to its end; its trace (``wall0``: the perf_counter instant
        its wall time counts from, by default now)."""
        wall0 = time.perf_counter() if wall0 is None else wall0
        while self._time_left():
            if not self.step():
                break
        return self._finish(wall0)

    def step(self) -> bool:
        """One episode: sense, plan, record, route and drive; False when the mission
        ends (:attr:`reason` says why)."""
        t0 = time.perf_counter()
        inst = self.sense()
        t1 = time.perf_counter()
        if self.on_episode is not None and self.on_episode(self.world, inst, self.episode):
            self.reason = "stopped"
            return False
        answer, path = self.plan(inst)
        t2 = time.perf_counter()
        target = self.record(inst, answer, path, (t1 - t0, t2 - t1))
        if target is None:
            self.reason = self._why_no_target(inst)
            return False
        assert inst.keys is not None
        self.previous = [inst.keys[v] for v in path]
        cluster = self.world.cluster_of(target)
        self.target = _Target(target, set(cluster.members))
        if not self.route(cluster):
            logger.info("no route to cluster %s; marking it exhausted", cluster.key)
            self.world.exhausted.update(cluster.members)
            return True
        if self.drive():
            self._reached(cluster.representative)
        return True

    def sense(self) -> Instance:
        """The frontier nodes followed and clustered, and the episode's instance."""
        self.world.refresh()
        s = self.settings
        return self.world.to_instance(s.fidelity, s.horizon, s.frontload)

    def plan(self, inst: Instance) -> tuple[Sequence[int] | Any, list[int]]:
        """The planner's answer on ``inst`` (warm-started with the previous plan) and
        its path; the hook :attr:`on_plan` sees it before the robot moves."""
        answer: Sequence[int] | Any = [0] if inst.n == 1 else self.planner(inst, self.previous)
        path = path_of(answer, inst)
        if self.on_plan is not None:
            self.on_plan(self.world, inst, path, self.episode)
        return answer, path

    def _change(self, inst: Instance, key: str | None) -> str | None:
        """Why the previous target was left (:data:`CHANGES`), or None if it was not."""
        last = self.target
        if last.key is None or key == last.key:
            return None
        assert inst.keys is not None
        if last.reached:
            return "reached"
        if last.key in inst.keys:
            return "replanned"
        if any(last.members & set(c.members) for c in self.world.clusters):
            return "merged"
        return "vanished"

    def record(
        self,
        inst: Instance,
        answer: Sequence[int] | Any,
        path: list[int],
        times: tuple[float, float],
    ) -> str | None:
        """The episode added to the trace (``times``: seconds building the instance and
        planning); the key of the plan's first node, None without one."""
        world = self.world
        target = path[1] if len(path) > 1 else None
        heading = objective = target_cost = None
        assert inst.keys is not None
        key = None if target is None else str(inst.keys[target])
        if target is not None:
            objective = evaluate(inst, path).objective
            target_cost = float(inst.costs[inst.root, target])
            cx, cy = inst.coords[target]  # type: ignore[index]
            heading = math.atan2(cy - world.pose[1], cx - world.pose[0])
        tally = self.tally
        episode = Episode(world.time, world.pose, world.coverage.area, world.coverage.free_area,
                          inst.n - 1, tally.sensing, times[0], times[1], key, heading,
                          objective, target_cost, self._change(inst, key), tally.driven,
                          tally.idle, None if inst.n == 1 else proved_optimal(answer))  # fmt: skip
        self.trace.episodes.append(episode)
        self.episode += 1
        self.tally = _Tally()
        self.target.reached = False
        return key

    def _why_no_target(self, inst: Instance) -> str:
        if inst.n == 1:
            return "no frontier"
        if inst.budget < self.settings.horizon:
            return "time"  # what is left of the mission reaches no frontier
        return "no reachable frontier"

    def route(self, cluster: Any) -> bool:
        """The grid route to ``cluster``'s representative; False when there is none.

        The route already being driven is kept while the target stays the same
        (replanning the motion every period makes the robot dither between equal-cost
        ways)."""
        r = self.route_state
        if cluster.key != r.key or cluster.representative != r.node or len(r.cells) <= 1:
            self.route_state = _Route(self.world.route(cluster), cluster.key,
                                      cluster.representative)  # fmt: skip
        return len(self.route_state.cells) > 0

    def drive(self) -> bool:
        """Drive along the route for a replanning period, scanning after every step;
        whether the route's end was reached."""
        world, s, tally = self.world, self.settings, self.tally
        since = 0.0
        route = self.route_state.cells
        while since < s.replan_period - 1e-9 and self._time_left():
            dt = min(s.step, s.replan_period - since, s.duration - world.time)
            route, moved, _ = world.advance(route, dt)
            world.time += dt
            since += dt
            ts = time.perf_counter()
            before = world.coverage.area
            world.observe()
            tally.sensing += time.perf_counter() - ts
            tally.driven += moved
            if world.coverage.area - before < IDLE_AREA:
                tally.idle += moved
            if len(route) <= 1:
                break
        self.route_state.cells = route
        return len(route) <= 1

    def _reached(self, representative: int) -> None:
        """Reached: a frontier still there after looking from its own cell cannot be
        observed from here (the rays cannot see its unknown side)."""
        self.target.reached = True
        self.world.refresh()
        if representative in self.world.topo.graph:
            self.world.topo.block(representative)

    def _finish(self, wall0: float) -> MissionTrace:
        trace, world = self.trace, self.world
        trace.end_time = world.time
        trace.end_reason = self.reason
        trace.final_free_coverage = world.coverage.free_area
        trace.final_coverage = world.coverage.area
        trace.travelled = world.travelled
        trace.turning = world.turning
        trace.wall_time = time.perf_counter() - wall0
        return trace
