"""What the agents do when the planner stalls (cannot bring them any closer to a goal): stop
when they already stand next to the object they approach, otherwise give the goal up."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.fbe import FBEAgent
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Action, Camera, EpisodeInfo, Observation
from cognav.perception.sim_detector import SimDetector, SimDetectorConfig
from cognav.planning.fmm_planner import PlanResult
from cognav.reasoning.policy import Decision
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes

BLIND = SimDetectorConfig(p_max=1e-9, false_positive_rate=0.0)
STALLED = PlanResult(
    Action.MOVE_FORWARD, reached=False, distance_m=2.0, unreachable=False, stalled=True
)


def _sim() -> Simulator:
    return Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))


def _start(sim: Simulator, agent: Any) -> Observation:
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    return obs


def _cells_at(agent: Any, obs: Observation, ahead_m: float) -> np.ndarray:
    frame = agent.map.frame
    cells = np.zeros(frame.shape, dtype=np.bool_)
    r, c = frame.to_cell(obs.pose.x + ahead_m, obs.pose.y)
    cells[r, c] = True
    return cells


@pytest.mark.parametrize(("ahead_m", "stops"), [(0.6, True), (2.5, False)])
def test_fbe_stops_next_to_its_detection_or_gives_it_up(
    monkeypatch: pytest.MonkeyPatch, ahead_m: float, stops: bool
) -> None:
    sim = _sim()
    agent = FBEAgent(SimDetector.from_truth(sim, config=BLIND, seed=0), seed=0)
    obs = _start(sim, agent)
    agent.act(obs)  # the map starts at the agent's pose
    monkeypatch.setattr(agent.planner, "plan", lambda *a, **k: STALLED)
    agent._goal_cells = _cells_at(agent, obs, ahead_m)
    agent.state = "approach"
    action = agent.act(obs)
    assert (action is Action.STOP) is stops
    if not stops:
        assert agent.state == "explore" and agent._goal_cells is None


@pytest.mark.parametrize(("ahead_m", "stops"), [(0.6, True), (2.5, False)])
def test_cognav_stops_next_to_a_confirmed_target_or_decides_again(
    monkeypatch: pytest.MonkeyPatch, ahead_m: float, stops: bool
) -> None:
    sim = _sim()
    spec = spec_from_mapping({"agent": "cognav", "initial_spin": False})
    agent = spec.build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    obs = _start(sim, agent)
    agent.act(obs)
    cells = _cells_at(agent, obs, ahead_m)
    rows, cols = np.nonzero(cells)
    monkeypatch.setattr(agent.map, "instance_footprint", lambda iid: (rows, cols))
    monkeypatch.setattr(agent.planner, "plan", lambda *a, **k: STALLED)
    decided: list[int] = []

    def decide(view: Any, target: str, step: int) -> Decision:
        decided.append(step)
        return Decision(step, "TC", None, None, 7, True, "confirmed", "evidence")

    monkeypatch.setattr(agent.policy, "decide", decide)
    agent._decision = None
    action = agent.act(obs)
    assert (action is Action.STOP) is stops
    # Not close enough: the goal is given up and a fresh decision taken at once (each of
    # the step's three plans stalls and forces one, after the step's first decision).
    assert len(decided) == (1 if stops else 4)
