"""Whether a mapped instance was in the camera's view: negative evidence for verification.

A detector that did not fire on a candidate says nothing about it unless the candidate was
in the picture. :func:`visible_area` projects an instance's voxel centres into one RGB-D
frame and keeps those that the depth image does not hide: the depth reading at the voxel's
pixel is no nearer than the voxel (within ``tolerance_m``), so the line of sight reached the
place where the instance is mapped (a reading farther than the voxel also counts: the ray
went through that place). The area those voxels cover in the image is what a detector had
to work with.

:data:`LOOK_MIN_PX` is the smallest such area that counts as a *look*: 32 × 32 pixels, the
bound between COCO's "small" and "medium" objects, below which published detectors' recall
falls steeply (their AP on small objects is about half that on medium ones). It is a
property of detectors in general, not of this project's simulated one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from cognav.core.geometry import project
from cognav.core.types import Camera, Detection, Pose

__all__ = ["LOOK_MIN_PX", "LOOK_TOLERANCE_M", "detection_scores_on", "visible_area"]

#: Smallest visible area (pixels) of an instance for a frame to count as a look at it.
LOOK_MIN_PX = 1024.0

#: How much nearer (m) than a voxel a depth reading may be and the voxel still count as seen
#: (depth noise and the voxel's own size, 0.05 m, on both sides).
LOOK_TOLERANCE_M = 0.15


def visible_area(
    points: npt.ArrayLike,
    voxel_size: float,
    depth: npt.NDArray[np.floating],
    camera: Camera,
    pose: Pose,
    tilt: float,
    tolerance_m: float = LOOK_TOLERANCE_M,
) -> tuple[float, npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The image area (pixels) of the voxels of an instance that this frame saw.

    ``points`` (N, 3) world metres (voxel centres), each a cube of ``voxel_size`` m;
    ``depth`` (H, W) z-depth metres of ``camera`` at ``pose`` pitched by ``tilt`` (rad, + up;
    0 = no reading). A voxel is seen when it projects inside the image at a z-depth within
    the camera's ``[min_depth, max_depth]`` and the depth there is valid and no nearer than
    ``z - tolerance_m``. Its area is ``(fx * voxel_size / z) ** 2`` pixels; the sum over the
    seen voxels overcounts where they overlap in the image, which for a surface seen at a
    slant is little.

    Returns:
        ``(area_px, rows, cols)``: the summed area and the int64 pixel rows and columns of the
        seen voxels (for matching detection masks).

    Raises:
        ValueError: if the depth image does not match the camera's size.
    """
    if depth.shape != (camera.height, camera.width):
        raise ValueError(
            f"depth shape {depth.shape} does not match the camera ({camera.height}, {camera.width})"
        )
    empty = np.zeros(0, dtype=np.int64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        return 0.0, empty, empty
    uv, z = project(pts, camera, pose, tilt)
    ok = (z >= camera.min_depth) & (z <= camera.max_depth)
    u = np.rint(np.where(ok, uv[:, 0], -1.0))
    v = np.rint(np.where(ok, uv[:, 1], -1.0))
    ok &= (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
    if not ok.any():
        return 0.0, empty, empty
    cols = u[ok].astype(np.int64)
    rows = v[ok].astype(np.int64)
    zs = z[ok]
    d = depth[rows, cols].astype(np.float64)
    seen = np.isfinite(d) & (d > 0) & (d >= zs - tolerance_m)
    if not seen.any():
        return 0.0, empty, empty
    area = float(np.sum((camera.fx * voxel_size / zs[seen]) ** 2))
    return area, rows[seen], cols[seen]


def detection_scores_on(
    detections: Sequence[Detection], rows: npt.NDArray[np.int64], cols: npt.NDArray[np.int64]
) -> dict[str, float]:
    """Label -> the best score of the detections whose mask covers any of the pixels
    ``(rows, cols)`` (every detection of the frame, below the map's ``min_score`` too)."""
    out: dict[str, float] = {}
    if rows.size == 0:
        return out
    r_max, c_max = int(rows.max()), int(cols.max())
    for det in detections:
        if det.mask.shape[0] <= r_max or det.mask.shape[1] <= c_max:
            continue
        if bool(det.mask[rows, cols].any()):
            out[det.label] = max(out.get(det.label, 0.0), float(det.score))
    return out
