"""The habitat-lab adapter (cognav.sim.habitat_env) against a stand-in fed by the embedded
simulator (cognav.testing.habitat_standin), plus hand-computed frame conversions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cognav.agents.fbe import FBEAgent
from cognav.cli import main
from cognav.core import Action, Camera, CognavError, Pose
from cognav.eval.envs import make_env
from cognav.eval.episode import run_episode
from cognav.eval.suite import SuiteError, suite_from_mapping
from cognav.perception.sim_detector import SimDetector, SimDetectorConfig
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes
from cognav.sim.habitat_env import (
    HABITAT_ACTIONS,
    HABITAT_MISSING,
    HabitatEnv,
    HabitatGroundTruth,
    depth_to_metres,
    gps_compass_to_pose,
    habitat_available,
    habitat_episodes,
)
from cognav.testing.check_env import check_env
from cognav.testing.habitat_standin import HabitatStandin, habitat_compass, habitat_gps


def _have_habitat() -> bool:
    try:
        habitat_available()
    except CognavError:
        return False
    return True


HAVE_HABITAT = _have_habitat()
SMALL = Camera(width=64, height=48)
PERFECT = SimDetectorConfig(
    p_max=1.0, area_scale_px=1e-6, near_range_m=100.0, confusions={}, false_positive_rate=0.0
)
S30 = math.sin(math.radians(30.0))
C30 = math.cos(math.radians(30.0))


def _close(a: Pose, b: Pose, tol: float = 1e-6) -> bool:
    return (
        abs(a.x - b.x) < tol
        and abs(a.y - b.y) < tol
        and abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) < tol
    )


# ------------------------------------------------------------ hand-computed frames
@pytest.mark.parametrize(
    ("start", "gps", "compass", "expected"),
    [
        # yaw 0 (facing world +x): gps[0] is +x, gps[1] (right) is -y
        (Pose(1.0, 2.0, 0.0), (0.0, 0.0), 0.0, Pose(1.0, 2.0, 0.0)),
        (Pose(1.0, 2.0, 0.0), (0.25, 0.0), 0.0, Pose(1.25, 2.0, 0.0)),
        # turn left 30 deg, one 0.25 m step: 0.25 cos30 ahead, 0.25 sin30 to the *left*
        (
            Pose(1.0, 2.0, 0.0),
            (0.25 * C30, -0.25 * S30),
            math.radians(30),
            Pose(1.0 + 0.25 * C30, 2.0 + 0.25 * S30, math.radians(30)),
        ),
        (Pose(1.0, 2.0, 0.0), (0.0, 1.0), -math.pi / 2, Pose(1.0, 1.0, -math.pi / 2)),
        # yaw 90 deg (facing world +y): forward is +y, right is +x... of the start's -x side
        (Pose(-3.0, 0.5, math.pi / 2), (1.0, 0.0), 0.0, Pose(-3.0, 1.5, math.pi / 2)),
        (Pose(-3.0, 0.5, math.pi / 2), (0.0, 1.0), 0.0, Pose(-2.0, 0.5, math.pi / 2)),
        # yaw 180: two turns of 90 deg sum and wrap
        (
            Pose(0.0, 0.0, math.pi - 0.1),
            (2.0, 0.0),
            0.2,
            Pose(-2.0 * math.cos(0.1), 2.0 * math.sin(0.1), -math.pi + 0.1),
        ),
    ],
)
def test_gps_compass_to_pose_hand_computed(
    start: Pose, gps: tuple[float, float], compass: float, expected: Pose
) -> None:
    assert _close(gps_compass_to_pose(start, gps, compass), expected)


def test_habitat_sensor_formulas_hand_computed() -> None:
    ident = [0.0, 0.0, 0.0, 1.0]
    origin = [0.0, 0.0, 0.0]
    # Habitat's camera looks along -z: 1 m along -z is 1 m forward; +x is to the right
    assert np.allclose(habitat_gps([0.0, 0.0, -1.0], origin, ident), [1.0, 0.0])
    assert np.allclose(habitat_gps([2.0, 0.7, 0.0], origin, ident), [0.0, 2.0])
    # start turned 90 deg left about +y: its forward is Habitat -x
    left90 = [0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)]
    assert np.allclose(habitat_gps([-1.0, 0.0, 0.0], origin, left90), [1.0, 0.0])
    assert np.allclose(habitat_gps([0.0, 0.0, -1.0], origin, left90), [0.0, 1.0])
    # compass: a left turn is positive, relative to the start
    assert habitat_compass(left90, ident) == pytest.approx(math.pi / 2)
    assert habitat_compass(ident, left90) == pytest.approx(-math.pi / 2)
    assert habitat_compass(left90, left90) == pytest.approx(0.0, abs=1e-12)


# ----------------------------------------------------------------- conversions
def test_depth_to_metres_normalized_and_metres() -> None:
    norm = np.array([[0.0, 0.5], [1.0, 0.25]], dtype=np.float32)[..., None]
    out = depth_to_metres(norm, 0.5, 5.0, normalized=True)
    assert out.dtype == np.float32 and out.shape == (2, 2)
    assert np.allclose(out, [[0.0, 2.75], [0.0, 1.625]])
    metres = np.array([[0.5, 3.0, 5.0, 0.7]], dtype=np.float32)
    assert np.allclose(depth_to_metres(metres, 0.5, 5.0, normalized=False), [[0, 3.0, 0, 0.7]])
    with pytest.raises(CognavError, match="depth"):
        depth_to_metres(np.zeros(4), 0.5, 5.0, normalized=True)


def test_action_mapping_is_habitats_ids() -> None:
    assert {a.value: i for a, i in HABITAT_ACTIONS.items()} == {
        "stop": 0,
        "move_forward": 1,
        "turn_left": 2,
        "turn_right": 3,
        "look_up": 4,
        "look_down": 5,
    }
    scene = generate_house(2, n_rooms=3)
    ep = sample_episodes(scene, 1, seed=0)[0]
    standin = HabitatStandin(Simulator(scene, SimConfig(camera=SMALL)), [ep])
    env = HabitatEnv(standin, camera=SMALL)
    env.reset(ep)
    script = [Action.TURN_RIGHT, Action.LOOK_DOWN, Action.LOOK_UP, "move_forward", "turn_left"]
    for a in script:
        env.step(a)
    env.step(Action.STOP)
    assert standin.actions == [3, 5, 4, 1, 2, 0]
    assert env.done and env.result().called_stop


# ------------------------------------------------------------- through the adapter
def _pair(seed: int = 4, n: int = 2, camera: Camera = SMALL, max_steps: int = 500) -> tuple:
    scene = generate_house(seed, n_rooms=4)
    eps = sample_episodes(scene, n, seed=1)
    cfg = SimConfig(camera=camera, max_steps=max_steps)
    return scene, eps, cfg


def test_poses_follow_the_simulator_through_gps_and_compass() -> None:
    scene, eps, cfg = _pair()
    direct = Simulator(scene, cfg)
    standin = HabitatStandin(Simulator(scene, cfg), eps, normalize_depth=True)
    env = HabitatEnv.from_sim_config(standin, cfg)
    script = [Action.TURN_LEFT, Action.MOVE_FORWARD, Action.MOVE_FORWARD, Action.TURN_RIGHT]
    script += [Action.TURN_RIGHT, Action.MOVE_FORWARD] * 4 + [Action.LOOK_DOWN]
    for ep in eps:
        a = direct.reset(ep)
        b = env.reset(ep)
        assert _close(a.pose, b.pose, 1e-5)
        for act in script:
            a = direct.step(act)
            b = env.step(act)
            assert _close(a.pose, b.pose, 1e-5), (act, a.pose, b.pose)
            assert a.tilt == b.tilt and a.collided == b.collided
            assert np.array_equal(a.rgb, b.rgb)
            # normalised float32 depth comes back in metres within float error
            assert np.allclose(a.depth, b.depth, atol=1e-5)
        assert env.collisions == direct.collisions
        assert env.result().path_length == pytest.approx(direct.result().path_length, abs=1e-4)


def test_check_env_passes_on_the_standin() -> None:
    scene, eps, cfg = _pair(max_steps=12)
    standin = HabitatStandin(Simulator(scene, cfg), eps)
    check_env(HabitatEnv.from_sim_config(standin, cfg), eps[0])


def test_an_fbe_episode_gives_the_same_results_as_the_simulator() -> None:
    scene, eps, cfg = _pair(seed=3, n=2, camera=Camera(width=160, height=120), max_steps=200)
    direct = Simulator(scene, cfg)
    sim_b = Simulator(scene, cfg)
    standin = HabitatStandin(sim_b, eps, normalize_depth=False, gps_dtype=np.float64)
    env = HabitatEnv.from_sim_config(standin, cfg, normalize_depth=False)
    truth = HabitatGroundTruth(env, sim_b.instance_categories(), direct.turn_angle, 0.1)
    for ep in eps:
        ra = run_episode(
            direct,
            FBEAgent(SimDetector.from_truth(direct, config=PERFECT, seed=0), seed=0),
            ep,
            "fbe",
            0,
        )
        rb = run_episode(
            env,
            FBEAgent(SimDetector.from_truth(truth, config=PERFECT, seed=0), seed=0),
            ep,
            "fbe",
            0,
        )
        a, b = ra.record, rb.record
        assert b.scene == a.scene
        assert (b.success, b.steps, b.collisions, b.called_stop) == (
            a.success,
            a.steps,
            a.collisions,
            a.called_stop,
        )
        assert b.spl == pytest.approx(a.spl) and b.soft_spl == pytest.approx(a.soft_spl)
        assert (b.distance_to_goal is None) == (a.distance_to_goal is None)
        if a.distance_to_goal is not None:
            assert b.distance_to_goal == pytest.approx(a.distance_to_goal)
        assert b.path_length == pytest.approx(a.path_length, abs=1e-6)
        assert len(rb.path) == len(ra.path)
        assert all(_close(p, q, 1e-6) for p, q in zip(ra.path, rb.path, strict=True))
        assert rb.start_distance_to_goal == pytest.approx(ra.start_distance_to_goal)


def test_semantic_reaches_the_ground_truth_not_the_observation() -> None:
    scene, eps, cfg = _pair()
    sim = Simulator(scene, cfg)
    env = HabitatEnv.from_sim_config(HabitatStandin(sim, eps), cfg)
    truth = HabitatGroundTruth(env, sim.instance_categories(), sim.turn_angle, 0.1)
    assert truth.instance_ids() is None
    obs = env.reset(eps[0])
    ids = truth.instance_ids()
    assert obs.instance_ids is None and ids is not None
    assert ids.dtype == np.int32 and np.array_equal(ids, sim.instance_ids())
    with pytest.raises(CognavError, match="oracle"):
        truth.goal_distance(eps[0].object_category)
    env2 = HabitatEnv.from_sim_config(
        HabitatStandin(Simulator(scene, cfg), eps, semantic=False), cfg
    )
    env2.reset(eps[0])
    assert env2.semantic is None


def test_reset_runs_the_chosen_habitat_episode_and_checks_it() -> None:
    scene, eps, cfg = _pair(n=3)
    standin = HabitatStandin(Simulator(scene, cfg), eps)
    env = HabitatEnv.from_sim_config(standin, cfg)
    env.reset(eps[2])  # not habitat's first: the adapter points habitat's iterator at it
    assert standin.current_episode is not None
    assert standin.current_episode.episode_id == eps[2].episode_id
    listed = habitat_episodes(standin)
    assert [e.episode_id for e in listed] == [e.episode_id for e in eps]
    assert all(_close(a.start, b.start, 1e-9) for a, b in zip(listed, eps, strict=True))
    assert [e.object_category for e in listed] == [e.object_category for e in eps]
    unknown = Episode("nope", eps[0].scene_id, eps[0].start, eps[0].object_category)
    with pytest.raises(CognavError, match="not in habitat's dataset"):
        env.reset(unknown)
    moved = Episode(
        eps[0].episode_id,
        eps[0].scene_id,
        Pose(eps[0].start.x + 0.5, eps[0].start.y, eps[0].start.yaw),
        eps[0].object_category,
    )
    with pytest.raises(CognavError, match="differs"):
        env.reset(moved)
    with pytest.raises(CognavError, match="reset"):
        HabitatEnv.from_sim_config(standin, cfg).step(Action.STOP)


# ------------------------------------------------------------------ without habitat
@pytest.mark.skipif(HAVE_HABITAT, reason="habitat is installed here")
def test_cli_env_habitat_without_habitat_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "run",
            "--agent",
            "fbe",
            "--env",
            "habitat",
            "--habitat-config",
            str(tmp_path / "x.yaml"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert HABITAT_MISSING in err
    assert not (tmp_path / "out" / "results.jsonl").exists()


@pytest.mark.skipif(HAVE_HABITAT, reason="habitat is installed here")
def test_make_env_habitat_without_habitat_is_one_line() -> None:
    scene = generate_house(0, n_rooms=3)
    with pytest.raises(CognavError) as info:
        make_env("habitat", scene, SimConfig(), habitat_config="x.yaml")
    assert str(info.value) == HABITAT_MISSING


def test_suite_habitat_config_belongs_to_env_habitat() -> None:
    base = {"name": "s", "scenes": "procedural:0:1", "episodes": "sample:1"}
    base["variants"] = [{"agent": "fbe"}]  # type: ignore[assignment]
    assert suite_from_mapping(base).env == "sim"
    with pytest.raises(SuiteError, match="habitat_config: only with env: habitat"):
        suite_from_mapping({**base, "habitat_config": "x.yaml"})
    with pytest.raises(SuiteError, match="env"):
        suite_from_mapping({**base, "env": "gazebo"})
