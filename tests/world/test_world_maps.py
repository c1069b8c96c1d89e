"""World maps: the GridMap type, the maze and cave generators, and the real-map readers
(every shipped real map loads; malformed files name themselves)."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import DATA, MAPS, RESOLUTION, shipped_maps
from numpy._core._multiarray_umath import __cpu_baseline__
from scipy import ndimage

from figop_opt.io.errors import FormatError
from figop_opt.world import GridMap, cave, load_map, load_pgm, load_ros_map, maze, mine, subway
from figop_opt.world._portable import gaussian_filter, gaussian_kernel
from figop_opt.world.generate import WALL_DECAY, WALL_RISK, station, terrain_risk

BAD = DATA / "bad_maps"


def test_gridmap_coordinates_round_trip() -> None:
    """cell_of and centre_of agree; row 0 is the lowest y."""
    occ = np.zeros((4, 6), dtype=bool)
    g = GridMap(occ, 0.5, origin=(-1.0, 2.0))
    assert g.size_m == (3.0, 2.0)
    assert g.cell_of(*g.centre_of(3, 5)) == (3, 5)
    assert g.cell_of(-1.0, 2.0) == (0, 0)
    assert g.cell_of(-1.01, 2.0) is None
    assert g.centre_of(0, 0) == (-0.75, 2.25)


@pytest.mark.parametrize(
    ("kwargs", "exc", "fragment"),
    [
        ({"resolution": 0.0}, ValueError, "resolution must be > 0"),
        ({"resolution": -1}, ValueError, "resolution"),
        ({"resolution": "1"}, TypeError, "resolution"),
        ({"start": (0.5, 0.5)}, ValueError, "start .* inside a wall"),
        ({"start": (50.0, 0.5)}, ValueError, "start .* outside the map"),
        ({"risk": np.full((3, 3), 2.0)}, ValueError, "risk must be in"),
        ({"risk": np.zeros((2, 2))}, ValueError, "risk must have the map's shape"),
        ({"origin": (0.0, float("nan"))}, ValueError, "origin must be finite"),
    ],
)
def test_gridmap_bad_input(kwargs, exc, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad fields raise errors naming the field and the value."""
    occ = np.zeros((3, 3), dtype=bool)
    occ[0, 0] = True
    args = {"resolution": 1.0, **kwargs}
    with pytest.raises(exc, match=fragment):
        GridMap(occ, **args)


def test_gridmap_needs_free_space_and_is_read_only() -> None:
    """A map without free cells is refused; its arrays cannot be written."""
    with pytest.raises(ValueError, match="no free cell"):
        GridMap(np.ones((2, 2), dtype=bool), 1.0)
    g = GridMap(np.zeros((2, 2), dtype=bool), 1.0)
    with pytest.raises(ValueError):
        g.occupied[0, 0] = True


@pytest.mark.parametrize("make", [maze, subway, cave, mine])
def test_generators_same_seed_same_map(make) -> None:  # type: ignore[no-untyped-def]
    """Same seed, same map (digest); another seed, another map."""
    assert make(3).digest() == make(3).digest()
    assert make(3).digest() != make(4).digest()


@pytest.mark.parametrize("make", [maze, subway, cave, mine])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_generators_connected_with_free_start(make, seed: int) -> None:  # type: ignore[no-untyped-def]
    """The free space is one 8-connected region and the start lies in it."""
    g = make(seed)
    _, count = g.regions()
    assert count == 1
    cell = g.cell_of(*g.start)
    assert cell is not None and not g.occupied[cell]
    assert g.reachable_area() == pytest.approx(g.free.sum() * g.resolution**2)


@pytest.mark.parametrize("corridor", [2.0, 3.0, 5.0])
def test_maze_corridors_at_least_the_requested_width(corridor: float) -> None:
    """Every maze passage is at least ``corridor`` wide (to one cell of rounding)."""
    g = maze(1, size=(60.0, 60.0), corridor=corridor)
    assert g.corridor_width() >= corridor - g.resolution
    assert g.size_m[0] <= 60.0 and g.size_m[1] <= 60.0


