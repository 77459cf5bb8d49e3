"""The embedded ObjectNav simulator: Habitat ObjectNav kinematics, rendering and measures.

``Simulator(scene).reset(episode)`` returns the first :class:`~cognav.core.types.Observation`;
``step(action)`` applies one of the six actions and returns the next one. The episode ends
when the agent calls ``stop`` or after ``max_steps`` actions; :meth:`Simulator.result` then
gives the measures (Success, SPL, SoftSPL, DistanceToGoal) of the configured measurement
protocol (:attr:`SimConfig.protocol`: habitat-lab's by default, or SemExp's; see
:mod:`cognav.sim.protocols`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from cognav.core.errors import CognavError
from cognav.core.types import Action, Camera, IntArray, Observation, Pose
from cognav.scenes.scene import Scene
from cognav.sim.episodes import Episode, validate_start
from cognav.sim.geodesic import GoalDistance
from cognav.sim.kinematics import step_forward
from cognav.sim.measures import EpisodeMeasures, EpisodeResult
from cognav.sim.protocols import (
    SEMEXP_INSIDE,
    check_protocol,
    check_scene,
    semexp_goal,
    semexp_navigation_goal,
)
from cognav.sim.render import Frame, RenderScene, prepare_scene, render


@dataclass(frozen=True)
class SimConfig:
    """Habitat ObjectNav (HM3D) task settings; lengths in metres, angles in degrees."""

    forward_step: float = 0.25
    turn_angle: float = 30.0
    tilt_angle: float = 30.0
    #: Camera tilt is clamped to +-this many degrees.
    max_tilt: float = 90.0
    max_steps: int = 500
    success_distance: float = 0.1
    view_point_radius: float = 1.0
    camera: Camera = field(default_factory=Camera)
    #: A blocked forward step slides along the wall (:mod:`cognav.sim.kinematics`).
    allow_sliding: bool = False
    #: Measurement protocol: ``habitat`` or ``semexp`` (:mod:`cognav.sim.protocols`; the
    #: suite settings turn sliding on with ``semexp`` unless told otherwise).
    protocol: str = "habitat"

    def __post_init__(self) -> None:
        check_protocol(self.protocol)


class Simulator:
    """One scene, many episodes. Not thread-safe; one per worker process.

    Implements both :class:`~cognav.sim.base.Env` (what the runner drives) and
    :class:`~cognav.sim.base.GroundTruth` (what only the oracle and the simulated detector
    are handed).

    Raises:
        CognavError: the protocol cannot measure this scene (``semexp`` on a scene that is not
            a SemExp map).
    """

    def __init__(self, scene: Scene, config: SimConfig | None = None) -> None:
        self.scene = scene
        self.config = config or SimConfig()
        check_scene(self.config.protocol, scene)
        self._render_scene: RenderScene = prepare_scene(scene)
        self._goal_fields: dict[str, GoalDistance] = {}
        self._measure_fields: dict[str, GoalDistance] = {}
        self._episode: Episode | None = None
        self._measures: EpisodeMeasures | None = None
        self.pose = Pose(0.0, 0.0, 0.0)
        self.tilt = 0.0
        self.steps = 0
        self.called_stop = False
        self.collisions = 0
        self.path: list[Pose] = []
        self._last_ids: IntArray | None = None
        self._categories: dict[int, str] = {i.id: i.category for i in scene.instances}

    # ------------------------------------------------------------- Env facts
    @property
    def scene_name(self) -> str:
        return self.scene.name

    @property
    def max_steps(self) -> int:
        return self.config.max_steps

    # ----------------------------------------------------------- GroundTruth
    @property
    def turn_angle(self) -> float:
        """The turn action's angle (rad)."""
        return math.radians(self.config.turn_angle)

    @property
    def success_distance(self) -> float:
        """Success radius (m) around :meth:`goal_distance`'s goal: the view points'
        ``success_distance`` (habitat), or :data:`~cognav.sim.protocols.SEMEXP_INSIDE`
        (semexp: the field is 0 inside the goal region)."""
        if self.config.protocol == "semexp":
            return SEMEXP_INSIDE
        return self.config.success_distance

    def instance_categories(self) -> Mapping[int, str]:
        """Instance id -> canonical category of every object in the scene."""
        return self._categories

    def instance_ids(self) -> IntArray | None:
        """The int32 (H, W) instance buffer of the last observation (None before reset)."""
        return self._last_ids

    def forward(self, pose: Pose) -> Pose:
        """Where one forward step from ``pose`` ends (the simulator's own rule, sliding when
        ``allow_sliding``)."""
        moved, _ = self._forward(pose)
        return moved

    def _forward(self, pose: Pose) -> tuple[Pose, bool]:
        cfg = self.config
        return step_forward(
            self.scene.navigable,
            self.scene.frame,
            pose,
            cfg.forward_step,
            slide=cfg.allow_sliding,
        )

    # ------------------------------------------------------------------ goals
    def goal_distance(self, category: str) -> GoalDistance:
        """The geodesic field on the navigable grid to the protocol's goal of ``category``
        (cached): the view points of every instance (habitat), or the navigable cells of the
        goal region (semexp, :func:`~cognav.sim.protocols.semexp_navigation_goal`)."""
        if category not in self._goal_fields:
            if self.config.protocol == "semexp":
                self._goal_fields[category] = semexp_navigation_goal(self.scene, category)
            else:
                self._goal_fields[category] = GoalDistance.build(
                    self.scene, category, radius=self.config.view_point_radius
                )
        return self._goal_fields[category]

    def measure_field(self, category: str) -> GoalDistance:
        """The field DistanceToGoal is measured on (cached): :meth:`goal_distance` (habitat),
        or the FMM distance on SemExp's traversable map to the goal region (semexp,
        :func:`~cognav.sim.protocols.semexp_goal`)."""
        if self.config.protocol != "semexp":
            return self.goal_distance(category)
        if category not in self._measure_fields:
            self._measure_fields[category] = semexp_goal(self.scene, category)
        return self._measure_fields[category]

    def distance_to_goal(self) -> float:
        """The protocol's DistanceToGoal for the current pose (metres; inf if unreachable)."""
        episode = self._require_episode()
        return self.measure_field(episode.object_category).distance(self.pose.x, self.pose.y)

    # ---------------------------------------------------------------- episode
    @property
    def episode(self) -> Episode:
        return self._require_episode()

    def _require_episode(self) -> Episode:
        if self._episode is None:
            raise CognavError("simulator: call reset(episode) first")
        return self._episode

    def reset(self, episode: Episode) -> Observation:
        """Start ``episode``; raises CognavError if its start is off the navigable area or its
        category is absent from the scene."""
        validate_start(self.scene, episode)
        if not self.scene.instances_of(episode.object_category):
            raise CognavError(
                f"episode {episode.episode_id}: scene {self.scene.name} has no "
                f"{episode.object_category}"
            )
        self._episode = episode
        self.pose = episode.start
        self.tilt = 0.0
        self.steps = 0
        self.called_stop = False
        self.collisions = 0
        self.path = [self.pose]
        dtg = self.distance_to_goal()
        self._measures = EpisodeMeasures(
            self.config.success_distance, protocol=self.config.protocol
        )
        self._measures.reset((self.pose.x, self.pose.y), dtg)
        return self._observe(collided=False)

    @property
    def done(self) -> bool:
        """Whether the episode has ended (stop called or step budget spent)."""
        return self.called_stop or self.steps >= self.config.max_steps

    def step(self, action: Action | str) -> Observation:
        """Apply one action and return the new observation."""
        episode = self._require_episode()
        if self.done:
            raise CognavError(f"episode {episode.episode_id} is over; call reset()")
        act = Action(action)
        collided = False
        cfg = self.config
        if act is Action.STOP:
            self.called_stop = True
        elif act is Action.MOVE_FORWARD:
            self.pose, collided = self._forward(self.pose)
        elif act is Action.TURN_LEFT:
            self.pose = self.pose.rotated(math.radians(cfg.turn_angle))
        elif act is Action.TURN_RIGHT:
            self.pose = self.pose.rotated(-math.radians(cfg.turn_angle))
        elif act is Action.LOOK_UP:
            self.tilt = min(self.tilt + math.radians(cfg.tilt_angle), math.radians(cfg.max_tilt))
        elif act is Action.LOOK_DOWN:
            self.tilt = max(self.tilt - math.radians(cfg.tilt_angle), -math.radians(cfg.max_tilt))
        self.steps += 1
        self.collisions += int(collided)
        self.path.append(self.pose)
        assert self._measures is not None
        self._measures.update((self.pose.x, self.pose.y))
        return self._observe(collided)

    def result(self) -> EpisodeResult:
        """The protocol's measures of the episode so far (final once :attr:`done`)."""
        self._require_episode()
        assert self._measures is not None
        return self._measures.finish(self.called_stop, self.distance_to_goal())

    # -------------------------------------------------------------- rendering
    def render_frame(self, pose: Pose | None = None, tilt: float | None = None) -> Frame:
        """Render RGB, depth and instance ids from a pose (default: the agent's)."""
        return render(
            self._render_scene,
            pose or self.pose,
            self.tilt if tilt is None else tilt,
            self.config.camera,
        )

    def _observe(self, collided: bool) -> Observation:
        frame = self.render_frame()
        self._last_ids = frame.instance_ids
        return Observation(
            rgb=frame.rgb,
            depth=frame.depth,
            pose=self.pose,
            tilt=self.tilt,
            collided=collided,
            step=self.steps,
            camera=self.config.camera,
        )
