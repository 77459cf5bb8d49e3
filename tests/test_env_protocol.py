"""The Env and GroundTruth seams: the embedded simulator passes ``check_env``, and the check
catches environments that break its promises."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cognav.core import Camera
from cognav.core.types import Action, Observation
from cognav.scenes.procedural import generate_house
from cognav.sim.base import Env, GroundTruth
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes
from cognav.sim.measures import EpisodeResult
from cognav.testing.check_env import EnvCheckError, check_env

SMALL = SimConfig(camera=Camera(width=64, height=48), max_steps=12)


@pytest.fixture(scope="module")
def sim_and_episode() -> tuple[Simulator, Episode]:
    scene = generate_house(3)
    return Simulator(scene, SMALL), sample_episodes(scene, 1, seed=5)[0]


def test_simulator_is_an_env_and_ground_truth(sim_and_episode: tuple[Simulator, Episode]) -> None:
    sim, episode = sim_and_episode
    assert isinstance(sim, Env)
    assert isinstance(sim, GroundTruth)
    check_env(sim, episode)


def test_observations_carry_no_ground_truth(sim_and_episode: tuple[Simulator, Episode]) -> None:
    sim, episode = sim_and_episode
    obs = sim.reset(episode)
    assert obs.instance_ids is None
    ids = sim.instance_ids()
    assert ids is not None and ids.shape == obs.depth.shape
    cats = sim.instance_categories()
    assert set(np.unique(ids)) - {0} <= set(cats)


class _Wrapped:
    """An Env that forwards to a simulator, with one promise broken on request."""

    def __init__(self, sim: Simulator, fault: str) -> None:
        self.sim = sim
        self.fault = fault
        self._resets = 0

    @property
    def scene_name(self) -> str:
        return self.sim.scene_name

    @property
    def max_steps(self) -> int:
        return self.sim.max_steps + (5 if self.fault == "budget" else 0)

    @property
    def steps(self) -> int:
        return self.sim.steps

    @property
    def collisions(self) -> int:
        return self.sim.collisions

    @property
    def path(self) -> list:  # type: ignore[type-arg]
        return self.sim.path

    @property
    def done(self) -> bool:
        return self.sim.done

    def reset(self, episode: Episode) -> Observation:
        self._resets += 1
        obs = self.sim.reset(episode)
        if self.fault == "nondeterministic" and self._resets == 2:
            obs = replace(obs, rgb=np.flipud(obs.rgb).copy())
        if self.fault == "float_rgb":
            obs = replace(obs, rgb=obs.rgb.astype(np.float32))  # type: ignore[arg-type]
        return obs

    def step(self, action: Action | str) -> Observation:
        if self.fault == "no_raise_after_end" and self.sim.done:
            return self.sim._observe(False)
        return self.sim.step(action)

    def result(self) -> EpisodeResult:
        return self.sim.result()

    def distance_to_goal(self) -> float:
        return self.sim.distance_to_goal()


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("nondeterministic", "not deterministic"),
        ("float_rgb", "rgb must be uint8"),
        ("no_raise_after_end", "after the episode ended"),
        ("budget", "episode ended after"),
    ],
)
def test_check_env_catches_broken_envs(
    sim_and_episode: tuple[Simulator, Episode], fault: str, message: str
) -> None:
    sim, episode = sim_and_episode
    with pytest.raises(EnvCheckError, match=message):
        check_env(_Wrapped(sim, fault), episode)


def test_check_env_refuses_non_envs(sim_and_episode: tuple[Simulator, Episode]) -> None:
    _, episode = sim_and_episode
    with pytest.raises(EnvCheckError, match="does not implement"):
        check_env(object(), episode)  # type: ignore[arg-type]
