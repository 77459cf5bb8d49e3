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
obstacle. Cost: straight-line metres from the agent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from cognav.core.frames import GridFrame

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

__all__ = ["side_view_point", "line_of_sight"]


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
            cost = math.hypot(x - agent_xy[0], y - agent_xy[1])
            if best is None or cost < best[0]:
                best = (cost, x, y)
            break  # the nearest radius that works on this bearing
    return None if best is None else (best[1], best[2])
