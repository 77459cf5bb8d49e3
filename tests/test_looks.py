"""Looks at mapped instances (:mod:`cognav.mapping.visibility`) and the refutation they gate
(``policy.refute_looks``): a candidate is refuted for good only after frames of its
verification in which it was in view."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import T_CHAIR as CHAIR
from conftest import T_FAR as FAR
from conftest import T_NEAR as NEAR
from conftest import box_points
from test_cognitive_map import SCRIPT, run_script
from test_policy import World, policy

from cognav.core.types import Camera, Detection, Pose
from cognav.mapping import CognitiveMap, CognitiveMapConfig
from cognav.mapping.instances import InstanceConfig, InstanceStore, Look
from cognav.mapping.scene_graph import SceneGraph
from cognav.mapping.visibility import LOOK_MIN_PX, detection_scores_on, visible_area
from cognav.reasoning.prompts import PromptBuilder, PromptOptions, StaticMapView

CAM = Camera(width=160, height=120)
#: The agent at the origin looking along +x, the camera level.
ORIGIN = Pose(0.0, 0.0, 0.0)
#: A 0.4 m wide, 0.4 m high patch of voxel centres facing the camera 2 m ahead, at camera
#: height (0.88 m), every 5 cm.
PATCH = np.array(
    [(2.0, y, z) for y in np.arange(-0.2, 0.2, 0.05) for z in np.arange(0.68, 1.08, 0.05)]
)


def depth_at(metres: float) -> np.ndarray:
    return np.full((CAM.height, CAM.width), metres, dtype=np.float32)


# ------------------------------------------------------------------------- visible area


def test_a_patch_in_plain_view_covers_its_projected_area() -> None:
    area, rows, cols = visible_area(PATCH, 0.05, depth_at(2.0), CAM, ORIGIN, 0.0)
    expected = (CAM.fx * 0.4 / 2.0) ** 2  # a 0.4 m square 2 m away
    assert area == pytest.approx(expected, rel=0.05)
    assert len(rows) == len(PATCH) == len(cols)
    assert abs(float(np.mean(cols)) - CAM.cx) < 3  # straight ahead


def test_a_nearer_surface_hides_the_patch_and_a_farther_reading_does_not() -> None:
    """A wall 1 m ahead hides it; a reading at 3 m means the ray went through the place
    where the patch is mapped: it was in view (and is not there)."""
    assert visible_area(PATCH, 0.05, depth_at(1.0), CAM, ORIGIN, 0.0)[0] == 0.0
    assert visible_area(PATCH, 0.05, depth_at(3.0), CAM, ORIGIN, 0.0)[0] > 0.0
    # within the tolerance (depth noise) it still counts
    assert visible_area(PATCH, 0.05, depth_at(1.9), CAM, ORIGIN, 0.0)[0] > 0.0


def test_no_reading_out_of_frame_behind_and_out_of_range_are_not_seen() -> None:
    assert visible_area(PATCH, 0.05, depth_at(0.0), CAM, ORIGIN, 0.0)[0] == 0.0
    away = Pose(0.0, 0.0, math.pi / 2)  # looking along +y: the patch is off to the right
    assert visible_area(PATCH, 0.05, depth_at(2.0), CAM, away, 0.0)[0] == 0.0
    behind = Pose(4.0, 0.0, 0.0)
    assert visible_area(PATCH, 0.05, depth_at(2.0), CAM, behind, 0.0)[0] == 0.0
    far = PATCH + np.array([6.0, 0.0, 0.0])  # 8 m: beyond the camera's 5 m
    assert visible_area(far, 0.05, depth_at(8.0), CAM, ORIGIN, 0.0)[0] == 0.0
    # a low patch below a level camera's view comes into it when the camera looks down
    low = PATCH - np.array([1.2, 0.0, 0.8])  # 0.8 m ahead, near the floor
    assert visible_area(low, 0.05, depth_at(0.9), CAM, ORIGIN, 0.0)[0] == 0.0
    assert visible_area(low, 0.05, depth_at(0.9), CAM, ORIGIN, -math.radians(60))[0] > 0.0


def test_a_wrong_sized_depth_image_is_refused() -> None:
    with pytest.raises(ValueError, match="does not match the camera"):
        visible_area(PATCH, 0.05, np.zeros((10, 10), np.float32), CAM, ORIGIN, 0.0)


def test_detection_scores_on_keep_each_labels_best_touching_mask() -> None:
    _, rows, cols = visible_area(PATCH, 0.05, depth_at(2.0), CAM, ORIGIN, 0.0)
    on = np.zeros((CAM.height, CAM.width), bool)
    on[int(rows.min()) : int(rows.max()) + 1, int(cols.min()) : int(cols.min()) + 2] = True
    off = np.zeros_like(on)
    off[:5, :5] = True
    dets = [
        Detection(on, "chair", 0.6),
        Detection(on, "chair", 0.7),
        Detection(on, "sofa", 0.3),
        Detection(off, "toilet", 0.95),
    ]
    assert detection_scores_on(dets, rows, cols) == {"chair": 0.7, "sofa": 0.3}
    assert detection_scores_on(dets, rows[:0], cols[:0]) == {}


# ----------------------------------------------------------------------- instance looks


def test_blank_looks_count_frames_without_a_strong_enough_detection() -> None:
    store = InstanceStore(InstanceConfig(merge_every=0))
    iid = store.add_points(CHAIR, "chair", 0.9, FAR, 0)
    inst = store[iid]
    inst.looks += [
        Look(0, 3000.0, {"chair": 0.9}),
        Look(1, 3000.0, {}),
        Look(2, 3000.0, {"chair": 0.3, "sofa": 0.8}),
        Look(3, 3000.0, {"chair": 0.55}),
    ]
    assert inst.blank_looks("chair", 0.5) == 2  # steps 1 and 2
    assert inst.blank_looks("chair", 0.6) == 3
    assert inst.blank_looks("sofa", 0.5) == 3


def test_merged_instances_keep_one_look_per_step() -> None:
    store = InstanceStore(InstanceConfig(merge_every=0))
    a = store[store.add_points(CHAIR, "chair", 0.9, FAR, 0)]
    other = box_points((1.0, 1.0, 0.0), (1.3, 1.3, 0.5))
    b = store[store.add_points(other, "chair", 0.9, FAR, 1)]
    a.looks += [Look(3, 2000.0, {}), Look(7, 2000.0, {"chair": 0.4})]
    b.looks += [Look(5, 1500.0, {}), Look(7, 2500.0, {"chair": 0.9, "sofa": 0.2})]
    a.absorb(b, max_voxels=100_000)
    assert [lk.step for lk in a.looks] == [3, 5, 7]
    assert a.looks[2].area_px == 2500.0
    assert dict(a.looks[2].scores) == {"chair": 0.9, "sofa": 0.2}


def test_the_map_records_looks_only_at_watched_labels() -> None:
    """On a scripted run in a generated house: with a label watched, its instances get one
    look per step at most, in step order, each at least ``look_min_px``; every frame that
    fused a detection of the label into an instance is a look at it; other labels get
    none, and a map asked to watch nothing records none."""
    plain = run_script(CognitiveMap(CognitiveMapConfig()), SCRIPT)
    assert all(not i.looks for i in plain.cmap.instances())
    labels = sorted({i.label for i in plain.cmap.instances()})
    watched = labels[0]

    class Watching(CognitiveMap):
        def update(self, observation, detections, watch=()):  # type: ignore[no-untyped-def]
            super().update(observation, detections, (watched,))

    run = run_script(Watching(CognitiveMapConfig()), SCRIPT)
    insts = run.cmap.instances()
    mine = {i.id for i in insts if i.label_counts.get(watched, 0)}
    assert mine and any(i.looks for i in insts if i.id in mine)
    for inst in insts:
        if inst.id not in mine:
            assert not inst.looks
            continue
        steps = [lk.step for lk in inst.looks]
        assert steps == sorted(set(steps))
        assert all(lk.area_px >= LOOK_MIN_PX for lk in inst.looks)
        seen = {s.step for s in inst.sightings if s.label == watched}
        looked = {lk.step for lk in inst.looks if lk.scores.get(watched, 0.0) > 0.0}
        # a fused detection covers the voxels it made: nearly always a look with its score
        assert len(seen & looked) >= 0.5 * len(seen)


# ------------------------------------------------------------------------ the policy


def _verified_chair(looks: int, first_step: int = 10) -> tuple[World, int]:
    """The T map's chair seen twice from FAR, with ``looks`` looks at it from
    ``first_step`` on (the first with a detection, the rest without); every view of it
    explored."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    inst = w.store[chair]
    inst.looks += [
        Look(first_step + k, 5000.0, {"chair": 0.9} if k == 0 else {"chair": 0.2})
        for k in range(looks)
    ]
    return w, chair


