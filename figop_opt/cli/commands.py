"""The ``figop`` commands on instances and solvers (``solve``, ``evaluate``, ``validate``,
``plot``, ``convert``, ``random``, ``random-set``, ``certify``, ``demo``) and :func:`main`,
which runs any command.

Bad input (a missing or malformed file, a bad option value) prints one line on stderr
and exits with status 2, without a traceback; nothing already written is changed.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import logging
import math
import os
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

from figop_opt import __version__
from figop_opt.cli import world as cli_world
from figop_opt.cli.args import (
    EXIT_BAD_INPUT,
    UsageError,
    check_once,
    check_output,
)
from figop_opt.cli.parser import build_parser
from figop_opt.evaluate import evaluate
from figop_opt.frontload import PAPER_FIG, Constant, Exponential, Frontload
from figop_opt.generate import random_clustered, random_euclidean
from figop_opt.instance import Instance
from figop_opt.instance_set import (
    MANIFEST,
    check_set_texts,
    is_manifest,
    read_entry,
    read_manifest,
    write_instance_set,
)
from figop_opt.interrupts import run_interruptibly
from figop_opt.io import (
    TSPLIB_SUFFIXES,
    FormatError,
    atomic_write_text,
    read_instance,
    read_tsplib,
    write_instance,
)
from figop_opt.io.kuleuven import dumps_kuleuven
from figop_opt.io.oplib import dumps_oplib
from figop_opt.io.reading import max_bytes, read_bytes
from figop_opt.orchestration import certify
from figop_opt.orchestration.solvers import SOLVERS, get_solver
from figop_opt.params import toml_table
from figop_opt.provenance import instance_digest
from figop_opt.result import NUMBER, Result
from figop_opt.stop import DEFAULT_TIME_LIMIT

__all__ = ["main"]

logger = logging.getLogger("figop_opt.cli")

#: The exit status after a Ctrl-C (128 + SIGINT), as shells give.
EXIT_INTERRUPTED = 130


def _print_csv(rows: Sequence[dict[str, Any]]) -> None:
    """``rows`` as CSV on stdout, the first row's keys as the header; a list (a path)
    as its items joined by spaces, None as an empty field."""
    if not rows:
        return
    writer = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({
            k: " ".join(map(str, v)) if isinstance(v, (list, tuple)) else ("" if v is None else v)
            for k, v in row.items()
        })  # fmt: skip


def _run_record(instance: str, result: Result) -> dict[str, Any]:
    """A result's row: what a table of runs shows."""
    return {
        "instance": instance, "solver": result.solver, "status": result.status.value,
        "objective": result.objective, "bound": result.bound, "gap": result.gap,
        "runtime": result.runtime, "path": None if result.path is None else list(result.path),
    }  # fmt: skip


def _load(path: str, args: argparse.Namespace | None = None) -> Instance:
    """The instance at ``path``; a TSPLIB/VRPLIB file with the command's ``--budget``
    and ``--rewards``."""
    if Path(path).suffix.lower() in TSPLIB_SUFFIXES:
        budget = None if args is None else getattr(args, "budget", None)
        if budget is None:
            raise UsageError(f"{path}: a TSPLIB/VRPLIB file has no budget: give --budget B")
        try:
            return read_tsplib(path, budget=budget, rewards=args.rewards if args else None)
        except (FileNotFoundError, FormatError, ValueError, TypeError) as exc:
            raise UsageError(str(exc)) from None
    try:
        return read_instance(path)
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    except IsADirectoryError:
        raise UsageError(f"{path}: is a directory, not an instance file") from None
    except FormatError as exc:
        raise UsageError(str(exc)) from None


#: The TOML table of each solver's parameters (the baselines are FIG-GLS's).
_PARAMS_TABLE = {"exact": "exact", "dp": "dp", "dssr": "dssr", "milp": "milp",
                 "cpsat": "cpsat", "bnc": "bnc", "routing": "routing", "gls": "gls",
                 "op": "gls", "exp": "gls"}  # fmt: skip


