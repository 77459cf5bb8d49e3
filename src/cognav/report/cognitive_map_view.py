"""A top-down picture of the cognitive map (world y up): cells, instances, landmark graph.

:func:`draw_cognitive_map` draws a :class:`~cognav.mapping.cognitive_map.CognitiveMap` as an
RGB array and :func:`save_cognitive_map` writes that picture to a PNG. Both read the map
only through its public queries (occupancy layers, scene-graph store, projected footprints,
frontiers, landmark graph, agent pose and step); nothing here changes the map.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from cognav.core.errors import InputFileError
from cognav.core.frames import GridFrame
from cognav.core.types import ByteArray, Pose
from cognav.mapping.cognitive_map import CognitiveMap
from cognav.mapping.instances import Int64Array
from cognav.mapping.occupancy import OccupancyMap
from cognav.scenes.categories import category_colour

__all__ = ["draw_cognitive_map", "save_cognitive_map"]

_RGB = tuple[int, int, int]
_Box = tuple[int, int, int, int]  # x0, y0, x1, y1 pixels
_Footprints = dict[int, tuple[Int64Array, Int64Array]]

# Colours of :func:`draw_cognitive_map` (RGB).
_UNKNOWN: _RGB = (228, 228, 228)
_FREE: _RGB = (255, 255, 255)
_OBSTACLE: _RGB = (75, 75, 75)
_FRONTIER: _RGB = (0, 170, 255)
_PATH: _RGB = (230, 40, 40)
_AGENT: _RGB = (200, 0, 0)
_EDGE: _RGB = (90, 110, 200)
_FRONTIER_LINE: _RGB = (0, 130, 210)
_LANDMARK_TEXT: _RGB = (20, 20, 110)
_TARGET: _RGB = (255, 0, 160)
_KIND_COLOUR: dict[str, _RGB] = {
    "junction": (60, 80, 190),
    "leaf": (20, 140, 60),
    "instance_view": (150, 60, 200),
    "frontier": (240, 130, 0),
    "agent": _AGENT,
}
_FONT = cv2.FONT_HERSHEY_SIMPLEX
#: Pictures narrower than this (pixels) are padded so that the caption fits.
_MIN_WIDTH = 600
_HALO = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))


def draw_cognitive_map(
    cmap: CognitiveMap,
    target: str | None = None,
    path: Sequence[Pose] | None = None,
    highlight_landmark: int | None = None,
    margin_m: float = 1.0,
    max_scale: int = 4,
    target_px: int = 900,
) -> ByteArray:
    """A top-down RGB picture (H, W, 3) uint8 of ``cmap`` around the explored area, world y
    up and x to the right, with a caption and legend bar on top.

    Cells: unknown light grey, explored free white, obstacles dark grey, frontier clusters
    sky blue, the trajectory layer red (when no ``path`` is given). Instances: their
    projected cells in the category colour over a paler convex hull, with a ``label#id``
    text; instances whose winning label is ``target`` are boxed in magenta with a larger
    label. Landmark graph: edges as thin blue polylines, landmarks as dots coloured by kind
    with their ids, a line from every landmark to its target (instance centroid or frontier
    anchor; thick magenta for target-category instances); ``highlight_landmark`` gets a
    ring. ``path`` poses are drawn as a red polyline; the agent's pose as a red arrow. The
    crop (``margin_m`` metres around everything written, the agent and the path) is scaled
    up by an integer factor (at most ``max_scale``) towards ``target_px`` pixels on its
    longer side.

    Raises:
        RuntimeError: before ``cmap.reset``.
    """
    pose = cmap.agent_pose
    view = _View.around(
        cmap.occupancy,
        [(p.x, p.y) for p in (path or ())] + [(pose.x, pose.y)],
        margin_m,
        max_scale,
        target_px,
    )
    footprints = cmap.instance_footprints()
    store = cmap.scene_graph.store
    target_ids = {i.id for i in store if target is not None and i.label == target}
    img = view.upscale(_cell_image(cmap, view, footprints, trajectory=path is None))
    for iid in sorted(target_ids):
        fp = footprints.get(iid)
        if fp is not None:
            rows, cols = fp
            a = view.cell_px(int(rows.max()) + 1.0, int(cols.min()))
            b = view.cell_px(int(rows.min()), int(cols.max()) + 1.0)
            pad = max(2, view.scale)
            cv2.rectangle(img, (a[0] - pad, a[1] - pad), (b[0] + pad, b[1] + pad), _TARGET, 2)
    _draw_landmark_lines(cmap, img, view, target_ids)
    thick = 2 if view.scale >= 2 else 1
    if path:
        pts = np.array([view.px(p.x, p.y) for p in path], np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, _PATH, thick, cv2.LINE_AA)
    ax, ay = view.px(pose.x, pose.y)
    arrow = max(12, 7 * view.scale)
    tip = (
        int(round(ax + arrow * math.cos(pose.yaw))),
        int(round(ay - arrow * math.sin(pose.yaw))),
    )
    cv2.circle(img, (ax, ay), max(3, 2 * view.scale), _AGENT, -1, cv2.LINE_AA)
    cv2.arrowedLine(img, (ax, ay), tip, _AGENT, thick, cv2.LINE_AA, tipLength=0.35)
    labels = _Labels(img.shape[1], img.shape[0])
    _draw_landmark_dots(cmap, img, view, highlight_landmark, labels, ids=False)
    _draw_instance_labels(cmap, view, footprints, target_ids, labels)
    _draw_landmark_dots(cmap, img, view, highlight_landmark, labels, ids=True)
    labels.draw(img)
    if img.shape[1] < _MIN_WIDTH:  # room for the caption: pad on the right
        filler = np.empty((img.shape[0], _MIN_WIDTH - img.shape[1], 3), np.uint8)
        filler[...] = _UNKNOWN
        img = np.concatenate([img, filler], axis=1)
    return np.ascontiguousarray(
        np.concatenate([_caption(cmap, img.shape[1], target, len(target_ids)), img])
    )


def save_cognitive_map(
    cmap: CognitiveMap,
    path: str | Path,
    target: str | None = None,
    trajectory: Sequence[Pose] | None = None,
    highlight_landmark: int | None = None,
) -> Path:
    """Write :func:`draw_cognitive_map` of ``cmap`` (``trajectory`` is its ``path``) to the
    PNG file ``path`` (its folder is created); returns the path.

    Raises:
        RuntimeError: before ``cmap.reset``.
        InputFileError: if the file cannot be written.
    """
    out = Path(path)
    img = draw_cognitive_map(cmap, target, trajectory, highlight_landmark)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        ok = cv2.imwrite(str(out), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    except (OSError, cv2.error) as exc:
        raise InputFileError(out, f"cannot write the map picture: {exc}") from exc
    if not ok:
        raise InputFileError(out, "cannot write the map picture (cv2.imwrite failed)")
    return out


def _cell_image(
    cmap: CognitiveMap, view: _View, footprints: _Footprints, trajectory: bool
) -> ByteArray:
    """(h, w, 3) uint8 RGB of the crop's cells, map row order (not flipped)."""
    occ = cmap.occupancy
    r0, r1, c0, c1 = view.box
    h, w = r1 - r0, c1 - c0
    sl = (slice(r0, r1), slice(c0, c1))
    img = np.empty((h, w, 3), np.uint8)
    img[...] = _UNKNOWN
    img[occ.explored[sl]] = _FREE
    img[occ.obstacle[sl]] = _OBSTACLE
    for f in cmap.frontiers():
        rr, cc = f.cells[:, 0] - r0, f.cells[:, 1] - c0
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        img[rr[ok], cc[ok]] = _FRONTIER
    if trajectory:
        img[occ.visited[sl]] = _PATH
    colours: dict[int, _RGB] = {i.id: category_colour(i.label) for i in cmap.scene_graph.store}
    # Pale convex hulls (largest first, like the instance layer), then the cells.
    hull_ids = np.zeros((h, w), np.int32)
    for iid in sorted(footprints, key=lambda i: (-footprints[i][0].size, i)):
        rows, cols = footprints[iid]
        pts = np.stack([cols - c0, rows - r0], axis=1).astype(np.int32)
        if pts.shape[0] >= 3:
            cv2.fillConvexPoly(hull_ids, cv2.convexHull(pts.reshape(-1, 1, 2)), int(iid))
    ids = occ.instance_ids[sl]
    for layer, alpha in ((hull_ids, 0.45), (ids, 1.0)):
        has = layer > 0
        if not has.any():
            continue
        pal = np.zeros((int(layer.max()) + 1, 3), np.float64)
        for iid, col in colours.items():
            if iid < pal.shape[0]:
                pal[iid] = col
        sel = has & np.isin(layer, list(colours))
        mixed = alpha * pal[layer[sel]] + (1.0 - alpha) * img[sel].astype(np.float64)
        img[sel] = np.clip(np.rint(mixed), 0, 255).astype(np.uint8)
    return img


