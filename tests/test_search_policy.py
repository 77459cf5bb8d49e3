"""The search refinements of the evidence engine (:class:`cognav.reasoning.policy.
SearchConfig`) on a small hand-made house: a 9 m corridor with unexplored space beyond both
ends. The agent stands 4 m from the west end and 5 m from the east end, so nearest-frontier
Broad Search goes west; what lies beyond the ends decides the refinements."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pytest
from conftest import box_points, rect_cells

from cognav.core.frames import GridFrame
from cognav.core.types import Pose
from cognav.mapping.instances import InstanceConfig, InstanceStore
from cognav.mapping.landmarks import Landmark, LandmarkGraph, build_landmark_graph
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap
from cognav.mapping.scene_graph import SceneGraph
from cognav.reasoning.commonsense import PriorScorer
from cognav.reasoning.policy import (
    DEFAULT_HEIGHT_LIMITS,
    Candidates,
    CognitivePolicy,
    PolicyConfig,
    SearchConfig,
    beyond_scores,
    room_score,
)
from cognav.reasoning.prompts import PromptBuilder
from cognav.reasoning.prompts import StaticMapView as View
from cognav.reasoning.side_view import side_view_point

FRAME = GridFrame(0.0, 0.0, 0.05, (220, 220))
CORRIDOR = rect_cells(FRAME, 0.5, 9.5, 3.0, 4.0)
WEST = np.nonzero(rect_cells(FRAME, 0.3, 0.45, 3.0, 4.0))
EAST = np.nonzero(rect_cells(FRAME, 9.55, 9.7, 3.0, 4.0))
NORTH = np.nonzero(rect_cells(FRAME, 2.8, 3.2, 4.05, 4.2))
AGENT = Pose(4.5, 3.5, 0.0)


def view(
    store: InstanceStore | None = None,
    rooms: dict[str, str] | None = None,
    agent: Pose = AGENT,
    visited: npt.NDArray[np.float64] | None = None,
    north_door: bool = False,
) -> View:
    """The corridor's landmark graph from ``agent``; ``rooms``: "west"/"east" -> the room
    type of the landmarks at that end (the middle stays untyped); ``north_door``: a third
    frontier on the corridor's north side at x 2.8-3.2 m."""
    store = store or InstanceStore(InstanceConfig(merge_every=0))
    cells = {i.id: i.footprint_cells(FRAME) for i in store}
    lg = build_landmark_graph(
        CORRIDOR,
        FRAME,
        (agent.x, agent.y),
        cells,
        frontiers=[(1, WEST[0], WEST[1]), (2, EAST[0], EAST[1])]
        + ([(3, NORTH[0], NORTH[1])] if north_door else []),
        visited=np.array([[agent.x, agent.y]], dtype=np.float64) if visited is None else visited,
        step=0,
    )
    for lm in lg.landmarks():
        side = "west" if lm.xy[0] < 2.0 else ("east" if lm.xy[0] > 7.0 else None)
        if rooms and side in rooms:
            lg.set_room_type(lm.id, rooms[side])
    return View(lg, SceneGraph(store), agent, 0)


def graph(v: View) -> LandmarkGraph:
    assert v.landmarks is not None
    return v.landmarks


def side(v: View, lm_id: int | None) -> str:
    assert lm_id is not None
    x = graph(v).node(lm_id).xy[0]
    return "west" if x < 4.5 else "east"


def policy(states: tuple[str, ...] | None = None, **search: object) -> CognitivePolicy:
    """The evidence engine with the prior scorer; ``states``: the enabled states."""
    extra = {} if states is None else {"enabled_states": states}
    cfg = PolicyConfig(search=SearchConfig(**search), **extra)  # type: ignore[arg-type]
    return CognitivePolicy(cfg, scorer=PriorScorer())


#: Without Contextual Search, so that Broad Search decides (a likely room or a related
#: object would otherwise make the landmark a CS candidate).
NO_CS = ("BS", "OT", "CV", "TC")


def sees(store: InstanceStore, points: npt.NDArray[np.float64], label: str) -> int:
    iid = store.add_points(points, label, 0.9, AGENT, 0)
    assert iid is not None
    return iid


