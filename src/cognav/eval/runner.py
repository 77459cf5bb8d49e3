"""Run agents on episodes and record Habitat measures.

``DIR/results.jsonl`` gets one JSON line per finished episode, appended and flushed as each
episode ends (so an interrupted run loses at most the episode in flight); re-running into
the same folder skips episodes already recorded. ``DIR/summary.json`` aggregates them.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cognav.agents.base import Agent
from cognav.core.errors import CognavError
from cognav.core.types import EpisodeInfo, Pose
from cognav.scenes.scene import Scene
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, validate_start

log = logging.getLogger(__name__)

RESULTS_FILE = "results.jsonl"
SUMMARY_FILE = "summary.json"


@dataclass(frozen=True)
class EpisodeRecord:
    """One finished episode. ``distance_to_goal`` is None when the goal was unreachable from
    where the agent ended (JSON has no infinity)."""

    episode_id: str
    scene: str
    object_category: str
    success: bool
    spl: float
    soft_spl: float
    distance_to_goal: float | None
    steps: int
    wall_time_s: float
    path_length: float
    collisions: int
    called_stop: bool
    agent: str
    seed: int
    llm_calls: int = 0
    llm_prompt_tokens: int = 0
    llm_completion_tokens: int = 0


@dataclass
class EpisodeRun:
    """A record plus what happened along the way (for pictures)."""

    record: EpisodeRecord
    path: list[Pose]


def scene_key(scene_id: str) -> str:
    """Scene name from an episode ``scene_id`` (``gibson_semantic/Allensville.glb`` ->
    ``Allensville``)."""
    base = scene_id.replace("\\", "/").rsplit("/", 1)[-1]
    for ext in (".basis.glb", ".glb", ".json", ".ply", ".navmesh"):
        if base.endswith(ext):
            return base[: -len(ext)]
    return base


def run_episode(
    sim: Simulator,
    agent: Agent,
    episode: Episode,
    agent_name: str,
    seed: int,
    on_step: Callable[[Simulator], None] | None = None,
) -> EpisodeRun:
    """Run one episode to its end and return its record and path."""
    t0 = time.perf_counter()
    obs = sim.reset(episode)
    agent.reset(
        EpisodeInfo(
            episode_id=episode.episode_id,
            scene_id=episode.scene_id,
            object_category=episode.object_category,
            max_steps=sim.config.max_steps,
        )
    )
    if on_step is not None:
        on_step(sim)
    while not sim.done:
        obs = sim.step(agent.act(obs))
        if on_step is not None:
            on_step(sim)
    res = sim.result()
    dtg = res.distance_to_goal
    usage_fn = getattr(agent, "llm_usage", None)
    usage: dict[str, int] = usage_fn() if callable(usage_fn) else {}
    record = EpisodeRecord(
        episode_id=episode.episode_id,
        scene=sim.scene.name,
        object_category=episode.object_category,
        success=bool(res.success),
        spl=float(res.spl),
        soft_spl=float(res.soft_spl),
        distance_to_goal=float(dtg) if math.isfinite(dtg) else None,
        steps=sim.steps,
        wall_time_s=round(time.perf_counter() - t0, 4),
        path_length=float(res.path_length),
        collisions=sim.collisions,
        called_stop=sim.called_stop,
        agent=agent_name,
        seed=seed,
        llm_calls=usage.get("llm_calls", 0),
        llm_prompt_tokens=usage.get("llm_prompt_tokens", 0),
        llm_completion_tokens=usage.get("llm_completion_tokens", 0),
    )
    return EpisodeRun(record=record, path=list(sim.path))


def match_episodes(
    scenes: Sequence[Scene], episodes: Iterable[Episode]
) -> list[tuple[Scene, Episode]]:
    """Pair each episode with its scene by name; episodes for absent scenes are an error."""
    by_name = {s.name: s for s in scenes}
    pairs: list[tuple[Scene, Episode]] = []
    missing: set[str] = set()
    for ep in episodes:
        key = scene_key(ep.scene_id)
        if key in by_name:
            pairs.append((by_name[key], ep))
        else:
            missing.add(key)
    if missing:
        raise CognavError(
            f"episodes name scenes that the scene spec does not load: {', '.join(sorted(missing))}"
            f" (loaded: {', '.join(sorted(by_name)) or 'none'})"
        )
    for scene, ep in pairs:  # fail before running anything, not halfway through
        validate_start(scene, ep)
        if not scene.instances_of(ep.object_category):
            raise CognavError(
                f"episode {ep.episode_id}: scene {scene.name} has no {ep.object_category}"
            )
    return pairs


def read_results(path: Path) -> list[dict[str, Any]]:
    """The records in a results.jsonl; a torn last line (from a crash) is skipped."""
    if not path.exists():
        return []
    out: list[dict[str, Any]] = []
    with path.open() as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                log.warning("%s:%d: skipping a torn line", path, n)
    return out


def _append(path: Path, record: EpisodeRecord) -> None:
    with path.open("a") as f:
        f.write(json.dumps(asdict(record), sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def summarize(records: Sequence[dict[str, Any]], agent: str) -> dict[str, Any]:
    """Aggregate records: means of success/SPL/SoftSPL/DTG, and per category."""

    def mean(values: Sequence[float]) -> float | None:
        return float(sum(values) / len(values)) if values else None

    per_category: dict[str, dict[str, Any]] = {}
    for cat in sorted({r["object_category"] for r in records}):
        rs = [r for r in records if r["object_category"] == cat]
        per_category[cat] = {
            "episodes": len(rs),
            "success": mean([float(r["success"]) for r in rs]),
            "spl": mean([r["spl"] for r in rs]),
        }
    dtgs = [r["distance_to_goal"] for r in records if r["distance_to_goal"] is not None]
    return {
        "agent": agent,
        "episodes": len(records),
        "success": mean([float(r["success"]) for r in records]),
        "spl": mean([r["spl"] for r in records]),
        "soft_spl": mean([r["soft_spl"] for r in records]),
        "distance_to_goal": mean(dtgs),
        "steps": mean([float(r["steps"]) for r in records]),
        "llm_calls": mean([float(r.get("llm_calls", 0)) for r in records]),
        "llm_tokens": mean(
            [
                float(r.get("llm_prompt_tokens", 0) + r.get("llm_completion_tokens", 0))
                for r in records
            ]
        ),
        "per_category": per_category,
    }


def run_agent(
    agent_name: str,
    pairs: Sequence[tuple[Scene, Episode]],
    out_dir: Path,
    make: Callable[[Simulator, int], Agent],
    seed: int = 0,
    config: SimConfig | None = None,
    progress: Callable[[EpisodeRecord], None] | None = None,
) -> dict[str, Any]:
    """Run ``agent_name`` on every (scene, episode), appending to ``out_dir/results.jsonl``
    and writing ``out_dir/summary.json``. Episodes already in results.jsonl are skipped."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results_path = out_dir / RESULTS_FILE
    done = {(r["scene"], r["episode_id"]) for r in read_results(results_path)}
    sims: dict[str, Simulator] = {}
    for scene, episode in pairs:
        if (scene.name, episode.episode_id) in done:
            continue
        sim = sims.get(scene.name)
        if sim is None:
            sims.clear()  # one scene's simulator at a time keeps memory flat
            sim = Simulator(scene, config)
            sims[scene.name] = sim
        agent = make(sim, seed)
        run = run_episode(sim, agent, episode, agent_name, seed)
        _append(results_path, run.record)
        done.add((scene.name, episode.episode_id))
        if progress is not None:
            progress(run.record)
    summary = summarize(read_results(results_path), agent_name)
    (out_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return summary
