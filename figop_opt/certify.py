"""The public names of :mod:`figop_opt.orchestration.certify`, by their shorter path.

The module lives on the orchestration floor (:mod:`figop_opt.orchestration`); this
path is kept so that ``from figop_opt.certify import ...`` goes on working.
"""

from figop_opt.orchestration.certify import *  # noqa: F403
from figop_opt.orchestration.certify import __all__ as __all__
