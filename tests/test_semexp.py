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
from cognav.scenes.scene import STRUCTURE_ID, Scene
from cognav.scenes.semexp import (
    SMALL_SUPPORT_HEIGHT,
    STRUCTURE_HEIGHT,
    load_semexp,
    load_semexp_scene,
    semexp_cell_of_habitat,
    semexp_scene_from_map,
    trim_faces,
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
    tight = load_semexp_scene(pbz2, "Tiny", wall_gap=0.0, face_gap=0.0)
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
    with pytest.raises(InputFileError, match=r"a.pbz2: S\[0\]: missing field 'origin'"):
        load_semexp(no_origin)
    bad_shape = _write(
        tmp_path / "b.pbz2",
        {"S": {0: {"floor_height": 0.0, "origin": ORIGIN, "sem_map": sem[:15]}}},
    )
    with pytest.raises(
        InputFileError, match=r"b.pbz2: S\[0\].sem_map: expected \(16, H, W\), got \(15, 40, 50\)"
    ):
        load_semexp(bad_shape)
    bad_origin = _write(
        tmp_path / "c.pbz2", {"S": {0: {"floor_height": 0.0, "origin": [1, 2, 3], "sem_map": sem}}}
    )
    with pytest.raises(InputFileError, match=r"c.pbz2: S\[0\].origin: expected 2 finite numbers"):
        load_semexp(bad_origin)
    not_dict = _write(tmp_path / "d.pbz2", [1, 2, 3])
    with pytest.raises(InputFileError, match="d.pbz2: expected a non-empty dict"):
        load_semexp(not_dict)


def test_unknown_scene_lists_available(pbz2: Path) -> None:
    with pytest.raises(CognavError, match="unknown scene 'Nowhere'; available: Tiny, Two"):
        load_semexp_scene(pbz2, "Nowhere")
    with pytest.raises(CognavError, match="has no floor 3; floors: 0"):
        load_semexp_scene(pbz2, "Tiny", floor=3)


# --------------------------------------------------------------------------- hostile files


class _RunsShell:
    """Pickles to ``os.system(command)``: loading it with plain pickle runs the command."""

    def __init__(self, command: str) -> None:
        self.command = command

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (os.system, (self.command,))


def _sem_entry(sem: np.ndarray | None = None) -> dict[str, Any]:
    return {"floor_height": 0.0, "origin": ORIGIN, "sem_map": _semexp_map() if sem is None else sem}


def test_reduce_to_os_system_does_not_run(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    payload = {"S": {0: _sem_entry()}, "x": _RunsShell(f"touch {marker}")}
    evil = _write(tmp_path / "evil.pbz2", payload)
    with pytest.raises(InputFileError, match=r"evil.pbz2: not a SemExp pickle .*refusing"):
        load_semexp(evil)
    assert not marker.exists()
    # the same bytes through plain pickle do run it: the test would notice a leak
    pickle.loads(bz2.decompress(evil.read_bytes()))
    assert marker.exists()


def _s(text: str) -> bytes:
    raw = text.encode()
    return b"\x8c" + bytes([len(raw)]) + raw  # SHORT_BINUNICODE


def _stack_global_pickle(module: str, name: str, *args: str) -> bytes:
    """Protocol-4 bytes of ``module.name(args[0])(args[1])...``, the global looked up with
    STACK_GLOBAL (which plain pickle follows through a dotted ``name``)."""
    out = b"\x80\x04" + _s(module) + _s(name) + b"\x93"
    for arg in args:
        out += _s(arg) + b"\x85R"  # TUPLE1, REDUCE
    return out + b"."


def test_dotted_name_route_to_eval_is_refused(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    code = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    raw = _stack_global_pickle("numpy.dtypes", "__builtins__.get", "eval", code)
    evil = tmp_path / "dotted.pbz2"
    evil.write_bytes(bz2.compress(raw))
    with pytest.raises(InputFileError, match=r"dotted.pbz2: not a SemExp pickle .*refusing"):
        load_semexp(evil)
    assert not marker.exists()
    pickle.loads(raw)  # plain pickle follows the dotted name to eval and runs the code
    assert marker.exists()


@pytest.mark.parametrize(
    ("module", "name"),
    [
        ("numpy.dtypes", "np.core.multiarray.__builtins__.get"),
        ("numpy", "dtype.__class__"),
        ("numpy.core.multiarray", "_reconstruct.__globals__"),
        ("numpy.dtypes", "Float64DType"),
        ("numpy", "load"),
        ("builtins", "eval"),
        ("os", "system"),
    ],
)
def test_dotted_and_unlisted_globals_are_refused(tmp_path: Path, module: str, name: str) -> None:
    evil = tmp_path / "global.pbz2"
    evil.write_bytes(bz2.compress(_stack_global_pickle(module, name, "x")))
    with pytest.raises(InputFileError, match=rf"global.pbz2: .*refusing to load global {module}"):
        load_semexp(evil)


def test_ndarray_cannot_be_called_to_allocate(tmp_path: Path) -> None:
    # ndarray((10**6, 10**6)) would ask for 8 TB; _reconstruct of a huge empty shape too
    shape = b"J\x40\x42\x0f\x00J\x40\x42\x0f\x00\x86"  # BININT x2, TUPLE2: (10**6, 10**6)
    call = b"\x80\x04" + _s("numpy") + _s("ndarray") + b"\x93" + shape + b"\x85R."
    rebuild = (
        b"\x80\x04"
        + _s("numpy._core.multiarray")
        + _s("_reconstruct")
        + b"\x93"
        + _s("numpy")
        + _s("ndarray")
        + b"\x93"
        + shape
        + _s("b")
        + b"\x87R."  # TUPLE3
    )
    for i, raw in enumerate([call, rebuild]):
        f = tmp_path / f"alloc{i}.pbz2"
        f.write_bytes(bz2.compress(raw))
        with pytest.raises(InputFileError, match=rf"alloc{i}.pbz2: not a SemExp pickle"):
            load_semexp(f)


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
@pytest.mark.parametrize("dtype", [np.uint8, np.bool_, np.float32, np.float64, np.int64])
def test_numpy_pickles_of_every_protocol_load(tmp_path: Path, protocol: int, dtype: Any) -> None:
    sem = _semexp_map().astype(dtype)
    entry = {"floor_height": np.float64(0.25), "origin": ORIGIN.astype(np.int64), "sem_map": sem}
    path = tmp_path / "p.pbz2"
    path.write_bytes(bz2.compress(pickle.dumps({"Tiny": {0: entry}}, protocol=protocol)))
    scene = load_semexp_scene(path, "Tiny")
    assert scene.floor_height == 0.25
    assert sorted(i.category for i in scene.instances) == ["bed", "book", "chair", "cup"]


def test_map_shape_dtype_and_extent_are_checked(tmp_path: Path) -> None:
    cases: list[tuple[Any, str]] = [
        (np.zeros(3), r"S\[0\].sem_map: expected \(16, H, W\), got \(3,\)"),
        (np.zeros((16, 0, 4)), r"S\[0\].sem_map: expected \(16, H, W\), got \(16, 0, 4\)"),
        (np.zeros((16, 4, 4), dtype=object), r"S\[0\].sem_map: expected a bool/int/float"),
        (np.zeros((16, 4, 4), dtype=complex), r"S\[0\].sem_map: expected a bool/int/float"),
        ([[0]], r"S\[0\].sem_map: expected a numpy array, got list"),
        # 2001 cells at 5 cm is over the 100 m bound; the bool array is small in memory
        (np.zeros((16, 2001, 1), dtype=np.bool_), r"S\[0\].sem_map: \(16, 2001, 1\): .*100 m"),
    ]
    for i, (sem, needle) in enumerate(cases):
        path = _write(tmp_path / f"m{i}.pbz2", {"S": {0: _sem_entry(sem)}})
        with pytest.raises(InputFileError, match=rf"m{i}.pbz2: {needle}"):
            load_semexp(path)


def test_extent_bound_is_configurable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _write(tmp_path / "tiny.pbz2", {"S": {0: _sem_entry()}})  # 2.5 m x 2.0 m
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "2")
    with pytest.raises(InputFileError, match=r"tiny.pbz2: S\[0\].sem_map: .*COGNAV_MAX_EXTENT_M"):
        load_semexp(path)
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "3")
    assert load_semexp(path)[0].frame.shape == (H, W)
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "lots")
    with pytest.raises(CognavError, match="COGNAV_MAX_EXTENT_M: expected a positive number"):
        load_semexp(path)


