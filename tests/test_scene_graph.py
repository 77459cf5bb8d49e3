"""Scene-graph relations, incremental edge updates, the refiner hook and room typing."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box_points, table_points

from cognav.core.config import ConfigError
from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame
from cognav.core.types import Camera, Detection, Pose
from cognav.mapping.instances import InstanceConfig, InstanceStore, MapInstance, voxel_keys
from cognav.mapping.rooms import (
    ROOM_PRIOR,
    CooccurrenceRoomTyper,
    room_types_for_points,
)
from cognav.mapping.scene_graph import (
    WALL_ID,
    Relation,
    RelationConfig,
    SceneGraph,
    classify_pair,
    hangs_on_wall,
    inverse_relation,
    wall_hint_from_grid,
)
from cognav.scenes.categories import ROOM_TYPES

POSE = Pose(-3.0, 0.0, 0.0)


def make_graph(
    objects: list[tuple[str, np.ndarray]],
    refiner: object | None = None,
    config: RelationConfig | None = None,
) -> SceneGraph:
    store = InstanceStore(InstanceConfig(merge_every=0))
    for step, (label, pts) in enumerate(objects):
        assert store.add_points(pts, label, 0.9, POSE, step) == step + 1
    graph = SceneGraph(store, config=config, refiner=refiner)  # type: ignore[arg-type]
    graph.update(store.ids, step=len(objects))
    return graph


# ----------------------------------------------------------------------------- relations


def test_cup_on_table_is_on_top_of_and_not_the_converse() -> None:
    graph = make_graph(
        [
            ("table", table_points((0.0, 0.0, 0.0), (1.2, 0.8, 0.75))),
            ("cup", box_points((0.5, 0.3, 0.75), (0.58, 0.38, 0.85))),
        ]
    )
    assert graph.relation(2, 1) == "on top of"
    assert graph.relation(1, 2) == "under"
    assert graph.relation(1, 2) != "on top of"
    edge = graph.edge(1, 2)
    assert edge is not None and (edge.subject, edge.object) == (2, 1)
    assert edge.source == "geometry"
    assert graph.describe(2) == "cup (on top of: table#1; next to: none)"
    assert graph.describe(1) == "table (on top of: none; next to: none; under: cup#2)"


def test_two_chairs_next_to_each_other() -> None:
    graph = make_graph(
        [
            ("chair", box_points((0.0, 0.0, 0.0), (0.45, 0.45, 0.9))),
            ("chair", box_points((0.75, 0.0, 0.0), (1.2, 0.45, 0.9))),
            ("chair", box_points((0.0, 2.0, 0.0), (0.45, 2.45, 0.9))),
        ]
    )
    assert graph.relation(1, 2) == graph.relation(2, 1) == "next to"
    assert graph.relation(1, 3) == "none"  # 1.55 m apart
    assert graph.describe(1) == "chair (on top of: none; next to: chair#2)"
    assert [i.id for i in graph.instances_of("chair")] == [1, 2, 3]
    assert graph.neighbours(1, 0.5) == [2]
    assert graph.neighbours(1, 2.0) == [2, 3]


def test_picture_hangs_on_the_wall_with_a_wall_hint() -> None:
    # a wall along x = 2.05 .. 2.15 in an occupancy grid; a thin picture on it at 1.3-1.8 m
    frame = GridFrame(x0=-4.0, y0=-3.0, resolution=0.05, shape=(120, 140))
    obstacle = np.zeros(frame.shape, dtype=bool)
    _, c0 = frame.to_cell(2.05, 0.0)
    obstacle[:, c0 : c0 + 2] = True
    hint = wall_hint_from_grid(obstacle, frame)
    objects = [
        ("picture", box_points((2.0, -0.4, 1.3), (2.03, 0.4, 1.8))),
        ("sofa", box_points((1.0, -1.0, 0.0), (1.9, 1.0, 0.85))),
    ]
    graph = make_graph(objects)
    assert graph.relation(1, WALL_ID) == "none"  # no wall hint: no hang-on edge
    graph.update([1, 2], step=5, wall_hint=hint)
    edge = graph.edge(1, WALL_ID)
    assert edge is not None and edge.relation == "hang on" and edge.subject == 1
    assert graph.relation(1, WALL_ID) == "hang on"
    assert graph.relation(1, 2) == "none"  # high above the sofa, not beside it
    assert graph.describe(1) == "picture (on top of: none; next to: none; hang on: wall)"
    assert hangs_on_wall(graph.store[1], hint)
    assert not hangs_on_wall(graph.store[2], hint)  # the sofa is neither high nor thin
    assert not hangs_on_wall(graph.store[1], None)
    assert graph.to_networkx().edges[1, WALL_ID]["relation"] == "hang on"


def test_hang_on_without_wall_hint_falls_back_to_next_to() -> None:
    """A clock next to a tall shelf that does not reach its height range: next to."""
    graph = make_graph(
        [
            ("clock", box_points((0.0, 0.0, 1.4), (0.05, 0.3, 1.7))),
            ("lamp", box_points((0.0, 0.5, 0.9), (0.2, 0.7, 1.6))),
        ]
    )
    assert graph.relation(1, 2) == "next to"


def test_mirror_hangs_on_a_wardrobe() -> None:
    graph = make_graph(
        [
            ("wardrobe", box_points((0.0, 0.0, 0.0), (1.0, 0.6, 2.1))),
            ("mirror", box_points((0.2, -0.04, 1.0), (0.8, -0.01, 1.8))),
        ]
    )
    assert graph.relation(2, 1) == "hang on"
    assert graph.relation(1, 2) == "none"  # "hang on" has no converse in the vocabulary
    assert "carries: mirror#2" in graph.describe(1)


def test_stool_under_a_table_and_book_inside_a_bookshelf() -> None:
    graph = make_graph(
        [
            ("table", table_points((0.0, 0.0, 0.0), (1.2, 0.8, 0.75))),
            ("stool", box_points((0.4, 0.2, 0.0), (0.75, 0.55, 0.45))),
            ("bookshelf", box_points((3.0, 0.0, 0.0), (3.9, 0.35, 1.8))),
            ("book", box_points((3.2, 0.05, 0.8), (3.4, 0.3, 1.05))),
        ]
    )
    assert graph.relation(2, 1) == "under"
    assert graph.relation(4, 3) == "inside of"
    assert graph.relation(3, 4) == "none"
    assert "contains: book#4" in graph.describe(3)


def test_classify_pair_is_symmetric_in_meaning() -> None:
    store = InstanceStore()
    t = store.add_points(table_points((0.0, 0.0, 0.0), (1.2, 0.8, 0.75)), "table", 0.9, POSE, 0)
    c = store.add_points(box_points((0.5, 0.3, 0.75), (0.58, 0.38, 0.85)), "cup", 0.9, POSE, 1)
    assert t is not None and c is not None
    g1 = classify_pair(store[t], store[c])
    g2 = classify_pair(store[c], store[t])
    assert (g1.subject, g1.object, g1.relation) == (c, t, "on top of")
    assert (g2.subject, g2.object, g2.relation) == (c, t, "on top of")
    assert inverse_relation("on top of") == "under"
    assert inverse_relation("inside of") == "none"


# ----------------------------------------------------------------------------- updates


def test_incremental_update_only_touches_changed_instances() -> None:
    graph = make_graph(
        [
            ("chair", box_points((0.0, 0.0, 0.0), (0.45, 0.45, 0.9))),
            ("chair", box_points((0.75, 0.0, 0.0), (1.2, 0.45, 0.9))),
            ("sofa", box_points((5.0, 0.0, 0.0), (7.0, 0.9, 0.85))),
            ("table", box_points((7.2, 0.0, 0.0), (8.0, 0.8, 0.5))),
        ]
    )
    e12, e34 = graph.edge(1, 2), graph.edge(3, 4)
    assert e12 is not None and e34 is not None and e12.step == e34.step == 4
    # move the table far away behind the graph's back: its edge is not recomputed ...
    graph.store[4].set_voxels(voxel_keys(box_points((20.0, 0.0, 0.0), (20.8, 0.8, 0.5))))
    pairs = graph.update([1], step=9)
    assert pairs == {frozenset((1, 2)), frozenset((1, WALL_ID))}
    e12b, e34b = graph.edge(1, 2), graph.edge(3, 4)
    assert e12b is not None and e12b.step == 9
    assert e34b is not None and e34b.step == 4
    # ... until the table is reported as changed
    graph.update([4], step=10)
    assert graph.edge(3, 4) is None
    assert graph.edge(1, 2) is not None and graph.edge(1, 2).step == 9  # type: ignore[union-attr]


def test_edges_of_merged_instances_are_dropped() -> None:
    store = InstanceStore(InstanceConfig(merge_every=0))
    left = box_points((0.0, 0.0, 0.1), (0.4, 0.4, 0.5))
    right = box_points((1.0, 0.0, 0.1), (1.4, 0.4, 0.5))
    chair = box_points((1.6, 0.0, 0.0), (2.0, 0.4, 0.9))
    store.add_points(left, "sofa", 0.8, POSE, 0)
    store.add_points(right, "sofa", 0.8, POSE, 1)
    store.add_points(chair, "chair", 0.8, POSE, 2)
    graph = SceneGraph(store)
    graph.rebuild(step=2)
    assert graph.relation(2, 3) == "next to"
    store.add_points(box_points((0.0, 0.0, 0.1), (1.4, 0.4, 0.5)), "sofa", 0.8, POSE, 3)
    assert store.merge_overlapping() == [(1, 2)]
    graph.update([1], step=3)
    assert all(2 not in e.pair for e in graph.edges())
    assert graph.relation(1, 3) == "next to"
    assert graph.relation(2, 3) == "next to"  # old id 2 resolves to 1


class RecordingRefiner:
    def __init__(self, answer: Relation | None) -> None:
        self.answer = answer
        self.relation_calls: list[tuple[int, int, str]] = []
        self.merge_calls: list[tuple[int, int]] = []

    def refine_relation(
        self, a: MapInstance, b: MapInstance, geometric_guess: Relation
    ) -> Relation | None:
        self.relation_calls.append((a.id, b.id, geometric_guess))
        return self.answer

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None:
        self.merge_calls.append((a.id, b.id))
        return None


def test_refiner_is_called_for_an_ambiguous_case_and_its_answer_used() -> None:
    objects = [
        ("chair", box_points((0.0, 0.0, 0.0), (0.45, 0.45, 0.9))),
        ("chair", box_points((1.0, 0.0, 0.0), (1.45, 0.45, 0.9))),  # gap 0.55: near 0.5
        ("table", box_points((5.0, 0.0, 0.0), (6.0, 0.8, 0.75))),
        ("sofa", box_points((6.2, 0.0, 0.0), (8.0, 0.9, 0.85))),  # gap 0.2: clearly next to
    ]
    plain = make_graph(objects)
    assert plain.relation(1, 2) == "none"
    assert plain.relation(3, 4) == "next to"

    refiner = RecordingRefiner("next to")
    graph = make_graph(objects, refiner=refiner)
    assert refiner.relation_calls == [(1, 2, "none")]
    edge = graph.edge(1, 2)
    assert edge is not None and edge.relation == "next to" and edge.source == "refiner"
    assert edge.ambiguous
    e34 = graph.edge(3, 4)
    assert e34 is not None and e34.source == "geometry" and not e34.ambiguous
    # the answer is cached per (pair, guess): no second call on the next update
    graph.update([1, 2], step=7)
    assert len(refiner.relation_calls) == 1
    assert graph.refiner_calls == 1
    # the graph's own store asks the refiner about merges
    assert graph.store.judge is None  # a store passed in keeps its own judge
    assert SceneGraph(refiner=refiner).store.judge is refiner


def test_support_seen_only_from_the_side_is_left_to_the_refiner() -> None:
    """A bottle at the back of a counter whose top (above the camera) was never seen: only
    the counter's front face is in the map, so geometry alone cannot say "on top of"."""
    objects = [
        ("counter", box_points((0.65, 0.0, 0.0), (0.7, 1.2, 0.9))),
        ("bottle", box_points((0.3, 0.5, 0.9), (0.38, 0.58, 1.15))),
    ]
    assert make_graph(objects).relation(2, 1) == "none"

    class SupportRefiner(RecordingRefiner):
        """Answers as a VLM looking at both: the bottle stands on the counter."""

        def refine_relation(
            self, a: MapInstance, b: MapInstance, geometric_guess: Relation
        ) -> Relation | None:
            super().refine_relation(a, b, geometric_guess)
            return "under" if a.label == "counter" else "on top of"

    refiner = SupportRefiner(None)
    graph = make_graph(objects, refiner=refiner)
    assert refiner.relation_calls == [(1, 2, "none")]  # asked "counter ? bottle"
    assert graph.relation(1, 2) == "under"  # stored as answered ...
    assert graph.relation(2, 1) == "on top of"  # ... and read the other way round
    assert graph.describe(2) == "bottle (on top of: counter#1; next to: none)"


