"""Tests of the landmark graph (:mod:`cognav.mapping.landmarks`) on hand-made corridor maps."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame
from cognav.mapping.landmarks import (
    AGENT_ID,
    DIRECTIONS,
    HERE,
    LandmarkConfig,
    LandmarkGraph,
    UnknownLandmarkError,
    build_landmark_graph,
    should_rebuild,
)

RES = 0.05
Cells = tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]


def _frame(size: int = 140) -> GridFrame:
    return GridFrame(x0=0.0, y0=0.0, resolution=RES, shape=(size, size))


def _rect(frame: GridFrame, x0: float, x1: float, y0: float, y1: float) -> npt.NDArray[np.bool_]:
    """Cells whose centres lie in [x0, x1] x [y0, y1] (m)."""
    xs, ys = frame.cells_to_world(np.arange(frame.shape[0]), np.arange(frame.shape[1]))
    rows = (ys >= y0) & (ys <= y1)
    cols = (xs >= x0) & (xs <= x1)
    return np.asarray(rows[:, None] & cols[None, :], dtype=np.bool_)


def _cells(mask: npt.NDArray[np.bool_]) -> Cells:
    r, c = np.nonzero(mask)
    return r.astype(np.int64), c.astype(np.int64)


def _t_corridor(frame: GridFrame) -> npt.NDArray[np.bool_]:
    """A T of 1 m wide corridors: the bar along x over [0.5, 5.5] at y in [3, 4], the stem
    along y over [0.5, 4] at x in [2.5, 3.5]. Medial axis: junction at (3, 3.5), leaves at
    (1, 3.5), (5, 3.5) and (3, 1) (half a width in from each end)."""
    return _rect(frame, 0.5, 5.5, 3.0, 4.0) | _rect(frame, 2.5, 3.5, 0.5, 4.0)


def _plus_corridor(frame: GridFrame) -> npt.NDArray[np.bool_]:
    """A plus of 1 m wide corridors centred on (3.5, 3.5), arms reaching 3 m out."""
    return _rect(frame, 0.5, 6.5, 3.0, 4.0) | _rect(frame, 3.0, 4.0, 0.5, 6.5)


def _leaves(lg: LandmarkGraph) -> list[tuple[float, float]]:
    return [lm.xy for lm in lg.landmarks() if lm.kind == "leaf"]


def _near(lg: LandmarkGraph, xy: tuple[float, float], kind: str | None = None) -> int:
    cands = [lm for lm in lg.landmarks() if kind is None or lm.kind == kind]
    return min(cands, key=lambda lm: math.hypot(lm.xy[0] - xy[0], lm.xy[1] - xy[1])).id


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


# --------------------------------------------------------------------------- skeleton topology


def test_corridor_with_one_junction_and_three_leaves() -> None:
    """The issue's "L-shaped corridor whose skeleton has one junction and three leaves": a
    plain L has two leaves and no junction (see the next test), so the corridor built here is
    a T (an L whose corner continues into a third arm)."""
    frame = _frame()
    lg = build_landmark_graph(_t_corridor(frame), frame, (3.0, 3.5))
    kinds = [lm.kind for lm in lg.landmarks()]
    assert kinds.count("junction") == 1
    assert kinds.count("leaf") == 3
    leaves = _leaves(lg)
    for expected in [(1.0, 3.5), (5.0, 3.5), (3.0, 1.0)]:
        assert min(_dist(expected, p) for p in leaves) < 0.15
    junction = next(lm for lm in lg.landmarks() if lm.kind == "junction")
    assert _dist(junction.xy, (3.0, 3.5)) < 0.15


def test_plain_l_corridor_has_two_leaves_and_no_junction() -> None:
    frame = _frame()
    trav = _rect(frame, 0.5, 5.0, 0.5, 1.5) | _rect(frame, 0.5, 1.5, 0.5, 5.0)
    lg = build_landmark_graph(trav, frame, (1.0, 1.0))
    kinds = [lm.kind for lm in lg.landmarks()]
    assert kinds.count("leaf") == 2
    # The only junction is the point where the agent's edge joins the skeleton.
    attach = next(iter(lg.graph.neighbors(AGENT_ID)))
    assert [lm.id for lm in lg.landmarks() if lm.kind == "junction"] == [attach]


def test_edge_lengths_are_geometric_lengths() -> None:
    frame = _frame()
    lg = build_landmark_graph(_t_corridor(frame), frame, (3.0, 3.5))
    junction = next(lm for lm in lg.landmarks() if lm.kind == "junction").id
    for leaf_xy, length in [((1.0, 3.5), 2.0), ((5.0, 3.5), 2.0), ((3.0, 1.0), 2.5)]:
        leaf = _near(lg, leaf_xy, "leaf")
        d = lg.distance(leaf, junction)
        assert d == pytest.approx(length, abs=0.2)


def test_dijkstra_distance_is_the_sum_of_edge_lengths() -> None:
    frame = _frame()
    lg = build_landmark_graph(_t_corridor(frame), frame, (3.0, 3.5))
    a, b = _near(lg, (1.0, 3.5), "leaf"), _near(lg, (3.0, 1.0), "leaf")
    path = lg.path(a, b)
    assert path[0] == a and path[-1] == b and len(path) >= 3
    total = sum(lg.graph.edges[u, v]["length"] for u, v in itertools.pairwise(path))
    assert lg.distance(a, b) == pytest.approx(total)
    assert lg.distance(a, b) == pytest.approx(4.5, abs=0.3)


def test_narrow_doorway_keeps_the_graph_connected() -> None:
    """Two rooms joined by a doorway two cells wide, narrower than the cleaning opening: the
    doorway is kept, and the graph runs through it."""
    frame = _frame()
    trav = (
        _rect(frame, 0.5, 2.5, 0.5, 2.5)
        | _rect(frame, 3.5, 5.5, 0.5, 2.5)
        | _rect(frame, 2.5, 3.5, 1.45, 1.5)
    )
    lg = build_landmark_graph(trav, frame, (1.5, 1.5))
    assert nx.is_connected(lg.graph)
    far = _near(lg, (4.5, 1.5))
    assert lg.distance_from_agent(far) == pytest.approx(3.0, abs=0.6)


def test_loop_around_an_obstacle_stays_a_loop() -> None:
    frame = _frame()
    trav = _rect(frame, 0.5, 5.5, 0.5, 5.5) & ~_rect(frame, 2.0, 4.0, 2.0, 4.0)
    lg = build_landmark_graph(trav, frame, (1.0, 1.0))
    sk = lg.graph.subgraph([lm.id for lm in lg.landmarks()])
    assert len(nx.cycle_basis(sk)) == 1


# --------------------------------------------------------------------------- targets


def _t_with_instance(frame: GridFrame) -> tuple[npt.NDArray[np.bool_], dict[int, Cells]]:
    """The T corridor with a 0.4 m object 0.2 m past the end of its east arm (the gap is the
    band the agent radius leaves around an object)."""
    trav = _t_corridor(frame)
    obj = _rect(frame, 5.7, 6.1, 3.2, 3.8)
    return trav, {7: _cells(obj)}


def test_leaf_next_to_an_instance_maps_to_it() -> None:
    frame = _frame()
    trav, inst = _t_with_instance(frame)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst)
    east = lg.node(_near(lg, (5.0, 3.5), "leaf"))
    assert east.target == 7
    assert east.target_dist == pytest.approx(0.7, abs=0.15)
    for xy in [(1.0, 3.5), (3.0, 1.0)]:
        assert lg.node(_near(lg, xy, "leaf")).target is None


def test_instance_behind_a_wall_is_not_a_target() -> None:
    frame = _frame()
    trav = _t_corridor(frame)
    # An object 0.9 m past the east end: too far for the ray to cross non-traversable cells.
    obj = _rect(frame, 6.4, 6.8, 3.2, 3.8)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), {3: _cells(obj)})
    assert lg.node(_near(lg, (5.0, 3.5), "leaf")).target is None
    assert lg.landmarks_for_instance(3) == []


def test_obstacles_block_target_rays() -> None:
    frame = _frame()
    trav, inst = _t_with_instance(frame)
    wall = _rect(frame, 5.51, 5.54, 2.5, 4.5)  # one cell column, 0.2 m from the object
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst, obstacles=wall)
    assert lg.landmarks_for_instance(7) == []
    # Obstacle cells hugging the object (parts the detector missed) do not block.
    skirt = _rect(frame, 5.6, 6.2, 3.1, 3.9)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst, obstacles=skirt)
    assert lg.node(_near(lg, (5.0, 3.5), "leaf")).target == 7


def test_instance_with_one_approach_gets_a_second_landmark() -> None:
    frame = _frame()
    trav, inst = _t_with_instance(frame)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst)
    views = lg.landmarks_for_instance(7)
    assert len(views) >= 2
    assert any(v.kind == "instance_view" for v in views)
    assert all(trav[v.cell] for v in views)
    assert _dist(views[0].xy, views[1].xy) >= 0.5
    assert nx.is_connected(lg.graph)


def test_second_view_sees_the_instance_from_another_side() -> None:
    """A 1 m object in the middle of a 5 m room: the skeleton rings it, and its two landmarks
    look at it from directions at least 45 degrees apart."""
    frame = _frame()
    room = _rect(frame, 0.5, 5.5, 0.5, 5.5)
    obj = _rect(frame, 2.5, 3.5, 2.5, 3.5)
    trav = room & ~_rect(frame, 2.3, 3.7, 2.3, 3.7)
    lg = build_landmark_graph(trav, frame, (1.0, 1.0), {4: _cells(obj)})
    views = lg.landmarks_for_instance(4)
    assert len(views) >= 2
    angles = [math.atan2(v.xy[1] - 3.0, v.xy[0] - 3.0) for v in views]
    seps = [
        abs((a - b + math.pi) % (2 * math.pi) - math.pi)
        for a, b in itertools.combinations(angles, 2)
    ]
    assert max(seps) >= math.radians(45) - 1e-6
    for v in views:
        assert v.target_dist is not None and v.target_dist <= 2.0


def test_object_on_another_object_gets_views_across_it() -> None:
    """A bottle standing in the middle of a counter is seen across the counter's cells."""
    frame = _frame()
    room = _rect(frame, 0.5, 5.5, 0.5, 5.5)
    counter = _rect(frame, 2.0, 4.0, 2.6, 3.4)
    bottle = _rect(frame, 2.95, 3.05, 2.95, 3.05)
    trav = room & ~_rect(frame, 1.8, 4.2, 2.4, 3.6)
    inst = {1: _cells(counter & ~bottle), 2: _cells(bottle)}
    lg = build_landmark_graph(trav, frame, (1.0, 1.0), inst)
    assert len(lg.landmarks_for_instance(1)) >= 2
    assert len(lg.landmarks_for_instance(2)) >= 2


