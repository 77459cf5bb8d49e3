"""Back-projection against the embedded renderer, and the projection round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.frames import GridFrame
from cognav.core.geometry import (
    backproject,
    camera_axes,
    camera_rays,
    pixel_indices,
    project,
)
from cognav.core.types import Camera, Pose
from cognav.scenes.scene import Scene, add_interval, box_mask, empty_columns
from cognav.sim.render import prepare_scene, render

CAM = Camera(width=81, height=61)
FRAME = GridFrame(x0=-4.0, y0=-4.0, resolution=0.05, shape=(160, 240))


def wall_scene(center: tuple[float, float], size: tuple[float, float]) -> Scene:
    lo, hi, ids = empty_columns(FRAME.shape)
    add_interval(lo, hi, ids, box_mask(FRAME, center, size, 0.0), 0.0, 2.6, 0)
    return Scene(
        name="wall",
        source="test",
        frame=FRAME,
        navigable=np.ones(FRAME.shape, dtype=np.bool_),
        col_lo=lo,
        col_hi=hi,
        col_id=ids,
    )


def test_camera_rays_layout_and_cache() -> None:
    rays = camera_rays(CAM)
    assert rays.shape == (61, 81, 3)
    assert rays.dtype == np.float32
    assert np.all(rays[..., 0] == 1.0)
    assert rays[30, 40, 1] == pytest.approx(0.0) and rays[30, 40, 2] == pytest.approx(0.0)
    assert rays[30, 80, 1] > 0  # right of centre
    assert rays[60, 40, 2] > 0  # below centre
    assert rays[30, 80, 1] == pytest.approx(40 / CAM.fx)
    assert camera_rays(CAM) is rays  # cached per camera
    assert not rays.flags.writeable


def test_camera_axes_are_orthonormal_and_oriented() -> None:
    ax = camera_axes(0.0, 0.0)
    np.testing.assert_allclose(ax, [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-12)
    ax = camera_axes(0.7, -0.4)
    np.testing.assert_allclose(ax @ ax.T, np.eye(3), atol=1e-12)
    assert ax[0, 2] < 0  # tilted down: forward points below the horizon


@pytest.mark.parametrize("tilt", [0.0, -math.radians(30.0), math.radians(20.0)])
def test_backprojected_frontal_wall_lies_at_x2_and_floor_at_z0(tilt: float) -> None:
    rs = prepare_scene(wall_scene((2.05, 0.0), (0.1, 7.9)))
    pose = Pose(0.0, 0.0, 0.0)
    frame = render(rs, pose, tilt, CAM)
    pts = backproject(frame.depth, CAM, pose, tilt)
    assert pts.dtype == np.float32 and pts.shape[1] == 3
    assert len(pts) == int((frame.depth > 0).sum())
    # The renderer rounds a tilted pixel's heading by under 6 mm at 5 m.
    tol = 1e-3 if tilt == 0.0 else 1e-2
    assert np.all(pts[:, 0] <= 2.0 + tol)  # nothing seen through the wall
    wall = pts[(pts[:, 2] > 0.01) & (pts[:, 2] < 2.59)]  # not floor, not ceiling
    floor = pts[pts[:, 2] <= 0.01]
    assert len(wall) > 100
    np.testing.assert_allclose(wall[:, 0], 2.0, atol=tol)
    np.testing.assert_allclose(floor[:, 2], 0.0, atol=1e-4)
    if tilt <= 0.0:  # looking up, the wall hides the floor
        assert len(floor) > 20
        assert floor[:, 0].min() > 0.0


def test_backproject_follows_the_heading() -> None:
    # Wall at y = 2 (near face), agent at (0.5, 0) facing +y.
    rs = prepare_scene(wall_scene((0.0, 2.05), (7.9, 0.1)))
    pose = Pose(0.5, 0.0, math.pi / 2)
    frame = render(rs, pose, 0.0, CAM)
    pts = backproject(frame.depth, CAM, pose, 0.0)
    high = pts[pts[:, 2] > 0.1]
    np.testing.assert_allclose(high[:, 1], 2.0, atol=1e-3)
    # Facing +y, the image right is +x.
    vs, us = pixel_indices(frame.depth)
    sel = (pts[:, 2] > 0.1) & (vs == 10)
    xs, u_sel = pts[sel, 0], us[sel]
    assert xs[np.argmin(u_sel)] < 0.5 < xs[np.argmax(u_sel)]


def test_mask_and_stride_select_pixels_in_order() -> None:
    depth = np.full((CAM.height, CAM.width), 2.0, dtype=np.float32)
    depth[:, :10] = 0.0
    mask = np.zeros(depth.shape, dtype=np.bool_)
    mask[20:30, 5:40] = True
    vs, us = pixel_indices(depth, mask, stride=2)
    assert np.all(vs % 2 == 0) and np.all(us % 2 == 0)
    assert np.all(mask[vs, us]) and np.all(depth[vs, us] > 0)
    assert len(vs) == 5 * 15  # rows 20..28, cols 10..38 (even)
    pts = backproject(depth, CAM, Pose(1.0, 2.0, 0.3), 0.0, mask=mask, stride=2)
    assert pts.shape == (len(vs), 3)
    uv, z = project(pts, CAM, Pose(1.0, 2.0, 0.3), 0.0)
    np.testing.assert_allclose(uv[:, 0], us, atol=1e-3)
    np.testing.assert_allclose(uv[:, 1], vs, atol=1e-3)


def test_bad_shapes_raise() -> None:
    depth = np.ones((10, 10), dtype=np.float32)
    with pytest.raises(ValueError, match="does not match the camera"):
        backproject(depth, CAM, Pose(0, 0, 0), 0.0)
    good = np.ones((CAM.height, CAM.width), dtype=np.float32)
    with pytest.raises(ValueError, match="mask shape"):
        backproject(good, CAM, Pose(0, 0, 0), 0.0, mask=np.ones((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="stride"):
        backproject(good, CAM, Pose(0, 0, 0), 0.0, stride=0)


def test_points_behind_the_camera_project_to_nan() -> None:
    uv, z = project([[-1.0, 0.0, 0.88], [1.0, 0.0, 0.88]], CAM, Pose(0, 0, 0), 0.0)
    assert z[0] < 0 and np.all(np.isnan(uv[0]))
    np.testing.assert_allclose(uv[1], [CAM.cx, CAM.cy])


@settings(max_examples=60, deadline=None)
@given(
    width=st.integers(4, 24),
    height=st.integers(3, 18),
    hfov=st.floats(40.0, 110.0),
    cam_height=st.floats(0.3, 1.5),
    x=st.floats(-10, 10),
    y=st.floats(-10, 10),
    yaw=st.floats(-math.pi, math.pi),
    tilt=st.floats(-0.8, 0.8),
    stride=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_backproject_then_project_reproduces_pixels(
    width: int,
    height: int,
    hfov: float,
    cam_height: float,
    x: float,
    y: float,
    yaw: float,
    tilt: float,
    stride: int,
    seed: int,
) -> None:
    cam = Camera(width=width, height=height, hfov_deg=hfov, height_m=cam_height)
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.5, 5.0, size=(height, width)).astype(np.float32)
    depth[rng.random((height, width)) < 0.2] = 0.0
    pose = Pose(x, y, yaw)
    pts = backproject(depth, cam, pose, tilt, stride=stride)
    vs, us = pixel_indices(depth, stride=stride)
    assert pts.shape == (len(vs), 3)
    uv, z = project(pts, cam, pose, tilt)
    # float32 points: a few micrometres of rounding at 10 m from the origin.
    np.testing.assert_allclose(z, depth[vs, us], atol=1e-4, rtol=1e-4)
    np.testing.assert_allclose(uv[:, 0], us, atol=2e-3)
    np.testing.assert_allclose(uv[:, 1], vs, atol=2e-3)


def test_pixel_indices_kernel_matches_numpy() -> None:
    """The numba pixel selection is the numpy one (strided validity and mask, row-major
    nonzero) on random depths with zeros, negatives, NaN and inf, random masks and strides,
    float32 and float64, masked or not."""
    rng = np.random.default_rng(5)
    for i in range(300):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        depth = rng.uniform(-1.0, 5.0, (h, w))
        bad = rng.random((h, w))
        depth[bad < 0.05] = np.nan
        depth[(bad >= 0.05) & (bad < 0.1)] = np.inf
        depth[(bad >= 0.1) & (bad < 0.2)] = 0.0
        depth = depth.astype(np.float32 if i % 2 else np.float64)
        mask = rng.random((h, w)) < rng.uniform(0.0, 1.0) if i % 3 else None
        stride = int(rng.integers(1, 6))
        vs, us = pixel_indices(depth, mask, stride)
        sub = depth[::stride, ::stride]
        valid = np.isfinite(sub) & (sub > 0)
        if mask is not None:
            valid &= mask[::stride, ::stride]
        rv, ru = np.nonzero(valid)
        assert vs.dtype == us.dtype == np.int64
        assert np.array_equal(vs, rv.astype(np.int64) * stride)
        assert np.array_equal(us, ru.astype(np.int64) * stride)
