"""Frontiers: explored free cells that border unknown space, and their clusters.

Plain functions over the occupancy layers (no state): :func:`frontier_cells` gives the
frontier mask, :func:`cluster_frontiers` groups it into 8-connected clusters, drops the
small ones and optionally splits long ones into pieces of bounded size;
:func:`unknown_beyond` measures the unknown space each cluster borders.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray

__all__ = [
    "BAN_RADIUS_M",
    "Frontier",
    "cluster_frontiers",
    "find_frontiers",
    "frontier_cells",
    "near_banned",
    "unknown_beyond",
]

Bounds = tuple[int, int, int, int]

_F = TypeVar("_F", bound=Callable[..., Any])

#: A frontier goal within this distance (m) of a banned goal is skipped (both agents).
BAN_RADIUS_M = 0.5


def near_banned(xy: Sequence[float], banned: Sequence[tuple[float, float]]) -> bool:
    """Whether world point ``xy`` (m) lies within :data:`BAN_RADIUS_M` of a banned goal."""
    return any(math.hypot(xy[0] - bx, xy[1] - by) < BAN_RADIUS_M for bx, by in banned)


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


@dataclass(frozen=True, eq=False)
class Frontier:
    """One frontier cluster.

    ``id``: index in the list returned by :func:`cluster_frontiers` (0 = largest), valid
    for that call only; ``cells`` (N, 2) int64 ``(row, col)`` map cells; ``centroid``
    world ``(x, y)`` metres of the cells' mean; ``anchor_cell`` the cluster's cell nearest to
    the centroid (on the frontier, unlike the centroid of a curved cluster) and ``anchor``
    its world ``(x, y)``; ``size`` the number of cells.
    """

    id: int
    cells: npt.NDArray[np.int64]
    centroid: tuple[float, float]
    anchor_cell: tuple[int, int]
    anchor: tuple[float, float]
    size: int

    def length_m(self, resolution: float) -> float:
        """Approximate frontier length in metres (cells times cell size)."""
        return self.size * resolution


def frontier_cells(
    explored: BoolArray, obstacle: BoolArray, bounds: Bounds | None = None
) -> BoolArray:
    """(H, W) bool: explored, non-obstacle cells with at least one 4-neighbour unexplored.

    Cells outside the grid do not count as unknown. ``bounds``
    ``(row_start, row_stop, col_start, col_stop)`` restricts the work to a window (cells
    outside it are False); pass a box that contains every explored cell, e.g.
    ``OccupancyMap.crop_box(1)``, to get the full answer at a fraction of the cost.

    Raises:
        ValueError: if the two layers differ in shape.
    """
    if explored.shape != obstacle.shape or explored.ndim != 2:
        raise ValueError(
            f"explored {explored.shape} and obstacle {obstacle.shape} must be the same (H, W)"
        )
    h, w = explored.shape
    out = np.zeros((h, w), dtype=np.bool_)
    sub, r0, c0 = _window_mask(explored, obstacle, bounds)
    out[r0 : r0 + sub.shape[0], c0 : c0 + sub.shape[1]] = sub
    return out


def _window_mask(
    explored: BoolArray, obstacle: BoolArray, bounds: Bounds | None
) -> tuple[BoolArray, int, int]:
    """The frontier mask of :func:`frontier_cells` inside ``bounds`` (clipped to the grid):
    ``(window, row_start, col_start)``; an empty window for an empty box."""
    if explored.shape != obstacle.shape or explored.ndim != 2:
        raise ValueError(
            f"explored {explored.shape} and obstacle {obstacle.shape} must be the same (H, W)"
        )
    h, w = explored.shape
    r0, r1, c0, c1 = bounds if bounds is not None else (0, h, 0, w)
    r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
    if r0 >= r1 or c0 >= c1:
        return np.zeros((0, 0), dtype=np.bool_), 0, 0
    # One ring of context around the window, padded as "known" beyond the grid.
    pr0, pr1, pc0, pc1 = max(r0 - 1, 0), min(r1 + 1, h), max(c0 - 1, 0), min(c1 + 1, w)
    known = np.pad(
        explored[pr0:pr1, pc0:pc1],
        (
            (1 if pr0 == r0 else 0, 1 if pr1 == r1 else 0),
            (1 if pc0 == c0 else 0, 1 if pc1 == c1 else 0),
        ),
        constant_values=True,
    )
    unknown = ~known
    near_unknown = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    free = explored[r0:r1, c0:c1] & ~obstacle[r0:r1, c0:c1]
    return free & near_unknown, r0, c0


def cluster_frontiers(
    mask: BoolArray,
    frame: GridFrame,
    min_size_cells: int = 10,
    max_size_cells: int | None = None,
) -> list[Frontier]:
    """Group a frontier mask into clusters, largest first.

    ``mask`` (H, W) bool frontier cells in ``frame``. Clusters are 8-connected components;
    those with fewer than ``min_size_cells`` cells (default 10: 0.5 m at 5 cm) are dropped.
    With ``max_size_cells``, a cluster larger than that is split into
    ``ceil(size / max_size_cells)`` compact pieces (k-means on the cell coordinates, seeded,
    so the split is deterministic); pieces may then fall below ``min_size_cells`` only if the
    cluster was barely above ``max_size_cells``, and they are kept.

    Raises:
        ValueError: for a mask that does not match the frame or a non-positive
            ``max_size_cells``.
    """
    if mask.shape != frame.shape:
        raise ValueError(f"frontier mask {mask.shape} does not match the frame {frame.shape}")
    if max_size_cells is not None and max_size_cells < 1:
        raise ValueError(f"max_size_cells must be >= 1, got {max_size_cells}")
    return _cluster_window(mask, 0, 0, frame, min_size_cells, max_size_cells)


def find_frontiers(
    explored: BoolArray,
    obstacle: BoolArray,
    frame: GridFrame,
    bounds: Bounds | None = None,
    min_size_cells: int = 10,
    max_size_cells: int | None = None,
) -> list[Frontier]:
    """``cluster_frontiers(frontier_cells(explored, obstacle, bounds), frame, ...)``, the
    same clusters, working on the ``bounds`` window only (no full-grid mask).

    Raises:
        ValueError: as :func:`frontier_cells` and :func:`cluster_frontiers`.
    """
    if explored.shape != frame.shape:
        raise ValueError(f"frontier mask {explored.shape} does not match the frame {frame.shape}")
    if max_size_cells is not None and max_size_cells < 1:
        raise ValueError(f"max_size_cells must be >= 1, got {max_size_cells}")
    if explored.shape != obstacle.shape or explored.ndim != 2:
        raise ValueError(
            f"explored {explored.shape} and obstacle {obstacle.shape} must be the same (H, W)"
        )
    h, w = explored.shape
    r0, r1, c0, c1 = bounds if bounds is not None else (0, h, 0, w)
    r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
    if r0 >= r1 or c0 >= c1:
        return []
    rows, cols, start = _frontier_groups(
        np.ascontiguousarray(explored, dtype=np.bool_),
        np.ascontiguousarray(obstacle, dtype=np.bool_),
        r0,
        r1,
        c0,
        c1,
    )
    segments = [(rows[a:b], cols[a:b]) for a, b in zip(start[:-1], start[1:], strict=True)]
    return _clusters(segments, frame, min_size_cells, max_size_cells)


@_jit
def _frontier_groups(
    explored: BoolArray, obstacle: BoolArray, r0: int, r1: int, c0: int, c1: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The frontier cells of the window ``[r0, r1) x [c0, c1)`` (as :func:`frontier_cells`)
    in 8-connected clusters within the window: ``(rows, cols, start)``, cluster ``k`` being
    ``rows[start[k]:start[k + 1]]`` (map cells, in row-major order); clusters numbered by
    their first cell in row-major order, as ``ndimage.label`` numbers them."""
    m_rows, m_cols = explored.shape
    h = r1 - r0
    w = c1 - c0
    lab = np.zeros(h * w, dtype=np.int64)  # -1: frontier, k > 0: its cluster
    n = 0
    for r in range(r0, r1):
        for c in range(c0, c1):
            if not explored[r, c] or obstacle[r, c]:
                continue
            if (
                (r > 0 and not explored[r - 1, c])
                or (r + 1 < m_rows and not explored[r + 1, c])
                or (c > 0 and not explored[r, c - 1])
                or (c + 1 < m_cols and not explored[r, c + 1])
            ):
                lab[(r - r0) * w + (c - c0)] = -1
                n += 1
    stack = np.empty(max(n, 1), dtype=np.int64)
    k = 0
    for i in range(h * w):
        if lab[i] != -1:
            continue
        k += 1
        lab[i] = k
        stack[0] = i
        top = 1
        while top > 0:
            top -= 1
            j = stack[top]
            jr = j // w
            jc = j - jr * w
            for dr in range(-1, 2):
                rr = jr + dr
                if rr < 0 or rr >= h:
                    continue
                for dc in range(-1, 2):
                    cc = jc + dc
                    if cc < 0 or cc >= w:
                        continue
                    q = rr * w + cc
                    if lab[q] == -1:
                        lab[q] = k
                        stack[top] = q
                        top += 1
    start = np.zeros(k + 1, dtype=np.int64)
    for i in range(h * w):
        if lab[i] > 0:
            start[lab[i]] += 1
    for g in range(1, k + 1):
        start[g] += start[g - 1]
    fill = np.empty(k + 1, dtype=np.int64)
    fill[0] = 0
    fill[1:] = start[:-1]
    rows = np.empty(n, dtype=np.int64)
    cols = np.empty(n, dtype=np.int64)
    for i in range(h * w):
        g = lab[i]
        if g > 0:
            pos = fill[g]
            fill[g] += 1
            ir = i // w
            rows[pos] = ir + r0
            cols[pos] = i - ir * w + c0
    return rows, cols, start


