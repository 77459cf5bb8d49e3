"""The cognitive policy's evidence engine and candidate sets (:mod:`cognav.reasoning.policy`)
on hand-made map views.

The map is a T of 1 m corridors: the bar along x over [0.5, 5.5] at y in [3, 4], the stem
along y over [0.5, 4] at x in [2.5, 3.5]. A frontier closes the bar's west end; a chair
(the target) stands beyond its east end and a desk (related to chairs) beyond the stem's
south end. Skeleton landmarks: the west leaf (frontier), the east leaf and a view point on
the bar (both facing the chair), the south leaf and a view point on the stem (both facing
the desk).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pytest
from conftest import T_CHAIR as CHAIR
from conftest import T_DESK as DESK
from conftest import T_FAR as FAR  # at the west (frontier) end, 4.8 m from the chair
from conftest import T_FRAME as FRAME
from conftest import T_FRONTIER, T_TRAVERSABLE, box_points, rect_cells
from conftest import T_NEAR as NEAR  # 1.3 m from the chair

from cognav.agents.specs import spec_from_mapping
from cognav.core.errors import CognavError
from cognav.core.types import Pose
from cognav.mapping.instances import InstanceConfig, InstanceStore
from cognav.mapping.landmarks import LandmarkGraph, build_landmark_graph
from cognav.mapping.scene_graph import SceneGraph
from cognav.reasoning.commonsense import PriorScorer
from cognav.reasoning.policy import (
    Candidates,
    CognitivePolicy,
    Decision,
    EpisodeMemory,
    EvidenceEngine,
    PolicyConfig,
)
from cognav.reasoning.prompts import PromptBuilder, PromptOptions, describe_landmark
from cognav.reasoning.prompts import StaticMapView as View

CHAIR_CENTRE = (5.8, 3.5)
_FRONTIER_ROWS, _FRONTIER_COLS = T_FRONTIER


class World:
    """An instance store on the T map; :meth:`view` builds the landmark graph of now."""

    def __init__(self) -> None:
        self.store = InstanceStore(InstanceConfig(merge_every=0))
        self.step = 0

    def see(self, points: npt.NDArray[np.float64], label: str, pose: Pose, n: int = 1) -> int:
        """``n`` detections of ``points`` labelled ``label`` from ``pose``; the instance id."""
        iid = None
        for _ in range(n):
            iid = self.store.add_points(points, label, 0.9, pose, self.step)
            self.step += 1
        assert iid is not None
        return iid

    def view(
        self,
        pose: Pose,
        visited: Sequence[tuple[float, float]] | None = None,
        rooms: str | None = None,
    ) -> View:
        """The view from ``pose``; ``visited``: past positions (default: ``pose`` only)."""
        been = [(pose.x, pose.y)] if visited is None else list(visited)
        cells = {i.id: i.footprint_cells(FRAME) for i in self.store}
        lg = build_landmark_graph(
            T_TRAVERSABLE,
            FRAME,
            (pose.x, pose.y),
            cells,
            frontiers=[(1, _FRONTIER_ROWS, _FRONTIER_COLS)],
            visited=np.array(been, dtype=np.float64).reshape(-1, 2),
            step=self.step,
        )
        if rooms is not None:
            for lm in lg.landmarks():
                lg.set_room_type(lm.id, rooms)
        return View(lg, SceneGraph(self.store), pose, self.step)


def graph(view: View) -> LandmarkGraph:
    assert view.landmarks is not None
    return view.landmarks


def facing(view: View, iid: int) -> set[int]:
    return {lm.id for lm in graph(view).landmarks_for_instance(iid)}


def frontier_ids(view: View) -> set[int]:
    return {lm.id for lm in graph(view).landmarks() if lm.is_frontier}


def policy(**changes: object) -> CognitivePolicy:
    return CognitivePolicy(PolicyConfig(**changes), scorer=PriorScorer())  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the map itself


def test_the_hand_made_map_has_the_landmarks_the_tests_rely_on() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR)
    desk = w.see(DESK, "desk", FAR)
    v = w.view(FAR)
    assert len(facing(v, chair)) >= 2  # the chair is seen from two landmarks
    assert len(facing(v, desk)) >= 1
    fronts = frontier_ids(v)
    assert fronts and not fronts & (facing(v, chair) | facing(v, desk))
    for lm in graph(v).landmarks():
        if lm.id in fronts:
            assert lm.xy[0] < 1.5  # only the west end is near the frontier


# --------------------------------------------------------------------------- BS


def test_broad_search_without_target_evidence_goes_to_a_frontier_landmark() -> None:
    w = World()
    v = w.view(Pose(3.0, 3.5, 0.0))
    p = policy()
    d = p.decide(v, "chair", 12)
    assert d.state == "BS" and p.state == "BS"
    assert d.engine == "evidence" and not d.fallback
    assert set(d.candidates["BS"]) == frontier_ids(v)
    assert d.landmark in d.candidates["BS"]
    assert d.goal_xy == graph(v).node(d.landmark).xy
    assert d.instance is None and not d.goal_is_instance
    for s in ("CS", "OT", "CV", "TC"):
        assert d.candidates[s] == ()


def test_an_unrelated_object_does_not_leave_broad_search() -> None:
    w = World()
    w.see(DESK, "toilet", FAR, n=3)
    d = policy().decide(w.view(FAR), "chair", 0)
    assert d.state == "BS"
    assert d.candidates["CS"] == ()


def test_a_goal_reached_is_not_chosen_again() -> None:
    w = World()
    p = policy()
    v = w.view(Pose(3.0, 3.5, 0.0))
    first = p.decide(v, "chair", 0)
    assert first.landmark is not None
    p.goal_done(first)
    again = p.decide(w.view(Pose(3.0, 3.5, 0.0)), "chair", 1)
    assert again.landmark != first.landmark
    assert first.landmark not in again.candidates["BS"]


def test_broad_search_prefers_a_wide_opening_with_frontier_gain() -> None:
    """Two frontiers seen from the junction of the T: a narrow one (0.25 m of cells) at the
    bar's west end, 2.5 m away, and a wide one (about 3 m) at the stem's south end, 3 m
    away. Nearest-unexplored goes west; with ``search.frontier_gain_m`` 1.5 the wide
    opening's ln(1 + 3.15) is worth more than the half metre, and Broad Search goes south.
    The landmarks carry the openings' lengths, which the prompt shows when the gain is on."""
    west = np.nonzero(rect_cells(FRAME, 0.4, 0.45, 3.4, 3.6))
    south = np.nonzero(rect_cells(FRAME, 2.5, 3.5, 0.3, 0.45))
    pose = Pose(3.0, 3.5, 0.0)
    lg = build_landmark_graph(
        T_TRAVERSABLE,
        FRAME,
        (pose.x, pose.y),
        {},
        frontiers=[(0, west[0], west[1]), (1, south[0], south[1])],
        visited=np.array([(pose.x, pose.y)], dtype=np.float64),
    )
    view = View(lg, SceneGraph(InstanceStore(InstanceConfig(merge_every=0))), pose, 0)
    fronts = [lm for lm in lg.landmarks() if lm.is_frontier]
    by_side = {("west" if lm.xy[0] < 1.5 else "south"): lm for lm in fronts}
    assert set(by_side) == {"west", "south"}
    assert by_side["west"].frontier_m == pytest.approx(len(west[0]) * FRAME.resolution)
    assert by_side["south"].frontier_m == pytest.approx(len(south[0]) * FRAME.resolution)
    assert all(lm.frontier_m == 0.0 for lm in lg.landmarks() if not lm.is_frontier)
    plain = policy().decide(view, "chair", 0)
    assert plain.state == "BS" and plain.landmark == by_side["west"].id, plain.reason
    wide = policy(search={"frontier_gain_m": 1.5}).decide(view, "chair", 0)
    assert wide.state == "BS" and wide.landmark == by_side["south"].id, wide.reason
    line = describe_landmark(view, by_side["south"].id, PromptOptions(frontier_opening=True))
    assert f"Near unexplored area: yes (opening {by_side['south'].frontier_m:.1f}m)" in line
    assert "opening" not in describe_landmark(view, by_side["south"].id)


