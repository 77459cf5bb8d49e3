"""Benchmark: goal instances with and without view points on the SemExp Gibson houses.

Run as ``python benchmarks/bench_view_points.py [FILE.pbz2]`` (default
``../shared/data/gibson_semexp/train_info.pbz2``, relative to the repository). For every goal
category it prints how many instances the houses hold, how many have navigable cells within
1 m (the plain rule, ``line_of_sight=False``) and how many have view points (the visibility
rule the simulator uses), then the (house, category) pairs with no view point at all and the
(house, category) pairs that :func:`~cognav.sim.episodes.sample_episodes` could not use, and
the time of all ``GoalDistance.build`` calls (view points + geodesic field).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from cognav.scenes.categories import GOAL_CATEGORIES
from cognav.scenes.semexp import load_semexp
from cognav.sim.episodes import sample_episodes
from cognav.sim.geodesic import GoalDistance, instance_view_points

DEFAULT = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "data"
    / "gibson_semexp"
    / "train_info.pbz2"
)


def main(argv: list[str]) -> None:
    path = Path(argv[0]) if argv else DEFAULT
    t0 = time.perf_counter()
    scenes = load_semexp(path)
    load_s = time.perf_counter() - t0
    print(f"{path}: {len(scenes)} scenes loaded in {load_s:.1f} s")
    rows: dict[str, list[int]] = {c: [0, 0, 0] for c in GOAL_CATEGORIES}
    missing_pairs: list[str] = []
    build_s = 0.0
    builds = 0
    for scene in scenes:
        for cat in GOAL_CATEGORIES:
            insts = scene.instances_of(cat)
            if not insts:
                continue
            any_seen = False
            for inst in insts:
                rows[cat][0] += 1
                if instance_view_points(scene, inst.id, line_of_sight=False).any():
                    rows[cat][1] += 1
                if instance_view_points(scene, inst.id).any():
                    rows[cat][2] += 1
                    any_seen = True
            if not any_seen:
                missing_pairs.append(f"{scene.name} {cat}")
            t1 = time.perf_counter()
            GoalDistance.build(scene, cat)
            build_s += time.perf_counter() - t1
            builds += 1
    print(f"{'category':<12} {'instances':>9} {'within 1 m':>10} {'seen':>6} {'not seen':>8}")
    total = np.zeros(3, dtype=np.int64)
    for cat, (n, near, seen) in rows.items():
        total += (n, near, seen)
        print(f"{cat:<12} {n:>9} {near:>10} {seen:>6} {n - seen:>8}")
    n, near, seen = (int(v) for v in total)
    print(f"{'all':<12} {n:>9} {near:>10} {seen:>6} {n - seen:>8}")
    print(f"(house, category) pairs with no view point: {len(missing_pairs)}")
    for pair in missing_pairs:
        print(f"  {pair}")
    unusable: list[str] = []
    for i, scene in enumerate(scenes):
        eps = sample_episodes(scene, 4, seed=1000 * i)
        skipped = getattr(eps, "skipped", None)
        if skipped is None:  # older sampler: infer from the categories it drew
            drawn = {e.object_category for e in sample_episodes(scene, 60, seed=1000 * i)}
            held = scene.categories() & set(GOAL_CATEGORIES)
            unusable += [f"{scene.name} {c}" for c in sorted(held - drawn)]
        else:
            unusable += [f"{s.scene} {s.category} ({s.reason})" for s in skipped]
    print(f"(house, category) pairs the episode sampler cannot use: {len(unusable)}")
    for pair in unusable:
        print(f"  {pair}")
    print(f"GoalDistance.build, {builds} (house, category) pairs: {build_s:.1f} s in all")


if __name__ == "__main__":
    main(sys.argv[1:])