def test_min_views_zero_adds_no_views() -> None:
    frame = _frame()
    trav, inst = _t_with_instance(frame)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst, config=LandmarkConfig(min_views=0))
    assert [lm.kind for lm in lg.landmarks_for_instance(7)] == ["leaf"]


# --------------------------------------------------------------------------- frontiers


def _comb_room(frame: GridFrame) -> tuple[npt.NDArray[np.bool_], Cells]:
    """A 1.2 m wide corridor ending (y = 3) in a comb of five 0.15 m wide, 0.45 m long teeth
    0.25 m apart, as a ragged boundary with unexplored space gives; the frontier is the top
    cell row of the teeth."""
    trav = _rect(frame, 1.0, 2.2, 0.5, 3.0)
    top = np.zeros_like(trav)
    for k in range(5):
        x = 1.0 + k * 0.25
        tooth = _rect(frame, x, x + 0.15, 3.0, 3.45)
        trav |= tooth
        rows = np.flatnonzero(tooth.any(axis=1))
        top[rows[-1]] |= tooth[rows[-1]]
    return trav, _cells(top)


def test_leaves_near_the_same_frontier_fuse() -> None:
    frame = _frame()
    trav, front = _comb_room(frame)
    frontiers = [(5, front[0], front[1])]
    raw = build_landmark_graph(
        trav,
        frame,
        (1.6, 1.0),
        frontiers=frontiers,
        config=LandmarkConfig(fuse_m=0.01, prune_m=0.05),
    )
    fused = build_landmark_graph(trav, frame, (1.6, 1.0), frontiers=frontiers)
    raw_f = [lm for lm in raw.landmarks() if lm.frontier_id == 5]
    fused_f = [lm for lm in fused.landmarks() if lm.frontier_id == 5]
    assert len(raw_f) >= 3
    assert 1 <= len(fused_f) < len(raw_f)
    for a, b in itertools.combinations(fused_f, 2):
        assert _dist(a.xy, b.xy) > 1.0 or fused.distance(a.id, b.id) > 2.5
    assert all(lm.is_frontier for lm in fused_f)


