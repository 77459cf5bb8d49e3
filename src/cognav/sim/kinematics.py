"""Habitat ObjectNav agent kinematics on a navigable grid: forward steps without sliding.

Habitat-sim with ``allow_sliding=False`` moves the agent along the straight step until the
navmesh boundary and flags a collision when it moved less than asked. We do the same on the
scene's ``navigable`` grid (cells where the agent centre may stand), sampling the segment
every ``probe`` metres.
"""

from __future__ import annotations

import math

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, Pose


def is_navigable(navigable: BoolArray, frame: GridFrame, x: float, y: float) -> bool:
    """Whether the world point lies on a navigable cell (False outside the grid)."""
    row, col = frame.to_cell(x, y)
    return frame.inside(row, col) and bool(navigable[row, col])


def step_forward(
    navigable: BoolArray, frame: GridFrame, pose: Pose, distance: float, probe: float = 0.01
) -> tuple[Pose, bool]:
    """Move ``distance`` metres along the heading without sliding.

    Returns the new pose and whether the agent collided (moved less than ``distance``).
    The agent stops at the last probed point still on the navigable area.
    """
    n = max(1, int(math.ceil(distance / probe)))
    ca, sa = math.cos(pose.yaw), math.sin(pose.yaw)
    last = 0.0
    for i in range(1, n + 1):
        d = distance * i / n
        if not is_navigable(navigable, frame, pose.x + d * ca, pose.y + d * sa):
            break
        last = d
    collided = last < distance - 1e-9
    return Pose(pose.x + last * ca, pose.y + last * sa, pose.yaw), collided
