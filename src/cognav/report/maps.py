"""Top-down scene maps and first-person frame pictures (PNG, via matplotlib)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from cognav.core.types import ByteArray, FloatArray, Pose
from cognav.scenes.categories import GOAL_CATEGORIES, category_colour
from cognav.scenes.scene import STRUCTURE_ID, Scene


def scene_map_image(scene: Scene) -> ByteArray:
    """(H, W, 3) uint8 top-down image, row 0 at the *bottom* (world y grows with the row):
    navigable floor light, structure dark grey, objects in their category colour."""
    h, w = scene.frame.shape
    img = np.full((h, w, 3), 255, dtype=np.uint8)
    structure = (scene.col_id == STRUCTURE_ID).any(axis=2)
    img[structure] = (90, 90, 90)
    img[scene.navigable] = (225, 232, 240)
    for iid, (rows, cols) in scene.footprints().items():
        img[rows, cols] = category_colour(scene.instance(iid).category)
    return img


def save_scene_map(
    scene: Scene,
    out: str | Path,
    path: Sequence[Pose] | None = None,
    goal_category: str | None = None,
    title: str | None = None,
    label_goals_only: bool = False,
) -> Path:
    """Write a PNG of the scene seen from above, optionally with an episode path.

    Instances are labelled with their category (goal categories in bold); the start is a
    green dot, the end a red cross, and instances of ``goal_category`` are outlined.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    frame = scene.frame
    xmin, xmax, ymin, ymax = frame.extent
    width_m, height_m = xmax - xmin, ymax - ymin
    scale = 9.0 / max(width_m, height_m)
    fig, ax = plt.subplots(figsize=(max(4.0, width_m * scale), max(4.0, height_m * scale)))
    ax.imshow(scene_map_image(scene), origin="lower", extent=frame.extent, interpolation="nearest")
    for room in scene.rooms:
        poly = np.vstack([room.polygon, room.polygon[:1]])
        ax.plot(poly[:, 0], poly[:, 1], color="#5577aa", lw=0.6, alpha=0.6)
        cx, cy = room.polygon.mean(axis=0)
        ax.text(
            cx,
            cy,
            room.type.replace("_", " "),
            color="#334466",
            fontsize=8,
            ha="center",
            va="center",
            alpha=0.7,
            style="italic",
        )
    for inst in scene.instances:
        is_goal = inst.category in GOAL_CATEGORIES
        if label_goals_only and not is_goal:
            continue
        ax.text(
            inst.center[0],
            inst.center[1],
            inst.category.replace("_", " "),
            fontsize=5.5,
            ha="center",
            va="center",
            fontweight="bold" if is_goal else "normal",
        )
        if goal_category is not None and inst.category == goal_category:
            ax.add_patch(
                Circle(
                    (inst.center[0], inst.center[1]),
                    0.5 * max(inst.size[0], inst.size[1]) + 0.15,
                    fill=False,
                    color="red",
                    lw=1.2,
                )
            )
    if path:
        xs = [p.x for p in path]
        ys = [p.y for p in path]
        ax.plot(xs, ys, color="#d62728", lw=1.4)
        ax.plot(xs[0], ys[0], "o", color="#2ca02c", ms=6)
        ax.plot(xs[-1], ys[-1], "x", color="#d62728", ms=8, mew=2)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{scene.name} ({scene.source})", fontsize=9)
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def save_frame(rgb: ByteArray, depth: FloatArray, out: str | Path, max_depth: float = 5.0) -> Path:
    """Write a PNG with the RGB frame and its depth (metres, colour-mapped) side by side."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    h, w = depth.shape
    fig, axes = plt.subplots(1, 2, figsize=(2 * w / 100.0, h / 100.0 + 0.4))
    axes[0].imshow(rgb)
    axes[0].set_title("RGB", fontsize=9)
    im = axes[1].imshow(
        np.where(depth > 0, depth, np.nan), cmap="viridis", vmin=0.0, vmax=max_depth
    )
    axes[1].set_title("depth (m; blank = out of range)", fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.colorbar(im, ax=axes[1], fraction=0.035)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def save_picture(rgb: ByteArray, out: str | Path) -> Path:
    """Write a uint8 (H, W, 3) RGB picture as a PNG; returns the path.

    Raises:
        InputFileError: if the file cannot be written.
    """
    import cv2

    from cognav.core.errors import InputFileError

    path = Path(out)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        ok = cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    except (OSError, cv2.error) as exc:
        raise InputFileError(path, f"cannot write the picture: {exc}") from exc
    if not ok:
        raise InputFileError(path, "cannot write the picture (cv2.imwrite failed)")
    return path
