"""OccupancyMap on frames rendered from hand-built scenes with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame
from cognav.core.geometry import backproject
from cognav.core.types import Camera, Observation, Pose
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap, dilate_cells
from cognav.scenes.scene import Scene, add_interval, box_mask, empty_columns
from cognav.sim.render import prepare_scene, render

CAM = Camera(width=160, height=120)
FRAME = GridFrame(x0=-6.0, y0=-6.0, resolution=0.05, shape=(240, 360))
CEIL = 2.6
M = 240  # map cells per side (12 m)

Box = tuple[tuple[float, float], tuple[float, float], float, float]


def scene_of(boxes: list[Box]) -> Scene:
    lo, hi, ids = empty_columns(FRAME.shape)
    for center, size, z0, z1 in boxes:
        add_interval(lo, hi, ids, box_mask(FRAME, center, size, 0.0), z0, z1, 0)
    return Scene(
        name="hand",
        source="test",
        frame=FRAME,
        navigable=np.ones(FRAME.shape, dtype=np.bool_),
        col_lo=lo,
        col_hi=hi,
        col_id=ids,
        ceiling_height=CEIL,
    )


WALL_2M: Box = ((2.05, 0.0), (0.1, 9.0), 0.0, CEIL)


def observe(scene: Scene, pose: Pose, tilt: float = 0.0, step: int = 0) -> Observation:
    fr = render(prepare_scene(scene), pose, tilt, CAM)
    return Observation(
        rgb=fr.rgb, depth=fr.depth, pose=pose, tilt=tilt, collided=False, step=step, camera=CAM
    )


ORIGIN = Pose(0.0, 0.0, 0.0)


def fresh_map(start: Pose = ORIGIN, **kw: float) -> OccupancyMap:
    om = OccupancyMap(OccupancyConfig(size=M, **kw))  # type: ignore[arg-type]
    om.reset(start)
    return om


def cell(om: OccupancyMap, x: float, y: float) -> tuple[int, int]:
    return om.frame.to_cell(x, y)


def xs_where(om: OccupancyMap, layer: np.ndarray) -> np.ndarray:
    rr, cc = np.nonzero(layer)
    xs, _ = om.frame.cells_to_world(rr, cc)
    return xs


def test_frame_is_centred_on_the_first_pose() -> None:
    om = fresh_map(Pose(1.3, -2.1, 0.4))
    assert om.frame.x0 == pytest.approx(1.3 - M * 0.05 / 2)
    assert om.frame.y0 == pytest.approx(-2.1 - M * 0.05 / 2)
    assert om.frame.shape == (M, M)
    assert om.bounds is None


def test_wall_two_metres_ahead() -> None:
    om = fresh_map()
    om.update(observe(scene_of([WALL_2M]), Pose(0.0, 0.0, 0.0)))
    obst_x = xs_where(om, om.obstacle)
    assert len(obst_x) > 20
    assert np.all(np.abs(obst_x - 2.025) < 0.06)  # the wall's near face is at x = 2.0
    # Cells between the agent and the wall, straight ahead, are explored and free.
    for x in np.arange(0.7, 1.95, 0.05):
        r, c = cell(om, float(x), 0.0)
        assert om.explored[r, c] and not om.obstacle[r, c], x
    # Behind the wall: unknown.
    for x in np.arange(2.15, 5.0, 0.1):
        r, c = cell(om, float(x), 0.0)
        assert not om.explored[r, c], x
    # Behind the agent: unknown; the agent's own cell: explored and visited.
    r, c = cell(om, -1.0, 0.0)
    assert not om.explored[r, c]
    assert om.explored[om.agent_cell] and om.visited[om.agent_cell]
    # The field of view (79 degrees) bounds the explored wedge at 1.8 m ahead.
    half = 1.8 * math.tan(math.radians(79.0 / 2))
    assert om.explored[cell(om, 1.8, 0.9 * half)]
    assert not om.explored[cell(om, 1.8, 1.15 * half)]


def test_level_camera_leaves_near_floor_unknown_and_tilt_down_sees_it() -> None:
    scene = scene_of([WALL_2M])
    level = fresh_map()
    level.update(observe(scene, Pose(0.0, 0.0, 0.0), 0.0))
    down = fresh_map()
    down.update(observe(scene, Pose(0.0, 0.0, 0.0), -math.radians(30.0)))
    near = [cell(level, x, 0.0) for x in (0.3, 0.4, 0.5)]
    assert not any(level.explored[rc] for rc in near)
    assert all(down.explored[rc] for rc in near)
    # Both see the wall.
    assert np.all(np.abs(xs_where(down, down.obstacle) - 2.025) < 0.06)


def test_free_space_from_missing_depth() -> None:
    # Nothing within 5 m: shallow rays read 0 and free the floor out to about 5 m.
    om = fresh_map()
    om.update(observe(scene_of([((8.05, 0.0), (0.1, 9.0), 0.0, CEIL)]), Pose(0.0, 0.0, 0.0)))
    assert om.explored[cell(om, 4.5, 0.0)]
    assert not om.explored[cell(om, 5.3, 0.0)]
    assert not om.obstacle.any()
    # A wall 0.3 m ahead (closer than min_depth): every reading is 0, nothing is freed.
    om = fresh_map()
    om.update(observe(scene_of([((0.35, 0.0), (0.1, 9.0), 0.0, CEIL)]), Pose(0.0, 0.0, 0.0)))
    assert not om.explored[cell(om, 1.0, 0.0)]
    assert not om.explored[cell(om, 3.0, 0.0)]


def test_height_band() -> None:
    boxes: list[Box] = [
        WALL_2M,
        ((1.2, 0.6), (0.3, 0.3), 0.0, 0.3),  # low box: obstacle
        ((1.2, -0.6), (0.3, 0.3), 1.3, 1.6),  # floating shelf above the agent: not
        ((1.5, 0.0), (0.3, 0.3), 0.0, 0.04),  # a rug: floor
    ]
    om = fresh_map()
    scene = scene_of(boxes)
    level = observe(scene, Pose(0.0, 0.0, 0.0))
    pts = backproject(level.depth, CAM, level.pose, 0.0)
    seen_shelf = (pts[:, 2] > 1.29) & (pts[:, 1] < -0.4) & (pts[:, 0] < 1.4)
    assert seen_shelf.sum() > 10  # the level camera sees the shelf's underside
    om.update(level)
    om.update(observe(scene, Pose(0.0, 0.0, 0.0), -math.radians(20.0), step=1))

    def region(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
        r0, c0 = cell(om, x0, y0)
        r1, c1 = cell(om, x1, y1)
        return om.obstacle[r0 : r1 + 1, c0 : c1 + 1]

    assert region(1.0, 1.4, 0.4, 0.8).sum() >= 3  # the low box
    assert not region(0.9, 1.5, -0.9, -0.3).any()  # nothing under the shelf
    r, c = cell(om, 1.5, 0.0)
    assert om.explored[r, c] and not om.obstacle[r, c]


def test_footprint_trajectory_and_bounds() -> None:
    scene = scene_of([WALL_2M])
    om = fresh_map()
    om.update(observe(scene, Pose(0.0, 0.0, 0.0)))
    om.update(observe(scene, Pose(0.5, 0.0, 0.0), step=1))
    assert om.agent_cell == cell(om, 0.5, 0.0)
    path = [cell(om, x, 0.0) for x in np.arange(0.0, 0.5, 0.05)]
    assert all(om.visited[rc] for rc in path)
    assert om.explored[cell(om, 0.5, 0.1)]  # inside the 0.15 m footprint
    b = om.bounds
    assert b is not None
    rr, cc = np.nonzero(om.explored | om.obstacle | om.visited)
    assert (rr.min(), rr.max(), cc.min(), cc.max()) == b
    r0, r1, c0, c1 = om.crop_box(3)
    assert r0 == b[0] - 3 and r1 == b[1] + 4 and c0 == b[2] - 3 and c1 == b[3] + 4
    # reset clears everything
    om.reset(Pose(0.0, 0.0, 0.0))
    assert not om.explored.any() and not om.visited.any() and om.bounds is None


def test_traversable_keeps_clear_of_obstacles() -> None:
    om = fresh_map()
    om.update(observe(scene_of([WALL_2M]), Pose(0.0, 0.0, 0.0)))
    trav = om.traversable()
    assert trav[cell(om, 1.0, 0.0)]
    assert not trav[cell(om, 1.9, 0.0)]  # within 0.18 m of the wall
    assert not trav[cell(om, -1.0, 0.0)]  # unknown
    assert not np.any(trav & om.obstacle)
    assert om.free()[cell(om, 1.9, 0.0)]


def test_instance_layer_and_layers_stack() -> None:
    om = fresh_map()
    om.mark_instance(np.array([[10, 11], [10, 12], [-5, 3]]), 4)
    om.mark_instance(np.array([[20, 20]]), 7)
    assert om.instance_ids[10, 11] == 4 and om.instance_ids[10, 12] == 4
    assert om.bounds == (10, 20, 11, 20)
    om.clear_instance(4)
    assert not (om.instance_ids == 4).any() and om.instance_ids[20, 20] == 7
    om.mark_instance(np.array([[12, 14], [13, 14], [30, 9]]), 5)
    om.clear_instance(5, within=(12, 14, 14, 15))  # searched only there
    assert om.instance_ids[30, 9] == 5 and not (om.instance_ids[12:14, 14] == 5).any()
    om.clear_instance(5, within=(30, 31, 9, 10))
    om.clear_instance(7, within=(100, 110, 100, 110))  # nothing there
    assert not (om.instance_ids == 5).any() and om.instance_ids[20, 20] == 7
    layer = np.zeros((M, M), dtype=np.int32)
    layer[5:8, 5:8] = 3
    om.set_instance_layer(layer)
    stack = om.layers()
    assert stack.shape == (M, M, 4) and stack.dtype == np.float32
    assert stack[6, 6, 3] == 3.0 and stack[20, 20, 3] == 0.0
    with pytest.raises(ValueError):
        om.mark_instance(np.array([[1, 1]]), 0)
    with pytest.raises(ValueError):
        om.set_instance_layer(np.zeros((3, 3), dtype=np.int32))


def test_visualize_colours() -> None:
    om = fresh_map()
    om.update(observe(scene_of([WALL_2M]), Pose(0.0, 0.0, 0.0)))
    om.mark_instance(np.array([[5, 5]]), 2)
    img = om.visualize()
    assert img.shape == (M, M, 3) and img.dtype == np.uint8
    r, c = cell(om, 1.0, 0.0)
    assert tuple(img[r, c]) == (255, 255, 255)
    r, c = np.argwhere(om.obstacle)[0]
    assert tuple(img[r, c]) == (70, 70, 70)
    assert tuple(img[om.agent_cell]) == (220, 40, 40)
    assert tuple(img[5, 5]) not in {(232, 232, 232), (255, 255, 255)}
    box = om.crop_box(2)
    assert om.visualize(box).shape == (box[1] - box[0], box[3] - box[2], 3)


def test_errors() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        OccupancyMap(OccupancyConfig(size=M)).update(observe(scene_of([]), Pose(0, 0, 0)))
    with pytest.raises(CognavError, match="occupancy.stride"):
        OccupancyConfig(stride=0)
    with pytest.raises(CognavError, match="obstacle_min_height"):
        OccupancyConfig(obstacle_min_height=1.2, obstacle_max_height=1.0)
    om = fresh_map()
    obs = observe(scene_of([]), Pose(0, 0, 0))
    obs.depth = obs.depth[:10]
    with pytest.raises(ValueError, match="depth shape"):
        om.update(obs)


def test_dilate_cells() -> None:
    m = np.zeros((11, 11), dtype=np.bool_)
    m[5, 5] = True
    d = dilate_cells(m, 2.0)
    assert d[5, 7] and d[3, 5] and not d[7, 7] and d.sum() == 13
    assert np.array_equal(dilate_cells(m, 0.5), m)


def test_bounds_cover_every_written_cell_over_many_updates() -> None:
    """Cells seen again are not re-marked; the bounds still cover exactly what was written,
    and integrating a frame twice changes nothing."""
    scene = scene_of([WALL_2M])
    om = fresh_map()
    poses = [Pose(0.1 * k, 0.05 * k, 0.4 * k) for k in range(8)]
    for k, pose in enumerate(poses):
        om.update(observe(scene, pose, step=k))
        rr, cc = np.nonzero(om.explored | om.obstacle | om.visited)
        assert (rr.min(), rr.max(), cc.min(), cc.max()) == om.bounds
    before = (om.explored.copy(), om.obstacle.copy(), om.bounds)
    om.update(observe(scene, poses[-1], step=len(poses)))
    assert np.array_equal(before[0], om.explored) and np.array_equal(before[1], om.obstacle)
    assert before[2] == om.bounds


def test_cell_index_is_the_floor_of_the_quotient() -> None:
    """The kernels' ``_cell`` (a product with 1 / res, checked near integers) gives
    ``floor(v / res)`` exactly, also for values on and next to cell edges."""
    from cognav.mapping.occupancy import _cell

    rng = np.random.default_rng(0)
    for res in (0.05, 0.1, 0.025, 0.07):
        edges = np.arange(-50, 1000) * res
        values = np.concatenate(
            [
                rng.uniform(-5.0, 50.0, 2000),
                edges,
                np.nextafter(edges, -np.inf),
                np.nextafter(edges, np.inf),
            ]
        )
        for v in values:
            assert _cell(float(v), res, 1.0 / res) == math.floor(float(v) / res)


def test_pixel_table_matches_the_per_pixel_formulas() -> None:
    """The table's per-pixel free-ray start and missing-depth codes are what the per-frame
    formulas give (the same float operations), for level, tilted and high cameras."""
    from cognav.mapping.occupancy import _pixel_table

    for cam, tilt, free_h in (
        (CAM, 0.0, 0.5),
        (CAM, -0.5, 0.5),
        (Camera(width=64, height=48, height_m=0.3), -0.2, 0.5),
    ):
        t = _pixel_table(cam, tilt, 1, free_h)
        n_cols = len(t.cols)
        for j in range(len(t.rows)):
            for i in range(n_cols):
                k = j * n_cols + i
                hl = float(np.hypot(t.fwd[j], t.right[i]))
                assert t.horiz[k] == hl
                g = t.up[j] / hl
                oz = cam.height_m
                if g < 0.0:
                    rho_a = (free_h - oz) / g if oz > free_h else 0.0
                else:
                    rho_a = 1.0e30 if oz > free_h else 0.0
                assert t.rho_a[k] == rho_a
                code = 0
                if g < 0.0:
                    t_floor = (-oz / g) / hl
                    if cam.min_depth <= t_floor <= cam.max_depth:
                        code = 1
                    elif t_floor > cam.max_depth and rho_a < cam.max_depth * hl:
                        code = 2
                assert t.miss[k] == code


def test_every_second_pixel_maps_what_every_pixel_maps() -> None:
    """At the Habitat camera's 640 x 480 the cognitive map's stride 2 (rays at most 2.6 cm
    apart at 5 m) maps the same room as stride 1: a wall 4 m ahead, a box and a low table in
    between. It invents no obstacle cell; it misses a few on the table's top, seen at a
    grazing angle (rows of cells between sampled image rows), but none that the agent's
    radius does not cover: the traversable cells agree to 0.5 %."""
    cam = Camera(width=640, height=480)
    scene = scene_of(
        [((4.05, 0.0), (0.1, 9.0), 0.0, CEIL), ((2.0, 1.2), (0.6, 0.6), 0.0, 0.9),
         ((2.5, -1.5), (1.0, 0.6), 0.0, 0.75)]
    )  # fmt: skip
    fr = render(prepare_scene(scene), ORIGIN, 0.0, cam)
    obs = Observation(
        rgb=fr.rgb, depth=fr.depth, pose=ORIGIN, tilt=0.0, collided=False, step=0, camera=cam
    )
    full, half = fresh_map(stride=1), fresh_map(stride=2)
    full.update(obs)
    half.update(obs)
    assert full.explored.sum() > 1000 and full.obstacle.sum() > 100
    assert not (half.obstacle & ~full.obstacle).any()
    assert (half.explored & full.explored).sum() >= 0.97 * full.explored.sum()
    assert (half.explored & ~full.explored).sum() <= 0.01 * full.explored.sum()
    # the faces towards the camera are whole: the wall and the box's and the table's fronts
    for x, ys in ((4.02, np.arange(-2.0, 2.0, 0.05)), (1.72, np.arange(0.95, 1.45, 0.05)),
                  (2.02, np.arange(-1.75, -1.25, 0.05))):  # fmt: skip
        face = [cell(full, x, float(y)) for y in ys]
        assert sum(bool(full.obstacle[rc]) for rc in face) >= 0.7 * len(face), x
        assert all(full.obstacle[rc] == half.obstacle[rc] for rc in face), x
    a, b = full.traversable(), half.traversable()
    assert (a ^ b).sum() <= 0.005 * a.sum()


def test_the_cognitive_map_reads_every_second_pixel_and_fbe_every_pixel() -> None:
    from cognav.agents.specs import spec_from_mapping
    from cognav.mapping.cognitive_map import CognitiveMapConfig

    assert CognitiveMapConfig().occupancy.stride == 2
    assert CognitiveMapConfig(occupancy={"size": 480}).occupancy.stride == 2  # type: ignore[arg-type]
    assert CognitiveMapConfig(occupancy=OccupancyConfig(size=480)).occupancy.stride == 1  # type: ignore[arg-type]
    assert OccupancyConfig().stride == 1
    kept = spec_from_mapping({"agent": "cognav", "map": {"occupancy": {"obstacle_dilation": 0.2}}})
    assert kept.map.occupancy.stride == 2  # type: ignore[attr-defined]
    assert spec_from_mapping({"agent": "fbe"}).occupancy.stride == 1  # type: ignore[attr-defined]
