"""Pictures of instances and paths (matplotlib, Agg backend), and the figure style that
every PNG of the package shares.

:func:`plot_instance` draws an instance's nodes, sized by reward, and optionally a path
with the accumulated cost at each node it visits: the picture behind ``figop plot``.
Nodes are placed at the instance's ``coords`` when it has them; otherwise at a
classical multidimensional scaling of the (symmetrised) cost matrix, so that a
matrix-only instance is still drawn with near nodes near each other.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt.evaluate import evaluate
from figop_opt.instance import Instance
from figop_opt.io import atomic_write

__all__ = ["NUMBERED", "STYLE", "figure", "layout", "plot_instance", "save"]

#: Colours and sizes shared by every picture: the path or plan, the start, the end,
#: nodes visited and not, and the font sizes of labels and legends.
STYLE: dict[str, Any] = {
    "path": "magenta",
    "start": "black",
    "end": "tab:green",
    "visited": "tab:red",
    "unvisited": "0.6",
    "label_size": 6,
    "legend_size": 7,
    "dpi": 100,
}


def figure(width: float, height: float):  # type: ignore[no-untyped-def]
    """A matplotlib ``Figure`` of ``width`` x ``height`` inches on the Agg backend (no
    display needed), at the shared resolution."""
    import matplotlib  # heavy: loaded only when a picture is drawn

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # heavy: see above

    return Figure(figsize=(width, height), dpi=STYLE["dpi"])


def save(fig, out: str | os.PathLike[str]) -> Path:  # type: ignore[no-untyped-def]
    """Write ``fig`` as a PNG at ``out``, atomically: an interrupted write never leaves
    a cut file in place of the old one."""
    target = Path(out)
    atomic_write(target, lambda fh: fig.savefig(fh, bbox_inches="tight", format="png"))
    return target


def layout(instance: Instance) -> NDArray[np.float64]:
    """Plane positions of the nodes: ``instance.coords`` when given, else the classical
    (Torgerson) scaling of the symmetrised cost matrix onto its two leading axes."""
    if instance.coords is not None:
        return np.asarray(instance.coords, dtype=np.float64)
    d = np.asarray(instance.costs, dtype=np.float64)
    d = 0.5 * (d + d.T)
    n = d.shape[0]
    if n == 1:
        return np.zeros((1, 2))
    centre = np.eye(n) - 1.0 / n
    gram = -0.5 * centre @ (d**2) @ centre
    values, vectors = np.linalg.eigh(gram)
    top = np.argsort(values)[::-1][:2]
    xy = vectors[:, top] * np.sqrt(np.clip(values[top], 0.0, None))
    if xy.shape[1] < 2:
        xy = np.column_stack([xy, np.zeros(n)])
    return np.asarray(xy, dtype=np.float64)


def plot_instance(
    instance: Instance,
    out: str | os.PathLike[str],
    *,
    path: Sequence[int] | None = None,
    title: str | None = None,
    backdrop: Any = None,
    name: str | None = None,
) -> Path:
    """Write a PNG of ``instance``, with ``path`` drawn on it when given.

    Nodes are circles of area proportional to their reward (visited ones filled in the
    path's colour), numbered by their index (every node up to :data:`NUMBERED` nodes,
    the path's beyond); the root is a star, a fixed end a square.  The path is drawn
    node to node with arrows, and each visited node is labelled ``index @ arrival``
    (the accumulated cost, as :func:`figop_opt.evaluate.evaluate` sums it).  Where the
    costs are not the distances between the drawn positions (an instance from a map,
    whose action costs follow its corridors), the picture says that its straight legs
    are schematic.  The title names the instance and gives the objective, the path's
    cost and the budget.

    Parameters
    ----------
    instance
        The instance to draw.
    out
        Output file (``.png``).
    path
        A path as node indices from the root (checked by the evaluator).
    title
        Figure title; by default the instance's name, its size and the path's figures.
    backdrop
        The true map to draw behind the nodes (a
        :class:`~figop_opt.world.grid.GridMap`, as
        :func:`figop_opt.world.sets.map_of` makes it again from the instance's
        provenance), or None.
    name
        The instance's name in the title when its ``meta`` has none (a file name).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError, IndexError, TypeError
        If ``path`` is not a path of ``instance`` (as :func:`~figop_opt.evaluate.evaluate`
        raises), or ``out`` does not end in ``.png``.
    """
    return _plot_instance(instance, out, path=path, title=title, backdrop=backdrop, name=name)


def _plot_instance(
    instance: Instance,
    out: str | os.PathLike[str],
    *,
    path: Sequence[int] | None = None,
    title: str | None = None,
    backdrop: Any = None,
    name: str | None = None,
) -> Path:
    """The work of :func:`plot_instance`, whose docstring gives the arguments and the result."""
    if Path(out).suffix.lower() != ".png":
        raise ValueError(f"out must be a .png file, got {os.fspath(out)!r}")
    ev = None if path is None else evaluate(instance, path)
    if ev is not None:
        for node in ev.path:
            if not 0 <= node < instance.n:
                raise IndexError(f"path: node {node} is out of range 0..{instance.n - 1}")
    xy = layout(instance)
    span = np.ptp(xy, axis=0)
    ratio = float(span[0] / span[1]) if span[1] > 0 else 1.0
    ratio = min(max(ratio, 0.5), 2.0)
    fig = figure(3.0 + 6.0 * ratio, 1.5 + 6.0)
    ax = fig.add_subplot(1, 1, 1)
    if backdrop is not None:
        _draw_backdrop(ax, backdrop)
    _draw_nodes(ax, instance, xy, ev)
    if ev is not None and len(ev.path) > 1:
        _draw_path(ax, xy, ev)
    end = instance.end
    if end is not None and end != instance.root:
        ax.plot(*xy[end], marker="s", ms=9, color=STYLE["end"], ls="none", label="end")
    closed = " (closed tour)" if end == instance.root else ""
    ax.plot(
        *xy[instance.root], marker="*", ms=14, color=STYLE["start"], ls="none",
        label=f"start{closed}",
    )  # fmt: skip
    ax.set_aspect("equal", adjustable="box" if backdrop is not None else "datalim")
    if backdrop is not None:  # the nodes' part of the map, not the whole of it
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        pad = max(5.0, 0.15 * float(np.max(hi - lo)))
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_title(title or _title(instance, ev, name), fontsize=9)
    if instance.coords is None:
        ax.set_xlabel("scaled from the cost matrix (no coords)")
    elif not _costs_are_distances(instance, xy):
        ax.set_xlabel(
            "schematic: legs drawn straight; the costs (labels) are the instance's action "
            "costs" + (", along the map's corridors" if backdrop is not None else "")
        )
    ax.legend(loc="best", fontsize=STYLE["legend_size"], markerscale=0.7)
    return save(fig, out)


def _draw_nodes(ax: Any, instance: Instance, xy: np.ndarray, ev: Any) -> None:
    """The nodes as circles of area proportional to their reward, the visited ones
    filled, numbered up to :data:`NUMBERED` nodes."""
    rewards = np.asarray(instance.rewards, dtype=np.float64)
    top = float(rewards.max()) if rewards.size and rewards.max() > 0 else 1.0
    sizes = 10.0 + 190.0 * rewards / top
    visited = np.zeros(instance.n, dtype=bool)
    if ev is not None:
        visited[list(ev.path)] = True
    visited[instance.root] = False
    free = ~visited
    free[instance.root] = False
    ax.scatter(
        xy[free, 0], xy[free, 1], s=sizes[free], facecolors="none",
        edgecolors=STYLE["unvisited"], lw=0.8, label="node (area: reward)",
    )  # fmt: skip
    if visited.any():
        ax.scatter(
            xy[visited, 0], xy[visited, 1], s=sizes[visited], c=STYLE["visited"],
            alpha=0.7, label="visited",
        )  # fmt: skip
    if instance.n <= NUMBERED:
        _number_nodes(ax, xy, set() if ev is None else set(ev.path))


def _draw_path(ax: Any, xy: np.ndarray, ev: Any) -> None:
    """The path node to node with arrows, each visited node labelled with its arrival
    cost."""
    pts = xy[list(ev.path)]
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        ax.annotate(
            "", xy=(x1, y1), xytext=(x0, y0),
            arrowprops={"arrowstyle": "->", "color": STYLE["path"], "lw": 1.2},
        )  # fmt: skip
    ax.plot([], [], color=STYLE["path"], lw=1.2, label="path (labels: node @ arrival cost)")
    for node, a in zip(ev.path[1:], ev.arrival[1:], strict=True):
        ax.annotate(
            f"{node} @ {a:.4g}", tuple(xy[node]), fontsize=STYLE["label_size"] + 1,
            xytext=_away(xy, node), textcoords="offset points", color="darkred",
            ha="left" if _away(xy, node)[0] >= 0 else "right",
            bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.6},
        )  # fmt: skip


#: Up to this many nodes, every node is numbered; beyond, only the path's.
NUMBERED = 150


def _draw_backdrop(ax: Any, grid: Any) -> None:
    """The true map's walls, faded, behind the nodes."""
    w, h = grid.size_m
    ox, oy = grid.origin
    ax.imshow(
        np.where(grid.occupied, 0.55, 0.97), cmap="gray", vmin=0, vmax=1, origin="lower",
        extent=(ox, ox + w, oy, oy + h), alpha=0.6, interpolation="nearest",
    )  # fmt: skip
    ax.plot([], [], color="0.55", lw=4, label="walls (true map)")


def _number_nodes(ax: Any, xy: NDArray[np.float64], skip: set[int]) -> None:
    """Each node's index beside it, but those in ``skip`` (the path's, labelled apart)."""
    for v in range(len(xy)):
        if v not in skip:
            ax.annotate(
                str(v), tuple(xy[v]), fontsize=STYLE["label_size"] + 1, color="0.35",
                xytext=(3, -8), textcoords="offset points",
            )  # fmt: skip


def _away(xy: NDArray[np.float64], node: int) -> tuple[float, float]:
    """A label's offset (points) from ``node``, away from its nearest other node, so
    that the labels of near nodes part."""
    d = np.hypot(*(xy - xy[node]).T)
    d[node] = np.inf
    if not np.isfinite(d).any():
        return (4.0, 4.0)
    dx, dy = xy[node] - xy[int(np.argmin(d))]
    return (4.0 if dx >= 0 else -4.0, 4.0 if dy >= 0 else -10.0)


def _costs_are_distances(instance: Instance, xy: NDArray[np.float64]) -> bool:
    """Whether the costs are (to 5 %) the Euclidean distances of the drawn positions."""
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=-1))
    costs = np.asarray(instance.costs, dtype=np.float64)
    off = ~np.eye(instance.n, dtype=bool) & np.isfinite(costs)
    if not off.any():
        return True
    return bool(np.all(np.abs(costs[off] - d[off]) <= 0.05 * np.maximum(d[off], 1e-9) + 0.5))


def _title(instance: Instance, ev: Any, fallback: str | None = None) -> str:
    name = instance.meta.get("name") or fallback
    head = f"{name}: " if isinstance(name, str) and name else ""
    head += f"n = {instance.n}, budget {instance.budget:.4g}"
    if ev is None:
        return head
    state = "" if ev.feasible else ", INFEASIBLE"
    return (
        f"{head}; path of {len(ev.path)} nodes, objective {ev.objective:.4g}, "
        f"cost {ev.total_cost:.4g}{state}"
    )
