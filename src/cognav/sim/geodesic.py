"""Geodesic distances on a scene's navigable grid, and ObjectNav goal view points.

Distances come from the Fast Marching Method (:func:`skfmm.distance`) on the ``navigable``
mask of a :class:`~cognav.scenes.scene.Scene`. FMM treats cells as grid nodes, so every
distance here is measured between **cell centres**, in metres.

ObjectNav's goal is not the object itself but its *view points*: navigable places within
``radius`` (1 m) of an instance of the target category from which it can be seen
(habitat-lab's ``DistanceToGoal`` with ``distance_to: VIEW_POINTS``). "Seen" is tested in
3-D: a segment from the eye (camera height above the cell) to points of the object's
surface, cut by the scene's occupancy columns (structure and other instances). The episode's
*shortest path length* (Habitat's ``info.geodesic_distance``) is the geodesic from the start
to the nearest view point of any instance of the category; :class:`GoalDistance` holds
that field for one (scene, category).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
import skfmm
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, Camera, FloatArray
from cognav.scenes.categories import canonical_category
from cognav.scenes.scene import STRUCTURE_ID, Scene

#: Radius (m) around an object's footprint within which a navigable cell is a view point.
VIEW_POINT_RADIUS = 1.0
#: Height (m) of the eye (the camera) from which view points must see the object.
EYE_HEIGHT = Camera().height_m
#: At most this many cells of an instance's footprint edge (its sides) are targets of the
#: visibility test (a 12 m perimeter at 5 cm: every edge cell of the goal objects).
MAX_EDGE_CELLS = 240
#: At most this many inner footprint cells are targets, at the object's top (its top face).
MAX_TOP_CELLS = 64
#: Target heights in each edge cell, as fractions of the instance's interval there (its foot,
#: middle and top rim).
SURFACE_HEIGHT_FRACTIONS: tuple[float, ...] = (0.05, 0.5, 1.0)

_F = TypeVar("_F", bound=Callable[..., Any])
_I64 = npt.NDArray[np.int64]
_F64 = npt.NDArray[np.float64]

# 4-connectivity: Fast Marching propagates along grid axes only.
_FOUR = ndimage.generate_binary_structure(2, 1)


def geodesic_field(navigable: BoolArray, sources: BoolArray, resolution: float) -> FloatArray:
    """Geodesic distance (m) over the navigable cells to the nearest source cell.

    Args:
        navigable: (H, W) bool, cells the agent's centre may occupy.
        sources: (H, W) bool, goal cells; only those that are also navigable count.
        resolution: cell size in metres.

    Returns:
        (H, W) float32 metres between cell centres: 0 on navigable source cells, the
        Fast Marching distance on navigable cells 4-connected to a source, ``np.inf`` on
        non-navigable cells and on navigable cells that no source reaches (all ``inf``
        when no source is navigable).

    Raises:
        ValueError: if the arrays are not 2-D of one shape or ``resolution`` is not positive.
    """
    nav = np.asarray(navigable, dtype=np.bool_)
    src = np.asarray(sources, dtype=np.bool_)
    if nav.ndim != 2 or nav.shape != src.shape:
        raise ValueError(f"navigable {nav.shape} and sources {src.shape} must be one 2-D shape")
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution}")
    out = np.full(nav.shape, np.inf, dtype=np.float32)
    seeds = src & nav
    if not seeds.any():
        return out
    out[seeds] = 0.0
    # Only components that hold a seed can be reached; masking the rest keeps skfmm from
    # seeing regions with no zero contour.
    labels, _ = ndimage.label(nav, structure=_FOUR)
    region = np.isin(labels, np.unique(labels[seeds]))
    targets = region & ~seeds
    if not targets.any():
        return out
    phi = np.ma.MaskedArray(np.where(seeds, -1.0, 1.0), mask=~region)
    try:
        dist = skfmm.distance(phi, dx=float(resolution))
    except ValueError:
        # skfmm refuses a field with no zero level set (every seed walled in).
        return out
    reached = targets & ~np.ma.getmaskarray(dist)
    values = np.ma.filled(dist, np.inf).astype(np.float64)
    reached &= np.isfinite(values)
    # The zero contour lies half a cell beyond the seeds' centres.
    out[reached] = (values[reached] + 0.5 * resolution).astype(np.float32)
    return out


def structure_occluders(scene: Scene, eye_height: float = EYE_HEIGHT) -> BoolArray:
    """(H, W) bool: structure cells (walls) whose intervals cross the line of sight height."""
    occ = (
        (scene.col_id == STRUCTURE_ID) & (scene.col_lo <= eye_height) & (scene.col_hi > eye_height)
    )
    return np.asarray(occ.any(axis=2), dtype=np.bool_)


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


@_jit
def _visible_kernel(
    cand_r: npt.NDArray[np.int64],
    cand_c: npt.NDArray[np.int64],
    tgt_r: npt.NDArray[np.int64],
    tgt_c: npt.NDArray[np.int64],
    tgt_z: npt.NDArray[np.float64],
    col_lo: npt.NDArray[np.float32],
    col_hi: npt.NDArray[np.float32],
    col_id: npt.NDArray[np.int32],
    self_id: int,
    eye: float,
) -> npt.NDArray[np.bool_]:
    """For each candidate cell: is any target point seen from the eye above its centre?

    Walks each segment cell by cell (Amanatides-Woo traversal over the grid, in cell units)
    and tests, in every cell strictly between the two ends, the height range the segment
    spans there against that cell's intervals, skipping those owned by ``self_id``.
    """
    n = cand_r.shape[0]
    m = tgt_r.shape[0]
    h = col_id.shape[0]
    w = col_id.shape[1]
    k_slots = col_id.shape[2]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        r0 = cand_r[i]
        c0 = cand_c[i]
        for j in range(m):
            r1 = tgt_r[j]
            c1 = tgt_c[j]
            z1 = tgt_z[j]
            dr = float(r1 - r0)
            dc = float(c1 - c0)
            step_r = 1 if dr > 0 else -1
            step_c = 1 if dc > 0 else -1
            inv_r = 1.0 / abs(dr) if dr != 0 else 1e30
            inv_c = 1.0 / abs(dc) if dc != 0 else 1e30
            t_r = 0.5 * inv_r  # segment from cell centre to cell centre
            t_c = 0.5 * inv_c
            r = r0
            c = c0
            t_prev = 0.0
            blocked = False
            while True:
                t_next = min(t_r, t_c)
                if r != r0 or c != c0:
                    if r == r1 and c == c1:
                        break
                    if 0 <= r < h and 0 <= c < w:
                        za = eye + (z1 - eye) * t_prev
                        zb = eye + (z1 - eye) * min(t_next, 1.0)
                        zlo = min(za, zb)
                        zhi = max(za, zb)
                        for k in range(k_slots):
                            owner = col_id[r, c, k]
                            if owner < 0 or owner == self_id:
                                continue
                            if col_lo[r, c, k] <= zhi and col_hi[r, c, k] > zlo:
                                blocked = True
                                break
                    if blocked:
                        break
                if t_next >= 1.0:
                    break
                t_prev = t_next
                if t_r < t_c:
                    t_r += inv_r
                    r += step_r
                else:
                    t_c += inv_c
                    c += step_c
            if not blocked:
                out[i] = True
                break
    return out


def _surface_samples(
    scene: Scene, instance_id: int, rows: _I64, cols: _I64
) -> tuple[_I64, _I64, _F64]:
    """Target points of an instance: every cell of its footprint's edge (its sides) at the
    bottom, middle and top of its intervals there, and a spread of its inner cells at the
    top (the top face, seen from above when the object is lower than the eye).

    Returns (rows, cols, heights in metres above the floor); at most
    :data:`MAX_EDGE_CELLS` edge cells and :data:`MAX_TOP_CELLS` inner cells, evenly spread.
    """
    fp = np.zeros(scene.frame.shape, dtype=np.bool_)
    fp[rows, cols] = True
    edge = fp & ~ndimage.binary_erosion(fp, structure=_FOUR)
    er, ec = np.nonzero(edge)
    ir, ic = np.nonzero(fp & ~edge)
    if len(er) > MAX_EDGE_CELLS:
        sel = np.linspace(0, len(er) - 1, MAX_EDGE_CELLS).round().astype(np.int64)
        er, ec = er[sel], ec[sel]
    if len(ir) > MAX_TOP_CELLS:
        sel = np.linspace(0, len(ir) - 1, MAX_TOP_CELLS).round().astype(np.int64)
        ir, ic = ir[sel], ic[sel]

    def interval(tr: _I64, tc: _I64) -> tuple[_F64, _F64]:
        own = scene.col_id[tr, tc] == instance_id  # (N, K)
        lo = np.where(own, scene.col_lo[tr, tc], np.inf).min(axis=1)
        hi = np.where(own, scene.col_hi[tr, tc], -np.inf).max(axis=1)
        return lo.astype(np.float64), hi.astype(np.float64)

    e_lo, e_hi = interval(er, ec)
    _, i_hi = interval(ir, ic)
    out_r: list[_I64] = [ir]
    out_c: list[_I64] = [ic]
    out_z: list[_F64] = [i_hi]
    for frac in SURFACE_HEIGHT_FRACTIONS:
        out_r.append(er)
        out_c.append(ec)
        out_z.append(e_lo + frac * (e_hi - e_lo))
    return (
        np.concatenate(out_r).astype(np.int64),
        np.concatenate(out_c).astype(np.int64),
        np.concatenate(out_z).astype(np.float64),
    )


def _box_cells(scene: Scene, instance_id: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """``((row_min, row_max), (col_min, col_max))``: the cells (may lie off the grid) that
    the instance's oriented box spans."""
    inst = scene.instance(instance_id)
    cos, sin = abs(math.cos(inst.yaw)), abs(math.sin(inst.yaw))
    hx = 0.5 * (inst.size[0] * cos + inst.size[1] * sin)
    hy = 0.5 * (inst.size[0] * sin + inst.size[1] * cos)
    frame = scene.frame
    rlo, clo = frame.to_cell(inst.center[0] - hx, inst.center[1] - hy)
    rhi, chi = frame.to_cell(inst.center[0] + hx, inst.center[1] + hy)
    return (rlo, rhi), (clo, chi)


