"""The KU Leuven OP text format (Tsiligirides, Chao): ``Tmax P``, then ``x y score`` lines.

The first point is the start, the second the end (an open path from point 1 to point 2),
distances are real Euclidean, and ``F = 1`` (the classic OP).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from figop_opt._checks import check_node_count
from figop_opt.frontload import Constant
from figop_opt.instance import Instance
from figop_opt.io.errors import FormatError, parse_number

__all__ = ["dumps_kuleuven", "instance_from_kuleuven", "parse_kuleuven"]


def parse_kuleuven(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse KU Leuven OP text into ``{"budget", "paths", "coords", "scores"}``.

    Raises
    ------
    FormatError
        On a malformed header or point line (with its line number), fewer than two
        points, or more than one path.
    """
    rows = [(i + 1, line.split()) for i, line in enumerate(text.splitlines())]
    rows = [(no, parts) for no, parts in rows if parts]
    if not rows:
        raise FormatError("empty file: expected a 'Tmax P' header line", source=source)
    no, head = rows[0]
    if len(head) != 2:
        raise FormatError(
            f"header must be 'Tmax P', got {' '.join(head)!r}", source=source, line=no
        )
    budget = parse_number(head[0], "Tmax", source, no)
    paths = parse_number(head[1], "P", source, no)
    if paths != 1:
        raise FormatError(
            f"only single-path instances (P = 1) are supported, got P = {head[1]}",
            source=source,
            line=no,
        )
    coords: list[tuple[float, float]] = []
    scores: list[float] = []
    for no, parts in rows[1:]:
        if len(parts) != 3:
            raise FormatError(
                f"point line must be 'x y score' (3 numbers), got {len(parts)} field(s)",
                source=source,
                line=no,
            )
        x = parse_number(parts[0], "x", source, no)
        y = parse_number(parts[1], "y", source, no)
        s = parse_number(parts[2], "score", source, no)
        coords.append((x, y))
        scores.append(s)
    if len(coords) < 2:
        raise FormatError(
            f"needs at least 2 points (start and end), got {len(coords)}: the file is truncated",
            source=source,
        )
    return {"budget": budget, "paths": 1, "coords": coords, "scores": scores}


def instance_from_kuleuven(data: dict[str, Any], name: str = "") -> Instance:
    """The classic-OP instance of parsed KU Leuven data: root 0, fixed end 1, ``F = 1``."""
    coords = np.asarray(data["coords"], dtype=np.float64)
    check_node_count(len(coords), f"{name or 'KU Leuven file'}: points")
    diff = coords[:, None, :] - coords[None, :, :]
    costs = np.sqrt((diff**2).sum(axis=-1))
    return Instance(
        costs=costs,
        rewards=np.asarray(data["scores"], dtype=np.float64),
        budget=float(data["budget"]),
        root=0,
        end=1,
        frontload=Constant(),
        coords=coords,
        meta={"format": "kuleuven", "name": name, "distance": "euclidean"},
    )


def _number(x: float) -> str:
    """A number as the shortest text that reads back as the same float."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 2**53 else repr(float(x))


def dumps_kuleuven(instance: Instance) -> str:
    """The KU Leuven text of a classic-OP instance whose costs are the Euclidean
    distances of its coordinates: ``Tmax 1``, then the start, the end and the other
    points as ``x y score`` lines.  A closed tour is written with its end a copy of the
    start (score 0), which the format reads as the same problem.

    Raises
    ------
    ValueError
        If the format cannot hold the instance exactly: an ``F`` other than the
        constant, a free end, no coordinates, or costs other than their Euclidean
        distances.
    """
    if not instance.frontload.is_constant:
        raise ValueError("the KU Leuven format holds the classic OP only (F = 1)")
    if instance.end_mode == "free":
        raise ValueError("the KU Leuven format needs an end node; the instance has a free end")
    if instance.coords is None:
        raise ValueError("the KU Leuven format needs coordinates; the instance has none")
    coords = np.asarray(instance.coords, dtype=np.float64)
    diff = coords[:, None, :] - coords[None, :, :]
    euclid = np.sqrt((diff**2).sum(axis=-1))
    costs = np.asarray(instance.costs, dtype=np.float64)
    if not np.allclose(costs, euclid, rtol=1e-12, atol=1e-12):
        raise ValueError(
            "the KU Leuven format holds Euclidean distances only; the instance's costs "
            "are not the Euclidean distances of its coordinates"
        )
    root = instance.root
    rewards = np.asarray(instance.rewards, dtype=np.float64)
    if instance.end_mode == "closed":
        order = [root, root, *[i for i in range(instance.n) if i != root]]
        scores = [rewards[root], 0.0, *[rewards[i] for i in order[2:]]]
    else:
        end = int(instance.end or 0)
        order = [root, end, *[i for i in range(instance.n) if i not in (root, end)]]
        scores = [float(rewards[i]) for i in order]
    lines = [f"{_number(instance.budget)} 1"]
    lines += [
        f"{_number(coords[i, 0])} {_number(coords[i, 1])} {_number(s)}"
        for i, s in zip(order, scores, strict=True)
    ]
    return "\n".join(lines) + "\n"
