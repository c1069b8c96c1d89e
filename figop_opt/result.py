"""One result type for every solver, exact or heuristic.

Why the solver stopped (:class:`Termination`) is kept apart from what it has
(:class:`SolutionStatus`), after Pyomo's ``TerminationCondition`` / ``SolutionStatus``.
``Result.objective`` is always the evaluator's value of ``Result.path``; ``bound`` is a
valid upper bound on the optimum or None.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Any

from figop_opt import __version__
from figop_opt._checks import finite, short_repr
from figop_opt.evaluate import evaluate
from figop_opt.instance import Instance
from figop_opt.io.reading import loads_json
from figop_opt.stats import Stats

__all__ = [
    "GAP_TINY",
    "TOLERANCE",
    "NUMBER",
    "Result",
    "SolutionStatus",
    "Termination",
    "certified_gap",
    "solver_version",
]

logger = logging.getLogger(__name__)

#: Denominator floor of the relative gap, so that a zero bound gives a zero gap.
GAP_TINY = 1e-12
#: How far a solver's bound may fall below the objective of its own path, relative to
#: the objective, before the bound is treated as wrong rather than as solver round-off.
BOUND_SLACK = 1e-6
#: The certified relative gap at which an exact solver reports OPTIMAL, unless its
#: parameters say otherwise.
TOLERANCE = 1e-4


def solver_version(*engines: str) -> str:
    """The one format of ``Result.solver_version``: ``"figop-opt X"`` and the version of
    each third-party engine the solver ran, ``"; "``-separated (``"figop-opt 0.1.0;
    HiGHS 1.7.2; Pyomo 6.7.3"``)."""
    return "; ".join((f"figop-opt {__version__}", *engines))


class Termination(StrEnum):
    """Why a solver stopped."""

    OPTIMAL = "optimal"
    """It proved its path optimal within its tolerance."""
    INFEASIBLE = "infeasible"
    """It proved that no feasible path exists."""
    TIME_LIMIT = "time_limit"
    ITERATION_LIMIT = "iteration_limit"
    CONVERGED = "converged"
    """A heuristic met its own stopping criterion (no proof of optimality)."""
    INTERRUPTED = "interrupted"
    ERROR = "error"


class SolutionStatus(StrEnum):
    """What a solver has."""

    NONE = "none"
    FEASIBLE = "feasible"
    OPTIMAL = "optimal"


def certified_gap(objective: float | None, bound: float | None) -> float | None:
    """``(bound - objective) / |bound|``, never negative (0 for a zero bound), or None
    without a finite objective and bound: the one gap formula of the package.

    Relative at every scale: rewards of 1e-20 are proved to the same 1e-4 as rewards of
    1 (an absolute floor in the denominator would call a zero objective under a bound
    of 1e-18 optimal)."""
    if objective is None or bound is None or not math.isfinite(objective):
        return None
    if not math.isfinite(bound):
        return None
    return max(0.0, (bound - objective) / (abs(bound) if bound != 0 else 1.0))


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float, at any depth, replaced by None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _read_number(data: Mapping[str, Any], key: str, *, optional: bool = True) -> float | None:
    """Field ``key`` of a result's dictionary: a finite number (or None if optional)."""
    v = data[key]
    if v is None and optional:
        return None
    if type(v) not in (int, float) or not finite(v):
        raise ValueError(f"field {key!r} must be a finite number, got {short_repr(v)}")
    return float(v)


def _read_path(raw: Any) -> tuple[int, ...] | None:
    """A result's ``path`` field: None or a list of node indices."""
    if raw is None:
        return None
    if not isinstance(raw, (list, tuple)):
        raise ValueError(f"field 'path' must be a list of node indices, got {raw!r}")
    for i, v in enumerate(raw):
        if type(v) is not int or v < 0:
            raise ValueError(f"field 'path[{i}]' must be a node index, got {v!r}")
    return tuple(raw)


def _read_statuses(data: Mapping[str, Any]) -> tuple[Termination, SolutionStatus]:
    """A result's ``status`` and ``solution`` fields, known values."""
    try:
        status = Termination(data["status"])
    except ValueError:
        raise ValueError(f"field 'status' is not a known status: {data['status']!r}") from None
    try:
        solution = SolutionStatus(data["solution"])
    except ValueError:
        raise ValueError(
            f"field 'solution' is not a known solution status: {data['solution']!r}"
        ) from None
    return status, solution


def _check_agreement(
    status: Termination,
    solution: SolutionStatus,
    path: tuple[int, ...] | None,
    objective: float | None,
    bound: float | None,
) -> None:
    """Refuse a result file whose fields contradict each other (:meth:`Result.from_dict`):
    a proof without a bound, a status and solution that disagree about a proof, an
    infeasible result with a path, a bound below the objective."""
    if solution is SolutionStatus.OPTIMAL and bound is None:
        raise ValueError("field 'bound' is missing although 'solution' is 'optimal'")
    if (status is Termination.OPTIMAL) != (solution is SolutionStatus.OPTIMAL):
        raise ValueError(
            f"fields 'status' ({status.value}) and 'solution' ({solution.value}) "
            "disagree: a proved optimum is both"
        )
    if status is Termination.INFEASIBLE and path is not None:
        raise ValueError("field 'path' is given although 'status' is 'infeasible'")
    if (
        bound is not None
        and objective is not None
        and objective - bound > BOUND_SLACK * abs(objective)
    ):
        raise ValueError(
            f"field 'bound' ({bound!r}) is below field 'objective' ({objective!r}): "
            "no valid bound is"
        )


#: How the human-readable output (a summary, the command line's text and tables) writes
#: objectives, bounds, costs and arrival times: 6 significant digits.  JSON and CSV
#: carry every digit.
NUMBER = ".6g"


@dataclass(frozen=True, eq=False)
class Result:
    """The outcome of one ``solve()`` call.

    Attributes
    ----------
    path
        The best path found, or None when the solver has none.
    objective
        The evaluator's objective of ``path`` under the instance's true ``F``; None
        without a path.
    bound
        A valid upper bound on the optimum, or None when the solver proves none.
    status
        Why the solver stopped.
    solution
        What it has: no solution, a feasible one, or a proven optimum.
    runtime
        Wall-clock seconds of the whole call (model building included).
    solver
        The solver's name, e.g. ``"dp"``.
    solver_version
        Version of the package or backend that produced the result.
    stats
        Solver-specific, JSON-serialisable figures (labels expanded, nodes, scale, ...).
    provenance
        Where the result comes from (:func:`figop_opt.provenance.provenance`): the
        instance's digest, the solver and its arguments, the machine and the package
        versions.  Filled by every solve through the registry
        (:func:`figop_opt.orchestration.solvers.get_solver`), the command line and certification;
        empty from a solver module called directly.
    """

    path: tuple[int, ...] | None
    objective: float | None
    bound: float | None
    status: Termination
    solution: SolutionStatus
    runtime: float
    solver: str
    solver_version: str = ""
    stats: Mapping[str, Any] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Accept the enums' string values too (as read from JSON).
        object.__setattr__(self, "status", Termination(self.status))
        object.__setattr__(self, "solution", SolutionStatus(self.solution))
        if self.path is not None:
            object.__setattr__(self, "path", tuple(int(v) for v in self.path))
        try:
            stats = json.loads(json.dumps(dict(self.stats), allow_nan=True))
        except (TypeError, ValueError) as exc:
            raise TypeError(f"stats must be JSON-serialisable: {exc}") from None
        # A solver's typed statistics stay typed (a copy, so that the caller's lists are
        # not shared); any other mapping becomes a read-only one.
        typed = type(self.stats).from_dict(stats) if isinstance(self.stats, Stats) else None
        object.__setattr__(self, "stats", MappingProxyType(stats) if typed is None else typed)
        try:
            prov = json.loads(json.dumps(dict(self.provenance)))
        except (TypeError, ValueError) as exc:
            raise TypeError(f"provenance must be JSON-serialisable: {exc}") from None
        object.__setattr__(self, "provenance", MappingProxyType(prov))

    @property
    def gap(self) -> float | None:
        """``(bound - objective) / |bound|`` (:func:`certified_gap`), or None without
        both."""
        return certified_gap(self.objective, self.bound)

    @property
    def has_solution(self) -> bool:
        return self.path is not None

    @property
    def is_optimal(self) -> bool:
        return self.solution is SolutionStatus.OPTIMAL

    @classmethod
    def build(
        cls,
        instance: Instance,
        path: Sequence[int] | None,
        *,
        bound: float | None,
        status: Termination,
        runtime: float,
        solver: str,
        solver_version: str = "",
        stats: Mapping[str, Any] | None = None,
        optimal: bool | None = None,
    ) -> Result:
        """Make a result whose objective is the evaluator's value of ``path``.

        Parameters
        ----------
        instance
            The instance the path is for.
        path
            The solver's best path, or None.
        bound
            The solver's upper bound on the optimum, or None.
        status
            Why the solver stopped.
        runtime, solver, solver_version, stats
            As the attributes.
        optimal
            Whether the path is proven optimal; defaults to ``status is OPTIMAL``.

        Raises
        ------
        ValueError
            If the path is infeasible, or the bound is below the path's objective by more
            than round-off: both are solver bugs, never silently passed on.
        """
        objective: float | None = None
        if path is not None:
            ev = evaluate(instance, path)
            if not ev.feasible:
                raise ValueError(
                    f"solver {solver!r} returned an infeasible path {list(ev.path)}: "
                    + "; ".join(ev.reasons)
                )
            objective = ev.objective
            path = ev.path
        if bound is not None:
            bound = float(bound)
            if math.isnan(bound):
                raise ValueError(f"solver {solver!r} returned a NaN bound")
            if objective is not None and bound < objective:
                if objective - bound > BOUND_SLACK * abs(objective):
                    raise ValueError(
                        f"solver {solver!r} returned bound {bound!r} below the objective "
                        f"{objective!r} of its own path"
                    )
                logger.debug("%s: bound %r raised to objective %r", solver, bound, objective)
                bound = objective
        if optimal is None:
            optimal = status is Termination.OPTIMAL
        if path is None:
            solution = SolutionStatus.NONE
        elif optimal:
            solution = SolutionStatus.OPTIMAL
        else:
            solution = SolutionStatus.FEASIBLE
        return cls(
            path=None if path is None else tuple(path),
            objective=objective,
            bound=bound,
            status=status,
            solution=solution,
            runtime=float(runtime),
            solver=solver,
            solver_version=solver_version,
            stats=stats if isinstance(stats, Stats) else dict(stats or {}),
        )

    # --- JSON ---------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (``format: figop-result``, version 1)."""
        return {
            "format": "figop-result",
            "version": 1,
            "solver": self.solver,
            "solver_version": self.solver_version,
            "status": self.status.value,
            "solution": self.solution.value,
            "path": None if self.path is None else list(self.path),
            "objective": self.objective,
            "bound": self.bound,
            "gap": self.gap,
            "runtime": self.runtime,
            "stats": dict(self.stats),
            "provenance": dict(self.provenance),
        }

    def to_json(self, indent: int | None = 2) -> str:
        """Standard JSON: a non-finite number in ``stats`` (a solver's infinite bound of
        a round, say) is written as null, never as ``Infinity`` or ``NaN``."""
        return json.dumps(_finite(self.to_dict()), indent=indent, allow_nan=False)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Result:
        """Read a result written by :meth:`to_dict`, its fields checked one by one.

        Raises
        ------
        ValueError
            If the dictionary is not a figop result, or a field is missing or malformed
            (the message names the field): a path of non-negative integers, finite
            numbers, a non-negative runtime, a known status, and a bound with every
            proved optimum.
        """
        if not isinstance(data, Mapping) or data.get("format") != "figop-result":
            raise ValueError("not a figop result: field 'format' must be 'figop-result'")
        if data.get("version") != 1 or isinstance(data.get("version"), bool):
            raise ValueError(f"field 'version' must be 1, got {data.get('version')!r}")
        for key in ("path", "objective", "bound", "status", "solution", "runtime", "solver"):
            if key not in data:
                raise ValueError(f"figop result lacks field {key!r}")

        path = _read_path(data["path"])
        objective, bound = _read_number(data, "objective"), _read_number(data, "bound")
        runtime = _read_number(data, "runtime", optional=False)
        assert runtime is not None
        if runtime < 0:
            raise ValueError(f"field 'runtime' must be >= 0, got {runtime!r}")
        status, solution = _read_statuses(data)
        if (path is None) != (solution is SolutionStatus.NONE) or (path is None) != (
            objective is None
        ):
            raise ValueError(
                "fields 'path', 'objective' and 'solution' disagree: a path, an objective "
                "and a solution status other than 'none' go together"
            )
        _check_agreement(status, solution, path, objective, bound)
        if not isinstance(data["solver"], str):
            raise ValueError(f"field 'solver' must be a string, got {data['solver']!r}")
        stats = data.get("stats", {})
        if not isinstance(stats, Mapping):
            raise ValueError(f"field 'stats' must be an object, got {type(stats).__name__}")
        provenance = data.get("provenance", {})
        if not isinstance(provenance, Mapping):
            raise ValueError(
                f"field 'provenance' must be an object, got {type(provenance).__name__}"
            )
        return cls(
            path=path,
            objective=objective,
            bound=bound,
            status=status,
            solution=solution,
            runtime=runtime,
            solver=data["solver"],
            solver_version=str(data.get("solver_version", "")),
            stats=dict(stats),
            provenance=dict(provenance),
        )

    @classmethod
    def from_json(cls, text: str) -> Result:
        return cls.from_dict(loads_json(text, "figop result"))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Result):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def summary(self) -> str:
        """A few human-readable lines: objective, bound, gap, status, runtime, path; and
        the compile time (``stats["compile_time"]``, part of the runtime) when there
        was one."""

        def fmt(x: float | None) -> str:
            return "-" if x is None else format(x, NUMBER)

        gap = self.gap
        lines = [
            f"solver     {self.solver} {self.solver_version}".rstrip(),
            f"status     {self.status.value} ({self.solution.value})",
            f"objective  {fmt(self.objective)}",
            f"bound      {fmt(self.bound)}",
            f"gap        {'-' if gap is None else f'{100 * gap:.4f} %'}",
            f"runtime    {self.runtime:.3f} s",
        ]
        compile_time = self.stats.get("compile_time")
        if isinstance(compile_time, (int, float)) and compile_time > 0:
            lines.append(f"compile    {compile_time:.3f} s (numba kernels, of the runtime)")
        lines.append(f"path       {'-' if self.path is None else ','.join(map(str, self.path))}")
        return "\n".join(lines)