# --------------------------------------------------------------------------- CS


def test_contextual_search_when_a_related_object_is_mapped() -> None:
    w = World()
    desk = w.see(DESK, "desk", FAR, n=2)
    v = w.view(FAR)
    p = policy()
    d = p.decide(v, "chair", 0)
    assert p.memory.relevant is not None and "desk" in p.memory.relevant
    assert d.state == "CS", d.reason
    assert set(d.candidates["CS"]) == facing(v, desk)
    assert d.landmark in facing(v, desk)
    assert d.instance is None


def test_a_related_object_seen_too_rarely_does_not_lead_contextual_search() -> None:
    w = World()
    desk = w.see(DESK, "desk", FAR, n=2)
    d = policy(relevant_min_detections=3).decide(w.view(FAR), "chair", 0)
    assert d.state == "BS" and not d.candidates["CS"], d.reason
    w.see(DESK, "desk", FAR, n=1)  # the third detection
    v = w.view(FAR)
    d = policy(relevant_min_detections=3).decide(v, "chair", 1)
    assert d.state == "CS" and set(d.candidates["CS"]) == facing(v, desk), d.reason


def test_a_related_object_seen_from_one_view_does_not_lead_with_relevant_min_views() -> None:
    """Five detections of the desk from FAR are one view: no Contextual Search with
    ``relevant_min_views`` 2 (the default, 1, goes there at once); one detection from a
    second viewpoint, 2.5 m away on another bearing, makes it lead."""
    w = World()
    desk = w.see(DESK, "desk", FAR, n=5)
    assert policy().decide(w.view(FAR), "chair", 0).state == "CS"
    d = policy(relevant_min_views=2).decide(w.view(FAR), "chair", 0)
    assert d.state == "BS" and not d.candidates["CS"], d.reason
    w.see(DESK, "desk", Pose(3.0, 3.0, -math.pi / 2), n=1)
    v = w.view(FAR)
    d = policy(relevant_min_views=2).decide(v, "chair", 1)
    assert d.state == "CS" and set(d.candidates["CS"]) == facing(v, desk), d.reason


def test_a_desk_leads_contextual_search_only_where_desks_may_count() -> None:
    """``context_categories`` without desks (a dataset that annotates none): the mapped
    desk is no related object and Broad Search goes on; with desks listed it leads."""
    w = World()
    desk = w.see(DESK, "desk", FAR, n=3)
    v = w.view(FAR)
    p = policy(context_categories=["sofa", "table", "tv"])
    d = p.decide(v, "chair", 0)
    assert p.memory.relevant is not None and "desk" not in p.memory.relevant
    assert set(p.memory.relevant) <= {"sofa", "table", "tv_monitor"}
    assert d.state == "BS" and not d.candidates["CS"], d.reason
    d = policy(context_categories=["desk", "sofa"]).decide(v, "chair", 0)
    assert d.state == "CS" and set(d.candidates["CS"]) == facing(v, desk), d.reason


def test_context_categories_must_be_known() -> None:
    with pytest.raises(CognavError, match=r"policy\.context_categories.*zebra"):
        PolicyConfig(context_categories=["sofa", "zebra"])


def test_without_a_scorer_a_related_object_means_nothing() -> None:
    w = World()
    w.see(DESK, "desk", FAR, n=2)
    d = CognitivePolicy(PolicyConfig()).decide(w.view(FAR), "chair", 0)
    assert d.state == "BS"


def test_contextual_search_in_a_room_likely_to_hold_the_target() -> None:
    w = World()
    v = w.view(FAR, rooms="bathroom")
    p = policy()
    d = p.decide(v, "toilet", 0)
    assert p.memory.likely_rooms is not None and "bathroom" in p.memory.likely_rooms
    assert d.state == "CS"
    explored = {lm.id for lm in graph(v).landmarks() if lm.explored and not lm.is_frontier}
    assert not set(d.candidates["CS"]) & explored


def test_contextual_search_needs_cs_enabled() -> None:
    w = World()
    w.see(DESK, "desk", FAR, n=2)
    d = policy(enabled_states=("BS", "OT", "CV", "TC")).decide(w.view(FAR), "chair", 0)
    assert d.state == "BS"


# --------------------------------------------------------------------------- OT / CV / TC


def test_observe_target_when_a_target_instance_has_enough_share() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    v = w.view(FAR)
    d = policy().decide(v, "chair", 0)
    assert d.state == "OT", d.reason
    assert d.instance == chair
    assert set(d.candidates["OT"]) == facing(v, chair)
    assert set(d.candidates["TC"]) == facing(v, chair)
    assert set(d.candidates["CV"]) <= set(d.candidates["OT"])
    assert d.landmark in facing(v, chair)
    assert not d.goal_is_instance  # OT approaches a landmark; only the stop state stops


