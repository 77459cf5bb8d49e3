"""Run agents on episodes and record Habitat measures; run whole evaluation suites.

``DIR/results.jsonl`` gets one JSON line per finished episode, appended, flushed and fsynced
as each episode ends (so an interrupted run loses at most the episodes in flight);
re-running into the same folder skips episodes already recorded. ``DIR/summary.json``
aggregates them.

* :func:`run_episode` runs one episode; :func:`run_agent` is the original serial runner of
  one agent (kept for scripts);
* :func:`run_suite` runs a :class:`~cognav.eval.suite.SuiteConfig` (scenes x episodes x
  variants) through the workers of :mod:`cognav.eval.parallel` — the machinery behind both
  ``cognav eval`` and ``cognav run``. Its results folder::

      DIR/suite.yaml        the resolved suite (after --set overrides)
      DIR/results.jsonl     one line per finished episode (see execute_episode)
      DIR/summary.json      per variant, with 95 % CIs (cognav.eval.aggregate)
      DIR/errors.jsonl      episodes that raised (retried by the next run)
      DIR/episodes/<variant>/<episode_id>/trace.json, frames/NNN.jpg, maps/NNN.png
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import shutil
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
import numpy.typing as npt
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from cognav.agents.base import Agent
from cognav.core.errors import CognavError
from cognav.core.redact import redact, redact_text
from cognav.core.types import EpisodeInfo, Observation, Pose
from cognav.eval.failures import FailureRules, TargetWatch, classify_failure
from cognav.scenes.scene import Scene
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, validate_start

if TYPE_CHECKING:
    from cognav.eval.suite import SuiteConfig, VariantSpec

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
    """A record plus what happened along the way (for pictures and timings).

    ``start_distance_to_goal``: DistanceToGoal (m) at the start, None if unreachable;
    ``act_s`` / ``sim_s``: seconds spent in ``agent.act`` and in ``sim.step`` (with its
    rendering) over the episode."""

    record: EpisodeRecord
    path: list[Pose]
    start_distance_to_goal: float | None = None
    act_s: float = 0.0
    sim_s: float = 0.0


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
    on_observation: Callable[[Simulator, Observation], None] | None = None,
) -> EpisodeRun:
    """Run one episode to its end and return its record and path.

    ``on_step(sim)`` and ``on_observation(sim, obs)`` are called after the reset and after
    every step (``obs``: the observation the agent gets next; ``sim.done`` tells the last)."""
    t0 = time.perf_counter()
    obs = sim.reset(episode)
    start_dtg = sim.distance_to_goal()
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
    if on_observation is not None:
        on_observation(sim, obs)
    act_s = sim_s = 0.0
    while not sim.done:
        t1 = time.perf_counter()
        action = agent.act(obs)
        t2 = time.perf_counter()
        obs = sim.step(action)
        t3 = time.perf_counter()
        act_s += t2 - t1
        sim_s += t3 - t2
        if on_step is not None:
            on_step(sim)
        if on_observation is not None:
            on_observation(sim, obs)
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
    return EpisodeRun(
        record=record,
        path=list(sim.path),
        start_distance_to_goal=float(start_dtg) if math.isfinite(start_dtg) else None,
        act_s=act_s,
        sim_s=sim_s,
    )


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


#: Fields every results line must carry, with the JSON types they may have (the
#: :class:`EpisodeRecord` fields that resume, progress and the summaries read).
RESULT_FIELDS: Mapping[str, tuple[type, ...]] = {
    "episode_id": (str, int),
    "scene": (str,),
    "object_category": (str,),
    "success": (bool, int),
    "spl": (int, float),
    "soft_spl": (int, float),
    "steps": (int,),
}
#: Numeric fields a results line may carry (0 when absent).
_OPTIONAL_NUMBERS = (
    "llm_calls",
    "llm_prompt_tokens",
    "llm_completion_tokens",
    "wall_time_s",
    "path_length",
    "collisions",
)


def check_result_line(value: Any, where: str) -> dict[str, Any]:
    """``value`` (one parsed results line) if it is a usable record, else a CognavError
    whose one line starts with ``where`` (``results.jsonl:7``) and names the problem.

    A record is a JSON object with the :data:`RESULT_FIELDS` (``success`` a boolean,
    ``spl``/``soft_spl`` finite numbers, ``steps`` an integer), a ``variant`` or ``agent``
    string, and ``distance_to_goal`` (metres) a number or null."""
    if not isinstance(value, dict):
        raise CognavError(f"{where}: expected a JSON object, got {type(value).__name__}")
    for key, kinds in RESULT_FIELDS.items():
        if key not in value:
            raise CognavError(f"{where}: field {key!r} missing")
        v = value[key]
        if not isinstance(v, kinds) or (kinds != (bool, int) and isinstance(v, bool)):
            raise CognavError(f"{where}: field {key!r}: bad value {_short(v)}")
        if isinstance(v, float) and not math.isfinite(v):
            raise CognavError(f"{where}: field {key!r}: bad value {_short(v)}")
    name = value.get("variant") or value.get("agent")
    if not isinstance(name, str) or not name:
        raise CognavError(f"{where}: field 'variant' (or 'agent') missing or not a string")
    if "distance_to_goal" not in value:
        raise CognavError(f"{where}: field 'distance_to_goal' missing (null when unreachable)")
    dtg = value["distance_to_goal"]
    if dtg is not None and (not isinstance(dtg, int | float) or isinstance(dtg, bool)):
        raise CognavError(f"{where}: field 'distance_to_goal': bad value {_short(dtg)}")
    for key in _OPTIONAL_NUMBERS:
        v = value.get(key, 0)
        if not isinstance(v, int | float) or isinstance(v, bool):
            raise CognavError(f"{where}: field {key!r}: bad value {_short(v)}")
    for key in ("timings", "timing_calls"):
        t = value.get(key)
        if t is None:
            continue
        if not isinstance(t, dict) or not all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool))
            for v in t.values()
        ):
            raise CognavError(f"{where}: field {key!r}: expected an object of numbers")
    return value


def _short(value: Any, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _parse_results(data: bytes, path: Path) -> tuple[list[dict[str, Any]], bool]:
    """The records of a results.jsonl's bytes, and whether its last line is torn.

    A last line without its newline that does not parse as JSON is torn (a crash mid-write):
    it is left out. Every other line must be a record (:func:`check_result_line`), else a
    CognavError naming ``path`` and the line number. A last line that parses is kept."""
    out: list[dict[str, Any]] = []
    lines = data.split(b"\n")
    tail = lines.pop()  # b"" when the file ends with its newline
    for n, raw in enumerate(lines, 1):
        record = _parse_line(raw, f"{path}:{n}")
        if record is not None:
            out.append(record)
    if not tail.strip():
        return out, False
    try:
        parsed = json.loads(tail.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return out, True
    out.append(check_result_line(parsed, f"{path}:{len(lines) + 1}"))
    return out, False


def _parse_line(raw: bytes, where: str) -> dict[str, Any] | None:
    if not raw.strip():
        return None
    try:
        parsed = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise CognavError(f"{where}: not UTF-8 text; fix or remove this line") from None
    except (json.JSONDecodeError, RecursionError) as e:
        problem = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise CognavError(
            f"{where}: not a JSON line ({problem}); fix or remove this line"
        ) from None
    return check_result_line(parsed, where)


def read_results(path: Path) -> list[dict[str, Any]]:
    """The records in a results.jsonl; a torn last line (from a crash) is skipped.

    Raises:
        CognavError: a line that is not a record (not JSON, not an object, a field missing
            or of the wrong type), naming the file and the line number; or an unreadable
            file. Nothing is changed in the file.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return []
    except OSError as e:
        raise CognavError(f"{path}: cannot read ({e.strerror or e})") from None
    out, torn = _parse_results(data, path)
    if torn:
        log.warning("%s: skipping a torn last line", path)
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