def _draw_landmark_lines(
    cmap: CognitiveMap, img: ByteArray, view: _View, target_ids: set[int]
) -> None:
    """Landmark graph edges and landmark -> target lines."""
    lg = cmap.landmarks
    if lg is None:
        return
    store = cmap.scene_graph.store
    for line in lg.edge_polylines():
        pts = np.array([view.px(float(x), float(y)) for x, y in line], np.int32)
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, _EDGE, 1, cv2.LINE_AA)
    fronts = {f.id: f for f in cmap.landmark_frontiers()}
    for lm in lg.landmarks():
        end: tuple[float, float] | None = None
        colour: _RGB = _FRONTIER_LINE
        width = 1
        if lm.target is not None:
            hit = store.get(lm.target)
            if hit is not None:
                cxy = hit.centroid
                end = (float(cxy[0]), float(cxy[1]))
                if hit.id in target_ids:
                    colour, width = _TARGET, 3 if view.scale >= 2 else 2
                else:
                    colour = _darker(category_colour(hit.label), 0.8)
        elif lm.frontier_id is not None and lm.frontier_id in fronts:
            end = fronts[lm.frontier_id].anchor
        if end is not None:
            cv2.line(img, view.px(*lm.xy), view.px(*end), colour, width, cv2.LINE_AA)


