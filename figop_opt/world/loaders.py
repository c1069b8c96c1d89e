"""Readers of real 2D maps into :class:`~figop_opt.world.grid.GridMap`.

- ROS map_server: a YAML file (``image``, ``resolution``, ``origin``, ``negate``,
  ``occupied_thresh``, ``free_thresh``), read with PyYAML, and its PGM (or PNG, BMP or
  GIF: their luminance), decoded by Pillow; a cell is occupied when its occupancy
  probability ``p`` (``(255 - v) / 255``, or ``v / 255`` with ``negate``) is above
  ``occupied_thresh``, free when below ``free_thresh``, and unknown otherwise; unknown
  cells are obstacles of the true world.
- PNG (or any bitmap imageio reads) with a given resolution: dark pixels (luminance under
  ``threshold``) are obstacles.
- Moving AI ``.map`` grids (``type``/``height``/``width``/``map`` header, or the
  ``MapHeight=``/``MapWidth=``/``MapData`` variant): ``.``, ``G`` and ``S`` are free.
- The 24 x 24 mine topologies (0/1 text grids, 1 = tunnel), upscaled to tunnels of a
  given width.

Every malformed file raises :class:`~figop_opt.io.errors.FormatError` naming the file.
"""

from __future__ import annotations

import io
import os
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt._checks import finite, short_repr
from figop_opt.io.errors import INTEGER, FormatError
from figop_opt.io.reading import confined, read_bytes
from figop_opt.world.grid import MAX_CELLS, GridMap

__all__ = [
    "load_map",
    "load_mine24",
    "load_movingai",
    "load_pgm",
    "load_png",
    "load_ros_map",
    "map_files",
]

PathLike = str | os.PathLike[str]

#: The eight bytes every PNG file starts with.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: The fewest pixels a side of a map image may have.
MIN_SIDE = 2


def _read_bytes(path: PathLike) -> bytes:
    return read_bytes(path)


def _pgm(data: bytes, source: str) -> NDArray[np.float64]:
    """Pixel values of a P2 or P5 PGM scaled to [0, 255], top row first.

    The header (magic, width, height, maxval) and the amount of pixel data are checked
    here, before anything of the image's size is allocated; Pillow then decodes it.
    """
    from PIL import Image  # Pillow (matplotlib's and imageio's dependency): PGM only

    tokens: list[bytes] = []
    pos = 0
    # Header: magic, width, height, maxval, with # comments; then one whitespace byte.
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if pos >= len(data):
            raise FormatError("truncated PGM header", source=source)
        if data[pos : pos + 1] == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
            continue
        start = pos
        while pos < len(data) and not data[pos : pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos])
    magic = tokens[0]
    if magic not in (b"P2", b"P5"):
        raise FormatError("not a PGM file (its magic must be P2 or P5)", source=source)
    if not all(INTEGER.fullmatch(t.decode("latin-1")) for t in tokens[1:]):
        raise FormatError(
            "bad PGM header (width, height and maxval must be integers)", source=source
        )
    if any(len(t) > 9 for t in tokens[1:]):  # past any map's cell cap, and short to print
        raise FormatError(
            "bad PGM header (width, height and maxval must have at most 9 digits)", source=source
        )
    width, height, maxval = (int(t) for t in tokens[1:])
    if width < 1 or height < 1 or not 0 < maxval < 65536:
        raise FormatError(f"bad PGM size {width}x{height} or maxval {maxval}", source=source)
    body = len(data) - pos - 1
    if magic == b"P5" and body < width * height * (2 if maxval > 255 else 1):
        raise FormatError(f"truncated PGM data: {body} bytes for {width}x{height}", source=source)
    if magic == b"P2" and len(data[pos:].split()) < width * height:
        raise FormatError(f"truncated PGM data for {width}x{height}", source=source)
    try:
        with Image.open(io.BytesIO(data), formats=["PPM"]) as image:
            pixels = np.asarray(image, dtype=np.float64)
    except (OSError, ValueError, SyntaxError) as exc:  # Pillow's errors for bad data
        raise FormatError(f"bad PGM pixel data ({exc})", source=source) from None
    if pixels.shape != (height, width):
        raise FormatError(
            f"PGM decoded to {pixels.shape}, its header says {height}x{width}", source=source
        )
    # Pillow scales to 255 (8-bit) or 65535 (16-bit) whatever the file's maxval.
    return pixels * (255.0 / (255.0 if maxval <= 255 else 65535.0))


