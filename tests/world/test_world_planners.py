"""The mission planners: the warm start's new nodes through method_planner, the
commitment rule, the exact planner, and the world model's robustness (unreachable
clusters, finite costs, the default start of a floor plan, a corridor whose two ends
used to make the plan alternate)."""

from __future__ import annotations

import numpy as np
import pytest

from figop_opt import Instance, evaluate
from figop_opt.heuristics import WarmStart
from figop_opt.heuristics._common import initial_sequence, problem_of
from figop_opt.result import SolutionStatus
from figop_opt.world import GridMap, World, maze, planners
from figop_opt.world.mission import run_mission
from figop_opt.world.planners import (
    Commitment,
    exact_planner,
    method_planner,
    nearest_frontier,
    path_of,
)


def _line(n: int, keys: list[str], rewards: list[float] | None = None) -> Instance:
    """Nodes on a line at x = 0 (the robot), 10, 20, ...; Euclidean costs."""
    x = np.arange(n, dtype=float) * 10.0
    costs = np.abs(x[:, None] - x[None, :])
    r = [0.0] + [5.0] * (n - 1) if rewards is None else rewards
    return Instance(costs=costs, rewards=r, budget=200.0, keys=tuple(keys))


def test_method_planner_passes_the_previous_instances_keys(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The second episode's warm start knows the first episode's keys, so that the
    clusters new since then are the new nodes of the paper's Algorithm 1, line 1."""
    seen: list[object] = []
    real = planners.plan

    def spy(instance, method, previous, **kw):  # type: ignore[no-untyped-def]
        seen.append(previous)
        return real(instance, method, previous, **kw)

    monkeypatch.setattr(planners, "plan", spy)
    planner = method_planner("gls", seed=0)
    first = _line(4, ["robot", "a", "b", "c"])
    res = planner(first, None)
    prev = [first.keys[v] for v in res.path]  # type: ignore[index, union-attr]
    second = _line(5, ["robot", "d", "a", "b", "c"])  # d appeared, nearest the robot
    planner(second, prev)
    assert seen[0] is None
    start = seen[1]
    assert isinstance(start, WarmStart)
    assert list(start.known) == ["robot", "a", "b", "c"]  # type: ignore[arg-type]
    # ... and "d" is therefore new: it leads the warm-start sequence.
    problem = problem_of(second)
    seq = initial_sequence(second, problem, start)
    assert second.keys[seq[0]] == "d"  # type: ignore[index]


def test_commitment_keeps_the_target_within_the_margin() -> None:
    """With a margin, the previous target is kept while the free plan is not better by
    more than the margin; without one, the free plan is taken."""
    # Robot at 0; a at 10 (reward 5), b at 12 (reward 5.2): the free plan goes to a
    # first (both on the same side, a on the way); previous target b is kept at 10 %.
    inst = _line(3, ["robot", "a", "b"], [0.0, 5.0, 5.2])
    free = path_of(nearest_frontier(inst), inst)
    assert free[1] == 1
    keep = Commitment(nearest_frontier, 0.1)
    kept = path_of(keep(inst, ["robot", "b"]), inst)
    assert kept[1] == 2
    assert evaluate(inst, kept).feasible
    assert path_of(Commitment(nearest_frontier, 0.0)(inst, ["robot", "b"]), inst)[1] == 1
    # A previous target that vanished is no constraint.
    assert path_of(keep(inst, ["robot", "zz"]), inst)[1] == 1
    with pytest.raises(ValueError, match="margin must be a number >= 0, got -1"):
        Commitment(nearest_frontier, -1)


def test_commitment_switches_when_the_new_plan_is_much_better() -> None:
    """A free plan better by more than the margin replaces the previous target."""
    x = np.asarray([0.0, 10.0, -100.0])  # b far behind the robot
    inst = Instance(
        costs=np.abs(x[:, None] - x[None, :]),
        rewards=[0.0, 50.0, 1.0],
        budget=200.0,
        keys=("robot", "a", "b"),
    )
    fig = method_planner("gls", seed=0)
    free = path_of(fig(inst, None), inst)
    assert free[1] == 1
    out = path_of(Commitment(method_planner("gls", seed=0), 0.1)(inst, ["robot", "b"]), inst)
    assert out[1] == 1


def test_exact_planner_proves_small_episodes() -> None:
    """On a small episode the exact planner returns a proved optimum at least as good as
    FIG-GLS's plan."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 60, size=(8, 2))
    costs = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    inst = Instance(
        costs=costs,
        rewards=[0.0, *rng.uniform(1, 10, 7)],
        budget=100.0,
        keys=tuple(f"k{i}" for i in range(8)),
    )
    res = exact_planner(time_limit=30.0, max_nodes=10)(inst, None)
    assert res.solution is SolutionStatus.OPTIMAL  # type: ignore[union-attr]
    heur = method_planner("gls", seed=0)(inst, None)
    assert res.objective >= heur.objective - 1e-9  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="max_nodes must be an int >= 1, got 0"):
        exact_planner(max_nodes=0)


def test_unreachable_pairs_get_finite_costs(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Two clusters both reachable from the robot but with no cost between them on the
    maps get the cost through the robot; the instance is finite (no crash)."""
    world = World(maze(0, size=(40.0, 40.0)))
    world.refresh()
    n = len(world.clusters) + 1
    assert n >= 3
    base = np.full((n, n), 5.0)
    np.fill_diagonal(base, 0.0)
    base[1, 2] = base[2, 1] = np.inf
    base[0, n - 1] = base[n - 1, 0] = np.inf  # one cluster unreachable: left out
    monkeypatch.setattr(World, "cost_matrix", lambda self, fidelity="multi": base.copy())
    inst = world.to_instance()
    assert inst.n == n - 1
    assert np.isfinite(inst.costs).all()
    assert inst.costs[1, 2] == pytest.approx(10.0)


def _floor_plan() -> GridMap:
    """A building drawn on a white page: free outside, walls, free rooms inside."""
    occ = np.zeros((120, 160), dtype=bool)
    occ[20:100, 20:140] = True  # the building's footprint
    occ[22:98, 22:138] = False  # its inside
    occ[22:98, 80] = True  # a wall between two rooms ...
    occ[55:65, 80] = False  # ... with a door
    return GridMap(occ, 0.2, name="plan")


def test_default_start_of_a_floor_plan_is_inside() -> None:
    """The outside of a floor plan touches the image border; the default start lies in
    the enclosed rooms, not outside (where the larger free region is)."""
    grid = _floor_plan()
    cell = grid.cell_of(*grid.start)  # type: ignore[misc]
    assert cell is not None
    r, c = cell
    assert 22 <= r < 98 and 22 <= c < 138
    # A map with no enclosed region keeps the largest region; an explicit start wins.
    open_map = GridMap(np.zeros((50, 50), dtype=bool), 0.2)
    assert open_map.cell_of(*open_map.start) is not None  # type: ignore[misc]
    moved = run_mission(grid, duration=6.0, start=(5.0, 5.0))
    assert moved.episodes[0].pose == pytest.approx((5.0, 5.0))
    with pytest.raises(ValueError, match="start"):
        run_mission(grid, duration=6.0, start=(4.1, 4.1 + 0.2 * 20))


def _corridor() -> GridMap:
    """A straight 3 m corridor, 80 m long, the robot in its middle: two frontiers of
    the same worth, one at each end (rooms beyond both)."""
    occ = np.ones((60, 500), dtype=bool)
    occ[25:40, 50:450] = False  # the corridor
    occ[5:55, 10:50] = False  # a room at each end
    occ[5:55, 450:490] = False
    return GridMap(occ, 0.2, start=(50.0, 6.5), name="corridor")


def test_between_two_equal_frontiers_the_robot_goes_to_one() -> None:
    """In a corridor with a frontier of equal worth at each end, FIG-OP goes to one of
    them: the robot leaves the middle, the first target rarely flips back (A -> B -> A
    in at most 5 % of the episodes) and a target is reached or explored on arrival."""
    trace = run_mission(_corridor(), method_planner("gls", seed=0), duration=120.0)
    xs = np.asarray([e.pose[0] for e in trace.episodes])
    assert np.abs(xs - 50.0).max() >= 25.0
    assert trace.reversals() <= 0.05 * len(trace.episodes)
    ch = trace.changes()
    assert ch["reached"] + ch["vanished"] + ch["merged"] >= 1


def test_start_on_the_command_line(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """figop mission --start puts the robot there; a start in a wall or off the map
    exits 2 with one line naming it, and writes nothing."""
    from figop_opt.cli import main

    out = tmp_path / "t.json"
    common = ["mission", "--map", "maze", "--duration", "4", "--out", str(out)]
    assert main([*common, "--start", "78.5,14.5"]) == 0
    capsys.readouterr()
    bad = tmp_path / "bad.json"
    code = main(["mission", "--map", "maze", "--duration", "4", "--out", str(bad),
                 "--start", "1000,1000"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "start" in err[0] and "1000" in err[0]
    assert not bad.exists()


def test_the_subway_livelock_is_gone() -> None:
    """A small subway (seed 1, 70 x 64 m) where FIG-OP's first target used to alternate
    between two clusters (19 A -> B -> A patterns in the first 45 episodes, the robot
    moving back and forth, 350 m^2 covered; before twin frontier nodes and falling IG
    were fixed): now at most 2 such patterns and the robot covers more.  In the world
    the livelock was found in (generator and world model of version 1)."""
    from figop_opt.world import WorldParams, subway

    trace = run_mission(
        subway(1, size=(70.0, 64.0), terrain=False),
        method_planner("gls", seed=0),
        duration=300.0,
        seed=1,
        params=WorldParams.version1(),
        on_episode=lambda world, inst, k: k >= 45,
    )
    assert len(trace.episodes) == 45
    assert trace.reversals() <= 2
    assert trace.final_free_coverage > 500.0
