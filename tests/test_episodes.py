"""Episode sampling, validation and Habitat/SemExp episode files."""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import replace as dataclass_replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.errors import CognavError, InputFileError, UnknownCategoryError
from cognav.core.frames import GridFrame, habitat_to_world, world_to_habitat
from cognav.core.types import Pose, wrap_angle
from cognav.scenes.scene import (
    STRUCTURE_ID,
    ObjectInstance,
    Room,
    Scene,
    add_interval,
    blocking_mask,
    box_mask,
    empty_columns,
    largest_component,
    navigable_from_floor,
)
from cognav.sim.episodes import (
    MAX_VIEW_POINTS,
    Episode,
    read_episodes,
    sample_episodes,
    scene_name_from_id,
    validate_start,
    write_episodes,
)
from cognav.sim.geodesic import GoalDistance, instance_view_points

RES = 0.05


def make_room(name: str = "room", floor_height: float = 0.3) -> Scene:
    """A 6 m x 4 m walled room with a chair and a bed."""
    frame = GridFrame(0.0, 0.0, RES, (80, 120))
    lo, hi, ids = empty_columns(frame.shape)
    border = np.ones(frame.shape, dtype=bool)
    border[2:-2, 2:-2] = False
    add_interval(lo, hi, ids, border, 0.0, 2.6, STRUCTURE_ID)
    instances = [
        ObjectInstance(1, "chair", (1.0, 1.0, 0.45), (0.5, 0.5, 0.9), room=0),
        ObjectInstance(2, "bed", (4.6, 2.6, 0.3), (2.0, 1.5, 0.6), yaw=0.0, room=0),
    ]
    for inst in instances:
        mask = box_mask(frame, inst.center[:2], inst.size[:2], inst.yaw)
        add_interval(lo, hi, ids, mask, inst.bottom, inst.top, inst.id)
    nav = largest_component(navigable_from_floor(~border, blocking_mask(lo, hi, ids), RES))
    rooms = [Room(0, "bedroom", np.array([[0, 0], [6, 0], [6, 4], [0, 4]], dtype=np.float64))]
    return Scene(name, "test", frame, nav, lo, hi, ids, instances, rooms, floor_height=floor_height)


@pytest.fixture(scope="module")
def room() -> Scene:
    return make_room()


def write_json_gz(path: Path, data: Any) -> Path:
    path.write_bytes(gzip.compress(json.dumps(data).encode("utf-8")))
    return path


# ------------------------------------------------------------------------ sampling


def test_sampling_is_deterministic(room: Scene) -> None:
    a = sample_episodes(room, 12, seed=7)
    b = sample_episodes(room, 12, seed=7)
    c = sample_episodes(room, 12, seed=8)
    assert a == b
    assert [e.start for e in a] != [e.start for e in c]


def test_sampling_stratifies_round_robin(room: Scene) -> None:
    eps = sample_episodes(room, 10, seed=0)
    # GOAL_CATEGORIES order (chair before bed; only those two are present), rotated to a
    # seeded first category.
    cats = [e.object_category for e in eps]
    assert cats in (["chair", "bed"] * 5, ["bed", "chair"] * 5)
    firsts = {sample_episodes(room, 1, seed=s)[0].object_category for s in range(8)}
    assert firsts == {"chair", "bed"}  # the first category varies with the seed
    assert [e.episode_id for e in eps[:3]] == ["room-0000", "room-0001", "room-0002"]
    assert all(e.scene_id == "room" for e in eps)
    assert len({(e.start.x, e.start.y) for e in eps if e.object_category == "chair"}) == 5
    assert {e.goal_ids for e in eps} == {(1,), (2,)}


