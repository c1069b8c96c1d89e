"""Frontloading functions ``F(a)`` that weigh a node's information gain by its arrival cost.

Three families are supported, all non-increasing in the accumulated action cost ``a``:

- :class:`Logistic` ``F(a) = 1 + k1 * S((a - k2) / k3)`` with ``S(x) = 1 / (1 + e^x)``,
  the FIG-OP objective of Peltzer, Bouman et al. (IROS 2022, Eq. 2);
- :class:`Exponential` ``E(a) = gamma ** (a / k)``, the exponentially discounted
  objective (the paper's EXP baseline);
- :class:`Constant` ``F(a) = 1``, the classic orienteering problem.

Each is a small immutable, vectorised callable.  Besides its value it tells what the
exact models need: derivatives, its value range on an interval, its inflection point and
the sub-intervals on which it is concave or convex.  Values never overflow: the logistic
uses :func:`scipy.special.expit` and the exponential clips its exponent.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import expit

from figop_opt._values import finite, short_repr

__all__ = [
    "PAPER_EXP",
    "PAPER_FIG",
    "Constant",
    "Exponential",
    "Frontload",
    "Logistic",
    "frontload_from_dict",
]

# exp(709) is the largest power of e a float64 holds; clipping there avoids overflow.
_MAX_EXP = 709.0

FloatArray = NDArray[np.float64]


def _check_real(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{field} must be a real number, got {value!r} ({type(value).__name__})")
    if not finite(value):  # an int past a float's range too
        raise ValueError(f"{field} must be finite, got {short_repr(value)}")
    return float(value)


class Frontload(ABC):
    """Base class of the frontloading functions.

    Subclasses are frozen dataclasses; they are callable on a scalar or an array of
    accumulated action costs (same unit as the budget) and return ``F`` of the same shape.
    """

    kind: ClassVar[str]

    @overload
    def __call__(self, a: float) -> float: ...

    @overload
    def __call__(self, a: NDArray[Any]) -> FloatArray: ...

    def __call__(self, a: ArrayLike) -> float | FloatArray:
        arr = np.asarray(a, dtype=np.float64)
        out = self._value(arr)
        if arr.ndim == 0:
            return float(out)
        return out

    @abstractmethod
    def _value(self, a: FloatArray) -> FloatArray: ...

    @abstractmethod
    def derivative(self, a: ArrayLike) -> FloatArray:
        """First derivative ``F'(a)``, elementwise."""

    @abstractmethod
    def second_derivative(self, a: ArrayLike) -> FloatArray:
        """Second derivative ``F''(a)``, elementwise."""

    @property
    @abstractmethod
    def inflection(self) -> float | None:
        """The cost at which ``F`` changes from concave to convex, or None if it never does."""

    @property
    def is_nonincreasing(self) -> bool:
        """Whether ``F`` never increases with the cost (true for every supported family)."""
        return True

    @property
    def is_constant(self) -> bool:
        """Whether ``F`` is the same for every cost."""
        return False

    def value_range(self, lo: float, hi: float) -> tuple[float, float]:
        """Smallest and largest value of ``F`` on ``[lo, hi]``.

        Parameters
        ----------
        lo, hi
            Interval of accumulated cost, ``lo <= hi``.

        Returns
        -------
        tuple of float
            ``(min F, max F)``; since ``F`` is non-increasing this is ``(F(hi), F(lo))``.
        """
        lo = _check_real("lo", lo)
        hi = _check_real("hi", hi)
        if hi < lo:
            raise ValueError(f"value_range needs lo <= hi, got lo={lo!r}, hi={hi!r}")
        return float(self(hi)), float(self(lo))

    def curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]:
        """Split ``[lo, hi]`` into pieces on which ``F`` is concave, convex or linear.

        Returns
        -------
        list of (start, stop, shape)
            ``shape`` is ``"concave"``, ``"convex"`` or ``"linear"``; the pieces cover
            ``[lo, hi]`` in order.
        """
        lo = _check_real("lo", lo)
        hi = _check_real("hi", hi)
        if hi < lo:
            raise ValueError(f"curvature_intervals needs lo <= hi, got lo={lo!r}, hi={hi!r}")
        return self._curvature_intervals(lo, hi)

    @abstractmethod
    def _curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]: ...

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description, read back by :func:`frontload_from_dict`."""


@dataclass(frozen=True)
class Logistic(Frontload):
    """FIG-OP's logistic frontloading ``F(a) = 1 + k1 / (1 + exp((a - k2) / k3))``.

    Parameters
    ----------
    k1
        Amplitude, ``>= 0``: ``F`` falls from about ``1 + k1`` to 1.
    k2
        Inflection point, in cost units (any finite value; the paper uses 50).
    k3
        Steepness, ``> 0``, in cost units (the paper uses 10).
    """

    k1: float = 1.0
    k2: float = 50.0
    k3: float = 10.0
    kind: ClassVar[str] = "logistic"

    def __post_init__(self) -> None:
        k1 = _check_real("Logistic.k1", self.k1)
        k2 = _check_real("Logistic.k2", self.k2)
        k3 = _check_real("Logistic.k3", self.k3)
        if k1 < 0:
            raise ValueError(f"Logistic.k1 must be >= 0, got {self.k1!r}")
        if k3 <= 0:
            raise ValueError(f"Logistic.k3 must be > 0, got {self.k3!r}")
        object.__setattr__(self, "k1", k1)
        object.__setattr__(self, "k2", k2)
        object.__setattr__(self, "k3", k3)

    def _s(self, a: FloatArray) -> FloatArray:
        # S(x) = 1 / (1 + e^x) = expit(-x), stable for every x; an argument that
        # overflows to +-inf still gives the right limit, so the warning is noise.
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(expit(-(a - self.k2) / self.k3), dtype=np.float64)

    def _value(self, a: FloatArray) -> FloatArray:
        return 1.0 + self.k1 * self._s(a)

    def derivative(self, a: ArrayLike) -> FloatArray:
        s = self._s(np.asarray(a, dtype=np.float64))
        return -self.k1 / self.k3 * s * (1.0 - s)

    def second_derivative(self, a: ArrayLike) -> FloatArray:
        s = self._s(np.asarray(a, dtype=np.float64))
        return self.k1 / self.k3**2 * s * (1.0 - s) * (1.0 - 2.0 * s)

    @property
    def inflection(self) -> float | None:
        return None if self.k1 == 0 else self.k2

    @property
    def is_constant(self) -> bool:
        return self.k1 == 0

    def _curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]:
        if self.k1 == 0:
            return [(lo, hi, "linear")]
        # S is concave where its argument is negative, so F is concave for a < k2.
        if hi <= self.k2:
            return [(lo, hi, "concave")]
        if lo >= self.k2:
            return [(lo, hi, "convex")]
        return [(lo, self.k2, "concave"), (self.k2, hi, "convex")]

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "k1": self.k1, "k2": self.k2, "k3": self.k3}


@dataclass(frozen=True)
class Exponential(Frontload):
    """Exponential discounting ``E(a) = gamma ** (a / k)`` (the paper's EXP baseline).

    Parameters
    ----------
    gamma
        Discount per ``k`` units of cost, in ``(0, 1]`` (the paper uses 0.7).
    k
        Cost scale, ``> 0`` (the paper uses 50).
    """

    gamma: float = 0.7
    k: float = 50.0
    kind: ClassVar[str] = "exponential"

    def __post_init__(self) -> None:
        gamma = _check_real("Exponential.gamma", self.gamma)
        k = _check_real("Exponential.k", self.k)
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"Exponential.gamma must be in (0, 1], got {self.gamma!r}")
        if k <= 0:
            raise ValueError(f"Exponential.k must be > 0, got {self.k!r}")
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "k", k)

    @property
    def rate(self) -> float:
        """``ln(gamma) / k``: ``E(a) = exp(rate * a)``, ``rate <= 0``."""
        return math.log(self.gamma) / self.k

    def _value(self, a: FloatArray) -> FloatArray:
        return np.exp(np.minimum(self.rate * a, _MAX_EXP))

    def derivative(self, a: ArrayLike) -> FloatArray:
        arr = np.asarray(a, dtype=np.float64)
        return self.rate * self._value(arr)

    def second_derivative(self, a: ArrayLike) -> FloatArray:
        arr = np.asarray(a, dtype=np.float64)
        return self.rate**2 * self._value(arr)

    @property
    def inflection(self) -> float | None:
        return None

    @property
    def is_constant(self) -> bool:
        return self.gamma == 1.0

    def _curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]:
        return [(lo, hi, "linear" if self.gamma == 1.0 else "convex")]

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "gamma": self.gamma, "k": self.k}


@dataclass(frozen=True)
class Constant(Frontload):
    """``F(a) = 1``: the classic orienteering problem."""

    kind: ClassVar[str] = "constant"

    def _value(self, a: FloatArray) -> FloatArray:
        return np.ones_like(a, dtype=np.float64)

    def derivative(self, a: ArrayLike) -> FloatArray:
        return np.zeros_like(np.asarray(a, dtype=np.float64))

    def second_derivative(self, a: ArrayLike) -> FloatArray:
        return np.zeros_like(np.asarray(a, dtype=np.float64))

    @property
    def inflection(self) -> float | None:
        return None

    @property
    def is_constant(self) -> bool:
        return True

    def _curvature_intervals(self, lo: float, hi: float) -> list[tuple[float, float, str]]:
        return [(lo, hi, "linear")]

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind}


_FAMILIES: dict[str, type[Frontload]] = {
    Logistic.kind: Logistic,
    Exponential.kind: Exponential,
    Constant.kind: Constant,
}


#: The paper's frontloading function (its Fig. 4a): ``Logistic(k1=1, k2=50, k3=10)``.
PAPER_FIG = Logistic(1.0, 50.0, 10.0)
#: The paper's exponential discount for the EXP baseline: ``0.7 ** (a / 50)``.
PAPER_EXP = Exponential(gamma=0.7, k=50.0)


def frontload_from_dict(data: object) -> Frontload:
    """Build a frontloading function from the dictionary written by ``to_dict``.

    Raises
    ------
    TypeError
        If ``data`` is not a mapping.
    ValueError
        If the type is unknown or a parameter is missing, unexpected or out of range.
    """
    if not isinstance(data, dict):
        raise TypeError(f"frontload must be an object, got {data!r}")
    params = dict(data)
    kind = params.pop("type", None)
    if kind not in _FAMILIES:
        raise ValueError(f"frontload.type must be one of {sorted(_FAMILIES)}, got {kind!r}")
    cls = _FAMILIES[kind]
    allowed = {"logistic": {"k1", "k2", "k3"}, "exponential": {"gamma", "k"}, "constant": set()}[
        kind
    ]
    unknown = set(params) - allowed
    if unknown:
        raise ValueError(f"frontload of type {kind!r} takes no parameter {sorted(unknown)[0]!r}")
    missing = allowed - set(params)
    if missing:
        raise ValueError(f"frontload of type {kind!r} needs parameter {sorted(missing)[0]!r}")
    return cls(**params)
