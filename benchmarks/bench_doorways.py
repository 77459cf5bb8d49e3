"""Benchmark: can a planner that keeps its body clear of the true obstacles reach each goal?

Run as ``python benchmarks/bench_doorways.py [FILE.pbz2] [--per-scene N] [--seed S]``
(default ``../shared/data/gibson_semexp/train_info.pbz2``, 4 episodes per scene, seed 0: the
headline's episodes). For the SemExp world with structure faces at the navmesh's agent
radius from the floor (``face_gap`` 0.18 m, the default) and as before session 26 (faces at
the 0.10 m band, ``face_gap`` 0), and for the same episodes (sampled in the default world),
it grows the scene's true obstacles in the agent map's height band (0.10-1.0 m, the
occupancy map's default) by a radius and counts the episodes whose start still connects to
the goal's view points (grown by the 0.1 m success distance): what a planner with a perfect
map could reach. Radii: 0.10 m (half the agent radius, the planner's squeeze), 0.18 m (the
agent radius) and 0.23 m (radius and the planner's 0.05 m safety margin). Prints one row
per world and category, and the time.

``--bands`` instead prints what the maps say about the navmesh's margin: a histogram of the
widths of non-floor runs between two floor cells along every row and column (no object cell
in the run, at most 1 m), with the wall thickness each width implies if the navmesh stopped
0.10 m or 0.18 m short of the wall on either side. Interior walls are 0.10-0.15 m thick
(drywall; brick 0.23-0.30 m), so the histogram's peak says which margin the floor has.

``--plot HOUSE X Y --out PNG`` instead draws a 4 m square of HOUSE around world ``(X, Y)``
in both worlds side by side (navigable floor light blue, structure and objects in the
obstacle band dark, other free space white), for the docs' pictures.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_view_points import DEFAULT  # the default file, shared with that benchmark
from scipy import ndimage

from cognav.eval.pairs import load_episodes
from cognav.scenes.scene import Scene
from cognav.scenes.semexp import load_semexp
from cognav.sim.episodes import Episode, scene_name_from_id
from cognav.sim.geodesic import goal_view_points

RADII = (0.10, 0.18, 0.23)
BAND = (0.10, 1.00)


def _disk(radius_cells: float) -> np.ndarray:
    n = int(np.ceil(radius_cells))
    y, x = np.mgrid[-n : n + 1, -n : n + 1]
    return np.asarray((x * x + y * y) <= radius_cells * radius_cells + 1e-9)


def _band(scene: Scene) -> np.ndarray:
    """(H, W) bool: structure or objects in the agent map's obstacle band (:data:`BAND`)."""
    return np.asarray(
        ((scene.col_lo < BAND[1]) & (scene.col_hi > BAND[0]) & (scene.col_id >= 0)).any(axis=2)
    )


def reachable(scene: Scene, ep: Episode, radius: float) -> bool:
    """Whether the start connects to the goal's view points (grown by 2 cells, the success
    distance) through cells clear of the true obstacles grown by ``radius`` metres."""
    res = scene.frame.resolution
    free = ~ndimage.binary_dilation(_band(scene), structure=_disk(radius / res))
    r, c = scene.frame.to_cell(ep.start.x, ep.start.y)
    free[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
    labels, _ = ndimage.label(free)
    if labels[r, c] == 0:
        return False
    goal = ndimage.binary_dilation(goal_view_points(scene, ep.object_category), iterations=2)
    return bool((labels[goal & free] == labels[r, c]).any())


def plot(file: str, house: str, x: float, y: float, out: str) -> None:
    """Both worlds' obstacle band around ``(x, y)`` in HOUSE, side by side, into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    for ax, (title, face_gap) in zip(
        axes, (("faces at 0.10 m (before)", 0.0), ("faces at 0.18 m (now)", 0.18)), strict=True
    ):
        scene = next(s for s in load_semexp(file, face_gap=face_gap) if s.name == house)
        band = _band(scene)
        img = np.full((*band.shape, 3), 255, dtype=np.uint8)
        img[scene.navigable] = (205, 225, 245)
        img[band] = (70, 70, 70)
        ax.imshow(img, origin="lower", extent=scene.frame.extent, interpolation="nearest")
        ax.set_xlim(x - 2.0, x + 2.0)
        ax.set_ylim(y - 2.0, y + 2.0)
        ax.set_title(f"{house}: {title}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def bands(file: str) -> None:
    """Print the histogram of non-floor run widths between floor cells (see the docstring)."""
    hist = np.zeros(21, dtype=np.int64)
    for scene in load_semexp(file):
        res = scene.frame.resolution
        nav = scene.navigable
        obj = (scene.col_id > 0).any(axis=2)
        for grid, objects in ((nav, obj), (nav.T, obj.T)):
            for r in range(grid.shape[0]):
                idx = np.flatnonzero(grid[r])
                for k, gap in zip(idx[:-1], np.diff(idx) - 1, strict=True):
                    if 1 <= gap <= 20 and not objects[r, k + 1 : k + 1 + gap].any():
                        hist[gap] += 1
    print(f"{'run (m)':>8} {'count':>7} {'wall if 0.10 m':>15} {'wall if 0.18 m':>15}")
    for g in range(1, 21):
        if hist[g]:
            w = g * res
            print(f"{w:>8.2f} {hist[g]:>7} {w - 0.20:>15.2f} {w - 0.36:>15.2f}")
    peak = int(np.argmax(hist))
    print(f"peak: {peak * res:.2f} m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", nargs="?", default=str(DEFAULT))
    ap.add_argument("--per-scene", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", nargs=3, metavar=("HOUSE", "X", "Y"), default=None)
    ap.add_argument("--out", default="doorways.png")
    ap.add_argument("--bands", action="store_true")
    args = ap.parse_args()
    if args.bands:
        bands(args.file)
        return
    if args.plot is not None:
        plot(args.file, args.plot[0], float(args.plot[1]), float(args.plot[2]), args.out)
        return
    t0 = time.perf_counter()
    worlds = {
        "faces at 0.18 m (now)": load_semexp(args.file),
        "faces at 0.10 m (before)": load_semexp(args.file, face_gap=0.0),
    }
    now = worlds["faces at 0.18 m (now)"]
    episodes = load_episodes(f"sample:{args.per_scene}", now, args.seed)
    print(f"{len(episodes)} episodes ({args.per_scene} per scene, seed {args.seed})")
    radii = " ".join(f"{f'r={r:.2f} m':>10}" for r in RADII)
    print(f"{'world':<26} {'category':<11} {'episodes':>8} {radii}")
    for name, scenes in worlds.items():
        by_name = {s.name: s for s in scenes}
        counts: dict[str, list[int]] = {}
        for ep in episodes:
            scene = by_name[scene_name_from_id(ep.scene_id)]
            row = counts.setdefault(ep.object_category, [0] * (len(RADII) + 1))
            row[0] += 1
            for i, r in enumerate(RADII):
                row[i + 1] += reachable(scene, ep, r)
        total = [sum(v[i] for v in counts.values()) for i in range(len(RADII) + 1)]
        for cat, row in [*sorted(counts.items()), ("all", total)]:
            cells = " ".join(f"{v:>10}" for v in row[1:])
            print(f"{name:<26} {cat:<11} {row[0]:>8} {cells}")
    print(f"time: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
