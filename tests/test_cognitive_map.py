"""The cognitive map composed from its layers, on a short scripted run in a generated house."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import networkx as nx
import numpy as np
import pytest

from cognav.core.errors import CognavError, InputFileError
from cognav.core.types import Action, Camera, Detection, Observation, Pose
from cognav.mapping import (
    TIMING_KEYS,
    CognitiveMap,
    CognitiveMapConfig,
    LandmarkConfig,
    MapInstance,
    OccupancyConfig,
    Relation,
    RelationConfig,
    UnknownLandmarkError,
)
from cognav.perception import SimDetector
from cognav.report.cognitive_map_view import draw_cognitive_map, save_cognitive_map
from cognav.scenes.categories import ALL_CATEGORIES, ROOM_TYPES
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import ObjectInstance, Scene
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes

SMALL = Camera(width=160, height=120)
#: A 360 degree spin, then forward steps (some may bump into things), then a look around.
SCRIPT: list[Action] = (
    [Action.TURN_LEFT] * 12
    + [Action.MOVE_FORWARD] * 6
    + [Action.TURN_RIGHT] * 3
    + [Action.MOVE_FORWARD] * 4
)


def perfect_detections(sim: Simulator, categories: dict[int, str]) -> list[Detection]:
    """One detection per visible scene instance (>= 20 px), from the simulator's instance
    buffer of its last frame (ground truth; observations carry none)."""
    buffer = sim.instance_ids()
    assert buffer is not None
    out = []
    ids, counts = np.unique(buffer, return_counts=True)
    for k, n in zip(ids.tolist(), counts.tolist(), strict=True):
        if k > 0 and n >= 20:
            out.append(Detection(buffer == k, categories[k], 0.9))
    return out


@dataclass
class Run:
    scene: Scene
    episode: Episode
    cmap: CognitiveMap
    observations: list[Observation]
    explored: list[int] = field(default_factory=list)
    built_steps: list[int | None] = field(default_factory=list)
    n_frontiers: list[int] = field(default_factory=list)


def run_script(
    cmap: CognitiveMap, actions: list[Action], camera: Camera = SMALL, seed: int = 3
) -> Run:
    scene = generate_house(seed)
    sim = Simulator(scene, SimConfig(camera=camera))
    episode = sample_episodes(scene, 1, seed=0)[0]
    categories = {i.id: i.category for i in scene.instances}
    obs = sim.reset(episode)
    cmap.reset(obs.pose)
    run = Run(scene, episode, cmap, [])
    for action in [None, *actions]:
        if action is not None:
            obs = sim.step(action)
        run.observations.append(obs)
        cmap.update(obs, perfect_detections(sim, categories))
        run.explored.append(int(cmap.occupancy.explored.sum()))
        lg = cmap.landmarks
        run.built_steps.append(None if lg is None else lg.built_step)
        run.n_frontiers.append(len(cmap.frontiers()))
    return run


@pytest.fixture(scope="module")
def run() -> Run:
    return run_script(CognitiveMap(), SCRIPT)


def true_match(scene: Scene, inst: MapInstance) -> ObjectInstance:
    """The scene instance of the same category whose centre is nearest the map centroid."""
    c = inst.centroid
    same = [o for o in scene.instances if o.category == inst.label]
    assert same, f"map instance {inst.describe_short()} has a label absent from the scene"
    return min(same, key=lambda o: math.hypot(o.center[0] - c[0], o.center[1] - c[1]))


def box_distance(obj: ObjectInstance, x: float, y: float) -> float:
    """Horizontal distance (m) from a point to the object's oriented box (0 inside)."""
    dx, dy = x - obj.center[0], y - obj.center[1]
    ca, sa = math.cos(obj.yaw), math.sin(obj.yaw)
    u, v = ca * dx + sa * dy, -sa * dx + ca * dy
    ex = max(abs(u) - obj.size[0] / 2, 0.0)
    ey = max(abs(v) - obj.size[1] / 2, 0.0)
    return math.hypot(ex, ey)


# --------------------------------------------------------------------------- the run


def test_explored_area_grows(run: Run) -> None:
    assert run.explored[0] > 0
    assert all(b >= a for a, b in zip(run.explored, run.explored[1:], strict=False))
    assert run.explored[-1] > 2 * run.explored[0]
    assert run.cmap.is_explored((run.cmap.agent_pose.x, run.cmap.agent_pose.y))
    assert not run.cmap.is_explored((run.cmap.agent_pose.x + 100.0, 0.0))


