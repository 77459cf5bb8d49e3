"""Camera geometry: per-pixel rays, back-projection of depth to world points, projection.

The camera model is the one the embedded renderer (:mod:`cognav.sim.render`) uses, so that a
rendered depth image back-projects onto the scene's surfaces exactly:

* The camera centre is at ``(pose.x, pose.y, camera.height_m)`` in the world frame
  (x forward, y left, z up, metres).
* Pixel ``(u, v)`` (``u`` right, ``v`` down) has the camera-frame ray
  ``(forward, right, down) = (1, (u - cx) / fx, (v - cy) / fy)``; its forward component is 1,
  so scaling the ray by a z-depth ``D`` gives the point at that depth.
* With heading ``yaw`` and tilt ``theta`` (radians, positive looks up) the camera axes in the
  world are ``forward = (cos(theta) cos(yaw), cos(theta) sin(yaw), sin(theta))``,
  ``right = (sin(yaw), -cos(yaw), 0)`` and
  ``down = (sin(theta) cos(yaw), sin(theta) sin(yaw), -cos(theta))``.
* A pixel with z-depth ``D`` sees the world point
  ``centre + D * (forward + r * right + d * down)``.

Depth follows the :class:`~cognav.core.types.Observation` contract: metres along the optical
axis, 0.0 (or any non-positive or non-finite value) where there is no reading.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from cognav.core.types import BoolArray, Camera, FloatArray, Pose

__all__ = [
    "backproject",
    "camera_axes",
    "camera_centre",
    "camera_rays",
    "pixel_indices",
    "project",
]


@functools.lru_cache(maxsize=16)
def camera_rays(camera: Camera) -> FloatArray:
    """Per-pixel ray directions in the camera frame, shape (H, W, 3) float32, read-only.

    Channel 0 is the forward component (always 1), channel 1 the right component
    ``(u - cx) / fx`` and channel 2 the down component ``(v - cy) / fy``; the rays are not
    normalised: ``depth[v, u] * rays[v, u]`` is the point in camera coordinates (metres).
    Cached per (frozen, hashable) camera.
    """
    r = (np.arange(camera.width, dtype=np.float64) - camera.cx) / camera.fx
    d = (np.arange(camera.height, dtype=np.float64) - camera.cy) / camera.fy
    rays = np.empty((camera.height, camera.width, 3), dtype=np.float32)
    rays[..., 0] = 1.0
    rays[..., 1] = r[None, :]
    rays[..., 2] = d[:, None]
    rays.flags.writeable = False
    return rays


def camera_axes(yaw: float, tilt: float) -> npt.NDArray[np.float64]:
    """The camera's forward, right and down axes in the world frame, shape (3, 3) float64
    (one axis per row, each a unit vector); ``yaw`` and ``tilt`` in radians (tilt + up)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    ct, st = math.cos(tilt), math.sin(tilt)
    return np.array(
        [[ct * cy, ct * sy, st], [sy, -cy, 0.0], [st * cy, st * sy, -ct]], dtype=np.float64
    )


def camera_centre(pose: Pose, camera: Camera) -> npt.NDArray[np.float64]:
    """World position (3,) float64 of the camera centre, metres."""
    return np.array([pose.x, pose.y, camera.height_m], dtype=np.float64)


