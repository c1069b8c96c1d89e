"""The public names of :mod:`figop_opt.orchestration.solvers`, by their shorter path.

The module lives on the orchestration floor (:mod:`figop_opt.orchestration`); this
path is kept so that ``from figop_opt.solvers import ...`` goes on working.
"""

from figop_opt.orchestration.solvers import *  # noqa: F403
from figop_opt.orchestration.solvers import __all__ as __all__