def test_the_corridor_has_a_frontier_landmark_at_each_end() -> None:
    v = view()
    fronts = [lm for lm in graph(v).landmarks() if lm.is_frontier]
    assert {side(v, lm.id) for lm in fronts} == {"west", "east"}
    d = graph(v).distances_from_agent()
    west = min(d[lm.id] for lm in fronts if side(v, lm.id) == "west")
    east = min(d[lm.id] for lm in fronts if side(v, lm.id) == "east")
    assert west < east  # the west end is the nearest frontier


def test_broad_search_goes_first_to_the_frontier_beyond_which_the_targets_room_lies() -> None:
    """The toilet's room (a bathroom) lies beyond the second-nearest frontier: with
    ``beyond`` the commonsense ordering goes there first; nearest-frontier goes west."""
    v = view(rooms={"west": "living_room", "east": "bathroom"})
    off = policy(NO_CS).decide(v, "toilet", 10)
    on = policy(NO_CS, beyond=True).decide(v, "toilet", 10)
    assert off.state == on.state == "BS"
    assert side(v, off.landmark) == "west"
    assert side(v, on.landmark) == "east"
    # a chair is as likely in either room type's neighbourhood: the nearer end stays first
    v2 = view(rooms={"west": "dining_room", "east": "office"})
    assert side(v2, policy(NO_CS, beyond=True).decide(v2, "chair", 10).landmark) == "west"


def test_broad_search_goes_towards_objects_related_to_the_target() -> None:
    store = InstanceStore(InstanceConfig(merge_every=0))
    sees(store, box_points((8.8, 4.15, 0.0), (9.3, 4.5, 0.9)), "sink")  # by the east end
    sees(store, box_points((0.8, 4.15, 0.0), (1.6, 4.6, 0.5)), "bed")  # by the west end
    v = view(store)
    assert side(v, policy(NO_CS).decide(v, "toilet", 10).landmark) == "west"
    d = policy(NO_CS, beyond=True).decide(v, "toilet", 10)
    assert d.state == "BS" and side(v, d.landmark) == "east"


def test_beyond_scores_add_room_likelihood_and_related_objects() -> None:
    search = SearchConfig(beyond=True)
    probs = PriorScorer().room_likelihoods("toilet")
    assert room_score("bathroom", probs, 1.0) == pytest.approx(1.0)
    assert room_score(None, probs, 1.0) == 0.0 and room_score("kitchen", {}, 1.0) == 0.0
    v = view(rooms={"west": "living_room", "east": "bathroom"})
    lms: list[Landmark] = [lm for lm in graph(v).landmarks() if lm.is_frontier]
    scores = beyond_scores(lms, [], "toilet", probs, PriorScorer(), search)
    by_side = {side(v, i): s for i, s in scores.items()}
    assert by_side["east"] == pytest.approx(0.5) and by_side["west"] < 0.0


def test_contextual_search_orders_likely_rooms_by_their_likelihood() -> None:
    """Both ends are rooms likely to hold a tv (bedroom, living room); with ``room_order``
    the likelier living room goes first although it is farther."""
    v = view(rooms={"west": "bedroom", "east": "living_room"})
    off = policy().decide(v, "tv_monitor", 10)
    on = policy(room_order=True).decide(v, "tv_monitor", 10)
    assert off.state == on.state == "CS"
    assert side(v, off.landmark) == "west" and side(v, on.landmark) == "east"


