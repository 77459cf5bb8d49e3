"""Landmark-centred prompts (:mod:`cognav.reasoning.prompts`) on hand-made maps."""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import T_FRAME, T_TRAVERSABLE, box_points, rect_cells, table_points
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.core.errors import CognavError, InputFileError
from cognav.core.frames import GridFrame
from cognav.core.types import Pose
from cognav.mapping.instances import InstanceConfig, InstanceStore
from cognav.mapping.landmarks import LandmarkGraph, UnknownLandmarkError, build_landmark_graph
from cognav.mapping.scene_graph import SceneGraph
from cognav.reasoning.prompts import (
    LANDMARK_SCHEMA,
    PROMPT_ABLATIONS,
    STATE_DEFINITIONS,
    STATE_NAMES,
    STATE_SCHEMA,
    STATES,
    TEMPLATE_FILES,
    PromptBuilder,
    PromptOptions,
    StaticMapView,
    as_state,
    describe_landmark,
    enabled_states,
    estimate_tokens,
    export_templates,
)

RES = 0.05
AGENT = Pose(3.0, 3.5, 0.0)


def t_scene(pose: Pose = AGENT, rooms: bool = True) -> StaticMapView:
    """A T of 1 m corridors (bar along x at y 3..4, stem down to y 0.5 at x 2.5..3.5).
    Beyond the bar's +x end: table#1 with cup#2 on top and chair#3 beside it; below the
    stem: sofa#4. The agent stands at the junction facing +x; the west end was visited."""
    frame, trav = T_FRAME, T_TRAVERSABLE
    store = InstanceStore(InstanceConfig(merge_every=0))
    objects = [
        ("table", table_points((5.6, 3.1, 0.0), (6.2, 3.9, 0.75))),
        ("cup", box_points((5.8, 3.4, 0.75), (5.88, 3.48, 0.85))),
        ("chair", box_points((5.6, 2.55, 0.0), (6.0, 2.95, 0.9))),
        ("sofa", box_points((2.6, 0.05, 0.0), (3.4, 0.4, 0.8))),
    ]
    for k, (label, pts) in enumerate(objects):
        assert store.add_points(pts, label, 0.9, pose, k) == k + 1
    graph = SceneGraph(store)
    graph.rebuild(step=4)
    cells = {i.id: i.footprint_cells(frame) for i in store}
    lg = build_landmark_graph(
        trav, frame, (pose.x, pose.y), cells, visited=np.array([[1.0, 3.5]]), step=4
    )
    if rooms:
        for lm in lg.landmarks():
            lg.set_room_type(lm.id, "living_room" if lm.xy[1] > 2.0 else "dining_room")
    return StaticMapView(lg, graph, pose, step=12)


@functools.lru_cache(maxsize=1)
def shared_scene() -> StaticMapView:
    return t_scene()


def graph_of(view: StaticMapView) -> LandmarkGraph:
    assert view.landmarks is not None
    return view.landmarks


def facing(view: StaticMapView, iid: int) -> list[int]:
    return [lm.id for lm in graph_of(view).landmarks_for_instance(iid)]


def all_ids(view: StaticMapView) -> list[int]:
    return [lm.id for lm in graph_of(view).landmarks()]


def candidates(view: StaticMapView) -> dict[str, list[int]]:
    ids = all_ids(view)
    return {"BS": [ids[-1]], "CS": facing(view, 1), "OT": facing(view, 2), "CV": [], "TC": []}


HISTORY = ["step 0: BS -> landmark 8", "step 10: CS -> landmark 4"]


def state_text(builder: PromptBuilder, view: StaticMapView) -> str:
    msgs = builder.state_prompt(view, "cup", "CS", HISTORY, candidates(view))
    return "\n".join(m["content"] for m in msgs)


def landmark_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("Landmark ")]


# ----------------------------------------------------------------------------- one landmark


def test_landmark_line_has_every_component() -> None:
    view = shared_scene()
    lg = graph_of(view)
    cup_view = max(facing(view, 2), key=lambda i: lg.node(i).xy[0])  # the one by the table
    text = describe_landmark(view, cup_view)
    assert text.startswith(f"Landmark {cup_view} | Faces: cup#2 (on top of: table#1")
    assert "| Room: living room |" in text
    assert "| Near unexplored area: no |" in text
    loc = r"\| Location: \{Direction: ahead, Path: 0→[0-9→…]+, Distance: \d+\.\dm\}"
    assert re.search(loc, text)
    assert text.endswith("| Explored: no")
    # the table and the chair are within 1.5 m, listed with their own edges, nearest first
    assert "| Nearby: table#1 (next to: chair#3; under: cup#2), chair#3 (next to:" in text


