"""``cognav.face_confirmed``: in the stop state, an agent near the confirmed instance that
does not see it turns towards it, once per spot, before it follows the planner."""

from __future__ import annotations

import math

from conftest import agent_seeing_target

from cognav.agents.cognav_agent import CogNavAgent
from cognav.core.types import Action, Pose
from cognav.planning.fmm_planner import distance_to_cells
from cognav.reasoning.policy import Decision


def _agent(on: bool) -> tuple[CogNavAgent, int]:
    """An agent after three steps of seeing the target; the id of the mapped instance."""
    agent, iid = agent_seeing_target(face_confirmed=on)
    assert isinstance(agent, CogNavAgent)
    return agent, iid


def _tc(instance: int) -> Decision:
    return Decision(1, "TC", None, (0.0, 0.0), instance, True, "test", "evidence")  # type: ignore[arg-type]


def _west_of(agent: CogNavAgent, iid: int, metres: float) -> tuple[float, float]:
    """A point ``metres`` from the instance's nearest mapped cell, due west of its centroid."""
    inst = agent.map.instance(iid)
    cells = agent.map.instance_footprint(iid)
    assert inst is not None and cells is not None
    cx, cy = float(inst.centroid[0]), float(inst.centroid[1])
    for k in range(400):  # walk west from the centroid until that far from the cells
        x = cx - 0.01 * k
        if distance_to_cells(cells[0], cells[1], agent.map.frame, x, cy) >= metres:
            return x, cy
    raise AssertionError("no such point")


def test_near_the_confirmed_instance_the_agent_turns_towards_it_once_per_spot() -> None:
    agent, iid = _agent(on=True)
    x, y = _west_of(agent, iid, 0.6)  # the centroid lies at bearing 0
    d = _tc(iid)
    assert agent._face_confirmed(Pose(x, y, math.radians(90.0)), d) is Action.TURN_RIGHT
    assert agent._face_confirmed(Pose(x, y, math.radians(60.0)), d) is Action.TURN_RIGHT
    assert agent._face_confirmed(Pose(x, y, 0.0), d) is None  # faced
    # faced once at this spot: no turning back towards it here (the planner leads)
    assert agent._face_confirmed(Pose(x, y, math.radians(-90.0)), d) is None
    # 0.6 m on, still near, it turns again
    cells = agent.map.instance_footprint(iid)
    assert cells is not None
    x2, y2 = x, y + 0.6
    assert distance_to_cells(cells[0], cells[1], agent.map.frame, x2, y2) <= 1.0
    assert agent._face_confirmed(Pose(x2, y2, math.radians(-150.0)), d) is Action.TURN_LEFT


def test_far_from_it_or_off_the_agent_does_not_turn() -> None:
    agent, iid = _agent(on=True)
    x, y = _west_of(agent, iid, 1.5)  # beyond stop_in_view_m (1.0)
    assert agent._face_confirmed(Pose(x, y, math.radians(90.0)), _tc(iid)) is None
    agent, iid = _agent(on=False)
    x, y = _west_of(agent, iid, 0.6)
    assert agent._face_confirmed(Pose(x, y, math.radians(90.0)), _tc(iid)) is None