#: A YAML 1.2 float (the core schema's, which ROS's yaml-cpp reads): PyYAML follows
#: YAML 1.1, where ``1.0e308`` and ``1e-3`` (no sign, or no dot, in the exponent) are
#: strings.
_FLOAT_12 = r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$"


def _loader() -> Any:
    """PyYAML's safe loader that also reads YAML 1.2's floats as numbers."""
    import yaml  # PyYAML: only for a ROS map's YAML

    class MapLoader(yaml.SafeLoader):
        pass

    MapLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float", re.compile(_FLOAT_12), list("-+0123456789.")
    )
    return MapLoader


def _ros_yaml(data: bytes, source: str) -> dict[str, Any]:
    """A map_server YAML read with PyYAML's safe loader (and YAML 1.2's floats): a
    mapping of keys to values."""
    import yaml  # PyYAML: only for a ROS map's YAML

    loader = _loader()

    try:
        # A map_server file has no use for anchors and aliases; refused, an alias bomb
        # (a few lines that expand to billions of nodes) never gets built.
        for event in yaml.parse(data, Loader=loader):
            if isinstance(event, yaml.AliasEvent):
                mark = event.start_mark
                raise FormatError(
                    "YAML aliases (*name) are not supported in a map file", source=source,
                    line=None if mark is None else mark.line + 1,
                )  # fmt: skip
        cfg = yaml.load(data, Loader=loader)  # a SafeLoader: plain data only
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        raise FormatError(
            f"not YAML: {exc.problem or exc}", source=source,
            line=None if mark is None else mark.line + 1,
        ) from None  # fmt: skip
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise FormatError(f"not YAML: {exc}", source=source) from None
    except ValueError as exc:  # int() of more digits than Python converts
        raise FormatError(f"a number too long to read: {exc}", source=source) from None
    if not isinstance(cfg, dict):
        raise FormatError(
            f"must be a mapping of 'key: value' lines, got {type(cfg).__name__}", source=source
        )
    return cfg


def _num(cfg: dict[str, Any], key: str, source: str, default: float | None = None) -> float:
    if key not in cfg:
        if default is None:
            raise FormatError(f"missing {key}", source=source)
        return default
    value = cfg[key]
    if not _finite_number(value):
        raise FormatError(f"{key} must be a finite number, got {short_repr(value)}", source=source)
    return float(value)


