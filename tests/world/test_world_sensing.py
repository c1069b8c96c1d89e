"""The LiDAR: rays stop at walls, nothing beyond r_sense counts, long-range evidence is
kept apart, coverage only grows, bad parameters are refused."""

from __future__ import annotations

import numpy as np
import pytest

from figop_opt.world import Coverage, GridMap, Lidar, maze


def _room(walls: list[tuple[slice, slice]], shape: tuple[int, int] = (60, 60)) -> GridMap:
    occ = np.zeros(shape, dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for rs, cs in walls:
        occ[rs, cs] = True
    return GridMap(occ, 0.5, start=(5.25, 15.25))


def test_rays_never_pass_through_a_wall() -> None:
    """A full-height wall at x = 10 m: nothing behind it is seen, the wall itself is."""
    g = _room([(slice(None), slice(20, 21))])
    scan = Lidar(r_sense=25.0, r_long=40.0, angle_step=0.5).scan(g, 5.25, 15.25)
    assert not scan.free[:, 21:].any() and not scan.long_free[:, 21:].any()
    assert not scan.occupied[:, 22:].any()
    assert scan.occupied[:, 20].sum() > 20
    assert not (scan.free & g.occupied).any()


def test_diagonal_wall_blocks_too() -> None:
    """A one-cell-thick diagonal wall (8-connected) is not leaked through."""
    walls = [(slice(i, i + 1), slice(i, i + 1)) for i in range(60)]
    g = _room(walls)
    scan = Lidar(r_sense=40.0, r_long=40.0, angle_step=0.25).scan(g, 5.25, 15.25)
    rows, cols = np.nonzero(scan.free)
    assert (rows > cols).all()  # everything seen is on the robot's side of the diagonal


def test_nothing_beyond_r_sense_counts() -> None:
    """Free cells seen lie within r_sense (plus one cell); farther ones are long-range."""
    g = GridMap(np.zeros((200, 200), dtype=bool), 0.2)
    lidar = Lidar(r_sense=5.0, r_long=12.0)
    x, y = g.start
    scan = lidar.scan(g, x, y)
    rows, cols = np.nonzero(scan.free)
    cx, cy = g.origin[0] + (cols + 0.5) * 0.2, g.origin[1] + (rows + 0.5) * 0.2
    assert np.hypot(cx - x, cy - y).max() <= 5.0 + 0.2 * np.sqrt(2)
    rows, cols = np.nonzero(scan.long_free)
    d = np.hypot(g.origin[0] + (cols + 0.5) * 0.2 - x, g.origin[1] + (rows + 0.5) * 0.2 - y)
    assert d.min() >= 5.0 - 0.2 and d.max() <= 12.0 + 0.3
    assert not (scan.free & scan.long_free).any()


def test_coverage_grows_monotonically() -> None:
    """Along a walk through a maze, coverage never shrinks and only free or hit cells
    count."""
    g = maze(0, size=(40.0, 40.0))
    lidar = Lidar(r_sense=6.0)
    cov = Coverage(g)
    reach = np.argwhere(g.reachable())
    last = 0.0
    for row, col in reach[:: max(1, len(reach) // 15)]:
        scan = lidar.scan(g, *g.centre_of(int(row), int(col)))
        area = cov.add(scan)
        assert area >= last
        last = area
    assert cov.free_area <= g.reachable_area() + 1e-9
    assert cov.free_area > 0


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"r_sense": 0.0}, "r_sense must be > 0"),
        ({"r_sense": -2.0}, "r_sense must be > 0"),
        ({"r_long": 5.0}, "r_long must be >= r_sense"),
        ({"angle_step": 0.0}, "angle_step must be > 0"),
        ({"angle_step": 120.0}, "angle_step must be at most 90"),
    ],
)
def test_bad_lidar_parameters(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match=fragment):
        Lidar(**kwargs)


def test_scan_from_a_wall_is_refused() -> None:
    """Scanning from inside a wall or off the map is a ValueError."""
    g = _room([])
    with pytest.raises(ValueError, match="outside the map or in a wall"):
        Lidar().scan(g, 0.1, 0.1)
    with pytest.raises(ValueError, match="outside the map or in a wall"):
        Lidar().scan(g, -5.0, 3.0)