def _box_distance(scene: Scene, instance_id: int, r0: int, r1: int, c0: int, c1: int) -> _F64:
    """(r1 - r0, c1 - c0) float: distance (m) from each cell centre of the window to the
    instance's oriented box (its ``center``, ``size`` and ``yaw`` in plan; 0 inside)."""
    inst = scene.instance(instance_id)
    frame = scene.frame
    res = frame.resolution
    gr, gc = np.mgrid[r0:r1, c0:c1]
    x = frame.x0 + (gc + 0.5) * res - inst.center[0]
    y = frame.y0 + (gr + 0.5) * res - inst.center[1]
    cos, sin = math.cos(inst.yaw), math.sin(inst.yaw)
    along = np.abs(x * cos + y * sin) - 0.5 * inst.size[0]
    across = np.abs(-x * sin + y * cos) - 0.5 * inst.size[1]
    return np.asarray(np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0)), dtype=np.float64)


def _footprint_view_points(
    scene: Scene,
    instance_id: int,
    rows: _I64,
    cols: _I64,
    radius: float,
    line_of_sight: bool,
    eye_height: float,
) -> BoolArray:
    """View points of one instance; see :func:`instance_view_points`."""
    frame = scene.frame
    h, w = frame.shape
    out = np.zeros((h, w), dtype=np.bool_)
    if len(rows) == 0:
        return out
    res = frame.resolution
    pad = int(math.ceil(radius / res)) + 1
    (br0, br1), (bc0, bc1) = _box_cells(scene, instance_id)
    r0 = max(min(int(rows.min()), br0) - pad, 0)
    r1 = min(max(int(rows.max()), br1) + pad + 1, h)
    c0 = max(min(int(cols.min()), bc0) - pad, 0)
    c1 = min(max(int(cols.max()), bc1) + pad + 1, w)
    sub_fp = np.zeros((r1 - r0, c1 - c0), dtype=np.bool_)
    sub_fp[rows - r0, cols - c0] = True
    _, (near_r, near_c) = ndimage.distance_transform_edt(~sub_fp, return_indices=True)
    # distance (m) from a cell centre to the nearest footprint cell's square (its extent)
    gr, gc = np.mgrid[0 : r1 - r0, 0 : c1 - c0]
    dy = np.maximum(np.abs(gr - near_r) - 0.5, 0.0)
    dx = np.maximum(np.abs(gc - near_c) - 0.5, 0.0)
    dist = np.hypot(dx, dy) * res
    dist = np.minimum(dist, _box_distance(scene, instance_id, r0, r1, c0, c1))
    cand = scene.navigable[r0:r1, c0:c1] & (dist <= radius + 1e-9)
    if line_of_sight and cand.any():
        cr, cc = np.nonzero(cand)
        tr, tc, tz = _surface_samples(scene, instance_id, rows, cols)
        seen = _visible_kernel(
            (cr + r0).astype(np.int64),
            (cc + c0).astype(np.int64),
            tr,
            tc,
            tz,
            scene.col_lo,
            scene.col_hi,
            scene.col_id,
            int(instance_id),
            float(eye_height),
        )
        cand[cr[~seen], cc[~seen]] = False
    out[r0:r1, c0:c1] = cand
    return out


