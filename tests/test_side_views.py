"""``policy.search.side_views``, the agent's half: on arrival at a Candidate Verification
point goal it turns to face the candidate before it decides again."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Action, Camera, Detection, EpisodeInfo, Observation, Pose
from cognav.reasoning.policy import Decision
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes


class _Always:
    """One confident detection of ``label`` in the middle of every frame."""

    def __init__(self, label: str) -> None:
        self.label = label

    def reset(self, *args: Any, **kwargs: Any) -> None:
        return None

    def detect(self, obs: Observation) -> list[Detection]:
        mask = np.zeros(obs.depth.shape, dtype=np.bool_)
        mask[45:75, 70:90] = True
        return [Detection(mask, self.label, 0.95)]


def _agent(side_views: int) -> tuple[CogNavAgent, int]:
    """An agent after three steps of seeing the target; the id of the mapped instance."""
    sim = Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))
    spec = spec_from_mapping(
        {"agent": "cognav", "initial_spin": False, "policy": {"search": {"side_views": side_views}}}
    )
    agent = spec.build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    agent.detector = _Always(ep.object_category)  # type: ignore[assignment]
    for _ in range(3):
        obs = sim.step(agent.act(obs))
    found = agent.map.instances_of(ep.object_category)
    assert found
    return agent, found[0].id


def _cv(instance: int, state: str = "CV", on_instance: bool = False) -> Decision:
    return Decision(1, state, None, (0.0, 0.0), instance, on_instance, "test", "evidence")  # type: ignore[arg-type]


def test_the_agent_turns_towards_the_candidate_on_arrival_at_a_side_view() -> None:
    agent, iid = _agent(side_views=1)
    inst = agent.map.instance(iid)
    assert inst is not None
    cx, cy = float(inst.centroid[0]), float(inst.centroid[1])
    x, y = cx - 2.0, cy  # 2 m west of it: it lies at bearing 0
    d = _cv(iid)
    assert agent._face_candidate(Pose(x, y, 0.0), d) is None  # faced already
    assert agent._face_candidate(Pose(x, y, math.radians(10.0)), d) is None  # within 15 deg
    assert agent._face_candidate(Pose(x, y, math.radians(60.0)), d) is Action.TURN_RIGHT
    assert agent._face_candidate(Pose(x, y, math.radians(-60.0)), d) is Action.TURN_LEFT
    # only for a CV point goal
    assert agent._face_candidate(Pose(x, y, 1.0), _cv(iid, on_instance=True)) is None
    assert agent._face_candidate(Pose(x, y, 1.0), _cv(iid, state="BS")) is None


def test_without_side_views_the_agent_does_not_turn_on_arrival() -> None:
    agent, iid = _agent(side_views=0)
    inst = agent.map.instance(iid)
    assert inst is not None
    pose = Pose(float(inst.centroid[0]) - 2.0, float(inst.centroid[1]), 1.0)
    assert agent._face_candidate(pose, _cv(iid)) is None
