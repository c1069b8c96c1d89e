"""The paper's mission study (its Table I, Figs. 4-6) as one resumable run.

:func:`run_study` runs planners x worlds x seeds of :func:`~figop_opt.world.run_mission`
on a local process pool and appends one JSON line per mission to
``missions.jsonl`` in the output folder; :func:`report` turns those lines into
``missions.csv``, ``table.md`` (Table I beside the paper's numbers, the mission
breakdown, and FIG-OP against each other planner paired by seed, :func:`paired`),
coverage curves per world (mean and min-max band per planner, like Fig. 4c)
and box plots of the time to 95 % and of the coverage at 30 min (or at the missions'
end, if they are shorter).

Three groups of missions (``kind``):

- ``table``: the paper's planners (FIG-OP, OP, Greedy, FIG-LF) and EXP on the default
  maze and subway, five seeds, 1800 s.
- ``regularization`` (Fig. 6b): FIG-OP, EXP and OP on a room-and-pillar mine, whose
  rough floor (:func:`~figop_opt.world.generate.terrain_risk`) and range-dependent,
  persistent risk estimates (:mod:`figop_opt.world.metric`) change as terrain is seen
  anew; the absolute change of heading to the first target between consecutive
  episodes, as box plots.
- ``exact`` (with ``exact=True``): the exact planner
  (:func:`~figop_opt.world.planners.exact_planner`) against FIG-OP on the subway, and,
  along recorded FIG-OP missions, the certified gap of FIG-GLS's plan at sampled
  episodes (its objective against the exact portfolio's bound, offline).

Measures, as the paper counts them: *coverage* is the area (m^2) that has been inside
the sensor's footprint (free cells and the walls the rays hit); the *95 % time* is when
the covered free area first reached 95 % of the free area reachable from the start;
the *coverage rate* is the coverage divided by the time at that moment, or at the end
of the mission when 95 % was never reached (so a world explored early is not charged
for the idle minutes after; the paper's subway rates and 95 % times agree with this
reading).  Free-area figures are also given, marked as such.

The world model is :class:`~figop_opt.world.explorer.WorldParams`' default (the
paper's sparse roadmap, STEP-like risk, a robot that turns) unless a study names the
``dense`` roadmap (:attr:`Job.roadmap`), the former dense topological map, so both can be
shown.  The missions run on a local process pool, or on a Dask cluster
(``dask=`` an address or ``"local"``), with the same rows.

Resuming: the store is append-only; a killed study started again with the same folder
skips the missions already there and runs the rest; a partly written last line is
detected and dropped; a mission is never written twice.  A map file's missions are
keyed by its content (:func:`world_digest`), so after the file or its image changed
they run again, and the report holds the new ones only.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import statistics
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from figop_opt._values import check_field, finite, is_real, short_repr
from figop_opt.evaluate import evaluate
from figop_opt.io import atomic_write_text
from figop_opt.models import portfolio
from figop_opt.orchestration.sweep import RowStore, run_tasks
from figop_opt.world.explorer import WorldParams
from figop_opt.world.generate import GENERATORS
from figop_opt.world.grid import GridMap
from figop_opt.world.loaders import load_map
from figop_opt.world.mission import MissionTrace, run_mission
from figop_opt.world.names import DEFAULT_PLANNERS, PLANNERS, planner_name
from figop_opt.world.planners import named_planner, path_of
from figop_opt.world.render import study_plots

__all__ = [
    "DEFAULT_PLANNERS",
    "PAPER",
    "PLANNERS",
    "Job",
    "check_rows",
    "jobs_for",
    "paired",
    "read_rows",
    "report",
    "run_study",
    "world_digest",
]

logger = logging.getLogger(__name__)

#: Offline gap study: every how many episodes an instance is taken (1: all), and the
#: exact portfolio's time limit on each (s).
GAP_EVERY, GAP_LIMIT = 1, 5.0

#: The paper's Table I: (world, planner) -> (rate, sd, coverage at 30 min or None, sd,
#: 95 % time in minutes or None, sd, planning time s, sd).
PAPER: dict[tuple[str, str], tuple[Any, ...]] = {
    ("maze", "FIG-OP"): (150.3, 7.4, 4577, 165, None, None, 0.22, 0.42),
    ("maze", "OP"): (121.7, 6.3, 3822, 275, None, None, 0.12, 0.34),
    ("maze", "Greedy"): (154.3, 8.0, 4646, 257, None, None, 0.02, 0.04),
    ("maze", "FIG-LF"): (113.5, 7.0, 3468, 250, None, None, 0.15, 0.42),
    ("subway", "FIG-OP"): (163.7, 20.5, None, None, 12.07, 1.53, 0.08, 0.08),
    ("subway", "OP"): (142.8, 14.1, None, None, 13.71, 0.98, 0.05, 0.06),
    ("subway", "Greedy"): (135.4, 17.2, None, None, 14.64, 1.83, 0.01, 0.01),
    ("subway", "FIG-LF"): (130.8, 19.4, None, None, 14.47, 2.15, 0.09, 0.56),
}


@dataclass(frozen=True)
class Job:
    """One mission of a study."""

    kind: str
    world: str
    planner: str
    seed: int
    duration: float
    threads: int = 1
    #: The topological map (:attr:`WorldParams.roadmap`).
    roadmap: str = "sparse"
    #: A map file's content (:func:`world_digest`); empty for a generator.
    digest: str = ""

    @property
    def key(self) -> str:
        """The row's identity in the store: a map file's world with its content's digest
        (so that a study resumed after the file changed runs its missions again), and the
        roadmap named when not the default."""
        world = f"{self.world}@{self.digest}" if self.digest else self.world
        key = f"{self.kind}/{world}/{self.planner}/{self.seed}/{self.duration:g}"
        return key if self.roadmap == "sparse" else f"{key}/{self.roadmap}"


def world_digest(world: str) -> str:
    """The first 16 hex digits of a map file's world as loaded
    (:meth:`~figop_opt.world.grid.GridMap.digest`: its occupancy, risk, resolution,
    origin and start; the YAML and its image alike), or ``""`` for a generator's name.

    Raises
    ------
    ValueError, OSError
        As :func:`~figop_opt.world.loaders.load_map`, for a file it cannot load.
    """
    if world in GENERATORS:
        return ""
    return load_map(world).digest()[:16]


def jobs_for(
    planners: Sequence[str] = DEFAULT_PLANNERS,
    worlds: Sequence[str] = ("maze", "subway"),
    seeds: Iterable[int] = range(5),
    duration: float = 1800.0,
    *,
    regularization: bool = True,
    exact: bool = False,
    threads: int = 1,
    roadmap: str = "sparse",
) -> list[Job]:
    """The missions of a study.  A planner is named as in
    :mod:`figop_opt.world.names` (an alias becomes the planner's name).

    Raises
    ------
    ValueError
        For an unknown planner, world or roadmap, naming it; for no planner, world or
        seed; a seed that is negative, a duration that is not positive and finite, or a
        thread count below 1.
    TypeError
        For a seed, duration or thread count of the wrong type.
    """
    if roadmap not in ("sparse", "dense"):
        raise ValueError(f"roadmap must be 'sparse' or 'dense', got {roadmap!r}")
    planners = list(dict.fromkeys(planner_name(p) for p in _names("planners", planners)))
    seeds = _check_study(planners, _names("worlds", worlds), seeds, duration, threads)
    for w in worlds:
        if w not in GENERATORS and not Path(w).is_file():
            raise ValueError(
                f"world must be one of {', '.join(GENERATORS)} or a map file, got {w!r}"
            )
    duration = float(duration)
    r = roadmap
    digests = {w: world_digest(w) for w in worlds}
    jobs = [
        Job("table", w, p, s, duration, threads, r, digests[w])
        for w in worlds
        for p in planners
        for s in seeds
    ]
    if regularization:
        jobs += [
            Job("regularization", "mine", p, s, duration, threads, r)
            for p in ("FIG-OP", "EXP", "OP")
            for s in seeds
        ]
    if exact:
        jobs += [
            Job("exact", "subway", p, s, duration, threads, r)
            for p in ("FIG-OP", "Exact")
            for s in seeds
        ]
        jobs += [
            Job("gap", w, "FIG-OP", s, duration, threads, r, digests[w])
            for w in worlds
            for s in seeds
        ]
    return jobs


def _names(name: str, given: Sequence[str]) -> Sequence[str]:
    """``given``, refused when it is one string rather than a sequence of names."""
    if isinstance(given, (str, bytes)):
        raise TypeError(f"{name} must be a sequence of names, got {short_repr(given)}")
    return given


def _check_study(
    planners: Sequence[str],
    worlds: Sequence[str],
    seeds: Iterable[int],
    duration: float,
    threads: int,
) -> list[int]:
    """The seeds of a study, after :func:`jobs_for`'s checks of its lists, duration and
    threads (see its Raises)."""
    if not planners:
        raise ValueError("planners must name at least one planner, got none")
    if not worlds:
        raise ValueError("worlds must name at least one world, got none")
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed, got none")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
            raise TypeError(f"seeds must be ints, got {short_repr(s)} ({type(s).__name__})")
        if s < 0:
            raise ValueError(f"seeds must be >= 0, got {s}")
    if isinstance(duration, bool) or not isinstance(duration, (int, float, np.number)):
        raise TypeError(f"duration must be a number, got {short_repr(duration)}")
    if not (finite(duration) and float(duration) > 0):
        raise ValueError(f"duration must be a positive finite number, got {short_repr(duration)}")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise TypeError(f"threads must be an int, got {short_repr(threads)}")
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    return [int(s) for s in seeds]


def _map(world: str, seed: int) -> GridMap:
    if world in GENERATORS:
        return GENERATORS[world](seed)

    return load_map(world)


def run_job(job: Job) -> dict[str, Any]:
    """Run one mission and return its row (see the module docstring for the measures)."""
    grid = _map(job.world, job.seed)
    planner, fidelity = named_planner(job.planner, seed=job.seed, threads=job.threads)
    params = WorldParams(roadmap=job.roadmap)  # type: ignore[arg-type]
    recorded: list[tuple[Any, list[int]]] = []
    if job.kind == "gap":
        inner = planner
        counter = [0]

        def recording(instance: Any, previous: Any) -> Any:
            answer = inner(instance, previous)
            if len(recorded) * GAP_EVERY <= counter[0] and instance.n > 1:
                recorded.append((instance, path_of(answer, instance)))
            counter[0] += 1
            return answer

        planner = recording
    trace = run_mission(
        grid,
        planner,
        duration=job.duration,
        fidelity=fidelity,
        params=params,
        seed=job.seed,
        name=job.planner,
    )
    row = summarize(trace)
    row.update(
        key=job.key,
        kind=job.kind,
        world=job.world,
        planner=job.planner,
        seed=job.seed,
        roadmap=job.roadmap,
    )
    if job.kind == "regularization":
        row["headings"] = [float(v) for v in trace.heading_changes()]
    if job.kind == "gap":
        row["gaps"] = _gaps(recorded)
    return row


def _gaps(recorded: list[tuple[Any, list[int]]]) -> list[dict[str, Any]]:

    out = []
    for inst, path in recorded:
        obj = evaluate(inst, path).objective
        exact = portfolio.solve(inst, time_limit=GAP_LIMIT, initial=path)
        bound = exact.bound
        gap = None if bound is None or bound <= 0 else max(0.0, (bound - obj) / bound)
        out.append(
            {
                "n": inst.n - 1,
                "objective": obj,
                "exact_objective": exact.objective,
                "bound": bound,
                "gap": gap,
                "proved": exact.solution.value == "optimal",
            }
        )
    return out


def summarize(trace: MissionTrace) -> dict[str, Any]:
    """The figures of one mission (a study row without its identity)."""
    t95 = trace.time_to(0.95)
    # A mission that ran out of time ran for its whole duration (it may stop a little
    # early when what is left of it reaches no frontier).
    at = (
        t95 if t95 is not None else trace.duration if trace.end_reason == "time" else trace.end_time
    )
    rate = 60.0 * trace.footprint_at(at) / at if at > 0 else 0.0
    free_rate = 60.0 * trace.coverage_at(at) / at if at > 0 else 0.0
    t30 = min(1800.0, trace.duration)
    plan = [e.planning_time for e in trace.episodes]
    costs = [e.target_cost for e in trace.episodes if e.target_cost is not None]
    n = len(trace.episodes)
    grid = np.arange(0.0, trace.end_time + 1e-9, 10.0)
    curve = [[float(t), trace.footprint_at(t), trace.coverage_at(t)] for t in grid]
    return {
        "map": trace.map_name,
        "duration": trace.duration,
        "reachable_area": trace.reachable_area,
        "end_time": trace.end_time,
        "end_reason": trace.end_reason,
        "rate": rate,
        "free_rate": free_rate,
        "coverage_30": trace.footprint_at(t30),
        "free_coverage_30": trace.coverage_at(t30),
        "final_coverage": trace.final_coverage,
        "final_free_coverage": trace.final_free_coverage,
        "t95": t95,
        "planning_mean": statistics.fmean(plan) if plan else 0.0,
        "planning_sd": statistics.pstdev(plan) if plan else 0.0,
        "episodes": n,
        "reversals": trace.reversals(),
        "reversal_share": trace.reversals() / n if n else 0.0,
        **trace.changes(),
        "area_per_metre": trace.area_per_metre(),
        "idle_share": trace.idle_share(),
        "travelled": trace.travelled,
        "turning": trace.turning,
        "target_cost": statistics.fmean(costs) if costs else None,
        "proved_share": trace.proved_share(),
        "wall_time": trace.wall_time,
        "curve": curve,
    }


# -- the store ---------------------------------------------------------------------------


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The complete rows of a store, in order, each key once (:class:`RowStore`)."""
    return RowStore(path).rows()


def _job_key(job: Job) -> str:
    return job.key


def run_study(
    out: str | Path,
    jobs: Sequence[Job],
    *,
    workers: int | None = None,
    progress: bool | None = None,
    dask: Any = None,
) -> list[dict[str, Any]]:
    """Run the missions not yet in ``out/missions.jsonl`` and return every row
    (:func:`figop_opt.orchestration.sweep.run_tasks`).

    Parameters
    ----------
    out
        The study's folder (created if missing).
    jobs
        The missions (:func:`jobs_for`).
    workers
        Processes (default: the cores this process may use); 1 runs in this process.
    progress
        A tqdm bar (default: when stderr is a terminal); log lines otherwise.
    dask
        A Dask scheduler's address, ``"local"`` (a ``LocalCluster``) or a
        ``distributed.Client``: run the missions there instead of the pool (the same
        rows; ``workers`` is then ignored).

    Raises
    ------
    ValueError
        For a bad ``workers``.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    store = RowStore(folder / "missions.jsonl")
    check_rows(store.rows(), jobs, store.path)
    return run_tasks(
        jobs, run_job, store, _job_key,
        workers=workers, progress=progress, unit="mission", dask=dask,
    )  # fmt: skip


#: A study row's fields by kind (as :func:`figop_opt._values.check_field`
#: reads them): the identity, then :func:`summarize`'s figures.
_ROW_KINDS: dict[str, str] = {
    "kind": "text", "world": "text", "planner": "text", "roadmap": "text", "seed": "count",
    "map": "text", "end_reason": "text", "duration": "number", "end_time": "number",
    "reachable_area": "number", "rate": "number", "free_rate": "number",
    "coverage_30": "number", "free_coverage_30": "number", "final_coverage": "number",
    "final_free_coverage": "number", "t95": "number?", "planning_mean": "number",
    "planning_sd": "number", "episodes": "count", "reversals": "count",
    "reversal_share": "number", "reached": "count", "vanished": "count", "merged": "count",
    "replanned": "count", "area_per_metre": "number", "idle_share": "number",
    "travelled": "number", "turning": "number", "target_cost": "number?",
    "proved_share": "number?", "wall_time": "number",
}  # fmt: skip


def check_rows(rows: Sequence[dict[str, Any]], jobs: Sequence[Job], store: Path) -> None:
    """Check the stored rows of ``jobs`` before they count: each holds every figure of
    its kind (a finite number, a count, a name), its identity is its key's job, and its
    curve, headings and gaps are lists of numbers; rows of other jobs are left alone.

    Raises
    ------
    ValueError
        Naming the store, the row and the field (a damaged or forged store: remove the
        row, or run the study into a new folder).
    """
    by_key = {j.key: j for j in jobs}
    for r in rows:
        job = by_key.get(r.get("key"))  # type: ignore[arg-type]
        if job is None:
            continue
        where = f"{store}: row {job.key!r}"
        try:
            for name, kind in _ROW_KINDS.items():
                if name not in r:
                    raise ValueError(f"field {name!r} is missing")
                check_field(name, r[name], kind)
            for name in ("kind", "world", "planner", "seed", "roadmap"):
                if r[name] != getattr(job, name):
                    raise ValueError(f"field {name!r} is {r[name]!r}, its key's is "
                                     f"{getattr(job, name)!r}")  # fmt: skip
            if r["duration"] != job.duration or r["reachable_area"] <= 0:
                raise ValueError("its duration or reachable area is not its job's")
            _check_lists(r, job)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None


def _check_lists(r: dict[str, Any], job: Job) -> None:
    """A row's curve (``[t, footprint, free]`` triples), headings and gaps."""
    curve = r.get("curve")
    if not isinstance(curve, list) or not all(
        isinstance(c, list) and len(c) == 3 and all(is_real(v) and v >= 0 for v in c) for c in curve
    ):
        raise ValueError("field 'curve' must be a list of [t, footprint, free] of numbers >= 0")
    if job.kind == "regularization":
        h = r.get("headings")
        if not isinstance(h, list) or not all(is_real(v) for v in h):
            raise ValueError("field 'headings' must be a list of numbers")
    if job.kind == "gap":
        gaps = r.get("gaps")
        if not isinstance(gaps, list) or not all(
            isinstance(g, dict) and (g.get("gap") is None or is_real(g.get("gap"))) for g in gaps
        ):
            raise ValueError("field 'gaps' must be a list of records with a numeric 'gap'")


# -- the report --------------------------------------------------------------------------

CSV_FIELDS = (
    "kind", "world", "roadmap", "planner", "seed", "map", "duration", "end_time", "end_reason",
    "rate", "free_rate", "coverage_30", "free_coverage_30", "final_coverage",
    "final_free_coverage", "reachable_area", "t95", "planning_mean", "planning_sd",
    "episodes", "reversals", "reversal_share", "reached", "vanished", "merged",
    "replanned", "area_per_metre", "idle_share", "travelled", "turning", "target_cost",
    "proved_share", "wall_time",
)  # fmt: skip


def _ms(values: Sequence[float], digits: int = 1) -> str:
    if not values:
        return "-"
    mean = statistics.fmean(values)
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{mean:.{digits}f} ({sd:.{digits}f})"


def _paper(world: str, planner: str, col: int, digits: int) -> str:
    row = PAPER.get((world, planner))
    if row is None or row[col] is None:
        return "-"
    return f"{row[col]:.{digits}f} ({row[col + 1]:.{digits}f})"


def _by_planner(
    rows: Sequence[dict[str, Any]], world: str | None = None, planners: Sequence[str] = ()
) -> Iterator[tuple[str, list[dict[str, Any]]]]:
    """Each planner (by default those of ``rows``, in order) with its rows, of one world
    if given; planners without any are skipped."""
    for p in planners or list(dict.fromkeys(r["planner"] for r in rows)):
        rs = [r for r in rows if r["planner"] == p and (world is None or r["world"] == world)]
        if rs:
            yield p, rs


def paired(
    rows: Sequence[dict[str, Any]], planner: str, other: str, field: str = "rate"
) -> dict[str, Any] | None:
    """``planner`` against ``other`` on the seeds both ran (rows of one world): the
    ratio of their means minus one, the mean and standard error of the per-seed ratios
    minus one, and on how many seeds ``planner`` is ahead; None with fewer than two
    shared seeds.

    A mission is chaotic (one different first target and the rest of it differs), so
    two planners' means over five seeds differ by several per cent by chance alone;
    pairing by seed (the same map and noise) and the standard error say how much of a
    difference the seeds support.
    """
    a = {r["seed"]: float(r[field]) for r in rows if r["planner"] == planner}
    b = {r["seed"]: float(r[field]) for r in rows if r["planner"] == other}
    seeds = sorted(s for s in a.keys() & b.keys() if b[s] > 0)
    if len(seeds) < 2:
        return None
    ratios = [a[s] / b[s] - 1.0 for s in seeds]
    mean_a = statistics.fmean(a[s] for s in seeds)
    mean_b = statistics.fmean(b[s] for s in seeds)
    return {
        "seeds": len(seeds),
        "of_means": mean_a / mean_b - 1.0,
        "mean": statistics.fmean(ratios),
        "se": statistics.stdev(ratios) / math.sqrt(len(ratios)),
        "ahead": sum(1 for v in ratios if v > 0),
    }


def _paired_markdown(rows: Sequence[dict[str, Any]], planners: Sequence[str]) -> str:
    """The first planner (FIG-OP when it ran) against each other one, paired by seed."""
    ran = [p for p, _ in _by_planner(rows, planners=planners)]
    if not ran:
        return ""
    first = "FIG-OP" if "FIG-OP" in ran else ran[0]
    lines = []
    for other in ran:
        if other == first:
            continue
        pr = paired(rows, first, other)
        if pr is None:
            continue
        lines.append(
            f"| {first} against {other} | {pr['seeds']} | {100 * pr['of_means']:+.1f} % "
            f"| {100 * pr['mean']:+.1f} % ({100 * pr['se']:.1f} %) "
            f"| {pr['ahead']} of {pr['seeds']} |\n"
        )
    if not lines:
        return ""
    head = (
        "| coverage rate, paired by seed | seeds | ratio of the means | mean of the "
        "per-seed ratios (standard error) | seeds ahead |\n|---|---|---|---|---|\n"
    )
    return head + "".join(lines) + "\n"


def table_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Table I beside the paper's, the mission breakdown, and the other groups."""
    out = io.StringIO()
    table = [r for r in rows if r["kind"] == "table"]
    worlds = list(dict.fromkeys(r["world"] for r in table))
    planners = list(dict.fromkeys(r["planner"] for r in table))
    # The paper's figures are of 30-minute missions: beside a study of other missions
    # they would compare different things.
    at = min(1800.0, max((r.get("duration", 1800.0) for r in table), default=1800.0))
    at_label = f"{at / 60:g} min" if at % 60 == 0 else f"{at:g} s"
    with_paper = all(r.get("duration", 1800.0) >= 1800.0 for r in table)
    if table:
        out.write(
            "Figures are the mean over seeds with the standard deviation in parentheses. "
            "Coverage is the sensor footprint (free cells seen and walls hit, the paper's "
            "measure); free coverage is the true free area seen. "
            + (
                "The paper's columns are its Table I (mean and standard deviation).\n\n"
                if with_paper
                else f"These missions last {at_label}, so the paper's Table I (30-minute "
                "missions) is not beside them.\n\n"
            )
        )
    for world in worlds:
        out.write(f"### {world}\n\n")
        _table_one(out, table, world, planners, at_label, with_paper)
        _breakdown(out, table, world, planners, at_label)
        out.write("\n")
        out.write(_paired_markdown([r for r in table if r["world"] == world], planners))
    _regularization(out, [r for r in rows if r["kind"] == "regularization"], at_label)
    _exact_group(out, [r for r in rows if r["kind"] == "exact"])
    _gap_group(out, [r for r in rows if r["kind"] == "gap"])
    return out.getvalue()


def _table_one(
    out: io.StringIO,
    table: Sequence[dict[str, Any]],
    world: str,
    planners: Sequence[str],
    at_label: str,
    with_paper: bool,
) -> None:
    """One world's rows of Table I, beside the paper's when the missions are its."""
    paper_head = " paper |" if with_paper else ""
    heads = [
        f"coverage rate m²/min |{paper_head}",
        f" coverage at {at_label} m² |{paper_head}",
        f" 95 % time min (reached) |{paper_head}",
        f" planning s |{paper_head}",
    ]
    cols = 2 + (8 if with_paper else 4)
    out.write("| planner | seeds | " + "".join(heads) + "\n" + "|---" * cols + "|\n")
    for p, rs in _by_planner(table, world, planners):
        t95 = [r["t95"] / 60 for r in rs if r["t95"] is not None]
        cells = [
            (_ms([r["rate"] for r in rs]), _paper(world, p, 0, 1)),
            (_ms([r["coverage_30"] for r in rs], 0), _paper(world, p, 2, 0)),
            (f"{_ms(t95, 2)} ({len(t95)}/{len(rs)})", _paper(world, p, 4, 2)),
            (_ms([r["planning_mean"] for r in rs], 3), _paper(world, p, 6, 2)),
        ]
        line = "".join(f" {a} | {b} |" if with_paper else f" {a} |" for a, b in cells)
        out.write(f"| {p} | {len(rs)} |{line}\n")


def _breakdown(
    out: io.StringIO,
    table: Sequence[dict[str, Any]],
    world: str,
    planners: Sequence[str],
    at_label: str,
) -> None:
    """One world's mission breakdown: free coverage, reversals, target changes, driving."""
    out.write(
        f"\n| planner | free coverage at {at_label} m² | A→B→A share % | target changes: "
        "reached / vanished / merged / replanned | free m² per m driven | idle driving % "
        "| turning % of the time | mean cost to target m |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    for p, rs in _by_planner(table, world, planners):
        ch = "/".join(
            f"{statistics.fmean([r[c] for r in rs]):.0f}"
            for c in ("reached", "vanished", "merged", "replanned")
        )
        tc = [r["target_cost"] for r in rs if r["target_cost"] is not None]
        turning = [
            100 * r["turning"] / r["end_time"] for r in rs if "turning" in r and r["end_time"] > 0
        ]
        out.write(
            f"| {p} | {_ms([r['free_coverage_30'] for r in rs], 0)} "
            f"| {_ms([100 * r['reversal_share'] for r in rs], 2)} | {ch} "
            f"| {_ms([r['area_per_metre'] for r in rs], 2)} "
            f"| {_ms([100 * r['idle_share'] for r in rs])} "
            f"| {_ms(turning)} "
            f"| {_ms(tc)} |\n"
        )


def _regularization(out: io.StringIO, reg: Sequence[dict[str, Any]], at_label: str) -> None:
    """The heading changes of the regularization group (Fig. 6b)."""
    if not reg:
        return
    out.write(
        "### regularization (mine)\n\n| planner | seeds | heading change "
        f"median deg | mean deg | 75th percentile deg | coverage at {at_label} m² |\n"
        "|---|---|---|---|---|---|\n"
    )
    for p, rs in _by_planner(reg):
        h = np.degrees(np.concatenate([np.asarray(r["headings"], dtype=float) for r in rs]))
        stats = (  # no heading change at all: missions too short for two episodes
            f"{np.median(h):.1f} | {h.mean():.1f} | {np.percentile(h, 75):.1f}"
            if h.size else "- | - | -"
        )  # fmt: skip
        out.write(f"| {p} | {len(rs)} | {stats} | {_ms([r['coverage_30'] for r in rs], 0)} |\n")
    out.write("\n")


def _exact_group(out: io.StringIO, ex: Sequence[dict[str, Any]]) -> None:
    """The exact planner against FIG-OP in missions."""
    if not ex:
        return
    out.write(
        "### exact planning in missions (subway)\n\n| planner | seeds | coverage m² "
        "| proved optimal % | planning s |\n|---|---|---|---|---|\n"
    )
    for p, rs in _by_planner(ex):
        pr = [100 * r["proved_share"] for r in rs if r["proved_share"] is not None]
        out.write(
            f"| {p} | {len(rs)} | {_ms([r['final_coverage'] for r in rs], 0)} "
            f"| {_ms(pr)} | {_ms([r['planning_mean'] for r in rs], 3)} |\n"
        )
    out.write("\n")


def _gap_group(out: io.StringIO, gap_rows: Sequence[dict[str, Any]]) -> None:
    """FIG-GLS's plans along FIG-OP missions against the exact bound."""
    if not gap_rows:
        return
    out.write(
        "### FIG-GLS's plans against the exact bound (offline)\n\n"
        f"Every episode of the FIG-OP missions, the exact portfolio {GAP_LIMIT:g} s on "
        "each; optimal: proved, and FIG-GLS's plan within the certification tolerance "
        "(1e-4) of the bound.\n\n| world | seeds | instances | clusters | proved | "
        "FIG-GLS optimal | certified gap mean % | worst % |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    for world in dict.fromkeys(r["world"] for r in gap_rows):
        rs = [r for r in gap_rows if r["world"] == world]
        gaps = [g for r in rs for g in r["gaps"]]
        if not gaps:
            continue
        proved = [g for g in gaps if g["proved"]]
        hit = [g for g in proved if g["gap"] is not None and g["gap"] <= 1e-4]
        certified = [g["gap"] for g in gaps if g["gap"] is not None] or [0.0]
        out.write(
            f"| {world} | {len(rs)} | {len(gaps)} | {min(g['n'] for g in gaps)}-"
            f"{max(g['n'] for g in gaps)} | {len(proved)} | {len(hit)} "
            f"({100 * len(hit) / len(gaps):.1f} %) | {100 * statistics.fmean(certified):.4f} "
            f"| {100 * max(certified):.3f} |\n"
        )
    out.write("\n")


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """One line a mission."""

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k) for k in CSV_FIELDS})
    atomic_write_text(path, buf.getvalue())


def report(rows: Sequence[dict[str, Any]], out: str | Path) -> list[Path]:
    """Write ``missions.csv``, ``table.md`` and the PNGs; return the files written."""

    folder = Path(out)
    written = [folder / "missions.csv", folder / "table.md"]
    write_csv(rows, written[0])
    atomic_write_text(written[1], table_markdown(rows))
    written += study_plots(rows, folder)
    return written
