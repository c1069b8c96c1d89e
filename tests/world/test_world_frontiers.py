"""Frontiers on hand-made belief grids: the expected segments, the minimum length, a
deeper frontier (long corridor beyond it) gains more than a shallow alcove of equal
breadth, and incremental detection equals a full pass."""

from __future__ import annotations

import numpy as np
import pytest

from figop_opt.world import GridMap
from figop_opt.world.frontiers import FrontierDetector, frontier_cells
from figop_opt.world.metric import FREE, OCCUPIED, UNKNOWN, LocalMap


def _room() -> LocalMap:
    """A 20 x 20 cell room walled in, with two 4-cell gaps into the unknown: on the left
    a long corridor is seen at long range, on the right a shallow alcove."""
    world = GridMap(np.zeros((120, 120), dtype=bool), 0.5, start=(30.0, 30.0))  # window inside
    local = LocalMap(world, size=30.0, risk_noise=0.0)
    local.state[:, :] = UNKNOWN
    local.state[19:41, 19:41] = OCCUPIED
    local.state[20:40, 20:40] = FREE
    local.state[28:32, 19] = UNKNOWN  # left gap
    local.state[28:32, 40] = UNKNOWN  # right gap
    local.long[28:32, 0:20] = True  # a corridor 10 m deep beyond the left gap
    local.long[28:32, 40:43] = True  # an alcove 1.5 m deep beyond the right gap
    return local


def test_expected_segments_and_gain_order() -> None:
    """Two segments of equal breadth at the two gaps; the corridor one gains more."""
    local = _room()
    segs = FrontierDetector(min_length=1.0).segments(local)
    assert len(segs) == 2
    left = min(segs, key=lambda s: s.centroid[0])
    right = max(segs, key=lambda s: s.centroid[0])
    assert left.breadth == right.breadth == pytest.approx(6 * 0.5)
    assert set(map(int, left.cells[:, 1])) == {20}
    assert set(map(int, right.cells[:, 1])) == {39}
    assert left.depth > right.depth > 0
    assert left.ig > right.ig
    assert segs[0] is left  # largest gain first


def test_short_segments_are_dropped() -> None:
    """Segments shorter than min_length disappear."""
    local = _room()
    assert FrontierDetector(min_length=3.5).segments(local) == []


def test_frontier_cells_definition() -> None:
    """Free cells next to unknown ones (8-neighbourhood), nothing else."""
    state = np.full((5, 5), FREE, dtype=np.int8)
    state[0, 0] = UNKNOWN
    state[4, :] = OCCUPIED
    mask = frontier_cells(state)
    assert np.argwhere(mask).tolist() == [[0, 1], [1, 0], [1, 1]]


def test_incremental_update_equals_a_full_pass() -> None:
    """Re-examining only the changed region gives the same mask as a full pass."""
    local = _room()
    det = FrontierDetector()
    det.update(local)
    local.state[28:32, 19] = FREE  # the left gap gets seen...
    local.state[28:32, 15:19] = FREE
    local.state[27, 15:19] = OCCUPIED
    local.state[32, 15:19] = OCCUPIED
    inc = det.update(local, (slice(26, 34), slice(14, 21))).copy()
    assert np.array_equal(inc, frontier_cells(local.state))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [({"min_length": -1.0}, "min_length must be >= 0"), ({"depth_scale": 0.0}, "depth_scale")],
)
def test_bad_parameters(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match=fragment):
        FrontierDetector(**kwargs)


def test_the_map_border_makes_no_frontier() -> None:
    """Free cells on the map's edge, next to window cells off the map, are not
    frontiers: there is nothing to explore beyond the map."""
    world = GridMap(np.zeros((40, 40), dtype=bool), 0.5, start=(1.0, 1.0))
    local = LocalMap(world, size=20.0, risk_noise=0.0)  # overhangs the map's corner
    r0, c0 = local.corner
    inside = np.zeros_like(local.state, dtype=bool)
    inside[max(0, -r0) :, max(0, -c0) :] = True
    local.state[inside] = FREE
    assert not FrontierDetector().update(local).any()
