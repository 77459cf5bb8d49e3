"""World-building rules that decide whether SemExp goal objects have view points: objects
standing on larger objects, the navmesh margin between an object and the floor it stops,
the object's box as habitat-lab measures the 1 m, and the top face of low objects."""

from __future__ import annotations

import numpy as np
import pytest

from cognav.core.frames import GridFrame
from cognav.scenes import semexp
from cognav.scenes.scene import (
    STRUCTURE_ID,
    ObjectInstance,
    Scene,
    add_interval,
    box_mask,
    empty_columns,
)
from cognav.scenes.semexp import (
    MAX_MARGIN_GAP,
    SEMEXP_HEIGHTS,
    semexp_scene_from_map,
    structure_layers,
)
from cognav.sim import geodesic
from cognav.sim.geodesic import instance_view_points

ORIGIN = np.array([-150, 230])
RES = 0.05


def _structure_top(scene: Scene, r: int, c: int) -> float:
    """Top (m) of the structure in SemExp cell ``(r, c)`` (0 when there is none)."""
    h, w = scene.frame.shape
    ids = scene.col_id[h - 1 - r, w - 1 - c]
    sel = ids == STRUCTURE_ID
    return float(scene.col_hi[h - 1 - r, w - 1 - c][sel].max()) if sel.any() else 0.0


def _room(h: int = 80, w: int = 100) -> np.ndarray:
    sem = np.zeros((16, h, w))
    sem[0, 10 : h - 10, 10 : w - 10] = 1.0
    return sem


def _by_category(scene: Scene, category: str) -> ObjectInstance:
    (inst,) = scene.instances_of(category)
    return inst


def test_plant_inside_a_larger_object_stands_on_it() -> None:
    """A plant whose footprint lies inside a dining group's 'chair' footprint (chairs round
    a table, the plant on the table) stands on it, and is seen over it."""
    sem = _room()
    sem[1, 30:50, 40:60] = 1.0  # a 1 m x 1 m chair group
    sem[3, 38:42, 48:52] = 1.0  # a plant in its middle
    sem[0][(sem[1] > 0) | (sem[3] > 0)] = 0.0
    scene = semexp_scene_from_map("Dining", sem, ORIGIN)
    group, plant = _by_category(scene, "chair"), _by_category(scene, "plant")
    assert plant.on == group.id
    assert plant.bottom == pytest.approx(group.top)
    lo, hi = SEMEXP_HEIGHTS["plant"]
    assert plant.top - plant.bottom == pytest.approx(hi - lo)
    assert instance_view_points(scene, plant.id).any()


def _lounge(plant_cols: slice) -> Scene:
    sem = _room()
    sem[2, 30:50, 40:60] = 1.0  # sofa, columns 40-59
    sem[3, 38:42, plant_cols] = 1.0  # a 4 x 4 plant
    sem[1, 32:36, 42:46] = 1.0  # a chair inside the sofa's footprint (one object, two labels)
    sem[0][sem[1:].sum(axis=0) > 0] = 0.0
    return semexp_scene_from_map("Lounge", sem, ORIGIN)


def test_plant_mostly_beside_an_object_and_chair_in_a_sofa_stay_on_the_floor() -> None:
    half = _lounge(slice(58, 62))  # 2 of its 4 columns over the sofa: it rests there
    assert _by_category(half, "plant").on == _by_category(half, "sofa").id
    chair = _by_category(half, "chair")
    assert chair.on is None and chair.bottom == 0.0  # chairs stand on the floor
    beside = _by_category(_lounge(slice(59, 63)), "plant")  # 1 of 4 columns over it
    assert beside.on is None and beside.bottom == 0.0


def test_margin_between_an_object_and_the_floor_it_stops_is_empty() -> None:
    """A plant in a corner, 0.30 m beyond the floor's edge: the cells between are the
    navmesh's margin, not a wall, so the plant is seen from the floor."""
    sem = np.zeros((16, 80, 100))
    sem[0, 10:70, 10:60] = 1.0  # floor, its edge at column 59
    sem[3, 40:48, 66:74] = 1.0  # plant 0.30 m (6 cells) beyond it, outside all around
    scene = semexp_scene_from_map("Corner", sem, ORIGIN)
    assert all(_structure_top(scene, 44, c) == 0.0 for c in range(60, 66))
    assert _structure_top(scene, 44, 80) == pytest.approx(2.6)  # behind it: wall/outside
    plant = _by_category(scene, "plant")
    assert instance_view_points(scene, plant.id).any()
    assert MAX_MARGIN_GAP >= 0.30


def test_a_wide_band_before_an_object_stays_a_wall() -> None:
    """0.75 m of non-floor between the floor's edge and the plant is more than a margin:
    its middle stays structure, and the plant (beyond 1 m of nothing seen) is hidden."""
    sem = np.zeros((16, 80, 100))
    sem[0, 10:70, 10:60] = 1.0
    sem[3, 40:48, 75:83] = 1.0  # 15 cells (0.75 m) beyond the floor's edge
    scene = semexp_scene_from_map("Behind", sem, ORIGIN)
    assert _structure_top(scene, 44, 67) > 0.0


