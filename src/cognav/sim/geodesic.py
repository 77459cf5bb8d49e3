"""Geodesic distances on a scene's navigable grid, and ObjectNav goal view points.

Distances come from the Fast Marching Method (:func:`skfmm.distance`) on the ``navigable``
mask of a :class:`~cognav.scenes.scene.Scene`. FMM treats cells as grid nodes, so every
distance here is measured between **cell centres**, in metres.

ObjectNav's goal is not the object itself but its *view points*: navigable places within
``radius`` (1 m) of an instance of the target category from which it can be seen
(habitat-lab's ``DistanceToGoal`` with ``distance_to: VIEW_POINTS``). The episode's
*shortest path length* (Habitat's ``info.geodesic_distance``) is the geodesic from the start
to the nearest view point of any instance of the category; :class:`GoalDistance` holds
that field for one (scene, category).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import skfmm
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, Camera, FloatArray
from cognav.scenes.categories import canonical_category
from cognav.scenes.scene import STRUCTURE_ID, Scene

#: Radius (m) around an object's footprint within which a navigable cell is a view point.
VIEW_POINT_RADIUS = 1.0
#: Height (m) of the line of sight used to test whether walls hide an object.
EYE_HEIGHT = Camera().height_m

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


def _footprint_view_points(
    frame: GridFrame,
    navigable: BoolArray,
    footprint: BoolArray,
    radius: float,
    occluders: BoolArray | None,
) -> BoolArray:
    """View points of one footprint; see :func:`instance_view_points`."""
    h, w = footprint.shape
    out = np.zeros((h, w), dtype=np.bool_)
    rows, cols = np.nonzero(footprint)
    if len(rows) == 0:
        return out
    res = frame.resolution
    pad = int(math.ceil(radius / res)) + 1
    r0, r1 = max(int(rows.min()) - pad, 0), min(int(rows.max()) + pad + 1, h)
    c0, c1 = max(int(cols.min()) - pad, 0), min(int(cols.max()) + pad + 1, w)
    sub_fp = footprint[r0:r1, c0:c1]
    dist, (near_r, near_c) = ndimage.distance_transform_edt(~sub_fp, return_indices=True)
    cand = navigable[r0:r1, c0:c1] & (dist * res <= radius + 1e-9)
    if occluders is not None and cand.any():
        cr, cc = np.nonzero(cand)
        tr, tc = near_r[cr, cc], near_c[cr, cc]
        n_samples = int(math.ceil(4.0 * float(dist[cr, cc].max()))) + 2
        t = np.linspace(0.0, 1.0, n_samples)[None, :]
        sr = np.floor((cr[:, None] + 0.5) + t * (tr - cr)[:, None]).astype(np.int64)
        sc = np.floor((cc[:, None] + 0.5) + t * (tc - cc)[:, None]).astype(np.int64)
        blocking = occluders[r0:r1, c0:c1] & ~sub_fp
        hidden = blocking[sr, sc].any(axis=1)
        cand[cr[hidden], cc[hidden]] = False
    out[r0:r1, c0:c1] = cand
    return out


def instance_view_points(
    scene: Scene,
    instance_id: int,
    radius: float = VIEW_POINT_RADIUS,
    *,
    line_of_sight: bool = True,
) -> BoolArray:
    """(H, W) bool: navigable cells whose centre lies within ``radius`` metres (Euclidean,
    centre to centre) of the instance's footprint.

    With ``line_of_sight`` (the default) a cell is dropped when a wall
    (:func:`structure_occluders`) stands on the segment to its nearest footprint cell, so that
    the far side of a wall does not count as seeing the object (Habitat's view points are
    filtered by visibility too).
    """
    occluders = structure_occluders(scene) if line_of_sight else None
    return _footprint_view_points(
        scene.frame, scene.navigable, scene.footprint(instance_id), radius, occluders
    )


def goal_view_points(
    scene: Scene,
    category: str,
    radius: float = VIEW_POINT_RADIUS,
    *,
    line_of_sight: bool = True,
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
    occluders = structure_occluders(scene) if line_of_sight else None
    footprints = scene.footprints()
    for inst in instances:
        if inst.id not in footprints:
            continue
        fp = np.zeros(scene.frame.shape, dtype=np.bool_)
        fp[footprints[inst.id]] = True
        out |= _footprint_view_points(scene.frame, scene.navigable, fp, radius, occluders)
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
