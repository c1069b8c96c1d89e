"""Whole missions: every generator and two real maps run to the end without error, a
small maze gets explored to at least 90 % of its reachable free area, the trace's
figures are consistent, FIG-GLS plugs in as a planner, and the world commands of the
command line (generate: same arguments, same bytes; show; mission; bad input)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import DATA, MAPS, RESOLUTION, shipped_maps

from figop_opt.cli import main
from figop_opt.instance_set import read_instance_set
from figop_opt.world import GridMap, WorldParams, cave, load_map, load_mine24, maze, mine, subway
from figop_opt.world.mission import (
    MissionTrace,
    method_planner,
    nearest_frontier,
    run_mission,
)


def _check_trace(trace: MissionTrace, grid: GridMap) -> None:
    cov = trace.free_coverages()
    assert np.all(np.diff(cov) >= 0)  # coverage only grows
    assert trace.final_free_coverage <= grid.reachable_area() + 1e-6
    assert trace.end_reason in ("time", "no frontier", "no reachable frontier")
    assert trace.end_time <= trace.duration + 1e-9
    for e in trace.episodes:
        assert e.planning_time >= 0 and e.update_time >= 0
        cell = grid.cell_of(*e.pose)
        assert cell is not None and not grid.occupied[cell]  # the robot stays in free space
    json.loads(trace.to_json())


@pytest.mark.parametrize(
    "make",
    [
        lambda: maze(1, size=(40.0, 40.0)),
        lambda: subway(1, size=(70.0, 64.0)),
        lambda: mine(1, size=(60.0, 50.0)),
        lambda: cave(1, size=(40.0, 40.0)),
    ],
    ids=["maze", "subway", "mine", "cave"],
)
def test_mission_on_each_generator_runs_to_the_end(make) -> None:  # type: ignore[no-untyped-def]
    """A short mission on every generator ends without error, with a consistent trace."""
    grid = make()
    trace = run_mission(grid, duration=150.0)
    assert trace.episodes and trace.travelled > 0
    _check_trace(trace, grid)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("make", "roadmap"),
    [
        (lambda: maze(1, size=(40.0, 40.0)), "sparse"),
        (lambda: mine(0, size=(60.0, 50.0)), "sparse"),
        (lambda: cave(1, size=(40.0, 40.0)), "sparse"),
        (lambda: maze(1, size=(40.0, 40.0)), "dense"),
    ],
    ids=["maze", "mine", "cave", "maze-dense"],
)
def test_no_frontier_means_the_world_is_explored(make, roadmap: str) -> None:  # type: ignore[no-untyped-def]
    """Run to the end on small worlds (Greedy: no clock in the loop), a mission that
    ends with "no frontier" has covered at least 99 % of the reachable free area: no
    frontier was dropped for want of a roadmap node near it."""
    grid = make()
    trace = run_mission(grid, duration=1800.0, params=WorldParams(roadmap=roadmap))
    assert trace.end_reason == "no frontier"
    assert trace.final_free_coverage >= 0.99 * trace.reachable_area


@pytest.mark.parametrize(
    "load",
    [
        lambda: load_map(MAPS / "mrpb_maze.yaml").coarsened(4),
        lambda: load_mine24(DATA / "maps" / "mine_fixture_24x24.txt"),
    ],
    ids=["mrpb_maze", "mine_fixture"],
)
def test_mission_on_real_maps_runs_to_the_end(load) -> None:  # type: ignore[no-untyped-def]
    """Missions on a real map and on the mine fixture end without error."""
    grid = load()
    trace = run_mission(grid, duration=120.0)
    _check_trace(trace, grid)


@pytest.mark.parametrize("path", shipped_maps(), ids=lambda p: p.name)
def test_short_mission_on_every_shipped_map(path: Path) -> None:
    """Every map of instances/sources/maps, coarsened to about 0.2 m cells, carries
    a short mission without error; the robot moves and keeps to free cells."""
    grid = load_map(path, resolution=RESOLUTION.get(path.name))
    grid = grid.coarsened(max(1, round(0.2 / grid.resolution)))
    trace = run_mission(grid, duration=40.0)
    _check_trace(trace, grid)
    assert trace.travelled > 0 or trace.end_reason == "no frontier"


@pytest.mark.slow
def test_small_maze_explored_to_90_percent() -> None:
    """Given enough time the nearest-frontier planner explores at least 90 % of the
    reachable free area of a small maze, and the trace's figures agree."""
    grid = maze(0, size=(40.0, 40.0))
    trace = run_mission(grid, nearest_frontier, duration=1200.0)
    _check_trace(trace, grid)
    share = trace.final_free_coverage / grid.reachable_area()
    assert share >= 0.90
    t90 = trace.time_to(0.9)
    assert t90 is not None and t90 <= trace.end_time
    assert trace.coverage_at(t90) >= 0.9 * grid.reachable_area()
    assert trace.coverage_at(0.0) == trace.episodes[0].free_coverage
    assert trace.coverage_rate() == pytest.approx(trace.final_free_coverage / trace.end_time)
    turns = trace.heading_changes()
    assert turns.size > 0 and np.all((turns >= 0) & (turns <= math.pi + 1e-12))


