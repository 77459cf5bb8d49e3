"""Agents by name, for the CLI and the runner.

A factory takes the simulator of one scene (privileged agents use it; the others only read
the instance-id -> category table that the simulated detector needs), the run's seed and
:class:`AgentOptions` (the CLI's ``--engine`` and ``--llm-*`` settings).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cognav.agents.base import Agent
from cognav.core.errors import SpecError
from cognav.sim.env import Simulator


@dataclass(frozen=True)
class AgentOptions:
    """``engine``: the CogNav transition engine (``evidence`` or ``llm``); ``llm``: LLM
    settings (keys of :class:`cognav.reasoning.llm.config.LLMConfig`) for the ``llm``
    engine; ``scorer``: commonsense scores for the policy — ``embedded`` (Gemma 3 270M PMI
    scores shipped with the package, or computed live when the local model is installed),
    ``prior`` (a hand-written co-occurrence table) or ``llm`` (live scoring through the
    ``llm`` client); ``policy``: extra :class:`cognav.reasoning.policy.PolicyConfig` fields
    (e.g. ``enabled_states``); ``prompts``: :class:`cognav.reasoning.prompts.PromptOptions`
    fields or an ablation name under ``"ablation"``; ``vlm``: settings of an
    OpenAI-compatible vision model (LLMConfig keys) answering the scene graph's Set-of-Mark
    relation and merge queries (empty: geometric defaults)."""

    engine: str = "evidence"
    llm: dict[str, Any] = field(default_factory=dict)
    scorer: str = "embedded"
    policy: dict[str, Any] = field(default_factory=dict)
    prompts: dict[str, Any] = field(default_factory=dict)
    vlm: dict[str, Any] = field(default_factory=dict)


AgentFactory = Callable[[Simulator, int, AgentOptions], Agent]


def _random(sim: Simulator, seed: int, options: AgentOptions) -> Agent:
    from cognav.agents.random_agent import RandomAgent

    return RandomAgent(seed=seed)


def _oracle(sim: Simulator, seed: int, options: AgentOptions) -> Agent:
    from cognav.agents.oracle import OracleAgent

    return OracleAgent(sim)


def _sim_detector(sim: Simulator, seed: int) -> Any:
    from cognav.perception.sim_detector import SimDetector

    return SimDetector({i.id: i.category for i in sim.scene.instances}, seed=seed)


def _fbe(sim: Simulator, seed: int, options: AgentOptions) -> Agent:
    from cognav.agents.fbe import FBEAgent

    return FBEAgent(_sim_detector(sim, seed), seed=seed)


def _cognav(sim: Simulator, seed: int, options: AgentOptions) -> Agent:
    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.mapping.cognitive_map import CognitiveMap
    from cognav.reasoning.factory import build_policy, build_refiner

    refiner = build_refiner(options.vlm) if options.vlm else None
    return CogNavAgent(
        _sim_detector(sim, seed),
        build_policy(options),
        seed=seed,
        cognitive_map=CognitiveMap(refiner=refiner) if refiner is not None else None,
        refiner=refiner,
    )


#: name -> (factory, privileged?, one-line description)
AGENTS: dict[str, tuple[AgentFactory, bool, str]] = {
    "cognav": (_cognav, False, "CogNav: cognitive map + five-state policy"),
    "fbe": (_fbe, False, "frontier exploration, approach the first detection, stop"),
    "oracle": (_oracle, True, "privileged shortest-path follower (validates the world)"),
    "random": (_random, False, "uniformly random moves; never stops early"),
}


def agent_names() -> list[str]:
    return sorted(AGENTS)


def check_agent(name: str) -> None:
    """Raise SpecError for an unknown agent name."""
    if name not in AGENTS:
        raise SpecError(f"unknown agent {name!r}; available: {', '.join(agent_names())}")


def make_agent(
    name: str, sim: Simulator, seed: int = 0, options: AgentOptions | None = None
) -> Agent:
    """Build the agent ``name`` for one simulator (one scene).

    Raises:
        SpecError: for an unknown agent name.
        CognavError: for bad options (they name the field).
    """
    check_agent(name)
    return AGENTS[name][0](sim, seed, options or AgentOptions())
