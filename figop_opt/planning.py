"""The public names of :mod:`figop_opt.orchestration.planning`, by their shorter path.

The module lives on the orchestration floor (:mod:`figop_opt.orchestration`); this
path is kept so that ``from figop_opt.planning import ...`` goes on working.
"""

from figop_opt.orchestration.planning import *  # noqa: F403
from figop_opt.orchestration.planning import __all__ as __all__