def test_verification_goes_to_the_cheapest_novel_view() -> None:
    """A chair above the corridor seen once from the south-east (60 degrees below the
    horizontal); the agent stands 3 m from the east end, 6 m from the west end. Both ends
    see the chair at least 45 degrees from that sighting; the west end more so. The
    most-novel rule goes west; ``cheap_views`` goes to the nearer east end."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    store.add_points(chair, "chair", 0.9, Pose(5.46, 3.5, 0.0), 0)
    agent = Pose(6.5, 3.5, 0.0)
    v = view(store, agent=agent)
    ends = {side(v, lm.id): lm for lm in graph(v).landmarks() if lm.is_frontier}
    picks = {}
    for cheap in (False, True):
        pol = policy(cheap_views=cheap)
        pol.evidence.prepare("chair", pol.memory)
        cand = pol.evidence.candidate(v.instances(), "chair", pol.memory)
        assert cand is not None
        cands = Candidates(graph(v), "chair", v.instances(), pol.memory, cand)
        cands.by_state["CV"] = [ends["west"], ends["east"]]
        ranked = pol.evidence.rank("CV", cands, v, "chair", cand, pol.memory)
        picks[cheap] = side(v, ranked[0].id)
    assert picks == {False: "west", True: "east"}


def test_a_candidate_without_unexplored_views_is_looked_at_up_close_before_refuting() -> None:
    """The whole corridor has been walked (every landmark explored), a chair was seen once:
    near it, plain verification refutes it for want of an unexplored view; ``close_look``
    approaches it first and refutes it only from within 0.75 m of its footprint."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    iid = store.add_points(chair, "chair", 0.9, Pose(4.0, 3.5, 0.0), 0)
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    far = view(store, agent=Pose(4.0, 3.5, 0.0), visited=walked)
    assert all(lm.explored for lm in graph(far).landmarks())
    plain = policy(close_look=False).decide(far, "chair", 10)
    assert plain.state != "CV" and plain.instance is None  # refuted
    pol = policy(close_look=True)
    d = pol.decide(far, "chair", 10)
    assert d.state == "CV" and d.instance == iid and d.goal_is_instance
    assert "up close" in d.reason
    close = view(store, agent=Pose(4.9, 3.6, 0.0), visited=walked)
    d2 = pol.decide(close, "chair", 20)
    assert d2.state != "CV" and iid in pol.memory.refuted


def test_a_close_look_the_planner_ended_short_is_not_asked_for_again() -> None:
    """The close look's goal is reached where the planner stops (its nearest reachable
    cells), here 1.2 m from the chair, farther than ``close_look_m``: with
    ``close_look_once`` the next decision goes on (refutes it, no side views) rather than
    asking for the same close look again; without it, it asks again."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    iid = store.add_points(chair, "chair", 0.9, Pose(4.0, 3.5, 0.0), 0)
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    far = view(store, agent=Pose(4.0, 3.5, 0.0), visited=walked)
    short = view(store, agent=Pose(3.6, 3.5, 0.0), visited=walked)  # 1.2 m off the chair
    picks = {}
    for once in (True, False):
        pol = policy(side_views=0, close_look_once=once)
        d = pol.decide(far, "chair", 10)
        assert d.state == "CV" and d.goal_is_instance and "up close" in d.reason
        pol.goal_done(d)  # the planner reports its stop region reached
        picks[once] = pol.decide(short, "chair", 11)
    assert picks[True].state != "CV" and f"chair#{iid}" in picks[True].reason
    assert picks[False].state == "CV" and "up close" in picks[False].reason


@pytest.mark.parametrize("patience", [0, 2])
def test_a_close_look_that_gets_no_nearer_ends_with_close_look_patience(patience: int) -> None:
    """The close look's approach makes no progress (the agent stays 0.8 m from the chair,
    beyond ``close_look_m``, decision after decision, the planner neither arriving nor
    stalling): with ``close_look_patience`` 2 the third decision finds it over and refutes
    the chair (no side views); with 0 the close look goes on."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    iid = store.add_points(chair, "chair", 0.9, Pose(4.0, 3.5, 0.0), 0)
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    near = view(store, agent=Pose(4.0, 3.5, 0.0), visited=walked)
    pol = policy(side_views=0, close_look_patience=patience)
    states = []
    for step in (10, 20, 30, 40):
        d = pol.decide(near, "chair", step)
        states.append((d.state, d.instance if d.goal_is_instance else None))
    looking = ("CV", iid)
    if patience == 0:
        assert states == [looking] * 4
    else:
        assert states[:2] == [looking] * 2 and looking not in states[2:]
        assert iid in pol.memory.close_done and iid in pol.memory.refuted


