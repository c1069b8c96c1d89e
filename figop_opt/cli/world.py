"""The world-model commands of ``figop``: ``generate``, ``mission`` and ``show``.

Kept apart from :mod:`figop_opt.cli` (which imports it) so that neither file grows
past a readable size; both take their argument helpers from :mod:`figop_opt.cli.args`.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from figop_opt._checks import short_repr
from figop_opt.cli.args import (
    UsageError,
    check_distinct,
    check_once,
    check_output,
    frontload_arg,
    int_arg,
    number,
    seed_arg,
    time_limit_arg,
    workers_arg,
)
from figop_opt.frontload import PAPER_FIG
from figop_opt.io import atomic_write_text, read_text
from figop_opt.threads import cpus
from figop_opt.world import sets
from figop_opt.world.generate import GENERATORS
from figop_opt.world.names import ALIASES, DEFAULT_PLANNER, DEFAULT_PLANNERS, PLANNERS, planner_name

if TYPE_CHECKING:  # the mission loop imports the solvers: loaded when a command runs
    from figop_opt.instance import Instance
    from figop_opt.world.explorer import World
    from figop_opt.world.grid import GridMap
    from figop_opt.world.mission import MissionTrace

__all__ = ["COMMANDS", "add_parsers"]

logger = logging.getLogger("figop_opt.cli")

_PLANNER_HELP = (
    f"{', '.join(PLANNERS)}, or the solver names {', '.join(ALIASES)} "
    "(nearest is Greedy), in any case"
)


def _planner_arg(text: str) -> str:
    try:
        return planner_name(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--planner must be one of {_PLANNER_HELP}, got {text!r}"
        ) from None


#: Most seeds a study of missions takes (each seed is a mission per planner and world).
MAX_SEEDS = 10_000


def _seeds(text: str) -> list[int]:
    """Comma-separated seeds and ranges ``A-B`` (both ends in), none repeated."""
    out: list[int] = []
    for token in text.split(","):
        first, dash, last = token.strip().partition("-")
        if not dash:
            out.append(seed_arg(token))
            continue
        if not first.strip() or not last.strip():  # "-1", "3-": not a seed nor a range
            raise argparse.ArgumentTypeError(
                f"--seeds takes seeds >= 0 and ranges A-B, got {short_repr(token)}"
            )
        a, b = seed_arg(first), seed_arg(last)
        if b < a or b - a >= MAX_SEEDS:
            raise argparse.ArgumentTypeError(
                f"--seeds range must be A-B with A <= B and at most {MAX_SEEDS} seeds, "
                f"got {short_repr(token)}"
            )
        out.extend(range(a, b + 1))
        if len(out) > MAX_SEEDS:
            break
    if len(out) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"--seeds takes at most {MAX_SEEDS} seeds")
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"--seeds must not repeat a seed, got {short_repr(text)}")
    return out


def _point(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"--start must be X,Y in metres, got {text!r}")
    x, y = (number(v, name="--start") for v in parts)
    return (x, y)


def _positive(name: str) -> Any:
    return lambda t: number(t, name=name, minimum=0.0, strict=True)


def _add_world_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--map",
        default="maze",
        help="maze, subway, station, mine, cave (generated from --seed) or a map file "
        "(.yaml, .pgm, .png, .map, mine .txt); default maze",
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="map and noise seed (default 0)")
    p.add_argument(
        "--resolution",
        type=_positive("--resolution"),
        default=None,
        help="metres per cell (generators: 0.2; required for .png and .map files)",
    )
    p.add_argument(
        "--coarsen",
        type=lambda t: int_arg(t, name="--coarsen", minimum=1),
        default=1,
        metavar="K",
        help="merge K x K cells (any occupied -> occupied): for fine real maps (default 1)",
    )
    p.add_argument(
        "--planner",
        type=_planner_arg,
        default=DEFAULT_PLANNER,
        help=f"{_PLANNER_HELP} (default {DEFAULT_PLANNER}; Exact: FIG-GLS, then the exact "
        "portfolio on episodes of at most 25 clusters, 1 s each)",
    )
    p.add_argument(
        "--fidelity", choices=("multi", "low"), default=None,
        help="action costs: multi (local metric map, then the topological map; the "
        "paper's) or low (the topological map only); default: the planner's (low for "
        "FIG-LF, multi for the others)",
    )  # fmt: skip
    p.add_argument(
        "--start",
        type=_point,
        default=None,
        metavar="X,Y",
        help="the robot's start in metres (default: the map's)",
    )
    _add_mission_args(p)
    _add_world_model_args(p)


def _add_mission_args(p: argparse.ArgumentParser) -> None:
    """The mission's timing, planning horizon and F (``generate``, ``mission``, ``show``)."""
    p.add_argument(
        "--duration", type=_positive("--duration"), default=1800.0, metavar="S",
        help="mission time budget, s (default 1800)",
    )  # fmt: skip
    p.add_argument(
        "--speed", type=_positive("--speed"), default=1.0, metavar="M_PER_S",
        help="robot speed, m/s (default 1)",
    )  # fmt: skip
    p.add_argument(
        "--replan", type=_positive("--replan"), default=2.0, metavar="S",
        help="replanning period, s (default 2)",
    )  # fmt: skip
    p.add_argument(
        "--horizon", type=_positive("--horizon"), default=200.0, metavar="COST",
        help="planning horizon: the instances' budget cap, in action cost (metres of "
        "risk-weighted driving; default 200)",
    )  # fmt: skip
    p.add_argument(
        "--frontload",
        type=frontload_arg,
        default=PAPER_FIG,
        help="the instances' F (default logistic:1,50,10)",
    )


