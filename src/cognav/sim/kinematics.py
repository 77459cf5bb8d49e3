"""Habitat ObjectNav agent kinematics on a navigable grid: forward steps, with or without
sliding.

Habitat-sim with ``allow_sliding=False`` moves the agent along the straight step until the
navmesh boundary and flags a collision when it moved less than asked. We do the same on the
scene's ``navigable`` grid (cells where the agent centre may stand), sampling the segment
every ``probe`` metres.

With ``allow_sliding=True`` (habitat-sim's default, and SemExp's Gibson setting) a blocked
step is not simply cut short: Recast's ``moveAlongSurface`` moves the agent toward the step's
target along the navmesh boundary. On a grid the boundary is made of cell edges, so the wall
that blocks a step is parallel to the x or the y axis and the part of the step parallel to it
is the rest's x or y component. :func:`step_forward` with ``slide=True`` therefore, after
the straight move stops at ``P`` short of the target ``T``, moves from ``P`` along the x
component of ``T - P`` and, separately, along its y component (each again cut at the
boundary) and keeps whichever end lies nearer ``T``; the heading does not change, and the
step still counts as a collision (habitat-sim flags a slide as one, since the agent did not
reach the target). A step blocked in both axes (a concave corner) stays at ``P``.
"""

from __future__ import annotations

import math

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, Pose


def is_navigable(navigable: BoolArray, frame: GridFrame, x: float, y: float) -> bool:
    """Whether the world point lies on a navigable cell (False outside the grid)."""
    row, col = frame.to_cell(x, y)
    return frame.inside(row, col) and bool(navigable[row, col])


def _reach(
    navigable: BoolArray,
    frame: GridFrame,
    x: float,
    y: float,
    ux: float,
    uy: float,
    length: float,
    probe: float,
) -> float:
    """How far (m) along the unit direction ``(ux, uy)`` from ``(x, y)`` the agent gets, at
    most ``length``: the last probed distance whose point is still on the navigable area."""
    if length <= 0.0:
        return 0.0
    n = max(1, int(math.ceil(length / probe)))
    last = 0.0
    for i in range(1, n + 1):
        d = length * i / n
        if not is_navigable(navigable, frame, x + d * ux, y + d * uy):
            break
        last = d
    return last


def step_forward(
    navigable: BoolArray,
    frame: GridFrame,
    pose: Pose,
    distance: float,
    probe: float = 0.01,
    *,
    slide: bool = False,
) -> tuple[Pose, bool]:
    """Move ``distance`` metres along the heading, sliding along a blocking wall when
    ``slide`` is set (see the module docstring).

    Returns the new pose and whether the agent collided (the straight step was cut short).
    Without sliding the agent stops at the last probed point still on the navigable area.
    """
    ca, sa = math.cos(pose.yaw), math.sin(pose.yaw)
    last = _reach(navigable, frame, pose.x, pose.y, ca, sa, distance, probe)
    collided = last < distance - 1e-9
    px, py = pose.x + last * ca, pose.y + last * sa
    if collided and slide:
        tx, ty = pose.x + distance * ca, pose.y + distance * sa
        ends = [(px, py)]
        for ux, uy, rest in ((1.0, 0.0, tx - px), (0.0, 1.0, ty - py)):
            sign = 1.0 if rest >= 0.0 else -1.0
            d = _reach(navigable, frame, px, py, sign * ux, sign * uy, abs(rest), probe)
            ends.append((px + sign * d * ux, py + sign * d * uy))
        px, py = min(ends, key=lambda e: math.hypot(tx - e[0], ty - e[1]))
    return Pose(px, py, pose.yaw), collided
