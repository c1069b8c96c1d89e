"""The leaderboard of instances/README.md: FIG-GLS and the paper's baselines certified on
every published set, the table written between the README's leaderboard markers.

For each set it runs (resumable: a store per set under ``--work``) what
``figop certify`` runs for

    figop certify instances/SET --solver gls,op,exp,greedy --exact none --out WORK/SET
    figop certify instances/SET --solver gls --time-limit 0.1 --exact none --out WORK/SET
    figop certify instances/SET --solver routing --time-limit 1 --exact none --out WORK/SET

against the set's own certificates (``solutions.json``; ``--exact none``: no exact
solver is run, the gaps are against the stored bounds), then replaces the table
between ``<!-- leaderboard -->`` and ``<!-- /leaderboard -->`` in instances/README.md.
``--table-only`` rewrites the table from the stores without running anything.

Each run (a solver at a time limit) has its own store, ``WORK/SET/SOLVER@LIMIT``, and
``--solvers`` picks the runs to make (``gls``, ``op``, ``exp``, ``greedy``,
``gls@0.1``, ``routing@1``): after a change to one solver, ``--solvers gls,op,exp
--fresh`` runs those again from empty stores (about 2 minutes on 2 cores for every
set; the routing runs, 1 s an instance, take most of a full run's 20 minutes) and the
table keeps the other solvers' rows as they are.

Usage::

    python benchmarks/leaderboard.py --work lb [--sets maze-v1,...] [--workers 2]
    python benchmarks/leaderboard.py --work lb --solvers gls,gls@0.1 --fresh
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from figop_opt.instance_set import MANIFEST, SOLUTIONS
from figop_opt.io import atomic_write_text
from figop_opt.orchestration.certify import ROWS, certificate_rows, certify, open_set, summarize
from figop_opt.orchestration.sweep import RowStore

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"
README = INSTANCES / "README.md"
BEGIN, END = "<!-- leaderboard -->", "<!-- /leaderboard -->"
#: The runs: (solver, time limit or None for its default).
RUNS: list[tuple[str, float | None]] = [
    ("gls", None), ("op", None), ("exp", None), ("greedy", None), ("gls", 0.1), ("routing", 1.0),
]  # fmt: skip


def run_name(solver: str, limit: float | None) -> str:
    """A run's name in ``--solvers`` and its store's folder: ``gls``, ``gls@0.1``."""
    return solver if limit is None else f"{solver}@{limit:g}"


def run_label(solver: str, limit: float | None) -> str:
    """A run's label in the table (as certify's summary writes it)."""
    return solver if limit is None else f"{solver} ({limit:g} s)"


def published() -> list[str]:
    """The sets with a certificate file, random-v1 first, then by name."""
    names = [p.parent.name for p in INSTANCES.glob(f"*/{SOLUTIONS}")]
    return sorted(names, key=lambda n: (n != "random-v1", n))


def run(
    name: str, work: Path, workers: int | None, runs: list[tuple[str, float | None]], fresh: bool
) -> None:
    for solver, limit in runs:
        out = work / name / run_name(solver, limit)
        if fresh and (out / ROWS).exists():
            (out / ROWS).unlink()
        certify(INSTANCES / name, [solver], out=out, exact=None, time_limit=limit,
                workers=workers, report=False)  # fmt: skip


def rows_of(name: str, work: Path, runs: list[tuple[str, float | None]]) -> list[str]:
    members = open_set(INSTANCES / name / MANIFEST)
    rows = [r for s, t in runs for r in RowStore(work / name / run_name(s, t) / ROWS).rows()]
    rows += certificate_rows(members, INSTANCES / name / SOLUTIONS)
    summary = summarize(rows)
    out = []
    for r in summary.table:
        if r["solver"] == "certificate":
            continue
        worst = "-" if r["worst_gap"] is None else f"{100 * r['worst_gap']:.3f}"
        mean = "-" if r["mean_gap"] is None else f"{100 * r['mean_gap']:.3f}"
        within = "-" if r["within_1"] is None else f"{100 * r['within_1']:.1f} %"
        out.append(
            f"| `{name}` | {r['solver']} | {r['hits']}/{r['proved']} | {mean} | {worst} | "
            f"{within} | {r['median_s']:.3f} |"
        )
    return out


def write_table(names: list[str], work: Path, runs: list[tuple[str, float | None]]) -> None:
    """Rewrite the rows of ``runs`` on the sets ``names`` from their stores; the other
    rows stay as they are; every set in :func:`published`'s order, its rows by mean
    gap."""
    head = [
        "| set | solver | hits | mean gap % | worst gap % | within 1 % | median s |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    text = README.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{README}: no {BEGIN} ... {END} markers")
    before, rest = text.split(BEGIN, 1)
    old, after = rest.split(END, 1)
    kept: dict[str, list[str]] = {}
    for line in old.strip().splitlines()[2:]:
        name = line.split("|")[1].strip().strip("`")
        kept.setdefault(name, []).append(line)
    labels = {run_label(s, t) for s, t in runs}
    for name in names:
        other = [ln for ln in kept.get(name, []) if ln.split("|")[2].strip() not in labels]
        kept[name] = sorted([*other, *rows_of(name, work, runs)], key=_mean_gap)
    order = published()
    body = [
        line
        for name in sorted(
            kept, key=lambda n: (n not in order, order.index(n) if n in order else 0, n)
        )
        for line in kept[name]
    ]
    table = "\n".join([*head, *body])
    atomic_write_text(README, f"{before}{BEGIN}\n{table}\n{END}{after}")


def _mean_gap(line: str) -> tuple[float, str]:
    cells = [c.strip() for c in line.split("|")]
    return (float(cells[4]) if cells[4] not in ("-", "") else float("inf"), cells[2])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--work", default="lb", help="the stores, one folder a set")
    parser.add_argument("--sets", default=None, help="comma-separated (default: all)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--table-only", action="store_true")
    parser.add_argument(
        "--solvers", default=",".join(run_name(s, t) for s, t in RUNS),
        help="the runs to make, comma-separated (default: all)",
    )  # fmt: skip
    parser.add_argument("--fresh", action="store_true", help="empty the runs' stores first")
    args = parser.parse_args()
    work = Path(args.work)
    names = published() if args.sets is None else args.sets.split(",")
    by_name = {run_name(s, t): (s, t) for s, t in RUNS}
    unknown = [r for r in args.solvers.split(",") if r not in by_name]
    if unknown:
        parser.error(f"--solvers: unknown run {unknown[0]!r}; runs: {', '.join(by_name)}")
    runs = [by_name[r] for r in args.solvers.split(",")]
    if not args.table_only:
        for name in names:
            print(f"{name} ...", file=sys.stderr, flush=True)
            run(name, work, args.workers, runs, args.fresh)
    write_table(names, work, runs)
    print(f"wrote the leaderboard of {len(names)} sets into {README}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
