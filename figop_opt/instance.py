"""The FIG-OP instance: an immutable, validated description of one planning problem."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Literal, TypeGuard

import numpy as np
from numpy.typing import ArrayLike, NDArray

from figop_opt._values import finite, short_repr
from figop_opt.frontload import Frontload, Logistic

__all__ = ["EndMode", "Instance", "shortest_path_matrix"]

EndMode = Literal["free", "fixed", "closed"]
Key = int | str


def _is_int(value: object) -> TypeGuard[int | np.integer[Any]]:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _float_array(name: str, value: object) -> NDArray[np.float64]:
    if isinstance(value, (str, bytes)) or value is None or isinstance(value, Mapping):
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}")
    if isinstance(value, (set, frozenset)):
        raise TypeError(f"{name} must be an array of numbers, got an unordered set")
    if isinstance(value, np.ma.MaskedArray) and np.ma.is_masked(value):
        raise ValueError(f"{name} is a masked array with masked entries: give every value")
    dtype = getattr(value, "dtype", None)
    kind = getattr(dtype, "kind", None)
    if kind in ("c", "U", "S", "V", "M", "m") or (
        kind == "O" and not all(_real_number(v) for v in np.asarray(value).ravel())
    ):
        raise TypeError(f"{name} must be an array of real numbers, got dtype {dtype}")
    try:
        arr = np.array(value, dtype=np.float64, copy=True)
    except ValueError as exc:
        # numpy raises ValueError both for ragged nesting and for non-numeric entries.
        if "inhomogeneous" in str(exc) or "sequence" in str(exc):
            raise ValueError(f"{name} is ragged: its rows have different lengths") from None
        raise ValueError(f"{name} must hold numbers only: {exc}") from None
    except TypeError as exc:
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None
    except OverflowError:  # an int past a float's range
        raise ValueError(f"{name} must hold finite numbers: one is past a float's range") from None
    return arr


def _real_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _first_bad(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def shortest_path_matrix(costs: NDArray[np.float64]) -> NDArray[np.float64]:
    """All-pairs shortest path costs on the complete graph (Floyd-Warshall, vectorised).

    Zero-cost edges are real edges here, which rules out ``scipy.sparse.csgraph`` on the
    dense matrix (it reads zeros as missing edges).
    """
    dist = np.array(costs, dtype=np.float64, copy=True)
    for k in range(dist.shape[0]):
        np.minimum(dist, dist[:, k, None] + dist[None, k, :], out=dist)
    return dist


#: How deep ``meta`` may nest (objects and lists): far more than provenance needs, and
#: well within what a JSON reader takes back.
META_DEPTH = 64


def _check_no_overflow(rewards: NDArray[np.float64], frontload: object) -> None:
    """Refuse rewards whose total, at ``F``'s largest value, overflows a float: every
    objective and bound of the instance is at most that, so it must be finite."""
    top = 1.0 + float(getattr(frontload, "k1", 0.0))  # F <= 1 + k1 (Logistic), else 1
    with np.errstate(over="ignore"):
        plain = float(np.sum(rewards))
        total = plain * top
    if not math.isfinite(total):
        raise ValueError(
            f"rewards: their sum times F's largest value overflows a float (sum {plain:.3g}, "
            f"F up to {top:.3g}); scale the rewards down"
        )


@dataclass(frozen=True, eq=False)
class Instance:
    """One FIG-OP instance on a complete directed graph.

    A path starts at ``root`` and visits distinct nodes with total action cost at most
    ``budget``; visiting node ``i`` at accumulated cost ``a`` earns
    ``rewards[i] * frontload(a)``.  Build variants with :meth:`replace`.

    Parameters
    ----------
    costs
        ``n x n`` action costs (same unit as ``budget``): non-negative, finite, zero
        diagonal.  May be asymmetric and need not satisfy the triangle inequality.
    rewards
        Information gain per node, length ``n``, non-negative and finite.  The root's
        reward is never collected.
    budget
        The action cost budget ``a_max``, positive and finite.
    root
        Index of the start node (the robot).
    end
        ``None`` for a free end (FIG-OP's case), a node index for a fixed end (the
        classic OP sets), or ``root`` itself for a closed tour (OPLib).
    frontload
        The frontloading function ``F``; :class:`~figop_opt.frontload.Logistic` with the
        paper's parameters ``(1, 50, 10)`` by default.
    coords
        Optional ``n x 2`` node coordinates, for pictures only.
    keys
        Optional stable id per node (int or str, unique), for carrying a path from one
        planning episode to the next.
    meta
        Optional JSON-serialisable provenance (generator, map, seed, version, ...).
    """

    costs: NDArray[np.float64]
    rewards: NDArray[np.float64]
    budget: float
    root: int = 0
    end: int | None = None
    frontload: Frontload = field(default_factory=Logistic)
    coords: NDArray[np.float64] | None = None
    keys: tuple[Key, ...] | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        costs = self._check_costs(self.costs)
        n = costs.shape[0]
        rewards = self._check_rewards(self.rewards, n)
        budget = self._check_budget(self.budget)
        root = self._check_index("root", self.root, n)
        end = None if self.end is None else self._check_index("end", self.end, n)
        if not isinstance(self.frontload, Frontload):
            raise TypeError(
                "frontload must be a Logistic, Exponential or Constant, "
                f"got {self.frontload!r} ({type(self.frontload).__name__})"
            )
        _check_no_overflow(rewards, self.frontload)
        coords = None if self.coords is None else self._check_coords(self.coords, n)
        keys = None if self.keys is None else self._check_keys(self.keys, n)
        meta = self._check_meta(self.meta)
        for name, value in (
            ("costs", costs),
            ("rewards", rewards),
            ("budget", budget),
            ("root", root),
            ("end", end),
            ("coords", coords),
            ("keys", keys),
            ("meta", meta),
        ):
            object.__setattr__(self, name, value)

    # --- validation -------------------------------------------------------------------

    @staticmethod
    def _check_costs(value: object) -> NDArray[np.float64]:
        costs = _float_array("costs", value)
        if costs.ndim != 2 or costs.shape[0] != costs.shape[1]:
            raise ValueError(f"costs must be a square n x n matrix, got shape {costs.shape}")
        if costs.shape[0] == 0:
            raise ValueError("costs must have at least one node, got shape (0, 0)")
        bad = ~np.isfinite(costs)
        if bad.any():
            i, j = _first_bad(bad)
            raise ValueError(f"costs[{i}][{j}] must be finite, got {float(costs[i, j])!r}")
        if (costs < 0).any():
            i, j = _first_bad(costs < 0)
            raise ValueError(f"costs[{i}][{j}] must be >= 0, got {float(costs[i, j])!r}")
        diag = np.diag(costs)
        if (diag != 0).any():
            i = int(np.flatnonzero(diag != 0)[0])
            raise ValueError(f"costs[{i}][{i}] (diagonal) must be 0, got {float(diag[i])!r}")
        costs.setflags(write=False)
        return costs

    @staticmethod
    def _check_rewards(value: object, n: int) -> NDArray[np.float64]:
        rewards = _float_array("rewards", value)
        if rewards.ndim != 1 or rewards.shape[0] != n:
            raise ValueError(
                f"rewards must have length n={n} (one per node), got shape {rewards.shape}"
            )
        bad = ~np.isfinite(rewards)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"rewards[{i}] must be finite, got {float(rewards[i])!r}")
        if (rewards < 0).any():
            i = int(np.flatnonzero(rewards < 0)[0])
            raise ValueError(f"rewards[{i}] must be >= 0, got {float(rewards[i])!r}")
        rewards.setflags(write=False)
        return rewards

    @staticmethod
    def _check_budget(value: object) -> float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)
        ):
            raise TypeError(f"budget must be a real number, got {short_repr(value)}")
        if not finite(value) or value <= 0:  # an int past a float's range too
            raise ValueError(f"budget must be positive and finite, got {short_repr(value)}")
        return float(value)

    @staticmethod
    def _check_index(name: str, value: object, n: int) -> int:
        if not _is_int(value):
            raise TypeError(f"{name} must be an int node index, got {short_repr(value)}")
        index = int(value)
        if not 0 <= index < n:
            got = short_repr(index)
            raise IndexError(f"{name} must be a node index in [0, {n - 1}], got {got}")
        return index

    @staticmethod
    def _check_coords(value: object, n: int) -> NDArray[np.float64]:
        coords = _float_array("coords", value)
        if coords.shape != (n, 2):
            raise ValueError(f"coords must have shape ({n}, 2), got {coords.shape}")
        bad = ~np.isfinite(coords)
        if bad.any():
            i, j = _first_bad(bad)
            raise ValueError(f"coords[{i}][{j}] must be finite, got {float(coords[i, j])!r}")
        coords.setflags(write=False)
        return coords

    @staticmethod
    def _check_keys(value: object, n: int) -> tuple[Key, ...]:
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            raise TypeError(f"keys must be a sequence of int or str, got {type(value).__name__}")
        keys: list[Key] = []
        for i, key in enumerate(value):
            if _is_int(key):
                keys.append(int(key))
            elif isinstance(key, str):
                keys.append(key)
            else:
                raise TypeError(f"keys[{i}] must be an int or str, got {key!r}")
        if len(keys) != n:
            raise ValueError(f"keys must have length n={n} (one per node), got {len(keys)}")
        seen: dict[Hashable, int] = {}
        for i, key in enumerate(keys):
            if key in seen:
                raise ValueError(f"keys[{i}] duplicates keys[{seen[key]}]: {key!r}")
            seen[key] = i
        return tuple(keys)

    @staticmethod
    def _check_meta(value: object) -> Mapping[str, Any]:
        if value is None:
            return MappingProxyType({})
        if not isinstance(value, Mapping):
            raise TypeError(f"meta must be a mapping, got {type(value).__name__}")
        for key in value:
            if not isinstance(key, str):
                raise TypeError(f"meta keys must be str, got {key!r}")
        # Iteratively, before the round trip below would recurse: a file written with a
        # deeper meta could not be read back.
        stack: list[tuple[object, int]] = [(value, 1)]
        while stack:
            item, depth = stack.pop()
            if isinstance(item, (Mapping, list, tuple)):
                if depth > META_DEPTH:
                    raise ValueError(
                        f"meta is nested deeper than {META_DEPTH} levels (or refers to itself)"
                    )
                children = item.values() if isinstance(item, Mapping) else item
                stack.extend((c, depth + 1) for c in children)
        try:
            # A JSON round trip both checks serialisability and detaches a private copy.
            copy = json.loads(json.dumps(dict(value), allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise TypeError(f"meta must be JSON-serialisable: {exc}") from None
        return MappingProxyType(copy)

    # --- derived views ----------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of nodes, the root included."""
        return int(self.costs.shape[0])

    @property
    def end_mode(self) -> EndMode:
        """``"free"``, ``"fixed"`` (ends at ``end``) or ``"closed"`` (returns to the root)."""
        if self.end is None:
            return "free"
        return "closed" if self.end == self.root else "fixed"

    @cached_property
    def shortest_paths(self) -> NDArray[np.float64]:
        """All-pairs shortest path costs (read-only), a lower bound on any arrival cost."""
        dist = shortest_path_matrix(self.costs)
        dist.setflags(write=False)
        return dist

    def index_of_key(self, key: Key) -> int:
        """The node index of a stable key.

        Raises
        ------
        ValueError
            If the instance has no keys.
        KeyError
            If the key is not one of them.
        """
        if self.keys is None:
            raise ValueError("this instance has no keys")
        lookup = self.__dict__.get("_key_index")
        if lookup is None:
            lookup = {k: i for i, k in enumerate(self.keys)}
            self.__dict__["_key_index"] = lookup
        return int(lookup[key])

    def replace(self, **changes: Any) -> Instance:
        """A validated copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # --- equality ---------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Instance):
            return NotImplemented
        return (
            np.array_equal(self.costs, other.costs)
            and np.array_equal(self.rewards, other.rewards)
            and self.budget == other.budget
            and self.root == other.root
            and self.end == other.end
            and self.frontload == other.frontload
            and _optional_equal(self.coords, other.coords)
            and self.keys == other.keys
            and dict(self.meta) == dict(other.meta)
        )

    def __hash__(self) -> int:
        return hash((self.n, self.budget, self.root, self.end, self.rewards.tobytes()))

    def __repr__(self) -> str:
        return (
            f"Instance(n={self.n}, budget={self.budget!r}, root={self.root}, end={self.end}, "
            f"frontload={self.frontload!r})"
        )


def _optional_equal(a: ArrayLike | None, b: ArrayLike | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))