def instance_view_points(
    scene: Scene,
    instance_id: int,
    radius: float = VIEW_POINT_RADIUS,
    *,
    line_of_sight: bool = True,
    eye_height: float = EYE_HEIGHT,
) -> BoolArray:
    """(H, W) bool: the instance's view points, habitat-lab's definition: navigable cells
    whose centre lies within ``radius`` metres of the instance's oriented box (habitat-lab
    measures the 1 m to the object's bounding box; the distance to the nearest footprint
    cell's square counts too, for footprints that stick out of a rasterised box), from which
    the instance can be seen.

    With ``line_of_sight`` (the default) a cell is kept when at least one point of the
    instance's surface (:func:`_surface_samples`: its footprint's edge cells at the bottom,
    middle and top of its intervals, and its top face) is seen in 3-D from the eye,
    ``eye_height`` metres (the camera height) above the cell's centre: the segment between
    them crosses no column interval of structure or of another instance. Without it, every
    navigable cell within ``radius`` counts (the plain 1 m rule).
    """
    rows, cols = np.nonzero(scene.footprint(instance_id))
    return _footprint_view_points(scene, instance_id, rows, cols, radius, line_of_sight, eye_height)


def goal_view_points(
    scene: Scene,
    category: str,
    radius: float = VIEW_POINT_RADIUS,
    *,
    line_of_sight: bool = True,
    eye_height: float = EYE_HEIGHT,
) -> BoolArray:
    """(H, W) bool: view points of any instance of ``category`` (union of
    :func:`instance_view_points`); all False if the scene has none.

    Raises:
        UnknownCategoryError: if ``category`` is not a known category name or alias.
    """
    cat = canonical_category(category)
    out = np.zeros(scene.frame.shape, dtype=np.bool_)
    instances = scene.instances_of(cat)
    if not instances:
        return out
    footprints = scene.footprints()
    for inst in instances:
        if inst.id not in footprints:
            continue
        rows, cols = footprints[inst.id]
        out |= _footprint_view_points(scene, inst.id, rows, cols, radius, line_of_sight, eye_height)
    return out


