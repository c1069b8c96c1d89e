"""The global topological map: breadcrumbs in the robot's wake and frontier nodes.

A :class:`networkx.Graph` whose nodes carry ``kind`` (``"breadcrumb"`` or
``"frontier"``), ``pos`` (world metres) and ``cell`` (world cell), and frontier nodes
also ``ig``.  A breadcrumb is dropped whenever the robot is ``spacing`` metres from every
existing one (retracing old ground adds none).  Every edge is weighted by the local
planner's cost ``rho_l`` (edge attribute ``weight``) over the grid path it found
(``cells``, world cells from the lower-numbered end): once, at creation, never updated
afterwards ("due to range and computational limitations, edge weights are computed only
once, despite changes in risk assessment over time", the paper, Section IV-A).
``rho_g`` is the shortest path on this graph (Dijkstra, with ``scipy.sparse.csgraph``
on the graph's adjacency).

Which edges are made depends on ``roadmap``:

- ``"sparse"`` (default), the paper's topological map, PLGRIM's Global Information
  Roadmap (Kim et al. 2021): a sparse graph of breadcrumbs "generated in the robot's
  wake" and frontiers, with edges "between two nodes within a neighborhood".  A new
  breadcrumb is joined to the previous one (the stretch the robot just drove) and to the
  nodes within ``radius`` (3 m by default: 1.5 breadcrumb spacings, so that a crumb
  meets the crumbs of a pass beside or across its own; loops close there); when the
  robot comes back within ``spacing`` of an old breadcrumb, the way from the previous
  breadcrumb to it is an edge too.  A frontier node is joined to the roadmap node it was
  seen from (the robot's breadcrumb at the time; if the local planner does not connect
  the two, the nearest node it does connect within the window) and to the nodes within
  ``radius``: no frontier is dropped for want of a node within a radius.  A path between
  two places therefore follows the robot's trail, and ``rho_g`` is longer than the
  direct ``rho_l`` wherever the trail wanders (the loops that the paper's figure of the
  multi-fidelity graph shows the metric map closing).
- ``"dense"``: every new node is joined to every node within ``radius`` (10 m by
  default) that lies on known free cells of the local map, and always to the latest
  breadcrumb; so ``rho_g`` is nearly the local shortest path wherever the window reached
  (the roadmap of generator version 1 and the ``-v1`` sets).

Frontier nodes follow the frontier segments of the local map: a segment keeps the
nearest frontier node within ``match`` metres of it (its IG refreshed), so that a
frontier near a node never gets a second one; a node whose anchor cell is a known free
cell of the window (``match`` + 2 m from its edge), the only kind that can be checked,
is removed when no segment passes near it (its frontier has been explored) or when a
nearer node keeps its segment; a segment that keeps no node gets a new one.  Other
frontier nodes are remembered as they were.

A kept node's IG is by default the peak of its segment's (``ig_memory``): IG is the
gain of what lies beyond the frontier, and what the robot sees of it while still on its
way there is not a reason to value the frontier less.  With the latest value instead,
a frontier's IG falls as the robot drives towards it (part of what lies beyond comes
into range) while frontiers out of range keep the value they were last seen with, so
the plan turns away from the frontier it is about to reach.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from figop_opt.world.frontiers import Segment
from figop_opt.world.metric import LocalMap

__all__ = ["DEFAULT_RADIUS", "ROADMAPS", "FrontierChange", "IGMemory", "Roadmap", "TopologicalMap"]

logger = logging.getLogger(__name__)

#: How a kept frontier node's IG follows its segment: ``peak``, the largest value its
#: segment has had (the gain of what lies beyond the frontier, as first seen); ``latest``,
#: the segment's current value (which falls as the robot approaches and sees part of it).
IGMemory = Literal["peak", "latest"]

#: How the roadmap's edges are made (see the module docstring).
Roadmap = Literal["sparse", "dense"]
ROADMAPS = ("sparse", "dense")
#: The neighbourhood radius (m) of each roadmap when none is given.
DEFAULT_RADIUS: dict[str, float] = {"sparse": 3.0, "dense": 10.0}

#: Edge weights are clamped to this (m) so that coincident nodes stay joined in the
#: sparse adjacency, where a zero entry means "no edge".
_TINY = 1e-9


@dataclass(frozen=True)
class FrontierChange:
    """What one frontier update did: node ids added, removed and kept."""

    added: tuple[int, ...]
    removed: tuple[int, ...]
    kept: tuple[int, ...]


class TopologicalMap:
    """Breadcrumbs and frontier nodes joined by local-planner edges.

    Parameters
    ----------
    spacing
        Distance (m) between breadcrumbs, ``> 0``.
    radius
        Neighbourhood radius (m) within which a new node is joined to others, ``> 0``;
        None: :data:`DEFAULT_RADIUS` of the roadmap.
    match
        Distance (m) within which a frontier segment keeps an existing frontier node,
        ``>= 0``.
    ig_memory
        ``peak`` (default) or ``latest``: how a kept node's IG follows its segment.
    roadmap
        ``sparse`` (default, the paper's) or ``dense`` (see the module docstring).

    Raises
    ------
    ValueError
        Naming a bad parameter.
    """

    def __init__(
        self,
        *,
        spacing: float = 2.0,
        radius: float | None = None,
        match: float = 1.0,
        ig_memory: IGMemory = "peak",
        roadmap: Roadmap = "sparse",
    ) -> None:
        if roadmap not in ROADMAPS:
            raise ValueError(f"roadmap must be 'sparse' or 'dense', got {roadmap!r}")
        if radius is None:
            radius = DEFAULT_RADIUS[roadmap]
        for name, value, strict in (
            ("spacing", spacing, True),
            ("radius", radius, True),
            ("match", match, False),
        ):
            ok = math.isfinite(value) and (value > 0 if strict else value >= 0)
            if not ok:
                raise ValueError(f"{name} must be {'> 0' if strict else '>= 0'}, got {value!r}")
        if ig_memory not in ("peak", "latest"):
            raise ValueError(f"ig_memory must be 'peak' or 'latest', got {ig_memory!r}")
        self.spacing, self.radius, self.match = float(spacing), float(radius), float(match)
        self.ig_memory: IGMemory = ig_memory
        self.roadmap: Roadmap = roadmap
        self.graph = nx.Graph()
        #: World cells of frontier nodes reached without their frontier going away.
        self.blocked: list[tuple[int, int]] = []
        self.last_crumb: int | None = None
        self._next = 0

    # -- nodes -------------------------------------------------------------------------
    def nodes_of(self, kind: str) -> list[int]:
        """Ids of the nodes of one kind, in creation order."""
        return [v for v, k in self.graph.nodes(data="kind") if k == kind]

    def pos(self, node: int) -> tuple[float, float]:
        """World position (m) of a node."""
        out: tuple[float, float] = self.graph.nodes[node]["pos"]
        return out

    def cell(self, node: int) -> tuple[int, int]:
        """World cell of a node."""
        out: tuple[int, int] = self.graph.nodes[node]["cell"]
        return out

    def reach(
        self, local: LocalMap, source: tuple[int, int], pos: tuple[float, float]
    ) -> dict[int, float]:
        """``rho_l`` from a known free window cell (at world position ``pos``) to the
        nodes within ``radius`` of ``pos`` and the latest breadcrumb, those it reaches
        on the local map only; one search, so :meth:`LocalMap.path` may follow."""
        near = [
            v
            for v, p in self.graph.nodes(data="pos")
            if math.dist(p, pos) <= self.radius or v == self.last_crumb
        ]
        cells = [local.from_world(self.cell(v)) for v in near]
        usable = [i for i, c in enumerate(cells) if local.is_free(c)]
        costs = local.search(source, [cells[i] for i in usable])  # type: ignore[misc]
        return {near[i]: float(c) for i, c in zip(usable, costs, strict=True) if math.isfinite(c)}

    def _seen_from(self, local: LocalMap, source: tuple[int, int]) -> dict[int, float]:
        """The sparse roadmap's tie of a new frontier node (at window cell ``source``)
        when neither the breadcrumb it was seen from nor a node within the neighbourhood
        is connected to it on the local map: the nearest node of the window that is, by
        ``rho_l``; empty if none is."""
        nodes = list(self.graph.nodes)
        cells = [local.from_world(self.cell(v)) for v in nodes]
        usable = [i for i, c in enumerate(cells) if local.is_free(c)]
        if not usable:
            return {}
        costs = local.search(source, [cells[i] for i in usable])  # type: ignore[misc]
        finite = [
            (float(c), nodes[i]) for i, c in zip(usable, costs, strict=True) if math.isfinite(c)
        ]
        if not finite:
            return {}
        cost, node = min(finite)
        return {node: cost}  # settled by the search above, so its path can be traced

    def _add(self, kind: str, cell: tuple[int, int], local: LocalMap, **attrs: float) -> int | None:
        """Add a node at a world cell and join it; None (nothing added) if it reaches no
        node of the graph (the first node excepted)."""
        window = local.from_world(cell)
        if not local.is_free(window):
            return None
        assert window is not None
        pos = local.world.centre_of(*cell)
        reached = self.reach(local, window, pos)
        if self.roadmap == "sparse" and kind == "frontier" and not reached:
            reached = self._seen_from(local, window)
        # The last search (of reach, or of the fallback) settled every node reached.
        edges = [
            (other, max(cost, _TINY), local.path(local.from_world(self.cell(other))))  # type: ignore[arg-type]
            for other, cost in reached.items()
        ]
        if self.graph.number_of_nodes() and not edges:
            return None
        node = self._next
        self._next += 1
        self.graph.add_node(node, kind=kind, pos=pos, cell=cell, **attrs)
        for other, cost, path in edges:
            # ``cells`` runs from the lower id to the higher: the new node is the higher.
            self.graph.add_edge(other, node, weight=cost, cells=path[::-1])
        return node

    def drop_breadcrumb(self, local: LocalMap, x: float, y: float) -> int | None:
        """Drop a breadcrumb at the robot's position if it is ``spacing`` from every
        breadcrumb (or there is none); return its id, or None."""
        crumbs = self.nodes_of("breadcrumb")
        if crumbs:
            pts = np.asarray([self.pos(v) for v in crumbs])
            d = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
            near = int(np.argmin(d))
            if d[near] < self.spacing:
                # Retracing old ground: the nearest crumb is the robot's way in.
                if self.roadmap == "sparse":
                    self._join_trail(local, crumbs[near])
                self.last_crumb = crumbs[near]
                return None
        cell = local.world.cell_of(x, y)
        if cell is None:
            raise ValueError(f"robot position ({x!r}, {y!r}) is outside the map")
        node = self._add("breadcrumb", cell, local)
        if node is not None:
            self.last_crumb = node
        return node

    def _join_trail(self, local: LocalMap, crumb: int) -> None:
        """The sparse roadmap's edge from the previous breadcrumb to the old one the
        robot came back to (the stretch it just drove), if the two are not yet joined
        and the local planner connects them."""
        last = self.last_crumb
        if last is None or last == crumb or self.graph.has_edge(last, crumb):
            return
        a, b = local.from_world(self.cell(last)), local.from_world(self.cell(crumb))
        if not (local.is_free(a) and local.is_free(b)):
            return
        cost = float(local.search(a, [b])[0])  # type: ignore[arg-type, list-item]
        if not math.isfinite(cost):
            return
        path = local.path(b)  # type: ignore[arg-type]
        lo, hi = (last, crumb) if last < crumb else (crumb, last)
        self.graph.add_edge(
            lo, hi, weight=max(cost, _TINY), cells=path if last == lo else path[::-1]
        )

    def update_frontiers(self, local: LocalMap, segments: list[Segment]) -> FrontierChange:
        """Follow the local map's frontier segments (see the module docstring)."""
        res = local.world.resolution
        world_cells = [s.cells + np.asarray(local.corner) for s in segments]
        # Only a node whose own cell the local map knows (again), away from the window's
        # edge (where its segment may be cut off), can be checked: it goes when no
        # segment passes near it, or when a nearer node represents its segment.  Every
        # node in the window, checkable or not, may claim the segment nearest it, so
        # that a segment near a node never gets a second one (unchecked nodes were
        # passed over, and their segments got a new node at every refresh).
        edge = math.ceil((self.match + 2.0) / res)
        taken: dict[int, tuple[float, int, bool]] = {}  # segment -> (distance, node, checkable)
        removed = []
        for v in self.nodes_of("frontier"):
            wc = local.from_world(self.cell(v))
            if wc is None:
                continue
            checkable = edge <= min(wc) and max(wc) < local.cells - edge and local.is_free(wc)
            here = np.asarray(self.cell(v))
            best, best_d = -1, math.inf
            for k, cells in enumerate(world_cells):
                d = float(np.sqrt(((cells - here) ** 2).sum(axis=1).min())) * res
                if d < best_d:
                    best, best_d = k, d
            if best >= 0 and best_d <= self.match:
                if best not in taken or best_d < taken[best][0]:
                    if best in taken and taken[best][2]:
                        removed.append(taken[best][1])
                    taken[best] = (best_d, v, checkable)
                elif checkable:
                    removed.append(v)
            elif checkable:
                removed.append(v)
        for v in removed:
            self.graph.remove_node(v)
        kept = []
        for k, (_, v, _) in taken.items():
            node = self.graph.nodes[v]
            node["ig"] = (
                max(node["ig"], segments[k].ig) if self.ig_memory == "peak" else segments[k].ig
            )
            kept.append(v)
        added = []
        for k, seg in enumerate(segments):
            if k in taken:
                continue
            cells = self._unblocked(world_cells[k], res)
            if len(cells) == 0:
                continue  # observed from every cell of it that was tried: unobservable
            centre = np.asarray(seg.centroid)
            pts = np.asarray([local.world.centre_of(*c) for c in cells])
            anchor = cells[int(np.argmin(((pts - centre) ** 2).sum(axis=1)))]
            node = self._add("frontier", (int(anchor[0]), int(anchor[1])), local, ig=seg.ig)
            if node is None:
                logger.debug("frontier segment at %s reaches no node; skipped", seg.centroid)
            else:
                added.append(node)
        return FrontierChange(tuple(added), tuple(removed), tuple(sorted(kept)))

    def block(self, node: int) -> None:
        """Remove a frontier node whose frontier could not be observed from its own cell
        (it was reached and is still there: what lies beyond is in the shadow of a
        corner for that cell).  No new node is anchored within ``match`` of that cell,
        so the segment gets one elsewhere along it, and none once every part of it has
        been tried."""
        self.blocked.append(self.cell(node))
        self.graph.remove_node(node)

    def _unblocked(self, cells: NDArray[np.intp], res: float) -> NDArray[np.intp]:
        if not self.blocked:
            return cells
        bl = np.asarray(self.blocked, dtype=float)
        d = np.sqrt(((cells[:, None, :] - bl[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        out: NDArray[np.intp] = cells[d * res > self.match]
        return out

    # -- rho_g ---------------------------------------------------------------------------
    def shortest(
        self, sources: list[int], extra: dict[int, float] | None = None
    ) -> tuple[NDArray[np.float64], list[int], NDArray[np.int32]]:
        """``rho_g`` from each source to every node.

        Parameters
        ----------
        sources
            Node ids; ``-1`` stands for a virtual node joined to the nodes of ``extra``
            (``{node: cost}``), the robot's position.
        extra
            Edges of the virtual node.

        Returns
        -------
        distances, order, predecessors
            ``distances[s, k]`` from ``sources[s]`` to node ``order[k]`` (the virtual
            node last, if any); predecessors as indices into ``order`` (-9999: none).
        """
        order = list(self.graph.nodes)
        index = {v: k for k, v in enumerate(order)}
        rows, cols, vals = [], [], []
        for u, v, w in self.graph.edges(data="weight"):
            rows += [index[u], index[v]]
            cols += [index[v], index[u]]
            vals += [w, w]
        size = len(order)
        if extra is not None:
            for v, w in extra.items():
                rows += [size, index[v]]
                cols += [index[v], size]
                vals += [max(w, _TINY)] * 2
            size += 1
            index[-1] = len(order)
            order = [*order, -1]
        adj = csr_matrix((vals, (rows, cols)), shape=(size, size))
        dist, pred = dijkstra(
            adj, directed=False, indices=[index[s] for s in sources], return_predecessors=True
        )
        return np.atleast_2d(dist), order, np.atleast_2d(pred)

    def route(self, order: list[int], pred: NDArray[np.int32], target: int) -> list[int]:
        """The node sequence from the source of ``pred`` (a row of :meth:`shortest`'s
        predecessors) to ``target``, source first."""
        index = {v: k for k, v in enumerate(order)}
        out = [target]
        k = index[target]
        while pred[k] >= 0:
            k = int(pred[k])
            out.append(order[k])
        return out[::-1]

    def edge_cells(self, u: int, v: int) -> NDArray[np.intp]:
        """World cells of the edge's grid path from ``u`` to ``v``."""
        cells: NDArray[np.intp] = self.graph.edges[u, v]["cells"]
        return cells if u < v else cells[::-1]

    def cells_along(self, nodes: Sequence[int]) -> NDArray[np.intp]:
        """World cells of the walk through ``nodes`` (at least two) along their edges,
        each node's cell once."""
        parts = [self.edge_cells(nodes[0], nodes[1])]
        parts += [self.edge_cells(u, v)[1:] for u, v in itertools.pairwise(nodes[1:])]
        return np.concatenate(parts)
