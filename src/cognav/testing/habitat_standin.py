"""A stand-in for ``habitat.Env`` fed by the embedded simulator, to exercise
:class:`~cognav.sim.habitat_env.HabitatEnv` where habitat-sim cannot be installed.

:class:`HabitatStandin` implements the part of ``habitat.Env`` the adapter uses: ``episodes``,
a settable ``episode_iterator``, ``current_episode``, ``reset()``, ``step(action_id)``,
``episode_over`` and ``get_metrics()``. Its observations are computed the way habitat-lab
computes them, in Habitat's frame (x right, y up, z backward), with quaternions:

* ``gps`` (``EpisodicGPSSensor``): ``v = R_s^-1 (p - o)``, ``[-v_z, v_x]``;
* ``compass`` (``EpisodicCompassSensor``): ``h = (R_a^-1 R_s) (0, 0, -1)``,
  ``atan2(h_x, -h_z)``;
* ``depth``: the simulator's metres clipped to ``[min_depth, max_depth]`` (0, no reading,
  becomes ``min_depth``), normalised to [0, 1] when ``normalize_depth``; (H, W, 1) float32;
* ``rgb`` (H, W, 3) uint8; ``semantic`` (H, W) the instance buffer; ``objectgoal`` the
  category's index in ``categories``.

Metrics are the simulator's :meth:`~cognav.sim.env.Simulator.result` (``success`` as 0/1,
``spl``, ``soft_spl``, ``distance_to_goal``) and habitat's ``collisions`` measure.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from cognav.core.frames import world_to_habitat, yaw_to_quaternion
from cognav.core.types import Action, Pose
from cognav.sim.env import Simulator
from cognav.sim.episodes import Episode

_F64 = npt.NDArray[np.float64]
#: A vector or quaternion: a sequence or a 1-D array of floats.
_Vec = Sequence[float] | _F64

#: habitat-lab action id -> cognav action (``HabitatSimActions`` order).
ACTION_IDS: dict[int, Action] = {
    0: Action.STOP,
    1: Action.MOVE_FORWARD,
    2: Action.TURN_LEFT,
    3: Action.TURN_RIGHT,
    4: Action.LOOK_UP,
    5: Action.LOOK_DOWN,
}


# ------------------------------------------------------- quaternions [x, y, z, w]
def quat_mul(a: _Vec, b: _Vec) -> _F64:
    """Hamilton product ``a * b`` of ``[x, y, z, w]`` quaternions."""
    ax, ay, az, aw = (float(v) for v in a)
    bx, by, bz, bw = (float(v) for v in b)
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_inverse(q: _Vec) -> _F64:
    """The inverse of a ``[x, y, z, w]`` quaternion."""
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    return np.array([-x / n, -y / n, -z / n, w / n])


def quat_rotate(q: _Vec, v: _Vec) -> _F64:
    """``v`` rotated by ``q`` (``q v q^-1``), habitat-lab's ``quaternion_rotate_vector``."""
    p = [float(v[0]), float(v[1]), float(v[2]), 0.0]
    out = quat_mul(quat_mul(q, p), quat_inverse(q))
    return out[:3]


def habitat_gps(position: _Vec, start_position: _Vec, start_rotation: _Vec) -> _F64:
    """habitat-lab's 2-D ``EpisodicGPSSensor`` reading (Habitat coordinates in)."""
    rel = np.asarray(position, dtype=np.float64) - np.asarray(start_position, dtype=np.float64)
    v = quat_rotate(quat_inverse(start_rotation), rel)
    return np.array([-v[2], v[0]])


def habitat_compass(rotation: _Vec, start_rotation: _Vec) -> float:
    """habitat-lab's ``EpisodicCompassSensor`` reading (``[x, y, z, w]`` rotations in)."""
    q = quat_mul(quat_inverse(rotation), start_rotation)
    h = quat_rotate(q, [0.0, 0.0, -1.0])
    return math.atan2(h[0], -h[2])