def test_sampled_starts_are_navigable_far_enough_and_on_a_heading_grid(room: Scene) -> None:
    eps = sample_episodes(room, 30, seed=3, min_geodesic=1.5)
    goals = {c: GoalDistance.build(room, c) for c in ("chair", "bed")}
    for ep in eps:
        validate_start(room, ep)
        assert ep.geodesic_distance is not None and ep.geodesic_distance >= 1.5
        assert ep.info == {"geodesic_distance": ep.geodesic_distance}
        assert goals[ep.object_category].distance(ep.start.x, ep.start.y) == pytest.approx(
            ep.geodesic_distance
        )
        steps = ep.start.yaw / math.radians(30.0)
        assert steps == pytest.approx(round(steps), abs=1e-9)
        assert -math.pi <= ep.start.yaw < math.pi
        assert ep.start_height == room.floor_height
    assert len({round(e.start.yaw, 6) for e in eps}) > 3


def test_sampling_category_filter_and_errors(room: Scene) -> None:
    eps = sample_episodes(room, 4, seed=1, categories=["chair"])
    assert {e.object_category for e in eps} == {"chair"}
    assert sample_episodes(room, 0, seed=1) == []
    with pytest.raises(CognavError, match="room"):
        sample_episodes(room, 3, seed=1, categories=["couch"])  # no sofa here
    with pytest.raises(UnknownCategoryError):
        sample_episodes(room, 3, seed=1, categories=["unicorn"])
    with pytest.raises(CognavError):
        sample_episodes(room, 3, seed=1, min_geodesic=50.0)
    with pytest.raises(ValueError):
        sample_episodes(room, -1, seed=1)


def test_validate_start(room: Scene) -> None:
    ep = sample_episodes(room, 1, seed=0)[0]
    off = Episode("x-1", "room", Pose(0.02, 0.02, 0.0), "chair")
    with pytest.raises(CognavError) as err:
        validate_start(room, off)
    assert str(err.value) == (
        "episode x-1: start (0.02, 0.02) is off the navigable area of scene room"
    )
    validate_start(room, ep)
    # Just off the rim passes with a tolerance.
    rows, cols = np.nonzero(room.navigable)
    x, y = room.frame.to_world(int(rows.min()) - 1, int(cols[rows == rows.min()][0]))
    near = Episode("x-2", "room", Pose(x, y, 0.0), "chair")
    with pytest.raises(CognavError):
        validate_start(room, near)
    validate_start(room, near, tolerance=0.06)
    outside = Episode("x-3", "room", Pose(-3.0, 1.0, 0.0), "chair")
    with pytest.raises(CognavError):
        validate_start(room, outside, tolerance=0.5)


# ------------------------------------------------------------------------ files


