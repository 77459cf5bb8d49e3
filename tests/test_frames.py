"""Frame conventions: Habitat y-up <-> world z-up, quaternions, map cells <-> metres."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cognav.core import (
    GridFrame,
    Pose,
    habitat_to_world,
    quaternion_to_yaw,
    world_to_habitat,
    wrap_angle,
    yaw_to_quaternion,
)

finite = st.floats(min_value=-100, max_value=100, allow_nan=False)
angles = st.floats(min_value=-math.pi + 1e-6, max_value=math.pi - 1e-6)


def test_habitat_axes_map_to_world_axes() -> None:
    # Habitat forward is -z, right is +x, up is +y.
    assert habitat_to_world([0, 0, -1]) == (1.0, 0.0, 0.0)  # forward -> +x
    assert habitat_to_world([1, 0, 0]) == (0.0, -1.0, 0.0)  # right -> -y (y is left)
    assert habitat_to_world([0, 1, 0]) == (0.0, 0.0, 1.0)  # up -> +z


@given(finite, finite, finite)
def test_habitat_world_round_trip(x: float, y: float, z: float) -> None:
    back = world_to_habitat(habitat_to_world([x, y, z]))
    assert back == pytest.approx((x, y, z))


@given(angles)
def test_yaw_quaternion_round_trip_both_orders(yaw: float) -> None:
    xyzw = yaw_to_quaternion(yaw)
    wxyz = [xyzw[3], xyzw[0], xyzw[1], xyzw[2]]
    assert wrap_angle(quaternion_to_yaw(xyzw) - yaw) == pytest.approx(0.0, abs=1e-9)
    assert wrap_angle(quaternion_to_yaw(wxyz) - yaw) == pytest.approx(0.0, abs=1e-9)


def test_habitat_heading_matches_world_yaw() -> None:
    # A 90 degree rotation about Habitat +y turns forward (-z) into -x, i.e. world +y (left).
    yaw = quaternion_to_yaw(yaw_to_quaternion(math.pi / 2))
    fwd = Pose(0, 0, yaw).forward(1.0)
    hx, _, hz = world_to_habitat((fwd.x, fwd.y, 0.0))
    assert (hx, hz) == pytest.approx((-1.0, 0.0), abs=1e-9)


def test_quaternion_identity_and_half_turn_in_both_orders() -> None:
    assert quaternion_to_yaw([0, 0, 0, 1]) == pytest.approx(0.0)
    assert quaternion_to_yaw([1, 0, 0, 0]) == pytest.approx(0.0)
    assert abs(quaternion_to_yaw([0, 1, 0, 0])) == pytest.approx(math.pi)
    assert abs(quaternion_to_yaw([0, 0, 1, 0])) == pytest.approx(math.pi)


@pytest.mark.parametrize("bad", [[1, 2, 3], [0.5, 0.5, 0.5, 0.5], [0, 0, 0, 0], [float("nan")] * 4])
def test_quaternion_rejects_bad_input(bad: list[float]) -> None:
    with pytest.raises(ValueError):
        quaternion_to_yaw(bad)


@given(finite, finite)
def test_grid_cell_round_trip(x: float, y: float) -> None:
    g = GridFrame(x0=-101.0, y0=-102.0, resolution=0.05, shape=(2000, 2000))
    r, c = g.to_cell(x, y)
    cx, cy = g.to_world(r, c)
    assert abs(cx - x) <= 0.025 + 1e-9
    assert abs(cy - y) <= 0.025 + 1e-9
    assert g.to_cell(cx, cy) == (r, c)


def test_grid_axes() -> None:
    g = GridFrame(x0=0.0, y0=0.0, resolution=0.5, shape=(4, 6))
    assert g.to_cell(1.2, 0.1) == (0, 2)  # columns follow x
    assert g.to_cell(0.1, 1.2) == (2, 0)  # rows follow y
    assert g.extent == (0.0, 3.0, 0.0, 2.0)
    assert not g.inside(4, 0) and g.inside(3, 5)


def test_pose_motion() -> None:
    p = Pose(1.0, 2.0, math.pi / 2).forward(0.25)
    assert (p.x, p.y) == pytest.approx((1.0, 2.25))
    assert Pose(0, 0, math.pi - 0.1).rotated(0.2).yaw == pytest.approx(-math.pi + 0.1)
