"""Step 6 of the build: a frontier cluster that no landmark maps to gets a ``frontier``
node at its traversable cell nearest to its centroid (attached like the agent), or failing
that at the skeleton point nearest to the cluster within ``reach_m``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from cognav.mapping.landmarks.graph import IntPairs
from cognav.mapping.landmarks.workgraph import WorkGraph

__all__ = ["cover_frontiers"]


def cover_frontiers(wg: WorkGraph, frontiers: Sequence[tuple[int, IntPairs]]) -> None:
    """Add a ``frontier`` node (``target_dist`` in m from the cluster) for each cluster of
    ``frontiers`` (``(frontier_id, (K, 2) int64 crop cells)``) that no node maps to yet."""
    have = {wg.g.nodes[n]["frontier_id"] for n in wg.g.nodes}
    reach = wg.cfg.reach_m / wg.res
    for fid, cells in frontiers:
        if fid in have or len(cells) == 0:
            continue
        centre = cells.mean(axis=0)
        tr = wg.trav[cells[:, 0], cells[:, 1]]
        attrs = {"frontier_id": fid, "cast": True}
        if tr.any():
            free = cells[tr]
            j = int(np.argmin(np.hypot(free[:, 0] - centre[0], free[:, 1] - centre[1])))
            n, ok = wg.attach((int(free[j, 0]), int(free[j, 1])), "frontier", **attrs)
            if ok:
                wg.g.nodes[n]["target_dist"] = 0.0
                have.add(fid)
                continue
            wg.g.remove_node(n)
        pts, elist, own = wg.edge_points()
        if len(pts) == 0:
            continue
        dist, near = cKDTree(cells).query(pts, distance_upper_bound=reach)
        okp = np.isfinite(dist) & wg.trav[pts[:, 0], pts[:, 1]]
        if not okp.any():
            continue
        p = int(np.flatnonzero(okp)[np.argmin(dist[okp])])
        e, i = own[p]
        u, v = elist[int(e)]
        wg.split_edge(u, v, int(i), "frontier", target_dist=float(dist[p]) * wg.res, **attrs)
        have.add(fid)
