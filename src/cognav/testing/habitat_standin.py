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

**A stand-in ``habitat`` package.** :func:`write_fake_habitat` writes importable ``habitat``
and ``habitat_sim`` packages into a folder; put it first on ``sys.path`` (and on
``PYTHONPATH`` for worker processes) and ``cognav run/eval --env habitat`` runs through
:func:`get_config`, :func:`make_dataset` and :class:`Env` here, exactly as it would through
habitat-lab. The config file is YAML in habitat-lab's layout (``habitat.simulator...``,
``habitat.environment.max_episode_steps``, ``habitat.task.measurements.success``); the
dataset section names cognav scenes and episodes instead of habitat's files::

    habitat:
      dataset:
        type: ObjectNav-v1
        scenes: procedural:4:2      # a cognav scene SPEC
        episodes: sample:2          # a cognav episode SPEC
        seed: 1
        renumber: true              # episode ids "0", "1", ... per scene, as in HM3D
      environment: {max_episode_steps: 60}
      simulator:
        agents: {main_agent: {sim_sensors: {rgb_sensor: {width: 64, height: 48}}}}

Scene ids become ``standin/<scene>/<scene>.basis.glb``. Every episode's last metrics are
kept in :data:`FINAL_METRICS` (per process) for tests to compare with the results lines.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import textwrap
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import numpy.typing as npt

from cognav.core.errors import CognavError
from cognav.core.frames import world_to_habitat, yaw_to_quaternion
from cognav.core.types import Action, Camera, Pose
from cognav.sim.env import SimConfig, Simulator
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


class _SemanticCategory:
    """habitat-sim's ``SemanticCategory``: ``name()``."""

    def __init__(self, name: str) -> None:
        self._name = name

    def name(self) -> str:
        return self._name


class _StandinSim:
    """The part of ``habitat_sim.Simulator`` cognav reads (``env.sim``):
    ``semantic_annotations().objects``, each with ``semantic_id`` and ``category.name()``,
    from the current scene's instance table."""

    def __init__(self, owner: HabitatStandin) -> None:
        self._owner = owner

    def semantic_annotations(self) -> SimpleNamespace:
        cats = self._owner.simulator.instance_categories()
        objects = [
            SimpleNamespace(semantic_id=int(i), category=_SemanticCategory(c))
            for i, c in sorted(cats.items())
        ]
        return SimpleNamespace(objects=objects)


class HabitatStandin:
    """``habitat.Env``'s surface over a :class:`~cognav.sim.env.Simulator` (module
    docstring). ``episodes`` run in order (cycling) unless ``episode_iterator`` is set.
    ``gps_dtype``: float32 as in habitat, float64 for bit-for-bit comparisons.
    ``simulators``: one simulator per scene name, for episodes of several scenes (each
    episode runs in the one of its scene id's name; ``sim`` is the first one's)."""

    def __init__(
        self,
        sim: Simulator,
        episodes: Sequence[Episode],
        *,
        normalize_depth: bool = True,
        semantic: bool = True,
        gps_dtype: type[np.floating[Any]] = np.float32,
        categories: Sequence[str] | None = None,
        simulators: Mapping[str, Simulator] | None = None,
    ) -> None:
        self.simulator = sim
        self._simulators = dict(simulators or {})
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
    def sim(self) -> _StandinSim:
        """habitat-sim's simulator surface (semantic annotations of the current scene)."""
        return _StandinSim(self)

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
        return self._current is not None and self.simulator.done

    def reset(self) -> dict[str, Any]:
        self._current = next(self._iter)
        episode = self._current.cognav
        assert episode is not None
        if self._simulators:
            from cognav.sim.episodes import scene_name_from_id

            self.simulator = self._simulators[scene_name_from_id(episode.scene_id)]
        self.actions = []
        self._collided = False
        self.simulator.reset(episode)
        return self._observations()

    def step(self, action: int) -> dict[str, Any]:
        if self._current is None or self.simulator.done:
            raise AssertionError("Episode over, call reset before calling step")
        self.actions.append(int(action))
        before = self.simulator.collisions
        self.simulator.step(ACTION_IDS[int(action)])
        self._collided = self.simulator.collisions > before
        return self._observations()

    def get_metrics(self) -> dict[str, Any]:
        res = self.simulator.result()
        out: dict[str, Any] = {
            "success": 1.0 if res.success else 0.0,
            "spl": res.spl,
            "soft_spl": res.soft_spl,
            "distance_to_goal": res.distance_to_goal,
            "collisions": {"count": self.simulator.collisions, "is_collision": self._collided},
        }
        return out

    # ---------------------------------------------------------- observations
    def agent_state(self) -> tuple[_F64, _F64]:
        """The agent's Habitat position and ``[x, y, z, w]`` rotation."""
        assert self._current is not None
        p: Pose = self.simulator.pose
        height = self._current.start_position[1]
        pos = np.array(world_to_habitat((p.x, p.y, height)))
        return pos, np.array(yaw_to_quaternion(p.yaw))

    def _observations(self) -> dict[str, Any]:
        assert self._current is not None
        frame = self.simulator.render_frame()
        cam = self.simulator.config.camera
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


