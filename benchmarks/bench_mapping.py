"""Benchmark of the occupancy map, frontiers and the FMM planner (one core).

Run as ``python benchmarks/bench_mapping.py [--seed S] [--steps N] [--png PATH]``.

Drives an agent through a procedural house (:func:`cognav.scenes.procedural.generate_house`)
with the embedded renderer: the agent builds an :class:`OccupancyMap` (M = 960) from its
own 640x480 depth frames and the :class:`FMMPlanner` takes it to a sequence of seeded random
navigable points (an exploration-like trajectory; the camera looks down 30 degrees on every
fifth step). The recorded observations are then replayed into fresh maps to time
``OccupancyMap.update`` at M = 960 and M = 480 and strides 1 and 2, and the planner step is
timed on the final map towards a far point goal and towards the frontier region. Numba and
OpenCV run on one thread. Prints the median (and 90th percentile) milliseconds per call over
all recorded steps after a warm-up, and writes the final map to ``--png``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import cv2
import imageio.v2 as imageio
import numba
import numpy as np

from cognav.core.types import Action, Observation, Pose
from cognav.mapping.frontiers import cluster_frontiers, frontier_cells
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap
from cognav.planning.fmm_planner import FMMPlanner
from cognav.scenes.procedural import generate_house
from cognav.sim.env import Simulator
from cognav.sim.kinematics import step_forward


def _stats(ms: list[float]) -> str:
    q = statistics.quantiles(ms, n=10)[-1] if len(ms) >= 10 else max(ms)
    return f"median {statistics.median(ms):7.2f} ms   p90 {q:7.2f} ms   (n={len(ms)})"


def drive(seed: int, steps: int) -> tuple[list[Observation], list[float], OccupancyMap]:
    """Closed-loop run; returns the observations, per-step planner times (ms) and the map."""
    scene = generate_house(seed)
    sim = Simulator(scene)
    rng = np.random.default_rng(seed)
    rr, cc = np.nonzero(scene.navigable)
    pick = int(rng.integers(len(rr)))
    x, y = scene.frame.to_world(int(rr[pick]), int(cc[pick]))
    pose = Pose(x, y, float(rng.uniform(-math.pi, math.pi)))
    om = OccupancyMap()
    om.reset(pose)
    planner = FMMPlanner()
    cam = sim.config.camera
    obs_list: list[Observation] = []
    plan_ms: list[float] = []
    goal: tuple[float, float] | None = None
    collided = False
    for step in range(steps):
        tilt = -math.radians(30.0) if step % 5 == 4 else 0.0
        fr = sim.render_frame(pose, tilt)
        obs = Observation(
            rgb=fr.rgb, depth=fr.depth, pose=pose, tilt=tilt, collided=collided, step=step,
            camera=cam,
        )  # fmt: skip
        obs_list.append(obs)
        om.update(obs)
        if goal is None:
            k = int(rng.integers(len(rr)))
            goal = scene.frame.to_world(int(rr[k]), int(cc[k]))
            planner.reset()
        t0 = time.perf_counter()
        res = planner.plan(om.obstacle, om.explored, pose, goal, om.frame, collided)
        plan_ms.append((time.perf_counter() - t0) * 1e3)
        collided = False
        if res.reached or res.unreachable:
            goal = None
            continue
        if res.action is Action.MOVE_FORWARD:
            pose, collided = step_forward(scene.navigable, scene.frame, pose, 0.25)
        elif res.action is Action.TURN_LEFT:
            pose = pose.rotated(math.radians(30.0))
        elif res.action is Action.TURN_RIGHT:
            pose = pose.rotated(-math.radians(30.0))
    return obs_list, plan_ms, om


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--png", default="/tmp/bench_mapping.png")
    args = ap.parse_args()
    numba.set_num_threads(1)
    cv2.setNumThreads(1)

    t0 = time.perf_counter()
    obs_list, plan_ms, om = drive(args.seed, args.steps)
    print(f"closed-loop run: {len(obs_list)} steps in {time.perf_counter() - t0:.1f} s")
    warm = 5
    print(f"planner step (point goals, M=960, during the run):    {_stats(plan_ms[warm:])}")

    replayed: dict[int, OccupancyMap] = {}
    for size in (960, 480):
        for stride in (2, 1):
            m = OccupancyMap(OccupancyConfig(size=size, stride=stride))
            m.reset(obs_list[0].pose)
            for o in obs_list[:warm]:
                m.update(o)
            m.reset(obs_list[0].pose)
            ms = []
            for o in obs_list:
                t0 = time.perf_counter()
                m.update(o)
                ms.append((time.perf_counter() - t0) * 1e3)
            print(f"occupancy update M={size:4d} stride={stride}:            {_stats(ms[warm:])}")
            replayed[size] = m

    for size, mp in sorted(replayed.items(), reverse=True):
        box = mp.crop_box(1)
        fmask = frontier_cells(mp.explored, mp.obstacle, box)
        f_ms = []
        for _ in range(30):
            t0 = time.perf_counter()
            cluster_frontiers(frontier_cells(mp.explored, mp.obstacle, box), mp.frame)
            f_ms.append((time.perf_counter() - t0) * 1e3)
        clusters = cluster_frontiers(fmask, mp.frame)
        print(
            f"frontier cells + clusters (M={size:4d}, crop):     {_stats(f_ms)}  "
            f"-> {len(clusters)} clusters"
        )
        pose = mp.pose
        xs, ys = mp.frame.cells_to_world(*np.nonzero(mp.explored & ~mp.obstacle))
        far = int(np.argmax((xs - pose.x) ** 2 + (ys - pose.y) ** 2))
        goals: list[tuple[str, tuple[float, float] | np.ndarray]] = [
            ("far point goal", (float(xs[far]), float(ys[far])))
        ]
        if fmask.any():
            goals.append(("frontier region goal", fmask))
        for name, goal in goals:
            planner = FMMPlanner()
            planner.plan(mp.obstacle, mp.explored, pose, goal, mp.frame)
            ms = []
            for _ in range(30):
                t0 = time.perf_counter()
                planner.plan(mp.obstacle, mp.explored, pose, goal, mp.frame)
                ms.append((time.perf_counter() - t0) * 1e3)
            res = planner.plan(mp.obstacle, mp.explored, pose, goal, mp.frame)
            print(
                f"planner step, {name:20s} (M={size:4d}): {_stats(ms)}  "
                f"-> {res.action.value}, {res.distance_m:.2f} m"
            )

    img = np.flipud(om.visualize(om.crop_box(10)))
    imageio.imwrite(args.png, cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST))
    print(f"map written to {args.png}")


if __name__ == "__main__":
    main()