def _cluster_window(
    mask: BoolArray,
    off_r: int,
    off_c: int,
    frame: GridFrame,
    min_size_cells: int,
    max_size_cells: int | None,
) -> list[Frontier]:
    """:func:`cluster_frontiers` of a window ``mask`` whose cell (0, 0) is the frame's
    cell ``(off_r, off_c)``."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    cols = np.flatnonzero(mask.any(axis=0))
    r0, c0 = int(rows[0]), int(cols[0])
    sub = mask[r0 : int(rows[-1]) + 1, c0 : int(cols[-1]) + 1]
    r0, c0 = r0 + off_r, c0 + off_c
    labels, _ = ndimage.label(sub, structure=np.ones((3, 3), dtype=bool))
    rr, cc = np.nonzero(labels)
    lab = labels[rr, cc]
    rr, cc = rr + r0, cc + c0
    order = np.argsort(lab, kind="stable")
    rr, cc, lab = rr[order], cc[order], lab[order]
    splits = np.flatnonzero(np.diff(lab)) + 1
    segments = list(zip(np.split(rr, splits), np.split(cc, splits), strict=True))
    return _clusters(segments, frame, min_size_cells, max_size_cells)


def _clusters(
    segments: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]],
    frame: GridFrame,
    min_size_cells: int,
    max_size_cells: int | None,
) -> list[Frontier]:
    """The :class:`Frontier` list of the clusters' ``(rows, cols)`` map cells (in label
    order, each in row-major order): small ones dropped, long ones split, largest first."""
    groups: list[npt.NDArray[np.int64]] = []
    for r_seg, c_seg in segments:
        if r_seg.shape[0] < min_size_cells:
            continue
        cells = np.stack([r_seg, c_seg], axis=1).astype(np.int64)
        if max_size_cells is not None and cells.shape[0] > max_size_cells:
            groups.extend(_split(cells, math.ceil(cells.shape[0] / max_size_cells)))
        else:
            groups.append(cells)
    groups.sort(key=lambda g: (-g.shape[0], int(g[:, 0].min()), int(g[:, 1].min())))
    out: list[Frontier] = []
    for k, cells in enumerate(groups):
        mean = cells.mean(axis=0)
        cx, cy = frame.to_world(float(mean[0]), float(mean[1]))
        i = int(np.argmin(((cells - mean) ** 2).sum(axis=1)))
        ar, ac = int(cells[i, 0]), int(cells[i, 1])
        out.append(
            Frontier(
                id=k,
                cells=cells,
                centroid=(cx, cy),
                anchor_cell=(ar, ac),
                anchor=frame.to_world(ar, ac),
                size=int(cells.shape[0]),
            )
        )
    return out


def _split(cells: npt.NDArray[np.int64], k: int) -> list[npt.NDArray[np.int64]]:
    """Split (N, 2) cells into ``k`` compact groups by seeded k-means."""
    from sklearn.cluster import KMeans

    km = KMeans(n_clusters=k, n_init=1, random_state=0).fit(cells.astype(np.float64))
    labels = np.asarray(km.labels_)
    return [cells[labels == j] for j in range(k) if np.any(labels == j)]


def unknown_beyond(
    explored: BoolArray,
    obstacle: BoolArray,
    clusters: Sequence[Frontier],
    resolution: float,
    bounds: Bounds | None = None,
) -> list[float]:
    """Per cluster, the area (m²) of the unknown space it borders: the largest 4-connected
    component of unknown cells (neither explored nor obstacle) 4-adjacent to one of its
    cells; ``math.inf`` when that component reaches the edge of ``bounds`` (the unknown
    round the mapped part of the house, or a room not yet seen, whose walls are never mapped
    whole) or the grid's; 0.0 for a cluster without an unknown neighbour. A small finite
    area is a pocket: a shadow behind furniture, enclosed by mapped cells.

    ``bounds`` ``(row_start, row_stop, col_start, col_stop)``: the window to label, which
    must hold every explored cell with a ring of unknown around it (e.g.
    ``OccupancyMap.crop_box(1)``); the whole grid when None.

    Raises:
        ValueError: if the two layers differ in shape.
    """
    if explored.shape != obstacle.shape or explored.ndim != 2:
        raise ValueError(
            f"explored {explored.shape} and obstacle {obstacle.shape} must be the same (H, W)"
        )
    if not clusters:
        return []
    h, w = explored.shape
    r0, r1, c0, c1 = bounds if bounds is not None else (0, h, 0, w)
    r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
    unknown = ~(explored[r0:r1, c0:c1] | obstacle[r0:r1, c0:c1])
    labels, n = ndimage.label(unknown)
    area = np.bincount(labels.ravel(), minlength=n + 1).astype(np.float64) * resolution**2
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    area[edge] = math.inf
    area[0] = 0.0
    out = []
    for f in clusters:
        rr = f.cells[:, 0] - r0
        cc = f.cells[:, 1] - c0
        best = 0.0
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            nr, nc = rr + dr, cc + dc
            ok = (nr >= 0) & (nr < r1 - r0) & (nc >= 0) & (nc < c1 - c0)
            if ok.any():
                best = max(best, float(area[labels[nr[ok], nc[ok]]].max()))
        out.append(best)
    return out
