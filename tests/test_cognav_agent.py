"""The CogNav agent's behaviour on generated houses (not its speed).

The verification check: with the evidence engine and the *noisy* default simulated detector
(misses, persistent label confusions, anchored hallucinations), CogNav stops at a wrong
object less often than the ``fbe`` baseline (frontier exploration that stops at its first
detection above its tuned score threshold), over a fixed set of generated episodes. Both
agents come from the registry, exactly as ``cognav run`` builds them, and see through a
small 160 x 120 camera (the simulated detector scales its pixel thresholds to the image
size).

Measured on this set (procedural houses 0-4, three episodes each, ``sample_episodes(scene,
3, seed=0)``, agent seed 0, the detector calibrated in docs/perception.md): CogNav 8/15
successes with 2 stops at a wrong object, fbe 9/15 with 5 (fbe at threshold 0: 8/15 with
7). Success rates are not compared here: on these 15 episodes CogNav does not find more
targets than fbe (the README's *Results* measure both on real houses).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import pytest

from cognav.agents.base import Agent
from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Action, Camera, EpisodeInfo, Observation
from cognav.eval.episode import EpisodeRecord, EpisodeRun, run_episode
from cognav.reasoning.prompts import STATES
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes

CAMERA = Camera(width=160, height=120)
HOUSES = (0, 1, 2, 3, 4)
EPISODES_PER_HOUSE = 3


@dataclass
class Run:
    """One episode of one agent: the runner's record and path, the agent and its actions."""

    episode: Episode
    run: EpisodeRun
    agent: Agent
    actions: list[Action]

    @property
    def record(self) -> EpisodeRecord:
        return self.run.record


class _Recording:
    """Wraps an agent and keeps the actions it returned."""

    def __init__(self, agent: Agent) -> None:
        self.agent = agent
        self.actions: list[Action] = []

    def reset(self, episode_info: EpisodeInfo) -> None:
        self.actions = []
        self.agent.reset(episode_info)

    def act(self, observation: Observation) -> Action:
        a = self.agent.act(observation)
        self.actions.append(a)
        return a


def _run(sim: Simulator, name: str, ep: Episode, options: dict[str, Any] | None = None) -> Run:
    agent = spec_from_mapping({"agent": name, **(options or {})}).build(BuildContext(0, sim))
    rec = _Recording(agent)
    run = run_episode(sim, rec, ep, name, 0)
    return Run(ep, run, agent, rec.actions)


@pytest.fixture(scope="module")
def runs() -> dict[str, list[Run]]:
    """Both agents on the fixed episode set (one simulator per house)."""
    out: dict[str, list[Run]] = {"cognav": [], "fbe": []}
    for seed in HOUSES:
        scene = generate_house(seed)
        sim = Simulator(scene, SimConfig(camera=CAMERA))
        for ep in sample_episodes(scene, EPISODES_PER_HOUSE, seed=0):
            for name in out:
                out[name].append(_run(sim, name, ep))
    return out


def _success_rate(runs: list[Run]) -> float:
    return sum(r.record.success for r in runs) / len(runs)


def _table(runs: dict[str, list[Run]]) -> str:
    lines = []
    for name, rs in runs.items():
        cells = " ".join(
            f"{r.episode.episode_id}:{int(r.record.success)}/{r.record.steps}" for r in rs
        )
        lines.append(f"{name} SR {_success_rate(rs):.2f}: {cells}")
    return "\n".join(lines)


# ------------------------------------------------------------ (a) fewer wrong stops than fbe


def test_cognav_stops_at_fewer_wrong_objects_than_fbe_with_the_noisy_detector(
    runs: dict[str, list[Run]],
) -> None:
    cognav, fbe = runs["cognav"], runs["fbe"]
    assert len(cognav) == len(fbe) == len(HOUSES) * EPISODES_PER_HOUSE
    assert [r.episode.episode_id for r in cognav] == [r.episode.episode_id for r in fbe]

    def wrong_stops(rs: list[Run]) -> int:
        return sum(r.record.called_stop and not r.record.success for r in rs)

    assert wrong_stops(fbe) > 0  # the detector's errors do reach a naive stop rule
    assert wrong_stops(cognav) < wrong_stops(fbe), _table(runs)


def test_cognav_successes_are_real_stops(runs: dict[str, list[Run]]) -> None:
    for r in runs["cognav"]:
        if r.record.success:
            assert r.record.called_stop
            assert r.record.distance_to_goal is not None
            assert r.record.distance_to_goal <= 0.1 + 1e-6


# --------------------------------------------------------------------------- (b) the trace


