"""``policy.search.side_views``, the agent's half: on arrival at a Candidate Verification
point goal it turns to face the candidate before it decides again."""

from __future__ import annotations

import math

from conftest import agent_seeing_target

from cognav.agents.cognav_agent import CogNavAgent
from cognav.core.types import Action, Pose
from cognav.reasoning.policy import Decision


def _agent(side_views: int) -> tuple[CogNavAgent, int]:
    """An agent after three steps of seeing the target; the id of the mapped instance."""
    agent, iid = agent_seeing_target(policy={"search": {"side_views": side_views}})
    assert isinstance(agent, CogNavAgent)
    return agent, iid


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
