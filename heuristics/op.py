"""OP-GLS: the classic-orienteering baseline, GLS with ``F = 1``.

The baseline is :data:`figop_opt.heuristics.baselines.OP`; this module gives its
``solve`` and ``FRONTLOAD`` the solver registry's path.
"""

from __future__ import annotations

from figop_opt.heuristics.baselines import OP

__all__ = ["FRONTLOAD", "solve"]

#: The baseline's frontloading function.
FRONTLOAD = OP.frontload

solve = OP.solve