def test_explored_flag_and_frontier_flag_follow_the_graph() -> None:
    view = shared_scene()
    for lm in graph_of(view).landmarks():
        text = describe_landmark(view, lm.id)
        assert f"Explored: {'yes' if lm.explored else 'no'}" in text
        assert f"Near unexplored area: {'yes' if lm.is_frontier else 'no'}" in text
    assert any(lm.explored for lm in graph_of(view).landmarks())


def test_location_matches_the_landmark_graph() -> None:
    view = shared_scene()
    lg = graph_of(view)
    opts = PromptOptions(max_path_nodes=50)
    pat = re.compile(r"Location: \{Direction: ([a-z-]+), Path: ([0-9→]+), Distance: ([0-9.]+)m\}")
    for lm in lg.landmarks():
        m = pat.search(describe_landmark(view, lm.id, opts))
        assert m is not None
        assert m.group(1) == lg.direction_from_agent(lm.id, AGENT.yaw)
        assert m.group(2) == "→".join(str(n) for n in lg.path_from_agent(lm.id))
        assert m.group(3) == f"{lg.distance_from_agent(lm.id):.1f}"
    # the east end of the bar lies straight ahead of the agent (facing +x) ...
    east = lg.nearest_landmark((5.0, 3.5))
    assert east is not None and abs(east.xy[1] - AGENT.y) < 0.1
    assert "Direction: ahead," in describe_landmark(view, east.id)
    # ... and to its right once it faces +y
    turned = StaticMapView(lg, view.scene_graph, Pose(AGENT.x, AGENT.y, math.pi / 2), 12)
    assert "Direction: right," in describe_landmark(turned, east.id)


def test_long_paths_are_elided_in_the_middle() -> None:
    view = shared_scene()
    lg = graph_of(view)
    far = max(all_ids(view), key=lambda i: len(lg.path_from_agent(i)))
    path = lg.path_from_agent(far)
    assert len(path) > 4
    text = describe_landmark(view, far, PromptOptions(max_path_nodes=4))
    assert f"Path: 0→…→{path[-2]}→{path[-1]}," in text


def test_surrounding_objects_respect_radius_and_cap() -> None:
    view = shared_scene()
    lg = graph_of(view)
    cup_view = min(facing(view, 2), key=lambda i: lg.node(i).xy[0])
    wide = describe_landmark(view, cup_view, PromptOptions(object_radius_m=3.0))
    assert "chair#3" in wide and "table#1" in wide
    assert "sofa#4" not in wide  # 3.1 m away
    capped = describe_landmark(view, cup_view, PromptOptions(max_objects_per_landmark=1))
    assert "Nearby:" not in capped and "Faces: cup#2" in capped
    west = lg.nearest_landmark((1.0, 3.5))
    assert west is not None
    assert "Faces:" not in describe_landmark(view, west.id)
    assert "Nearby:" not in describe_landmark(view, west.id)


def test_describe_landmark_errors() -> None:
    view = shared_scene()
    with pytest.raises(CognavError, match="agent"):
        describe_landmark(view, 0)
    with pytest.raises(UnknownLandmarkError):
        describe_landmark(view, 999)
    empty = StaticMapView(None, view.scene_graph, AGENT)
    with pytest.raises(CognavError, match="no landmark graph"):
        describe_landmark(empty, 1)


# ----------------------------------------------------------------------------- ablation


def _strip(line: str, field: str) -> str:
    return re.sub(rf" \| {field}: (\{{[^}}]*\}}|[^|]*?)(?= \||$)", "", line)


@pytest.mark.parametrize(
    ("option", "field"),
    [("room_type", "Room"), ("spatial", "Location"), ("history", "Explored")],
)
def test_each_switch_removes_exactly_its_field(option: str, field: str) -> None:
    view = shared_scene()
    full = PromptOptions()
    off = full.replace(**{option: False})
    for i in all_ids(view):
        assert _strip(describe_landmark(view, i, full), field) == describe_landmark(view, i, off)


def test_edges_switch_removes_exactly_the_relations() -> None:
    view = shared_scene()
    off = PromptOptions(edges=False)
    for i in all_ids(view):
        full = describe_landmark(view, i)
        assert re.sub(r" \([^()]*\)", "", full) == describe_landmark(view, i, off)