def _params_of(args: argparse.Namespace) -> dict[str, Any] | None:
    """The solver's parameters from ``--params`` and ``--write-model``, or None."""
    params: dict[str, Any] = {}
    if args.params is not None:
        table = _PARAMS_TABLE.get(args.solver)
        if table is None:
            raise UsageError(f"--params: {args.solver} has no parameters")
        try:
            data = tomllib.loads(read_bytes(args.params).decode("utf-8"))
        except (FileNotFoundError, FormatError) as exc:
            raise UsageError(str(exc)) from None
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise UsageError(f"{args.params}: not TOML ({exc})") from None
        try:
            chosen = toml_table(data, table, str(args.params))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        if not isinstance(chosen, dict):
            raise UsageError(f"{args.params}: [{table}] must be a table")
        params.update(chosen)
    if args.solver_log:
        if args.solver not in ("milp", "cpsat", "routing"):
            raise UsageError(f"--solver-log applies to milp, cpsat and routing, not to "
                             f"{args.solver} (-v shows every solver's progress)")  # fmt: skip
        params["log"] = True
    if args.write_model is not None:
        if args.solver != "milp":
            raise UsageError(f"--write-model applies to milp, not to {args.solver}")
        params["write_model"] = args.write_model
    target = params.get("write_model")
    if isinstance(target, str) and target:
        # The same refusals whether the model's file comes from the command line or from
        # the params file: never one of the inputs, nor the result's file.
        inputs = [args.instance, args.params, args.output]
        check_output(target, inputs=[i for i in inputs if i], suffixes=(".lp", ".mps"))
    return params or None


def _cmd_solve(args: argparse.Namespace) -> int:
    check_output(args.output, inputs=[args.instance, args.params], suffixes=(".json",))
    params = _params_of(args)
    instance = _load(args.instance, args)
    solver = get_solver(args.solver)
    kwargs: dict[str, Any] = {"time_limit": args.time_limit, "seed": args.seed}
    if params is not None:
        kwargs["params"] = params
    if args.max_iterations is not None:
        if solver.exact:
            raise UsageError(f"--max-iterations applies to the heuristics, not to {args.solver}")
        kwargs["max_iterations"] = args.max_iterations
    logger.info("solving %s with %s", args.instance, args.solver)
    try:
        # Ctrl-C stops the solver, which returns what it has: written, then exit 130.
        result, stopped = run_interruptibly(solver.solve, instance, **kwargs)
    except (ValueError, TypeError, IndexError) as exc:
        raise UsageError(f"{args.solver}: {exc}") from None
    prov = dict(result.provenance)
    prov["instance"] = {
        **prov.get("instance", {}),
        "file": os.path.basename(args.instance),
        "sha256": hashlib.sha256(read_bytes(args.instance)).hexdigest(),
    }
    result = replace(result, provenance=prov)
    if args.csv:
        inst = result.provenance.get("instance", {})
        _print_csv([{**_run_record(os.path.basename(args.instance), result),
                     "sha256": inst.get("sha256"), "seed": args.seed,
                     "time_limit": DEFAULT_TIME_LIMIT if args.time_limit is None
                     else args.time_limit}])  # fmt: skip
    else:
        print(result.to_json() if args.json else result.summary())
    if args.output:
        atomic_write_text(args.output, result.to_json() + "\n")
    if stopped:
        print("figop: interrupted; the result is the solver's best when stopped",
              file=sys.stderr)  # fmt: skip
        return EXIT_INTERRUPTED
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    instance = _load(args.instance, args)
    ev = evaluate(instance, args.path)
    if args.csv:
        finite = math.isfinite(ev.objective) and math.isfinite(ev.total_cost)
        _print_csv([{
            "instance": os.path.basename(args.instance), "feasible": ev.feasible,
            "objective": ev.objective if finite else None,
            "total_cost": ev.total_cost if finite else None, "budget": instance.budget,
            "path": list(ev.path), "reasons": "; ".join(ev.reasons),
        }])  # fmt: skip
        return 0 if ev.feasible else 1
    if args.json:
        finite = math.isfinite(ev.objective) and math.isfinite(ev.total_cost)
        record = {
            "instance": os.path.basename(args.instance),
            "path": list(ev.path),
            "feasible": ev.feasible,
            "reasons": list(ev.reasons),
            "objective": ev.objective if finite else None,
            "total_cost": ev.total_cost if finite else None,
            "budget": instance.budget,
            "arrival": [float(a) for a in ev.arrival] if finite else None,
        }
        print(json.dumps(record, indent=2))
        return 0 if ev.feasible else 1
    print(f"feasible    {'yes' if ev.feasible else 'no'}")
    for reason in ev.reasons:
        print(f"  reason    {reason}")
    print(f"objective   {ev.objective:{NUMBER}}")
    print(f"total cost  {ev.total_cost:{NUMBER}} (budget {instance.budget:{NUMBER}})")
    if ev.arrival.size:
        print(
            "arrival     "
            + ", ".join(f"{v}@{a:{NUMBER}}" for v, a in zip(ev.path, ev.arrival, strict=True))
        )
    return 0 if ev.feasible else 1