def _add_world_model_args(p: argparse.ArgumentParser) -> None:
    """The world model's options of ``generate``, ``mission`` and ``show``."""
    p.add_argument(
        "--roadmap",
        choices=("sparse", "dense"),
        default="sparse",
        help="the topological map: sparse (the paper's trail roadmap, default) or dense "
        "(every node within 10 m)",
    )
    p.add_argument(
        "--turn-rate",
        type=lambda t: (
            None if t == "none" else number(t, name="--turn-rate", minimum=0.0, strict=True)
        ),
        default=1.0,
        metavar="RAD_PER_S",
        help="how fast the robot turns, rad/s, or none for free turns (default 1)",
    )


def add_parsers(sub: Any) -> None:
    """Add the world commands (``generate``, ``mission``, ``show``, ``publish`` and
    ``study``) to the ``figop`` subparsers."""
    _add_generate(sub)
    _add_mission(sub)
    _add_show(sub)
    _add_publish(sub)
    _add_study(sub)


def _add_generate(sub: Any) -> None:
    """``figop generate``."""
    p = sub.add_parser(
        "generate", help="run an exploration mission and write instance snapshots + manifest"
    )
    _add_world_args(p)
    p.add_argument(
        "--snapshots",
        type=lambda t: int_arg(t, name="--snapshots", minimum=1),
        default=10,
        help="instances to write (default 10)",
    )
    p.add_argument(
        "--every",
        type=lambda t: int_arg(t, name="--every", minimum=1),
        default=10,
        help="planning episodes between snapshots (default 10)",
    )
    p.add_argument("--out", required=True, help="output folder (created if missing)")


def _add_mission(sub: Any) -> None:
    """``figop mission``."""
    p = sub.add_parser(
        "mission", help="run an exploration mission; write its trace JSON and its pictures"
    )
    _add_world_args(p)
    p.add_argument("--out", required=True, help="trace JSON file")
    p.add_argument(
        "--picture", default=None, metavar="PNG",
        help="also draw the world model of this mission, at --time (default: its last "
        "planning episode)",
    )  # fmt: skip
    p.add_argument(
        "--time", type=lambda t: number(t, name="--time", minimum=0.0), default=None,
        metavar="S", help="mission time of --picture: its first planning episode at or "
        "after it (s; default the last episode)",
    )  # fmt: skip
    p.add_argument(
        "--coverage", default=None, metavar="PNG",
        help="also draw this mission's coverage curve",
    )  # fmt: skip


