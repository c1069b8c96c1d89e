"""TSPLIB ``.tsp`` and VRPLIB ``.vrp`` files as orienteering instances.

The file's sections are parsed by `vrplib <https://github.com/PyVRP/VRPLIB>`_ (the
PyVRP project's reader); this module adds what an orienteering instance needs and a
routing file does not have:

- the **budget**, which the caller gives;
- the **rewards**: a VRPLIB file's ``DEMAND_SECTION`` (``rewards="demand"``, the default
  when the file has one), or one of the three score generations that OPLib uses on
  TSPLIB instances (Fischetti, Salazar-Gonzalez and Toth 1998): ``"gen1"`` every node 1
  (the default for a ``.tsp``), ``"gen2"`` ``1 + (7141 i + 73) mod 100``, ``"gen3"``
  ``1 + floor(99 d(0, i) / max_j d(0, j))``;
- the **tour**: closed, through the depot (``DEPOT_SECTION``, else the first node), as
  OPLib's, with ``F = 1`` (the classic OP).

Distances of coordinate files follow TSPLIB (Reinelt 1991): ``EUC_2D`` rounded to the
nearest integer, ``CEIL_2D``, ``ATT`` and ``GEO`` as in
:func:`figop_opt.io.oplib.tsplib_distances` (vrplib leaves ``EUC_2D`` unrounded);
explicit matrices as vrplib reads them (``FULL_MATRIX`` and ``LOWER_ROW``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from figop_opt.frontload import Constant
from figop_opt.instance import Instance
from figop_opt.io._tsplib_text import Layout, check
from figop_opt.io.errors import FormatError
from figop_opt.io.oplib import tsplib_distances
from figop_opt.io.reading import read_text

__all__ = ["REWARDS", "Rewards", "read_tsplib"]

Rewards = Literal["demand", "gen1", "gen2", "gen3"]
#: The reward rules of :func:`read_tsplib`.
REWARDS: tuple[str, ...] = ("demand", "gen1", "gen2", "gen3")
_COORD_TYPES = ("EUC_2D", "CEIL_2D", "ATT", "GEO")
_EXPLICIT_FORMATS = ("FULL_MATRIX", "LOWER_ROW")


def read_tsplib(
    path: str | os.PathLike[str], *, budget: float, rewards: Rewards | None = None
) -> Instance:
    """The classic orienteering instance of a TSPLIB or VRPLIB file.

    Parameters
    ----------
    path
        A ``.tsp`` or ``.vrp`` file (read as every file of the package is: a regular file
        under the size cap).
    budget
        The tour's cost limit.
    rewards
        ``"demand"``, ``"gen1"``, ``"gen2"`` or ``"gen3"`` (see the module); by default
        the demands when the file has them, else ``"gen1"``.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    FormatError
        Naming the file and the field, for a file vrplib cannot parse, an edge weight
        type or format this reader does not compute, or rewards the file cannot give.
    ValueError, TypeError
        For a bad ``budget`` or ``rewards`` (as :class:`Instance` checks them).
    """
    from vrplib.parse import (  # type: ignore[import-untyped]  # no stubs; only for these files
        parse_vrplib,
    )

    source = os.fspath(path)
    if rewards is not None and rewards not in REWARDS:
        raise ValueError(f"rewards must be one of {', '.join(REWARDS)}, got {rewards!r}")
    limit = Instance._check_budget(budget)  # the caller's argument: its own error
    text = read_text(path)
    _check_weight_format(check(text, source, numeric_keys=("CAPACITY",)), source)
    try:
        data = parse_vrplib(text, compute_edge_weights=False)
    except Exception as exc:  # vrplib raises many kinds for a malformed file
        raise FormatError(f"not a TSPLIB/VRPLIB file vrplib reads ({exc})", source=source) from None
    try:
        return _instance(data, limit, rewards, source)
    except FormatError:
        raise
    except (ValueError, TypeError, IndexError) as exc:  # what Instance finds in the data
        raise FormatError(str(exc), source=source) from None


def _instance(
    data: dict[str, Any], budget: float, rewards: Rewards | None, source: str
) -> Instance:
    n = _dimension(data, source)
    costs, coords = _costs(data, n, source)
    depot = _depot(data, n, source)
    rule: str = rewards or ("demand" if "demand" in data else "gen1")
    prizes = _rewards(rule, data, costs, depot, n, source)
    return Instance(
        costs=costs,
        rewards=prizes,
        budget=budget,
        root=depot,
        end=depot,
        frontload=Constant(),
        coords=coords,
        meta={
            "format": "tsplib" if Path(source).suffix.lower() == ".tsp" else "vrplib",
            "name": str(data.get("name", Path(source).stem)),
            "edge_weight_type": str(data.get("edge_weight_type", "")),
            "rewards": rule,
        },
    )


def _check_weight_format(layout: Layout, source: str) -> None:
    """Refuse, with its line, an explicit matrix format vrplib does not read (before
    vrplib's own, less precise, error)."""
    if "EDGE_WEIGHT_FORMAT" in layout.header:
        fmt, line = layout.header["EDGE_WEIGHT_FORMAT"]
        if fmt.upper() not in _EXPLICIT_FORMATS:
            raise FormatError(
                f"EDGE_WEIGHT_FORMAT {fmt!r} is not read (vrplib reads "
                f"{' and '.join(_EXPLICIT_FORMATS)})",
                source=source,
                line=line,
            )


def _dimension(data: dict[str, Any], source: str) -> int:
    n = data.get("dimension")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise FormatError(f"DIMENSION must be a positive integer, got {n!r}", source=source)
    return n


def _costs(
    data: dict[str, Any], n: int, source: str
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    kind = str(data.get("edge_weight_type", "")).upper()
    if kind in _COORD_TYPES:
        coords = np.asarray(data.get("node_coord"), dtype=np.float64)
        if coords.shape != (n, 2):
            raise FormatError(
                f"NODE_COORD_SECTION must give {n} points of 2 coordinates, got an array of "
                f"shape {coords.shape}",
                source=source,
            )
        if not np.isfinite(coords).all():
            raise FormatError("NODE_COORD_SECTION: coordinates must be finite", source=source)
        return tsplib_distances(coords, kind), coords
    if kind == "EXPLICIT":
        fmt = str(data.get("edge_weight_format", "")).upper()
        if fmt not in _EXPLICIT_FORMATS:
            raise FormatError(
                f"EDGE_WEIGHT_FORMAT {fmt or None!r} is not read (vrplib reads "
                f"{' and '.join(_EXPLICIT_FORMATS)})",
                source=source,
            )
        # vrplib has made the EDGE_WEIGHT_SECTION a matrix already.
        matrix = np.asarray(data.get("edge_weight"), dtype=np.float64)
        if matrix.shape != (n, n):
            raise FormatError(
                f"EDGE_WEIGHT_SECTION must give a {n} x {n} matrix, got {matrix.shape}",
                source=source,
            )
        given = data.get("node_coord")
        xy: NDArray[np.float64] | None = (
            None if given is None else np.asarray(given, dtype=np.float64)
        )
        return matrix, xy if xy is not None and xy.shape == (n, 2) else None
    raise FormatError(
        f"EDGE_WEIGHT_TYPE {kind or None!r} is not read (read: {', '.join(_COORD_TYPES)}, "
        "EXPLICIT)",
        source=source,
    )


def _depot(data: dict[str, Any], n: int, source: str) -> int:
    depots = np.asarray(data.get("depot", [0])).ravel()
    if depots.size == 0:
        return 0
    depot = int(depots[0])
    if not 0 <= depot < n:
        raise FormatError(f"DEPOT_SECTION: depot {depot + 1} is not a node 1..{n}", source=source)
    return depot


def _rewards(
    rule: str,
    data: dict[str, Any],
    costs: NDArray[np.float64],
    depot: int,
    n: int,
    source: str,
) -> NDArray[np.float64]:
    if rule == "demand":
        if "demand" not in data:
            raise FormatError("rewards 'demand': the file has no DEMAND_SECTION", source=source)
        prizes: NDArray[np.float64] = np.asarray(data["demand"], dtype=np.float64).ravel()
        if prizes.shape != (n,):
            raise FormatError(
                f"DEMAND_SECTION must give {n} demands, got {prizes.size}", source=source
            )
    elif rule == "gen1":
        prizes = np.ones(n)
    elif rule == "gen2":
        prizes = np.asarray(1.0 + (7141.0 * np.arange(n) + 73.0) % 100.0, dtype=np.float64)
    else:  # gen3
        far = float(np.max(costs[depot]))
        prizes = 1.0 + np.floor(99.0 * costs[depot] / far) if far > 0 else np.ones(n)
    prizes = np.asarray(prizes, dtype=np.float64).copy()
    prizes[depot] = 0.0
    return prizes