def _cmd_validate(args: argparse.Namespace) -> int:
    if is_manifest(args.instance):
        return _validate_set(args)
    instance = _load(args.instance, args)
    if args.json or args.csv:
        record = {
            "instance": os.path.basename(args.instance),
            "valid": True,
            "sha256": hashlib.sha256(read_bytes(args.instance)).hexdigest(),
            "digest": instance_digest(instance),
            "n": instance.n,
            "budget": instance.budget,
            "root": instance.root,
            "end": instance.end,
            "end_mode": instance.end_mode,
            "frontload": instance.frontload.to_dict(),
        }
        if args.csv:
            record["frontload"] = json.dumps(record["frontload"])
            _print_csv([record])
        else:
            print(json.dumps(record, indent=2))
        return 0
    print(
        f"{args.instance}: valid, n={instance.n}, budget={instance.budget:g}, "
        f"root={instance.root}, end={instance.end_mode}"
        + ("" if instance.end_mode != "fixed" else f" ({instance.end})")
        + f", frontload={instance.frontload.to_dict()}"
    )
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from figop_opt.plot import plot_instance  # matplotlib: loaded only for a picture

    check_output(args.out, inputs=[args.instance, args.result], suffixes=(".png",))
    instance = _load(args.instance, args)
    path = args.path
    if args.result is not None:
        result = _load_result(args.result)
        digest = result.provenance.get("instance", {}).get("digest")
        if isinstance(digest, str) and digest != instance_digest(instance):
            raise UsageError(
                f"{args.result}: the result of another instance (its digest {digest[:12]}... "
                f"is not {args.instance}'s)"
            )
        if result.path is None:
            raise UsageError(f"{args.result}: the result has no path ({result.status.value})")
        path = list(result.path)
        _check_scored(args.result, args.instance, instance, path, result.objective)
    elif path is not None:
        _check_feasible(instance, path)
    backdrop = None
    if "map_digest" in instance.meta:
        from figop_opt.world.sets import map_of  # the world model: only for a map's picture

        backdrop = map_of(instance)
    try:
        plot_instance(
            instance, args.out, path=path, title=args.title, backdrop=backdrop,
            name=Path(args.instance).stem,
        )  # fmt: skip
    except (ValueError, IndexError, TypeError) as exc:
        raise UsageError(str(exc)) from None
    print(f"wrote {args.out}")
    return 0


def _check_feasible(instance: Instance, path: list[int]) -> None:
    """Refuse a ``--path`` that is not a feasible path of ``instance``, with the
    evaluator's first reason (a node out of range or twice, another start, over the
    budget): a picture of it would show a plan no solver can return."""
    try:
        ev = evaluate(instance, path)
    except (ValueError, IndexError, TypeError) as exc:
        raise UsageError(f"--path: {exc}") from None
    if not ev.feasible:
        raise UsageError(f"--path {','.join(map(str, path))}: {ev.reasons[0]}")


