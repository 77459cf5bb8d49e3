"""cognav's :class:`~cognav.sim.base.Env` over habitat-lab's ObjectNav task (``habitat.Env``).

:class:`HabitatEnv` wraps any object with the part of ``habitat.Env``'s interface it uses:
``reset() -> observations``, ``step(action_id) -> observations``, ``episode_over``,
``get_metrics()`` (``success``, ``spl``, ``soft_spl``, ``distance_to_goal``, optionally
``collisions`` = ``{"count", "is_collision"}``), ``current_episode`` (``episode_id``,
``scene_id``, ``object_category``, ``start_position``, ``start_rotation``) and, to run a
chosen episode, ``episodes`` and a settable ``episode_iterator``.
:mod:`cognav.testing.habitat_standin` is such an object fed by the embedded simulator.

**Observations** (habitat-lab ``habitat/tasks/nav/nav.py`` and the HM3D ObjectNav configs):

* ``rgb``: uint8 (H, W, 3) (a fourth alpha channel is dropped).
* ``depth``: (H, W, 1) float; habitat's depth sensor clips readings to
  ``[min_depth, max_depth]`` (a missing reading, 0, becomes ``min_depth``) and, with
  ``normalize_depth`` (the HM3D default), maps them to ``(d - min) / (max - min)``.
  :func:`depth_to_metres` undoes this and zeroes the clipped readings (cognav's "no reading").
* ``gps`` (``EpisodicGPSSensor``, 2-D): with ``p`` the agent's Habitat position, ``o`` and
  ``R_s`` the episode's start position and rotation, ``v = R_s^-1 (p - o)`` and
  ``gps = [-v_z, v_x]``: metres *forward* and metres to the *right* of the start pose.
* ``compass`` (``EpisodicCompassSensor``): the heading of ``R_a^-1 R_s`` applied to -z,
  ``phi = atan2(h_x, -h_z)``, which is the agent's yaw relative to the start,
  counter-clockwise seen from above positive (TURN_LEFT adds the turn angle).
* ``objectgoal``: the goal category's index (the episode's ``object_category`` is used).
* ``semantic``: (H, W[, 1]) instance ids, read by :class:`HabitatGroundTruth` (``--detector
  gt``); never put into cognav's observations.

**Pose.** The world pose is the episode start (Habitat ``start_position`` /
``start_rotation`` mapped by :func:`~cognav.core.frames.habitat_to_world`, yaw ``yaw0``)
composed with the gps/compass reading (:func:`gps_compass_to_pose`): forward ``f = gps[0]``,
left ``l = -gps[1]``, ``x = x0 + f cos(yaw0) - l sin(yaw0)``,
``y = y0 + f sin(yaw0) + l cos(yaw0)``, ``yaw = wrap(yaw0 + compass)``. Tilt is counted from
LOOK_UP/LOOK_DOWN (habitat has no tilt sensor).

**Actions**: :data:`HABITAT_ACTIONS` (STOP=0, MOVE_FORWARD=1, TURN_LEFT=2, TURN_RIGHT=3,
LOOK_UP=4, LOOK_DOWN=5, habitat-lab's ``HabitatSimActions`` order).

**Measures** come from habitat's own ``get_metrics()`` (Success, SPL, SoftSPL,
DistanceToGoal); path length is the sum of the step displacements of the gps-derived path
and the shortest path habitat's DistanceToGoal at reset.

**Episodes.** habitat draws episodes from its own dataset. :meth:`HabitatEnv.reset` takes a
cognav :class:`~cognav.sim.episodes.Episode`, finds habitat's episode with the same
``episode_id`` and scene, points habitat's episode iterator at it, resets and checks the
start matches. :func:`habitat_episodes` lists habitat's episodes as cognav episodes, and
:func:`habitat_dataset_episodes` those of a task config's dataset (``habitat.make_dataset``,
no simulator started): what ``cognav run/eval --env habitat`` runs, with habitat's own
``episode_id`` and ``scene_id``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from cognav.core.errors import CognavError
from cognav.core.frames import habitat_to_world, quaternion_to_yaw
from cognav.core.types import (
    Action,
    Camera,
    FloatArray,
    IntArray,
    Observation,
    Pose,
    wrap_angle,
)
from cognav.sim.episodes import Episode, scene_name_from_id
from cognav.sim.measures import EpisodeResult

if TYPE_CHECKING:
    from cognav.sim.env import SimConfig
    from cognav.sim.geodesic import GoalDistance

#: cognav action -> habitat-lab action id (``HabitatSimActions``).
HABITAT_ACTIONS: dict[Action, int] = {
    Action.STOP: 0,
    Action.MOVE_FORWARD: 1,
    Action.TURN_LEFT: 2,
    Action.TURN_RIGHT: 3,
    Action.LOOK_UP: 4,
    Action.LOOK_DOWN: 5,
}

#: The one line printed when habitat cannot be imported.
HABITAT_MISSING = (
    "env habitat: needs habitat-sim and habitat-lab (pip install 'cognav[habitat]' plus "
    "habitat-sim from conda: conda install habitat-sim headless -c conda-forge -c aihabitat)"
)

#: Start positions/yaws of cognav's and habitat's episode may differ by this much (m, rad).
START_TOLERANCE = 1e-3


class HabitatEnvLike(Protocol):
    """The part of ``habitat.Env`` :class:`HabitatEnv` uses (module docstring)."""

    @property
    def episode_over(self) -> bool: ...

    @property
    def current_episode(self) -> Any: ...

    def reset(self) -> Mapping[str, Any]: ...

    def step(self, action: int) -> Mapping[str, Any]: ...

    def get_metrics(self) -> Mapping[str, Any]: ...


def habitat_action(action: Action | str) -> int:
    """habitat-lab's action id of a cognav action (:data:`HABITAT_ACTIONS`)."""
    return HABITAT_ACTIONS[Action(action)]


