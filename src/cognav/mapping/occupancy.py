"""The agent's top-down occupancy map, built online from depth and pose.

Layout: four M x M layers at ``resolution`` metres per cell (default 960 x 960 at 5 cm, 48 m
square), in the agent map frame of the issue-3 contract: a :class:`GridFrame` centred on the
episode's first pose (``x0 = start.x - M * res / 2``, same for y), rows along world y and
columns along world x. The layers are separate arrays (each C-contiguous, so that crops and
morphology stay cheap):

* ``obstacle`` (M, M) bool: a depth point with height in the obstacle band
  ``[obstacle_min_height, obstacle_max_height]`` fell in the cell;
* ``explored`` (M, M) bool: the camera saw the cell (see below);
* ``visited`` (M, M) bool: the agent's trajectory (cells its centre passed through);
* ``instance_ids`` (M, M) int32: projected instances, 0 = none, ``k > 0`` = the cognitive
  map's instance id ``k``; written only through :meth:`OccupancyMap.mark_instance`,
  :meth:`OccupancyMap.clear_instance` and :meth:`OccupancyMap.set_instance_layer`.

:meth:`OccupancyMap.layers` stacks them into the issue's M x M x 4 float32 array (channel 3
holds the instance ids as floats, exact below 2**24).

Height band. The agent is 0.88 m tall and steps over things lower than 5 cm (the embedded
simulator's ``MAX_CLIMB``). Points between 0.10 m and 1.00 m are obstacles by default: 5 cm
of margin above the climbable height, and 12 cm above the agent so that pictures, shelves
above head height, door lintels and the upper parts of walls do not block (walls are tall, so
their lower part is in the band anyway). Points below the band are floor.

Explored area (what the camera actually saw), per frame:

1. every back-projected point below the band's top marks its own cell explored;
2. free rays: the horizontal footprint of a pixel's ray counts as seen free where the ray is
   at most ``free_ray_height`` (default 0.5 m) above the floor and before it hits anything:
   something standing there taller than that would have been hit. A camera 0.88 m up and
   level cannot see the floor closer than about 1.4 m, and its lowest rays come down to
   0.5 m only about 0.6 m ahead; a camera tilted down sees (and frees) the floor right in
   front of the agent. Pixels are grouped into azimuth bins (one per sampled image column);
   per bin, the union of its pixels' free segments is taken from the nearest start to the
   farthest end, cut at the nearest obstacle point of the bin, then consecutive bins are
   filled as a fan of sub-rays no farther apart than half a cell;
3. the agent's own footprint (a disk of ``footprint_radius``) is explored, and obstacle
   cells there are cleared (the agent stands on it).

Missing depth (0.0: nothing in ``[min_depth, max_depth]``). A descending ray whose floor
intersection lies within ``[min_depth, max_depth]`` cannot have seen nothing, so a 0 there
means something closer than ``min_depth`` covers it: its bin gets no free space from
missing readings. A ray whose floor intersection lies beyond ``max_depth`` read 0 because
nothing was in range: if its bin is not blocked as above, the ray counts as free (below
``free_ray_height``) out to its ``max_depth`` point. No free space extends beyond
``max_free_range`` metres from the camera.

Cost per :meth:`OccupancyMap.update`: a numba kernel over the ``stride``-sampled pixels and
a fan fill over the bins; it touches only cells near the agent, never the whole map.
"""

from __future__ import annotations

import colorsys
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar, cast

import cv2
import numba
import numpy as np
import numpy.typing as npt
from pydantic import Field, ValidationInfo, field_validator

from cognav.core.config import Config
from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, ByteArray, Camera, FloatArray, IntArray, Observation, Pose

__all__ = ["OccupancyConfig", "OccupancyMap", "dilate_cells"]

_F = TypeVar("_F", bound=Callable[..., Any])