def _check_scored(
    name: str, inst_name: str, instance: Instance, path: list[int], objective: float | None
) -> None:
    """Refuse a result whose path is not a feasible path of ``instance`` that scores
    the result's objective (the evaluator's, to 1e-9 relative): another instance's
    result, or an edited one."""
    try:
        ev = evaluate(instance, path)
    except (ValueError, IndexError, TypeError) as exc:
        raise UsageError(f"{name}: its path is not one of {inst_name}: {exc}") from None
    if not ev.scores(objective):
        state = "feasible" if ev.feasible else "infeasible"
        raise UsageError(
            f"{name}: its path scores {ev.objective!r} ({state}) on {inst_name}, "
            f"not its objective {objective!r}"
        )


def _load_result(path: str) -> Result:
    try:
        data = read_bytes(path)
    except (FileNotFoundError, FormatError) as exc:
        raise UsageError(str(exc)) from None
    try:
        return Result.from_json(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not a result JSON (not UTF-8 text)") from None
    except (FormatError, ValueError, TypeError) as exc:
        raise UsageError(f"{path}: {exc}") from None


def _validate_set(args: argparse.Namespace) -> int:
    """Every entry of a set read and checked; one line (or JSON record) per entry, and
    exit 2 with one line on stderr when any is invalid."""
    source = Path(args.instance)
    manifest = source / MANIFEST if source.is_dir() else source
    try:
        entries = read_manifest(manifest)
    except (FormatError, FileNotFoundError) as exc:
        raise UsageError(str(exc)) from None
    records: list[dict[str, Any]] = []
    for entry, file in entries:
        record: dict[str, Any] = {"file": entry["file"]}
        try:
            inst = read_entry(entry, file)
        except (FormatError, FileNotFoundError) as exc:
            record.update(valid=False, error=str(exc))
        else:
            record.update(valid=True, n=inst.n, budget=inst.budget, end_mode=inst.end_mode)
        records.append(record)
    bad = [r for r in records if not r["valid"]]
    if args.json:
        print(json.dumps({"manifest": str(manifest), "valid": not bad, "instances": records},
                         indent=2))  # fmt: skip
    elif args.csv:
        _print_csv([{"file": r["file"], "valid": r["valid"], "n": r.get("n"),
                     "budget": r.get("budget"), "end_mode": r.get("end_mode"),
                     "error": r.get("error")} for r in records])  # fmt: skip
    else:
        for r in records:
            state = (f"valid, n={r['n']}, budget={r['budget']:g}, end={r['end_mode']}"
                     if r["valid"] else f"INVALID: {r['error']}")  # fmt: skip
            print(f"{r['file']}: {state}")
        print(f"{manifest}: {len(records) - len(bad)} of {len(records)} instances valid")
    if bad:
        raise UsageError(f"{manifest}: {len(bad)} of {len(records)} instances invalid "
                         f"(first: {bad[0]['error']})")  # fmt: skip
    return 0


def _cmd_convert(args: argparse.Namespace) -> int:
    check_output(args.output, inputs=[args.input], suffixes=(".json", ".oplib", ".txt"))
    instance = _load(args.input, args)
    suffix = Path(args.output).suffix.lower()
    if suffix == ".json":
        write_instance(instance, args.output)
    else:
        try:
            text = dumps_oplib(instance) if suffix == ".oplib" else dumps_kuleuven(instance)
        except ValueError as exc:
            raise UsageError(f"{args.output}: {exc}") from None
        atomic_write_text(args.output, text)
    print(f"wrote {args.output} (n={instance.n})")
    return 0


def _random_instance(args: argparse.Namespace, n: int, seed: int, budget: float) -> Instance:
    if args.shape == "uniform" and args.asymmetry:
        raise UsageError("--asymmetry applies to --shape clustered only")
    try:
        if args.shape == "uniform":
            return random_euclidean(
                n, seed=seed, budget=budget, frontload=args.frontload, end_mode=args.end
            )
        return random_clustered(
            n, seed=seed, budget=budget, frontload=args.frontload, end_mode=args.end,
            asymmetry=args.asymmetry,
        )  # fmt: skip
    except ValueError as exc:  # a combination of options past a float's range
        raise UsageError(str(exc)) from None


def _cmd_random(args: argparse.Namespace) -> int:
    check_output(args.output, suffixes=(".json",))
    if args.end == "fixed" and args.nodes < 2:
        raise UsageError("--nodes must be >= 2 with --end fixed")
    instance = _random_instance(args, args.nodes, args.seed, args.budget)
    write_instance(instance, args.output)
    print(f"wrote {args.output} (n={instance.n}, budget={instance.budget:g}, seed={args.seed})")
    return 0


def _cmd_random_set(args: argparse.Namespace) -> int:
    out = Path(args.directory)
    check_output(args.directory, folder=True)
    name = out.name if args.name is None else args.name
    try:
        check_set_texts(name)
    except ValueError as exc:
        raise UsageError(f"--name: {exc}") from None
    for flag, values in (("--nodes", args.nodes), ("--budgets", args.budgets),
                         ("--seeds", args.seeds)):  # fmt: skip
        twice = sorted({v for v in values if values.count(v) > 1})
        if twice:
            raise UsageError(f"{flag}: {twice[0]:g} is given twice")
    if args.end == "fixed" and min(args.nodes) < 2:
        raise UsageError("--nodes must be >= 2 with --end fixed")
    from tqdm import tqdm  # only for a long command's progress bar

    grid = [(b, n, s) for b in args.budgets for n in args.nodes for s in args.seeds]
    items = [
        (
            f"{'rand' if args.shape == 'uniform' else 'clus'}-n{n:03d}-b{budget:g}-s{seed}",
            _random_instance(args, n, seed, budget),
        )
        for budget, n, seed in tqdm(grid, unit="instance", disable=not sys.stderr.isatty())
    ]
    manifest = write_instance_set(
        items,
        out,
        name=name,
        description=(
            (
                "figop random instances: points uniform in a 100 x 100 square, rewards "
                "uniform in [1, 10], Euclidean costs"
                if args.shape == "uniform"
                else "figop random instances: points in 2-4 Gaussian clusters of spread 10 "
                "in a 100 x 100 square, Pareto(1.5) rewards, Euclidean costs times a factor "
                f"in [1, {1 + args.asymmetry:g}] per direction"
            )
            + f", end {args.end}, frontload {json.dumps(args.frontload.to_dict())}"
        ),
    )
    print(f"wrote {len(items)} instances and {manifest}")
    return 0


EndMode = Literal["free", "fixed", "closed"]

DEMO_CASES: tuple[tuple[str, int, float, EndMode, Frontload], ...] = (
    ("fig-n12-b150", 12, 150.0, "free", PAPER_FIG),
    ("fig-n16-b150", 16, 150.0, "free", PAPER_FIG),
    ("fig-n20-b150", 20, 150.0, "free", PAPER_FIG),
    ("exp-n16-b150", 16, 150.0, "free", Exponential(0.7, 50.0)),
    ("op-n16-fixed", 16, 200.0, "fixed", Constant()),
    ("op-n12-closed", 12, 250.0, "closed", Constant()),
)


def _fmt(x: float | None, spec: str = NUMBER) -> str:
    return "-" if x is None else format(x, spec)


def _cmd_demo(args: argparse.Namespace) -> int:
    from tqdm import tqdm  # only for a long command's progress bar

    table = not (args.json or args.csv)
    header = (
        f"{'instance':<15} {'solver':<8} {'objective':>10} {'bound':>10} {'gap %':>8} "
        f"{'status':<11} {'time s':>7}"
    )
    if table:
        print(
            f"figop-opt {__version__} demo: random Euclidean instances (seed {args.seed}), "
            f"every solver, time limit {args.time_limit:g} s each"
        )
        print(header)
        print("-" * len(header))
    results: list[tuple[str, Result]] = []
    runs = [(case, info) for case in DEMO_CASES for info in SOLVERS.values()]
    # A bar on a terminal only, and only when the table does not show each run already.
    bar = tqdm(total=len(runs), unit="run", disable=table or not sys.stderr.isatty())
    instances: dict[str, Instance] = {}
    for (name, n, budget, end_mode, frontload), info in runs:
        if name not in instances:
            instances[name] = random_euclidean(
                n, seed=args.seed, budget=budget, frontload=frontload, end_mode=end_mode
            )
        bar.set_postfix_str(f"{name} {info.name}")
        res = info.solve(instances[name], time_limit=args.time_limit, seed=args.seed)
        bar.update()
        results.append((name, res))
        if table:
            gap = None if res.gap is None else 100 * res.gap
            print(
                f"{name:<15} {info.name:<8} {_fmt(res.objective):>10} {_fmt(res.bound):>10} "
                f"{_fmt(gap, '.4f'):>8} {res.status.value:<11} {res.runtime:>7.3f}"
            )
    bar.close()
    records = [_run_record(name, res) for name, res in results]
    if args.json:
        print(json.dumps(records, indent=2))
    elif args.csv:
        _print_csv(records)
    else:
        proven = sum(1 for _, r in results if r.is_optimal)
        print(
            f"{proven} of {len(results)} runs proved optimal; objectives are the "
            "evaluator's, bounds are certified upper bounds on the true optimum."
        )
    return 0


def _cmd_certify(args: argparse.Namespace) -> int:
    check_output(args.out, folder=True)
    solvers = [t.strip() for t in args.solver.split(",")] if args.solver.strip() else []
    if "" in solvers:
        raise UsageError(f"--solver: an empty name in {args.solver!r}")
    check_once("--solver", solvers)
    exact = None if args.exact == "none" else args.exact
    if not solvers and exact is None:
        raise UsageError("nothing to run: --solver names no solver and --exact is none")
    if not sys.stderr.isatty():
        logging.getLogger("figop_opt.orchestration.sweep").setLevel(logging.INFO)  # progress lines
    try:
        summary = certify.certify(
            args.set, solvers, out=args.out, exact=exact, time_limit=args.time_limit,
            exact_time_limit=args.exact_time_limit, seed=args.seed, workers=args.workers,
            threads=args.threads, dask=args.dask, recertify=args.recertify,
        )  # fmt: skip
    except (ValueError, TypeError, FileNotFoundError) as exc:
        raise UsageError(str(exc)) from None
    print(summary.markdown(), end="")
    print(f"rows in {Path(args.out) / certify.ROWS}; report in {args.out}")
    return 0


_COMMANDS = {
    "solve": _cmd_solve,
    "evaluate": _cmd_evaluate,
    "validate": _cmd_validate,
    "convert": _cmd_convert,
    "plot": _cmd_plot,
    "random": _cmd_random,
    "random-set": _cmd_random_set,
    "demo": _cmd_demo,
    "certify": _cmd_certify,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        # -v / -vv raise the package's own level only: a third party's debug output
        # (Pyomo writes thousands of lines a solve) stays off; --solver-log shows the
        # engines' own logs.
        logging.basicConfig(
            level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr
        )
        logging.getLogger("figop_opt").setLevel(
            logging.WARNING - 10 * min(args.verbose + args.verbose_after, 2)
        )
        try:
            max_bytes()  # FIGOP_MAX_FILE_BYTES, read by every file reader
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        return {**_COMMANDS, **cli_world.COMMANDS}[args.command](args)
    except UsageError as exc:
        print(f"figop: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("figop: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"figop: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