def test_a_low_share_instance_is_no_candidate() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=1)
    w.see(CHAIR, "sofa", FAR, n=2)  # the same object, mostly seen as a sofa
    inst = w.store[chair]
    assert inst.label_share("chair") < PolicyConfig().candidate_share
    d = policy().decide(w.view(FAR), "chair", 0)
    assert d.state == "BS" and d.instance is None


def test_a_target_labelled_instance_high_on_a_wall_is_no_candidate() -> None:
    # The same chair-sized box, but from 1.8 m to 2.6 m above the floor (a hallucination on
    # an upper wall): never a candidate, never confirmed, however often it is seen.
    high = box_points((5.6, 3.3, 1.8), (6.0, 3.7, 2.6))
    w = World()
    ghost = w.see(high, "chair", FAR, n=3)
    w.see(high, "chair", NEAR, n=3)
    engine = EvidenceEngine(PolicyConfig(), PriorScorer())
    inst = w.store[ghost]
    assert not engine.plausible(inst, "chair") and not engine.confirmed(inst, "chair")
    d = policy().decide(w.view(NEAR), "chair", 0)
    assert d.state in ("BS", "CS") and d.instance is None, d.reason
    # with the check off it is confirmed like any other
    d = policy(height_limits={}).decide(w.view(NEAR), "chair", 0)
    assert d.state == "TC" and d.instance == ghost, d.reason
    # the instance under verification, once it is seen to reach too high, is refuted
    p = policy()
    p.memory.verifying = ghost
    d = p.decide(w.view(NEAR), "chair", 1)
    assert d.instance is None and ghost in p.memory.refuted
    assert "above the floor" in d.reason and d.state in ("BS", "CS")


def test_candidate_verification_near_an_unconfirmed_candidate() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)  # 2 detections, one viewpoint: unconfirmed
    v = w.view(NEAR, visited=[(1.0, 3.5)])
    assert any(not graph(v).node(i).explored for i in facing(v, chair))
    p = policy()
    d = p.decide(v, "chair", 0)
    assert d.state == "CV", d.reason
    assert d.instance == chair
    assert d.candidates["CV"]
    assert set(d.candidates["CV"]) <= set(d.candidates["OT"])
    assert d.landmark in d.candidates["CV"]
    assert not graph(v).node(d.landmark).explored
    assert p.memory.verifying == chair


def test_a_near_candidate_without_unexplored_views_is_refuted() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    # every view of the chair explored already
    v = w.view(NEAR, visited=[(4.3, 3.5), (5.0, 3.5)])
    assert all(graph(v).node(i).explored for i in facing(v, chair))
    p = policy(search={"close_look": False})  # (with close_look, the default, it goes up close)
    d = p.decide(v, "chair", 0)
    assert d.state in ("BS", "CS")
    assert chair in p.memory.refuted
    assert "no unexplored view" in d.reason


def test_target_confirmation_with_share_detections_and_views() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)  # a second, distinct viewpoint
    inst = w.store[chair]
    cfg = PolicyConfig()
    assert inst.detection_count >= cfg.confirm_detections
    assert len(inst.distinct_viewpoints()) >= cfg.confirm_views
    v = w.view(NEAR)
    p = policy()
    d = p.decide(v, "chair", 0)
    assert d.state == "TC" == cfg.stop_state, d.reason
    assert d.instance == chair and d.goal_is_instance
    assert d.goal_xy is not None
    assert math.dist(d.goal_xy, CHAIR_CENTRE) < 0.1
    assert d.landmark in facing(v, chair)
    assert "confirmed" in d.reason


def test_views_along_one_bearing_are_one_view_with_a_large_view_separation() -> None:
    """FAR and NEAR see the chair from the same side, 3.5 m apart: two views by default
    (``view_separation_m`` 0.5), one when only a new bearing makes a new view; a third
    viewpoint 90 degrees round the chair then confirms it."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)
    assert policy().decide(w.view(NEAR), "chair", 0).state == "TC"
    strict = policy(view_separation_m=100.0)
    d = strict.decide(w.view(NEAR), "chair", 0)
    assert d.state != "TC" and d.instance == chair, d.reason
    w.see(CHAIR, "chair", Pose(CHAIR_CENTRE[0], CHAIR_CENTRE[1] + 1.5, -math.pi / 2), n=1)
    d2 = policy(view_separation_m=100.0).decide(w.view(NEAR), "chair", 10)
    assert d2.state == "TC" and d2.instance == chair, d2.reason


@pytest.mark.parametrize("reconsider", [False, True])
def test_a_refuted_instance_is_reconsidered_once_new_evidence_confirms_it(
    reconsider: bool,
) -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=1)  # thin evidence: one detection, one view
    p = policy(reconsider_refuted=reconsider)
    p.memory.refuted.add(chair)  # refuted then, e.g. for want of an unexplored view
    assert p.decide(w.view(NEAR), "chair", 0).state in ("BS", "CS")
    w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)  # now 5 detections from two viewpoints
    d = p.decide(w.view(NEAR), "chair", 10)
    if reconsider:
        assert d.state == "TC" and d.instance == chair, d.reason
        assert chair in p.memory.reinstated and chair not in p.memory.refuted
        p.memory.refuted.add(chair)  # refuted again: not reconsidered a second time
        assert p.decide(w.view(NEAR), "chair", 20).state in ("BS", "CS")
    else:
        assert d.state in ("BS", "CS") and chair in p.memory.refuted


def test_reconsidering_leaves_instances_dropped_for_failed_approaches_alone() -> None:
    """An instance refuted because the agent gave up approaching it ``give_up_after``
    times is not reinstated by ``reconsider_refuted`` (confirmed as it is): only
    ``retry_given_up_m`` tries it again, and only when the agent is near it."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)  # confirmed
    p = policy(reconsider_refuted=True, give_up_after=1, retry_given_up_m=2.0)
    p.memory.refuted.add(chair)
    p.memory.given_up[chair] = 1
    assert p.decide(w.view(FAR), "chair", 0).state in ("BS", "CS")  # 4.8 m: stays dropped
    assert chair in p.memory.refuted and chair not in p.memory.reinstated
    thin = policy(reconsider_refuted=True, give_up_after=1)
    thin.memory.refuted.add(chair)  # refuted for its evidence: reconsidered at once
    d = thin.decide(w.view(FAR), "chair", 0)
    assert chair in thin.memory.reinstated and d.instance == chair, d.reason


