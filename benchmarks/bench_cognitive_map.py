"""Benchmark of the whole cognitive map per step (:class:`cognav.mapping.CognitiveMap`), one core.

Run as ``python benchmarks/bench_cognitive_map.py [--seed S] [--steps N] [--png PATH]``.

Records an exploration-like run in a procedural house
(:func:`cognav.scenes.procedural.generate_house`) with the embedded renderer at 640x480: a
360 degree spin at the start, then the privileged :class:`~cognav.agents.oracle.OracleAgent`
walks a real shortest path to each goal category in turn (the next leg starts where the
last one stopped), with the calibrated :class:`~cognav.perception.SimDetector`. The
recorded observations and detections are replayed into fresh cognitive maps at M = 960 and
M = 480 (numba and OpenCV on one thread), and the map's own per-component timings are
reported (median and 90th percentile, ms):

* ``occupancy``, ``scene_graph`` (instance fusion + relation edges), ``projection``
  (instance layer), ``frontiers``, their sum per step ("occupancy + instance update") and
  the whole ``update`` per step (landmark rebuild steps included);
* the landmark graph build and its room typing, per build. Besides the scheduled builds
  (every 10 steps) a second replay rebuilds on demand after every step, so the distribution
  covers every map state of the run.

Wall times come from the map's own ``timings``; the CPU time (``time.process_time``) of the
whole update and of the builds is printed too: on a machine shared with other jobs the wall
time includes waiting for the core, the CPU time does not.

The paper's time table reports 1.8 s per scene-graph update and 0.85 s per landmark-graph
update; the target is >= 20x faster (<= 90 ms and <= 40 ms). The M = 960 map at the end is
written to ``--png`` (default ``/tmp/cogmap_check.png``) by
:func:`cognav.report.cognitive_map_view.save_cognitive_map`.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import time

import cv2
import numba
import numpy as np

from cognav.agents.oracle import OracleAgent
from cognav.core.types import Action, Detection, Observation, Pose
from cognav.mapping import CognitiveMap, CognitiveMapConfig, OccupancyConfig
from cognav.perception import SimDetector
from cognav.report.cognitive_map_view import save_cognitive_map
from cognav.scenes.categories import GOAL_CATEGORIES
from cognav.scenes.procedural import generate_house
from cognav.sim.env import Simulator
from cognav.sim.episodes import Episode, sample_episodes

#: The paper's time table (ms): scene-graph update and landmark-graph update per call.
PAPER_SCENE_GRAPH_MS = 1800.0
PAPER_LANDMARK_MS = 850.0
SPEEDUP_TARGET = 20.0
#: Replayed steps excluded from the statistics (JIT compilation, first-call caches).
WARMUP = 3


def record(
    seed: int, steps: int
) -> tuple[list[Observation], list[list[Detection]], str, list[Pose]]:
    """Drive the oracle through the house; returns observations, detections, the first
    goal category and the poses."""
    scene = generate_house(seed)
    sim = Simulator(scene)
    detector = SimDetector({i.id: i.category for i in scene.instances}, seed=seed)
    detector.reset(seed)
    present = [c for c in GOAL_CATEGORIES if scene.instances_of(c)]
    first = sample_episodes(scene, 1, seed=seed)[0]
    order = [first.object_category] + [c for c in present if c != first.object_category]
    obs = sim.reset(first)
    observations = [obs]
    detections = [detector.detect(obs)]
    spin = [Action.TURN_LEFT] * 12
    leg = 0
    agent = OracleAgent(sim)
    agent.reset(first.to_info())
    while len(observations) < steps:
        action = spin.pop() if spin else agent.act(obs)
        if action is Action.STOP or sim.done:
            leg += 1
            if leg >= 3 * len(order):
                break
            cat = order[leg % len(order)]
            ep = Episode(f"leg{leg}", scene.name, sim.pose, cat)
            sim.reset(ep)
            agent.reset(ep.to_info())
            continue
        obs = sim.step(action)
        observations.append(obs)
        detections.append(detector.detect(obs))
    return observations, detections, first.object_category, [o.pose for o in observations]


def replay(
    size: int,
    observations: list[Observation],
    detections: list[list[Detection]],
    rebuild_each_step: bool = False,
) -> tuple[CognitiveMap, list[float], list[float]]:
    """Replay the run into a fresh map (after one warm-up pass: JIT compilation, caches).

    Returns the map (its ``timings`` are wall times) and the CPU seconds per ``update`` and,
    with ``rebuild_each_step``, per extra :meth:`CognitiveMap.rebuild_landmarks` after every
    update (CPU time is what a busy machine does not inflate)."""
    cmap = CognitiveMap(CognitiveMapConfig(occupancy=OccupancyConfig(size=size)))
    cpu_update: list[float] = []
    cpu_build: list[float] = []
    for _ in range(2):
        cmap.reset(observations[0].pose)
        cpu_update.clear()
        cpu_build.clear()
        for obs, dets in zip(observations, detections, strict=True):
            c0 = time.process_time()
            cmap.update(obs, dets)
            c1 = time.process_time()
            cpu_update.append(c1 - c0)
            if rebuild_each_step:
                cmap.rebuild_landmarks()
                cpu_build.append(time.process_time() - c1)
    return cmap, cpu_update, cpu_build


def stats(seconds: list[float], skip: int = WARMUP) -> tuple[float, float, int]:
    a = np.asarray(seconds[skip:] if len(seconds) > skip + 5 else seconds, np.float64) * 1e3
    return float(np.median(a)), float(np.percentile(a, 90)), int(a.size)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--png", default="/tmp/cogmap_check.png")
    args = ap.parse_args()
    numba.set_num_threads(1)
    cv2.setNumThreads(1)

    t0 = time.perf_counter()
    observations, detections, target, poses = record(args.seed, args.steps)
    n_det = sum(len(d) for d in detections)
    print(
        f"recorded {len(observations)} steps (640x480, SimDetector: {n_det} detections) "
        f"in procedural house {args.seed} in {time.perf_counter() - t0:.1f} s"
    )
    rows: list[tuple[str, ...]] = []
    figures: dict[int, dict[str, tuple[float, float, int]]] = {}
    for size in (960, 480):
        cmap, cpu_update, _ = replay(size, observations, detections)
        every, _, cpu_build = replay(size, observations, detections, rebuild_each_step=True)
        t = cmap.timings
        per_step = [
            sum(parts)
            for parts in zip(t["occupancy"], t["scene_graph"], t["projection"], strict=True)
        ]
        # In ``every`` an on-demand build follows each update (so after step 0 the
        # schedule never fires): one build per step, over every map state of the run.
        lt = every.timings
        builds = [a + b for a, b in zip(lt["landmarks"], lt["room_types"], strict=True)]
        fig = {
            "occupancy": stats(t["occupancy"]),
            "scene_graph": stats(t["scene_graph"]),
            "projection": stats(t["projection"]),
            "frontiers": stats(t["frontiers"]),
            "occupancy + instance update": stats(per_step),
            "update() total per step": stats(t["total"]),
            "update() total per step, CPU time": stats(cpu_update),
            "landmark build (scheduled)": stats(t["landmarks"], skip=1),
            "room types (scheduled)": stats(t["room_types"], skip=1),
            "landmark build + rooms (every step)": stats(builds),
            "landmark build + rooms, CPU time": stats(cpu_build),
        }
        figures[size] = fig
        for name, (med, p90, n) in fig.items():
            rows.append((f"M={size}", name, f"{med:8.2f}", f"{p90:8.2f}", str(n)))
        if size == 960:
            lg = cmap.landmarks
            print(
                f"M=960 final map: {len(cmap.instances())} instances, "
                f"{len(cmap.scene_graph.edges())} edges, {len(cmap.frontiers())} frontiers, "
                f"{0 if lg is None else len(lg) - 1} landmarks"
            )
            out = save_cognitive_map(cmap, args.png, target=target, trajectory=poses)
            print(f"wrote {out}")

    print()
    print(f"{'map':6s} {'component':38s} {'median ms':>9s} {'p90 ms':>8s} {'n':>5s}")
    for r in rows:
        print(f"{r[0]:6s} {r[1]:38s} {r[2]:>9s} {r[3]:>8s} {r[4]:>5s}")

    print()
    print("against the paper's time table (ratio = paper / ours; target >= 20x):")
    for size in (960, 480):
        fig = figures[size]
        for name, paper, budget, keys in (
            (
                "scene-graph update",
                PAPER_SCENE_GRAPH_MS,
                90.0,
                ("occupancy + instance update", "update() total per step, CPU time"),
            ),
            (
                "landmark-graph update",
                PAPER_LANDMARK_MS,
                40.0,
                ("landmark build + rooms (every step)", "landmark build + rooms, CPU time"),
            ),
        ):
            for clock, key in zip(("wall", "CPU"), keys, strict=True):
                med, p90, _ = fig[key]
                ok = "meets" if p90 <= budget else ("median meets" if med <= budget else "misses")
                print(
                    f"  M={size:4d} {name:22s} {clock:4s} paper {paper:5.0f} ms | ours median "
                    f"{med:6.1f} ms ({paper / max(med, 1e-9):6.1f}x), p90 {p90:6.1f} ms "
                    f"({paper / max(p90, 1e-9):6.1f}x) | budget {budget:.0f} ms: {ok}"
                )
    print(
        "  (the CPU line of the scene-graph update is the whole update() per step: occupancy,"
        " instances, frontiers and the scheduled landmark builds)"
    )


if __name__ == "__main__":
    main()
