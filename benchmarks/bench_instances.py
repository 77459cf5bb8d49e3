"""Benchmark of the per-step 3-D instance update and scene-graph edge update.

Run as ``python benchmarks/bench_instances.py [--houses N] [--bursts N] [--seed S]``.
For each procedural house (:func:`cognav.scenes.procedural.generate_house`) it renders
``--bursts`` bursts of 640x480 frames with :meth:`cognav.sim.env.Simulator.render_frame`:
a burst stands at a random navigable cell 0.8-5 m from a random object, faces it and pans
-60..+60 degrees in 30-degree turns (tilt 0), then looks down 30 degrees — the kind of
overlapping frame sequence an exploring agent produces. Detections are the ground-truth
masks of the instance buffer (every instance with >= 100 pixels, score 0.9), or with
``--detector sim`` those of the default :class:`~cognav.perception.SimDetector` (misses,
confusions, false positives, eroded masks). Each frame goes through
:meth:`InstanceStore.integrate` and :meth:`SceneGraph.update` (with a wall hint from the
scene's structure cells, standing in for the agent's obstacle map) on one core (BLAS/OpenMP
threads pinned to 1). Prints the median, p90 and max milliseconds per step with the mean
number of detections, how many ambiguous relations and merges a refiner (VLM) would be
asked about (a refiner without opinions is plugged in to count them; it changes nothing),
then the quality against ground truth: map instances per seen
object (duplicates: one object split into several instances, mostly parts seen from
opposite sides that no overlap can join), impure instances, and "on top of" edges against
the scene's support relation (``ObjectInstance.on``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

from cognav.core.types import Detection, Observation, Pose  # noqa: E402
from cognav.mapping.instances import InstanceStore, MapInstance  # noqa: E402
from cognav.mapping.scene_graph import Relation, SceneGraph, wall_hint_from_grid  # noqa: E402
from cognav.perception import SimDetector, SimDetectorConfig  # noqa: E402
from cognav.scenes.procedural import generate_house  # noqa: E402
from cognav.scenes.scene import Scene  # noqa: E402
from cognav.sim.env import Simulator  # noqa: E402

PAN_DEG = (-60.0, -30.0, 0.0, 30.0, 60.0)


class CountingRefiner:
    """A refiner with no opinion that counts how often a VLM would be asked."""

    def __init__(self) -> None:
        self.relations = 0
        self.merges = 0

    def refine_relation(
        self, a: MapInstance, b: MapInstance, geometric_guess: Relation
    ) -> Relation | None:
        self.relations += 1
        return None

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None:
        self.merges += 1
        return None


def bursts(scene: Scene, rng: np.random.Generator, n: int) -> list[tuple[Pose, float]]:
    """Views of ``n`` bursts (pose, tilt), in order."""
    rows, cols = np.nonzero(scene.navigable)
    xs, ys = scene.frame.cells_to_world(rows, cols)
    views: list[tuple[Pose, float]] = []
    for _ in range(n):
        inst = scene.instances[int(rng.integers(len(scene.instances)))]
        cx, cy = inst.center[0], inst.center[1]
        dist = np.hypot(xs - cx, ys - cy)
        near = np.flatnonzero((dist > 0.8) & (dist < 5.0))
        if near.size == 0:
            near = np.array([int(np.argmin(dist))])
        i = int(near[int(rng.integers(near.size))])
        yaw = math.atan2(cy - ys[i], cx - xs[i])
        for pan in PAN_DEG:
            views.append((Pose(float(xs[i]), float(ys[i]), yaw + math.radians(pan)), 0.0))
        views.append((Pose(float(xs[i]), float(ys[i]), yaw), -math.radians(30.0)))
    return views


def gt_attribution(scene: Scene, store: InstanceStore) -> dict[int, Counter[int]]:
    """Per map instance: how many of its voxel centres fall on each ground-truth object (the
    object interval of the voxel's column nearest in height, within 5 cm)."""
    out: dict[int, Counter[int]] = {}
    fr = scene.frame
    for inst in store:
        pts = inst.points()
        r, c = fr.world_to_cells(pts[:, 0], pts[:, 1])
        ok = (r >= 0) & (r < fr.shape[0]) & (c >= 0) & (c < fr.shape[1])
        r, c, z = r[ok], c[ok], pts[ok, 2][:, None]
        lo, hi, ids = scene.col_lo[r, c], scene.col_hi[r, c], scene.col_id[r, c]
        dist = np.maximum(np.maximum(lo - z, z - hi), 0.0)
        dist[ids <= 0] = np.inf
        best = np.argmin(dist, axis=1)
        rows = np.arange(best.size)
        hit = dist[rows, best] <= 0.05
        out[inst.id] = Counter(ids[rows[hit], best[hit]].tolist())
    return out


def support_accuracy(scene: Scene, graph: SceneGraph) -> tuple[int, int, int]:
    """(true, false, missed) "on top of" edges against the scene's ``on`` relation, over
    the objects whose map instances can be attributed (majority of voxels)."""
    owner: dict[int, int] = {}
    parts: dict[int, list[int]] = {}
    for iid, cnt in gt_attribution(scene, graph.store).items():
        if cnt:
            gid = cnt.most_common(1)[0][0]
            owner[iid] = gid
            parts.setdefault(gid, []).append(iid)
    tp = fp = 0
    for e in graph.edges():
        if e.relation == "on top of":
            gs, go = owner.get(e.subject), owner.get(e.object)
            if gs is not None and go is not None and scene.instance(gs).on == go:
                tp += 1
            else:
                fp += 1
    fn = 0
    for gid, iids in parts.items():
        sup = scene.instance(gid).on
        if sup is not None and sup in parts:
            pairs = [(a, b) for a in iids for b in parts[sup]]
            if not any(graph.relation(a, b) == "on top of" for a, b in pairs):
                fn += 1
    return tp, fp, fn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", type=int, default=3)
    ap.add_argument("--bursts", type=int, default=25)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--detector", choices=("gt", "sim"), default="gt")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    t_inst: list[float] = []
    t_graph: list[float] = []
    n_dets: list[int] = []
    seen_total = dup_total = impure_total = inst_total = 0
    tp_total = fp_total = fn_total = 0
    relations: Counter[str] = Counter()
    refiner = CountingRefiner()
    for h in range(args.houses):
        scene = generate_house(args.seed + h)
        sim = Simulator(scene)
        cam = sim.config.camera
        categories = {inst.id: inst.category for inst in scene.instances}
        detector = SimDetector(categories, SimDetectorConfig(), seed=args.seed + h)
        structure = np.asarray((scene.col_id == 0).any(axis=2), dtype=np.bool_)
        hint = wall_hint_from_grid(structure, scene.frame)
        graph = SceneGraph(refiner=refiner)
        seen: set[int] = set()
        for step, (pose, tilt) in enumerate(bursts(scene, rng, args.bursts)):
            frame = sim.render_frame(pose, tilt)
            ids, counts = np.unique(frame.instance_ids, return_counts=True)
            visible = [
                int(k)
                for k, n in zip(ids.tolist(), counts.tolist(), strict=True)
                if k > 0 and n >= 100
            ]
            seen.update(visible)
            if args.detector == "sim":
                obs = Observation(
                    rgb=frame.rgb,
                    depth=frame.depth,
                    pose=pose,
                    tilt=tilt,
                    collided=False,
                    step=step,
                    camera=cam,
                    instance_ids=frame.instance_ids,
                )
                dets = detector.detect(obs)
            else:
                dets = [
                    Detection(frame.instance_ids == k, scene.instance(k).category, 0.9)
                    for k in visible
                ]
            t0 = time.perf_counter()
            changed = graph.store.integrate(dets, frame.depth, cam, pose, tilt, step)
            t1 = time.perf_counter()
            graph.update(changed, step, hint)
            t2 = time.perf_counter()
            if step >= 3:  # the first frames include one-off import/JIT costs
                t_inst.append((t1 - t0) * 1e3)
                t_graph.append((t2 - t1) * 1e3)
                n_dets.append(len(dets))
        attribution = gt_attribution(scene, graph.store)
        owners: Counter[int] = Counter()
        for cnt in attribution.values():
            if cnt:
                gid, n = cnt.most_common(1)[0]
                owners[gid] += 1
                if n / sum(cnt.values()) < 0.8:
                    impure_total += 1
        seen_total += len(seen)
        dup_total += sum(n - 1 for n in owners.values())
        inst_total += len(graph.store)
        tp, fp, fn = support_accuracy(scene, graph)
        tp_total, fp_total, fn_total = tp_total + tp, fp_total + fp, fn_total + fn
        relations.update(e.relation for e in graph.edges())
        print(
            f"house {args.seed + h}: {len(scene.instances)} objects, {len(seen)} seen, "
            f"{len(graph.store)} map instances, {len(graph.edges())} edges"
        )

    def stats(name: str, ms: list[float]) -> None:
        a = np.asarray(ms)
        print(
            f"{name:<28} median {np.median(a):6.2f} ms   p90 {np.percentile(a, 90):6.2f} ms"
            f"   max {a.max():6.2f} ms"
        )

    total = [a + b for a, b in zip(t_inst, t_graph, strict=True)]
    print(
        f"\n{len(t_inst)} steps at 640x480, {np.mean(n_dets):.2f} detections/step "
        f"({args.detector} detections, one core)"
    )
    stats("instance update (integrate)", t_inst)
    stats("scene-graph edge update", t_graph)
    stats("instances + edges", total)
    busy = [t for t, n in zip(total, n_dets, strict=True) if 3 <= n <= 6]
    if busy:
        stats("  steps with 3-6 detections", busy)
    print(
        f"fusion: {inst_total} map instances for {seen_total} seen objects, "
        f"{dup_total} duplicates, {impure_total} impure (<80 % of voxels on one object)"
    )
    print(f"edges: {dict(relations)}")
    steps = args.houses * args.bursts * (len(PAN_DEG) + 1)
    print(
        f"refiner (VLM) queries a refiner would get: {refiner.relations} relations, "
        f"{refiner.merges} merges in {steps} steps"
    )
    prec = tp_total / max(1, tp_total + fp_total)
    rec = tp_total / max(1, tp_total + fn_total)
    print(
        f"'on top of' vs ground-truth support: {tp_total} right, {fp_total} wrong, "
        f"{fn_total} missed (precision {prec:.2f}, recall {rec:.2f})"
    )


if __name__ == "__main__":
    main()