def test_ablated_prompts_lose_their_component_only() -> None:
    view = shared_scene()
    full = state_text(PromptBuilder(), view)
    for marker in ("next to", "on top of", "Room:", "Location:", "Distance:", "Explored:"):
        assert marker in full
    assert "Recent decisions" in full and HISTORY[1] in full
    no_edges = state_text(PromptBuilder(PromptOptions(edges=False)), view)
    assert "next to" not in no_edges and "on top of" not in no_edges
    assert "Room:" in no_edges and "Distance:" in no_edges and "Explored:" in no_edges
    no_room = state_text(PromptBuilder(PromptOptions(room_type=False)), view)
    assert "Room:" not in no_room and "living room" not in no_room
    assert "next to" in no_room and "Distance:" in no_room
    no_spatial = state_text(PromptBuilder(PromptOptions(spatial=False)), view)
    for marker in ("Location:", "Distance:", "Direction:", "Path:", "m away"):
        assert marker not in no_spatial
    assert "Room:" in no_spatial and "next to" in no_spatial and "Explored:" in no_spatial
    no_history = state_text(PromptBuilder(PromptOptions(history=False)), view)
    assert "Explored:" not in no_history and "Recent decisions" not in no_history
    assert HISTORY[1] not in no_history
    assert "Distance:" in no_history and "Room:" in no_history


def test_categories_only_gives_bare_labels() -> None:
    view = shared_scene()
    builder = PromptBuilder(PromptOptions(categories_only=True))
    lines = landmark_lines(state_text(builder, view))
    objects = " ".join(line for line in lines if "Faces:" in line or "Nearby:" in line)
    assert "#" not in objects and "(" not in objects.replace("Location: {", "")
    assert "Faces: cup" in objects and "table" in objects
    assert "next to" not in "\n".join(lines)
    wide = PromptOptions(categories_only=True, object_radius_m=3.0)
    text = describe_landmark(view, facing(view, 2)[0], wide)
    assert re.search(r"Nearby: (table|chair), (table|chair) \|", text)


def test_paper_ablation_presets() -> None:
    assert PromptOptions.ablation("full") == PromptOptions()
    only = PromptOptions.ablation("only_categories")
    assert only.categories_only and not only.edges and not only.room_type
    assert only.spatial and only.history
    assert not PromptOptions.ablation("no_spatial").spatial
    assert set(PROMPT_ABLATIONS) >= {"no_edges", "no_room_type", "no_history"}
    assert PromptOptions.ablation("no_edges", PromptOptions(max_landmarks=5)).max_landmarks == 5
    with pytest.raises(CognavError, match="no_walls"):
        PromptOptions.ablation("no_walls")


@pytest.mark.parametrize(
    ("field", "value"),
    [("object_radius_m", 0.0), ("max_landmarks", 0), ("edges", "yes"), ("max_path_nodes", 2)],
)
def test_bad_options_name_the_field(field: str, value: object) -> None:
    with pytest.raises(CognavError, match=f"prompts.{field}"):
        PromptOptions(**{field: value})  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the two queries


def test_identical_maps_give_byte_identical_prompts() -> None:
    a, b = t_scene(), t_scene()
    pa, pb = PromptBuilder(), PromptBuilder()
    assert pa.state_prompt(a, "cup", "BS", HISTORY, candidates(a)) == pb.state_prompt(
        b, "cup", "BS", HISTORY, candidates(b)
    )
    cands = facing(a, 2)
    assert pa.landmark_prompt(a, "cup", "OT", cands, HISTORY) == pb.landmark_prompt(
        b, "cup", "OT", cands, HISTORY
    )
    # and repeated calls on one builder agree too
    assert pa.state_prompt(a, "cup", "BS", HISTORY, candidates(a)) == pa.state_prompt(
        a, "cup", "BS", HISTORY, candidates(a)
    )