@pytest.mark.parametrize("redecide", [False, True])
def test_a_refutation_that_leaves_another_candidate_decides_again(redecide: bool) -> None:
    """A chair under verification is refuted (closer looks say sofa) while a second chair
    is mapped: with ``redecide_after_refute`` the same decision approaches the second
    chair; without, it searches until the next decision."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = policy(redecide_after_refute=redecide)
    assert p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 0).state == "CV"
    w.see(CHAIR, "sofa", NEAR, n=4)
    other = w.see(box_points((2.8, 0.05, 0.0), (3.2, 0.4, 0.9)), "chair", FAR, n=2)
    assert other != chair
    d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 10)
    assert chair in p.memory.refuted
    if redecide:
        assert d.instance == other and d.state in ("OT", "CV", "TC"), d.reason
        assert "refuted" in d.reason
    else:
        assert d.state in ("BS", "CS") and d.instance is None, d.reason


@pytest.mark.parametrize("unrefute", [False, True])
def test_a_refuted_instance_that_absorbs_an_unrefuted_one_is_judged_again(
    unrefute: bool,
) -> None:
    """One chair mapped as two instances: the west half (one thin detection) refuted, the
    east half seen well from two sides. A detection of the whole chair joins them and the
    store merges the east half into the refuted west half (the lower id survives). With
    ``merge_unrefutes`` the survivor, holding evidence no refutation judged, is a
    candidate again (once); without, it inherits the refutation."""
    w = World()
    west = w.see(box_points((5.6, 3.3, 0.0), (5.72, 3.7, 0.9)), "chair", FAR, n=1)
    east_pts = box_points((5.88, 3.3, 0.0), (6.0, 3.7, 0.9))
    east = w.see(east_pts, "chair", NEAR, n=3)
    w.see(east_pts, "chair", Pose(CHAIR_CENTRE[0], CHAIR_CENTRE[1] - 1.5, math.pi / 2), n=2)
    assert west != east
    p = policy(merge_unrefutes=unrefute)
    p.memory.refuted.add(west)
    d = p.decide(w.view(NEAR), "chair", 0)
    assert d.instance == east, d.reason  # the east half is the candidate meanwhile
    assert w.see(CHAIR, "chair", NEAR, n=1) == west
    assert w.store.merge_overlapping() == [(west, east)]
    d = p.decide(w.view(NEAR), "chair", 10)
    if unrefute:
        assert west not in p.memory.refuted and west in p.memory.reinstated
        assert d.instance == west and d.state in ("OT", "CV", "TC"), d.reason
        p.memory.refuted.add(west)  # refuted again: the old merge does not lift it twice
        assert p.decide(w.view(NEAR), "chair", 20).instance is None
    else:
        assert west in p.memory.refuted
        assert d.instance is None and d.state in ("BS", "CS"), d.reason


def test_a_refuted_instance_absorbed_into_an_unrefuted_one_leaves_it_a_candidate() -> None:
    """The other order needs no switch: a refuted instance merged away leaves its id
    behind, and the unrefuted survivor stays a candidate."""
    w = World()
    west = w.see(box_points((5.6, 3.3, 0.0), (5.72, 3.7, 0.9)), "chair", NEAR, n=3)
    east = w.see(box_points((5.88, 3.3, 0.0), (6.0, 3.7, 0.9)), "chair", FAR, n=1)
    p = policy()
    p.memory.refuted.add(east)
    assert w.see(CHAIR, "chair", NEAR, n=1) == west
    assert w.store.merge_overlapping() == [(west, east)]
    d = p.decide(w.view(NEAR), "chair", 0)
    assert d.instance == west, d.reason


def test_many_detections_from_one_viewpoint_do_not_confirm() -> None:
    w = World()
    w.see(CHAIR, "chair", FAR, n=6)
    d = policy().decide(w.view(FAR), "chair", 0)
    assert d.state == "OT"  # not TC: one viewpoint only


def test_refutation_in_verification_and_the_refuted_instance_is_not_chosen_again() -> None:
    """With ``reconsider_refuted`` off (the default; on, it gives a refuted instance one
    more chance once it is confirmed: see the test above), a refutation is final."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = policy(reconsider_refuted=False)
    d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 0)
    assert d.state == "CV"
    # Closer looks say "sofa": the share of chair falls below refute_share.
    assert w.see(CHAIR, "sofa", NEAR, n=4) == chair
    assert w.store[chair].label_share("chair") < PolicyConfig().refute_share
    d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 10)
    assert d.state in ("BS", "CS"), d.reason
    assert chair in p.memory.refuted
    assert "refuted" in d.reason
    assert d.instance is None
    # Even with overwhelming chair evidence later, the refuted instance stays refuted.
    w.see(CHAIR, "chair", FAR, n=10)
    w.see(CHAIR, "chair", Pose(3.0, 3.5, 0.0), n=10)
    assert w.store[chair].label_share("chair") > PolicyConfig().confirm_share
    for step in (20, 30):
        d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", step)
        assert d.state in ("BS", "CS")
        assert d.instance is None
        assert d.candidates["OT"] == () and d.candidates["TC"] == ()