def gps_compass_to_pose(start: Pose, gps: Sequence[float] | FloatArray, compass: float) -> Pose:
    """The world pose of a habitat ``gps`` ([forward, right] m from the start) and
    ``compass`` (yaw relative to the start, counter-clockwise) reading, given the world
    ``start`` pose of the episode."""
    f = float(gps[0])
    left = -float(gps[1])
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return Pose(
        start.x + f * c - left * s,
        start.y + f * s + left * c,
        wrap_angle(start.yaw + float(compass)),
    )


def depth_to_metres(
    depth: Any, min_depth: float, max_depth: float, *, normalized: bool
) -> FloatArray:
    """habitat's depth (H, W[, 1]) to cognav's: float32 metres, 0 where habitat clipped the
    reading to ``min_depth`` or ``max_depth`` (nothing within range)."""
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim == 3:
        d = d[..., 0]
    if d.ndim != 2:
        raise CognavError(f"habitat depth: expected (H, W) or (H, W, 1), got shape {d.shape}")
    span = max_depth - min_depth
    metres = min_depth + d * span if normalized else d
    eps = 1e-5 * max(span, 1.0)
    valid = np.isfinite(metres) & (metres > min_depth + eps) & (metres < max_depth - eps)
    return np.where(valid, metres, 0.0).astype(np.float32)


def _start_pose(habitat_episode: Any) -> Pose:
    x, y, _ = habitat_to_world(habitat_episode.start_position)
    return Pose(x, y, wrap_angle(quaternion_to_yaw(habitat_episode.start_rotation)))


def habitat_episodes(env: Any) -> list[Episode]:
    """habitat's episodes (``env.episodes``) as cognav episodes: world start pose, canonical
    goal category, ``geodesic_distance`` from the episode's ``info`` where given."""
    from cognav.scenes.categories import canonical_category

    out: list[Episode] = []
    for ep in env.episodes:
        info = dict(getattr(ep, "info", None) or {})
        geo = info.get("geodesic_distance")
        x, y, z = habitat_to_world(ep.start_position)
        out.append(
            Episode(
                episode_id=str(ep.episode_id),
                scene_id=str(ep.scene_id),
                start=_start_pose(ep),
                object_category=canonical_category(str(ep.object_category)),
                geodesic_distance=float(geo) if geo is not None else None,
                info=info,
                start_height=z,
            )
        )
    return out


