"""What lies directly beneath a detection: is it an object, or a patch on a larger surface?

A chair, a sofa, a bed, a toilet or a plant rests on something: the floor, or furniture
under it. In the depth image, the surface just below such an object's lower edge is the
floor in front of it (nearer, level), or whatever hides its base (nearer). A detection
painted on a wall (a hallucination on a patch of structure) is different: the wall
carries on straight down below the mask, at the same horizontal position, lower. Point-
cloud pipelines remove such planar structure before they cluster object points; this
module makes the same judgement from one frame, column by column.

:func:`beneath_share` back-projects, for each image column the mask covers, the lowest
mask pixel and the pixels ``gap`` and ``gap + span/2`` and ``gap + span`` rows below it
(scaled from a 480-row image). The column *continues* when every one of those points lies
lower than the edge point (by more than :data:`MIN_DROP_M`) and horizontally within
``slope`` times the drop (plus :data:`XY_TOLERANCE_M`) of it: a near-vertical surface
going on down. A column is judged only when all four pixels have a depth reading and the
lowest sample is inside the image; the share is over the judged columns, ``None`` when
fewer than ``min_columns`` or under ``min_judged`` of the mask's columns could be judged
(a mask cut off by the image's lower border says nothing about what holds it up).

The ``gap`` skips the rim that a detector's mask erodes away (up to 3 px at 640x480), so
that the samples fall outside the object.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from cognav.core.geometry import camera_axes, camera_centre, camera_rays
from cognav.core.types import BoolArray, Camera, Pose

_F64 = npt.NDArray[np.float64]

#: Rows from the mask's lowest pixel to the first sample, and from it to the last, at 480
#: image rows (scaled with the image height, at least 1).
GAP_ROWS = 4
SPAN_ROWS = 8
#: A continuing surface drops by at least this much (m) between the edge and each sample.
MIN_DROP_M = 0.005
#: Horizontal slack (m) of a continuing surface, on top of ``slope`` x the drop.
XY_TOLERANCE_M = 0.02
#: How far from vertical (horizontal metres per metre of drop) a continuing surface may be.
SLOPE = 0.5
#: A share needs at least this many judged columns ...
MIN_COLUMNS = 5
#: ... and at least this fraction of the mask's columns judged.
MIN_JUDGED = 0.5
#: A detection *hangs* on a surface when the surface continues beneath at least this
#: share of its judged columns (:meth:`cognav.mapping.instances.MapInstance.hanging`).
HANGING_SHARE = 0.8


def beneath_share(
    mask: BoolArray,
    depth: npt.NDArray[np.floating],
    camera: Camera,
    pose: Pose,
    tilt: float,
    *,
    slope: float = SLOPE,
    min_columns: int = MIN_COLUMNS,
    min_judged: float = MIN_JUDGED,
) -> float | None:
    """The share (0-1) of the mask's judged columns below which the same near-vertical
    surface continues downwards, or ``None`` when too few columns can be judged.

    ``mask`` bool (H, W) and ``depth`` (H, W) z-depth in metres (0 = no reading) of one
    frame seen by ``camera`` from ``pose`` with the camera pitched by ``tilt`` (radians,
    + up). See the module docstring for the test.

    Raises:
        ValueError: if the mask or the depth image does not match the camera's size.
    """
    h, w = camera.height, camera.width
    if mask.shape != (h, w) or depth.shape != (h, w):
        raise ValueError(
            f"mask {mask.shape} and depth {depth.shape} must match the camera ({h}, {w})"
        )
    cols = np.flatnonzero(mask.any(axis=0))
    if cols.size == 0:
        return None
    scale = h / 480.0
    gap = max(1, round(GAP_ROWS * scale))
    span = max(2, round(SPAN_ROWS * scale))
    sub = mask[:, cols]
    bottom = h - 1 - np.argmax(sub[::-1], axis=0)  # lowest mask row per column
    inside = bottom + gap + span < h
    if int(inside.sum()) < min_columns:
        return None
    cols, bottom = cols[inside], bottom[inside]
    rays = camera_rays(camera)
    axes = camera_axes(pose.yaw, tilt)
    centre = camera_centre(pose, camera)

    def points(rows: npt.NDArray[np.intp]) -> tuple[_F64, BoolArray]:
        t = depth[rows, cols].astype(np.float64)
        dirs = rays[rows, cols].astype(np.float64) @ axes
        pts: _F64 = centre[None, :] + t[:, None] * dirs
        return pts, t > 0.0

    edge, known = points(bottom)
    continues = np.ones(cols.size, dtype=bool)
    for k in (gap, gap + span // 2, gap + span):
        below, valid = points(bottom + k)
        known &= valid
        drop = edge[:, 2] - below[:, 2]
        off = np.hypot(below[:, 0] - edge[:, 0], below[:, 1] - edge[:, 1])
        continues &= (drop > MIN_DROP_M) & (off < slope * drop + XY_TOLERANCE_M)
    judged = int(known.sum())
    if judged < min_columns or judged < min_judged * int(mask.any(axis=0).sum()):
        return None
    return float(continues[known].mean())
