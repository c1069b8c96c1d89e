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

__all__ = ["STYLE", "figure", "layout", "plot_instance", "save"]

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
) -> Path:
    """Write a PNG of ``instance``, with ``path`` drawn on it when given.

    Nodes are circles of area proportional to their reward (visited ones filled in the
    path's colour); the root is a star, a fixed end a square.  The path is drawn node
    to node with arrows, and each visited node is labelled with its arrival (the
    accumulated cost, as :func:`figop_opt.evaluate.evaluate` sums it).  The title gives
    the objective, the path's cost and the budget.

    Parameters
    ----------
    instance
        The instance to draw.
    out
        Output file (``.png``).
    path
        A path as node indices from the root (checked by the evaluator).
    title
        Figure title; by default the instance's name (its ``meta["name"]``), its size
        and the path's figures.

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
    if Path(out).suffix.lower() != ".png":
        raise ValueError(f"out must be a .png file, got {os.fspath(out)!r}")
    ev = None if path is None else evaluate(instance, path)
    if ev is not None:
        for node in ev.path:
            if not 0 <= node < instance.n:
                raise IndexError(f"path: node {node} is out of range 0..{instance.n - 1}")
    xy = layout(instance)
    rewards = np.asarray(instance.rewards, dtype=np.float64)
    top = float(rewards.max()) if rewards.size and rewards.max() > 0 else 1.0
    sizes = 10.0 + 190.0 * rewards / top
    visited = np.zeros(instance.n, dtype=bool)
    if ev is not None:
        visited[list(ev.path)] = True
    visited[instance.root] = False
    span = np.ptp(xy, axis=0)
    ratio = float(span[0] / span[1]) if span[1] > 0 else 1.0
    ratio = min(max(ratio, 0.5), 2.0)
    fig = figure(3.0 + 6.0 * ratio, 1.5 + 6.0)
    ax = fig.add_subplot(1, 1, 1)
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
    if ev is not None and len(ev.path) > 1:
        pts = xy[list(ev.path)]
        for (x0, y0), (x1, y1) in itertools.pairwise(pts):
            ax.annotate(
                "", xy=(x1, y1), xytext=(x0, y0),
                arrowprops={"arrowstyle": "->", "color": STYLE["path"], "lw": 1.2},
            )  # fmt: skip
        ax.plot([], [], color=STYLE["path"], lw=1.2, label="path (labels: arrival cost)")
        for node, a in zip(ev.path[1:], ev.arrival[1:], strict=True):
            ax.annotate(
                f"{a:.4g}", tuple(xy[node]), fontsize=STYLE["label_size"],
                xytext=(4, 4), textcoords="offset points", color="darkred",
            )  # fmt: skip
    end = instance.end
    if end is not None and end != instance.root:
        ax.plot(*xy[end], marker="s", ms=9, color=STYLE["end"], ls="none", label="end")
    closed = " (closed tour)" if end == instance.root else ""
    ax.plot(
        *xy[instance.root], marker="*", ms=14, color=STYLE["start"], ls="none",
        label=f"start{closed}",
    )  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title or _title(instance, ev), fontsize=9)
    if instance.coords is None:
        ax.set_xlabel("scaled from the cost matrix (no coords)")
    ax.legend(loc="best", fontsize=STYLE["legend_size"], markerscale=0.7)
    return save(fig, out)


def _title(instance: Instance, ev: Any) -> str:
    name = instance.meta.get("name")
    head = f"{name}: " if isinstance(name, str) else ""
    head += f"n = {instance.n}, budget {instance.budget:.4g}"
    if ev is None:
        return head
    state = "" if ev.feasible else ", INFEASIBLE"
    return (
        f"{head}; path of {len(ev.path)} nodes, objective {ev.objective:.4g}, "
        f"cost {ev.total_cost:.4g}{state}"
    )
