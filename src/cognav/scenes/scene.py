"""One scene representation for every source (procedural, SemExp/Gibson, ProcTHOR).

A :class:`Scene` is a 2-D grid over the floor plan (``frame``, 5 cm cells by default) with

* ``navigable`` (H, W) bool: cells where the agent's *centre* may stand (already shrunk by
  the agent radius);
* vertical occupancy columns ``col_lo``/``col_hi``/``col_id`` (H, W, K): up to K intervals
  ``[lo, hi)`` in metres above the floor per cell, each owned by ``col_id`` (0 = structure:
  walls and unlabelled obstacles; k > 0 = ``instances[k - 1]``; -1 = empty slot);
* object instances with category, oriented 3-D box, what they stand on and their room;
* room polygons with types, where the source knows them;
* for scenes imported from a SemExp map, the raw map layers SemExp's own measures use
  (``semexp``, a :class:`SemexpLayers`; None for every other source).

The renderer ray-casts the columns; collision and geodesics use ``navigable``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, FloatArray, IntArray

#: Intervals per cell in the occupancy columns.
COLUMN_SLOTS = 6
#: Structure id in ``col_id`` (walls, unlabelled obstacles).
STRUCTURE_ID = 0
EMPTY_ID = -1
#: Agent radius (m) and height (m) of the HM3D ObjectNav agent.
AGENT_RADIUS = 0.18
AGENT_HEIGHT = 0.88
#: Intervals entirely below this height (m) can be stepped over (rugs, thresholds).
MAX_CLIMB = 0.05


@dataclass
class ObjectInstance:
    """An object: oriented box ``center`` (x, y, z mid-height, m), ``size`` (length along its
    yaw axis, width, height; m) and ``yaw`` (rad). ``on``: id of the instance it stands on."""

    id: int
    category: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    on: int | None = None
    room: int | None = None
    source_name: str = ""

    @property
    def bottom(self) -> float:
        return self.center[2] - self.size[2] / 2.0

    @property
    def top(self) -> float:
        return self.center[2] + self.size[2] / 2.0


@dataclass
class Room:
    """A room: ``polygon`` (N, 2) float64 world x/y in metres, ``type`` from ``ROOM_TYPES``."""

    id: int
    type: str
    polygon: npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SemexpLayers:
    """The raw layers of a SemExp map, kept for SemExp's own measurement protocol
    (:mod:`cognav.sim.protocols`), in the scene's grid orientation (the SemExp map flipped on
    both axes, see :mod:`cognav.scenes.semexp`).

    ``floor``: (H, W) bool, channel 0 as stored (speckled, neither closed nor cut by
    objects). ``channels``: canonical category -> (H, W) bool, the raw object channels 1-15,
    every set cell (one-cell noise included, as SemExp's goal maps use them).
    """

    floor: BoolArray
    channels: Mapping[str, BoolArray]

    def category(self, category: str) -> BoolArray:
        """(H, W) bool: the cells of a canonical category's channel (all False if the map
        has no channel for it)."""
        found = self.channels.get(category)
        if found is None:
            return np.zeros(self.floor.shape, dtype=np.bool_)
        return found


@dataclass
class Scene:
    """A single-floor indoor scene; see the module docstring for the layers."""

    name: str
    source: str
    frame: GridFrame
    navigable: BoolArray
    col_lo: FloatArray
    col_hi: FloatArray
    col_id: IntArray
    instances: list[ObjectInstance] = field(default_factory=list)
    rooms: list[Room] = field(default_factory=list)
    ceiling_height: float = 2.6
    #: Habitat y of this floor (metres), used when writing/reading episode files.
    floor_height: float = 0.0
    #: The raw SemExp map layers (scenes imported from a SemExp ``*.pbz2`` only).
    semexp: SemexpLayers | None = None

    def instance(self, instance_id: int) -> ObjectInstance:
        """The instance with this id (ids start at 1)."""
        inst = self.instances[instance_id - 1]
        assert inst.id == instance_id
        return inst

    def instances_of(self, category: str) -> list[ObjectInstance]:
        """All instances of a canonical category."""
        return [i for i in self.instances if i.category == category]

    def categories(self) -> set[str]:
        """The categories present."""
        return {i.category for i in self.instances}

    def footprint(self, instance_id: int) -> BoolArray:
        """(H, W) bool: cells any of whose column intervals belong to the instance."""
        return np.asarray((self.col_id == instance_id).any(axis=2), dtype=np.bool_)

    def footprints(self) -> dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]]:
        """Instance id -> (rows, cols) of its footprint cells, for all instances at once."""
        rr, cc, kk = np.nonzero(self.col_id > 0)
        ids = self.col_id[rr, cc, kk]
        out: dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]] = {}
        order = np.argsort(ids, kind="stable")
        ids, rr, cc = ids[order], rr[order], cc[order]
        bounds = np.flatnonzero(np.diff(ids)) + 1
        for seg_r, seg_c, seg_i in zip(
            np.split(rr, bounds), np.split(cc, bounds), np.split(ids, bounds), strict=True
        ):
            if len(seg_i):
                out[int(seg_i[0])] = (seg_r.astype(np.int64), seg_c.astype(np.int64))
        return out

    def room_at(self, x: float, y: float) -> Room | None:
        """The room whose polygon contains the world point, if rooms are known."""
        for room in self.rooms:
            if point_in_polygon(x, y, room.polygon):
                return room
        return None


def empty_columns(shape: tuple[int, int]) -> tuple[FloatArray, FloatArray, IntArray]:
    """Fresh (H, W, K) ``col_lo``, ``col_hi``, ``col_id`` arrays with every slot empty."""
    h, w = shape
    lo = np.zeros((h, w, COLUMN_SLOTS), dtype=np.float32)
    hi = np.zeros((h, w, COLUMN_SLOTS), dtype=np.float32)
    ids = np.full((h, w, COLUMN_SLOTS), EMPTY_ID, dtype=np.int32)
    return lo, hi, ids


def add_interval(
    col_lo: FloatArray,
    col_hi: FloatArray,
    col_id: IntArray,
    mask: BoolArray,
    lo: float,
    hi: float,
    owner: int,
) -> None:
    """Add the interval ``[lo, hi)`` owned by ``owner`` to every cell in ``mask`` (in place).

    Each cell takes the first empty slot; a cell whose K slots are full keeps its first
    K - 1 intervals and has its last slot replaced (the newest object wins there).
    """
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return
    free = col_id[rows, cols] == EMPTY_ID  # (N, K)
    has_free = free.any(axis=1)
    slot = np.where(has_free, free.argmax(axis=1), COLUMN_SLOTS - 1)
    col_lo[rows, cols, slot] = lo
    col_hi[rows, cols, slot] = hi
    col_id[rows, cols, slot] = owner


def box_mask(
    frame: GridFrame, center_xy: tuple[float, float], size_xy: tuple[float, float], yaw: float
) -> BoolArray:
    """(H, W) bool: cells whose centre lies inside an oriented rectangle.

    ``size_xy`` is (length along ``yaw``, width across it) in metres. A rectangle smaller
    than a cell still marks the cell containing its centre.
    """
    h, w = frame.shape
    cx, cy = center_xy
    half = 0.5 * math.hypot(*size_xy) + frame.resolution
    r0, c0 = frame.to_cell(cx - half, cy - half)
    r1, c1 = frame.to_cell(cx + half, cy + half)
    r0, c0 = max(r0, 0), max(c0, 0)
    r1, c1 = min(r1, h - 1), min(c1, w - 1)
    mask = np.zeros((h, w), dtype=np.bool_)
    if r1 < r0 or c1 < c0:
        return mask
    rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    xs, ys = frame.cells_to_world(rr, cc)
    dx, dy = xs - cx, ys - cy
    ca, sa = math.cos(yaw), math.sin(yaw)
    u = dx * ca + dy * sa
    v = -dx * sa + dy * ca
    inside = (np.abs(u) <= size_xy[0] / 2.0) & (np.abs(v) <= size_xy[1] / 2.0)
    mask[r0 : r1 + 1, c0 : c1 + 1] = inside
    row, col = frame.to_cell(cx, cy)
    if not inside.any() and frame.inside(row, col):
        mask[row, col] = True
    return mask


def polygon_mask(frame: GridFrame, polygon: npt.NDArray[np.float64]) -> BoolArray:
    """(H, W) bool: cells whose centre lies inside a simple polygon (N, 2) in world metres."""
    from skimage.draw import polygon as draw_polygon

    rows = (polygon[:, 1] - frame.y0) / frame.resolution - 0.5
    cols = (polygon[:, 0] - frame.x0) / frame.resolution - 0.5
    rr, cc = draw_polygon(rows, cols, shape=frame.shape)  # type: ignore[no-untyped-call]
    mask = np.zeros(frame.shape, dtype=np.bool_)
    mask[rr, cc] = True
    return mask


def point_in_polygon(x: float, y: float, polygon: npt.NDArray[np.float64]) -> bool:
    """Even-odd test of a world point against a polygon (N, 2)."""
    inside = False
    n = len(polygon)
    for i in range(n):
        x1, y1 = polygon[i]
        x2, y2 = polygon[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < xc:
                inside = not inside
    return inside


def blocking_mask(
    col_lo: FloatArray,
    col_hi: FloatArray,
    col_id: IntArray,
    agent_height: float = AGENT_HEIGHT,
    max_climb: float = MAX_CLIMB,
) -> BoolArray:
    """(H, W) bool: cells with an interval the agent's body would hit.

    An interval blocks if it reaches above ``max_climb`` and starts below ``agent_height``
    (so a picture hung at 1.2 m does not block, a table does).
    """
    blocking = (col_id != EMPTY_ID) & (col_hi > max_climb) & (col_lo < agent_height)
    return np.asarray(blocking.any(axis=2), dtype=np.bool_)


def navigable_from_floor(
    floor: BoolArray, blocking: BoolArray, resolution: float, radius: float = AGENT_RADIUS
) -> BoolArray:
    """Cells where the agent's centre may stand: floor cells at least ``radius`` metres from
    any blocking cell or the edge of the floor."""
    solid = blocking | ~floor
    dist = ndimage.distance_transform_edt(~solid) * resolution
    return np.asarray(dist > radius, dtype=np.bool_)


def largest_component(mask: BoolArray) -> BoolArray:
    """The largest 8-connected component of a boolean mask (empty stays empty)."""
    labels, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        return mask.copy()
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return np.asarray(labels == int(sizes.argmax()), dtype=np.bool_)
