"""ObjectNav episodes: the :class:`Episode` type, seeded sampling and Habitat-format files.

An episode is a scene, a start pose in the world frame and a target category. Its
*shortest path length* (``geodesic_distance``, Habitat's ``info.geodesic_distance``) is the
geodesic from the start to the nearest view point of any instance of the category (see
:mod:`cognav.sim.geodesic`).

Files follow Habitat's ObjectNav schema (``{"episodes": [...], "goals_by_category": {...}}``,
gzipped JSON, positions in Habitat's y-up frame, rotations as ``[x, y, z, w]``).
:func:`read_episodes` also reads Habitat's own files (goals inline or in
``goals_by_category``) and SemExp's Gibson files (``couch``/``potted plant``/``tv``
categories, ``[w, x, y, z]`` rotations, ``floor_id``).
"""

from __future__ import annotations

import contextlib
import glob
import gzip
import io
import json
import logging
import math
import os
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.errors import CognavError, InputFileError, UnknownCategoryError
from cognav.core.frames import (
    MAX_COORDINATE_M,
    MAX_DECOMPRESSED_ENV,
    habitat_to_world,
    max_decompressed_bytes,
    quaternion_to_yaw,
    world_to_habitat,
    yaw_to_quaternion,
)
from cognav.core.types import EpisodeInfo, Pose, wrap_angle
from cognav.scenes.categories import GOAL_CATEGORIES, canonical_category
from cognav.scenes.scene import ObjectInstance, Scene
from cognav.sim.geodesic import (
    VIEW_POINT_RADIUS,
    GoalDistance,
    geodesic_field,
    instance_view_points,
)

#: Start headings are multiples of this angle (radians).
YAW_STEP = math.radians(30.0)
_OPENING = np.ones((3, 3), dtype=bool)
#: At most this many view points per goal instance are written to an episode file.
MAX_VIEW_POINTS = 50
#: Extensions stripped from a file's scene id to get the scene name.
_SCENE_SUFFIXES = (".glb", ".basis", ".ply", ".obj", ".navmesh", ".house", ".json", ".pbz2")
#: Key under ``info`` that carries goal instance ids when no goals are written.
_GOAL_IDS_KEY = "goal_object_ids"

_Cells = npt.NDArray[np.int64]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Episode:
    """One ObjectNav episode.

    ``start``: world pose (x, y in metres, yaw in radians). ``object_category``: canonical
    category name. ``geodesic_distance``: shortest path length (m) to the nearest view
    point, ``None`` where the source did not say. ``info``: the file's free-form ``info``
    dict (``geodesic_distance`` and, when read, extras such as SemExp's ``floor_id``).
    ``goal_ids``: the goal instances' object ids where known (for files written by cognav,
    :class:`~cognav.scenes.scene.ObjectInstance` ids). ``start_height``: Habitat y (m) of
    the start where known. ``source``: the file the episode was read from (``None`` for
    sampled episodes); it is not part of the episode's identity (not compared).
    """

    episode_id: str
    scene_id: str
    start: Pose
    object_category: str
    geodesic_distance: float | None = None
    info: dict[str, Any] = field(default_factory=dict)
    goal_ids: tuple[int, ...] = ()
    start_height: float | None = None
    source: str | None = field(default=None, compare=False, repr=False)

    def to_info(self, max_steps: int = 500) -> EpisodeInfo:
        """What the agent is told: ids and the target category only."""
        return EpisodeInfo(self.episode_id, self.scene_id, self.object_category, max_steps)


def scene_name_from_id(scene_id: str) -> str:
    """The scene name in a file's scene id: ``"gibson_semantic/Allensville.glb"`` ->
    ``"Allensville"``, ``"hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"`` ->
    ``"TEEsavR23oF"``. Directories and known model extensions are stripped."""
    name = scene_id.replace("\\", "/").rstrip("/").rsplit("/", 1)[-1]
    changed = True
    while changed:
        changed = False
        for suffix in _SCENE_SUFFIXES:
            if name.lower().endswith(suffix) and len(name) > len(suffix):
                name = name[: -len(suffix)]
                changed = True
    return name


