"""Heuristic solvers for FIG-OP, imported as ``figop_opt.heuristics``.

Every solver is a module with ``solve(instance, *, stop, time_limit, max_iterations,
seed, initial, params)`` returning a :class:`figop_opt.Result` (objective from the
evaluator, no bound):

- :mod:`figop_opt.heuristics.gls`: FIG-GLS, the paper's Algorithm 1;
- :mod:`figop_opt.heuristics.op`: the classic-OP baseline (GLS with ``F = 1``);
- :mod:`figop_opt.heuristics.exp`: the exponential-discount baseline (GLS with
  ``0.7 ** (a / 50)``);
- :mod:`figop_opt.heuristics.greedy`: nearest node first.

The heuristics import nothing from the exact models.  The planner-facing helper
:func:`figop_opt.orchestration.planning.plan`, which runs either, lives above both.
"""

import warnings
from typing import Any

from figop_opt.heuristics import exp, gls, greedy, op
from figop_opt.heuristics._common import WarmStart, path_keys
from figop_opt.heuristics.gls import GLSParams

__all__ = ["GLSParams", "WarmStart", "exp", "gls", "greedy", "op", "path_keys"]


def __getattr__(name: str) -> Any:
    """``plan`` and ``METHODS``, moved to :mod:`figop_opt.planning`, with a warning."""
    if name in ("plan", "METHODS"):
        warnings.warn(
            f"figop_opt.heuristics.{name} is deprecated; import it from figop_opt.planning",
            DeprecationWarning,
            stacklevel=2,
        )
        # Deprecated access only: planning sits above the heuristics (it runs the exact
        # models too), so it is imported here, on demand, never by the heuristics.
        from figop_opt.orchestration import planning  # deprecated name: see the comment above

        return getattr(planning, name)
    raise AttributeError(f"module 'figop_opt.heuristics' has no attribute {name!r}")
