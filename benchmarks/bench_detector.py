"""Calibration of the simulated detector (:class:`cognav.perception.SimDetector`).

Run as ``python benchmarks/bench_detector.py [--houses N] [--frames N] [--seed S]
[--nav-scenes SPEC --nav-out DIR [--nav-episodes sample:1] [--thresholds 0,0.5,0.7,0.9]]``.

Part 1, frames. Generates ``--houses`` procedural houses, renders ``--frames`` 640x480 views
in each (half from random navigable cells with random headings, half aimed at a random object
from 0.8-5 m with +-20 degrees of jitter; tilt 0 or -30 degrees), runs the default detector
on every view
and prints per-category precision (all detections and score >= 0.5), recall (an instance
is visible with >= 100 px), recall per depth bin, and wrong detections per frame; then the
time per ``detect()`` call at 640x480 on one core.

Part 2, navigation (with ``--nav-scenes``): the two published figures the defaults are
calibrated against, measured with the ``fbe`` frontier agent (never with CogNav) through
``cognav run`` (one process, ``--workers 1``; results under ``--nav-out``, resumable):
(a) fbe's success rate with the ``gt`` detector against the noisy one at fbe's best
``score_threshold`` (relative loss; PONI on Gibson: -14.9 % with a real segmenter; target
10-25 %), and (b) the share of episodes in which fbe, at that threshold, stops at a wrong
object (``failure == "wrong_object"``; ~24 % with YOLO-World, ~30 % in ApexNav
reproductions; target 15-30 %). ``--frames 0`` skips part 1.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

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


#: Published targets: relative SR loss perfect -> noisy semantics, wrong-object stop share.
TARGET_SR_LOSS = (0.10, 0.25)
TARGET_WRONG_STOPS = (0.15, 0.30)


def _cognav() -> list[str]:
    exe = Path(sys.executable).parent / "cognav"
    found = str(exe) if exe.exists() else shutil.which("cognav")
    if found is None:
        raise SystemExit("bench_detector: the cognav command is not installed")
    return [found]


def run_fbe(
    name: str,
    flags: list[str],
    scenes: str,
    episodes: str,
    out: Path,
    seed: int,
    workers: int = 1,
) -> list[dict[str, object]]:
    """One ``cognav run --agent fbe`` (resumable) into ``out/name``; its results lines."""
    folder = out / name
    cmd = [*_cognav(), "run", "--agent", "fbe", *flags, "--scenes", scenes]
    cmd += ["--episodes", episodes, "--seed", str(seed), "--workers", str(workers)]
    cmd += ["--out", str(folder)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    lines = (folder / "results.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def _rates(rows: list[dict[str, object]]) -> tuple[float, float]:
    n = max(1, len(rows))
    sr = sum(bool(r["success"]) for r in rows) / n
    wrong = sum(r.get("failure") == "wrong_object" for r in rows) / n
    return sr, wrong


def navigation(
    scenes: str,
    episodes: str,
    thresholds: list[float],
    out: Path,
    seed: int,
    workers: int = 1,
    overrides: tuple[str, ...] = (),
) -> None:
    """Print part 2 (module docstring): fbe with gt and with the noisy detector
    (``overrides``: ``detector.FIELD=VALUE`` settings of the noisy one, for trying
    candidate calibrations without editing the defaults)."""
    extra = [a for o in overrides for a in ("--set", o)]
    t0 = time.perf_counter()
    gt = run_fbe("fbe-gt", ["--detector", "gt"], scenes, episodes, out, seed, workers)
    sr_gt, wrong_gt = _rates(gt)
    print(f"fbe, {len(gt)} episodes ({scenes}, {episodes}, seed {seed}):")
    print(f"  gt detector               SR {sr_gt:.3f}  wrong-object stops {wrong_gt:.3f}")
    best: tuple[float, float, float] | None = None
    for t in thresholds:
        rows = run_fbe(
            f"fbe-sim-t{t:g}",
            ["--set", f"score_threshold={t:g}", *extra],
            scenes,
            episodes,
            out,
            seed,
            workers,
        )
        sr, wrong = _rates(rows)
        print(f"  sim, score_threshold {t:<4g} SR {sr:.3f}  wrong-object stops {wrong:.3f}")
        if best is None or sr > best[1]:
            best = (t, sr, wrong)
    assert best is not None
    t, sr, wrong = best
    loss = 1.0 - sr / sr_gt if sr_gt > 0 else math.nan
    lo, hi = TARGET_SR_LOSS
    print(
        f"(a) SR gt -> sim at the best threshold {t:g}: {sr_gt:.3f} -> {sr:.3f}, "
        f"relative loss {loss:.1%} (target {lo:.0%}-{hi:.0%}; PONI/Gibson -14.9 %)"
    )
    lo, hi = TARGET_WRONG_STOPS
    print(
        f"(b) wrong-object stops at threshold {t:g}: {wrong:.1%} of episodes "
        f"(target {lo:.0%}-{hi:.0%}; YOLO-World ~24 %, ApexNav ~30 %)"
    )
    print(f"navigation part: {time.perf_counter() - t0:.0f} s")


def frames(houses: int, n_frames: int, seed: int) -> None:
    """Print part 1 (module docstring)."""
    cv2.setNumThreads(1)  # detect() timings on one core
    t0 = time.perf_counter()
    ev, times = run(houses, n_frames, seed)
    wall = time.perf_counter() - t0
    print(
        f"{houses} houses (seeds {seed}..{seed + houses - 1}), "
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", type=int, default=12)
    parser.add_argument("--frames", type=int, default=300, help="views per house")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--nav-scenes", default=None, help="scene SPEC for part 2 (fbe runs)")
    parser.add_argument("--nav-episodes", default="sample:1", help="episode SPEC for part 2")
    parser.add_argument("--nav-out", default="bench-detector-nav", help="results of part 2")
    parser.add_argument(
        "--thresholds", default="0,0.5,0.7,0.9", help="fbe score_threshold values to sweep"
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="workers per fbe run (cognav run --workers)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="detector.FIELD=VALUE",
        help="a setting of the noisy detector in part 2 (repeatable; default: the defaults)",
    )
    args = parser.parse_args()
    if args.frames > 0:
        frames(args.houses, args.frames, args.seed)
    if args.nav_scenes:
        thresholds = [float(t) for t in args.thresholds.split(",") if t.strip()]
        navigation(
            args.nav_scenes,
            args.nav_episodes,
            thresholds,
            Path(args.nav_out),
            args.seed,
            args.workers,
            tuple(args.overrides),
        )


if __name__ == "__main__":
    main()
