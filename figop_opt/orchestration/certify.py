"""Certified optimality gaps of heuristics over an instance set, on a process pool or Dask.

For every instance of a set, :func:`certify` runs the named solvers and an exact solver,
and stores one row per (instance, solver, time limit, seed): objective, path, the
solver's own bound, status, runtime, version, parameters. The store is append-only and
resumable (:class:`figop_opt.orchestration.sweep.RowStore`). An instance whose optimum a stored row
already proves is not solved exactly again unless ``recertify`` is asked; nor is one
whose optimum the set's own certificate file proves (``solutions.json`` beside its
manifest, as the published sets have, also when the set's files are named by a glob or
one by one): its stored path is checked by the evaluator and its bound joins the
summary as a row of the solver ``certificate``.

:func:`summarize` reads the rows and certifies each one against the instance's best
bound (the smallest valid bound any row holds): the certified gap of a row is ``(bound
- objective) / bound``, never negative since every bound is at least every feasible
objective, and 0 only where the bound is the row's own objective. Per solver it reports
the hits of the optimum (on the instances whose optimum is proved), the mean, median
and worst certified gap, apart for the instances whose optimum is proved (the gap to
the optimum) and the others (the gap against a bound that is not proved), the shares
within 0.1 % and 1 %, and the median time; as Markdown and CSV, with a performance
profile (Dolan and Moré 2002: the share of instances on which a solver is within a
factor of the best) and the gap against ``n`` as pictures (hollow markers: against an
unproved bound).
"""

from __future__ import annotations

import csv
import glob
import hashlib
import io
import logging
import math
import os
import statistics
import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from figop_opt._values import check_field
from figop_opt.evaluate import evaluate
from figop_opt.instance_set import MANIFEST, SOLUTIONS, read_entry, read_manifest
from figop_opt.io import atomic_write, atomic_write_text, read_instance
from figop_opt.io.reading import load_json_file, read_bytes
from figop_opt.orchestration.solvers import SOLVERS, get_solver
from figop_opt.orchestration.sweep import RowStore, run_tasks
from figop_opt.result import (
    BOUND_SLACK,
    GAP_TINY,
    TOLERANCE,
    SolutionStatus,
    Termination,
    certified_gap,
)
from figop_opt.threads import cpus, thread_budget

__all__ = [
    "FOLDER_SUFFIXES",
    "ROWS",
    "Member",
    "Summary",
    "Task",
    "certificate_rows",
    "certify",
    "check_rows",
    "open_set",
    "run_task",
    "summarize",
]

logger = logging.getLogger(__name__)

#: The store's file name in the output folder.
ROWS = "rows.jsonl"
#: The instance files a folder without a manifest contributes (the readers' formats).
FOLDER_SUFFIXES = (".json", ".txt", ".oplib", ".tsp", ".vrp")
#: Solvers whose params take a thread count, and the field.
_THREADS = {"gls": "threads", "op": "threads", "exp": "threads", "milp": "threads"}


@dataclass(frozen=True)
class Member:
    """One instance of a set: its name in the set, its file and the file's SHA-256."""

    name: str
    path: str
    sha256: str


def _sha256(path: Path) -> str:
    return hashlib.sha256(read_bytes(path)).hexdigest()