def assert_same(a: list[Episode], b: list[Episode]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.episode_id == y.episode_id and x.scene_id == y.scene_id
        assert x.object_category == y.object_category
        assert x.start.x == pytest.approx(y.start.x, abs=1e-6)
        assert x.start.y == pytest.approx(y.start.y, abs=1e-6)
        assert wrap_angle(x.start.yaw - y.start.yaw) == pytest.approx(0.0, abs=1e-12)
        assert x.geodesic_distance == y.geodesic_distance
        assert x.info == y.info and x.goal_ids == y.goal_ids
        assert x.start_height == pytest.approx(y.start_height, abs=1e-12)


def test_write_read_round_trip_with_scenes(room: Scene, tmp_path: Path) -> None:
    eps = sample_episodes(room, 8, seed=5)
    path = tmp_path / "sub" / "episodes.json.gz"
    write_episodes(path, eps, {"room": room})
    back = read_episodes(path)
    assert_same(eps, back)
    data = json.loads(gzip.decompress(path.read_bytes()))
    first = data["episodes"][0]
    assert set(first) >= {
        "episode_id",
        "scene_id",
        "start_position",
        "start_rotation",
        "object_category",
        "info",
        "goals",
    }
    assert first["start_position"][1] == pytest.approx(0.3)  # Habitat y = floor height
    assert first["start_rotation"][0] == 0.0 and first["start_rotation"][2] == 0.0
    assert first["goals"] == []
    assert set(data["goals_by_category"]) == {"room_chair", "room_bed"}
    (chair_goal,) = data["goals_by_category"]["room_chair"]
    assert chair_goal["object_id"] == 1 and chair_goal["object_category"] == "chair"
    assert chair_goal["room_name"] == "bedroom"
    assert habitat_to_world(chair_goal["position"]) == pytest.approx((1.0, 1.0, 0.75))
    vps = chair_goal["view_points"]
    assert 0 < len(vps) <= MAX_VIEW_POINTS
    mask = instance_view_points(room, 1)
    for vp in vps:
        x, y, z = habitat_to_world(vp["agent_state"]["position"])
        assert z == pytest.approx(0.3)
        assert mask[room.frame.to_cell(x, y)]
    # Same episodes, same bytes (no time stamp in the gzip header).
    other = tmp_path / "again.json.gz"
    write_episodes(other, eps, {"room": room})
    assert other.read_bytes() == path.read_bytes()


def test_write_read_round_trip_without_scenes(room: Scene, tmp_path: Path) -> None:
    eps = sample_episodes(room, 4, seed=2)
    path = tmp_path / "plain.json"
    write_episodes(path, eps)
    assert "goals_by_category" not in json.loads(path.read_text())
    assert_same(eps, read_episodes(path))


def test_write_needs_every_scene(room: Scene, tmp_path: Path) -> None:
    eps = sample_episodes(room, 2, seed=2)
    with pytest.raises(CognavError, match="room"):
        write_episodes(tmp_path / "e.json.gz", eps, {"other": room})
    bad = Episode("room-9", "room", Pose(1.0, 1.0, 0.0), "chair", geodesic_distance=math.inf)
    with pytest.raises(CognavError, match="e.json.gz"):
        write_episodes(tmp_path / "e.json.gz", [bad])


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
    st.floats(-math.pi, math.pi, exclude_max=True),
    st.floats(-5.0, 5.0),
)
def test_pose_round_trip_through_a_file(x: float, y: float, yaw: float, height: float) -> None:
    import tempfile

    ep = Episode("s-1", "s", Pose(x, y, yaw), "plant", 2.5, {"geodesic_distance": 2.5}, (), height)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "e.json.gz"
        write_episodes(path, [ep])
        (back,) = read_episodes(path)
    assert_same([ep], [back])
    assert world_to_habitat(habitat_to_world((x, height, y))) == pytest.approx((x, height, y))


def semexp_episode(i: int, category: str, yaw: float) -> dict[str, Any]:
    """An episode as in SemExp's objectnav_gibson files: [w, x, y, z] rotations."""
    return {
        "episode_id": i,
        "scene_id": "gibson_semantic/Allensville.glb",
        "start_position": [1.5, 0.1, -2.0],
        "start_rotation": [math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0],
        "object_category": category,
        "object_id": 1,
        "floor_id": 0,
        "info": {"geodesic_distance": 4.25},
    }


def test_read_semexp_gibson_file(tmp_path: Path) -> None:
    data = {
        "episodes": [
            semexp_episode(0, "couch", math.pi / 2),
            semexp_episode(1, "potted plant", -math.pi / 3),
            semexp_episode(2, "tv", 0.0),
        ]
    }
    path = write_json_gz(tmp_path / "Allensville_episodes.json.gz", data)
    eps = read_episodes(path)
    assert [e.object_category for e in eps] == ["sofa", "plant", "tv_monitor"]
    assert [e.episode_id for e in eps] == ["Allensville-0", "Allensville-1", "Allensville-2"]
    e0 = eps[0]
    assert e0.scene_id == "Allensville"
    assert (e0.start.x, e0.start.y) == pytest.approx((2.0, -1.5))
    assert e0.start_height == pytest.approx(0.1)
    assert e0.start.yaw == pytest.approx(math.pi / 2)
    assert eps[1].start.yaw == pytest.approx(-math.pi / 3)
    assert e0.geodesic_distance == 4.25
    assert e0.info["floor_id"] == 0 and e0.info["source_episode_id"] == 0
    assert e0.goal_ids == ()