def test_every_frontier_cluster_gets_a_landmark() -> None:
    """A frontier along the side of the stem that no leaf points at still gets a landmark."""
    frame = _frame()
    trav = _t_corridor(frame)
    side = trav & _rect(frame, 3.45, 3.5, 1.5, 2.2)
    f = _cells(side)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), frontiers=[(9, f[0], f[1])])
    mine = [lm for lm in lg.landmarks() if lm.frontier_id == 9]
    assert len(mine) == 1
    assert mine[0].kind == "frontier"
    assert trav[mine[0].cell]
    assert lg.distance_from_agent(mine[0].id) < math.inf
    assert mine[0] in lg.landmarks_for_frontiers()
    # δ: within 1 m of the frontier; the far leaves are not.
    assert not lg.node(_near(lg, (1.0, 3.5), "leaf")).is_frontier
    assert lg.node(_near(lg, (3.0, 1.0), "leaf")).is_frontier


# --------------------------------------------------------------------------- agent


def test_agent_node_exists_and_connects() -> None:
    frame = _frame()
    lg = build_landmark_graph(_t_corridor(frame), frame, (1.7, 3.2))
    agent = lg.agent
    assert agent.id == AGENT_ID and agent.kind == "agent"
    assert agent.xy == (1.7, 3.2)
    assert lg.graph.degree(AGENT_ID) == 1
    assert nx.is_connected(lg.graph)
    for lm in lg.landmarks():
        p = lg.path_from_agent(lm.id)
        assert p[0] == AGENT_ID and p[-1] == lm.id
        assert lg.distance_from_agent(lm.id) == pytest.approx(lg.distance(AGENT_ID, lm.id))
    west = _near(lg, (1.0, 3.5), "leaf")
    assert lg.distance_from_agent(west) == pytest.approx(0.8, abs=0.25)


