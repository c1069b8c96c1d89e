"""Frontiers on the local metric map: cells, segments and their information gain.

A frontier cell is a known free cell with an unknown 8-neighbour.  Detection is
incremental in the spirit of the Fast Frontier Detector: only the neighbourhood of the
latest scan is re-examined, the frontier cells elsewhere are kept.  Segments are the
8-connected components of frontier cells (``scipy.ndimage.label``); segments shorter
than ``min_length`` are dropped.  The information gain of a segment is its breadth (its
length in metres) times a depth factor ``1 + depth / depth_scale``, where ``depth`` (m)
is the area of the long-range evidence components that touch the segment divided by its
breadth: a frontier that opens into a long corridor seen at long range is deeper than
one at a shallow alcove.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from figop_opt.world.grid import EIGHT
from figop_opt.world.metric import FREE, UNKNOWN, LocalMap

__all__ = ["FrontierDetector", "Segment", "frontier_cells"]


def frontier_cells(
    state: NDArray[np.int8], seen: NDArray[np.bool_] | None = None
) -> NDArray[np.bool_]:
    """Known free cells with an unknown 8-neighbour (cells off the grid do not count).

    ``seen`` (same shape) marks cells the robot has observed before: an unknown cell it
    has seen is one the rolling map forgot, not unexplored space, and makes no frontier.
    """
    unknown = state == UNKNOWN
    if seen is not None:
        unknown &= ~seen
    near = ndimage.binary_dilation(unknown, structure=EIGHT)
    out: NDArray[np.bool_] = (state == FREE) & near
    return out


@dataclass(frozen=True)
class Segment:
    """A frontier segment.

    Attributes
    ----------
    cells
        Its cells as ``(row, col)`` window indices, shape ``(k, 2)``.
    centroid
        World coordinates (m) of its mean cell centre.
    breadth
        Length in metres (cells times resolution).
    depth
        Depth estimate in metres from the long-range evidence beyond it.
    ig
        Information gain: ``breadth * (1 + depth / depth_scale)``.
    """

    cells: NDArray[np.intp]
    centroid: tuple[float, float]
    breadth: float
    depth: float
    ig: float


class FrontierDetector:
    """Incremental frontier detection and segmentation on a :class:`LocalMap`.

    Parameters
    ----------
    min_length
        Shortest segment kept, metres (``>= 0``).
    depth_scale
        Depth (m) at which a frontier's gain doubles, ``> 0``.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """

    def __init__(self, *, min_length: float = 0.5, depth_scale: float = 10.0) -> None:
        if not min_length >= 0:
            raise ValueError(f"min_length must be >= 0, got {min_length!r}")
        if not depth_scale > 0:
            raise ValueError(f"depth_scale must be > 0, got {depth_scale!r}")
        self.min_length = float(min_length)
        self.depth_scale = float(depth_scale)
        # Kept in world cells, so that the window may roll between updates.
        self.world_mask: NDArray[np.bool_] | None = None
        self.mask: NDArray[np.bool_] | None = None

    def update(
        self,
        local: LocalMap,
        region: tuple[slice, slice] | None = None,
        seen: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.bool_]:
        """Re-examine ``region`` (window indices; None: the whole window) and return the
        frontier mask of the whole window.

        ``seen`` is the world-shaped mask of cells observed so far (see
        :func:`frontier_cells`).  Cells outside ``region`` keep their last state unless
        they stopped being known free.
        """
        n = local.cells
        # World cells, padded by one window on every side (a window may overhang).
        shape = (local.world.shape[0] + 2 * n, local.world.shape[1] + 2 * n)
        if self.world_mask is None or self.world_mask.shape != shape:
            self.world_mask = np.zeros(shape, dtype=bool)
            region = None
        rows, cols = region if region is not None else (slice(0, n), slice(0, n))
        r0, r1 = max(0, rows.start - 1), min(n, rows.stop + 1)
        c0, c1 = max(0, cols.start - 1), min(n, cols.stop + 1)
        p0, p1 = max(0, r0 - 1), min(n, r1 + 1)
        q0, q1 = max(0, c0 - 1), min(n, c1 + 1)
        # Off the map nothing is there to explore: those window cells count as seen
        # (with or without a ``seen`` mask), so the map's border makes no frontier.
        block = (slice(p0, p1), slice(q0, q1))
        sub_seen = ~_on_map(local, block)
        if seen is not None:
            sub_seen |= _window_of(seen, local, block)
        sub = frontier_cells(local.state[p0:p1, q0:q1], sub_seen)
        wr, wc = local.corner[0] + n, local.corner[1] + n
        self.world_mask[wr + r0 : wr + r1, wc + c0 : wc + c1] = sub[
            r0 - p0 : r1 - p0, c0 - q0 : c1 - q0
        ]
        inside = self.world_mask[wr : wr + n, wc : wc + n]
        mask: NDArray[np.bool_] = inside & (local.state == FREE)
        self.mask = mask
        return mask

    def segments(self, local: LocalMap) -> list[Segment]:
        """The frontier segments of the window with their information gain, largest
        gain first."""
        mask = self.update(local) if self.mask is None else self.mask
        if mask.shape != local.state.shape:
            mask = self.update(local)
        res = local.world.resolution
        labels, count = ndimage.label(mask, structure=EIGHT)
        long_labels, _ = ndimage.label(local.long, structure=EIGHT)
        long_sizes = np.bincount(long_labels.ravel())
        out = []
        for k in range(1, count + 1):
            cells = np.argwhere(labels == k)
            breadth = len(cells) * res
            if breadth < self.min_length:
                continue
            touch = ndimage.binary_dilation(labels == k, structure=EIGHT, iterations=2)
            ids = np.unique(long_labels[touch & (long_labels > 0)])
            depth = float(long_sizes[ids].sum()) * res * res / breadth if ids.size else 0.0
            rows, cols = cells[:, 0] + local.corner[0], cells[:, 1] + local.corner[1]
            cx = local.world.origin[0] + (cols.mean() + 0.5) * res
            cy = local.world.origin[1] + (rows.mean() + 0.5) * res
            out.append(
                Segment(
                    cells,
                    (float(cx), float(cy)),
                    breadth,
                    depth,
                    breadth * (1 + depth / self.depth_scale),
                )
            )
        out.sort(key=lambda s: -s.ig)
        return out


