"""What a solver reports about its run besides the answer: ``Result.stats``.

Each solver family has a frozen dataclass of its own, subclass of :class:`Stats`, whose
fields are documented where it is defined: :class:`figop_opt.heuristics.gls.GLSStats`,
:class:`figop_opt.heuristics.greedy.GreedyStats`, :class:`figop_opt.models.dp.DPStats`,
:class:`figop_opt.models.dssr.DSSRStats`, :class:`figop_opt.models.milp.MILPStats`,
:class:`figop_opt.models.cpsat.CPSATStats`, :class:`figop_opt.models.routing.RoutingStats`
and :class:`figop_opt.models.portfolio.PortfolioStats`.

A :class:`Stats` is also a read-only mapping of the fields a run measured (those not
None), so ``result.stats["iterations"]`` and ``result.stats.get("compile_time")`` work
whatever the solver; :meth:`Stats.to_dict` is what ``Result.to_json`` writes.  A result
read back from JSON has its statistics as a plain mapping.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any, Self

__all__ = ["ExactStats", "Stats"]


@dataclass(frozen=True, eq=False)
class Stats(Mapping[str, Any]):
    """Base of the solvers' statistics: a frozen dataclass read as a mapping of the fields
    that are not None."""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Statistics from a mapping of field names.

        Raises
        ------
        ValueError
            For a key that is not a field, naming it: every statistic a solver reports
            is a documented field.
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} field(s): {', '.join(unknown)}")
        return cls(**dict(data))

    def to_dict(self) -> dict[str, Any]:
        """The fields that are not None, as a plain dict (nested values as they are)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return {k: v for k, v in values.items() if v is not None}

    def __getitem__(self, key: str) -> Any:
        value = getattr(self, key, None) if key in self._names() else None
        if value is None:
            raise KeyError(key)
        return value

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return self.to_dict() == dict(other.items())
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def _names(cls) -> frozenset[str]:
        return frozenset(f.name for f in fields(cls))


@dataclass(frozen=True, eq=False)
class ExactStats(Stats):
    """What every exact solver reports.

    Attributes
    ----------
    compile_time
        Seconds spent making FIG-GLS's compiled kernels ready
        (:func:`figop_opt.heuristics.gls.warm_up`): on the time limit's clock and part
        of ``Result.runtime`` (0 once they are ready in the process).
    build_time
        Seconds spent building models or bound tables (part of ``Result.runtime``).
    rounds
        One record per refinement or DSSR round, as the solver documents it.
    certified_gap
        The gap of the best path and the best bound found, ``(bound - objective) /
        bound`` (None without both).
    """

    compile_time: float | None = None
    build_time: float | None = None
    rounds: list[dict[str, Any]] | None = None
    certified_gap: float | None = None