def test_the_trace_has_per_step_states_and_decisions(runs: dict[str, list[Run]]) -> None:
    for r in runs["cognav"]:
        agent = r.agent
        assert isinstance(agent, CogNavAgent)
        trace = agent.trace()
        json.dumps(trace)  # the trace is written to files as it is
        assert trace["target"] == r.episode.object_category
        states = trace["states"]
        assert len(states) == r.record.steps == len(r.actions)
        assert set(states) <= set(STATES)
        decisions = trace["decisions"]
        assert decisions
        steps = [d["step"] for d in decisions]
        assert steps == sorted(steps) and steps[0] >= 0 and steps[-1] < r.record.steps
        for d in decisions:
            assert d["state"] in STATES and d["engine"] == "evidence" and not d["fallback"]
            assert set(d["candidates"]) == set(STATES)
            assert d["reason"]
            if d["landmark"] is not None:
                assert d["landmark"] in d["candidates"][d["state"]]
        # decisions are taken every K steps (or sooner, on arrival): never a long silence
        k = agent.policy.config.decide_every
        spin = round(360 / agent.config.planner.turn_angle)
        gaps = [b - a for a, b in zip([spin, *steps], [*steps, r.record.steps], strict=True)]
        assert max(gaps) <= k + 1
        # the state of a step is the state of the last decision taken by then
        for d, nxt in zip(decisions, [*steps[1:], r.record.steps], strict=True):
            assert set(states[d["step"] : nxt]) <= {d["state"]}
        assert trace["timings_s"]["detection"] >= 0.0


def test_the_states_follow_the_evidence(runs: dict[str, list[Run]]) -> None:
    """Search first; the stop state only once a target candidate is mapped."""
    seen_states: set[str] = set()
    for r in runs["cognav"]:
        agent = r.agent
        assert isinstance(agent, CogNavAgent)
        states = agent.states
        seen_states |= set(states)
        assert states[0] == "BS"  # nothing is known at the start
        for d in agent.decisions:
            if d.state in ("OT", "CV", "TC"):
                assert d.instance is not None
            else:
                assert d.instance is None
    assert {"BS", "OT", "TC"} <= seen_states  # the set exercises the states


# --------------------------------------------------------------------------- (c) determinism


def test_the_same_seed_gives_the_same_path() -> None:
    scene = generate_house(1)
    sim = Simulator(scene, SimConfig(camera=CAMERA))
    ep = sample_episodes(scene, 3, seed=0)[1]
    a = _run(sim, "cognav", ep)
    b = _run(sim, "cognav", ep)
    assert a.run.path == b.run.path
    assert a.actions == b.actions
    assert a.record.success == b.record.success and a.record.steps == b.record.steps
    assert isinstance(a.agent, CogNavAgent) and isinstance(b.agent, CogNavAgent)
    ta, tb = a.agent.trace(), b.agent.trace()
    assert ta["states"] == tb["states"] and ta["decisions"] == tb["decisions"]


# --------------------------------------------------------------------------- (d) stopping


def test_cognav_stops_only_in_the_stopping_state(runs: dict[str, list[Run]]) -> None:
    stops = 0
    for r in runs["cognav"]:
        agent = r.agent
        assert isinstance(agent, CogNavAgent)
        stop_state = agent.policy.config.stop_state
        assert stop_state == "TC"
        for action, state in zip(r.actions, agent.states, strict=True):
            if action == Action.STOP:
                stops += 1
                assert state == stop_state
        if r.record.called_stop:
            assert r.actions[-1] == Action.STOP
            last = agent.decisions[-1]
            assert last.state == stop_state and last.goal_is_instance
            assert last.instance is not None
    assert stops > 0


def test_with_bs_and_ot_only_the_agent_stops_in_ot() -> None:
    scene = generate_house(2)
    sim = Simulator(scene, SimConfig(camera=CAMERA, max_steps=200))
    # An episode that ends with a stop in 200 steps; perfect labels, so that the states (not
    # the detector's noise model, whose calibration may change) decide how it ends.
    ep = sample_episodes(scene, 1, seed=2)[0]
    options = {"policy": {"enabled_states": ["BS", "OT"]}, "detector": {"kind": "gt"}}
    r = _run(sim, "cognav", ep, options)
    agent = r.agent
    assert isinstance(agent, CogNavAgent)
    assert set(agent.states) <= {"BS", "OT"}
    assert r.record.called_stop
    assert agent.states[-1] == "OT" == agent.policy.config.stop_state
    assert r.actions.count(Action.STOP) == 1 and r.actions[-1] == Action.STOP
