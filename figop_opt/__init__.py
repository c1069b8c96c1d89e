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
import sys
import types
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from figop_opt import _source_tree

if TYPE_CHECKING:
    from figop_opt.evaluate import BUDGET_RTOL, Evaluation, evaluate
    from figop_opt.frontload import Constant, Exponential, Frontload, Logistic, frontload_from_dict
    from figop_opt.instance import Instance
    from figop_opt.result import Result, SolutionStatus, Termination

logging.getLogger(__name__).addHandler(logging.NullHandler())
_source_tree.install()

# The core names load on first use (PEP 562), so that ``import figop_opt`` (and the
# command line's start, which catches a Ctrl-C only once this package is imported) does
# not wait for numpy and scipy.
_LAZY = {
    "BUDGET_RTOL": "evaluate",
    "Evaluation": "evaluate",
    "evaluate": "evaluate",
    "Constant": "frontload",
    "Exponential": "frontload",
    "Frontload": "frontload",
    "Logistic": "frontload",
    "frontload_from_dict": "frontload",
    "Instance": "instance",
    "Result": "result",
    "SolutionStatus": "result",
    "Termination": "result",
}


class _Package(types.ModuleType):
    """This package's module type: ``figop_opt.evaluate`` stays the function when the
    submodule of that name is first imported (the import system would otherwise set
    the attribute to the submodule, which ``sys.modules`` still holds)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _LAZY and isinstance(value, types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)

    def __getattr__(self, name: str) -> Any:
        where = _LAZY.get(name)
        if where is None:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        import importlib  # late: `import figop_opt` stays light (see _LAZY)

        value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
        self.__dict__[name] = value
        return value

    def __dir__(self) -> list[str]:
        return sorted({*self.__dict__, *_LAZY})


sys.modules[__name__].__class__ = _Package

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
