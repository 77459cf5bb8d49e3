"""The landmark build's numba kernels, all ``numba.njit(cache=True)``, on (h, w) crop rasters
in cells: skimage's Zhang-Suen thinning (:func:`zhang_suen`), node pixels and their clusters
(:func:`node_clusters`), skeleton branch tracing (:func:`trace_edges`), ray marching for
targets and line of sight (:func:`march`, :func:`cast_fan`, :func:`sees_many`), straight
traversable segments (:func:`first_free_line`), lengths along a split path
(:func:`split_lengths`) and searches over the edge-cell index (:func:`cells_in_box`,
:func:`find_cell`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

__all__ = [
    "ZS_CLASSES",
    "cast_fan",
    "cells_in_box",
    "find_cell",
    "first_free_line",
    "jit",
    "march",
    "node_clusters",
    "sees_many",
    "split_lengths",
    "trace_edges",
    "visible_views",
    "zhang_suen",
]

_F = TypeVar("_F", bound=Callable[..., Any])


def jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


def _jit_helper(fn: _F) -> _F:
    """:func:`jit` without numba's reference counting, for helpers that the kernels call per
    ray or per heap operation and that allocate nothing (with it, each call costs an atomic
    increment and decrement per array argument)."""
    njit: Any = numba.njit  # the stubs do not know the flag
    return cast(_F, njit(cache=True, _nrt=False)(fn))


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


@_jit_helper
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
        out[i] = _sees(lab, trav, obst, rs[i], cs[i], trs[i], tcs[i], want, gap)
    return out


@_jit_helper
def _sees(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    r: int,
    c: int,
    tr: int,
    tc: int,
    want: int,
    gap: float,
) -> bool:
    """Whether a ray from cell ``(r, c)`` towards ``(tr, tc)`` reaches a ``lab == want``
    cell (:func:`sees_many` for one start cell)."""
    dr = float(tr - r)
    dc = float(tc - c)
    d = math.sqrt(dr * dr + dc * dc)
    if d < 1e-9:
        return bool(lab[r, c] == want)
    code, _ = march(lab, trav, obst, float(r), float(c), dr / d, dc / d, d + 1.0, gap, want)
    return bool(code == want)


@jit
def visible_views(
    pts: npt.NDArray[np.int64],
    dist: npt.NDArray[np.float64],
    near: npt.NDArray[np.int64],
    fp: npt.NDArray[np.int64],
    vmin: float,
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    want: int,
    gap: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """The view candidates among (N, 2) cells ``pts`` whose footprint distance ``dist``
    (cells; ``inf`` beyond the query's bound) is finite and at least ``vmin`` and that see
    their nearest footprint cell ``fp[near]`` (:func:`sees_many` with ``want``, ``gap``):
    (M, 2) cells and (M,) distances, in order."""
    n = pts.shape[0]
    out = np.empty((n, 2), np.int64)
    out_d = np.empty(n, np.float64)
    m = 0
    for i in range(n):
        d = dist[i]
        if not (math.isfinite(d) and d >= vmin):
            continue
        j = near[i]
        if _sees(lab, trav, obst, pts[i, 0], pts[i, 1], fp[j, 0], fp[j, 1], want, gap):
            out[m, 0] = pts[i, 0]
            out[m, 1] = pts[i, 1]
            out_d[m] = d
            m += 1
    return out[:m].copy(), out_d[:m].copy()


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


@jit
def split_lengths(
    path: npt.NDArray[np.int64], ra: int, ca: int, rb: int, cb: int, k: int
) -> tuple[float, float]:
    """``(cum[k + 1], cum[-1])`` of ``step_lengths`` of the cells ``(ra, ca)``, the (K, 2)
    ``path`` and ``(rb, cb)``: the Euclidean length (cells) from the first cell to path cell
    ``k`` and to the last cell, summed step by step in order as ``np.cumsum`` does (the same
    float64 differences and ``hypot``)."""
    n = path.shape[0]
    pr = float(ra)
    pc = float(ca)
    s = 0.0
    at = 0.0
    for i in range(n + 1):
        if i < n:
            r = float(path[i, 0])
            c = float(path[i, 1])
        else:
            r = float(rb)
            c = float(cb)
        s += math.hypot(r - pr, c - pc)
        if i == k:
            at = s
        pr = r
        pc = c
    return at, s


@jit
def cells_in_box(
    cells: npt.NDArray[np.int64],
    valid: npt.NDArray[np.bool_],
    trav: npt.NDArray[np.uint8],
    r0: int,
    r1: int,
    c0: int,
    c1: int,
) -> npt.NDArray[np.int64]:
    """The (N, 2) ``cells`` with ``valid`` set that are traversable (``trav`` (h, w)) and lie
    in rows ``r0:r1``, columns ``c0:c1``, in their order; (M, 2) int64."""
    n = cells.shape[0]
    out = np.empty((n, 2), np.int64)
    m = 0
    for j in range(n):
        if valid[j]:
            r = cells[j, 0]
            c = cells[j, 1]
            if r0 <= r < r1 and c0 <= c < c1 and trav[r, c]:
                out[m, 0] = r
                out[m, 1] = c
                m += 1
    return out[:m].copy()


@jit
def find_cell(cells: npt.NDArray[np.int64], valid: npt.NDArray[np.bool_], r: int, c: int) -> int:
    """Index of the first of the (N, 2) ``cells`` with ``valid`` set that equals ``(r, c)``,
    or -1."""
    for j in range(cells.shape[0]):
        if valid[j] and cells[j, 0] == r and cells[j, 1] == c:
            return j
    return -1


# ------------------------------------------------------- first reached end (skimage's MCP)
#
# ``MCP_Geometric(costs, fully_connected=True).find_costs([start], ends, find_all_ends=False)``
# and its ``traceback``, step for step: the same Dijkstra front over Fortran-order flat indices
# with the eight offsets in skimage's order, and a copy of skimage's FastUpdateBinaryHeap
# (a tournament tree over the values in its last level, grown and shrunk by whole levels), so
# that ties pop in the same order and the same end and path come out.

_INF = np.inf


@_jit_helper
def _heap_update_one(values: npt.NDArray[np.float64], levels: int, i: int) -> None:
    if i % 2 == 0:
        i -= 1
    for _level in range(levels, 1, -1):
        ii = (i - 1) // 2
        if values[i] < values[i + 1]:
            values[ii] = values[i]
        else:
            values[ii] = values[i + 1]
        i = ii if ii % 2 else ii - 1


@jit
def _heap_resize(
    values: npt.NDArray[np.float64],
    refs: npt.NDArray[np.int64],
    levels: int,
    new_levels: int,
    count: int,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    number = 1 << new_levels
    nv = np.full(2 * number, _INF)
    nr = np.full(number, -1, np.int64)
    if count:
        i1 = (1 << new_levels) - 1
        i2 = (1 << levels) - 1
        n = min(1 << new_levels, 1 << levels)
        for i in range(n):
            nv[i1 + i] = values[i2 + i]
        for i in range(n):
            nr[i] = refs[i]
    for level in range(new_levels, 1, -1):
        i0 = (1 << level) - 1
        for i in range(i0, i0 + i0 + 1, 2):
            ii = (i - 1) // 2
            if nv[i] < nv[i + 1]:
                nv[ii] = nv[i]
            else:
                nv[ii] = nv[i + 1]
    return nv, nr


@jit
def mcp_first_end(
    trav: npt.NDArray[np.uint8], r0: int, c0: int, ends: npt.NDArray[np.uint8]
) -> tuple[int, float, npt.NDArray[np.int64]]:  # pragma: no cover - numba
    """Cheapest 8-connected path over the traversable cells of ``trav`` (cost 1 per metre of
    travel; the start ``(r0, c0)`` counts as traversable) from the start to the first cell
    with ``ends`` set that the front reaches: ``(flat C-order index of that cell, its path
    cost in cells, (K, 2) path cells from start to end)``, or ``(-1, inf, empty)`` when no
    end is reachable. What skimage's ``MCP_Geometric`` gives for the same arguments."""
    h, w = trav.shape
    size = h * w
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    olen = np.empty(8, np.float64)
    for i in range(8):
        olen[i] = math.sqrt(float(dr[i] * dr[i] + dc[i] * dc[i]))
    cum = np.full(size, _INF)
    tb = np.full(size, -2, np.int64)
    # heap state
    min_levels = 7  # initial capacity 128
    levels = min_levels
    count = 0
    values = np.full(2 * (1 << levels), _INF)
    refs = np.full(1 << levels, -1, np.int64)
    crossref = np.full(size, -1, np.int64)
    start = r0 + c0 * h
    tb[start] = -1
    # push_fast(0, start)
    i = ((1 << levels) - 1) + count
    values[i] = 0.0
    refs[count] = start
    crossref[start] = count
    count += 1
    _heap_update_one(values, levels, i)
    hit = -1
    for _it in range(size):
        if count == 0:
            break
        # pop_fast
        i = 1
        for _level in range(1, levels):
            i = i * 2 + 1 if values[i] <= values[i + 1] else (i + 1) * 2 + 1
        if not values[i] <= values[i + 1]:
            i += 1
        lead = (1 << levels) - 1
        ir = i - lead
        cumcost = values[i]
        index = refs[ir]
        # _remove(i)
        i2 = lead + count - 1
        r2 = count - 1
        crossref[refs[r2]] = ir
        crossref[refs[ir]] = -1
        values[i] = values[i2]
        refs[ir] = refs[r2]
        values[i2] = _INF
        count -= 1
        if levels > min_levels and count < (1 << (levels - 2)):
            values, refs = _heap_resize(values, refs, levels, levels - 1, count)
            levels -= 1
        else:
            _heap_update_one(values, levels, i)
            _heap_update_one(values, levels, i2)
        cum[index] = cumcost
        r = index % h
        c = index // h
        if ends[r, c]:
            hit = index
            break
        cost = 1.0 if (trav[r, c] or index == start) else _INF
        for k in range(8):
            nr_ = r + dr[k]
            nc_ = c + dc[k]
            if nr_ < 0 or nr_ >= h or nc_ < 0 or nc_ >= w:
                continue
            new_index = nr_ + nc_ * h
            if cum[new_index] != _INF:
                continue
            new_cost = 1.0 if (trav[nr_, nc_] or new_index == start) else _INF
            if new_cost < 0 or new_cost == _INF:
                continue
            new_cumcost = cumcost + olen[k] * 0.5 * (cost + new_cost)
            if new_cumcost != _INF:
                # push_if_lower_fast(new_cumcost, new_index)
                pushed = True
                jr = crossref[new_index]
                if jr != -1:
                    j = (1 << levels) - 1 + jr
                    if values[j] > new_cumcost:
                        values[j] = new_cumcost
                        _heap_update_one(values, levels, j)
                    else:
                        pushed = False
                else:
                    if count >= (1 << levels):
                        values, refs = _heap_resize(values, refs, levels, levels + 1, count)
                        levels += 1
                    j = ((1 << levels) - 1) + count
                    values[j] = new_cumcost
                    refs[count] = new_index
                    crossref[new_index] = count
                    count += 1
                    _heap_update_one(values, levels, j)
                if pushed:
                    tb[new_index] = k
    if hit < 0:
        return -1, _INF, np.zeros((0, 2), np.int64)
    # traceback from the end to the start
    n = 1
    f = hit
    while tb[f] != -1:
        k = tb[f]
        f -= dr[k] + dc[k] * h
        n += 1
    path = np.empty((n, 2), np.int64)
    f = hit
    m = n - 1
    path[m, 0] = f % h
    path[m, 1] = f // h
    while tb[f] != -1:
        k = tb[f]
        f -= dr[k] + dc[k] * h
        m -= 1
        path[m, 0] = f % h
        path[m, 1] = f // h
    return (hit % h) * w + hit // h, cum[hit], path


#: Zhang-Suen removal classes of :func:`skimage.morphology.skeletonize` per 8-neighbourhood
#: code ``NW + 2 N + 4 NE + 8 E + 16 SE + 32 S + 64 SW + 128 W`` of a set pixel (256 digits:
#: 0 kept, 1 removed in the first sub-pass, 2 in the second, 3 in both); checked against
#: skimage in ``tests/test_landmarks.py``.
ZS_CLASSES: npt.NDArray[np.uint8] = np.frombuffer(
    (
        b"0001001300311013000000002020303300000000300000000000000020003022"
        b"0000000000000000000000000000000020000000200020003000000030003020"
        b"0031001300000001000000000000000131000000000000002000000000000000"
        b"2313001300000001000000000000000023010001000000003301000022002000"
    ),
    np.uint8,
) - np.uint8(ord("0"))


@_jit_helper
def _zs_code(img: npt.NDArray[np.uint8], r: int, c: int) -> int:
    """The 8-neighbourhood code (bit order of :data:`ZS_CLASSES`) of pixel ``(r, c)`` of the
    zero-padded (h + 2, w + 2) 0/1 ``img`` (``1 <= r <= h``, ``1 <= c <= w``)."""
    return (
        int(img[r - 1, c - 1])
        + 2 * int(img[r - 1, c])
        + 4 * int(img[r - 1, c + 1])
        + 8 * int(img[r, c + 1])
        + 16 * int(img[r + 1, c + 1])
        + 32 * int(img[r + 1, c])
        + 64 * int(img[r + 1, c - 1])
        + 128 * int(img[r, c - 1])
    )


@jit
def zhang_suen(mask: npt.NDArray[np.bool_], lut: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """:func:`skimage.morphology.skeletonize` (Zhang-Suen thinning) of an (h, w) bool mask,
    pixel for pixel: (h, w) bool. ``lut`` is :data:`ZS_CLASSES`.

    The passes are skimage's (the mask zero-padded by one pixel; each sub-pass decides every
    set pixel on the image as it was before the sub-pass; pairs of sub-passes repeat until
    a pair removes nothing), but a sub-pass visits only the candidates: the set pixels that
    have an unset neighbour (one with all eight set has code 255, class 0, and is never
    removed), kept in a list that drops each removed pixel and gains its set neighbours."""
    h, w = mask.shape
    img = np.zeros((h + 2, w + 2), np.uint8)
    for r in range(h):
        for c in range(w):
            if mask[r, c]:
                img[r + 1, c + 1] = 1
    n_max = h * w + 1
    cand_r = np.empty(n_max, np.int64)
    cand_c = np.empty(n_max, np.int64)
    rem_r = np.empty(n_max, np.int64)
    rem_c = np.empty(n_max, np.int64)
    listed = np.zeros((h + 2, w + 2), np.uint8)
    n = 0
    for r in range(1, h + 1):
        for c in range(1, w + 1):
            if img[r, c] and _zs_code(img, r, c) != 255:
                cand_r[n] = r
                cand_c[n] = c
                listed[r, c] = 1
                n += 1
    removed_any = True
    while removed_any:
        removed_any = False
        for sub in range(2):
            want = 1 if sub == 0 else 2
            n_rem = 0
            m = 0
            # Decide on the image before the sub-pass; the kept candidates are compacted.
            for i in range(n):
                r = cand_r[i]
                c = cand_c[i]
                k = lut[_zs_code(img, r, c)]
                if k == 3 or k == want:
                    rem_r[n_rem] = r
                    rem_c[n_rem] = c
                    n_rem += 1
                else:
                    cand_r[m] = r
                    cand_c[m] = c
                    m += 1
            n = m
            if n_rem == 0:
                continue
            removed_any = True
            for j in range(n_rem):
                img[rem_r[j], rem_c[j]] = 0
                listed[rem_r[j], rem_c[j]] = 0
            for j in range(n_rem):
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        r = rem_r[j] + dr
                        c = rem_c[j] + dc
                        if img[r, c] and not listed[r, c]:
                            listed[r, c] = 1
                            cand_r[n] = r
                            cand_c[n] = c
                            n += 1
    out = np.zeros((h, w), np.bool_)
    for r in range(h):
        for c in range(w):
            out[r, c] = img[r + 1, c + 1] != 0
    return out


@jit
def node_clusters(
    skel: npt.NDArray[np.bool_],
) -> tuple[
    npt.NDArray[np.int32], int, npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]
]:
    """The node pixels of an (h, w) bool skeleton and their 8-connected clusters.

    Node pixels are the skeleton pixels with a number of 8-neighbours on the skeleton other
    than two, plus the first pixel (in row-major order) of each 8-connected skeleton
    component that has none (a pure loop). Returns ``(lab, n, nr, nc, first)``: (h, w)
    int32 cluster labels ``1..n`` numbered in row-major order of the clusters' first pixels
    as ``ndimage.label`` numbers them (0 off the node pixels), the (P,) node pixels ``nr,
    nc`` in row-major order, and per cluster (n,) the index into ``nr/nc`` of its pixel
    nearest to the cluster's mean (the first such pixel on ties), the mean summed in
    row-major order as ``np.bincount`` sums it."""
    h, w = skel.shape
    node = np.zeros((h, w), np.bool_)
    n_skel = 0
    for r in range(h):
        for c in range(w):
            if not skel[r, c]:
                continue
            n_skel += 1
            deg = 0
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    r2 = r + dr
                    c2 = c + dc
                    if (dr or dc) and 0 <= r2 < h and 0 <= c2 < w and skel[r2, c2]:
                        deg += 1
            node[r, c] = deg != 2
    # Skeleton components without a node pixel get their first pixel as one.
    seen = np.zeros((h, w), np.bool_)
    stack = np.empty(n_skel + 1, np.int64)
    for r in range(h):
        for c in range(w):
            if not skel[r, c] or seen[r, c]:
                continue
            seen[r, c] = True
            stack[0] = r * w + c
            top = 1
            found = False
            while top:
                top -= 1
                r1 = stack[top] // w
                c1 = stack[top] % w
                if node[r1, c1]:
                    found = True
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        r2 = r1 + dr
                        c2 = c1 + dc
                        if 0 <= r2 < h and 0 <= c2 < w and skel[r2, c2] and not seen[r2, c2]:
                            seen[r2, c2] = True
                            stack[top] = r2 * w + c2
                            top += 1
            if not found:
                node[r, c] = True
    lab = np.zeros((h, w), np.int32)
    n_lab = 0
    n_node = 0
    for r in range(h):
        for c in range(w):
            if not node[r, c]:
                continue
            n_node += 1
            if lab[r, c]:
                continue
            n_lab += 1
            lab[r, c] = n_lab
            stack[0] = r * w + c
            top = 1
            while top:
                top -= 1
                r1 = stack[top] // w
                c1 = stack[top] % w
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        r2 = r1 + dr
                        c2 = c1 + dc
                        if 0 <= r2 < h and 0 <= c2 < w and node[r2, c2] and not lab[r2, c2]:
                            lab[r2, c2] = n_lab
                            stack[top] = r2 * w + c2
                            top += 1
    nr = np.empty(n_node, np.int64)
    nc = np.empty(n_node, np.int64)
    cnt = np.zeros(n_lab + 1, np.float64)
    sr = np.zeros(n_lab + 1, np.float64)
    sc = np.zeros(n_lab + 1, np.float64)
    j = 0
    for r in range(h):
        for c in range(w):
            if node[r, c]:
                nr[j] = r
                nc[j] = c
                lb = lab[r, c]
                cnt[lb] += 1.0
                sr[lb] += r
                sc[lb] += c
                j += 1
    first = np.full(n_lab, -1, np.int64)
    best = np.empty(n_lab, np.float64)
    for i in range(n_node):
        lb = lab[nr[i], nc[i]]
        mr = sr[lb] / max(cnt[lb], 1.0)
        mc = sc[lb] / max(cnt[lb], 1.0)
        dd = (nr[i] - mr) ** 2 + (nc[i] - mc) ** 2
        if first[lb - 1] < 0 or dd < best[lb - 1]:
            first[lb - 1] = i
            best[lb - 1] = dd
    return lab, n_lab, nr, nc, first
