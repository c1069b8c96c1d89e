"""The topological map, the frontier clusters and the instance of a moment: breadcrumbs
at their spacing, edges weighted once by the local planner, rho_g equal to a networkx
Dijkstra, explored frontiers removed; DBSCAN groups and stable keys; the instance's
costs finite, zero on the diagonal, never below the straight line, its budget and meta."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest

from figop_opt.evaluate import evaluate
from figop_opt.frontload import Exponential
from figop_opt.world import GridMap, Lidar, maze
from figop_opt.world.clusters import ClusterTracker
from figop_opt.world.explorer import World, WorldParams
from figop_opt.world.topo import TopologicalMap


def _corridor() -> GridMap:
    """A 40 x 6 m corridor (0.2 m cells) walled in, the robot at its west end."""
    occ = np.ones((30, 200), dtype=bool)
    occ[1:-1, 1:-1] = False
    return GridMap(occ, 0.2, start=(2.0, 3.0))


def _walk(world: World, to_x: float, step: float = 1.0, refresh: bool = False) -> None:
    while world.pose[0] < to_x - 1e-9:
        world.pose = (min(to_x, world.pose[0] + step), world.pose[1])
        world.time += step
        world.observe()
        if refresh:
            world.refresh()


def test_breadcrumbs_at_their_spacing_and_edges_weighted_once() -> None:
    """Walking a corridor drops a breadcrumb every `spacing` metres, each joined to
    the previous one; an edge's weight never changes once it exists."""
    world = World(_corridor(), WorldParams(spacing=2.0, risk_noise=0.0))
    _walk(world, 12.0, step=0.5)
    crumbs = world.topo.nodes_of("breadcrumb")
    xs = [world.topo.pos(v)[0] for v in crumbs]
    gaps = np.diff(xs)
    # At least `spacing` apart, and dropped within one step (plus a cell) of it.
    assert np.all(gaps >= 2.0 - 1e-9) and np.all(gaps <= 2.0 + 0.5 + 0.2 + 1e-9)
    assert len(crumbs) >= 4
    g = world.topo.graph
    for u, v in itertools.pairwise(crumbs):
        assert g.has_edge(u, v)
        assert g.edges[u, v]["weight"] >= math.dist(world.topo.pos(u), world.topo.pos(v)) - 1e-9
    before = {(u, v): w for u, v, w in g.edges(data="weight")}
    world.local.risk_weight = 50.0  # the planner's costs change from now on...
    world.local._mcp = None
    _walk(world, 20.0)
    after = {(u, v): w for u, v, w in world.topo.graph.edges(data="weight")}
    for edge, w in before.items():
        if edge in after:
            assert after[edge] == w  # ...but no existing edge is re-weighted


def test_rho_g_equals_networkx_dijkstra_and_edge_paths_connect() -> None:
    """rho_g from the sparse Dijkstra equals networkx's on the same graph; each stored
    edge path runs between its two nodes' cells over free cells."""
    world = _explore(WorldParams(risk_noise=0.0), episodes=30)
    topo = world.topo
    g = topo.graph
    nodes = list(g.nodes)
    dist, order, _ = topo.shortest(nodes[:5])
    for a, s in enumerate(nodes[:5]):
        ref = nx.single_source_dijkstra_path_length(g, s, weight="weight")
        for k, v in enumerate(order):
            assert dist[a, k] == pytest.approx(ref.get(v, math.inf))
    for u, v in g.edges():
        cells = topo.edge_cells(u, v)
        assert tuple(cells[0]) == topo.cell(u) and tuple(cells[-1]) == topo.cell(v)
        assert not world.map.occupied[cells[:, 0], cells[:, 1]].any()
        steps = np.abs(np.diff(cells, axis=0)).max(axis=1)
        assert (steps == 1).all()


def test_explored_frontier_nodes_are_removed() -> None:
    """The frontier at the corridor's unexplored end has a node; once the robot has
    seen the end wall, no frontier node is left."""
    world = World(_corridor(), WorldParams(risk_noise=0.0, lidar=Lidar(r_sense=10.0)))
    world.refresh()
    fronts = world.topo.nodes_of("frontier")
    assert fronts and max(world.topo.pos(v)[0] for v in fronts) > 8.0
    _walk(world, 37.0, refresh=True)
    assert world.topo.nodes_of("frontier") == []
    assert world.to_instance().n == 1


def test_bad_topological_parameters() -> None:
    """Bad parameters raise ValueError naming them."""
    with pytest.raises(ValueError, match="spacing"):
        TopologicalMap(spacing=0.0)
    with pytest.raises(ValueError, match="radius"):
        TopologicalMap(radius=-1.0)
    with pytest.raises(ValueError, match="eps"):
        ClusterTracker(eps=0.0)


