"""Benchmark of the landmark-graph rebuild (:mod:`cognav.mapping.landmarks`).

Run as ``python benchmarks/bench_landmarks.py [--seeds 6,3,12] [--repeats N] [--png PATH]``.

Builds a partially explored agent map from a procedural house
(:func:`cognav.scenes.procedural.generate_house`): the house is placed in an M x M map at
5 cm, the "explored" area is what a 5 m range sensor sees (line of sight against the house's
blocking cells, 720 rays) from a few viewpoints of a short walk, about 10 m x 10 m; the
traversable area is the house's navigable mask inside it, frontiers are explored traversable
cells next to unexplored ones (8-connected clusters of >= 10 cells), instances are the
footprints of the objects inside the explored area, the trajectory is the walk. Prints the
median and 90th-percentile rebuild time over ``--repeats`` rebuilds at M = 960 and M = 480
on one core (numba on one thread), and writes a figure of the M = 960 graph (traversable
area, skeleton, junctions, leaves, lines from landmarks to their targets, the agent) to
``--png`` (default ``/tmp/landmarks_check.png``).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from dataclasses import dataclass

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.mapping.landmarks import LandmarkGraph, build_landmark_graph
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import blocking_mask


@dataclass
class MapInputs:
    """The arrays :func:`build_landmark_graph` takes, for one synthetic map."""

    frame: GridFrame
    traversable: npt.NDArray[np.bool_]
    explored: npt.NDArray[np.bool_]
    agent_xy: tuple[float, float]
    instances: dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]]
    frontiers: list[tuple[int, npt.NDArray[np.int64], npt.NDArray[np.int64]]]
    trajectory: npt.NDArray[np.float64]


def _visible(
    blocked: npt.NDArray[np.bool_], r0: int, c0: int, max_cells: int, n_rays: int = 720
) -> npt.NDArray[np.bool_]:
    """Cells seen from ``(r0, c0)`` along ``n_rays`` rays up to ``max_cells`` (walls stop)."""
    h, w = blocked.shape
    ang = np.linspace(0.0, 2.0 * math.pi, n_rays, endpoint=False)
    t = np.arange(0.0, max_cells, 0.5)
    rr = np.floor(r0 + 0.5 + np.outer(np.sin(ang), t)).astype(np.int64)
    cc = np.floor(c0 + 0.5 + np.outer(np.cos(ang), t)).astype(np.int64)
    inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    rr, cc = np.clip(rr, 0, h - 1), np.clip(cc, 0, w - 1)
    stop = blocked[rr, cc] | ~inside
    first = np.where(stop.any(axis=1), stop.argmax(axis=1), len(t))
    keep = np.arange(len(t))[None, :] <= first[:, None]
    keep &= inside
    out = np.zeros((h, w), np.bool_)
    out[rr[keep], cc[keep]] = True
    return out


def partial_house_map(
    seed: int, size: int, hop_m: float = 3.0, n_views: int = 6, n_rooms: int = 9
) -> MapInputs:
    """A partially explored map of procedural house ``seed`` in a ``size`` x ``size`` grid."""
    scene = generate_house(seed, n_rooms=n_rooms)
    res = scene.frame.resolution
    sh, sw = scene.frame.shape
    if sh > size or sw > size:
        raise ValueError(f"house {sh}x{sw} cells does not fit a {size}x{size} map")
    nav = scene.navigable
    blocked = blocking_mask(scene.col_lo, scene.col_hi, scene.col_id) | ~ndimage.binary_dilation(
        nav, iterations=6
    )
    # A short walk along the navigable area from its most central cell.
    dist = ndimage.distance_transform_edt(nav)
    rr, cc = np.nonzero(nav)
    centre = np.array([sh / 2.0, sw / 2.0])
    score = dist[rr, cc] - 0.05 * np.hypot(rr - centre[0], cc - centre[1])
    j = int(np.argmax(score))
    start = (int(rr[j]), int(cc[j]))
    explored = _visible(blocked, *start, int(5.0 / res))
    walk = [start]
    for _ in range(n_views - 1):
        # Greedy exploration: go where the most unexplored navigable area lies within 2.5 m,
        # at most ``hop_m`` away along a straight line from a seen cell.
        gain = ndimage.uniform_filter((nav & ~explored).astype(np.float64), size=101)
        cand = np.argwhere(explored & nav & (dist > 4))
        dd = np.hypot(cand[:, 0] - walk[-1][0], cand[:, 1] - walk[-1][1]) * res
        cand = cand[dd <= hop_m]
        if len(cand) == 0:
            break
        nxt = cand[int(np.argmax(gain[cand[:, 0], cand[:, 1]]))]
        walk.append((int(nxt[0]), int(nxt[1])))
        explored |= _visible(blocked, walk[-1][0], walk[-1][1], int(5.0 / res))
    # Limit to about 10 m x 10 m around the walk.
    wr = np.array([p[0] for p in walk])
    wc = np.array([p[1] for p in walk])
    half = int(5.0 / res)
    box = np.zeros_like(explored)
    box[
        max(int(wr.mean()) - half, 0) : int(wr.mean()) + half,
        max(int(wc.mean()) - half, 0) : int(wc.mean()) + half,
    ] = True
    explored &= box
    trav_small = nav & explored
    # Place into the big map, house offset so that it sits near the centre.
    off_r, off_c = (size - sh) // 2, (size - sw) // 2
    frame = GridFrame(
        x0=scene.frame.x0 - off_c * res,
        y0=scene.frame.y0 - off_r * res,
        resolution=res,
        shape=(size, size),
    )
    trav = np.zeros((size, size), np.bool_)
    trav[off_r : off_r + sh, off_c : off_c + sw] = trav_small
    expl = np.zeros((size, size), np.bool_)
    expl[off_r : off_r + sh, off_c : off_c + sw] = explored
    # Frontiers: traversable explored cells next to unexplored cells.
    unknown = ~expl
    front = trav & ndimage.binary_dilation(unknown, structure=np.ones((3, 3), bool))
    lab, n = ndimage.label(front, structure=np.ones((3, 3), bool))
    frontiers = []
    fid = 1
    for k in range(1, n + 1):
        fr, fc = np.nonzero(lab == k)
        if len(fr) >= 10:
            frontiers.append((fid, fr.astype(np.int64), fc.astype(np.int64)))
            fid += 1
    # Instances: footprints touching the explored area.
    seen = ndimage.binary_dilation(explored, iterations=4)
    instances = {}
    for iid, (ir, ic) in scene.footprints().items():
        if seen[ir, ic].any():
            instances[iid] = ((ir + off_r).astype(np.int64), (ic + off_c).astype(np.int64))
    traj = np.array([frame.to_world(r + off_r, c + off_c) for r, c in walk], np.float64).reshape(
        -1, 2
    )
    return MapInputs(
        frame=frame,
        traversable=trav,
        explored=expl,
        agent_xy=(float(traj[-1, 0]), float(traj[-1, 1])),
        instances=instances,
        frontiers=frontiers,
        trajectory=traj,
    )


def build(inp: MapInputs) -> LandmarkGraph:
    return build_landmark_graph(
        inp.traversable,
        inp.frame,
        inp.agent_xy,
        inp.instances,
        inp.frontiers,
        inp.trajectory,
    )


def time_rebuilds(inp: MapInputs, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and CPU (this thread) times in ms of ``repeats`` rebuilds after one warm-up. The
    CPU time is the figure to trust on a shared, loaded machine."""
    build(inp)
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        build(inp)
        wall.append((time.perf_counter() - t) * 1000.0)
        cpu.append((time.thread_time() - c) * 1000.0)
    return wall, cpu


