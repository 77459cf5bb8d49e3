"""One episode: run an agent in an :class:`~cognav.sim.base.Env` to its end
(:func:`run_episode`), and everything a suite records about it (:func:`execute_episode`:
the results line with failure kind, target visibility and per-component timings, and the
trace files — trace.json, first-person JPEGs, map PNGs)."""

from __future__ import annotations

import json
import logging
import math
import re
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from cognav.agents.base import Agent, Mapped, Traced, UsesLLM
from cognav.core.errors import CognavError
from cognav.core.redact import redact
from cognav.core.types import EpisodeInfo, Observation, Pose
from cognav.eval.failures import (
    FailureRules,
    TargetWatch,
    classify_failure,
    search_diagnostics,
)
from cognav.sim.base import Env, GroundTruth
from cognav.sim.episodes import Episode

if TYPE_CHECKING:
    from cognav.agents.specs import AgentSpec
    from cognav.eval.suite import SuiteConfig


log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeRecord:
    """One finished episode. ``distance_to_goal`` is None when the goal was unreachable from
    where the agent ended (JSON has no infinity). ``protocol``: the measurement protocol
    that scored it (``habitat`` | ``semexp``, :mod:`cognav.sim.protocols`).

    The failure-analysis diagnostics (:mod:`cognav.eval.failures`; None where not known,
    the defaults: :func:`run_episode` leaves them, :func:`execute_episode` fills them):
    ``target_first_visible_step`` (the target in view), ``target_first_detected_step``
    (correctly detected), ``target_first_candidate_step`` / ``false_candidate_first_step``
    (a mapped target-labelled object on / off a true target), ``steps_per_state`` (state ->
    steps), ``verify_path_m`` / ``confirm_path_m`` (metres walked in CV / TC),
    ``decisions``, ``goal_switches`` and ``flip_flops`` (returns to an abandoned goal)."""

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
    protocol: str = "habitat"
    target_first_visible_step: int | None = None
    target_first_detected_step: int | None = None
    target_first_candidate_step: int | None = None
    false_candidate_first_step: int | None = None
    steps_per_state: dict[str, int] | None = None
    verify_path_m: float | None = None
    confirm_path_m: float | None = None
    decisions: int | None = None
    goal_switches: int | None = None
    flip_flops: int | None = None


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