def test_dbscan_groups_and_keys_stay_stable() -> None:
    """Points within eps chain into one cluster, IG adds up, the representative is the
    member nearest the IG-weighted centroid; keys follow shared members, then
    centroids, and new clusters get fresh keys."""
    tr = ClusterTracker(eps=3.0)
    first = tr.update(
        [1, 2, 3, 10, 20],
        [(0.0, 0.0), (2.5, 0.0), (5.0, 0.0), (30.0, 0.0), (60.0, 0.0)],
        [1.0, 2.0, 1.0, 5.0, 0.5],
    )
    by_members = {c.members: c for c in first}
    assert set(by_members) == {(1, 2, 3), (10,), (20,)}
    chain = by_members[(1, 2, 3)]
    assert chain.ig == pytest.approx(4.0) and chain.representative == 2
    assert chain.centroid == pytest.approx((2.5, 0.0))
    assert first[0].members == (10,)  # largest IG first
    keys = {c.members: c.key for c in first}
    # Node 3 vanished, node 4 appeared next to it, node 10 was replaced by 11 nearby,
    # node 20 vanished and 99 appeared far away.
    second = tr.update(
        [1, 2, 4, 11, 99],
        [(0.0, 0.0), (2.5, 0.0), (5.5, 0.0), (31.0, 0.0), (90.0, 0.0)],
        [1.0, 2.0, 1.0, 5.0, 1.0],
    )
    now = {c.members: c.key for c in second}
    assert now[(1, 2, 4)] == keys[(1, 2, 3)]  # by shared members
    assert now[(11,)] == keys[(10,)]  # by centroid
    assert now[(99,)] not in keys.values()  # fresh
    assert len(set(now.values())) == len(now)


def test_instance_costs_budget_keys_and_meta() -> None:
    """The instance of a moment: finite costs, zero diagonal, symmetric, never below the
    straight line between the anchor cells; budget min(horizon, speed x remaining
    time); keys the cluster keys; meta as documented; low fidelity is rho_g."""
    world = World(maze(0, size=(40.0, 40.0)), speed=0.5, duration=300.0, seed=3)
    world.refresh()
    inst = world.to_instance(horizon=200.0, frontload=Exponential(0.7, 50.0))
    assert inst.n == len(world.clusters) + 1 > 2
    assert np.isfinite(inst.costs).all() and np.all(np.diag(inst.costs) == 0)
    anchors = np.asarray(inst.meta["anchors"])
    straight = np.hypot(*(anchors[:, None, :] - anchors[None, :, :]).transpose(2, 0, 1))
    assert np.all(inst.costs >= straight - 1e-9)
    assert inst.budget == pytest.approx(min(200.0, 0.5 * 300.0))
    world.time = 290.0
    assert world.to_instance(horizon=200.0).budget == pytest.approx(5.0)
    world.time = 0.0
    assert inst.keys is not None and inst.keys[0] == "robot"
    assert list(inst.keys[1:]) == [c.key for c in world.clusters]
    np.testing.assert_allclose(inst.rewards[1:], [c.ig for c in world.clusters])
    for field in ("map", "seed", "mission_time", "robot_pose", "fidelity", "generator_version"):
        assert field in inst.meta
    assert inst.meta["fidelity"] == "multi" and inst.meta["seed"] == 3
    low = world.to_instance(fidelity="low")
    assert np.isfinite(low.costs).all() and low.meta["fidelity"] == "low"
    assert np.all(low.costs >= straight - 1e-9)
    assert evaluate(inst, [0, 1]).feasible
    with pytest.raises(ValueError, match="fidelity"):
        world.to_instance(fidelity="high")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="horizon"):
        world.to_instance(horizon=0.0)
    world.time = 300.0
    with pytest.raises(ValueError, match="mission time is over"):
        world.to_instance()


