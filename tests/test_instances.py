"""3-D instance fusion: voxel keys, back-projected detections, DBSCAN, matching, merging."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from conftest import box_points
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.config import ConfigError
from cognav.core.frames import GridFrame
from cognav.core.geometry import camera_axes, camera_centre
from cognav.core.types import Camera, Detection, Pose
from cognav.mapping.instances import (
    VOXEL_SIZE,
    InstanceConfig,
    InstanceStore,
    MapInstance,
    box_overlap,
    pack_voxels,
    union_keys,
    unpack_voxels,
    voxel_keys,
    voxel_overlap,
    voxel_set,
)

CAM = Camera(width=320, height=240)
Box = tuple[tuple[float, float, float], tuple[float, float, float]]


def render_boxes(
    boxes: list[Box], pose: Pose, tilt: float = 0.0, camera: Camera = CAM
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int32]]:
    """Z-depth (0 = no reading) and ids (k + 1 for ``boxes[k]``, 0 floor/nothing) of
    axis-aligned boxes over a floor at z = 0, by the slab method with the contract's
    camera model (rays with unit forward component, so the ray parameter is z-depth)."""
    u = np.arange(camera.width, dtype=np.float64)
    v = np.arange(camera.height, dtype=np.float64)
    uu, vv = np.meshgrid(u, v)
    r = (uu - camera.cx) / camera.fx
    d = (vv - camera.cy) / camera.fy
    axes = camera_axes(pose.yaw, tilt)
    dirs = axes[0] + r[..., None] * axes[1] + d[..., None] * axes[2]  # (H, W, 3)
    c = camera_centre(pose, camera)
    best = np.full(r.shape, np.inf)
    ids = np.zeros(r.shape, dtype=np.int32)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(dirs[..., 2] < 0, -c[2] / dirs[..., 2], np.inf)
    best = np.minimum(best, t_floor)
    for k, (lo, hi) in enumerate(boxes):
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (np.asarray(lo) - c) / dirs
            t2 = (np.asarray(hi) - c) / dirs
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < best)
        best[hit] = tmin[hit]
        ids[hit] = k + 1
    depth = np.where((best >= camera.min_depth) & (best <= camera.max_depth), best, 0.0).astype(
        np.float32
    )
    ids[depth == 0] = 0
    return depth, ids


BOX: Box = ((2.0, -0.3, 0.0), (2.6, 0.3, 0.6))


# ----------------------------------------------------------------------------- voxel keys


@given(
    st.lists(
        st.tuples(
            st.integers(-(2**20) + 4, 2**20 - 5),
            st.integers(-(2**20) + 4, 2**20 - 5),
            st.integers(-(2**20) + 4, 2**20 - 5),
        ),
        min_size=1,
        max_size=50,
    )
)
def test_pack_unpack_round_trip_and_order(ijk: list[tuple[int, int, int]]) -> None:
    a = np.array(ijk, dtype=np.int64)
    keys = pack_voxels(a)
    assert np.array_equal(unpack_voxels(keys), a)
    # key order is lexicographic (i, j, k) order
    assert np.array_equal(np.argsort(keys, kind="stable"), np.lexsort((a[:, 2], a[:, 1], a[:, 0])))


def test_pack_rejects_out_of_range_and_voxel_keys_floor() -> None:
    with pytest.raises(ValueError):
        pack_voxels([[2**20, 0, 0]])
    with pytest.raises(ValueError):
        voxel_keys([[1e9, 0.0, 0.0]])
    keys = voxel_keys([[0.01, -0.01, 0.07], [0.02, -0.02, 0.06], [-0.06, 0.0, 0.0]])
    assert unpack_voxels(keys).tolist() == [[-2, 0, 0], [0, -1, 1]]


def test_overlap_measures() -> None:
    a = voxel_keys(box_points((0, 0, 0.1), (0.5, 0.5, 0.6), bottom=False))
    assert voxel_overlap(a, a) == 1.0
    shifted = np.sort(a + pack_voxels([[1, 0, 0]])[0] - pack_voxels([[0, 0, 0]])[0])
    assert voxel_overlap(a, shifted, dilation=1) == 1.0
    assert voxel_overlap(a, shifted, dilation=0) < 1.0
    far = voxel_keys(box_points((3, 0, 0.1), (3.5, 0.5, 0.6), bottom=False))
    assert voxel_overlap(a, far) == 0.0
    assert voxel_overlap(a, far) == voxel_overlap(far, a)
    lo, hi = np.array([0, 0, 0]), np.array([9, 9, 9])
    assert box_overlap(lo, hi, np.array([2, 2, 2]), np.array([4, 4, 4])) == 1.0
    assert box_overlap(lo, hi, np.array([10, 0, 0]), np.array([12, 9, 9])) == 0.0


# ----------------------------------------------------------------------------- fusion


def detections_for(ids: np.ndarray, label: str, score: float = 0.9, k: int = 1) -> list[Detection]:
    return [Detection(ids == k, label, score)]


def test_box_seen_from_two_sides_fuses_into_one_instance() -> None:
    store = InstanceStore()
    front = Pose(0.8, 0.0, 0.0)  # looks along +x at the face x = 2.0
    side = Pose(2.3, -1.5, math.pi / 2)  # looks along +y at the face y = -0.3
    d1, i1 = render_boxes([BOX], front)
    d2, i2 = render_boxes([BOX], side)
    ids1 = store.integrate(detections_for(i1, "cabinet"), d1, CAM, front, 0.0, step=0)

    def side_face_voxels(inst: MapInstance) -> int:
        p = inst.points()
        return int(np.count_nonzero((p[:, 0] > 2.1) & (p[:, 2] < 0.5)))

    assert side_face_voxels(store[ids1[0]]) == 0  # the front view sees the front and top only
    ids2 = store.integrate(detections_for(i2, "cabinet"), d2, CAM, side, 0.0, step=1)
    assert ids1 == ids2 == [1]
    assert len(store) == 1
    inst = store[1]
    assert inst.detection_count == 2
    assert (inst.first_step, inst.last_step) == (0, 1)
    # the fused instance spans both faces: the box's x and y extents
    assert inst.bbox_min[0] == pytest.approx(2.0, abs=0.06)
    assert inst.bbox_max[0] == pytest.approx(2.6, abs=0.06)
    assert inst.bbox_min[1] == pytest.approx(-0.3, abs=0.06)
    assert inst.bbox_max[1] == pytest.approx(0.3, abs=0.06)
    assert inst.bbox_max[2] == pytest.approx(0.6, abs=0.06)
    assert side_face_voxels(inst) > 20
    assert len(inst.distinct_viewpoints()) == 2
    assert inst.viewpoints.shape == (2, 3)
    pts = inst.points()
    assert pts.shape == (inst.n_voxels, 3)
    assert np.all(pts >= inst.bbox_min) and np.all(pts <= inst.bbox_max)


def test_two_separate_boxes_stay_two_instances() -> None:
    store = InstanceStore()
    a: Box = ((2.0, -1.2, 0.0), (2.5, -0.7, 0.5))
    b: Box = ((2.0, 0.5, 0.0), (2.5, 1.0, 0.5))
    pose = Pose(0.5, 0.0, 0.0)
    depth, ids = render_boxes([a, b], pose)
    dets = [Detection(ids == 1, "cabinet", 0.8), Detection(ids == 2, "cabinet", 0.8)]
    assert store.integrate(dets, depth, CAM, pose, 0.0, step=0) == [1, 2]
    assert store.integrate(dets, depth, CAM, pose, 0.0, step=1) == [1, 2]
    assert len(store) == 2
    assert store[1].centroid[1] < 0 < store[2].centroid[1]
    assert store[1].detection_count == store[2].detection_count == 2


def test_label_votes_accumulate_and_label_flips() -> None:
    store = InstanceStore(InstanceConfig(min_score=0.0))  # fuse every score (default: >= 0.7)
    pose = Pose(0.8, 0.0, 0.0)
    depth, ids = render_boxes([BOX], pose)
    for step, (label, score) in enumerate(
        [("chair", 0.6), ("chair", 0.6), ("sofa", 0.9), ("sofa", 0.9)]
    ):
        store.integrate(detections_for(ids, label, score), depth, CAM, pose, 0.0, step)
        if step == 1:
            assert store[1].label == "chair"
    assert len(store) == 1
    inst = store[1]
    assert inst.label_votes == pytest.approx({"chair": 1.2, "sofa": 1.8})
    assert inst.label_counts == {"chair": 2, "sofa": 2}
    assert inst.label == "sofa"
    assert inst.label_share("sofa") == pytest.approx(0.6)
    assert inst.score == pytest.approx(0.9)
    assert [s.label for s in inst.sightings] == ["chair", "chair", "sofa", "sofa"]


def test_dbscan_drops_mask_bleeding_onto_a_far_wall() -> None:
    wall: Box = ((4.5, -3.0, 0.0), (4.6, 3.0, 2.5))
    pose = Pose(0.8, 0.0, 0.0)
    depth, ids = render_boxes([BOX, wall], pose)
    mask = ids == 1
    # the mask bleeds onto a patch of the wall to the left of the box
    rows, cols = np.nonzero(ids == 2)
    patch = (rows < rows.min() + 25) & (cols < cols.min() + 40)
    mask[rows[patch], cols[patch]] = True
    assert np.count_nonzero(mask & (ids == 2)) > 200
    store = InstanceStore()
    store.integrate([Detection(mask, "cabinet", 0.9)], depth, CAM, pose, 0.0, step=0)
    assert len(store) == 1
    inst = store[1]
    assert inst.bbox_max[0] <= BOX[1][0] + 0.06  # nothing left out at the wall (x = 4.5)
    assert inst.bbox_min[0] >= BOX[0][0] - 0.06


def test_floor_points_under_a_mask_are_dropped() -> None:
    pose = Pose(0.8, 0.0, 0.0)
    depth, ids = render_boxes([BOX], pose, tilt=-0.4)
    mask = np.zeros_like(ids, dtype=bool)
    rows, cols = np.nonzero(ids == 1)
    mask[rows.min() : rows.max() + 8, cols.min() : cols.max() + 1] = True  # 8 rows of floor
    store = InstanceStore()
    store.integrate([Detection(mask, "cabinet", 0.9)], depth, CAM, pose, -0.4, step=0)
    assert store[1].bbox_min[2] >= 0.0
    assert store[1].ijk[:, 2].min() >= 0


def test_small_mask_is_sampled_densely() -> None:
    pose = Pose(0.0, 0.0, 0.0)
    small: Box = ((4.0, -0.05, 0.8), (4.05, 0.05, 0.9))
    depth, ids = render_boxes([small], pose)
    assert 0 < np.count_nonzero(ids == 1) < 200
    store = InstanceStore()
    assert store.integrate(detections_for(ids, "clock"), depth, CAM, pose, 0.0, 0) == [1]


def test_empty_and_low_score_detections_are_ignored() -> None:
    pose = Pose(0.8, 0.0, 0.0)
    depth, ids = render_boxes([BOX], pose)
    store = InstanceStore(InstanceConfig(min_score=0.5))
    dets = [Detection(np.zeros_like(ids, dtype=bool), "chair", 0.9)]
    dets += detections_for(ids, "chair", 0.3)
    assert store.integrate(dets, depth, CAM, pose, 0.0, 0) == []
    assert len(store) == 0


def test_different_labels_need_exact_overlap() -> None:
    """A cup standing on a table stays its own instance although it touches the table."""
    store = InstanceStore()
    pose = Pose(0.0, 0.0, 0.0)
    table = box_points((1.0, -0.5, 0.70), (2.2, 0.5, 0.75), bottom=False)
    cup = box_points((1.5, -0.05, 0.75), (1.6, 0.05, 0.85), bottom=False)
    t = store.add_points(table, "table", 0.9, pose, step=0)
    c = store.add_points(cup, "cup", 0.9, pose, step=0)
    assert (t, c) == (1, 2)
    assert store.add_points(cup, "cup", 0.8, pose, step=1) == 2


@settings(max_examples=25, deadline=None)
@given(
    st.floats(-0.1, 0.1),
    st.floats(-0.1, 0.1),
    st.floats(0.0, 0.05),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
)
def test_merge_is_order_independent(dx: float, dy: float, dz: float, ox: float, oy: float) -> None:
    a = box_points((ox, oy, 0.1), (ox + 0.5, oy + 0.4, 0.5), bottom=False)
    b = a + np.array([dx, dy, dz])
    pose = Pose(0.0, 0.0, 0.0)
    unions = []
    for first, second in ((a, b), (b, a)):
        store = InstanceStore(InstanceConfig(merge_every=0))
        i1 = store.add_points(first, "cabinet", 0.7, pose, step=0)
        i2 = store.add_points(second, "cabinet", 0.7, pose, step=1)
        assert i1 == i2 == 1
        assert len(store) == 1
        unions.append(store[1].voxels)
    assert np.array_equal(unions[0], unions[1])
    assert np.array_equal(unions[0], np.union1d(voxel_keys(a), voxel_keys(b)))


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 7), st.integers(0, 7)),
        min_size=1,
        max_size=20,
    )
)
def test_ids_are_stable_and_unique(cells: list[tuple[int, int]]) -> None:
    """Boxes on a 1.5 m lattice, observed in any order and any number of times: one id per
    distinct box, ids 1..n in order of first sight, never changing."""
    store = InstanceStore()
    pose = Pose(0.0, 0.0, 0.0)
    first_id: dict[tuple[int, int], int] = {}
    for step, (i, j) in enumerate(cells):
        lo = (1.5 * i, 1.5 * j, 0.1)
        iid = store.add_points(
            box_points(lo, (lo[0] + 0.4, lo[1] + 0.4, 0.5), bottom=False), "box", 0.5, pose, step
        )
        assert iid is not None
        expected = first_id.setdefault((i, j), len(first_id) + 1)
        assert iid == expected
    assert store.ids == list(range(1, len(first_id) + 1))
    assert len({inst.id for inst in store}) == len(store)


def test_merge_overlapping_keeps_lower_id() -> None:
    store = InstanceStore(InstanceConfig(merge_every=0))
    pose = Pose(0.0, 0.0, 0.0)
    left = box_points((0.0, 0.0, 0.1), (0.4, 0.4, 0.5), bottom=False)
    right = box_points((1.0, 0.0, 0.1), (1.4, 0.4, 0.5), bottom=False)
    assert store.add_points(left, "sofa", 0.8, pose, 0) == 1
    assert store.add_points(right, "sofa", 0.8, pose, 1) == 2
    # a long view joins both: it matches 1 (first best) and grows it over 2
    bridge = box_points((0.0, 0.0, 0.1), (1.4, 0.4, 0.5), bottom=False)
    assert store.add_points(bridge, "sofa", 0.8, pose, 2) == 1
    assert len(store) == 2
    assert store.merge_overlapping() == [(1, 2)]
    assert store.ids == [1]
    assert store.resolve(2) == 1
    assert store.get(2) is store[1]
    assert store[1].detection_count == 3
    assert store.merges == [(1, 2)]


def test_periodic_merge_runs_inside_add_points() -> None:
    store = InstanceStore(InstanceConfig(merge_every=1))
    pose = Pose(0.0, 0.0, 0.0)
    left = box_points((0.0, 0.0, 0.1), (0.4, 0.4, 0.5), bottom=False)
    right = box_points((1.0, 0.0, 0.1), (1.4, 0.4, 0.5), bottom=False)
    both = box_points((0.0, 0.0, 0.1), (1.4, 0.4, 0.5), bottom=False)
    store.add_points(left, "sofa", 0.8, pose, 0)
    store.add_points(right, "sofa", 0.8, pose, 1)
    assert store.add_points(both, "sofa", 0.8, pose, 2) == 1
    assert store.ids == [1]


class RecordingJudge:
    def __init__(self, answer: bool | None) -> None:
        self.answer = answer
        self.calls: list[tuple[int, int]] = []

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None:
        self.calls.append((a.id, b.id))
        return self.answer


def test_judge_decides_ambiguous_merges_only() -> None:
    pose = Pose(0.0, 0.0, 0.0)
    front = box_points((0.0, 0.0, 0.1), (0.05, 0.45, 0.9), bottom=False)  # a chair's front...
    back = box_points(
        (0.2, 0.0, 0.1), (0.25, 0.45, 0.9), bottom=False
    )  # ... and back: disjoint parts
    far = box_points((3.0, 0.0, 0.1), (3.45, 0.45, 0.9), bottom=False)
    no_judge = InstanceStore()
    no_judge.add_points(front, "chair", 0.9, pose, 0)
    no_judge.add_points(back, "chair", 0.9, pose, 1)
    assert len(no_judge) == 2

    judge = RecordingJudge(True)
    store = InstanceStore(judge=judge)
    assert store.add_points(front, "chair", 0.9, pose, 0) == 1
    assert store.add_points(far, "chair", 0.9, pose, 1) == 2
    assert judge.calls == []  # far apart: not ambiguous
    assert store.add_points(back, "chair", 0.9, pose, 2) == 1
    assert judge.calls == [(1, 3)]  # the candidate carries the id it would get
    assert store.ids == [1, 2]
    assert store.add_points(front, "chair", 0.9, pose, 3) == 1  # clear match: no call
    assert len(judge.calls) == 1

    saying_no = RecordingJudge(False)
    store2 = InstanceStore(judge=saying_no)
    store2.add_points(front, "chair", 0.9, pose, 0)
    assert store2.add_points(back, "chair", 0.9, pose, 1) == 2
    assert len(saying_no.calls) == 1


def test_voxel_cap_keeps_a_fixed_subset() -> None:
    store = InstanceStore(InstanceConfig(max_voxels=50))
    pose = Pose(0.0, 0.0, 0.0)
    pts = box_points((0.0, 0.0, 0.1), (0.5, 0.5, 0.5), bottom=False)
    store.add_points(pts, "box", 0.5, pose, 0)
    assert store[1].n_voxels == 50
    assert np.all(np.diff(store[1].voxels) > 0)
    store.add_points(pts, "box", 0.5, pose, 1)
    assert store[1].n_voxels == 50


def test_footprint_cells_and_near() -> None:
    store = InstanceStore()
    pose = Pose(0.0, 0.0, 0.0)
    store.add_points(
        box_points((1.01, 1.01, 0.1), (1.21, 1.21, 0.4), bottom=False), "box", 0.5, pose, 0
    )
    frame = GridFrame(x0=0.0, y0=0.0, resolution=VOXEL_SIZE, shape=(40, 40))
    rows, cols = store[1].footprint_cells(frame)
    assert rows.min() == 20 and rows.max() == 24 and cols.min() == 20 and cols.max() == 24
    assert store[1].footprint_xy().shape == (25, 2)
    assert [i.id for i in store.near(1.1, 1.1, 0.5)] == [1]
    assert store.near(3.0, 3.0, 0.5) == []


def test_distinct_viewpoints() -> None:
    store = InstanceStore()
    pts = box_points((0.0, 0.0, 0.1), (0.4, 0.4, 0.5), bottom=False)
    for step, pose in enumerate(
        [Pose(2.0, 0.2, math.pi), Pose(2.1, 0.2, math.pi), Pose(0.2, 2.0, -math.pi / 2)]
    ):
        store.add_points(pts, "box", 0.5, pose, step)
    vps = store[1].distinct_viewpoints(min_separation_m=0.5)
    assert vps.shape == (2, 3)
    assert vps[:, 0].tolist() == [2.0, 0.2]


def test_config_validation() -> None:
    with pytest.raises(ConfigError, match=r"^instances\.stride: must be >= 1"):
        InstanceConfig(stride=0)
    with pytest.raises(ConfigError, match=r"^instances\.similar_labels"):
        InstanceConfig(similar_labels={("sofa", "bed"): 1.5})
    cfg = InstanceConfig(similar_labels={("sofa", "bed"): 1.0})
    assert cfg.semantic("bed", "sofa") == 1.0
    assert cfg.required_overlap("bed", "sofa") == pytest.approx(0.3)
    assert cfg.required_overlap("bed", "toilet") == pytest.approx(0.75)


def test_dbscan_labels_match_scikit_learn() -> None:
    """The frame's denoising calls scikit-learn's steps directly; the labels are DBSCAN's."""
    from sklearn.cluster import DBSCAN

    from cognav.mapping.instances import _dbscan_labels

    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 600))
        x = np.concatenate(
            [rng.normal(size=(n, 3)) * rng.uniform(0.3, 4), rng.uniform(0, 20, (n // 2, 3))]
        )
        x[:, 0] += (np.arange(x.shape[0]) % 3) * 1e4
        want = DBSCAN(eps=1.0 + 1e-6, min_samples=3, algorithm="ball_tree").fit_predict(x)
        assert np.array_equal(_dbscan_labels(x, 1.0 + 1e-6, 3), want)


def test_dbscan_labels_match_scikit_learn_on_voxel_lattices() -> None:
    """Voxel centres in eps units (the denoiser's input: lattice points, sheared along a
    viewing ray, several detections shifted apart) give scikit-learn's labels, border points
    and noise included."""
    from sklearn.cluster import DBSCAN

    from cognav.mapping.instances import _dbscan_labels

    rng = np.random.default_rng(11)
    for _ in range(12):
        blocks = []
        for n in range(int(rng.integers(1, 5))):
            ijk = rng.integers(0, 25, size=(int(rng.integers(1, 700)), 3))
            rel = (np.unique(ijk, axis=0) + 0.5) * 0.05 - rng.uniform(-2, 2, 3)
            ray = rel.mean(axis=0)
            ray /= np.linalg.norm(ray)
            rel -= 0.7 * (rel @ ray)[:, None] * ray[None, :]
            rel -= rel.min(axis=0)
            rel /= rng.choice([0.05, 0.08, 0.1])
            rel[:, 0] += n * 1e4
            blocks.append(rel)
        x = np.concatenate(blocks)
        for min_samples in (1, 3, 8):
            want = DBSCAN(eps=1.0 + 1e-6, min_samples=min_samples, algorithm="ball_tree")
            assert np.array_equal(_dbscan_labels(x, 1.0 + 1e-6, min_samples), want.fit_predict(x))
    assert _dbscan_labels(np.zeros((0, 3)), 1.0, 3).shape == (0,)


def test_near_mask_matches_the_offset_scan() -> None:
    """The kernel's per-key search gives what scanning every neighbour offset with
    ``searchsorted`` gives, for several dilations and an empty target."""
    from cognav.mapping.instances import _contains, _near_mask, _offsets

    rng = np.random.default_rng(2)
    for _ in range(15):
        a = np.unique(pack_voxels(rng.integers(-6, 7, size=(int(rng.integers(1, 300)), 3))))
        b = np.unique(pack_voxels(rng.integers(-6, 7, size=(int(rng.integers(1, 300)), 3))))
        for dilation in (0, 1, 2):
            want = np.zeros(a.shape, dtype=bool)
            for d in _offsets(max(dilation, 0))[: 1 if dilation == 0 else None]:
                want |= _contains(b, a + d)
            assert np.array_equal(_near_mask(a, b, dilation), want)
        assert not _near_mask(a, np.zeros(0, np.int64), 1).any()


def test_union_keys_matches_union1d() -> None:
    """The merge of two sorted key sets is np.union1d's answer, as are the fallbacks for
    empty, unsorted or repeating inputs."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        a = rng.integers(-(2**40), 2**40, int(rng.integers(0, 60)))
        b = rng.integers(-(2**40), 2**40, int(rng.integers(0, 60)))
        if rng.random() < 0.5:
            b = np.concatenate([b, a[: int(rng.integers(0, len(a) + 1))]])
        if rng.random() < 0.7:
            a, b = np.unique(a), np.unique(b)
        elif rng.random() < 0.5:
            a, b = np.sort(a), np.sort(b)  # sorted with repeats
        got = union_keys(a.astype(np.int64), b.astype(np.int64))
        want = np.union1d(a, b)
        assert got.dtype == want.dtype
        assert np.array_equal(got, want)


def test_voxel_set_matches_unique_keys() -> None:
    """:func:`voxel_set` is ``unpack_voxels(voxel_keys(...))`` on random float32 and float64
    clouds (points on voxel faces, negatives, duplicates), and raises as it does."""
    rng = np.random.default_rng(9)
    for i in range(300):
        n = int(rng.integers(0, 400))
        pts = rng.uniform(-3.0, 3.0, (n, 3))
        if i % 3 == 0:
            pts = np.round(pts / VOXEL_SIZE) * VOXEL_SIZE  # on the faces
        if n and i % 4 == 0:
            pts = np.concatenate([pts, pts[: n // 2]])
        cloud = pts.astype(np.float32) if i % 2 else pts
        size = float(rng.choice([VOXEL_SIZE, 0.1, 0.037]))
        got = voxel_set(cloud, size)
        assert got.dtype == np.int64 and got.shape[1] == 3
        assert np.array_equal(got, unpack_voxels(voxel_keys(cloud, size)))
    for bad in (np.array([[np.nan, 0.0, 0.0]]), np.array([[1.0e6, 0.0, 0.0]])):
        with pytest.raises(ValueError):
            voxel_set(bad)
    with pytest.raises(ValueError):
        voxel_set(np.zeros((1, 3)), 0.0)


def test_merge_same_label_joins_ambiguous_parts_of_one_label_only() -> None:
    """Without a judge, two disjoint parts 0.15 m apart stay two instances; with
    ``merge_same_label`` the second joins the first when the labels are the same, and a
    part with another (agreeing) label, or one far away, stays apart. A judge's own answer
    still decides; only its "no opinion" falls back to the label rule."""
    pose = Pose(0.0, 0.0, 0.0)
    front = box_points((0.0, 0.0, 0.1), (0.05, 0.45, 0.9), bottom=False)
    back = box_points((0.2, 0.0, 0.1), (0.25, 0.45, 0.9), bottom=False)
    far = box_points((3.0, 0.0, 0.1), (3.45, 0.45, 0.9), bottom=False)
    on = InstanceConfig(merge_same_label=True, similar_labels={("chair", "sofa"): 0.5})
    store = InstanceStore(on)
    assert store.add_points(front, "chair", 0.9, pose, 0) == 1
    assert store.add_points(far, "chair", 0.9, pose, 1) == 2
    assert store.add_points(back, "chair", 0.9, pose, 2) == 1
    assert store.ids == [1, 2] and store[1].detection_count == 2
    other = InstanceStore(on)
    other.add_points(front, "chair", 0.9, pose, 0)
    assert other.add_points(back, "sofa", 0.9, pose, 1) == 2  # agreeing, not the same label
    judged = InstanceStore(on, judge=RecordingJudge(False))
    judged.add_points(front, "chair", 0.9, pose, 0)
    assert judged.add_points(back, "chair", 0.9, pose, 1) == 2  # the judge said no
    unsure = InstanceStore(on, judge=RecordingJudge(None))
    unsure.add_points(front, "chair", 0.9, pose, 0)
    assert unsure.add_points(back, "chair", 0.9, pose, 1) == 1


def test_merge_same_label_also_joins_grown_instances() -> None:
    """The periodic merge asks the same rule: two chair parts mapped apart (the flag off
    while they were added) are joined by ``merge_overlapping`` once it is on."""
    pose = Pose(0.0, 0.0, 0.0)
    front = box_points((0.0, 0.0, 0.1), (0.05, 0.45, 0.9), bottom=False)
    back = box_points((0.2, 0.0, 0.1), (0.25, 0.45, 0.9), bottom=False)
    store = InstanceStore(InstanceConfig(merge_every=0))
    store.add_points(front, "chair", 0.9, pose, 0)
    store.add_points(back, "chair", 0.9, pose, 1)
    assert store.merge_overlapping() == []
    store.config = InstanceConfig(merge_every=0, merge_same_label=True)
    assert store.merge_overlapping() == [(1, 2)]
    assert store.ids == [1]