def test_the_evidence_counts_views_with_the_policys_separation() -> None:
    """The cup seen again from 1 m further back along the same bearing: two distinct
    viewpoints by default, one when only a new bearing makes a new view (the policy's
    ``view_separation_m``, which the agent copies into the prompt options)."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    cup = box_points((5.8, 3.4, 0.75), (5.88, 3.48, 0.85))
    iid = store.add_points(cup, "cup", 0.9, AGENT, 0)
    assert store.add_points(cup, "cup", 0.9, Pose(2.0, 3.5, 0.0), 1) == iid
    view = StaticMapView(None, SceneGraph(store), AGENT, step=2)

    def evidence(options: PromptOptions) -> str:
        msgs = PromptBuilder(options).state_prompt(view, "cup", "BS", [], {"BS": []})
        return msgs[1]["content"]

    assert "2 detections from 2 distinct viewpoints" in evidence(PromptOptions())
    one = evidence(PromptOptions(view_separation_m=100.0))
    assert "2 detections from 1 distinct viewpoint" in one


def test_state_prompt_lists_enabled_states_with_candidate_counts() -> None:
    view = shared_scene()
    cands = candidates(view)
    msgs = PromptBuilder().state_prompt(view, "cup", "CS", HISTORY, cands)
    assert [m["role"] for m in msgs] == ["system", "user"]
    user = msgs[1]["content"]
    assert "Target object: cup" in user
    assert "Current cognitive state: CS (Contextual Search)." in user
    n_ot = len(cands["OT"])
    assert f"- OT (Observe Target): {STATE_DEFINITIONS['OT']} Candidates: {n_ot} (" in user
    assert f"- CV (Candidate Verification): {STATE_DEFINITIONS['CV']} Candidates: none." in user
    assert "Detected objects that may be the cup:" in user and "cup#2: votes cup 100%" in user
    assert "height 0." in user and "best score 0." in user  # what the checks read
    # every candidate landmark is described
    described = {int(line.split()[1]) for line in landmark_lines(user)}
    assert {i for ids in cands.values() for i in ids} <= described


def test_disabled_states_do_not_appear() -> None:
    view = shared_scene()
    builder = PromptBuilder()
    msgs = builder.state_prompt(view, "cup", "BS", [], candidates(view), enabled=("OT", "BS"))
    text = "\n".join(m["content"] for m in msgs)
    for s in ("CS", "CV", "TC"):
        assert f"{s} (" not in text and STATE_NAMES[s] not in text
        assert STATE_DEFINITIONS[s] not in text
    assert "- BS (Broad Search)" in text and "- OT (Observe Target)" in text
    assert '"<one of BS, OT>"' in text
    assert STATE_SCHEMA(["OT", "BS"])["properties"]["state"]["enum"] == ["BS", "OT"]
    # by default the enabled states are the keys of the candidate mapping
    only = builder.state_prompt(view, "cup", "BS", [], {"BS": [1], "CS": []})
    assert "Observe Target" not in only[1]["content"]
    msgs2, schema = builder.state_query(view, "cup", None, [], {"BS": [1], "TC": []})
    assert schema["properties"]["state"]["enum"] == ["BS", "TC"]
    assert "Current cognitive state: none yet." in msgs2[1]["content"]


def test_state_prompt_without_target_or_graph() -> None:
    view = shared_scene()
    text = state_text(PromptBuilder(), view).replace("cup", "bed")
    assert "bed" in text
    msgs = PromptBuilder().state_prompt(view, "bed", "BS", [], {"BS": [], "OT": []})
    assert "No object labelled bed has been detected yet." in msgs[1]["content"]
    empty = StaticMapView(None, view.scene_graph, AGENT)
    msgs = PromptBuilder().state_prompt(empty, "bed", "BS", [], {"BS": []})
    assert "Landmarks:\nnone known yet." in msgs[1]["content"]
    with pytest.raises(CognavError, match="no landmark graph"):
        PromptBuilder().landmark_prompt(empty, "bed", "BS", [1], [])


def test_landmark_prompt_offers_exactly_the_candidates() -> None:
    view = shared_scene()
    cands = facing(view, 1)
    msgs = PromptBuilder().landmark_prompt(view, "cup", "CS", cands, HISTORY)
    user = msgs[1]["content"]
    assert "Cognitive state: CS (Contextual Search):" in user
    assert f"Choose one of: {', '.join(str(i) for i in sorted(cands))}." in user
    assert {int(line.split()[1]) for line in landmark_lines(user)} == set(cands)
    enum = LANDMARK_SCHEMA(cands)["properties"]["landmark"]["enum"]
    assert enum == sorted(cands)
    assert LANDMARK_SCHEMA([5, 3, 5])["required"] == ["landmark", "reason"]
    with pytest.raises(CognavError, match="empty"):
        LANDMARK_SCHEMA([])
    with pytest.raises(UnknownLandmarkError):
        PromptBuilder().landmark_prompt(view, "cup", "CS", [999], [])
    with pytest.raises(CognavError, match="not a cognitive state"):
        PromptBuilder().landmark_prompt(view, "cup", "XX", cands, [])


@settings(max_examples=40, deadline=None)
@given(picks=st.sets(st.integers(0, 30), min_size=1, max_size=8))
def test_landmark_prompt_choices_are_the_candidate_subset(picks: set[int]) -> None:
    view = shared_scene()
    ids = all_ids(view)
    subset = sorted({ids[p % len(ids)] for p in picks})
    msgs, schema, offered = PromptBuilder().landmark_query(view, "cup", "BS", subset, [])
    user = msgs[1]["content"]
    m = re.search(r"Choose one of: ([0-9, ]+)\.", user)
    assert m is not None
    assert [int(x) for x in m.group(1).split(", ")] == subset
    assert sorted(int(line.split()[1]) for line in landmark_lines(user)) == subset
    assert schema["properties"]["landmark"]["enum"] == subset == offered


def test_max_landmarks_keeps_candidates_then_nearest() -> None:
    view = shared_scene()
    lg = graph_of(view)
    builder = PromptBuilder(PromptOptions(max_landmarks=3))
    far = max(all_ids(view), key=lg.distance_from_agent)
    shown = builder.context_landmarks(view, {"BS": [far]})
    nearest = sorted(all_ids(view), key=lambda i: (lg.distance_from_agent(i), i))
    assert shown == [far, *[i for i in nearest if i != far][:2]]
    text = builder.state_prompt(view, "cup", "BS", [], {"BS": [far]})[1]["content"]
    assert len(landmark_lines(text)) == 3
    # more candidates than the cap: the query offers (and its schema allows) the nearest 3
    msgs, schema, offered = builder.landmark_query(view, "cup", "BS", all_ids(view), [])
    assert offered == sorted(nearest[:3])
    assert schema["properties"]["landmark"]["enum"] == offered
    assert f"Choose one of: {', '.join(map(str, offered))}." in msgs[1]["content"]


def test_history_keeps_the_most_recent_entries_on_one_line() -> None:
    view = shared_scene()
    hist = [f"step {k}: BS -> landmark {k}" for k in range(8)] + ["two\nlines"]
    builder = PromptBuilder(PromptOptions(max_history=3))
    user = builder.state_prompt(view, "cup", "BS", hist, {"BS": []})[1]["content"]
    assert "- step 6: BS -> landmark 6\n- step 7: BS -> landmark 7\n- two lines" in user
    assert "landmark 5" not in user.split("Recent decisions")[1]
    none = builder.state_prompt(view, "cup", "BS", [], {"BS": []})[1]["content"]
    assert "Recent decisions: none yet." in none


# ----------------------------------------------------------------------------- templates


def test_template_override_directory(tmp_path: Path) -> None:
    written = export_templates(tmp_path)
    assert sorted(p.name for p in written) == sorted(TEMPLATE_FILES.values())
    with pytest.raises(InputFileError, match="exists already"):
        export_templates(tmp_path)
    state = tmp_path / "state_transition.txt"
    state.write_text("CUSTOM {{braces}} for {target}\n{states}\n{landmarks}\n", encoding="utf-8")
    (tmp_path / "system.txt").write_text("Be brief.", encoding="utf-8")
    builder = PromptBuilder(template_dir=tmp_path)
    assert builder.template_paths["state"] == str(state)
    view = shared_scene()
    msgs = builder.state_prompt(view, "cup", "BS", HISTORY, {"BS": [1]})
    assert msgs[0]["content"] == "Be brief."
    assert msgs[1]["content"].startswith("CUSTOM {braces} for cup\n- BS (Broad Search)")
    assert "Recent decisions" not in msgs[1]["content"]  # the template has no {history}
    # the landmark template was exported unchanged, so it renders as the packaged one
    cands = facing(view, 2)
    default = PromptBuilder().landmark_prompt(view, "cup", "OT", cands, [])
    assert builder.landmark_prompt(view, "cup", "OT", cands, [])[1] == default[1]


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("{target}\n{states}\n", r"missing placeholder\(s\) \{landmarks\}"),
        ("{target} {states} {landmarks} {weather}", r"unknown placeholder \{weather\}"),
        ("{target} {states} {landmarks} {", "bad placeholder syntax"),
        ("{target} {states} {landmarks} {0}", r"unknown placeholder \{0\}"),
        ("{target!r} {states} {landmarks}", "no format spec"),
    ],
)
def test_broken_template_names_the_file(tmp_path: Path, text: str, problem: str) -> None:
    export_templates(tmp_path)
    path = tmp_path / "state_transition.txt"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputFileError, match=problem) as info:
        PromptBuilder(template_dir=tmp_path)
    assert str(path) in str(info.value)


def test_missing_template_file_or_directory(tmp_path: Path) -> None:
    export_templates(tmp_path)
    (tmp_path / "landmark_selection.txt").unlink()
    with pytest.raises(InputFileError, match="landmark_selection.txt: no such template file"):
        PromptBuilder(template_dir=tmp_path)
    with pytest.raises(InputFileError, match="no such template directory"):
        PromptBuilder(template_dir=tmp_path / "nowhere")
    (tmp_path / "landmark_selection.txt").write_bytes(b"\xff\xfe{target}")
    with pytest.raises(InputFileError, match="not UTF-8"):
        PromptBuilder(template_dir=tmp_path)


# ----------------------------------------------------------------------------- states, tokens


def test_state_names_and_parsing() -> None:
    assert STATES == ("BS", "CS", "OT", "CV", "TC")
    assert set(STATE_DEFINITIONS) == set(STATE_NAMES) == set(STATES)
    assert as_state("broad_search") == "BS" and as_state(" tc ") == "TC"
    assert as_state("Candidate Verification") == "CV"
    with pytest.raises(CognavError, match="not a cognitive state"):
        as_state("wander")
    assert enabled_states(["TC", "BS", "bs"]) == ("BS", "TC")
    with pytest.raises(CognavError):
        enabled_states([])


def test_estimate_tokens() -> None:
    assert estimate_tokens([{"role": "user", "content": "x" * 40}]) == 14
    assert estimate_tokens([]) == 0


def _comb_scene() -> StaticMapView:
    """Seven 0.7 m wide dead-end rooms off a corridor, each with a table, a cup on it and
    one more object at its end: about 50 landmarks, 21 objects with relation edges."""
    frame = GridFrame(0.0, 0.0, RES, (220, 220))
    trav = rect_cells(frame, 0.5, 10.5, 1.0, 2.0)
    pose = Pose(5.5, 1.5, 0.0)
    teeth = [1.0 + 1.5 * k for k in range(7)]
    for x in teeth:
        trav |= rect_cells(frame, x - 0.35, x + 0.35, 2.0, 4.5)
    store = InstanceStore(InstanceConfig(merge_every=0))
    extra = ["bed", "sofa", "toilet", "refrigerator", "desk", "tv_monitor", "plant"]
    step = 0
    for x, label in zip(teeth, extra, strict=True):
        for lab, pts in (
            ("table", table_points((x - 0.4, 4.6, 0.0), (x + 0.4, 5.2, 0.75))),
            ("cup", box_points((x - 0.1, 4.8, 0.75), (x - 0.02, 4.88, 0.85))),
            (label, box_points((x + 0.5, 4.6, 0.0), (x + 0.7, 5.0, 0.9))),
        ):
            store.add_points(pts, lab, 0.9, pose, step)
            step += 1
    graph = SceneGraph(store)
    graph.rebuild(step=step)
    cells = {i.id: i.footprint_cells(frame) for i in store}
    fr = np.nonzero(rect_cells(frame, 10.3, 10.5, 1.0, 2.0))
    lg = build_landmark_graph(
        trav, frame, (pose.x, pose.y), cells, frontiers=[(1, fr[0], fr[1])], step=step
    )
    for lm in lg.landmarks():
        lg.set_room_type(lm.id, ("bedroom", "living_room", "kitchen")[lm.id % 3])
    return StaticMapView(lg, graph, pose, step)


def test_twenty_landmark_prompt_fits_the_token_budget() -> None:
    view = _comb_scene()
    ids = all_ids(view)
    assert len(ids) >= 20
    cands = {"BS": ids[:3], "CS": ids[3:9], "OT": ids[9:12], "CV": ids[9:11], "TC": []}
    hist = [f"step {10 * k}: BS -> landmark {k}" for k in range(8)]
    builder = PromptBuilder()
    msgs = builder.state_prompt(view, "cup", "CS", hist, cands)
    assert len(landmark_lines(msgs[1]["content"])) == 20
    assert estimate_tokens(msgs) < 1500
    pick = builder.landmark_prompt(view, "cup", "CS", ids[:20], hist)
    assert estimate_tokens(pick) < 1500
