"""``cognav.face_frontier_m``: on arrival at a Broad or Contextual Search point goal the
agent turns towards the nearest frontier within reach, at most half a turn, before it
decides again."""

from __future__ import annotations

import math

from conftest import agent_after_steps

from cognav.agents.cognav_agent import CogNavAgent
from cognav.core.types import Action, Pose
from cognav.reasoning.policy import Decision


def _agent(face_frontier_m: float) -> CogNavAgent:
    """An agent after its first look-around, with frontiers mapped."""
    agent = agent_after_steps(12, face_frontier_m=face_frontier_m)
    assert isinstance(agent, CogNavAgent)
    assert agent.map.frontiers()
    return agent


def _goal(state: str, on_instance: bool = False) -> Decision:
    return Decision(1, state, None, (0.0, 0.0), None, on_instance, "test", "evidence")  # type: ignore[arg-type]


def test_the_agent_turns_towards_a_nearby_frontier_on_arrival() -> None:
    agent = _agent(1.5)
    f = agent.map.frontiers()[0]
    fx, fy = f.centroid
    x, y = fx - 1.0, fy  # 1 m west of the largest frontier's centroid
    bearing = math.atan2(fy - y, fx - x)
    bs = _goal("BS")
    assert agent._face_frontier(Pose(x, y, bearing), bs) is None  # faced already
    near = [
        g.id for g in agent.map.frontiers() if math.hypot(g.anchor[0] - x, g.anchor[1] - y) <= 1.5
    ]
    assert near == [f.id]  # the house's layout: no other frontier within reach
    assert agent._face_frontier(Pose(x, y, bearing + 1.0), bs) is Action.TURN_RIGHT
    assert agent._face_frontier(Pose(x, y, bearing - 1.0), _goal("CS")) is Action.TURN_LEFT
    # only for BS / CS point goals
    assert agent._face_frontier(Pose(x, y, bearing + 1.0), _goal("CV")) is None
    assert agent._face_frontier(Pose(x, y, bearing + 1.0), _goal("BS", on_instance=True)) is None


def test_the_turn_towards_a_frontier_is_at_most_half_a_turn() -> None:
    agent = _agent(1.5)
    f = agent.map.frontiers()[0]
    x, y = f.anchor
    bearing = math.atan2(f.centroid[1] - y, f.centroid[0] - x)
    turns = 0
    while agent._face_frontier(Pose(x, y, bearing + math.pi - 0.01), _goal("BS")) is not None:
        turns += 1
        assert turns <= 100
    assert turns == round(180 / agent.config.planner.turn_angle)


def test_far_frontiers_or_off_leave_the_agent_as_it_is() -> None:
    agent = _agent(0.0)
    f = agent.map.frontiers()[0]
    assert agent._face_frontier(Pose(f.anchor[0], f.anchor[1], 3.0), _goal("BS")) is None
    agent = _agent(1.5)
    far = Pose(f.anchor[0] + 100.0, f.anchor[1] + 100.0, 3.0)
    assert agent._face_frontier(far, _goal("BS")) is None