# --------------------------------------------------------------------------- sampling


@dataclass(frozen=True)
class SkippedGoal:
    """A (scene, category) the sampler could not use: the scene holds the category but
    ``reason`` says why no episode targets it (``"no view point"``: no instance is seen from
    a navigable cell within the radius; ``"no start"``: view points exist but no start lies
    within the geodesic bounds through passages 3 cells wide)."""

    scene: str
    category: str
    reason: str


class SampledEpisodes(list[Episode]):
    """The episodes :func:`sample_episodes` drew (a plain list of :class:`Episode`), with
    ``skipped``: the (scene, category) pairs it could not use, in category order."""

    skipped: tuple[SkippedGoal, ...]

    def __init__(self, episodes: Sequence[Episode], skipped: Sequence[SkippedGoal] = ()) -> None:
        super().__init__(episodes)
        self.skipped = tuple(skipped)


def sample_episodes(
    scene: Scene,
    n: int,
    seed: int,
    *,
    min_geodesic: float = 1.0,
    max_geodesic: float = math.inf,
    categories: Sequence[str] | None = None,
    radius: float = VIEW_POINT_RADIUS,
) -> SampledEpisodes:
    """``n`` seeded episodes in ``scene``, deterministic for ``(scene, n, seed)``.

    Starts must reach the goal through passages at least three cells wide (a morphological
    opening of ``navigable``), so no episode hinges on a one-cell strand of the map.

    The categories are the goal categories (:data:`GOAL_CATEGORIES`, or ``categories``,
    in that order) that the scene holds and that have a start to go with them; episode
    ``i`` targets category ``(i + f) % k`` (round robin from a seeded first category
    ``f``). A start is the centre of a navigable cell whose geodesic distance to the
    category's view points (``radius`` m) is finite and within
    ``[min_geodesic, max_geodesic]`` metres; starts are drawn without replacement while a
    category's pool lasts. The heading is uniform over multiples of 30 degrees (Habitat's
    starts are arbitrary; a grid of headings keeps files readable).

    A wanted category that the scene holds but that has no view point or no valid start is
    not silently dropped: it is logged as a warning (logger ``cognav.sim.episodes``) naming
    the scene and category, and listed in the result's ``skipped``
    (:class:`SampledEpisodes`, a list of episodes with that attribute).

    Raises:
        ValueError: if ``n`` is negative.
        UnknownCategoryError: if ``categories`` names an unknown category.
        CognavError: if no wanted category has a valid start in the scene.
    """
    if n < 0:
        raise ValueError(f"number of episodes must be non-negative, got {n}")
    wanted: list[str] = []
    for name in GOAL_CATEGORIES if categories is None else categories:
        cat = canonical_category(name)
        if cat not in wanted:
            wanted.append(cat)
    if n == 0:
        return SampledEpisodes([])
    present = scene.categories()
    pools: list[tuple[GoalDistance, _Cells]] = []
    skipped: list[SkippedGoal] = []
    for cat in wanted:
        if cat not in present:
            continue
        goal = GoalDistance.build(scene, cat, radius)
        if not goal.view_points.any():
            skipped.append(SkippedGoal(scene.name, cat, "no view point"))
            continue
        fld = goal.field
        ok = scene.navigable & np.isfinite(fld) & (fld >= min_geodesic) & (fld <= max_geodesic)
        # Only starts that reach the goal through passages at least 3 cells wide: a
        # one-cell-wide strand of navigable cells is a map artefact that an agent moving in
        # 0.25 m steps on 30 degree headings cannot line up with.
        wide = ndimage.binary_opening(scene.navigable, structure=_OPENING)
        ok &= np.isfinite(geodesic_field(wide, goal.view_points & wide, scene.frame.resolution))
        cells = np.flatnonzero(ok)
        if len(cells):
            pools.append((goal, cells))
        else:
            skipped.append(SkippedGoal(scene.name, cat, "no start"))
    if skipped:
        _log.warning(
            "scene %s: no episodes for %s",
            scene.name,
            ", ".join(f"{g.category} ({g.reason})" for g in skipped),
        )
    if not pools:
        raise CognavError(
            f"scene {scene.name}: no navigable start between {min_geodesic} and "
            f"{max_geodesic} m from a reachable {' / '.join(wanted)}"
        )
    rng = np.random.default_rng(seed)
    k = len(pools)
    # The round robin starts at a seeded category, so that a few episodes per scene over
    # many scenes still cover every goal category, not just the first ones.
    first = int(rng.integers(k))
    pools = pools[first:] + pools[:first]
    drawn: list[tuple[_Cells, _Cells]] = []
    for j, (_, cells) in enumerate(pools):
        m = len(range(j, n, k))
        pick = rng.choice(len(cells), size=m, replace=m > len(cells))
        headings = rng.integers(0, round(2.0 * math.pi / YAW_STEP), size=m)
        drawn.append((cells[pick], headings))
    width = scene.frame.shape[1]
    episodes: list[Episode] = []
    for i in range(n):
        j, q = i % k, i // k
        goal = pools[j][0]
        cell = int(drawn[j][0][q])
        row, col = divmod(cell, width)
        x, y = scene.frame.to_world(row, col)
        yaw = wrap_angle(float(drawn[j][1][q]) * YAW_STEP)
        geo = float(goal.field[row, col])
        episodes.append(
            Episode(
                episode_id=f"{scene.name}-{i:04d}",
                scene_id=scene.name,
                start=Pose(x, y, yaw),
                object_category=goal.category,
                geodesic_distance=geo,
                info={"geodesic_distance": geo},
                goal_ids=goal.instance_ids,
                start_height=scene.floor_height,
            )
        )
    return SampledEpisodes(episodes, skipped)


