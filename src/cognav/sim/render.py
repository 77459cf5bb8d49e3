"""Embedded CPU renderer: RGB, z-depth and instance ids by ray casting a :class:`Scene`.

The scene seen by the camera is the floor plane ``z = 0``, the ceiling plane
``z = scene.ceiling_height`` and, per grid cell, the occupied vertical intervals
``[col_lo, col_hi)`` of the scene's occupancy columns (each an axis-aligned box of one cell
by ``hi - lo`` metres). Cells outside the grid are empty.

Algorithm: a 2-D Amanatides–Woo grid traversal (DDA) over the cells, accelerated by an
empty-space distance field (chessboard distance, in cells, from each cell to the nearest
occupied one): a ray in a cell at distance ``d >= 2`` jumps ``d - 1`` cells' worth of
length and re-initialises the traversal. In an occupied cell the ray's height over the
cell's ``[t_in, t_out]`` is tested against each interval: a hit on the vertical face it
entered through if its height at ``t_in`` lies inside the interval, else on the
interval's top (bottom) plane where a descending (rising) ray crosses it.

Rays that share a horizontal direction share one traversal. With the camera level
(``tilt == 0``) every image column is such a family, so ``method="columns"`` (the default)
traces one traversal per image column and resolves all its pixels on the way, front to back;
the result is identical to tracing every pixel on its own (``method="rays"``). A tilted
camera's rays of one horizontal direction lie on slanted image lines, so for ``tilt != 0``
``"columns"`` groups the pixels into azimuth bins no wider than the narrowest pixel
(``1 / (fx * w_max)`` in azimuth tangent); each pixel keeps its exact elevation and depth
scale, and only its heading is rounded to the bin's (a lateral error under 6 mm at 5 m
for the default camera, well under one 5 cm cell). ``"rays"`` is the exact per-pixel
reference.

Depth is z-depth (metres along the optical axis, like Habitat's depth sensor). Readings
below ``camera.min_depth`` or above ``camera.max_depth`` are set to 0.0, Habitat's "no
reading" convention, which the :class:`~cognav.core.types.Observation` contract follows;
RGB and instance ids are still rendered there. Rays are traced up to ``max_range`` metres
of z-depth (default ``camera.max_depth``); a pixel with nothing within that range gets id 0,
depth 0.0 and a dim fog colour.

Shading is deterministic (no randomness at render time): a per-id base colour (walls and
unlabelled structure one colour; instances their category colour from
:func:`cognav.scenes.categories.category_colour` with a ±12 % brightness variation drawn
from the instance id), distinct floor and ceiling colours, a Lambert-like factor per face
orientation (±x, ±y faces from the traversal axis crossed and its direction; top and bottom
faces) and a mild darkening with depth ``1 / (1 + 0.06 t)``.

A ray's elevation slope and depth scale depend on its image row alone, so per frame what
follows from them (where the ray leaves the volume; the floor, ceiling or fog pixel of a
ray that meets no interval) is computed once per row, and a pixel that meets the same face
at the same distance as the pixel resolved before it in its bin (the rows of one wall cell
seen by a level camera) copies that pixel's values instead of shading them again.

Everything per scene is prepared once by :func:`prepare_scene`; per camera and tilt the ray
tables are memoised (pure function of the intrinsics, the tilt and the method). The kernel
is compiled with ``cache=True`` (a later process loads it from ``__pycache__``) and runs
in parallel over the bins on numba's threads; the images do not depend on the thread count.
Call ``numba.set_num_threads(1)`` in worker processes of a process pool.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import ByteArray, Camera, FloatArray, IntArray, Pose
from cognav.scenes.categories import category_colour
from cognav.scenes.scene import EMPTY_ID, Scene

__all__ = [
    "CEILING_RGB",
    "FLOOR_RGB",
    "FOG_RGB",
    "WALL_RGB",
    "Frame",
    "RenderMethod",
    "RenderScene",
    "prepare_scene",
    "render",
]

RenderMethod = Literal["columns", "rays"]

#: Base colours (RGB 0-255) of walls/structure (id 0), floor, ceiling and "nothing in range".
WALL_RGB: tuple[int, int, int] = (206, 200, 188)
FLOOR_RGB: tuple[int, int, int] = (146, 112, 80)
CEILING_RGB: tuple[int, int, int] = (236, 236, 240)
FOG_RGB: tuple[int, int, int] = (118, 120, 128)
#: Relative brightness variation between instances of one category (± fraction).
INSTANCE_BRIGHTNESS_VARIATION = 0.12
#: Depth darkening: colour is multiplied by ``1 / (1 + DARKENING_PER_M * t)``.
DARKENING_PER_M = 0.06

# Face codes used by the kernel to pick a shading factor.
_FACE_POS_X, _FACE_NEG_X, _FACE_POS_Y, _FACE_NEG_Y = 0, 1, 2, 3
_FACE_TOP, _FACE_BOTTOM, _FACE_FLOOR, _FACE_CEILING, _FACE_NONE, _FACE_FOG = 4, 5, 6, 7, 8, 9
_N_FACES = 10
# Wrap-Lambert shading ``_AMBIENT + _DIFFUSE * n.L`` with a fixed world light direction.
_LIGHT = (0.42, 0.58, 0.70)
_AMBIENT = 0.78
_DIFFUSE = 0.22
_BIG = 1.0e30  # finite "infinity": the kernels are compiled with fastmath (no inf/nan)

_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True, fastmath=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True, fastmath=True)(fn))


def _jit_parallel(fn: _F) -> _F:
    """As :func:`_jit`, with ``parallel=True`` (``prange`` loops run on numba's threads)."""
    return cast(_F, numba.njit(cache=True, fastmath=True, parallel=True)(fn))


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered view: ``rgb`` uint8 (H, W, 3); ``depth`` float32 (H, W) z-depth in metres,
    0.0 outside ``[camera.min_depth, camera.max_depth]``; ``instance_ids`` int32 (H, W),
    0 for structure, floor, ceiling or nothing, ``k > 0`` for ``scene.instances[k - 1]``."""

    rgb: ByteArray
    depth: FloatArray
    instance_ids: IntArray


@dataclass(frozen=True, eq=False)
class RenderScene:
    """A scene's arrays, ready for the ray-casting kernel (built by :func:`prepare_scene`).

    Occupied intervals in compressed rows: the intervals of flat cell ``r * cols + c`` are
    ``iv_lo/iv_hi/iv_id[cell_start[cell]:cell_start[cell + 1]]`` (metres, clipped to
    ``[0, ceiling_height]``; ids as in ``Scene.col_id``). ``dist`` uint8 (rows * cols,):
    chessboard distance in cells to the nearest occupied cell (0 on occupied cells, capped
    at 255). ``colours`` float32 (n_ids + 3, 3): base RGB of each id ``0 .. n_ids - 1``,
    then floor, ceiling and fog. ``shade`` float32 (10,): factor per face code.
    """

    frame: GridFrame
    ceiling_height: float
    cell_start: npt.NDArray[np.int32]
    iv_lo: npt.NDArray[np.float32]
    iv_hi: npt.NDArray[np.float32]
    iv_id: npt.NDArray[np.int32]
    dist: npt.NDArray[np.uint8]
    colours: npt.NDArray[np.float32]
    shade: npt.NDArray[np.float32]
    n_ids: int

    @property
    def n_intervals(self) -> int:
        """Number of occupied intervals in the scene."""
        return int(self.iv_lo.shape[0])


def _instance_factor(instance_id: int) -> float:
    """Deterministic brightness factor in ``[1 - v, 1 + v]`` for an instance id."""
    frac = (instance_id * 0.6180339887498949) % 1.0
    return 1.0 + INSTANCE_BRIGHTNESS_VARIATION * (2.0 * frac - 1.0)


def _shade_table() -> npt.NDArray[np.float32]:
    lx, ly, lz = _LIGHT
    n = math.sqrt(lx * lx + ly * ly + lz * lz)
    lx, ly, lz = lx / n, ly / n, lz / n
    shade = np.empty(_N_FACES, dtype=np.float32)
    shade[_FACE_POS_X] = _AMBIENT + _DIFFUSE * lx
    shade[_FACE_NEG_X] = _AMBIENT - _DIFFUSE * lx
    shade[_FACE_POS_Y] = _AMBIENT + _DIFFUSE * ly
    shade[_FACE_NEG_Y] = _AMBIENT - _DIFFUSE * ly
    shade[_FACE_TOP] = _AMBIENT + _DIFFUSE * lz
    shade[_FACE_BOTTOM] = _AMBIENT - _DIFFUSE * lz
    shade[_FACE_FLOOR] = _AMBIENT + _DIFFUSE * lz
    shade[_FACE_CEILING] = 0.9
    shade[_FACE_NONE] = _AMBIENT
    shade[_FACE_FOG] = 1.0
    return shade


def prepare_scene(scene: Scene) -> RenderScene:
    """Precompute the render arrays of a scene (compressed intervals, distance field, colours).

    Raises:
        ValueError: if the occupancy columns do not match the scene's grid.
    """
    rows, cols = scene.frame.shape
    if scene.col_lo.shape != scene.col_hi.shape or scene.col_lo.shape != scene.col_id.shape:
        raise ValueError(
            f"scene {scene.name!r}: col_lo/col_hi/col_id shapes differ "
            f"({scene.col_lo.shape}, {scene.col_hi.shape}, {scene.col_id.shape})"
        )
    if scene.col_lo.ndim != 3 or scene.col_lo.shape[:2] != (rows, cols):
        raise ValueError(
            f"scene {scene.name!r}: occupancy columns {scene.col_lo.shape} do not match "
            f"the grid shape {scene.frame.shape}"
        )
    if not scene.ceiling_height > 0.0:
        raise ValueError(f"scene {scene.name!r}: ceiling_height must be > 0")
    ceiling = float(scene.ceiling_height)
    lo = np.clip(scene.col_lo.astype(np.float32), 0.0, ceiling)
    hi = np.clip(scene.col_hi.astype(np.float32), 0.0, ceiling)
    valid = (scene.col_id != EMPTY_ID) & (hi > lo)
    counts = valid.sum(axis=2, dtype=np.int32).ravel()
    cell_start = np.zeros(rows * cols + 1, dtype=np.int32)
    np.cumsum(counts, out=cell_start[1:])
    # Boolean indexing walks (row, col, slot) in C order, matching the compressed rows.
    iv_lo = np.ascontiguousarray(lo[valid], dtype=np.float32)
    iv_hi = np.ascontiguousarray(hi[valid], dtype=np.float32)
    iv_id = np.ascontiguousarray(scene.col_id[valid], dtype=np.int32)

    occupied = (counts > 0).reshape(rows, cols)
    if occupied.any():
        cdt = ndimage.distance_transform_cdt(~occupied, metric="chessboard")
        dist = np.minimum(cdt, 255).astype(np.uint8).ravel()
    else:
        dist = np.full(rows * cols, 255, dtype=np.uint8)

    max_id = int(iv_id.max()) if iv_id.size else 0
    n_ids = max(max_id, len(scene.instances)) + 1
    colours = np.empty((n_ids + 3, 3), dtype=np.float32)
    colours[0] = WALL_RGB
    default = np.asarray(WALL_RGB, dtype=np.float32) * 0.8
    colours[1:n_ids] = default
    for k, inst in enumerate(scene.instances, start=1):
        colours[k] = np.asarray(category_colour(inst.category), dtype=np.float32)
        colours[k] *= _instance_factor(k)
    colours[n_ids] = FLOOR_RGB
    colours[n_ids + 1] = CEILING_RGB
    colours[n_ids + 2] = FOG_RGB
    return RenderScene(
        frame=scene.frame,
        ceiling_height=ceiling,
        cell_start=cell_start,
        iv_lo=iv_lo,
        iv_hi=iv_hi,
        iv_id=iv_id,
        dist=np.ascontiguousarray(dist),
        colours=colours,
        shade=_shade_table(),
        n_ids=n_ids,
    )


@dataclass(frozen=True, eq=False)
class _RayTable:
    """Per camera and tilt: pixels grouped in bins of one horizontal direction.

    Bin ``b`` holds sorted pixels ``bin_start[b]:bin_start[b + 1]`` with heading tangent
    ``bin_alpha[b]`` (the ray's horizontal direction is ``F + alpha * R``, F forward, R
    right). Per sorted pixel: ``pix_index`` flat image index ``v * W + u``, ``pix_e`` the
    elevation slope ``dz / ds`` (ascending within a bin) and ``pix_invw`` the factor from
    the horizontal parameter ``s`` to z-depth ``t = s * invw``.
    """

    bin_alpha: npt.NDArray[np.float64]
    bin_start: npt.NDArray[np.int32]
    pix_index: npt.NDArray[np.int32]
    pix_e: npt.NDArray[np.float64]
    pix_invw: npt.NDArray[np.float64]
    pix_row: npt.NDArray[np.int32]
    row_e: npt.NDArray[np.float64]
    row_invw: npt.NDArray[np.float64]


@functools.lru_cache(maxsize=32)
def _ray_table(
    width: int, height: int, fx: float, fy: float, cx: float, cy: float, tilt: float, method: str
) -> _RayTable:
    a = (np.arange(width, dtype=np.float64) - cx) / fx
    b = (np.arange(height, dtype=np.float64) - cy) / fy
    aa, bb = np.meshgrid(a, b)  # (H, W)
    st, ct = math.sin(tilt), math.cos(tilt)
    w = ct + bb * st  # horizontal-forward component of the ray with unit optical component
    if float(w.min()) < 1e-3:
        raise ValueError(
            f"tilt {tilt:.3f} rad: the camera's field of view reaches the vertical; "
            "|tilt| + vertical fov / 2 must stay below 90 degrees"
        )
    alpha = (aa / w).ravel()
    e = ((st - bb * ct) / w).ravel()
    invw = (1.0 / w).ravel()
    n = width * height
    if method == "rays":
        order = np.arange(n)  # one pixel per bin
        bins = np.arange(n)
        bin_alpha = alpha.copy()
    elif tilt == 0.0:
        bins = np.tile(np.arange(width), height)
        bin_alpha = a.copy()
        order = np.lexsort((e, bins))
    else:
        dalpha = 1.0 / (fx * float(w.max()))
        k = np.rint((alpha - alpha.min()) / dalpha).astype(np.int64)
        used, bins = np.unique(k, return_inverse=True)
        bin_alpha = alpha.min() + used.astype(np.float64) * dalpha
        order = np.lexsort((e, bins))
    sorted_bins = bins[order]
    bin_start = np.searchsorted(sorted_bins, np.arange(len(bin_alpha) + 1)).astype(np.int32)
    table = _RayTable(
        bin_alpha=np.ascontiguousarray(bin_alpha, dtype=np.float64),
        bin_start=bin_start,
        pix_index=np.ascontiguousarray(order, dtype=np.int32),
        pix_e=np.ascontiguousarray(e[order], dtype=np.float64),
        pix_invw=np.ascontiguousarray(invw[order], dtype=np.float64),
        pix_row=np.ascontiguousarray(order // width, dtype=np.int32),
        row_e=np.ascontiguousarray(e.reshape(height, width)[:, 0], dtype=np.float64),
        row_invw=np.ascontiguousarray(invw.reshape(height, width)[:, 0], dtype=np.float64),
    )
    for arr in (
        table.bin_alpha,
        table.bin_start,
        table.pix_index,
        table.pix_e,
        table.pix_invw,
        table.pix_row,
        table.row_e,
        table.row_invw,
    ):
        arr.flags.writeable = False
    return table


@_jit
def _write_pixel(
    p: int,
    t: float,
    cid: int,
    face: int,
    n_ids: int,
    colours: npt.NDArray[np.float32],
    shade: npt.NDArray[np.float32],
    min_depth: float,
    max_depth: float,
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    ids: npt.NDArray[np.int32],
) -> None:
    """Shade and store one pixel (flat index ``p``); ``cid`` indexes ``colours``."""
    if min_depth <= t <= max_depth:
        depth[p] = t
    else:
        depth[p] = 0.0
    ids[p] = cid if 0 < cid < n_ids else 0
    f = shade[face] / (1.0 + DARKENING_PER_M * t)
    for ch in range(3):
        val = colours[cid, ch] * f + 0.5
        if val > 255.0:
            val = 255.0
        rgb[p, ch] = np.uint8(int(val))


@_jit
def _write_fallback(
    i: int,
    oz: float,
    ceiling: float,
    t_max: float,
    pix_index: npt.NDArray[np.int32],
    pix_e: npt.NDArray[np.float64],
    pix_invw: npt.NDArray[np.float64],
    n_ids: int,
    colours: npt.NDArray[np.float32],
    shade: npt.NDArray[np.float32],
    min_depth: float,
    max_depth: float,
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    ids: npt.NDArray[np.int32],
) -> None:
    """A pixel that hit no interval: floor, ceiling or nothing within range."""
    e = pix_e[i]
    invw = pix_invw[i]
    p = pix_index[i]
    if e < 0.0:
        t = (-oz / e) * invw
        if t <= t_max:
            _write_pixel(
                p, t, n_ids, _FACE_FLOOR, n_ids, colours, shade, min_depth, max_depth, rgb,
                depth, ids,
            )  # fmt: skip
            return
    elif e > 0.0:
        t = ((ceiling - oz) / e) * invw
        if t <= t_max:
            _write_pixel(
                p, t, n_ids + 1, _FACE_CEILING, n_ids, colours, shade, min_depth, max_depth,
                rgb, depth, ids,
            )  # fmt: skip
            return
    _write_pixel(
        p, t_max, n_ids + 2, _FACE_FOG, n_ids, colours, shade, min_depth, -1.0, rgb, depth, ids
    )


@_jit
def _fallback_rows(
    oz: float,
    ceiling: float,
    t_max: float,
    row_e: npt.NDArray[np.float64],
    row_invw: npt.NDArray[np.float64],
    n_ids: int,
    colours: npt.NDArray[np.float32],
    shade: npt.NDArray[np.float32],
    min_depth: float,
    max_depth: float,
    row_send: npt.NDArray[np.float64],
    fb_rgb: npt.NDArray[np.uint8],
    fb_depth: npt.NDArray[np.float32],
    fb_ids: npt.NDArray[np.int32],
) -> None:
    """Per image row: where its rays leave the volume or the range (``row_send``, in s) and
    the floor/ceiling/fog pixel a ray that hits no interval gets (``fb_*``). Both depend on
    the row alone: a pixel's elevation slope and depth scale are functions of its row."""
    rows = row_e.shape[0]
    row_p = np.arange(rows).astype(np.int32)
    for v in range(rows):
        e = row_e[v]
        se = t_max / row_invw[v]
        if e < 0.0:
            sf = -oz / e
            se = min(se, sf)
        elif e > 0.0:
            sf = (ceiling - oz) / e
            se = min(se, sf)
        row_send[v] = se
        _write_fallback(
            v, oz, ceiling, t_max, row_p, row_e, row_invw, n_ids, colours, shade, min_depth,
            max_depth, fb_rgb, fb_depth, fb_ids,
        )  # fmt: skip


@_jit
def _copy_row(
    p: int,
    v: int,
    fb_rgb: npt.NDArray[np.uint8],
    fb_depth: npt.NDArray[np.float32],
    fb_ids: npt.NDArray[np.int32],
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    ids: npt.NDArray[np.int32],
) -> None:
    """Pixel ``p`` (image row ``v``) hit no interval: its row's floor/ceiling/fog values."""
    depth[p] = fb_depth[v]
    ids[p] = fb_ids[v]
    rgb[p, 0] = fb_rgb[v, 0]
    rgb[p, 1] = fb_rgb[v, 1]
    rgb[p, 2] = fb_rgb[v, 2]


@_jit
def _find(parent: npt.NDArray[np.int32], i: int, end: int) -> int:
    """First unresolved sorted pixel at or after ``i`` in its bin (``end`` if none)."""
    while i < end:
        q = parent[i]
        if q == i:
            return i
        if q >= end:
            return end
        qq = parent[q]
        parent[i] = qq  # path halving, never past the bin's end
        i = qq
    return end


@_jit
def _lower_bound(arr: npt.NDArray[np.float64], lo: int, hi: int, x: float) -> int:
    """First index in ``arr[lo:hi]`` (ascending) whose value is ``>= x``."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if arr[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def _trace_bin(
    bn: int,
    x0: float,
    y0: float,
    res: float,
    n_rows: int,
    n_cols: int,
    ceiling: float,
    cell_start: npt.NDArray[np.int32],
    iv_lo: npt.NDArray[np.float32],
    iv_hi: npt.NDArray[np.float32],
    iv_id: npt.NDArray[np.int32],
    dist: npt.NDArray[np.uint8],
    n_ids: int,
    colours: npt.NDArray[np.float32],
    shade: npt.NDArray[np.float32],
    ox: float,
    oy: float,
    oz: float,
    cos_yaw: float,
    sin_yaw: float,
    bin_alpha: npt.NDArray[np.float64],
    bin_start: npt.NDArray[np.int32],
    pix_index: npt.NDArray[np.int32],
    pix_e: npt.NDArray[np.float64],
    pix_invw: npt.NDArray[np.float64],
    pix_row: npt.NDArray[np.int32],
    row_send: npt.NDArray[np.float64],
    fb_rgb: npt.NDArray[np.uint8],
    fb_depth: npt.NDArray[np.float32],
    fb_ids: npt.NDArray[np.int32],
    t_max: float,
    min_depth: float,
    max_depth: float,
    parent: npt.NDArray[np.int32],
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    ids: npt.NDArray[np.int32],
) -> None:
    """Trace one bin: a 2-D DDA along ``F + alpha R`` resolving the bin's pixels in order."""
    start = bin_start[bn]
    end = bin_start[bn + 1]
    if end <= start:
        return
    alpha = bin_alpha[bn]
    hx = cos_yaw + alpha * sin_yaw
    hy = sin_yaw - alpha * cos_yaw

    # Per pixel: where its ray leaves the volume (floor/ceiling) or the range, in s.
    s_stop = 0.0
    for i in range(start, end):
        parent[i] = i
        s_stop = max(s_stop, row_send[pix_row[i]])
    remaining = end - start
    # The last pixel shaded from scratch and its inputs (a pixel with the same inputs copies it).
    last_p = -1
    last_s = 0.0
    last_invw = 0.0
    last_cid = -1
    last_face = -1

    # Grid traversal set-up.
    gx1 = x0 + n_cols * res
    gy1 = y0 + n_rows * res
    ahx = abs(hx)
    ahy = abs(hy)
    step_c = 1 if hx > 0.0 else -1
    step_r = 1 if hy > 0.0 else -1
    inv_hx = 1.0 / hx if ahx > 1e-12 else _BIG
    inv_hy = 1.0 / hy if ahy > 1e-12 else _BIG
    tdx = res * abs(inv_hx) if ahx > 1e-12 else _BIG
    tdy = res * abs(inv_hy) if ahy > 1e-12 else _BIG
    jump_len = res / max(ahx, ahy) * (1.0 - 1e-6)

    s = 0.0
    axis = -1  # axis crossed to enter the current cell: 0 = x, 1 = y, -1 = none
    # Enter the grid rectangle if the camera is outside it (slab test).
    if not (x0 <= ox < gx1 and y0 <= oy < gy1):
        if ahx > 1e-12:
            ta = (x0 - ox) * inv_hx
            tb = (gx1 - ox) * inv_hx
            txa, txb = min(ta, tb), max(ta, tb)
        elif x0 <= ox < gx1:
            txa, txb = -_BIG, _BIG
        else:
            txa, txb = _BIG, -_BIG
        if ahy > 1e-12:
            ta = (y0 - oy) * inv_hy
            tb = (gy1 - oy) * inv_hy
            tya, tyb = min(ta, tb), max(ta, tb)
        elif y0 <= oy < gy1:
            tya, tyb = -_BIG, _BIG
        else:
            tya, tyb = _BIG, -_BIG
        s_in = max(txa, tya, 0.0)
        s_out = min(txb, tyb)
        if s_in >= s_out or s_in >= s_stop:
            s_stop = -1.0  # never enters: floor/ceiling/nothing for every pixel
        else:
            s = s_in
            axis = 0 if txa >= tya else 1

    if s_stop >= 0.0:
        # Cell containing the point at s (clamped: entry points lie on the boundary).
        c = int(math.floor((ox + hx * s - x0) / res))
        r = int(math.floor((oy + hy * s - y0) / res))
        c = min(max(c, 0), n_cols - 1)
        r = min(max(r, 0), n_rows - 1)
        tmx = ((x0 + (c + (1 if step_c > 0 else 0)) * res) - ox) * inv_hx if ahx > 1e-12 else _BIG
        tmy = ((y0 + (r + (1 if step_r > 0 else 0)) * res) - oy) * inv_hy if ahy > 1e-12 else _BIG
        while s < s_stop and remaining > 0:
            cell = r * n_cols + c
            d = dist[cell]
            if d >= 2:
                # Empty-space jump: every cell within d - 1 (chessboard) is empty.
                s += (d - 1) * jump_len
                c = int(math.floor((ox + hx * s - x0) / res))
                r = int(math.floor((oy + hy * s - y0) / res))
                if c < 0 or c >= n_cols or r < 0 or r >= n_rows:
                    break  # left the (convex) grid: it never comes back
                tmx = (
                    ((x0 + (c + (1 if step_c > 0 else 0)) * res) - ox) * inv_hx
                    if ahx > 1e-12
                    else _BIG
                )
                tmy = (
                    ((y0 + (r + (1 if step_r > 0 else 0)) * res) - oy) * inv_hy
                    if ahy > 1e-12
                    else _BIG
                )
                axis = -1
                continue
            s_out = min(tmx, tmy)
            if d == 0:
                k0 = cell_start[cell]
                k1 = cell_start[cell + 1]
                s0 = s
                s1 = s_out
                if axis == 0:
                    vface = _FACE_NEG_X if step_c > 0 else _FACE_POS_X
                elif axis == 1:
                    vface = _FACE_NEG_Y if step_r > 0 else _FACE_POS_Y
                else:
                    vface = _FACE_NONE
                # Elevation slopes whose segment over [s0, s1] can meet an interval.
                emin = _BIG
                emax = -_BIG
                for k in range(k0, k1):
                    lo = iv_lo[k]
                    hi = iv_hi[k]
                    s_lo = s0 if oz >= lo else s1  # where the segment is highest/lowest
                    s_hi = s0 if oz <= hi else s1
                    ea = (lo - oz) / s_lo if s_lo > 1e-9 else -_BIG
                    eb = (hi - oz) / s_hi if s_hi > 1e-9 else _BIG
                    emin = min(emin, ea)
                    emax = max(emax, eb)
                emin -= 1e-9 * (1.0 + abs(emin))
                emax += 1e-9 * (1.0 + abs(emax))
                i = _find(parent, _lower_bound(pix_e, start, end, emin), end)
                while i < end and pix_e[i] <= emax:
                    e = pix_e[i]
                    z0 = oz + e * s0
                    best_s = _BIG
                    best_k = -1
                    best_face = _FACE_NONE
                    for k in range(k0, k1):
                        lo = iv_lo[k]
                        hi = iv_hi[k]
                        if lo <= z0 < hi:
                            sh = s0
                            fc = vface
                        elif z0 >= hi and e < 0.0:
                            sh = (hi - oz) / e
                            fc = _FACE_TOP
                        elif z0 < lo and e > 0.0:
                            sh = (lo - oz) / e
                            fc = _FACE_BOTTOM
                        else:
                            continue
                        if sh <= s1 and sh < best_s:
                            best_s = sh
                            best_k = k
                            best_face = fc
                    if best_k >= 0:
                        if best_s <= row_send[pix_row[i]]:
                            p = pix_index[i]
                            invw = pix_invw[i]
                            cid = iv_id[best_k]
                            if (
                                last_p >= 0
                                and best_s == last_s
                                and invw == last_invw
                                and cid == last_cid
                                and best_face == last_face
                            ):
                                # the same hit as the pixel before: the same values
                                depth[p] = depth[last_p]
                                ids[p] = ids[last_p]
                                rgb[p, 0] = rgb[last_p, 0]
                                rgb[p, 1] = rgb[last_p, 1]
                                rgb[p, 2] = rgb[last_p, 2]
                            else:
                                _write_pixel(
                                    p, best_s * invw, cid, best_face, n_ids, colours, shade,
                                    min_depth, max_depth, rgb, depth, ids,
                                )  # fmt: skip
                                last_p = p
                                last_s = best_s
                                last_invw = invw
                                last_cid = cid
                                last_face = best_face
                        else:
                            _copy_row(
                                pix_index[i], pix_row[i], fb_rgb, fb_depth, fb_ids, rgb, depth, ids
                            )
                        parent[i] = i + 1
                        remaining -= 1
                    i = _find(parent, i + 1, end)
                # Stop once no unresolved pixel is still between floor and ceiling.
                if s1 > 1e-9:
                    j = _find(parent, _lower_bound(pix_e, start, end, -oz / s1), end)
                    if j >= end or pix_e[j] > (ceiling - oz) / s1:
                        break
            # Amanatides–Woo step to the next cell.
            if tmx < tmy:
                s = tmx
                tmx += tdx
                c += step_c
                axis = 0
                if c < 0 or c >= n_cols:
                    break
            else:
                s = tmy
                tmy += tdy
                r += step_r
                axis = 1
                if r < 0 or r >= n_rows:
                    break

    if remaining > 0:
        for i in range(start, end):
            if parent[i] == i:
                _copy_row(pix_index[i], pix_row[i], fb_rgb, fb_depth, fb_ids, rgb, depth, ids)


@_jit_parallel
def _render_kernel(
    x0: float,
    y0: float,
    res: float,
    n_rows: int,
    n_cols: int,
    ceiling: float,
    cell_start: npt.NDArray[np.int32],
    iv_lo: npt.NDArray[np.float32],
    iv_hi: npt.NDArray[np.float32],
    iv_id: npt.NDArray[np.int32],
    dist: npt.NDArray[np.uint8],
    n_ids: int,
    colours: npt.NDArray[np.float32],
    shade: npt.NDArray[np.float32],
    ox: float,
    oy: float,
    oz: float,
    cos_yaw: float,
    sin_yaw: float,
    bin_alpha: npt.NDArray[np.float64],
    bin_start: npt.NDArray[np.int32],
    pix_index: npt.NDArray[np.int32],
    pix_e: npt.NDArray[np.float64],
    pix_invw: npt.NDArray[np.float64],
    pix_row: npt.NDArray[np.int32],
    row_send: npt.NDArray[np.float64],
    fb_rgb: npt.NDArray[np.uint8],
    fb_depth: npt.NDArray[np.float32],
    fb_ids: npt.NDArray[np.int32],
    t_max: float,
    min_depth: float,
    max_depth: float,
    parent: npt.NDArray[np.int32],
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    ids: npt.NDArray[np.int32],
) -> None:
    """All bins in parallel (each bin writes only its own pixels)."""
    for bn in numba.prange(bin_alpha.shape[0]):
        _trace_bin(
            bn, x0, y0, res, n_rows, n_cols, ceiling, cell_start, iv_lo, iv_hi, iv_id, dist,
            n_ids, colours, shade, ox, oy, oz, cos_yaw, sin_yaw, bin_alpha, bin_start,
            pix_index, pix_e, pix_invw, pix_row, row_send, fb_rgb, fb_depth, fb_ids, t_max,
            min_depth, max_depth, parent, rgb, depth, ids,
        )  # fmt: skip


def render(
    rs: RenderScene,
    pose: Pose,
    tilt: float,
    camera: Camera,
    *,
    max_range: float | None = None,
    method: RenderMethod = "columns",
) -> Frame:
    """Render the view from ``pose`` with the camera pitched by ``tilt`` (radians, + up).

    The camera sits at ``(pose.x, pose.y, camera.height_m)`` looking along ``pose.yaw``.
    ``max_range``: how far (metres of z-depth) rays are traced, default
    ``camera.max_depth``; hits beyond ``camera.max_depth`` but within range get RGB and
    instance ids but depth 0.0. ``method``: ``"columns"`` (fast, one traversal per
    horizontal direction) or ``"rays"`` (one traversal per pixel); see the module docstring.

    Returns:
        A :class:`Frame` of (H, W) images, H = ``camera.height``, W = ``camera.width``.

    Raises:
        ValueError: for a non-positive image size or range, an unknown method, or a tilt
            whose field of view reaches the vertical.
    """
    if camera.width <= 0 or camera.height <= 0:
        raise ValueError(f"camera size must be positive, got {camera.width}x{camera.height}")
    if method not in ("columns", "rays"):
        raise ValueError(f"unknown render method {method!r}; use 'columns' or 'rays'")
    t_max = float(camera.max_depth if max_range is None else max_range)
    if not t_max > 0.0:
        raise ValueError(f"max_range must be > 0, got {t_max}")
    table = _ray_table(
        camera.width,
        camera.height,
        float(camera.fx),
        float(camera.fy),
        float(camera.cx),
        float(camera.cy),
        float(tilt),
        method,
    )
    n = camera.width * camera.height
    rgb = np.empty((n, 3), dtype=np.uint8)
    depth = np.empty(n, dtype=np.float32)
    ids = np.empty(n, dtype=np.int32)
    parent = np.empty(n, dtype=np.int32)
    h = camera.height
    row_send = np.empty(h, dtype=np.float64)
    fb_rgb = np.empty((h, 3), dtype=np.uint8)
    fb_depth = np.empty(h, dtype=np.float32)
    fb_ids = np.empty(h, dtype=np.int32)
    oz = float(camera.height_m)
    _fallback_rows(
        oz,
        rs.ceiling_height,
        t_max,
        table.row_e,
        table.row_invw,
        rs.n_ids,
        rs.colours,
        rs.shade,
        float(camera.min_depth),
        float(camera.max_depth),
        row_send,
        fb_rgb,
        fb_depth,
        fb_ids,
    )
    fr = rs.frame
    _render_kernel(
        float(fr.x0),
        float(fr.y0),
        float(fr.resolution),
        int(fr.shape[0]),
        int(fr.shape[1]),
        rs.ceiling_height,
        rs.cell_start,
        rs.iv_lo,
        rs.iv_hi,
        rs.iv_id,
        rs.dist,
        rs.n_ids,
        rs.colours,
        rs.shade,
        float(pose.x),
        float(pose.y),
        float(camera.height_m),
        math.cos(pose.yaw),
        math.sin(pose.yaw),
        table.bin_alpha,
        table.bin_start,
        table.pix_index,
        table.pix_e,
        table.pix_invw,
        table.pix_row,
        row_send,
        fb_rgb,
        fb_depth,
        fb_ids,
        t_max,
        float(camera.min_depth),
        float(camera.max_depth),
        parent,
        rgb,
        depth,
        ids,
    )
    h, w = camera.height, camera.width
    return Frame(
        rgb=rgb.reshape(h, w, 3), depth=depth.reshape(h, w), instance_ids=ids.reshape(h, w)
    )
