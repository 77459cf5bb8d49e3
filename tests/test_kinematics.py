"""Habitat kinematics: forward 0.25 m with or without sliding, collisions flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cognav.core import Camera, GridFrame, Pose
from cognav.core.types import Action
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode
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


def test_sliding_moves_along_the_wall_where_no_sliding_stays_put() -> None:
    nav, frame = _room()
    start = Pose(1.995, 0.5, math.radians(45))  # at the wall x = 2, heading into it
    stuck, collided = step_forward(nav, frame, start, 0.25)
    assert collided and math.hypot(stuck.x - start.x, stuck.y - start.y) < 0.01
    slid, collided = step_forward(nav, frame, start, 0.25, slide=True)
    assert collided  # a slide is still a collision (the target was not reached)
    assert slid.yaw == start.yaw
    assert slid.x == pytest.approx(start.x, abs=0.01)  # kept against the wall
    # moved along it by the step's y component, 0.25 * sin 45
    assert slid.y - start.y == pytest.approx(0.25 * math.sin(math.radians(45)), abs=0.011)
    assert is_navigable(nav, frame, slid.x, slid.y)


def test_sliding_along_the_other_axis_and_into_a_corner() -> None:
    nav, frame = _room()
    start = Pose(1.0, 0.99, math.radians(150))  # wall at y = 1, heading up-left
    slid, collided = step_forward(nav, frame, start, 0.25, slide=True)
    assert collided
    assert slid.x - start.x == pytest.approx(0.25 * math.cos(math.radians(150)), abs=0.011)
    assert slid.y == pytest.approx(start.y, abs=0.011)
    # head-on into a wall there is nothing to slide along
    head_on, _ = step_forward(nav, frame, Pose(1.999, 0.5, 0.0), 0.25, slide=True)
    assert head_on.x == pytest.approx(1.999, abs=0.011) and head_on.y == pytest.approx(0.5)
    # into the corner (x = 2, y = 1): both components blocked, it stays where it stopped
    corner, _ = step_forward(nav, frame, Pose(1.995, 0.995, math.radians(45)), 0.25, slide=True)
    assert math.hypot(corner.x - 1.995, corner.y - 0.995) < 0.011


def test_free_steps_are_the_same_with_sliding() -> None:
    nav, frame = _room()
    for yaw in (0.0, 0.7, -2.1, math.pi):
        start = Pose(1.0, 0.5, yaw)
        assert step_forward(nav, frame, start, 0.25, slide=True) == step_forward(
            nav, frame, start, 0.25
        )


def test_sliding_is_off_by_default_and_a_simulator_option() -> None:
    assert SimConfig().allow_sliding is False
    house = generate_house(3)
    small = Camera(width=40, height=30)
    plain = Simulator(house, SimConfig(camera=small))
    sliding = Simulator(house, SimConfig(camera=small, allow_sliding=True))
    # walk a grid of headings from a navigable cell until a forward step collides
    rows, cols = (a[::97] for a in np.nonzero(house.navigable))
    differs = 0
    for r, c in zip(rows, cols, strict=True):
        x, y = house.frame.to_world(int(r), int(c))
        for k in range(12):
            pose = Pose(x, y, k * math.pi / 6 + 0.2)
            a, b = plain.forward(pose), sliding.forward(pose)
            moved_plain = math.hypot(a.x - x, a.y - y)
            moved_slide = math.hypot(b.x - x, b.y - y)
            assert moved_slide >= moved_plain - 1e-9
            differs += moved_slide > moved_plain + 0.02
    assert differs > 0
    # the simulator's own step uses the same rule as its GroundTruth.forward
    r, c = int(rows[0]), int(cols[0])
    x, y = house.frame.to_world(r, c)
    for sim in (plain, sliding):
        ep = Episode("e", house.name, Pose(x, y, 0.2), next(iter(house.categories())))
        sim.reset(ep)
        before = sim.pose
        sim.step(Action.MOVE_FORWARD)
        assert sim.pose == sim.forward(before)
