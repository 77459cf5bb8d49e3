"""The seams between an environment, the agents and the evaluation.

* :class:`Env`: what the runner drives — ``reset(episode)``, ``step(action)``, ``done``,
  ``result()``. The embedded :class:`~cognav.sim.env.Simulator` implements it; adapters to
  other worlds (habitat-lab, a robot) implement the same few members.
* :class:`GroundTruth`: what only privileged agents (the oracle) and the *simulated*
  detector may see — the instance-id → category table, the instance buffer of the last
  frame, the geodesic field to a category's view points and the true kinematics. It is
  handed to them explicitly; ordinary agents are built without it.

The observations an :class:`Env` returns carry no ground truth (``instance_ids`` is None);
the simulated detector reads the instance buffer through :meth:`GroundTruth.instance_ids`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from cognav.core.types import Action, IntArray, Observation, Pose

if TYPE_CHECKING:
    from cognav.sim.episodes import Episode
    from cognav.sim.geodesic import GoalDistance
    from cognav.sim.measures import EpisodeResult


@runtime_checkable
class Env(Protocol):
    """One world in which ObjectNav episodes run, one at a time.

    ``reset(episode)`` starts an episode and returns the first observation; ``step(action)``
    applies one action and returns the next; ``done`` tells whether the episode has ended
    (STOP called or the step budget spent); ``result()`` gives its measures (final once
    ``done``). ``scene_name`` names the world, ``max_steps`` is the step budget, ``steps``,
    ``collisions`` and ``path`` (poses, the start first) describe the episode so far.
    """

    @property
    def scene_name(self) -> str: ...

    @property
    def max_steps(self) -> int: ...

    @property
    def steps(self) -> int: ...

    @property
    def collisions(self) -> int: ...

    @property
    def path(self) -> list[Pose]: ...

    @property
    def done(self) -> bool: ...

    def reset(self, episode: Episode) -> Observation: ...

    def step(self, action: Action | str) -> Observation: ...

    def result(self) -> EpisodeResult: ...

    def distance_to_goal(self) -> float:
        """DistanceToGoal (m) of the current pose; ``inf`` when unreachable."""
        ...


@runtime_checkable
class GroundTruth(Protocol):
    """Privileged knowledge of one world (see the module docstring).

    ``instance_categories()``: instance id → canonical category. ``instance_ids()``: the
    int32 (H, W) instance buffer of the last observation (0 = no object), None before the
    first one. ``goal_distance(category)``: the geodesic field (m) to the category's view
    points. ``forward(pose)``: where one forward step from ``pose`` ends with the world's own
    collision rule. ``turn_angle`` (rad) and ``success_distance`` (m): the task's settings.
    """

    @property
    def turn_angle(self) -> float: ...

    @property
    def success_distance(self) -> float: ...

    def instance_categories(self) -> Mapping[int, str]: ...

    def instance_ids(self) -> IntArray | None: ...

    def goal_distance(self, category: str) -> GoalDistance: ...

    def forward(self, pose: Pose) -> Pose: ...