def _draw_landmark_dots(
    cmap: CognitiveMap,
    img: ByteArray,
    view: _View,
    highlight: int | None,
    labels: _Labels,
    ids: bool,
) -> None:
    """Landmark dots (``ids=False``; labels avoid them) or their id labels (queued)."""
    lg = cmap.landmarks
    if lg is None:
        return
    rad = max(2, view.scale + 1)
    font = 0.33 if view.scale < 2 else 0.38
    for lm in lg.landmarks():
        p = view.px(*lm.xy)
        if not ids:
            cv2.circle(img, p, rad, _KIND_COLOUR.get(lm.kind, _EDGE), -1, cv2.LINE_AA)
            if lm.id == highlight:
                cv2.circle(img, p, rad + 6, _TARGET, 2, cv2.LINE_AA)
            labels.block((p[0] - rad, p[1] - rad, p[0] + rad, p[1] + rad))
            continue
        big = lm.id == highlight
        labels.add(
            str(lm.id),
            p,
            0.55 if big else font,
            _TARGET if big else _LANDMARK_TEXT,
            thickness=2 if big else 1,
            anchor_gap=rad + 1,
        )


def _draw_instance_labels(
    cmap: CognitiveMap,
    view: _View,
    footprints: _Footprints,
    target_ids: set[int],
    labels: _Labels,
) -> None:
    """Queue ``label#id`` at each projected instance's centroid; target instances first
    (they get the best places), larger and in magenta."""
    font = 0.36 if view.scale < 2 else 0.45
    store = cmap.scene_graph.store
    for inst in sorted(store, key=lambda i: (i.id not in target_ids, i.id)):
        if inst.id not in footprints:
            continue
        cen = inst.centroid
        is_t = inst.id in target_ids
        labels.add(
            f"{inst.label.replace('_', ' ')}#{inst.id}",
            view.px(float(cen[0]), float(cen[1])),
            font * (1.25 if is_t else 1.0),
            _TARGET if is_t else _darker(category_colour(inst.label)),
            thickness=2 if is_t else 1,
        )


