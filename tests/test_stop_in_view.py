"""``stop_in_view_m`` (both agents): while approaching the target, stop as soon as it is
detected in the current frame and the agent stands within that distance of its mapped cells,
rather than only in the planner's stop region; and CogNav's glimpses (weak target detections)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.fbe import FBEAgent, FBEConfig
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Action, Camera, Detection, EpisodeInfo, Observation
from cognav.planning.fmm_planner import PlanResult
from cognav.reasoning.policy import Decision
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes

MOVING = PlanResult(
    Action.MOVE_FORWARD, reached=False, distance_m=2.0, unreachable=False, stalled=False
)


def _sim() -> Simulator:
    return Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))


def _start(sim: Simulator, agent: Any) -> tuple[Observation, str]:
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    return obs, ep.object_category


def _cells_at(agent: Any, obs: Observation, ahead_m: float) -> np.ndarray:
    frame = agent.map.frame
    cells = np.zeros(frame.shape, dtype=np.bool_)
    r, c = frame.to_cell(obs.pose.x + ahead_m, obs.pose.y)
    cells[r, c] = True
    return cells


class _Says:
    """A detector that reports one detection of ``label`` at ``score`` in every frame."""

    def __init__(self, label: str, score: float) -> None:
        self.label, self.score, self.calls = label, score, 0

    def reset(self, *args: Any, **kwargs: Any) -> None:
        return None

    def detect(self, obs: Observation) -> list[Detection]:
        self.calls += 1
        mask = np.zeros(obs.depth.shape, dtype=np.bool_)
        mask[40:60, 60:80] = True
        return [Detection(mask, self.label, self.score)]


@pytest.mark.parametrize(
    ("limit", "ahead_m", "score", "stops"),
    [
        (0.75, 0.6, 0.95, True),  # near and in view
        (0.75, 2.5, 0.95, False),  # in view, too far
        (0.75, 0.6, 0.5, False),  # near, but only a detection below the threshold
        (0.0, 0.6, 0.95, False),  # the rule off: only the planner's region counts
    ],
)
def test_fbe_stops_near_its_detection_when_the_target_is_in_view(
    monkeypatch: pytest.MonkeyPatch, limit: float, ahead_m: float, score: float, stops: bool
) -> None:
    sim = _sim()
    agent = FBEAgent(_Says("?", 0.0), FBEConfig(stop_in_view_m=limit), seed=0)  # type: ignore[arg-type]
    obs, target = _start(sim, agent)
    agent.detector = _Says(target, score)  # type: ignore[assignment]
    agent.act(obs)
    monkeypatch.setattr(agent.planner, "plan", lambda *a, **k: MOVING)
    agent._goal_cells = _cells_at(agent, obs, ahead_m)
    agent.state = "approach"
    action = agent.act(obs)
    assert (action is Action.STOP) is stops
    if not stops:
        assert action is Action.MOVE_FORWARD and agent._goal_cells is not None


@pytest.mark.parametrize(
    ("limit", "ahead_m", "seen_now", "stops"),
    [
        (0.75, 0.6, True, True),
        (0.75, 2.5, True, False),
        (0.75, 0.6, False, False),  # near, but last detected some steps ago
        (0.0, 0.6, True, False),
    ],
)
def test_cognav_stops_near_a_confirmed_target_in_view(
    monkeypatch: pytest.MonkeyPatch, limit: float, ahead_m: float, seen_now: bool, stops: bool
) -> None:
    sim = _sim()
    # face_confirmed off: this is the stop rule alone (tests/test_face_confirmed.py has the
    # turn towards a target not in view)
    spec = spec_from_mapping(
        {"agent": "cognav", "initial_spin": False, "stop_in_view_m": limit, "face_confirmed": False}
    )
    agent = spec.build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    obs, target = _start(sim, agent)
    agent.act(obs)
    cells = _cells_at(agent, obs, ahead_m)
    rows, cols = np.nonzero(cells)
    step = agent.map.step + 1  # the step of the next act()
    seen = SimpleNamespace(step=step if seen_now else step - 5, label=target)
    inst = SimpleNamespace(sightings=[seen])
    monkeypatch.setattr(agent.map, "instance", lambda iid: inst if iid == 7 else None)
    monkeypatch.setattr(agent.map, "instance_footprint", lambda iid: (rows, cols))
    monkeypatch.setattr(agent.planner, "plan", lambda *a, **k: MOVING)
    monkeypatch.setattr(
        agent.policy,
        "decide",
        lambda view, tgt, s: Decision(s, "TC", None, None, 7, True, "confirmed", "evidence"),
    )
    agent._decision = None
    action = agent.act(obs)
    assert (action is Action.STOP) is stops
    if not stops:
        assert action is Action.MOVE_FORWARD


@pytest.mark.parametrize(
    ("on", "score", "noted"),
    [(True, 0.6, True), (True, 0.9, False), (True, 0.3, False), (False, 0.6, False)],
)
def test_cognav_notes_a_weak_target_detection_as_a_glimpse(
    on: bool, score: float, noted: bool
) -> None:
    """``policy.search.glimpse``: a target detection from ``glimpse_score`` (0.5) up to the
    map's ``min_score`` (0.7) is handed to the policy as a glimpse, with its points'
    position; a stronger one is mapped as usual and a weaker one ignored."""
    sim = _sim()
    spec = spec_from_mapping(
        {"agent": "cognav", "initial_spin": False, "policy": {"search": {"glimpse": on}}}
    )
    agent = spec.build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    obs, target = _start(sim, agent)
    agent.detector = _Says(target, score)  # type: ignore[assignment]
    agent.act(obs)
    g = agent.policy.memory.glimpse
    assert (g is not None) is noted
    if g is not None:
        assert g[2] == pytest.approx(score)
        assert 0.3 < np.hypot(g[0] - obs.pose.x, g[1] - obs.pose.y) < 6.0