def validate_start(scene: Scene, episode: Episode, tolerance: float = 0.0) -> None:
    """Check that the episode starts on the scene's navigable area.

    ``tolerance`` (m) accepts a start within that distance of a navigable cell centre
    (starts imported from other simulators may sit just off a rasterised navmesh).

    Raises:
        CognavError: ``"episode X: start (x, y) is off the navigable area of scene S"``, the
            coordinates in metres to 2 decimals; an :class:`InputFileError` whose message
            starts with the episode file when the episode was read from one.
    """
    frame = scene.frame
    x, y = float(episode.start.x), float(episode.start.y)
    # Cell centres lie inside the grid's extent: a start farther out than the tolerance
    # (or not finite) is off, and is never turned into cells (no overflow on 1e308).
    x0, x1, y0, y1 = frame.extent
    margin = max(tolerance, 0.0) + frame.resolution if math.isfinite(tolerance) else 0.0
    near = (
        math.isfinite(x)
        and math.isfinite(y)
        and x0 - margin <= x <= x1 + margin
        and y0 - margin <= y <= y1 + margin
    )
    if near:
        row, col = frame.to_cell(x, y)
        if frame.inside(row, col) and scene.navigable[row, col]:
            return
    if near and 0.0 < tolerance < math.inf:
        reach = int(math.ceil(tolerance / frame.resolution))
        r0, r1 = max(row - reach, 0), min(row + reach + 1, frame.shape[0])
        c0, c1 = max(col - reach, 0), min(col + reach + 1, frame.shape[1])
        if r0 < r1 and c0 < c1:
            rr, cc = np.nonzero(scene.navigable[r0:r1, c0:c1])
            if len(rr):
                xs, ys = frame.cells_to_world(rr + r0, cc + c0)
                if float(np.min(np.hypot(xs - x, ys - y))) <= tolerance:
                    return
    problem = (
        f"episode {_shown(episode.episode_id)}: start ({x:.2f}, {y:.2f}) is off the navigable "
        f"area of scene {scene.name}"
    )
    if episode.source is not None:
        raise InputFileError(episode.source, problem)
    raise CognavError(problem)


