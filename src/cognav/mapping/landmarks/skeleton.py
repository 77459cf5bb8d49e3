"""Steps 1-2 of the build: the traversable crop to a Generalized Voronoi Diagram (cleaning
and Zhang-Suen skeletonization), then to the Reduced Voronoi Diagram in a
:class:`~cognav.mapping.landmarks.workgraph.WorkGraph` (node pixel clusters, traced branches,
loops kept as loops, degree-2 nodes dissolved). Rasters are (h, w) crops; lengths in metres.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.types import BoolArray
from cognav.mapping.landmarks.config import LandmarkConfig
from cognav.mapping.landmarks.kernels import ZS_CLASSES, node_clusters, trace_edges, zhang_suen
from cognav.mapping.landmarks.workgraph import WorkGraph, step_lengths

__all__ = [
    "add_skeleton_edge",
    "bridges",
    "build_skeleton_graph",
    "clean",
    "components",
    "neighbour_max_min",
    "open4",
    "skeleton_of",
]

# --------------------------------------------------------------------------- 1: the GVD

#: The 4-connected cross (``ndimage.generate_binary_structure(2, 1)``) as a cv2 kernel.
CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)


def open4(mask: BoolArray, iterations: int) -> BoolArray:
    """``ndimage.binary_opening(mask, generate_binary_structure(2, 1), iterations)`` of an
    (h, w) bool mask (outside the mask counts as unset), by cv2; (h, w) bool."""
    u = mask.astype(np.uint8)
    border = cv2.BORDER_CONSTANT
    e = cv2.erode(u, CROSS, iterations=iterations, borderType=border, borderValue=0)
    d = cv2.dilate(e, CROSS, iterations=iterations, borderType=border, borderValue=0)
    return np.asarray(d > 0, dtype=np.bool_)


def components(mask: BoolArray, connectivity: int) -> tuple[npt.NDArray[np.int32], int]:
    """The connected components of an (h, w) bool mask (``connectivity`` 4 or 8): (h, w)
    int32 labels (0 off the mask) and their number, as ``ndimage.label`` with the cross or
    the 3 x 3 square gives them up to the numbering of the components (callers only count
    and compare labels)."""
    u = mask.astype(np.uint8)
    n, lab = cv2.connectedComponents(u, connectivity=connectivity, ltype=cv2.CV_32S)
    return np.asarray(lab, dtype=np.int32), int(n) - 1


def clean(trav: BoolArray, cfg: LandmarkConfig, res: float) -> BoolArray:
    """Opening (that keeps thin passages which join two opened parts), small-hole filling and
    small-island removal of an (h, w) traversable crop at ``res`` m per cell; (h, w) bool."""
    t = trav
    if cfg.open_radius_cells > 0:
        t = open4(t, cfg.open_radius_cells)
        t = t | bridges(trav, t)
    max_hole = cfg.hole_area_m2 / (res * res)
    if max_hole >= 1:
        holes, nh = components(~t, 4)
        if nh:
            size = np.bincount(holes.ravel())
            border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
            small = size <= max_hole
            small[0] = False
            small[border] = False
            t = t | small[holes]
    min_comp = cfg.min_component_m2 / (res * res)
    if min_comp >= 1:
        comp, nc = components(t, 8)
        if nc:
            size = np.bincount(comp.ravel())
            keep = size > min_comp
            keep[0] = False
            t = keep[comp]
    return np.asarray(t, dtype=np.bool_)


def bridges(orig: BoolArray, opened: BoolArray) -> BoolArray:
    """Cells the opening removed that belong to a removed piece touching two or more parts of
    the opened set (a doorway narrower than the opening), so that adding them back keeps the
    traversable area's connectivity; removed bumps touching one part stay removed. Both
    inputs and the result are (h, w) bool."""
    none = np.zeros_like(orig)
    removed = orig & ~opened
    if not removed.any():
        return none
    parts, n_parts = components(opened, 8)
    if n_parts < 2:
        return none
    comps, _ = components(orig, 8)
    # Parts per original component: nothing was cut if every component holds at most one.
    pairs = np.unique(comps[opened] * (n_parts + 1) + parts[opened])
    if len(np.unique(pairs // (n_parts + 1))) == len(pairs):
        return none
    pieces, n_pieces = components(removed, 8)
    big = n_parts + 1
    hi, lo = neighbour_max_min(parts, big)
    pid = pieces[removed]
    order = np.argsort(pid, kind="stable")
    pid = pid[order]
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]])
    piece_hi = np.maximum.reduceat(hi[removed][order], starts)
    piece_lo = np.minimum.reduceat(lo[removed][order], starts)
    bridge = np.zeros(n_pieces + 1, np.bool_)
    bridge[pid[starts]] = (piece_lo < big) & (piece_lo < piece_hi)
    return np.asarray(bridge[pieces], dtype=np.bool_)


#: The 3 x 3 square as a cv2 kernel.
SQUARE = np.ones((3, 3), np.uint8)


def neighbour_max_min(
    parts: npt.NDArray[np.int32], big: int
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """Over each cell's 3 x 3 neighbourhood of the (h, w) label image ``parts`` (labels
    ``0..big - 1``): the largest label (0 outside the image) and the smallest non-zero one
    (``big`` where there is none, and outside), (h, w) int32 each; what
    ``ndimage.maximum_filter(parts, 3, mode="constant", cval=0)`` and
    ``ndimage.minimum_filter(where(parts > 0, parts, big), 3, mode="constant", cval=big)``
    give, by cv2 on float32 (exact for labels below 2**24; ndimage beyond)."""
    if big >= 1 << 24:
        hi = ndimage.maximum_filter(parts, size=3, mode="constant", cval=0)
        lo = ndimage.minimum_filter(
            np.where(parts > 0, parts, big), size=3, mode="constant", cval=big
        )
        return np.asarray(hi, np.int32), np.asarray(lo, np.int32)
    f = parts.astype(np.float32)
    border = cv2.BORDER_CONSTANT
    hi_f = cv2.dilate(f, SQUARE, borderType=border, borderValue=0.0)
    f[f == 0] = float(big)
    lo_f = cv2.erode(f, SQUARE, borderType=border, borderValue=float(big))
    return hi_f.astype(np.int32), lo_f.astype(np.int32)


def skeleton_of(trav: BoolArray, cfg: LandmarkConfig, res: float) -> BoolArray:
    """(h, w) bool skeleton (Generalized Voronoi Diagram) of the cleaned (h, w) traversable
    crop at ``res`` m per cell (:func:`skimage.morphology.skeletonize`'s Zhang-Suen thinning,
    pixel for pixel, by :func:`~cognav.mapping.landmarks.kernels.zhang_suen`); all False when
    nothing is left after cleaning."""
    cleaned = clean(trav, cfg, res)
    return zhang_suen(np.ascontiguousarray(cleaned, dtype=np.bool_), ZS_CLASSES)


# --------------------------------------------------------------------------- 2: the RVD


def build_skeleton_graph(wg: WorkGraph, skel: BoolArray) -> None:
    """Turn an (h, w) bool skeleton into ``wg``'s reduced graph: one ``junction`` per
    8-connected node-pixel cluster (at its most central pixel), one edge per traced branch
    (length in m from representative to representative), then degree-2 nodes dissolved and
    kinds set (``leaf`` / ``junction``)."""
    wg.reset_index()
    lab, n_lab, nr, nc, first = node_clusters(np.ascontiguousarray(skel, dtype=np.bool_))
    if n_lab == 0:
        return
    node_of = np.zeros(n_lab + 1, np.int64)
    for lbl in range(1, n_lab + 1):
        j = first[lbl - 1]
        node_of[lbl] = wg.new_node((int(nr[j]), int(nc[j])), "junction")
    ea, eb, elen, ps, pe, pr, pc, ends = trace_edges(skel.astype(np.uint8), lab, nr, nc)
    paths = np.stack([pr, pc], axis=1).astype(np.int64)
    # Lengths run from cluster representative to cluster representative.
    rep_r, rep_c = nr[first], nc[first]
    ia, ib = ea.astype(np.int64) - 1, eb.astype(np.int64) - 1
    extra = np.hypot(ends[:, 0] - rep_r[ia], ends[:, 1] - rep_c[ia]) + np.hypot(
        ends[:, 2] - rep_r[ib], ends[:, 3] - rep_c[ib]
    )
    for i in range(len(ea)):
        add_skeleton_edge(
            wg,
            int(node_of[ea[i]]),
            int(node_of[eb[i]]),
            float(elen[i] + extra[i]) * wg.res,
            paths[ps[i] : pe[i]],
        )
    wg.dissolve_all()
    wg.classify()


def _add_loop(wg: WorkGraph, a: int, length: float, path: npt.NDArray[np.int64]) -> None:
    """A branch from node ``a`` back to itself, ``length`` m with (K, 2) interior ``path``
    cells: two waypoint junctions at a third and two thirds of the path make it a triangle
    (dropped when K < 3)."""
    if len(path) < 3:
        return
    i1, i2 = len(path) // 3, (2 * len(path)) // 3
    seq = np.concatenate([[wg.cell(a)], path, [wg.cell(a)]], axis=0)
    cum = step_lengths(seq)
    scale = length / cum[-1] if cum[-1] > 0 else 0.0
    n1 = wg.new_node((int(path[i1, 0]), int(path[i1, 1])), "junction")
    n2 = wg.new_node((int(path[i2, 0]), int(path[i2, 1])), "junction")
    wg.set_edge(a, n1, cum[i1 + 1] * scale, path[:i1])
    wg.set_edge(n1, n2, (cum[i2 + 1] - cum[i1 + 1]) * scale, path[i1 + 1 : i2])
    wg.set_edge(n2, a, (cum[-1] - cum[i2 + 1]) * scale, path[i2 + 1 :])


def add_skeleton_edge(
    wg: WorkGraph, a: int, b: int, length: float, path: npt.NDArray[np.int64]
) -> None:
    """Add a traced branch from node ``a`` to ``b`` (``length`` m, (K, 2) interior ``path``
    cells ordered from ``a``), keeping loops and parallel branches as waypoint nodes: of two
    branches between the same nodes the shorter is the edge and the longer gets a junction
    at its middle cell."""
    if a == b:
        _add_loop(wg, a, length, path)
        return
    if not wg.g.has_edge(a, b):
        wg.set_edge(a, b, length, path)
        return
    old = wg.g.edges[a, b]
    old_len = float(old["length"])
    if length < old_len:
        old_path = wg.path_from(a, b)
        wg.g.remove_edge(a, b)
        wg.set_edge(a, b, length, path)
        length, path = old_len, old_path
    if len(path) == 0:
        return
    k = len(path) // 2
    seq = np.concatenate([[wg.cell(a)], path, [wg.cell(b)]], axis=0)
    cum = step_lengths(seq)
    scale = length / cum[-1] if cum[-1] > 0 else 0.0
    m = wg.new_node((int(path[k, 0]), int(path[k, 1])), "junction")
    wg.set_edge(a, m, cum[k + 1] * scale, path[:k])
    wg.set_edge(m, b, (cum[-1] - cum[k + 1]) * scale, path[k + 1 :])