# =========================================================================== suites
#
# ``run_suite`` runs every (variant, scene, episode) of a suite through the workers of
# :mod:`cognav.eval.parallel`; the parent alone writes DIR/results.jsonl (one line per
# finished episode, flushed and fsynced), the trace files and DIR/summary.json.

ERRORS_FILE = "errors.jsonl"
LOCK_FILE = ".lock"
SUITE_FILE = "suite.yaml"
EPISODES_DIR = "episodes"

#: Per-episode timing components (``timings``: seconds; ``timing_calls``: executions).
TIMING_COMPONENTS: dict[str, str] = {
    "scene_graph": "CognitiveMap scene-graph update (3-D instance fusion, relation edges) plus "
    "its projection onto the occupancy map; a call is one update",
    "landmark_graph": "landmark graph builds (skeleton, landmarks, targets); a call is one build",
    "room_type": "room-type inference of the landmark graph; a call is one inference",
    "occupancy": "occupancy map update; a call is one step",
    "frontiers": "frontier extraction and clustering; a call is one step",
    "map_update": "the whole CognitiveMap.update; a call is one step",
    "prompting": "llm engine: decision time not spent waiting for the LLM (landmark-centred "
    "prompt building, candidate sets, the evidence engine's fallback choice); a call is one "
    "decision. The evidence engine builds no prompt: 0 s, 0 calls",
    "state_reasoning": "llm engine: time waiting for LLM answers (the client log's latency); a "
    "call is one LLM query. evidence engine: the whole decision; a call is one decision",
    "detection": "detector time; a call is one step",
    "planning": "FMM planner time; a call is one step",
    "agent": "all of Agent.act; a call is one step",
    "sim": "simulator step and rendering; a call is one step",
    "total": "the episode's wall time; a call is one step",
}