@pytest.mark.parametrize("drift", [3.0, 5.0])
def test_mine_drifts_at_least_the_requested_width(drift: float) -> None:
    """Room-and-pillar drifts are at least ``drift`` wide: rough walls only widen them."""
    g = mine(2, size=(80.0, 60.0), drift=drift, roughness=0.5)
    assert g.corridor_width() >= drift - g.resolution


@pytest.mark.parametrize("corridor", [2.0, 3.0, 4.0])
def test_subway_corridors_at_least_the_requested_width(corridor: float) -> None:
    """Every subway corridor, door, stairwell and pillar clearance is at least
    ``corridor`` wide (to one cell of rounding)."""
    g = station(1, corridor=corridor, platform=2 * corridor + 1.5)
    assert g.corridor_width() >= corridor - g.resolution


def test_the_station_is_about_150_by_80_m() -> None:
    """The station is about 150 x 80 m, starts on a platform, has stairwells (risk 0.3;
    without terrain exactly the stairs) and scales to 1 km as one connected station."""
    g = station(0)
    assert 145 <= g.size_m[0] <= 150 and 75 <= g.size_m[1] <= 80
    assert g.meta["generator"] == "station" and g.start[1] < 12.0
    plain = station(0, terrain=False)
    assert plain.meta["generator"] == "subway" and plain.meta["version"] == 1
    assert np.asarray(plain.risk).max() == pytest.approx(0.3)
    assert (plain.occupied == g.occupied).all() and plain.start == g.start
    long = station(0, size=(1000.0, 80.0))
    assert long.regions()[1] == 1 and long.size_m[0] > 990


def test_the_default_subway_is_the_papers_size() -> None:
    """The paper's subway: about 2,000 m^2 reachable (its Table I implies about 2,050),
    on every seed within 15 %, one connected station with stairwells."""
    areas = [subway(s).reachable_area() for s in range(6)]
    assert all(1700 <= a <= 2300 for a in areas), areas
    assert 1900 <= float(np.mean(areas)) <= 2100
    g = subway(0)
    assert g.meta["generator"] == "subway" and g.meta["version"] == 2
    assert g.regions()[1] == 1


@pytest.mark.parametrize("make", [maze, subway, station, mine, cave])
def test_every_world_has_a_terrain_risk_model(make: Any) -> None:
    """Risk near walls (the highest next to them, falling with clearance), rough patches
    away from walls, steps where the map has them; geometry the same without terrain."""
    g, plain = make(3), make(3, terrain=False)
    assert (g.occupied == plain.occupied).all()
    risk = np.asarray(g.risk)
    assert risk.min() >= 0.0 and risk.max() <= 1.0 and (risk[g.occupied] == 0).all()
    clearance = ndimage.distance_transform_edt(g.free) * g.resolution
    by_wall = risk[g.free & (clearance <= g.resolution)]
    assert by_wall.min() >= 0.4  # WALL_RISK at the wall, less half a cell of decay
    # Rough patches: away from the walls (where their risk is under 0.03) some cells are
    # rough, most are not.
    rough = risk[g.free & (clearance > 1.5)] > 0.1
    assert 0.0 < rough.mean() < 0.6
    assert not np.array_equal(risk, np.asarray(plain.risk))


def test_terrain_risk_takes_the_c_librarys_exp_on_every_machine() -> None:
    """The wall risk is ``WALL_RISK * exp(-clearance / WALL_DECAY)`` with the C
    library's ``exp`` to the bit, not numpy's (whose AVX-512 path differs in the last
    bit), so that a world and its published instances are the same on every machine."""
    free = np.zeros((40, 40), dtype=bool)
    free[3:37, 5:33] = True
    risk = terrain_risk(free, 0.1, np.random.default_rng(0), rough=0.0, patches=0.0)
    clearance = ndimage.distance_transform_edt(free) * 0.1 - 0.05
    walls = [WALL_RISK * math.exp(-max(c, 0.0) / WALL_DECAY) for c in clearance[free].tolist()]
    expected = [1.0 - (1.0 - w) * (1.0 - 0.0) for w in walls]  # no patches: the wall's
    assert risk[free].tolist() == expected


