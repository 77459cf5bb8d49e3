"""The :class:`Agent` protocol: ``reset(episode_info)`` then ``act(observation)`` per step."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from cognav.core.types import Action, EpisodeInfo, Observation


@runtime_checkable
class Agent(Protocol):
    """An ObjectNav agent. It sees only :class:`EpisodeInfo` (the target category) and
    observations; privileged agents (the oracle) are handed the simulator explicitly."""

    def reset(self, episode_info: EpisodeInfo) -> None:
        """Forget the last episode and start one looking for ``episode_info.object_category``."""
        ...

    def act(self, observation: Observation) -> Action:
        """The next action for this observation."""
        ...