def test_instances_have_scene_labels_near_their_true_positions(run: Run) -> None:
    instances = run.cmap.instances()
    assert len(instances) >= 5
    for inst in instances:
        assert inst.label in ALL_CATEGORIES
        obj = true_match(run.scene, inst)
        c = inst.centroid
        assert box_distance(obj, float(c[0]), float(c[1])) <= 0.15, inst.describe_short()
        if max(obj.size[0], obj.size[1]) <= 1.0:  # small enough to be seen whole
            d = math.hypot(c[0] - obj.center[0], c[1] - obj.center[1])
            assert d <= 0.5, f"{inst.describe_short()} is {d:.2f} m from the true centre"
    labels = {i.label for i in instances}
    for label in labels:
        assert {i.id for i in run.cmap.instances_of(label)} == {
            i.id for i in instances if i.label == label
        }


def test_instance_layer_holds_the_live_ids(run: Run) -> None:
    cmap = run.cmap
    layer = cmap.occupancy.instance_ids
    live = {i.id for i in cmap.instances()}
    in_layer = set(np.unique(layer).tolist()) - {0}
    assert in_layer and in_layer <= live
    for inst in cmap.instances():
        fp = cmap.instance_footprint(inst.id)
        assert fp is not None
        rows, cols = fp
        assert np.all(layer[rows, cols] > 0)  # every footprint cell shows some instance
        assert inst.id in in_layer


def test_landmarks_exist_from_the_first_update_and_rebuild_every_ten_steps(run: Run) -> None:
    assert run.built_steps[0] == 0
    assert all(b == 0 for b in run.built_steps[:10])
    assert run.built_steps[10] == 10
    assert all(b == 10 for b in run.built_steps[10:20])
    assert run.built_steps[20] == 20
    lg = run.cmap.landmarks
    assert lg is not None and len(lg.landmarks()) >= 2
    assert nx.is_frozen(lg.graph)


def test_landmarks_have_room_types(run: Run) -> None:
    cmap = run.cmap
    lg = cmap.landmarks
    assert lg is not None
    types = [cmap.room_type_of(lm.id) for lm in lg.landmarks()]
    assert all(t in ROOM_TYPES or t == "unknown" for t in types)
    assert any(t in ROOM_TYPES for t in types)
    for lm in lg.landmarks():
        assert lm.room_type == cmap.room_type_of(lm.id)
        room, conf = cmap.room_of(lm.id)
        assert 0.0 <= conf <= 1.0 and room == lm.room_type
    assert cmap.room_type_of(0) in (*ROOM_TYPES, "unknown")  # the agent's node
    with pytest.raises(UnknownLandmarkError):
        cmap.room_type_of(10_000)


def test_landmark_targets_are_live_instances(run: Run) -> None:
    cmap = run.cmap
    targets = cmap.landmark_targets()
    live = {i.id for i in cmap.instances()}
    assert targets and set(targets.values()) <= live
    lg = cmap.landmarks
    assert lg is not None
    built = cmap.landmark_frontiers()
    for lm in lg.landmarks_for_frontiers():
        if lm.frontier_id is not None:
            assert any(f.id == lm.frontier_id for f in built)


def test_frontiers_exist_from_the_start(run: Run) -> None:
    assert run.n_frontiers[0] > 0
    cmap = run.cmap
    fronts = cmap.frontiers()
    assert fronts and all(f.size >= cmap.config.frontier_min_cells for f in fronts)
    f = fronts[0]
    assert cmap.nearest_frontier_distance(f.anchor) == pytest.approx(0.0, abs=0.03)
    assert 0.0 < cmap.nearest_frontier_distance((f.anchor[0] + 50.0, f.anchor[1])) < math.inf
    with pytest.raises(ValueError):
        f.cells[0, 0] = 0  # read-only


def test_timings_recorded_for_every_component(run: Run) -> None:
    cmap = run.cmap
    n = len(run.observations)
    for key in TIMING_KEYS:
        assert cmap.timings[key], key
        assert all(t >= 0 for t in cmap.timings[key])
    for key in ("occupancy", "scene_graph", "projection", "frontiers", "total"):
        assert len(cmap.timings[key]) == n
    builds = len(set(run.built_steps))
    assert len(cmap.timings["landmarks"]) == len(cmap.timings["room_types"]) == builds
    summary = cmap.timing_summary()
    assert set(summary) == set(TIMING_KEYS)
    assert summary["total"]["n"] == n