class HabitatGroundTruth:
    """What habitat can tell the simulated/gt detector: the instance buffer (``semantic``)
    of the last observation and an instance id -> category table (from habitat's semantic
    scene). The geodesic field and the collision rule are not available: the oracle needs
    the embedded simulator (:meth:`goal_distance` and :meth:`forward` raise CognavError).

    ``categories``: a fixed table, or a function of the scene id giving the current scene's
    (habitat changes scenes between episodes; it is asked once per scene)."""

    def __init__(
        self,
        env: HabitatEnv,
        categories: Mapping[int, str] | Callable[[str], Mapping[int, str]],
        turn_angle: float,
        success: float,
    ) -> None:
        self._env = env
        self._table: Callable[[str], Mapping[int, str]] | None = None
        if callable(categories):
            self._table = categories
            self._categories: dict[int, str] = {}
        else:
            self._categories = dict(categories)
        self._scene: str | None = None
        self._turn = turn_angle
        self._success = success

    @property
    def turn_angle(self) -> float:
        return self._turn

    @property
    def success_distance(self) -> float:
        return self._success

    def instance_categories(self) -> Mapping[int, str]:
        if self._table is not None:
            cur = getattr(self._env.habitat_env, "current_episode", None)
            scene = str(cur.scene_id) if cur is not None else ""
            if scene != self._scene:
                self._categories = dict(self._table(scene))
                self._scene = scene
        return self._categories

    def instance_ids(self) -> IntArray | None:
        return self._env.semantic

    def goal_distance(self, category: str) -> GoalDistance:
        raise CognavError("env habitat: the geodesic field is not available (oracle needs sim)")

    def forward(self, pose: Pose) -> Pose:
        raise CognavError("env habitat: the collision rule is not available (oracle needs sim)")