def open_set(spec: str | os.PathLike[str] | Sequence[str]) -> list[Member]:
    """The instances of a set: a folder with a manifest, a manifest, a glob, a list of
    files, or a folder of instance files without a manifest (its files whose suffix is
    in :data:`FOLDER_SUFFIXES`, in name order).

    Raises
    ------
    FileNotFoundError
        If the set or a listed file does not exist, or a glob matches nothing.
    ValueError
        If a file's SHA-256 differs from its manifest's, or the manifest is not a set.
    """
    if isinstance(spec, os.PathLike):
        spec = os.fspath(spec)
    if not isinstance(spec, str):
        files = [Path(p) for p in spec]
        for f in files:
            if not f.is_file():
                raise FileNotFoundError(f"instance file {str(f)!r} does not exist")
        return [Member(str(f), str(f), _sha256(f)) for f in files]
    path = Path(spec)
    if path.is_dir():
        if not (path / MANIFEST).is_file():
            files = sorted(
                f for f in path.iterdir()
                if f.is_file() and f.suffix.lower() in FOLDER_SUFFIXES
                and f.name not in (MANIFEST, SOLUTIONS) and not f.name.startswith(".")
            )  # fmt: skip
            if not files:
                raise FileNotFoundError(
                    f"set {spec!r}: no {MANIFEST} and no instance files "
                    f"({', '.join(FOLDER_SUFFIXES)}) in it"
                )
            return [Member(str(f), str(f), _sha256(f)) for f in files]
        path = path / MANIFEST
    if path.is_file() and _is_manifest(path):
        return _manifest_members(path)
    if path.is_file():
        return [Member(str(path), str(path), _sha256(path))]
    matches = sorted(m for m in glob.glob(spec) if Path(m).is_file())
    if not matches:
        raise FileNotFoundError(f"set {spec!r}: no such folder, manifest or file")
    return [Member(m, m, _sha256(Path(m))) for m in matches]


def _manifest_members(path: Path) -> list[Member]:
    members = []
    for entry, file in read_manifest(path):
        if not file.exists():
            raise FileNotFoundError(f"{path}: listed file {entry['file']!r} does not exist")
        read_entry(entry, file)  # checksum and the repeated fields, before any run
        members.append(Member(entry["file"], str(file), entry["sha256"]))
    return members


def _certificates(
    members: Sequence[Member], spec: str | os.PathLike[str] | Sequence[str]
) -> list[dict[str, Any]]:
    """The rows the members' certificate files give them (:func:`certificate_rows`).

    A set named by its folder or manifest has its ``solutions.json`` beside the
    manifest, keyed by the manifest's names.  Files named one by one, by a glob or by a
    folder without a manifest take the ``solutions.json`` of their own folder (a
    published set's, say), keyed by their names in it; their rows keep the names the
    caller gave.
    """
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        folder = path if path.is_dir() else path.parent if path.name == MANIFEST else None
        if folder is not None and (folder / MANIFEST).is_file():
            solutions = folder / SOLUTIONS
            return certificate_rows(members, solutions) if solutions.is_file() else []
    by_folder: dict[Path, list[Member]] = {}
    for m in members:
        by_folder.setdefault(Path(m.path).resolve().parent, []).append(m)
    rows: list[dict[str, Any]] = []
    for folder, ms in by_folder.items():
        if not (folder / SOLUTIONS).is_file():
            continue
        local = {Path(m.path).name: m for m in ms}
        renamed = [Member(name, m.path, m.sha256) for name, m in local.items()]
        for row in certificate_rows(renamed, folder / SOLUTIONS):
            row["instance"] = local[row["instance"]].name
            rows.append(row)
    return rows


def _certificate_row(m: Member, cert: dict[str, Any], solutions: Path) -> dict[str, Any]:
    """The row of one member's certificate, once its path is evaluated on the instance
    (its objective the stated one, its bound at least that)."""
    try:
        path, objective, bound = list(cert["path"]), float(cert["objective"]), cert["bound"]
        proved = cert["proved"]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{solutions}: certificate of {m.name!r} lacks a field") from None
    if not isinstance(proved, bool):
        raise ValueError(
            f"{solutions}: certificate of {m.name!r}: proved must be true or false, got {proved!r}"
        )
    inst = read_instance(m.path)
    ev = evaluate(inst, path)
    scale = max(abs(objective), abs(ev.objective))  # relative at every reward scale
    if not ev.scores(objective):
        raise ValueError(
            f"{solutions}: the path of {m.name!r} scores {ev.objective!r} "
            f"({'feasible' if ev.feasible else 'infeasible'}), not {objective!r}"
        )
    if bound is not None and float(bound) < objective - TOLERANCE * scale:
        raise ValueError(f"{solutions}: bound of {m.name!r} is below its objective")
    gap = certified_gap(objective, None if bound is None else float(bound))
    if proved and (gap is None or gap > TOLERANCE):
        raise ValueError(
            f"{solutions}: certificate of {m.name!r}: proved, with a bound of {bound!r} "
            f"over its objective {objective!r}"
        )
    return {
        "key": f"{m.sha256}|certificate",
        "instance": m.name,
        "sha256": m.sha256,
        "n": inst.n,
        "solver": "certificate",
        "exact": True,
        "time_limit": cert.get("time_limit"),
        "seed": 0,
        "params": {},
        "objective": objective,
        "bound": None if bound is None else float(bound),
        "status": "certificate",
        "solution": "optimal" if proved else "feasible",
        "path": path,
        "runtime": float(cert.get("runtime") or 0.0),
        "wall": 0.0,
        "solver_name": cert.get("solver"),
        "solver_version": cert.get("solver_version"),
    }


