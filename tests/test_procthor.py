"""ProcTHOR house importer: a tiny two-room house and asset database written by the tests.

House (ProcTHOR x/z, metres): room A (Bedroom) x 0..3, room B (LivingRoom) x 3..6, both z 0..4.
The shared wall x = 3 has a door at z 0.5..1.5 and a window at z 2.5..3.5 (y 0.9..1.8).
World = (-z, -x, y): room A is world y in [-3, 0], room B world y in [-6, -3], x in [-4, 0].
"""

from __future__ import annotations

import copy
import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cognav.core.errors import InputFileError
from cognav.scenes.categories import canonical_category
from cognav.scenes.procthor import (
    PROCTHOR_CATEGORIES,
    load_asset_database,
    load_procthor_dir,
    load_procthor_house,
    object_box,
    procthor_to_world,
)
from cognav.scenes.scene import STRUCTURE_ID, Scene, polygon_mask

HEIGHT = 2.5

ASSETS: dict[str, list[dict[str, Any]]] = {
    "Bed": [
        {"assetId": "Bed_1", "objectType": "Bed", "boundingBox": {"x": 1.0, "y": 0.6, "z": 2.0}}
    ],
    "DiningTable": [
        {
            "assetId": "Table_1",
            "objectType": "DiningTable",
            "boundingBox": {"x": 1.0, "y": 0.75, "z": 0.8},
        }
    ],
    "HousePlant": [
        {
            "assetId": "Plant_1",
            "objectType": "HousePlant",
            "boundingBox": {"x": 0.3, "y": 0.4, "z": 0.3},
        }
    ],
    "Sofa": [
        {"assetId": "Sofa_1", "objectType": "Sofa", "boundingBox": {"x": 2.0, "y": 0.8, "z": 0.9}}
    ],
    "GarbageCan": [
        {
            "assetId": "Can_1",
            "objectType": "GarbageCan",
            "boundingBox": {"x": 0.3, "y": 0.5, "z": 0.3},
        }
    ],
    "Pencil": [
        {
            "assetId": "Pencil_1",
            "objectType": "Pencil",
            "boundingBox": {"x": 0.01, "y": 0.01, "z": 0.18},
        }
    ],
}


