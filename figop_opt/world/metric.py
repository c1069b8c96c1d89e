"""The rolling local metric map: the robot's belief near it, and its action cost ``rho_l``.

A square window (default 40 x 40 m, the true map's resolution) centred on the robot
holds, per cell, unknown / free / occupied and an estimated traversal risk.  When the
robot moves, the window rolls: cells that leave it are forgotten, cells that enter it
are unknown.

The risk estimate follows one of two models (``risk_model``):

- ``"step"`` (default), after STEP (Fan et al. 2021, the paper's local planner, whose
  risk comes from obstacles, slopes and roughness fitted to the aggregated point cloud):
  the estimate of a cell is the true risk plus an error that

  - grows with the range it was seen from: the LiDAR's returns on the ground thin out as
    ``1 / r**2`` at a fixed angular resolution, so the standard deviation of a fit over
    a cell's returns grows as ``r``; it is ``risk_noise`` at ``r_sense`` and
    ``risk_noise * r / r_sense`` nearer, floored at :data:`NEAR_RANGE`;
  - is spatially correlated: one scan's errors are white noise smoothed by a Gaussian
    kernel of standard deviation ``risk_correlation`` (1 m by default, the size of the
    patch a traversability fit is made over) and scaled back to unit variance, not
    independent per cell;
  - persists: a cell keeps the estimate of the closest range it has been seen from,
    and is re-estimated (a fresh error) only when seen from closer, or anew after the
    rolling window forgot it.

  So ``rho_l`` now can differ from what the same cells cost when the topological map
  weighted an edge over them from afar, and estimates change as terrain is seen anew
  (the paper's Section IV: "local action costs ... are prone to fluctuations when
  estimates of traversability risk unexpectedly change").  The estimate is clipped to
  [0, 1].
- ``"iid"``: the true risk plus independent Gaussian noise of standard deviation
  ``risk_noise`` re-drawn per cell at every observation (clipped to [0, 1]).

``rho_l(a, b)`` is the cost of the risk-weighted shortest 8-connected path on the
belief: a step between two cells costs its length times ``1 + w * risk`` averaged over
the two cells (scikit-image's ``MCP_Geometric``), unknown and occupied cells are
impassable; one multi-target run per source.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from skimage.graph import MCP_Geometric

from figop_opt._random import as_generator
from figop_opt.world import _portable as portable
from figop_opt.world.grid import GridMap
from figop_opt.world.sensing import Scan

__all__ = ["FREE", "NEAR_RANGE", "OCCUPIED", "RISK_MODELS", "UNKNOWN", "LocalMap"]

UNKNOWN, FREE, OCCUPIED = 0, 1, 2

#: The risk-estimate models (see the module docstring).
RISK_MODELS = ("step", "iid")
#: Range (m) below which the ``step`` model's error stops shrinking: the robot's own
#: footprint, where the returns come from the sensor's nearest ring.
NEAR_RANGE = 1.0


class LocalMap:
    """The robot-centred belief grid.

    Parameters
    ----------
    world
        The true map (its resolution and origin fix the cells).
    size
        Side of the square window in metres, ``> 0``.
    risk_noise
        Standard deviation of the risk estimate's noise, ``>= 0``.
    risk_weight
        ``w`` in ``1 + w * risk``, ``>= 0``.
    seed
        Seed of the noise.
    risk_model
        ``"step"`` (default) or ``"iid"`` (see the module docstring).
    risk_correlation
        Width (m, the smoothing kernel's standard deviation) of the ``step`` model's
        correlated error, ``>= 0`` (0: independent per cell).
    r_sense
        Reliable range (m) of the sensor, at which the ``step`` model's error has
        standard deviation ``risk_noise``, ``> 0``.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """

    def __init__(
        self,
        world: GridMap,
        *,
        size: float = 40.0,
        risk_noise: float = 0.1,
        risk_weight: float = 5.0,
        seed: int | np.random.Generator = 0,
        risk_model: str = "step",
        risk_correlation: float = 1.0,
        r_sense: float = 10.0,
    ) -> None:
        if risk_model not in RISK_MODELS:
            raise ValueError(f"risk_model must be 'step' or 'iid', got {risk_model!r}")
        if not (math.isfinite(risk_correlation) and risk_correlation >= 0):
            raise ValueError(f"risk_correlation must be >= 0 and finite, got {risk_correlation!r}")
        if not (math.isfinite(r_sense) and r_sense > 0):
            raise ValueError(f"r_sense must be > 0 and finite, got {r_sense!r}")
        if not (math.isfinite(size) and size > 0):
            raise ValueError(f"size must be > 0 and finite, got {size!r}")
        if not (math.isfinite(risk_noise) and risk_noise >= 0):
            raise ValueError(f"risk_noise must be >= 0 and finite, got {risk_noise!r}")
        if not (math.isfinite(risk_weight) and risk_weight >= 0):
            raise ValueError(f"risk_weight must be >= 0 and finite, got {risk_weight!r}")
        self.world = world
        self.cells = max(3, round(size / world.resolution))
        self.risk_noise = float(risk_noise)
        self.risk_weight = float(risk_weight)
        self.risk_model = risk_model
        self.risk_correlation = float(risk_correlation)
        self.r_sense = float(r_sense)
        self.rng = as_generator(seed)
        self.state = np.zeros((self.cells, self.cells), dtype=np.int8)
        self.risk = np.zeros((self.cells, self.cells))
        #: Range (m) each cell's risk estimate was made from (inf: never estimated).
        self.seen_from = np.full((self.cells, self.cells), np.inf)
        #: Long-range evidence (free beyond r_sense) not yet known from reliable range.
        self.long = np.zeros((self.cells, self.cells), dtype=bool)
        self.corner = (0, 0)  # world cell of window cell (0, 0)
        self._mcp: MCP_Geometric | None = None  # the planner on the current belief
        self.recentre(*world.start)  # type: ignore[misc]

    def recentre(self, x: float, y: float) -> None:
        """Roll the window so that ``(x, y)`` is at its centre; forget what leaves it."""
        cell = self.world.cell_of(x, y)
        if cell is None:
            raise ValueError(f"({x!r}, {y!r}) is outside the map")
        new = (cell[0] - self.cells // 2, cell[1] - self.cells // 2)
        dr, dc = new[0] - self.corner[0], new[1] - self.corner[1]
        if (dr, dc) == (0, 0):
            return
        state = np.zeros_like(self.state)
        risk = np.zeros_like(self.risk)
        long = np.zeros_like(self.long)
        seen_from = np.full_like(self.seen_from, np.inf)
        n = self.cells
        src_r = slice(max(0, dr), min(n, n + dr))
        dst_r = slice(max(0, -dr), min(n, n - dr))
        src_c = slice(max(0, dc), min(n, n + dc))
        dst_c = slice(max(0, -dc), min(n, n - dc))
        if src_r.start < src_r.stop and src_c.start < src_c.stop:
            state[dst_r, dst_c] = self.state[src_r, src_c]
            risk[dst_r, dst_c] = self.risk[src_r, src_c]
            long[dst_r, dst_c] = self.long[src_r, src_c]
            seen_from[dst_r, dst_c] = self.seen_from[src_r, src_c]
        self.state, self.risk, self.long, self.corner = state, risk, long, new
        self.seen_from = seen_from
        self._mcp = None

    def window(self, grid: NDArray[np.bool_]) -> tuple[NDArray[np.bool_], tuple[slice, slice]]:
        """The part of a world-shaped array under the window, and where it goes in it."""
        rows, cols = self.world.shape
        r0, c0 = self.corner
        wr = slice(max(0, r0), min(rows, r0 + self.cells))
        wc = slice(max(0, c0), min(cols, c0 + self.cells))
        lr = slice(wr.start - r0, wr.stop - r0)
        lc = slice(wc.start - c0, wc.stop - c0)
        return grid[wr, wc], (lr, lc)

    def integrate(self, scan: Scan) -> None:
        """Mark what a scan saw (within ``r_sense``) and update the risk estimates of the
        cells it observed (all of them under ``iid``; under ``step`` those seen from
        closer than before)."""
        free, (lr, lc) = self.window(scan.free)
        occ, _ = self.window(scan.occupied)
        truth_block, _ = self.window(np.asarray(self.world.risk))
        truth: NDArray[np.float64] = np.asarray(truth_block, dtype=float)
        seen = free | occ
        block = self.state[lr, lc]
        block[free] = FREE
        block[occ] = OCCUPIED
        est = self.risk[lr, lc]
        if self.risk_model == "iid":
            noise = self.rng.normal(0.0, self.risk_noise, truth.shape) if self.risk_noise else 0.0
            est[seen] = np.clip(truth + noise, 0.0, 1.0)[seen]
        else:
            self._estimate_step(scan, seen, truth, est, lr, lc)
        far, _ = self.window(scan.long_free)
        self.long[lr, lc] |= far
        self.long &= self.state == UNKNOWN
        self._mcp = None

    def _estimate_step(
        self,
        scan: Scan,
        seen: NDArray[np.bool_],
        truth: NDArray[np.float64],
        est: NDArray[np.float64],
        lr: slice,
        lc: slice,
    ) -> None:
        """The ``step`` model's update of the cells ``seen`` (views of the window)."""
        res = self.world.resolution
        rows = np.arange(lr.start, lr.stop) + self.corner[0]
        cols = np.arange(lc.start, lc.stop) + self.corner[1]
        r = np.hypot(rows[:, None] - scan.origin[0], cols[None, :] - scan.origin[1]) * res
        before = self.seen_from[lr, lc]
        update = seen & (r < before)
        if not update.any():
            return
        if self.risk_noise > 0:
            z = self.rng.standard_normal(truth.shape)
            length = self.risk_correlation / res
            if length > 0:
                z = portable.gaussian_filter(z, sigma=length, mode="wrap")
                # A Gaussian kernel of width s (cells) shrinks the variance of white noise
                # to 1 / (4 pi s^2) in 2D; bring it back to one.
                z *= math.sqrt(4.0 * math.pi) * length
            sd = self.risk_noise * np.maximum(r, NEAR_RANGE) / self.r_sense
            value = np.clip(truth + sd * z, 0.0, 1.0)
        else:
            value = truth
        est[update] = value[update]
        before[update] = r[update]

    def local_cell(self, x: float, y: float) -> tuple[int, int] | None:
        """The window cell of a world point, or None outside the window."""
        cell = self.world.cell_of(x, y)
        if cell is None:
            return None
        r, c = cell[0] - self.corner[0], cell[1] - self.corner[1]
        if 0 <= r < self.cells and 0 <= c < self.cells:
            return (r, c)
        return None

    def contains(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` lies in the window on a cell known to be free."""
        cell = self.local_cell(x, y)
        return cell is not None and self.state[cell] == FREE

    def step_costs(self) -> NDArray[np.float64]:
        """Per-cell cost factor ``1 + w * risk`` (metres per metre) on known free cells,
        infinite elsewhere."""
        costs = (1.0 + self.risk_weight * self.risk) * self.world.resolution
        return np.where(self.state == FREE, costs, np.inf)

    def to_world(self, cell: tuple[int, int]) -> tuple[int, int]:
        """The world cell of a window cell."""
        return (cell[0] + self.corner[0], cell[1] + self.corner[1])

    def from_world(self, cell: tuple[int, int]) -> tuple[int, int] | None:
        """The window cell of a world cell, or None outside the window."""
        r, c = cell[0] - self.corner[0], cell[1] - self.corner[1]
        if 0 <= r < self.cells and 0 <= c < self.cells:
            return (r, c)
        return None

    def is_free(self, cell: tuple[int, int] | None) -> bool:
        """Whether a window cell (None: outside) is known free."""
        return cell is not None and bool(self.state[cell] == FREE)

    def _planner(self) -> MCP_Geometric:
        # Building the graph costs more than a bounded search: one per belief update.
        if self._mcp is None:
            self._mcp = MCP_Geometric(self.step_costs(), fully_connected=True)
        return self._mcp

    def search(
        self, source: tuple[int, int], targets: list[tuple[int, int]]
    ) -> NDArray[np.float64]:
        """``rho_l`` from one known free window cell to window cells (one multi-target
        run, stopped once every reachable target is settled); inf where unreachable.
        :meth:`path` may follow right after, to any of the targets."""
        ends = [t for t in targets if self.is_free(t)]
        out = np.full(len(targets), np.inf)
        if not self.is_free(source) or not ends:
            return out
        cumulative, _ = self._planner().find_costs([source], ends=ends)
        for i, t in enumerate(targets):
            if self.is_free(t):
                out[i] = float(cumulative[t])
        return out

    def path(self, target: tuple[int, int]) -> NDArray[np.intp]:
        """World cells of the least-cost path of the last :meth:`search` to ``target``
        (which it must have reached), source first."""
        cells = np.asarray(self._planner().traceback(target), dtype=np.intp).reshape(-1, 2)
        out: NDArray[np.intp] = cells + np.asarray(self.corner, dtype=np.intp)
        return out

    def costs_from(
        self, source: tuple[float, float], targets: list[tuple[float, float]]
    ) -> NDArray[np.float64]:
        """``rho_l`` from ``source`` to each target, in metres of risk-weighted path; inf
        where a target is unreachable on the belief or outside the window.

        Raises
        ------
        ValueError
            If the source is not on a known free cell of the window.
        """
        start = self.local_cell(*source)
        if start is None or self.state[start] != FREE:
            raise ValueError(f"source {source!r} is not a known free cell of the local map")
        cells = [self.local_cell(*t) for t in targets]
        out = np.full(len(targets), np.inf)
        inside = [i for i, c in enumerate(cells) if c is not None]
        if inside:
            out[inside] = self.search(start, [cells[i] for i in inside])  # type: ignore[misc]
        return out
