"""Behaviour of the embedded renderer on hand-built scenes with analytic answers."""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt
import pytest

from cognav.core.frames import GridFrame
from cognav.core.types import Camera, Pose
from cognav.scenes.scene import ObjectInstance, Scene, add_interval, box_mask, empty_columns
from cognav.sim.render import FOG_RGB, Frame, RenderMethod, RenderScene, prepare_scene, render

# Small odd-sized camera: pixel (20, 15) is exactly on the optical axis.
CAM = Camera(width=41, height=31)
CU, CV = 20, 15
OZ = CAM.height_m
CEIL = 2.6
# Cell boundaries at multiples of 5 cm; the grid spans x -4..8, y -4..4.
FRAME = GridFrame(x0=-4.0, y0=-4.0, resolution=0.05, shape=(160, 240))

ORIGIN = Pose(0.0, 0.0, 0.0)

Box = tuple[tuple[float, float], tuple[float, float], float, float, int]


def make_scene(
    boxes: list[Box], categories: dict[int, str] | None = None, frame: GridFrame = FRAME
) -> Scene:
    """Boxes as ((cx, cy), (sx, sy), z_lo, z_hi, owner); owner k > 0 is an instance."""
    lo, hi, ids = empty_columns(frame.shape)
    for center, size, z0, z1, owner in boxes:
        add_interval(lo, hi, ids, box_mask(frame, center, size, 0.0), z0, z1, owner)
    cats = categories or {}
    n = max([owner for *_, owner in boxes] + [0])
    instances = [
        ObjectInstance(id=k, category=cats.get(k, "chair"), center=(0.0, 0.0, 0.5), size=(1, 1, 1))
        for k in range(1, n + 1)
    ]
    return Scene(
        name="test",
        source="test",
        frame=frame,
        navigable=np.ones(frame.shape, dtype=np.bool_),
        col_lo=lo,
        col_hi=hi,
        col_id=ids,
        instances=instances,
        ceiling_height=CEIL,
    )


def view(
    scene: Scene | RenderScene,
    pose: Pose = ORIGIN,
    tilt: float = 0.0,
    cam: Camera = CAM,
    max_range: float | None = None,
    method: RenderMethod = "columns",
) -> Frame:
    rs = scene if isinstance(scene, RenderScene) else prepare_scene(scene)
    return render(rs, pose, tilt, cam, max_range=max_range, method=method)


def centre_column_slopes(cam: Camera = CAM) -> npt.NDArray[np.float64]:
    """Elevation slope dz/dx of each pixel of the centre column at tilt 0, shape (H,)."""
    return np.asarray(-(np.arange(cam.height) - cam.cy) / cam.fy, dtype=np.float64)


