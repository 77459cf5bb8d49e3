"""Tests of the Detector protocol, the simulated detector's noise model and the evaluator."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.errors import CognavError
from cognav.core.geometry import backproject
from cognav.core.types import Camera, Detection, Observation, Pose
from cognav.perception import (
    DetectionEvaluator,
    Detector,
    GTDetector,
    GTDetectorConfig,
    SimDetector,
    SimDetectorConfig,
)
from cognav.scenes.categories import ALL_CATEGORIES, GOAL_CATEGORIES

W, H = 160, 120
CAM = Camera(width=W, height=H)
NO_FP = SimDetectorConfig(false_positive_rate=0.0)


def make_obs(
    ids: np.ndarray | None,
    depth: np.ndarray,
    step: int = 0,
    camera: Camera = CAM,
    pose: Pose | None = None,
) -> Observation:
    h, w = depth.shape
    return Observation(
        rgb=np.zeros((h, w, 3), dtype=np.uint8),
        depth=depth.astype(np.float32),
        pose=pose or Pose(0.0, 0.0, 0.4),
        tilt=0.0,
        collided=False,
        step=step,
        camera=camera,
        instance_ids=None if ids is None else ids.astype(np.int32),
    )


def block_scene(
    size: int, distance: float, inst: int = 1, background_depth: float = 3.0
) -> tuple[np.ndarray, np.ndarray]:
    """A ``size`` x ``size`` block of instance ``inst`` at ``distance`` m in the image centre,
    in front of structure at ``background_depth``."""
    ids = np.zeros((H, W), dtype=np.int32)
    depth = np.full((H, W), background_depth, dtype=np.float32)
    r0, c0 = H // 2 - size // 2, W // 2 - size // 2
    ids[r0 : r0 + size, c0 : c0 + size] = inst
    depth[r0 : r0 + size, c0 : c0 + size] = distance
    return ids, depth


def detections_on(dets: list[Detection], ids: np.ndarray, inst: int) -> list[Detection]:
    return [d for d in dets if d.mask.any() and bool((ids[d.mask] == inst).all())]


def test_protocol_and_categories() -> None:
    det = SimDetector({1: "couch", 2: "tv"})
    assert isinstance(det, Detector)
    assert det.categories == {1: "sofa", 2: "tv_monitor"}
    with pytest.raises(CognavError, match="categories"):
        SimDetector({1: "spaceship"})
    with pytest.raises(CognavError, match="instance id"):
        SimDetector({0: "chair"})


def test_missing_or_bad_instance_buffer() -> None:
    det = SimDetector({1: "chair"})
    depth = np.full((H, W), 2.0, dtype=np.float32)
    with pytest.raises(CognavError, match="no instance buffer"):
        det.detect(make_obs(None, depth))
    with pytest.raises(CognavError, match="differ in shape"):
        det.detect(make_obs(np.zeros((H, W + 1), dtype=np.int32), depth))


def test_config_validation() -> None:
    with pytest.raises(CognavError, match="p_max"):
        SimDetectorConfig(p_max=1.5)
    with pytest.raises(CognavError, match="canonical"):
        SimDetectorConfig(confusions={"couch": {"bed": 0.1}})
    with pytest.raises(CognavError, match="sum"):
        SimDetectorConfig(confusions={"sofa": {"bed": 0.7, "chair": 0.6}})
    with pytest.raises(CognavError, match="itself"):
        SimDetectorConfig(confusions={"sofa": {"sofa": 0.1}})
    with pytest.raises(CognavError, match="false_positive_rate"):
        SimDetectorConfig(false_positive_rate=-0.1)


def test_detection_probability_shape() -> None:
    cfg = SimDetectorConfig()
    assert cfg.detection_probability(50000, 1.0) > 0.95
    assert cfg.detection_probability(500, 4.8) < 0.2
    areas = [100, 1000, 5000, 50000]
    assert np.all(np.diff([cfg.detection_probability(a, 3.0) for a in areas]) > 0)
    dists = [1.0, 3.0, 4.0, 5.0]
    assert np.all(np.diff([cfg.detection_probability(4000, d) for d in dists]) < 0)


def test_deterministic_per_seed_and_step() -> None:
    ids, depth = block_scene(20, 3.5)
    det = SimDetector({1: "chair"}, seed=7)

    def run(d: SimDetector) -> list[tuple[str, float, bytes]]:
        out = []
        for step in range(40):
            for x in d.detect(make_obs(ids, depth, step)):
                out.append((x.label, x.score, np.packbits(x.mask).tobytes()))
        return out

    first = run(det)
    det.reset(7)
    assert run(det) == first
    assert run(SimDetector({1: "chair"}, seed=7)) == first
    det.reset(8)
    assert run(det) != first
    # A step's detections do not depend on which steps came before.
    fresh = SimDetector({1: "chair"}, seed=7)
    a = fresh.detect(make_obs(ids, depth, 13))
    b = SimDetector({1: "chair"}, seed=7).detect(make_obs(ids, depth, 13))
    assert [(x.label, x.score) for x in a] == [(x.label, x.score) for x in b]


def test_big_close_object_nearly_always_detected() -> None:
    ids, depth = block_scene(70, 1.5)
    hits = 0
    for seed in range(200):
        dets = SimDetector({1: "chair"}, NO_FP, seed=seed).detect(make_obs(ids, depth))
        hits += len(detections_on(dets, ids, 1)) == 1
    assert hits >= 180


def test_tiny_far_object_mostly_missed() -> None:
    ids, depth = block_scene(6, 4.8)
    hits = 0
    for seed in range(300):
        dets = SimDetector({1: "plant"}, NO_FP, seed=seed).detect(make_obs(ids, depth))
        hits += len(dets)
    assert hits < 0.3 * 300


def test_full_confusion_relabels_every_detection() -> None:
    cfg = SimDetectorConfig(false_positive_rate=0.0, confusions={"sofa": {"bed": 1.0}})
    ids, depth = block_scene(60, 1.5)
    labels = []
    for seed in range(100):
        labels += [
            d.label for d in SimDetector({1: "sofa"}, cfg, seed=seed).detect(make_obs(ids, depth))
        ]
    assert len(labels) > 80
    assert set(labels) == {"bed"}


def test_confusion_rate_matches_config() -> None:
    """The confusion probability is per instance and view: over episodes (seeds) the share
    of misread instances matches the config."""
    cfg = SimDetectorConfig(
        false_positive_rate=0.0, confusions={"sofa": {"bed": 0.3}}, confusion_hardness_gain=0.0
    )
    ids, depth = block_scene(60, 2.2)
    labels = [
        d.label
        for seed in range(600)
        for d in SimDetector({1: "sofa"}, cfg, seed=seed).detect(make_obs(ids, depth))
    ]
    assert len(labels) > 500
    frac = labels.count("bed") / len(labels)
    assert 0.24 < frac < 0.36
    assert set(labels) == {"sofa", "bed"}


def test_confusions_grow_with_difficulty() -> None:
    cfg = SimDetectorConfig(false_positive_rate=0.0, confusions={"sofa": {"bed": 0.1}})

    def bed_fraction(size: int, dist: float) -> float:
        ids, depth = block_scene(size, dist)
        labels = [
            d.label
            for seed in range(1500)
            for d in SimDetector({1: "sofa"}, cfg, seed=seed).detect(make_obs(ids, depth))
        ]
        return labels.count("bed") / max(1, len(labels))

    assert bed_fraction(12, 4.0) > bed_fraction(70, 1.0) + 0.05


def nearby_views(n: int, yaw: float = 0.4) -> list[Pose]:
    """``n`` poses a few centimetres and degrees apart (one walk past the object)."""
    return [Pose(0.03 * k, 0.01 * k, yaw + np.radians(1.5) * k) for k in range(n)]


def test_confused_instance_stays_confused_over_nearby_views() -> None:
    cfg = SimDetectorConfig(
        false_positive_rate=0.0, confusions={"sofa": {"bed": 0.4}}, confusion_hardness_gain=0.0
    )
    ids, depth = block_scene(60, 2.2)
    per_episode: list[str] = []
    for seed in range(120):
        det = SimDetector({1: "sofa"}, cfg, seed=seed)
        labels = {
            d.label
            for step, pose in enumerate(nearby_views(10))
            for d in det.detect(make_obs(ids, depth, step, pose=pose))
        }
        # Within one episode the instance keeps one label over the nearby views ...
        assert len(labels) == 1, (seed, labels)
        per_episode.append(labels.pop())
    # ... and the draw is made again in every episode: both outcomes occur.
    assert 0.25 < per_episode.count("bed") / len(per_episode) < 0.55
    # Same episode seed again: the same mistakes.
    again = SimDetector({1: "sofa"}, cfg, seed=3)
    assert {d.label for d in again.detect(make_obs(ids, depth, 99))} == {per_episode[3]}


def test_confusions_are_correlated_across_views_of_an_instance() -> None:
    """A different view (the other side of the object) is a new, correlated draw: an
    instance misread from one side is misread from the other more often than at random."""
    cfg = SimDetectorConfig(
        false_positive_rate=0.0, confusions={"sofa": {"bed": 0.3}}, confusion_hardness_gain=0.0
    )
    ids, depth = block_scene(60, 2.2)
    both = front_only = back = 0
    n = 600
    for seed in range(n):
        det = SimDetector({1: "sofa"}, cfg, seed=seed)
        a = {d.label for d in det.detect(make_obs(ids, depth, 0, pose=Pose(0, 0, 0.4)))}
        b = {d.label for d in det.detect(make_obs(ids, depth, 1, pose=Pose(5, 0, 0.4 + np.pi)))}
        back += "bed" in b
        if "bed" in a:
            front_only += 1
            both += "bed" in b
    assert front_only > 100
    assert both / front_only > back / n + 0.15
    assert both < front_only  # not identical: a new view can fix the mistake


def test_true_and_wrong_scores_overlap() -> None:
    cfg = SimDetectorConfig(false_positive_rate=0.0, confusions={"sofa": {"bed": 0.5}})
    true_scores: list[float] = []
    wrong_scores: list[float] = []
    for seed in range(400):
        size, dist = (60, 1.2) if seed % 2 else (25, 3.2)
        ids, depth = block_scene(size, dist)
        for d in SimDetector({1: "sofa"}, cfg, seed=seed).detect(make_obs(ids, depth)):
            (true_scores if d.label == "sofa" else wrong_scores).append(d.score)
    assert len(true_scores) > 100 and len(wrong_scores) > 100
    median_true = float(np.median(true_scores))
    above = np.mean(np.asarray(wrong_scores) >= median_true)
    assert above > 0.25  # many wrong labels score above half of the right ones
    # No threshold separates them: the best one still gets more than 20 % wrong.
    scores = np.asarray(true_scores + wrong_scores)
    right = np.asarray([True] * len(true_scores) + [False] * len(wrong_scores))
    best = max(float(np.mean((scores >= t) == right)) for t in np.linspace(0, 1, 101))
    assert best < 0.8


def test_surface_false_positive_is_anchored() -> None:
    """A hallucination on a wall patch comes back at the same place with the same label in
    every frame, and after a small move; other seeds, other anchors and labels."""
    cfg = SimDetectorConfig(false_positive_rate=1.0, false_positive_surface_factor=0.05)
    ids = np.zeros((H, W), dtype=np.int32)
    depth = np.full((H, W), 2.0, dtype=np.float32)  # a wall 2 m ahead, at world x = 2
    here, moved = Pose(0.0, 0.0, 0.0), Pose(0.0, 0.02, 0.0)
    anchored_seeds = 0
    labels_seen: set[str] = set()
    for seed in range(40):
        det = SimDetector({}, cfg, seed=seed)
        frames = [det.detect(make_obs(ids, depth, step, pose=here)) for step in range(10)]
        if not frames[0]:
            assert not any(frames)
            continue
        anchored_seeds += 1
        first = frames[0][0]
        labels_seen.add(first.label)
        for dets in frames:  # persistent while in view: same labels, same pixels
            # (in any order: the frame noise can swap two hallucinations' scores)
            assert sorted(d.label for d in dets) == sorted(d.label for d in frames[0])
            same = [d for d in dets if d.label == first.label]
            assert same and np.array_equal(same[0].mask, first.mask)
            assert not (ids[same[0].mask] > 0).any()
        after = [
            d for d in det.detect(make_obs(ids, depth, 10, pose=moved)) if d.label == first.label
        ]
        assert after, "a 2 cm move keeps the anchor in view"
        a = backproject(depth, CAM, here, 0.0, mask=first.mask).mean(axis=0)
        b = backproject(depth, CAM, moved, 0.0, mask=after[0].mask).mean(axis=0)
        assert np.linalg.norm(a - b) < 0.3  # the same place in the world
    assert 5 <= anchored_seeds <= 38
    assert len(labels_seen) > 3


def test_object_false_positive_is_anchored_with_any_label() -> None:
    cfg = SimDetectorConfig(
        false_positive_rate=1.0, false_positive_surface_factor=0.0, confusions={}
    )
    ids, depth = block_scene(60, 2.2)
    labels: list[str] = []
    for seed in range(80):
        det = SimDetector({1: "chair"}, cfg, seed=seed)
        wrong = {
            d.label
            for step, pose in enumerate(nearby_views(8))
            for d in det.detect(make_obs(ids, depth, step, pose=pose))
            if d.label != "chair"
        }
        assert len(wrong) <= 1  # one hallucinated label per instance and episode
        labels.extend(wrong)
    assert len(labels) > 70  # every view bin is an anchor here; misses are rare up close
    assert "chair" not in labels
    # Over every detector class, not only the goal categories.
    assert len(set(labels) - set(GOAL_CATEGORIES)) > 10


def test_false_positive_labels_follow_the_config() -> None:
    cfg = SimDetectorConfig(
        false_positive_rate=1.0,
        false_positive_surface_factor=0.2,
        false_positive_categories=("chair", "bed"),
        confusions={},
    )
    ids, depth = block_scene(60, 2.0)
    for seed in range(30):
        det = SimDetector({1: "chair"}, cfg, seed=seed)
        for step in range(5):
            for d in det.detect(make_obs(ids, depth, step)):
                on_object = bool((ids[d.mask] == 1).all())
                if on_object and d.label != "chair":
                    assert d.label == "bed"
                if not on_object:
                    assert d.label in ("chair", "bed")


def test_empty_buffer_without_false_positives_gives_nothing() -> None:
    det = SimDetector({1: "chair"}, NO_FP)
    ids = np.zeros((H, W), dtype=np.int32)
    depth = np.full((H, W), 2.0, dtype=np.float32)
    assert all(det.detect(make_obs(ids, depth, s)) == [] for s in range(50))


def test_no_false_positive_without_depth() -> None:
    det = SimDetector({}, SimDetectorConfig(false_positive_rate=1.0))
    ids = np.zeros((H, W), dtype=np.int32)
    depth = np.zeros((H, W), dtype=np.float32)
    assert det.detect(make_obs(ids, depth)) == []


def test_masks_are_eroded_subsets_of_the_instance() -> None:
    ids, depth = block_scene(70, 1.5)
    ids[10:30, 10:40] = 2
    depth[10:30, 10:40] = 1.8
    det = SimDetector({1: "bed", 2: "chair"}, NO_FP)
    seen = 0
    for step in range(30):
        for d in det.detect(make_obs(ids, depth, step)):
            owner = int(np.bincount(ids[d.mask]).argmax())
            assert owner in (1, 2)
            true = ids == owner
            assert not (d.mask & ~true).any()
            assert 0 < d.mask.sum() < true.sum()
            seen += 1
    assert seen > 40


def test_tiny_instances_are_dropped() -> None:
    ids, depth = block_scene(2, 1.0)
    det = SimDetector({1: "chair"}, NO_FP)
    assert all(det.detect(make_obs(ids, depth, s)) == [] for s in range(30))


def test_unknown_ids_are_ignored() -> None:
    ids, depth = block_scene(70, 1.5, inst=9)
    det = SimDetector({1: "chair"}, NO_FP)
    assert all(det.detect(make_obs(ids, depth, s)) == [] for s in range(20))


def test_large_ids_and_full_resolution() -> None:
    cam = Camera()
    ids = np.zeros((cam.height, cam.width), dtype=np.int32)
    depth = np.full((cam.height, cam.width), 2.0, dtype=np.float32)
    ids[100:300, 100:300] = 1_000_000
    depth[100:300, 100:300] = 1.2
    det = SimDetector({1_000_000: "toilet"}, NO_FP)
    dets = [d for s in range(20) for d in det.detect(make_obs(ids, depth, s, cam))]
    assert len(dets) >= 16
    for d in dets:
        assert d.mask.shape == (cam.height, cam.width)
        # radius-3 erosion of a 200 x 200 block leaves 194 x 194
        assert d.mask.sum() == 194 * 194


def test_evaluator_counts() -> None:
    ids, depth = block_scene(40, 2.0)
    ids[5:25, 5:25] = 2
    cats = {1: "chair", 2: "picture"}
    ev = DetectionEvaluator(cats, min_visible_px=100)
    obs = make_obs(ids, depth)
    ev.add(
        obs,
        [
            Detection(ids == 1, "chair", 0.9),
            Detection(ids == 2, "tv_monitor", 0.6),
            Detection(np.pad(np.ones((5, 5), bool), ((100, 15), (150, 5))), "bed", 0.4),
        ],
    )
    assert ev.frames == 1
    assert ev.counts["chair"].precision == 1.0 and ev.counts["chair"].recall == 1.0
    assert ev.counts["picture"].visible == 1 and ev.counts["picture"].recall == 0.0
    assert ev.counts["tv_monitor"].confused == 1 and ev.counts["tv_monitor"].precision == 0.0
    assert ev.counts["bed"].hallucinated == 1
    assert ev.counts["bed"].frames_wrong == 1
    goal = ev.total(GOAL_CATEGORIES)
    assert goal.detections == 3 and goal.correct == 1
    assert goal.precision_at(0.5) == 0.5
    assert "goal (all 6)" in ev.format_table(["chair", "picture"])
    other = DetectionEvaluator(cats)
    other.add(obs, [])
    ev.merge(other)
    assert ev.frames == 2 and ev.counts["chair"].visible == 2


def test_evaluator_measures_recall_falling_with_distance() -> None:
    det = SimDetector({1: "chair"}, NO_FP)
    ev = DetectionEvaluator({1: "chair"}, min_visible_px=0)
    for step in range(300):
        dist = 0.8 + 4.0 * (step % 5) / 4.0  # 0.8 .. 4.8 m
        size = int(round(40 / dist))
        ids, depth = block_scene(size, dist)
        obs = make_obs(ids, depth, step)
        ev.add(obs, det.detect(obs))
    rec = ev.counts["chair"].recall_by_range()
    assert rec[0] > 0.8
    assert rec[4] < rec[0] - 0.3


@st.composite
def synthetic_frame(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int, int]:
    h, w = 48, 64
    ids = np.zeros((h, w), dtype=np.int32)
    depth = np.full((h, w), draw(st.floats(0.0, 6.0)), dtype=np.float32)
    for _ in range(draw(st.integers(0, 5))):
        r0 = draw(st.integers(0, h - 1))
        c0 = draw(st.integers(0, w - 1))
        r1 = draw(st.integers(r0 + 1, h))
        c1 = draw(st.integers(c0 + 1, w))
        ids[r0:r1, c0:c1] = draw(st.integers(1, 6))
        depth[r0:r1, c0:c1] = draw(st.sampled_from([0.0, 0.7, 2.0, 4.5]))
    return ids, depth, draw(st.integers(-(2**40), 2**40)), draw(st.integers(0, 500))


@settings(max_examples=60, deadline=None)
@given(synthetic_frame())
def test_detections_are_well_formed(frame: tuple[np.ndarray, np.ndarray, int, int]) -> None:
    ids, depth, seed, step = frame
    cats = {1: "chair", 2: "sofa", 3: "bed", 4: "picture", 5: "sink", 6: "vase"}
    cfg = SimDetectorConfig(false_positive_rate=0.5, min_area_px=20.0)
    det = SimDetector(cats, cfg, seed=seed)
    cam = dataclasses.replace(CAM, width=64, height=48)
    dets = det.detect(make_obs(ids, depth, step, cam))
    scores = [d.score for d in dets]
    assert scores == sorted(scores, reverse=True)
    not_single_instance = 0
    for d in dets:
        assert d.mask.dtype == np.bool_ and d.mask.shape == ids.shape
        assert d.mask.any()
        assert d.label in ALL_CATEGORIES
        assert 0.0 <= d.score <= 1.0
        owners = np.unique(ids[d.mask])
        if len(owners) != 1:
            not_single_instance += 1
    # Detections on more than one instance do not exist; off-instance ones lie only on
    # structure pixels (the surface hallucinations).
    assert not_single_instance == 0
    again = SimDetector(cats, cfg, seed=seed).detect(make_obs(ids, depth, step, cam))
    assert [(d.label, d.score) for d in again] == [(d.label, d.score) for d in dets]


def test_gt_detector_never_mislabels() -> None:
    cats = {1: "sofa", 2: "picture", 3: "chair"}
    ids, depth = block_scene(60, 2.0)
    ids[5:25, 5:30] = 2
    ids[100:101, 5:7] = 3  # tiny: under min_area_px, like the noisy detector's rule
    det = GTDetector(cats)
    assert isinstance(det, Detector)
    for step, pose in enumerate(nearby_views(20)):
        det.reset(step)
        dets = det.detect(make_obs(ids, depth, step, pose=pose))
        assert [d.label for d in dets] == ["sofa", "picture"]
        for d in dets:
            inst = next(k for k, c in cats.items() if c == d.label)
            assert np.array_equal(d.mask, ids == inst)
            assert d.score == 1.0
    # Its minimum size is a setting, and it needs the instance buffer too.
    assert (
        len(GTDetector(cats, GTDetectorConfig(min_area_px=1.0)).detect(make_obs(ids, depth))) == 3
    )
    with pytest.raises(CognavError, match="no instance buffer"):
        det.detect(make_obs(None, depth))


def test_gt_detector_from_truth_reads_the_world_buffer() -> None:
    ids, depth = block_scene(40, 1.5)

    class Truth:
        def instance_categories(self) -> dict[int, str]:
            return {1: "bed"}

        def instance_ids(self) -> np.ndarray:
            return ids

    det = GTDetector.from_truth(Truth())
    dets = det.detect(make_obs(None, depth))
    assert [d.label for d in dets] == ["bed"]
    noisy = SimDetector.from_truth(Truth(), NO_FP, seed=1)
    assert all(d.label in ALL_CATEGORIES for d in noisy.detect(make_obs(None, depth)))