def test_verification_keeps_its_candidate_between_the_two_thresholds() -> None:
    """Hysteresis: a candidate under verification whose share sinks between refute_share
    and candidate_share is still verified, not silently dropped."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = policy()
    assert p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 0).state == "CV"
    w.see(CHAIR, "sofa", NEAR, n=2)  # share 0.5 -> 2 / 4 = 0.5; one more makes 0.4
    w.see(CHAIR, "sofa", NEAR, n=1)
    share = w.store[chair].label_share("chair")
    cfg = PolicyConfig()
    assert cfg.refute_share <= share < cfg.candidate_share
    d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 10)
    assert d.state == "CV" and d.instance == chair
    assert chair not in p.memory.refuted


def test_another_candidate_after_a_refutation() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = policy()
    p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 0)
    w.see(CHAIR, "sofa", NEAR, n=4)
    p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 10)
    assert chair in p.memory.refuted
    other = w.see(DESK, "chair", FAR, n=3)  # a chair down the stem
    assert other != chair
    d = p.decide(w.view(FAR), "chair", 20)
    assert d.state == "OT" and d.instance == other


# --------------------------------------------------------------------------- state ablation


def test_state_ablation_bs_ot_goes_ot_and_stops_there() -> None:
    cfg = PolicyConfig(enabled_states=("BS", "OT"))
    assert cfg.stop_state == "OT"
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)  # unconfirmed
    p = CognitivePolicy(cfg, scorer=PriorScorer())
    for pose in (FAR, NEAR):
        d = p.decide(w.view(pose, visited=[(1.0, 3.5)]), "chair", 0)
        assert d.state == "OT" == cfg.stop_state, d.reason
        assert d.instance == chair and d.goal_is_instance  # approach it and stop
    assert not p.memory.refuted


def test_state_ablation_without_cv_refutes_an_unconfirmed_candidate_up_close() -> None:
    cfg = PolicyConfig(enabled_states=("BS", "CS", "OT", "TC"))
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = CognitivePolicy(cfg, scorer=PriorScorer())
    assert p.decide(w.view(FAR), "chair", 0).state == "OT"
    d = p.decide(w.view(NEAR), "chair", 10)
    assert d.state in ("BS", "CS") and chair in p.memory.refuted
    # without CV, viewpoints are not needed to confirm
    w2 = World()
    w2.see(CHAIR, "chair", FAR, n=4)
    d2 = CognitivePolicy(cfg, scorer=PriorScorer()).decide(w2.view(FAR), "chair", 0)
    assert d2.state == "TC"


# --------------------------------------------------------------------------- pieces


def test_candidates_of_a_view_without_a_graph_are_empty() -> None:
    w = World()
    v = View(None, SceneGraph(w.store), FAR, 0)
    c = Candidates(None, "chair", [], EpisodeMemory(), None)
    assert all(ids == () for ids in c.ids().values())
    d = policy().decide(v, "chair", 0)
    assert d.state == "BS" and d.landmark is None and d.goal_xy is None


def test_candidates_leave_out_landmarks_near_done_goals() -> None:
    w = World()
    v = w.view(Pose(3.0, 3.5, 0.0))
    fronts = frontier_ids(v)
    (fid,) = fronts
    mem = EpisodeMemory(done=[graph(v).node(fid).xy])
    assert Candidates(graph(v), "chair", [], mem, None, done_radius=0.5).ids()["BS"] == ()
    assert set(Candidates(graph(v), "chair", [], mem, None).ids()["BS"]) == fronts


def _two_frontier_graph(
    agent: tuple[float, float] = (3.0, 3.5),
    visited: Sequence[tuple[float, float]] = (),
    unknown: Sequence[float] | None = None,
) -> LandmarkGraph:
    """The T map with a second frontier closing the stem's south end (``unknown``: the
    area beyond the west and the south frontier)."""
    south = np.nonzero(rect_cells(FRAME, 2.5, 3.5, 0.3, 0.45))
    return build_landmark_graph(
        T_TRAVERSABLE,
        FRAME,
        agent,
        {},
        frontiers=[(1, _FRONTIER_ROWS, _FRONTIER_COLS), (2, south[0], south[1])],
        visited=np.array([agent, *visited], dtype=np.float64),
        step=0,
        frontier_unknown_m2=unknown,
    )


@pytest.mark.parametrize("pocket_m2", [0.0, 3.0])
def test_broad_search_leaves_a_pocket_for_last(pocket_m2: float) -> None:
    """The west frontier is the nearer, but what lies beyond it is a 1.2 m² shadow enclosed
    by mapped cells; the south one opens onto the rest of the house. With ``pocket_m2`` 3
    Broad Search goes south first (the west landmark ranks with the explored ones), and
    the landmark prompt shows the pocket's area; off, the nearer goes first."""
    lg = _two_frontier_graph(unknown=[1.2, math.inf])
    fronts = [lm for lm in lg.landmarks() if lm.is_frontier]
    west = min(fronts, key=lambda lm: lm.xy[0])
    south = min(fronts, key=lambda lm: lm.xy[1])
    assert west.unknown_m2 == pytest.approx(1.2) and south.unknown_m2 == math.inf
    assert lg.distance_from_agent(west.id) < lg.distance_from_agent(south.id)
    cfg = PolicyConfig(search={"pocket_m2": pocket_m2})  # type: ignore[arg-type]
    eng = EvidenceEngine(cfg, PriorScorer())
    mem = EpisodeMemory()
    pose = Pose(3.0, 3.5, 0.0)
    view = View(lg, SceneGraph(World().store), pose, 0)
    ranked = eng.rank("BS", Candidates(lg, "chair", [], mem, None), view, "chair", None, mem)
    assert [lm.id for lm in ranked] == ([south.id, west.id] if pocket_m2 else [west.id, south.id])
    spec = spec_from_mapping({"agent": "cognav", "policy": {"search": {"pocket_m2": pocket_m2}}})
    opts = spec.prompt_options()  # type: ignore[attr-defined]
    text = describe_landmark(view, west.id, opts)
    assert ("(1.2 square metres unexplored beyond)" in text) == bool(pocket_m2)
    assert "unexplored beyond" not in describe_landmark(view, south.id, opts)


@pytest.mark.parametrize("nearest", [False, True])
def test_nearest_frontier_ranks_broad_search_by_path_alone(nearest: bool) -> None:
    # the agent stands on the stem near its south end, which it has walked: the south
    # frontier's landmark is near and explored, the west one far and unexplored
    probe = _two_frontier_graph()
    south_xy = min((lm for lm in probe.landmarks() if lm.is_frontier), key=lambda lm: lm.xy[1]).xy
    pose = Pose(3.0, 1.6, 0.0)
    lg = _two_frontier_graph((pose.x, pose.y), visited=[south_xy])
    fronts = [lm for lm in lg.landmarks() if lm.is_frontier]
    south = min(fronts, key=lambda lm: lm.xy[1])
    west = min(fronts, key=lambda lm: lm.xy[0])
    assert south.explored and not west.explored
    assert lg.distance_from_agent(south.id) < lg.distance_from_agent(west.id)
    cfg = PolicyConfig(search={"nearest_frontier": nearest})  # type: ignore[arg-type]
    eng = EvidenceEngine(cfg, PriorScorer())
    mem = EpisodeMemory()
    view = View(lg, SceneGraph(World().store), pose, 0)
    cands = Candidates(lg, "chair", [], mem, None)
    ranked = eng.rank("BS", cands, view, "chair", None, mem)
    assert ranked[0].id == (south.id if nearest else west.id)