class HabitatEnv:
    """cognav's :class:`~cognav.sim.base.Env` over a ``habitat.Env``-like object (module
    docstring). ``camera``: the RGB-D sensor's intrinsics and depth range;
    ``normalize_depth``: habitat's DEPTH_SENSOR setting; ``max_steps``: habitat's
    ``max_episode_steps``; ``forward_step`` (m), ``tilt_angle`` / ``max_tilt`` (degrees): the
    task's settings (for the collision fallback and the tilt count)."""

    def __init__(
        self,
        habitat_env: HabitatEnvLike,
        *,
        camera: Camera | None = None,
        normalize_depth: bool = True,
        max_steps: int = 500,
        forward_step: float = 0.25,
        tilt_angle: float = 30.0,
        max_tilt: float = 90.0,
        scene_name: str | None = None,
    ) -> None:
        if max_steps < 1:
            raise CognavError(f"env habitat: max_steps must be >= 1, got {max_steps}")
        self.habitat_env = habitat_env
        self.camera = camera or Camera()
        self.normalize_depth = normalize_depth
        self._max_steps = max_steps
        self.forward_step = forward_step
        self.tilt_angle = tilt_angle
        self.max_tilt = max_tilt
        self._scene_name = scene_name
        self._episode: Episode | None = None
        self._start = Pose(0.0, 0.0, 0.0)
        self.pose = self._start
        self.tilt = 0.0
        self._steps = 0
        self._collisions = 0
        self._called_stop = False
        self._path: list[Pose] = []
        self._path_length = 0.0
        self._start_dtg = math.inf
        self.semantic: IntArray | None = None

    # ------------------------------------------------------------- Env facts
    @classmethod
    def from_sim_config(
        cls, habitat_env: HabitatEnvLike, config: SimConfig, **kwargs: Any
    ) -> HabitatEnv:
        """A wrapper with the task settings of ``config`` (camera, steps, angles)."""
        return cls(
            habitat_env,
            camera=config.camera,
            max_steps=config.max_steps,
            forward_step=config.forward_step,
            tilt_angle=config.tilt_angle,
            max_tilt=config.max_tilt,
            **kwargs,
        )

    @property
    def scene_name(self) -> str:
        if self._scene_name:
            return self._scene_name
        if self._episode is not None:
            return scene_name_from_id(self._episode.scene_id)
        ep = getattr(self.habitat_env, "current_episode", None)
        return scene_name_from_id(str(ep.scene_id)) if ep is not None else "habitat"

    @property
    def max_steps(self) -> int:
        return self._max_steps

    @property
    def steps(self) -> int:
        return self._steps

    @property
    def collisions(self) -> int:
        return self._collisions

    @property
    def path(self) -> list[Pose]:
        return self._path

    @property
    def done(self) -> bool:
        if self._episode is None:
            return False
        return (
            self._called_stop
            or self._steps >= self._max_steps
            or bool(self.habitat_env.episode_over)
        )

    # ---------------------------------------------------------------- episode
    def _select(self, episode: Episode) -> None:
        """Point habitat's episode iterator at ``episode`` (when habitat lists its episodes)."""
        episodes = getattr(self.habitat_env, "episodes", None)
        if episodes is None:
            return
        want = scene_name_from_id(episode.scene_id)
        for ep in episodes:
            if str(ep.episode_id) == episode.episode_id and (
                scene_name_from_id(str(ep.scene_id)) == want
            ):
                it: Iterator[Any] = iter([ep])
                self.habitat_env.episode_iterator = it  # type: ignore[attr-defined]
                return
        raise CognavError(
            f"env habitat: episode {episode.episode_id} of scene {want} is not in habitat's dataset"
        )

    def reset(self, episode: Episode) -> Observation:
        """Run habitat's episode matching ``episode`` (module docstring).

        Raises:
            CognavError: habitat has no such episode, or its start differs from ``episode``'s.
        """
        self._select(episode)
        obs = self.habitat_env.reset()
        cur = self.habitat_env.current_episode
        if str(cur.episode_id) != episode.episode_id or scene_name_from_id(
            str(cur.scene_id)
        ) != scene_name_from_id(episode.scene_id):
            raise CognavError(
                f"env habitat: habitat started episode {cur.episode_id} ({cur.scene_id}), "
                f"not {episode.episode_id} ({episode.scene_id})"
            )
        start = _start_pose(cur)
        if (
            start.distance_to(episode.start) > START_TOLERANCE
            or abs(wrap_angle(start.yaw - episode.start.yaw)) > START_TOLERANCE
        ):
            raise CognavError(
                f"env habitat: episode {episode.episode_id}: habitat's start {start} differs "
                f"from the episode file's {episode.start}"
            )
        self._episode = episode
        self._start = start
        self.tilt = 0.0
        self._steps = 0
        self._collisions = 0
        self._called_stop = False
        self._path_length = 0.0
        self.pose = self._pose_of(obs)
        self._path = [self.pose]
        self._start_dtg = self.distance_to_goal()
        return self._observe(obs, collided=False)

    def step(self, action: Action | str) -> Observation:
        """Apply one action in habitat and return the new observation."""
        if self._episode is None:
            raise CognavError("env habitat: call reset(episode) first")
        if self.done:
            raise CognavError(f"episode {self._episode.episode_id} is over; call reset()")
        act = Action(action)
        before = self.pose
        obs = self.habitat_env.step(habitat_action(act))
        if act is Action.STOP:
            self._called_stop = True
        elif act is Action.LOOK_UP:
            self.tilt = min(self.tilt + math.radians(self.tilt_angle), math.radians(self.max_tilt))
        elif act is Action.LOOK_DOWN:
            self.tilt = max(self.tilt - math.radians(self.tilt_angle), -math.radians(self.max_tilt))
        self.pose = self._pose_of(obs)
        self._steps += 1
        self._path.append(self.pose)
        self._path_length += before.distance_to(self.pose)
        collided = self._collided(act, before)
        self._collisions += int(collided)
        return self._observe(obs, collided)

    def _collided(self, act: Action, before: Pose) -> bool:
        """habitat's ``collisions`` measure if configured, else a forward step that moved
        less than half the step length."""
        coll = self.habitat_env.get_metrics().get("collisions")
        if isinstance(coll, Mapping) and "is_collision" in coll:
            return bool(coll["is_collision"])
        if act is not Action.MOVE_FORWARD:
            return False
        return before.distance_to(self.pose) < 0.5 * self.forward_step

    def _metric(self, name: str) -> float:
        value = self.habitat_env.get_metrics().get(name)
        if value is None:
            return math.inf if name == "distance_to_goal" else 0.0
        return float(value)

    def distance_to_goal(self) -> float:
        """habitat's DistanceToGoal (m) now; ``inf`` when habitat gives none or a non-finite
        one."""
        d = self._metric("distance_to_goal")
        return d if math.isfinite(d) else math.inf

    def result(self) -> EpisodeResult:
        """habitat's measures of the episode so far (final once :attr:`done`)."""
        if self._episode is None:
            raise CognavError("env habitat: call reset(episode) first")
        return EpisodeResult(
            success=self._metric("success") > 0.5,
            spl=self._metric("spl"),
            soft_spl=self._metric("soft_spl"),
            distance_to_goal=self.distance_to_goal(),
            path_length=self._path_length,
            steps=self._steps,
            shortest_path_length=self._start_dtg,
            called_stop=self._called_stop,
            protocol="habitat",
        )

    # ------------------------------------------------------------ observation
    def _pose_of(self, obs: Mapping[str, Any]) -> Pose:
        try:
            gps = np.asarray(obs["gps"], dtype=np.float64).reshape(-1)
            compass = float(np.asarray(obs["compass"], dtype=np.float64).reshape(-1)[0])
        except KeyError as e:
            raise CognavError(
                f"env habitat: observations lack {e.args[0]!r} (add the GPS and compass "
                "sensors to the task config)"
            ) from None
        return gps_compass_to_pose(self._start, [float(gps[0]), float(gps[1])], compass)

    def _observe(self, obs: Mapping[str, Any], collided: bool) -> Observation:
        try:
            rgb = np.asarray(obs["rgb"])
            depth = obs["depth"]
        except KeyError as e:
            raise CognavError(f"env habitat: observations lack {e.args[0]!r}") from None
        if rgb.ndim != 3 or rgb.shape[2] < 3:
            raise CognavError(f"env habitat: rgb must be (H, W, 3), got shape {rgb.shape}")
        rgb = np.ascontiguousarray(rgb[..., :3], dtype=np.uint8)
        cam = self.camera
        metres = depth_to_metres(
            depth, cam.min_depth, cam.max_depth, normalized=self.normalize_depth
        )
        sem = obs.get("semantic")
        if sem is not None:
            s = np.asarray(sem)
            self.semantic = (s[..., 0] if s.ndim == 3 else s).astype(np.int32)
        else:
            self.semantic = None
        return Observation(
            rgb=rgb,
            depth=metres,
            pose=self.pose,
            tilt=self.tilt,
            collided=collided,
            step=self._steps,
            camera=cam,
        )