def test_read_habitat_file_with_goals_by_category(tmp_path: Path) -> None:
    scene_id = "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
    yaw = 2.0
    data = {
        "episodes": [
            {
                "episode_id": "0",
                "scene_id": scene_id,
                "start_position": [-0.5, 0.0, -3.0],
                "start_rotation": [0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)],
                "info": {"geodesic_distance": 6.1, "closest_goal_object_id": 12},
                "goals": [],
                "start_room": None,
                "shortest_paths": None,
                "object_category": "chair",
            },
            {
                "episode_id": "1",
                "scene_id": scene_id,
                "start_position": [0.0, 0.0, 0.0],
                "start_rotation": [0.0, 0.0, 0.0, 1.0],
                "object_category": "tv_monitor",
                "goals": [{"object_id": "40", "position": [0, 1, 0]}],
            },
        ],
        "goals_by_category": {
            "TEEsavR23oF.basis.glb_chair": [{"object_id": 12}, {"object_id": 15}],
        },
    }
    eps = read_episodes(write_json_gz(tmp_path / "TEEsavR23oF.json.gz", data))
    assert eps[0].scene_id == "TEEsavR23oF" and eps[0].episode_id == "TEEsavR23oF-0"
    assert (eps[0].start.x, eps[0].start.y) == pytest.approx((3.0, 0.5))
    assert eps[0].start.yaw == pytest.approx(yaw)
    assert eps[0].goal_ids == (12, 15)
    assert eps[0].info["closest_goal_object_id"] == 12
    assert eps[1].goal_ids == (40,) and eps[1].geodesic_distance is None
    assert eps[1].start.yaw == 0.0


def test_read_folder_and_glob(room: Scene, tmp_path: Path) -> None:
    write_episodes(tmp_path / "a.json.gz", sample_episodes(room, 2, seed=1))
    write_episodes(tmp_path / "b.json.gz", sample_episodes(room, 3, seed=2))
    assert len(read_episodes(tmp_path)) == 5
    assert len(read_episodes(str(tmp_path / "*.json.gz"))) == 5
    assert len(read_episodes(str(tmp_path / "b*.json.gz"))) == 3
    with pytest.raises(CognavError, match="no episode files match"):
        read_episodes(str(tmp_path / "nothing-*.json.gz"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(CognavError):
        read_episodes(empty)


def test_scene_name_from_id() -> None:
    assert scene_name_from_id("gibson_semantic/Allensville.glb") == "Allensville"
    assert scene_name_from_id("data/scene_datasets/hm3d/val/00800-X/X.basis.glb") == "X"
    assert scene_name_from_id("room") == "room"
    assert scene_name_from_id("C:\\scenes\\house_3.glb") == "house_3"


def good_episode() -> dict[str, Any]:
    return {
        "episode_id": "0",
        "scene_id": "s.glb",
        "start_position": [0.0, 0.0, 0.0],
        "start_rotation": [0.0, 0.0, 0.0, 1.0],
        "object_category": "bed",
    }


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"start_position": None}, ["episode 1", "start_position"]),
        ({"start_position": [0.0, 1.0]}, ["episode 1", "start_position"]),
        ({"start_position": [0.0, "a", 1.0]}, ["episode 1", "start_position"]),
        ({"start_rotation": [0.3, 0.3, 0.3, 0.3]}, ["episode 1", "start_rotation"]),
        ({"start_rotation": [0.0, 0.0, 0.0, 0.0]}, ["episode 1", "start_rotation"]),
        ({"object_category": "unicorn"}, ["episode 1", "object_category", "unicorn"]),
        ({"object_category": 3}, ["episode 1", "object_category"]),
        ({"scene_id": ""}, ["episode 1", "scene_id"]),
        ({"episode_id": None}, ["episode 1", "episode_id"]),
        ({"info": [1]}, ["episode 1", "info"]),
        ({"info": {"geodesic_distance": -2}}, ["episode 1", "geodesic_distance"]),
        ({"goals": [{"object_id": "x"}]}, ["episode 1", "goals[0].object_id"]),
    ],
)
def test_bad_episode_fields(tmp_path: Path, change: dict[str, Any], words: list[str]) -> None:
    bad = good_episode()
    for key, value in change.items():
        if value is None:
            del bad[key]
        else:
            bad[key] = value
    path = write_json_gz(tmp_path / "bad.json.gz", {"episodes": [good_episode(), bad]})
    with pytest.raises(InputFileError) as err:
        read_episodes(path)
    message = str(err.value)
    assert message.startswith(str(path)) and "\n" not in message
    for word in words:
        assert word in message