def test_failed_goals_are_retried_only_when_no_other_frontier_is_left() -> None:
    lg = _two_frontier_graph()
    fronts = {lm.id: lm for lm in lg.landmarks() if lm.is_frontier}
    west = min(fronts.values(), key=lambda lm: lm.xy[0])
    south = min(fronts.values(), key=lambda lm: lm.xy[1])
    assert west.id != south.id
    # one given-up goal: its landmark waits while the other frontier is a candidate
    mem = EpisodeMemory(failed=[west.xy])
    bs = set(Candidates(lg, "chair", [], mem, None, done_radius=0.5).ids()["BS"])
    assert west.id not in bs and south.id in bs
    # the other one reached (done): the given-up one is a candidate again
    mem = EpisodeMemory(failed=[west.xy], done=[south.xy])
    bs = set(Candidates(lg, "chair", [], mem, None, done_radius=0.5).ids()["BS"])
    assert west.id in bs and south.id not in bs
    # both done: none
    mem = EpisodeMemory(failed=[west.xy], done=[south.xy, west.xy])
    assert Candidates(lg, "chair", [], mem, None, done_radius=0.5).ids()["BS"] == ()


@pytest.mark.parametrize("retry", [False, True])
def test_a_given_up_goal_is_done_after_retry_limit_tries_with_retry_failed(retry: bool) -> None:
    p = policy(search={"retry_failed": retry, "retry_limit": 2})
    d = Decision(5, "BS", 1, (1.0, 3.5), None, False, "", "evidence")
    p.goal_done(d, reached=False)
    assert p.memory.done == ([] if retry else [(1.0, 3.5)])
    assert p.memory.failed == ([(1.0, 3.5)] if retry else [])
    p.goal_done(replace(d, goal_xy=(1.2, 3.5)), reached=False)  # given up near it again
    assert p.memory.done == ([(1.2, 3.5)] if retry else [(1.0, 3.5), (1.2, 3.5)])
    p.goal_done(replace(d, goal_xy=(4.0, 3.5)), reached=True)  # a reached goal: done at once
    assert p.memory.done[-1] == (4.0, 3.5)


@pytest.mark.parametrize("on", [False, True])
def test_a_reached_context_goal_keeps_its_frontiers_with_frontiers_after_context(
    on: bool,
) -> None:
    """``search.frontiers_after_context``: a Contextual Search goal reached at the west
    frontier keeps that frontier's landmarks Broad Search candidates (off: they are done);
    a Broad Search goal reached there makes them done either way."""
    w = World()
    v = w.view(Pose(3.0, 3.5, 0.0))
    west = [lm for lm in graph(v).landmarks() if lm.is_frontier]
    assert west
    x, y = west[0].xy
    p = policy(search={"frontiers_after_context": on})
    p.goal_done(Decision(5, "CS", west[0].id, (x, y), None, False, "", "evidence"))
    d = p.decide(w.view(Pose(3.0, 3.5, 0.0)), "chair", 6)
    assert (west[0].id in d.candidates["BS"]) is on
    assert p.memory.context_reached == ([(x, y)] if on else [])
    p.goal_done(Decision(7, "BS", west[0].id, (x, y), None, False, "", "evidence"))
    d = p.decide(w.view(Pose(3.0, 3.5, 0.0)), "chair", 8)
    assert west[0].id not in d.candidates["BS"]


@pytest.mark.parametrize("on", [False, True])
def test_an_unvisited_frontier_near_a_reached_goal_stays_with_unvisited_frontiers(
    on: bool,
) -> None:
    """``search.unvisited_frontiers``: a Broad Search goal reached 0.5 m from the west
    frontier's landmark leaves that landmark a Broad Search candidate while the agent has
    not been within ε of it (off: it is done with the goal); once the agent has been there
    it is done either way."""
    w = World()
    start = Pose(3.0, 3.5, 0.0)
    west = [lm for lm in graph(w.view(start)).landmarks() if lm.is_frontier]
    assert west and not west[0].explored
    x, y = west[0].xy
    p = policy(search={"unvisited_frontiers": on})
    p.goal_done(Decision(5, "BS", None, (x + 0.5, y), None, False, "", "evidence"))
    d = p.decide(w.view(start), "chair", 6)
    assert (west[0].id in d.candidates["BS"]) is on
    assert west[0].id not in d.candidates["CS"]
    been = w.view(start, visited=[(3.0, 3.5), (x, y)])
    assert next(lm for lm in graph(been).landmarks() if lm.id == west[0].id).explored
    d = p.decide(been, "chair", 8)
    assert west[0].id not in d.candidates["BS"]


def test_a_reached_goals_own_landmark_stays_done_with_unvisited_frontiers() -> None:
    """With ``search.unvisited_frontiers`` a goal reached at a frontier landmark (within
    ``unvisited_own_m``) still makes that landmark done, visited or not (the planner may
    report a goal reached from up to 1.5 m off); with ``unvisited_own_m`` 0 it comes back."""
    w = World()
    start = Pose(3.0, 3.5, 0.0)
    west = [lm for lm in graph(w.view(start)).landmarks() if lm.is_frontier]
    x, y = west[0].xy
    for own_m, back in ((0.3, False), (0.0, True)):
        p = policy(search={"unvisited_frontiers": True, "unvisited_own_m": own_m})
        p.goal_done(Decision(5, "BS", west[0].id, (x + 0.1, y), None, False, "", "evidence"))
        d = p.decide(w.view(start), "chair", 6)
        assert (west[0].id in d.candidates["BS"]) is back


def test_the_evidence_engine_prefers_the_better_supported_candidate() -> None:
    w = World()
    weak = w.see(DESK, "chair", FAR, n=1)
    strong = w.see(CHAIR, "chair", FAR, n=5)
    eng = EvidenceEngine(PolicyConfig(), None)
    best = eng.candidate(list(w.store), "chair", EpisodeMemory())
    assert best is not None and best.id == strong
    best = eng.candidate(list(w.store), "chair", EpisodeMemory(refuted={strong}))
    assert best is not None and best.id == weak


def test_decisions_are_deterministic() -> None:
    def run() -> list[dict[str, object]]:
        w = World()
        p = policy()
        out = [p.decide(w.view(FAR), "chair", 0).to_dict()]
        w.see(DESK, "desk", FAR, n=2)
        out.append(p.decide(w.view(FAR), "chair", 10).to_dict())
        w.see(CHAIR, "chair", FAR, n=2)
        out.append(p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 20).to_dict())
        return out

    assert run() == run()


