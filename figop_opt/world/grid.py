"""The grid map of the true world: occupancy, resolution, origin, traversal risk, start.

Cell ``[row, col]`` covers ``x in origin_x + [col, col + 1) * resolution`` and
``y in origin_y + [row, row + 1) * resolution`` (metres): row 0 is the lowest ``y``, so
an image's top row is the array's last row (the loaders flip images).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

__all__ = ["GridMap"]

#: 8-connectivity, the robot's motion model on the grid.
EIGHT = np.ones((3, 3), dtype=bool)
#: The cell sizes a map may have, m: from a tenth of a millimetre to a kilometre (real
#: maps are 0.01-1 m), so that the sensor, the clearances and the costs stay in range.
RESOLUTION_RANGE = (1e-4, 1e3)
#: The largest distance of a map's origin from 0, m: far past any site, and near enough
#: that the cells' centres keep their millimetres in a float.
MAX_ORIGIN = 1e9

#: The most cells a generated or coarsened map may have (a 1.4 km square at 0.2 m), so
#: that a resolution or a factor far off is refused before the grid is allocated.
MAX_CELLS = 50_000_000


def check_cells(rows: float, cols: float, what: str) -> None:
    """Raise ValueError naming ``what`` if a ``rows`` x ``cols`` grid is over
    :data:`MAX_CELLS`."""
    if not rows * cols <= MAX_CELLS:
        raise ValueError(
            f"{what} makes a grid of {rows:.4g} x {cols:.4g} cells, over the "
            f"{MAX_CELLS:,} a map may have"
        )


def _finite_positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be > 0 and finite, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class GridMap:
    """An occupancy grid of the true world (immutable; arrays read-only).

    Attributes
    ----------
    occupied
        Boolean array ``(rows, cols)``: True where the cell is an obstacle.
    resolution
        Metres per cell, ``> 0``.
    origin
        World coordinates (m) of the lower-left corner of cell ``[0, 0]``.
    risk
        Traversal risk per cell in ``[0, 1]`` (slopes, roughness); zeros when omitted.
    start
        The robot's start position ``(x, y)`` in metres, in a free cell; None to pick the
        free cell farthest from any obstacle in the largest free region that does not
        touch the map's border (a floor plan's outside does), if one of at least 5 % of
        the largest region and 25 m^2 exists, else in the largest free region.
    name
        What the map is (file name or generator).
    meta
        Provenance: generator, seed, parameters, source file.
    """

    occupied: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    risk: NDArray[np.float64] | None = None
    start: tuple[float, float] | None = None
    name: str = ""
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise ValueError(f"occupied must be a non-empty 2-D array, got shape {occ.shape}")
        if occ.dtype != bool:
            if not np.isin(occ, (0, 1)).all():
                raise ValueError("occupied must be boolean (or 0/1)")
            occ = occ.astype(bool)
        occ = occ.copy()
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        res = _finite_positive("resolution", self.resolution)
        if not RESOLUTION_RANGE[0] <= res <= RESOLUTION_RANGE[1]:
            low, high = RESOLUTION_RANGE
            raise ValueError(f"resolution must be in [{low:g}, {high:g}] m, got {res!r}")
        object.__setattr__(self, "resolution", res)
        try:
            ox, oy = (float(v) for v in self.origin)
        except (TypeError, ValueError):
            raise ValueError(f"origin must be two numbers (x, y), got {self.origin!r}") from None
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ValueError(f"origin must be finite, got {self.origin!r}")
        if max(abs(ox), abs(oy)) > MAX_ORIGIN:
            raise ValueError(f"origin must be within {MAX_ORIGIN:g} m of 0, got {self.origin!r}")
        object.__setattr__(self, "origin", (ox, oy))
        risk = np.zeros(occ.shape) if self.risk is None else np.array(self.risk, dtype=float)
        if risk.shape != occ.shape:
            raise ValueError(f"risk must have the map's shape {occ.shape}, got {risk.shape}")
        if not (np.isfinite(risk).all() and (risk >= 0).all() and (risk <= 1).all()):
            raise ValueError("risk must be in [0, 1] everywhere")
        risk.setflags(write=False)
        object.__setattr__(self, "risk", risk)
        if not (~occ).any():
            raise ValueError("the map has no free cell")
        start = self._default_start() if self.start is None else self.start
        try:
            sx, sy = (float(v) for v in start)
        except (TypeError, ValueError):
            raise ValueError(f"start must be two numbers (x, y), got {start!r}") from None
        cell = self.cell_of(sx, sy)
        if cell is None:
            raise ValueError(f"start {start!r} is outside the map")
        if occ[cell]:
            raise ValueError(f"start {start!r} is inside a wall (cell {cell})")
        object.__setattr__(self, "start", (sx, sy))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    @property
    def free(self) -> NDArray[np.bool_]:
        """True where the cell is free."""
        return ~self.occupied

    @property
    def size_m(self) -> tuple[float, float]:
        """Width and height in metres."""
        return (self.shape[1] * self.resolution, self.shape[0] * self.resolution)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """The ``(row, col)`` holding world point ``(x, y)``, or None outside the map (a
        point too far out for a float's cell index included)."""
        fc = (x - self.origin[0]) / self.resolution
        fr = (y - self.origin[1]) / self.resolution
        if not (math.isfinite(fc) and math.isfinite(fr)):
            return None
        col, row = math.floor(fc), math.floor(fr)
        if 0 <= row < self.shape[0] and 0 <= col < self.shape[1]:
            return (row, col)
        return None

    def centre_of(self, row: int, col: int) -> tuple[float, float]:
        """World coordinates of a cell's centre."""
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )

    def regions(self) -> tuple[NDArray[np.int32], int]:
        """8-connected free regions: label array (0 = occupied) and their count."""
        labels, count = ndimage.label(self.free, structure=EIGHT)
        return labels.astype(np.int32), int(count)

    def reachable(self) -> NDArray[np.bool_]:
        """The free cells 8-connected to the start cell."""
        labels, _ = self.regions()
        cell = self.cell_of(*self.start)  # type: ignore[misc]
        assert cell is not None
        out: NDArray[np.bool_] = labels == labels[cell]
        return out

    def reachable_area(self) -> float:
        """Area (m^2) of the free space reachable from the start."""
        return float(self.reachable().sum()) * self.resolution**2

    def corridor_width(self) -> float:
        """The narrowest clear width (m) of the reachable free space's medial passages:
        twice the smallest distance-to-wall found on its local maxima (an estimate of
        the tightest corridor, as a distance transform sees it)."""
        dist = ndimage.distance_transform_edt(self.free) * self.resolution
        reach = self.reachable()
        peaks = (dist == ndimage.maximum_filter(dist, size=3)) & reach
        return float(2.0 * dist[peaks].min()) if peaks.any() else 0.0

    def digest(self) -> str:
        """SHA-256 of the occupancy, risk, resolution, origin and start: equal maps, equal
        digests (the generators' same-seed check)."""
        h = hashlib.sha256()
        h.update(np.packbits(self.occupied).tobytes())
        h.update(np.asarray(self.risk, dtype="<f8").tobytes())
        h.update(repr((self.shape, self.resolution, self.origin, self.start)).encode())
        return h.hexdigest()

    def coarsened(self, factor: int) -> GridMap:
        """The map at ``factor`` times the cell size: a coarse cell is occupied when any
        of its fine cells is (passages never widen), its risk is their largest, and the
        start moves to the nearest free coarse cell.  For fine real maps, whose local
        map would otherwise have many times the cells of the 0.2 m generators.

        Raises
        ------
        ValueError
            If ``factor`` is not an integer >= 1, or nothing free is left.
        """
        if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
            raise ValueError(f"factor must be an integer >= 1, got {factor!r}")
        k = int(factor)
        if k == 1:
            return self
        if k > max(self.shape):
            raise ValueError(
                f"factor {k} is larger than the map ({self.shape[0]} x {self.shape[1]} cells)"
            )
        rows, cols = -(-self.shape[0] // k) * k, -(-self.shape[1] // k) * k
        occ = np.ones((rows, cols), dtype=bool)
        occ[: self.shape[0], : self.shape[1]] = self.occupied
        risk = np.zeros((rows, cols))
        risk[: self.shape[0], : self.shape[1]] = self.risk
        occ_c: NDArray[np.bool_] = np.asarray(
            occ.reshape(rows // k, k, cols // k, k).any(axis=(1, 3))
        )
        risk_c = risk.reshape(rows // k, k, cols // k, k).max(axis=(1, 3))
        if occ_c.all():
            raise ValueError(f"factor {k} leaves no free cell")
        res = self.resolution * k
        assert self.start is not None
        sr = min(int((self.start[1] - self.origin[1]) // res), occ_c.shape[0] - 1)
        sc = min(int((self.start[0] - self.origin[0]) // res), occ_c.shape[1] - 1)
        if occ_c[sr, sc]:
            free = np.argwhere(~occ_c)
            sr, sc = free[int(np.argmin(((free - (sr, sc)) ** 2).sum(axis=1)))]
        start = (self.origin[0] + (sc + 0.5) * res, self.origin[1] + (sr + 0.5) * res)
        meta = {**self.meta, "coarsened_from": self.resolution}
        return GridMap(occ_c, res, self.origin, risk_c, start, self.name, meta)

    def replace(self, **changes: Any) -> GridMap:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def _default_start(self) -> tuple[float, float]:
        # A free region that touches the image's border is the outside of a floor plan
        # (or open to it) when another, enclosed one of some size exists: the start goes
        # into the largest enclosed region of at least 5 % of the largest region's cells
        # (and 25 m^2), else into the largest region.
        labels, _ = ndimage.label(~np.asarray(self.occupied), structure=EIGHT)
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        border = np.unique(np.concatenate((labels[0], labels[-1], labels[:, 0], labels[:, -1])))
        enclosed = sizes.copy()
        enclosed[border] = 0
        floor = max(0.05 * sizes.max(), 25.0 / self.resolution**2)
        pick = int(np.argmax(enclosed)) if enclosed.max() >= floor else int(np.argmax(sizes))
        # The image's border counts as an obstacle: a map whose free space runs off
        # the image (a cropped building) starts inside, not at its edge.
        region = np.pad(labels == pick, 1, constant_values=False)
        dist = ndimage.distance_transform_edt(region)[1:-1, 1:-1]
        row, col = np.unravel_index(int(np.argmax(dist)), dist.shape)
        return self.centre_of(int(row), int(col))