_DIGESTS = """
import sys
import numpy as np
from figop_opt.world import _portable
from figop_opt.world.generate import GENERATORS
z = np.random.default_rng(5).standard_normal((64, 80))
blur = _portable.gaussian_filter(z, 7.5, mode="wrap").tobytes().hex()
print(*(GENERATORS[w](s).digest() for w in GENERATORS for s in (0, 1)), blur[:4096])
"""


def test_worlds_have_the_same_bits_without_numpys_cpu_dispatch() -> None:
    """Every generator's world (digest) and the portable Gaussian filter are the same
    bits with numpy's CPU-specific code paths (AVX2, AVX-512) as with its baseline
    alone: what a machine without them would make, so published sets are made again
    byte for byte anywhere."""

    def run(env: dict[str, str]) -> str:
        done = subprocess.run([sys.executable, "-c", _DIGESTS], capture_output=True,
                              text=True, env=env, check=True)  # fmt: skip
        return done.stdout

    env = {k: v for k, v in os.environ.items() if not k.startswith("NPY_")}
    baseline = {**env, "NPY_ENABLE_CPU_FEATURES": " ".join(__cpu_baseline__)}
    assert run(env) == run(baseline)


def test_the_portable_gaussian_filter_is_scipys_to_the_last_bits() -> None:
    z = np.random.default_rng(0).standard_normal((50, 70))
    for sigma in (0.7, 2.5, 15.0):
        for mode in ("reflect", "wrap"):
            ours = gaussian_filter(z, sigma, mode=mode)
            np.testing.assert_allclose(ours, ndimage.gaussian_filter(z, sigma, mode=mode),
                                       rtol=0, atol=1e-14)  # fmt: skip
    kernel = gaussian_kernel(2.0)
    assert len(kernel) == 17 and math.fsum(kernel.tolist()) == pytest.approx(1.0, abs=1e-15)
    assert kernel[8] == 1.0 / math.fsum(math.exp(-i * i / 8.0) for i in range(-8, 9))
    np.testing.assert_array_equal(gaussian_filter(z, 0.0), z)


def test_world_code_takes_exp_and_the_gaussian_filter_from_portable() -> None:
    """numpy's exp, log and power and SciPy's gaussian_filter differ between CPUs in
    the last bit; the world model must not call them (``_portable`` instead)."""
    world = Path(__file__).parents[2] / "figop_opt" / "world"
    banned = re.compile(r"np\.(exp|exp2|expm1|log|log1p|log2|log10|power|tanh|arctan2)\(|"
                        r"gaussian_filter\(")  # fmt: skip
    for path in sorted(world.glob("*.py")):
        if path.name == "_portable.py":
            continue
        for line in path.read_text().splitlines():
            code = line.split("#")[0]
            assert not banned.search(code.replace("portable.gaussian_filter(", "")), (
                f"{path.name}: {line.strip()}"
            )


def test_terrain_risk_refuses_bad_values() -> None:
    rng = np.random.default_rng(0)
    free = np.ones((20, 20), dtype=bool)
    with pytest.raises(ValueError, match="rough must be in"):
        terrain_risk(free, 0.2, rng, rough=1.5, patches=0.1)
    with pytest.raises(ValueError, match="patches must be in"):
        terrain_risk(free, 0.2, rng, rough=0.5, patches=1.0)


def test_maze_default_is_about_100_m() -> None:
    """The default maze is about 100 x 100 m with long passages and some loops."""
    g = maze(0)
    assert 90 <= g.size_m[0] <= 100 and 90 <= g.size_m[1] <= 100
    assert g.meta["generator"] == "maze" and g.meta["version"] >= 1