def test_refiner_with_no_opinion_keeps_the_geometric_guess() -> None:
    objects = [
        ("chair", box_points((0.0, 0.0, 0.0), (0.45, 0.45, 0.9))),
        ("chair", box_points((1.0, 0.0, 0.0), (1.45, 0.45, 0.9))),
    ]
    refiner = RecordingRefiner(None)
    graph = make_graph(objects, refiner=refiner)
    assert len(refiner.relation_calls) == 1
    assert graph.relation(1, 2) == "none"


def test_relation_config_validation() -> None:
    with pytest.raises(ConfigError, match=r"^relations\.support_fraction: must be <= 1"):
        RelationConfig(support_fraction=1.5)
    with pytest.raises(ConfigError, match=r"^relations\.next_to_m: must be >= 0"):
        RelationConfig(next_to_m=-1.0)


def test_integrate_frame_end_to_end() -> None:
    """SceneGraph.integrate: a frame with a depth image and a mask in, an instance out."""
    cam = Camera(width=64, height=48)
    depth = np.full((48, 64), 2.0, dtype=np.float32)
    mask = np.zeros((48, 64), dtype=bool)
    mask[10:30, 20:40] = True
    graph = SceneGraph()
    assert graph.integrate([Detection(mask, "tv_monitor", 0.8)], depth, cam, POSE, 0.0, 0) == [1]
    inst = graph.store[1]
    assert inst.label == "tv_monitor"
    assert inst.bbox_min[0] == pytest.approx(POSE.x + 2.0, abs=0.06)
    graph.reset()
    assert len(graph.store) == 0 and graph.edges() == []


