"""Measurement protocols: habitat (default) and SemExp's Gibson rule, on tiny SemExp maps
written here."""

from __future__ import annotations

import bz2
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import skfmm
from scipy.ndimage import binary_dilation
from skimage.morphology import disk

from cognav.agents.oracle import OracleAgent
from cognav.cli import main
from cognav.core import Camera
from cognav.core.errors import CognavError
from cognav.core.frames import world_to_habitat
from cognav.core.types import Action, Pose
from cognav.eval.episode import run_episode
from cognav.eval.suite import SuiteError, suite_from_mapping
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import Scene, SemexpLayers
from cognav.scenes.semexp import semexp_cell_of_habitat, semexp_scene_from_map
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes
from cognav.sim.protocols import (
    SEMEXP_INSIDE,
    check_protocol,
    semexp_goal_region,
    semexp_traversable,
)

SMALL = Camera(width=40, height=30)
SEMEXP = SimConfig(camera=SMALL, protocol="semexp", allow_sliding=True)
ORIGIN = np.array([-300.0, 120.0])  # cm: origin[0] pairs with Habitat z, origin[1] with x
H, W = 40, 180


def _corridor() -> np.ndarray:
    """A 1.5 m x 8.5 m corridor (SemExp orientation) with a chair at its high-column end."""
    sem = np.zeros((16, H, W), dtype=np.float64)
    sem[0, 5:35, 5:175] = 1.0
    sem[1, 15:25, 160:170] = 1.0  # chair
    sem[0][sem[1] > 0] = 0.0
    return sem


def _scene(sem: np.ndarray | None = None) -> Scene:
    return semexp_scene_from_map("Corridor", _corridor() if sem is None else sem, ORIGIN)


def _episode(scene: Scene, row: int, col: int, yaw: float, eid: str = "0") -> Episode:
    x, y = scene.frame.to_world(row, col)
    return Episode(eid, scene.name, Pose(x, y, yaw), "chair")


