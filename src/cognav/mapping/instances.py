"""3-D object instances fused over time from per-frame detections (ConceptGraphs style).

Each :class:`~cognav.core.types.Detection` of a frame is back-projected with the depth image
(:func:`cognav.core.geometry.backproject`, every ``stride``-th pixel), cut above the floor
(``floor_height``: a mask's edge on the floor), voxelised at :data:`VOXEL_SIZE` (5 cm) in the
world frame, denoised with DBSCAN (scikit-learn, on the voxel centres, with distances along
the viewing ray shrunk so that a surface seen at a grazing angle stays whole; only the
largest cluster is kept, which drops a mask that bleeds onto a far wall) and matched against
the instances already in the map.

Voxels are kept as sorted, unique ``int64`` *packed keys*: the integer voxel index
``(i, j, k) = floor((x, y, z) / VOXEL_SIZE)`` with each component offset by ``2**20`` and
packed into 21 bits (:func:`pack_voxels` / :func:`unpack_voxels`), so set operations are
``np.searchsorted`` / ``np.union1d`` on flat arrays. Indices must lie in
``[-2**20 + 4, 2**20 - 4)`` (about ±52 km at 5 cm), which :func:`voxel_keys` checks.

Matching (:meth:`InstanceStore.integrate`). For a new detection ``D`` and an instance ``I``

* semantic agreement ``sem(D, I)`` in [0, 1]: 1 for the same label, else the configured
  similarity of the two labels (:attr:`InstanceConfig.similar_labels`, default 0);
* geometric overlap ``overlap(D, I)``: the larger of the voxel overlap
  (:func:`voxel_overlap`: the fraction of the *smaller* of the two voxel sets that lies
  within ``overlap_dilation`` voxels, chessboard distance, default 1, of the other set — a
  1-voxel tolerance for depth quantisation and sparse sampling) and, for agreeing labels,
  ``box_weight * sem *`` the box overlap (:func:`box_overlap`: intersection of the two
  bounding boxes over the smaller box), which joins views of different faces of one object
  (a box seen from its front and from its side shares little surface but one volume);
* labels that do not agree at all (``sem = 0``) use the *exact* voxel overlap (no
  dilation, no box term): a book lying on a table or a cup on a shelf touches it within one
  voxel almost everywhere, yet shares few voxels with it, while the same surface seen again
  under a confused label shares most of them;
* similarity ``overlap + semantic_weight * sem``; ``D`` merges into the most similar
  instance if the similarity reaches ``match_threshold``. With the defaults (weight 0.45,
  threshold 0.75) the same label needs an overlap of 0.3, different labels an overlap of
  0.75 (the detection then still adds a vote for its own label).

A detection whose best overlap lies between ``ambiguous_overlap`` (0.1) and what its label
pair needs, or whose box lies within ``ambiguous_gap_m`` (0.2 m) of an instance with an
agreeing label (two disjoint parts of one object, e.g. a chair's front and back seen from
opposite sides, which no overlap measure can join), is *ambiguous*: a
:class:`SameInstanceJudge` (the reasoning layer's VLM, via the scene graph's refiner)
decides if one is set; otherwise (or when it has no opinion) it becomes a new instance, or
with ``merge_same_label`` it joins an ambiguous instance of the same winning label. Merging
unions the voxels (at most ``max_voxels`` per instance: the bottom-k of a fixed hash of the
keys, so the kept set does not depend on the order of merges), adds the label votes and
appends the :class:`Sighting`. Instances that grew into each other are merged by
:meth:`InstanceStore.merge_overlapping` (run every ``merge_every`` integrations over the
instances touched since the last run); the lower id survives and
:meth:`InstanceStore.resolve` maps a merged-away id to its survivor.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar, Protocol, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
from pydantic import Field, field_validator

from cognav.core.config import Config, FieldProblem, key_path
from cognav.core.frames import GridFrame
from cognav.core.geometry import backproject, camera_axes, camera_centre
from cognav.core.types import Camera, Detection, FloatArray, Pose
from cognav.mapping.support import HANGING_SHARE, beneath_share

__all__ = [
    "VIEW_SEPARATION_M",
    "VOXEL_SIZE",
    "InstanceConfig",
    "InstanceStore",
    "Int64Array",
    "Look",
    "MapInstance",
    "SameInstanceJudge",
    "Sighting",
    "pack_voxels",
    "unpack_voxels",
    "union_keys",
    "box_overlap",
    "voxel_keys",
    "voxel_overlap",
    "voxel_set",
]

Int64Array = npt.NDArray[np.int64]
Float64Array = npt.NDArray[np.float64]

#: Edge of one voxel, metres (the occupancy map's cell size).
VOXEL_SIZE = 0.05

_BITS = 21
_OFFSET = 1 << (_BITS - 1)
_FIELD = (1 << _BITS) - 1
_LIMIT = _OFFSET - 4  # keep room for neighbour offsets without carrying into the next field
_SHIFT_I = 2 * _BITS
_SHIFT_J = _BITS
_HASH_MULT = np.uint64(0x9E3779B97F4A7C15)
#: DBSCAN runs once per frame on all detections; detection ``n`` is shifted by ``n`` times
#: this many eps units along x so that no neighbourhood ever spans two detections.
_BATCH_SHIFT = 1.0e4

_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


# ----------------------------------------------------------------------------- voxel keys


def pack_voxels(ijk: npt.ArrayLike) -> Int64Array:
    """Pack integer voxel indices (N, 3) into (N,) int64 keys.

    Key order is lexicographic in ``(i, j, k)``; neighbour ``(i + a, j + b, k + c)`` has key
    ``key + (a << 42) + (b << 21) + c``.

    Raises:
        ValueError: if an index lies outside ``[-2**20 + 4, 2**20 - 4)``.
    """
    a = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
    if a.size and (int(a.min()) < -_LIMIT or int(a.max()) >= _LIMIT):
        raise ValueError(f"voxel index out of the packable range ±{_LIMIT}")
    out: Int64Array = (
        ((a[:, 0] + _OFFSET) << _SHIFT_I) | ((a[:, 1] + _OFFSET) << _SHIFT_J) | (a[:, 2] + _OFFSET)
    )
    return out


def unpack_voxels(keys: npt.ArrayLike) -> Int64Array:
    """Unpack int64 keys (N,) into integer voxel indices (N, 3); inverse of :func:`pack_voxels`."""
    k = np.asarray(keys, dtype=np.int64).reshape(-1)
    out = np.empty((k.shape[0], 3), dtype=np.int64)
    out[:, 0] = ((k >> _SHIFT_I) & _FIELD) - _OFFSET
    out[:, 1] = ((k >> _SHIFT_J) & _FIELD) - _OFFSET
    out[:, 2] = (k & _FIELD) - _OFFSET
    return out


def _key_delta(a: int, b: int, c: int) -> int:
    return (a << _SHIFT_I) + (b << _SHIFT_J) + c


def voxel_indices(points: npt.ArrayLike, voxel_size: float = VOXEL_SIZE) -> Int64Array:
    """Integer voxel indices (N, 3) int64 of world points (N, 3) in metres: ``floor(p / size)``.

    Raises:
        ValueError: for points outside the packable range or a non-positive voxel size.
    """
    if not voxel_size > 0:
        raise ValueError(f"voxel_size must be > 0, got {voxel_size}")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    idx = np.floor(p / voxel_size)
    if idx.size and (float(np.abs(idx).max()) >= _LIMIT or not np.isfinite(idx).all()):
        raise ValueError(f"points outside the packable range ±{_LIMIT * voxel_size:.0f} m")
    return idx.astype(np.int64)


def voxel_set(points: npt.ArrayLike, voxel_size: float = VOXEL_SIZE) -> Int64Array:
    """The distinct voxels (M, 3) int64, in key (lexicographic) order, holding world points
    (N, 3) m: ``unpack_voxels(voxel_keys(points, voxel_size))`` in one numba pass
    (:func:`_voxel_set`) when every index is packable, else that (which raises).

    Raises:
        ValueError: as :func:`voxel_keys`.
    """
    if not voxel_size > 0:
        raise ValueError(f"voxel_size must be > 0, got {voxel_size}")
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    out, ok = _voxel_set(p, float(voxel_size))
    if not ok:
        return unpack_voxels(np.unique(pack_voxels(voxel_indices(p, voxel_size))))
    return out


@_jit
def _voxel_set(
    p: Float64Array, voxel_size: float
) -> tuple[Int64Array, bool]:  # pragma: no cover - numba
    """:func:`voxel_set` of the (N, 3) float64 points ``p``: ``floor(p / voxel_size)``,
    packed, sorted, deduplicated and unpacked; ``(empty, False)`` when an index is not finite
    or outside the packable range."""
    n = p.shape[0]
    keys = np.empty(n, np.int64)
    for i in range(n):
        key = 0
        for a in range(3):
            f = np.floor(p[i, a] / voxel_size)
            if not (abs(f) < _LIMIT):
                return np.empty((0, 3), np.int64), False
            key = (key << _BITS) | (int(f) + _OFFSET)
        keys[i] = key
    keys.sort()
    m = 0
    for i in range(n):
        if i == 0 or keys[i] != keys[i - 1]:
            keys[m] = keys[i]
            m += 1
    out = np.empty((m, 3), np.int64)
    for i in range(m):
        k = keys[i]
        out[i, 0] = ((k >> _SHIFT_I) & _FIELD) - _OFFSET
        out[i, 1] = ((k >> _SHIFT_J) & _FIELD) - _OFFSET
        out[i, 2] = (k & _FIELD) - _OFFSET
    return out, True


def voxel_keys(points: npt.ArrayLike, voxel_size: float = VOXEL_SIZE) -> Int64Array:
    """Sorted unique packed keys (M,) int64 of the voxels containing world points (N, 3) m."""
    return np.unique(pack_voxels(voxel_indices(points, voxel_size)))


@functools.lru_cache(maxsize=8)
def _offsets(radius: int) -> Int64Array:
    """Key deltas of the chessboard neighbourhood of ``radius`` voxels, 0 first (cached,
    read-only)."""
    deltas = [0]
    rng = range(-radius, radius + 1)
    deltas += [_key_delta(a, b, c) for a in rng for b in rng for c in rng if (a, b, c) != (0, 0, 0)]
    out = np.asarray(deltas, dtype=np.int64)
    out.flags.writeable = False
    return out


def _contains(sorted_keys: Int64Array, query: Int64Array) -> npt.NDArray[np.bool_]:
    """Membership of ``query`` keys in the sorted unique array ``sorted_keys``."""
    if sorted_keys.size == 0:
        return np.zeros(query.shape, dtype=np.bool_)
    pos = np.searchsorted(sorted_keys, query)
    np.minimum(pos, sorted_keys.size - 1, out=pos)
    hit: npt.NDArray[np.bool_] = sorted_keys[pos] == query
    return hit


def _near_mask(query: Int64Array, target: Int64Array, dilation: int) -> npt.NDArray[np.bool_]:
    """Which ``query`` keys lie within ``dilation`` voxels (chessboard) of a ``target`` key."""
    if dilation <= 0 or target.size == 0:
        return _contains(target, query)
    out: npt.NDArray[np.bool_] = _near_kernel(
        np.ascontiguousarray(query, dtype=np.int64),
        np.ascontiguousarray(target, dtype=np.int64),
        _offsets(dilation),
    )
    return out


@_jit
def _near_kernel(
    query: Int64Array, target: Int64Array, deltas: Int64Array
) -> npt.NDArray[np.bool_]:  # pragma: no cover - numba
    """Per query key: is ``key + d`` in the sorted unique ``target`` for some delta ``d``
    (binary searches, stopping at the first hit)."""
    n = target.shape[0]
    out = np.zeros(query.shape[0], dtype=np.bool_)
    for i in range(query.shape[0]):
        q = query[i]
        for d in deltas:
            v = q + d
            p = np.searchsorted(target, v)
            if p < n and target[p] == v:
                out[i] = True
                break
    return out


def voxel_overlap(
    a: Int64Array,
    b: Int64Array,
    dilation: int = 1,
    a_ijk: Int64Array | None = None,
    b_ijk: Int64Array | None = None,
) -> float:
    """Overlap in [0, 1] of two sorted unique key sets: the fraction of the smaller set's
    voxels within ``dilation`` voxels (chessboard distance) of the other set.

    Symmetric in its arguments. ``a_ijk``/``b_ijk`` (unpacked indices, optional) only speed
    it up: voxels of the smaller set outside the other's bounding box (grown by
    ``dilation``) are counted as misses without a lookup.
    """
    if a.size == 0 or b.size == 0:
        return 0.0
    if a.size <= b.size:
        small, big, s_ijk, g_ijk = a, b, a_ijk, b_ijk
    else:
        small, big, s_ijk, g_ijk = b, a, b_ijk, a_ijk
    if s_ijk is None:
        s_ijk = unpack_voxels(small)
    if g_ijk is None:
        g_ijk = unpack_voxels(big)
    lo = g_ijk.min(axis=0) - dilation
    hi = g_ijk.max(axis=0) + dilation
    inside = np.all((s_ijk >= lo) & (s_ijk <= hi), axis=1)
    cand = small[inside]
    if cand.size == 0:
        return 0.0
    n_near = int(np.count_nonzero(_near_mask(cand, big, dilation)))
    return n_near / small.size


def box_overlap(lo_a: Int64Array, hi_a: Int64Array, lo_b: Int64Array, hi_b: Int64Array) -> float:
    """Overlap in [0, 1] of two inclusive integer voxel boxes: the volume of their
    intersection over the volume of the smaller box (1 when one contains the other)."""
    inter = np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b) + 1
    if bool(np.any(inter <= 0)):
        return 0.0
    va = float(np.prod(hi_a - lo_a + 1))
    vb = float(np.prod(hi_b - lo_b + 1))
    return float(np.prod(inter)) / min(va, vb)


@_jit
def _grid_pairs(
    x: Float64Array,
    ci: Int64Array,
    order: Int64Array,
    skeys: Int64Array,
    n1: int,
    n2: int,
    r2: float,
    at: Int64Array,
    start: Int64Array,
    nbr: Int64Array,
    count: bool,
) -> None:  # pragma: no cover - numba
    """For every point ``i`` and every ``j`` within ``sqrt(r2)`` (in ``order``'s order
    through the 27 cells around ``i``'s): with ``count``, count (``at[i] += 1``), else
    store ``nbr[at[i]] = j`` and advance ``at[i]``."""
    for i in range(x.shape[0]):
        a0 = ci[i, 0]
        a1 = ci[i, 1]
        a2 = ci[i, 2]
        for d0 in range(-1, 2):
            for d1 in range(-1, 2):
                base = ((a0 + d0) * n1 + (a1 + d1)) * n2 + a2
                lo = np.searchsorted(skeys, base - 1)
                hi = np.searchsorted(skeys, base + 1, side="right")
                for t in range(lo, hi):
                    j = order[t]
                    e0 = x[i, 0] - x[j, 0]
                    e1 = x[i, 1] - x[j, 1]
                    e2 = x[i, 2] - x[j, 2]
                    if e0 * e0 + e1 * e1 + e2 * e2 <= r2:
                        if count:
                            at[i] += 1
                        else:
                            nbr[at[i]] = j
                            at[i] += 1


@_jit
def _dbscan_grid(
    x: Float64Array, eps: float, min_samples: int
) -> npt.NDArray[np.intp]:  # pragma: no cover - numba
    """DBSCAN labels of the (N, 3) points ``x``: neighbours within ``eps`` (itself included,
    squared distances summed per axis in order and compared with ``eps * eps``, as
    scikit-learn's ball tree does) found through a grid of cells a hair larger than ``eps``
    (a neighbour lies in one of the 27 cells around a point's own), then scikit-learn's
    cluster expansion (``dbscan_inner``): clusters numbered in order of their lowest core
    point, each expanded depth-first before the next, so a border point reachable from
    several clusters goes to the first. Labels do not depend on neighbour order."""
    n = x.shape[0]
    labels = np.full(n, -1, dtype=np.intp)
    if n == 0:
        return labels
    cell = eps * (1.0 + 1e-9)
    lo0 = x[0, 0]
    lo1 = x[0, 1]
    lo2 = x[0, 2]
    for i in range(1, n):
        lo0 = min(lo0, x[i, 0])
        lo1 = min(lo1, x[i, 1])
        lo2 = min(lo2, x[i, 2])
    ci = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        ci[i, 0] = int(math.floor((x[i, 0] - lo0) / cell)) + 1
        ci[i, 1] = int(math.floor((x[i, 1] - lo1) / cell)) + 1
        ci[i, 2] = int(math.floor((x[i, 2] - lo2) / cell)) + 1
    n1 = ci[:, 1].max() + 2
    n2 = ci[:, 2].max() + 2
    keys = (ci[:, 0] * n1 + ci[:, 1]) * n2 + ci[:, 2]
    order = np.argsort(keys, kind="mergesort")
    skeys = keys[order]
    r2 = eps * eps
    counts = np.zeros(n, dtype=np.int64)
    start = np.zeros(n + 1, dtype=np.int64)
    _grid_pairs(x, ci, order, skeys, n1, n2, r2, counts, start, counts, True)
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    nbr = np.empty(start[n], dtype=np.int64)
    fill = start[:n].copy()
    _grid_pairs(x, ci, order, skeys, n1, n2, r2, fill, start, nbr, False)
    core = counts >= min_samples
    stack = np.empty(n, dtype=np.int64)
    label_num = 0
    for i0 in range(n):
        if labels[i0] != -1 or not core[i0]:
            continue
        top = 0
        i = i0
        while True:
            if labels[i] == -1:
                labels[i] = label_num
                if core[i]:
                    for t in range(start[i], start[i + 1]):
                        v = nbr[t]
                        if labels[v] == -1:
                            if top == stack.shape[0]:
                                grown = np.empty(2 * top, dtype=np.int64)
                                grown[:top] = stack
                                stack = grown
                            stack[top] = v
                            top += 1
            if top == 0:
                break
            top -= 1
            i = stack[top]
        label_num += 1
    return labels


def _dbscan_reference(x: Float64Array, eps: float, min_samples: int) -> npt.NDArray[np.intp]:
    """``DBSCAN(eps, min_samples, algorithm="ball_tree").fit_predict(x)`` (scikit-learn);
    what :func:`_dbscan_labels` computes, kept for the tests (scikit-learn is imported
    here only: importing it costs about a second in every evaluation worker)."""
    from sklearn.cluster import DBSCAN

    out: npt.NDArray[np.intp] = DBSCAN(
        eps=eps, min_samples=min_samples, algorithm="ball_tree"
    ).fit_predict(x)
    return out


def _dbscan_labels(x: Float64Array, eps: float, min_samples: int) -> npt.NDArray[np.intp]:
    """``DBSCAN(eps, min_samples, algorithm="ball_tree").fit_predict(x)``, the same labels
    from a numba kernel (:func:`_dbscan_grid`: a cell grid instead of the ball tree, and
    scikit-learn's cluster expansion)."""
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, 3)
    out: npt.NDArray[np.intp] = _dbscan_grid(x, float(eps), int(min_samples))
    return out


@_jit
def _merge_unique(a: Int64Array, b: Int64Array) -> Int64Array:  # pragma: no cover - numba
    """The sorted unique union of two ascending int64 arrays (a merge); an empty array when
    either input is not ascending (the caller then falls back to ``np.union1d``)."""
    na = a.shape[0]
    nb = b.shape[0]
    for i in range(1, na):
        if a[i] < a[i - 1]:
            return np.empty(0, dtype=np.int64)
    for i in range(1, nb):
        if b[i] < b[i - 1]:
            return np.empty(0, dtype=np.int64)
    out = np.empty(na + nb, dtype=np.int64)
    i = 0
    j = 0
    m = 0
    while i < na or j < nb:
        if j >= nb or (i < na and a[i] <= b[j]):
            v = a[i]
            i += 1
        else:
            v = b[j]
            j += 1
        if m == 0 or out[m - 1] != v:
            out[m] = v
            m += 1
    return out[:m].copy()


def union_keys(a: Int64Array, b: Int64Array) -> Int64Array:
    """``np.union1d(a, b)`` of two int64 key arrays: a merge when both are sorted (as voxel
    sets are), else ``np.union1d``."""
    if a.size == 0 or b.size == 0:
        return np.union1d(a, b)
    out: Int64Array = _merge_unique(
        np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64)
    )
    if out.size == 0:
        return np.union1d(a, b)
    return out


def _cap_keys(keys: Int64Array, max_voxels: int) -> Int64Array:
    """At most ``max_voxels`` keys: the ones with the smallest fixed hash (a bottom-k sketch,
    so capping is independent of the order in which sets were merged). Sorted."""
    if keys.size <= max_voxels:
        return keys
    h = keys.view(np.uint64) * _HASH_MULT
    keep = np.argpartition(h, max_voxels - 1)[:max_voxels]
    return np.sort(keys[keep])


# ----------------------------------------------------------------------------- instances


@dataclass(frozen=True)
class Sighting:
    """One detection fused into an instance: ``step``, agent pose ``(x, y)`` m and ``yaw``
    rad, camera ``tilt`` rad, the detector's ``label`` and ``score``, ``pixels`` (mask area
    in pixels) and ``depth_m`` (median z-depth of the fused points, metres; for
    :meth:`InstanceStore.add_points` their median horizontal distance). ``beneath``: the
    share of the mask's lower edge below which the same surface continues downwards
    (:func:`cognav.mapping.support.beneath_share`), ``None`` when not judged (the label was
    not asked for, or too little of the edge could be seen)."""

    step: int
    x: float
    y: float
    yaw: float
    tilt: float
    label: str
    score: float
    pixels: int
    depth_m: float
    beneath: float | None = None


@dataclass(frozen=True)
class Look:
    """One frame in which an instance was in view (:mod:`cognav.mapping.visibility`):
    ``step``, ``area_px`` (its seen voxels' image area, pixels) and ``scores``, label -> the
    best score of the frame's detections whose masks touched it (empty: the detector saw
    nothing there)."""

    step: int
    area_px: float
    scores: Mapping[str, float]


#: Two viewpoints closer than this (m) and within 30° of bearing from an instance are one
#: view (:meth:`MapInstance.distinct_viewpoints`; ``policy.view_separation_m`` and the
#: prompt's view counts use the same value).
VIEW_SEPARATION_M = 0.5


@dataclass(eq=False)
class MapInstance:
    """A 3-D object instance in the agent's map.

    ``id`` >= 1, stable over an episode (a merge keeps the lower id). ``voxels`` sorted
    unique int64 packed keys (:func:`pack_voxels`) of ``voxel_size``-metre voxels.
    ``label_votes`` sums the detection scores per label, ``label_counts`` counts detections
    per label; ``sightings`` lists every fused detection in step order (the evidence that
    candidate verification reads); ``looks`` the frames in which it was in view, in step
    order, where the map was asked to record them (:class:`Look`; empty otherwise).
    Derived geometry (bounding box, centroid) is cached and refreshed by :meth:`set_voxels`;
    do not assign ``voxels`` directly.
    """

    id: int
    voxels: Int64Array
    label_votes: dict[str, float] = field(default_factory=dict)
    label_counts: dict[str, int] = field(default_factory=dict)
    sightings: list[Sighting] = field(default_factory=list)
    looks: list[Look] = field(default_factory=list)
    first_step: int = 0
    last_step: int = 0
    voxel_size: float = VOXEL_SIZE
    _ijk: Int64Array = field(init=False, repr=False)
    _lo: Int64Array = field(init=False, repr=False)
    _hi: Int64Array = field(init=False, repr=False)
    _cols: Int64Array | None = field(init=False, repr=False, default=None)
    _depth: float | None = field(init=False, repr=False, default=None)
    _bounds: tuple[int, int, int, int, int, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.set_voxels(self.voxels)

    def set_voxels(self, keys: Int64Array) -> None:
        """Replace the voxel set (sorted unique int64 keys, non-empty) and refresh caches."""
        if keys.size == 0:
            raise ValueError(f"instance {self.id}: empty voxel set")
        self.voxels = np.ascontiguousarray(keys, dtype=np.int64)
        self._ijk = unpack_voxels(self.voxels)
        self._lo = self._ijk.min(axis=0)
        self._hi = self._ijk.max(axis=0)
        self._cols = None
        self._depth = None
        lo, hi = self._lo.tolist(), self._hi.tolist()
        self._bounds = (lo[0], lo[1], lo[2], hi[0], hi[1], hi[2])

    # -- geometry
    @property
    def ijk(self) -> Int64Array:
        """Integer voxel indices (N, 3), read-only view."""
        return self._ijk

    @property
    def n_voxels(self) -> int:
        return int(self.voxels.size)

    def points(self) -> Float64Array:
        """World coordinates (N, 3) float64, metres, of the voxel centres."""
        out: Float64Array = (self._ijk.astype(np.float64) + 0.5) * self.voxel_size
        return out

    @property
    def index_bounds(self) -> tuple[Int64Array, Int64Array]:
        """Inclusive integer voxel index bounds ``(lo, hi)``, each (3,) int64."""
        return self._lo, self._hi

    @property
    def bounds(self) -> tuple[int, int, int, int, int, int]:
        """Inclusive integer voxel index bounds as Python ints ``(i0, j0, k0, i1, j1, k1)``."""
        return self._bounds

    @property
    def bbox_min(self) -> Float64Array:
        """(3,) float64 world metres: the lower corner of the voxels' bounding box."""
        out: Float64Array = self._lo.astype(np.float64) * self.voxel_size
        return out

    @property
    def bbox_max(self) -> Float64Array:
        """(3,) float64 world metres: the upper corner of the voxels' bounding box."""
        out: Float64Array = (self._hi.astype(np.float64) + 1.0) * self.voxel_size
        return out

    @property
    def centroid(self) -> Float64Array:
        """(3,) float64 world metres: mean of the voxel centres."""
        out: Float64Array = (self._ijk.mean(axis=0) + 0.5) * self.voxel_size
        return out

    def footprint_xy(self) -> Float64Array:
        """(K, 2) float64 world x/y (metres) of the centres of the occupied voxel columns."""
        out: Float64Array = (self.columns().astype(np.float64) + 0.5) * self.voxel_size
        return out

    def columns(self) -> Int64Array:
        """(K, 2) int64 unique ``(i, j)`` voxel-column indices, sorted (cached)."""
        if self._cols is None:
            col_keys = self.voxels >> _SHIFT_J  # sorted, since keys sort by (i, j, k)
            first = np.ones(col_keys.shape, dtype=np.bool_)
            first[1:] = col_keys[1:] != col_keys[:-1]
            self._cols = self._ijk[first, :2]
        return self._cols

    def depth_m(self) -> float:
        """Metres: how deep the footprint is, the span of its voxel columns' centres along
        their thinnest horizontal axis (the minor principal axis of their x/y; cached). A
        patch of wall maps about a voxel deep; a chair, a bed or a toilet seen from eye
        height shows its seat, mattress or bowl from above and maps a good part of its
        depth. 0.0 for fewer than three columns."""
        if self._depth is None:
            xy = self.footprint_xy()
            if len(xy) < 3:
                self._depth = 0.0
            else:
                c = xy - xy.mean(axis=0)
                _, vec = np.linalg.eigh(c.T @ c)
                minor = c @ vec[:, 0]  # eigh: ascending eigenvalues
                self._depth = float(minor.max() - minor.min())
        return self._depth

    def footprint_cells(self, frame: GridFrame) -> tuple[Int64Array, Int64Array]:
        """Rows and cols of the ``frame`` cells under the instance's voxel columns, clipped to
        the grid (unique pairs, possibly empty)."""
        xy = self.footprint_xy()
        rows, cols = frame.world_to_cells(xy[:, 0], xy[:, 1])
        ok = (rows >= 0) & (rows < frame.shape[0]) & (cols >= 0) & (cols < frame.shape[1])
        # Unique (row, col) pairs in lexicographic order, as one sorted 1-D key set.
        width = int(frame.shape[1])
        keys = np.unique(rows[ok].astype(np.int64) * width + cols[ok].astype(np.int64))
        return keys // width, keys % width

    # -- semantics
    @property
    def label(self) -> str:
        """The label with the largest vote (ties broken by name, for determinism)."""
        if not self.label_votes:
            return "unknown"
        return max(self.label_votes.items(), key=lambda kv: (kv[1], kv[0]))[0]

    def label_share(self, label: str | None = None) -> float:
        """Vote share in [0, 1] of ``label`` (default: the winning label)."""
        total = sum(self.label_votes.values())
        if total <= 0:
            return 0.0
        return self.label_votes.get(self.label if label is None else label, 0.0) / total

    @property
    def score(self) -> float:
        """Mean detector score of the winning label's detections, in [0, 1]."""
        lab = self.label
        n = self.label_counts.get(lab, 0)
        return self.label_votes.get(lab, 0.0) / n if n else 0.0

    def best_score(self, label: str) -> float:
        """The highest detector score among the detections labelled ``label`` (0 when
        there are none)."""
        return max((s.score for s in self.sightings if s.label == label), default=0.0)

    def hanging(self, label: str, share: float = HANGING_SHARE) -> tuple[int, int]:
        """``(hanging, judged)``: of this instance's detections labelled ``label`` whose
        lower edge was judged (``Sighting.beneath`` not ``None``), how many hang on a
        surface that continues beneath them (``beneath >= share``), and how many were
        judged."""
        judged = [s.beneath for s in self.sightings if s.label == label and s.beneath is not None]
        return sum(1 for b in judged if b >= share), len(judged)

    @property
    def detection_count(self) -> int:
        """Number of detections fused into this instance."""
        return len(self.sightings)

    @property
    def viewpoints(self) -> Float64Array:
        """(N, 3) float64 ``(x, y, yaw)`` of the agent at each sighting (metres, radians)."""
        if not self.sightings:
            return np.zeros((0, 3), dtype=np.float64)
        return np.array([(s.x, s.y, s.yaw) for s in self.sightings], dtype=np.float64)

    def distinct_viewpoints(
        self,
        min_separation_m: float = VIEW_SEPARATION_M,
        min_angle_rad: float = math.radians(30.0),
    ) -> Float64Array:
        """The viewpoints (K, 3) ``(x, y, yaw)`` that differ from every earlier kept one.

        Two viewpoints count as the same view when they lie within ``min_separation_m`` of
        each other *and* their bearings from the instance's centroid differ by less than
        ``min_angle_rad``. Kept greedily in sighting order.
        """
        vps = self.viewpoints
        if vps.shape[0] == 0:
            return vps
        c = self.centroid
        bearing = np.arctan2(vps[:, 1] - c[1], vps[:, 0] - c[0])
        kept: list[int] = []
        for i in range(vps.shape[0]):
            same = False
            for j in kept:
                close = math.hypot(vps[i, 0] - vps[j, 0], vps[i, 1] - vps[j, 1]) < min_separation_m
                dang = abs((bearing[i] - bearing[j] + math.pi) % (2 * math.pi) - math.pi)
                if close and dang < min_angle_rad:
                    same = True
                    break
            if not same:
                kept.append(i)
        out: Float64Array = vps[kept]
        return out

    def absorb(self, other: MapInstance, max_voxels: int) -> None:
        """Merge ``other``'s voxels (capped at ``max_voxels``), votes, counts and sightings."""
        self.set_voxels(_cap_keys(union_keys(self.voxels, other.voxels), max_voxels))
        for lab, v in other.label_votes.items():
            self.label_votes[lab] = self.label_votes.get(lab, 0.0) + v
        for lab, n in other.label_counts.items():
            self.label_counts[lab] = self.label_counts.get(lab, 0) + n
        self.sightings = sorted(self.sightings + other.sightings, key=lambda s: s.step)
        self.looks = _merge_looks(self.looks, other.looks)
        self.first_step = min(self.first_step, other.first_step)
        self.last_step = max(self.last_step, other.last_step)

    def blank_looks(self, label: str, below: float) -> int:
        """How many looks (:attr:`looks`, one per step) had no detection of ``label`` on the
        instance scored ``below`` or higher: frames in which it was in view and the detector
        did not take it for a ``label``."""
        return sum(1 for lk in self.looks if lk.scores.get(label, 0.0) < below)

    def describe_short(self) -> str:
        """``"chair#3"``."""
        return f"{self.label}#{self.id}"


def _merge_looks(a: list[Look], b: list[Look]) -> list[Look]:
    """The looks of two merged instances, one per step (a step both had: the larger area and
    each label's best score), in step order."""
    by_step: dict[int, Look] = {lk.step: lk for lk in a}
    for lk in b:
        old = by_step.get(lk.step)
        if old is None:
            by_step[lk.step] = lk
            continue
        scores = dict(old.scores)
        for lab, sc in lk.scores.items():
            scores[lab] = max(scores.get(lab, 0.0), sc)
        by_step[lk.step] = Look(lk.step, max(old.area_px, lk.area_px), scores)
    return [by_step[k] for k in sorted(by_step)]


class SameInstanceJudge(Protocol):
    """Decides ambiguous merges (the scene graph's refiner satisfies it).

    ``same_instance(a, b)``: True to merge, False to keep apart, None for no opinion (the
    geometric decision — keep apart — stands). ``b`` may be a candidate built from one
    detection that is not (yet) in the store; its ``id`` is the one it will get.
    """

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None: ...


def _label_pairs(value: object) -> object:
    """``similar_labels`` keys given as ``"a|b"`` strings (YAML) -> ``("a", "b")`` tuples."""
    if not isinstance(value, Mapping):
        return value
    out: dict[object, object] = {}
    for key, v in value.items():
        if isinstance(key, str):
            a, sep, b = key.partition("|")
            if not sep or not a.strip() or not b.strip() or "|" in b:
                raise FieldProblem(key_path(key), f"a label pair is written 'a|b' (got {key!r})")
            key = (a.strip(), b.strip())
        out[key] = v
    return out


class InstanceConfig(Config):
    """Fusion settings (lengths in metres, counts in voxels unless stated).

    ``stride``: back-project every ``stride``-th pixel in u and v; masks with fewer than
    ``min_points`` samples at that stride are re-sampled at stride 1. ``floor_height``:
    points below it are dropped (the floor under a mask's edge). ``dbscan_eps``: DBSCAN
    radius, grown to ``dbscan_spacing_factor`` times the expected sample spacing
    ``stride * depth / fx`` at the detection's median depth, with distances along the
    viewing ray scaled by ``dbscan_radial_scale`` (so the radius along the ray is
    ``eps / dbscan_radial_scale``, 0.4 m by default); ``dbscan_min_samples`` counts voxels.
    ``min_voxels``: smallest accepted denoised detection. ``min_score``: detections scored
    below it are not fused (0.7 since configs/sweep_min_score22.yaml, with the hanging
    judgement and the planner's fix of sessions 21-22: 76.0 % SR on the 200 training
    episodes against 73.5 % at 0.75 and 74.0 % at 0.8. Before: 0.8, with ``policy.confirm_score``
    0.9 then, 0.85 since configs/sweep_thresholds.yaml, where 0.8 won again: the winner of
    configs/sweep_noisy2.yaml on the training houses after the detector's calibration step
    E, SR 72 % against 56-60 % for the other rows; 0.7 won configs/sweep_cognav.yaml before
    it).

    ``merge_same_label``: an ambiguous pair (see the module docstring) with no judge, or
    one the judge has no opinion on, is merged when both winning labels are the same,
    rather than kept apart: the failure analysis found a toilet mapped as two instances
    0.25 m apart, one from a far sighting and one from up close, neither with the views to
    be confirmed (Shelbyville 0002, training set).

    ``similar_labels`` maps label pairs to their agreement in [0, 1]: from Python with
    ``(a, b)`` tuple keys, from YAML with ``"a|b"`` string keys (stored as tuples).

    Raises:
        ConfigError: naming the field (``instances.<field>``), for a bad value or key.
    """

    _section: ClassVar[str] = "instances"

    voxel_size: float = Field(default=VOXEL_SIZE, gt=0)
    stride: int = Field(default=4, ge=1)
    min_points: int = 40
    min_score: float = Field(default=0.7, ge=0, le=1)
    floor_height: float = 0.03
    dbscan_eps: float = Field(default=0.1, gt=0)
    dbscan_spacing_factor: float = 2.0
    dbscan_radial_scale: float = Field(default=0.25, gt=0, le=1)
    dbscan_min_samples: int = Field(default=3, ge=1)
    min_voxels: int = 3
    overlap_dilation: int = Field(default=1, ge=0, le=3)
    box_weight: float = Field(default=1.0, ge=0, le=1)
    semantic_weight: float = Field(default=0.45, ge=0)
    match_threshold: float = Field(default=0.75, gt=0)
    ambiguous_overlap: float = Field(default=0.1, ge=0, le=1)
    #: Agreeing labels with boxes this close (metres) are ambiguous too (a chair seen from
    #: its front and its back leaves two disjoint parts); only asked when there is a judge.
    ambiguous_gap_m: float = Field(default=0.2, ge=0)
    #: Semantic agreement in [0, 1] of pairs of different labels (either order).
    similar_labels: Mapping[tuple[str, str], Annotated[float, Field(ge=0, le=1)]] = Field(
        default_factory=dict
    )
    max_voxels: int = Field(default=12000, ge=1)
    #: Run :meth:`InstanceStore.merge_overlapping` every this many integrations (0 = never).
    merge_every: int = Field(default=5, ge=0)
    merge_same_label: bool = False

    _pairs = field_validator("similar_labels", mode="before")(_label_pairs)

    def semantic(self, a: str, b: str) -> float:
        """Semantic agreement of two labels in [0, 1]."""
        if a == b:
            return 1.0
        return float(self.similar_labels.get((a, b), self.similar_labels.get((b, a), 0.0)))

    def required_overlap(self, a: str, b: str) -> float:
        """The overlap a detection labelled ``a`` needs to merge into an instance ``b``."""
        return self.match_threshold - self.semantic_weight * self.semantic(a, b)


@dataclass
class _Candidate:
    """A denoised detection ready to fuse."""

    keys: Int64Array
    label: str
    score: float
    sighting: Sighting


class InstanceStore:
    """The agent's 3-D instances, ids from 1, with fusion of new detections.

    ``judge``: decides ambiguous merges (None: keep apart). Iterating yields the live
    instances in id order.
    """

    def __init__(
        self, config: InstanceConfig | None = None, judge: SameInstanceJudge | None = None
    ) -> None:
        self.config = config or InstanceConfig()
        self.judge = judge
        self._instances: dict[int, MapInstance] = {}
        self._alias: dict[int, int] = {}
        self._next_id = 1
        self._calls = 0
        self._dirty: set[int] = set()
        self._judged: dict[tuple[int, int], bool] = {}
        #: ``(kept, removed)`` id pairs of every merge so far, in order.
        self.merges: list[tuple[int, int]] = []

    # -- container protocol
    def __len__(self) -> int:
        return len(self._instances)

    def __iter__(self) -> Iterator[MapInstance]:
        return iter(sorted(self._instances.values(), key=lambda i: i.id))

    def __contains__(self, instance_id: object) -> bool:
        return instance_id in self._instances

    def __getitem__(self, instance_id: int) -> MapInstance:
        return self._instances[self.resolve(instance_id)]

    @property
    def ids(self) -> list[int]:
        """Live instance ids, ascending."""
        return sorted(self._instances)

    def get(self, instance_id: int) -> MapInstance | None:
        """The live instance with this id (following merges), or None."""
        return self._instances.get(self.resolve(instance_id))

    def resolve(self, instance_id: int) -> int:
        """The live id an id now stands for (itself unless it was merged away)."""
        seen = 0
        while instance_id in self._alias and seen < 10_000:
            instance_id = self._alias[instance_id]
            seen += 1
        return instance_id

    def reset(self) -> None:
        """Forget every instance and id (a new episode); keeps the config and the judge."""
        self._instances.clear()
        self._alias.clear()
        self._next_id = 1
        self._calls = 0
        self._dirty.clear()
        self._judged.clear()
        self.merges.clear()

    # -- fusion
    def integrate(
        self,
        detections: Sequence[Detection],
        depth: FloatArray,
        camera: Camera,
        pose: Pose,
        tilt: float,
        step: int,
        beneath: Collection[str] = (),
    ) -> list[int]:
        """Fuse one frame's detections; return the ids created or updated (ascending).

        ``depth`` (H, W) float32 z-depth in metres (0 = no reading), seen by ``camera`` from
        ``pose`` with tilt ``tilt`` (radians, + up); every detection's mask is (H, W).
        Detections labelled in ``beneath`` get their lower edge judged
        (:func:`~cognav.mapping.support.beneath_share`, in ``Sighting.beneath``).
        """
        cfg = self.config
        centre = camera_centre(pose, camera)
        forward = camera_axes(pose.yaw, tilt)[0]
        vox_list: list[Int64Array] = []
        origins: list[Float64Array] = []
        metas: list[tuple[str, float, Sighting, float]] = []
        for det in detections:
            if det.score < cfg.min_score:
                continue
            pixels = int(np.count_nonzero(det.mask))
            if pixels == 0:
                continue
            stride = cfg.stride
            if pixels < cfg.min_points * stride * stride:
                stride = max(1, int(math.sqrt(pixels / cfg.min_points)))
            pts = backproject(depth, camera, pose, tilt, mask=det.mask, stride=stride)
            pts = pts[pts[:, 2] >= cfg.floor_height]
            if pts.shape[0] == 0:
                continue
            d_med = float(np.median((pts.astype(np.float64) - centre) @ forward))
            ijk = voxel_set(pts, cfg.voxel_size)
            sighting = Sighting(
                step=step,
                x=pose.x,
                y=pose.y,
                yaw=pose.yaw,
                tilt=tilt,
                label=det.label,
                score=float(det.score),
                pixels=pixels,
                depth_m=d_med,
                beneath=(
                    beneath_share(det.mask, depth, camera, pose, tilt)
                    if det.label in beneath
                    else None
                ),
            )
            spacing = stride * d_med / camera.fx
            eps = max(cfg.dbscan_eps, cfg.dbscan_spacing_factor * spacing)
            vox_list.append(ijk)
            origins.append(centre)
            metas.append((det.label, float(det.score), sighting, eps))
        kept = self._denoise(vox_list, [m[3] for m in metas], origins)
        touched: set[int] = set()
        for keys, (label, score, sighting, _eps) in zip(kept, metas, strict=True):
            if keys.size < cfg.min_voxels:
                continue
            touched.add(self._fuse(_Candidate(keys, label, score, sighting)))
        return self._finish(touched)

    def add_points(
        self,
        points: npt.ArrayLike,
        label: str,
        score: float,
        pose: Pose,
        step: int,
        tilt: float = 0.0,
        pixels: int = 0,
        camera_height: float = Camera().height_m,
    ) -> int | None:
        """Fuse one detection given directly as world points (N, 3) metres, seen from a
        camera at ``(pose.x, pose.y, camera_height)``.

        The same pipeline as :meth:`integrate` after back-projection (floor cut, voxels,
        DBSCAN with ``dbscan_eps``, matching, periodic merge). Returns the id it went to, or
        None if nothing survived the denoising.
        """
        cfg = self.config
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[pts[:, 2] >= cfg.floor_height]
        if pts.shape[0] == 0:
            return None
        ijk = voxel_set(pts, cfg.voxel_size)
        d_med = float(np.median(np.hypot(pts[:, 0] - pose.x, pts[:, 1] - pose.y)))
        sighting = Sighting(
            step, pose.x, pose.y, pose.yaw, tilt, label, float(score), pixels, d_med
        )
        origin = np.array([pose.x, pose.y, camera_height], dtype=np.float64)
        (keys,) = self._denoise([ijk], [cfg.dbscan_eps], [origin])
        if keys.size < cfg.min_voxels:
            return None
        iid = self._fuse(_Candidate(keys, label, float(score), sighting))
        self._finish({iid})
        return self.resolve(iid)

    def _finish(self, touched: set[int]) -> list[int]:
        cfg = self.config
        self._dirty |= touched
        self._calls += 1
        if cfg.merge_every and self._calls % cfg.merge_every == 0:
            self.merge_overlapping(sorted(self._dirty))
            self._dirty.clear()
        return sorted({self.resolve(i) for i in touched} & set(self._instances))

    def _denoise(
        self, vox_list: list[Int64Array], eps: list[float], origins: list[Float64Array]
    ) -> list[Int64Array]:
        """Largest DBSCAN cluster of each detection's voxels (packed keys, sorted).

        Distances are anisotropic: the component along the detection's mean viewing ray
        (from its camera ``origin``, metres) is scaled by ``dbscan_radial_scale``, so the
        sparse rows of a surface seen at a grazing angle (a table top: rows far apart in
        depth, close side by side) stay one cluster while a jump in depth onto a far wall
        still separates. One DBSCAN call serves the whole frame: each detection's voxel
        centres are measured in units of its own eps (DBSCAN's radius 1 is that eps) and
        detection ``n`` is shifted by ``n * _BATCH_SHIFT`` along x, far beyond any
        detection's extent, so no neighbourhood spans two detections.
        """
        cfg = self.config
        out: list[Int64Array] = [np.zeros(0, dtype=np.int64) for _ in vox_list]
        blocks = []
        for n, (ijk, e, origin) in enumerate(zip(vox_list, eps, origins, strict=True)):
            if ijk.shape[0] == 0:
                continue
            rel = (ijk.astype(np.float64) + 0.5) * cfg.voxel_size - origin
            ray = rel.mean(axis=0)
            norm = float(np.linalg.norm(ray))
            if norm > 1e-9 and cfg.dbscan_radial_scale != 1.0:
                ray /= norm
                rel -= (1.0 - cfg.dbscan_radial_scale) * (rel @ ray)[:, None] * ray[None, :]
            rel -= rel.min(axis=0)
            rel /= e
            if float(rel.max()) >= _BATCH_SHIFT / 2:
                raise ValueError(f"a detection spans more than {_BATCH_SHIFT / 2 * e:.0f} m")
            rel[:, 0] += n * _BATCH_SHIFT
            blocks.append(rel)
        if not blocks:
            return out
        labels = _dbscan_labels(np.concatenate(blocks), 1.0 + 1e-6, cfg.dbscan_min_samples)
        start = 0
        for n, ijk in enumerate(vox_list):
            m = ijk.shape[0]
            if m == 0:
                continue
            lab = labels[start : start + m]
            start += m
            good = lab >= 0
            if not good.any():
                continue
            counts = np.bincount(lab[good])
            best = int(np.argmax(counts))
            out[n] = np.sort(pack_voxels(ijk[lab == best]))
        return out

    def _search_grow(self) -> int:
        """Voxels by which boxes are grown when looking for match candidates."""
        cfg = self.config
        gap_vox = int(math.ceil(cfg.ambiguous_gap_m / cfg.voxel_size - 1e-9))
        asks = self.judge is not None or cfg.merge_same_label
        return max(cfg.overlap_dilation, gap_vox if asks else 0)

    def _box_gap(self, lo: Int64Array, hi: Int64Array, inst: MapInstance) -> float:
        """Euclidean gap in metres between an index box and an instance's box (0 if they
        meet or overlap)."""
        ilo, ihi = inst.index_bounds
        d = np.maximum(0, np.maximum(ilo - hi, lo - ihi) - 1)
        return float(np.sqrt(np.sum(d.astype(np.float64) ** 2))) * self.config.voxel_size

    def _is_ambiguous(self, ov: float, need: float, semantic: float, gap: float) -> bool:
        """An ambiguous merge candidate: overlap in [ambiguous_overlap, need), or labels
        that agree (semantic > 0) with boxes within ``ambiguous_gap_m`` of each other."""
        cfg = self.config
        if ov >= need:
            return False
        return ov >= cfg.ambiguous_overlap or (semantic > 0 and gap <= cfg.ambiguous_gap_m)

    def _candidates(self, lo: Int64Array, hi: Int64Array) -> list[MapInstance]:
        """Instances whose index bounding box, grown by :meth:`_search_grow`, meets
        ``[lo, hi]``."""
        d = self._search_grow()
        a0, b0, c0 = (int(v) - d for v in lo)
        a1, b1, c1 = (int(v) + d for v in hi)
        found = []
        for inst in self._instances.values():
            i0, j0, k0, i1, j1, k1 = inst.bounds
            if i0 <= a1 and a0 <= i1 and j0 <= b1 and b0 <= j1 and k0 <= c1 and c0 <= k1:
                found.append(inst)
        return found

    def _fuse(self, cand: _Candidate) -> int:
        """Merge a denoised detection into its best match or add it; return the id."""
        cfg = self.config
        ijk = unpack_voxels(cand.keys)
        lo, hi = ijk.min(axis=0), ijk.max(axis=0)
        best: tuple[float, MapInstance] | None = None
        ambiguous: list[tuple[float, MapInstance]] = []
        for inst in self._candidates(lo, hi):
            sem = cfg.semantic(cand.label, inst.label)
            ov = self._overlap(cand.keys, ijk, lo, hi, inst, sem)
            need = cfg.required_overlap(cand.label, inst.label)
            sim = ov + cfg.semantic_weight * sem
            if ov >= need and (best is None or sim > best[0]):
                best = (sim, inst)
            elif self._is_ambiguous(ov, need, sem, self._box_gap(lo, hi, inst)):
                ambiguous.append((ov, inst))
        if best is not None:
            target = best[1]
            self._add_to(target, cand)
            return target.id
        new = self._new_instance(cand)
        if self.judge is not None or cfg.merge_same_label:
            for _ov, inst in sorted(ambiguous, key=lambda t: (-t[0], t[1].id)):
                if self._same(inst, new):
                    self._add_to(inst, cand)
                    return inst.id
        self._instances[new.id] = new
        self._next_id += 1
        return new.id

    def _new_instance(self, cand: _Candidate) -> MapInstance:
        """A fresh instance from a candidate (id reserved, not yet stored)."""
        return MapInstance(
            id=self._next_id,
            voxels=_cap_keys(cand.keys, self.config.max_voxels),
            label_votes={cand.label: cand.score},
            label_counts={cand.label: 1},
            sightings=[cand.sighting],
            first_step=cand.sighting.step,
            last_step=cand.sighting.step,
            voxel_size=self.config.voxel_size,
        )

    def _add_to(self, inst: MapInstance, cand: _Candidate) -> None:
        inst.set_voxels(_cap_keys(union_keys(inst.voxels, cand.keys), self.config.max_voxels))
        inst.label_votes[cand.label] = inst.label_votes.get(cand.label, 0.0) + cand.score
        inst.label_counts[cand.label] = inst.label_counts.get(cand.label, 0) + 1
        inst.sightings.append(cand.sighting)
        if cand.sighting.step < inst.last_step:
            inst.sightings.sort(key=lambda s: s.step)
        inst.first_step = min(inst.first_step, cand.sighting.step)
        inst.last_step = max(inst.last_step, cand.sighting.step)

    # -- post-merge
    def _overlap(
        self,
        keys: Int64Array,
        ijk: Int64Array,
        lo: Int64Array,
        hi: Int64Array,
        inst: MapInstance,
        semantic: float,
    ) -> float:
        """The geometric overlap used for matching: the larger of :func:`voxel_overlap` and
        ``box_weight * semantic *`` :func:`box_overlap`; labels that do not agree at all
        (semantic 0) use the exact voxel overlap (no dilation)."""
        cfg = self.config
        dilation = cfg.overlap_dilation if semantic > 0 else 0
        ov = voxel_overlap(keys, inst.voxels, dilation, ijk, inst.ijk)
        if semantic > 0 and cfg.box_weight > 0:
            ilo, ihi = inst.index_bounds
            ov = max(ov, cfg.box_weight * semantic * box_overlap(lo, hi, ilo, ihi))
        return ov

    def pair_overlap(self, a: MapInstance, b: MapInstance) -> float:
        """The geometric overlap of two instances as used for merging (see the module
        docstring), with the semantic agreement of their winning labels."""
        lo, hi = a.index_bounds
        return self._overlap(a.voxels, a.ijk, lo, hi, b, self.config.semantic(a.label, b.label))

    def should_merge(self, a: MapInstance, b: MapInstance) -> bool | None:
        """True to merge, False to keep apart, None when ambiguous (overlap between
        ``ambiguous_overlap`` and what the two winning labels need, or agreeing labels
        within ``ambiguous_gap_m``)."""
        cfg = self.config
        ov = self.pair_overlap(a, b)
        need = min(cfg.required_overlap(a.label, b.label), cfg.required_overlap(b.label, a.label))
        if ov >= need:
            return True
        lo, hi = a.index_bounds
        if self._is_ambiguous(ov, need, cfg.semantic(a.label, b.label), self._box_gap(lo, hi, b)):
            return None
        return False

    def _same(self, a: MapInstance, b: MapInstance) -> bool:
        """An ambiguous pair's verdict: the judge's, and where there is none (no judge, or
        no opinion) with ``merge_same_label``, whether their winning labels are the same."""
        answer = None if self.judge is None else self.judge.same_instance(a, b)
        if answer is None and self.config.merge_same_label:
            return a.label == b.label
        return answer is True

    def merge_overlapping(self, ids: Sequence[int] | None = None) -> list[tuple[int, int]]:
        """Merge instances that grew into each other; return the ``(kept, removed)`` pairs.

        Each instance in ``ids`` (default: all) is tested against every instance whose
        bounding box it meets; a merged survivor is re-tested until nothing changes. An
        ambiguous pair goes to the ``judge`` once (its answer is remembered).
        """
        queue = sorted({self.resolve(i) for i in (self.ids if ids is None else ids)})
        done: list[tuple[int, int]] = []
        while queue:
            iid = queue.pop(0)
            inst = self._instances.get(iid)
            if inst is None:
                continue
            lo, hi = inst.index_bounds
            for other in sorted(self._candidates(lo, hi), key=lambda i: i.id):
                if other.id == inst.id:
                    continue
                decision = self.should_merge(inst, other)
                if decision is None and (self.judge is not None or self.config.merge_same_label):
                    key = (min(inst.id, other.id), max(inst.id, other.id))
                    if key not in self._judged:
                        self._judged[key] = self._same(inst, other)
                    decision = self._judged[key]
                if decision:
                    keep, drop = (inst, other) if inst.id < other.id else (other, inst)
                    keep.absorb(drop, self.config.max_voxels)
                    del self._instances[drop.id]
                    self._alias[drop.id] = keep.id
                    self._dirty.discard(drop.id)
                    done.append((keep.id, drop.id))
                    queue.insert(0, keep.id)
                    break
        self.merges.extend(done)
        return done

    # -- queries
    def near(self, x: float, y: float, radius: float) -> list[MapInstance]:
        """Instances whose centroid lies within ``radius`` metres of ``(x, y)`` (horizontal)."""
        out = []
        for inst in self:
            c = inst.centroid
            if math.hypot(c[0] - x, c[1] - y) <= radius:
                out.append(inst)
        return out