# ----------------------------------------------------------------------------- rooms


def test_room_typer_known_answers() -> None:
    typer = CooccurrenceRoomTyper()
    room, conf = typer.room_type([("bed", 0.9), ("nightstand", 0.8)])
    assert room == "bedroom" and conf > 0.8
    assert typer.room_type([("toilet", 0.9)])[0] == "bathroom"
    assert typer.room_type([("oven", 0.7), ("refrigerator", 0.8)])[0] == "kitchen"
    assert typer.room_type([("sofa", 0.9), ("tv_monitor", 0.8)])[0] == "living_room"
    assert typer.room_type([("dining_table", 0.9), ("chair", 0.9), ("chair", 0.9)])[0] == (
        "dining_room"
    )
    assert typer.room_type([("desk", 0.9), ("laptop", 0.6)])[0] == "office"
    assert typer.room_type([]) == ("unknown", 0.0)
    assert typer.room_type([("not_an_object", 1.0)]) == ("unknown", 0.0)
    weak_room, weak_conf = typer.room_type([("bed", 0.3)])
    assert weak_room == "bedroom" and weak_conf < conf


def test_room_prior_uses_known_room_types_and_is_validated() -> None:
    assert all(r in ROOM_TYPES for w in ROOM_PRIOR.values() for r in w)
    with pytest.raises(CognavError, match="garage"):
        CooccurrenceRoomTyper({"car": {"garage": 1.0}})
    with pytest.raises(CognavError, match="bedroom"):
        CooccurrenceRoomTyper({"bed": {"bedroom": 2.0}})


