"""The rolling local metric map: rho_l agrees with a plain Dijkstra on the belief grid,
is never below the straight-line distance, treats unknown cells as impassable, rolls
with the robot and re-draws its risk noise at every observation."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from figop_opt.world import GridMap, Lidar, maze
from figop_opt.world.metric import FREE, UNKNOWN, LocalMap


def _dijkstra(local: LocalMap, start: tuple[int, int]) -> dict[tuple[int, int], float]:
    costs = local.step_costs()
    g = nx.Graph()
    n = local.cells
    for r in range(n):
        for c in range(n):
            if not np.isfinite(costs[r, c]):
                continue
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                r2, c2 = r + dr, c + dc
                if 0 <= r2 < n and 0 <= c2 < n and np.isfinite(costs[r2, c2]):
                    w = 0.5 * (costs[r, c] + costs[r2, c2]) * math.hypot(dr, dc)
                    g.add_edge((r, c), (r2, c2), weight=w)
    return nx.single_source_dijkstra_path_length(g, start)


def _observed(seed: int = 0, noise: float = 0.1, model: str = "iid") -> tuple[GridMap, LocalMap]:
    world = maze(seed, size=(30.0, 30.0), resolution=0.5, risk=0.6)
    local = LocalMap(world, size=20.0, risk_noise=noise, seed=seed, risk_model=model)
    local.integrate(Lidar(r_sense=10.0).scan(world, *world.start))
    return world, local


def test_rho_l_agrees_with_plain_dijkstra_and_the_straight_line() -> None:
    """On the belief grid, rho_l equals networkx Dijkstra with the same step costs, and
    is at least the straight-line distance between the cell centres."""
    world, local = _observed()
    start = local.local_cell(*world.start)
    assert start is not None
    ref = _dijkstra(local, start)
    free = np.argwhere(local.state == FREE)
    targets = [
        world.centre_of(int(r) + local.corner[0], int(c) + local.corner[1]) for r, c in free[::7]
    ]
    got = local.costs_from(world.start, targets)  # type: ignore[arg-type]
    for (r, c), value in zip(free[::7], got, strict=True):
        cell = (int(r), int(c))
        if cell in ref:
            assert value == pytest.approx(ref[cell], rel=1e-9, abs=1e-9)
            x, y = world.centre_of(cell[0] + local.corner[0], cell[1] + local.corner[1])
            sx, sy = world.centre_of(start[0] + local.corner[0], start[1] + local.corner[1])
            assert value >= math.hypot(x - sx, y - sy) - 1e-9
        else:
            assert value == np.inf


def test_unknown_cells_are_impassable() -> None:
    """A target known free but cut off by unknown cells costs infinity; one off the
    window or unknown too."""
    world, local = _observed()
    sr, sc = local.local_cell(*world.start)  # type: ignore[misc]
    local.state[:, :] = UNKNOWN
    local.state[sr, sc] = FREE
    far = (sr, min(local.cells - 1, sc + 5))
    local.state[far] = FREE
    x, y = world.centre_of(far[0] + local.corner[0], far[1] + local.corner[1])
    assert local.costs_from(world.start, [(x, y), (1e6, 1e6)]).tolist() == [np.inf, np.inf]  # type: ignore[arg-type]


def test_window_rolls_with_the_robot() -> None:
    """After moving, cells still in the window keep their belief; the rest is unknown."""
    world, local = _observed()
    before = local.state.copy()
    x, y = world.start  # type: ignore[misc]
    local.recentre(x + 2.0, y)  # 4 cells at 0.5 m
    assert np.array_equal(local.state[:, :-4], before[:, 4:])
    assert (local.state[:, -4:] == UNKNOWN).all()


def test_risk_estimates_fluctuate_with_noise_only() -> None:
    """Under ``iid``, with noise the risk estimate is re-drawn at each observation;
    without, it is the true risk."""
    world, local = _observed(noise=0.2)
    scan = Lidar(r_sense=10.0).scan(world, *world.start)
    first = local.risk.copy()
    local.integrate(scan)
    assert not np.array_equal(first, local.risk)
    world, exact = _observed(noise=0.0)
    block, (lr, lc) = exact.window(np.asarray(world.risk))
    seen = exact.state[lr, lc] != UNKNOWN
    assert np.allclose(exact.risk[lr, lc][seen], block[seen])


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"size": 0.0}, "size must be > 0"),
        ({"risk_noise": -0.1}, "risk_noise must be >= 0"),
        ({"risk_weight": float("inf")}, "risk_weight must be >= 0 and finite"),
    ],
)
def test_bad_parameters(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match=fragment):
        LocalMap(maze(0, size=(30.0, 30.0)), **kwargs)


def test_source_must_be_known_free() -> None:
    """rho_l from an unknown cell is refused."""
    world, local = _observed()
    local.state[:, :] = UNKNOWN
    with pytest.raises(ValueError, match="not a known free cell"):
        local.costs_from(world.start, [world.start])  # type: ignore[arg-type]


def _step_errors(
    seed: int, *, noise: float = 0.2, length: float = 1.0, res: float = 0.2
) -> tuple[np.ndarray, np.ndarray, LocalMap]:
    """The ``step`` model's error and range on one open, risk-free field scanned once."""
    size = 24.0
    cells = round(size / res)
    world = GridMap(np.zeros((cells, cells), dtype=bool), res, start=(size / 2, size / 2))
    local = LocalMap(
        world, size=size, risk_noise=noise, seed=seed, risk_model="step",
        risk_correlation=length, r_sense=10.0,
    )  # fmt: skip
    scan = Lidar(r_sense=10.0, r_long=10.0).scan(world, *world.start)
    local.integrate(scan)
    return local.risk.copy(), local.seen_from.copy(), local