def test_the_landmark_prompt_shows_the_search_scores_only_when_given() -> None:
    v = view(rooms={"west": "living_room", "east": "bathroom"})
    ids = [lm.id for lm in graph(v).landmarks() if lm.is_frontier]
    pb = PromptBuilder()
    plain, _, offered = pb.landmark_query(v, "toilet", "BS", ids, [])
    again, _, _ = pb.landmark_query(v, "toilet", "BS", ids, [], scores={})
    assert plain == again  # no scores: the same prompt, word for word
    text = " ".join(m["content"] for m in plain)
    assert "Target score" not in text
    scores = {i: 0.5 if side(v, i) == "east" else -0.4 for i in ids}
    msgs, _, offered2 = pb.landmark_query(v, "toilet", "BS", ids, [], scores=scores)
    assert offered2 == offered
    user = msgs[1]["content"]
    assert "Target score: 0.50" in user and "Target score: -0.40" in user
    assert "Target score" in msgs[0]["content"]  # the legend explains it


def test_a_related_object_leads_contextual_search_once_with_context_once() -> None:
    """A sink (related to a toilet) stands mid-corridor: Contextual Search goes to a landmark
    facing it. Once that goal is reached, plain CS picks another landmark facing the same
    sink; with ``context_once`` the sink no longer leads CS and the agent searches broadly."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    sink = sees(store, box_points((4.3, 4.15, 0.0), (4.9, 4.6, 0.9)), "sink")
    v = view(store)
    for once, then in ((False, "CS"), (True, "BS")):
        pol = policy(context_once=once, context_vs_frontier=False)
        d = pol.decide(v, "toilet", 10)
        assert d.state == "CS" and graph(v).node(d.landmark or 0).target == sink
        pol.goal_done(d)
        d2 = pol.decide(v, "toilet", 11)
        assert d2.state == then
        if then == "CS":
            assert graph(v).node(d2.landmark or 0).target == sink
        assert (sink in pol.memory.context_done) is once


def test_context_fresh_drops_explored_landmarks_facing_related_objects() -> None:
    """The whole corridor has been walked: every landmark facing the sink is explored. Plain
    CS still goes to one of them; with ``context_fresh`` none is a CS candidate."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    sees(store, box_points((4.3, 4.15, 0.0), (4.9, 4.6, 0.9)), "sink")
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    v = view(store, visited=walked)
    assert policy().decide(v, "toilet", 10).state == "CS"
    d = policy(context_fresh=True).decide(v, "toilet", 10)
    assert d.state == "BS"


