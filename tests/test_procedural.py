"""Tests for the seeded procedural house generator."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from scipy import ndimage

from cognav.core.errors import SpecError
from cognav.scenes.categories import CONTEXT_CATEGORIES, GOAL_CATEGORIES, ROOM_TYPES
from cognav.scenes.procedural import CEILING_HEIGHT, GRID_MARGIN, generate_house
from cognav.scenes.scene import (
    AGENT_HEIGHT,
    EMPTY_ID,
    ObjectInstance,
    Scene,
    blocking_mask,
    point_in_polygon,
    polygon_mask,
)
from cognav.scenes.spec import load_scenes

BATCH_SEEDS = tuple(range(20))


@cache
def house(seed: int, n_rooms: int | None = None) -> Scene:
    return generate_house(seed, n_rooms=n_rooms)


def batch() -> list[Scene]:
    return [house(s) for s in BATCH_SEEDS]


def aabb(inst: ObjectInstance) -> tuple[float, float, float, float]:
    """World-aligned footprint (x0, y0, x1, y1) of a box whose yaw is a multiple of 90 deg."""
    along_x = abs(math.cos(inst.yaw)) > 0.5
    ex, ey = (inst.size[0], inst.size[1]) if along_x else (inst.size[1], inst.size[0])
    x, y, _ = inst.center
    return (x - ex / 2, y - ey / 2, x + ex / 2, y + ey / 2)


def test_same_seed_same_house_and_different_seeds_differ() -> None:
    a = generate_house(5)
    b = generate_house(5)
    for name in ("navigable", "col_lo", "col_hi", "col_id"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.frame == b.frame
    assert a.instances == b.instances
    assert [(r.id, r.type) for r in a.rooms] == [(r.id, r.type) for r in b.rooms]
    for ra, rb in zip(a.rooms, b.rooms, strict=True):
        np.testing.assert_array_equal(ra.polygon, rb.polygon)
    c = house(6)
    assert a.instances != c.instances
    assert a.frame.shape != c.frame.shape or not np.array_equal(a.col_id, c.col_id)


def test_scene_metadata_and_grid_margin() -> None:
    sc = house(0)
    assert sc.name == "procedural-0"
    assert sc.source == "procedural"
    assert sc.ceiling_height == CEILING_HEIGHT == 2.6
    assert sc.floor_height == 0.0
    corners = np.concatenate([r.polygon for r in sc.rooms])
    assert np.allclose(corners.min(axis=0), 0.0)
    assert sc.frame.x0 == pytest.approx(-GRID_MARGIN)
    assert sc.frame.y0 == pytest.approx(-GRID_MARGIN)
    xmin, xmax, ymin, ymax = sc.frame.extent
    assert xmax >= corners[:, 0].max() + GRID_MARGIN - 1e-6
    assert ymax >= corners[:, 1].max() + GRID_MARGIN - 1e-6
    assert generate_house(0, name="my-house", n_rooms=3).name == "my-house"


def test_room_counts_types_and_mix() -> None:
    counts = set()
    for sc in batch():
        types = [r.type for r in sc.rooms]
        counts.add(len(types))
        assert 3 <= len(types) <= 10
        assert set(types) <= set(ROOM_TYPES)
        assert "living_room" in types and "bedroom" in types
        if len(types) >= 4:
            assert "kitchen" in types and "bathroom" in types
        assert [r.id for r in sc.rooms] == list(range(len(sc.rooms)))
        for r in sc.rooms:
            assert r.polygon.shape == (4, 2) and r.polygon.dtype == np.float64
            w, h = np.ptp(r.polygon, axis=0)
            assert min(w, h) >= 1.2 and max(w, h) <= 25.0
        span = np.ptp(np.concatenate([r.polygon for r in sc.rooms]), axis=0)
        assert (span <= 25.0).all()
    assert len(counts) >= 4  # the room count really is drawn from the seed
    for n in (3, 4, 7):
        assert len(house(30 + n, n).rooms) == n


def test_ten_room_house() -> None:
    sc = house(11, 10)
    assert len(sc.rooms) == 10
    assert len(sc.instances) >= 30
    assert len(sc.categories() & set(GOAL_CATEGORIES)) >= 3
    for r in sc.rooms:
        assert (polygon_mask(sc.frame, r.polygon) & sc.navigable).any()


def test_every_room_reachable_and_navigable_connected() -> None:
    for sc in batch():
        _, n = ndimage.label(sc.navigable, structure=np.ones((3, 3), dtype=bool))
        assert n == 1
        for r in sc.rooms:
            inside = polygon_mask(sc.frame, r.polygon)
            assert (inside & sc.navigable).sum() * sc.frame.resolution**2 > 0.5, (sc.name, r)


def test_outer_boundary_closed_and_walls_full_height() -> None:
    for sc in batch()[:6]:
        walls = (sc.col_id == 0).any(axis=2)
        assert walls.any()
        wall_lo = sc.col_lo[sc.col_id == 0]
        wall_hi = sc.col_hi[sc.col_id == 0]
        assert np.allclose(wall_lo, 0.0) and np.allclose(wall_hi, CEILING_HEIGHT)
        # Flood the free space from the grid corner (4-connected): it never enters a room.
        labels, _ = ndimage.label(~walls)
        outside = labels == labels[0, 0]
        for r in sc.rooms:
            assert not (outside & polygon_mask(sc.frame, r.polygon)).any()
        assert not (outside & sc.navigable).any()


def test_categories_over_a_batch() -> None:
    seen: set[str] = set()
    for sc in batch():
        cats = sc.categories()
        seen |= cats
        assert len(cats & set(GOAL_CATEGORIES)) >= 3, sc.name
        assert cats <= set(GOAL_CATEGORIES) | set(CONTEXT_CATEGORIES)
    assert set(GOAL_CATEGORIES) <= seen
    assert len(seen & set(CONTEXT_CATEGORIES)) >= 15


def test_goal_objects_have_navigable_cell_within_one_metre() -> None:
    for sc in batch():
        reach = ndimage.distance_transform_edt(~sc.navigable) * sc.frame.resolution
        fps = sc.footprints()
        for inst in sc.instances:
            if inst.category in GOAL_CATEGORIES:
                rr, cc = fps[inst.id]
                assert float(reach[rr, cc].min()) <= 1.0, (sc.name, inst)


def test_instance_ids_rooms_and_columns_consistent() -> None:
    for sc in batch():
        n = len(sc.instances)
        assert [i.id for i in sc.instances] == list(range(1, n + 1))
        ids = np.unique(sc.col_id)
        assert set(ids.tolist()) <= {EMPTY_ID, 0, *range(1, n + 1)}
        fps = sc.footprints()
        assert set(fps) == set(range(1, n + 1))  # every instance is in the columns
        for inst in sc.instances:
            assert sc.instance(inst.id) is inst
            assert inst.category and inst.room is not None
            room = sc.rooms[inst.room]
            assert point_in_polygon(inst.center[0], inst.center[1], room.polygon)
            assert inst.yaw / (math.pi / 2) == pytest.approx(round(inst.yaw / (math.pi / 2)))
            assert min(inst.size) > 0.0 and inst.top <= CEILING_HEIGHT + 1e-6
            owned = sc.col_id == inst.id
            assert np.allclose(sc.col_lo[owned], inst.bottom, atol=1e-5)
            assert np.allclose(sc.col_hi[owned], inst.top, atol=1e-5)


def test_stacked_objects_rest_on_their_supporter() -> None:
    stacked: set[tuple[str, str]] = set()
    for sc in batch():
        for inst in sc.instances:
            if inst.on is None:
                continue
            sup = sc.instance(inst.on)
            stacked.add((inst.category, sup.category))
            assert sup.on is None
            assert inst.bottom == pytest.approx(sup.top, abs=1e-9)
            a, s = aabb(inst), aabb(sup)
            assert s[0] - 1e-6 <= a[0] and a[2] <= s[2] + 1e-6
            assert s[1] - 1e-6 <= a[1] and a[3] <= s[3] + 1e-6
        # Things that always stand on something do.
        for inst in sc.instances:
            if inst.category in ("laptop", "microwave", "cup", "bottle", "book", "vase"):
                assert inst.on is not None, inst
    assert ("tv_monitor", "tv_stand") in stacked
    assert {("laptop", "desk"), ("microwave", "counter")} <= stacked
    assert any(c == "lamp" and s == "nightstand" for c, s in stacked)
    assert any(c in ("plant", "vase") and s in ("table", "dining_table") for c, s in stacked)


def test_floor_objects_do_not_overlap() -> None:
    for sc in batch():
        floor = [i for i in sc.instances if i.on is None]
        for k, a in enumerate(floor):
            ba = aabb(a)
            for b in floor[k + 1 :]:
                bb = aabb(b)
                xy = ba[0] < bb[2] - 1e-6 and bb[0] < ba[2] - 1e-6
                xy = xy and ba[1] < bb[3] - 1e-6 and bb[1] < ba[3] - 1e-6
                z = a.bottom < b.top - 1e-6 and b.bottom < a.top - 1e-6
                assert not (xy and z), (sc.name, a, b)


def test_pictures_hang_on_walls_without_blocking() -> None:
    n_pictures = 0
    for sc in batch():
        pictures = sc.instances_of("picture")
        n_pictures += len(pictures)
        if not pictures:
            continue
        walls = (sc.col_id == 0).any(axis=2)
        near_wall = ndimage.binary_dilation(walls, iterations=3)
        ids = [p.id for p in pictures]
        for p in pictures:
            assert p.bottom >= AGENT_HEIGHT and p.on is None
            rr, cc = sc.footprints()[p.id]
            assert near_wall[rr, cc].all()
        keep = ~np.isin(sc.col_id, ids)
        without = np.where(keep, sc.col_id, EMPTY_ID).astype(np.int32)
        np.testing.assert_array_equal(
            blocking_mask(sc.col_lo, sc.col_hi, sc.col_id),
            blocking_mask(sc.col_lo, sc.col_hi, without),
        )
    assert n_pictures >= 10


def test_other_resolution_and_negative_seed() -> None:
    coarse = generate_house(2, resolution=0.1, n_rooms=4)
    assert coarse.frame.resolution == 0.1
    for r in coarse.rooms:
        assert (polygon_mask(coarse.frame, r.polygon) & coarse.navigable).any()
    neg = generate_house(-3, n_rooms=3)
    assert neg.name == "procedural--3" and len(neg.rooms) == 3
    assert neg.instances != generate_house(3, n_rooms=3).instances


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_rooms": 2}, "n_rooms"),
        ({"n_rooms": 11}, "n_rooms"),
        ({"n_rooms": 4.0}, "n_rooms"),
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": 0.5}, "resolution"),
        ({"resolution": float("nan")}, "resolution"),
    ],
)
def test_bad_arguments_raise_spec_error(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(SpecError, match=field):
        generate_house(1, **kwargs)  # type: ignore[arg-type]


def test_bad_seed_raises_spec_error() -> None:
    with pytest.raises(SpecError, match="seed"):
        generate_house("7")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "spec",
    ["procedural:²:1", "procedural:1:" + "9" * 5000, "procedural:1", "procedural:1:0", "bogus:x"],
)
def test_bad_scene_specs_are_spec_errors(spec: str) -> None:
    with pytest.raises(SpecError) as err:
        load_scenes(spec)
    assert len(str(err.value)) < 200 and "\n" not in str(err.value)