def test_decision_to_dict_is_json_serialisable() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    p = policy()
    decisions: list[Decision] = [p.decide(w.view(FAR), "chair", 0)]
    decisions.append(p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 10))
    w.see(CHAIR, "chair", NEAR, n=2)
    decisions.append(p.decide(w.view(NEAR), "chair", 20))
    assert [d.state for d in decisions] == ["OT", "CV", "TC"]
    for d in decisions:
        data = json.loads(json.dumps(d.to_dict()))
        assert data["state"] == d.state and data["step"] == d.step
        assert data["instance"] == chair
        assert set(data["candidates"]) == {"BS", "CS", "OT", "CV", "TC"}
    assert p.memory.history[-1].startswith("step 20: TC")


# --------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"enabled_states": ("CS", "OT", "TC")}, "enabled_states"),
        ({"enabled_states": ("BS", "XX")}, "enabled_states"),
        ({"engine": "oracle"}, "engine"),
        ({"decide_every": 0}, "decide_every"),
        ({"candidate_share": 1.5}, "candidate_share"),
        ({"confirm_share": -0.1}, "confirm_share"),
        ({"refute_share": 2.0}, "refute_share"),
        ({"done_radius": -1.0}, "done_radius"),
    ],
)
def test_bad_policy_config_names_the_field(changes: dict[str, object], field: str) -> None:
    with pytest.raises(CognavError, match=f"policy.{field}"):
        PolicyConfig(**changes)  # type: ignore[arg-type]


def test_the_llm_engine_needs_a_client_and_prompts() -> None:
    with pytest.raises(CognavError, match="llm"):
        CognitivePolicy(PolicyConfig(engine="llm"))


def test_reset_forgets_the_episode() -> None:
    w = World()
    w.see(CHAIR, "chair", FAR, n=2)
    p = policy()
    d = p.decide(w.view(NEAR, visited=[(1.0, 3.5)]), "chair", 0)
    assert d.state == "CV" and p.memory.history and p.memory.verifying is not None
    p.reset()
    assert p.state == "BS" and not p.memory.history and p.memory.verifying is None


def test_confirm_score_needs_one_detection_that_scored_high_enough() -> None:
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)  # every detection of World scores 0.9
    w.see(CHAIR, "chair", NEAR, n=2)
    engine = EvidenceEngine(PolicyConfig(confirm_score=0.9), PriorScorer())
    assert engine.confirmed(w.store[chair], "chair")
    strict = EvidenceEngine(PolicyConfig(confirm_score=0.95), PriorScorer())
    assert not strict.confirmed(w.store[chair], "chair")
    d = policy(confirm_score=0.95).decide(w.view(NEAR), "chair", 0)
    assert d.state != "TC", d.reason


@pytest.mark.parametrize("depth", [0.0, 0.25])
def test_a_chair_painted_on_a_wall_is_not_confirmed_when_a_depth_is_asked(depth: float) -> None:
    """A "chair" seen as often and from as many views as the real one, but on a patch of
    wall: its footprint maps about a voxel deep, the chair's 0.4 m. With ``min_depth_m``
    0.25 for chairs the patch stays a candidate, not confirmed, and the prompt's evidence
    gives each footprint's depth; the real chair is confirmed either way."""
    ys, zs = np.meshgrid(np.arange(3.3, 3.7, 0.025), np.arange(0.3, 0.9, 0.025))
    patch = np.stack([np.full(ys.size, 6.4), ys.ravel(), zs.ravel()], axis=1)
    w = World()
    painted = w.see(patch, "chair", FAR, n=2)
    w.see(patch, "chair", NEAR, n=2)
    real = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)
    assert w.store[painted].depth_m() < 0.1 and w.store[real].depth_m() >= 0.35
    engine = EvidenceEngine(PolicyConfig(min_depth_m={"chair": depth}), PriorScorer())
    assert engine.confirmed(w.store[real], "chair")
    assert engine.confirmed(w.store[painted], "chair") == (depth == 0.0)
    spec = spec_from_mapping({"agent": "cognav", "policy": {"min_depth_m": {"chair": depth}}})
    builder = PromptBuilder(spec.prompt_options())  # type: ignore[attr-defined]
    msgs = builder.state_prompt(w.view(NEAR), "chair", "OT", [], {"BS": [], "OT": []})
    text = "\n".join(m["content"] for m in msgs)
    assert ("footprint 0.4m deep" in text and "footprint 0.0m deep" in text) == bool(depth)


# --------------------------------------------------------------------------- giving up


@pytest.mark.parametrize("after", [0, 2])
def test_an_instance_given_up_often_enough_is_dropped(after: int) -> None:
    """A confirmed chair the agent cannot reach (the planner stalls short of it): with
    ``give_up_after`` 2 the second give-up drops it; with 0 it is approached forever. A goal
    reached, not given up, does not count. (The agent decides from 1.3 m, so
    ``retry_given_up_m`` is off here: it would try the dropped chair again at once.)"""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)
    p = policy(give_up_after=after, retry_given_up_m=0.0)
    d = p.decide(w.view(NEAR), "chair", 0)
    assert d.state == "TC" and d.instance == chair
    p.goal_done(d)  # reached: no count
    p.goal_done(d, reached=False)
    assert chair not in p.memory.refuted
    d = p.decide(w.view(NEAR), "chair", 10)
    assert d.state == "TC" and d.instance == chair
    p.goal_done(d, reached=False)
    d = p.decide(w.view(NEAR), "chair", 20)
    if after:
        assert chair in p.memory.refuted and d.instance is None and d.state in ("BS", "CS")
    else:
        assert d.state == "TC" and d.instance == chair


@pytest.mark.parametrize("keep", [False, True])
def test_target_confirmation_keeps_its_instance_with_keep_confirmed(keep: bool) -> None:
    """The agent approaches a confirmed chair; then a second chair with more evidence is
    confirmed. Plain TC switches to the better-supported one; ``keep_confirmed`` stays with
    the first while it stays confirmed."""
    w = World()
    first = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)
    p = policy(keep_confirmed=keep)
    assert p.decide(w.view(NEAR), "chair", 0).instance == first
    second = w.see(DESK, "chair", FAR, n=6)
    w.see(DESK, "chair", NEAR, n=6)
    assert second != first
    d = p.decide(w.view(NEAR), "chair", 10)
    assert d.state == "TC" and d.instance == (first if keep else second)


