"""Episodes for a run: loaded from an episode SPEC and paired with their scenes.

* :func:`load_episodes`: ``sample:N`` (N seeded episodes per scene) or a path/glob of
  Habitat ``.json.gz`` / SemExp episode files (``data:REL`` in cognav's data directory);
* :func:`scene_key`: the scene name an episode's ``scene_id`` refers to;
* :func:`episode_scene_name`: that name on the episode's floor (SemExp's ``floor_id``:
  floors > 0 are the scenes ``f"{scene}_{floor}"``, as the SemExp importer names them);
* :func:`match_episodes`: (scene, episode) pairs, checked before anything runs (every
  episode's scene is loaded, its start is navigable, its goal category is in the scene, and
  no (scene, episode id) appears twice — results are keyed by it);
* :class:`RunItem`: one episode to run, by scene name (with the cognav scene for ``env:
  sim``, none for ``env: habitat``); :func:`items_of_pairs` and :func:`habitat_items` (an
  environment's own episodes, e.g. habitat's dataset, keyed by
  :func:`~cognav.sim.episodes.scene_name_from_id` of their ``scene_id`` and checked for
  repeated (scene, episode id)).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from cognav.core.errors import CognavError, SpecError
from cognav.scenes.scene import Scene
from cognav.sim.episodes import Episode, scene_name_from_id, validate_start


@dataclass(frozen=True)
class RunItem:
    """One episode to run: ``scene_name`` (the results lines' ``scene``), the ``episode``,
    and the cognav ``scene`` it runs in (None where the environment brings its own scenes,
    ``env: habitat``)."""

    scene_name: str
    episode: Episode
    scene: Scene | None = None


def items_of_pairs(pairs: Iterable[tuple[Scene, Episode]]) -> list[RunItem]:
    """The run items of (scene, episode) pairs (:func:`match_episodes`)."""
    return [RunItem(scene.name, ep, scene) for scene, ep in pairs]


def habitat_items(episodes: Iterable[Episode], where: str = "habitat's dataset") -> list[RunItem]:
    """Run items of an environment's own episodes (no cognav scene): scene name from each
    ``scene_id`` (``hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb`` -> ``TEEsavR23oF``).

    Raises:
        CognavError: one (scene, episode id) twice (results are keyed by it), naming
            ``where``.
    """
    items: list[RunItem] = []
    seen: set[tuple[str, str]] = set()
    for ep in episodes:
        name = scene_name_from_id(ep.scene_id)
        if (name, ep.episode_id) in seen:
            raise CognavError(
                f"{where}: episode {ep.episode_id!r} of scene {name} appears twice; "
                "episode ids must be unique per scene"
            )
        seen.add((name, ep.episode_id))
        items.append(RunItem(name, ep))
    return items


def load_episodes(spec: str, scenes: Sequence[Scene], seed: int) -> list[Episode]:
    """Episode SPEC: ``sample:N`` (N per scene, seeded) or a path/glob of ``.json.gz`` files
    (``data:REL`` in the data directory, e.g. ``data:semexp-gibson/val/content/*.json.gz``;
    resolved by :func:`~cognav.sim.episodes.read_episodes`)."""
    from cognav.sim.episodes import read_episodes, sample_episodes

    if spec.startswith("sample:"):
        n = spec.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise SpecError(f"episode spec {spec!r}: expected sample:N with N >= 1")
        out: list[Episode] = []
        for i, scene in enumerate(scenes):
            out.extend(sample_episodes(scene, int(n), seed=seed + 1000 * i))
        return out
    return read_episodes(spec)


def scene_key(scene_id: str) -> str:
    """Scene name from an episode ``scene_id`` (``gibson_semantic/Allensville.glb`` ->
    ``Allensville``)."""
    base = scene_id.replace("\\", "/").rsplit("/", 1)[-1]
    for ext in (".basis.glb", ".glb", ".json", ".ply", ".navmesh"):
        if base.endswith(ext):
            return base[: -len(ext)]
    return base


def _floor(ep: Episode) -> int:
    """The episode's ``floor_id`` (``info``), 0 when absent."""
    raw = ep.info.get("floor_id")
    if raw is None:
        return 0
    if isinstance(raw, str) and raw.strip().isdigit():
        return int(raw)
    if isinstance(raw, int) and not isinstance(raw, bool) and raw >= 0:
        return raw
    if isinstance(raw, float) and raw.is_integer() and raw >= 0:
        return int(raw)
    where = f" ({ep.source})" if ep.source else ""
    raise CognavError(
        f"episode {ep.episode_id}{where}: floor_id: expected a floor index >= 0, got {raw!r}"
    )


def episode_scene_name(ep: Episode) -> str:
    """The scene an episode runs in: :func:`scene_key` of its ``scene_id``, with
    ``f"_{floor}"`` appended for a ``floor_id`` > 0 (``Allensville`` floor 1 ->
    ``Allensville_1``).

    Raises:
        CognavError: a ``floor_id`` that is not a non-negative integer.
    """
    key = scene_key(ep.scene_id)
    floor = _floor(ep)
    return key if floor == 0 else f"{key}_{floor}"


def match_episodes(
    scenes: Sequence[Scene], episodes: Iterable[Episode]
) -> list[tuple[Scene, Episode]]:
    """Pair each episode with its scene by name (and floor, :func:`episode_scene_name`);
    episodes for absent scenes are an error."""
    by_name = {s.name: s for s in scenes}
    pairs: list[tuple[Scene, Episode]] = []
    missing: set[str] = set()
    for ep in episodes:
        key = episode_scene_name(ep)
        if key in by_name:
            pairs.append((by_name[key], ep))
        else:
            missing.add(key)
    if missing:
        raise CognavError(
            f"episodes name scenes that the scene spec does not load: {', '.join(sorted(missing))}"
            f" (loaded: {', '.join(sorted(by_name)) or 'none'})"
        )
    seen: dict[tuple[str, str], Episode] = {}
    for scene, ep in pairs:  # fail before running anything, not halfway through
        pair = (scene.name, ep.episode_id)
        if pair in seen:  # results are keyed by (variant, scene, episode): one would be lost
            first = seen[pair]
            raise CognavError(
                f"episode {ep.episode_id!r} of scene {scene.name} appears twice "
                f"({first.source or 'sampled'} and {ep.source or 'sampled'}); "
                "episode ids must be unique per scene"
            )
        seen[pair] = ep
        validate_start(scene, ep)
        if not scene.instances_of(ep.object_category):
            raise CognavError(
                f"episode {ep.episode_id}: scene {scene.name} has no {ep.object_category}"
            )
    return pairs