@pytest.mark.parametrize(
    ("make", "kwargs", "fragment"),
    [
        (maze, {"corridor": -1.0}, "corridor must be > 0"),
        (maze, {"resolution": 0.0}, "resolution must be > 0"),
        (maze, {"size": (5.0, 5.0)}, "too small"),
        (maze, {"loops": 2.0}, "loops must be in"),
        (cave, {"fill": 1.0}, "fill must be in"),
        (mine, {"drift": 0.0}, "drift must be > 0"),
        (mine, {"roughness": 9.0}, "roughness must be in"),
        (mine, {"collapsed": 1.0}, "collapsed must be in"),
        (mine, {"size": (10.0, 10.0)}, "too small"),
        (cave, {"steps": -1}, "steps must be >= 0"),
        (subway, {"corridor": 0.0}, "corridor must be > 0"),
        (subway, {"platform": 5.0}, "platform must be >="),
        (subway, {"stairs_risk": 2.0}, "stairs_risk must be in"),
        (subway, {"size": (30.0, 30.0)}, "too small"),
    ],
)
def test_generator_bad_parameters(make, kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad generator parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match=fragment):
        make(0, **kwargs)


def _write_pgm(path: Path, pixels: np.ndarray) -> None:
    h, w = pixels.shape
    path.write_bytes(
        b"P5\n# made by a test\n%d %d\n255\n" % (w, h) + pixels.astype(np.uint8).tobytes()
    )


def test_pgm_semantics_unknown_is_obstacle_and_rows_flip(tmp_path: Path) -> None:
    """map_server trinary values: 254 free, 0 occupied, 205 unknown = obstacle; the
    image's top row is the map's highest y; negate inverts; the YAML sets resolution and
    origin."""
    px = np.array([[254, 0, 205], [254, 254, 254]])
    _write_pgm(tmp_path / "m.pgm", px)
    g = load_pgm(tmp_path / "m.pgm", 0.5)
    assert g.occupied.tolist() == [[False, False, False], [False, True, True]]
    assert g.meta["unknown_cells"] == 1
    neg = load_pgm(tmp_path / "m.pgm", 0.5, negate=True)
    assert neg.occupied[1, 1] == np.False_ and neg.occupied[0, 0] == np.True_
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.25\norigin: [-1.5, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    r = load_ros_map(tmp_path / "m.yaml")
    assert r.resolution == 0.25 and r.origin == (-1.5, 2.0)
    assert np.array_equal(r.occupied, g.occupied)


@pytest.mark.parametrize("ext", ["png", "bmp", "gif"])
def test_a_map_yaml_may_name_a_png_bmp_or_gif_image(ext: str, tmp_path: Path) -> None:
    """map_server reads any image its library decodes, and ROS maps are often PNGs: the
    same values as a PGM give the same grid (colour as its luminance), and a big image
    is refused from its header, naming the image."""
    from PIL import Image

    px = np.array([[254, 0, 205, 254], [254, 254, 254, 0], [0, 254, 254, 254]], dtype=np.uint8)
    _write_pgm(tmp_path / "m.pgm", px)
    Image.fromarray(px).save(tmp_path / f"m.{ext}")
    Image.fromarray(np.stack([px] * 3, axis=-1)).save(tmp_path / f"rgb.{ext}")
    cfg = "resolution: 0.25\norigin: [-1.5, 2.0, 0.0]\nnegate: 0\n"
    grids = {}
    for image in ("m.pgm", f"m.{ext}", f"rgb.{ext}"):
        (tmp_path / "m.yaml").write_text(f"image: {image}\n{cfg}", encoding="utf-8")
        grids[image] = load_ros_map(tmp_path / "m.yaml")
    want = grids["m.pgm"]
    assert grids[f"m.{ext}"].meta["format"] == ext and want.meta["format"] == "pgm"
    for image, got in grids.items():
        assert np.array_equal(got.occupied, want.occupied), image
        assert got.meta["unknown_cells"] == want.meta["unknown_cells"] == 1
        assert got.resolution == 0.25 and got.origin == (-1.5, 2.0)
    if ext == "png":
        header = (12_000).to_bytes(4, "big") * 2 + bytes([8, 0, 0, 0, 0])
        big = (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header)
               + _png_chunk(b"IDAT", b"") + _png_chunk(b"IEND", b""))  # fmt: skip
        (tmp_path / "big.png").write_bytes(big)
        (tmp_path / "m.yaml").write_text(f"image: big.png\n{cfg}", encoding="utf-8")
        with pytest.raises(FormatError, match=r"big\.png: an image of 12000 x 12000 pixels"):
            load_ros_map(tmp_path / "m.yaml")


