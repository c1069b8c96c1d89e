"""An omnidirectional 2D LiDAR on the true map, and the coverage it accumulates.

Rays leave the robot's position every ``angle_step`` degrees and are traced exactly
through the grid (every cell a ray crosses, from the crossings of grid lines; all rays
at once, numpy); a ray stops at the first occupied (or out-of-map) cell, which it sees.
Cells a ray enters within ``r_sense`` are the scan's line-of-sight footprint; free cells
it enters between ``r_sense`` and ``r_long`` are *long-range evidence*: unreliable, so
they count neither as coverage nor for the metric map, but the frontier-depth estimate
uses them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from figop_opt.world.grid import GridMap

__all__ = ["Coverage", "Lidar", "Scan"]


@dataclass(frozen=True, eq=False)
class Scan:
    """What one LiDAR scan saw.

    Attributes
    ----------
    free
        Cells seen free within ``r_sense`` (boolean, the map's shape).
    occupied
        Occupied cells hit within ``r_sense``.
    long_free
        Free cells seen between ``r_sense`` and ``r_long`` (long-range evidence).
    origin
        The cell the scan was taken from.
    """

    free: NDArray[np.bool_]
    occupied: NDArray[np.bool_]
    long_free: NDArray[np.bool_]
    origin: tuple[int, int]

    @property
    def footprint(self) -> NDArray[np.bool_]:
        """Every cell inside the line-of-sight footprint (free or hit)."""
        out: NDArray[np.bool_] = self.free | self.occupied
        return out


@dataclass(frozen=True)
class Lidar:
    """An omnidirectional 2D LiDAR.

    Attributes
    ----------
    r_sense
        Reliable range in metres (default 10 m), ``> 0``.
    r_long
        Range of the long-range evidence, ``>= r_sense`` (default 30 m).
    angle_step
        Degrees between rays, in ``(0, 90]`` (default 1).
    """

    r_sense: float = 10.0
    r_long: float = 30.0
    angle_step: float = 1.0

    def __post_init__(self) -> None:
        for name in ("r_sense", "r_long", "angle_step"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0 and finite, got {value!r}")
        if self.r_long < self.r_sense:
            raise ValueError(f"r_long must be >= r_sense={self.r_sense!r}, got {self.r_long!r}")
        if self.angle_step > 90:
            raise ValueError(f"angle_step must be at most 90 degrees, got {self.angle_step!r}")

    def scan(self, grid: GridMap, x: float, y: float) -> Scan:
        """Scan the true map from ``(x, y)`` (metres).

        Raises
        ------
        ValueError
            If ``(x, y)`` is outside the map or in an occupied cell.
        """
        cell = grid.cell_of(x, y)
        if cell is None or grid.occupied[cell]:
            raise ValueError(f"scan position ({x!r}, {y!r}) is outside the map or in a wall")
        res = grid.resolution
        angles = np.deg2rad(np.arange(0.0, 360.0, self.angle_step))
        dx, dy = np.cos(angles)[:, None], np.sin(angles)[:, None]
        u0, v0 = (x - grid.origin[0]) / res, (y - grid.origin[1]) / res
        reach = self.r_long / res  # in cells
        k = np.arange(math.ceil(reach) + 2)[None, :]
        # Exact traversal: the ray parameter (distance in cells) of every crossing of a
        # vertical and a horizontal grid line; between two consecutive crossings the ray
        # is inside one cell, found at the midpoint.  No cell a ray crosses is skipped.
        with np.errstate(divide="ignore", invalid="ignore"):
            ux = np.where(dx > 0, math.floor(u0) + 1 + k, math.ceil(u0) - 1 - k)
            tx = np.where(dx != 0, (ux - u0) / dx, np.inf)
            vy = np.where(dy > 0, math.floor(v0) + 1 + k, math.ceil(v0) - 1 - k)
            ty = np.where(dy != 0, (vy - v0) / dy, np.inf)
        t = np.sort(np.concatenate((np.zeros((angles.size, 1)), tx, ty), axis=1), axis=1)
        t = np.minimum(t, reach)
        enter, leave = t[:, :-1], t[:, 1:]
        valid = leave > enter
        mid = 0.5 * (enter + leave)
        cols = np.floor(u0 + dx * mid).astype(np.intp)
        rows = np.floor(v0 + dy * mid).astype(np.intp)
        rows_n, cols_n = grid.shape
        inside = (rows >= 0) & (rows < rows_n) & (cols >= 0) & (cols < cols_n)
        rc = np.where(inside, rows, 0)
        cc = np.where(inside, cols, 0)
        blocked = valid & (~inside | grid.occupied[rc, cc])
        # Index of the first blocked cell of each ray (past the end if none).
        n_seg = enter.shape[1]
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), n_seg)
        idx = np.arange(n_seg)[None, :]
        before = (idx < first[:, None]) & valid & inside
        at_hit = (idx == first[:, None]) & inside
        near = enter * res < self.r_sense
        free = np.zeros(grid.shape, dtype=bool)
        occ = np.zeros(grid.shape, dtype=bool)
        long_free = np.zeros(grid.shape, dtype=bool)
        sel = before & near
        free[rows[sel], cols[sel]] = True
        sel = at_hit & near
        occ[rows[sel], cols[sel]] = True
        sel = before & ~near
        long_free[rows[sel], cols[sel]] = True
        free[cell] = True
        long_free &= ~free
        return Scan(free, occ, long_free, cell)


class Coverage:
    """Cells that have been inside the sensor's line-of-sight footprint, and their area.

    Coverage only grows: :meth:`add` never clears a cell.
    """

    def __init__(self, grid: GridMap) -> None:
        self.grid = grid
        self.seen = np.zeros(grid.shape, dtype=bool)

    def add(self, scan: Scan) -> float:
        """Add a scan's footprint; return the new coverage in square metres."""
        self.seen |= scan.footprint
        return self.area

    @property
    def area(self) -> float:
        """Covered area in square metres (free cells and the walls the rays hit)."""
        return float(self.seen.sum()) * self.grid.resolution**2

    @property
    def free_area(self) -> float:
        """Covered area of the true map's free cells, in square metres."""
        return float((self.seen & self.grid.free).sum()) * self.grid.resolution**2
