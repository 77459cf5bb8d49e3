"""Calibration of the simulated detector (:class:`cognav.perception.SimDetector`).

Run as ``python benchmarks/bench_detector.py [--houses N] [--frames N] [--seed S]``.
Generates ``--houses`` procedural houses, renders ``--frames`` 640x480 views in each (half
from random navigable cells with random headings, half aimed at a random object from 0.8-5 m
with +-20 degrees of jitter; tilt 0 or -30 degrees), runs the default detector on every view
and prints per-category precision (all detections and score >= 0.5), recall (an instance
is visible with >= 100 px), recall per depth bin, and wrong detections per frame; then the
time per ``detect()`` call at 640x480 on one core.
"""

from __future__ import annotations

import argparse
import math
import time

import cv2
import numpy as np

from cognav.core.types import Detection, Observation, Pose
from cognav.perception import DetectionEvaluator, SimDetector, SimDetectorConfig
from cognav.scenes.categories import GOAL_CATEGORIES
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import Scene
from cognav.sim.env import Simulator

#: Context categories shown in the table (the usual sources of goal-label confusions).
CONTEXT_SHOWN = ("picture", "stool", "vase", "sink", "mirror", "laptop", "lamp")


def sample_views(scene: Scene, rng: np.random.Generator, n: int) -> list[tuple[Pose, float]]:
    """``n`` (pose, tilt) views: half random, half aimed at a random instance."""
    rows, cols = np.nonzero(scene.navigable)
    xs, ys = scene.frame.cells_to_world(rows, cols)
    views: list[tuple[Pose, float]] = []
    for k in range(n):
        tilt = 0.0 if rng.random() < 0.75 else -math.radians(30.0)
        if k % 2 == 0 or not scene.instances:
            i = int(rng.integers(len(xs)))
            views.append(
                (Pose(float(xs[i]), float(ys[i]), float(rng.uniform(-math.pi, math.pi))), tilt)
            )
            continue
        inst = scene.instances[int(rng.integers(len(scene.instances)))]
        cx, cy = inst.center[0], inst.center[1]
        dist = np.hypot(xs - cx, ys - cy)
        near = np.flatnonzero((dist > 0.8) & (dist < 5.0))
        if near.size == 0:
            near = np.array([int(np.argmin(dist))])
        i = int(near[int(rng.integers(near.size))])
        yaw = math.atan2(cy - ys[i], cx - xs[i]) + math.radians(float(rng.uniform(-20.0, 20.0)))
        views.append((Pose(float(xs[i]), float(ys[i]), yaw), tilt))
    return views


def run(houses: int, frames: int, seed: int) -> tuple[DetectionEvaluator, list[float]]:
    """Evaluate the default detector; returns the evaluator and detect() times (s)."""
    rng = np.random.default_rng(seed)
    evaluators: list[DetectionEvaluator] = []
    times: list[float] = []
    pooled = DetectionEvaluator({})
    for h in range(houses):
        scene = generate_house(seed + h)
        sim = Simulator(scene)
        categories = {inst.id: inst.category for inst in scene.instances}
        detector = SimDetector(categories, SimDetectorConfig(), seed=seed + h)
        evaluator = DetectionEvaluator(categories)
        for step, (pose, tilt) in enumerate(sample_views(scene, rng, frames)):
            frame = sim.render_frame(pose, tilt)
            obs = Observation(
                rgb=frame.rgb,
                depth=frame.depth,
                pose=pose,
                tilt=tilt,
                collided=False,
                step=step,
                camera=sim.config.camera,
                instance_ids=frame.instance_ids,
            )
            t0 = time.perf_counter()
            dets: list[Detection] = detector.detect(obs)
            times.append(time.perf_counter() - t0)
            evaluator.add(obs, dets)
        evaluators.append(evaluator)
    for ev in evaluators:
        pooled.merge(ev)
    return pooled, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", type=int, default=12)
    parser.add_argument("--frames", type=int, default=300, help="views per house")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    cv2.setNumThreads(1)  # detect() timings on one core
    t0 = time.perf_counter()
    ev, times = run(args.houses, args.frames, args.seed)
    wall = time.perf_counter() - t0
    print(
        f"{args.houses} houses (seeds {args.seed}..{args.seed + args.houses - 1}), "
        f"{ev.frames} frames at 640x480, default SimDetectorConfig; {wall:.1f} s"
    )
    print("precision/recall per frame; recall by median depth (m); wrong/frame = frames with")
    print("a wrong detection of that label / all frames; conf/hall = confusions/hallucinations")
    print()
    print(ev.format_table(list(GOAL_CATEGORIES) + list(CONTEXT_SHOWN)))
    goal = ev.total(GOAL_CATEGORIES)
    print()
    correct = [s for s, ok in goal.scores if ok]
    wrong = [s for s, ok in goal.scores if not ok]
    if correct and wrong:
        print(
            f"goal-label scores: correct mean {np.mean(correct):.2f} (sd {np.std(correct):.2f}), "
            f"wrong mean {np.mean(wrong):.2f} (sd {np.std(wrong):.2f}); "
            f"precision at score >= 0.6: {goal.precision_at(0.6):.2f}, "
            f">= 0.7: {goal.precision_at(0.7):.2f}"
        )
    t = np.asarray(times) * 1e3
    print(
        f"detect() at 640x480: mean {t.mean():.2f} ms, median {np.median(t):.2f} ms, "
        f"p95 {np.percentile(t, 95):.2f} ms over {t.size} calls (one core, numpy/OpenCV)"
    )


if __name__ == "__main__":
    main()
