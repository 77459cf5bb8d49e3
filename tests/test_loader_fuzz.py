"""Fuzzing the file loaders: any input either loads or raises the project's own error.

Each loader (SemExp ``*.pbz2``, Habitat/SemExp episode ``.json.gz``, ProcTHOR house JSON)
gets random bytes, truncated valid files and structurally mutated valid files (a value
anywhere replaced by one of another type, a huge or non-finite number, a deep nesting, or a
key removed). A crash of any other type (KeyError, TypeError, IndexError, RecursionError,
OverflowError, MemoryError, ...) fails the test. Examples stay small (maps of a few cells),
so each one runs in milliseconds.
"""

from __future__ import annotations

import bz2
import copy
import gzip
import json
import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cognav.core.errors import CognavError
from cognav.scenes.procthor import load_asset_database, load_procthor_house
from cognav.scenes.semexp import load_semexp
from cognav.sim.episodes import read_episodes

FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# ------------------------------------------------------------------ values and mutations

#: Numbers that break naive code: huge, tiny, non-finite, over float range, negative zero.
odd_numbers = st.sampled_from(
    [0, -1, 2**63, -(2**64), 10**400, 1e308, -1e308, 1e-320, -0.0, math.inf, -math.inf, math.nan]
)
json_leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    odd_numbers,
    st.text(max_size=8),
)
json_values = st.recursive(
    json_leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _deep(depth: int) -> Any:
    out: Any = 0
    for _ in range(depth):
        out = [out]
    return out


def _leaf_paths(tree: Any, prefix: tuple[Any, ...] = ()) -> Any:
    """Every path (keys and indices) from the root of ``tree`` to a non-container value."""
    children = tree.items() if isinstance(tree, dict) else enumerate(tree)
    for key, child in children:
        if isinstance(child, dict | list) and child and len(prefix) < 12:  # not into _deep
            yield from _leaf_paths(child, (*prefix, key))
        else:
            yield (*prefix, key)


@st.composite
def mutated(draw: st.DrawFn, tree: Any, values: st.SearchStrategy[Any]) -> Any:
    """A copy of ``tree`` with 1-3 mutations at random places: a value replaced (by
    ``values``, a deep nesting or an odd number), or a dict key / list item removed."""
    out = copy.deepcopy(tree)
    for _ in range(draw(st.integers(1, 3))):
        leaves = list(_leaf_paths(out))
        if leaves and draw(st.booleans()):  # a leaf anywhere: an odd number or another type
            *parents, last = leaves[draw(st.integers(0, len(leaves) - 1))]
            holder = out
            for key in parents:
                holder = holder[key]
            holder[last] = draw(st.one_of(odd_numbers, values))
            continue
        node = out
        while True:  # walk down to a random container
            children = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
            if not children:
                break
            key, child = children[draw(st.integers(0, len(children) - 1))]
            if isinstance(child, dict | list) and child and draw(st.integers(0, 3)) > 0:
                node = child
                continue
            action = draw(st.sampled_from(["replace", "replace", "deep", "odd", "remove"]))
            if action == "remove":
                del node[key]
            elif action == "deep":
                node[key] = _deep(draw(st.integers(50, 3000)))
            elif action == "odd":
                node[key] = draw(odd_numbers)
            else:
                node[key] = draw(values)
            break
    return out


def _loads_or_cognav_error(load: Any, path: Path) -> None:
    try:
        load(path)
    except CognavError as exc:
        message = str(exc)
        assert "\n" not in message, message
        assert str(path) in message or "COGNAV_" in message, message


# ------------------------------------------------------------------ SemExp pbz2


def _semexp_data() -> dict[str, Any]:
    sem = np.zeros((16, 12, 14), dtype=np.uint8)
    sem[0, 2:10, 2:12] = 1
    sem[1, 4:6, 4:7] = 1  # a chair
    sem[0][sem[1] > 0] = 0
    return {"S": {0: {"floor_height": 0.0, "origin": np.array([-50, 20]), "sem_map": sem}}}


#: Values a pickle may hold where SemExp puts numbers and arrays.
pickle_values = st.one_of(
    json_values,
    st.sampled_from(
        [
            np.zeros(3),
            np.zeros((16, 3, 0)),
            np.zeros((15, 4, 4)),
            np.zeros((16, 2, 2), dtype=object),
            np.zeros((16, 2, 2), dtype=complex),
            np.full((16, 3, 3), np.nan),
            np.array([np.inf, 1.0]),
            np.array(["a", "b"]),
            np.float64(np.nan),
            np.int64(-1),
            b"bytes",
            (1, 2),
        ]
    ),
)


@FUZZ
@given(st.binary(max_size=300))
def test_semexp_random_bytes(tmp_path: Path, data: bytes) -> None:
    for i, payload in enumerate((data, bz2.compress(data))):
        path = tmp_path / f"r{i}.pbz2"
        path.write_bytes(payload)
        _loads_or_cognav_error(load_semexp, path)


@FUZZ
@given(st.integers(0, pickle.HIGHEST_PROTOCOL), st.floats(0.0, 1.0))
def test_semexp_truncated(tmp_path: Path, protocol: int, cut: float) -> None:
    raw = pickle.dumps(_semexp_data(), protocol=protocol)
    path = tmp_path / "t.pbz2"
    path.write_bytes(bz2.compress(raw[: int(len(raw) * cut)]))
    _loads_or_cognav_error(load_semexp, path)
    path.write_bytes(bz2.compress(raw)[: int(len(bz2.compress(raw)) * cut)])
    _loads_or_cognav_error(load_semexp, path)


@FUZZ
@given(st.data(), st.integers(0, pickle.HIGHEST_PROTOCOL))
def test_semexp_mutated(tmp_path: Path, data: st.DataObject, protocol: int) -> None:
    tree = data.draw(mutated(_semexp_data(), pickle_values))
    path = tmp_path / "m.pbz2"
    try:
        raw = pickle.dumps(tree, protocol=protocol)
    except RecursionError:  # pickle itself cannot write a very deep nesting
        return
    path.write_bytes(bz2.compress(raw))
    _loads_or_cognav_error(load_semexp, path)


# ------------------------------------------------------------------ episode files


def _episode_data() -> dict[str, Any]:
    return {
        "episodes": [
            {
                "episode_id": "0",
                "scene_id": "gibson_semantic/S.glb",
                "start_position": [0.1, 0.0, -0.2],
                "start_rotation": [0.0, 0.3826834, 0.0, 0.9238795],
                "object_category": "chair",
                "info": {"geodesic_distance": 2.5},
                "goals": [],
            },
            {
                "episode_id": 1,
                "scene_id": "gibson_semantic/S.glb",
                "start_position": [0.3, 0.0, 0.2],
                "start_rotation": [0.9238795, 0.0, 0.3826834, 0.0],  # SemExp [w, x, y, z]
                "object_category": "couch",
                "object_id": 1,
                "floor_id": 0,
            },
        ],
        "goals_by_category": {
            "S.glb_chair": [{"object_id": 3, "position": [0.0, 0.0, 0.0], "view_points": []}]
        },
    }


def _write_json_gz(path: Path, tree: Any) -> bool:
    try:
        text = json.dumps(tree)
    except (RecursionError, ValueError):  # json cannot write it: nothing to read back
        return False
    path.write_bytes(gzip.compress(text.encode("utf-8")))
    return True


@FUZZ
@given(st.binary(max_size=300))
def test_episodes_random_bytes(tmp_path: Path, data: bytes) -> None:
    for i, payload in enumerate((data, gzip.compress(data))):
        path = tmp_path / f"r{i}.json.gz"
        path.write_bytes(payload)
        _loads_or_cognav_error(read_episodes, path)


@FUZZ
@given(st.floats(0.0, 1.0))
def test_episodes_truncated(tmp_path: Path, cut: float) -> None:
    text = json.dumps(_episode_data()).encode()
    path = tmp_path / "t.json.gz"
    path.write_bytes(gzip.compress(text[: int(len(text) * cut)]))
    _loads_or_cognav_error(read_episodes, path)
    packed = gzip.compress(text)
    path.write_bytes(packed[: int(len(packed) * cut)])
    _loads_or_cognav_error(read_episodes, path)


@FUZZ
@given(st.data())
def test_episodes_mutated(tmp_path: Path, data: st.DataObject) -> None:
    path = tmp_path / "m.json.gz"
    if _write_json_gz(path, data.draw(mutated(_episode_data(), json_values))):
        _loads_or_cognav_error(read_episodes, path)


def test_episodes_deep_nesting_and_huge_integers(tmp_path: Path) -> None:
    path = tmp_path / "deep.json.gz"
    path.write_bytes(gzip.compress(b'{"episodes": ' + b"[" * 200_000 + b"]" * 200_000 + b"}"))
    _loads_or_cognav_error(read_episodes, path)
    path.write_bytes(gzip.compress(b'{"episodes": [{"episode_id": ' + b"7" * 5000 + b"}]}"))
    with pytest.raises(CognavError, match="deep.json.gz: not JSON"):
        read_episodes(path)


# ------------------------------------------------------------------ ProcTHOR houses

_ASSETS = {
    "Bed": [{"assetId": "Bed_1", "objectType": "Bed", "boundingBox": {"x": 1, "y": 0.6, "z": 2}}],
    "Chair": [
        {"assetId": "Chair_1", "objectType": "Chair", "boundingBox": {"x": 0.5, "y": 0.9, "z": 0.5}}
    ],
}


def _p(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _house() -> dict[str, Any]:
    """One 3 m x 2 m bedroom with four walls, a door, a bed with a chair on it."""
    corners = [(0, 0), (3, 0), (3, 2), (0, 2)]
    walls = []
    for k, (a, b) in enumerate(zip(corners, corners[1:] + corners[:1], strict=True)):
        walls.append(
            {
                "id": f"wall|{k}",
                "roomId": "room|0",
                "polygon": [_p(a[0], 0, a[1]), _p(b[0], 0, b[1]), _p(b[0], 2.5, b[1])]
                + [_p(a[0], 2.5, a[1])],
            }
        )
    return {
        "rooms": [
            {
                "id": "room|0",
                "roomType": "Bedroom",
                "floorPolygon": [_p(x, 0, z) for x, z in corners],
            }
        ],
        "walls": walls,
        "doors": [
            {
                "wall0": "wall|0",
                "openness": 1,
                "holePolygon": [_p(1.0, 0, 0), _p(1.9, 2.0, 0)],
            }
        ],
        "windows": [],
        "objects": [
            {
                "id": "Bed|1",
                "assetId": "Bed_1",
                "position": _p(1.5, 0.3, 1.0),
                "rotation": _p(0, 90, 0),
                "children": [
                    {"id": "Chair|2", "assetId": "Chair_1", "position": _p(1.5, 1.05, 1.0)}
                ],
            }
        ],
    }


@pytest.fixture()
def assets(tmp_path: Path) -> Any:
    path = tmp_path / "asset-database.json"
    path.write_text(json.dumps(_ASSETS))
    return load_asset_database(path)


def test_procthor_fixture_house_loads(tmp_path: Path, assets: Any) -> None:
    path = tmp_path / "house_0.json"
    path.write_text(json.dumps(_house()))
    scene = load_procthor_house(path, assets)
    assert sorted(i.category for i in scene.instances) == ["bed", "chair"]
    assert scene.navigable.any()


@FUZZ
@given(st.binary(max_size=300))
def test_procthor_random_bytes(tmp_path: Path, assets: Any, data: bytes) -> None:
    path = tmp_path / "house_r.json"
    path.write_bytes(data)
    _loads_or_cognav_error(lambda p: load_procthor_house(p, assets), path)


@FUZZ
@given(st.floats(0.0, 1.0))
def test_procthor_truncated(tmp_path: Path, assets: Any, cut: float) -> None:
    text = json.dumps(_house())
    path = tmp_path / "house_t.json"
    path.write_text(text[: int(len(text) * cut)])
    _loads_or_cognav_error(lambda p: load_procthor_house(p, assets), path)


@FUZZ
@given(st.data())
def test_procthor_mutated(tmp_path: Path, assets: Any, data: st.DataObject) -> None:
    tree = data.draw(mutated(_house(), json_values))
    path = tmp_path / "house_m.json"
    try:
        path.write_text(json.dumps(tree))
    except (RecursionError, ValueError):
        return
    _loads_or_cognav_error(lambda p: load_procthor_house(p, assets), path)


@FUZZ
@given(st.data())
def test_procthor_asset_database_mutated(tmp_path: Path, data: st.DataObject) -> None:
    tree = data.draw(mutated(_ASSETS, json_values))
    path = tmp_path / "asset-database.json"
    try:
        path.write_text(json.dumps(tree))
    except (RecursionError, ValueError):
        return
    _loads_or_cognav_error(load_asset_database, path)