def test_agent_off_the_traversable_area_still_connects() -> None:
    frame = _frame()
    lg = build_landmark_graph(_t_corridor(frame), frame, (3.0, 4.15))
    assert lg.graph.degree(AGENT_ID) == 1
    assert nx.is_connected(lg.graph)


def test_agent_attaches_on_its_own_side_of_a_thin_wall() -> None:
    """Two corridors split by a one-cell wall and joined at the top: the agent stands against
    the wall in the wide one, nearer to the narrow one's skeleton, which it cannot see; it
    must join its own corridor's skeleton (by a straight segment or the geodesic fallback)."""
    frame = _frame()
    trav = _rect(frame, 2.0, 3.45, 0.5, 5.0) & ~_rect(frame, 3.0, 3.04, 0.0, 4.0)
    for cfg in (LandmarkConfig(), LandmarkConfig(attach_candidates=1)):
        lg = build_landmark_graph(trav, frame, (2.97, 2.0), config=cfg)
        assert nx.is_connected(lg.graph)
        (m,) = lg.graph.neighbors(AGENT_ID)
        assert lg.node(m).xy[0] < 3.0
        assert lg.graph.edges[AGENT_ID, m]["length"] < 1.0


def test_empty_map_has_only_the_agent() -> None:
    frame = _frame(40)
    lg = build_landmark_graph(np.zeros(frame.shape, bool), frame, (1.0, 1.0))
    assert len(lg) == 1 and lg.landmarks() == []
    assert lg.nearest_landmark((1.0, 1.0)) is None


# --------------------------------------------------------------------------- directions, flags


def test_direction_strings_on_a_plus_corridor() -> None:
    frame = _frame()
    lg = build_landmark_graph(_plus_corridor(frame), frame, (3.5, 3.5))
    east, north = _near(lg, (6.0, 3.5), "leaf"), _near(lg, (3.5, 6.0), "leaf")
    west, south = _near(lg, (1.0, 3.5), "leaf"), _near(lg, (3.5, 1.0), "leaf")
    assert [lg.direction_from_agent(n, 0.0) for n in (east, north, west, south)] == [
        "ahead",
        "left",
        "behind",
        "right",
    ]
    assert [lg.direction_from_agent(n, math.pi / 2) for n in (east, north, west, south)] == [
        "right",
        "ahead",
        "left",
        "behind",
    ]
    junction = next(lm for lm in lg.landmarks() if lm.kind == "junction")
    assert lg.direction_from_agent(junction.id, 0.0) == HERE


def test_direction_sectors() -> None:
    frame = _frame(40)
    g = nx.Graph()
    base = {"target": None, "frontier_id": None, "target_dist": None, "room_type": None}
    g.add_node(0, kind="agent", xy=(1.0, 1.0), cell=(20, 20), is_frontier=False, explored=True)
    for k in range(8):
        a = 0.3 + k * math.pi / 4  # yaw 0.3: sector k sits at 0.3 + k * 45 degrees
        xy = (1.0 + 0.8 * math.cos(a), 1.0 + 0.8 * math.sin(a))
        g.add_node(k + 1, kind="leaf", xy=xy, cell=(0, 0), is_frontier=False, explored=False)
    for n in g.nodes:
        g.nodes[n].update(base)
    lg = LandmarkGraph(g, frame)
    assert [lg.direction_from_agent(k + 1, 0.3) for k in range(8)] == list(DIRECTIONS)
    assert lg.direction_from_agent(3, 0.3 + 0.5) == "ahead-left"  # 90 - 29 degrees
    assert lg.direction_from_agent(1, 0.3 - 0.5) == "ahead-left"  # 29 degrees


def test_explored_flag_from_a_trajectory() -> None:
    frame = _frame()
    trav = _plus_corridor(frame)
    walk = np.array([(3.5 + 0.25 * k, 3.5) for k in range(11)])  # centre to the east end
    lg = build_landmark_graph(trav, frame, (6.0, 3.5), visited=walk)
    east, north = _near(lg, (6.0, 3.5), "leaf"), _near(lg, (3.5, 6.0), "leaf")
    west, south = _near(lg, (1.0, 3.5), "leaf"), _near(lg, (3.5, 1.0), "leaf")
    assert lg.node(east).explored
    assert not lg.node(north).explored
    assert not lg.node(west).explored
    assert not lg.node(south).explored
    # The same from a trajectory mask.
    mask = np.zeros(frame.shape, bool)
    for x, y in walk:
        mask[frame.to_cell(x, y)] = True
    lg2 = build_landmark_graph(trav, frame, (6.0, 3.5), visited=mask)
    assert [lm.explored for lm in lg2.landmarks()] == [lm.explored for lm in lg.landmarks()]