def test_room_types_for_points() -> None:
    store = InstanceStore()
    store.add_points(box_points((0.0, 0.0, 0.0), (2.0, 1.6, 0.55)), "bed", 0.9, POSE, 0)
    store.add_points(box_points((2.2, 0.0, 0.0), (2.6, 0.4, 0.6)), "nightstand", 0.8, POSE, 1)
    store.add_points(box_points((10.0, 0.0, 0.0), (10.4, 0.7, 0.8)), "toilet", 0.9, POSE, 2)
    out = room_types_for_points([[1.0, 0.8], [10.2, 0.5], [30.0, 30.0]], list(store))
    assert [r for r, _ in out] == ["bedroom", "bathroom", "unknown"]
    assert out[0][1] > 0.5
    assert room_types_for_points(np.array([1.0, 0.8]), [])[0] == ("unknown", 0.0)
    with pytest.raises(ValueError):
        room_types_for_points(np.zeros((3, 3)), list(store))


class _Inst:
    """What :func:`room_types_for_points` reads of a :class:`MapInstance`."""

    def __init__(self, label: str, score: float, share: float, xy: tuple[float, float]) -> None:
        self.label, self.score, self._share = label, score, share
        self.centroid = np.array([xy[0], xy[1], 0.5])

    def label_share(self) -> float:
        return self._share