def test_map_files_names_a_yamls_image_too(tmp_path: Path) -> None:
    """The files a map is read from, so that no output overwrites one: a YAML and its
    image; a PGM with its YAML beside it, all three (not with a resolution given); any
    other file alone; a YAML that cannot be read alone."""
    from figop_opt.world.loaders import map_files

    _write_pgm(tmp_path / "m.pgm", np.array([[254, 0], [254, 254]]))
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\n", encoding="utf-8")
    y, pgm = str(tmp_path / "m.yaml"), str(tmp_path / "m.pgm")
    assert map_files(y) == [y, pgm]
    assert map_files(pgm) == [pgm, y, pgm]
    assert map_files(pgm, resolution=0.5) == [pgm]
    assert map_files(tmp_path / "x.png") == [str(tmp_path / "x.png")]
    (tmp_path / "bad.yaml").write_text("image: [", encoding="utf-8")
    assert map_files(tmp_path / "bad.yaml") == [str(tmp_path / "bad.yaml")]


def test_a_map_yaml_reads_yaml_1_2_floats_as_numbers(tmp_path: Path) -> None:
    """ROS's yaml-cpp reads ``2.5e-1`` and ``1e1`` as numbers; PyYAML's YAML 1.1 as
    strings: the loader takes YAML 1.2's floats, and a quoted one stays a string."""
    _write_pgm(tmp_path / "m.pgm", np.array([[254, 0, 205], [254, 254, 254]]))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 2.5e-1\norigin: [-15e-1, 1e1, 0]\nnegate: 0\n"
    )
    r = load_ros_map(tmp_path / "m.yaml")
    assert r.resolution == 0.25 and r.origin == (-1.5, 10.0)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: '2.5e-1'\n")
    with pytest.raises(FormatError, match="resolution"):
        load_ros_map(tmp_path / "m.yaml")


@pytest.mark.parametrize("field", ["resolution", "origin", "negate", "occupied_thresh"])
@pytest.mark.parametrize("digits", [400, 5000])
def test_a_map_yaml_integer_past_a_float_is_refused_naming_the_file(
    tmp_path: Path, field: str, digits: int
) -> None:
    """YAML's integers have no size: one of 400 digits (past a float) or 5000 (past
    what Python converts) is a FormatError naming the file, not an OverflowError."""
    _write_pgm(tmp_path / "m.pgm", np.array([[254, 0, 205], [254, 254, 254]]))
    big = "1" + "0" * digits
    values = {"resolution": "0.5", "origin": "[0, 0, 0]", "negate": "0", "occupied_thresh": "0.65"}
    values[field] = f"[{big}, 0, 0]" if field == "origin" else big
    body = "image: m.pgm\n" + "".join(f"{k}: {v}\n" for k, v in values.items())
    (tmp_path / "m.yaml").write_text(body)
    with pytest.raises(FormatError, match=r"m\.yaml") as info:
        load_ros_map(tmp_path / "m.yaml")
    assert field in str(info.value) or digits > 4300


@pytest.mark.parametrize("header", [b"P5\n1%s 2\n255\n", b"P2\n3 2\n1%s\n"])
def test_a_pgm_header_number_of_thousands_of_digits_is_a_short_format_error(
    tmp_path: Path, header: bytes
) -> None:
    """A PGM header's width or maxval of 5,000 digits (past what Python converts) is a
    FormatError naming the file in a short line, not a ValueError without it."""
    (tmp_path / "m.pgm").write_bytes(header % (b"0" * 5000) + b"\x00" * 6)
    with pytest.raises(FormatError, match=r"m\.pgm.*at most 9 digits") as info:
        load_pgm(tmp_path / "m.pgm", 1.0)
    assert len(str(info.value)) < 200


