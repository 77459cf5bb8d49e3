"""The fbe baseline: frontier exploration, approach the first detection, stop."""

from __future__ import annotations

import numpy as np

from cognav.agents.fbe import FBEAgent, FBEConfig
from cognav.core import Action, Camera, EpisodeInfo
from cognav.eval.episode import run_episode
from cognav.perception.sim_detector import SimDetector, SimDetectorConfig
from cognav.planning.fmm_planner import PlannerConfig
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes

#: A detector that sees every visible instance with its true label and never hallucinates.
PERFECT = SimDetectorConfig(
    p_max=1.0, area_scale_px=1e-6, near_range_m=100.0, confusions={}, false_positive_rate=0.0
)


def _agent(sim: Simulator, config: SimDetectorConfig | None = None) -> FBEAgent:
    # The defaults (10 frontier cells, fallback frontiers on), spelled out for these tests'
    # small cameras (160x120, 320x240), whose frontiers break into small clusters.
    cfg = FBEConfig(min_frontier_cells=10, fallback_frontiers=True)
    return FBEAgent(SimDetector.from_truth(sim, config=config, seed=0), cfg, seed=0)


#: A detector that never detects anything (and never hallucinates): fbe only explores.
BLIND = SimDetectorConfig(p_max=1e-9, false_positive_rate=0.0)


def _explore(
    sim: Simulator, agent: FBEAgent, ep: Episode, steps: int
) -> tuple[list[Action], float]:
    """Run ``agent`` for ``steps`` steps of ``ep``: its actions and the path length (m)."""
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    actions = []
    for _ in range(steps):
        a = agent.act(obs)
        actions.append(a)
        obs = sim.step(a)
    moved = sum(p.distance_to(q) for p, q in zip(sim.path, sim.path[1:], strict=False))
    return actions, moved


def test_fbe_finds_its_target_in_a_small_generated_house() -> None:
    scene = generate_house(3, n_rooms=4)
    sim = Simulator(scene, SimConfig(camera=Camera(width=320, height=240)))
    records = [
        run_episode(sim, _agent(sim, PERFECT), ep, "fbe", 0).record
        for ep in sample_episodes(scene, 3, seed=1)
    ]
    assert sum(r.success for r in records) >= 2, records
    assert all(r.called_stop for r in records if r.success)


def test_fbe_explores_before_it_sees_anything() -> None:
    scene = generate_house(5)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120)))
    ep = sample_episodes(scene, 1, seed=0)[0]
    agent = _agent(sim, BLIND)
    actions, moved = _explore(sim, agent, ep, 60)
    assert actions[:12] == [Action.TURN_LEFT] * 12  # the initial spin
    assert Action.MOVE_FORWARD in actions[12:]
    assert Action.STOP not in actions  # nothing detected, nothing to stop at
    assert agent.map.explored.sum() > 0 and agent.state == "explore"
    assert moved > 2.0


def test_fbe_is_deterministic_for_a_seed() -> None:
    scene = generate_house(4, n_rooms=3)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120)))
    ep = sample_episodes(scene, 1, seed=2)[0]
    a = run_episode(sim, _agent(sim), ep, "fbe", 0)
    b = run_episode(sim, _agent(sim), ep, "fbe", 0)
    assert a.path == b.path
    assert a.record.success == b.record.success


def test_fbe_falls_back_to_small_frontiers_rather_than_turning_in_place() -> None:
    """With a frontier size that no cluster reaches after the first look-around, fbe without
    ``fallback_frontiers`` turns in place for the rest of the episode; with it, it goes to
    the nearest smaller frontier and explores."""
    scene = generate_house(5)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120)))
    ep = sample_episodes(scene, 1, seed=0)[0]
    moved = {}
    for fallback in (False, True):
        cfg = FBEConfig(min_frontier_cells=100_000, fallback_frontiers=fallback)
        agent = FBEAgent(SimDetector.from_truth(sim, config=BLIND, seed=0), cfg, seed=0)
        actions, moved[fallback] = _explore(sim, agent, ep, 60)
        if not fallback:
            assert set(actions) == {Action.TURN_LEFT}  # nothing big enough: it only turns
    assert moved[False] == 0.0
    assert moved[True] > 2.0


