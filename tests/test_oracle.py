"""The oracle validates the world: SR 1.0 and mean SPL >= 0.9 on generated houses, on a
SemExp-format house written here, and (when the shared data is present) on the 25 real
Gibson houses."""

from __future__ import annotations

import bz2
import pickle
from pathlib import Path

import numpy as np
import pytest

from cognav.agents.oracle import OracleAgent
from cognav.core import Camera
from cognav.eval.episode import run_episode
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import Scene
from cognav.scenes.semexp import load_semexp
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes

SMALL = SimConfig(camera=Camera(width=80, height=60))
GIBSON = (
    Path(__file__).resolve().parents[2] / "shared" / "data" / "gibson_semexp" / "train_info.pbz2"
)


def _oracle_scores(scenes: list[Scene], per_scene: int) -> tuple[list[bool], list[float]]:
    successes: list[bool] = []
    spls: list[float] = []
    for i, scene in enumerate(scenes):
        sim = Simulator(scene, SMALL)
        for ep in sample_episodes(scene, per_scene, seed=100 + i):
            rec = run_episode(sim, OracleAgent(sim), ep, "oracle", 0).record
            successes.append(rec.success)
            spls.append(rec.spl)
    return successes, spls


def test_oracle_on_generated_houses() -> None:
    successes, spls = _oracle_scores([generate_house(s) for s in (11, 12, 13)], per_scene=4)
    assert all(successes)
    assert float(np.mean(spls)) >= 0.9


def _write_semexp_house(path: Path) -> None:
    """Two 3 m x 4 m rooms joined by a 1 m door; a sofa in one, a chair and a bed in the
    other. Channel 0 is navigable (speckled like the real maps), 1 chair, 2 couch, 4 bed."""
    h, w = 90, 160
    sem = np.zeros((16, h, w), dtype=np.float64)
    nav = np.zeros((h, w), dtype=bool)
    nav[10:80, 10:75] = True
    nav[10:80, 85:150] = True
    nav[40:60, 75:85] = True  # door
    rng = np.random.default_rng(0)
    nav &= rng.random((h, w)) > 0.03  # speckle
    sem[0] = nav
    sem[2, 15:30, 20:50] = 1  # couch
    sem[1, 60:70, 130:140] = 1  # chair
    sem[4, 12:45, 110:145] = 1  # bed
    data = {
        "TinyHouse": {0: {"floor_height": 0.0, "origin": np.array([-400, -200]), "sem_map": sem}}
    }
    with bz2.open(path, "wb") as f:
        pickle.dump(data, f)


def test_oracle_on_a_semexp_format_house(tmp_path: Path) -> None:
    path = tmp_path / "tiny.pbz2"
    _write_semexp_house(path)
    successes, spls = _oracle_scores(load_semexp(path), per_scene=6)
    assert all(successes)
    assert float(np.mean(spls)) >= 0.9


@pytest.mark.skipif(not GIBSON.exists(), reason="shared Gibson data not present")
def test_oracle_on_real_gibson_houses() -> None:
    scenes = load_semexp(GIBSON)
    assert len(scenes) == 25
    successes, spls = _oracle_scores(scenes, per_scene=2)
    assert all(successes)
    assert float(np.mean(spls)) >= 0.9
