"""Pictures of the world model and of mission traces (matplotlib, Agg backend).

:func:`render_world` draws the true map faded, the robot's belief on the local map,
the frontier segments, the clusters with their IG, the topological graph, the robot and
its planned path; :func:`render_coverage` draws coverage versus time of one or more
traces.  Both write a PNG and return its path.
"""

from __future__ import annotations

import itertools
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt.plot import STYLE, figure, save
from figop_opt.world.explorer import World
from figop_opt.world.metric import FREE, OCCUPIED
from figop_opt.world.mission import MissionTrace

__all__ = ["render_coverage", "render_world", "study_plots"]

logger = logging.getLogger(__name__)


def render_world(
    world: World,
    path: str | os.PathLike[str],
    *,
    plan: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG of the world model.

    Parameters
    ----------
    world
        The world to draw.
    path
        Output file (``.png``).
    plan
        Planned path as node keys (``"robot"`` then cluster keys), drawn along the
        routes the robot would drive: the first leg as :meth:`World.route` gives it,
        the later ones along the topological graph between the clusters' frontier
        nodes (a straight dashed line where there is none).
    title
        Figure title; the map name and mission time by default.

    Returns
    -------
    Path
        The file written.
    """
    g = world.map
    w, h = g.size_m
    ox, oy = g.origin
    fig = figure(min(16.0, 3 + 10 * w / max(w, h)), min(12.0, 1 + 10 * h / max(w, h)))
    ax = fig.add_subplot(1, 1, 1)
    _draw_maps(ax, world)
    _draw_graph(ax, world)
    if plan:
        _draw_plan(ax, world, plan)
    ax.plot(*world.pose, marker="*", color=STYLE["start"], ms=12, ls="none", label="robot")
    ax.set_xlim(ox, ox + w)
    ax.set_ylim(oy, oy + h)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title
        or f"{g.name}: t = {world.time:.0f} s, {len(world.clusters)} clusters, "
        f"free area seen {world.coverage.free_area:.0f} m²"
    )
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(
        handles=handles + _shading_handles(), loc="upper right",
        fontsize=STYLE["legend_size"] - 1, markerscale=1.5,
    )  # fmt: skip
    return save(fig, path)


def _draw_maps(ax: Any, world: World) -> None:
    """The true map, the free area seen, the local map's belief with its box, and the
    frontier cells."""
    g = world.map
    w, h = g.size_m
    ox, oy = g.origin
    extent = (ox, ox + w, oy, oy + h)
    layer = {"origin": "lower", "interpolation": "nearest"}
    ax.imshow(np.where(g.occupied, 0.55, 0.95), cmap="gray", vmin=0, vmax=1, extent=extent,
              alpha=0.5, **layer)  # fmt: skip
    seen = world.coverage.seen & g.free
    ax.imshow(np.ma.masked_where(~seen, seen), cmap="Greens", vmin=0, vmax=3, extent=extent,
              alpha=0.35, **layer)  # fmt: skip
    local = world.local
    res = g.resolution
    r0, c0 = local.corner
    lext = (
        ox + c0 * res,
        ox + (c0 + local.cells) * res,
        oy + r0 * res,
        oy + (r0 + local.cells) * res,
    )
    belief = np.full(local.state.shape, np.nan)
    belief[local.state == FREE] = 1.0
    belief[local.state == OCCUPIED] = 0.0
    ax.imshow(np.ma.masked_invalid(belief), cmap="bone", vmin=-0.2, vmax=1.2, extent=lext,
              alpha=0.8, **layer)  # fmt: skip
    ax.add_patch(_rect(lext))
    if world.detector.mask is not None:
        rr, cc = np.nonzero(world.detector.mask)
        ax.scatter(ox + (cc + c0 + 0.5) * res, oy + (rr + r0 + 0.5) * res, s=1, c="orange",
                   label="frontier cells")  # fmt: skip


def _draw_graph(ax: Any, world: World) -> None:
    """The topological graph, its breadcrumbs, and the clusters sized by their IG."""
    graph = world.topo.graph
    for u, v in graph.edges():
        (x1, y1), (x2, y2) = graph.nodes[u]["pos"], graph.nodes[v]["pos"]
        ax.plot([x1, x2], [y1, y2], color="tab:blue", lw=0.4, alpha=0.5)
    crumbs = np.asarray([graph.nodes[v]["pos"] for v in world.topo.nodes_of("breadcrumb")])
    if crumbs.size:
        ax.scatter(crumbs[:, 0], crumbs[:, 1], s=3, c="tab:blue", label="breadcrumbs")
    if not world.clusters:
        return
    cen = np.asarray([c.centroid for c in world.clusters])
    ig = np.asarray([c.ig for c in world.clusters])
    ax.scatter(cen[:, 0], cen[:, 1], s=20 + 200 * ig / ig.max(), facecolors="none",
               edgecolors="red", label="clusters (size: IG)")  # fmt: skip
    for c in world.clusters:
        ax.annotate(f"{c.key}: {c.ig:.0f}", c.centroid, fontsize=6, color="darkred",
                    xytext=(3, 3), textcoords="offset points")  # fmt: skip


def _shading_handles() -> list[Any]:
    """Legend entries of what is drawn as shading, a box or thin lines (imshow layers
    and edges have no legend entries of their own)."""
    from matplotlib.lines import Line2D  # heavy: see figure
    from matplotlib.patches import Patch  # heavy: see figure

    bone = _cmap("bone")
    return [
        Patch(color=_cmap("Greens")(0.33), alpha=0.35, label="seen (free area covered)"),
        Patch(color=bone(1.2 / 1.4), label="local map: believed free"),
        Patch(color=bone(0.2 / 1.4), label="local map: believed occupied"),
        Line2D([], [], color="black", lw=0.8, ls="--", label="local map extent"),
        Line2D([], [], color="tab:blue", lw=0.8, alpha=0.6, label="topological edges"),
        Patch(color="0.55", alpha=0.5, label="walls (true map)"),
    ]


def _cmap(name: str) -> Any:
    from matplotlib import colormaps  # heavy: see figure

    return colormaps[name]


def _cells_xy(world: World, cells: NDArray[np.intp]) -> NDArray[np.float64]:
    """Plane positions of world cells (row, column): their centres."""
    g = world.map
    ox, oy = g.origin
    res = g.resolution
    return np.column_stack([ox + (cells[:, 1] + 0.5) * res, oy + (cells[:, 0] + 0.5) * res])


def _draw_plan(ax: Any, world: World, plan: Sequence[str]) -> None:
    """The plan's legs along their routes (see :func:`render_world`), the clusters it
    visits numbered in order."""
    known = {c.key: c for c in world.clusters}
    visits = [known[k] for k in plan[1:] if k in known]
    if not visits:
        return
    legs: list[tuple[NDArray[np.float64], bool]] = []
    first = world.route(visits[0])
    if len(first):
        legs.append((_cells_xy(world, first), True))
    else:
        legs.append((np.asarray([world.pose, visits[0].centroid]), False))
    for a, b in itertools.pairwise(visits):
        cells = _topo_route(world, a.representative, b.representative)
        if cells is None:
            legs.append((np.asarray([a.centroid, b.centroid]), False))
        else:
            legs.append((_cells_xy(world, cells), True))
    label_real, label_straight = "plan (its routes)", "plan (no route known: straight)"
    for xy, real in legs:
        ax.plot(
            xy[:, 0], xy[:, 1], color=STYLE["path"], lw=1.2, ls="-" if real else ":",
            label=label_real if real else label_straight,
        )  # fmt: skip
        if real:
            label_real = "_"
        else:
            label_straight = "_"
    for k, c in enumerate(visits, start=1):
        ax.annotate(
            str(k), c.centroid, fontsize=STYLE["label_size"] + 1, color=STYLE["path"],
            fontweight="bold", xytext=(-8, -8), textcoords="offset points",
        )  # fmt: skip


def _topo_route(world: World, u: int, v: int) -> NDArray[np.intp] | None:
    """World cells along the topological graph from node ``u`` to node ``v``, or None
    when the graph does not join them."""
    topo = world.topo
    dist, order, pred = topo.shortest([u])
    index = {node: k for k, node in enumerate(order)}
    if v not in index or not np.isfinite(dist[0, index[v]]):
        return None
    nodes = topo.route(order, pred[0], v)
    return None if len(nodes) < 2 else topo.cells_along(nodes)


def _rect(ext: tuple[float, float, float, float]):  # type: ignore[no-untyped-def]
    from matplotlib.patches import Rectangle  # heavy: see figure

    return Rectangle(
        (ext[0], ext[2]), ext[1] - ext[0], ext[3] - ext[2], fill=False, ec="black", lw=0.8, ls="--"
    )


def render_coverage(
    traces: Sequence[MissionTrace] | MissionTrace,
    path: str | os.PathLike[str],
    *,
    labels: Sequence[str] | None = None,
) -> Path:
    """Write a PNG of covered free area (share of the reachable area) versus mission
    time for one or more traces, each labelled by its planner and map unless ``labels``
    are given."""
    items = [traces] if isinstance(traces, MissionTrace) else list(traces)
    if labels is not None and len(labels) != len(items):
        raise ValueError(f"labels has {len(labels)} entries for {len(items)} traces")
    fig = figure(7.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for k, tr in enumerate(items):
        share = 100 * tr.free_coverages() / tr.reachable_area
        name = f"{tr.planner} on {tr.map_name}" if tr.planner else tr.map_name
        ax.step(tr.times(), share, where="post", label=labels[k] if labels else name)
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("covered free area (% of reachable)")
    # Scaled to what is reached: a short run's curve is not a flat line at the bottom.
    top = max((float(np.max(100 * tr.free_coverages() / tr.reachable_area)) for tr in items),
              default=100.0)  # fmt: skip
    ax.set_ylim(0, min(100.0, max(5.0, 1.1 * top)))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=STYLE["legend_size"] + 1)
    return save(fig, path)


def study_plots(rows: Sequence[dict[str, Any]], folder: str | os.PathLike[str]) -> list[Path]:
    """The mission study's pictures: per world of the ``table`` group, the coverage
    curves (mean and min-max band per planner, Fig. 4c); box plots of the time to 95 %
    and of the coverage at 30 min; for the ``regularization`` group, box plots of the
    heading change between consecutive episodes (Fig. 6b).  Returns the files."""
    out = Path(folder)
    table = [r for r in rows if r["kind"] == "table"]
    worlds = list(dict.fromkeys(r["world"] for r in table))
    written = [_coverage_curves(table, world, out) for world in worlds]
    at = min(1800.0, max((r.get("duration", 1800.0) for r in table), default=1800.0))
    for field, label, name in (
        ("t95", "time to 95 % of the free area (min)", "box_t95.png"),
        ("coverage_30", f"coverage at {at / 60:g} min (m², sensor footprint)",
         "box_coverage30.png"),
    ):  # fmt: skip
        if not table:
            break
        if field == "t95" and all(r["t95"] is None for r in table):
            logger.info("no mission reached 95 %% of the free area: no %s", name)
            continue
        written.append(_box_plots(table, worlds, field, label, out / name))
    reg = [r for r in rows if r["kind"] == "regularization"]
    if reg:
        fig = figure(5.0, 4.0)
        ax = fig.add_subplot(1, 1, 1)
        names = list(dict.fromkeys(r["planner"] for r in reg))
        data = [
            np.degrees(np.concatenate([r["headings"] for r in reg if r["planner"] == p]))
            for p in names
        ]
        _boxes(ax, data, names)
        ax.set_ylabel("heading change between episodes (deg)")
        ax.set_title("mine: heading change between episodes")
        written.append(save(fig, out / "box_heading.png"))
    return written


def _coverage_curves(table: Sequence[dict[str, Any]], world: str, out: Path) -> Path:
    """One world's coverage curves: mean and min-max band per planner."""
    fig = figure(7.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for p in dict.fromkeys(r["planner"] for r in table if r["world"] == world):
        rs = [r for r in table if r["world"] == world and r["planner"] == p]
        # A mission that ended early keeps its coverage to the end of the longest.
        grid = np.arange(0.0, max(r["duration"] for r in rs) + 1e-9, 10.0)
        cov = np.stack([_hold(np.asarray(r["curve"]), grid) for r in rs])
        t = grid / 60
        (line,) = ax.plot(t, cov.mean(axis=0), label=f"{p} ({len(rs)})")
        ax.fill_between(t, cov.min(axis=0), cov.max(axis=0), color=line.get_color(), alpha=0.15)
    ax.set_xlabel("mission time (min)")
    ax.set_ylabel("coverage (m², sensor footprint)")
    ax.set_title(f"{world}: mean and min-max over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, out / f"coverage_{_slug(world)}.png")


def _box_plots(
    table: Sequence[dict[str, Any]], worlds: Sequence[str], field: str, label: str, path: Path
) -> Path:
    """Box plots of one measure per planner, one panel a world."""
    fig = figure(3.5 * max(1, len(worlds)), 4.0)
    for k, world in enumerate(worlds):
        ax = fig.add_subplot(1, len(worlds), k + 1)
        names, data = [], []
        for p in dict.fromkeys(r["planner"] for r in table if r["world"] == world):
            vals = [r[field] for r in table if r["world"] == world and r["planner"] == p]
            got = [v / 60 if field == "t95" else v for v in vals if v is not None]
            names.append(f"{p} ({len(got)}/{len(vals)})" if field == "t95" else p)
            data.append(got or [np.nan])
        _boxes(ax, data, names)
        if all(np.isnan(d).all() for d in map(np.asarray, data)):
            ax.text(0.5, 0.5, "95 % not reached", ha="center", transform=ax.transAxes)
        ax.set_title(world)
        ax.set_ylabel(label)
    return save(fig, path)


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:g} min" if seconds % 60 == 0 else f"{seconds:g} s"


def _hold(curve: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Footprint coverage of a study curve (rows: time, footprint, free) at times
    ``t``: the last value at or before each time."""
    k = np.searchsorted(curve[:, 0], t, side="right") - 1
    out: np.ndarray = curve[np.clip(k, 0, len(curve) - 1), 1]
    return out


def _boxes(ax, data: Sequence[Any], names: Sequence[str]) -> None:  # type: ignore[no-untyped-def]
    # Box from the first to the third quartile, median line, mean diamond (as Fig. 6b).
    ax.boxplot(data, showmeans=True, meanprops={"marker": "D"}, showfliers=False)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, fontsize=8)
    ax.grid(alpha=0.3, axis="y")


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in Path(name).stem)