def run_episode(
    sim: Env,
    agent: Agent,
    episode: Episode,
    agent_name: str,
    seed: int,
    on_step: Callable[[Env], None] | None = None,
    on_observation: Callable[[Env, Observation], None] | None = None,
) -> EpisodeRun:
    """Run one episode of ``agent`` in the environment ``sim`` to its end and return its
    record and path.

    ``on_step(env)`` and ``on_observation(env, obs)`` are called after the reset and after
    every step (``obs``: the observation the agent gets next; ``env.done`` tells the last)."""
    t0 = time.perf_counter()
    obs = sim.reset(episode)
    start_dtg = sim.distance_to_goal()
    agent.reset(
        EpisodeInfo(
            episode_id=episode.episode_id,
            scene_id=episode.scene_id,
            object_category=episode.object_category,
            max_steps=sim.max_steps,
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
    usage: dict[str, int] = agent.llm_usage() if isinstance(agent, UsesLLM) else {}
    record = EpisodeRecord(
        episode_id=episode.episode_id,
        scene=sim.scene_name,
        object_category=episode.object_category,
        success=bool(res.success),
        spl=float(res.spl),
        soft_spl=float(res.soft_spl),
        distance_to_goal=float(dtg) if math.isfinite(dtg) else None,
        steps=sim.steps,
        wall_time_s=round(time.perf_counter() - t0, 4),
        path_length=float(res.path_length),
        collisions=sim.collisions,
        called_stop=bool(res.called_stop),
        agent=agent_name,
        seed=seed,
        llm_calls=usage.get("llm_calls", 0),
        llm_prompt_tokens=usage.get("llm_prompt_tokens", 0),
        llm_completion_tokens=usage.get("llm_completion_tokens", 0),
        protocol=res.protocol,
    )
    return EpisodeRun(
        record=record,
        path=list(sim.path),
        start_distance_to_goal=float(start_dtg) if math.isfinite(start_dtg) else None,
        act_s=act_s,
        sim_s=sim_s,
    )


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


def trace_dir_name(variant: str, episode_id: str) -> str:
    """``episodes/<variant>/<episode_id>`` (characters outside ``[A-Za-z0-9._+-]`` -> ``_``),
    relative to the results folder."""
    safe = re.sub(r"[^A-Za-z0-9._+-]", "_", episode_id) or "_"
    return f"{EPISODES_DIR}/{variant}/{safe}"


def _llm_latency(agent: Agent) -> float:
    """Seconds the agent has spent waiting for LLM answers so far (0 without an LLM)."""
    return float(agent.llm_latency_s()) if isinstance(agent, UsesLLM) else 0.0


def episode_timings(
    trace: Mapping[str, Any] | None,
    run: EpisodeRun,
    engine: str | None,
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
        truth: GroundTruth | None,
        watch: TargetWatch,
        target: str,
        save_frames: bool,
        frame_every: int,
        frame_width: int,
        map_every: int | None,
    ) -> None:
        self.agent = agent
        self.truth = truth
        self.watch = watch
        self.target = target
        self.save_frames = save_frames
        self.frame_every = frame_every
        self.frame_width = frame_width
        self.map_every = map_every
        self.frames: list[tuple[int, bytes]] = []
        self.maps: list[tuple[int, bytes]] = []
        self._decisions_seen = 0

    def __call__(self, sim: Env, obs: Observation) -> None:
        ids = self.truth.instance_ids() if self.truth is not None else None
        self.watch.observe(obs, done=sim.done, ids=ids)
        if not self.save_frames:
            return
        if obs.step % self.frame_every == 0 or sim.done:
            self.frames.append((obs.step, _encode_jpeg(obs.rgb, self.frame_width)))
        self._maybe_map(sim)

    def _maybe_map(self, sim: Env) -> None:
        agent = self.agent
        if not isinstance(agent, Mapped):
            return
        step: int | None = None
        decisions = agent.decision_steps()
        if self.map_every is None and decisions is not None:
            if len(decisions) > self._decisions_seen:
                self._decisions_seen = len(decisions)
                step = int(decisions[-1])
        else:
            every = self.map_every or 10
            last = sim.steps - 1  # the step whose observation the agent last mapped
            if last >= 0 and (last % every == 0 or sim.done):
                step = last
        if step is None or (self.maps and self.maps[-1][0] == step):
            return
        img = agent.map_picture(list(sim.path), target_px=480)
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
    sim: Env,
    truth: GroundTruth | None,
    suite: SuiteConfig,
    variant: AgentSpec,
    episode: Episode,
    rules: FailureRules | None = None,
) -> EpisodeOutput:
    """Build ``variant``'s agent for the environment ``sim`` (with the world's ground truth
    ``truth`` for the simulated detector, privileged agents and the failure analysis; None
    where the world has none), run ``episode`` and return its results line
    (every :class:`EpisodeRecord` field plus ``variant``, ``fingerprint``, ``failure``,
    ``start_distance_to_goal``, ``target_seen``, ``target_first_seen_step``,
    ``target_seen_by``, ``timings``, ``timing_calls``, ``states``, ``trace_dir``) and, when
    the suite saves traces for it, the trace files."""
    from cognav.agents.specs import BuildContext

    agent = variant.build(BuildContext(seed=suite.seed, truth=truth))
    target = episode.object_category
    cats = truth.instance_categories() if truth is not None else {}
    target_ids = [i for i, c in cats.items() if c == target]
    watch = TargetWatch(
        target_ids, target, agent=agent, rules=rules, goal_offset=_goal_offset(truth, target)
    )
    recorder = _Recorder(
        agent,
        truth,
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
    trace: dict[str, Any] | None = agent.trace() if isinstance(agent, Traced) else None
    diag = search_diagnostics(
        trace.get("states") if trace is not None else None,
        (trace.get("decisions") or []) if trace is not None else [],
        run.path,
        rules,
    )
    run.record = replace(
        run.record,
        target_first_visible_step=watch.first_visible_step,
        target_first_detected_step=watch.first_detected_step,
        target_first_candidate_step=watch.first_candidate_step,
        false_candidate_first_step=watch.first_false_candidate_step,
        steps_per_state=diag.steps_per_state if trace is not None else None,
        verify_path_m=round(diag.verify_path_m, 3) if trace is not None else None,
        confirm_path_m=round(diag.confirm_path_m, 3) if trace is not None else None,
        decisions=diag.decisions if trace is not None else None,
        goal_switches=diag.goal_switches if trace is not None else None,
        flip_flops=diag.flip_flops if trace is not None else None,
    )
    rec = run.record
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
        fingerprint=suite.fingerprint(variant),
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
        safe = redact(json.loads(json.dumps(doc, default=json_default)))
        text = json.dumps(safe, separators=(",", ":")) + "\n"
        files.append((f"{tdir}/trace.json", text.encode()))
    return EpisodeOutput(line=line, files=files)


def _goal_offset(truth: GroundTruth | None, target: str) -> Callable[[float, float], float] | None:
    """World (x, y) -> metres to the nearest view point of ``target`` (ground truth), for
    judging the agent's candidates; None without truth or view points."""
    if truth is None:
        return None
    try:
        goal = truth.goal_distance(target)
    except (CognavError, KeyError, ValueError):
        return None
    vps = np.asarray(goal.view_points, dtype=np.bool_)
    if not vps.any():
        return None
    from scipy import ndimage

    dist = ndimage.distance_transform_edt(~vps) * float(goal.frame.resolution)
    frame = goal.frame

    def offset(x: float, y: float) -> float:
        row, col = frame.to_cell(x, y)
        if not (0 <= row < dist.shape[0] and 0 <= col < dist.shape[1]):
            return math.inf
        return float(dist[row, col])

    return offset


def json_default(o: object) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)