def habitat_available() -> None:
    """Raise CognavError(:data:`HABITAT_MISSING`) unless habitat-lab and habitat-sim import."""
    import importlib

    for name in ("habitat_sim", "habitat"):
        try:
            importlib.import_module(name)
        except Exception:  # habitat-lab can install and still fail to import
            raise CognavError(HABITAT_MISSING) from None


def _first_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__


def load_habitat_config(config_path: str | None) -> Any:
    """habitat-lab's config (``habitat.get_config``) of the task file ``config_path``.

    Raises:
        CognavError: habitat is not installed (:data:`HABITAT_MISSING`), no config given, a
            missing file, or one habitat cannot read (one line naming the file).
    """
    habitat_available()
    if not config_path:
        raise CognavError("env habitat: needs habitat_config (--habitat-config FILE)")
    import importlib
    import os

    # a relative name may be one of habitat-lab's bundled configs
    # (benchmark/nav/objectnav/objectnav_hm3d.yaml): habitat resolves those itself
    if os.path.isabs(config_path) and not os.path.exists(config_path):
        raise CognavError(f"habitat_config {config_path}: no such file")
    habitat = importlib.import_module("habitat")
    try:
        return habitat.get_config(config_path)
    except Exception as e:  # hydra/omegaconf errors of every kind
        raise CognavError(
            f"habitat_config {config_path}: habitat cannot read it ({_first_line(e)})"
        ) from None


