"""Try to prove a published set's open instances and record what is proved.

Every instance of ``instances/SET`` whose certificate in ``solutions.json`` is not
proved runs the exact portfolio (:func:`figop_opt.models.solve_exact`) for
``--time-limit`` seconds, warm-started from the certificate's path, the smallest gap
first.  Each result is merged into the certificate as it comes: the better path, the
smaller of the two valid bounds, the gap recomputed, ``proved`` when the gap is within
the certification tolerance (1e-4).  The file is written atomically after each
instance, so an interrupted run keeps what it proved.

Usage::

    python benchmarks/prove_open.py oplib-v1 --time-limit 300
    python benchmarks/prove_open.py oplib-v2 --time-limit 60 --max-nodes 150
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from _common import machine

from figop_opt.instance_set import SOLUTIONS, load
from figop_opt.io import atomic_write_text
from figop_opt.models import solve_exact
from figop_opt.result import certified_gap

INSTANCES = Path(__file__).resolve().parents[1] / "instances"
TOLERANCE = 1e-4


def merge(cert: dict[str, Any], res: Any, time_limit: float) -> None:
    """Fold the portfolio's result ``res`` into the certificate ``cert``."""
    if res.objective is not None and res.objective > cert["objective"]:
        cert.update(objective=res.objective, path=list(res.path))
    if res.bound is not None:
        cert["bound"] = min(cert["bound"], res.bound)
    cert["gap"] = certified_gap(cert["objective"], cert["bound"])
    if cert["gap"] <= TOLERANCE and not cert["proved"]:
        cert.update(proved=True, solver=res.solver, solver_version=res.solver_version,
                    time_limit=time_limit, runtime=res.runtime)  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("set", help="a folder of instances/, e.g. oplib-v1")
    parser.add_argument("--time-limit", type=float, default=300.0)
    parser.add_argument("--max-nodes", type=int, default=None, help="only instances this small")
    args = parser.parse_args()
    folder = INSTANCES / args.set
    path = folder / SOLUTIONS
    certs = json.loads(path.read_text())
    print(f"machine: {machine()}; {args.set}, {args.time_limit:g} s each\n")
    print("| instance | objective | bound | gap before | gap after | proved | s |")
    print("|---|---:|---:|---:|---:|---|---:|")
    entries = {entry["file"]: inst for entry, inst in load(folder)}
    todo = sorted(
        (k for k, c in certs.items()
         if not c["proved"] and (args.max_nodes is None or entries[k].n <= args.max_nodes)),
        key=lambda k: certs[k]["gap"],
    )  # fmt: skip
    for name in todo:
        cert = certs[name]
        before = cert["gap"]
        res = solve_exact(entries[name], time_limit=args.time_limit, initial=cert["path"])
        merge(cert, res, args.time_limit)
        atomic_write_text(path, json.dumps(certs, indent=1) + "\n")
        print(f"| {name} | {cert['objective']:g} | {cert['bound']:g} | {100 * before:.2f} % "
              f"| {100 * cert['gap']:.2f} % | {cert['proved']} | {res.runtime:.1f} |",
              flush=True)  # fmt: skip
    left = sum(not c["proved"] for c in certs.values())
    print(f"\n{len(certs) - left} of {len(certs)} proved")
    return 0


if __name__ == "__main__":
    sys.exit(main())
