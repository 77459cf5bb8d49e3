"""Benchmark: goal instances with and without view points on the SemExp Gibson houses.

Run as ``python benchmarks/bench_view_points.py [FILE.pbz2] [--ablation]`` (default
``../shared/data/gibson_semexp/train_info.pbz2``, relative to the repository). For every goal
category it prints how many instances the houses hold, how many have navigable cells within
1 m (the plain rule, ``line_of_sight=False``) and how many have view points (the visibility
rule the simulator uses), then every instance without a view point with its cause, the
(house, category) pairs with no view point at all and the (house, category) pairs that
:func:`~cognav.sim.episodes.sample_episodes` could not use, and the time of all
``GoalDistance.build`` calls (view points + geodesic field).

Causes: ``no navigable cell within 1 m`` (of the object's box), else what hides it, found by
taking one kind of occluder out of the scene and testing again: ``walls`` (2.6 m structure),
``furniture`` (lower structure: counters, tables, stands, supports), ``objects`` (other
instances), or ``several`` when no single kind alone hides it.

``--ablation`` also prints the table with each of the world-building rules of
docs/scenes.md ("Goal objects and their view points") switched off in turn, to measure
what each one contributes. ``--leaks`` prints, with the object-floor margin rule on and off,
the goal instances whose view points fall into parts (8-connected) more than
:data:`SPLIT_GEODESIC` metres apart by geodesic distance from the largest part: where a rule
might let an object be seen from a second room, to be drawn and looked at. ``--areas``
prints, per goal category, the median area (m²) of each instance's navigable cells within
1 m and of its view points: how much floor an agent has to find a target from.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from cognav.scenes import semexp
from cognav.scenes.categories import GOAL_CATEGORIES
from cognav.scenes.scene import STRUCTURE_ID, Scene
from cognav.scenes.semexp import STRUCTURE_HEIGHT, load_semexp
from cognav.sim import geodesic
from cognav.sim.episodes import sample_episodes
from cognav.sim.geodesic import GoalDistance, geodesic_field, instance_view_points

DEFAULT = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "data"
    / "gibson_semexp"
    / "train_info.pbz2"
)


def _without(scene: Scene, kind: str) -> Scene:
    """The scene with one kind of occluder taken out (see the module docstring)."""
    lo, hi, ids = scene.col_lo.copy(), scene.col_hi.copy(), scene.col_id.copy()
    struct = ids == STRUCTURE_ID
    wall = struct & np.isclose(hi, STRUCTURE_HEIGHT)
    drop = {"walls": wall, "furniture": struct & ~wall, "objects": ids > 0}[kind]
    ids[drop] = -1
    lo[drop] = 0.0
    hi[drop] = 0.0
    return dataclasses.replace(scene, col_lo=lo, col_hi=hi, col_id=ids)


def cause(scene: Scene, instance_id: int, variants: dict[str, Scene]) -> str:
    """Why an instance has no view point (see the module docstring)."""
    if not instance_view_points(scene, instance_id, line_of_sight=False).any():
        return "no navigable cell within 1 m"
    for kind, variant in variants.items():
        if instance_view_points(variant, instance_id).any():
            return kind
    return "several"


def count(scenes: list[Scene]) -> tuple[dict[str, list[int]], list[tuple[Scene, int]]]:
    """Per goal category ``[instances, within 1 m, seen]`` and the instances not seen."""
    rows: dict[str, list[int]] = {c: [0, 0, 0] for c in GOAL_CATEGORIES}
    unseen: list[tuple[Scene, int]] = []
    for scene in scenes:
        for cat in GOAL_CATEGORIES:
            for inst in scene.instances_of(cat):
                rows[cat][0] += 1
                if instance_view_points(scene, inst.id, line_of_sight=False).any():
                    rows[cat][1] += 1
                if instance_view_points(scene, inst.id).any():
                    rows[cat][2] += 1
                else:
                    unseen.append((scene, inst.id))
    return rows, unseen


def print_areas(scenes: list[Scene]) -> None:
    """Per goal category: the median area (m²) of an instance's navigable cells within 1 m
    (``line_of_sight=False``) and of its view points, and the share of the one seen."""
    print(
        f"{'category':<12} {'instances':>9} {'within 1 m (m2)':>15} {'seen (m2)':>9} {'share':>6}"
    )
    for cat in GOAL_CATEGORIES:
        near: list[float] = []
        seen: list[float] = []
        for scene in scenes:
            cell = scene.frame.resolution**2
            for inst in scene.instances_of(cat):
                near.append(
                    float(instance_view_points(scene, inst.id, line_of_sight=False).sum()) * cell
                )
                seen.append(float(instance_view_points(scene, inst.id).sum()) * cell)
        if not near:
            continue
        share = sum(seen) / sum(near) if sum(near) > 0 else 0.0
        print(
            f"{cat:<12} {len(near):>9} {float(np.median(near)):>15.2f} "
            f"{float(np.median(seen)):>9.2f} {share:>6.2f}"
        )


def print_table(rows: dict[str, list[int]]) -> None:
    print(f"{'category':<12} {'instances':>9} {'within 1 m':>10} {'seen':>6} {'not seen':>8}")
    total = np.zeros(3, dtype=np.int64)
    for cat, (n, near, seen) in rows.items():
        total += (n, near, seen)
        print(f"{cat:<12} {n:>9} {near:>10} {seen:>6} {n - seen:>8}")
    n, near, seen = (int(v) for v in total)
    print(f"{'all':<12} {n:>9} {near:>10} {seen:>6} {n - seen:>8}")


@contextlib.contextmanager
def _patched(module: Any, **values: Any) -> Iterator[None]:
    old = {k: getattr(module, k) for k in values}
    try:
        for k, v in values.items():
            setattr(module, k, v)
        yield
    finally:
        for k, v in old.items():
            setattr(module, k, v)


def _no_box(scene: Scene, instance_id: int, r0: int, r1: int, c0: int, c1: int) -> Any:
    return np.full((r1 - r0, c1 - c0), np.inf)


#: Each rule switched off: (label, module, values to set).
ABLATIONS: tuple[tuple[str, Any, dict[str, Any]], ...] = (
    ("no stacking (plants/TVs on larger objects)", semexp, {"MIN_STACK_SUPPORT": math.inf}),
    ("no margin between object and floor edge", semexp, {"MAX_MARGIN_GAP": -1.0}),
    ("1 m to footprint cells, not the box", geodesic, {"_box_distance": _no_box}),
    (
        "old sampling (48 edge + 16 inner cells, rim at 95 %)",
        geodesic,
        {"MAX_EDGE_CELLS": 48, "MAX_TOP_CELLS": 16, "SURFACE_HEIGHT_FRACTIONS": (0.05, 0.5, 0.95)},
    ),
)


#: Geodesic distance (m) beyond which a part of an instance's view points is reported by
#: ``--leaks``.
SPLIT_GEODESIC = 2.5


def split_view_points(scenes: list[Scene]) -> list[str]:
    """Goal instances whose view points fall into parts far apart (see ``--leaks``)."""
    out: list[str] = []
    for scene in scenes:
        for inst in scene.instances:
            if inst.category not in GOAL_CATEGORIES:
                continue
            vps = instance_view_points(scene, inst.id)
            labels, n = ndimage.label(vps, structure=np.ones((3, 3), dtype=bool))
            if n < 2:
                continue
            sizes = np.bincount(labels.ravel())[1:]
            main_part = 1 + int(sizes.argmax())
            fld = geodesic_field(scene.navigable, labels == main_part, scene.frame.resolution)
            for k in range(1, n + 1):
                if k != main_part and float(fld[labels == k].min()) > SPLIT_GEODESIC:
                    far = float(fld[labels == k].min())
                    out.append(
                        f"{scene.name} {inst.category} {inst.id}: {int(sizes[k - 1])} cells "
                        f"{far:.1f} m away"
                    )
    return out


def main(argv: list[str]) -> None:
    args = [a for a in argv if not a.startswith("--")]
    path = Path(args[0]) if args else DEFAULT
    t0 = time.perf_counter()
    scenes = load_semexp(path)
    load_s = time.perf_counter() - t0
    print(f"{path}: {len(scenes)} scenes loaded in {load_s:.1f} s")
    rows, unseen = count(scenes)
    print_table(rows)
    print(f"goal instances without a view point: {len(unseen)}")
    variants: dict[str, dict[str, Scene]] = {}
    for scene, iid in unseen:
        if scene.name not in variants:
            variants[scene.name] = {
                k: _without(scene, k) for k in ("walls", "furniture", "objects")
            }
        inst = scene.instance(iid)
        why = cause(scene, iid, variants[scene.name])
        print(f"  {scene.name} {inst.category} {inst.source_name} ({inst.id}): {why}")
    missing_pairs: list[str] = []
    build_s = 0.0
    builds = 0
    for scene in scenes:
        for cat in GOAL_CATEGORIES:
            if not scene.instances_of(cat):
                continue
            t1 = time.perf_counter()
            goal = GoalDistance.build(scene, cat)
            build_s += time.perf_counter() - t1
            builds += 1
            if not goal.view_points.any():
                missing_pairs.append(f"{scene.name} {cat}")
    print(f"(house, category) pairs with no view point: {len(missing_pairs)}")
    for pair in missing_pairs:
        print(f"  {pair}")
    unusable: list[str] = []
    for i, scene in enumerate(scenes):
        eps = sample_episodes(scene, 4, seed=1000 * i)
        unusable += [f"{s.scene} {s.category} ({s.reason})" for s in eps.skipped]
    print(f"(house, category) pairs the episode sampler cannot use: {len(unusable)}")
    for pair in unusable:
        print(f"  {pair}")
    print(f"GoalDistance.build, {builds} (house, category) pairs: {build_s:.1f} s in all")
    if "--areas" in argv:
        print("\nnavigable area within 1 m of a goal instance and its view points (medians):")
        print_areas(scenes)
    if "--leaks" in argv:
        for label, values in (("on", {}), ("off", {"MAX_MARGIN_GAP": -1.0})):
            with _patched(semexp, **values):
                parts = split_view_points(load_semexp(path))
            print(f"\nsplit view points, object-floor margin {label}: {len(parts)}")
            for line in parts:
                print(f"  {line}")
    if "--ablation" in argv:
        for label, module, values in ABLATIONS:
            with _patched(module, **values):
                rows, _ = count(load_semexp(path))
            print(f"\nwith {label}:")
            print_table(rows)


if __name__ == "__main__":
    main(sys.argv[1:])