#: Colours of :meth:`OccupancyMap.visualize` (RGB).
UNKNOWN_RGB: tuple[int, int, int] = (232, 232, 232)
FREE_RGB: tuple[int, int, int] = (255, 255, 255)
OBSTACLE_RGB: tuple[int, int, int] = (70, 70, 70)
TRAJECTORY_RGB: tuple[int, int, int] = (220, 40, 40)


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


def _jit_helper(fn: _F) -> _F:
    """:func:`_jit` without numba's reference counting, for helpers that the kernels call
    per cell or per pixel and that allocate nothing: with it, every call of a function
    taking arrays costs an atomic increment and decrement per array."""
    njit: Any = numba.njit  # the stubs do not know the flag
    return cast(_F, njit(cache=True, _nrt=False)(fn))


class OccupancyConfig(Config):
    """Occupancy map settings; lengths in metres.

    ``size``: cells per side (M, >= 8); ``resolution``: cell size (> 0);
    ``obstacle_min_height`` / ``obstacle_max_height``: the obstacle height band
    (``0 <= min < max``); ``free_ray_height``: a ray lower than this frees the cells below it;
    ``max_free_range``: free space ends this far from the camera (> 0); ``stride``: use every
    ``stride``-th pixel in both directions (>= 1); ``footprint_radius``: the agent's own disk,
    marked explored and obstacle-free; ``obstacle_dilation``: radius by which
    :meth:`OccupancyMap.traversable` grows obstacles (the agent radius). Lengths other than
    ``resolution`` and ``max_free_range`` are >= 0.

    Raises:
        ConfigError: naming the field (``occupancy.<field>``), for a bad value or key.
    """

    _section: ClassVar[str] = "occupancy"

    size: int = Field(default=960, ge=8)
    resolution: float = Field(default=0.05, gt=0)
    obstacle_min_height: float = Field(default=0.10, ge=0)
    obstacle_max_height: float = 1.00
    free_ray_height: float = Field(default=0.50, ge=0)
    max_free_range: float = Field(default=5.0, gt=0)
    stride: int = Field(default=1, ge=1)
    footprint_radius: float = Field(default=0.15, ge=0)
    obstacle_dilation: float = Field(default=0.18, ge=0)

    @field_validator("obstacle_max_height")
    @classmethod
    def _band(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("obstacle_min_height")
        if low is not None and not low < value:
            raise ValueError(f"must be > obstacle_min_height ({low}), got {value}")
        return value


def dilate_cells(mask: BoolArray, radius_cells: float) -> BoolArray:
    """Grow a boolean grid by a disk of ``radius_cells`` (cells whose centre lies within that
    distance of a set cell become set). Returns a new (H, W) bool array."""
    r = int(math.floor(radius_cells))
    if r <= 0 or not mask.any():
        return mask.copy()
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    kernel = ((yy * yy + xx * xx) <= radius_cells * radius_cells + 1e-9).astype(np.uint8)
    out = cv2.dilate(mask.astype(np.uint8), kernel)
    return np.asarray(out > 0, dtype=np.bool_)


@dataclass(frozen=True, eq=False)
class _PixelTable:
    """Sampled pixels of one camera, tilt, stride and free-ray height, with their ray
    geometry.

    The sampled pixels form a grid: image rows ``rows`` (only those whose rays point
    forward of the vertical) by image columns ``cols``; a ray's components per unit of
    z-depth are separable: ``fwd`` (along the heading) and ``up`` (vertical) depend on the
    row only, ``right`` on the column only. Per pixel of the grid (row-major, ``len(rows) *
    len(cols)``): ``horiz`` the horizontal length per unit of z-depth, ``rho_a`` the
    horizontal distance (m) from which the ray is at most the free-ray height above the floor
    (``1e30``: never), ``miss`` what a missing reading (0.0) of the pixel says (0: nothing,
    1: something nearer than ``min_depth`` hides the floor, 2: free out to its
    ``max_depth`` point) and ``bin`` its azimuth bin. Per bin: ``bin_phi`` the azimuth
    relative to the heading (radians, CCW).
    """

    rows: npt.NDArray[np.int64]
    cols: npt.NDArray[np.int64]
    fwd: npt.NDArray[np.float64]
    up: npt.NDArray[np.float64]
    right: npt.NDArray[np.float64]
    horiz: npt.NDArray[np.float64]
    rho_a: npt.NDArray[np.float64]
    miss: npt.NDArray[np.int8]
    bin: npt.NDArray[np.int32]
    bin_phi: npt.NDArray[np.float64]


#: "Never" for the free-ray start of a ray that stays above the free-ray height.
_BIG = 1.0e30


@functools.lru_cache(maxsize=32)
def _pixel_table(camera: Camera, tilt: float, stride: int, free_h: float) -> _PixelTable:
    us = np.arange(0, camera.width, stride, dtype=np.int64)
    vs = np.arange(0, camera.height, stride, dtype=np.int64)
    r_col = (us - camera.cx) / camera.fx
    d_row = (vs - camera.cy) / camera.fy
    ct, st = math.cos(tilt), math.sin(tilt)
    w_row = ct + d_row * st
    up_row = st - d_row * ct
    keep = w_row > 1e-6  # rays that point at or behind the vertical have no azimuth
    vs, w_row, up_row = vs[keep], w_row[keep], up_row[keep]
    w = np.repeat(w_row, len(us))
    up = np.repeat(up_row, len(us))
    r = np.tile(r_col, len(vs))
    alpha = r / w
    n_bins = max(1, len(us))
    if alpha.size:
        amin, amax = float(alpha.min()), float(alpha.max())
    else:
        amin = amax = 0.0
    span = amax - amin
    if n_bins == 1 or span <= 1e-12:
        bins = np.zeros(alpha.shape[0], dtype=np.int32)
        bin_alpha = np.full(n_bins, amin)
    else:
        bins = np.rint((alpha - amin) / span * (n_bins - 1)).astype(np.int32)
        bin_alpha = amin + np.arange(n_bins) * (span / (n_bins - 1))
    horiz = np.hypot(w, r)
    # What _integrate computed per pixel and frame before: where the ray comes down to the
    # free-ray height, and what a missing reading means (the same float operations).
    oz = float(camera.height_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = up / horiz  # height change per metre of horizontal travel
        descending = g < 0.0
        high = oz > free_h
        rho_a = np.where(descending, (free_h - oz) / g, _BIG) if high else np.zeros_like(g)
        t_floor = (-oz / g) / horiz
    miss = np.zeros(g.shape[0], dtype=np.int8)
    lo, hi = float(camera.min_depth), float(camera.max_depth)
    hidden = descending & (lo <= t_floor) & (t_floor <= hi)
    beyond = descending & ~hidden & (t_floor > hi) & (rho_a < hi * horiz)
    miss[hidden] = 1
    miss[beyond] = 2
    table = _PixelTable(
        rows=np.ascontiguousarray(vs),
        cols=np.ascontiguousarray(us),
        fwd=np.ascontiguousarray(w_row),
        up=np.ascontiguousarray(up_row),
        right=np.ascontiguousarray(r_col),
        horiz=np.ascontiguousarray(horiz),
        rho_a=np.ascontiguousarray(rho_a, dtype=np.float64),
        miss=miss,
        bin=np.ascontiguousarray(bins),
        bin_phi=np.ascontiguousarray(-np.arctan(bin_alpha)),
    )
    for arr in (
        table.rows,
        table.cols,
        table.fwd,
        table.up,
        table.right,
        table.horiz,
        table.rho_a,
        table.miss,
        table.bin,
        table.bin_phi,
    ):
        arr.flags.writeable = False
    return table


@_jit_helper
def _cell(v: float, res: float, inv: float) -> int:
    """``floor(v / res)`` as an int, from a product with ``inv = 1 / res``: the product is
    within a few ulps of the quotient, so the two floors can only differ when it lies that
    close to an integer, and there the quotient itself decides."""
    q = v * inv
    f = math.floor(q)
    tol = 1e-9 * (abs(q) + 1.0)
    if q - f < tol or f + 1.0 - q < tol:
        f = math.floor(v / res)
    return int(f)


@_jit_helper
def _mark(explored: npt.NDArray[np.bool_], r: int, c: int, bounds: npt.NDArray[np.int64]) -> None:
    if explored[r, c]:
        return  # written before, so already inside the bounds
    explored[r, c] = True
    if r < bounds[0]:
        bounds[0] = r
    if r > bounds[1]:
        bounds[1] = r
    if c < bounds[2]:
        bounds[2] = c
    if c > bounds[3]:
        bounds[3] = c


@_jit_helper
def _march(
    explored: npt.NDArray[np.bool_],
    bounds: npt.NDArray[np.int64],
    ox: float,
    oy: float,
    ang: float,
    near: float,
    far: float,
    x0: float,
    y0: float,
    res: float,
) -> None:
    """Mark the cells along a horizontal ray from ``near`` to ``far`` metres explored."""
    m_rows, m_cols = explored.shape
    dx = math.cos(ang)
    dy = math.sin(ang)
    step = 0.5 * res
    inv = 1.0 / res
    rho = near
    last_r = -1
    last_c = -1
    while rho < far:
        c = _cell(ox + rho * dx - x0, res, inv)
        r = _cell(oy + rho * dy - y0, res, inv)
        if (r != last_r or c != last_c) and 0 <= r < m_rows and 0 <= c < m_cols:
            _mark(explored, r, c, bounds)
        last_r = r
        last_c = c
        rho += step


@_jit
def _integrate(
    depth: npt.NDArray[np.float32],
    width: int,
    rows: npt.NDArray[np.int64],
    cols: npt.NDArray[np.int64],
    fwd: npt.NDArray[np.float64],
    up: npt.NDArray[np.float64],
    right: npt.NDArray[np.float64],
    horiz: npt.NDArray[np.float64],
    rho_a: npt.NDArray[np.float64],
    miss: npt.NDArray[np.int8],
    pix_bin: npt.NDArray[np.int32],
    bin_phi: npt.NDArray[np.float64],
    ox: float,
    oy: float,
    oz: float,
    yaw: float,
    x0: float,
    y0: float,
    res: float,
    obs_lo: float,
    obs_hi: float,
    max_depth: float,
    max_free: float,
    obstacle: npt.NDArray[np.bool_],
    explored: npt.NDArray[np.bool_],
    bounds: npt.NDArray[np.int64],
) -> int:
    """Integrate one depth frame (flat, ``width`` pixels per image row); returns the number
    of new obstacle points in the map."""
    m_rows, m_cols = obstacle.shape
    n_bins = bin_phi.shape[0]
    big = _BIG
    near = np.full(n_bins, big)
    far = np.zeros(n_bins)
    obst = np.full(n_bins, big)
    mr_near = np.full(n_bins, big)
    mr_far = np.zeros(n_bins)
    blocked = np.zeros(n_bins, dtype=np.bool_)
    cy = math.cos(yaw)
    sy = math.sin(yaw)
    inv = 1.0 / res
    n_obstacle = 0
    n_cols = cols.shape[0]
    for j in range(rows.shape[0]):
        base = rows[j] * width
        w = fwd[j]
        upj = up[j]
        for i in range(n_cols):
            k = j * n_cols + i
            t = depth[base + cols[i]]
            b = pix_bin[k]
            if t > 0.0 and t == t:
                rr = right[i]
                px = ox + t * (w * cy + rr * sy)
                py = oy + t * (w * sy - rr * cy)
                pz = oz + t * upj
                rho = t * horiz[k]
                if pz < obs_lo:
                    c = _cell(px - x0, res, inv)
                    r = _cell(py - y0, res, inv)
                    if 0 <= r < m_rows and 0 <= c < m_cols:
                        _mark(explored, r, c, bounds)
                elif pz <= obs_hi:
                    c = _cell(px - x0, res, inv)
                    r = _cell(py - y0, res, inv)
                    if 0 <= r < m_rows and 0 <= c < m_cols:
                        _mark(explored, r, c, bounds)
                        if not obstacle[r, c]:
                            obstacle[r, c] = True
                            n_obstacle += 1
                    if rho < obst[b]:
                        obst[b] = rho
                ra = rho_a[k]
                if ra < rho:
                    if ra < near[b]:
                        near[b] = ra
                    if rho > far[b]:
                        far[b] = rho
            else:
                code = miss[k]
                if code == 1:
                    blocked[b] = True  # something nearer than min_depth hides the floor
                elif code == 2:
                    rho_max = max_depth * horiz[k]
                    ra = rho_a[k]
                    if ra < mr_near[b]:
                        mr_near[b] = ra
                    if rho_max > mr_far[b]:
                        mr_far[b] = rho_max
    valid = np.zeros(n_bins, dtype=np.bool_)
    for b in range(n_bins):
        if not blocked[b]:
            if mr_near[b] < near[b]:
                near[b] = mr_near[b]
            if mr_far[b] > far[b]:
                far[b] = mr_far[b]
        if obst[b] < far[b]:
            far[b] = obst[b]
        if max_free < far[b]:
            far[b] = max_free
        valid[b] = near[b] < far[b]
    half = 0.5 * res
    for b in range(n_bins):
        if not valid[b]:
            continue
        if b + 1 < n_bins and valid[b + 1]:
            dphi = bin_phi[b + 1] - bin_phi[b]
            reach = max(far[b], far[b + 1])
            n_sub = int(math.ceil(reach * abs(dphi) / half)) + 1
            for j in range(n_sub):
                f = j / n_sub
                _march(
                    explored,
                    bounds,
                    ox,
                    oy,
                    yaw + bin_phi[b] + f * dphi,
                    near[b] + f * (near[b + 1] - near[b]),
                    far[b] + f * (far[b + 1] - far[b]),
                    x0,
                    y0,
                    res,
                )
        else:
            _march(explored, bounds, ox, oy, yaw + bin_phi[b], near[b], far[b], x0, y0, res)
    return n_obstacle


@_jit_helper
def _stand(
    explored: npt.NDArray[np.bool_],
    obstacle: npt.NDArray[np.bool_],
    r0: int,
    r1: int,
    c0: int,
    c1: int,
    row: int,
    col: int,
    x0: float,
    y0: float,
    res: float,
    x: float,
    y: float,
    r2: float,
) -> None:
    """The agent's footprint in the cells ``[r0, r1) x [c0, c1)``: those whose centre lies
    within ``sqrt(r2)`` of world ``(x, y)``, and its own cell ``(row, col)``, become explored
    and obstacle-free."""
    m_rows, m_cols = explored.shape
    for r in range(r0, r1):
        dy = y0 + (r + 0.5) * res - y
        for c in range(c0, c1):
            dx = x0 + (c + 0.5) * res - x
            if dx * dx + dy * dy <= r2 or (r == row and c == col):
                explored[r, c] = True
                obstacle[r, c] = False


def _instance_palette(max_id: int) -> ByteArray:
    """(max_id + 1, 3) uint8 colours, one per instance id (id 0 unused)."""
    pal = np.zeros((max_id + 1, 3), dtype=np.uint8)
    for k in range(1, max_id + 1):
        h = (k * 0.6180339887498949) % 1.0
        rgb = colorsys.hsv_to_rgb(h, 0.65, 0.9)
        pal[k] = [int(255 * ch) for ch in rgb]
    return pal


class OccupancyMap:
    """Top-down occupancy, explored area, trajectory and instance layers (module docstring).

    Usage: ``reset(start_pose)`` once per episode, then ``update(observation)`` every step.
    The layers are public arrays; treat them as read-only outside this class.
    """

    def __init__(self, config: OccupancyConfig | None = None) -> None:
        self.config = config or OccupancyConfig()
        m = self.config.size
        self.obstacle: BoolArray = np.zeros((m, m), dtype=np.bool_)
        self.explored: BoolArray = np.zeros((m, m), dtype=np.bool_)
        self.visited: BoolArray = np.zeros((m, m), dtype=np.bool_)
        self.instance_ids: IntArray = np.zeros((m, m), dtype=np.int32)
        self._frame: GridFrame | None = None
        self._pose: Pose | None = None
        self._bounds = np.array([m, -1, m, -1], dtype=np.int64)  # rmin, rmax, cmin, cmax
        self.steps = 0

    # ------------------------------------------------------------------ frame
    @property
    def frame(self) -> GridFrame:
        """The map's grid frame (set by :meth:`reset`)."""
        if self._frame is None:
            raise RuntimeError("OccupancyMap: call reset(start_pose) first")
        return self._frame

    @property
    def pose(self) -> Pose:
        """The latest agent pose (world frame)."""
        if self._pose is None:
            raise RuntimeError("OccupancyMap: call reset(start_pose) first")
        return self._pose

    @property
    def agent_cell(self) -> tuple[int, int]:
        """``(row, col)`` of the agent's latest position."""
        return self.frame.to_cell(self.pose.x, self.pose.y)

    @property
    def bounds(self) -> tuple[int, int, int, int] | None:
        """``(row_min, row_max, col_min, col_max)`` inclusive of every cell ever written
        (explored, obstacle, visited or instance); ``None`` before anything was written."""
        r0, r1, c0, c1 = (int(v) for v in self._bounds)
        if r1 < r0:
            return None
        return r0, r1, c0, c1

    def crop_box(self, margin: int = 0) -> tuple[int, int, int, int]:
        """``(row_start, row_stop, col_start, col_stop)`` slice bounds of :attr:`bounds`
        grown by ``margin`` cells and clipped to the map (the whole map before any write)."""
        m = self.config.size
        b = self.bounds
        if b is None:
            return 0, m, 0, m
        r0, r1, c0, c1 = b
        return (
            max(r0 - margin, 0),
            min(r1 + margin + 1, m),
            max(c0 - margin, 0),
            min(c1 + margin + 1, m),
        )

    def _touch(self, r0: int, r1: int, c0: int, c1: int) -> None:
        b = self._bounds
        b[0] = min(int(b[0]), r0)
        b[1] = max(int(b[1]), r1)
        b[2] = min(int(b[2]), c0)
        b[3] = max(int(b[3]), c1)

    # --------------------------------------------------------------- episode
    def reset(self, start_pose: Pose) -> None:
        """Clear every layer and centre the map frame on ``start_pose``."""
        cfg = self.config
        m = cfg.size
        half = m * cfg.resolution / 2.0
        self._frame = GridFrame(
            x0=start_pose.x - half, y0=start_pose.y - half, resolution=cfg.resolution, shape=(m, m)
        )
        self.obstacle.fill(False)
        self.explored.fill(False)
        self.visited.fill(False)
        self.instance_ids.fill(0)
        self._bounds[:] = (m, -1, m, -1)
        self._pose = None
        self.steps = 0

    def update(self, observation: Observation) -> None:
        """Integrate one observation (depth, pose, tilt, camera) into the layers.

        Raises:
            RuntimeError: before :meth:`reset`.
            ValueError: if the depth image does not match the observation's camera.
        """
        frame = self.frame
        cfg = self.config
        cam = observation.camera
        depth = observation.depth
        if depth.shape != (cam.height, cam.width):
            raise ValueError(
                f"depth shape {depth.shape} does not match the camera ({cam.height}, {cam.width})"
            )
        pose = observation.pose
        table = _pixel_table(cam, float(observation.tilt), cfg.stride, float(cfg.free_ray_height))
        flat = np.ascontiguousarray(depth, dtype=np.float32).ravel()
        _integrate(
            flat,
            int(cam.width),
            table.rows,
            table.cols,
            table.fwd,
            table.up,
            table.right,
            table.horiz,
            table.rho_a,
            table.miss,
            table.bin,
            table.bin_phi,
            float(pose.x),
            float(pose.y),
            float(cam.height_m),
            float(pose.yaw),
            float(frame.x0),
            float(frame.y0),
            float(frame.resolution),
            float(cfg.obstacle_min_height),
            float(cfg.obstacle_max_height),
            float(cam.max_depth),
            float(cfg.max_free_range),
            self.obstacle,
            self.explored,
            self._bounds,
        )
        self._mark_agent(pose)
        self.steps += 1

    def _mark_agent(self, pose: Pose) -> None:
        """Footprint disk explored and obstacle-free; trajectory segment since the last pose."""
        frame = self.frame
        m = self.config.size
        res = frame.resolution
        row, col = frame.to_cell(pose.x, pose.y)
        rad = self.config.footprint_radius / res
        ri = int(math.ceil(rad))
        r0, r1 = max(row - ri, 0), min(row + ri + 1, m)
        c0, c1 = max(col - ri, 0), min(col + ri + 1, m)
        if r0 < r1 and c0 < c1:
            _stand(
                self.explored,
                self.obstacle,
                r0,
                r1,
                c0,
                c1,
                row,
                col,
                float(frame.x0),
                float(frame.y0),
                float(res),
                float(pose.x),
                float(pose.y),
                float(self.config.footprint_radius**2),
            )
            self._touch(r0, r1 - 1, c0, c1 - 1)
        prev = self._pose if self._pose is not None else pose
        pr, pc = frame.to_cell(prev.x, prev.y)
        n = max(abs(row - pr), abs(col - pc)) + 1
        lr = np.rint(np.linspace(pr, row, n)).astype(np.int64)
        lc = np.rint(np.linspace(pc, col, n)).astype(np.int64)
        ok = (lr >= 0) & (lr < m) & (lc >= 0) & (lc < m)
        if ok.any():
            lr, lc = lr[ok], lc[ok]
            self.visited[lr, lc] = True
            self._touch(int(lr.min()), int(lr.max()), int(lc.min()), int(lc.max()))
        self._pose = pose

    # ------------------------------------------------------------- instances
    def mark_instance(self, cells: npt.ArrayLike, instance_id: int) -> None:
        """Write ``instance_id`` (> 0) into the instance layer at ``cells`` ((N, 2) int rows
        and cols; cells outside the map are ignored). Later writes overwrite earlier ones.

        Raises:
            ValueError: for an id below 1 or cells that are not (N, 2).
        """
        if instance_id < 1:
            raise ValueError(f"instance ids start at 1, got {instance_id}")
        rc = np.asarray(cells, dtype=np.int64)
        if rc.size == 0:
            return
        if rc.ndim != 2 or rc.shape[1] != 2:
            raise ValueError(f"cells must be (N, 2) rows and cols, got shape {rc.shape}")
        m = self.config.size
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < m) & (rc[:, 1] >= 0) & (rc[:, 1] < m)
        rc = rc[ok]
        if rc.shape[0] == 0:
            return
        self.instance_ids[rc[:, 0], rc[:, 1]] = instance_id
        self._touch(
            int(rc[:, 0].min()), int(rc[:, 0].max()), int(rc[:, 1].min()), int(rc[:, 1].max())
        )

    def clear_instance(
        self, instance_id: int, within: tuple[int, int, int, int] | None = None
    ) -> None:
        """Remove ``instance_id`` from the instance layer (e.g. after a merge).

        ``within``: ``(row_start, row_stop, col_start, col_stop)`` slice bounds that hold
        every cell the id was written to (e.g. the box of the cells given to
        :meth:`mark_instance`), so that only they are searched; default: the written box.
        """
        r0, r1, c0, c1 = self.crop_box()
        if within is not None:
            r0, r1 = max(r0, within[0]), min(r1, within[1])
            c0, c1 = max(c0, within[2]), min(c1, within[3])
            if r0 >= r1 or c0 >= c1:
                return
        sub = self.instance_ids[r0:r1, c0:c1]
        sub[sub == instance_id] = 0

    def set_instance_layer(self, ids: npt.ArrayLike) -> None:
        """Replace the whole instance layer with ``ids`` (M, M) int (0 = none).

        Raises:
            ValueError: for another shape or negative ids.
        """
        arr = np.asarray(ids)
        m = self.config.size
        if arr.shape != (m, m):
            raise ValueError(f"instance layer must be ({m}, {m}), got {arr.shape}")
        if arr.size and int(arr.min()) < 0:
            raise ValueError("instance ids must be >= 0")
        self.instance_ids[...] = arr.astype(np.int32, copy=False)
        rows = np.flatnonzero(self.instance_ids.any(axis=1))
        cols = np.flatnonzero(self.instance_ids.any(axis=0))
        if rows.size:
            self._touch(int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1]))

    # --------------------------------------------------------------- queries
    def free(self) -> BoolArray:
        """(M, M) bool: explored cells that are not obstacles."""
        return np.asarray(self.explored & ~self.obstacle, dtype=np.bool_)

    def traversable(self, dilation: float | None = None) -> BoolArray:
        """(M, M) bool: explored cells farther than ``dilation`` metres (default
        ``config.obstacle_dilation``, the agent radius) from every obstacle cell.

        Computed on the written bounding box only (everything outside it is unexplored).
        """
        rad = (self.config.obstacle_dilation if dilation is None else dilation) / (
            self.config.resolution
        )
        out = np.zeros_like(self.explored)
        ri = int(math.ceil(rad)) + 1
        r0, r1, c0, c1 = self.crop_box(ri)
        grown = dilate_cells(self.obstacle[r0:r1, c0:c1], rad)
        out[r0:r1, c0:c1] = self.explored[r0:r1, c0:c1] & ~grown
        return out

    def layers(self) -> FloatArray:
        """The issue's (M, M, 4) float32 stack: obstacle, explored, visited (0/1) and the
        instance ids (0 = none) as floats."""
        m = self.config.size
        out = np.empty((m, m, 4), dtype=np.float32)
        out[..., 0] = self.obstacle
        out[..., 1] = self.explored
        out[..., 2] = self.visited
        out[..., 3] = self.instance_ids
        return out

    def visualize(self, box: tuple[int, int, int, int] | None = None) -> ByteArray:
        """A top-down RGB image (rows, cols, 3) uint8 of the map or of ``box``
        (``(row_start, row_stop, col_start, col_stop)``, e.g. :meth:`crop_box`).

        Image rows are map rows (world y grows downwards in the array); show it with
        ``origin="lower"`` or flip it vertically for a y-up picture. Unknown cells light
        grey, explored free cells white, obstacles dark grey, instances one colour per id,
        the trajectory red.
        """
        m = self.config.size
        r0, r1, c0, c1 = box if box is not None else (0, m, 0, m)
        explored = self.explored[r0:r1, c0:c1]
        obstacle = self.obstacle[r0:r1, c0:c1]
        visited = self.visited[r0:r1, c0:c1]
        ids = self.instance_ids[r0:r1, c0:c1]
        img = np.empty(explored.shape + (3,), dtype=np.uint8)
        img[...] = UNKNOWN_RGB
        img[explored] = FREE_RGB
        img[obstacle] = OBSTACLE_RGB
        has = ids > 0
        if has.any():
            pal = _instance_palette(int(ids.max()))
            img[has] = pal[ids[has]]
        img[visited] = TRAJECTORY_RGB
        return img