def test_corrupt_files(tmp_path: Path) -> None:
    cases: dict[str, bytes] = {
        "plain.json.gz": b'{"episodes": []}',  # not gzip despite the name
        "truncated.json.gz": gzip.compress(b'{"episodes": []}')[:-6],
        "garbage.json.gz": gzip.compress(b"not json at all"),
        "binary.json.gz": gzip.compress(b"\xff\xfe\x00"),
        "noepisodes.json.gz": gzip.compress(b'{"goals_by_category": {}}'),
        "notalist.json.gz": gzip.compress(b'{"episodes": {}}'),
        "array.json": b"[1, 2]",
        "badgoals.json": b'{"episodes": [], "goals_by_category": [1]}',
        "badepisode.json": b'{"episodes": [3]}',
    }
    for name, payload in cases.items():
        path = tmp_path / name
        path.write_bytes(payload)
        with pytest.raises(InputFileError) as err:
            read_episodes(path)
        assert str(err.value).startswith(str(path)), name
        assert "\n" not in str(err.value)
    with pytest.raises(InputFileError, match="no such file"):
        read_episodes(tmp_path / "missing.json.gz")
    (tmp_path / "ok.json").write_text('{"episodes": []}')
    assert read_episodes(tmp_path / "ok.json") == []


# ------------------------------------------------------------------------ hostile files


def test_duplicate_episode_ids_are_refused(tmp_path: Path) -> None:
    one, two = good_episode(), good_episode()
    path = write_json_gz(tmp_path / "dup.json.gz", {"episodes": [one, good_episode(), two]})
    with pytest.raises(InputFileError) as err:
        read_episodes(path)
    assert str(err.value) == (
        f"{path}: episodes 0 and 1 have the same episode_id s-0 "
        "(ids must be unique: results are resumed by id)"
    )
    # the same id once with and once without the scene prefix is the same episode
    prefixed = dict(good_episode(), episode_id="s-0")
    write_json_gz(path, {"episodes": [good_episode(), prefixed]})
    with pytest.raises(InputFileError, match="episodes 0 and 1 have the same episode_id s-0"):
        read_episodes(path)
    # SemExp's Gibson files: [w, x, y, z] rotations, integer ids, floor_id
    semexp = {
        "episode_id": 7,
        "scene_id": "gibson_semantic/Allensville.glb",
        "start_position": [0.0, 0.0, 0.0],
        "start_rotation": [1.0, 0.0, 0.0, 0.0],
        "object_category": "couch",
        "object_id": 1,
        "floor_id": 0,
    }
    write_json_gz(path, {"episodes": [semexp, dict(semexp, start_position=[1.0, 0.0, 0.0])]})
    with pytest.raises(InputFileError, match="the same episode_id Allensville-7"):
        read_episodes(path)


