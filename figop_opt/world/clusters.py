"""Frontier clusters: DBSCAN on the frontier nodes, with keys stable across episodes.

Frontier nodes are grouped by :class:`sklearn.cluster.DBSCAN` (``eps`` metres,
``min_samples=1``: every frontier belongs to a cluster).  A cluster's IG is the sum of
its members'; its centroid is the IG-weighted mean of their positions; its
*representative* is the member nearest that centroid (the node the action costs are
measured from).

Keys: each new cluster takes the key of the previous episode's cluster with which it
shares the most member nodes (ties: the nearer centroid); clusters sharing none take the
key of the nearest unclaimed previous cluster within ``eps`` of their centroid, and
otherwise a fresh key ``"c<number>"``.  No key is given twice in one episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sklearn.cluster import DBSCAN

__all__ = ["Cluster", "ClusterTracker"]


@dataclass(frozen=True)
class Cluster:
    """One frontier cluster.

    Attributes
    ----------
    key
        Stable key (``"c<number>"``).
    members
        Frontier node ids of the topological map.
    centroid
        IG-weighted mean position (m).
    ig
        Sum of the members' information gain.
    representative
        The member nearest the centroid.
    """

    key: str
    members: tuple[int, ...]
    centroid: tuple[float, float]
    ig: float
    representative: int


class ClusterTracker:
    """Cluster frontier nodes episode after episode, keeping keys stable.

    Parameters
    ----------
    eps
        DBSCAN neighbourhood (m), ``> 0`` (default 3 m).

    Raises
    ------
    ValueError
        If ``eps`` is not positive.
    """

    def __init__(self, eps: float = 3.0) -> None:
        if not (math.isfinite(eps) and eps > 0):
            raise ValueError(f"eps must be > 0, got {eps!r}")
        self.eps = float(eps)
        self.clusters: list[Cluster] = []
        self._next = 0

    def update(
        self, nodes: list[int], positions: list[tuple[float, float]], gains: list[float]
    ) -> list[Cluster]:
        """Cluster this episode's frontier nodes and return the clusters, largest IG
        first (ties by key)."""
        if len(nodes) != len(positions) or len(nodes) != len(gains):
            raise ValueError(
                f"nodes, positions and gains differ in length: "
                f"{len(nodes)}, {len(positions)}, {len(gains)}"
            )
        if not nodes:
            self.clusters = []
            return []
        pts = np.asarray(positions, dtype=float).reshape(-1, 2)
        ig = np.asarray(gains, dtype=float)
        labels = DBSCAN(eps=self.eps, min_samples=1).fit_predict(pts)
        groups = []
        for lab in np.unique(labels):
            idx = np.flatnonzero(labels == lab)
            w = ig[idx]
            centre = (
                (pts[idx] * w[:, None]).sum(axis=0) / w.sum()
                if w.sum() > 0
                else pts[idx].mean(axis=0)
            )
            rep = idx[int(np.argmin(((pts[idx] - centre) ** 2).sum(axis=1)))]
            groups.append(
                (
                    tuple(nodes[i] for i in idx),
                    (float(centre[0]), float(centre[1])),
                    float(w.sum()),
                    nodes[int(rep)],
                )
            )
        keys = self._match(groups)
        out = [Cluster(k, m, c, g, r) for k, (m, c, g, r) in zip(keys, groups, strict=True)]
        out.sort(key=lambda c: (-c.ig, c.key))
        self.clusters = out
        return out

    def _match(
        self, groups: list[tuple[tuple[int, ...], tuple[float, float], float, int]]
    ) -> list[str]:
        prev = self.clusters
        keys: list[str | None] = [None] * len(groups)
        used: set[str] = set()

        def claim(ranked: list[tuple[tuple[float, float], int, str]]) -> None:
            for _, g, key in sorted(ranked):
                if keys[g] is None and key not in used:
                    keys[g] = key
                    used.add(key)

        # By shared members, the largest overlaps first (ties: the nearer centroid).
        ranked = []
        for g, (members, centre, _, _) in enumerate(groups):
            ms = set(members)
            for p in prev:
                shared = len(ms.intersection(p.members))
                if shared:
                    ranked.append(((-float(shared), math.dist(centre, p.centroid)), g, p.key))
        claim(ranked)
        # By centroid within eps, the nearest first.
        ranked = []
        for g, (_, centre, _, _) in enumerate(groups):
            if keys[g] is None:
                for p in prev:
                    d = math.dist(centre, p.centroid)
                    if d <= self.eps:
                        ranked.append(((d, 0.0), g, p.key))
        claim(ranked)
        out = []
        for key in keys:
            if key is None:
                key = f"c{self._next}"
                self._next += 1
            out.append(key)
        return out
