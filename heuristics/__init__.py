"""Heuristic solvers for FIG-OP, imported as ``figop_opt.heuristics``.

Every solver is a module with ``solve(instance, *, time_limit, max_iterations, seed,
initial, params)`` returning a :class:`figop_opt.Result` (objective from the evaluator,
no bound):

- :mod:`figop_opt.heuristics.gls`: FIG-GLS, the paper's Algorithm 1;
- :mod:`figop_opt.heuristics.op`: the classic-OP baseline (GLS with ``F = 1``);
- :mod:`figop_opt.heuristics.exp`: the exponential-discount baseline (GLS with
  ``0.7 ** (a / 50)``);
- :mod:`figop_opt.heuristics.greedy`: nearest node first;
- :func:`plan`: the planner-facing helper with warm starts across episodes.
"""

from figop_opt.heuristics import exp, gls, greedy, op
from figop_opt.heuristics._common import WarmStart, path_keys
from figop_opt.heuristics.gls import GLSParams
from figop_opt.heuristics.plan import METHODS, plan

__all__ = ["METHODS", "GLSParams", "WarmStart", "exp", "gls", "greedy", "op", "path_keys", "plan"]