def _pt(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _wall(
    wall_id: str, room: str, a: tuple[float, float], b: tuple[float, float]
) -> dict[str, Any]:
    """A wall as ProcTHOR writes it: floor corners first, then the top corners."""
    return {
        "id": wall_id,
        "roomId": room,
        "polygon": [
            _pt(a[0], 0, a[1]),
            _pt(b[0], 0, b[1]),
            _pt(a[0], HEIGHT, a[1]),
            _pt(b[0], HEIGHT, b[1]),
        ],
    }


def _exterior(wall_id: str, a: tuple[float, float], b: tuple[float, float]) -> dict[str, Any]:
    """An exterior wall: top corners first, reversed, as in real ProcTHOR files."""
    return {
        "id": wall_id,
        "roomId": "exterior",
        "polygon": [
            _pt(b[0], HEIGHT, b[1]),
            _pt(a[0], HEIGHT, a[1]),
            _pt(b[0], 0, b[1]),
            _pt(a[0], 0, a[1]),
        ],
    }


def _house() -> dict[str, Any]:
    a = [(0.0, 0.0), (0.0, 4.0), (3.0, 4.0), (3.0, 0.0)]
    b = [(3.0, 0.0), (3.0, 4.0), (6.0, 4.0), (6.0, 0.0)]
    walls = [
        _wall("wall|a|0|0|0|4", "room|a", (0, 0), (0, 4)),
        _wall("wall|a|0|4|3|4", "room|a", (0, 4), (3, 4)),
        _wall("wall|a|3|0|3|4", "room|a", (3, 0), (3, 4)),  # shared, from z = 0
        _wall("wall|a|0|0|3|0", "room|a", (3, 0), (0, 0)),
        _wall("wall|b|3|0|3|4", "room|b", (3, 4), (3, 0)),  # shared, reversed
        _wall("wall|b|3|4|6|4", "room|b", (3, 4), (6, 4)),
        _wall("wall|b|6|0|6|4", "room|b", (6, 4), (6, 0)),
        _wall("wall|b|3|0|6|0", "room|b", (6, 0), (3, 0)),
        _exterior("wall|exterior|0|0|0|4", (0, 0), (0, 4)),
        _exterior("wall|exterior|6|0|6|4", (6, 4), (6, 0)),
    ]
    return {
        "rooms": [
            {"id": "room|a", "roomType": "Bedroom", "floorPolygon": [_pt(x, 0, z) for x, z in a]},
            {
                "id": "room|b",
                "roomType": "LivingRoom",
                "floorPolygon": [_pt(x, 0, z) for x, z in b],
            },
        ],
        "walls": walls,
        "doors": [
            {
                "id": "door|a|b",
                "assetId": "Doorway_1",
                "openness": 1,
                "room0": "room|a",
                "room1": "room|b",
                "wall0": "wall|a|3|0|3|4",
                "wall1": "wall|b|3|0|3|4",
                "holePolygon": [_pt(0.5, 0, 0), _pt(1.5, 2.1, 0)],
            },
            {  # closed exterior door: stays wall
                "id": "door|1|a",
                "assetId": "Doorway_1",
                "openness": 0,
                "room0": "room|a",
                "room1": "room|a",
                "wall0": "wall|a|0|0|0|4",
                "wall1": "wall|exterior|0|0|0|4",
                "holePolygon": [_pt(1.0, 0, 0), _pt(2.0, 2.1, 0)],
            },
        ],
        "windows": [
            {
                "id": "window|a|0",
                "assetId": "Window_1",
                "room0": "room|a",
                "room1": "room|b",
                "wall0": "wall|a|3|0|3|4",
                "wall1": "wall|b|3|0|3|4",
                "holePolygon": [_pt(2.5, 0.9, 0), _pt(3.5, 1.8, 0)],
            }
        ],
        "objects": [
            {
                "id": "Bed|a|0",
                "assetId": "Bed_1",
                "position": _pt(1.0, 0.3, 2.5),
                "rotation": _pt(0, 0, 0),
            },
            {
                "id": "DiningTable|b|0",
                "assetId": "Table_1",
                "position": _pt(4.5, 0.375, 2.8),
                "rotation": _pt(0, 0, 0),
                "children": [
                    {
                        "id": "HousePlant|b|1",
                        "assetId": "Plant_1",
                        "position": _pt(4.5, 0.95, 2.8),
                        "rotation": _pt(0, 0, 0),
                    }
                ],
            },
            {
                "id": "Sofa|b|2",
                "assetId": "Sofa_1",
                "position": _pt(5.3, 0.4, 1.3),
                "rotation": _pt(0, 90, 0),
            },
            {
                "id": "GarbageCan|b|3",
                "assetId": "Can_1",
                "position": _pt(5.6, 0.25, 3.6),
                "rotation": _pt(0, 0, 0),
            },
            {
                "id": "Pencil|a|1",
                "assetId": "Pencil_1",
                "position": _pt(2.0, 0.005, 0.5),
                "rotation": _pt(0, 0, 0),
            },
            {
                "id": "Ghost|a|2",
                "assetId": "NoSuchAsset",
                "position": _pt(2.0, 0.2, 3.0),
                "rotation": _pt(0, 0, 0),
            },
        ],
    }


def _write_dir(root: Path, house: dict[str, Any] | None = None, name: str = "house_0.json") -> Path:
    root.mkdir(parents=True, exist_ok=True)
    (root / "asset-database.json").write_text(json.dumps(ASSETS))
    (root / name).write_text(json.dumps(house if house is not None else _house()))
    return root


def _load(tmp_path: Path, house: dict[str, Any] | None = None) -> Scene:
    d = _write_dir(tmp_path / "pt", house)
    return load_procthor_house(d / "house_0.json", load_asset_database(d / "asset-database.json"))


def _cell(scene: Scene, px: float, pz: float) -> tuple[int, int]:
    x, y, _ = procthor_to_world((px, 0.0, pz))
    return scene.frame.to_cell(x, y)


def _intervals(scene: Scene, cell: tuple[int, int], owner: int) -> list[tuple[float, float]]:
    sel = scene.col_id[cell] == owner
    pairs = zip(scene.col_lo[cell][sel], scene.col_hi[cell][sel], strict=True)
    return sorted((round(float(lo), 3), round(float(hi), 3)) for lo, hi in pairs)


def test_asset_database(tmp_path: Path) -> None:
    d = _write_dir(tmp_path / "pt")
    db = load_asset_database(d / "asset-database.json")
    assert db["Bed_1"] == ("Bed", (1.0, 0.6, 2.0))
    assert len(db) == 6


def test_category_table_is_canonical() -> None:
    for obj_type, cat in PROCTHOR_CATEGORIES.items():
        assert canonical_category(cat) == cat, obj_type


def test_rooms_instances_and_stacking(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING):
        scene = _load(tmp_path)
    assert "NoSuchAsset" in caplog.text  # unknown asset: warned and dropped
    assert scene.name == "house_0" and scene.source == "procthor"
    assert [r.type for r in scene.rooms] == ["bedroom", "living_room"]
    assert scene.ceiling_height == pytest.approx(HEIGHT)
    assert sorted(i.category for i in scene.instances) == ["bed", "dining_table", "plant", "sofa"]
    bed = scene.instances_of("bed")[0]
    assert bed.center == pytest.approx((-2.5, -1.0, 0.3))
    assert bed.room == 0 and bed.source_name == "Bed|a|0"
    table = scene.instances_of("dining_table")[0]
    plant = scene.instances_of("plant")[0]
    assert plant.on == table.id and table.on is None and plant.room == 1
    assert plant.bottom >= table.top - 1e-6
    cell = scene.frame.to_cell(plant.center[0], plant.center[1])
    assert _intervals(scene, cell, table.id) == [(0.0, 0.75)]
    assert _intervals(scene, cell, plant.id) == [(0.75, 1.15)]
    # unmapped garbage can -> structure obstacle; tiny pencil dropped
    can = _cell(scene, 5.6, 3.6)
    assert _intervals(scene, can, STRUCTURE_ID) == [(0.0, 0.5)]
    pencil = _cell(scene, 2.0, 0.5)
    assert (scene.col_id[pencil] == -1).all()


def test_rotation_about_y(tmp_path: Path) -> None:
    scene = _load(tmp_path)
    sofa = scene.instances_of("sofa")[0]
    assert sofa.yaw == pytest.approx(math.pi / 2)
    rows, cols = np.nonzero(scene.footprint(sofa.id))
    res = scene.frame.resolution
    # local x (2.0 m) turned by 90 deg about +y lies along ProcTHOR z = world x
    assert (cols.max() - cols.min() + 1) * res == pytest.approx(2.0, abs=0.06)
    assert (rows.max() - rows.min() + 1) * res == pytest.approx(0.9, abs=0.06)
    # a tilt about x folds the box: a bat lying down is as high as it was deep
    _, size, _ = object_box((0.0, 0.05, 0.0), (270.0, 0.0, 0.0), (0.08, 0.96, 0.09))
    assert size[2] == pytest.approx(0.09) and size[0] == pytest.approx(0.96)


def test_door_connects_rooms_and_walls_close_elsewhere(tmp_path: Path) -> None:
    scene = _load(tmp_path)
    nav = scene.navigable
    for room in scene.rooms:  # the largest component reaches both rooms
        inside = polygon_mask(scene.frame, room.polygon)
        assert (nav & inside).sum() > 0.3 * inside.sum()
    door = _cell(scene, 3.0, 1.0)
    assert nav[door]
    assert _intervals(scene, door, STRUCTURE_ID) == [(2.1, HEIGHT)]  # lintel only
    # the hole is measured from wall0's first corner (z = 0), not the reversed copy's
    assert not nav[_cell(scene, 3.0, 3.0)]
    solid = _cell(scene, 3.0, 2.2)
    assert not nav[solid] and _intervals(scene, solid, STRUCTURE_ID) == [(0.0, HEIGHT)]
    # closed exterior door: the wall stays whole
    assert _intervals(scene, _cell(scene, 0.0, 1.5), STRUCTURE_ID) == [(0.0, HEIGHT)]


def test_window_cuts_only_its_band(tmp_path: Path) -> None:
    scene = _load(tmp_path)
    win = _cell(scene, 3.0, 3.0)
    assert _intervals(scene, win, STRUCTURE_ID) == [(0.0, 0.9), (1.8, HEIGHT)]
    assert not scene.navigable[win]
    # without the door the window does not connect the rooms
    house = _house()
    house["doors"] = []
    closed = _load(tmp_path / "nodoor", house)
    reached = [
        int((closed.navigable & polygon_mask(closed.frame, r.polygon)).sum()) > 0
        for r in closed.rooms
    ]
    assert sorted(reached) == [False, True]


def test_wall_mounted_object_moved_out_of_wall(tmp_path: Path) -> None:
    house = _house()
    house["objects"].append(
        {
            "id": "Painting|a|3",
            "assetId": "Pic_1",
            "position": _pt(1.5, 1.5, 3.98),
            "rotation": _pt(0, 180, 0),
        }
    )
    d = tmp_path / "pic"
    _write_dir(d, house)
    db = copy.deepcopy(ASSETS)
    db["Painting"] = [
        {
            "assetId": "Pic_1",
            "objectType": "Painting",
            "boundingBox": {"x": 0.8, "y": 0.6, "z": 0.03},
        }
    ]
    (d / "asset-database.json").write_text(json.dumps(db))
    scene = load_procthor_house(d / "house_0.json", load_asset_database(d / "asset-database.json"))
    pic = scene.instances_of("picture")[0]
    wall = ((scene.col_id == STRUCTURE_ID) & (scene.col_hi > 2.0)).any(axis=2)
    fp = scene.footprint(pic.id)
    assert fp.any() and not (fp & wall).all()
    assert pic.center[0] >= -4.0 + 0.05  # moved into room A (world x > -4), off the band
    assert pic.room == 0


def test_load_dir_sorted(tmp_path: Path) -> None:
    d = _write_dir(tmp_path / "pt", name="house_10.json")
    (d / "house_2.json").write_text(json.dumps(_house()))
    scenes = load_procthor_dir(d)
    assert [s.name for s in scenes] == ["house_2", "house_10"]


def test_errors(tmp_path: Path) -> None:
    d = _write_dir(tmp_path / "pt")
    db = load_asset_database(d / "asset-database.json")
    with pytest.raises(InputFileError, match="house_9.json: file not found"):
        load_procthor_house(d / "house_9.json", db)
    (d / "house_1.json").write_text('{"rooms": [')
    with pytest.raises(InputFileError, match="house_1.json: not valid JSON"):
        load_procthor_house(d / "house_1.json", db)
    with pytest.raises(InputFileError, match="house_1.json: not valid JSON"):
        load_procthor_dir(d)
    norooms = _house()
    del norooms["rooms"]
    (d / "house_1.json").write_text(json.dumps(norooms))
    with pytest.raises(InputFileError, match="house_1.json: missing field 'rooms'"):
        load_procthor_house(d / "house_1.json", db)
    badroom = _house()
    badroom["rooms"][0]["floorPolygon"] = [_pt(0, 0, 0)]
    (d / "house_1.json").write_text(json.dumps(badroom))
    with pytest.raises(InputFileError, match=r"rooms\[0\].floorPolygon"):
        load_procthor_house(d / "house_1.json", db)
    (d / "asset-database.json").unlink()
    with pytest.raises(InputFileError, match="asset-database.json: file not found"):
        load_procthor_dir(d)
    (d / "asset-database.json").write_text("[not json")
    with pytest.raises(InputFileError, match="asset-database.json: not valid JSON"):
        load_asset_database(d / "asset-database.json")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "asset-database.json").write_text("{}")
    with pytest.raises(InputFileError, match="no house_"):
        load_procthor_dir(empty)


