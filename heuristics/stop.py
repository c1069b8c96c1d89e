"""The stopping criteria, kept here under their old name: see :mod:`figop_opt.stop`."""

from figop_opt.stop import AnyOf, Deadline, MaxIterations, MaxRuntime, StoppingCriterion

__all__ = ["AnyOf", "Deadline", "MaxIterations", "MaxRuntime", "StoppingCriterion"]
