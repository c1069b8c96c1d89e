"""The planners' names: one vocabulary for ``figop mission``, ``show``, ``generate`` and
``study`` and for :mod:`figop_opt.world.study`.

The names are the paper's (its Section V-A: FIG-OP, FIG-LF, Greedy, OP) and the
package's additions (EXP, FIG-OP+commit, Exact).  The solver registry's names are
aliases of the planner that plans with that solver (``gls`` is FIG-OP, ``op`` is OP,
``exp`` is EXP, ``exact`` is Exact), and ``nearest`` is the nearest-frontier planner,
which is the paper's Greedy.  A name is matched without regard to case.

This module imports nothing heavy, so that the command line's ``--help`` stays quick.
"""

from __future__ import annotations

from typing import Literal

__all__ = [
    "ALIASES",
    "DEFAULT_PLANNER",
    "DEFAULT_PLANNERS",
    "PLANNERS",
    "Fidelity",
    "planner_name",
]

#: The action costs of an instance: ``multi`` (local metric map, then the topological
#: map: the paper's multi-fidelity graph) or ``low`` (the topological map only).
Fidelity = Literal["multi", "low"]

#: Each planner: (the solver it plans with, or ``nearest`` for the nearest-frontier
#: planner; its fidelity; its commitment margin, 0 for none).
PLANNERS: dict[str, tuple[str, Fidelity, float]] = {
    "FIG-OP": ("gls", "multi", 0.0),
    "OP": ("op", "multi", 0.0),
    "Greedy": ("nearest", "multi", 0.0),
    "FIG-LF": ("gls", "low", 0.0),
    "EXP": ("exp", "multi", 0.0),
    "FIG-OP+commit": ("gls", "multi", 0.1),
    "Exact": ("exact", "multi", 0.0),
}
#: The planner of a single mission: the paper's.
DEFAULT_PLANNER = "FIG-OP"
#: The planners of a study: the paper's four and EXP.
DEFAULT_PLANNERS = ("FIG-OP", "OP", "Greedy", "FIG-LF", "EXP")
#: Other names, lower case: the solver registry's and the former command-line names.
ALIASES = {
    "gls": "FIG-OP",
    "fig": "FIG-OP",
    "op": "OP",
    "nearest": "Greedy",
    "exp": "EXP",
    "exact": "Exact",
}
_BY_LOWER = {**{name.lower(): name for name in PLANNERS}, **ALIASES}


def planner_name(text: str) -> str:
    """The planner's name in :data:`PLANNERS` for ``text``: one of its names or
    :data:`ALIASES`, in any case.

    Raises
    ------
    ValueError
        For an unknown name, naming the known ones.
    """
    if not isinstance(text, str) or text.strip().lower() not in _BY_LOWER:
        raise ValueError(
            f"planner must be one of {', '.join(PLANNERS)} (or {', '.join(ALIASES)}), got {text!r}"
        )
    return _BY_LOWER[text.strip().lower()]