# ------------------------------------------------- a stand-in habitat package
#: The defaults of the stand-in config: habitat-lab's ``objectnav_hm3d.yaml`` values.
STANDIN_DEFAULTS: dict[str, Any] = {
    "habitat": {
        "dataset": {
            "type": "ObjectNav-v1",
            "split": "val",
            "scenes": "procedural:4:1",
            "episodes": "sample:2",
            "seed": 0,
            "renumber": False,
        },
        "environment": {"max_episode_steps": 500},
        "simulator": {
            "forward_step_size": 0.25,
            "turn_angle": 30,
            "tilt_angle": 30,
            "agents": {
                "main_agent": {
                    "sim_sensors": {
                        "rgb_sensor": {
                            "width": 640,
                            "height": 480,
                            "hfov": 79,
                            "position": [0.0, 0.88, 0.0],
                        },
                        "depth_sensor": {
                            "width": 640,
                            "height": 480,
                            "hfov": 79,
                            "min_depth": 0.5,
                            "max_depth": 5.0,
                            "normalize_depth": True,
                            "position": [0.0, 0.88, 0.0],
                        },
                    }
                }
            },
        },
        "task": {"measurements": {"success": {"success_distance": 0.1}}},
    }
}

#: (scene_id, episode_id) -> the last ``get_metrics()`` of that episode in this process.
FINAL_METRICS: dict[tuple[str, str], dict[str, Any]] = {}


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _namespace(value: Any) -> Any:
    if isinstance(value, Mapping):
        return SimpleNamespace(**{str(k): _namespace(v) for k, v in value.items()})
    return value


def get_config(path: str) -> Any:
    """habitat-lab's ``habitat.get_config``: the YAML file ``path`` over
    :data:`STANDIN_DEFAULTS`, as nested attribute namespaces (``cfg.habitat.dataset``)."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except FileNotFoundError:
        raise FileNotFoundError(f"config {path} not found") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: expected a mapping")
    return _namespace(_merge(STANDIN_DEFAULTS, data))


def _standin_scene_id(name: str) -> str:
    return f"standin/{name}/{name}.basis.glb"


@dataclass
class StandinDataset:
    """habitat-lab's ``Dataset``: ``episodes`` (and the cognav scenes they run in)."""

    episodes: list[StandinEpisode]
    scenes: dict[str, Any]


def _dataset(config: Any) -> tuple[list[Episode], dict[str, Any]]:
    """The cognav episodes (scene ids in habitat's form) and scenes of a dataset section
    (built once per process and settings: generating houses takes seconds)."""
    episodes, scenes = _dataset_of(
        str(config.scenes), str(config.episodes), int(config.seed), bool(config.renumber)
    )
    return list(episodes), dict(scenes)