def test_queries_and_room_slot() -> None:
    frame = _frame()
    trav, inst = _t_with_instance(frame)
    lg = build_landmark_graph(trav, frame, (3.0, 3.5), inst, step=40)
    assert lg.built_step == 40
    near = lg.nearest_landmark((1.1, 3.4))
    assert near is not None and _dist(near.xy, (1.0, 3.5)) < 0.2
    lg.set_room_type(near.id, "hallway")
    assert lg.node(near.id).room_type == "hallway"
    with pytest.raises(UnknownLandmarkError, match="landmark 999"):
        lg.path(0, 999)
    ids = [lm.id for lm in lg.landmarks()]
    assert ids == list(range(1, len(ids) + 1))
    assert set(lg.distances_from_agent()) == set(ids)
    assert len(lg.edge_polylines()) == len(lg.edges())
    assert len(lg.skeleton_cells) > 0
    assert all(trav[tuple(c)] for c in lg.skeleton_cells)


def test_should_rebuild() -> None:
    assert should_rebuild(0, None)
    assert not should_rebuild(9, 0)
    assert should_rebuild(10, 0)
    assert should_rebuild(3, 0, every=3)
    assert should_rebuild(1, 0, force=True)
    with pytest.raises(ValueError):
        should_rebuild(1, 0, every=0)


def test_config_validation_names_the_field() -> None:
    with pytest.raises(CognavError, match="landmarks.reach_m"):
        LandmarkConfig(reach_m=0.0)
    with pytest.raises(CognavError, match="landmarks.n_rays"):
        LandmarkConfig(n_rays=0)
    with pytest.raises(CognavError, match="landmarks.prune_m"):
        LandmarkConfig(prune_m=-1.0)
    with pytest.raises(CognavError, match="landmarks.min_views"):
        LandmarkConfig(min_views=1.5)  # type: ignore[arg-type]
    with pytest.raises(CognavError, match="landmarks: view_min_m"):
        LandmarkConfig(view_min_m=3.0)


def test_bad_shapes_raise() -> None:
    frame = _frame(40)
    with pytest.raises(ValueError, match="traversable"):
        build_landmark_graph(np.zeros((10, 10), bool), frame, (0.5, 0.5))


# --------------------------------------------------------------------------- properties


@st.composite
def _rooms(draw: st.DrawFn) -> tuple[npt.NDArray[np.bool_], tuple[int, int], dict[int, Cells]]:
    """Rectangles of free space on a 72 x 72 grid (rooms, and corridors down to one cell
    wide), each sharing at least one cell with an earlier one (so the area is connected), plus
    up to two objects outside it."""
    size = 72
    trav = np.zeros((size, size), bool)
    rects: list[tuple[int, int, int, int]] = []
    for i in range(draw(st.integers(1, 5))):
        h = draw(st.integers(1, 30))
        w = draw(st.integers(1, 30)) if h > 3 else draw(st.integers(4, 30))
        if i == 0:
            r0 = draw(st.integers(2, size - 2 - h))
            c0 = draw(st.integers(2, size - 2 - w))
        else:
            pr0, pc0, ph, pw = rects[draw(st.integers(0, len(rects) - 1))]
            ar = draw(st.integers(pr0, pr0 + ph - 1))  # a cell of the earlier rectangle
            ac = draw(st.integers(pc0, pc0 + pw - 1))
            r0 = ar - draw(st.integers(0, h - 1))
            c0 = ac - draw(st.integers(0, w - 1))
            # Keep inside the map while still covering (ar, ac).
            r0 = min(max(r0, 2, ar - h + 1), size - 2 - h, ar)
            c0 = min(max(c0, 2, ac - w + 1), size - 2 - w, ac)
        rects.append((r0, c0, h, w))
        trav[r0 : r0 + h, c0 : c0 + w] = True
    free = np.argwhere(trav)
    agent = free[draw(st.integers(0, len(free) - 1))]
    outside = np.argwhere(~ndimage.binary_dilation(trav, iterations=2))
    inst: dict[int, Cells] = {}
    for k in range(draw(st.integers(0, 2))):
        r, c = outside[draw(st.integers(0, len(outside) - 1))]
        rr, cc = np.mgrid[r : r + 3, c : c + 3]
        ok = (rr < size) & (cc < size)
        inst[k + 1] = (rr[ok].astype(np.int64), cc[ok].astype(np.int64))
    return trav, (int(agent[0]), int(agent[1])), inst


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_rooms())
def test_graph_properties_on_random_rooms(
    case: tuple[npt.NDArray[np.bool_], tuple[int, int], dict[int, Cells]],
) -> None:
    trav, (ar, ac), inst = case
    frame = GridFrame(x0=-1.0, y0=2.0, resolution=RES, shape=trav.shape)
    lg = build_landmark_graph(trav, frame, frame.to_world(ar, ac), inst)
    assert nx.is_connected(lg.graph)
    if len(lg) > 1:
        assert lg.graph.degree(AGENT_ID) == 1  # a pendant node: no path runs through it
    for lm in lg.landmarks():
        assert trav[lm.cell]
        assert lm.kind in ("junction", "leaf", "instance_view", "frontier")
    for _, _, length in lg.edges():
        assert length >= 0.0
    nodes = sorted(lg.graph.nodes)[:7]
    d = {(a, b): lg.distance(a, b) for a in nodes for b in nodes}
    for a, b in itertools.product(nodes, nodes):
        assert d[a, b] == pytest.approx(d[b, a])
    for a, b, c in itertools.product(nodes, nodes, nodes):
        assert d[a, c] <= d[a, b] + d[b, c] + 1e-9