def _short_repr(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for one-line messages."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _shown(value: object, limit: int = 60) -> str:
    """A value for a one-line message: a printable string as is, anything else as a
    ``repr``; cut to ``limit`` characters."""
    if isinstance(value, str) and value.isprintable():
        text = value
    else:
        try:
            text = repr(value)
        except RecursionError:
            text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- writing


def _goal_entry(
    scene: Scene, inst: ObjectInstance, radius: float, max_view_points: int
) -> dict[str, Any]:
    """Habitat ``ObjectGoal`` dict for one instance, with up to ``max_view_points``."""
    vps = instance_view_points(scene, inst.id, radius)
    rr, cc = np.nonzero(vps)
    if len(rr) > max_view_points:
        sel = np.unique(np.linspace(0, len(rr) - 1, max_view_points).round().astype(np.int64))
        rr, cc = rr[sel], cc[sel]
    xs, ys = scene.frame.cells_to_world(rr, cc)
    cx, cy, cz = inst.center
    view_points = []
    for vx, vy in zip(xs.tolist(), ys.tolist(), strict=True):
        yaw = math.atan2(cy - vy, cx - vx)
        view_points.append(
            {
                "agent_state": {
                    "position": list(world_to_habitat((vx, vy, scene.floor_height))),
                    "rotation": yaw_to_quaternion(yaw),
                }
            }
        )
    room = next((r for r in scene.rooms if r.id == inst.room), None)
    return {
        "object_id": inst.id,
        "object_name": inst.source_name or f"{inst.category}_{inst.id}",
        "object_category": inst.category,
        "room_id": None if inst.room is None else str(inst.room),
        "room_name": None if room is None else room.type,
        "position": list(world_to_habitat((cx, cy, scene.floor_height + cz))),
        "view_points": view_points,
    }


def write_episodes(
    path: str | os.PathLike[str],
    episodes: Sequence[Episode],
    scenes: Mapping[str, Scene] | None = None,
    *,
    radius: float = VIEW_POINT_RADIUS,
    max_view_points: int = MAX_VIEW_POINTS,
) -> None:
    """Write episodes as a Habitat ObjectNav file (gzipped JSON when ``path`` ends in ``.gz``).

    Each episode gets ``episode_id``, ``scene_id``, ``start_position`` (Habitat frame, height
    ``scene.floor_height`` when the scene is given, else ``start_height`` or 0),
    ``start_rotation`` ``[x, y, z, w]``, ``object_category``, ``info`` (with
    ``geodesic_distance`` when known) and ``goals: []``. With ``scenes`` (name -> Scene), the
    file also gets ``goals_by_category`` keyed the way habitat-lab looks goals up,
    ``f"{basename(scene_id)}_{category}"``, each goal with up to ``max_view_points`` view
    points; without them, goal ids travel in ``info["goal_object_ids"]``. The gzip header
    carries no time stamp, so equal episodes give equal bytes.

    Raises:
        CognavError: if an episode's scene is missing from ``scenes``, a number is not
            finite, or the file cannot be written.
    """
    out_path = Path(path)
    task_ids: dict[str, int] = {c: i for i, c in enumerate(GOAL_CATEGORIES)}
    records: list[dict[str, Any]] = []
    wanted_goals: dict[tuple[str, str], None] = {}
    for ep in episodes:
        scene = None
        if scenes is not None:
            scene = scenes.get(ep.scene_id)
            if scene is None:
                raise CognavError(
                    f"{out_path}: episode {ep.episode_id}: scene {ep.scene_id!r} is not among "
                    f"the scenes given ({', '.join(sorted(scenes)) or 'none'})"
                )
            wanted_goals[(ep.scene_id, ep.object_category)] = None
        height = scene.floor_height if scene is not None else (ep.start_height or 0.0)
        info = dict(ep.info)
        if ep.geodesic_distance is not None:
            info["geodesic_distance"] = float(ep.geodesic_distance)
        if ep.goal_ids and scenes is None:
            info[_GOAL_IDS_KEY] = [int(g) for g in ep.goal_ids]
        task_ids.setdefault(ep.object_category, len(task_ids))
        records.append(
            {
                "episode_id": ep.episode_id,
                "scene_id": ep.scene_id,
                "start_position": list(world_to_habitat((ep.start.x, ep.start.y, height))),
                "start_rotation": yaw_to_quaternion(ep.start.yaw),
                "object_category": ep.object_category,
                "info": info,
                "goals": [],
                "start_room": None,
                "shortest_paths": None,
            }
        )
    data: dict[str, Any] = {"episodes": records, "category_to_task_category_id": task_ids}
    if scenes is not None:
        goals_by_category: dict[str, list[dict[str, Any]]] = {}
        for scene_id, cat in wanted_goals:
            scene = scenes[scene_id]
            key = f"{scene_name_from_id(scene_id)}_{cat}"
            goals_by_category[key] = [
                _goal_entry(scene, inst, radius, max_view_points)
                for inst in scene.instances_of(cat)
            ]
        data["goals_by_category"] = goals_by_category
    try:
        text = json.dumps(data, allow_nan=False, separators=(",", ":"))
    except (ValueError, TypeError) as exc:
        raise CognavError(f"{out_path}: cannot write episodes: {exc}") from exc
    payload = text.encode("utf-8")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        if out_path.name.endswith(".gz"):
            buf = io.BytesIO()
            with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0) as gz:
                gz.write(payload)
            payload = buf.getvalue()
        out_path.write_bytes(payload)
    except OSError as exc:
        raise CognavError(f"{out_path}: cannot write episodes: {exc.strerror or exc}") from exc