def result_key(line: Mapping[str, Any]) -> tuple[str, str, str]:
    """The resume key of a results line: (variant, scene, episode_id). Lines written by an
    older ``cognav run`` have no variant: their agent's name stands in."""
    return (
        str(line.get("variant") or line.get("agent")),
        str(line["scene"]),
        str(line["episode_id"]),
    )


def trace_dir_name(variant: str, episode_id: str) -> str:
    """``episodes/<variant>/<episode_id>`` (characters outside ``[A-Za-z0-9._+-]`` -> ``_``),
    relative to the results folder."""
    safe = re.sub(r"[^A-Za-z0-9._+-]", "_", episode_id) or "_"
    return f"{EPISODES_DIR}/{variant}/{safe}"


def _llm_latency(agent: Agent) -> float:
    """Seconds the agent's policy client has spent on LLM calls so far (0 without one)."""
    client = getattr(getattr(agent, "policy", None), "client", None)
    log_ = getattr(client, "log", None)
    summary_fn = getattr(log_, "summary", None)
    if not callable(summary_fn):
        return 0.0
    return float(summary_fn().get("latency_s", 0.0))


def episode_timings(
    trace: Mapping[str, Any] | None,
    run: EpisodeRun,
    engine: str,
    llm_latency_s: float,
) -> tuple[dict[str, float], dict[str, int]]:
    """Seconds and calls per component for one episode (:data:`TIMING_COMPONENTS`).

    ``trace``: the agent's :meth:`~cognav.agents.cognav_agent.CogNavAgent.trace` (None for
    agents without one: only agent, sim and total are known); ``engine``: the transition
    engine (``evidence``/``llm``); ``llm_latency_s``: LLM seconds spent in the episode."""
    steps = run.record.steps
    secs: dict[str, float] = {
        "agent": run.act_s,
        "sim": run.sim_s,
        "total": run.record.wall_time_s,
    }
    calls: dict[str, int] = {"agent": steps, "sim": steps, "total": steps}
    if trace is not None:
        mt: Mapping[str, Mapping[str, float]] = trace.get("map_timings") or {}

        def total(*keys: str) -> float:
            return float(sum(mt.get(k, {}).get("total_s", 0.0) for k in keys))

        def count(key: str) -> int:
            return int(mt.get(key, {}).get("n", 0))

        secs["scene_graph"] = total("scene_graph", "projection")
        calls["scene_graph"] = count("scene_graph")
        secs["landmark_graph"] = total("landmarks")
        calls["landmark_graph"] = count("landmarks")
        secs["room_type"] = total("room_types")
        calls["room_type"] = count("room_types")
        secs["occupancy"] = total("occupancy")
        calls["occupancy"] = count("occupancy")
        secs["frontiers"] = total("frontiers")
        calls["frontiers"] = count("frontiers")
        secs["map_update"] = total("total")
        calls["map_update"] = count("total")
        ts: Mapping[str, float] = trace.get("timings_s") or {}
        decisions = len(trace.get("decisions") or [])
        reasoning = float(ts.get("reasoning", 0.0))
        if engine == "llm":
            llm = min(max(llm_latency_s, 0.0), reasoning) if reasoning > 0 else llm_latency_s
            secs["prompting"] = reasoning - llm
            calls["prompting"] = decisions
            secs["state_reasoning"] = llm
            calls["state_reasoning"] = run.record.llm_calls
        else:
            secs["prompting"] = 0.0
            calls["prompting"] = 0
            secs["state_reasoning"] = reasoning
            calls["state_reasoning"] = decisions
        secs["detection"] = float(ts.get("detection", 0.0))
        calls["detection"] = steps
        secs["planning"] = float(ts.get("planning", 0.0))
        calls["planning"] = steps
    return {k: round(v, 6) for k, v in secs.items()}, calls


