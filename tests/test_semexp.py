"""SemExp/Gibson ``*.pbz2`` importer: tiny maps written by the tests."""

from __future__ import annotations

import bz2
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cognav.core.errors import CognavError, InputFileError
from cognav.core.frames import habitat_to_world, world_to_habitat
from cognav.scenes.scene import STRUCTURE_ID
from cognav.scenes.semexp import (
    SMALL_SUPPORT_HEIGHT,
    STRUCTURE_HEIGHT,
    load_semexp,
    load_semexp_scene,
    semexp_cell_of_habitat,
)

H, W = 40, 50
ORIGIN = np.array([-150, 230])  # cm: origin[0] pairs with Habitat z, origin[1] with x
CHAIR = (slice(8, 12), slice(10, 16))  # SemExp rows, cols
BED = (slice(20, 30), slice(30, 40))
CUP = (slice(24, 26), slice(34, 36))  # on the bed
BOOK = (slice(30, 32), slice(12, 14))  # on nothing labelled
HOLES = [(15, 20), (17, 25), (26, 12)]  # single-cell speckles in the floor


def _semexp_map() -> np.ndarray:
    sem = np.zeros((16, H, W), dtype=np.float64)
    sem[0, 5:36, 5:46] = 1.0
    for r, c in HOLES:
        sem[0, r, c] = 0.0
    sem[1][CHAIR] = 1.0  # chair
    sem[1, 33, 40] = 1.0  # one-cell noise: dropped
    sem[4][BED] = 1.0  # bed
    sem[14][CUP] = 1.0  # cup
    sem[11][BOOK] = 1.0  # book
    for ch in (1, 4, 14, 11):
        sem[0][sem[ch] > 0] = 0.0  # the navmesh does not go under furniture
    return sem


def _write(path: Path, data: Any) -> Path:
    path.write_bytes(bz2.compress(pickle.dumps(data)))
    return path


@pytest.fixture()
def pbz2(tmp_path: Path) -> Path:
    sem = _semexp_map()
    data = {
        "Tiny": {0: {"floor_height": 0.0, "origin": ORIGIN, "sem_map": sem}},
        "Two": {
            0: {"floor_height": 0.1, "origin": ORIGIN, "sem_map": sem.copy()},
            1: {"floor_height": 3.1, "origin": ORIGIN, "sem_map": sem.copy()},
        },
    }
    return _write(tmp_path / "tiny.pbz2", data)


def test_names_floors_and_heights(pbz2: Path) -> None:
    scenes = load_semexp(pbz2)
    assert [s.name for s in scenes] == ["Tiny", "Two", "Two_1"]
    assert [s.floor_height for s in scenes] == [0.0, 0.1, 3.1]
    assert all(s.source == "semexp" and s.frame.shape == (H, W) for s in scenes)
    upper = load_semexp_scene(pbz2, "Two", floor=1)
    assert upper.name == "Two_1" and upper.floor_height == 3.1
    assert load_semexp_scene(pbz2, "Two_1").floor_height == 3.1


def test_instances_and_categories(pbz2: Path) -> None:
    scene = load_semexp_scene(pbz2, "Tiny")
    cats = sorted(i.category for i in scene.instances)
    assert cats == ["bed", "book", "chair", "cup"]  # one-cell chair noise dropped
    chair = scene.instances_of("chair")[0]
    assert chair.source_name == "Tiny:1:0"
    assert chair.size[:2] == pytest.approx((6 * 0.05, 4 * 0.05))  # cols -> x, rows -> y
    assert (chair.bottom, chair.top) == pytest.approx((0.0, 0.9))
    assert int(scene.footprint(chair.id).sum()) == 4 * 6
    bed = scene.instances_of("bed")[0]
    cup = scene.instances_of("cup")[0]
    assert cup.on == bed.id and cup.bottom == pytest.approx(bed.top)
    book = scene.instances_of("book")[0]
    assert book.on is None and book.bottom == pytest.approx(SMALL_SUPPORT_HEIGHT)
    # the book stands on an unlabelled support (structure) up to its bottom
    r, c = np.argwhere(scene.footprint(book.id))[0]
    sel = scene.col_id[r, c] == STRUCTURE_ID
    assert sel.any() and scene.col_hi[r, c][sel].max() == pytest.approx(SMALL_SUPPORT_HEIGHT)


def test_frame_orientation_matches_semexp_cells(pbz2: Path) -> None:
    scene = load_semexp_scene(pbz2, "Tiny")
    # a Habitat point inside the chair blob, SemExp cell (9, 13)
    hx = ORIGIN[1] / 100 + (9 + 0.3) * 0.05
    hz = ORIGIN[0] / 100 + (13 + 0.8) * 0.05
    row, col = semexp_cell_of_habitat([hx, 0.0, hz], ORIGIN)
    assert (row, col) == (9, 13)
    x, y, _ = habitat_to_world([hx, 0.0, hz])
    ours = scene.frame.to_cell(x, y)
    assert ours == (H - 1 - row, W - 1 - col)
    chair = scene.instances_of("chair")[0]
    assert scene.footprint(chair.id)[ours]
    # the chair box centre maps back into the chair blob in SemExp cells
    hab = world_to_habitat((chair.center[0], chair.center[1], 0.0))
    r, c = semexp_cell_of_habitat(hab, ORIGIN)
    assert CHAIR[0].start <= r < CHAIR[0].stop and CHAIR[1].start <= c < CHAIR[1].stop
    # every corner of the map: world x falls with SemExp columns, y with SemExp rows
    x00, y00 = scene.frame.to_world(H - 1, W - 1)  # SemExp cell (0, 0)
    assert (-x00, -y00) == pytest.approx((ORIGIN[0] / 100 + 0.025, ORIGIN[1] / 100 + 0.025))


