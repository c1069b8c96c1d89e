"""Helpers shared by the benchmark scripts: machine description, table output and the
classic OP data (``instances/sources/op``)."""

from __future__ import annotations

import platform
import statistics
from pathlib import Path
from typing import Any

#: The classic OP benchmark sets the project ships.
OP_DATA = Path(__file__).resolve().parents[1] / "instances" / "sources" / "op"


def machine() -> str:
    """One line naming the processor, core count, Python and numpy."""
    import numpy as np

    model = platform.processor() or "unknown cpu"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    import os

    return (
        f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, {platform.system()} {platform.release()}"
    )


def median(values: list[float]) -> float:
    return float(statistics.median(values))


def depot_score(inst: Any) -> float:
    """The depot's score of an OPLib instance (0 for others): OPLib counts it in a tour's
    score, the objective does not."""
    return float(inst.meta.get("depot_score", 0.0))


def ea4op_score(path: Path, inst: Any) -> float | None:
    """EA4OP's score on the OPLib file ``path`` (its solution's objective plus the depot's
    score), or None when its solution file is absent.  The solutions are in ``ea4op/``
    beside the generations' folders (``OPLib/ea4op/gen1`` for ``OPLib/gen1``)."""
    from figop_opt import evaluate
    from figop_opt.io import read_oplib_solution
    from figop_opt.io.oplib import solution_path

    sol = path.parent.parent / "ea4op" / path.parent.name / (path.stem + ".sol")
    if not sol.exists():
        return None
    ref_path = solution_path(read_oplib_solution(sol), inst)
    return evaluate(inst, ref_path).objective + depot_score(inst)


#: The budgets of the generated study instances, by shape.
BUDGETS = {"uniform": (150.0, 250.0), "clustered": (200.0,)}


def shaped(shape: str, n: int, budget: float, seed: int) -> Any:
    """A study instance: ``random_euclidean``, or ``random_clustered`` (Gaussian clusters,
    Pareto(1.5) rewards) with the costs asymmetric (factor in [1, 1.3]) on odd seeds."""
    from figop_opt.generate import random_clustered, random_euclidean

    if shape == "uniform":
        return random_euclidean(n, seed=seed, budget=budget)
    return random_clustered(n, seed=seed, budget=budget, asymmetry=0.3 if seed % 2 else 0.0)
