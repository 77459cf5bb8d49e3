"""Habitat kinematics: forward 0.25 m without sliding, collisions flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cognav.core import GridFrame, Pose
from cognav.sim.kinematics import is_navigable, step_forward


def _room() -> tuple[np.ndarray, GridFrame]:
    # 2 m x 1 m navigable strip at 5 cm, x in [0, 2), y in [0, 1).
    frame = GridFrame(0.0, 0.0, 0.05, (20, 40))
    return np.ones((20, 40), dtype=bool), frame


def test_free_step_moves_exactly_a_quarter_metre() -> None:
    nav, frame = _room()
    pose, collided = step_forward(nav, frame, Pose(0.5, 0.5, 0.0), 0.25)
    assert not collided
    assert (pose.x, pose.y, pose.yaw) == pytest.approx((0.75, 0.5, 0.0))


def test_step_into_wall_stops_at_the_edge_without_sliding() -> None:
    nav, frame = _room()
    start = Pose(1.9, 0.5, math.radians(30))  # heading up-right, wall at x = 2
    pose, collided = step_forward(nav, frame, start, 0.25)
    assert collided
    assert pose.x < 2.0 and pose.x > 1.9
    # no sliding: the agent stays on its heading line
    assert (pose.y - 0.5) == pytest.approx((pose.x - 1.9) * math.tan(math.radians(30)), abs=1e-9)
    assert is_navigable(nav, frame, pose.x, pose.y)


def test_step_facing_wall_does_not_move() -> None:
    nav, frame = _room()
    pose, collided = step_forward(nav, frame, Pose(1.999, 0.5, 0.0), 0.25)
    assert collided
    assert pose.x == pytest.approx(1.999, abs=0.011)


def test_outside_grid_is_not_navigable() -> None:
    nav, frame = _room()
    assert not is_navigable(nav, frame, -0.01, 0.5)
    assert not is_navigable(nav, frame, 0.5, 1.01)