def test_one_far_vertex_is_refused_before_allocating(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = _write_dir(tmp_path / "pt")
    db = load_asset_database(d / "asset-database.json")
    far = _house()
    far["rooms"][0]["floorPolygon"][1]["z"] = 1e6  # a 1000 km room: ~24 GB of grid before
    (d / "house_0.json").write_text(json.dumps(far))
    with pytest.raises(InputFileError, match=r"house_0.json: field 'rooms': .*100 m x 100 m"):
        load_procthor_house(d / "house_0.json", db)
    beyond = _house()
    beyond["rooms"][0]["floorPolygon"][1]["z"] = 1e300
    (d / "house_0.json").write_text(json.dumps(beyond))
    with pytest.raises(InputFileError, match=r"rooms\[0\].floorPolygon\[1\].z' must be a finite"):
        load_procthor_house(d / "house_0.json", db)
    # the bound is configurable: the 6 m x 4 m house (plus margins) needs more than 5 m
    (d / "house_0.json").write_text(json.dumps(_house()))
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "5")
    with pytest.raises(InputFileError, match="house_0.json: .*COGNAV_MAX_EXTENT_M"):
        load_procthor_house(d / "house_0.json", db)
    monkeypatch.setenv("COGNAV_MAX_EXTENT_M", "8")
    assert load_procthor_house(d / "house_0.json", db).frame.shape == (140, 100)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('{"rooms": [], "x": ' + "9" * 5000 + "}", "not valid JSON .*digits"),
        ("[" * 100_000 + "]" * 100_000, r"not valid JSON \(nested too deeply\)"),
        ('{"rooms": NaN}', "field 'rooms' must be a list"),
    ],
)
def test_json_limits_are_input_errors(tmp_path: Path, text: str, needle: str) -> None:
    d = _write_dir(tmp_path / "pt")
    db = load_asset_database(d / "asset-database.json")
    (d / "house_0.json").write_text(text)
    with pytest.raises(InputFileError, match=f"house_0.json: {needle}"):
        load_procthor_house(d / "house_0.json", db)


def test_huge_numbers_and_deep_children_name_the_field(tmp_path: Path) -> None:
    d = _write_dir(tmp_path / "pt")
    db = load_asset_database(d / "asset-database.json")
    cases: list[tuple[Any, str]] = []
    big = _house()
    big["rooms"][0]["floorPolygon"][0]["x"] = 10**400  # valid JSON, too large for a float
    cases.append((big, r"rooms\[0\].floorPolygon\[0\].x' must be a finite number"))
    rot = _house()
    rot["objects"][0]["rotation"] = {"x": 0, "y": float("inf"), "z": 0}
    cases.append((rot, r"objects\[0\].rotation.y' must be a finite number"))
    deep = _house()
    obj: dict[str, Any] = deep["objects"][0]
    for _ in range(40):
        child = {"assetId": "Plant_1", "position": _pt(1.0, 0.2, 1.0), "children": []}
        obj["children"] = [child]
        obj = child
    cases.append((deep, r"objects\[0\](.children\[0\])+.*nested more than 32 levels"))
    for house, needle in cases:
        (d / "house_0.json").write_text(json.dumps(house))
        with pytest.raises(InputFileError, match=f"house_0.json: .*{needle}"):
            load_procthor_house(d / "house_0.json", db)
