"""Progress lines of a solve at INFO: incumbent, bound, gap, elapsed.

Every solver reports through one :class:`Progress` per solve, so that ``figop solve -v``
(or ``logging.getLogger("figop_opt").setLevel(logging.INFO)``) shows the same line
from each::

    INFO figop_opt.models.milp: milp  3.2 s  objective 118.0  bound 149.9  gap 21.27 %
    INFO figop_opt.orchestration.solvers: milp  10.0 s  objective 118.0  bound 149.9  gap 21.27 %

A line is written when the incumbent or the bound changes, at most once every
``every`` seconds (1 by default; the first at once), so a long search writes a line a
second at most.  Nothing is formatted when INFO is off.  The solver registry
(:mod:`figop_opt.orchestration.solvers`) writes each solve's last line, with its status.
"""

from __future__ import annotations

import logging
import math
import time

from figop_opt.result import certified_gap

__all__ = ["Progress", "line"]


def line(
    solver: str, seconds: float, objective: float | None, bound: float | None, note: str = ""
) -> str:
    """The progress line: solver, elapsed seconds, objective, bound, certified gap and
    an optional note in parentheses."""
    gap = certified_gap(objective, bound)
    return (
        f"{solver}  {seconds:.1f} s  objective {'-' if objective is None else f'{objective:.6g}'}"
        f"  bound {'-' if bound is None else f'{bound:.6g}'}"
        f"  gap {'-' if gap is None else f'{100 * gap:.2f} %'}{f'  ({note})' if note else ''}"
    )


class Progress:
    """The progress reporter of one solve.

    Parameters
    ----------
    logger
        The solver module's logger.
    solver
        The solver's name, at the head of each line.
    start
        The :func:`time.perf_counter` instant the solve started (default now).
    every
        Least seconds between two lines (the last line is always written).
    """

    def __init__(
        self, logger: logging.Logger, solver: str, *, start: float | None = None, every: float = 1.0
    ) -> None:
        self.logger = logger
        self.solver = solver
        self.start = time.perf_counter() if start is None else start
        self.every = every
        self._last_line = -math.inf
        self._shown: tuple[float | None, float | None] = (None, None)
        self.objective: float | None = None
        self.bound: float | None = None

    def _take(self, objective: float | None, bound: float | None) -> None:
        if objective is not None and math.isfinite(objective):
            self.objective = objective
        if bound is not None and math.isfinite(bound):
            self.bound = bound

    def update(
        self, objective: float | None = None, bound: float | None = None, *, note: str = ""
    ) -> None:
        """Take the incumbent's objective and the bound (None: unchanged), and write a
        line if either changed and the last line is ``every`` seconds old (the first
        line at once)."""
        self._take(objective, bound)
        if not self.logger.isEnabledFor(logging.INFO):
            return
        now = time.perf_counter()
        if (self.objective, self.bound) == self._shown or now - self._last_line < self.every:
            return
        self._write(now, note)

    def _write(self, now: float, note: str) -> None:
        self._last_line = now
        self._shown = (self.objective, self.bound)
        self.logger.info(
            "%s", line(self.solver, now - self.start, self.objective, self.bound, note)
        )