def test_mcp_first_end_matches_skimage() -> None:
    """The numba front gives skimage's MCP_Geometric answer (first end reached, its cost and
    traceback) on random grids full of ties, with a start off the traversable area too."""
    from skimage.graph import MCP_Geometric

    from cognav.mapping.landmarks.kernels import mcp_first_end

    rng = np.random.default_rng(7)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(3, 70, 2))
        trav = rng.random((h, w)) < rng.uniform(0.3, 0.97)
        start = (int(rng.integers(0, h)), int(rng.integers(0, w)))
        k = int(rng.integers(1, 60))
        cand = np.stack([rng.integers(0, h, k), rng.integers(0, w, k)], axis=1)
        ok = trav[cand[:, 0], cand[:, 1]]
        if not ok.any():
            continue
        ends = [tuple(int(v) for v in c) for c in cand[ok]]
        costs = np.where(trav, 1.0, np.inf)
        costs[start] = 1.0
        mcp = MCP_Geometric(costs, fully_connected=True)
        cum, _ = mcp.find_costs([start], ends=ends, find_all_ends=False)
        vals = np.array([cum[e] for e in ends])
        mask = np.zeros((h, w), np.uint8)
        mask[cand[ok, 0], cand[ok, 1]] = 1
        flat, cost, path = mcp_first_end(trav.astype(np.uint8), start[0], start[1], mask)
        if not np.isfinite(vals).any():
            assert flat == -1 and path.shape == (0, 2)
            continue
        end = ends[int(np.argmin(vals))]
        assert flat == end[0] * w + end[1]
        assert cost == vals.min()
        assert np.array_equal(path, np.array(mcp.traceback(end), np.int64).reshape(-1, 2))


def test_split_lengths_match_step_lengths() -> None:
    """``split_lengths`` gives ``step_lengths``' cum[k + 1] and cum[-1] bit for bit, for
    paths in either direction (reversed views too) with far-off ends."""
    from cognav.mapping.landmarks.kernels import split_lengths
    from cognav.mapping.landmarks.workgraph import step_lengths

    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(1, 40))
        steps = rng.integers(-1, 2, (n + 1, 2))
        cells = np.cumsum(steps, axis=0) + rng.integers(0, 200, 2)
        cells[0] += rng.integers(-5, 6, 2)  # an end snapped off the path
        a, path, b = cells[0], cells[1:-1], cells[-1]
        if rng.random() < 0.5:
            path = path[::-1]
        seq = np.concatenate([[a], path, [b]], axis=0).astype(np.int64)
        cum = step_lengths(seq)
        for k in range(len(path)):
            at, total = split_lengths(path, int(a[0]), int(a[1]), int(b[0]), int(b[1]), k)
            assert at == cum[k + 1]
            assert total == cum[-1]


def test_edge_index_matches_a_rescan() -> None:
    """The edge-cell index kept through random splits (per-edge positions, box and cell
    searches) agrees with scanning the flat arrays as the index did before."""
    from cognav.mapping.landmarks.workgraph import EdgeIndex

    rng = np.random.default_rng(11)
    for _ in range(20):
        g = nx.Graph()
        next_node = 100
        for e in range(int(rng.integers(1, 6))):
            u, v = 2 * e, 2 * e + 1
            n = int(rng.integers(0, 30))
            path = rng.integers(0, 12, (n, 2)).astype(np.int64)
            g.add_edge(u, v, path=path, u0=u if rng.random() < 0.5 else v)
        ix = EdgeIndex.from_graph(g)
        trav = (rng.random((12, 12)) < 0.7).astype(np.uint8)
        for _ in range(15):
            cells, elist, own = ix.points()
            if len(cells) == 0:
                break
            e, k = (int(x) for x in own[int(rng.integers(0, len(cells)))])
            u, v = elist[e]
            if rng.random() < 0.5:
                n_path = int(np.count_nonzero(own[:, 0] == e))
                u, v, k = v, u, n_path - 1 - k
            else:
                n_path = int(np.count_nonzero(own[:, 0] == e))
            # the previous split, on copies of the flat arrays
            flat_cells, eid, kid = (a.copy() for a in ix._flat)  # type: ignore[union-attr]
            valid = ix.valid.copy()
            e0 = ix.key[frozenset((u, v))]
            e1, e2 = len(ix.elist), len(ix.elist) + 1
            sel = np.flatnonzero(eid == e0)
            ku = kid[sel] if ix.elist[e0][0] == u else n_path - 1 - kid[sel]
            eid[sel] = np.where(ku < k, e1, e2)
            kid[sel] = np.where(ku < k, ku, ku - k - 1)
            valid[sel[ku == k]] = False
            ix.split(u, v, k, next_node, n_path)
            next_node += 1
            assert np.array_equal(valid, ix.valid)
            new_cells, _, new_own = ix.points()
            assert np.array_equal(new_cells, flat_cells[valid])
            assert np.array_equal(new_own, np.stack([eid[valid], kid[valid]], axis=1))
            r0, c0 = (int(x) for x in rng.integers(0, 12, 2))
            r1, c1 = r0 + int(rng.integers(0, 8)), c0 + int(rng.integers(0, 8))
            pr, pc = new_cells[:, 0], new_cells[:, 1]
            keep = trav[pr, pc].astype(bool) & (pr >= r0) & (pr < r1) & (pc >= c0) & (pc < c1)
            assert np.array_equal(ix.cells_in_box(trav, (r0, r1, c0, c1)), new_cells[keep])
            r, c = (int(x) for x in rng.integers(0, 12, 2))
            hit = np.flatnonzero((pr == r) & (pc == c))
            found = ix.find(r, c)
            if len(hit) == 0:
                assert found is None
            else:
                assert found == tuple(int(x) for x in new_own[hit[0]])


