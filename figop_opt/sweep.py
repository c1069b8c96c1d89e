"""The public names of :mod:`figop_opt.orchestration.sweep`, by their shorter path.

The module lives on the orchestration floor (:mod:`figop_opt.orchestration`); this
path is kept so that ``from figop_opt.sweep import ...`` goes on working.
"""

from figop_opt.orchestration.sweep import *  # noqa: F403
from figop_opt.orchestration.sweep import __all__ as __all__
