"""OPLib ``.oplib`` instances and ``.sol`` solutions (TSPLIB header plus OP fields).

An ``.oplib`` file is read by vrplib (PyVRP's TSPLIB/VRPLIB reader) after the package's
line-by-line check; the ``.sol`` files, which vrplib does not read, by this module.

The route is a closed tour through the depot, with TSPLIB distance rounding: ``EUC_2D``
is ``nint`` of the Euclidean distance, ``CEIL_2D`` its ceiling, ``ATT`` the
pseudo-Euclidean distance and ``GEO`` the geographical one; ``F = 1``.  OPLib counts the
depot's score in a route's score; FIG-OP never collects the root's reward, so the
score of a tour is ``evaluate(...).objective + rewards[root]``.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt._checks import check_node_count
from figop_opt.frontload import Constant
from figop_opt.instance import Instance
from figop_opt.io._tsplib_text import check
from figop_opt.io.errors import FormatError, parse_integer, parse_number

__all__ = [
    "dumps_oplib",
    "instance_from_oplib",
    "parse_oplib",
    "parse_oplib_solution",
    "solution_path",
    "tsplib_distances",
]

_KEY = re.compile(r"^\s*([A-Z_][A-Z0-9_]*)\s*:\s*(.*?)\s*$")
_SECTION = re.compile(r"^\s*([A-Z_][A-Z0-9_]*_SECTION)\s*:?\s*$")
_WEIGHT_TYPES = ("EUC_2D", "CEIL_2D", "ATT", "GEO", "EXPLICIT")

#: The ``EDGE_WEIGHT_FORMAT`` of an ``EXPLICIT`` file, with the weights each row holds.
_EXPLICIT_FORMATS = ("FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW", "LOWER_DIAG_ROW")


def _split(
    text: str, source: str
) -> tuple[dict[str, tuple[str, int]], dict[str, list[tuple[int, list[str]]]]]:
    """Header ``KEY : value`` pairs and the lines of each ``*_SECTION``."""
    header: dict[str, tuple[str, int]] = {}
    sections: dict[str, list[tuple[int, list[str]]]] = {}
    current: list[tuple[int, list[str]]] | None = None
    saw_eof = False
    for i, raw in enumerate(text.splitlines()):
        no = i + 1
        line = raw.strip()
        if not line:
            continue
        if line == "EOF":
            saw_eof = True
            break
        sec = _SECTION.match(line)
        if sec:
            name = sec.group(1)
            if name in sections:
                raise FormatError(f"section {name} appears twice", source=source, line=no)
            current = sections[name] = []
            continue
        kv = _KEY.match(line)
        if kv and current is None:
            key, value = kv.group(1), kv.group(2)
            if key in header:
                raise FormatError(f"keyword {key} appears twice", source=source, line=no)
            header[key] = (value, no)
            continue
        if current is None:
            raise FormatError(
                f"expected 'KEYWORD : value' or a section, got {line!r}", source=source, line=no
            )
        current.append((no, line.split()))
    if not saw_eof:
        raise FormatError("no EOF line: the file is truncated", source=source)
    return header, sections


def _need(header: dict[str, tuple[str, int]], key: str, source: str) -> tuple[str, int]:
    if key not in header:
        raise FormatError(f"missing keyword {key}", source=source)
    return header[key]


def parse_oplib(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse an ``.oplib`` file into a dictionary.

    The text is checked line by line (:func:`figop_opt.io._tsplib_text.check`: strict
    numbers, node ids, counts, with the line of each problem) and then read by vrplib,
    TSPLIB's keywords and sections as well as OPLib's ``COST_LIMIT`` and
    ``NODE_SCORE_SECTION``.

    Returns
    -------
    dict
        ``name``, ``dimension``, ``cost_limit``, ``edge_weight_type``, ``coords``
        (``n x 2`` list; for ``EXPLICIT`` weights the display coordinates, None
        without them), ``scores`` (length ``n``), ``depot`` (0-based) and ``header``
        (every keyword as text); for ``EXPLICIT`` weights (every TSPLIB matrix format)
        also ``edge_weights``, the ``n x n`` matrix.

    Raises
    ------
    FormatError
        On a missing keyword or section, a bad number, node ids out of order, a count
        that does not match ``DIMENSION``, an unsupported ``EDGE_WEIGHT_TYPE`` or a
        missing ``EOF``.
    """
    return _parse_oplib(text, source)