def test_origin_height_and_floor_keys_are_checked(tmp_path: Path) -> None:
    sem = _semexp_map()
    cases: list[tuple[Any, str]] = [
        ({0: {"floor_height": float("nan"), "origin": ORIGIN, "sem_map": sem}}, "floor_height"),
        ({0: {"floor_height": 10**400, "origin": ORIGIN, "sem_map": sem}}, "floor_height"),
        ({0: {"floor_height": "0", "origin": ORIGIN, "sem_map": sem}}, "floor_height"),
        ({0: {"floor_height": 0.0, "origin": [np.inf, 0], "sem_map": sem}}, "origin"),
        ({0: {"floor_height": 0.0, "origin": [1e300, 0], "sem_map": sem}}, "origin"),
        ({0: _sem_entry(), "0": _sem_entry()}, "floor 0 is given twice"),
        ({float("inf"): _sem_entry()}, "floor key inf is not an integer"),
        ({"2²": _sem_entry()}, "floor key '2²' is not an integer"),
    ]
    for i, (floors, needle) in enumerate(cases):
        path = _write(tmp_path / f"o{i}.pbz2", {"S": floors})
        with pytest.raises(InputFileError, match=rf"o{i}.pbz2: .*{needle}"):
            load_semexp(path)


def test_decompression_and_total_area_are_bounded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bomb = tmp_path / "bomb.pbz2"
    bomb.write_bytes(bz2.compress(b"\0" * (3 * 1024 * 1024)))  # 3 MiB of zeros, tiny on disk
    monkeypatch.setenv("COGNAV_MAX_DECOMPRESSED_MB", "2")
    with pytest.raises(InputFileError, match="bomb.pbz2: decompresses to more than 2 MiB"):
        load_semexp(bomb)
    monkeypatch.delenv("COGNAV_MAX_DECOMPRESSED_MB")
    # 6 maps at the per-map bound hold more than 5 times its area
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "1")  # 20 x 20 cells a side, 2000 in all
    small = np.zeros((16, 20, 20), dtype=np.bool_)
    many = {f"S{k}": {0: _sem_entry(small)} for k in range(6)}
    path = _write(tmp_path / "many.pbz2", many)
    with pytest.raises(InputFileError, match=r"many.pbz2: S5\[0\]: the maps hold more than 2000"):
        load_semexp(path)
    assert len(load_semexp(_write(tmp_path / "five.pbz2", dict(list(many.items())[:5])))) == 5