def test_off_navigable_start_names_the_file(room: Scene, tmp_path: Path) -> None:
    eps = sample_episodes(room, 2, seed=3)
    path = tmp_path / "eps.json.gz"
    write_episodes(path, eps, {"room": room})
    data = json.loads(gzip.decompress(path.read_bytes()))
    data["episodes"][1]["start_position"] = list(world_to_habitat((0.0123456789, 0.02, 0.3)))
    write_json_gz(path, data)
    good, off = read_episodes(path)
    assert good.source == str(path) and off == Episode(**{**off.__dict__, "source": None})
    validate_start(room, good)
    with pytest.raises(InputFileError) as err:
        validate_start(room, off)
    assert str(err.value) == (
        f"{path}: episode {off.episode_id}: start (0.01, 0.02) is off the navigable area "
        "of scene room"
    )
    # far away and not finite: off, with no overflow on the way
    for x in (1e300, math.inf, math.nan):
        far = Episode("x-3", "room", Pose(x, 1.0, 0.0), "chair")
        with pytest.raises(CognavError, match="episode x-3: start .* is off the navigable"):
            validate_start(room, far, tolerance=0.5)


@pytest.mark.parametrize(
    ("payload", "needle"),
    [
        (b'{"episodes": [], "n": ' + b"9" * 5000 + b"}", "not JSON .*digits"),
        (b"[" * 100_000 + b"]" * 100_000, r"not JSON \(nested too deeply\)"),
    ],
)
def test_json_limits_are_input_errors(tmp_path: Path, payload: bytes, needle: str) -> None:
    path = tmp_path / "e.json.gz"
    path.write_bytes(gzip.compress(payload))
    with pytest.raises(InputFileError, match=f"e.json.gz: {needle}"):
        read_episodes(path)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"start_position": [10**400, 0.0, 0.0]}, ["start_position", "within +-1e+06"]),
        ({"start_position": [1e300, 0.0, 0.0]}, ["start_position", "within +-1e+06"]),
        ({"info": {"geodesic_distance": 10**400}}, ["info.geodesic_distance", "not a distance"]),
        ({"goals": [{"object_id": "2²"}]}, ["goals[0].object_id", "not an integer: '2²'"]),
        ({"goals": [{"object_id": "9" * 5000}]}, ["goals[0].object_id", "not an integer"]),
        ({"object_category": "x" * 10_000}, ["object_category", "unknown object category"]),
        ({"episode_id": "a\nb"}, []),
    ],
)
def test_huge_and_odd_values_name_the_field(
    tmp_path: Path, change: dict[str, Any], words: list[str]
) -> None:
    bad = dict(good_episode(), **change)
    path = write_json_gz(tmp_path / "bad.json.gz", {"episodes": [bad]})
    if change.get("episode_id") == "a\nb":  # an odd id is fine; it is quoted in messages
        (ep,) = read_episodes(path)
        with pytest.raises(CognavError) as err:
            validate_start(make_room(), dataclass_replace(ep, start=Pose(-5.0, -5.0, 0.0)))
        assert "\n" not in str(err.value) and "'s-a\\nb'" in str(err.value)
        return
    with pytest.raises(InputFileError) as err:
        read_episodes(path)
    message = str(err.value)
    assert message.startswith(f"{path}: episode 0: field ") and "\n" not in message
    assert len(message) < len(str(path)) + 200
    for word in words:
        assert word in message


def test_decompressed_size_is_bounded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = json.dumps({"episodes": [], "pad": " " * (3 * 1024 * 1024)}).encode()
    bomb = tmp_path / "bomb.json.gz"
    bomb.write_bytes(gzip.compress(text))
    plain = tmp_path / "big.json"
    plain.write_bytes(text)
    monkeypatch.setenv("COGNAV_MAX_DECOMPRESSED_MB", "2")
    for path in (bomb, plain):
        with pytest.raises(InputFileError, match=f"{path.name}: holds more than 2 MiB of JSON"):
            read_episodes(path)
    monkeypatch.setenv("COGNAV_MAX_DECOMPRESSED_MB", "4")
    assert read_episodes(bomb) == [] and read_episodes(plain) == []


