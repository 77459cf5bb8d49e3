"""Agents: the :class:`Agent` protocol (and its optional parts), the reference agents, and
their typed specs (:mod:`cognav.agents.specs`), the one place that builds them."""

from cognav.agents.base import Agent, Detecting, Mapped, Traced, UsesLLM
from cognav.agents.specs import (
    AGENT_SPECS,
    AgentSpec,
    BuildContext,
    agent_names,
    check_agent,
    spec_from_mapping,
)

__all__ = [
    "AGENT_SPECS",
    "Agent",
    "AgentSpec",
    "BuildContext",
    "Detecting",
    "Mapped",
    "Traced",
    "UsesLLM",
    "agent_names",
    "check_agent",
    "spec_from_mapping",
]