def certificate_rows(members: Sequence[Member], solutions: Path) -> list[dict[str, Any]]:
    """The rows a set's certificate file gives its members (solver ``certificate``).

    A certificate counts only for the file whose SHA-256 it records (a stale one is
    skipped with a warning); its path is evaluated on the instance: its objective must
    be the stated one, and its bound at least that.

    Raises
    ------
    ValueError
        If the file is not a mapping of certificates, or a certificate does not hold.
    """
    data = load_json_file(solutions)
    if not isinstance(data, dict):
        raise ValueError(f"{solutions}: must map instance files to certificates")
    rows: list[dict[str, Any]] = []
    for m in members:
        cert = data.get(m.name)
        if cert is None:
            continue
        if not isinstance(cert, dict) or cert.get("sha256") != m.sha256:
            logger.warning("%s: the certificate of %r is for another file; not used",
                           solutions, m.name)  # fmt: skip
            continue
        rows.append(_certificate_row(m, cert, solutions))
    return rows


#: The fields every row of a certify store has (:func:`run_task`).
_ROW_FIELDS = ("key", "instance", "sha256", "n", "solver", "exact", "time_limit", "seed",
               "objective", "bound", "status", "solution", "path", "runtime")  # fmt: skip


#: The kinds of a row's fields (:func:`~figop_opt._values.check_field`); the path is
#: checked by evaluating it.
_ROW_KINDS = {
    "instance": "text", "n": "count", "solver": "text", "exact": "flag",
    "time_limit": "number?", "seed": "count", "objective": "real?", "bound": "real?",
    "status": "choice", "solution": "choice", "runtime": "number",
}  # fmt: skip
_CHOICES: dict[str, tuple[str, ...]] = {
    "status": tuple(t.value for t in Termination),
    "solution": tuple(s.value for s in SolutionStatus),
}


def check_rows(rows: Sequence[Mapping[str, Any]], members: Sequence[Member], store: Path) -> None:
    """Check the stored rows of the set's instances before they count: every field of
    its kind (a finite number, a count, a known status), each path evaluated again on
    its instance (feasible, the stated objective), no bound below its row's objective,
    and an ``optimal`` row's gap within the tolerance.

    Raises
    ------
    ValueError
        Naming the store, the row and what does not hold (a forged or damaged store;
        remove the row, or certify into a new ``--out``).
    """
    by_sha = {m.sha256: m for m in members}
    instances: dict[str, Any] = {}
    for r in rows:
        missing = [f for f in _ROW_FIELDS if f not in r]
        if missing:
            raise ValueError(f"{store}: row {r.get('key')!r} lacks the field {missing[0]!r}")
        m = by_sha.get(r.get("sha256"))  # type: ignore[arg-type]
        if m is None:
            continue  # another set's row: not summarized
        where = f"{store}: row {r.get('key')!r}"
        for name, kind in _ROW_KINDS.items():
            choices = _CHOICES.get(name, ())
            check_field(name, r[name], kind, choices=choices, where=f"{where}: ")
        limit = "default" if r["time_limit"] is None else f"{r['time_limit']:g}"
        own = f"{r['instance']}|{r['sha256'][:12]}|{r['solver']}|{limit}|{r['seed']}"
        if r["key"] != own:
            raise ValueError(f"{where}: its fields say {own!r}, not its key")
        objective, bound, path = r.get("objective"), r.get("bound"), r.get("path")
        if path is not None:
            if m.sha256 not in instances:
                instances[m.sha256] = read_instance(m.path)
            try:
                ev = evaluate(instances[m.sha256], path)
            except (TypeError, ValueError, IndexError) as exc:
                raise ValueError(f"{where}: its path is not one of the instance: {exc}") from None
            if not ev.scores(objective):
                raise ValueError(
                    f"{where}: its path scores {ev.objective!r} "
                    f"({'feasible' if ev.feasible else 'infeasible'}), not {objective!r}"
                )
        if bound is not None and objective is not None and bound < objective * (1 - 1e-6):
            raise ValueError(f"{where}: its bound {bound!r} is below its objective {objective!r}")
        if r.get("solution") == "optimal":
            gap = certified_gap(objective, bound)
            if gap is None or gap > TOLERANCE:
                raise ValueError(f"{where}: 'optimal' with a gap of {gap!r}")