def _caption(cmap: CognitiveMap, width: int, target: str | None, n_targets: int) -> ByteArray:
    """(44, width, 3) uint8 bar: the state on the first line, the legend on the second."""
    lg = cmap.landmarks
    text = f"step {max(cmap.step, 0)}"
    if target is not None:
        text += f" | target {target.replace('_', ' ')}: {n_targets} found"
    text += f" | instances {len(cmap.scene_graph.store)} | frontiers {len(cmap.frontiers())}"
    if lg is not None:
        text += f" | landmarks {len(lg) - 1} (built at step {lg.built_step})"
    bar = np.full((44, width, 3), 255, np.uint8)
    cv2.putText(bar, text, (4, 15), _FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    x = 4
    legend: list[tuple[str, _RGB, bool]] = [
        ("junction", _KIND_COLOUR["junction"], True),
        ("leaf", _KIND_COLOUR["leaf"], True),
        ("instance view", _KIND_COLOUR["instance_view"], True),
        ("frontier lm", _KIND_COLOUR["frontier"], True),
        ("frontier", _FRONTIER, False),
        ("obstacle", _OBSTACLE, False),
        ("path/agent", _PATH, False),
    ]
    for name, colour, dot in legend:
        if dot:
            cv2.circle(bar, (x + 5, 33), 5, colour, -1, cv2.LINE_AA)
        else:
            cv2.rectangle(bar, (x, 28), (x + 10, 38), colour, -1)
        cv2.putText(bar, name, (x + 14, 37), _FONT, 0.38, (40, 40, 40), 1, cv2.LINE_AA)
        x += 14 + cv2.getTextSize(name, _FONT, 0.38, 1)[0][0] + 12
        if x > width - 60:
            break
    return bar


@dataclass(frozen=True)
class _View:
    """A picture's crop ``box`` (row_start, row_stop, col_start, col_stop) of the map,
    drawn ``scale`` pixels per cell with world y up."""

    frame: GridFrame
    box: tuple[int, int, int, int]
    scale: int

    @classmethod
    def around(
        cls,
        occ: OccupancyMap,
        points: Sequence[tuple[float, float]],
        margin_m: float,
        max_scale: int,
        target_px: int,
    ) -> _View:
        frame = occ.frame
        m = occ.config.size
        mg = int(math.ceil(max(margin_m, 0.0) / frame.resolution))
        r0, r1, c0, c1 = occ.crop_box(mg)
        if occ.bounds is None:  # nothing written yet: just the points
            r0, r1, c0, c1 = m, 0, m, 0
        for x, y in points:
            r, c = frame.to_cell(x, y)
            r0, r1 = max(min(r0, r - mg), 0), min(max(r1, r + mg + 1), m)
            c0, c1 = max(min(c0, c - mg), 0), min(max(c1, c + mg + 1), m)
        if r1 <= r0 or c1 <= c0:
            r0, r1, c0, c1 = 0, m, 0, m
        scale = int(max(1, min(max_scale, target_px // max(r1 - r0, c1 - c0))))
        return cls(frame, (r0, r1, c0, c1), scale)

    def upscale(self, cells: ByteArray) -> ByteArray:
        """Flip a (h, w, 3) cell image to y up and repeat every cell ``scale`` times."""
        img = cells[::-1]
        if self.scale > 1:
            img = np.repeat(np.repeat(img, self.scale, axis=0), self.scale, axis=1)
        return np.ascontiguousarray(img)

    def cell_px(self, row: float, col: float) -> tuple[int, int]:
        """Pixel ``(x, y)`` of a continuous cell position (cell ``(r, c)`` spans
        ``[r, r + 1) x [c, c + 1)``)."""
        r0, r1, c0, _ = self.box
        return int(round((col - c0) * self.scale)), int(round((r1 - r0 - (row - r0)) * self.scale))

    def px(self, x: float, y: float) -> tuple[int, int]:
        """Pixel ``(x, y)`` of a world point (metres)."""
        f = self.frame
        return self.cell_px((y - f.y0) / f.resolution, (x - f.x0) / f.resolution)


def _darker(c: _RGB, f: float = 0.55) -> _RGB:
    return (int(c[0] * f), int(c[1] * f), int(c[2] * f))


class _Labels:
    """Text labels placed greedily so that they do not overlap, then drawn together.

    :meth:`add` places a label at the first free spot near its anchor (earlier labels have
    priority); :meth:`draw` paints them in reverse order, so that where no spot was free the
    label placed first (the more important one) stays on top. ``width``/``height``: the
    image size in pixels.
    """

    def __init__(self, width: int, height: int) -> None:
        self.width = width
        self.height = height
        self.boxes: list[_Box] = []
        self.queue: list[tuple[str, tuple[int, int], float, _RGB, int]] = []

    def block(self, box: _Box) -> None:
        """Keep labels off a pixel box ``(x0, y0, x1, y1)``."""
        self.boxes.append(box)

    def _free(self, b: _Box) -> bool:
        return not any(
            p[0] < b[2] and b[0] < p[2] and p[1] < b[3] and b[1] < p[3] for p in self.boxes
        )

    def add(
        self,
        text: str,
        at: tuple[int, int],
        scale: float,
        colour: _RGB,
        thickness: int = 1,
        anchor_gap: int | None = None,
    ) -> None:
        """Place ``text`` near pixel ``at``: centred on it (or just above, below, beside),
        or with ``anchor_gap`` beside it (the four corners, then above and below, then
        twice as far); the first spot that overlaps no earlier box wins, else the first."""
        (tw, th), base = cv2.getTextSize(text, _FONT, scale, thickness)
        step_y = th + base + 2
        x, y = at
        if anchor_gap is None:
            cx, cy = x - tw // 2, y + th // 2
            origins = [(cx, cy + k * step_y) for k in (0, 1, -1, 2, -2)]
            origins += [
                (cx + sx * (tw // 2 + 4), cy + k * step_y) for k in (0, 1, -1) for sx in (1, -1)
            ]
        else:
            origins = []
            for g in (anchor_gap, 2 * anchor_gap + th):
                origins += [
                    (x + g, y - g),
                    (x + g, y + g + th),
                    (x - g - tw, y - g),
                    (x - g - tw, y + g + th),
                    (x - tw // 2, y - g - base - 1),
                    (x - tw // 2, y + g + th + 1),
                ]

        def clamp(o: tuple[int, int]) -> tuple[tuple[int, int], _Box]:
            ox = int(min(max(o[0], 1), max(self.width - tw - 1, 1)))
            oy = int(min(max(o[1], th + 1), max(self.height - base - 1, th + 1)))
            return (ox, oy), (ox - 1, oy - th - 1, ox + tw + 1, oy + base)

        spots = [clamp(o) for o in origins]
        origin, box = next((s for s in spots if self._free(s[1])), spots[0])
        self.boxes.append(box)
        self.queue.append((text, origin, scale, colour, thickness))

    def draw(self, img: ByteArray) -> None:
        """Paint the queued labels with a white halo, the first placed last."""
        white = (255, 255, 255)
        for text, (x, y), scale, colour, thickness in reversed(self.queue):
            # The halo: the same text shifted by one pixel each way (a thicker stroke would
            # not do: OpenCV 5's font advances thicker glyphs further).
            for dx, dy in _HALO:
                cv2.putText(
                    img, text, (x + dx, y + dy), _FONT, scale, white, thickness, cv2.LINE_AA
                )
            cv2.putText(img, text, (x, y), _FONT, scale, colour, thickness, cv2.LINE_AA)