VISITED = [(4.3, 3.5), (5.0, 3.5)]
NO_LOOKS = {"close_look": False, "side_views": 0}


@pytest.mark.parametrize("looks", [0, 2, 3])
def test_a_refutation_with_too_few_looks_is_for_now(looks: int) -> None:
    """No view left and no close look or side view: the chair is refuted. With fewer than
    ``refute_looks`` (3) looks only for now: two more detections from NEAR make it a
    candidate again (confirmed: Target Confirmation). With three it stays refuted."""
    w, chair = _verified_chair(looks)
    p = policy(refute_looks=3, search=NO_LOOKS)
    d = p.decide(w.view(NEAR, visited=VISITED), "chair", 20)
    assert d.state in ("BS", "CS") and chair in p.memory.refuted, d.reason
    assert (chair in p.memory.deferred) == (looks < 3)
    assert ("refuted for now" in d.reason) == (looks < 3)
    w.see(CHAIR, "chair", NEAR, n=2)
    d2 = p.decide(w.view(NEAR, visited=VISITED), "chair", 30)
    if looks < 3:
        assert d2.state == "TC" and d2.instance == chair, d2.reason
        assert chair in p.memory.undeferred and chair not in p.memory.refuted
    else:
        assert d2.state in ("BS", "CS") and chair in p.memory.refuted