def _is_manifest(path: Path) -> bool:
    """Whether ``path`` is an instance set's manifest (by its ``format`` field)."""
    if path.name == MANIFEST:
        return True
    try:
        head = read_bytes(path)[:4096].decode("utf-8", errors="replace")
    except (OSError, ValueError):
        return False
    return '"figop-instance-set"' in head


@dataclass(frozen=True)
class Task:
    """One run of a sweep: a solver on an instance."""

    member: Member
    solver: str
    time_limit: float | None
    seed: int = 0
    threads: int = 1

    @property
    def key(self) -> str:
        limit = "default" if self.time_limit is None else f"{self.time_limit:g}"
        return f"{self.member.name}|{self.member.sha256[:12]}|{self.solver}|{limit}|{self.seed}"


def _task_key(task: Task) -> str:
    return task.key


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; its row (the instance read again and checked against its SHA-256).

    FIG-GLS's compiled kernels are made ready first, off the run's clock (once a
    process: loading numba's cache, or waiting for its compiling on a fresh install),
    so that a time limit measures the search and not the process's start.
    """
    from figop_opt.heuristics import gls  # late: numba, only once a sweep runs

    gls.warm_up()
    path = Path(task.member.path)
    if _sha256(path) != task.member.sha256:
        raise ValueError(f"{path}: changed since the sweep started (SHA-256 differs)")
    inst = read_instance(path)
    params: dict[str, Any] | None = None
    if task.solver in _THREADS:
        params = {_THREADS[task.solver]: task.threads}
    t0 = time.perf_counter()
    with thread_budget(task.threads):
        res = get_solver(task.solver).solve(
            inst, time_limit=task.time_limit, seed=task.seed, params=params
        )
    return {
        "key": task.key,
        "instance": task.member.name,
        "sha256": task.member.sha256,
        "n": inst.n,
        "solver": task.solver,
        "exact": SOLVERS[task.solver].exact,
        "time_limit": task.time_limit,
        "seed": task.seed,
        "params": params or {},
        "threads": task.threads,
        "objective": res.objective,
        "bound": res.bound,
        "status": res.status.value,
        "solution": res.solution.value,
        "path": None if res.path is None else list(res.path),
        "runtime": res.runtime,
        "wall": time.perf_counter() - t0,
        "solver_name": res.solver,
        "provenance": {k: v for k, v in res.provenance.items() if k in ("machine", "versions")},
        "solver_version": res.solver_version,
    }


@dataclass
class Summary:
    """The certified gaps of a sweep.

    Attributes
    ----------
    instances
        Per instance (by the SHA-256 of its file): its name, ``n``, the best objective
        found, the best (smallest) valid bound, and whether the optimum is proved (the
        two within the tolerance).
    table
        One row per solver (and time limit): instances run, hits of the optimum (on
        proved instances), mean / median / worst certified gap over every instance with
        a bound, the same split into gaps to a proved optimum (``proved_*``) and gaps
        against a bound that is not proved (``unproved_*``: an upper bound on the true
        gap, as loose as the bound), shares within 0.1 % and 1 %, median runtime.
    gaps
        Per solver, ``(n, certified gap, proved)`` of every instance with a bound.
    ratios
        Per solver, the performance ratio of every instance (best objective over its
        objective; 1 is the best, ``inf`` for no path).
    """

    instances: dict[str, dict[str, Any]] = field(default_factory=dict)
    table: list[dict[str, Any]] = field(default_factory=list)
    gaps: dict[str, list[tuple[int, float, bool]]] = field(default_factory=dict)
    ratios: dict[str, list[float]] = field(default_factory=dict)

    def markdown(self) -> str:
        """The table as Markdown."""
        head = ("solver", "instances", "hits", "gap to optimum: mean %", "worst %",
                "gap to an unproved bound: instances", "mean %", "worst %",
                "within 0.1 %", "within 1 %", "median s")  # fmt: skip
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in self.table:
            lines.append(
                f"| {r['solver']} | {r['instances']} | {r['hits']}/{r['proved']} | "
                f"{_pct(r['proved_mean_gap'])} | {_pct(r['proved_worst_gap'])} | "
                f"{r['unproved']} | {_pct(r['unproved_mean_gap'])} | "
                f"{_pct(r['unproved_worst_gap'])} | "
                f"{_share(r['within_0.1'])} | {_share(r['within_1'])} | {r['median_s']:.3f} |"
            )
        proved = sum(1 for i in self.instances.values() if i["proved"])
        lines.append("")
        lines.append(
            f"{len(self.instances)} instances, {proved} with a proved optimum. A gap is "
            "(best bound - objective) / best bound: to the optimum where the bound is "
            "proved, otherwise an upper bound on the true gap, as loose as the bound. "
            "Hits count the proved instances; the shares within 0.1 % and 1 % count "
            "every instance with a bound."
        )
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        """The table as CSV."""
        buf = io.StringIO()
        fields = ["solver", "instances", "proved", "hits", "mean_gap", "median_gap",
                  "worst_gap", "proved_mean_gap", "proved_worst_gap", "unproved",
                  "unproved_mean_gap", "unproved_worst_gap", "within_0.1", "within_1",
                  "median_s"]  # fmt: skip
        w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        for r in self.table:
            w.writerow({k: r[k] for k in fields})
        return buf.getvalue()


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.3f}"


def _share(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def _label(row: Mapping[str, Any], seeded: bool = False) -> str:
    """A summary row's name: the solver, its time limit, and its seed when the store
    holds runs of several seeds (each seed a row, never pooled)."""
    limit = row.get("time_limit")
    parts = [f"{limit:g} s"] if limit is not None else []
    if seeded:
        parts.append(f"seed {row.get('seed')}")
    return str(row["solver"]) + (f" ({', '.join(parts)})" if parts else "")


def summarize(
    rows: Sequence[Mapping[str, Any]],
    tolerance: float = TOLERANCE,
    subjects: Collection[tuple[str, float | None]] | None = None,
) -> Summary:
    """Certify every row against its instance's best bound (see the module docstring).

    Every heuristic's rows get a line of the table, and so do an exact solver's runs
    named in ``subjects`` as (solver, time limit) pairs (an exact solver certified as
    a subject); every row's bound counts, whether or not it has a line.
    """
    out = Summary()
    by_instance: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_instance.setdefault(r["sha256"], []).append(r)
    for sha, rs in by_instance.items():
        objectives = [r["objective"] for r in rs if r["objective"] is not None]
        bounds = [r["bound"] for r in rs if r["bound"] is not None and math.isfinite(r["bound"])]
        best = max(objectives, default=None)
        bound = min(bounds, default=None)
        _check_bound(rs, best, bound)
        gap = certified_gap(best, bound)
        out.instances[sha] = {
            "name": rs[0]["instance"],
            "n": rs[0]["n"],
            "best_objective": best,
            "best_bound": bound,
            "proved": gap is not None and gap <= tolerance,
        }
    per_solver: dict[str, list[Mapping[str, Any]]] = {}
    seeded = len({r.get("seed") for r in rows if not r.get("exact")}) > 1
    for r in rows:
        if _is_subject(r, subjects):
            per_solver.setdefault(_label(r, seeded), []).append(r)
    for label, rs in per_solver.items():
        out.table.append(_solver_row(out, label, rs, tolerance))
    # A leaderboard: the smallest mean certified gap first.
    out.table.sort(key=lambda r: (r["mean_gap"] is None, r["mean_gap"] or 0.0, r["solver"]))
    return out


def _check_bound(rs: Sequence[Mapping[str, Any]], best: float | None, bound: float | None) -> None:
    """Refuse an instance's best bound if it is below the objective of one of its paths
    (every stored path is evaluated again before it counts: the bound is the false one).

    Raises
    ------
    ValueError
        Naming the instance, the row whose bound does not hold and the row whose path
        refutes it.
    """
    if best is None or bound is None or bound >= best - BOUND_SLACK * abs(best):
        return
    low = next(r for r in rs if r["bound"] == bound)
    high = next(r for r in rs if r["objective"] == best)
    raise ValueError(
        f"{rs[0]['instance']}: the bound {bound!r} of row {low.get('key')!r} is below "
        f"{best!r}, the objective of the path of row {high.get('key')!r}: a bound that "
        "does not hold (remove its row, or its certificate)"
    )


def _is_subject(
    row: Mapping[str, Any], subjects: Collection[tuple[str, float | None]] | None
) -> bool:
    """Whether ``row`` gets a line of the summary's table (see :func:`summarize`)."""
    if not row.get("exact"):
        return True
    return subjects is not None and (row.get("solver"), row.get("time_limit")) in subjects


def _ratio(best: float | None, obj: float | None) -> float:
    """The performance ratio of an objective: the best one over it (inf without one)."""
    if obj is None:
        return math.inf
    if best is None or best <= GAP_TINY:
        return 1.0
    return best / obj if obj > 0 else math.inf


def _solver_row(
    out: Summary, label: str, rs: Sequence[Mapping[str, Any]], tolerance: float
) -> dict[str, Any]:
    """One solver's row of the summary (and its gaps and ratios, kept in ``out``)."""
    gaps: list[float] = []
    split: dict[bool, list[float]] = {True: [], False: []}
    hits = proved = 0
    ratios: list[float] = []
    for r in rs:
        inst = out.instances[r["sha256"]]
        b, o = inst["best_bound"], r["objective"]
        g = certified_gap(o, b)
        if g is not None:
            gaps.append(g)
            split[bool(inst["proved"])].append(g)
            out.gaps.setdefault(label, []).append((int(r["n"]), g, bool(inst["proved"])))
        if inst["proved"]:
            proved += 1
            hits += g is not None and g <= tolerance
        ratios.append(_ratio(inst["best_objective"], r["objective"]))
    out.ratios[label] = ratios
    return {
        "solver": label,
        "instances": len(rs),
        "proved": proved,
        "hits": hits,
        "mean_gap": statistics.fmean(gaps) if gaps else None,
        "median_gap": statistics.median(gaps) if gaps else None,
        "worst_gap": max(gaps) if gaps else None,
        "proved_mean_gap": statistics.fmean(split[True]) if split[True] else None,
        "proved_worst_gap": max(split[True], default=None),
        "unproved": len(split[False]),
        "unproved_mean_gap": statistics.fmean(split[False]) if split[False] else None,
        "unproved_worst_gap": max(split[False], default=None),
        "within_0.1": sum(g <= 1e-3 for g in gaps) / len(gaps) if gaps else None,
        "within_1": sum(g <= 1e-2 for g in gaps) / len(gaps) if gaps else None,
        "median_s": statistics.median(r["runtime"] for r in rs),
    }


def write_report(summary: Summary, out: Path) -> list[Path]:
    """``summary.md``, ``summary.csv``, ``profile.png`` and ``gap_vs_n.png`` in ``out``."""
    atomic_write_text(out / "summary.md", summary.markdown())
    atomic_write_text(out / "summary.csv", summary.csv())
    return [out / "summary.md", out / "summary.csv", *_plots(summary, out)]


def _plots(summary: Summary, out: Path) -> list[Path]:
    """The performance profile and the gap against ``n``, one line / marker a solver."""
    import matplotlib  # heavy: loaded only when the pictures are drawn

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # heavy: see above
    from matplotlib.ticker import MaxNLocator  # heavy: see above

    paths = []
    fig = Figure(figsize=(6.0, 4.0), dpi=120)
    ax = fig.add_subplot()
    finite = [r for rs in summary.ratios.values() for r in rs if math.isfinite(r)]
    top = max([1.01, *finite]) * 1.02
    styles = ["-", "--", "-.", ":"]
    for k, (label, ratios) in enumerate(sorted(summary.ratios.items())):
        taus = sorted({1.0, *[r for r in ratios if math.isfinite(r)], top})
        shares = [sum(r <= t for r in ratios) / len(ratios) for t in taus]
        # Lines that reach 1 at once would lie on the frame: the axes leave room above
        # it, and each solver has its own dash so that equal lines stay apart.
        ax.step(taus, shares, where="post", label=label, ls=styles[k % len(styles)], lw=1.5)
    ax.set_xlabel("within a factor tau of the best objective")
    ax.set_ylabel("share of instances")
    ax.set_ylim(-0.02, 1.08)
    ax.set_xlim(1.0 - 0.02 * (top - 1.0), top)
    ax.set_title("performance profile")
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=7, loc="lower right")
    paths.append(_save(fig, out / "profile.png"))
    fig = Figure(figsize=(6.0, 4.0), dpi=120)
    ax = fig.add_subplot()
    markers = ["o", "s", "^", "D", "v", "P", "X"]
    labels = sorted(summary.gaps)
    for k, label in enumerate(labels):
        pts = summary.gaps[label]
        # Solvers side by side at each n (a small offset), unproved gaps hollow.
        dx = 0.15 * (k - (len(labels) - 1) / 2)
        for proved in (True, False):
            sel = [p for p in pts if p[2] is proved]
            if not sel:
                continue
            color = f"C{k % 10}"
            name = label if proved else f"{label} (bound not proved)"
            ax.scatter(
                [p[0] + dx for p in sel], [100 * p[1] for p in sel], s=14, alpha=0.8,
                marker=markers[k % len(markers)], label=name,
                facecolors=color if proved else "none", edgecolors=color,
            )  # fmt: skip
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("nodes n")
    ax.set_ylabel("certified gap %")
    ax.set_title("certified gap against n (hollow: against an unproved bound)")
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=7)
    paths.append(_save(fig, out / "gap_vs_n.png"))
    return paths