def test_cv2_morphology_matches_ndimage() -> None:
    """``open4`` is ndimage's 4-connected opening (outside unset), ``components`` gives
    ndimage.label's partition (4- and 8-connected), and the cleaned crop is the same."""
    from cognav.mapping.landmarks.skeleton import components, open4

    rng = np.random.default_rng(2)
    k4 = ndimage.generate_binary_structure(2, 1)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 60, 2))
        m = rng.random((h, w)) < rng.uniform(0.2, 0.95)
        for it in (1, 2):
            assert np.array_equal(open4(m, it), ndimage.binary_opening(m, k4, iterations=it))
        for conn, structure in ((4, k4), (8, np.ones((3, 3), np.int32))):
            lab, n = components(m, conn)
            ref, n_ref = ndimage.label(m, structure=structure)
            assert n == n_ref
            assert np.array_equal(lab > 0, ref > 0)
            # one label per reference component and vice versa
            pairs = np.unique(np.stack([lab[m], ref[m]], axis=1), axis=0)
            assert len(pairs) == n == len(np.unique(pairs[:, 0])) == len(np.unique(pairs[:, 1]))


def test_zhang_suen_matches_skimage() -> None:
    """The numba thinning is :func:`skimage.morphology.skeletonize` pixel for pixel on random
    masks (noise, dilated noise, opened noise, rooms with furniture; sizes from one pixel)."""
    from skimage.morphology import skeletonize

    from cognav.mapping.landmarks.kernels import ZS_CLASSES, zhang_suen

    rng = np.random.default_rng(7)
    k4 = ndimage.generate_binary_structure(2, 1)
    for i in range(1500):
        h, w = (int(v) for v in rng.integers(1, 70, 2))
        m = rng.random((h, w)) < rng.uniform(0.05, 0.97)
        kind = i % 4
        if kind == 1:
            m = ndimage.binary_dilation(m, k4, iterations=int(rng.integers(1, 4)))
        elif kind == 2:
            m = ndimage.binary_opening(m, k4, iterations=int(rng.integers(1, 3)))
        elif kind == 3:
            m = np.ones((h, w), np.bool_)
            for _ in range(int(rng.integers(0, 6))):
                r0, c0 = int(rng.integers(0, h)), int(rng.integers(0, w))
                m[r0 : r0 + int(rng.integers(1, 12)), c0 : c0 + int(rng.integers(1, 12))] = False
        m = np.ascontiguousarray(m, dtype=np.bool_)
        assert np.array_equal(zhang_suen(m, ZS_CLASSES), skeletonize(m))
    for shape in ((0, 0), (0, 5), (5, 0)):
        empty = np.zeros(shape, np.bool_)
        assert zhang_suen(empty, ZS_CLASSES).shape == shape


IntpArray = npt.NDArray[np.intp]


