"""``cognav.frontier_goals``: the planner heads for the anchor of the frontier cluster that
a Broad Search decision's landmark maps to; the decision (and what is noted done) stays the
landmark."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from conftest import agent_after_steps

from cognav.agents.cognav_agent import CogNavAgent
from cognav.reasoning.policy import Decision


def _agent(on: bool) -> CogNavAgent:
    """An agent 14 steps into an episode (the look-around done, a first decision taken)."""
    agent = agent_after_steps(14, frontier_goals=on)
    assert isinstance(agent, CogNavAgent)
    return agent


def _bs_decision(agent: CogNavAgent) -> tuple[Decision, tuple[float, float]]:
    """A Broad Search decision for a frontier landmark of the agent's graph whose frontier
    anchor is not the landmark's own point, and that anchor."""
    graph = agent.map.landmarks
    assert graph is not None
    clusters = agent.map.landmark_frontiers()
    for lm in graph.landmarks():
        if lm.is_frontier and lm.frontier_id is not None:
            anchor = clusters[lm.frontier_id].anchor
            if math.hypot(anchor[0] - lm.xy[0], anchor[1] - lm.xy[1]) > 0.2:
                d = Decision(agent.map.step, "BS", lm.id, lm.xy, None, False, "t", "evidence")
                return d, (float(anchor[0]), float(anchor[1]))
    raise AssertionError("no frontier landmark away from its frontier's anchor")


@pytest.mark.parametrize("on", [False, True])
def test_a_broad_search_goal_is_its_frontiers_anchor_when_on(on: bool) -> None:
    agent = _agent(on)
    d, anchor = _bs_decision(agent)
    agent._decision = d
    agent._frontier_goal = agent._frontier_anchor(d)  # what _decide does with a decision
    want = anchor if on else d.goal_xy
    assert agent._goal(d) == pytest.approx(want)
    assert agent.goal_waypoint == pytest.approx(want)


def test_other_states_keep_their_goal_points() -> None:
    agent = _agent(True)
    d, _ = _bs_decision(agent)
    assert agent._frontier_anchor(d) is not None
    cs = replace(d, state="CS")
    assert agent._frontier_anchor(cs) is None
    assert agent._frontier_anchor(replace(d, goal_is_instance=True)) is None
    assert agent._frontier_anchor(replace(d, landmark=None)) is None