def test_queries_return_copies(run: Run) -> None:
    cmap = run.cmap
    inst = cmap.instances()[0]
    inst.label_votes["bogus"] = 1e9
    assert "bogus" not in cmap.scene_graph.store[inst.id].label_votes
    with pytest.raises(ValueError):
        inst.voxels[0] = 0
    got = cmap.instance(inst.id)
    assert got is not None and got.id == inst.id
    assert cmap.step == len(run.observations) - 1
    assert cmap.agent_pose == run.observations[-1].pose


def test_target_candidates_include_minority_votes(run: Run) -> None:
    cmap = run.cmap
    label = cmap.instances()[0].label
    cands = cmap.target_candidates(label)
    assert cands and all(c.label_share(label) > 0 for c in cands)
    shares = [c.label_share(label) for c in cands]
    assert shares == sorted(shares, reverse=True)
    assert cmap.target_candidates(label, min_share=1.01) == []
    assert cmap.target_candidates("toilet_brush_that_does_not_exist") == []


def test_draw_cognitive_map_draws_a_readable_picture(run: Run, tmp_path: Path) -> None:
    cmap = run.cmap
    lg = cmap.landmarks
    assert lg is not None
    target = cmap.instances()[0].label
    path = [o.pose for o in run.observations]
    img = draw_cognitive_map(
        cmap, target=target, path=path, highlight_landmark=lg.landmarks()[0].id
    )
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert min(img.shape[:2]) >= 200  # small crops are scaled up
    colours = np.unique(img.reshape(-1, 3), axis=0)
    assert len(colours) > 20 and float(img.std()) > 20
    plain = draw_cognitive_map(cmap)
    assert plain.dtype == np.uint8 and plain.ndim == 3
    assert not np.array_equal(plain, img)  # the target, path and highlight show
    out = save_cognitive_map(cmap, tmp_path / "sub" / "map.png", target=target)
    back = cv2.imread(str(out))
    assert back is not None
    assert back.shape == img.shape
    np.testing.assert_array_equal(back[..., ::-1], draw_cognitive_map(cmap, target=target))


def test_drawing_reads_the_map_without_changing_it(run: Run) -> None:
    cmap = run.cmap
    occ = cmap.occupancy
    before = (occ.explored.copy(), occ.instance_ids.copy(), cmap.step, len(cmap.frontiers()))
    first = draw_cognitive_map(cmap, target=cmap.instances()[0].label)
    assert np.array_equal(occ.explored, before[0])
    assert np.array_equal(occ.instance_ids, before[1])
    assert (cmap.step, len(cmap.frontiers())) == before[2:]
    assert np.array_equal(draw_cognitive_map(cmap, target=cmap.instances()[0].label), first)


def test_instance_footprints_match_instance_footprint(run: Run) -> None:
    cmap = run.cmap
    fps = cmap.instance_footprints()
    assert fps
    assert set(fps) == {i.id for i in cmap.instances() if cmap.instance_footprint(i.id)}
    for iid, (rows, cols) in fps.items():
        one = cmap.instance_footprint(iid)
        assert one is not None
        np.testing.assert_array_equal(rows, one[0])
        np.testing.assert_array_equal(cols, one[1])
        assert not rows.flags.writeable and not cols.flags.writeable