@pytest.mark.parametrize("maxval", [1, 100, 255, 1000, 65535])
def test_pgm_any_maxval_plain_or_binary_scales_to_255(maxval: int, tmp_path: Path) -> None:
    """P2 and P5 at 8 and 16 bits read to the same map_server values (Pillow decodes)."""
    px = np.array([[0, maxval // 2, maxval], [maxval, 0, maxval // 3]])
    wide = ">u2" if maxval > 255 else "u1"
    header = b"%d %d\n%d\n" % (3, 2, maxval)
    (tmp_path / "b.pgm").write_bytes(b"P5\n" + header + px.astype(wide).tobytes())
    (tmp_path / "a.pgm").write_bytes(
        b"P2\n" + header + " ".join(map(str, px.ravel())).encode() + b"\n"
    )
    a = load_pgm(tmp_path / "a.pgm", 1.0)
    b = load_pgm(tmp_path / "b.pgm", 1.0)
    p = (255.0 - px * 255.0 / maxval) / 255.0
    assert np.array_equal(a.occupied, b.occupied)
    assert np.array_equal(np.flipud(a.occupied), ~(p < 0.196))
    (tmp_path / "c.pgm").write_bytes(b"P2\n" + header + b"1 2 x 4 5 6\n")
    with pytest.raises(FormatError, match=r"c\.pgm: bad PGM pixel data"):
        load_pgm(tmp_path / "c.pgm", 1.0)


BAD_FILES = [
    ("bad_magic.pgm", "not a PGM file"),
    ("truncated.pgm", "truncated PGM data"),
    ("bad_header.pgm", "bad PGM header"),
    ("missing_image.yaml", "missing image"),
    ("bad_resolution.yaml", "resolution must be a finite number"),
    ("no_colon.yaml", r"line 3: not YAML: could not find expected ':'"),
    ("short_row.map", "grid row of 2 cells"),
    ("no_height.map", "missing height"),
    ("not_binary.txt", "cells must be 0 or 1"),
    ("ragged.txt", "unequal length"),
    ("garbage.png", "not a readable image"),
]


@pytest.mark.parametrize(("name", "fragment"), BAD_FILES)
def test_malformed_map_files_name_the_file(name: str, fragment: str) -> None:
    """Each malformed map file raises FormatError naming the file and the problem."""
    with pytest.raises(FormatError, match=fragment) as info:
        load_map(BAD / name, resolution=0.05) if name.endswith(".png") else load_map(BAD / name)
    assert name in str(info.value)


def test_missing_file_and_unknown_extension() -> None:
    """A missing file is FileNotFoundError naming it; an unknown extension a ValueError."""
    with pytest.raises(FileNotFoundError, match=r"nowhere\.yaml"):
        load_map("nowhere.yaml")
    with pytest.raises(ValueError, match=r"unknown map extension '\.xyz'"):
        load_map("map.xyz")


@pytest.mark.parametrize("path", shipped_maps(), ids=lambda p: p.name)
def test_every_shipped_map_loads(path: Path) -> None:
    """Every map of instances/sources/maps loads, with free space around a free
    start and a sensible reachable area."""
    g = load_map(path, resolution=RESOLUTION.get(path.name))
    cell = g.cell_of(*g.start)
    assert cell is not None and not g.occupied[cell]
    assert g.reachable_area() > 50.0  # square metres
    assert g.free.mean() < 0.999  # walls were read


def test_known_map_facts() -> None:
    """nav2_depot keeps its YAML resolution and origin; the mine grid is upscaled to
    tunnels of the requested width."""
    depot = load_map(MAPS / "nav2_depot.yaml")
    assert depot.resolution == 0.05 and depot.shape == (307, 604)
    mine = load_map(DATA / "maps" / "mine_fixture_24x24.txt", resolution=0.5, tunnel_width=3.0)
    assert mine.resolution == 0.5 and mine.shape == (26 * 6, 26 * 6)
    assert mine.corridor_width() >= 3.0 - 0.5


@pytest.mark.parametrize("factor", [1, 2, 3])
def test_coarsened_map_never_frees_a_wall(factor: int) -> None:
    """A coarse cell is free only when all its fine cells are; resolution and start
    follow; the free area can only shrink."""
    g = maze(4, size=(30.0, 30.0), resolution=0.1, risk=0.5, terrain=False)
    c = g.coarsened(factor)
    assert c.resolution == pytest.approx(0.1 * factor)
    for r, q in np.argwhere(~c.occupied)[:: max(1, factor * 7)]:
        block = g.occupied[r * factor : (r + 1) * factor, q * factor : (q + 1) * factor]
        assert not block.any()
    cell = c.cell_of(*c.start)
    assert cell is not None and not c.occupied[cell]
    assert c.free.sum() * c.resolution**2 <= g.free.sum() * g.resolution**2 + 1e-9
    assert np.asarray(c.risk).max() <= 0.5
    with pytest.raises(ValueError, match="factor must be an integer"):
        g.coarsened(0)


def _png_chunk(kind: bytes, body: bytes) -> bytes:
    import zlib

    crc = zlib.crc32(kind + body).to_bytes(4, "big")
    return len(body).to_bytes(4, "big") + kind + body + crc


def test_images_are_checked_before_decoding(tmp_path: Path) -> None:
    """A PNG's size comes from its header and is refused over the cell cap before a pixel
    is decoded (12,000 x 12,000 in a few kB); a chunk that fails its CRC, a truncated
    file and a 1 x 1 image are refused, each naming the file; a GIF and a BMP load."""
    import zlib

    from PIL import Image

    header = (12_000).to_bytes(4, "big") * 2 + bytes([8, 0, 0, 0, 0])
    pixels = _png_chunk(b"IDAT", zlib.compress(b"\0" * 600_000))
    big = b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header) + pixels + _png_chunk(b"IEND", b"")
    (tmp_path / "big.png").write_bytes(big)
    # Refused from the header (the message gives the declared size), nothing decoded.
    with pytest.raises(FormatError, match=r"big\.png: an image of 12000 x 12000 pixels is over"):
        load_map(tmp_path / "big.png", resolution=0.05)
    free = np.full((20, 30), 255, dtype=np.uint8)
    Image.fromarray(free).save(tmp_path / "ok.png")
    good = (tmp_path / "ok.png").read_bytes()
    damaged = bytearray(good)
    damaged[-20] ^= 0xFF  # inside the last IDAT chunk
    (tmp_path / "crc.png").write_bytes(bytes(damaged))
    (tmp_path / "cut.png").write_bytes(good[: len(good) // 2])
    Image.fromarray(np.full((1, 1), 255, dtype=np.uint8)).save(tmp_path / "dot.png")
    for name, fragment in (("crc.png", "fails its CRC check"), ("cut.png", "truncated PNG"),
                           ("dot.png", "1 x 1 pixels is too small")):  # fmt: skip
        with pytest.raises(FormatError, match=fragment) as info:
            load_map(tmp_path / name, resolution=0.05)
        assert name in str(info.value)
    assert load_map(tmp_path / "ok.png", resolution=0.05).occupied.shape == (20, 30)
    for ext in ("gif", "bmp"):
        Image.fromarray(free).save(tmp_path / f"ok.{ext}")
        assert load_map(tmp_path / f"ok.{ext}", resolution=0.05).occupied.shape == (20, 30)


def test_a_mine_topology_too_large_once_upscaled_is_refused(tmp_path: Path) -> None:
    """A 400 x 400 topology (320 kB) upscaled to 4 m tunnels at 0.2 m is 8,000 x 8,000
    cells, over the cap: refused while it is read, naming the file and the line, not a
    MemoryError from building it."""
    (tmp_path / "big.txt").write_text(("1 " * 400 + "\n") * 400)
    with pytest.raises(FormatError, match=r"big\.txt, line \d+: a topology of .* over the"):
        load_map(tmp_path / "big.txt")