@pytest.mark.parametrize("label, vs_state", [("mirror", "BS"), ("sink", "CS")])
def test_context_vs_frontier_weighs_relatedness_against_the_detour(
    label: str, vs_state: str
) -> None:
    """The agent stands 1 m from the west end's frontier landmark; an object related to a
    toilet stands at the east end, its landmark 5.5 m away. Plain CS goes east for any
    related object; with ``context_vs_frontier`` (0.3 per metre) a weakly related mirror
    (relatedness 0.70) is not worth the detour and the west frontier is, a sink (1.49) is."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    sees(store, box_points((9.0, 4.15, 0.0), (9.4, 4.6, 0.9)), label)
    agent = Pose(2.0, 3.5, 0.0)
    v = view(store, agent=agent)

    def pol(on: bool) -> CognitivePolicy:
        cfg = PolicyConfig(search=SearchConfig(context_vs_frontier=on), distance_weight=0.3)
        return CognitivePolicy(cfg, scorer=PriorScorer())

    plain = pol(False).decide(v, "toilet", 10)
    assert plain.state == "CS" and side(v, plain.landmark) == "east"
    d = pol(True).decide(v, "toilet", 10)
    assert d.state == vs_state
    assert side(v, d.landmark) == ("west" if vs_state == "BS" else "east")
    if vs_state == "BS":
        assert "a frontier is worth more" in d.reason


def test_commit_keeps_the_search_goal_while_the_agent_gets_closer() -> None:
    """The agent chose the west end (4 m against 5 m) and walked 1 m towards it; a door to
    the north then opened a frontier 0.6 m away. Without ``commit`` the next decision turns
    to the door; with it the agent keeps its west goal (a landmark within 1 m of the goal
    point, now 1 m nearer) until it is reached or given up, and then chooses afresh."""
    here = Pose(3.5, 3.5, 0.0)
    for on in (False, True):
        pol = policy(NO_CS, commit=on)
        first = pol.decide(view(), "toilet", 10)
        assert first.state == "BS" and side(view(), first.landmark) == "west"
        assert first.goal_xy is not None and first.goal_xy[0] < 1.5
        start = np.array([[AGENT.x, AGENT.y]], dtype=np.float64)
        v = view(agent=here, north_door=True, visited=start)
        d = pol.decide(v, "toilet", 20)
        assert d.state == "BS" and d.goal_xy is not None
        kept = abs(d.goal_xy[0] - first.goal_xy[0]) <= 1.0
        assert kept is on
        if on:
            assert d.reason.startswith("keep the current goal")
            pol.goal_done(d, reached=False)  # given up: the next decision is free again
            d2 = pol.decide(v, "toilet", 21)
            assert d2.goal_xy is not None and d2.goal_xy[0] > 2.0
        else:
            assert 2.0 < d.goal_xy[0] < 4.0  # a landmark at the door


def test_commit_gives_up_a_goal_the_agent_gets_no_nearer_to() -> None:
    """The agent chose the west end and then drifted 2 m east (the planner circled, say):
    the kept goal is no nearer. It is kept for one more decision (``commit_patience`` 2);
    no nearer at the second, it is given up: the decision goes east (now 3 m against 6 m),
    and the west end is no Broad Search candidate any more."""
    pol = policy(NO_CS, commit=True)
    first = pol.decide(view(), "toilet", 10)
    assert side(view(), first.landmark) == "west"
    v = view(agent=Pose(6.5, 3.5, 0.0))
    d = pol.decide(v, "toilet", 20)
    assert d.goal_xy is not None and d.goal_xy[0] < 2.0  # one miss: kept
    assert d.reason.startswith("keep the current goal")
    d2 = pol.decide(v, "toilet", 30)
    assert d2.goal_xy is not None and d2.goal_xy[0] > 7.0
    assert not d2.reason.startswith("keep the current goal")
    assert all(graph(v).node(i).xy[0] > 4.5 for i in d2.candidates["BS"])
    # without commit the drift turns the agent east at once and the west end stays a candidate
    plain = policy(NO_CS, commit=False)
    plain.decide(view(), "toilet", 10)
    d3 = plain.decide(v, "toilet", 20)
    assert d3.goal_xy is not None and d3.goal_xy[0] > 7.0
    assert any(graph(v).node(i).xy[0] < 2.0 for i in d3.candidates["BS"])


def test_commit_gives_way_to_a_candidate_of_the_target() -> None:
    """A toilet is mapped after the agent chose its west goal: Observe Target interrupts
    the kept search goal at once."""
    pol = policy(NO_CS, commit=True)
    first = pol.decide(view(), "toilet", 10)
    assert first.state == "BS"
    store = InstanceStore(InstanceConfig(merge_every=0))
    for _ in range(3):
        sees(store, box_points((8.6, 4.15, 0.0), (9.1, 4.6, 0.45)), "toilet")
    d = pol.decide(view(store), "toilet", 20)
    assert d.state in ("OT", "CV", "TC")


class _Recorder:
    """An LLM client that answers BS, then the first landmark offered, and keeps the
    messages it was sent."""

    def __init__(self) -> None:
        self.sent: list[list[dict[str, str]]] = []

    def chat_json(
        self, messages: list[dict[str, str]], schema: dict[str, object]
    ) -> dict[str, object]:
        self.sent.append(list(messages))
        if "landmark" in str(schema.get("properties", {})):
            enum = schema["properties"]["landmark"]["enum"]  # type: ignore[index]
            return {"landmark": enum[0], "reason": "first"}
        return {"state": "BS", "reason": "search"}


def test_the_landmark_prompt_marks_the_committed_goal_for_the_llm_engine() -> None:
    """With ``commit`` the ``llm`` engine's landmark prompt marks the landmark at the current
    search goal (``Current goal: yes``, explained in the legend); without it, or before any
    goal, no line carries the mark."""
    here = Pose(3.5, 3.5, 0.0)
    for on in (False, True):
        client = _Recorder()
        cfg = PolicyConfig(engine="llm", enabled_states=NO_CS, search=SearchConfig(commit=on))  # type: ignore[arg-type]
        pol = CognitivePolicy(cfg, scorer=PriorScorer(), client=client, prompts=PromptBuilder())
        pol.decide(view(), "toilet", 10)
        first_prompt = " ".join(m["content"] for m in client.sent[-1])
        assert "Current goal" not in first_prompt
        start = np.array([[AGENT.x, AGENT.y]], dtype=np.float64)
        pol.decide(view(agent=here, north_door=True, visited=start), "toilet", 20)
        user = client.sent[-1][1]["content"]
        system = client.sent[-1][0]["content"]
        assert ("Current goal: yes" in user) is on
        assert ("Current goal:" in system) is on
        if on:
            marked = [line for line in user.splitlines() if "Current goal: yes" in line]
            assert len(marked) == 1


def test_a_glimpse_of_the_target_draws_broad_search_to_look_closer() -> None:
    """A weak toilet detection (too weak for the map) came from the east end: with
    ``glimpse`` Broad Search goes to the landmark nearest it instead of the nearer west end;
    once that goal is reached the glimpse is spent and the search goes west again. Without
    ``glimpse`` the policy ignores it."""
    v = view()
    off = policy(NO_CS, commit=False, glimpse=False)
    off.note_glimpse((9.3, 3.5), 0.6)
    assert side(v, off.decide(v, "toilet", 10).landmark) == "west"
    on = policy(NO_CS, commit=False, glimpse=True)
    on.note_glimpse((9.3, 3.5), 0.6)
    d = on.decide(v, "toilet", 10)
    assert d.state == "BS" and side(v, d.landmark) == "east"
    assert d.reason.startswith("look closer at a glimpse of the target (score 0.60)")
    on.goal_done(d)
    assert on.memory.glimpse is None
    assert side(v, on.decide(v, "toilet", 11).landmark) == "west"
    # a glimpse far from every landmark leads nowhere yet, and waits
    far = policy(NO_CS, commit=False, glimpse=True)
    far.note_glimpse((4.5, 9.0), 0.6)
    assert side(v, far.decide(v, "toilet", 10).landmark) == "west"
    assert far.memory.glimpse is not None


def test_the_landmark_prompt_marks_a_glimpse_for_the_llm_engine() -> None:
    """With ``glimpse`` the ``llm`` engine's landmark prompt marks the frontier landmark
    nearest a weak detection of the target (``Weak target detection nearby``, explained in
    the legend); without a glimpse no line carries the mark."""
    for noted in (False, True):
        client = _Recorder()
        cfg = PolicyConfig(
            engine="llm",
            enabled_states=NO_CS,  # type: ignore[arg-type]
            search=SearchConfig(commit=False, glimpse=True),
        )
        pol = CognitivePolicy(cfg, scorer=PriorScorer(), client=client, prompts=PromptBuilder())
        if noted:
            pol.note_glimpse((9.3, 3.5), 0.6)
        pol.decide(view(), "toilet", 10)
        system, user = client.sent[-1][0]["content"], client.sent[-1][1]["content"]
        assert ("Weak target detection nearby: score 0.60" in user) is noted
        assert ("Weak target detection nearby:" in system) is noted
        if noted:
            marked = [ln for ln in user.splitlines() if "Weak target detection nearby" in ln]
            assert len(marked) == 1


@dataclass(frozen=True)
class OccupancyView(View):
    """A static view that also shows an occupancy map (as the cognitive map does)."""

    occupancy: OccupancyMap | None = None


def corridor_occupancy(obstacles: npt.NDArray[np.bool_]) -> OccupancyMap:
    """The corridor explored and free in an occupancy map over ``FRAME``, with ``obstacles``."""
    occ = OccupancyMap(OccupancyConfig(size=FRAME.shape[0], resolution=FRAME.resolution))
    half = FRAME.shape[0] * FRAME.resolution / 2.0
    occ.reset(Pose(half, half, 0.0))
    assert occ.frame == FRAME
    occ.explored[...] = CORRIDOR | obstacles
    occ.obstacle[...] = obstacles
    return occ


def test_a_candidate_without_unexplored_views_is_seen_from_a_new_side_before_refuting() -> None:
    """The chair of the close-look test, seen once from (4.0, 3.5): standing beside it, plain
    verification refutes it; with ``side_views`` the agent goes first to a free point
    1.2-2.5 m from it at a bearing at least 45 degrees from where it was seen (down the
    corridor's east end), keeps that goal while under way, and refutes the chair only when
    the side view it was given is spent."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    iid = store.add_points(chair, "chair", 0.9, Pose(4.0, 3.5, 0.0), 0)
    inst = store.get(iid)
    assert inst is not None
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    occ = corridor_occupancy(rect_cells(FRAME, 4.8, 5.2, 4.1, 4.5))
    base = view(store, agent=Pose(4.9, 3.6, 0.0), visited=walked)
    close = OccupancyView(base.landmarks, base.scene_graph, base.agent_pose, 0, occ)

    plain = policy(side_views=0).decide(close, "chair", 10)
    assert plain.state != "CV"  # refuted: no unexplored view, already up close

    pol = policy(side_views=1)
    d = pol.decide(close, "chair", 10)
    assert d.state == "CV" and d.instance == iid and not d.goal_is_instance
    assert "another side" in d.reason and d.goal_xy is not None
    gx, gy = d.goal_xy
    cx, cy = float(inst.centroid[0]), float(inst.centroid[1])
    seen = np.arctan2(3.5 - cy, 4.0 - cx)
    bearing = np.arctan2(gy - cy, gx - cx)
    assert abs(np.remainder(bearing - seen + np.pi, 2 * np.pi) - np.pi) >= np.radians(45.0)
    foot = inst.footprint_xy()
    assert 1.2 <= float(np.hypot(foot[:, 0] - gx, foot[:, 1] - gy).min()) <= 2.5
    assert CORRIDOR[FRAME.to_cell(gx, gy)]  # a free cell of the corridor
    assert gx > cx  # the west side is too close to where it was seen from

    again = pol.decide(close, "chair", 20)  # a timed decision while under way: same goal
    assert again.state == "CV" and again.goal_xy == d.goal_xy
    pol.goal_done(again)  # arrived; the chair was not seen from there
    at = OccupancyView(base.landmarks, base.scene_graph, Pose(gx, gy, 0.0), 0, occ)
    last = pol.decide(at, "chair", 30)  # the side view spent: refuted, no new close look
    assert last.state != "CV" and iid in pol.memory.refuted


def test_a_far_candidate_is_looked_at_up_close_before_it_is_seen_from_a_side() -> None:
    """With ``side_views``, a candidate without unexplored views that the agent sees from
    afar is approached up close first (as without), then seen from a new side."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    chair = box_points((4.8, 4.1, 0.0), (5.2, 4.5, 0.9))
    iid = store.add_points(chair, "chair", 0.9, Pose(4.0, 3.5, 0.0), 0)
    walked = np.array([[x, 3.5] for x in np.arange(0.5, 9.51, 0.25)], dtype=np.float64)
    occ = corridor_occupancy(rect_cells(FRAME, 4.8, 5.2, 4.1, 4.5))
    far = view(store, agent=Pose(4.0, 3.5, 0.0), visited=walked)
    pol = policy(side_views=1)
    d = pol.decide(
        OccupancyView(far.landmarks, far.scene_graph, far.agent_pose, 0, occ), "chair", 10
    )
    assert d.state == "CV" and d.goal_is_instance and "up close" in d.reason
    pol.goal_done(d)
    near = view(store, agent=Pose(4.9, 3.6, 0.0), visited=walked)
    d2 = pol.decide(
        OccupancyView(near.landmarks, near.scene_graph, near.agent_pose, 0, occ), "chair", 20
    )
    assert d2.state == "CV" and not d2.goal_is_instance and "another side" in d2.reason
    assert iid not in pol.memory.refuted


def test_a_side_view_needs_a_clear_line_to_the_candidate() -> None:
    """A wall across the corridor east of the chair hides it from the east end (and cuts
    the path there): the side view is then the west end's, or none when the west is too
    near the old viewpoint."""
    chair = rect_cells(FRAME, 4.8, 5.2, 4.1, 4.5)
    wall = rect_cells(FRAME, 5.6, 5.7, 3.0, 4.6)
    occ = corridor_occupancy(chair | wall)
    foot = np.array([(x, y) for x in (4.825, 5.175) for y in (4.125, 4.475)])
    args = (occ.traversable(), occ.obstacle, FRAME, (5.0, 4.3), foot)
    no_wall = corridor_occupancy(chair).traversable()
    open_ = side_view_point(
        no_wall, chair, FRAME, (5.0, 4.3), foot, np.array([[4.0, 3.5]]), (4.9, 3.6)
    )
    assert open_ is not None and open_[0] > 5.7  # without the wall: the east end
    near_only = side_view_point(
        no_wall, chair, FRAME, (5.0, 4.3), foot, np.array([[4.0, 3.5]]), (4.9, 3.6), max_path_m=0.5
    )
    assert near_only is None  # every new side is more than 0.5 m of path away
    walled = side_view_point(*args, np.array([[4.0, 3.5]]), (4.9, 3.6))
    assert walled is None or walled[0] < 5.6
    seen_west = side_view_point(*args, np.array([[3.0, 3.5], [4.0, 3.5]]), (4.9, 3.6))
    assert seen_west is None or seen_west[0] < 5.6


def test_a_toilet_seen_only_above_a_cabinet_is_a_candidate() -> None:
    """A toilet whose base a 0.65 m cabinet hides maps at 0.65-0.80 m: below the highest
    top of low furniture (0.9 m), so it is a candidate and approached; with the old 0.6 m
    bottom it was none. One mapped at 1.00-1.10 m is still none."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    iid = store.add_points(
        box_points((8.3, 3.3, 0.65), (8.7, 3.7, 0.80)), "toilet", 0.95, Pose(7.0, 3.5, 0.0), 0
    )
    assert iid is not None
    v = view(store)
    d = policy(NO_CS).decide(v, "toilet", 10)
    assert d.instance == iid and d.state in ("OT", "CV", "TC")
    old = dict(DEFAULT_HEIGHT_LIMITS, toilet=(0.6, 1.4))
    cfg = PolicyConfig(enabled_states=NO_CS, height_limits=old)
    before = CognitivePolicy(cfg, scorer=PriorScorer()).decide(v, "toilet", 10)
    assert before.instance is None and before.state == "BS"

    high = InstanceStore(InstanceConfig(merge_every=0))
    high.add_points(
        box_points((8.3, 3.3, 1.00), (8.7, 3.7, 1.10)), "toilet", 0.95, Pose(7.0, 3.5, 0.0), 0
    )
    assert policy(NO_CS).decide(view(high), "toilet", 10).instance is None


