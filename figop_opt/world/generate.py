"""Seeded generators of true worlds: ``maze``, ``subway``, ``station``, ``mine`` and
``cave``.

Each returns a :class:`~figop_opt.world.grid.GridMap` whose free space is one connected
region (anything not joined to the largest region is filled in), with the start in it;
same arguments, same map (:meth:`GridMap.digest`).

True traversal risk (:func:`terrain_risk`), after STEP (Fan et al. 2021), whose risk
the paper's local planner minimises: "mobility stressing features in the environment,
such as obstacles, slopes, and ground roughness" (the paper, Section IV-A).  Each world
has three sources, combined as independent hazards (``1 - prod(1 - r_k)``):

- **near walls**: collision risk ``wall * exp(-d / WALL_DECAY)`` at a clearance ``d``
  (m) from the nearest wall, the same in every world (0.5 at the wall, 0.07 a metre
  away: a robot about 0.7 m wide, the paper's Husky, brushes the wall within 0.35 m);
- **rough patches**: a smooth random field of correlation length ``ROUGH_LENGTH``
  (3 m), its top share ``patches`` of the free area rough, up to risk ``rough`` at a
  patch's core (rubble, puddles, cables, uneven floor);
- **steps and slopes** where the map has them: the subway's stairwells.

The terrain's draws come after the geometry's, so a world's geometry is the same with
``terrain=False`` (the worlds of generator version 1, the ``-v1`` sets).  Per world,
from what the paper says of it and physical sense (fixed before any mission study was
run on it):

==========================================================  ============  =======  ===============
world                                                       rough (peak)  patches  steps
==========================================================  ============  =======  ===============
maze ("a large irregular network of passages", simulated)   0.4           10 %     none
subway, station (indoor floors: debris, cables)             0.3           5 %      stairwells 0.3
mine (rubble, uneven floor; the paper's Fig. 6b mine)       0.6           25 %     none
cave (natural floor)                                        0.6           30 %     none
==========================================================  ============  =======  ===============
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from figop_opt._random import as_generator
from figop_opt.world import _portable as portable
from figop_opt.world.grid import EIGHT, GridMap, check_cells

__all__ = [
    "GENERATORS",
    "GENERATOR_VERSION",
    "ROUGH_LENGTH",
    "WALL_DECAY",
    "WALL_RISK",
    "cave",
    "maze",
    "mine",
    "station",
    "subway",
    "terrain_risk",
]

#: Bumped whenever a generator's output for the same arguments changes (2: the terrain
#: risk; the default ``subway`` is the paper's size, the former one is ``station``).
GENERATOR_VERSION = 2

#: Collision risk at a wall, and the clearance (m) over which it falls by ``e``.
WALL_RISK, WALL_DECAY = 0.5, 0.5
#: Correlation length (m) of the rough patches.
ROUGH_LENGTH = 3.0


def terrain_risk(
    free: np.ndarray,
    resolution: float,
    rng: np.random.Generator,
    *,
    rough: float,
    patches: float,
    base: np.ndarray | None = None,
) -> np.ndarray:
    """True risk on a free-space mask: walls, rough patches and ``base`` (steps, slopes)
    combined as independent hazards (see the module docstring); 0 on occupied cells.

    Parameters
    ----------
    free
        Free-space mask.
    resolution
        Metres per cell.
    rng
        The generator's random stream (drawn from after the geometry).
    rough
        Peak risk of a rough patch, in [0, 1].
    patches
        Share of the free area that is rough, in [0, 1).
    base
        Risk already on the map (stairwells), or None.

    Raises
    ------
    ValueError
        Naming a bad ``rough`` or ``patches``.
    """
    _fraction("rough", rough)
    _fraction("patches", patches, top=False)
    clearance = ndimage.distance_transform_edt(free) * resolution - resolution / 2
    wall = WALL_RISK * portable.exp(-np.maximum(clearance, 0.0) / WALL_DECAY)
    field = portable.gaussian_filter(
        rng.standard_normal(free.shape), sigma=ROUGH_LENGTH / resolution, mode="reflect"
    )
    patch = np.zeros(free.shape)
    if patches > 0 and rough > 0 and free.any():
        cut = float(np.quantile(field[free], 1.0 - patches))
        top = float(field[free].max())
        # Zero at a patch's rim, the peak from halfway to its core on.
        span = max((top - cut) / 2.0, 1e-12)
        patch = rough * np.clip((field - cut) / span, 0.0, 1.0)
    risk = 1.0 - (1.0 - wall) * (1.0 - patch)
    if base is not None:
        risk = 1.0 - (1.0 - risk) * (1.0 - base)
    out: np.ndarray = np.where(free, np.clip(risk, 0.0, 1.0), 0.0)
    return out


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be > 0 and finite, got {value!r}")
    return v


def _fraction(name: str, value: float, *, top: bool = True, bottom: bool = True) -> float:
    """``value`` checked to lie in [0, 1] (``top=False``: [0, 1); ``bottom=False``:
    (0, 1)), else a ValueError naming ``name`` (a TypeError for no number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    v = float(value)
    low_ok = v >= 0 if bottom else v > 0
    high_ok = v <= 1 if top else v < 1
    if not (low_ok and high_ok):
        span = ("[" if bottom else "(") + "0, 1" + ("]" if top else ")")
        raise ValueError(f"{name} must be in {span}, got {value!r}")
    return v


def _keep_largest(free: np.ndarray) -> np.ndarray:
    labels, count = ndimage.label(free, structure=EIGHT)
    if count == 0:
        return free
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    out: np.ndarray = labels == int(np.argmax(sizes))
    return out


class _MazeGrid:
    """A maze's cells: ``ny x nx`` corridor squares of ``c`` cells, walls of ``w``."""

    def __init__(self, c: int, w: int, ny: int, nx: int, risk: float) -> None:
        self.c, self.w, self.ny, self.nx, self.top_risk = c, w, ny, nx, risk
        self.pitch = c + w
        rows, cols = ny * self.pitch + w, nx * self.pitch + w
        self.free = np.zeros((rows, cols), dtype=bool)
        self.risk = np.zeros((rows, cols))

    def open_cell(self, rng: np.random.Generator, i: int, j: int) -> None:
        c, r, q = self.c, self.w + i * self.pitch, self.w + j * self.pitch
        self.free[r : r + c, q : q + c] = True
        self.risk[r : r + c, q : q + c] = rng.uniform(0, self.top_risk) if self.top_risk else 0.0

    def open_between(self, i: int, j: int, i2: int, j2: int) -> None:
        c, pitch = self.c, self.pitch
        r, q = self.w + min(i, i2) * pitch, self.w + min(j, j2) * pitch
        if i != i2:
            self.free[r + c : r + pitch, q : q + c] = True
        else:
            self.free[r : r + c, q + c : q + pitch] = True

    def carve(self, rng: np.random.Generator, loops: float) -> None:
        """A depth-first spanning tree of the squares, then each wall between two
        neighbours opened with probability ``loops``."""
        ny, nx = self.ny, self.nx
        seen = np.zeros((ny, nx), dtype=bool)
        stack = [(int(rng.integers(ny)), int(rng.integers(nx)))]
        seen[stack[0]] = True
        self.open_cell(rng, *stack[0])
        while stack:
            i, j = stack[-1]
            nbrs = [
                (i + di, j + dj)
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < ny and 0 <= j + dj < nx and not seen[i + di, j + dj]
            ]
            if not nbrs:
                stack.pop()
                continue
            i2, j2 = nbrs[int(rng.integers(len(nbrs)))]
            seen[i2, j2] = True
            self.open_cell(rng, i2, j2)
            self.open_between(i, j, i2, j2)
            stack.append((i2, j2))
        for i in range(ny):
            for j in range(nx):
                for i2, j2 in ((i + 1, j), (i, j + 1)):
                    if i2 < ny and j2 < nx and rng.random() < loops:
                        self.open_between(i, j, i2, j2)


def maze(
    seed: int | np.random.Generator = 0,
    *,
    size: tuple[float, float] = (100.0, 100.0),
    corridor: float = 3.0,
    wall: float = 1.0,
    loops: float = 0.08,
    resolution: float = 0.2,
    risk: float = 0.0,
    terrain: bool = True,
) -> GridMap:
    """A large irregular maze: a random spanning tree of passages (long branches, by a
    depth-first carve), with a share ``loops`` of extra openings that close loops.

    Parameters
    ----------
    seed
        Seed or generator.
    size
        Width and height in metres (default 100 x 100 m, the paper's maze).
    corridor
        Corridor width in metres (every passage is at least this wide).
    wall
        Wall thickness in metres.
    loops
        Share of the remaining walls between adjacent passages that are opened.
    resolution
        Metres per cell.
    risk
        Largest extra traversal risk; each passage segment gets a uniform one in
        [0, risk].
    terrain
        Add the terrain risk (walls, rough patches: :func:`terrain_risk`).

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """
    rng = as_generator(seed)
    width, height = (_positive("size", v) for v in size)
    cw, ww, res = (
        _positive("corridor", corridor),
        _positive("wall", wall),
        _positive("resolution", resolution),
    )
    check_cells(height / res, width / res, f"resolution {resolution!r}")
    _fraction("loops", loops)
    _fraction("risk", risk)
    c = max(1, math.ceil(cw / res))  # corridor cells
    w = max(1, math.ceil(ww / res))  # wall cells
    pitch = c + w
    nx, ny = int((width / res - w) // pitch), int((height / res - w) // pitch)
    if nx < 2 or ny < 2:
        raise ValueError(f"size {size!r} is too small for corridor {cw} m and wall {ww} m")
    grid = _MazeGrid(c, w, ny, nx, risk)
    grid.carve(rng, loops)
    free, riskmap = grid.free, grid.risk
    free = _keep_largest(free)
    riskmap = np.where(free, riskmap, 0.0)
    if terrain:
        riskmap = terrain_risk(free, res, rng, rough=0.4, patches=0.1, base=riskmap)
    return GridMap(
        ~free,
        res,
        risk=riskmap,
        name="maze",
        meta={
            "generator": "maze",
            "version": GENERATOR_VERSION if terrain else 1,
            "size": [width, height],
            "corridor": cw,
            "wall": ww,
            "loops": loops,
        },
    )


def cave(
    seed: int | np.random.Generator = 0,
    *,
    size: tuple[float, float] = (80.0, 80.0),
    fill: float = 0.45,
    steps: int = 5,
    cell: float = 1.0,
    resolution: float = 0.2,
    terrain: bool = True,
) -> GridMap:
    """Cellular-automaton caverns: rock drawn with probability ``fill`` on a lattice of
    ``cell`` metres, smoothed ``steps`` times (a cell becomes rock with at least five
    rock neighbours of nine), the largest cavern kept, then upscaled to ``resolution``.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """
    rng = as_generator(seed)
    width, height = (_positive("size", v) for v in size)
    res, cm = _positive("resolution", resolution), _positive("cell", cell)
    check_cells(height / res, width / res, f"resolution {resolution!r}")
    _fraction("fill", fill, top=False, bottom=False)
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps!r}")
    nx, ny = max(3, round(width / cm)), max(3, round(height / cm))
    rock = rng.random((ny, nx)) < fill
    for _ in range(int(steps)):
        count = ndimage.convolve(
            rock.astype(int), np.ones((3, 3), dtype=int), mode="constant", cval=1
        )
        rock = count >= 5
    rock[0, :] = rock[-1, :] = rock[:, 0] = rock[:, -1] = True
    free = _keep_largest(~rock)
    if not free.any():
        raise ValueError(f"fill {fill!r} left no cavern; lower it")
    k = max(1, round(cm / res))
    fine = np.kron(free, np.ones((k, k), dtype=bool))
    riskmap = terrain_risk(fine, res, rng, rough=0.6, patches=0.3) if terrain else None
    return GridMap(
        ~fine,
        res,
        risk=riskmap,
        name="cave",
        meta={
            "generator": "cave",
            "version": GENERATOR_VERSION if terrain else 1,
            "size": [width, height],
            "fill": fill,
        },
    )


def mine(
    seed: int | np.random.Generator = 0,
    *,
    size: tuple[float, float] = (150.0, 90.0),
    drift: float = 5.0,
    pillar: float = 10.0,
    roughness: float = 0.8,
    collapsed: float = 0.1,
    resolution: float = 0.2,
    terrain: bool = True,
) -> GridMap:
    """A room-and-pillar mine: a lattice of rock pillars whose gaps are the drifts
    (along x) and crosscuts (along y), pillar sizes jittered by up to 20 %, walls made
    irregular by eroding the rock up to ``roughness`` metres with smooth noise (so no
    passage is narrower than ``drift``), and a share ``collapsed`` of the passages
    between neighbouring pillars blocked by rock falls; with ``terrain``, the terrain
    risk (:func:`terrain_risk`).

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """
    rng = as_generator(seed)
    width, height = (_positive("size", v) for v in size)
    dw, pw, res = (
        _positive("drift", drift),
        _positive("pillar", pillar),
        _positive("resolution", resolution),
    )
    check_cells(height / res, width / res, f"resolution {resolution!r}")
    if not 0 <= roughness <= dw:
        raise ValueError(f"roughness must be in [0, drift], got {roughness!r}")
    _fraction("collapsed", collapsed, top=False)
    pitch = pw + dw
    margin = 2.0 * res  # solid rock around the workings
    nx, ny = int((width - 2 * margin - dw) // pitch), int((height - 2 * margin - dw) // pitch)
    if nx < 1 or ny < 1:
        raise ValueError(f"size {size!r} is too small for pillar {pw} m and drift {dw} m")
    rows, cols = math.ceil(height / res), math.ceil(width / res)
    y, x = (np.arange(rows) + 0.5) * res, (np.arange(cols) + 0.5) * res
    inner = (x[None, :] > margin) & (x[None, :] < margin + dw + nx * pitch)
    inner = inner & (y[:, None] > margin) & (y[:, None] < margin + dw + ny * pitch)
    rock = ~inner

    def centre(i: int, j: int) -> tuple[float, float]:
        return margin + dw + j * pitch + pw / 2, margin + dw + i * pitch + pw / 2

    for i in range(ny):
        for j in range(nx):
            cx, cy = centre(i, j)
            hx, hy = (pw / 2) * rng.uniform(0.8, 1.0, 2)
            rock |= (np.abs(x[None, :] - cx) <= hx) & (np.abs(y[:, None] - cy) <= hy)
    # Rock falls: close some passages between neighbouring pillars.
    for i in range(ny):
        for j in range(nx):
            cx, cy = centre(i, j)
            if j + 1 < nx and rng.random() < collapsed:
                gx = cx + pitch / 2
                rock |= (np.abs(x[None, :] - gx) <= pitch / 2) & (np.abs(y[:, None] - cy) <= pw / 4)
            if i + 1 < ny and rng.random() < collapsed:
                gy = cy + pitch / 2
                rock |= (np.abs(y[:, None] - gy) <= pitch / 2) & (np.abs(x[None, :] - cx) <= pw / 4)
    if roughness > 0:
        depth = ndimage.distance_transform_edt(rock) * res  # into the rock
        noise = portable.gaussian_filter(rng.random((rows, cols)), sigma=max(1.0, 1.5 / res))
        noise = (noise - noise.min()) / max(float(np.ptp(noise)), 1e-12)
        rock &= depth > roughness * noise  # erode only: passages get wider, never narrower
    rock[0, :] = rock[-1, :] = rock[:, 0] = rock[:, -1] = True
    free = _keep_largest(~rock)
    riskmap = terrain_risk(free, res, rng, rough=0.6, patches=0.25) if terrain else None
    return GridMap(
        ~free,
        res,
        risk=riskmap,
        name="mine",
        meta={
            "generator": "mine",
            "version": GENERATOR_VERSION if terrain else 1,
            "size": [width, height],
            "drift": dw,
            "pillar": pw,
            "roughness": roughness,
            "collapsed": collapsed,
        },
    )


def _chamfered(free: np.ndarray, r0: int, r1: int, c0: int, c1: int, cut: int) -> None:
    """Open the rectangle rows [r0, r1), cols [c0, c1) with its corners cut at 45 degrees
    by ``cut`` cells (an octagonal room: obtuse corners only)."""
    rr, cc = np.ogrid[r0:r1, c0:c1]
    d = np.minimum.reduce(
        [
            (rr - r0) + (cc - c0),
            (rr - r0) + (c1 - 1 - cc),
            (r1 - 1 - rr) + (cc - c0),
            (r1 - 1 - rr) + (c1 - 1 - cc),
        ]
    )
    free[r0:r1, c0:c1] |= d >= cut


#: The default subway's size (m): about 2,000 m^2 reachable (1,990 on average over seeds
#: 0-5), what the paper's Table I implies: a coverage rate of 163.7 m^2/min over the 12.07
#: min to 95 % is 1,976 m^2 of footprint at 95 %, so about 2,050 m^2 in all.
SUBWAY_SIZE = (70.0, 62.0)
#: The larger station (5,831 m^2 reachable at seed 0) that was the default subway of
#: generator version 1.
STATION_SIZE = (150.0, 80.0)


def subway(
    seed: int | np.random.Generator = 0,
    *,
    size: tuple[float, float] = SUBWAY_SIZE,
    corridor: float = 3.0,
    platform: float = 8.0,
    pillar: float = 1.0,
    stairs_risk: float = 0.3,
    resolution: float = 0.2,
    terrain: bool = True,
) -> GridMap:
    """The paper's simulated subway: a station of interconnected polygonal rooms of
    about 2,000 m^2 (:data:`SUBWAY_SIZE`); :func:`station` with a smaller ``size``.

    See :func:`station` for the layout and the parameters.
    """
    return _station(
        seed,
        size=size,
        corridor=corridor,
        platform=platform,
        pillar=pillar,
        stairs_risk=stairs_risk,
        resolution=resolution,
        terrain=terrain,
        name="subway",
    )


def station(
    seed: int | np.random.Generator = 0,
    *,
    size: tuple[float, float] = STATION_SIZE,
    corridor: float = 3.0,
    platform: float = 8.0,
    pillar: float = 1.0,
    stairs_risk: float = 0.3,
    resolution: float = 0.2,
    terrain: bool = True,
) -> GridMap:
    """A subway station of interconnected polygonal rooms.

    Two side platforms (with a row of pillars each) run along the station on either
    side of the track bed and are joined by cross passages at both ends of the tracks.
    Above them, one concourse per 75 m of length (an octagonal hall with its own
    pillars) is reached from the upper platform by two dog-leg stairwells (traversal risk
    ``stairs_risk``: the steps are the rough ground of the paper's local planner) and
    opens onto a long mezzanine corridor; ticket halls, service rooms and exits of random
    size hang below and above that corridor behind doors ``corridor`` wide.  The robot
    starts on the lower platform.

    Parameters
    ----------
    seed
        Seed or generator.
    size
        Length and depth in metres (default 150 x 80 m; ``subway`` is the paper's size).
    corridor
        Width of every corridor, door and stairwell, and the least clearance around
        pillars (m).
    platform
        Platform width (m), at least ``2 * corridor + pillar``.
    pillar
        Side of the square pillars (m).
    stairs_risk
        Traversal risk in [0, 1] on the stairwells.
    resolution
        Metres per cell.
    terrain
        Add the terrain risk (walls, rough patches: :func:`terrain_risk`); with False,
        the station of generator version 1.

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """
    return _station(
        seed,
        size=size,
        corridor=corridor,
        platform=platform,
        pillar=pillar,
        stairs_risk=stairs_risk,
        resolution=resolution,
        terrain=terrain,
        name="station",
    )


@dataclass(frozen=True)
class _StationLayout:
    """A station's rows and columns, in cells, from the bottom: margin, platform A,
    tracks, platform B, stairs, the mezzanine corridor, rooms above it, margin."""

    res: float
    c: int
    m: int
    wall: int
    p: int
    pil: int
    rows: int
    cols: int
    a0: int
    a1: int
    b0: int
    b1: int
    mezz0: int
    stair_min: int

    def cells(self, metres: float) -> int:
        """Cells that ``metres`` take (at least one)."""
        return max(1, math.ceil(metres / self.res))

    @classmethod
    def of(
        cls,
        res: float,
        cw: float,
        pw: float,
        pl: float,
        height: float,
        width: float,
        size: tuple[float, float],
    ) -> _StationLayout:
        """The layout, or a ValueError when ``size`` is too small for a station."""

        def cells(metres: float) -> int:
            return max(1, math.ceil(metres / res))

        c, m, track = cells(cw), cells(2.0), cells(12.0)
        p, pil, upper_rooms = cells(pw), cells(pl), cells(10.0)
        rows, cols = math.ceil(height / res), math.ceil(width / res)
        a0, a1 = m, m + p
        b0, b1 = a1 + track, a1 + track + p
        mezz0 = rows - m - upper_rooms - c
        stair_min = cells(6.0)
        if cols < 2 * m + cells(40.0) or mezz0 - b1 < stair_min + cells(10.0):
            least = (
                (2 * m + cells(40.0)) * res,
                (2 * m + 2 * p + track + stair_min + cells(10.0) + c + upper_rooms) * res,
            )
            raise ValueError(
                f"size {size!r} is too small for a station: at least {least[0]:g} x {least[1]:g} m"
            )
        return cls(res, c, m, cells(0.6), p, pil, rows, cols, a0, a1, b0, b1, mezz0, stair_min)


def _platforms(free: np.ndarray, lay: _StationLayout) -> None:
    """Both platforms, joined around both ends of the track bed, with their pillars, and
    the mezzanine corridor along the whole station."""
    m, c, p, pil, cols = lay.m, lay.c, lay.p, lay.pil, lay.cols
    free[lay.a0 : lay.a1, m : cols - m] = True
    free[lay.b0 : lay.b1, m : cols - m] = True
    free[lay.a0 : lay.b1, m : m + c + 1] = True
    free[lay.a0 : lay.b1, cols - m - c - 1 : cols - m] = True
    spacing = lay.cells(8.0)
    for r0 in (lay.a0, lay.b0):
        pr = r0 + (p - pil) // 2
        for q in range(m + c + 1 + spacing // 2, cols - m - c - 1 - pil, spacing):
            free[pr : pr + pil, q : q + pil] = False
    free[lay.mezz0 : lay.mezz0 + c, m : cols - m] = True


def _concourses(
    free: np.ndarray,
    risk: np.ndarray,
    rng: np.random.Generator,
    lay: _StationLayout,
    width: float,
    stairs_risk: float,
) -> list[tuple[int, int]]:
    """Concourses with pillars and stairwells down to platform B (the stairs' risk);
    the column spans of the halls."""
    cells, c, m, pil, b1, mezz0 = lay.cells, lay.c, lay.m, lay.pil, lay.b1, lay.mezz0
    count = max(1, round(width / 75.0))
    slot = (lay.cols - 2 * m) / count
    halls: list[tuple[int, int]] = []
    for k in range(count):
        hw = cells(float(rng.uniform(30.0, 42.0)))
        hw = min(hw, int(slot) - 2 * cells(4.0))
        centre = m + int((k + 0.5) * slot)
        q0, q1 = centre - hw // 2, centre + hw // 2
        h0 = b1 + lay.stair_min + int(rng.integers(0, cells(4.0) + 1))
        hcut = cells(float(rng.uniform(2.0, 5.0)))
        _chamfered(free, h0, mezz0 + c, q0, q1, hcut)
        halls.append((q0, q1))
        for pq in range(q0 + c + pil, q1 - c - 2 * pil, cells(10.0)):  # hall pillars
            for pr in range(h0 + c + pil, mezz0 - c - pil, cells(10.0)):
                if free[pr - c - 1 : pr + pil + c + 1, pq - c - 1 : pq + pil + c + 1].all():
                    free[pr : pr + pil, pq : pq + pil] = False
        for side in (0, 1):
            inset = hcut + cells(float(rng.uniform(1.0, 4.0)))
            q = q0 + inset if side == 0 else q1 - inset - c
            mid = (b1 + h0) // 2
            jog = cells(float(rng.uniform(3.0, 6.0))) * (1 if side == 0 else -1)
            seg = [
                (mid, h0 + 1, q, q + c),
                (b1 - 1, mid + c, q + jog, q + jog + c),
                (mid, mid + c, min(q, q + jog), max(q, q + jog) + c),
            ]
            for r0, r1, s0, s1 in seg:
                free[r0:r1, s0:s1] = True
                risk[r0:r1, s0:s1] = stairs_risk
    return halls


def _rooms(
    free: np.ndarray,
    rng: np.random.Generator,
    lay: _StationLayout,
    halls: list[tuple[int, int]],
    below: bool,
) -> None:
    """Rooms below (or above) the mezzanine, outside the halls, each behind one door."""
    cells, c, m, wall, cols, mezz0 = lay.cells, lay.c, lay.m, lay.wall, lay.cols, lay.mezz0
    q = m + int(rng.integers(0, cells(3.0) + 1))
    while q < cols - m - cells(8.0):
        rw = cells(float(rng.uniform(8.0, 16.0)))
        q1 = min(q + rw, cols - m)
        if any(q < h1 + wall and q1 > h0 - wall for h0, h1 in halls):
            q = max(h1 for h0, h1 in halls if q < h1 + wall and q1 > h0 - wall) + wall
            continue
        if below:
            depth = cells(float(rng.uniform(6.0, 14.0)))
            r1 = mezz0 - wall
            r0 = max(lay.b1 + wall + c, r1 - depth)
        else:
            r0 = mezz0 + c + wall
            r1 = lay.rows - m
        cut = cells(float(rng.uniform(0.0, 2.5)))
        if q1 - q >= 2 * (c + cut) and r1 - r0 >= 2 * (c + cut):
            _chamfered(free, r0, r1, q, q1, cut)
            door = q + cut + int(rng.integers(0, q1 - q - 2 * cut - c + 1))
            free[(r1 if below else mezz0 + c) : (mezz0 if below else r0), door : door + c] = True
        q = q1 + wall + int(rng.integers(0, cells(3.0) + 1))


def _station(
    seed: int | np.random.Generator,
    *,
    size: tuple[float, float],
    corridor: float,
    platform: float,
    pillar: float,
    stairs_risk: float,
    resolution: float,
    terrain: bool,
    name: str,
) -> GridMap:
    rng = as_generator(seed)
    width, height = (_positive("size", v) for v in size)
    cw, pw, pl, res = (
        _positive("corridor", corridor),
        _positive("platform", platform),
        _positive("pillar", pillar),
        _positive("resolution", resolution),
    )
    check_cells(height / res, width / res, f"resolution {resolution!r}")
    if pw < 2 * cw + pl:
        raise ValueError(
            f"platform must be >= 2 * corridor + pillar = {2 * cw + pl}, got {platform!r}"
        )
    _fraction("stairs_risk", stairs_risk)

    lay = _StationLayout.of(res, cw, pw, pl, height, width, size)
    free = np.zeros((lay.rows, lay.cols), dtype=bool)
    risk = np.zeros((lay.rows, lay.cols))
    _platforms(free, lay)
    halls = _concourses(free, risk, rng, lay, width, stairs_risk)
    for below in (True, False):
        _rooms(free, rng, lay, halls, below)
    free = _keep_largest(free)
    # The start: a random free cell of platform A, beside its pillars.
    sr = lay.a0 + (lay.p - lay.pil) // 2 - lay.c // 2 - 1
    sc = int(rng.choice(np.flatnonzero(free[sr, :])))
    start = ((sc + 0.5) * res, (sr + 0.5) * res)
    risk = np.where(free, risk, 0.0)
    if terrain:
        risk = terrain_risk(free, res, rng, rough=0.3, patches=0.05, base=risk)
    # Version 1 named both the station and its generator "subway".
    label = name if terrain else "subway"
    return GridMap(
        ~free,
        res,
        risk=risk,
        start=start,
        name=label,
        meta={
            "generator": label,
            "version": GENERATOR_VERSION if terrain else 1,
            "size": [width, height],
            "corridor": cw,
            "platform": pw,
            "pillar": pl,
            "stairs_risk": stairs_risk,
        },
    )


#: The generators by name, as the command line and the mission study take them.
GENERATORS: dict[str, Callable[..., GridMap]] = {
    "maze": maze,
    "subway": subway,
    "station": station,
    "mine": mine,
    "cave": cave,
}
