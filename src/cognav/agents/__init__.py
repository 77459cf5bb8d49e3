"""Agents: the :class:`Agent` protocol, reference agents, and the name registry."""

from cognav.agents.base import Agent
from cognav.agents.registry import AGENTS, agent_names, make_agent

__all__ = ["AGENTS", "Agent", "agent_names", "make_agent"]
