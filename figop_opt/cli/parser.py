"""The ``figop`` command line's parser: each command's options, one function a command.

Every option with a default names it in its help, with its unit (``tests/cli``).
"""

from __future__ import annotations

import argparse
from typing import Any

from figop_opt import __version__
from figop_opt._checks import MAX_NODES
from figop_opt.cli.args import (
    Parser,
    float_list,
    frontload_arg,
    int_arg,
    int_list,
    max_iterations_arg,
    number,
    seed_arg,
    threads_arg,
    time_limit_arg,
    workers_arg,
)
from figop_opt.cli.world import add_parsers as add_world_parsers
from figop_opt.frontload import PAPER_FIG
from figop_opt.io.errors import INTEGER
from figop_opt.io.tsplib import REWARDS
from figop_opt.orchestration.solvers import SOLVERS

__all__ = ["build_parser"]


def _path_arg(text: str) -> list[int]:
    tokens = [tok.strip() for tok in text.split(",")]
    if text.strip() == "":
        return []
    if not all(INTEGER.fullmatch(tok) and len(tok) <= 18 for tok in tokens):
        shown = text if len(text) <= 60 else text[:60] + "..."
        raise argparse.ArgumentTypeError(
            f"--path must be comma-separated node indices like 0,4,2, got {shown!r}"
        )
    return [int(tok) for tok in tokens]


_INSTANCE_HELP = (
    "instance file (figop JSON, KU Leuven .txt, OPLib .oplib, TSPLIB .tsp, VRPLIB .vrp)"
)


def _tsplib_options(p: argparse.ArgumentParser) -> None:
    """``--budget`` and ``--rewards``: what a TSPLIB/VRPLIB file lacks."""
    group = p.add_argument_group("TSPLIB .tsp / VRPLIB .vrp input")
    group.add_argument(
        "--budget", type=lambda t: number(t, name="--budget", minimum=0.0), default=None,
        metavar="B", help="the tour's cost limit (required for these files)",
    )  # fmt: skip
    group.add_argument(
        "--rewards", choices=REWARDS, default=None,
        help="demand (a .vrp's DEMAND_SECTION, its default), gen1 (every node 1, a .tsp's "
        "default), gen2 or gen3 (OPLib's score generations)",
    )  # fmt: skip


def _shape_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--shape", choices=("uniform", "clustered"), default="uniform",
        help="uniform: points uniform in a 100 x 100 square, rewards uniform in [1, 10] "
        "(default); clustered: points in 2-4 Gaussian clusters of spread 10, Pareto(1.5) "
        "rewards (figop_opt.generate.random_clustered)",
    )  # fmt: skip
    p.add_argument(
        "--asymmetry", type=lambda t: number(t, name="--asymmetry", minimum=0.0), default=0.0,
        metavar="A", help="clustered: each direction's cost times a factor in [1, 1 + A] "
        "(default 0: symmetric)",
    )  # fmt: skip


def _end_and_frontload(p: argparse.ArgumentParser) -> None:
    """``--end`` and ``--frontload`` of the generating commands."""
    p.add_argument(
        "--end", choices=("free", "fixed", "closed"), default="free",
        help="end mode: free (default), fixed (at node 1) or closed (back at the root)",
    )  # fmt: skip
    p.add_argument(
        "--frontload",
        type=frontload_arg,
        default=PAPER_FIG,
        help="logistic[:k1,k2,k3] (default logistic:1,50,10), exponential[:gamma,k] or constant",
    )


def build_parser() -> Parser:
    """The ``figop`` command line's parser: every command and its options."""
    parser = Parser(
        prog="figop",
        description="Solve, evaluate and generate FIG-OP instances "
        "(Frontloaded Information Gain Orienteering Problem).",
    )
    parser.add_argument("--version", action="version", version=f"figop-opt {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0,
        help="more log output (-v: progress, -vv: debug); also after the command",
    )  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    _add_solve(sub)
    _add_evaluate(sub)
    _add_validate(sub)
    _add_plot(sub)
    _add_convert(sub)
    _add_random(sub)
    _add_random_set(sub)
    _add_certify(sub)
    _add_demo(sub)
    add_world_parsers(sub)
    for command in sub.choices.values():  # -v before or after the command: the same
        command.add_argument(
            "-v", "--verbose", action="count", default=0, dest="verbose_after",
            help="more log output (-v: progress, -vv: debug)",
        )  # fmt: skip
    return parser


