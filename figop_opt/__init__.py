"""figop-opt: the Frontloaded Information Gain Orienteering Problem (FIG-OP).

Exact and heuristic solvers, instance generators and file formats for FIG-OP, the global
exploration planner of Peltzer, Bouman et al., "FIG-OP: Exploring Large-Scale Unknown
Environments on a Fixed Time Budget" (IROS 2022).

The core API:

- :class:`Instance` — an immutable problem instance;
- :class:`Logistic`, :class:`Exponential`, :class:`Constant` — frontloading functions;
- :func:`evaluate` — the single source of truth for a path's objective and feasibility;
- :class:`Result` — what every solver's ``solve()`` returns;
- :mod:`figop_opt.models` — exact solvers (``figop_opt.models.dp`` the reference);
- :mod:`figop_opt.io` — file formats.
"""

import logging

__version__ = "0.1.0"

from figop_opt import _source_tree
from figop_opt.evaluate import BUDGET_RTOL, Evaluation, evaluate
from figop_opt.frontload import Constant, Exponential, Frontload, Logistic, frontload_from_dict
from figop_opt.instance import Instance
from figop_opt.result import Result, SolutionStatus, Termination

logging.getLogger(__name__).addHandler(logging.NullHandler())
_source_tree.install()

__all__ = [
    "BUDGET_RTOL",
    "Constant",
    "Evaluation",
    "Exponential",
    "Frontload",
    "Instance",
    "Logistic",
    "Result",
    "SolutionStatus",
    "Termination",
    "__version__",
    "evaluate",
    "frontload_from_dict",
]