def test_fig_gls_plugs_in_as_a_planner_with_warm_starts() -> None:
    """FIG-GLS runs as the mission's planner, receiving the previous plan's keys."""
    calls: list[object] = []
    fig = method_planner("gls", seed=0)

    def spy(instance, previous):  # type: ignore[no-untyped-def]
        calls.append(previous)
        return fig(instance, previous)

    grid = maze(1, size=(40.0, 40.0))
    trace = run_mission(grid, spy, duration=40.0)
    _check_trace(trace, grid)
    assert calls[0] is None and any(c is not None for c in calls[1:])
    assert all(e.objective is None or e.objective >= 0 for e in trace.episodes)
    with pytest.raises(ValueError, match="method must be one of"):
        method_planner("best")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"speed": -1.0}, "speed must be > 0"),
        ({"duration": 0.0}, "duration must be > 0"),
        ({"replan_period": 0.0}, "replan_period must be >= 0.1, got 0.0"),
        ({"replan_period": 1e-9}, "replan_period must be >= 0.1, got 1e-09"),
        ({"step": -2.0}, "step must be >= 0.1"),
        ({"step": 0.01}, "step must be >= 0.1, got 0.01"),
        ({"horizon": float("inf")}, "horizon must be > 0"),
        ({"fidelity": "mid"}, "fidelity must be"),
    ],
)
def test_mission_bad_parameters(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad mission parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match=fragment):
        run_mission(maze(0, size=(30.0, 30.0)), **kwargs)


def test_sensor_map_and_start_bad_parameters() -> None:
    """r_sense <= 0, resolution <= 0 and a start inside a wall name their parameter."""
    from figop_opt.world import Lidar

    with pytest.raises(ValueError, match="r_sense"):
        Lidar(r_sense=0.0)
    with pytest.raises(ValueError, match="resolution"):
        maze(0, resolution=0.0)
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 5] = True
    with pytest.raises(ValueError, match="start"):
        GridMap(occ, 1.0, start=(5.5, 5.5))


def test_cli_generate_same_arguments_same_bytes(tmp_path: Path) -> None:
    """`figop generate` writes the snapshots and a manifest that checks; running it
    again with the same arguments gives the same bytes."""
    args = ["generate", "--map", "maze", "--seed", "2", "--snapshots", "3", "--every", "4"]
    out = tmp_path / "set"
    assert main([*args, "--out", str(out)]) == 0
    first = {p.name: p.read_bytes() for p in sorted(out.iterdir())}
    assert main([*args, "--out", str(out)]) == 0
    second = {p.name: p.read_bytes() for p in sorted(out.iterdir())}
    assert first == second and len(first) == 4
    entries = read_instance_set(out / "manifest.json")
    assert len(entries) == 3
    for entry, inst in entries:
        assert entry["meta"]["map"] == "maze" and inst.n == entry["n"] > 1
        assert np.isfinite(inst.costs).all()


def test_cli_show_and_mission_write_their_files(tmp_path: Path) -> None:
    """`figop show` writes the world and coverage PNGs; `figop mission` the trace."""
    png, cov = tmp_path / "w.png", tmp_path / "c.png"
    assert (
        main(["show", "--map", "maze", "--time", "20", "--out", str(png), "--coverage", str(cov)])
        == 0
    )
    for p in (png, cov):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trace = tmp_path / "t.json"
    assert main(["mission", "--map", "cave", "--duration", "30", "--out", str(trace)]) == 0
    data = json.loads(trace.read_text())
    assert data["map_name"] == "cave" and data["episodes"]
    back = MissionTrace.from_json(trace.read_text())
    assert json.loads(back.to_json()) == data  # the round trip keeps every figure
    curves = tmp_path / "curves.png"
    assert main(["show", "--trace", str(trace), str(trace), "--out", str(curves)]) == 0
    assert curves.read_bytes()[:4] == b"\x89PNG"