def test_navigable_closed_not_eroded_minus_objects(pbz2: Path) -> None:
    scene = load_semexp_scene(pbz2, "Tiny")
    flip = _semexp_map()[:, ::-1, ::-1]
    nav = scene.navigable
    for r, c in HOLES:  # speckles closed
        assert nav[H - 1 - r, W - 1 - c]
    # not eroded: the floor's edge cells stay navigable
    assert nav[H - 1 - 5, W - 1 - 25] and nav[H - 1 - 20, W - 1 - 5]
    # instance footprints are not navigable, outside the floor is not navigable
    for inst in scene.instances:
        assert not (nav & scene.footprint(inst.id)).any()
    assert not nav[0, 0] and not nav[H - 1, W - 1]
    # the dropped one-cell noise blob is not an (invisible) obstacle: closed floor again
    assert nav[H - 1 - 33, W - 1 - 40]
    assert int(nav.sum()) == int((flip[0] > 0).sum()) + len(HOLES) + 1


def test_structure_beyond_gap(pbz2: Path) -> None:
    scene = load_semexp_scene(pbz2, "Tiny")
    struct = (scene.col_id == STRUCTURE_ID).any(axis=2)
    # far from the floor: full-height structure
    assert struct[0, 0]
    k = int(np.flatnonzero(scene.col_id[0, 0] == STRUCTURE_ID)[0])
    assert (scene.col_lo[0, 0, k], scene.col_hi[0, 0, k]) == pytest.approx((0.0, STRUCTURE_HEIGHT))
    # the cell just outside the floor edge is in the gap band: empty
    assert not struct[H - 1 - 4, W - 1 - 25] and not scene.navigable[H - 1 - 4, W - 1 - 25]
    # without a gap, every non-floor non-object cell is structure
    tight = load_semexp_scene(pbz2, "Tiny", wall_gap=0.0)
    tstruct = (tight.col_id == STRUCTURE_ID).any(axis=2)
    assert tstruct[H - 1 - 4, W - 1 - 25]
    assert not (tstruct & tight.navigable).any()


def test_errors_name_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.pbz2"
    with pytest.raises(InputFileError, match="nope.pbz2: file not found"):
        load_semexp(missing)
    notbz2 = tmp_path / "notbz2.pbz2"
    notbz2.write_bytes(os.urandom(64))
    with pytest.raises(InputFileError, match="notbz2.pbz2: not a bz2 file"):
        load_semexp(notbz2)
    notpickle = tmp_path / "notpickle.pbz2"
    notpickle.write_bytes(bz2.compress(b"hello, not a pickle"))
    with pytest.raises(InputFileError, match="notpickle.pbz2: not a SemExp pickle"):
        load_semexp(notpickle)
    evil = tmp_path / "evil.pbz2"
    evil.write_bytes(bz2.compress(pickle.dumps(os.getcwd)))  # a global: refused
    with pytest.raises(InputFileError, match="evil.pbz2: not a SemExp pickle"):
        load_semexp(evil)


def test_errors_name_the_field(tmp_path: Path) -> None:
    sem = _semexp_map()
    no_origin = _write(tmp_path / "a.pbz2", {"S": {0: {"floor_height": 0.0, "sem_map": sem}}})
    with pytest.raises(InputFileError, match=r"a.pbz2: scene 'S' floor 0: missing field 'origin'"):
        load_semexp(no_origin)
    bad_shape = _write(
        tmp_path / "b.pbz2",
        {"S": {0: {"floor_height": 0.0, "origin": ORIGIN, "sem_map": sem[:15]}}},
    )
    with pytest.raises(InputFileError, match=r"b.pbz2: .*'sem_map' has shape \(15, 40, 50\)"):
        load_semexp(bad_shape)
    bad_origin = _write(
        tmp_path / "c.pbz2", {"S": {0: {"floor_height": 0.0, "origin": [1, 2, 3], "sem_map": sem}}}
    )
    with pytest.raises(InputFileError, match="c.pbz2: .*'origin'"):
        load_semexp(bad_origin)
    not_dict = _write(tmp_path / "d.pbz2", [1, 2, 3])
    with pytest.raises(InputFileError, match="d.pbz2: expected a non-empty dict"):
        load_semexp(not_dict)


def test_unknown_scene_lists_available(pbz2: Path) -> None:
    with pytest.raises(CognavError, match="unknown scene 'Nowhere'; available: Tiny, Two"):
        load_semexp_scene(pbz2, "Nowhere")
    with pytest.raises(CognavError, match="has no floor 3; floors: 0"):
        load_semexp_scene(pbz2, "Tiny", floor=3)