def test_fbe_plans_with_its_own_margin_settings_unless_told() -> None:
    """configs/sweep_margin_detour19.yaml's winners: fbe's planner grows obstacles by a
    0.05 m margin and never drops it at doorways, also when a mapping sets other planner
    fields; CogNav's drops it where it lengthens a path by more than 2 m."""
    from cognav.agents.specs import spec_from_mapping

    def margins(cfg: PlannerConfig) -> tuple[float, float | None]:
        return cfg.safety_margin, cfg.margin_detour_m

    assert margins(FBEConfig().planner) == (0.05, None)
    assert margins(FBEConfig.model_validate({"planner": {"stall_window": 10}}).planner) == (
        0.05,
        None,
    )
    told = FBEConfig.model_validate({"planner": {"safety_margin": 0.0, "margin_detour_m": 1.0}})
    assert margins(told.planner) == (0.0, 1.0)
    fbe = spec_from_mapping({"agent": "fbe", "planner": {"goal_clearance": False}})
    assert margins(fbe.planner) == (0.05, None)  # type: ignore[attr-defined]
    assert margins(spec_from_mapping({"agent": "cognav"}).planner) == (0.05, 2.0)  # type: ignore[attr-defined]
    sim = Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))
    agent = FBEAgent(SimDetector.from_truth(sim, config=PERFECT, seed=0), seed=0)
    assert margins(agent.planner.config) == (0.05, None)


def test_fbe_lifts_its_bans_when_every_frontier_is_banned() -> None:
    """After the look-around every frontier goal is banned (as if each had been given up):
    without ``lift_bans`` fbe turns in place from then on; with it the bans are cleared
    and it explores again. Bans of goals reached are never lifted."""
    scene = generate_house(5)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120)))
    ep = sample_episodes(scene, 1, seed=0)[0]
    moved = {}
    for lift in (False, True):
        agent = FBEAgent(
            SimDetector.from_truth(sim, config=BLIND, seed=0), FBEConfig(lift_bans=lift), seed=0
        )
        obs = sim.reset(ep)
        agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
        for _ in range(12):  # the initial spin maps the surroundings
            obs = sim.step(agent.act(obs))
        rows = [agent.map.frame.to_world(r, c) for r, c in np.argwhere(agent.map.explored)]
        agent._banned = [(float(x), float(y)) for x, y in rows[::7]]  # near every frontier
        agent._given_up = list(agent._banned)  # as if each had been given up
        start = len(sim.path)
        actions = []
        for _ in range(40):
            a = agent.act(obs)
            actions.append(a)
            obs = sim.step(a)
        path = sim.path[start - 1 :]
        moved[lift] = sum(p.distance_to(q) for p, q in zip(path, path[1:], strict=False))
        if not lift:
            assert set(actions) == {Action.TURN_LEFT}
    assert moved[False] == 0.0
    assert moved[True] > 1.0
    reached = FBEAgent(SimDetector.from_truth(sim, config=BLIND, seed=0), FBEConfig(), seed=0)
    obs = sim.reset(ep)
    reached.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    for _ in range(12):
        obs = sim.step(reached.act(obs))
    rows = [reached.map.frame.to_world(r, c) for r, c in np.argwhere(reached.map.explored)]
    reached._banned = [(float(x), float(y)) for x, y in rows[::7]]  # all reached, none given up
    assert {reached.act(obs) for _ in range(5)} == {Action.TURN_LEFT}


def test_fbe_counts_the_turn_to_a_frontier_when_told() -> None:
    """A walled corridor along x, open at both ends: the west end 2 m behind the agent, the
    east end 2.5 m ahead. By distance alone fbe goes west; with ``turn_m_per_rad`` 0.48 the
    half turn (1.5 m's worth) sends it east."""
    from types import SimpleNamespace

    from cognav.core.types import Pose

    pose = Pose(0.0, 0.0, 0.0)
    goals = {}
    for m_per_rad in (0.0, 0.48):
        agent = FBEAgent(None, FBEConfig(turn_m_per_rad=m_per_rad), seed=0)  # type: ignore[arg-type]
        m = agent.map
        m.reset(pose)
        fr = m.frame
        for x in np.arange(-2.0, 2.5, fr.resolution / 2):
            for y in np.arange(-0.3, 0.3 + 1e-9, fr.resolution / 2):
                m.explored[fr.to_cell(float(x), float(y))] = True
            for y in (-0.4, 0.4):
                m.obstacle[fr.to_cell(float(x), y)] = True
                m.explored[fr.to_cell(float(x), y)] = True
        m._touch(*m.crop_box())  # the layers were written directly
        goals[m_per_rad] = agent._nearest_frontier(SimpleNamespace(pose=pose))  # type: ignore[arg-type]
    west, east = goals[0.0], goals[0.48]
    assert west is not None and west[0] < -1.5
    assert east is not None and east[0] > 2.0