def _json_default(o: object) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)


@dataclass
class EpisodeOutput:
    """What one finished episode produces: its results line and the files of its trace
    (paths relative to the results folder)."""

    line: dict[str, Any]
    files: list[tuple[str, bytes]]


class _Recorder:
    """The per-observation hook of one episode: the target watch, and (with frames on) the
    first-person JPEGs and the cognitive-map PNGs."""

    def __init__(
        self,
        agent: Agent,
        watch: TargetWatch,
        target: str,
        save_frames: bool,
        frame_every: int,
        frame_width: int,
        map_every: int | None,
    ) -> None:
        self.agent = agent
        self.watch = watch
        self.target = target
        self.save_frames = save_frames
        self.frame_every = frame_every
        self.frame_width = frame_width
        self.map_every = map_every
        self.frames: list[tuple[int, bytes]] = []
        self.maps: list[tuple[int, bytes]] = []
        self._decisions_seen = 0

    def __call__(self, sim: Simulator, obs: Observation) -> None:
        self.watch.observe(obs, done=sim.done)
        if not self.save_frames:
            return
        if obs.step % self.frame_every == 0 or sim.done:
            self.frames.append((obs.step, _encode_jpeg(obs.rgb, self.frame_width)))
        self._maybe_map(sim)

    def _maybe_map(self, sim: Simulator) -> None:
        from cognav.mapping.cognitive_map import CognitiveMap
        from cognav.mapping.occupancy import OccupancyMap

        the_map = getattr(self.agent, "map", None)
        decisions = getattr(self.agent, "decisions", None)
        step: int | None = None
        if self.map_every is None and isinstance(decisions, list):
            if len(decisions) > self._decisions_seen:
                self._decisions_seen = len(decisions)
                step = int(getattr(decisions[-1], "step", sim.steps - 1))
        else:
            every = self.map_every or 10
            last = sim.steps - 1  # the step whose observation the agent last mapped
            if last >= 0 and (last % every == 0 or sim.done):
                step = last
        if step is None or (self.maps and self.maps[-1][0] == step):
            return
        if isinstance(the_map, CognitiveMap):
            img = the_map.visualize(
                target=self.target, path=list(sim.path), max_scale=2, target_px=480
            )
        elif isinstance(the_map, OccupancyMap):
            img = np.ascontiguousarray(np.flipud(the_map.visualize(the_map.crop_box())))
        else:
            return
        self.maps.append((step, _encode_png(img)))


