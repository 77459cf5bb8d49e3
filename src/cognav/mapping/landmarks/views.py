"""Step 5 of the build: two views per instance. An instance seen from fewer than
``min_views`` landmarks gets ``instance_view`` nodes at skeleton points (splitting their
branch) or, failing those, at traversable cells (attached like the agent), ``view_min_m`` to
``view_max_m`` from its footprint, with line of sight, and seeing it from a different angle
than its other landmarks. Cells are crop cells; distances in metres unless named cells.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from cognav.mapping.landmarks.graph import IntPairs
from cognav.mapping.landmarks.kernels import visible_views
from cognav.mapping.landmarks.workgraph import EMPTY_PATH, WorkGraph

__all__ = ["FREE_VIEW_STRIDE", "ensure_views"]

#: Stride (cells) of the traversable cells tried as instance viewpoints off the skeleton.
FREE_VIEW_STRIDE = 3


def ensure_views(wg: WorkGraph, instance_cells: Mapping[int, IntPairs]) -> None:
    """Give every instance ``min_views`` landmarks where possible: ``instance_view`` nodes
    on the skeleton first, then on traversable cells (see :mod:`cognav.mapping.landmarks`,
    step 5). ``instance_cells``: instance id -> (K, 2) int64 crop cells of its footprint."""
    cfg = wg.cfg
    if cfg.min_views == 0:
        return
    by_target: dict[int, list[int]] = {}
    for n in wg.g.nodes:
        t = wg.g.nodes[n]["target"]
        if t is not None:
            by_target.setdefault(int(t), []).append(n)
    for iid in sorted(instance_cells):
        fp = instance_cells[iid]
        views = by_target.get(iid, [])
        if len(fp) == 0 or len(views) >= cfg.min_views:
            continue
        near = _Nearest(fp)
        centre = fp.mean(axis=0)
        for on_skeleton in (True, False):
            cells, dist = _view_candidates(wg, iid, fp, on_skeleton, near)
            cands = _Candidates(wg, cells, dist, centre, views)
            while len(views) < cfg.min_views and cands.alive.any():
                j = cands.pick()
                if j is None:
                    break
                cands.alive[j] = False
                node = _place_view(wg, iid, cells[j], float(dist[j]), on_skeleton)
                if node is not None:
                    views.append(node)
                    cands.seen_from(node)
            if len(views) >= cfg.min_views:
                break


class _Nearest:
    """The nearest footprint cell of query points, through one KD-tree per footprint
    (built on first use)."""

    def __init__(self, fp: IntPairs) -> None:
        self.fp = fp
        self._tree: cKDTree | None = None

    def query(
        self, pts: IntPairs, upper: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp]]:
        if self._tree is None:
            self._tree = cKDTree(self.fp)
        dist, near = self._tree.query(pts, distance_upper_bound=upper)
        return dist, near


def _view_candidates(
    wg: WorkGraph, iid: int, fp: IntPairs, on_skeleton: bool, near_fp: _Nearest
) -> tuple[IntPairs, npt.NDArray[np.float64]]:
    """Traversable skeleton points (or traversable cells) from ``view_min_m`` to
    ``view_max_m`` of the footprint that see it; their distances in cells."""
    cfg = wg.cfg
    h, w = wg.trav.shape
    vmax = cfg.view_max_m / wg.res
    vmin = cfg.view_min_m / wg.res
    lo = np.maximum(fp.min(axis=0) - int(vmax) - 1, 0)
    hi = np.minimum(fp.max(axis=0) + int(vmax) + 2, (h, w))
    empty = (EMPTY_PATH, np.zeros(0, np.float64))
    if on_skeleton:
        pts = wg.traversable_edge_cells((int(lo[0]), int(hi[0]), int(lo[1]), int(hi[1])))
    else:
        # Every third cell (15 cm at 5 cm cells) is plenty for a viewpoint.
        k = FREE_VIEW_STRIDE
        rr, cc = np.nonzero(wg.trav[lo[0] : hi[0] : k, lo[1] : hi[1] : k])
        pts = np.stack([rr * k + lo[0], cc * k + lo[1]], axis=1).astype(np.int64)
    if len(pts) == 0:
        return empty
    dist, near = near_fp.query(pts, vmax)
    cells, cell_dist = visible_views(
        np.ascontiguousarray(pts, dtype=np.int64),
        np.ascontiguousarray(dist, dtype=np.float64),
        np.ascontiguousarray(near, dtype=np.int64),
        np.ascontiguousarray(fp, dtype=np.int64),
        float(vmin),
        wg.lab,
        wg.trav_u8,
        wg.obst,
        iid,
        cfg.los_gap_m / wg.res,
    )
    if len(cells) == 0:
        return empty
    return cells, cell_dist


class _Candidates:
    """View candidates of one instance (``cells`` (N, 2), footprint distances ``dist`` in
    cells) around its footprint's ``centre``: which are still ``alive``, and per candidate
    the smallest angle (around the centre) and distance (cells) to the instance's views so
    far, kept up to date as views are added (:meth:`seen_from`)."""

    def __init__(
        self,
        wg: WorkGraph,
        cells: IntPairs,
        dist: npt.NDArray[np.float64],
        centre: npt.NDArray[np.float64],
        views: list[int],
    ) -> None:
        self.wg = wg
        self.dist = dist
        self.centre = centre
        self.alive = np.ones(len(cells), np.bool_)
        pts = cells.astype(np.float64)
        self._r = np.ascontiguousarray(pts[:, 0])
        self._c = np.ascontiguousarray(pts[:, 1])
        self._ang = np.arctan2(self._r - centre[0], self._c - centre[1])
        self.sep = np.full(len(cells), math.pi)
        self.far = np.full(len(cells), np.inf)
        for v in views:
            self.seen_from(v)

    def seen_from(self, v: int) -> None:
        """Account for a view at node ``v``."""
        rv, cv = self.wg.cell(v)
        av = math.atan2(rv - self.centre[0], cv - self.centre[1])
        gap = np.abs((self._ang - av + math.pi) % (2.0 * math.pi) - math.pi)
        self.sep = np.minimum(self.sep, gap)
        self.far = np.minimum(self.far, np.hypot(self._r - rv, self._c - cv))

    def pick(self) -> int | None:
        """The nearest live candidate at least ``view_sep_deg`` (around the footprint
        centroid) from every view; else the one of most different angle that is at least
        ``view_min_sep_m`` from them; None if there is none."""
        cfg = self.wg.cfg
        idx = np.flatnonzero(self.alive)
        sep = self.sep[idx]
        d = self.dist[idx]
        good = np.flatnonzero(sep >= math.radians(cfg.view_sep_deg) - 1e-9)
        if len(good):
            return int(idx[good[np.argmin(d[good])]])
        spaced = np.flatnonzero(self.far[idx] * self.wg.res >= cfg.view_min_sep_m)
        if len(spaced) == 0:
            return None
        return int(idx[spaced[np.lexsort((d[spaced], -sep[spaced]))[0]]])


def _place_view(
    wg: WorkGraph, iid: int, cell: npt.NDArray[np.int64], dist: float, on_skeleton: bool
) -> int | None:
    """Add an ``instance_view`` node at a skeleton point (splitting its edge) or at a
    traversable cell (attached like the agent)."""
    attrs = {"target": iid, "target_dist": dist * wg.res, "cast": True}
    r, c = int(cell[0]), int(cell[1])
    if on_skeleton:
        found = wg.edge_cell(r, c)
        if found is None:
            return None  # the point became a node for another instance
        (u, v), i = found
        return wg.split_edge(u, v, i, "instance_view", **attrs)
    n, ok = wg.attach((r, c), "instance_view", **attrs)
    if not ok:
        wg.g.remove_node(n)
        return None
    return n