def _finite_number(value: object) -> bool:
    """Whether ``value`` is an int or a float that a float holds and is finite (YAML's
    integers have no size limit: ``1`` followed by 400 zeros is one)."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and finite(value)


def load_pgm(
    path: PathLike,
    resolution: float,
    *,
    origin: tuple[float, float] = (0.0, 0.0),
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    name: str | None = None,
) -> GridMap:
    """A PGM with map_server semantics (see the module docstring); a PNG, BMP or GIF
    (its luminance, as map_server reads it) too.

    Raises
    ------
    FormatError
        For a malformed PGM, naming the file.
    ValueError
        For a bad resolution or thresholds, naming the parameter.
    """
    source = os.fspath(path)
    if not 0 <= free_thresh <= occupied_thresh <= 1:
        raise ValueError(
            f"thresholds must satisfy 0 <= free_thresh <= occupied_thresh <= 1, "
            f"got free_thresh={free_thresh!r}, occupied_thresh={occupied_thresh!r}"
        )
    pixels, kind = _ros_pixels(_read_bytes(path), source)
    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    free = p < free_thresh
    occupied = ~free  # occupied and unknown: obstacles of the true world
    return GridMap(
        np.flipud(occupied),
        resolution,
        origin=origin,
        name=name or Path(source).name,
        meta={
            "source": Path(source).name,
            "format": kind,
            "unknown_cells": int(((p >= free_thresh) & (p <= occupied_thresh)).sum()),
        },
    )


def load_ros_map(path: PathLike) -> GridMap:
    """A ROS map_server map from its YAML file (the image named by ``image``, beside it:
    a PGM, or a PNG, BMP or GIF).

    Raises
    ------
    FormatError
        For a malformed YAML or PGM, naming the file.
    """
    source = os.fspath(path)
    cfg = _ros_yaml(_read_bytes(path), source)
    if "image" not in cfg:
        raise FormatError("missing image", source=source)
    if not isinstance(cfg["image"], str):
        raise FormatError(
            f"image must be a file name, got {short_repr(cfg['image'])}", source=source
        )
    origin = cfg.get("origin", [0.0, 0.0])
    if (
        not isinstance(origin, list)
        or len(origin) < 2
        or not all(_finite_number(v) for v in origin)
    ):
        raise FormatError(
            f"origin must be a list [x, y, yaw] of numbers, got {short_repr(origin)}", source=source
        )
    resolution = _num(cfg, "resolution", source)
    if resolution <= 0:
        raise FormatError(f"resolution must be > 0, got {resolution!r}", source=source)
    image = confined(Path(source).parent, cfg["image"], field="image", source=source)
    return load_pgm(
        image,
        resolution,
        origin=(origin[0], origin[1]),
        negate=_num(cfg, "negate", source, 0.0) != 0,
        occupied_thresh=_num(cfg, "occupied_thresh", source, 0.65),
        free_thresh=_num(cfg, "free_thresh", source, 0.196),
        name=Path(source).stem,
    )


def _png_size(data: bytes, source: str) -> tuple[int, int]:
    """(width, height) of a PNG from its header, after every chunk's CRC is checked
    and the chunks are found whole up to IEND: nothing of the image's size is decoded
    before the caller has checked that size."""
    if not data.startswith(PNG_SIGNATURE):
        raise FormatError("not a PNG file (bad signature)", source=source)
    pos, size, seen_end = len(PNG_SIGNATURE), None, False
    while pos < len(data) and not seen_end:
        if pos + 12 > len(data):
            raise FormatError("truncated PNG chunk", source=source)
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        end = pos + 12 + length
        if end > len(data):
            raise FormatError(f"truncated PNG chunk {kind!r}", source=source)
        body = data[pos + 8 : end - 4]
        if zlib.crc32(kind + body) != int.from_bytes(data[end - 4 : end], "big"):
            raise FormatError(f"PNG chunk {kind!r} fails its CRC check", source=source)
        if kind == b"IHDR" and length >= 8:
            size = (int.from_bytes(body[0:4], "big"), int.from_bytes(body[4:8], "big"))
        seen_end = kind == b"IEND"
        pos = end
    if size is None or not seen_end:
        raise FormatError("not a complete PNG file (no IHDR or IEND chunk)", source=source)
    return size


def _image_size(data: bytes, source: str) -> tuple[int, int]:
    """(width, height) of a bitmap, read from its header only."""
    if data.startswith(PNG_SIGNATURE):
        return _png_size(data, source)
    from PIL import Image  # Pillow: the header of a BMP or GIF (no pixels decoded)

    try:
        with Image.open(io.BytesIO(data)) as image:
            return image.size
    except Exception as exc:  # Pillow raises many kinds for a bad file
        raise FormatError(f"not a readable image ({type(exc).__name__})", source=source) from None


def load_png(path: PathLike, resolution: float, *, threshold: float = 0.5) -> GridMap:
    """A bitmap: pixels darker than ``threshold`` (of full luminance) are obstacles;
    transparent pixels are obstacles too.

    The file is read under the readers' size cap; its width and height come from its
    header (a PNG's chunks checked against their CRCs) and are checked against
    :data:`~figop_opt.world.grid.MAX_CELLS` and :data:`MIN_SIDE` before any pixel is
    decoded.

    Raises
    ------
    FormatError
        When the file is not an image imageio can read, is damaged, or has a size out
        of those bounds.
    """
    source = os.fspath(path)
    img, alpha = _bitmap(_read_bytes(path), source)
    top = 65535.0 if img.max() > 255 else 255.0
    occupied = img < threshold * top
    if alpha is not None:
        occupied |= alpha < 0.5 * (65535.0 if alpha.max() > 255 else 255.0)
    return GridMap(
        np.flipud(occupied),
        resolution,
        name=Path(source).name,
        meta={"source": Path(source).name, "format": "png", "threshold": threshold},
    )


def _bitmap(data: bytes, source: str) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """A PNG, BMP or GIF decoded to luminance (0-255, or 0-65535 for 16 bits), top row
    first, and its alpha channel (None without one), after its header's size is checked
    against :data:`MIN_SIDE` and :data:`~figop_opt.world.grid.MAX_CELLS`."""
    import imageio.v3 as iio  # optional (scikit-image's dependency): only this reader

    width, height = _image_size(data, source)
    if width < MIN_SIDE or height < MIN_SIDE:
        raise FormatError(
            f"an image of {width} x {height} pixels is too small for a map "
            f"(at least {MIN_SIDE} x {MIN_SIDE})", source=source,
        )  # fmt: skip
    if width * height > MAX_CELLS:
        raise FormatError(
            f"an image of {width} x {height} pixels is over the {MAX_CELLS:,} cells a map "
            "may have", source=source,
        )  # fmt: skip
    try:
        img = np.asarray(
            iio.imread(data, plugin="pillow", extension=Path(source).suffix or ".png", index=0),
            dtype=float,
        )
    except Exception as exc:  # imageio raises many kinds for a bad file
        raise FormatError(f"not a readable image ({type(exc).__name__})", source=source) from None
    alpha = None
    if img.ndim == 3:
        if img.shape[2] in (2, 4):
            alpha = img[..., -1]
            img = img[..., :-1]
        img = (
            img @ np.array([0.299, 0.587, 0.114])[: img.shape[2]]
            if img.shape[2] == 3
            else img[..., 0]
        )
    if img.ndim != 2:
        raise FormatError(f"unexpected image shape {img.shape}", source=source)
    return img, alpha


def _ros_pixels(data: bytes, source: str) -> tuple[NDArray[np.float64], str]:
    """A map_server image's grey values in [0, 255], top row first, and its format: a
    PGM, or a PNG, BMP or GIF (map_server reads those too; colour is taken as its
    luminance)."""
    for magic, kind in ((PNG_SIGNATURE, "png"), (b"BM", "bmp"), (b"GIF8", "gif")):
        if data.startswith(magic):
            img, _ = _bitmap(data, source)
            return img * (255.0 / (65535.0 if img.max() > 255 else 255.0)), kind
    return _pgm(data, source), "pgm"


def load_movingai(path: PathLike, resolution: float = 1.0) -> GridMap:
    """A Moving AI benchmark grid; ``.``, ``G`` and ``S`` are free, the rest obstacles.

    Raises
    ------
    FormatError
        For a bad header or a grid of the wrong size, naming the file and line.
    """
    source = os.fspath(path)
    lines = _read_bytes(path).decode("ascii", errors="replace").splitlines()
    height = width = None
    body_at = None
    for i, line in enumerate(lines):
        low = line.strip().lower()
        if low.startswith("height") or low.startswith("mapheight"):
            height = _header_int(line, source, i + 1)
        elif low.startswith("width") or low.startswith("mapwidth"):
            width = _header_int(line, source, i + 1)
        elif low in ("map", "mapdata"):
            body_at = i + 1
            break
    if height is None or width is None or body_at is None:
        raise FormatError("missing height, width or map header", source=source)
    rows = [ln.rstrip("\r") for ln in lines[body_at : body_at + height]]
    if len(rows) < height:
        raise FormatError(f"{len(rows)} grid rows, header says {height}", source=source)
    for k, row in enumerate(rows):
        if len(row) != width:
            raise FormatError(
                f"grid row of {len(row)} cells, header says {width}",
                source=source,
                line=body_at + k + 1,
            )
    for k, extra in enumerate(lines[body_at + height :]):
        if extra.strip():
            raise FormatError(
                f"a grid row beyond the {height} the header says", source=source,
                line=body_at + height + k + 1,
            )  # fmt: skip
    grid = np.frombuffer("".join(rows).encode("ascii", errors="replace"), dtype=np.uint8)
    occupied = ~np.isin(grid.reshape(height, width), np.frombuffer(b".GS", dtype=np.uint8))
    return GridMap(
        np.flipud(occupied),
        resolution,
        name=Path(source).name,
        meta={"source": Path(source).name, "format": "movingai"},
    )


def _header_int(line: str, source: str, lineno: int) -> int:
    token = line.replace("=", " ").split()[-1]
    if not INTEGER.fullmatch(token) or len(token) > 18:
        raise FormatError(
            f"expected an integer in {line.strip()[:60]!r}", source=source, line=lineno
        )
    value = int(token)
    if value < 1:
        raise FormatError(f"size must be >= 1, got {value}", source=source, line=lineno)
    return value


def load_mine24(path: PathLike, *, tunnel_width: float = 4.0, resolution: float = 0.2) -> GridMap:
    """A 24 x 24 mine topology (1 = tunnel), each grid cell upscaled to a square of
    ``tunnel_width`` metres, so adjacent tunnel cells join into tunnels that wide.

    Raises
    ------
    FormatError
        For a grid that is not rows of 0/1 numbers of equal length.
    ValueError
        For a bad tunnel width or resolution, naming it.
    """
    source = os.fspath(path)
    tw = float(tunnel_width)
    if not tw > 0:
        raise ValueError(f"tunnel_width must be > 0, got {tunnel_width!r}")
    if not float(resolution) > 0:
        raise ValueError(f"resolution must be > 0, got {resolution!r}")
    k = max(1, round(tw / resolution))  # grid cells a topology cell's side becomes
    rows: list[list[float]] = []
    for lineno, line in enumerate(
        _read_bytes(path).decode("ascii", errors="replace").splitlines(), 1
    ):
        if not line.strip():
            continue
        try:
            vals = [float(t) for t in line.split()]
        except ValueError:
            raise FormatError("cells must be 0 or 1", source=source, line=lineno) from None
        if any(v not in (0.0, 1.0) for v in vals):
            raise FormatError("cells must be 0 or 1", source=source, line=lineno)
        # Refused as soon as the grid it makes is over the cap, before it is built.
        side = (len(rows) + 3) * k, (len(vals) + 2) * k
        if side[0] * side[1] > MAX_CELLS:
            raise FormatError(
                f"a topology of {len(rows) + 1}+ rows of {len(vals)} cells makes a grid of "
                f"over {side[0]} x {side[1]} cells at tunnel width {tw:g} and resolution "
                f"{float(resolution):g}, over the {MAX_CELLS:,} a map may have",
                source=source, line=lineno,
            )  # fmt: skip
        rows.append(vals)
    if not rows or len({len(r) for r in rows}) != 1:
        raise FormatError("rows of unequal length or no rows", source=source)
    topo = np.array(rows) > 0.5
    tunnels = np.kron(topo, np.ones((k, k), dtype=bool))
    occupied = np.pad(~tunnels, k, constant_values=True)  # rock around the grid
    return GridMap(
        np.flipud(occupied),
        resolution,
        name=Path(source).name,
        meta={"source": Path(source).name, "format": "mine24", "tunnel_width": tw},
    )


def map_files(path: PathLike, *, resolution: float | None = None) -> list[str]:
    """The files :func:`load_map` reads for ``path``: a ROS YAML and the image it names
    (a ``.pgm`` with its ``.yaml`` beside it, and no ``resolution``: all three), else
    the file alone; so that a command can refuse to write over any of them.  A YAML it
    cannot read counts alone (loading it fails later, naming the problem)."""
    p = Path(path)
    ext = p.suffix.lower()
    files = [os.fspath(p)]
    if ext == ".pgm" and resolution is None and p.with_suffix(".yaml").exists():
        p, ext = p.with_suffix(".yaml"), ".yaml"
        files.append(os.fspath(p))
    if ext in (".yaml", ".yml"):
        try:
            image = _ros_yaml(_read_bytes(p), os.fspath(p)).get("image")
            if isinstance(image, str):
                files.append(os.fspath(confined(p.parent, image, field="image", source=str(p))))
        except (FormatError, OSError, ValueError):
            pass
    return files


def load_map(path: PathLike, *, resolution: float | None = None, **options: Any) -> GridMap:
    """Any supported map by its extension: ``.yaml`` (ROS), ``.pgm`` (its ``.yaml``
    beside it, or ``resolution``), ``.png``/``.bmp``/``.gif`` (``resolution``, default
    0.05 m), ``.map`` (Moving AI, ``resolution`` default 1 m), ``.txt`` (24 x 24 mine).

    Raises
    ------
    ValueError
        For an unknown extension, naming it.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext in (".yaml", ".yml"):
        return load_ros_map(p)
    if ext == ".pgm":
        if p.with_suffix(".yaml").exists() and resolution is None:
            return load_ros_map(p.with_suffix(".yaml"))
        return load_pgm(p, 0.05 if resolution is None else resolution, **options)
    if ext in (".png", ".bmp", ".gif"):
        return load_png(p, 0.05 if resolution is None else resolution, **options)
    if ext == ".map":
        return load_movingai(p, 1.0 if resolution is None else resolution)
    if ext == ".txt":
        return load_mine24(p, **({"resolution": resolution} if resolution else {}), **options)
    raise ValueError(f"unknown map extension {ext!r} of {os.fspath(path)}")