def pixel_indices(
    depth: npt.NDArray[np.floating], mask: BoolArray | None = None, stride: int = 1
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Rows ``v`` and columns ``u`` (int64 arrays of equal length) of the pixels that
    :func:`backproject` turns into points, in the same (row-major) order.

    A pixel is used when its depth is finite and positive, it lies on the stride grid
    (``v % stride == 0`` and ``u % stride == 0``) and, if ``mask`` (H, W) bool is given,
    the mask is set there.

    Raises:
        ValueError: for a stride below 1, a depth that is not 2-D or a mask of another shape.
    """
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {depth.shape}")
    if mask is not None and mask.shape != depth.shape:
        raise ValueError(f"mask shape {mask.shape} differs from depth shape {depth.shape}")
    if depth.dtype in (np.float32, np.float64) and (mask is None or mask.dtype == np.bool_):
        use_mask = mask is not None
        m = mask if mask is not None else _NO_MASK
        return _grid_pixels(depth, m, use_mask, stride)
    sub = depth[::stride, ::stride]
    valid = np.isfinite(sub) & (sub > 0)
    if mask is not None:
        valid &= mask[::stride, ::stride]
    vs, us = np.nonzero(valid)
    return vs.astype(np.int64) * stride, us.astype(np.int64) * stride


_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


#: The (1, 1) mask handed to :func:`_grid_pixels` when there is none (it is not read).
_NO_MASK = np.ones((1, 1), np.bool_)


@_jit
def _grid_pixels(
    depth: npt.NDArray[np.floating],
    mask: BoolArray,
    use_mask: bool,
    stride: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """:func:`pixel_indices` in one pass: rows and columns (int64, row-major) of
    the pixels of the (H, W) float ``depth`` on the ``stride`` grid whose depth is finite and
    positive and, when ``use_mask``, where the (H, W) bool ``mask`` is set."""
    h, w = depth.shape
    cap = ((h + stride - 1) // stride) * ((w + stride - 1) // stride)
    vs = np.empty(cap, np.int64)
    us = np.empty(cap, np.int64)
    n = 0
    for v in range(0, h, stride):
        for u in range(0, w, stride):
            if use_mask and not mask[v, u]:
                continue
            d = depth[v, u]
            if d > 0 and math.isfinite(d):
                vs[n] = v
                us[n] = u
                n += 1
    return vs[:n].copy(), us[:n].copy()


def backproject(
    depth: npt.NDArray[np.floating],
    camera: Camera,
    pose: Pose,
    tilt: float,
    mask: BoolArray | None = None,
    stride: int = 1,
) -> FloatArray:
    """World points (N, 3) float32, metres, of the valid depth pixels.

    ``depth`` (H, W) z-depth in metres (0 = no reading) as seen by ``camera`` from ``pose``
    with the camera pitched by ``tilt`` (radians, + up). Only pixels with a valid reading, on
    the ``stride`` grid and inside ``mask`` (if given) are used; the points come in the order
    of :func:`pixel_indices`.

    Raises:
        ValueError: if the depth image does not match the camera's size, or as
            :func:`pixel_indices`.
    """
    if depth.shape != (camera.height, camera.width):
        raise ValueError(
            f"depth shape {depth.shape} does not match the camera ({camera.height}, {camera.width})"
        )
    vs, us = pixel_indices(depth, mask, stride)
    rays = camera_rays(camera)[vs, us].astype(np.float64)  # (N, 3) camera frame
    t = depth[vs, us].astype(np.float64)
    world_dirs = rays @ camera_axes(pose.yaw, tilt)  # (N, 3)
    pts = camera_centre(pose, camera)[None, :] + t[:, None] * world_dirs
    return np.ascontiguousarray(pts, dtype=np.float32)


def project(
    points: npt.ArrayLike, camera: Camera, pose: Pose, tilt: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Project world points (N, 3) metres into the image: the inverse of :func:`backproject`.

    Returns:
        ``uv`` (N, 2) float64 continuous pixel coordinates (``u`` right, ``v`` down; pixel
        centres at integers) and ``z`` (N,) float64 z-depth in metres. Points with
        ``z <= 0`` lie behind the camera; their ``uv`` is NaN. Points may project outside
        the image; clip with the camera's width and height.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    rel = p - camera_centre(pose, camera)[None, :]
    cam = rel @ camera_axes(pose.yaw, tilt).T  # (N, 3): forward, right, down
    z = cam[:, 0]
    uv = np.full((p.shape[0], 2), np.nan, dtype=np.float64)
    front = z > 0
    uv[front, 0] = camera.cx + camera.fx * cam[front, 1] / z[front]
    uv[front, 1] = camera.cy + camera.fy * cam[front, 2] / z[front]
    return uv, z
