"""EXP-GLS: the exponential-discount baseline, GLS with ``F(a) = 0.7 ** (a / 50)``.

The baseline is :data:`figop_opt.heuristics.baselines.EXP`; this module gives its
``solve`` and ``FRONTLOAD`` the solver registry's path.
"""

from __future__ import annotations

from figop_opt.heuristics.baselines import EXP

__all__ = ["FRONTLOAD", "solve"]

#: The baseline's frontloading function.
FRONTLOAD = EXP.frontload

solve = EXP.solve
