"""The agent's search refinements (:class:`cognav.reasoning.policy.SearchConfig`) on a small
generated house: the camera tilt for low targets and the look-down when the agent has
nowhere to go."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Action, Camera, EpisodeInfo, Pose
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes

CAMERA = Camera(width=96, height=72)


def _setup(
    search: dict[str, Any], target: str | None = None, **agent_fields: Any
) -> tuple[CogNavAgent, Simulator, Episode]:
    scene = generate_house(seed=0, n_rooms=4)
    sim = Simulator(scene, SimConfig(camera=CAMERA, max_steps=40))
    episode = sample_episodes(scene, 1, seed=0)[0]
    if target is not None:
        episode = replace(episode, object_category=target, goal_ids=(), geodesic_distance=None)
    spec = spec_from_mapping({"agent": "cognav", "policy": {"search": search}, **agent_fields})
    agent = spec.build(BuildContext(seed=0, truth=sim))
    assert isinstance(agent, CogNavAgent)
    return agent, sim, episode


def _actions(agent: CogNavAgent, sim: Simulator, episode: Episode, n: int) -> list[Action]:
    obs = sim.reset(episode)
    agent.reset(
        EpisodeInfo(
            episode_id=episode.episode_id,
            scene_id=episode.scene_id,
            object_category=episode.object_category,
            max_steps=sim.max_steps,
        )
    )
    out = []
    for _ in range(n):
        a = agent.act(obs)
        out.append(a)
        obs = sim.step(a)
        if sim.done:
            break
    return out


SPIN = 12  # a full turn at 30 degrees


@pytest.mark.parametrize("on", [False, True])
def test_a_plant_is_searched_with_the_camera_tilted_down_once(on: bool) -> None:
    agent, sim, episode = _setup({"look_tilt": on}, target="plant")
    acts = _actions(agent, sim, episode, SPIN + 5)
    assert acts[:SPIN] == [Action.TURN_LEFT] * SPIN
    tilts = [a for a in acts if a in (Action.LOOK_DOWN, Action.LOOK_UP)]
    assert tilts == ([Action.LOOK_DOWN] if on else [])
    if on:
        assert acts[SPIN] == Action.LOOK_DOWN and sim.tilt < 0


def test_a_sofa_is_not_a_tilt_target() -> None:
    agent, sim, episode = _setup({"look_tilt": True}, target="sofa")
    acts = _actions(agent, sim, episode, SPIN + 5)
    assert Action.LOOK_DOWN not in acts and Action.LOOK_UP not in acts


@pytest.mark.parametrize("on", [False, True])
def test_an_agent_with_nowhere_to_go_looks_down_then_up_when_a_goal_appears(
    on: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No goal from the policy and no frontier (patched: as in the Gibson episodes where the
    agent turned in place): with ``look_down_when_lost`` it tilts the camera down once while
    it turns; once a frontier is there again it looks back up before it moves."""
    agent, sim, episode = _setup({"look_down_when_lost": on})
    lost = {"now": True}
    real = agent._nearest_frontier

    def frontier(obs: Any) -> Any:
        return None if lost["now"] else real(obs)

    monkeypatch.setattr(agent, "_goal", lambda d: None)
    monkeypatch.setattr(agent, "_nearest_frontier", frontier)
    acts = _actions(agent, sim, episode, SPIN + 6)
    after = acts[SPIN:]
    if on:
        assert after[0] == Action.LOOK_DOWN and set(after[1:]) == {Action.TURN_LEFT}
        assert sim.tilt < 0
    else:
        assert set(after) == {Action.TURN_LEFT}
    lost["now"] = False
    obs = sim.step(Action.TURN_LEFT)
    if real(obs.pose) is None:
        pytest.fail("the house has no frontier left to test with")
    nxt = agent.act(obs)
    assert (nxt == Action.LOOK_UP) == on


class _Frontier:
    def __init__(self, x: float, y: float) -> None:
        self.anchor = (x, y)