def test_multi_stream_bz2_still_reads(pbz2: Path, tmp_path: Path) -> None:
    raw = bz2.decompress(pbz2.read_bytes())
    split = tmp_path / "split.pbz2"
    split.write_bytes(bz2.compress(raw[:1000]) + bz2.compress(raw[1000:]))
    assert [s.name for s in load_semexp(split)] == ["Tiny", "Two", "Two_1"]
    split.write_bytes(bz2.compress(raw)[:-10])
    with pytest.raises(InputFileError, match="split.pbz2: not a bz2 file"):
        load_semexp(split)


def test_walls_and_furniture_get_their_heights() -> None:
    """A 6 m x 4 m room: its boundary (and the outside) is wall; a long thin partition
    between two floors is a wall; a compact blob inside the room is free furniture; the
    clearance ring the navmesh leaves around a chair is empty."""
    from cognav.scenes.semexp import (
        FREE_FURNITURE_HEIGHT,
        semexp_scene_from_map,
        structure_layers,
    )

    h, w = 100, 140
    sem = np.zeros((16, h, w))
    sem[0, 10:90, 10:130] = 1.0
    sem[0, 10:90, 68:74] = 0.0  # partition, 0.3 m band from row 10 to 70
    sem[0, 70:90, 68:74] = 1.0  # a 1 m door below it
    sem[0, 40:56, 25:41] = 0.0  # compact blob, 0.8 m x 0.8 m
    sem[1, 30:40, 100:110] = 1.0  # chair
    sem[0, 26:44, 96:114] = 0.0  # with a 0.2 m clearance ring around it
    sem[1, 30:40, 100:110] = 1.0
    scene = semexp_scene_from_map("Walls", sem, ORIGIN)

    def top(r: int, c: int) -> float:
        ids = scene.col_id[h - 1 - r, w - 1 - c]
        sel = ids == STRUCTURE_ID
        return float(scene.col_hi[h - 1 - r, w - 1 - c][sel].max()) if sel.any() else 0.0

    assert top(2, 2) == pytest.approx(STRUCTURE_HEIGHT)  # outside the house
    assert top(4, 60) == pytest.approx(STRUCTURE_HEIGHT)  # boundary wall
    assert top(40, 70) == pytest.approx(STRUCTURE_HEIGHT)  # partition
    assert top(48, 32) == pytest.approx(FREE_FURNITURE_HEIGHT)  # blob centre
    assert top(27, 105) == 0.0 and not scene.navigable[h - 1 - 27, w - 1 - 105]  # ring
    walls, along, free = structure_layers(np.ones((5, 5), dtype=bool), np.zeros((5, 5), dtype=bool))
    assert not (walls.any() or along.any() or free.any())  # all floor: no structure


