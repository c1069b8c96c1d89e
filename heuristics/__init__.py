"""Heuristic solvers for FIG-OP, imported as ``figop_opt.heuristics``."""

__all__: list[str] = []
