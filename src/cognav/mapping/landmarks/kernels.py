"""The landmark build's numba kernels, all ``numba.njit(cache=True)``, on (h, w) crop rasters
in cells: skeleton branch tracing (:func:`trace_edges`), ray marching for targets and line of
sight (:func:`march`, :func:`cast_fan`, :func:`sees_many`) and straight traversable segments
(:func:`first_free_line`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

__all__ = [
    "cast_fan",
    "first_free_line",
    "jit",
    "march",
    "sees_many",
    "trace_edges",
]

_F = TypeVar("_F", bound=Callable[..., Any])


def jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


@jit
def _walk_branch(
    skel: npt.NDArray[np.uint8],
    lab: npt.NDArray[np.int32],
    visited: npt.NDArray[np.uint8],
    path_r: npt.NDArray[np.int32],
    path_c: npt.NDArray[np.int32],
    npth: int,
    r0: int,
    c0: int,
    r1: int,
    c1: int,
    length: float,
) -> tuple[int, float, int, int, int]:
    """Follow one skeleton branch from node pixel ``(r0, c0)`` through its first pixel
    ``(r1, c1)``, ``length`` cells along so far.

    Appends the branch's interior pixels to ``path_r/path_c`` from index ``npth`` and marks
    them in ``visited`` (both (h, w) / buffers are written in place). Returns ``(end, length,
    npth, r, c)``: the node-cluster label the branch ends on (-1 when it dead-ends or runs
    into an already traced pixel), its length in cells (1 per axis step, √2 per diagonal),
    the new buffer fill and the end pixel ``(r, c)``.
    """
    h, w = skel.shape
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    pr = r0
    pc = c0
    cr = r1
    cc = c1
    end = -1
    while True:
        visited[cr, cc] = 1
        path_r[npth] = cr
        path_c[npth] = cc
        npth += 1
        nr = -1
        nc = -1
        ns = 0.0
        for m in range(8):
            r2 = cr + dr[m]
            c2 = cc + dc[m]
            if r2 < 0 or r2 >= h or c2 < 0 or c2 >= w or skel[r2, c2] == 0:
                continue
            if r2 == pr and c2 == pc:
                continue
            nr = r2
            nc = c2
            ns = 1.0 if dr[m] == 0 or dc[m] == 0 else 1.4142135623730951
            break
        if nr < 0:
            break
        length += ns
        if lab[nr, nc] > 0:
            end = lab[nr, nc]
            break
        if visited[nr, nc]:
            break
        pr = cr
        pc = cc
        cr = nr
        cc = nc
    return end, length, npth, nr, nc


@jit
def _count_set(mask: npt.NDArray[np.uint8]) -> int:
    """Number of non-zero pixels of an (h, w) mask."""
    h, w = mask.shape
    n = 0
    for r in range(h):
        for c in range(w):
            if mask[r, c]:
                n += 1
    return n


@jit
def trace_edges(
    skel: npt.NDArray[np.uint8],
    lab: npt.NDArray[np.int32],
    node_r: npt.NDArray[np.int64],
    node_c: npt.NDArray[np.int64],
) -> tuple[
    npt.NDArray[np.int32],
    npt.NDArray[np.int32],
    npt.NDArray[np.float64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int32],
    npt.NDArray[np.int32],
    npt.NDArray[np.int64],
]:
    """Trace the skeleton branches between node pixels.

    ``skel`` (h, w) 1 on skeleton pixels; ``lab`` (h, w) node-cluster label (> 0) on node
    pixels, 0 elsewhere; ``node_r/node_c`` the node pixels. Returns per edge the two cluster
    labels, the length in cells, the [start, end) span of its interior pixels in the returned
    ``path_r/path_c`` buffers and its two end pixels ``(r_a, c_a, r_b, c_b)`` (E, 4). A branch
    met from both ends is traced once; branches between adjacent clusters appear once from
    each side.
    """
    h, w = skel.shape
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    n_nodes = node_r.shape[0]
    max_e = 8 * n_nodes + 1
    ea = np.empty(max_e, np.int32)
    eb = np.empty(max_e, np.int32)
    elen = np.empty(max_e, np.float64)
    ps = np.empty(max_e, np.int64)
    pe = np.empty(max_e, np.int64)
    ends = np.empty((max_e, 4), np.int64)
    n_skel = _count_set(skel)
    path_r = np.empty(n_skel + 1, np.int32)
    path_c = np.empty(n_skel + 1, np.int32)
    visited = np.zeros((h, w), np.uint8)
    ne = 0
    npth = 0
    for i in range(n_nodes):
        r0 = node_r[i]
        c0 = node_c[i]
        a = lab[r0, c0]
        for k in range(8):
            r1 = r0 + dr[k]
            c1 = c0 + dc[k]
            if r1 < 0 or r1 >= h or c1 < 0 or c1 >= w or skel[r1, c1] == 0:
                continue
            b = lab[r1, c1]
            if b == a:
                continue
            step = 1.0 if dr[k] == 0 or dc[k] == 0 else 1.4142135623730951
            start = npth
            if b > 0:
                end, length, r_end, c_end = b, step, r1, c1
            elif visited[r1, c1]:
                continue
            else:
                end, length, npth, r_end, c_end = _walk_branch(
                    skel, lab, visited, path_r, path_c, npth, r0, c0, r1, c1, step
                )
            if end > 0:
                ea[ne] = a
                eb[ne] = end
                elen[ne] = length
                ps[ne] = start
                pe[ne] = npth
                ends[ne, 0] = r0
                ends[ne, 1] = c0
                ends[ne, 2] = r_end
                ends[ne, 3] = c_end
                ne += 1
    return (
        ea[:ne],
        eb[:ne],
        elen[:ne],
        ps[:ne],
        pe[:ne],
        path_r[:npth],
        path_c[:npth],
        ends[:ne],
    )


@jit
def march(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    r0: float,
    c0: float,
    ur: float,
    uc: float,
    max_len: float,
    gap: float,
    want: int,
) -> tuple[int, float]:
    """March a ray from cell ``(r0, c0)`` along unit ``(ur, uc)`` (cells) for ``max_len`` cells.

    Returns ``(code, distance)`` of the first cell with ``lab != 0`` (with ``want != 0``: the
    first with ``lab == want``; other labelled cells are crossed freely: a bottle is seen across
    the counter it stands on), or ``(0, -1)`` when the ray is blocked by an obstacle cell, by
    more than ``gap`` cells of unlabelled non-traversable travel, or leaves the map.
    """
    h, w = lab.shape
    t = 0.0
    crossed = 0.0
    step = 0.5
    while t <= max_len:
        r = int(math.floor(r0 + t * ur + 0.5))
        c = int(math.floor(c0 + t * uc + 0.5))
        if r < 0 or r >= h or c < 0 or c >= w:
            return 0, -1.0
        code = lab[r, c]
        if code != 0 and (want == 0 or code == want):
            return code, t
        if obst[r, c]:
            return 0, -1.0
        if trav[r, c] == 0 and code == 0:
            crossed += step
            if crossed > gap:
                return 0, -1.0
        t += step
    return 0, -1.0


@jit
def cast_fan(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    r0: float,
    c0: float,
    angles: npt.NDArray[np.float64],
    offsets: npt.NDArray[np.float64],
    max_len: float,
    gap: float,
) -> tuple[int, float]:
    """Nearest hit over rays at ``angles`` (rad, in the row/col plane: row = sin, col = cos);
    ties go to the smaller ``|offset|``. Returns ``(code, distance)`` or ``(0, -1)``."""
    best_code = 0
    best_d = 1e30
    best_off = 1e30
    for i in range(angles.shape[0]):
        code, d = march(
            lab, trav, obst, r0, c0, math.sin(angles[i]), math.cos(angles[i]), max_len, gap, 0
        )
        if code != 0:
            off = abs(offsets[i])
            if d < best_d - 1e-9 or (abs(d - best_d) <= 1e-9 and off < best_off):
                best_code = code
                best_d = d
                best_off = off
    if best_code == 0:
        return 0, -1.0
    return best_code, best_d


@jit
def sees_many(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    rs: npt.NDArray[np.int64],
    cs: npt.NDArray[np.int64],
    trs: npt.NDArray[np.int64],
    tcs: npt.NDArray[np.int64],
    want: int,
    gap: float,
) -> npt.NDArray[np.bool_]:
    """Per start cell: whether a ray towards its target cell reaches a ``lab == want`` cell."""
    n = rs.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        dr = float(trs[i] - rs[i])
        dc = float(tcs[i] - cs[i])
        d = math.sqrt(dr * dr + dc * dc)
        if d < 1e-9:
            out[i] = lab[rs[i], cs[i]] == want
            continue
        code, _ = march(
            lab, trav, obst, float(rs[i]), float(cs[i]), dr / d, dc / d, d + 1.0, gap, want
        )
        out[i] = code == want
    return out


@jit
def first_free_line(
    trav: npt.NDArray[np.uint8],
    r0: int,
    c0: int,
    rs: npt.NDArray[np.int64],
    cs: npt.NDArray[np.int64],
) -> int:
    """Index of the first candidate cell joined to ``(r0, c0)`` by a straight segment of
    traversable cells (the start cell excepted), or -1."""
    for i in range(rs.shape[0]):
        dr = float(rs[i] - r0)
        dc = float(cs[i] - c0)
        d = math.sqrt(dr * dr + dc * dc)
        n = int(math.ceil(d * 2.0))
        ok = True
        for k in range(1, n + 1):
            t = k / n
            r = int(math.floor(r0 + t * dr + 0.5))
            c = int(math.floor(c0 + t * dc + 0.5))
            if trav[r, c] == 0:
                ok = False
                break
        if ok:
            return i
    return -1