def _add_show(sub: Any) -> None:
    """``figop show``."""
    p = sub.add_parser(
        "show",
        help="coverage curves of recorded missions (--trace), or a new mission's world "
        "model at a mission time",
    )
    _add_world_args(p)
    p.add_argument(
        "--trace",
        nargs="+",
        default=None,
        metavar="TRACE",
        help="draw the coverage curves these recorded missions (figop mission's trace "
        "files) reached; no mission is run",
    )
    p.add_argument(
        "--time",
        type=lambda t: number(t, name="--time", minimum=0.0),
        default=120.0,
        metavar="S",
        help="mission time of the picture (s, default 120): the new mission runs until "
        "then; with --trace, the coverage each recorded mission had then is printed",
    )
    p.add_argument("--out", required=True, help="world PNG file (coverage PNG with --trace)")
    p.add_argument("--coverage", default=None, help="also write the coverage curve PNG here")


def _add_publish(sub: Any) -> None:
    """``figop publish``."""
    p = sub.add_parser(
        "publish", help="make a published map-derived instance set again, byte for byte"
    )
    p.add_argument("name", choices=sorted(sets.RECIPES), help="the set")
    p.add_argument("--out", default=None, help="its folder (default ./instances/NAME)")
    p.add_argument(
        "--certify",
        action="store_true",
        help="also write solutions.json (exact portfolio; its resumable store in OUT/.certify)",
    )
    p.add_argument(
        "--exact-time-limit", type=time_limit_arg, default=None, metavar="S",
        help="seconds per exact run with --certify (default: 60)",
    )  # fmt: skip
    p.add_argument(
        "--workers",
        type=workers_arg,
        default=None,
        help="processes for --certify (default: the cores)",
    )


def _add_study(sub: Any) -> None:
    """``figop study``."""
    p = sub.add_parser("study", help="run a study (missions: the paper's Table I, Figs. 4-6)")
    p.add_argument("study", choices=("missions",), help="which study")
    p.add_argument("--out", default="study-missions", help="folder (default study-missions)")
    p.add_argument(
        "--planners",
        default=",".join(DEFAULT_PLANNERS),
        help=f"comma-separated, of {_PLANNER_HELP} (default {','.join(DEFAULT_PLANNERS)})",
    )
    p.add_argument(
        "--worlds", default="maze,subway", help="generators or map files (default maze,subway)"
    )
    p.add_argument(
        "--seeds",
        type=_seeds,
        default=list(range(5)),
        help="comma-separated seeds and ranges A-B (default 0-4)",
    )
    p.add_argument(
        "--duration", type=_positive("--duration"), default=1800.0, metavar="S",
        help="each mission's time budget, s (default 1800)",
    )  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=workers_arg,
        default=None,
        help="processes (default: the cores)",
    )
    where.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the missions on a Dask cluster: tcp://HOST:PORT of its scheduler, or local",
    )
    p.add_argument(
        "--roadmap",
        choices=("sparse", "dense"),
        default="sparse",
        help="the topological map: sparse (the paper's, default) or dense",
    )
    p.add_argument(
        "--no-regularization",
        action="store_true",
        help="skip the heading study (Fig. 6b) on the mine",
    )
    p.add_argument(
        "--exact", action="store_true", help="add the exact planner and the offline gap study"
    )


def _world_map(args: argparse.Namespace) -> GridMap:
    from figop_opt.world.loaders import load_map  # late: keeps --help light

    name = args.map
    try:
        if name in GENERATORS:
            kwargs = {} if args.resolution is None else {"resolution": args.resolution}
            return GENERATORS[name](args.seed, **kwargs).coarsened(args.coarsen)
        if not Path(name).exists():
            raise UsageError(
                f"--map: {name!r} is neither a generator ({', '.join(GENERATORS)}) nor a file"
            )
        return load_map(name, resolution=args.resolution).coarsened(args.coarsen)
    except ValueError as exc:
        raise UsageError(f"--map {name}: {exc}") from None


