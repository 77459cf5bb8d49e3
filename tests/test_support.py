"""What lies beneath a detection (:mod:`cognav.mapping.support`) and the plausibility check it
feeds (``policy.hanging_share``): a patch of wall has the wall going on below it, an object
resting on the floor has the floor in front of its base, one behind a cabinet the cabinet."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import T_CHAIR as CHAIR
from conftest import T_FAR as FAR
from conftest import T_NEAR as NEAR
from test_policy import World, policy
from test_render import make_scene

from cognav.core.frames import GridFrame
from cognav.core.types import Camera, Detection, Pose
from cognav.mapping.instances import InstanceConfig, InstanceStore
from cognav.mapping.scene_graph import SceneGraph
from cognav.mapping.support import beneath_share
from cognav.reasoning.policy import RESTING_CATEGORIES
from cognav.reasoning.prompts import PromptBuilder, StaticMapView
from cognav.scenes.scene import Scene
from cognav.sim.render import Frame, prepare_scene, render

CAM = Camera(width=320, height=240)
ORIGIN = Pose(0.0, 0.0, 0.0)
FRAME = GridFrame(x0=-2.0, y0=-3.0, resolution=0.05, shape=(120, 140))
#: A wall across the view 3 m ahead, floor to ceiling.
WALL = ((3.1, 0.0), (0.2, 5.0), 0.0, 2.6, 0)
#: A 0.45 m high, 0.4 m wide box (a toilet) standing on the floor 2.2 m ahead, left of centre.
TOILET = ((2.2, 0.5), (0.4, 0.4), 0.0, 0.45, 1)
#: The same toilet, 0.75 m high, behind a 0.6 m cabinet 1.5 m ahead, right of centre.
TALL_TOILET = ((2.2, -0.6), (0.4, 0.4), 0.0, 0.75, 2)
CABINET = ((1.5, -0.6), (0.2, 0.8), 0.0, 0.6, 3)
#: Image columns (at 320 x 240) that see only the wall, floor to ceiling: 25-32 degrees left.
WALL_COLS = slice(40, 70)


def _scene() -> Scene:
    boxes = [WALL, TOILET, TALL_TOILET, CABINET]
    return make_scene(boxes, {1: "toilet", 2: "toilet", 3: "cabinet"}, FRAME)


@pytest.fixture(scope="module")
def frame() -> Frame:
    return render(prepare_scene(_scene()), ORIGIN, 0.0, CAM)


def _wall_patch(frame: Frame, rows: slice, cols: slice) -> np.ndarray:
    mask = np.zeros((CAM.height, CAM.width), bool)
    mask[rows, cols] = True
    assert (frame.instance_ids[mask] == 0).all() and (frame.depth[mask] > 2.8).all()
    return mask


def test_a_patch_of_wall_has_the_wall_going_on_beneath_it(frame: Frame) -> None:
    """A mask on the wall at chest height (what a hallucination on structure looks like)."""
    col = WALL_COLS
    mask = _wall_patch(frame, slice(int(CAM.cy) - 30, int(CAM.cy)), col)
    assert beneath_share(mask, frame.depth, CAM, ORIGIN, 0.0) == pytest.approx(1.0)
    # the same with the camera pitched down a little: still a wall going on down
    tilted = render(prepare_scene(_scene()), ORIGIN, -math.radians(10), CAM)
    mask_t = np.zeros_like(mask)
    mask_t[int(CAM.cy) - 60 : int(CAM.cy) - 30, col] = True
    assert (tilted.instance_ids[mask_t] == 0).all()
    assert beneath_share(mask_t, tilted.depth, CAM, ORIGIN, -math.radians(10)) == 1.0


def test_an_object_on_the_floor_and_one_behind_a_cabinet_do_not_hang(frame: Frame) -> None:
    toilet = frame.instance_ids == 1
    assert toilet.sum() > 200
    assert beneath_share(toilet, frame.depth, CAM, ORIGIN, 0.0) == 0.0  # the floor in front
    hidden = frame.instance_ids == 2  # only its top shows above the cabinet
    assert hidden.sum() > 50
    assert beneath_share(hidden, frame.depth, CAM, ORIGIN, 0.0) == 0.0  # the cabinet's face


def test_a_patch_at_the_foot_of_the_wall_meets_the_floor(frame: Frame) -> None:
    """The test's known limit: a patch whose lower edge is the wall's base has the floor
    beneath it, as an object would."""
    base = math.floor(CAM.cy + CAM.fy * CAM.height_m / 3.0) - 1  # the wall face is at x = 3
    col = WALL_COLS
    mask = _wall_patch(frame, slice(base - 20, base + 1), col)
    assert beneath_share(mask, frame.depth, CAM, ORIGIN, 0.0) == 0.0


def test_too_little_of_the_lower_edge_to_judge_says_nothing(frame: Frame) -> None:
    empty = np.zeros((CAM.height, CAM.width), bool)
    assert beneath_share(empty, frame.depth, CAM, ORIGIN, 0.0) is None
    low = empty.copy()
    low[CAM.height - 4 :, 10:60] = True  # cut off by the image's lower border
    assert beneath_share(low, frame.depth, CAM, ORIGIN, 0.0) is None
    thin = empty.copy()
    thin[100:110, int(CAM.cx) + 30 : int(CAM.cx) + 33] = True  # three columns
    assert beneath_share(thin, frame.depth, CAM, ORIGIN, 0.0) is None
    blind = np.zeros_like(frame.depth)  # no depth reading anywhere
    patch = _wall_patch(frame, slice(90, 110), WALL_COLS)
    assert beneath_share(patch, blind, CAM, ORIGIN, 0.0) is None
    with pytest.raises(ValueError, match="must match the camera"):
        beneath_share(empty[:10], frame.depth, CAM, ORIGIN, 0.0)


def test_the_store_judges_only_the_labels_asked_for(frame: Frame) -> None:
    """Fused detections carry the judgement in their sighting when their label is asked
    for, ``None`` otherwise; :meth:`MapInstance.hanging` counts them per label."""
    patch = _wall_patch(frame, slice(90, 120), WALL_COLS)
    toilet = frame.instance_ids == 1
    dets = [Detection(patch, "toilet", 0.9), Detection(toilet, "toilet", 0.9)]
    for asked in ((), ("toilet",)):
        store = InstanceStore(InstanceConfig(merge_every=0, min_score=0.5))
        ids = store.integrate(dets, frame.depth, CAM, ORIGIN, 0.0, 0, beneath=asked)
        assert len(ids) == 2
        judged = sorted(
            (s.beneath for i in ids for s in store[i].sightings), key=lambda b: b or 0.0
        )
        if asked:
            assert judged == [0.0, 1.0]
            hanging = {store[i].hanging("toilet") for i in ids}
            assert hanging == {(0, 1), (1, 1)}
        else:
            assert judged == [None, None]
            assert {store[i].hanging("toilet") for i in ids} == {(0, 0)}


# ------------------------------------------------------------------------ the policy


def _chair(beneath: list[float | None]) -> tuple[World, int]:
    """The T map's chair seen from FAR and NEAR (two views, confirmable), its sightings'
    lower edges judged as given."""
    w = World()
    chair = w.see(CHAIR, "chair", FAR, n=2)
    w.see(CHAIR, "chair", NEAR, n=len(beneath) - 2)
    inst = w.store[chair]
    inst.sightings = [replace(s, beneath=b) for s, b in zip(inst.sightings, beneath, strict=True)]
    return w, chair


@pytest.mark.parametrize(
    ("beneath", "hangs"),
    [
        ([1.0, 1.0, 0.9, 1.0], True),
        ([1.0, 0.0, 1.0, 0.0], True),  # half of them, at hanging_share 0.5
        ([1.0, 0.0, 0.0, 0.0], False),
        ([1.0, None, None, None], False),  # one judged: too few to say
        ([None, None, None, None], False),
    ],
)
def test_a_hanging_chair_is_no_candidate(beneath: list[float | None], hangs: bool) -> None:
    w, chair = _chair(beneath)
    p = policy(hanging_share=0.5)
    d = p.decide(w.view(NEAR), "chair", 20)
    if hangs:
        assert d.state in ("BS", "CS") and d.instance is None, d.reason
    else:
        assert d.state == "TC" and d.instance == chair, d.reason
    off = policy(hanging_share=0.0)  # off: the judgements are not weighed
    assert off.decide(w.view(NEAR), "chair", 20).state == "TC"


def test_a_candidate_found_hanging_is_refuted_with_the_reason() -> None:
    w, chair = _chair([0.0, None, None, None])
    p = policy(hanging_share=0.5, confirm_detections=10)  # not confirmable: verification
    d = p.decide(w.view(NEAR), "chair", 20)
    assert d.instance == chair and d.state in ("OT", "CV"), d.reason
    inst = w.store[chair]
    inst.sightings = [replace(s, beneath=1.0) for s in inst.sightings]
    p.memory.verifying = chair
    d2 = p.decide(w.view(NEAR), "chair", 30)
    assert chair in p.memory.refuted, d2.reason
    assert "in 4 of 4 views the surface goes on beneath it" in d2.reason


def test_screens_may_hang_on_walls() -> None:
    assert "tv_monitor" not in RESTING_CATEGORIES
    assert {"chair", "sofa", "bed", "toilet", "plant"} == RESTING_CATEGORIES
    w = World()
    tv = w.see(CHAIR + np.array([0.0, 0.0, 1.0]), "tv_monitor", FAR, n=2)
    w.see(CHAIR + np.array([0.0, 0.0, 1.0]), "tv_monitor", NEAR, n=2)
    inst = w.store[tv]
    inst.sightings = [replace(s, beneath=1.0) for s in inst.sightings]
    assert not policy(hanging_share=0.5).evidence.hangs(inst, "tv_monitor")


def test_the_prompt_shows_the_judgements_the_policy_weighs() -> None:
    w, _ = _chair([1.0, 0.0, 1.0, None])
    view = StaticMapView(None, SceneGraph(w.store), NEAR, step=20)
    msgs = PromptBuilder().state_prompt(view, "chair", "CV", [], {"CV": []})
    assert "the surface goes on beneath it in 2 of 3 views" in msgs[1]["content"]
    plain, _ = _chair([None, None, None, None])
    view = StaticMapView(None, SceneGraph(plain.store), NEAR, step=20)
    msgs = PromptBuilder().state_prompt(view, "chair", "CV", [], {"CV": []})
    assert "goes on beneath" not in msgs[1]["content"]


# ------------------------------------------------------------------------- the agent


def test_the_agent_asks_for_judgements_of_its_target_only_when_hanging_share_is_on() -> None:
    """On a generated house with perfect labels: with ``hanging_share`` the target's
    detections get judged (and nothing else's); without it none is."""
    from test_cognav_agent import CAMERA, _run

    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.scenes.procedural import generate_house
    from cognav.sim.env import SimConfig, Simulator
    from cognav.sim.episodes import sample_episodes

    scene = generate_house(2)
    sim = Simulator(scene, SimConfig(camera=CAMERA, max_steps=120))
    eps = sample_episodes(scene, 6, seed=2)
    ep = next(e for e in eps if e.object_category in RESTING_CATEGORIES)
    for on in (False, True):
        options = {"detector": {"kind": "gt"}, "policy": {"hanging_share": 0.5 if on else 0.0}}
        agent = _run(sim, "cognav", ep, options).agent
        assert isinstance(agent, CogNavAgent)
        sightings = [s for i in agent.map.instances() for s in i.sightings]
        mine = [s for s in sightings if s.label == ep.object_category]
        assert mine, "the target was mapped"
        assert any(s.beneath is not None for s in mine) == on
        assert all(s.beneath is None for s in sightings if s.label != ep.object_category)
    # context_hanging: every label that stands on the floor is judged, and only those
    from cognav.scenes.categories import RESTING_CONTEXT

    options = {"detector": {"kind": "gt"}, "policy": {"context_hanging": True}}
    agent = _run(sim, "cognav", ep, options).agent
    assert isinstance(agent, CogNavAgent)
    sightings = [s for i in agent.map.instances() for s in i.sightings]
    judged = {s.label for s in sightings if s.beneath is not None}
    assert ep.object_category in judged
    assert judged <= RESTING_CATEGORIES | RESTING_CONTEXT


def test_fbe_can_ignore_hanging_detections_too(frame: Frame) -> None:
    """The baseline gets the same judgement (``fbe.reject_hanging``), per frame: a toilet
    painted on the wall is ignored, the toilet on the floor is not."""
    from cognav.agents.fbe import FBEAgent, FBEConfig
    from cognav.core.types import EpisodeInfo, Observation

    class Fixed:
        def __init__(self, dets: list[Detection]) -> None:
            self.dets = dets

        def detect(self, observation: Observation) -> list[Detection]:
            return self.dets

        def reset(self, seed: int) -> None:
            return None

    patch = _wall_patch(frame, slice(90, 120), WALL_COLS)
    obs = Observation(frame.rgb, frame.depth, ORIGIN, 0.0, False, 0, camera=CAM)
    wall = [Detection(patch, "toilet", 0.95)]
    floor = [Detection(frame.instance_ids == 1, "toilet", 0.95)]
    info = EpisodeInfo("e", "support", "toilet")
    for reject in (False, True):
        agent = FBEAgent(Fixed(wall), FBEConfig(reject_hanging=reject))
        agent.reset(info)
        agent.map.reset(ORIGIN)
        assert (agent._first_target_detection(wall, obs) is None) == reject
        assert agent._first_target_detection(floor, obs) is not None


def test_a_hanging_related_object_leads_no_contextual_search_with_context_hanging() -> None:
    """A desk (it stands on the floor) whose detections hang on a wall leads Contextual
    Search for a chair only while ``context_hanging`` is off; a desk whose detections do
    not hang leads it either way."""
    from conftest import T_DESK
    from test_policy import facing

    from cognav.scenes.categories import RESTING_CONTEXT

    assert "desk" in RESTING_CONTEXT and "sink" not in RESTING_CONTEXT
    for hang, led_when_on in ((1.0, False), (0.0, True)):
        w = World()
        desk = w.see(T_DESK, "desk", FAR, n=2)
        inst = w.store[desk]
        inst.sightings = [replace(s, beneath=hang) for s in inst.sightings]
        v = w.view(FAR)
        off = policy().decide(v, "chair", 0)
        assert off.state == "CS" and set(off.candidates["CS"]) == facing(v, desk), off.reason
        on = policy(context_hanging=True).decide(v, "chair", 0)
        assert (on.state == "CS") == led_when_on, on.reason
        assert bool(on.candidates["CS"]) == led_when_on


def test_the_landmark_prompt_shows_a_judged_related_object() -> None:
    from conftest import T_DESK
    from test_policy import facing

    w = World()
    desk = w.see(T_DESK, "desk", FAR, n=2)
    v = w.view(FAR)
    lm = sorted(facing(v, desk))[0]
    plain = PromptBuilder().state_prompt(v, "chair", "CS", [lm], {"CS": [lm]})
    assert "goes on beneath" not in plain[1]["content"]
    inst = w.store[desk]
    judged = zip(inst.sightings, (1.0, 0.0), strict=True)
    inst.sightings = [replace(s, beneath=b) for s, b in judged]
    msgs = PromptBuilder().state_prompt(v, "chair", "CS", [lm], {"CS": [lm]})
    assert "[the surface goes on beneath it in 1 of 2 views]" in msgs[1]["content"]