def test_a_target_seen_only_from_above_is_a_lead_the_search_looks_closer_at() -> None:
    """A toilet mapped only between 1.00 and 1.10 m (its lower part hidden by something
    higher than low furniture; the toilet's highest bottom is 0.9 m) is no candidate. With
    ``partial_leads`` Broad Search goes to the landmark nearest it, once; with
    ``accept_leads`` too, once it has two distinct views it is plausible, hence a
    candidate."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    top_only = box_points((8.3, 3.3, 1.00), (8.7, 3.7, 1.10))
    iid = store.add_points(top_only, "toilet", 0.95, Pose(7.0, 3.5, 0.0), 0)
    assert iid is not None
    v = view(store)
    plain = policy(NO_CS).decide(v, "toilet", 10)
    assert plain.state == "BS" and "glimpse" not in plain.reason
    assert plain.instance is None

    pol = policy(NO_CS, partial_leads=True)
    d = pol.decide(v, "toilet", 10)
    assert d.state == "BS" and "look closer" in d.reason
    assert side(v, d.landmark) == "east"  # towards the lead, not the nearer west end
    assert iid in pol.memory.leads_done
    pol.goal_done(d)
    again = pol.decide(v, "toilet", 20)
    assert "look closer" not in again.reason  # a lead is used once
    assert again.instance is None  # still no candidate without accept_leads

    acc = policy(NO_CS, partial_leads=True, accept_leads=True)
    acc.decide(v, "toilet", 10)
    assert iid not in acc.memory.leads_accepted  # one view so far
    store.add_points(top_only, "toilet", 0.95, Pose(8.5, 2.0, 1.57), 11)  # a second side
    inst = store.get(iid)
    assert inst is not None and len(inst.distinct_viewpoints()) >= 2
    d2 = acc.decide(view(store), "toilet", 20)
    assert iid in acc.memory.leads_accepted
    d3 = acc.decide(view(store), "toilet", 30)
    assert d3.instance == iid and d3.state in ("OT", "CV", "TC")
    assert d2.state == "BS" or d2.instance == iid