def _map_inputs(args: argparse.Namespace) -> list[str]:
    """The files ``--map`` reads (a ROS YAML's image too), none for a generator: the
    outputs must not be any of them."""
    from figop_opt.world.loaders import map_files  # late: keeps --help light

    if args.map is None or args.map in GENERATORS or not Path(args.map).exists():
        return []
    return map_files(args.map, resolution=args.resolution)


def _mission(
    args: argparse.Namespace, grid: GridMap, hook: Any = None, on_plan: Any = None
) -> MissionTrace:
    """Run the command's mission; on a terminal with a progress bar over mission time."""
    from tqdm import tqdm  # only for the progress bar

    from figop_opt.world.explorer import WorldParams  # late: keeps --help light
    from figop_opt.world.mission import run_mission  # late: keeps --help light
    from figop_opt.world.planners import named_planner  # late: keeps --help light

    planner, fidelity = named_planner(args.planner, seed=args.seed)
    bar = tqdm(
        total=round(args.duration), unit="s", desc=f"mission on {grid.name}",
        disable=not sys.stderr.isatty(), leave=False,
    )  # fmt: skip

    def episode(world: World, inst: Instance, k: int) -> bool:
        bar.update(max(0, min(round(world.time), bar.total) - bar.n))
        bar.set_postfix_str(f"{len(world.clusters)} clusters")
        return bool(hook(world, inst, k)) if hook is not None else False

    try:
        return run_mission(
            grid,
            planner,
            duration=args.duration,
            speed=args.speed,
            replan_period=args.replan,
            horizon=args.horizon,
            fidelity=args.fidelity or fidelity,
            frontload=args.frontload,
            seed=args.seed,
            start=args.start,
            on_episode=episode,
            on_plan=on_plan,
            params=WorldParams(roadmap=args.roadmap, turn_rate=args.turn_rate),
            name=args.planner,
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        bar.close()


def _cmd_generate(args: argparse.Namespace) -> int:
    from figop_opt.instance_set import write_instance_set  # late: keeps --help light

    out = Path(args.out)
    check_output(args.out, folder=True)
    grid = _world_map(args)
    snaps: list[tuple[str, Instance]] = []

    def hook(world: World, inst: Instance, episode: int) -> bool:
        if episode % args.every == 0 and inst.n > 1:
            snaps.append((f"{grid.name}-s{args.seed}-t{round(world.time):05d}", inst))
        return len(snaps) >= int(args.snapshots)

    trace = _mission(args, grid, hook)
    if not snaps:
        raise UsageError(f"the mission ended ({trace.end_reason}) before any snapshot")
    manifest = write_instance_set(
        snaps,
        out,
        name=out.name,
        description=(
            f"FIG-OP instances from an exploration mission on {grid.name} (seed {args.seed}, "
            f"planner {args.planner}, fidelity {args.fidelity or 'the planner default'}), one "
            f"every {args.every} planning episodes"
        ),
    )
    if len(snaps) < args.snapshots:
        logger.warning(
            "the mission ended (%s) after %d of %d snapshots",
            trace.end_reason,
            len(snaps),
            args.snapshots,
        )
    print(f"wrote {len(snaps)} instances and {manifest}")
    return 0


def _plan_keys(inst: Instance, path: list[int]) -> list[str]:
    assert inst.keys is not None
    return [str(inst.keys[v]) for v in path]


def _cmd_mission(args: argparse.Namespace) -> int:
    from figop_opt.world.render import render_coverage, render_world  # late: keeps --help light

    check_distinct({"--out": args.out, "--picture": args.picture, "--coverage": args.coverage})
    inputs = [args.map, *_map_inputs(args)]
    check_output(args.out, inputs=inputs, suffixes=(".json",))
    for option in (args.picture, args.coverage):
        check_output(option, inputs=inputs, suffixes=(".png",))
    grid = _world_map(args)
    last: dict[str, Any] = {}

    def on_plan(world: World, inst: Instance, path: list[int], k: int) -> None:
        if args.picture is None or "drawn" in last:
            return
        if args.time is not None and world.time >= args.time - 1e-9:
            render_world(world, args.picture, plan=_plan_keys(inst, path))
            last["drawn"] = world.time
        else:
            last["world"], last["plan"] = world, _plan_keys(inst, path)

    trace = _mission(args, grid, on_plan=on_plan)
    atomic_write_text(Path(args.out), trace.to_json() + "\n")
    written = [args.out]
    if args.picture is not None:
        if "drawn" not in last and "world" in last:
            # the world as it is after the mission's last drive, with its last plan
            render_world(last["world"], args.picture, plan=last["plan"])
            last["drawn"] = trace.end_time
        if "drawn" in last:
            written.append(f"{args.picture} (at {last['drawn']:.0f} s)")
        else:
            logger.warning("the mission had no planning episode to draw; no %s", args.picture)
    if args.coverage is not None:
        render_coverage(trace, args.coverage)
        written.append(args.coverage)
    t95 = trace.time_to(0.95)
    why = trace.end_reason
    if why == "time" and trace.end_time < trace.duration - 1e-6:
        left = trace.duration - trace.end_time
        why = f"time: the {left:.0f} s left reached no frontier"
    print(
        f"{grid.name} ({trace.planner}): ended at {trace.end_time:.0f} s of "
        f"{trace.duration:.6g} s ({why}), free area covered {trace.final_free_coverage:.0f} "
        f"of {trace.reachable_area:.0f} m^2 reachable "
        f"({100 * trace.final_free_coverage / trace.reachable_area:.1f} %; sensor footprint "
        f"{trace.final_coverage:.0f} m^2), time to 95 %: "
        f"{'-' if t95 is None else f'{t95:.0f} s'}, "
        f"A->B->A {trace.reversals()} of {len(trace.episodes)} episodes, "
        f"{trace.area_per_metre():.2f} m^2 per m driven, "
        f"wall {trace.wall_time:.1f} s; wrote {', '.join(written)}"
    )
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from figop_opt.world.mission import MissionTrace  # late: keeps --help light
    from figop_opt.world.render import render_coverage, render_world  # late: keeps --help light

    inputs = [args.map, *_map_inputs(args), *(args.trace or [])]
    check_distinct({"--out": args.out, "--coverage": args.coverage})
    check_output(args.out, inputs=inputs, suffixes=(".png",))
    check_output(args.coverage, inputs=inputs, suffixes=(".png",))
    if args.trace is not None:
        traces = []
        for file in args.trace:
            try:
                traces.append(MissionTrace.from_json(read_text(file)))
            except (ValueError, TypeError) as exc:
                raise UsageError(f"{file}: {exc}") from None
        render_coverage(traces, args.out)
        for file, tr in zip(args.trace, traces, strict=True):
            at = tr.coverage_at(float(args.time))
            print(
                f"{file}: {tr.planner or 'planner not recorded'} on {tr.map_name}, free area "
                f"covered at {float(args.time):g} s: {at:.0f} m^2 "
                f"({100 * at / tr.reachable_area:.1f} % of {tr.reachable_area:.0f} reachable)"
            )
        print(f"wrote {args.out}")
        return 0
    grid = _world_map(args)
    seen: dict[str, Any] = {}

    def on_plan(world: World, inst: Instance, path: list[int], k: int) -> None:
        if "drawn" in seen:
            return
        seen["world"], seen["instance"], seen["plan"] = world, inst, _plan_keys(inst, path)
        if world.time >= float(args.time) - 1e-9:
            render_world(world, args.out, plan=seen["plan"])
            seen["drawn"] = world.time

    trace = _mission(args, grid, lambda world, inst, k: "drawn" in seen, on_plan)
    if "world" not in seen:
        raise UsageError(f"the mission ended ({trace.end_reason}) before any planning episode")
    world, inst = seen["world"], seen["instance"]
    if "drawn" not in seen:  # the mission ended first: the world at its end
        render_world(world, args.out, plan=seen["plan"])
        seen["drawn"] = world.time
    written = [args.out]
    if args.coverage is not None:
        render_coverage(trace, args.coverage)
        written.append(args.coverage)
    print(
        f"a new mission ({args.planner}, {args.duration:g} s budget) drawn at "
        f"{seen['drawn']:.0f} s: free area covered {trace.final_free_coverage:.0f} m^2; wrote "
        f"{', '.join(written)} (figop mission --picture draws a recorded mission's own)"
    )
    logger.info("instance at the picture: %s", json.dumps({"n": inst.n, "budget": inst.budget}))
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from figop_opt.world import study  # late: keeps --help light

    if not sys.stderr.isatty():
        logging.getLogger("figop_opt.orchestration.sweep").setLevel(logging.INFO)  # progress lines
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    for option, names, given in (("--planners", planners, args.planners),
                                 ("--worlds", worlds, args.worlds)):  # fmt: skip
        if not names:
            raise UsageError(f"{option} must name at least one, got {short_repr(given)}")
    check_once("--planners", planners, planner_name)
    check_once("--worlds", worlds)
    workers = args.workers if args.workers is not None else cpus()
    try:
        jobs = study.jobs_for(
            planners,
            worlds,
            args.seeds,
            args.duration,
            regularization=not args.no_regularization,
            exact=args.exact,
            threads=1 if args.dask is not None else max(1, cpus() // workers),
            roadmap=args.roadmap,
        )
    except (ValueError, OSError) as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out)
    check_output(args.out, folder=True)
    try:
        rows = study.run_study(out, jobs, workers=workers, dask=args.dask)
    except ValueError as exc:  # the store (a symlink, a row of another study) or workers
        raise UsageError(str(exc)) from None
    except (ImportError, OSError, TypeError) as exc:
        if args.dask is None:
            raise UsageError(f"{args.out}: {exc}") from None
        raise UsageError(f"--dask {args.dask!r}: {exc}") from None
    keys = {j.key for j in jobs}
    written = study.report([r for r in rows if r["key"] in keys], out)
    print(
        f"{len(keys)} missions in {out / 'missions.jsonl'}; wrote "
        + ", ".join(str(p.name) for p in written)
    )
    return 0


#: The folder, inside a published set's, that ``figop publish --certify`` keeps its
#: resumable certify store in.
CERTIFY_STORE = ".certify"


def _cmd_publish(args: argparse.Namespace) -> int:
    out = Path(args.out if args.out is not None else Path("instances") / args.name)
    check_output(str(out), folder=True)
    _outside_sources(out)
    if not sys.stderr.isatty():
        logging.getLogger("figop_opt.orchestration.sweep").setLevel(logging.INFO)  # progress lines
    manifest = sets.build_set(args.name, out)
    print(f"wrote {manifest}")
    if args.certify:
        # The certify store (resumable) inside the folder asked for, never beside it.
        path = sets.write_certificates(
            out, work=out / CERTIFY_STORE,
            exact_time_limit=args.exact_time_limit, workers=args.workers,
        )  # fmt: skip
        print(f"wrote {path}")
    return 0


def _outside_sources(out: Path) -> None:
    """Refuse a set folder in the sources the sets are made from (or one holding them):
    publishing there would mix the set's files with its inputs."""
    sources = sets.SOURCES.resolve()
    where = out.resolve()
    if where == sources or sources in where.parents or where in sources.parents:
        raise UsageError(
            f"--out {str(out)!r}: lies in or holds {sources}, the sources the sets are "
            "made from; publish into a folder of its own"
        )


COMMANDS = {
    "generate": _cmd_generate,
    "mission": _cmd_mission,
    "show": _cmd_show,
    "study": _cmd_study,
    "publish": _cmd_publish,
}
