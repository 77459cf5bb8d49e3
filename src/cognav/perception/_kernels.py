"""Numba kernels of the simulated detector's per-frame passes over the image.

Both replace several whole-image numpy passes (``find_objects`` plus a median per region;
a matrix product, a hash and a mask per structure pixel) by one compiled loop. They are
pure functions of their arguments.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from cognav.core.types import FloatArray, IntArray

_F = TypeVar("_F", bound=Callable[..., Any])


def _njit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


@_njit
def region_stats(
    labels: IntArray, depth: FloatArray, n_labels: int
) -> tuple[
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.float64],
]:
    """Per label ``1..n_labels`` of the int32 (H, W) ``labels`` (0 = none): pixel count,
    bounding box rows ``[r0, r1)`` and columns ``[c0, c1)``, and the median of its depths
    (float32 (H, W), metres) that are > 0 (nan where there is none). Arrays of length
    ``n_labels + 1``, indexed by label; a label with no pixel has count 0."""
    h, w = labels.shape
    n = n_labels + 1
    count = np.zeros(n, dtype=np.int64)
    valid = np.zeros(n, dtype=np.int64)
    r0 = np.full(n, h, dtype=np.int64)
    r1 = np.zeros(n, dtype=np.int64)
    c0 = np.full(n, w, dtype=np.int64)
    c1 = np.zeros(n, dtype=np.int64)
    # one pass over the frame; the labelled pixels with a depth are kept in scan order
    lab = np.empty(h * w, dtype=np.int32)
    val = np.empty(h * w, dtype=np.float32)
    m = 0
    for r in range(h):
        for c in range(w):
            k = labels[r, c]
            if k <= 0 or k > n_labels:
                continue
            count[k] += 1
            if r < r0[k]:
                r0[k] = r
            r1[k] = r + 1  # rows come in order
            if c < c0[k]:
                c0[k] = c
            if c + 1 > c1[k]:
                c1[k] = c + 1
            d = depth[r, c]
            if d > 0.0:
                valid[k] += 1
                lab[m] = k
                val[m] = d
                m += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for k in range(n):
        start[k + 1] = start[k] + valid[k]
    fill = start[:-1].copy()
    values = np.empty(start[n], dtype=np.float32)
    for i in range(m):  # grouped by label (a counting sort)
        k = lab[i]
        values[fill[k]] = val[i]
        fill[k] += 1
    median = np.full(n, np.nan, dtype=np.float64)
    for k in range(1, n):
        if valid[k] > 0:
            median[k] = np.median(values[start[k] : start[k + 1]])
    return count, r0, r1, c0, c1, median


@_njit
def id_max(ids: IntArray) -> int:
    """The largest value of an integer (H, W) buffer, in one pass (0 for an empty one)."""
    h, w = ids.shape
    if h == 0 or w == 0:
        return 0
    best = ids[0, 0]
    for r in range(h):
        for c in range(w):
            if ids[r, c] > best:
                best = ids[r, c]
    return int(best)


_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_LOW21 = np.uint64((1 << 21) - 1)


@_njit
def _mix(x: np.uint64) -> np.uint64:
    x = x ^ (x >> np.uint64(30))
    x = x * _M1
    x = x ^ (x >> np.uint64(27))
    x = x * _M2
    return x ^ (x >> np.uint64(31))


@_njit
def structure_anchors(
    sub_ids: IntArray,
    sub_depth: FloatArray,
    rays: FloatArray,
    axes: FloatArray,
    centre: FloatArray,
    inv_patch: float,
    base: np.uint64,
    threshold: np.uint64,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], int]:
    """The structure pixels of a sampled grid that fall in a hallucination anchor.

    ``sub_ids`` / ``sub_depth`` (gh, gw): the sampled instance buffer and depth (m); a
    structure pixel has id <= 0 and depth > 0. ``rays`` (gh * gw, 3) float32: camera-frame
    rays of the grid, row-major; ``axes`` (3, 3) float32 camera axes in the world;
    ``centre`` (3,) float32 camera centre (m). Each structure pixel's world point is cut into
    cubes of ``1 / inv_patch`` m; the cube ``(ix, iy, iz)`` is an anchor when
    ``mix(mix(key ^ base) ^ GOLDEN) >> 11 < threshold`` (``key`` packs the indices modulo
    2^21, 21 bits each). Returns the flat grid indices (N,) and cubes (N, 3) int64 of the
    anchored pixels, and the number of structure pixels."""
    gh, gw = sub_ids.shape
    flat = np.empty(gh * gw, dtype=np.int64)
    cells = np.empty((gh * gw, 3), dtype=np.int64)
    n = 0
    structure = 0
    inv = np.float32(inv_patch)
    for v in range(gh):
        for u in range(gw):
            d = sub_depth[v, u]
            if sub_ids[v, u] > 0 or not d > 0.0:
                continue
            structure += 1
            i = v * gw + u
            x, y, z = rays[i, 0], rays[i, 1], rays[i, 2]
            # world point = centre + d * (ray in world axes), cut into cubes (no allocation
            # per pixel: scalars only)
            i0 = np.int64(
                np.floor((centre[0] + d * (x * axes[0, 0] + y * axes[1, 0] + z * axes[2, 0])) * inv)
            )
            i1 = np.int64(
                np.floor((centre[1] + d * (x * axes[0, 1] + y * axes[1, 1] + z * axes[2, 1])) * inv)
            )
            i2 = np.int64(
                np.floor((centre[2] + d * (x * axes[0, 2] + y * axes[1, 2] + z * axes[2, 2])) * inv)
            )
            key = (
                (np.uint64(i0) & _LOW21)
                | ((np.uint64(i1) & _LOW21) << np.uint64(21))
                | ((np.uint64(i2) & _LOW21) << np.uint64(42))
            )
            hashed = _mix(_mix(key ^ base) ^ _GOLDEN)
            if (hashed >> np.uint64(11)) < threshold:
                flat[n] = i
                cells[n, 0] = i0
                cells[n, 1] = i1
                cells[n, 2] = i2
                n += 1
    return flat[:n], cells[:n], structure