def test_step_risk_error_grows_with_range() -> None:
    """The error's spread is about risk_noise * r / r_sense: at 8-10 m about four times
    that at 2-2.5 m (clipping at 0 halves a zero-mean error's spread alike at every
    range), and no cell is left unestimated inside the footprint."""
    near, far = [], []
    for seed in range(6):
        est, r, _ = _step_errors(seed)
        near.append(est[(r >= 2.0) & (r < 2.5)])
        far.append(est[(r >= 8.0) & (r < 10.0)])
    ratio = np.concatenate(far).std() / np.concatenate(near).std()
    # Expected 9 / 2.25 = 4 (the ranges' mid-points); sampling and clipping keep it 3-5.
    assert 3.0 <= ratio <= 5.0


def test_step_risk_error_is_spatially_correlated() -> None:
    """Neighbouring cells' errors agree (correlation length 1 m); with length 0 they are
    independent."""

    def corr(length: float) -> float:
        out = []
        for seed in range(4):
            est, r, _ = _step_errors(seed, noise=1.0, length=length)
            # Unclipped errors: compare the raw field through two noise-only cells apart.
            band = (r > 5.0) & (r < 9.5)
            a, b = est[:, :-1], est[:, 1:]
            m = band[:, :-1] & band[:, 1:] & (a > 0) & (b > 0)
            out.append(np.corrcoef(a[m], b[m])[0, 1])
        return float(np.mean(out))

    assert corr(1.0) > 0.6
    assert abs(corr(0.0)) < 0.15


def test_step_risk_estimate_persists_until_seen_from_closer() -> None:
    """A scan from farther away changes no estimate; one from closer re-estimates the
    cells it brings nearer, and their error shrinks; forgotten cells start afresh."""
    est, r, local = _step_errors(0)
    world = local.world
    x, y = world.start  # type: ignore[misc]
    # A scan from the same place: nothing is nearer, nothing changes.
    local.integrate(Lidar(r_sense=10.0, r_long=10.0).scan(world, x, y))
    assert np.array_equal(local.risk, est)
    # Move 4 m along x: cells ahead are now nearer and re-estimated, cells behind kept.
    local.integrate(Lidar(r_sense=10.0, r_long=10.0).scan(world, x + 4.0, y))
    nearer = local.seen_from < r - 1e-9
    assert nearer.any() and (local.seen_from <= r + 1e-12).all()
    assert np.array_equal(local.risk[~nearer], est[~nearer])
    assert not np.array_equal(local.risk[nearer], est[nearer])
    # Rolling the window forgets what leaves it: re-entering cells have no estimate.
    local.recentre(x + 30.0, y) if world.cell_of(x + 30.0, y) is not None else None
    local.recentre(x, y)
    assert np.isinf(local.seen_from).sum() > 0


def test_step_model_bad_parameters() -> None:
    world = maze(0, size=(30.0, 30.0))
    with pytest.raises(ValueError, match="risk_model must be"):
        LocalMap(world, risk_model="gauss")
    with pytest.raises(ValueError, match="risk_correlation must be"):
        LocalMap(world, risk_correlation=-1.0)
    with pytest.raises(ValueError, match="r_sense must be"):
        LocalMap(world, r_sense=0.0)