# --------------------------------------------------------------------------- reading


def _resolve_paths(path_or_glob: str | os.PathLike[str]) -> list[Path]:
    from cognav.data import resolve_data_glob

    text = resolve_data_glob(os.fspath(path_or_glob))  # data:REL -> <data directory>/REL
    if any(ch in text for ch in "*?["):
        matches = sorted(p for p in glob.glob(text) if os.path.isfile(p))
        if not matches:
            raise CognavError(f"no episode files match {text!r}")
        return [Path(p) for p in matches]
    path = Path(text)
    if path.is_dir():
        found = sorted(
            p for p in path.iterdir() if p.is_file() and p.name.endswith((".json.gz", ".json"))
        )
        if not found:
            raise CognavError(f"{path}: no episode files (*.json.gz, *.json) in this folder")
        return found
    if not path.exists():
        raise InputFileError(path, "no such file")
    return [path]


def _load_json(path: Path) -> Any:
    limit = max_decompressed_bytes()
    too_large = InputFileError(
        path,
        f"holds more than {limit // (1024 * 1024)} MiB of JSON "
        f"(set {MAX_DECOMPRESSED_ENV} to change the bound)",
    )
    try:
        if path.stat().st_size > limit:
            raise too_large
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, f"cannot read: {exc.strerror or exc}") from exc
    if raw[:2] == b"\x1f\x8b":
        try:
            with gzip.GzipFile(fileobj=io.BytesIO(raw), mode="rb") as gz:
                raw = gz.read(limit + 1)
        except (OSError, EOFError, zlib.error) as exc:
            raise InputFileError(path, f"corrupt gzip data ({exc})") from exc
        if len(raw) > limit:
            raise too_large
    elif path.name.endswith(".gz"):
        raise InputFileError(path, "not a gzip file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(path, "not UTF-8 JSON text") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(
            path, f"not JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        ) from exc
    except ValueError as exc:  # e.g. an integer literal over sys.get_int_max_str_digits()
        raise InputFileError(path, f"not JSON ({_shown(str(exc), 100)})") from None
    except RecursionError:
        raise InputFileError(path, "not JSON (nested too deeply)") from None


def _is_number(v: object, bound: float = math.inf) -> bool:
    """Whether ``v`` is a JSON number (not a bool) that is finite and within ``+-bound``."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        f = float(v)
    except OverflowError:  # an integer too large for a float
        return False
    return math.isfinite(f) and abs(f) <= bound


class _EpisodeParser:
    """Parses the episodes of one file; every problem names the file, index and field."""

    def __init__(self, path: Path, goals_by_category: Mapping[str, Any]) -> None:
        self.path = path
        self.goals_by_category = goals_by_category

    def fail(self, index: int, field_name: str, problem: str) -> InputFileError:
        return InputFileError(self.path, f"episode {index}: field {field_name!r}: {problem}")

    def numbers(
        self, index: int, raw: Mapping[str, Any], key: str, count: int, bound: float = math.inf
    ) -> list[float]:
        if key not in raw:
            raise self.fail(index, key, "missing")
        value = raw[key]
        if not (
            isinstance(value, list | tuple)
            and len(value) == count
            and all(_is_number(v, bound) for v in value)
        ):
            within = "" if math.isinf(bound) else f" within +-{bound:g}"
            raise self.fail(
                index, key, f"expected {count} finite numbers{within}, got {_short_repr(value)}"
            )
        return [float(v) for v in value]

    def goal_ids(self, index: int, goals: Any, field_name: str) -> tuple[int, ...]:
        if not isinstance(goals, list):
            raise self.fail(index, field_name, "expected a list of goals")
        ids: list[int] = []
        for j, goal in enumerate(goals):
            if not isinstance(goal, dict):
                raise self.fail(index, f"{field_name}[{j}]", "expected an object")
            if "object_id" not in goal:
                continue
            oid = goal["object_id"]
            if isinstance(oid, str) and oid.strip().lstrip("-").isdigit():
                # digits that int() does not take ("2²"), or too many of them, stay a string
                with contextlib.suppress(ValueError):
                    oid = int(oid)
            if not isinstance(oid, int) or isinstance(oid, bool):
                raise self.fail(
                    index, f"{field_name}[{j}].object_id", f"not an integer: {_short_repr(oid)}"
                )
            ids.append(oid)
        return tuple(ids)

    def parse(self, index: int, raw: Any) -> Episode:
        if not isinstance(raw, dict):
            raise InputFileError(self.path, f"episode {index}: expected an object")
        if "episode_id" not in raw:
            raise self.fail(index, "episode_id", "missing")
        eid = raw["episode_id"]
        if isinstance(eid, bool) or not isinstance(eid, str | int) or str(eid) == "":
            raise self.fail(
                index, "episode_id", f"expected a string or integer, got {_short_repr(eid)}"
            )
        raw_scene = raw.get("scene_id")
        if not isinstance(raw_scene, str) or not scene_name_from_id(raw_scene):
            raise self.fail(
                index, "scene_id", f"expected a scene name, got {_short_repr(raw_scene)}"
            )
        scene_id = scene_name_from_id(raw_scene)
        hx, hy, hz = self.numbers(index, raw, "start_position", 3, MAX_COORDINATE_M)
        rotation = self.numbers(index, raw, "start_rotation", 4)
        try:
            yaw = wrap_angle(quaternion_to_yaw(rotation))
        except ValueError as exc:
            raise self.fail(index, "start_rotation", str(exc)) from exc
        raw_cat = raw.get("object_category")
        if not isinstance(raw_cat, str):
            raise self.fail(
                index, "object_category", f"expected a category name, got {_short_repr(raw_cat)}"
            )
        try:
            category = canonical_category(raw_cat)
        except UnknownCategoryError as exc:
            raise self.fail(index, "object_category", str(exc)) from exc
        raw_info = raw.get("info")
        if raw_info is None:
            info: dict[str, Any] = {}
        elif isinstance(raw_info, dict):
            info = dict(raw_info)
        else:
            raise self.fail(index, "info", f"expected an object, got {_short_repr(raw_info)}")
        geo = info.get("geodesic_distance")
        if geo is not None and not (_is_number(geo) and geo >= 0.0):
            raise self.fail(index, "info.geodesic_distance", f"not a distance: {_short_repr(geo)}")
        for extra in ("floor_id", "object_id"):  # SemExp's Gibson fields
            if extra in raw and extra not in info:
                info[extra] = raw[extra]
        info_ids = info.pop(_GOAL_IDS_KEY, None)
        goal_ids: tuple[int, ...] = ()
        if raw.get("goals"):
            goal_ids = self.goal_ids(index, raw["goals"], "goals")
        else:
            base = raw_scene.replace("\\", "/").rsplit("/", 1)[-1]
            for key in (f"{base}_{raw_cat}", f"{scene_id}.glb_{raw_cat}", f"{scene_id}_{category}"):
                if key in self.goals_by_category:
                    goal_ids = self.goal_ids(
                        index, self.goals_by_category[key], f"goals_by_category[{key!r}]"
                    )
                    break
        if not goal_ids and info_ids is not None:
            if not isinstance(info_ids, list):
                raise self.fail(index, f"info.{_GOAL_IDS_KEY}", "expected a list of ids")
            goal_ids = self.goal_ids(
                index, [{"object_id": v} for v in info_ids], f"info.{_GOAL_IDS_KEY}"
            )
        raw_id = str(eid)
        if raw_id.startswith(f"{scene_id}-"):
            episode_id = raw_id
        else:
            episode_id = f"{scene_id}-{raw_id}"
            info["source_episode_id"] = eid
        x, y, _ = habitat_to_world((hx, hy, hz))
        return Episode(
            episode_id=episode_id,
            scene_id=scene_id,
            start=Pose(x, y, yaw),
            object_category=category,
            geodesic_distance=None if geo is None else float(geo),
            info=info,
            goal_ids=goal_ids,
            start_height=hy,
            source=str(self.path),
        )


def _read_file(path: Path) -> list[Episode]:
    data = _load_json(path)
    if not isinstance(data, dict):
        raise InputFileError(path, "expected a JSON object with an 'episodes' list")
    if "episodes" not in data:
        raise InputFileError(path, "missing the 'episodes' list")
    raw_episodes = data["episodes"]
    if not isinstance(raw_episodes, list):
        raise InputFileError(path, "'episodes' is not a list")
    goals = data.get("goals_by_category") or {}
    if not isinstance(goals, dict):
        raise InputFileError(path, "'goals_by_category' is not an object")
    parser = _EpisodeParser(path, goals)
    episodes = [parser.parse(i, raw) for i, raw in enumerate(raw_episodes)]
    first: dict[str, int] = {}
    for i, ep in enumerate(episodes):
        j = first.setdefault(ep.episode_id, i)
        if j != i:
            raise InputFileError(
                path,
                f"episodes {j} and {i} have the same episode_id {_shown(ep.episode_id)} "
                "(ids must be unique: results are resumed by id)",
            )
    return episodes


def read_episodes(path_or_glob: str | os.PathLike[str]) -> list[Episode]:
    """Read episodes from a file, a folder of ``*.json.gz``/``*.json`` files, or a glob;
    one written ``data:REL`` lies in cognav's data directory (:mod:`cognav.data`, e.g.
    ``data:semexp-gibson/val/content/*.json.gz``).

    Accepts cognav's files, Habitat ObjectNav files (goals inline or in
    ``goals_by_category``) and SemExp's Gibson files. Categories become canonical
    (``couch`` -> ``sofa``), scene ids become scene names (``gibson_semantic/Allensville.glb``
    -> ``Allensville``), start positions go to the world frame (the height is kept in
    ``start_height``) and rotations in either ``[x, y, z, w]`` or ``[w, x, y, z]`` become a
    yaw. Episode ids are made unique across scenes: a file's id that does not already start
    with ``"{scene}-"`` becomes ``"{scene}-{id}"`` (the original kept in
    ``info["source_episode_id"]``), since Habitat and SemExp number episodes per scene.
    SemExp's ``floor_id`` and ``object_id`` (a category index) go into ``info``.

    Raises:
        InputFileError: a missing, non-gzip, non-JSON file, a file over
            :func:`~cognav.core.frames.max_decompressed_bytes`, a missing or bad field
            (the message names the file, the episode index and the field), a start beyond
            +-1e6 m, or an ``episode_id`` (after the scene prefix) given twice in one file.
        CognavError: if a glob or folder matches no file.
        DataMissingError: a ``data:`` path or glob with nothing there (the message names
            the fetch command).
    """
    episodes: list[Episode] = []
    for path in _resolve_paths(path_or_glob):
        episodes.extend(_read_file(path))
    return episodes