# ------------------------------------------------------------------ episodes
@dataclass
class StandinEpisode:
    """A habitat ``ObjectGoalNavEpisode``'s fields the adapter reads, plus the cognav
    episode the simulator runs."""

    episode_id: str
    scene_id: str
    object_category: str
    start_position: list[float]
    start_rotation: list[float]
    info: dict[str, Any] = field(default_factory=dict)
    cognav: Episode | None = None

    @classmethod
    def of(cls, episode: Episode, height: float = 0.0) -> StandinEpisode:
        """The habitat form of a cognav episode (start mapped to Habitat's frame)."""
        s = episode.start
        y = episode.start_height if episode.start_height is not None else height
        pos = list(world_to_habitat((s.x, s.y, y)))
        return cls(
            episode_id=episode.episode_id,
            scene_id=episode.scene_id,
            object_category=episode.object_category,
            start_position=[float(v) for v in pos],
            start_rotation=yaw_to_quaternion(s.yaw),
            info=dict(episode.info),
            cognav=episode,
        )


class HabitatStandin:
    """``habitat.Env``'s surface over a :class:`~cognav.sim.env.Simulator` (module
    docstring). ``episodes`` run in order (cycling) unless ``episode_iterator`` is set.
    ``gps_dtype``: float32 as in habitat, float64 for bit-for-bit comparisons."""

    def __init__(
        self,
        sim: Simulator,
        episodes: Sequence[Episode],
        *,
        normalize_depth: bool = True,
        semantic: bool = True,
        gps_dtype: type[np.floating[Any]] = np.float32,
        categories: Sequence[str] | None = None,
    ) -> None:
        self.sim = sim
        self._episodes = [StandinEpisode.of(e) for e in episodes]
        self.normalize_depth = normalize_depth
        self.semantic = semantic
        self.gps_dtype = gps_dtype
        self.categories = list(categories or sorted({e.object_category for e in episodes}))
        self._iter: Iterator[StandinEpisode] = itertools.cycle(self._episodes)
        self._current: StandinEpisode | None = None
        self.actions: list[int] = []
        self._collided = False

    @property
    def episodes(self) -> list[StandinEpisode]:
        return self._episodes

    @property
    def episode_iterator(self) -> Iterator[StandinEpisode]:
        return self._iter

    @episode_iterator.setter
    def episode_iterator(self, it: Iterator[StandinEpisode]) -> None:
        self._iter = it

    @property
    def current_episode(self) -> StandinEpisode | None:
        return self._current

    @property
    def episode_over(self) -> bool:
        return self._current is not None and self.sim.done

    def reset(self) -> dict[str, Any]:
        self._current = next(self._iter)
        assert self._current.cognav is not None
        self.actions = []
        self._collided = False
        self.sim.reset(self._current.cognav)
        return self._observations()

    def step(self, action: int) -> dict[str, Any]:
        if self._current is None or self.sim.done:
            raise AssertionError("Episode over, call reset before calling step")
        self.actions.append(int(action))
        before = self.sim.collisions
        self.sim.step(ACTION_IDS[int(action)])
        self._collided = self.sim.collisions > before
        return self._observations()

    def get_metrics(self) -> dict[str, Any]:
        res = self.sim.result()
        out: dict[str, Any] = {
            "success": 1.0 if res.success else 0.0,
            "spl": res.spl,
            "soft_spl": res.soft_spl,
            "distance_to_goal": res.distance_to_goal,
            "collisions": {"count": self.sim.collisions, "is_collision": self._collided},
        }
        return out

    # ---------------------------------------------------------- observations
    def agent_state(self) -> tuple[_F64, _F64]:
        """The agent's Habitat position and ``[x, y, z, w]`` rotation."""
        assert self._current is not None
        p: Pose = self.sim.pose
        height = self._current.start_position[1]
        pos = np.array(world_to_habitat((p.x, p.y, height)))
        return pos, np.array(yaw_to_quaternion(p.yaw))

    def _observations(self) -> dict[str, Any]:
        assert self._current is not None
        frame = self.sim.render_frame()
        cam = self.sim.config.camera
        d = np.clip(frame.depth.astype(np.float64), cam.min_depth, cam.max_depth)
        if self.normalize_depth:
            d = (d - cam.min_depth) / (cam.max_depth - cam.min_depth)
        pos, rot = self.agent_state()
        ep = self._current
        obs: dict[str, Any] = {
            "rgb": frame.rgb.copy(),
            "depth": d.astype(np.float32)[..., None],
            "gps": habitat_gps(pos, ep.start_position, ep.start_rotation).astype(self.gps_dtype),
            "compass": np.array([habitat_compass(rot, ep.start_rotation)], dtype=self.gps_dtype),
            "objectgoal": np.array([self.categories.index(ep.object_category)], dtype=np.int64),
        }
        if self.semantic:
            obs["semantic"] = frame.instance_ids.astype(np.uint32)
        return obs