def habitat_dataset_episodes(config_path: str | None) -> list[Episode]:
    """The episodes of the task config's dataset (``habitat.make_dataset`` of
    ``habitat.dataset``, which starts no simulator) as cognav episodes
    (:func:`habitat_episodes`), in habitat's order.

    Raises:
        CognavError: as :func:`load_habitat_config`, or a dataset habitat cannot load (its
            files missing: one line naming the config).
    """
    import importlib

    cfg = load_habitat_config(config_path)
    habitat = importlib.import_module("habitat")
    try:
        dataset = habitat.make_dataset(cfg.habitat.dataset.type, config=cfg.habitat.dataset)
    except Exception as e:
        raise CognavError(
            f"habitat_config {config_path}: cannot load its dataset ({_first_line(e)})"
        ) from None
    return habitat_episodes(dataset)


def open_habitat(
    config_path: str | None, config: SimConfig
) -> tuple[HabitatEnv, HabitatGroundTruth | None]:
    """``habitat.Env`` of the task config file ``config_path`` wrapped in a
    :class:`HabitatEnv` (camera, depth, step settings read from the config), with a
    :class:`HabitatGroundTruth` reading each scene's semantic annotations (asked again when
    habitat changes scenes) when the first scene has them, else None.

    Raises:
        CognavError: as :func:`load_habitat_config`.
    """
    import importlib

    cfg = load_habitat_config(config_path)
    habitat = importlib.import_module("habitat")
    depth_cfg = cfg.habitat.simulator.agents.main_agent.sim_sensors.depth_sensor
    rgb_cfg = cfg.habitat.simulator.agents.main_agent.sim_sensors.rgb_sensor
    camera = Camera(
        width=int(rgb_cfg.width),
        height=int(rgb_cfg.height),
        hfov_deg=float(rgb_cfg.hfov),
        height_m=float(rgb_cfg.position[1]),
        min_depth=float(depth_cfg.min_depth),
        max_depth=float(depth_cfg.max_depth),
    )
    env = habitat.Env(config=cfg)
    wrapped = HabitatEnv(
        env,
        camera=camera,
        normalize_depth=bool(depth_cfg.normalize_depth),
        max_steps=int(cfg.habitat.environment.max_episode_steps),
        forward_step=float(cfg.habitat.simulator.forward_step_size),
        tilt_angle=float(cfg.habitat.simulator.tilt_angle),
        max_tilt=config.max_tilt,
    )
    if not _semantic_categories(env):  # no semantic scene: no ground truth (one-line errors)
        return wrapped, None
    truth = HabitatGroundTruth(
        wrapped,
        lambda _scene: _semantic_categories(env),
        math.radians(float(cfg.habitat.simulator.turn_angle)),
        float(cfg.habitat.task.measurements.success.success_distance),
    )
    return wrapped, truth


def _semantic_categories(env: Any) -> dict[int, str]:
    """Semantic id -> canonical category of the objects in habitat's semantic scene (empty
    when the scene has no semantic annotations or nothing cognav knows)."""
    from cognav.scenes.categories import canonical_category

    out: dict[int, str] = {}
    try:
        objects = env.sim.semantic_annotations().objects
    except Exception:  # no semantic scene loaded
        return out
    for obj in objects:
        if obj is None or obj.category is None:
            continue
        try:
            out[int(obj.semantic_id)] = canonical_category(str(obj.category.name()))
        except (CognavError, ValueError):
            continue
    return out