@functools.lru_cache(maxsize=8)
def _dataset_of(
    scenes_spec: str, episodes_spec: str, seed: int, renumber: bool
) -> tuple[tuple[Episode, ...], tuple[tuple[str, Any], ...]]:
    from cognav.eval.pairs import load_episodes, match_episodes
    from cognav.scenes.spec import load_scenes

    scenes = load_scenes(scenes_spec)
    pairs = match_episodes(scenes, load_episodes(episodes_spec, scenes, seed))
    out: list[Episode] = []
    counts: dict[str, int] = {}
    for scene, ep in pairs:
        n = counts.get(scene.name, 0)
        counts[scene.name] = n + 1
        out.append(
            dataclasses.replace(
                ep,
                episode_id=str(n) if renumber else ep.episode_id,
                scene_id=_standin_scene_id(scene.name),
            )
        )
    return tuple(out), tuple((s.name, s) for s in scenes)


def make_dataset(id_dataset: str, config: Any) -> StandinDataset:
    """habitat-lab's ``habitat.make_dataset``: the episodes of the dataset section
    ``config`` (``scenes``, ``episodes``, ``seed``, ``renumber``; module docstring)."""
    if id_dataset != "ObjectNav-v1":
        raise ValueError(f"the stand-in has only ObjectNav-v1 datasets, not {id_dataset!r}")
    episodes, scenes = _dataset(config)
    return StandinDataset([StandinEpisode.of(e) for e in episodes], scenes)


def _sim_config(cfg: Any) -> SimConfig:
    """The embedded simulator's settings from a stand-in (habitat-layout) config."""
    h = cfg.habitat
    sensors = h.simulator.agents.main_agent.sim_sensors
    rgb, depth = sensors.rgb_sensor, sensors.depth_sensor
    camera = Camera(
        width=int(rgb.width),
        height=int(rgb.height),
        hfov_deg=float(rgb.hfov),
        height_m=float(rgb.position[1]),
        min_depth=float(depth.min_depth),
        max_depth=float(depth.max_depth),
    )
    return SimConfig(
        camera=camera,
        max_steps=int(h.environment.max_episode_steps),
        forward_step=float(h.simulator.forward_step_size),
        turn_angle=float(h.simulator.turn_angle),
        tilt_angle=float(h.simulator.tilt_angle),
        success_distance=float(h.task.measurements.success.success_distance),
    )


class Env(HabitatStandin):
    """habitat-lab's ``habitat.Env(config=...)`` over the embedded simulator: the dataset
    of ``config.habitat.dataset`` (:func:`make_dataset`), one simulator per scene, the
    config's camera, step and success settings; each episode's metrics are recorded in
    :data:`FINAL_METRICS`."""

    def __init__(self, config: Any) -> None:
        episodes, scenes = _dataset(config.habitat.dataset)
        if not episodes:
            raise CognavError("stand-in habitat: the dataset has no episodes")
        sim_config = _sim_config(config)
        sims = {name: Simulator(scene, sim_config) for name, scene in scenes.items()}
        first = next(iter(sims.values()))
        depth = config.habitat.simulator.agents.main_agent.sim_sensors.depth_sensor
        super().__init__(
            first, episodes, normalize_depth=bool(depth.normalize_depth), simulators=sims
        )

    def reset(self) -> dict[str, Any]:
        obs = super().reset()
        self._record()
        return obs

    def step(self, action: int) -> dict[str, Any]:
        obs = super().step(action)
        self._record()
        return obs

    def _record(self) -> None:
        cur = self.current_episode
        assert cur is not None
        FINAL_METRICS[(cur.scene_id, cur.episode_id)] = self.get_metrics()


def write_fake_habitat(folder: Path) -> Path:
    """Write importable ``habitat`` and ``habitat_sim`` packages that are this stand-in
    into ``folder`` (created) and return it; put it first on ``sys.path`` / ``PYTHONPATH``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "habitat").mkdir(exist_ok=True)
    (folder / "habitat_sim").mkdir(exist_ok=True)
    (folder / "habitat" / "__init__.py").write_text(
        textwrap.dedent(
            '''\
            """A stand-in for habitat-lab: cognav.testing.habitat_standin (tests only)."""

            from cognav.testing.habitat_standin import Env, get_config, make_dataset

            __all__ = ["Env", "get_config", "make_dataset"]
            '''
        )
    )
    (folder / "habitat_sim" / "__init__.py").write_text(
        '"""A stand-in for habitat-sim (tests only): see cognav.testing.habitat_standin."""\n'
    )
    return folder