def _parse_oplib(text: str, source: str = "<string>") -> dict[str, Any]:
    """The work of :func:`parse_oplib`, whose docstring gives the arguments and the result."""
    from vrplib.parse import (  # type: ignore[import-untyped]  # no stubs; only for these files
        parse_vrplib,
    )

    layout = check(text, source, numeric_keys=("COST_LIMIT",))
    if not layout.eof:
        raise FormatError("no EOF line: the file is truncated", source=source)
    header = layout.header
    n = int(_need(header, "DIMENSION", source)[0])
    cost_limit = float(_need(header, "COST_LIMIT", source)[0])
    wtype, wline = _need(header, "EDGE_WEIGHT_TYPE", source)
    if wtype not in _WEIGHT_TYPES:
        raise FormatError(
            f"EDGE_WEIGHT_TYPE {wtype!r} is not supported (supported: {', '.join(_WEIGHT_TYPES)})",
            source=source,
            line=wline,
        )
    if wtype == "EXPLICIT":
        return _parse_explicit(text, source, n, cost_limit)
    for section in ("NODE_COORD_SECTION", "NODE_SCORE_SECTION"):
        if section not in layout.sections:
            raise FormatError(f"missing {section}", source=source)
    try:
        data = parse_vrplib(text, compute_edge_weights=False)
    except Exception as exc:  # vrplib raises many kinds; check() lets few through
        raise FormatError(f"vrplib cannot read the file ({exc})", source=source) from None
    coords = np.asarray(data["node_coord"], dtype=np.float64).reshape(n, 2)
    scores = np.asarray(data["node_score"], dtype=np.float64).reshape(n)
    depots = np.asarray(data.get("depot", [0]), dtype=np.int64).reshape(-1)
    if depots.size != 1:
        raise FormatError(f"expected exactly one depot, got {depots.size}", source=source)
    return {
        "name": header.get("NAME", ("", 0))[0],
        "dimension": n,
        "cost_limit": cost_limit,
        "edge_weight_type": wtype,
        "coords": coords.tolist(),
        "scores": scores.tolist(),
        "depot": int(depots[0]),
        "header": {k: v for k, (v, _) in header.items()},
    }


def _parse_explicit(text: str, source: str, n: int, cost_limit: float) -> dict[str, Any]:
    """An ``EXPLICIT`` file (after :func:`check`): its weights, scores and depot, read
    from the sections here (vrplib reads only some of TSPLIB's matrix formats)."""
    header, sections = _split(text, source)
    fmt, fline = _need(header, "EDGE_WEIGHT_FORMAT", source)
    if fmt not in _EXPLICIT_FORMATS:
        raise FormatError(
            f"EDGE_WEIGHT_FORMAT {fmt!r} is not supported (supported: "
            f"{', '.join(_EXPLICIT_FORMATS)})",
            source=source,
            line=fline,
        )
    for section in ("EDGE_WEIGHT_SECTION", "NODE_SCORE_SECTION"):
        if section not in sections:
            raise FormatError(f"missing {section}", source=source)
    check_node_count(n, "DIMENSION")
    weights = [
        parse_number(t, "an edge weight", source, no)
        for no, row in sections["EDGE_WEIGHT_SECTION"]
        for t in row
    ]
    costs = explicit_matrix(weights, fmt, n, source)
    scores = np.zeros(n)
    for no, row in sections["NODE_SCORE_SECTION"]:
        scores[parse_integer(row[0], "a node id", source, no) - 1] = parse_number(
            row[1], "a score", source, no
        )
    depots = [
        parse_integer(row[0], "a node id", source, no)
        for no, row in sections.get("DEPOT_SECTION", [])
    ]
    depots = [d for d in depots if d != -1] or [1]
    if len(depots) != 1:
        raise FormatError(f"expected exactly one depot, got {len(depots)}", source=source)
    display = sections.get("DISPLAY_DATA_SECTION", [])
    coords = np.zeros((n, 2))
    for no, row in display:
        i = parse_integer(row[0], "a node id", source, no) - 1
        coords[i] = [
            parse_number(row[1], "a display coordinate", source, no),
            parse_number(row[2], "a display coordinate", source, no),
        ]
    return {
        "name": header.get("NAME", ("", 0))[0],
        "dimension": n,
        "cost_limit": cost_limit,
        "edge_weight_type": "EXPLICIT",
        "edge_weights": costs.tolist(),
        "coords": coords.tolist() if display else None,
        "scores": scores.tolist(),
        "depot": depots[0] - 1,
        "header": {k: v for k, (v, _) in header.items()},
    }