def _add_solve(sub: Any) -> None:
    """``figop solve``."""
    p = sub.add_parser(
        "solve",
        help="solve an instance and print a summary",
        epilog="solvers:\n"
        + "\n".join(f"  {name:<8} {info.description}" for name, info in sorted(SOLVERS.items())),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "instance",
        help="instance file (figop JSON, KU Leuven .txt, OPLib .oplib, TSPLIB .tsp, VRPLIB .vrp)",
    )
    p.add_argument(
        "--solver",
        default="exact",
        choices=sorted(SOLVERS),
        help="solver (default: exact, the portfolio, which picks an exact method by size)",
    )
    p.add_argument(
        "--params", default=None, metavar="FILE.toml",
        help="the solver's parameters from a TOML file: its table ([gls] for gls, op and "
        "exp; [dp], [dssr], [milp], [cpsat], [routing], [exact]) or its top level",
    )  # fmt: skip
    p.add_argument(
        "--solver-log", action="store_true",
        help="show the engine's own log (HiGHS for milp, CP-SAT for cpsat, the routing "
        "search for routing) on stdout",
    )  # fmt: skip
    p.add_argument(
        "--write-model", default=None, metavar="FILE.lp|FILE.mps",
        help="milp: also write the first round's model (LP or MPS format)",
    )  # fmt: skip
    stop = p.add_argument_group("stopping criteria")
    stop.add_argument(
        "--time-limit",
        type=time_limit_arg,
        default=None,
        metavar="S",
        help="seconds (default: 60, every solver)",
    )
    stop.add_argument(
        "--max-iterations",
        type=max_iterations_arg,
        default=None,
        metavar="N",
        help="outer iterations (heuristics only)",
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument(
        "--output", "-o", default=None, metavar="FILE", help="write the result JSON here"
    )
    out_fmt = p.add_mutually_exclusive_group()
    out_fmt.add_argument(
        "--json", action="store_true", help="print the result JSON instead of a summary"
    )
    out_fmt.add_argument("--csv", action="store_true", help="print one CSV row (with a header)")
    _tsplib_options(p)


def _add_evaluate(sub: Any) -> None:
    """``figop evaluate``."""
    p = sub.add_parser("evaluate", help="evaluate a path on an instance")
    p.add_argument("instance", help=_INSTANCE_HELP)
    p.add_argument(
        "--path", required=True, type=_path_arg, help="comma-separated nodes, e.g. 0,4,2"
    )
    out_fmt = p.add_mutually_exclusive_group()
    out_fmt.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    out_fmt.add_argument("--csv", action="store_true", help="print one CSV row (with a header)")
    _tsplib_options(p)


def _add_validate(sub: Any) -> None:
    """``figop validate``."""
    p = sub.add_parser(
        "validate", help="check that an instance file, or a set's manifest, is well formed"
    )
    p.add_argument(
        "instance",
        help="instance file, or a set (its folder or manifest.json): every listed file "
        "is read and its SHA-256 and repeated fields checked",
    )
    out_fmt = p.add_mutually_exclusive_group()
    out_fmt.add_argument("--json", action="store_true", help="print the summary as JSON")
    out_fmt.add_argument(
        "--csv", action="store_true", help="print a CSV row per instance (with a header)"
    )
    _tsplib_options(p)


def _add_plot(sub: Any) -> None:
    """``figop plot``."""
    p = sub.add_parser("plot", help="PNG of an instance, with a result's path or a given path")
    p.add_argument(
        "instance",
        help="instance file (figop JSON, KU Leuven .txt, OPLib .oplib, TSPLIB .tsp, VRPLIB .vrp)",
    )
    drawn = p.add_mutually_exclusive_group()
    drawn.add_argument(
        "--result", default=None, metavar="FILE", help="a result JSON (figop solve -o)"
    )
    drawn.add_argument(
        "--path", type=_path_arg, default=None, help="comma-separated nodes, e.g. 0,4,2"
    )
    p.add_argument("--out", required=True, metavar="FILE.png", help="the PNG to write")
    p.add_argument(
        "--title", default=None, help="figure title (default: the instance and path figures)"
    )
    _tsplib_options(p)


def _add_convert(sub: Any) -> None:
    """``figop convert``."""
    p = sub.add_parser(
        "convert",
        help="convert an instance between figop JSON, OPLib (.oplib) and the KU Leuven text",
    )
    p.add_argument("input", help=_INSTANCE_HELP)
    p.add_argument(
        "output",
        help="the file to write, its format by its suffix: .json (figop JSON, any "
        "instance), .oplib (a classic-OP closed tour with TSPLIB distances) or .txt (the "
        "KU Leuven text: a classic OP with a fixed end or a closed tour, Euclidean costs)",
    )
    _tsplib_options(p)


def _add_random(sub: Any) -> None:
    """``figop random``."""
    p = sub.add_parser(
        "random", help="write a random instance (uniform, or clustered as a robot's)"
    )
    p.add_argument("output", help="output JSON file")
    _shape_options(p)
    p.add_argument(
        "--nodes", "-n", type=lambda t: int_arg(t, name="--nodes", minimum=1, maximum=MAX_NODES),
        required=True, help=f"nodes, the root included (at most {MAX_NODES})",
    )  # fmt: skip
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument(
        "--budget",
        type=lambda t: number(t, name="--budget", minimum=0.0, strict=True),
        default=150.0,
        help="the budget a_max (default 150)",
    )
    _end_and_frontload(p)


def _add_random_set(sub: Any) -> None:
    """``figop random-set``."""
    p = sub.add_parser("random-set", help="write a set of random instances with a manifest")
    p.add_argument("directory", help="output folder (created if missing)")
    p.add_argument(
        "--nodes",
        "-n",
        type=int_list("--nodes", 1, MAX_NODES),
        required=True,
        help=f"e.g. 10,20,30 (each at most {MAX_NODES})",
    )
    p.add_argument(
        "--budgets", type=float_list("--budgets"), default=[150.0],
        help="comma-separated budgets, e.g. 150,250 (default 150)",
    )  # fmt: skip
    p.add_argument(
        "--seeds", type=int_list("--seeds", 0), default=[0, 1, 2],
        help="comma-separated seeds (default 0,1,2)",
    )  # fmt: skip
    _end_and_frontload(p)
    p.add_argument("--name", default=None, help="the set's name (default: the folder's)")
    _shape_options(p)


def _add_certify(sub: Any) -> None:
    """``figop certify``."""
    p = sub.add_parser(
        "certify", help="certified gaps of solvers over an instance set (pool or Dask)"
    )
    p.add_argument("set", help="a set folder or manifest, an instance file, or a glob")
    p.add_argument(
        "--solver", default="gls", help="comma-separated solvers to certify (default gls)"
    )
    p.add_argument(
        "--exact", default="exact",
        help="the exact solver giving the bounds, or 'none' (default exact, the portfolio)",
    )  # fmt: skip
    p.add_argument(
        "--time-limit", type=time_limit_arg, default=None, metavar="S",
        help="seconds per heuristic run (default: 60)",
    )  # fmt: skip
    p.add_argument(
        "--exact-time-limit", type=time_limit_arg, default=None, metavar="S",
        help="seconds per exact run (default: 60)",
    )  # fmt: skip
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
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
        help="tcp://HOST:PORT of a Dask scheduler, or local",
    )
    p.add_argument(
        "--threads",
        type=threads_arg,
        default=None,
        help="threads each run may use (default: cores // workers, 1 on Dask)",
    )
    p.add_argument("--recertify", action="store_true", help="solve proved instances again")
    p.add_argument("--out", default="certify", help="output folder (default ./certify)")


def _add_demo(sub: Any) -> None:
    """``figop demo``."""
    p = sub.add_parser("demo", help="solve a few random instances with every solver")
    p.add_argument(
        "--seed", type=seed_arg, default=0, help="instances' and solvers' seed (default 0)"
    )
    p.add_argument(
        "--time-limit", type=time_limit_arg, default=5.0, metavar="S",
        help="seconds per run (default 5)",
    )  # fmt: skip
    out_fmt = p.add_mutually_exclusive_group()
    out_fmt.add_argument("--json", action="store_true", help="print the runs as a JSON list")
    out_fmt.add_argument("--csv", action="store_true", help="print a CSV row per run")