def _chair_cells(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    assert scene.semexp is not None
    return np.nonzero(scene.semexp.category("chair"))


def test_scene_keeps_the_raw_layers_flipped() -> None:
    sem = _corridor()
    sem[1, 2, 2] = 1.0  # one-cell noise: no instance, but SemExp's goal map keeps it
    scene = _scene(sem)
    layers = scene.semexp
    assert layers is not None
    assert np.array_equal(layers.floor, sem[0, ::-1, ::-1] > 0)
    assert np.array_equal(layers.category("chair"), sem[1, ::-1, ::-1] > 0)
    assert layers.category("chair")[H - 1 - 2, W - 1 - 2]
    assert not layers.category("bed").any()
    assert generate_house(3).semexp is None


def test_goal_region_is_the_category_dilated_by_one_metre() -> None:
    cells = np.zeros((61, 61), dtype=bool)
    cells[30, 30] = True
    layers = SemexpLayers(floor=np.zeros_like(cells), channels={"chair": cells})
    region = semexp_goal_region(layers, "chair", 0.05)
    assert region[30, 50] and region[30, 10] and region[50, 30]  # 20 cells = 1.0 m
    assert not region[30, 51] and not region[9, 30]  # 21 cells
    assert region[30 + 12, 30 + 16]  # 12² + 16² = 400: on the disk
    assert not region[30 + 14, 30 + 15]  # 14² + 15² = 421: outside
    expected = binary_dilation(cells, disk(20))  # SemExp's skimage call, for a symmetric disk
    assert np.array_equal(region, expected)
    half = semexp_goal_region(layers, "chair", 0.05, object_boundary=0.5)
    assert np.array_equal(half, binary_dilation(cells, disk(10)))
    floor = np.zeros((20, 20), dtype=bool)
    floor[10, 10] = True
    trav = semexp_traversable(SemexpLayers(floor=floor, channels={}), 0.05)
    assert np.array_equal(trav, binary_dilation(floor, disk(2)))  # 10 cm


def test_success_iff_stop_inside_the_region() -> None:
    scene = _scene()
    sim = Simulator(scene, SEMEXP)
    region = sim.measure_field("chair").view_points
    rows, cols = _chair_cells(scene)
    row = int(rows.mean())
    edge = int(cols.max()) + 20  # the region's last column on the chair's middle row
    assert region[row, edge] and not region[row, edge + 1]
    # just inside: STOP succeeds, SPL 1 (no path: the limit of min(d0 / p, 1))
    sim.reset(_episode(scene, row, edge, 0.0))
    assert sim.distance_to_goal() == 0.0
    sim.step(Action.STOP)
    res = sim.result()
    assert res.success and res.spl == 1.0 and res.protocol == "semexp"
    assert res.shortest_path_length == pytest.approx(1.0)
    # one cell outside: STOP fails
    sim.reset(_episode(scene, row, edge + 1, 0.0))
    assert 0.0 < sim.distance_to_goal() <= 0.05
    sim.step(Action.STOP)
    res = sim.result()
    assert not res.success and res.spl == 0.0
    # inside without STOP: no success
    sim.reset(_episode(scene, row, edge - 2, 0.0))
    for _ in range(SEMEXP.max_steps):
        sim.step(Action.TURN_LEFT)
    assert sim.done and not sim.result().success


def test_start_distance_is_semexp_fmm_plus_one_metre_and_spl_is_clipped() -> None:
    sem = _corridor()
    scene = _scene(sem)
    sim = Simulator(scene, SEMEXP)
    rows, cols = _chair_cells(scene)
    row = int(rows.mean())
    edge = int(cols.max()) + 20
    start = edge + 61
    ep = _episode(scene, row, start, math.pi)  # facing the chair (-x)
    sim.reset(ep)
    # SemExp's own computation, in its orientation (objectgoal_env.py / FMMPlanner)
    trav = binary_dilation(sem[0] > 0, disk(2))
    goal = binary_dilation(sem[1] > 0, disk(20))
    phi = np.ma.masked_values(trav * 1, 0)
    phi[goal] = 0
    dd = skfmm.distance(phi, dx=1)
    hx, _, hz = world_to_habitat((ep.start.x, ep.start.y, 0.0))
    r, c = semexp_cell_of_habitat((hx, 0.0, hz), ORIGIN)
    expected = float(dd[r, c]) / 20.0 + 1.0
    assert expected == pytest.approx(61 * 0.05 + 1.0, abs=0.05)  # 61 cells, within one
    while not sim.done:
        sim.step(Action.STOP if sim.distance_to_goal() == 0.0 else Action.MOVE_FORWARD)
    res = sim.result()
    assert res.shortest_path_length == pytest.approx(expected, abs=1e-4)
    # 13 steps of 0.25 m reach the region: 3.25 m < d0 = 4.05 m, so d0 / p > 1, clipped
    assert res.success and res.path_length == pytest.approx(3.25)
    assert res.spl == 1.0


def _two_rooms() -> np.ndarray:
    """Two 3 m x 3.5 m rooms joined by a 1 m door; a couch in one, a chair and a bed in
    the other; channel 0 speckled like the real maps."""
    h, w = 90, 160
    sem = np.zeros((16, h, w), dtype=np.float64)
    nav = np.zeros((h, w), dtype=bool)
    nav[10:80, 10:75] = True
    nav[10:80, 85:150] = True
    nav[40:60, 75:85] = True
    nav &= np.random.default_rng(1).random((h, w)) > 0.03
    sem[2, 15:30, 20:50] = 1  # couch
    sem[1, 60:70, 130:140] = 1  # chair
    sem[4, 12:45, 110:145] = 1  # bed
    for ch in (1, 2, 4):
        nav[sem[ch] > 0] = False
    sem[0] = nav
    return sem


def test_oracle_succeeds_under_semexp() -> None:
    scene = semexp_scene_from_map("TwoRooms", _two_rooms(), np.array([-400.0, -200.0]))
    sim = Simulator(scene, SEMEXP)
    assert sim.success_distance == SEMEXP_INSIDE
    spls = []
    for ep in sample_episodes(scene, 6, seed=5):
        rec = run_episode(sim, OracleAgent(sim), ep, "oracle", 0).record
        assert rec.success, ep
        spls.append(rec.spl)
    assert float(np.mean(spls)) >= 0.9


def test_semexp_refuses_other_scenes_in_one_line() -> None:
    house = generate_house(3)
    with pytest.raises(CognavError) as err:
        Simulator(house, SimConfig(camera=SMALL, protocol="semexp"))
    msg = str(err.value)
    assert "\n" not in msg and house.name in msg and "semexp" in msg
    with pytest.raises(CognavError, match="unknown protocol 'gibson'"):
        check_protocol("gibson")
    with pytest.raises(CognavError, match="protocol"):
        SimConfig(protocol="gibson")


def _suite(sim: dict[str, object]) -> dict[str, object]:
    return {
        "name": "p",
        "scenes": "procedural:0:1",
        "episodes": "sample:1",
        "sim": sim,
        "variants": [{"name": "o", "agent": "oracle"}],
    }


def test_suite_protocol_key_sliding_and_fingerprint() -> None:
    base = suite_from_mapping(_suite({}))
    assert base.sim.protocol == "habitat" and not base.sim.to_config().allow_sliding
    same = suite_from_mapping(_suite({"protocol": "habitat", "allow_sliding": False}))
    assert same.fingerprints() == base.fingerprints()
    semexp = suite_from_mapping(_suite({"protocol": "semexp"}))
    cfg = semexp.sim.to_config()
    assert cfg.protocol == "semexp" and cfg.allow_sliding  # SemExp keeps habitat's sliding
    assert semexp.fingerprints() != base.fingerprints()
    still = suite_from_mapping(_suite({"protocol": "semexp", "allow_sliding": False}))
    assert not still.sim.to_config().allow_sliding
    assert still.fingerprints() != semexp.fingerprints()
    slide = suite_from_mapping(_suite({"allow_sliding": True}))
    assert slide.fingerprints() != base.fingerprints()
    with pytest.raises(SuiteError, match=r"sim\.protocol: unknown protocol 'x'"):
        suite_from_mapping(_suite({"protocol": "x"}))
    with pytest.raises(CognavError, match="procedural-0 .* is not a SemExp map"):
        semexp.load_pairs()


def _write_pbz2(path: Path) -> Path:
    data = {
        "TwoRooms": {
            0: {"floor_height": 0.0, "origin": np.array([-400, -200]), "sem_map": _two_rooms()}
        }
    }
    path.write_bytes(bz2.compress(pickle.dumps(data)))
    return path


def test_cli_protocol_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pbz2 = _write_pbz2(tmp_path / "two.pbz2")
    out = tmp_path / "run"
    args = [
        "run",
        "--agent",
        "oracle",
        "--scenes",
        f"semexp:{pbz2}",
        "--episodes",
        "sample:2",
        "--quiet",
    ]
    assert main([*args, "--protocol", "semexp", "--out", str(out)]) == 0
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(lines) == 2 and all(line["success"] for line in lines)
    assert {line["protocol"] for line in lines} == {"semexp"}  # the line says what scored it
    assert "protocol: semexp" in (out / "suite.yaml").read_text()
    capsys.readouterr()
    assert main([*args, "--protocol", "bogus", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown protocol 'bogus'" in err
    bad = [
        "run",
        "--agent",
        "oracle",
        "--scenes",
        "procedural:0:1",
        "--episodes",
        "sample:1",
        "--protocol",
        "semexp",
        "--out",
        str(tmp_path / "c"),
    ]
    assert main(bad) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is not a SemExp map" in err