def test_counter_in_a_recess_along_a_wall() -> None:
    """Furniture in a notch of the floor's edge, with floor reaching the wall on both
    sides of it, is a counter, not a wall."""
    from cognav.scenes.semexp import WALL_FURNITURE_HEIGHT, semexp_scene_from_map

    h, w = 80, 120
    sem = np.zeros((16, h, w))
    sem[0, 10:70, 10:110] = 1.0
    sem[0, 10:24, 40:80] = 0.0  # a 2 m x 0.7 m counter against the wall at row 10
    scene = semexp_scene_from_map("Kitchen", sem, ORIGIN)
    r, c = h - 1 - 16, w - 1 - 60
    sel = scene.col_id[r, c] == STRUCTURE_ID
    assert scene.col_hi[r, c][sel].max() == pytest.approx(WALL_FURNITURE_HEIGHT)
    r, c = h - 1 - 4, w - 1 - 60  # behind it: the wall
    sel = scene.col_id[r, c] == STRUCTURE_ID
    assert scene.col_hi[r, c][sel].max() == pytest.approx(STRUCTURE_HEIGHT)


def _two_rooms(wall_cells: int, door_cells: int) -> np.ndarray:
    """A SemExp map of two rooms side by side (navigable floor, already shrunk by the agent
    radius), ``wall_cells`` of non-floor between them and a way through ``door_cells`` wide."""
    sem = np.zeros((16, 40, 60), dtype=np.float64)
    sem[0, 5:35, 5:25] = 1.0
    sem[0, 5:35, 25 + wall_cells : 55] = 1.0
    sem[0, 18 : 18 + door_cells, 25 : 25 + wall_cells] = 1.0
    return sem


def _band(scene: Scene) -> np.ndarray:
    """(H, W) bool: structure or objects in the agent map's obstacle band (0.10-1.0 m)."""
    return ((scene.col_lo < 1.0) & (scene.col_hi > 0.10) & (scene.col_id >= 0)).any(axis=2)


def test_faces_lie_an_agent_radius_beyond_the_floor() -> None:
    """The navmesh stops the agent's centre 0.18 m short of a wall: across a doorway whose
    floor is 4 cells (0.20 m) wide, structure starts at the 4th cell (0.20 m) on either
    side, so 10 cells (0.50 m) are free; with the 0.10 m band alone, 8 cells (0.40 m)."""
    sem = _two_rooms(wall_cells=12, door_cells=4)
    new = semexp_scene_from_map("Door", sem, ORIGIN)
    old = semexp_scene_from_map("Door", sem, ORIGIN, face_gap=0.0)
    h, w = new.frame.shape
    col = w - 1 - 31  # the wall's middle, across the doorway (SemExp rows 18-21 are floor)
    rows = slice(h - 1 - 35, h - 1 - 4)
    assert int((~_band(old)[rows, col]).sum()) == 4 + 2 * 2
    assert int((~_band(new)[rows, col]).sum()) == 4 + 2 * 3
    # the navigable floor does not change, nor do walls far from it
    assert np.array_equal(new.navigable, old.navigable)
    assert _band(new)[0, 0] and _band(old)[0, 0]


def test_a_thin_band_between_two_floors_keeps_its_middle() -> None:
    """A wall band too thin for two trimmed faces (6 cells: the old band leaves 2 cells of
    wall, the 0.18 m faces would leave none) keeps its ridge, so it never opens, and a
    wider band is trimmed to its 0.18 m faces."""
    closed = np.zeros((30, 40), dtype=bool)
    closed[:, :10] = True
    closed[:, 16:] = True  # a 6-cell band, columns 10-15
    layer = np.zeros_like(closed)
    layer[:, 12:14] = True  # what the 0.10 m band leaves
    (trimmed,) = trim_faces((layer,), closed, 0.18, 0.05)
    assert trimmed[:, 12:14].all()  # the two middle cells stay: the band stays shut
    closed2 = np.zeros((30, 40), dtype=bool)
    closed2[:, :10] = True
    closed2[:, 22:] = True  # a 12-cell band, columns 10-21
    layer2 = np.zeros_like(closed2)
    layer2[:, 12:20] = True
    (trimmed2,) = trim_faces((layer2,), closed2, 0.18, 0.05)
    # cells within 0.18 m of a floor (columns 10-12 and 19-21) are trimmed
    assert not trimmed2[:, 12].any() and not trimmed2[:, 19].any()
    assert trimmed2[:, 13:19].all()
    (same,) = trim_faces((layer2,), closed2, 0.0, 0.05)
    assert np.array_equal(same, layer2)