def test_multi_fidelity_uses_rho_l_inside_the_local_map() -> None:
    """Between nodes both on the local map the cost is rho_l, as a fresh search on the
    belief finds it."""
    world = World(maze(0, size=(40.0, 40.0)), WorldParams(risk_noise=0.0))
    world.refresh()
    inst = world.to_instance()
    local = world.local
    cells = [local.from_world(world.map.cell_of(*a)) for a in inst.meta["anchors"]]
    assert all(local.is_free(c) for c in cells)
    row = local.search(cells[0], cells[1:])  # type: ignore[arg-type]
    np.testing.assert_allclose(inst.costs[0, 1:], row)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"speed": -1.0}, "speed must be > 0"),
        ({"duration": 0.0}, "duration must be > 0"),
        ({"params": "x"}, "lidar|params"),
    ],
)
def test_world_bad_parameters(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """Bad world parameters raise an error naming them."""
    params = kwargs.pop("params", None)
    with pytest.raises((ValueError, TypeError, AttributeError), match=fragment):
        World(_corridor(), params if params is None else WorldParams(lidar=params), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"local_size": 0.0}, "local_size must be > 0"),
        ({"eps": -1.0}, "eps must be > 0"),
        ({"spacing": float("nan")}, "spacing must be > 0"),
        ({"risk_noise": -0.1}, "risk_noise must be >= 0"),
    ],
)
def test_world_params_bad_values(kwargs, fragment) -> None:  # type: ignore[no-untyped-def]
    """WorldParams validates every number and names it."""
    with pytest.raises(ValueError, match=fragment):
        WorldParams(**kwargs)


def test_a_blocked_anchor_moves_the_frontier_node_along_its_segment() -> None:
    """A frontier node reached while its frontier stays (unobservable from its cell) is
    removed and its cell blocked: the segment gets a node at least ``match`` away from
    it, and none when every cell of the segment is near a blocked one."""
    import numpy as np

    from figop_opt.world.topo import TopologicalMap

    topo = TopologicalMap(match=1.0)
    cells = np.asarray([[10, c] for c in range(10, 30)], dtype=np.intp)  # 4 m at 0.2 m
    topo.blocked.append((10, 20))
    left = topo._unblocked(cells, 0.2)
    assert len(left) > 0 and np.all(np.abs(left[:, 1] - 20) * 0.2 > 1.0)
    topo.blocked += [(10, 12), (10, 27)]
    assert len(topo._unblocked(cells, 0.2)) == 0


def _explore(params: WorldParams, episodes: int = 40, seed: int = 2) -> World:
    """A robot in a small maze driving to its first cluster, replanning every 2 s."""
    world = World(maze(seed, size=(40.0, 40.0)), params, seed=seed)
    for _ in range(episodes):
        world.refresh()
        if not world.clusters:
            break
        route = world.route(world.clusters[0])
        if len(route) <= 1:
            break
        route, _, _ = world.advance(route, 2.0)
        world.time += 2.0
        world.observe()
    world.refresh()
    return world


@pytest.mark.parametrize("roadmap", ["sparse", "dense"])
def test_every_frontier_node_is_attached_and_every_edge_was_connected(roadmap: str) -> None:
    """Every frontier node has an edge; every edge holds the local planner's path
    between its two nodes over free cells, and its weight is at least that path's
    length; on the sparse roadmap breadcrumbs are joined only to near nodes or along
    the trail (within two spacings and a motion step)."""
    world = _explore(WorldParams(roadmap=roadmap))  # type: ignore[arg-type]
    topo, g = world.topo, world.topo.graph
    fronts = topo.nodes_of("frontier")
    assert fronts and all(g.degree(v) >= 1 for v in fronts)
    res = world.map.resolution
    for u, v, w in g.edges(data="weight"):
        cells = topo.edge_cells(u, v)
        assert tuple(cells[0]) == topo.cell(u) and tuple(cells[-1]) == topo.cell(v)
        assert not world.map.occupied[cells[:, 0], cells[:, 1]].any()
        length = float(np.hypot(*np.diff(cells, axis=0).T).sum()) * res
        assert w >= length - 1e-6
        if roadmap == "sparse" and g.nodes[u]["kind"] == g.nodes[v]["kind"] == "breadcrumb":
            assert math.dist(topo.pos(u), topo.pos(v)) <= 2 * 2.0 + 2.0 + 1e-9


def test_the_sparse_roadmap_is_sparse_and_its_costs_crude() -> None:
    """The sparse roadmap has far fewer edges than the dense one on the same walk, and
    its rho_g between frontier nodes in the window exceeds the direct rho_l (the
    paper's "crude estimate"), where the dense map's is about equal to it."""

    def ratios(roadmap: str) -> tuple[float, float]:
        world = _explore(WorldParams(roadmap=roadmap, risk_noise=0.0))  # type: ignore[arg-type]
        topo, local = world.topo, world.local
        cells = {v: local.from_world(topo.cell(v)) for v in topo.nodes_of("frontier")}
        nodes = [v for v, c in cells.items() if local.is_free(c)]
        dist, order, _ = topo.shortest(nodes)
        col = {v: k for k, v in enumerate(order)}
        out = []
        for a, u in enumerate(nodes):
            rho_l = local.search(cells[u], [cells[v] for v in nodes])  # type: ignore[arg-type, misc]
            for b, v in enumerate(nodes):
                if v != u and np.isfinite(rho_l[b]) and rho_l[b] > 1.0:
                    out.append(dist[a, col[v]] / rho_l[b])
        degree = 2 * topo.graph.number_of_edges() / topo.graph.number_of_nodes()
        return float(np.median(out)), degree

    sparse, sparse_degree = ratios("sparse")
    dense, dense_degree = ratios("dense")
    assert sparse_degree < dense_degree / 2
    assert dense < 1.1 and sparse > 1.1