def test_save_cognitive_map_reports_an_unwritable_file(run: Run, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(InputFileError):
        save_cognitive_map(run.cmap, blocker / "map.png")


def test_rebuild_on_demand_uses_the_current_step(run: Run) -> None:
    cmap = run.cmap
    lg = cmap.rebuild_landmarks()
    assert lg is cmap.landmarks and lg.built_step == cmap.step
    assert lg.agent.xy == pytest.approx((cmap.agent_pose.x, cmap.agent_pose.y), abs=0.05)


# --------------------------------------------------------------------------- other runs


class CountingRefiner:
    """A fake VLM: says "next to" to every ambiguous relation, no opinion on merges."""

    def __init__(self) -> None:
        self.relation_calls = 0
        self.merge_calls = 0

    def refine_relation(
        self, a: MapInstance, b: MapInstance, geometric_guess: Relation
    ) -> Relation | None:
        self.relation_calls += 1
        return "next to"

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None:
        self.merge_calls += 1
        return None


def test_refiner_hook_is_called() -> None:
    refiner = CountingRefiner()
    # A wide ambiguity band makes nearly every neighbouring pair ambiguous.
    cfg = CognitiveMapConfig(relations=RelationConfig(ambiguity_band=5.0))
    cmap = CognitiveMap(cfg, refiner=refiner)
    assert cmap.scene_graph.store.judge is refiner
    run_script(cmap, [Action.TURN_LEFT] * 12)
    assert refiner.relation_calls > 0
    assert cmap.scene_graph.refiner_calls == refiner.relation_calls
    assert any(e.source == "refiner" for e in cmap.scene_graph.edges())


#: An episode seed whose start sees several objects in the first frames (so the split masks
#: produce merges); the precondition is asserted below.
MERGE_SEED = 4


def test_merged_instances_leave_the_instance_layer() -> None:
    """Split masks in the first frames make two instances per object; whole masks later
    join them, and the merged-away ids must vanish from the instance layer."""
    scene = generate_house(3)
    sim = Simulator(scene, SimConfig(camera=SMALL))
    episode = sample_episodes(scene, 1, seed=MERGE_SEED)[0]
    categories = {i.id: i.category for i in scene.instances}
    cfg = CognitiveMapConfig(occupancy=OccupancyConfig(size=480))
    cmap = CognitiveMap(cfg)
    obs = sim.reset(episode)
    cmap.reset(obs.pose)
    for k in range(12):
        dets = perfect_detections(sim, categories)
        if k < 2:
            halves = []
            for d in dets:
                cols = np.flatnonzero(d.mask.any(axis=0))
                mid = int(cols.mean())
                left, right = d.mask.copy(), d.mask.copy()
                left[:, mid - 1 :] = False
                right[:, : mid + 1] = False
                halves += [Detection(left, d.label, d.score), Detection(right, d.label, d.score)]
            dets = halves
        cmap.update(obs, dets)
        obs = sim.step(Action.TURN_LEFT if k % 2 else Action.MOVE_FORWARD)
    store = cmap.scene_graph.store
    assert store.merges, "the scenario should have produced merges"
    live = set(store.ids)
    in_layer = set(np.unique(cmap.occupancy.instance_ids).tolist()) - {0}
    assert in_layer <= live
    for _kept, dropped in store.merges:
        assert dropped not in live and dropped not in in_layer
    assert {i for i in live if cmap.instance_footprint(i) is not None} == in_layer


def test_default_camera_with_the_sim_detector() -> None:
    scene = generate_house(3)
    sim = Simulator(scene)  # 640 x 480
    episode = sample_episodes(scene, 1, seed=0)[0]
    detector = SimDetector.from_truth(sim, seed=0)
    detector.reset(0)
    cmap = CognitiveMap()
    obs = sim.reset(episode)
    cmap.reset(obs.pose)
    for action in [None, Action.TURN_LEFT, Action.TURN_LEFT, Action.TURN_LEFT]:
        if action is not None:
            obs = sim.step(action)
        cmap.update(obs, detector.detect(obs))
    assert obs.depth.shape == (480, 640)
    instances = cmap.instances()
    assert instances and all(i.label in ALL_CATEGORIES for i in instances)
    assert cmap.landmarks is not None and cmap.frontiers()
    img = draw_cognitive_map(cmap, target=episode.object_category)
    assert img.dtype == np.uint8 and img.shape[2] == 3


def test_scene_graph_every_skips_integration() -> None:
    cmap = CognitiveMap(CognitiveMapConfig(scene_graph_every=3, landmark_every=4))
    run = run_script(cmap, [Action.TURN_LEFT] * 8)
    assert len(cmap.timings["scene_graph"]) == 3  # steps 0, 3, 6
    assert len(cmap.timings["occupancy"]) == 9
    assert run.built_steps == [0, 0, 0, 0, 4, 4, 4, 4, 8]


def test_reset_clears_everything() -> None:
    cmap = CognitiveMap(CognitiveMapConfig(occupancy=OccupancyConfig(size=480)))
    run = run_script(cmap, [Action.TURN_LEFT] * 4)
    assert cmap.instances() and cmap.landmarks is not None
    start = Pose(run.episode.start.x + 1.0, run.episode.start.y, 0.0)
    cmap.reset(start)
    assert cmap.instances() == [] and len(cmap.scene_graph.store) == 0
    assert cmap.scene_graph.edges() == []
    assert cmap.landmarks is None and cmap.landmark_targets() == {}
    assert cmap.frontiers() == [] and cmap.landmark_frontiers() == []
    assert all(v == [] for v in cmap.timings.values())
    occ = cmap.occupancy
    assert not occ.explored.any() and not occ.obstacle.any() and not occ.visited.any()
    assert not occ.instance_ids.any()
    assert cmap.step == -1 and cmap.agent_pose == start
    assert cmap.nearest_frontier_distance((start.x, start.y)) == math.inf
    assert cmap.frame.x0 == pytest.approx(start.x - 480 * 0.05 / 2)
    with pytest.raises(UnknownLandmarkError):
        cmap.room_type_of(1)
    # ids start again at 1 after a reset
    run_script(cmap, [Action.TURN_LEFT])
    assert min(i.id for i in cmap.instances()) == 1


def test_queries_before_reset_raise() -> None:
    cmap = CognitiveMap()
    with pytest.raises(RuntimeError):
        _ = cmap.agent_pose
    with pytest.raises(RuntimeError):
        draw_cognitive_map(cmap)
    with pytest.raises(RuntimeError):
        cmap.rebuild_landmarks()
    assert cmap.landmarks is None and cmap.step == -1


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"landmark_every": 0}, "landmark_every"),
        ({"scene_graph_every": 0}, "scene_graph_every"),
        ({"scene_graph_every": 1.5}, "scene_graph_every"),
        ({"frontier_min_cells": 0}, "frontier_min_cells"),
        ({"frontier_max_cells": 0}, "frontier_max_cells"),
        ({"room_radius_m": 0.0}, "room_radius_m"),
        ({"wall_hint_radius_m": -1.0}, "wall_hint_radius_m"),
        ({"wall_hint_radius_m": float("nan")}, "wall_hint_radius_m"),
        ({"occupancy": {"size": 4}}, "occupancy.size"),
        ({"occupancy": None}, "occupancy"),
        ({"landmarks": None}, "landmarks"),
        ({"landmarks": {"rebuild_every": 0}}, "landmarks.rebuild_every"),
        ({"colour": 1}, "colour"),
    ],
)
def test_config_validation_names_the_field(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(CognavError, match=rf"^cognitive_map\.{re.escape(name)}: "):
        CognitiveMapConfig(**kwargs)  # type: ignore[arg-type]


def test_config_builds_nested_configs_from_mappings() -> None:
    cfg = CognitiveMapConfig(occupancy={"size": 480}, landmarks={"rebuild_every": 7})  # type: ignore[arg-type]
    assert cfg.occupancy.model_dump() == OccupancyConfig(size=480, stride=2).model_dump()
    assert cfg.landmarks == LandmarkConfig(rebuild_every=7)
    assert cfg.landmark_period == 7


def test_landmark_period_falls_back_to_the_landmark_config() -> None:
    assert CognitiveMapConfig().landmark_period == 10
    assert CognitiveMapConfig(landmarks=LandmarkConfig(rebuild_every=7)).landmark_period == 7
    cfg = CognitiveMapConfig(landmark_every=3, landmarks=LandmarkConfig(rebuild_every=7))
    assert cfg.landmark_period == 3


@pytest.mark.parametrize("clearance", [None, 0.09])
def test_the_landmark_graph_is_built_with_its_own_clearance(
    clearance: float | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``landmark_clearance_m``: the graph's traversable cells keep that distance from every
    obstacle (default: the occupancy map's agent radius), so that a smaller value keeps more
    cells, and gaps too narrow for the default, in the graph."""
    import cognav.mapping.cognitive_map as cm

    seen: list[np.ndarray] = []
    real = cm.build_landmark_graph

    def spy(traversable: np.ndarray, *args: object, **kwargs: object) -> object:
        seen.append(traversable.copy())
        return real(traversable, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(cm, "build_landmark_graph", spy)
    out = run_script(CognitiveMap(CognitiveMapConfig(landmark_clearance_m=clearance)), SCRIPT[:14])
    occ = out.cmap.occupancy
    out.cmap.rebuild_landmarks()
    np.testing.assert_array_equal(seen[-1], occ.traversable(clearance))
    if clearance is not None:
        assert seen[-1].sum() > occ.traversable().sum()
