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


def frontier_cells(state: NDArray[np.int8]) -> NDArray[np.bool_]:
    """Known free cells with an unknown 8-neighbour (cells off the grid do not count)."""
    unknown = state == UNKNOWN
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

    def __init__(self, *, min_length: float = 1.0, depth_scale: float = 10.0) -> None:
        if not min_length >= 0:
            raise ValueError(f"min_length must be >= 0, got {min_length!r}")
        if not depth_scale > 0:
            raise ValueError(f"depth_scale must be > 0, got {depth_scale!r}")
        self.min_length = float(min_length)
        self.depth_scale = float(depth_scale)
        self.mask: NDArray[np.bool_] | None = None
        self.corner: tuple[int, int] | None = None

    def update(
        self, local: LocalMap, region: tuple[slice, slice] | None = None
    ) -> NDArray[np.bool_]:
        """Re-examine ``region`` (window indices; None: everything) and return the
        frontier mask of the whole window."""
        if self.mask is None or self.corner != local.corner or region is None:
            self.mask = frontier_cells(local.state)
        else:
            rows, cols = region
            r0, r1 = max(0, rows.start - 1), min(local.cells, rows.stop + 1)
            c0, c1 = max(0, cols.start - 1), min(local.cells, cols.stop + 1)
            pad = (
                slice(max(0, r0 - 1), min(local.cells, r1 + 1)),
                slice(max(0, c0 - 1), min(local.cells, c1 + 1)),
            )
            sub = frontier_cells(local.state[pad])
            self.mask[r0:r1, c0:c1] = sub[
                r0 - pad[0].start : r1 - pad[0].start, c0 - pad[1].start : c1 - pad[1].start
            ]
        self.corner = local.corner
        return self.mask

    def segments(self, local: LocalMap) -> list[Segment]:
        """The frontier segments of the window with their information gain, largest
        gain first."""
        mask = self.update(local) if self.mask is None else self.mask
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