@pytest.mark.parametrize("hold", [False, True])
def test_the_fallback_frontier_is_held_until_reached_then_banned(
    hold: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Frontier A is 1.2 m east of the agent, B 1.5 m north. After 0.5 m north B is nearer:
    the plain fallback flips to it, ``hold_fallback`` keeps A until A is dropped (reached or
    given up), then A is banned and B is next."""
    agent, _, _ = _setup({}, hold_fallback=hold)
    monkeypatch.setattr(agent.map, "frontiers", lambda: [_Frontier(1.2, 0.0), _Frontier(0.0, 1.5)])

    def at(x: float, y: float) -> Any:
        return type("Obs", (), {"pose": Pose(x, y, 0.0)})()

    assert agent._fallback_goal(at(0.0, 0.0)) == (1.2, 0.0)
    assert agent._fallback_goal(at(0.0, 0.5)) == ((1.2, 0.0) if hold else (0.0, 1.5))
    agent._drop_fallback(True)
    assert agent._fallback_goal(at(0.0, 0.0)) == ((0.0, 1.5) if hold else (1.2, 0.0))
    assert agent._banned == ([(1.2, 0.0)] if hold else [])


@pytest.mark.parametrize("hold", [False, True])
def test_a_frontier_nearer_than_the_minimum_is_a_fallback_only_when_nothing_else_is(
    hold: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """In a small room whose only frontier is 0.5 m away the plain fallback has no goal (the
    agent turns in place); ``hold_fallback`` goes there. (The map's clusters only:
    ``fallback_frontiers``, which looks at the real map's small clusters, has its own test.)"""
    agent, _, _ = _setup({}, hold_fallback=hold, fallback_frontiers=False)
    monkeypatch.setattr(agent.map, "frontiers", lambda: [_Frontier(0.5, 0.0)])
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) == ((0.5, 0.0) if hold else None)
    monkeypatch.setattr(agent.map, "frontiers", lambda: [_Frontier(0.5, 0.0), _Frontier(3, 0)])
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) == (3, 0)


@pytest.mark.parametrize("lift", [False, True])
def test_bans_are_lifted_when_every_frontier_is_banned(
    lift: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Both frontiers lie near banned goals given up from an earlier spot: without
    ``lift_bans`` the agent has no fallback goal (it turns in place for the rest of the
    episode); with it those bans are cleared and the nearest frontier is the goal. A goal
    reached stays banned (choosing it again would reach it again at once), and a frontier
    that is not banned is chosen without lifting anything. (The map's clusters only, as
    above.)"""
    agent, _, _ = _setup({}, lift_bans=lift, fallback_frontiers=False)
    monkeypatch.setattr(agent.map, "frontiers", lambda: [_Frontier(3.0, 0.0), _Frontier(0, 2.0)])
    agent._banned = [(3.1, 0.0), (0.0, 2.2)]
    agent._given_up = [(3.1, 0.0), (0.0, 2.2)]
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) == ((0, 2.0) if lift else None)
    assert agent._banned == ([] if lift else [(3.1, 0.0), (0.0, 2.2)])
    agent._banned = [(3.1, 0.0), (0.0, 2.2)]
    agent._given_up = [(3.1, 0.0)]  # the second was reached
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) == ((3.0, 0.0) if lift else None)
    assert agent._banned == ([(0.0, 2.2)] if lift else [(3.1, 0.0), (0.0, 2.2)])
    agent._banned, agent._given_up = [(3.1, 0.0), (0.0, 2.2)], []  # both reached
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) is None
    agent._banned = agent._given_up = [(3.1, 0.0)]
    assert agent._nearest_frontier(Pose(0.0, 0.0, 0.0)) == (0, 2.0)
    assert agent._banned == [(3.1, 0.0)]


@pytest.mark.parametrize("on", [False, True])
def test_an_agent_whose_map_keeps_no_frontier_walks_to_a_small_one(on: bool) -> None:
    """A frontier size that no cluster reaches (``map.frontier_min_cells``): no landmark and
    no kept frontier, so the decision has no goal. Without ``fallback_frontiers`` the agent
    turns in place for the rest of the episode (as in a Gibson room whose only way out the
    map showed as a frontier of a few cells); with it, it walks to the nearest cluster of any
    size and explores."""
    blind = {"p_max": 1e-9, "false_positive_rate": 0.0}  # nothing detected: it only searches
    agent, sim, episode = _setup(
        {}, map={"frontier_min_cells": 100_000}, fallback_frontiers=on, detector=blind
    )
    acts = _actions(agent, sim, episode, 40)
    moved = sum(p.distance_to(q) for p, q in zip(sim.path, sim.path[1:], strict=False))
    if on:
        assert acts.count(Action.MOVE_FORWARD) >= 4 and moved >= 1.0
    else:
        assert set(acts) == {Action.TURN_LEFT} and moved == 0.0


@pytest.mark.parametrize("pocket_m2", [0.0, 3.0])
def test_the_map_measures_pockets_only_when_broad_search_reads_them(pocket_m2: float) -> None:
    """``policy.search.pocket_m2`` turns on the map's ``frontier_pockets``: the landmarks of
    a build then carry the measured unknown beyond their frontiers (finite or ``inf``);
    off, none is measured and every frontier landmark counts as open."""
    agent, sim, episode = _setup({"pocket_m2": pocket_m2})
    assert agent.map.config.frontier_pockets == bool(pocket_m2)
    _actions(agent, sim, episode, SPIN + 2)
    graph = agent.map.rebuild_landmarks()
    fronts = [lm for lm in graph.landmarks() if lm.is_frontier]
    assert fronts
    if pocket_m2:
        assert all(lm.unknown_m2 > 0.0 for lm in fronts)
    else:
        assert all(lm.unknown_m2 == float("inf") for lm in fronts)