def test_cli_mission_draws_its_own_pictures(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``figop mission --picture --coverage`` draws the mission it ran (FIG-OP by
    default, recorded in the trace); ``show --trace`` reads the coverage the recorded
    mission had at ``--time`` from its trace, without running one."""
    trace, png, cov = tmp_path / "t.json", tmp_path / "w.png", tmp_path / "c.png"
    argv = ["mission", "--map", "cave", "--duration", "30", "--out", str(trace)]
    assert main([*argv, "--picture", str(png), "--time", "10", "--coverage", str(cov)]) == 0
    out = capsys.readouterr().out
    assert "(FIG-OP)" in out and "w.png (at 1" in out  # the first episode at or after 10 s
    for p in (png, cov):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = MissionTrace.from_json(trace.read_text())
    assert back.planner == "FIG-OP"
    assert (
        main(["show", "--trace", str(trace), "--time", "20", "--out", str(tmp_path / "s.png")]) == 0
    )
    line = capsys.readouterr().out.splitlines()[0]
    assert f"{back.coverage_at(20.0):.0f} m^2" in line and "FIG-OP on cave" in line
    same = tmp_path / "same.png"
    assert main([*argv[:-1], str(tmp_path / "u.json"), "--picture", str(same), "--coverage",
                 str(same)]) == 2  # fmt: skip
    assert not same.exists()


def test_trace_reader_names_the_bad_field(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A malformed trace file gives a ValueError naming the field, and one line on the
    command line."""
    with pytest.raises(ValueError, match="'map_digest' is missing"):
        MissionTrace.from_dict({"map_name": "x"})
    with pytest.raises(ValueError, match="not JSON"):
        MissionTrace.from_json("{")
    bad = tmp_path / "bad.json"
    bad.write_text('{"map_name": 1}')
    assert main(["show", "--trace", str(bad), "--out", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.json" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "c.png").exists()


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["generate", "--map", "nowhere", "--out", "X"], "neither a generator"),
        (["mission", "--speed", "-1", "--out", "X"], "--speed must be > 0"),
        (["show", "--map", "maze", "--resolution", "0", "--out", "X"], "--resolution"),
        (["generate", "--snapshots", "0", "--out", "X"], "--snapshots"),
    ],
)
def test_cli_world_bad_input_one_line(argv, fragment, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Bad input: one line on stderr naming the problem, exit status 2, nothing written."""
    argv = [str(tmp_path / a) if a == "X" else a for a in argv]
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_cli_mission_with_the_exact_planner(tmp_path: Path) -> None:
    """``figop mission --planner exact``: FIG-GLS's plan, then the exact portfolio on
    small episodes; every episode records whether its plan was proved."""
    trace = tmp_path / "t.json"
    assert main(["mission", "--map", "cave", "--duration", "20", "--planner", "exact",
                 "--out", str(trace)]) == 0  # fmt: skip
    back = MissionTrace.from_json(trace.read_text())
    assert back.episodes and all(isinstance(e.proved, bool) for e in back.episodes)


def _trace_dict() -> dict[str, Any]:
    episode = {"time": 0.0, "pose": [1.0, 2.0], "coverage": 10.0, "free_coverage": 8.0,
               "clusters": 3, "sense_time": 0.0, "update_time": 0.01, "planning_time": 0.01,
               "target": "c1", "heading": 0.5, "objective": 4.0, "target_cost": 3.0,
               "change": None, "driven": 0.0, "idle_driven": 0.0, "proved": None}  # fmt: skip
    return {"map_name": "maze", "map_digest": "ab", "reachable_area": 100.0, "duration": 60.0,
            "speed": 1.0, "episodes": [episode, {**episode, "time": 2.0, "change": "reached"}],
            "end_time": 4.0, "end_reason": "time", "final_free_coverage": 20.0,
            "final_coverage": 25.0, "travelled": 4.0, "turning": 0.0, "wall_time": 1.0,
            "planner": "FIG-OP"}  # fmt: skip


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        (("reachable_area",), 0, "'reachable_area' must be > 0"),
        (("reachable_area",), -5.0, "'reachable_area' must be a finite number >= 0"),
        (("duration",), "60", "'duration' must be a finite number"),
        (("end_time",), True, "'end_time' must be a finite number"),
        (("speed",), 10**400, "'speed' must be a finite number"),
        (("map_name",), "a\nb\x1b[31m", "'map_name' must be a printable string"),
        (("planner",), "x" * 5000, "'planner' must be a printable string of at most 1000"),
        (("episodes", 0, "pose"), 5, r"'episodes\[0\].pose' must be a list \[x, y\]"),
        (("episodes", 0, "pose"), [1.0, 2.0, 3.0], r"'episodes\[0\].pose' must be a list"),
        (("episodes", 1, "clusters"), 2.5, r"'episodes\[1\].clusters' must be an integer"),
        (("episodes", 1, "change"), "teleported", r"'episodes\[1\].change' must be one of"),
        (("episodes", 1, "proved"), "false", r"'episodes\[1\].proved' must be true or false"),
        (("episodes", 1, "target"), 7, r"'episodes\[1\].target' must be a printable"),
        (("episodes", 1, "time"), -1.0, r"'episodes\[1\].time' must be a finite number >= 0"),
        (("episodes", 1, "time"), 9.0, r"episodes\[1\].time 9.0 is not between"),
        (("episodes", 0, "time"), 3.0, r"episodes\[1\].time 2.0 is not between"),
    ],
)
def test_a_trace_file_with_a_field_out_of_kind_is_refused_naming_it(
    path: tuple[Any, ...], value: Any, fragment: str
) -> None:
    """Every field of a trace file is checked for its kind and range when read (a zero
    reachable area was a ZeroDivisionError in ``figop show``, a negative one printed
    -2555 %, episodes out of time order were taken, a name with control characters
    was printed to the terminal); a well-formed one is read as it was written."""
    good = _trace_dict()
    back = MissionTrace.from_dict(good)
    assert back.to_dict() == {**good, "episodes": [
        {**e, "pose": tuple(e["pose"])} for e in good["episodes"]]}  # fmt: skip
    bad = _trace_dict()
    where: Any = bad
    for step in path[:-1]:
        where = where[step]
    where[path[-1]] = value
    with pytest.raises(ValueError, match=fragment):
        MissionTrace.from_dict(bad)
