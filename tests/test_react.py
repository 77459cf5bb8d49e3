"""``policy.react``: CogNav decides at once when a target candidate appears (or is lost, or
becomes confirmed) rather than at the next of every ``decide_every`` steps."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.types import Camera, Detection, EpisodeInfo, Observation
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes


class _From:
    """Reports one confident detection of ``label`` in every frame from step ``first`` on."""

    def __init__(self, label: str, first: int) -> None:
        self.label, self.first = label, first

    def reset(self, *args: Any, **kwargs: Any) -> None:
        return None

    def detect(self, obs: Observation) -> list[Detection]:
        if obs.step < self.first:
            return []
        mask = np.zeros(obs.depth.shape, dtype=np.bool_)
        mask[45:75, 70:90] = True
        return [Detection(mask, self.label, 0.95)]


def _run(react: bool, steps: int = 9, first: int = 3) -> tuple[CogNavAgent, int | None]:
    """The agent after ``steps`` steps, and the first step after whose map update the
    evidence engine had a candidate."""
    sim = Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))
    spec = spec_from_mapping({"agent": "cognav", "initial_spin": False, "policy": {"react": react}})
    agent = spec.build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    agent.detector = _From(ep.object_category, first)  # type: ignore[assignment]
    seen: int | None = None
    for _ in range(steps):
        step = obs.step
        obs = sim.step(agent.act(obs))
        if seen is None and agent.policy.evidence_key(agent.map, ep.object_category)[0]:
            seen = step
    return agent, seen


def _target_decisions(agent: CogNavAgent) -> list[int]:
    return [d.step for d in agent.decisions if d.state in ("OT", "CV", "TC")]


@pytest.mark.parametrize("first", [1, 3])
def test_a_new_candidate_is_acted_on_at_once(first: int) -> None:
    on, seen = _run(react=True, first=first)
    assert seen is not None and first <= seen < 9, "the detections should map a candidate"
    assert _target_decisions(on)[:1] == [seen]  # decided in the step the candidate appeared
    off, seen_off = _run(react=False, first=first)
    assert seen_off == seen
    assert _target_decisions(off) == []  # nothing until the next of every 10 steps


def test_a_lasting_candidate_does_not_retrigger_every_step() -> None:
    agent, _ = _run(react=True, steps=9, first=1)
    reactive = [d.step for d in agent.decisions if 0 < d.step < 9]
    assert 1 <= len(reactive) <= 3  # its appearance, at most its confirmation, an arrival