def _on_map(local: LocalMap, region: tuple[slice, slice]) -> NDArray[np.bool_]:
    """True where the window-indexed block ``region`` lies on the map."""
    rows, cols = region
    r = np.arange(rows.start, rows.stop) + local.corner[0]
    c = np.arange(cols.start, cols.stop) + local.corner[1]
    rows_w, cols_w = local.world.shape
    out: NDArray[np.bool_] = ((r >= 0) & (r < rows_w))[:, None] & ((c >= 0) & (c < cols_w))[None, :]
    return out


def _window_of(
    world_array: NDArray[np.bool_], local: LocalMap, region: tuple[slice, slice]
) -> NDArray[np.bool_]:
    """The window-indexed block ``region`` of a world-shaped boolean array (False off
    the map)."""
    rows, cols = region
    out = np.zeros((rows.stop - rows.start, cols.stop - cols.start), dtype=bool)
    r0, c0 = rows.start + local.corner[0], cols.start + local.corner[1]
    rows_w, cols_w = world_array.shape
    a0, b0 = max(0, -r0), max(0, -c0)
    a1, b1 = min(out.shape[0], rows_w - r0), min(out.shape[1], cols_w - c0)
    if a1 > a0 and b1 > b0:
        out[a0:a1, b0:b1] = world_array[r0 + a0 : r0 + a1, c0 + b0 : c0 + b1]
    return out