@pytest.mark.parametrize("retry_m", [0.0, 2.0])
def test_a_confirmed_instance_given_up_is_retried_once_when_the_agent_is_near_it(
    retry_m: float,
) -> None:
    """A confirmed chair dropped after a failed approach (``give_up_after``): from 4.8 m
    away it stays dropped; from 1.3 m, ``retry_given_up_m`` 2 makes it the stop state's goal
    again, once; an instance refuted for its evidence (never given up) is not retried."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=2)
    p = policy(retry_given_up_m=retry_m, reconsider_refuted=False)
    p.memory.refuted.add(chair)
    p.memory.given_up[chair] = 1
    assert p.decide(w.view(FAR), "chair", 0).state in ("BS", "CS")
    d = p.decide(w.view(NEAR), "chair", 10)
    if retry_m > 0:
        assert d.state == "TC" and d.instance == chair, d.reason
        assert chair in p.memory.reinstated and chair not in p.memory.refuted
        p.memory.refuted.add(chair)  # given up again: not retried a second time
        p.memory.given_up[chair] = 1
        assert p.decide(w.view(NEAR), "chair", 20).state in ("BS", "CS")
    else:
        assert d.state in ("BS", "CS") and chair in p.memory.refuted
    refuted = policy(retry_given_up_m=2.0, reconsider_refuted=False)
    refuted.memory.refuted.add(chair)  # refuted for its evidence, not given up
    assert refuted.decide(w.view(NEAR), "chair", 0).state in ("BS", "CS")


@pytest.mark.parametrize("m_per_rad", [0.0, 0.48])
def test_broad_search_counts_the_turn_to_a_frontier(m_per_rad: float) -> None:
    """At the junction of the T, facing south: the west frontier is the nearer by path but
    asks for a quarter turn, the south one lies straight ahead. By path alone Broad Search
    goes west; with ``turn_m_per_rad`` 0.48 (a 30° turn on the spot costs what a 0.25 m step
    does) the quarter turn's 0.75 m tips it south. The landmark prompt gives the turns."""
    pose = Pose(3.0, 3.5, -math.pi / 2)
    lg = _two_frontier_graph((pose.x, pose.y))
    fronts = [lm for lm in lg.landmarks() if lm.is_frontier]
    west = min(fronts, key=lambda lm: lm.xy[0])
    south = min(fronts, key=lambda lm: lm.xy[1])
    d_west, d_south = lg.distance_from_agent(west.id), lg.distance_from_agent(south.id)
    t_west, t_south = lg.turn_from_agent(west.id, pose.yaw), lg.turn_from_agent(south.id, pose.yaw)
    assert t_west == pytest.approx(math.pi / 2, abs=0.2)
    assert t_south == pytest.approx(0.0, abs=0.2)
    assert d_west < d_south < d_west + 0.48 * (t_west - t_south)
    cfg = PolicyConfig(search={"turn_m_per_rad": m_per_rad})  # type: ignore[arg-type]
    eng = EvidenceEngine(cfg, PriorScorer())
    mem = EpisodeMemory()
    view = View(lg, SceneGraph(World().store), pose, 0)
    ranked = eng.rank("BS", Candidates(lg, "chair", [], mem, None), view, "chair", None, mem)
    assert ranked[0].id == (south.id if m_per_rad else west.id)
    spec = spec_from_mapping(
        {"agent": "cognav", "policy": {"search": {"turn_m_per_rad": m_per_rad}}}
    )
    opts = spec.prompt_options()  # type: ignore[attr-defined]
    text = describe_landmark(view, west.id, opts)
    assert (f"Turn: {round(math.degrees(t_west))}°" in text) == bool(m_per_rad)


def test_the_turn_to_a_landmark_follows_its_path_not_the_straight_line() -> None:
    """From the stem of the T, facing north: the chair's east leaf lies ahead-right as the
    crow flies, but its path goes up the stem first (straight ahead), so the turn to set off
    is small; facing south it is a half turn. The agent's own node needs no turn."""
    pose = Pose(3.0, 1.5, math.pi / 2)
    lg = _two_frontier_graph((pose.x, pose.y))
    east = max(lg.landmarks(), key=lambda lm: lm.xy[0])
    assert east.xy[0] > 4.5
    straight = abs(math.atan2(east.xy[1] - pose.y, east.xy[0] - pose.x) - pose.yaw)
    assert straight > 0.5
    assert lg.turn_from_agent(east.id, pose.yaw) < 0.3
    assert lg.turn_from_agent(east.id, -math.pi / 2) > math.pi - 0.3
    assert lg.turn_from_agent(0, pose.yaw) == 0.0
    start = lg.departure_xy(east.id)
    assert start is not None and math.hypot(start[0] - pose.x, start[1] - pose.y) >= 1.0
    assert lg.departure_xy(0) is None


@pytest.mark.parametrize("in_context", [False, True])
def test_contextual_search_counts_the_turn_only_with_turn_in_context(in_context: bool) -> None:
    """At the junction of the T facing north, with a desk (related to chairs) beyond the
    stem's south end: Contextual Search's best landmark is a half turn away. With
    ``turn_m_per_rad`` alone only Broad Search's ranking counts turns, and Contextual against
    Broad Search weighs what it weighs without them; with ``turn_in_context`` the
    Contextual value falls by ``distance_weight`` times the turn's metres."""
    w = World()
    w.see(DESK, "desk", FAR, n=2)
    pose = Pose(3.0, 3.5, math.pi / 2)
    v = w.view(pose)

    def values(search: dict[str, object]) -> tuple[float, float]:
        p = policy(search=search)
        p.decide(v, "chair", 0)  # sets the related categories
        cands = Candidates(graph(v), "chair", v.instances(), p.memory, None)
        _, why = p.evidence.context_beats_frontier(cands, v, "chair", p.memory)
        nums = [float(x) for x in re.findall(r"-?\d+\.\d+", why)]
        assert len(nums) == 2, why
        # "(value CS > BS)" when Contextual Search wins, else "(BS >= CS)"
        cs, bs = (nums[1], nums[0]) if ">=" in why else (nums[0], nums[1])
        return cs, bs

    cs0, bs0 = values({})
    cs1, bs1 = values({"turn_m_per_rad": 0.48, "turn_in_context": in_context})
    if in_context:
        assert cs1 < cs0 - 0.3 and bs1 < bs0
    else:
        assert (cs1, bs1) == (cs0, bs0)