def plot(inp: MapInputs, lg: LandmarkGraph, path: str) -> None:
    """Figure: traversable, skeleton, edges, junctions, leaves, landmark -> target lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fr = inp.frame
    rows = np.flatnonzero(inp.explored.any(axis=1))
    cols = np.flatnonzero(inp.explored.any(axis=0))
    h, w = inp.explored.shape
    r0, r1 = max(int(rows[0]) - 10, 0), min(int(rows[-1]) + 10, h)
    c0, c1 = max(int(cols[0]) - 10, 0), min(int(cols[-1]) + 10, w)
    img = np.full((r1 - r0, c1 - c0, 3), 0.25)
    img[inp.explored[r0:r1, c0:c1]] = (0.55, 0.55, 0.6)
    img[inp.traversable[r0:r1, c0:c1]] = (0.92, 0.92, 0.92)
    for _, fr_r, fr_c in inp.frontiers:
        img[fr_r - r0, fr_c - c0] = (0.3, 0.75, 1.0)
    centres = {}
    for iid, (ir, ic) in inp.instances.items():
        img[ir - r0, ic - c0] = (0.95, 0.75, 0.3)
        centres[iid] = fr.to_world(float(ir.mean()), float(ic.mean()))
    sk = lg.skeleton_cells
    img[sk[:, 0] - r0, sk[:, 1] - c0] = (0.7, 0.5, 0.8)
    x0, y0 = fr.to_world(r0 - 0.5, c0 - 0.5)
    ext = (x0, x0 + (c1 - c0) * fr.resolution, y0, y0 + (r1 - r0) * fr.resolution)
    fig, ax = plt.subplots(figsize=(10, 10))
    ax.imshow(img, origin="lower", extent=ext, interpolation="nearest")
    for pl in lg.edge_polylines():
        ax.plot(pl[:, 0], pl[:, 1], "-", color="tab:purple", lw=1.2)
    colours = {
        "junction": "tab:blue",
        "leaf": "tab:green",
        "instance_view": "tab:red",
        "frontier": "tab:cyan",
    }
    for lm in lg.landmarks():
        if lm.target is not None and lm.target in centres:
            cx, cy = centres[lm.target]
            ax.plot([lm.xy[0], cx], [lm.xy[1], cy], "--", color="tab:orange", lw=0.8)
        ax.plot(
            *lm.xy,
            "o",
            ms=7 if lm.kind != "junction" else 5,
            color=colours[lm.kind],
            mec="k" if lm.is_frontier else "none",
        )
        ax.annotate(str(lm.id), lm.xy, fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.plot(*lg.agent.xy, "*", ms=16, color="yellow", mec="k")
    tr = inp.trajectory
    ax.plot(tr[:, 0], tr[:, 1], ":", color="k", lw=1)
    ax.set_title(
        "landmark graph: blue junction, green leaf, red instance view, cyan frontier "
        "(black ring: δ); orange dashed: D_t; star: agent",
        fontsize=9,
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="6,3,12", help="comma-separated house seeds")
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--png", default="/tmp/landmarks_check.png")
    args = ap.parse_args()
    numba.set_num_threads(1)
    seeds = [int(s) for s in args.seeds.split(",")]
    for seed in seeds:
        for size in (960, 480):
            inp = partial_house_map(seed, size)
            wall, cpu = time_rebuilds(inp, args.repeats)
            lg = build(inp)
            kinds: dict[str, int] = {}
            for lm in lg.landmarks():
                kinds[lm.kind] = kinds.get(lm.kind, 0) + 1
            rows = np.flatnonzero(inp.explored.any(axis=1))
            cols = np.flatnonzero(inp.explored.any(axis=0))
            ext = (
                (cols[-1] - cols[0]) * inp.frame.resolution,
                (rows[-1] - rows[0]) * inp.frame.resolution,
            )
            p90 = sorted(wall)[int(0.9 * (len(wall) - 1))]
            print(
                f"house {seed} M={size}: rebuild median {statistics.median(wall):.1f} ms wall "
                f"(p90 {p90:.1f}), {statistics.median(cpu):.1f} ms CPU, {len(wall)} rebuilds; "
                f"explored {ext[0]:.1f} x {ext[1]:.1f} m, traversable "
                f"{inp.traversable.sum() * inp.frame.resolution**2:.1f} m2, "
                f"{len(inp.instances)} instances, {len(inp.frontiers)} frontier clusters -> "
                f"{len(lg.landmarks())} landmarks {kinds}, {len(lg.edges())} edges"
            )
            if size == 960 and seed == seeds[0]:
                plot(inp, lg, args.png)
                print(f"figure: {args.png}")


if __name__ == "__main__":
    main()
