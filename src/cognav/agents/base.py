"""The :class:`Agent` protocol: ``reset(episode_info)`` then ``act(observation)`` per step.

What the runner and the report may ask of an agent beyond that is a small optional protocol
each, checked with ``isinstance`` (they are runtime-checkable), never by reaching into an
agent's attributes:

* :class:`Traced`: ``trace()`` — a JSON-safe record of the episode (decisions, states,
  timings) written to ``trace.json``;
* :class:`Mapped`: ``map_picture(path)`` — an RGB picture of the agent's own map, and
  ``decision_steps()`` — the steps at which it decided (map pictures are taken there; None
  for an agent without decisions);
* :class:`UsesLLM`: ``llm_usage()`` — LLM calls and tokens of the current episode, and
  ``llm_latency_s()`` — seconds spent waiting for LLM answers since the client was built;
* :class:`Detecting`: ``last_detections`` — what its detector reported for the last frame
  (the failure analysis asks whether the target was ever detected);
* :class:`Candidating`: ``target_candidates()`` — world (x, y) of the objects it has
  mapped as the target so far (the failure analysis asks whether one lay on a true target).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from cognav.core.types import Action, ByteArray, Detection, EpisodeInfo, Observation, Pose


@runtime_checkable
class Agent(Protocol):
    """An ObjectNav agent. It sees only :class:`EpisodeInfo` (the target category) and
    observations; privileged agents (the oracle) are handed the world's ground truth
    explicitly when they are built."""

    def reset(self, episode_info: EpisodeInfo) -> None:
        """Forget the last episode and start one looking for ``episode_info.object_category``."""
        ...

    def act(self, observation: Observation) -> Action:
        """The next action for this observation."""
        ...


@runtime_checkable
class Traced(Protocol):
    """An agent that keeps a JSON-safe trace of its episode."""

    def trace(self) -> dict[str, Any]:
        """The current episode's trace (decisions, states per step, timings)."""
        ...


@runtime_checkable
class Mapped(Protocol):
    """An agent with a map worth drawing."""

    def map_picture(self, path: Sequence[Pose], target_px: int = 480) -> ByteArray:
        """uint8 (H, W, 3) RGB picture of the agent's map (world y up) with ``path`` drawn;
        about ``target_px`` pixels on its longer side."""
        ...

    def decision_steps(self) -> list[int] | None:
        """Steps (observation indices) at which the agent took a decision, in order; None
        for an agent that takes no decisions (its map is drawn on a fixed schedule)."""
        ...


@runtime_checkable
class UsesLLM(Protocol):
    """An agent whose decisions may call a language model."""

    def llm_usage(self) -> dict[str, int]:
        """``llm_calls``, ``llm_prompt_tokens``, ``llm_completion_tokens`` this episode."""
        ...

    def llm_latency_s(self) -> float:
        """Seconds spent waiting for LLM answers since the agent's client was built."""
        ...


@runtime_checkable
class Detecting(Protocol):
    """An agent that runs a detector; ``last_detections`` is its output for the last frame."""

    @property
    def last_detections(self) -> Sequence[Detection]: ...


@runtime_checkable
class Candidating(Protocol):
    """An agent that maps objects it takes for the target."""

    def target_candidates(self) -> list[tuple[float, float]]:
        """World (x, y) metres of every mapped object labelled with the target category."""
        ...
