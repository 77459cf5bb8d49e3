"""Height-coded top-down maps of SemExp houses, before and after the wall/furniture split.

Run as ``python benchmarks/plot_semexp_heights.py FILE.pbz2 HOUSE [HOUSE ...] --out DIR``.
For each house it writes ``DIR/semexp_heights_<house>.png`` with two panels:

* left, the old rule: every unlabelled obstacle beyond the 0.10 m wall gap is a 2.6 m wall;
* right, the scene as :func:`cognav.scenes.semexp.semexp_scene_from_map` builds it now.

With ``--rules`` it writes ``DIR/semexp_rules_<house>.png`` instead: left, the scene and view
points with the goal-object rules of docs/scenes.md ("Goal objects and their view points")
switched off (the ablations of ``bench_view_points.py``, all at once); right, as built now.
``--around ID,ID`` crops both panels to those instances (ids of the scene as built now)
with 1.5 m around them.

Colours: white = navigable, light grey = empty non-navigable (gap, clearance ring), dark
grey = wall (2.6 m), orange = furniture along a wall (0.9 m), yellow = free-standing
furniture (0.75 m), brown = other low structure (TV stands, supports of small objects),
blue = goal instances, pale blue = other objects. Goal instances with no view point get a
red ring (the left panel with the old 2-D rule on the old walls, the right one with the
3-D rule); green dots are the view points (right panel).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from cognav.scenes.categories import GOAL_CATEGORIES
from cognav.scenes.scene import STRUCTURE_ID, Scene
from cognav.scenes.semexp import (
    FREE_FURNITURE_HEIGHT,
    STRUCTURE_HEIGHT,
    WALL_FURNITURE_HEIGHT,
    read_semexp_file,
    semexp_scene_from_map,
)
from cognav.sim.geodesic import instance_view_points

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_view_points import ABLATIONS, _patched  # noqa: E402

_COLOURS = {
    "nav": (1.0, 1.0, 1.0),
    "empty": (0.85, 0.85, 0.85),
    "wall": (0.25, 0.25, 0.25),
    "wall_furniture": (0.95, 0.55, 0.1),
    "free_furniture": (0.95, 0.85, 0.2),
    "low": (0.55, 0.35, 0.2),
    "goal": (0.1, 0.3, 0.9),
    "other": (0.6, 0.75, 0.95),
}


def _image(scene: Scene, struct_top: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    img = np.empty(scene.frame.shape + (3,), dtype=np.float64)
    img[:] = _COLOURS["empty"]
    img[scene.navigable] = _COLOURS["nav"]
    img[struct_top > 0] = _COLOURS["low"]
    img[np.isclose(struct_top, FREE_FURNITURE_HEIGHT)] = _COLOURS["free_furniture"]
    img[np.isclose(struct_top, WALL_FURNITURE_HEIGHT)] = _COLOURS["wall_furniture"]
    img[np.isclose(struct_top, STRUCTURE_HEIGHT)] = _COLOURS["wall"]
    for inst in scene.instances:
        key = "goal" if inst.category in GOAL_CATEGORIES else "other"
        img[scene.footprint(inst.id)] = _COLOURS[key]
    return img


def _structure_top(scene: Scene) -> npt.NDArray[np.float64]:
    sel = scene.col_id == STRUCTURE_ID
    return np.asarray(np.where(sel, scene.col_hi, 0.0).max(axis=2), dtype=np.float64)


def _old_scene(scene: Scene, struct_old: npt.NDArray[np.bool_]) -> Scene:
    """The scene with the old structure: 2.6 m wherever the old rule put it."""
    lo, hi, ids = scene.col_lo.copy(), scene.col_hi.copy(), scene.col_id.copy()
    sel = (ids == STRUCTURE_ID) & (hi > lo)
    free_struct = sel & struct_old[..., None]
    hi[free_struct] = STRUCTURE_HEIGHT
    # cells the new rule left empty but the old one walled: add a wall in slot 0 if free
    add = struct_old & ~(ids == STRUCTURE_ID).any(axis=2)
    for r, c in zip(*np.nonzero(add), strict=True):
        k = int(np.flatnonzero(ids[r, c] == -1)[0])
        lo[r, c, k], hi[r, c, k], ids[r, c, k] = 0.0, STRUCTURE_HEIGHT, STRUCTURE_ID
    return Scene(
        scene.name,
        scene.source,
        scene.frame,
        scene.navigable,
        lo,
        hi,
        ids,
        scene.instances,
        scene.rooms,
        scene.ceiling_height,
        scene.floor_height,
    )


def plot(path: Path, house: str, out: Path) -> Path:
    from scipy import ndimage

    entry = read_semexp_file(path)[house][0]
    scene = semexp_scene_from_map(house, entry["sem_map"], entry["origin"])
    # the old rule, recomputed: obstacle beyond 0.10 m from the closed floor, all 2.6 m
    objects = np.zeros(scene.frame.shape, dtype=bool)
    for inst in scene.instances:
        objects |= scene.footprint(inst.id)
    floor = np.pad(np.ascontiguousarray(entry["sem_map"][0, ::-1, ::-1]), 3)
    closed = ndimage.binary_closing(floor, structure=np.ones((3, 3), bool), iterations=2)
    closed = closed[3:-3, 3:-3]
    struct_old = ~closed & ~objects & (ndimage.distance_transform_edt(~closed) * 0.05 > 0.1)
    old = _old_scene(scene, struct_old)
    fig, axes = plt.subplots(1, 2, figsize=(14, 7))
    for ax, sc, title, los in (
        (axes[0], old, "before: every obstacle a 2.6 m wall, 2-D ray", "old"),
        (axes[1], scene, "after: walls / furniture, 3-D view points", "new"),
    ):
        ax.imshow(_image(sc, _structure_top(sc)), origin="lower", interpolation="nearest")
        missing = 0
        for inst in sc.instances:
            if inst.category not in GOAL_CATEGORIES:
                continue
            vps = (
                _old_view_points(sc, inst.id) if los == "old" else instance_view_points(sc, inst.id)
            )
            if los == "new":
                rr, cc = np.nonzero(vps)
                ax.plot(cc, rr, ".", color=(0.1, 0.7, 0.2), markersize=1.0)
            if not vps.any():
                missing += 1
                rr, cc = np.nonzero(sc.footprint(inst.id))
                ax.plot(cc.mean(), rr.mean(), "o", mfc="none", mec="red", markersize=14, mew=2)
        ax.set_title(f"{house} {title}\ngoal instances without view points: {missing}")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"semexp_heights_{house}.png"
    fig.savefig(target, dpi=90)
    plt.close(fig)
    return target


def _panel(
    ax: Any, scene: Scene, window: tuple[int, int, int, int], title: str, around: list[int]
) -> None:
    """One panel of the current colours, view points and red rings, cropped to ``window``
    ``(r0, r1, c0, c1)``; the ``around`` instances outlined in magenta, and only their view
    points drawn (all goal instances' when it is empty)."""
    r0, r1, c0, c1 = window
    ax.imshow(
        _image(scene, _structure_top(scene))[r0:r1, c0:c1],
        origin="lower",
        interpolation="nearest",
        extent=(c0 - 0.5, c1 - 0.5, r0 - 0.5, r1 - 0.5),
    )
    missing = 0
    for inst in scene.instances:
        if inst.category not in GOAL_CATEGORIES:
            continue
        vps = instance_view_points(scene, inst.id)
        if not around or inst.id in around:
            rr, cc = np.nonzero(vps)
            ax.plot(cc, rr, ".", color=(0.1, 0.7, 0.2), markersize=1.5)
        if inst.id in around:
            ax.contour(scene.footprint(inst.id), levels=[0.5], colors="magenta", linewidths=1.5)
        if not vps.any():
            missing += 1
            rr, cc = np.nonzero(scene.footprint(inst.id))
            ax.plot(cc.mean(), rr.mean(), "o", mfc="none", mec="red", markersize=14, mew=2)
    ax.set_xlim(c0 - 0.5, c1 - 0.5)
    ax.set_ylim(r0 - 0.5, r1 - 0.5)
    ax.set_title(f"{title}\ngoal instances without view points (whole house): {missing}")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_rules(path: Path, house: str, out: Path, around: list[int]) -> Path:
    """Before/after the goal-object rules (see the module docstring)."""
    entry = read_semexp_file(path)[house][0]
    scene = semexp_scene_from_map(house, entry["sem_map"], entry["origin"])
    h, w = scene.frame.shape
    window = (0, h, 0, w)
    if around:
        fp = np.zeros((h, w), dtype=bool)
        for iid in around:
            fp |= scene.footprint(iid)
        rr, cc = np.nonzero(fp)
        pad = 30  # 1.5 m
        window = (
            max(int(rr.min()) - pad, 0),
            min(int(rr.max()) + pad + 1, h),
            max(int(cc.min()) - pad, 0),
            min(int(cc.max()) + pad + 1, w),
        )
    size = (window[3] - window[2], window[1] - window[0])
    scale = 12.0 / max(2 * size[0], size[1])
    fig, axes = plt.subplots(1, 2, figsize=(2 * size[0] * scale + 0.5, size[1] * scale + 1.0))
    with contextlib.ExitStack() as stack:
        for _, module, values in ABLATIONS:
            stack.enter_context(_patched(module, **values))
        before = semexp_scene_from_map(house, entry["sem_map"], entry["origin"])
        _panel(axes[0], before, window, f"{house}: before (goal-object rules off)", around)
    _panel(axes[1], scene, window, f"{house}: after", around)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"semexp_rules_{house}.png"
    fig.savefig(target, dpi=90)
    plt.close(fig)
    return target


def _old_view_points(scene: Scene, instance_id: int) -> npt.NDArray[np.bool_]:
    """The old rule: a 2-D ray at eye height to the nearest footprint cell, cut by walls."""
    import math

    from scipy import ndimage

    from cognav.sim.geodesic import EYE_HEIGHT, VIEW_POINT_RADIUS

    occ = (
        (scene.col_id == STRUCTURE_ID) & (scene.col_lo <= EYE_HEIGHT) & (scene.col_hi > EYE_HEIGHT)
    ).any(axis=2)
    fp = scene.footprint(instance_id)
    res = scene.frame.resolution
    dist, (near_r, near_c) = ndimage.distance_transform_edt(~fp, return_indices=True)
    cand = scene.navigable & (dist * res <= VIEW_POINT_RADIUS + 1e-9)
    cr, cc = np.nonzero(cand)
    if len(cr) == 0:
        return cand
    tr, tc = near_r[cr, cc], near_c[cr, cc]
    n_samples = int(math.ceil(4.0 * float(dist[cr, cc].max()))) + 2
    t = np.linspace(0.0, 1.0, n_samples)[None, :]
    sr = np.floor((cr[:, None] + 0.5) + t * (tr - cr)[:, None]).astype(np.int64)
    sc = np.floor((cc[:, None] + 0.5) + t * (tc - cc)[:, None]).astype(np.int64)
    hidden = (occ & ~fp)[sr, sc].any(axis=1)
    cand[cr[hidden], cc[hidden]] = False
    return cand


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pbz2", type=Path)
    parser.add_argument("houses", nargs="+")
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    parser.add_argument("--rules", action="store_true", help="before/after the goal rules")
    parser.add_argument("--around", default="", help="comma-separated instance ids to crop to")
    args = parser.parse_args()
    around = [int(v) for v in args.around.split(",") if v]
    for house in args.houses:
        if args.rules:
            print(plot_rules(args.pbz2, house, args.out, around))
        else:
            print(plot(args.pbz2, house, args.out))


if __name__ == "__main__":
    main()
