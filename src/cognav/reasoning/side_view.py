"""Side views for Candidate Verification: a free point that sees a candidate from a new side.

When no unexplored landmark faces a candidate and the agent already stands close to it,
the evidence engine would refute it for want of a second view. :func:`side_view_point`
finds the point that adds a *distinct* viewpoint (in the sense of
:meth:`~cognav.mapping.instances.MapInstance.distinct_viewpoints`) and is cheapest to
reach: a traversable cell ``foot_range_m`` from the candidate's nearest mapped column (so that
a level camera sees a low object whole, not its top edge), whose bearing from
the centroid differs by at least ``min_sep_rad`` from every bearing the candidate was seen
from, that lies ``min_dist_m`` or more from every viewpoint, and from which the straight
line to the centroid meets the candidate's own cells (or unknown space) before any other
obstacle. Cost: the path from the agent (Fast Marching over the traversable cells around
the two, :func:`skfmm.distance`); points farther than ``max_path_m`` or cut off are not
offered.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import skfmm
from scipy import ndimage

from cognav.core.frames import GridFrame

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

__all__ = ["side_view_point", "line_of_sight", "path_lengths"]

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.bool_)


def path_lengths(
    traversable: BoolArray, frame: GridFrame, start_xy: tuple[float, float], reach_m: float
) -> tuple[FloatArray, tuple[int, int]]:
    """Path metres from world ``start_xy`` over the ``traversable`` cells (M, M bool)
    within ``reach_m`` of it (a square window; the cells within 0.25 m of the start count
    as traversable, so that a start beside an obstacle still reaches out).

    Returns:
        the (h, w) float64 field of the window (``inf``: not reached) and the window's
        ``(row, col)`` offset in the grid.
    """
    rows, cols = traversable.shape
    r, c = frame.to_cell(*start_xy)
    k = int(math.ceil(reach_m / frame.resolution)) + 1
    r0, r1 = max(r - k, 0), min(r + k + 1, rows)
    c0, c1 = max(c - k, 0), min(c + k + 1, cols)
    out = np.full((max(r1 - r0, 0), max(c1 - c0, 0)), np.inf)
    if not (0 <= r < rows and 0 <= c < cols) or out.size == 0:
        return out, (r0, c0)
    nav = traversable[r0:r1, c0:c1].copy()
    rr, cc = np.ogrid[r0:r1, c0:c1]
    disk = (rr - r) ** 2 + (cc - c) ** 2 <= (0.25 / frame.resolution) ** 2
    nav |= disk
    seed = np.zeros_like(nav)
    seed[r - r0, c - c0] = True
    labels, _ = ndimage.label(nav, structure=_FOUR)
    region = labels == labels[r - r0, c - c0]
    out[r - r0, c - c0] = 0.0
    if region.sum() <= 1:
        return out, (r0, c0)
    phi = np.ma.MaskedArray(np.where(seed, -1.0, 1.0), mask=~region)
    dist = skfmm.distance(phi, dx=float(frame.resolution))
    values = np.ma.filled(dist, np.inf).astype(np.float64)
    reached = region & ~seed & np.isfinite(values)
    out[reached] = values[reached] + 0.5 * frame.resolution
    return out, (r0, c0)


def line_of_sight(
    obstacle: BoolArray,
    own: BoolArray,
    frame: GridFrame,
    start: tuple[float, float],
    end: tuple[float, float],
) -> bool:
    """Whether the straight line from world ``start`` to ``end`` (m) meets a cell of
    ``own`` (M, M bool: the candidate's footprint) or reaches ``end`` before any other
    ``obstacle`` cell (M, M bool). Sampled every half cell."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dx, dy)
    n = max(1, int(math.ceil(length / (0.5 * frame.resolution))))
    rows, cols = obstacle.shape
    for k in range(1, n + 1):
        t = k / n
        r, c = frame.to_cell(start[0] + t * dx, start[1] + t * dy)
        if not (0 <= r < rows and 0 <= c < cols):
            return False
        if own[r, c]:
            return True
        if obstacle[r, c]:
            return False
    return True


def side_view_point(
    traversable: BoolArray,
    obstacle: BoolArray,
    frame: GridFrame,
    centroid_xy: tuple[float, float],
    footprint_xy: FloatArray,
    seen_xy: FloatArray,
    agent_xy: tuple[float, float],
    *,
    radii_m: Sequence[float] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5),
    foot_range_m: tuple[float, float] = (1.2, 2.5),
    min_sep_rad: float = math.radians(45.0),
    min_dist_m: float = 0.5,
    bearing_step_deg: float = 15.0,
    max_path_m: float = 4.0,
) -> tuple[float, float] | None:
    """The cheapest point (world x, y m) that sees the candidate from a new side, or None.

    Args:
        traversable: (M, M) bool, cells the agent may stand on (the occupancy map's
            ``traversable()``).
        obstacle: (M, M) bool, obstacle cells (the candidate's own cells among them).
        frame: the grid's frame.
        centroid_xy: the candidate's centroid, world m.
        footprint_xy: (K, 2) world m, the candidate's occupied columns (may be empty).
        seen_xy: (V, 2+) world m, the viewpoints it was seen from (x, y first).
        agent_xy: the agent's position, world m.
        radii_m: distances from the centroid tried on each bearing, nearest first, m.
        foot_range_m: the least and most distance from the nearest footprint column, m.
        min_sep_rad: least bearing difference (about the centroid) from every viewpoint.
        min_dist_m: least distance from every viewpoint, m.
        bearing_step_deg: bearings tried, every this many degrees.
        max_path_m: the longest path to a side view offered, m.
    """
    cx, cy = centroid_xy
    arr = np.asarray(seen_xy, dtype=np.float64)
    seen = arr.reshape(-1, arr.shape[-1])[:, :2] if arr.size else np.zeros((0, 2))
    seen_bearings = np.arctan2(seen[:, 1] - cy, seen[:, 0] - cx) if len(seen) else np.zeros(0)
    own = np.zeros_like(obstacle)
    if len(footprint_xy):
        fr, fc = frame.world_to_cells(footprint_xy[:, 0], footprint_xy[:, 1])
        ok = (fr >= 0) & (fr < own.shape[0]) & (fc >= 0) & (fc < own.shape[1])
        own[fr[ok], fc[ok]] = True
    rows, cols = traversable.shape
    field, (wr, wc) = path_lengths(traversable, frame, agent_xy, max_path_m)
    best: tuple[float, float, float] | None = None
    n = max(1, int(round(360.0 / bearing_step_deg)))
    for i in range(n):
        theta = -math.pi + 2.0 * math.pi * i / n
        if len(seen_bearings):
            diff = np.abs(np.remainder(theta - seen_bearings + math.pi, 2.0 * math.pi) - math.pi)
            if float(diff.min()) < min_sep_rad:
                continue
        for radius in radii_m:
            x, y = cx + radius * math.cos(theta), cy + radius * math.sin(theta)
            r, c = frame.to_cell(x, y)
            if not (0 <= r < rows and 0 <= c < cols) or not traversable[r, c]:
                continue
            if len(footprint_xy):
                foot = float(np.hypot(footprint_xy[:, 0] - x, footprint_xy[:, 1] - y).min())
                if not foot_range_m[0] <= foot <= foot_range_m[1]:
                    continue
            if len(seen) and float(np.hypot(seen[:, 0] - x, seen[:, 1] - y).min()) < min_dist_m:
                continue
            if not line_of_sight(obstacle, own, frame, (x, y), (cx, cy)):
                continue
            fi, fj = r - wr, c - wc
            inside = 0 <= fi < field.shape[0] and 0 <= fj < field.shape[1]
            cost = float(field[fi, fj]) if inside else math.inf
            if cost > max_path_m:
                continue
            if best is None or cost < best[0]:
                best = (cost, x, y)
            break  # the nearest radius that works on this bearing
    return None if best is None else (best[1], best[2])
