"""Agents by name, for the CLI and the runner."""

from __future__ import annotations

from collections.abc import Callable

from cognav.agents.base import Agent
from cognav.core.errors import SpecError
from cognav.sim.env import Simulator

AgentFactory = Callable[[Simulator, int], Agent]


def _random(sim: Simulator, seed: int) -> Agent:
    from cognav.agents.random_agent import RandomAgent

    return RandomAgent(seed=seed)


def _oracle(sim: Simulator, seed: int) -> Agent:
    from cognav.agents.oracle import OracleAgent

    return OracleAgent(sim)


def _fbe(sim: Simulator, seed: int) -> Agent:
    from cognav.agents.fbe import FBEAgent
    from cognav.perception.sim_detector import SimDetector

    detector = SimDetector({i.id: i.category for i in sim.scene.instances}, seed=seed)
    return FBEAgent(detector, seed=seed)


#: name -> (factory, privileged?, one-line description)
AGENTS: dict[str, tuple[AgentFactory, bool, str]] = {
    "random": (_random, False, "uniformly random moves; never stops early"),
    "fbe": (_fbe, False, "frontier exploration, approach the first detection, stop"),
    "oracle": (_oracle, True, "privileged shortest-path follower (validates the world)"),
}


def agent_names() -> list[str]:
    return sorted(AGENTS)


def make_agent(name: str, sim: Simulator, seed: int = 0) -> Agent:
    """Build the agent ``name`` for one simulator (one scene).

    Raises:
        SpecError: for an unknown agent name.
    """
    if name not in AGENTS:
        raise SpecError(f"unknown agent {name!r}; available: {', '.join(agent_names())}")
    return AGENTS[name][0](sim, seed)