def test_the_sparse_roadmap_joins_the_trail_when_the_robot_returns() -> None:
    """Driving out and back along a corridor, the breadcrumbs of the way back are the
    old ones, and the previous crumb is joined to the old crumb the robot came back to."""
    world = World(_corridor(), WorldParams(risk_noise=0.0))
    _walk(world, 12.0, step=0.5)
    crumbs = world.topo.nodes_of("breadcrumb")
    while world.pose[0] > 4.0:
        world.pose = (world.pose[0] - 0.5, world.pose[1])
        world.observe()
    assert world.topo.nodes_of("breadcrumb") == crumbs
    g = world.topo.graph
    assert nx.is_connected(g.subgraph(crumbs))


def test_turns_take_mission_time_at_the_turn_rate() -> None:
    """Straight driving costs length / speed; a reversal costs pi / turn_rate more; a
    90-degree corner is turned while driving round it; free turns cost nothing."""
    world = World(_corridor(), WorldParams(turn_rate=1.0))
    here = world.map.cell_of(*world.pose)
    assert here is not None
    r, c = here
    world.pose = world.map.centre_of(r, c)
    east = np.asarray([(r, c + k) for k in range(0, 26)])  # 5 m east
    world.heading = 0.0
    rest, driven, used = world.advance(east, 100.0)
    assert driven == pytest.approx(5.0) and used == pytest.approx(5.0) and len(rest) == 1
    assert world.turning == pytest.approx(0.0, abs=1e-9)
    back = east[::-1]
    rest, driven, used = world.advance(back, 100.0)
    assert driven == pytest.approx(5.0)
    # pi s of turning, less the first cell's 0.2 s of driving that overlaps it.
    assert world.turning == pytest.approx(math.pi - 0.2, abs=1e-6)
    assert used == pytest.approx(5.0 + world.turning, rel=1e-9)
    # A time budget shorter than the turn: the robot turns part of the way, drives little.
    world.pose = world.map.centre_of(*back[0])
    world.heading = 0.0
    world.turning = 0.0
    rest, driven, used = world.advance(back, 1.0)
    assert used == pytest.approx(1.0) and driven < 0.2
    assert abs(world.heading) == pytest.approx(1.0, rel=0.25)
    # A corner: 3 m east then 3 m north (rows grow northwards), turned while driving.
    world = World(_corridor(), WorldParams(turn_rate=1.0))
    world.pose = world.map.centre_of(r, c)
    world.heading = 0.0
    corner = [(r, c + k) for k in range(0, 16)] + [(r + k, c + 15) for k in range(1, 16)]
    _, driven, used = world.advance(np.asarray(corner), 100.0)
    # 90 degrees at 1 rad/s is 1.57 s, spread over the lookahead's metre of driving: about
    # 0.57 s more than driving it, against 1.57 s for a stop-and-turn.
    assert driven == pytest.approx(6.0) and 0.3 < world.turning < 0.8
    free = World(_corridor(), WorldParams(turn_rate=None))
    free.pose = world.map.centre_of(*back[0])
    _, driven, used = free.advance(back, 100.0)
    assert used == pytest.approx(driven) and free.turning == 0.0


def test_version1_world_parameters() -> None:
    """WorldParams.version1() is the dense roadmap with iid noise 0.1 and free turns."""
    p = WorldParams.version1()
    assert (p.roadmap, p.risk_model, p.risk_noise, p.turn_rate) == ("dense", "iid", 0.1, None)
    assert p.neighbourhood == 10.0 and WorldParams().neighbourhood == 3.0
    for kwargs, fragment in (
        ({"roadmap": "grid"}, "roadmap must be"),
        ({"risk_model": "x"}, "risk_model must be"),
        ({"turn_rate": 0.0}, "turn_rate must be"),
        ({"radius": -1.0}, "radius must be"),
    ):
        with pytest.raises(ValueError, match=fragment):
            WorldParams(**kwargs)  # type: ignore[arg-type]