def test_margin_beside_an_object_in_a_corner_is_empty(monkeypatch: pytest.MonkeyPatch) -> None:
    closed = np.zeros((30, 30), dtype=bool)
    closed[:, :10] = True
    objects = np.zeros((30, 30), dtype=bool)
    objects[10:20, 16:22] = True
    walls, along, free = structure_layers(closed, objects, wall_gap=0.10)
    structure = walls | along | free
    # the object is 0.30 m from the floor's edge: every cell between them is its margin
    assert not structure[10:20, 10:16].any()
    assert structure[10:20, 25].all()  # far from the floor and behind the object: wall
    # by the clearance ring alone (0.25 m from both), a one-cell wall stays beside it
    monkeypatch.setattr(semexp, "MAX_MARGIN_GAP", -1.0)
    walls, along, free = structure_layers(closed, objects, wall_gap=0.10)
    assert (walls | along | free)[10:20, 15].all()


def _scene(size: tuple[int, int] = (80, 120)) -> tuple[Scene, GridFrame]:
    frame = GridFrame(0.0, 0.0, RES, size)
    lo, hi, ids = empty_columns(frame.shape)
    nav = np.ones(frame.shape, dtype=bool)
    return Scene("s", "test", frame, nav, lo, hi, ids, []), frame


def test_one_metre_is_measured_to_the_objects_box() -> None:
    """habitat-lab keeps candidates within 1 m of the object's box: a box whose footprint
    fills only its left half still reaches 1 m beyond its right side."""
    scene, frame = _scene()
    box = ObjectInstance(1, "sofa", (3.0, 2.0, 0.4), (1.0, 1.0, 0.8))
    scene.instances.append(box)
    half = box_mask(frame, (2.75, 2.0), (0.5, 1.0), 0.0)  # x 2.5-3.0 only
    add_interval(scene.col_lo, scene.col_hi, scene.col_id, half, 0.0, 0.8, 1)
    scene.navigable[half] = False
    vps = instance_view_points(scene, 1, line_of_sight=False)
    assert vps[frame.to_cell(4.4, 2.0)]  # 0.9 m from the box, 1.4 m from the footprint
    assert not vps[frame.to_cell(4.6, 2.0)]  # 1.1 m from the box


def _boxed_in(rim_height: float) -> tuple[Scene, tuple[int, int]]:
    """A 0.5 m object boxed in by a rim ``rim_height`` high one cell away, and a cell 0.6 m
    beyond the rim."""
    scene, frame = _scene()
    scene.instances.append(ObjectInstance(1, "bed", (3.0, 2.0, 0.25), (0.6, 0.6, 0.5)))
    fp = box_mask(frame, (3.0, 2.0), (0.6, 0.6), 0.0)
    add_interval(scene.col_lo, scene.col_hi, scene.col_id, fp, 0.0, 0.5, 1)
    rim = box_mask(frame, (3.0, 2.0), (0.7, 0.7), 0.0) & ~fp
    add_interval(scene.col_lo, scene.col_hi, scene.col_id, rim, 0.0, rim_height, STRUCTURE_ID)
    scene.navigable[fp | rim] = False
    return scene, frame.to_cell(3.0 + 0.35 + 0.6, 2.0)


def test_top_face_of_a_low_object_is_seen_over_a_low_rim() -> None:
    """Its sides are hidden by the rim; its top (lower than the 0.88 m eye) shows over a rim
    only a little higher than itself, not over one above the eye."""
    low, eye = _boxed_in(0.52)
    assert instance_view_points(low, 1)[eye]
    tall, eye = _boxed_in(0.95)
    assert not instance_view_points(tall, 1)[eye]
    _, _, tz = geodesic._surface_samples(low, 1, *np.nonzero(low.footprint(1)))
    assert tz.max() == pytest.approx(0.5)  # the top face itself is a target


def test_object_reached_from_its_room_keeps_the_band_behind_it() -> None:
    """A bed against a 0.35 m band between two rooms: its own room's floor comes within the
    clearance ring, so the band behind it is not its margin (the floor across it is another
    room's) and keeps its structure."""
    sem = np.zeros((16, 60, 100))
    sem[0, 10:50, 10:41] = 1.0  # left room, its edge at column 40
    sem[0, 10:50, 48:90] = 1.0  # right room, from column 48: a 7-cell band between
    sem[0, 18:42, 48:64] = 0.0  # the bed against the band, with a 0.1 m ring round it
    sem[4, 20:40, 48:62] = 1.0
    scene = semexp_scene_from_map("Rooms", sem, ORIGIN)
    assert all(_structure_top(scene, r, c) > 0.0 for r in range(25, 35) for c in (46, 47))