def explicit_matrix(
    weights: list[float], fmt: str, n: int, source: str = "<string>"
) -> NDArray[np.float64]:
    """The ``n x n`` cost matrix of an ``EXPLICIT`` section's weights in format ``fmt``
    (rows in order; the half formats are mirrored; the diagonal is 0).

    Raises
    ------
    FormatError
        If the count does not fit the format and ``n``, or a weight is negative or not
        finite.
    """
    need = {
        "FULL_MATRIX": n * n,
        "UPPER_ROW": n * (n - 1) // 2,
        "LOWER_ROW": n * (n - 1) // 2,
        "UPPER_DIAG_ROW": n * (n + 1) // 2,
        "LOWER_DIAG_ROW": n * (n + 1) // 2,
    }[fmt]
    if len(weights) != need:
        raise FormatError(
            f"EDGE_WEIGHT_SECTION has {len(weights)} weights; {fmt} of DIMENSION {n} needs {need}",
            source=source,
        )
    w = np.asarray(weights, dtype=np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise FormatError("EDGE_WEIGHT_SECTION: weights must be finite and >= 0", source=source)
    if fmt == "FULL_MATRIX":
        m = w.reshape(n, n).copy()
    else:
        diag = "DIAG" in fmt
        upper = fmt.startswith("UPPER")
        rows, cols = (
            np.triu_indices(n, 0 if diag else 1) if upper else np.tril_indices(n, 0 if diag else -1)
        )
        m = np.zeros((n, n))
        m[rows, cols] = w
        m[cols, rows] = w
    np.fill_diagonal(m, 0.0)
    return m


def _nint(x: NDArray[np.float64]) -> NDArray[np.float64]:
    # TSPLIB's nint is (int)(x + 0.5) on non-negative distances.
    return np.floor(x + 0.5)


def tsplib_distances(coords: NDArray[np.float64], edge_weight_type: str) -> NDArray[np.float64]:
    """The TSPLIB distance matrix of the given coordinates (Reinelt 1991, section 2)."""
    xy = np.asarray(coords, dtype=np.float64)
    check_node_count(len(xy), "DIMENSION")
    dx = xy[:, None, 0] - xy[None, :, 0]
    dy = xy[:, None, 1] - xy[None, :, 1]
    if edge_weight_type == "EUC_2D":
        dist = _nint(np.sqrt(dx**2 + dy**2))
    elif edge_weight_type == "CEIL_2D":
        dist = np.ceil(np.sqrt(dx**2 + dy**2))
    elif edge_weight_type == "ATT":
        r = np.sqrt((dx**2 + dy**2) / 10.0)
        t = _nint(r)
        dist = np.where(t < r, t + 1.0, t)
    elif edge_weight_type == "GEO":
        pi = 3.141592
        deg = np.trunc(xy)
        rad = pi * (deg + 5.0 * (xy - deg) / 3.0) / 180.0
        lat, lon = rad[:, 0], rad[:, 1]
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        dist = np.trunc(6378.388 * np.arccos(arg) + 1.0)
    else:
        raise ValueError(f"edge_weight_type {edge_weight_type!r} is not supported")
    np.fill_diagonal(dist, 0.0)
    return np.asarray(dist, dtype=np.float64)


def instance_from_oplib(data: dict[str, Any], name: str = "") -> Instance:
    """The classic-OP instance of parsed OPLib data: a closed tour through the depot."""
    coords = None if data["coords"] is None else np.asarray(data["coords"], dtype=np.float64)
    depot = int(data["depot"])
    if data["edge_weight_type"] == "EXPLICIT":
        costs = np.asarray(data["edge_weights"], dtype=np.float64)
    else:
        assert coords is not None
        costs = tsplib_distances(coords, data["edge_weight_type"])
    return Instance(
        costs=costs,
        rewards=np.asarray(data["scores"], dtype=np.float64),
        budget=float(data["cost_limit"]),
        root=depot,
        end=depot,
        frontload=Constant(),
        coords=coords,
        meta={
            "format": "oplib",
            "name": name or data.get("name", ""),
            "edge_weight_type": data["edge_weight_type"],
            "depot_score": float(data["scores"][depot]),
        },
    )


def parse_oplib_solution(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse an OPLib ``.sol`` file.

    Returns
    -------
    dict
        ``name``, ``route_cost``, ``route_score``, ``route_nodes`` (numbers as in the
        file, or None where absent), ``sequence`` (1-based node ids in visiting order,
        the depot first, not repeated at the end) and ``header``.
    """
    header, sections = _split(text, source)
    if "NODE_SEQUENCE_SECTION" not in sections:
        raise FormatError("missing NODE_SEQUENCE_SECTION", source=source)
    sequence: list[int] = []
    closed = False
    for no, parts in sections["NODE_SEQUENCE_SECTION"]:
        for tok in parts:
            value = parse_integer(tok, "node id", source, no)
            if value == -1:
                closed = True
                break
            if value < 1:
                raise FormatError(f"node id must be >= 1, got {value}", source=source, line=no)
            sequence.append(value)
        if closed:
            break
    if not closed:
        raise FormatError(
            "NODE_SEQUENCE_SECTION does not end with -1: the file is truncated", source=source
        )
    if not sequence:
        raise FormatError("NODE_SEQUENCE_SECTION is empty", source=source)

    def number(key: str) -> float | None:
        if key not in header:
            return None
        value, no = header[key]
        return parse_number(value, key, source, no)

    nodes = None
    if "ROUTE_NODES" in header:
        nodes = parse_integer(header["ROUTE_NODES"][0], "ROUTE_NODES", source,
                              header["ROUTE_NODES"][1])  # fmt: skip
    if nodes is not None and nodes != len(sequence):
        raise FormatError(
            f"ROUTE_NODES says {nodes} but NODE_SEQUENCE_SECTION lists {len(sequence)}",
            source=source,
            line=header["ROUTE_NODES"][1],
        )
    return {
        "name": header.get("NAME", ("", 0))[0],
        "route_cost": number("ROUTE_COST"),
        "route_score": number("ROUTE_SCORE"),
        "route_nodes": nodes,
        "sequence": sequence,
        "header": {k: v for k, (v, _) in header.items()},
    }


def solution_path(solution: dict[str, Any], instance: Instance) -> list[int]:
    """The 0-based closed-tour path of a parsed ``.sol`` on its instance.

    Raises
    ------
    IndexError
        If a node id is not a node of the instance.
    ValueError
        If the sequence does not start at the instance's root.
    """
    seq = [int(v) - 1 for v in solution["sequence"]]
    for v in seq:
        if not 0 <= v < instance.n:
            raise IndexError(
                f"solution node {v + 1} is not a node of the instance (1..{instance.n})"
            )
    if seq[0] != instance.root:
        raise ValueError(
            f"solution starts at node {seq[0] + 1}, not at the depot {instance.root + 1}"
        )
    return [*seq, instance.root] if len(seq) > 1 else seq


def dumps_oplib(instance: Instance, name: str = "") -> str:
    """The ``.oplib`` text of a classic-OP closed tour whose costs are a TSPLIB weight
    type of its coordinates (:data:`_WEIGHT_TYPES`: the instance's
    ``meta["edge_weight_type"]`` if it has one, else the first that gives its costs).

    Raises
    ------
    ValueError
        If the format cannot hold the instance exactly: an ``F`` other than the
        constant, an end other than the root (OPLib's tours are closed), no
        coordinates, or costs that no TSPLIB weight type of the coordinates gives.
    """
    if not instance.frontload.is_constant:
        raise ValueError("the OPLib format holds the classic OP only (F = 1)")
    if instance.end_mode != "closed":
        raise ValueError(
            f"the OPLib format holds closed tours only; the instance has a {instance.end_mode} "
            "end (the KU Leuven text holds a fixed end)"
        )
    if instance.coords is None:
        raise ValueError("the OPLib format needs coordinates; the instance has none")
    coords = np.asarray(instance.coords, dtype=np.float64)
    costs = np.asarray(instance.costs, dtype=np.float64)
    stated = instance.meta.get("edge_weight_type")
    coord_types = [k for k in _WEIGHT_TYPES if k != "EXPLICIT"]
    kinds = [stated] if stated in coord_types else coord_types
    kind = next((k for k in kinds if np.array_equal(tsplib_distances(coords, k), costs)), None)
    if kind is None:
        raise ValueError(
            "the OPLib format is written with TSPLIB distances only; no EDGE_WEIGHT_TYPE of "
            f"{', '.join(coord_types)} gives the instance's costs (the KU Leuven text "
            "holds Euclidean ones)"
        )
    label = (name or str(instance.meta.get("name") or "figop")).split()[0]
    rewards = np.asarray(instance.rewards, dtype=np.float64)
    scores = [float(v) for v in rewards]
    if "depot_score" in instance.meta:
        scores[instance.root] = float(instance.meta["depot_score"])

    def num(x: float) -> str:
        return str(int(x)) if float(x).is_integer() and abs(x) < 2**53 else repr(float(x))

    lines = [
        f"NAME : {label}",
        "COMMENT : written by figop-opt",
        "TYPE : OP",
        f"DIMENSION : {instance.n}",
        f"COST_LIMIT : {num(instance.budget)}",
        f"EDGE_WEIGHT_TYPE : {kind}",
        "NODE_COORD_SECTION",
        *(f"{i + 1} {num(x)} {num(y)}" for i, (x, y) in enumerate(coords)),
        "NODE_SCORE_SECTION",
        *(f"{i + 1} {num(s)}" for i, s in enumerate(scores)),
        "DEPOT_SECTION",
        f"{instance.root + 1}",
        "-1",
        "EOF",
    ]
    return "\n".join(lines) + "\n"