def test_only_looks_since_the_verification_began_count() -> None:
    """Five looks at steps 10-14, the verification begun at step 15: none of them counts,
    and the refutation is for now; begun at step 10, all count and it is final."""
    for began, deferred in ((15, True), (10, False)):
        w, chair = _verified_chair(5, first_step=10)
        p = policy(refute_looks=3, search=NO_LOOKS)
        p.memory.cv_since[chair] = began
        p.memory.state = "CV"
        d = p.decide(w.view(NEAR, visited=VISITED), "chair", 20)
        assert chair in p.memory.refuted, d.reason
        assert (chair in p.memory.deferred) == deferred, d.reason


def test_the_step_a_verification_begins_is_remembered() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)  # unexplored views left: verify from one
    p = policy(refute_looks=3)
    d = p.decide(w.view(NEAR), "chair", 7)
    assert d.state == "CV" and p.memory.cv_since == {chair: 7}, d.reason
    p.decide(w.view(NEAR), "chair", 17)
    assert p.memory.cv_since == {chair: 7}  # the same verification goes on


def test_refute_looks_off_refutes_for_good_and_a_second_refutation_is_final() -> None:
    w, chair = _verified_chair(0)
    off = policy(search=NO_LOOKS)
    off.decide(w.view(NEAR, visited=VISITED), "chair", 0)
    assert chair in off.memory.refuted and not off.memory.deferred
    # on: refuted for now, detected once more (not enough to confirm), refuted again: final
    p = policy(refute_looks=3, search=NO_LOOKS)
    p.decide(w.view(NEAR, visited=VISITED), "chair", 0)
    assert chair in p.memory.deferred
    w.see(CHAIR, "chair", FAR, n=1)
    d = p.decide(w.view(NEAR, visited=VISITED), "chair", 10)
    assert chair in p.memory.undeferred and chair in p.memory.refuted, d.reason
    assert chair not in p.memory.deferred and "refuted for now" not in d.reason


def test_a_candidate_again_gets_a_fresh_close_look() -> None:
    w, chair = _verified_chair(0)
    p = policy(refute_looks=3, search={"side_views": 0})
    p.memory.close_done.add(chair)  # its close look is over: the decision refutes it
    d = p.decide(w.view(NEAR, visited=VISITED), "chair", 0)
    assert chair in p.memory.deferred, d.reason
    w.see(CHAIR, "chair", FAR, n=1)
    d2 = p.decide(w.view(NEAR, visited=VISITED), "chair", 10)
    assert d2.state == "CV" and d2.instance == chair and "up close" in d2.reason, d2.reason


def test_the_prompt_shows_the_looks_the_policy_counts() -> None:
    w, chair = _verified_chair(3)
    view = StaticMapView(None, SceneGraph(w.store), NEAR, step=20)

    def evidence(options: PromptOptions) -> str:
        msgs = PromptBuilder(options).state_prompt(view, "chair", "CV", [], {"CV": []})
        return msgs[1]["content"]

    assert "in view 3 times, 2 without a detection" in evidence(PromptOptions())
    assert "in view 3 times, 3 without a detection" in evidence(PromptOptions(blank_score=0.95))
    w2 = World()
    w2.see(CHAIR, "chair", FAR, n=2)  # no looks recorded: nothing said about them
    plain = StaticMapView(None, SceneGraph(w2.store), NEAR, step=20)
    msgs = PromptBuilder().state_prompt(plain, "chair", "CV", [], {"CV": []})
    assert "in view" not in msgs[1]["content"]


# ------------------------------------------------------------------------- the agent


def test_the_agent_asks_the_map_for_looks_at_its_target_only_when_refute_looks_is_on() -> None:
    """On a generated house with perfect labels: with ``refute_looks`` the target's mapped
    instances carry looks and others none; without it no instance does."""
    from test_cognav_agent import CAMERA, _run

    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.scenes.procedural import generate_house
    from cognav.sim.env import SimConfig, Simulator
    from cognav.sim.episodes import sample_episodes

    scene = generate_house(2)
    sim = Simulator(scene, SimConfig(camera=CAMERA, max_steps=120))
    ep = sample_episodes(scene, 1, seed=2)[0]
    for on in (False, True):
        options = {"detector": {"kind": "gt"}, "policy": {"refute_looks": 3 if on else 0}}
        agent = _run(sim, "cognav", ep, options).agent
        assert isinstance(agent, CogNavAgent)
        insts = agent.map.instances()
        target = [i for i in insts if i.label_counts.get(ep.object_category, 0)]
        assert target, "the target was mapped"
        assert any(i.looks for i in target) == on
        ids = {i.id for i in target}
        assert not any(i.looks for i in insts if i.id not in ids)
