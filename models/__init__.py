"""Exact solvers for FIG-OP, imported as ``figop_opt.models``.

Every solver is a module with ``solve(instance, *, time_limit, seed, initial, params)``
returning a :class:`figop_opt.Result` whose objective is the evaluator's and whose bound
is a valid upper bound on the true optimum.

- :mod:`figop_opt.models.dp`: the label-setting reference, exact on the true ``F``;
- :mod:`figop_opt.models.dssr`: an ng-route label search with decremental state-space
  relaxation, exact on the true ``F``, the fastest on the classic OP sets;
- :mod:`figop_opt.models.milp`: Pyomo + HiGHS MILP, certified under the true ``F``;
- :mod:`figop_opt.models.cpsat`: OR-Tools CP-SAT, certified under the true ``F``;
- :mod:`figop_opt.models.routing`: the OR-Tools routing formulation (anytime, no
  bound);
- :mod:`figop_opt.models.lp_bound`: bounds for every size, the knapsack bound and the
  orienteering LP's root bound with subtour cuts (HiGHS), certified from its dual;
- :mod:`figop_opt.models.bnc`: a branch-and-cut on that LP, exact for the classic OP;
- :func:`solve_exact` (:mod:`figop_opt.models.portfolio`): the fastest of them for the
  instance, with a fallback.
"""

from figop_opt.models import bnc, cpsat, dp, dssr, lp_bound, milp, portfolio, routing
from figop_opt.models.portfolio import solve_exact

__all__ = [
    "bnc",
    "cpsat",
    "dp",
    "dssr",
    "lp_bound",
    "milp",
    "portfolio",
    "routing",
    "solve_exact",
]