def _save(fig: Any, path: Path) -> Path:
    """Write a figure atomically: a full disk leaves the old picture, not a cut one."""
    atomic_write(path, lambda fh: fig.savefig(fh, format="png"))
    return path


def _check_certify_args(
    solvers: Sequence[str], exact: str | None, workers: object, threads: object
) -> None:
    """:func:`certify`'s solver names and counts checked, each error naming its value."""
    for name in [*solvers, *([exact] if exact else [])]:
        get_solver(name)
    if exact is not None and not SOLVERS[exact].exact:
        raise ValueError(f"exact must name an exact solver, got {exact!r}")
    for what, value in (("workers", workers), ("threads", threads)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise ValueError(f"{what} must be an int >= 1, got {value!r}")


def _tasks(
    members: Sequence[Member],
    solvers: Sequence[str],
    exact: str | None,
    proved: set[str],
    recertify: bool,
    limits: tuple[float | None, float | None],
    seed: int,
    threads: int,
) -> list[Task]:
    """The runs of a certification: the largest instances first (the file's size grows
    with n squared), so the long runs start early and the workers do not wait on one
    straggler at the end; the exact run only where no optimum is proved yet (or with
    ``recertify``)."""
    time_limit, exact_time_limit = limits
    tasks: list[Task] = []
    for m in sorted(members, key=lambda m: -os.path.getsize(m.path)):
        if exact is not None and (recertify or m.sha256 not in proved):
            tasks.append(Task(m, exact, exact_time_limit, seed, threads))
        tasks += [Task(m, s, time_limit, seed, threads) for s in solvers]
    return tasks


def certify(
    spec: str | os.PathLike[str] | Sequence[str],
    solvers: Sequence[str],
    *,
    out: str | Path,
    exact: str | None = "exact",
    time_limit: float | None = None,
    exact_time_limit: float | None = None,
    seed: int = 0,
    workers: int | None = None,
    threads: int | None = None,
    dask: Any = None,
    recertify: bool = False,
    progress: bool | None = None,
    report: bool = True,
) -> Summary:
    """Run ``solvers`` and ``exact`` over the set ``spec`` and certify their gaps.

    Parameters
    ----------
    spec
        The set (:func:`open_set`).
    solvers
        Registry names of the solvers to certify.
    out
        The output folder: ``rows.jsonl`` (the store) and the report.
    exact
        The exact solver that gives the bounds (None: only the bounds already stored).
    time_limit, exact_time_limit
        Seconds per run of the solvers and of the exact solver (None: the default rule,
        :data:`figop_opt.stop.DEFAULT_TIME_LIMIT`).
    seed
        Every run's seed.
    workers
        Processes on this machine (default: its cores).
    threads
        The threads each run may use (:func:`figop_opt.threads.thread_budget`; FIG-GLS's
        chains, CP-SAT's workers on a frontloaded model, HiGHS), or None:
        ``cores // workers`` on this machine, 1 on Dask.
    dask
        A Dask scheduler's address, ``"local"`` or a ``distributed.Client``
        (:func:`figop_opt.orchestration.sweep.run_tasks`); one single-threaded task a worker.
    recertify
        Solve exactly again the instances whose optimum a stored row or the set's
        certificate file proves (the certificate file is then not read).
    progress, report
        A progress bar (default: on a terminal); write the report files.

    Raises
    ------
    ValueError
        For an unknown solver, a bad ``workers`` or ``threads`` or a set whose
        checksums differ.
        Also for a set certificate file whose path or bound does not hold.
    FileNotFoundError
        For a missing set.
    """
    return _certify(
        spec,
        solvers,
        out=out,
        exact=exact,
        time_limit=time_limit,
        exact_time_limit=exact_time_limit,
        seed=seed,
        workers=workers,
        threads=threads,
        dask=dask,
        recertify=recertify,
        progress=progress,
        report=report,
    )


def _certify(
    spec: str | os.PathLike[str] | Sequence[str],
    solvers: Sequence[str],
    *,
    out: str | Path,
    exact: str | None = "exact",
    time_limit: float | None = None,
    exact_time_limit: float | None = None,
    seed: int = 0,
    workers: int | None = None,
    threads: int | None = None,
    dask: Any = None,
    recertify: bool = False,
    progress: bool | None = None,
    report: bool = True,
) -> Summary:
    """The work of :func:`certify`, whose docstring gives the arguments and the result."""
    _check_certify_args(solvers, exact, workers, threads)
    members = open_set(spec)
    folder = Path(out)
    store = RowStore(folder / ROWS)
    if threads is None:
        threads = 1 if dask is not None else max(1, cpus() // (workers or cpus()))
    stored = store.rows()
    check_rows(stored, members, store.path)
    certified = [] if recertify else _certificates(members, spec)
    proved = {
        r["sha256"]
        for r in [*stored, *certified]
        if r.get("exact") and r.get("solution") == "optimal"
    }
    tasks = _tasks(members, solvers, exact, proved, recertify, (time_limit, exact_time_limit),
                   seed, threads)  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    rows = run_tasks(
        tasks, run_task, store, _task_key, workers=workers, dask=dask, progress=progress,
        unit="run",
    )  # fmt: skip
    wanted = {m.sha256 for m in members}
    summary = summarize(
        [r for r in [*rows, *certified] if r["sha256"] in wanted],
        subjects={(s, time_limit) for s in solvers},
    )
    if report:
        write_report(summary, folder)
    return summary