def test_sampler_reports_a_category_it_cannot_use(caplog: pytest.LogCaptureFixture) -> None:
    """A chair boxed in by full walls has no view point: the sampler says so (warning and
    ``skipped``) and samples only the bed."""
    from cognav.sim.episodes import SampledEpisodes, SkippedGoal

    scene = make_room("boxed")
    box = np.zeros(scene.frame.shape, dtype=bool)
    r0, c0 = scene.frame.to_cell(0.3, 0.3)
    r1, c1 = scene.frame.to_cell(1.7, 1.7)
    box[r0 : r1 + 1, c0 : c1 + 1] = True
    box[r0 + 2 : r1 - 1, c0 + 2 : c1 - 1] = False  # a 0.1 m wall ring around the chair
    add_interval(scene.col_lo, scene.col_hi, scene.col_id, box, 0.0, 2.6, STRUCTURE_ID)
    floor = ~(scene.col_id == STRUCTURE_ID).any(axis=2)
    nav = navigable_from_floor(floor, blocking_mask(scene.col_lo, scene.col_hi, scene.col_id), RES)
    scene.navigable = largest_component(nav)
    with caplog.at_level("WARNING", logger="cognav.sim.episodes"):
        eps = sample_episodes(scene, 6, seed=0)
    assert isinstance(eps, SampledEpisodes) and isinstance(eps, list)
    assert {e.object_category for e in eps} == {"bed"} and len(eps) == 6
    assert eps.skipped == (SkippedGoal("boxed", "chair", "no view point"),)
    assert "boxed" in caplog.text and "chair" in caplog.text
    # a scene where every category is usable reports nothing
    assert sample_episodes(make_room(), 4, seed=0).skipped == ()


def test_episodes_are_matched_to_their_floor() -> None:
    from cognav.eval.pairs import episode_scene_name, match_episodes

    ground, upper = make_room("Two", floor_height=0.1), make_room("Two_1", floor_height=3.1)
    start = sample_episodes(ground, 1, seed=0)[0].start

    def ep(eid: str, floor: object) -> Episode:
        info = {} if floor is None else {"floor_id": floor}
        return Episode(eid, "gibson_semantic/Two.glb", start, "chair", info=info)

    assert episode_scene_name(ep("a", None)) == "Two"
    assert episode_scene_name(ep("a", 0)) == "Two"
    assert episode_scene_name(ep("a", 1)) == "Two_1"
    assert episode_scene_name(ep("a", "2")) == "Two_2"
    pairs = match_episodes([ground, upper], [ep("a", 0), ep("b", 1), ep("c", None)])
    assert [(s.name, e.episode_id) for s, e in pairs] == [
        ("Two", "a"),
        ("Two_1", "b"),
        ("Two", "c"),
    ]
    # the same id on two floors is two episodes
    assert len(match_episodes([ground, upper], [ep("a", 0), ep("a", 1)])) == 2
    with pytest.raises(CognavError, match=r"Two_2 \(loaded: Two, Two_1\)"):
        match_episodes([ground, upper], [ep("a", 2)])
    with pytest.raises(CognavError, match="floor_id"):
        match_episodes([ground, upper], [ep("a", -1)])
    with pytest.raises(CognavError, match="floor_id"):
        match_episodes([ground, upper], [ep("a", True)])


def test_semexp_file_floor_ids_pick_the_floor_scene(tmp_path: Path) -> None:
    from cognav.eval.pairs import match_episodes

    ground, upper = make_room("Two", floor_height=0.1), make_room("Two_1", floor_height=3.1)
    start = sample_episodes(upper, 1, seed=3)[0].start
    hx, _, hz = world_to_habitat((start.x, start.y, 3.1))
    rows = [
        {
            "episode_id": i,
            "scene_id": "gibson_semantic/Two.glb",
            "start_position": [hx, 3.1, hz],
            "start_rotation": [1.0, 0.0, 0.0, 0.0],
            "object_category": "chair",
            "object_id": 0,
            "floor_id": floor,
        }
        for i, floor in enumerate((1, 0))
    ]
    path = tmp_path / "semexp.json.gz"
    with gzip.open(path, "wt") as f:
        json.dump({"episodes": rows}, f)
    pairs = match_episodes([ground, upper], read_episodes(str(path)))
    assert [s.name for s, _ in pairs] == ["Two_1", "Two"]