def _node_clusters_reference(
    skel: npt.NDArray[np.bool_],
) -> tuple[
    npt.NDArray[np.int32], int, npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp]
]:
    """The node pixels, their ``ndimage.label`` clusters and each cluster's most central pixel
    by ndimage and numpy (the build's code before :func:`node_clusters`)."""
    k8 = np.ones((3, 3), np.int32)
    s = skel.astype(np.int32)
    deg = ndimage.convolve(s, k8, mode="constant") - s
    node_mask = skel & (deg != 2)
    comp, n_comp = ndimage.label(skel, structure=k8)
    if n_comp:
        has = np.zeros(n_comp + 1, np.bool_)
        has[comp[node_mask]] = True
        missing = np.flatnonzero(~has[1:]) + 1
        if len(missing):
            flat = comp.ravel()
            order = np.argsort(flat, kind="stable")
            node_mask.ravel()[order[np.searchsorted(flat[order], missing)]] = True
    lab, n_lab = ndimage.label(node_mask, structure=k8)
    lab = lab.astype(np.int32)
    nr, nc = np.nonzero(node_mask)
    ids = lab[nr, nc]
    cnt = np.bincount(ids, minlength=n_lab + 1).astype(np.float64)
    mr = np.bincount(ids, weights=nr, minlength=n_lab + 1) / np.maximum(cnt, 1)
    mc = np.bincount(ids, weights=nc, minlength=n_lab + 1) / np.maximum(cnt, 1)
    dd = (nr - mr[ids]) ** 2 + (nc - mc[ids]) ** 2
    order = np.lexsort((dd, ids))
    first = order[np.searchsorted(ids[order], np.arange(1, n_lab + 1))]
    return lab, int(n_lab), nr, nc, first


def test_node_clusters_match_ndimage() -> None:
    """:func:`node_clusters` gives ndimage's node pixels, cluster labels (same numbering) and
    representatives on random masks and their skeletons (loops, blobs, isolated pixels)."""
    from skimage.morphology import skeletonize

    from cognav.mapping.landmarks.kernels import node_clusters

    rng = np.random.default_rng(11)
    for i in range(800):
        h, w = (int(v) for v in rng.integers(1, 60, 2))
        m = rng.random((h, w)) < rng.uniform(0.05, 0.95)
        if i % 2:
            m = ndimage.binary_opening(m)
        skel = np.ascontiguousarray(skeletonize(m) if i % 3 else m, dtype=np.bool_)
        lab, n, nr, nc, first = node_clusters(skel)
        r_lab, r_n, r_nr, r_nc, r_first = _node_clusters_reference(skel)
        assert n == r_n
        assert np.array_equal(lab, r_lab)
        assert np.array_equal(nr, r_nr) and np.array_equal(nc, r_nc)
        assert np.array_equal(first, r_first)


def test_visible_views_matches_sees_many() -> None:
    """:func:`visible_views` keeps what the numpy filter and :func:`sees_many` keep (finite
    distances of at least ``vmin`` whose nearest footprint cell is seen), in order, on random
    rasters, footprints and query results."""
    from cognav.mapping.landmarks.kernels import sees_many, visible_views

    rng = np.random.default_rng(13)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(2, 40, 2))
        trav = (rng.random((h, w)) < 0.8).astype(np.uint8)
        obst = ((rng.random((h, w)) < 0.1) & (trav == 0)).astype(np.uint8)
        lab = np.zeros((h, w), np.int32)
        k = int(rng.integers(1, 12))
        fp = np.stack([rng.integers(0, h, k), rng.integers(0, w, k)], axis=1).astype(np.int64)
        lab[fp[:, 0], fp[:, 1]] = 5
        n = int(rng.integers(0, 40))
        pts = np.stack([rng.integers(0, h, n), rng.integers(0, w, n)], axis=1).astype(np.int64)
        dist = rng.uniform(0.0, 20.0, n)
        dist[rng.random(n) < 0.2] = np.inf
        near = rng.integers(0, k, n).astype(np.int64)
        near[~np.isfinite(dist)] = k  # what cKDTree returns past the bound
        vmin, gap = float(rng.uniform(0.0, 5.0)), float(rng.choice([0.0, 1.5]))
        got_c, got_d = visible_views(pts, dist, near, fp, vmin, lab, trav, obst, 5, gap)
        ok = np.isfinite(dist) & (dist >= vmin)
        p, d, nr = pts[ok], dist[ok], near[ok]
        tgt = fp[nr]
        sees = sees_many(lab, trav, obst, p[:, 0], p[:, 1], tgt[:, 0], tgt[:, 1], 5, gap)
        assert np.array_equal(got_c, p[sees]) and got_c.shape == (int(sees.sum()), 2)
        assert np.array_equal(got_d, d[sees])


def test_neighbour_max_min_matches_ndimage() -> None:
    """The cv2 3 x 3 label maximum and non-zero minimum are ndimage's filters (constant
    borders) on random label images."""
    from cognav.mapping.landmarks.skeleton import neighbour_max_min

    rng = np.random.default_rng(17)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        n = int(rng.integers(1, 3000))
        parts = rng.integers(0, n + 1, (h, w)).astype(np.int32)
        parts[rng.random((h, w)) < 0.5] = 0
        big = n + 1
        hi, lo = neighbour_max_min(parts, big)
        ref_hi = ndimage.maximum_filter(parts, size=3, mode="constant", cval=0)
        ref_lo = ndimage.minimum_filter(
            np.where(parts > 0, parts, big), size=3, mode="constant", cval=big
        )
        assert np.array_equal(hi, ref_hi) and np.array_equal(lo, ref_lo)