def _encode_jpeg(rgb: npt.NDArray[np.uint8], width: int, quality: int = 80) -> bytes:
    import cv2

    h, w = rgb.shape[:2]
    img: npt.NDArray[Any] = rgb
    if w > width:
        img = cv2.resize(rgb, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(img[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise CognavError("could not encode a frame as JPEG")
    return bytes(buf.tobytes())


def _encode_png(rgb: npt.NDArray[np.uint8]) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise CognavError("could not encode a map picture as PNG")
    return bytes(buf.tobytes())


def execute_episode(
    sim: Simulator,
    suite: SuiteConfig,
    variant: VariantSpec,
    episode: Episode,
    rules: FailureRules | None = None,
) -> EpisodeOutput:
    """Build ``variant``'s agent for ``sim``, run ``episode`` and return its results line
    (every :class:`EpisodeRecord` field plus ``variant``, ``fingerprint``, ``failure``,
    ``start_distance_to_goal``, ``target_seen``, ``target_first_seen_step``,
    ``target_seen_by``, ``timings``, ``timing_calls``, ``states``, ``trace_dir``) and, when
    the suite saves traces for it, the trace files."""
    from cognav.agents.registry import make_agent

    agent = make_agent(variant.agent, sim, suite.seed, variant.options())
    target = episode.object_category
    target_ids = [i.id for i in sim.scene.instances_of(target)]
    watch = TargetWatch(target_ids, target, agent=agent, rules=rules)
    recorder = _Recorder(
        agent,
        watch,
        target,
        suite.save_frames,
        suite.frame_every,
        suite.frame_width,
        suite.map_every,
    )
    latency0 = _llm_latency(agent)
    run = run_episode(sim, agent, episode, variant.agent, suite.seed, on_observation=recorder)
    latency = _llm_latency(agent) - latency0
    rec = run.record
    trace_fn = getattr(agent, "trace", None)
    trace: dict[str, Any] | None = trace_fn() if callable(trace_fn) else None
    timings, timing_calls = episode_timings(trace, run, variant.engine, latency)
    failure = classify_failure(
        success=rec.success,
        called_stop=rec.called_stop,
        distance_to_goal=rec.distance_to_goal,
        start_distance_to_goal=run.start_distance_to_goal,
        target_seen=watch.seen,
        path=run.path,
        collisions=rec.collisions,
        steps=rec.steps,
        rules=rules,
    )
    save = suite.traces_for(variant)
    tdir = trace_dir_name(variant.label, rec.episode_id)
    line: dict[str, Any] = asdict(rec)
    line.update(
        variant=variant.label,
        fingerprint=variant.fingerprint(suite.sim, suite.seed),
        failure=failure,
        start_distance_to_goal=run.start_distance_to_goal,
        target_seen=watch.seen,
        target_first_seen_step=watch.first_seen_step,
        target_seen_by=watch.source,
        timings=timings,
        timing_calls=timing_calls,
        states=list(trace["states"]) if trace is not None and "states" in trace else None,
        trace_dir=tdir if save else None,
    )
    files: list[tuple[str, bytes]] = []
    if save:
        doc: dict[str, Any] = (
            dict(trace)
            if trace is not None
            else {
                "target": target,
                "states": None,
                "decisions": [],
                "timings_s": {},
                "map_timings": {},
            }
        )
        frames = [(f"frames/{s:03d}.jpg", s, b) for s, b in recorder.frames]
        maps = [(f"maps/{s:03d}.png", s, b) for s, b in recorder.maps]
        doc.update(
            record=line,
            path=[[p.x, p.y, p.yaw] for p in run.path],
            frames=[{"step": s, "file": f} for f, s, _ in frames],
            maps=[{"step": s, "file": f} for f, s, _ in maps],
            scene=rec.scene,
            episode_id=rec.episode_id,
            variant=variant.label,
        )
        files.extend((f"{tdir}/{f}", b) for f, _, b in frames + maps)
        safe = redact(json.loads(json.dumps(doc, default=_json_default)))
        text = json.dumps(safe, separators=(",", ":")) + "\n"
        files.append((f"{tdir}/trace.json", text.encode()))
    return EpisodeOutput(line=line, files=files)


class ResultsStore:
    """``DIR/results.jsonl``, written by one process: one JSON line per finished episode,
    flushed and fsynced before :meth:`append` returns. Opening repairs the end of the file
    so that the next line starts cleanly: a torn last line (from a crash mid-write, not
    JSON) is cut off; a last line that parses but lost its newline gets the newline (it is
    a finished episode, and :meth:`read` counted it)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh: TextIO | None = None

    def read(self) -> list[dict[str, Any]]:
        return read_results(self.path)

    def __enter__(self) -> ResultsStore:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                _, torn = _parse_results(data, self.path)
                with self.path.open("r+b") as f:
                    if torn:
                        keep = data.rfind(b"\n") + 1
                        log.warning(
                            "%s: cutting off a torn last line (%d bytes)",
                            self.path,
                            len(data) - keep,
                        )
                        f.truncate(keep)
                    else:
                        f.seek(0, os.SEEK_END)
                        f.write(b"\n")
                    f.flush()
                    os.fsync(f.fileno())
        self._fh = self.path.open("a", encoding="utf-8")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def append(self, line: Mapping[str, Any]) -> None:
        if self._fh is None:
            raise RuntimeError("ResultsStore: use it as a context manager")
        self._fh.write(json.dumps(line, sort_keys=True, default=_json_default) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())


def suite_yaml(suite: SuiteConfig) -> str:
    """``DIR/suite.yaml``: the resolved suite as YAML, with every secret (URL credentials,
    key-like query values) replaced by ``***`` (:func:`cognav.core.redact.redact`)."""
    import yaml

    data = redact(suite.model_dump(mode="json"))
    return str(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_episode_files(out_dir: Path, output: EpisodeOutput) -> None:
    """Write a finished episode's trace files (its folder is replaced whole)."""
    tdir = output.line.get("trace_dir")
    if tdir:
        target = out_dir / str(tdir)
        if target.exists():
            shutil.rmtree(target)
    for rel, data in output.files:
        _write_atomic(out_dir / rel, data)


class SuiteProgress:
    """Progress on stderr: a rich progress bar per variant (ETA, running SR/SPL) when the
    console is a terminal, and one line per finished episode; nothing with ``quiet``."""

    def __init__(
        self,
        variants: Sequence[str],
        totals: Mapping[str, int],
        done: Sequence[Mapping[str, Any]],
        console: Console | None = None,
        quiet: bool = False,
    ) -> None:
        self.console = console or Console(stderr=True)
        self.quiet = quiet
        self.variants = list(variants)
        self.totals = dict(totals)
        self._stats: dict[str, list[tuple[bool, float]]] = {v: [] for v in variants}
        for line in done:
            name = result_key(line)[0]
            if name in self._stats:
                self._stats[name].append((bool(line["success"]), float(line["spl"])))
        self.bar: Progress | None = None
        self._tasks: dict[str, TaskID] = {}
        if not quiet and self.console.is_terminal:
            self.bar = Progress(
                TextColumn("{task.description:<20}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[stats]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=self.console,
                transient=False,
            )

    def _text(self, name: str) -> str:
        st = self._stats[name]
        if not st:
            return "SR  -    SPL  -   "
        sr = sum(s for s, _ in st) / len(st)
        spl = sum(p for _, p in st) / len(st)
        return f"SR {sr:.2f} SPL {spl:.2f}"

    def __enter__(self) -> SuiteProgress:
        if self.bar is not None:
            for name in self.variants:
                self._tasks[name] = self.bar.add_task(
                    name,
                    total=self.totals.get(name, 0),
                    completed=len(self._stats[name]),
                    stats=self._text(name),
                )
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()

    def finished(self, line: Mapping[str, Any]) -> None:
        name = result_key(line)[0]
        if name not in self._stats:
            return
        self._stats[name].append((bool(line["success"]), float(line["spl"])))
        if self.bar is not None:
            self.bar.update(self._tasks[name], advance=1, stats=self._text(name))
        if not self.quiet:
            mark = "[green]✓[/]" if line["success"] else "[red]✗[/]"
            why = f" [dim]{line.get('failure')}[/]" if line.get("failure") else ""
            what = f"{name} {line['scene']} {line['episode_id']} {line['object_category']}"
            self.console.print(
                f"{mark} {escape(what)}: spl={float(line['spl']):.2f} steps={line['steps']} "
                f"({float(line['wall_time_s']):.1f}s){why}",
                highlight=False,
                soft_wrap=True,
            )

    def failed(self, variant: str, scene: str, episode_id: str, error: str) -> None:
        if not self.quiet:
            first = error.strip().splitlines()[-1] if error.strip() else "error"
            self.console.print(
                f"[red]![/] {escape(f'{variant} {scene} {episode_id}: {first}')}",
                highlight=False,
                soft_wrap=True,
            )


def run_suite(
    suite: SuiteConfig,
    out_dir: Path,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    quiet: bool = False,
    console: Console | None = None,
    rules: FailureRules | None = None,
    pairs: Sequence[tuple[Scene, Episode]] | None = None,
) -> dict[str, Any]:
    """Run every (variant, scene, episode) of ``suite`` not yet in ``out_dir/results.jsonl``
    and write ``suite.yaml``, the results, the traces and ``summary.json``.

    Resume: episodes whose (variant, scene, episode_id) is already recorded are skipped, so
    re-running the same command after a crash or ``kill -9`` only runs what is missing.
    A variant whose settings changed since its lines were recorded (another fingerprint) is
    an error. Episodes that raise are logged to ``errors.jsonl`` and the command fails at
    the end (after writing the summary); re-running retries them.

    ``workers``: None = ``suite.workers``; 0 = one per CPU (``local``) or per cluster CPU
    (``ray``). ``backend``: ``local`` (process pool; one worker runs in this process) or
    ``ray`` (``address``: the cluster, None = start a local one). ``pairs``: the (scene,
    episode) pairs when already loaded (default: :meth:`SuiteConfig.load_pairs`).

    Returns the summary (see :mod:`cognav.eval.aggregate`; a one-variant suite also gets
    :func:`summarize`'s flat keys at the top level).
    """
    if backend not in ("local", "ray"):
        raise CognavError(f"--backend {backend!r}: use local or ray")
    n_workers = suite.workers if workers is None else workers
    if n_workers < 0:
        raise CognavError(f"--workers {n_workers}: must be >= 0")
    check_suite_setup(suite)  # a missing backend or key: once, not once per episode
    if pairs is None:
        pairs = suite.load_pairs()  # every input error surfaces before anything runs
    make_output_dir(out_dir)
    with _exclusive(out_dir):
        return _run_suite_locked(
            suite, out_dir, pairs, n_workers, backend, address, quiet, console, rules
        )


def check_suite_setup(suite: SuiteConfig) -> None:
    """Check, before any episode runs, that every variant's LLM/VLM can work here
    (:func:`cognav.reasoning.llm.preflight.check_options_setup`; no server is contacted).

    Raises:
        CognavError: one line naming the suite, the variant and the field.
    """
    from cognav.reasoning.llm.preflight import check_options_setup

    for i, v in enumerate(suite.variants):
        if v.agent != "cognav":
            continue
        try:
            check_options_setup(v.engine, v.scorer, v.llm, v.vlm, where=f"variants[{i}].")
        except CognavError as e:
            raise CognavError(f"suite {suite.name}: variant {v.label!r}: {e}") from None


def make_output_dir(path: Path, flag: str = "--out") -> None:
    """Create the results folder ``path`` (and its parents), or raise a CognavError naming
    it: a file in the way, a parent that is a file, no permission."""
    if path.exists() and not path.is_dir():
        raise CognavError(f"{flag} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CognavError(f"{flag} {path}: cannot create the folder ({e.strerror or e})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise CognavError(f"{flag} {path}: the folder is not writable")


@contextmanager
def _exclusive(out_dir: Path) -> Iterator[None]:
    """Hold ``DIR/.lock`` (an advisory ``flock``, released by the kernel even on
    ``kill -9``) so that two runs never write one results folder at once."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    with (out_dir / LOCK_FILE).open("a") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise CognavError(
                f"{out_dir}: another cognav run is writing this results folder"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _run_suite_locked(
    suite: SuiteConfig,
    out_dir: Path,
    pairs: Sequence[tuple[Scene, Episode]],
    n_workers: int,
    backend: str,
    address: str | None,
    quiet: bool,
    console: Console | None,
    rules: FailureRules | None,
) -> dict[str, Any]:
    from cognav.eval.aggregate import summarize_suite
    from cognav.eval.parallel import Task, WorkerSpec, run_tasks

    prints = suite.fingerprints()
    store = ResultsStore(out_dir / RESULTS_FILE)
    existing = store.read()
    done: set[tuple[str, str, str]] = set()
    for line in existing:
        key = result_key(line)
        fp = line.get("fingerprint")
        if key[0] in prints and fp is not None and fp != prints[key[0]]:
            raise CognavError(
                f"{store.path}: variant {key[0]!r} was recorded with other settings "
                f"(fingerprint {_short(fp)}, now {prints[key[0]]}); write to another --out, "
                "rename the variant, or remove its lines to re-run it"
            )
        done.add(key)
    # only now that the recorded lines are known to belong to this suite
    _write_atomic(out_dir / SUITE_FILE, suite_yaml(suite).encode())
    names = [v.label for v in suite.variants]
    tasks: list[Task] = []
    totals = dict.fromkeys(names, 0)
    wanted: set[tuple[str, str, str]] = set()
    for i, (scene, episode) in enumerate(pairs):
        for variant in suite.variants:
            name = variant.label
            if variant.max_episodes is not None and i >= variant.max_episodes:
                continue
            totals[name] += 1
            wanted.add((name, scene.name, episode.episode_id))
            if (name, scene.name, episode.episode_id) not in done:
                tasks.append(Task(len(tasks), name, scene.name, episode, scene))
    recorded = [line for line in existing if result_key(line) in wanted]
    errors: list[str] = []
    errors_path = out_dir / ERRORS_FILE
    with store, SuiteProgress(names, totals, recorded, console, quiet) as progress:

        def on_outcome(outcome: Any) -> None:
            if outcome.error is not None:
                errors.append(f"{outcome.variant} {outcome.scene} {outcome.episode_id}")
                error = redact_text(outcome.error)
                with errors_path.open("a", encoding="utf-8") as f:
                    f.write(
                        json.dumps(
                            {
                                "variant": outcome.variant,
                                "scene": outcome.scene,
                                "episode_id": outcome.episode_id,
                                "error": error,
                            }
                        )
                        + "\n"
                    )
                progress.failed(outcome.variant, outcome.scene, outcome.episode_id, error)
                return
            output = EpisodeOutput(redact(outcome.line), outcome.files)
            write_episode_files(out_dir, output)
            store.append(output.line)
            progress.finished(output.line)

        if tasks:
            spec = WorkerSpec(suite=suite.model_dump(mode="json"), rules=rules)
            run_tasks(tasks, spec, on_outcome, workers=n_workers, backend=backend, address=address)
    lines = [line for line in store.read() if result_key(line) in wanted]
    summary = summarize_suite(lines, {v.label: v.agent for v in suite.variants}, suite.name)
    if len(suite.variants) == 1:
        v = suite.variants[0]
        summary = {
            **summarize([ln for ln in lines if result_key(ln)[0] == v.label], v.agent),
            **summary,
        }
    _write_atomic(
        out_dir / SUMMARY_FILE,
        (json.dumps(redact(summary), indent=2, default=_json_default) + "\n").encode(),
    )
    if errors:
        raise CognavError(
            f"{len(errors)} episode(s) failed with an error (first: {errors[0]}); details in "
            f"{errors_path}; re-run the same command to retry them"
        )
    return summary
