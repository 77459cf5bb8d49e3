"""Geodesic fields (Fast Marching), view points and the DistanceToGoal field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.errors import UnknownCategoryError
from cognav.core.frames import GridFrame
from cognav.scenes.scene import (
    STRUCTURE_ID,
    ObjectInstance,
    Scene,
    add_interval,
    blocking_mask,
    box_mask,
    empty_columns,
    largest_component,
    navigable_from_floor,
)
from cognav.sim.geodesic import (
    GoalDistance,
    geodesic_distance,
    geodesic_field,
    goal_view_points,
    instance_view_points,
    sample_field,
)

RES = 0.05


def make_scene(
    instances: list[ObjectInstance],
    size: tuple[float, float] = (6.0, 4.0),
    walls: list[tuple[tuple[float, float], tuple[float, float]]] | None = None,
) -> Scene:
    """A walled room ``size`` (x, y) metres with the given objects and inner wall boxes
    ((centre), (size)), built the way the importers do."""
    frame = GridFrame(0.0, 0.0, RES, (round(size[1] / RES), round(size[0] / RES)))
    lo, hi, ids = empty_columns(frame.shape)
    border = np.ones(frame.shape, dtype=bool)
    border[2:-2, 2:-2] = False
    add_interval(lo, hi, ids, border, 0.0, 2.6, STRUCTURE_ID)
    for centre, wsize in walls or []:
        add_interval(lo, hi, ids, box_mask(frame, centre, wsize, 0.0), 0.0, 2.6, STRUCTURE_ID)
    for inst in instances:
        mask = box_mask(frame, inst.center[:2], inst.size[:2], inst.yaw)
        add_interval(lo, hi, ids, mask, inst.bottom, inst.top, inst.id)
    floor = ~border
    nav = largest_component(navigable_from_floor(floor, blocking_mask(lo, hi, ids), RES))
    return Scene("room", "test", frame, nav, lo, hi, ids, list(instances))


def chair(x: float = 1.0, y: float = 1.0, iid: int = 1) -> ObjectInstance:
    return ObjectInstance(iid, "chair", (x, y, 0.45), (0.5, 0.5, 0.9))


def test_l_corridor_matches_path_around_the_corner() -> None:
    nav = np.zeros((80, 100), dtype=bool)
    nav[0:10, :] = True  # horizontal leg, 0.5 m wide
    nav[:, 90:100] = True  # vertical leg
    src = np.zeros_like(nav)
    src[75, 95] = True
    field = geodesic_field(nav, src, RES)
    # Shortest path between the two cell centres hugs the inner corner (row 10, col 90).
    a, b, corner = np.array([5.5, 2.5]), np.array([75.5, 95.5]), np.array([10.0, 90.0])
    expected = (np.linalg.norm(a - corner) + np.linalg.norm(corner - b)) * RES
    assert field.dtype == np.float32
    assert field[5, 2] == pytest.approx(expected, abs=2 * RES)
    assert field[5, 2] > np.linalg.norm(a - b) * RES + 0.1  # longer than the straight line
    assert field[75, 95] == 0.0
    assert field[75, 96] == pytest.approx(RES, abs=1e-6)
    assert np.isinf(field[~nav]).all()


def test_straight_corridor_distance_is_length() -> None:
    nav = np.zeros((5, 200), dtype=bool)
    nav[1:4, :] = True
    src = np.zeros_like(nav)
    src[2, 0] = True
    field = geodesic_field(nav, src, RES)
    assert field[2, 199] == pytest.approx(199 * RES, abs=RES)
    assert np.all(np.diff(field[2]) > 0)


def test_unreachable_cells_are_inf() -> None:
    nav = np.ones((20, 30), dtype=bool)
    nav[:, 15] = False  # a wall splits the grid
    src = np.zeros_like(nav)
    src[10, 2] = True
    field = geodesic_field(nav, src, RES)
    assert np.isfinite(field[:, :15]).all()
    assert np.isinf(field[:, 15:]).all()


def test_no_navigable_source_gives_all_inf() -> None:
    nav = np.ones((10, 10), dtype=bool)
    nav[5, 5] = False
    src = np.zeros_like(nav)
    assert np.isinf(geodesic_field(nav, src, RES)).all()
    src[5, 5] = True  # a source on a non-navigable cell does not count
    assert np.isinf(geodesic_field(nav, src, RES)).all()


def test_sources_only_and_walled_in_source() -> None:
    nav = np.zeros((10, 10), dtype=bool)
    nav[4:6, 4:6] = True
    field = geodesic_field(nav, nav.copy(), RES)
    assert (field[nav] == 0).all() and np.isinf(field[~nav]).all()
    # A lone source cell cut off from the rest (diagonal contact only) reaches nothing.
    nav2 = np.ones((10, 10), dtype=bool)
    nav2[0:3, 0:3] = False
    nav2[0, 0] = True
    nav2[1, 1] = False
    src = np.zeros_like(nav2)
    src[0, 0] = True
    field2 = geodesic_field(nav2, src, RES)
    assert field2[0, 0] == 0.0
    assert np.isinf(np.delete(field2.ravel(), 0)).all()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        geodesic_field(np.ones((3, 3), bool), np.ones((3, 4), bool), RES)
    with pytest.raises(ValueError):
        geodesic_field(np.ones((3, 3), bool), np.ones((3, 3), bool), 0.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 59), st.integers(0, 59), st.integers(0, 59), st.integers(0, 59))
def test_open_floor_geodesic_is_euclidean(r0: int, c0: int, r1: int, c1: int) -> None:
    nav = np.ones((60, 60), dtype=bool)
    frame = GridFrame(0.0, 0.0, RES, nav.shape)
    a = frame.to_world(r0, c0)
    b = frame.to_world(r1, c1)
    d = geodesic_distance(nav, RES, frame, a, b)
    assert d == pytest.approx(math.dist(a, b), abs=RES)


def test_point_to_point_edge_cases() -> None:
    nav = np.ones((20, 20), dtype=bool)
    nav[10, 10] = False
    frame = GridFrame(0.0, 0.0, RES, nav.shape)
    assert geodesic_distance(nav, RES, frame, (0.1, 0.1), (0.1, 0.1)) == 0.0
    assert math.isinf(geodesic_distance(nav, RES, frame, (0.1, 0.1), frame.to_world(10, 10)))
    assert math.isinf(geodesic_distance(nav, RES, frame, (0.1, 0.1), (5.0, 5.0)))  # off grid


def test_view_points_ring_around_a_box() -> None:
    scene = make_scene([chair(3.0, 2.0)])
    vps = instance_view_points(scene, 1)
    fp = scene.footprint(1)
    rr, cc = np.nonzero(vps)
    xs, ys = scene.frame.cells_to_world(rr, cc)
    # Every view point is navigable and within 1 m of the chair's box (0.5 m square).
    assert vps.any() and (scene.navigable[vps]).all() and not (vps & fp).any()
    dx = np.maximum(np.abs(xs - 3.0) - 0.25, 0.0)
    dy = np.maximum(np.abs(ys - 2.0) - 0.25, 0.0)
    assert np.hypot(dx, dy).max() <= 1.0 + RES
    # It is a ring: points on all four sides, at 0.5-0.9 m from the box; none beyond 1.1 m.
    for x, y in [(3.0 + 1.0, 2.0), (3.0 - 1.0, 2.0), (3.0, 2.0 + 1.0), (3.0, 2.0 - 1.0)]:
        r, c = scene.frame.to_cell(x, y)
        assert vps[r, c], (x, y)
    for x, y in [(3.0 + 1.45, 2.0), (3.0, 2.0 - 1.45), (3.0 + 1.0, 2.0 + 1.0)]:
        r, c = scene.frame.to_cell(x, y)
        assert not vps[r, c], (x, y)
    # Too close to stand (agent radius) is not navigable, hence not a view point.
    r, c = scene.frame.to_cell(3.0 + 0.3, 2.0)
    assert not vps[r, c]


def test_view_points_union_and_category_aliases() -> None:
    sofa = ObjectInstance(2, "sofa", (4.5, 2.5, 0.4), (1.8, 0.8, 0.8))
    scene = make_scene([chair(1.0, 1.0), sofa])
    both = goal_view_points(scene, "chair") | goal_view_points(scene, "couch")
    assert (goal_view_points(scene, "couch") == instance_view_points(scene, 2)).all()
    assert (both == (instance_view_points(scene, 1) | instance_view_points(scene, 2))).all()
    assert not goal_view_points(scene, "bed").any()
    with pytest.raises(UnknownCategoryError):
        goal_view_points(scene, "unicorn")


def test_walls_hide_view_points_behind_them() -> None:
    # A wall at x = 3 m across the whole room except a door near y = 0.5 m; chair at (2.5, 3).
    wall = ((3.0, 2.3), (0.1, 3.4))
    scene = make_scene([chair(2.5, 3.0)], walls=[wall])
    seen = instance_view_points(scene, 1)
    raw = instance_view_points(scene, 1, line_of_sight=False)
    xs, _ = scene.frame.cells_to_world(*np.nonzero(raw))
    assert (xs > 3.0).any()  # without the test, the far side of the wall counts
    xs_seen, _ = scene.frame.cells_to_world(*np.nonzero(seen))
    assert (xs_seen < 3.0).all() and len(xs_seen) > 0
    assert (seen <= raw).all()


def test_goal_distance_field_and_lookup() -> None:
    scene = make_scene([chair(1.0, 1.0)])
    goal = GoalDistance.build(scene, "chair")
    assert goal.category == "chair" and goal.instance_ids == (1,)
    assert (goal.field[goal.view_points] == 0).all()
    assert goal.reachable.sum() == scene.navigable.sum()
    # Straight along y = 1: the ring reaches x = 1 + 0.25 + 1 (within a cell).
    assert goal.distance(5.0, 1.0) == pytest.approx(5.0 - 2.25, abs=2 * RES)
    assert goal.distance(2.0, 1.0) == 0.0
    assert math.isinf(goal.distance(-1.0, 1.0))  # off the grid
    assert math.isinf(goal.distance(0.02, 0.02))  # in the wall, no navigable neighbour
    # A point just off the navigable rim snaps to its neighbour.
    rows, cols = np.nonzero(scene.navigable)
    r, c = int(rows.min()), int(cols[rows == rows.min()][0])
    x, y = scene.frame.to_world(r - 1, c)
    assert not scene.navigable[r - 1, c]
    assert math.isfinite(goal.distance(x, y))
    assert goal.distance(x, y) == pytest.approx(float(goal.field[r, c]) + RES, abs=1e-6)


def test_goal_distance_unreachable_goal() -> None:
    # The chair sits in a closed box: no navigable view point, so everything is inf.
    walls = [((5.0, 3.0), (1.6, 0.1)), ((5.0, 1.6), (1.6, 0.1))]
    walls += [((4.2, 2.3), (0.1, 1.5)), ((5.8, 2.3), (0.1, 1.5))]
    scene = make_scene([chair(1.0, 1.0), chair(5.0, 2.3, iid=2)], walls=walls)
    goal = GoalDistance.build(scene, "chair")
    assert math.isfinite(goal.distance(3.0, 2.0))  # the other chair is reachable
    lone = make_scene([chair(5.0, 2.3)], walls=walls)
    goal2 = GoalDistance.build(lone, "chair")
    assert np.isinf(goal2.field).all()
    assert math.isinf(goal2.distance(1.0, 1.0))
    assert math.isinf(sample_field(goal2.field, lone.frame, 1.0, 1.0))


def _scene_with(blocks: list[tuple[tuple[float, float], tuple[float, float], float]]) -> Scene:
    """A 6 m x 4 m walled room, a chair (0.9 m) at (3, 2), and structure boxes
    ((centre), (size), height) that the agent cannot cross."""
    frame = GridFrame(0.0, 0.0, RES, (80, 120))
    lo, hi, ids = empty_columns(frame.shape)
    border = np.ones(frame.shape, dtype=bool)
    border[2:-2, 2:-2] = False
    add_interval(lo, hi, ids, border, 0.0, 2.6, STRUCTURE_ID)
    for centre, size, height in blocks:
        add_interval(lo, hi, ids, box_mask(frame, centre, size, 0.0), 0.0, height, STRUCTURE_ID)
    inst = chair(3.0, 2.0)
    add_interval(lo, hi, ids, box_mask(frame, (3.0, 2.0), (0.5, 0.5), 0.0), 0.0, 0.9, 1)
    nav = largest_component(navigable_from_floor(~border, blocking_mask(lo, hi, ids), RES))
    return Scene("room", "test", frame, nav, lo, hi, ids, [inst])


def test_object_seen_over_a_low_counter_not_through_a_wall() -> None:
    # a 0.2 m thick, 2 m long block at x = 3.5-3.7 m, just beside the chair (x 2.75-3.25)
    block = ((3.6, 2.0), (0.2, 2.0))
    low = _scene_with([(block[0], block[1], 0.6)])
    tall = _scene_with([(block[0], block[1], 2.6)])
    far = low.frame.to_cell(4.05, 2.0)  # 0.8 m from the chair, beyond the block
    assert low.navigable[far] and tall.navigable[far]
    seen_low = instance_view_points(low, 1)
    seen_tall = instance_view_points(tall, 1)
    assert instance_view_points(low, 1, line_of_sight=False)[far]
    assert seen_low[far]  # the chair's top shows over the 0.6 m counter
    assert not seen_tall[far]  # a full wall hides it, though it is within 1 m
    # the near side sees it either way
    near = low.frame.to_cell(2.0, 2.0)
    assert seen_low[near] and seen_tall[near]
    # a 2-D ray at eye height to the nearest footprint cell, cut by any obstacle, is cut
    ray_cells = [low.frame.to_cell(x, 2.0) for x in np.arange(3.3, 4.05, RES / 2)]
    assert any((low.col_id[rr, cc] == STRUCTURE_ID).any() for rr, cc in ray_cells)


def test_other_instances_occlude_and_the_target_does_not() -> None:
    # a tall wardrobe-like instance between the viewer and the chair hides it
    scene = _scene_with([])
    lo, hi, ids = scene.col_lo, scene.col_hi, scene.col_id
    mask = box_mask(scene.frame, (3.6, 2.0), (0.2, 2.0), 0.0)
    add_interval(lo, hi, ids, mask, 0.0, 2.0, 2)
    scene.instances.append(ObjectInstance(2, "bookshelf", (3.6, 2.0, 1.0), (0.2, 2.0, 2.0)))
    far = scene.frame.to_cell(4.05, 2.0)
    assert scene.navigable[far]
    assert not instance_view_points(scene, 1)[far]
    # the bookshelf itself is seen from there (its own columns do not hide it)
    assert instance_view_points(scene, 2)[far]