def pixel_slopes(cam: Camera) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(a, b) per pixel: (u - cx) / fx and (v - cy) / fy, shape (H, W)."""
    a = (np.arange(cam.width) - cam.cx) / cam.fx
    b = (np.arange(cam.height) - cam.cy) / cam.fy
    aa, bb = np.meshgrid(a, b)
    return aa, bb


# A 10 cm thick wall across the view whose near face is x = 2.0.
WALL_2M: Box = ((2.05, 0.0), (0.1, 7.9), 0.0, CEIL, 0)


@pytest.mark.parametrize("method", ["columns", "rays"])
def test_frontal_wall_has_constant_z_depth(method: RenderMethod) -> None:
    f = view(make_scene([WALL_2M]), method=method)
    assert f.depth.dtype == np.float32 and f.depth.shape == (31, 41)
    assert f.instance_ids.dtype == np.int32 and f.rgb.dtype == np.uint8
    assert f.rgb.shape == (31, 41, 3)
    assert abs(f.depth[CV, CU] - 2.0) <= 0.05
    # z-depth, not range: the whole horizon row reads the same distance.
    row = f.depth[CV]
    assert np.all(np.abs(row - 2.0) <= 0.05)
    assert float(np.ptp(row)) < 1e-4
    assert np.all(f.instance_ids == 0)  # wall and floor are structure


@pytest.mark.parametrize("method", ["columns", "rays"])
@pytest.mark.parametrize("tilt_deg", [-30.0, 30.0, 0.0])
def test_open_room_floor_and_ceiling_depth_match_analytic(
    method: RenderMethod, tilt_deg: float
) -> None:
    tilt = math.radians(tilt_deg)
    f = view(make_scene([]), tilt=tilt, method=method, max_range=50.0)
    aa, bb = pixel_slopes(CAM)
    slope = math.sin(tilt) - bb * math.cos(tilt)  # dz per unit z-depth
    with np.errstate(divide="ignore"):
        t = np.where(slope < 0, -OZ / slope, (CEIL - OZ) / slope)
    expected = np.where((t >= CAM.min_depth) & (t <= CAM.max_depth), t, 0.0)
    np.testing.assert_allclose(f.depth, expected, rtol=1e-5, atol=1e-5)
    if tilt_deg == -30.0:
        assert f.depth[CV, CU] == pytest.approx(OZ / math.sin(math.radians(30.0)), rel=1e-5)
    if tilt_deg == 30.0:
        assert f.depth[CV, CU] == pytest.approx((CEIL - OZ) / 0.5, rel=1e-5)
    # Floor and ceiling have different colours.
    floor_px = f.rgb[slope < 0]
    ceil_px = f.rgb[slope > 0]
    if len(floor_px) and len(ceil_px):
        assert not np.array_equal(floor_px.mean(axis=0), ceil_px.mean(axis=0))


def test_box_in_view_has_its_id_and_box_behind_is_not_seen() -> None:
    scene = make_scene(
        [((2.5, 0.0), (0.5, 0.6), 0.0, 1.2, 1), ((-2.5, 0.0), (0.5, 0.6), 0.0, 1.2, 2)]
    )
    f = view(scene)
    assert f.instance_ids[CV, CU] == 1
    assert abs(f.depth[CV, CU] - 2.25) <= 0.05
    assert not np.any(f.instance_ids == 2)
    behind = view(scene, Pose(0.0, 0.0, math.pi))
    assert behind.instance_ids[CV, CU] == 2
    assert not np.any(behind.instance_ids == 1)


@pytest.mark.parametrize("method", ["columns", "rays"])
def test_low_box_is_seen_over(method: RenderMethod) -> None:
    # A 0.4 m tall box from x = 1.0 to 2.5: its near face, then its top, then over it.
    f = view(make_scene([((1.75, 0.0), (1.5, 1.0), 0.0, 0.4, 1)]), method=method)
    e = centre_column_slopes()
    col_ids = f.instance_ids[:, CU]
    col_d = f.depth[:, CU]
    face = (e < -0.48 - 0.01) & (e > -0.88 + 0.01)
    top = (e > -0.48 + 0.01) & (e < -0.48 / 2.5 - 0.01)
    over = e > -0.48 / 2.5 + 0.01
    assert face.sum() >= 2 and top.sum() >= 4 and over.sum() >= 10
    assert np.all(col_ids[face] == 1)
    np.testing.assert_allclose(col_d[face], 1.0, atol=0.05)
    assert np.all(col_ids[top] == 1)
    np.testing.assert_allclose(col_d[top], (0.4 - OZ) / e[top], rtol=1e-4)
    assert np.all(col_ids[over] == 0)


def test_beyond_max_depth_reads_zero() -> None:
    scene = make_scene([((6.05, 0.0), (0.1, 7.9), 0.0, CEIL, 0), ((5.9, 0.0), (0.2, 0.6), 0, 2, 1)])
    f = view(scene)
    band = slice(CV - 2, CV + 3)
    assert np.all(f.depth[band] == 0.0)
    assert np.all(f.instance_ids == 0)  # traced only to max_depth: the box is out of range
    assert tuple(f.rgb[CV, 0]) != (0, 0, 0)
    far = view(scene, max_range=8.0)
    assert far.instance_ids[CV, CU] == 1  # RGB/ids may reach further than depth does
    assert far.depth[CV, CU] == 0.0
    assert not np.array_equal(far.rgb[CV, CU], f.rgb[CV, CU])
    assert FOG_RGB != (0, 0, 0)


def test_closer_than_min_depth_reads_zero_but_is_drawn() -> None:
    f = view(make_scene([((0.35, 0.0), (0.1, 7.9), 0.0, CEIL, 0)]))
    assert np.all(f.depth == 0.0)
    assert int(f.rgb.max()) > 0


def test_turning_left_sees_plus_y_and_right_of_image_is_minus_y() -> None:
    scene = make_scene(
        [((0.0, 2.0), (0.4, 0.4), 0.0, 1.5, 1), ((2.5, -1.0), (0.4, 0.4), 0, 1.5, 2)]
    )
    ahead = view(scene)
    assert not np.any(ahead.instance_ids == 1)
    left = view(scene, Pose(0.0, 0.0, math.pi / 2))
    assert left.instance_ids[CV, CU] == 1
    cols = np.nonzero((ahead.instance_ids == 2).any(axis=0))[0]
    assert len(cols) and cols.min() > CAM.cx  # -y is to the right (u grows right)
    turned = view(scene, Pose(0.0, 0.0, 0.0).rotated(math.pi / 2))
    np.testing.assert_array_equal(turned.instance_ids, left.instance_ids)


def test_deterministic_bytes_and_thread_independent() -> None:
    scene = make_scene(
        [WALL_2M, ((1.5, 0.5), (0.4, 0.4), 0.0, 0.8, 1), ((1.2, -0.6), (0.3, 0.5), 0, 0.5, 2)]
    )
    rs = prepare_scene(scene)
    pose = Pose(0.1, -0.2, 0.2)
    a = render(rs, pose, -0.3, CAM)
    b = render(prepare_scene(scene), pose, -0.3, CAM)
    assert a.rgb.tobytes() == b.rgb.tobytes()
    assert a.depth.tobytes() == b.depth.tobytes()
    assert a.instance_ids.tobytes() == b.instance_ids.tobytes()
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        c = render(rs, pose, -0.3, CAM)
    finally:
        numba.set_num_threads(threads)
    assert a.rgb.tobytes() == c.rgb.tobytes()
    assert a.depth.tobytes() == c.depth.tobytes()


def test_categories_have_different_colours_and_faces_are_shaded() -> None:
    scene = make_scene(
        [((2.5, 0.6), (0.4, 0.6), 0.0, 1.5, 1), ((2.5, -0.6), (0.4, 0.6), 0.0, 1.5, 2)],
        categories={1: "chair", 2: "bed"},
    )
    f = view(scene)
    m1 = f.rgb[f.instance_ids == 1].astype(float).mean(axis=0)
    m2 = f.rgb[f.instance_ids == 2].astype(float).mean(axis=0)
    assert np.abs(m1 - m2).max() > 20
    # A low box seen from above: its top face is shaded differently from its front face.
    g = view(make_scene([((1.75, 0.0), (1.5, 1.0), 0.0, 0.4, 1)]))
    col = g.rgb[:, CU].astype(int)
    e = centre_column_slopes()
    front = col[(e < -0.49) & (e > -0.87)]
    top = col[(e > -0.47) & (e < -0.2)]
    assert len(front) and len(top)
    assert not np.array_equal(front[0], top[0])
    assert np.all(g.instance_ids[:, CU][(e < -0.2) & (e > -0.87)] == 1)


def test_same_category_instances_vary_slightly() -> None:
    scene = make_scene(
        [((2.5, 0.6), (0.4, 0.6), 0.0, 1.5, 1), ((2.5, -0.6), (0.4, 0.6), 0.0, 1.5, 2)],
        categories={1: "chair", 2: "chair"},
    )
    rs = prepare_scene(scene)
    c1, c2 = rs.colours[1], rs.colours[2]
    ratio = c1 / c2
    assert np.allclose(ratio, ratio[0], rtol=1e-3)  # same hue, brightness differs
    assert 0.75 < ratio[0] < 1.3 and abs(ratio[0] - 1.0) > 1e-3


def test_methods_agree() -> None:
    scene = make_scene(
        [
            WALL_2M,
            ((1.2, 0.4), (0.3, 0.3), 0.0, 0.9, 1),
            ((1.6, -0.5), (0.6, 0.3), 0.7, 0.75, 2),  # a floating slab (table top)
            ((1.0, -0.2), (0.2, 0.2), 1.9, 2.6, 3),  # hanging from the ceiling
        ]
    )
    rs = prepare_scene(scene)
    pose = Pose(0.05, 0.1, 0.15)
    cols = render(rs, pose, 0.0, CAM, method="columns")
    rays = render(rs, pose, 0.0, CAM, method="rays")
    np.testing.assert_array_equal(cols.instance_ids, rays.instance_ids)
    np.testing.assert_allclose(cols.depth, rays.depth, atol=1e-5)
    np.testing.assert_array_equal(cols.rgb, rays.rgb)
    big = Camera(width=160, height=120)
    tc = render(rs, pose, math.radians(-30), big, method="columns")
    tr = render(rs, pose, math.radians(-30), big, method="rays")
    assert (tc.instance_ids != tr.instance_ids).mean() < 0.01
    assert (np.abs(tc.depth - tr.depth) > 0.05).mean() < 0.01


def test_looking_under_and_onto_a_table_top() -> None:
    # A table top at 0.70-0.76 m from x = 1.0 to 2.5 (no legs), open space behind it.
    narrow = Camera(width=41, height=61, hfov_deg=60.0)
    scene = make_scene([((1.75, 0.0), (1.5, 1.0), 0.70, 0.76, 1)])
    f = view(scene, cam=narrow, max_range=20.0)
    e = centre_column_slopes(narrow)
    ids = f.instance_ids[:, 20]
    d = f.depth[:, 20]
    m = 0.005
    face = (e < -0.12 - m) & (e > -0.18 + m)
    top = (e > -0.12 + m) & (e < -0.048 - m)
    under = e < -0.18 - m  # floor hit within 4.8 m
    over = e > -0.048 + m
    assert face.sum() >= 1 and top.sum() >= 1 and under.sum() >= 5 and over.sum() >= 10
    assert np.all(ids[face] == 1)
    np.testing.assert_allclose(d[face], 1.0, atol=0.05)
    assert np.all(ids[top] == 1)
    np.testing.assert_allclose(d[top], (0.76 - OZ) / e[top], rtol=1e-4)
    # Under the slab the rays reach the floor behind it.
    assert np.all(ids[under] == 0)
    np.testing.assert_allclose(d[under], -OZ / e[under], rtol=1e-4)
    assert np.all(ids[over] == 0)


def test_door_lintel_is_seen_above_the_opening() -> None:
    # A wall at x = 3 m with a 2 m wide door and a lintel from 2.0 m to the ceiling.
    scene = make_scene(
        [
            ((3.05, 2.5), (0.1, 3.0), 0.0, CEIL, 0),
            ((3.05, -2.5), (0.1, 3.0), 0.0, CEIL, 0),
            ((3.05, 0.0), (0.1, 2.0), 2.0, CEIL, 0),
            ((4.5, 0.0), (0.4, 0.4), 0.0, 1.0, 1),  # an object seen through the door
        ]
    )
    f = view(scene)
    e = centre_column_slopes()
    d = f.depth[:, CU]
    ids = f.instance_ids[:, CU]
    lintel = (e > (2.0 - OZ) / 3.0 + 0.01) & (e < (CEIL - OZ) / 3.0 - 0.01)
    assert lintel.sum() >= 3
    np.testing.assert_allclose(d[lintel], 3.0, atol=0.05)
    assert np.all(ids[lintel] == 0)
    assert ids[CV] == 1  # through the opening
    assert abs(d[CV] - 4.3) <= 0.05


def test_table_bottom_face_seen_from_below() -> None:
    # The camera at 0.88 m below a slab at 1.2-1.3 m (x 0.5..2.5) looks up at its underside.
    scene = make_scene([((1.5, 0.0), (2.0, 1.0), 1.2, 1.3, 1)])
    tilt = math.radians(20.0)
    f = view(scene, tilt=tilt)
    assert f.instance_ids[CV, CU] == 1
    assert f.depth[CV, CU] == pytest.approx((1.2 - OZ) / math.sin(tilt), rel=1e-4)
    g = view(scene, tilt=tilt, method="rays")
    assert g.depth[CV, CU] == pytest.approx(f.depth[CV, CU], rel=1e-6)


def test_camera_outside_grid_looking_in() -> None:
    frame = GridFrame(x0=1.0, y0=-1.0, resolution=0.05, shape=(40, 40))  # x 1..3, y -1..1
    scene = make_scene([((2.5, 0.0), (0.4, 0.4), 0.0, 1.5, 1)], frame=frame)
    f = view(scene)
    assert f.instance_ids[CV, CU] == 1
    assert abs(f.depth[CV, CU] - 2.3) <= 0.05
    # Facing away from the grid: only floor and ceiling.
    away = view(scene, Pose(0.0, 0.0, math.pi))
    assert np.all(away.instance_ids == 0)


def test_agent_inside_a_box_reads_no_depth() -> None:
    f = view(make_scene([((0.0, 0.0), (0.5, 0.5), 0.0, 2.0, 1)]))
    assert np.all(f.depth == 0.0)
    assert np.all(f.instance_ids == 1)


def test_prepare_scene_intervals_and_distance_field() -> None:
    scene = make_scene([((2.05, 0.0), (0.1, 0.1), 0.0, 9.0, 0), ((1.0, 1.0), (0.1, 0.1), -1, 0, 3)])
    rs = prepare_scene(scene)
    assert rs.n_intervals == 4  # 2x2 cells; the interval below the floor is dropped
    assert float(rs.iv_hi.max()) == pytest.approx(CEIL)
    dist = rs.dist.reshape(FRAME.shape)
    r, c = FRAME.to_cell(2.025, 0.025)
    assert dist[r, c] == 0
    assert dist[r, c + 5] == 4
    assert dist[r + 3, c - 7] == 7
    assert rs.n_ids == 4  # ids 0..3 (instances 1..3 listed)
    empty = prepare_scene(make_scene([]))
    assert empty.n_intervals == 0 and int(empty.dist.min()) == 255


def test_bad_arguments_raise() -> None:
    rs = prepare_scene(make_scene([]))
    with pytest.raises(ValueError, match="tilt"):
        render(rs, Pose(0, 0, 0), math.radians(70.0), CAM)
    with pytest.raises(ValueError, match="method"):
        render(rs, Pose(0, 0, 0), 0.0, CAM, method="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_range"):
        render(rs, Pose(0, 0, 0), 0.0, CAM, max_range=0.0)
    bad = make_scene([])
    bad.col_lo = bad.col_lo[:, :10]
    with pytest.raises(ValueError, match="shapes differ"):
        prepare_scene(bad)