class _PythonTyper(CooccurrenceRoomTyper):
    """The same typer, which :func:`room_types_for_points` runs through its Python loop."""


def test_room_types_kernel_matches_python_loop() -> None:
    """The numba path for the co-occurrence typer gives the Python loop's answers, floats
    bit for bit, on random places and instances (ties, unknown labels, zero scores)."""
    rng = np.random.default_rng(3)
    names = [*ROOM_PRIOR, "not_an_object"]
    for trial in range(300):
        n_inst = int(rng.integers(1, 25))
        grid = trial % 3 == 0  # integer positions and scores: many exact ties
        insts = [
            _Inst(
                names[int(rng.integers(0, len(names)))],
                float(rng.integers(0, 3)) if grid else float(rng.uniform(0, 1)),
                1.0 if grid else float(rng.choice([0.0, 0.5, rng.uniform(0, 1)])),
                (float(rng.integers(0, 4)), float(rng.integers(0, 4)))
                if grid
                else (float(rng.uniform(0, 8)), float(rng.uniform(0, 8))),
            )
            for _ in range(n_inst)
        ]
        pts = rng.integers(0, 4, (12, 2)).astype(float) if grid else rng.uniform(0, 8, (12, 2))
        radius = float(rng.choice([0.5, 2.5, 4.0]))
        kw = {"min_evidence": float(rng.choice([0.0, 0.2, 1.0])), "saturation": 1.5}
        fast = room_types_for_points(pts, insts, radius, CooccurrenceRoomTyper(**kw))  # type: ignore[arg-type]
        slow = room_types_for_points(pts, insts, radius, _PythonTyper(**kw))  # type: ignore[arg-type]
        assert fast == slow