def sample_field(field: FloatArray, frame: GridFrame, x: float, y: float) -> float:
    """The field (m) at the cell containing world point ``(x, y)``.

    A point whose own cell is outside the grid or ``inf`` (it sits on the rim of the
    navigable area) snaps to its 8 neighbours: the least ``field + distance`` from the point
    to a neighbour's centre. ``inf`` when none of them is finite.
    """
    row, col = frame.to_cell(x, y)
    h, w = field.shape
    if 0 <= row < h and 0 <= col < w:
        v = float(field[row, col])
        if math.isfinite(v):
            return v
    best = math.inf
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r, c = row + dr, col + dc
            if (dr or dc) and 0 <= r < h and 0 <= c < w:
                v = float(field[r, c])
                if math.isfinite(v):
                    cx, cy = frame.to_world(r, c)
                    best = min(best, v + math.hypot(x - cx, y - cy))
    return best


@dataclass(frozen=True, eq=False)
class GoalDistance:
    """DistanceToGoal for one (scene, category): the geodesic field to the view points.

    ``field`` (H, W) float32 metres (see :func:`geodesic_field`), ``view_points`` (H, W)
    bool, ``instance_ids`` the goal instances. Build with :meth:`build`.
    """

    scene_name: str
    category: str
    frame: GridFrame
    field: FloatArray
    view_points: BoolArray
    instance_ids: tuple[int, ...]

    @classmethod
    def build(
        cls,
        scene: Scene,
        category: str,
        radius: float = VIEW_POINT_RADIUS,
        *,
        line_of_sight: bool = True,
    ) -> GoalDistance:
        """Compute the view points of ``category`` in ``scene`` and the field to them."""
        cat = canonical_category(category)
        vps = goal_view_points(scene, cat, radius, line_of_sight=line_of_sight)
        fld = geodesic_field(scene.navigable, vps, scene.frame.resolution)
        ids = tuple(inst.id for inst in scene.instances_of(cat))
        return cls(scene.name, cat, scene.frame, fld, vps, ids)

    @property
    def reachable(self) -> BoolArray:
        """(H, W) bool: cells from which a view point can be reached."""
        return np.asarray(np.isfinite(self.field), dtype=np.bool_)

    def distance(self, x: float, y: float) -> float:
        """Geodesic distance (m) from world point ``(x, y)`` to the nearest view point;
        ``inf`` if it is off the grid or cannot reach one (see :func:`sample_field`)."""
        return sample_field(self.field, self.frame, x, y)


def geodesic_distance(
    navigable: BoolArray,
    resolution: float,
    frame: GridFrame,
    a_xy: Sequence[float],
    b_xy: Sequence[float],
) -> float:
    """Point-to-point geodesic distance (m) from world point ``a_xy`` to ``b_xy``.

    The field is seeded at the cell containing ``b_xy`` and read at ``a_xy`` (snapping as in
    :func:`sample_field`). ``resolution`` is the cell size in metres (``frame.resolution``).
    ``inf`` when ``b_xy`` is off the grid or non-navigable, or the two are not connected.
    """
    nav = np.asarray(navigable, dtype=np.bool_)
    row, col = frame.to_cell(float(b_xy[0]), float(b_xy[1]))
    if not (0 <= row < nav.shape[0] and 0 <= col < nav.shape[1]) or not nav[row, col]:
        return math.inf
    sources = np.zeros(nav.shape, dtype=np.bool_)
    sources[row, col] = True
    fld = geodesic_field(nav, sources, resolution)
    return sample_field(fld, frame, float(a_xy[0]), float(a_xy[1]))
