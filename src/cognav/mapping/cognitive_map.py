"""The heterogeneous cognitive map: occupancy, scene graph, frontiers and landmark graph.

:class:`CognitiveMap` composes the online maps of the paper's Sec. 3.1 and owns their update
schedule. Per :meth:`CognitiveMap.update` (one observation with its detections):

1. **occupancy** (:class:`~cognav.mapping.occupancy.OccupancyMap`): depth and pose into the
   obstacle, explored and trajectory layers;
2. **scene graph** (every ``scene_graph_every`` steps): the detections are fused into the
   3-D instances (:class:`~cognav.mapping.instances.InstanceStore`) and the relation edges
   of the changed instances are recomputed (:class:`~cognav.mapping.scene_graph.SceneGraph`,
   with a wall hint from the occupancy obstacle layer for "hang on"); the changed and
   merged instances are then re-projected into the occupancy instance layer (a cell shared
   by several footprints shows the smallest instance: a cup stays visible on its table);
3. **frontiers**: explored free cells next to unknown ones, clustered
   (:mod:`cognav.mapping.frontiers`), clusters below ``frontier_min_cells`` dropped;
4. **landmark graph** (:func:`~cognav.mapping.landmarks.build_landmark_graph`): rebuilt
   when none exists yet, every ``landmark_every`` steps after the last build, and on demand
   (:meth:`CognitiveMap.rebuild_landmarks`); at each build every node (the agent's too)
   gets a room type γ from the :class:`~cognav.mapping.rooms.RoomTyper` over the instances
   within ``room_radius_m`` (:func:`~cognav.mapping.rooms.room_types_for_points`).

Steps are counted by the map: the first update after :meth:`CognitiveMap.reset` is step 0
(the simulator's ``observation.step`` for the same frame), and that number stamps the
instances' sightings, the edges and the landmark graph's ``built_step``.

Wall time of every component is recorded in :attr:`CognitiveMap.timings` (seconds per
call; see :data:`TIMING_KEYS`). Queries return copies or read-only views; the occupancy
map, scene graph and landmark graph are returned as they are and must be treated as
read-only (the landmark graph's networkx graph is frozen).

:func:`cognav.report.cognitive_map_view.draw_cognitive_map` draws a top-down picture (world
y up) of everything, through these queries.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, TypeVar

import networkx as nx
import numpy as np
import numpy.typing as npt
from pydantic import Field, field_validator
from scipy.spatial import cKDTree

from cognav.core.config import Config
from cognav.core.frames import GridFrame
from cognav.core.types import Detection, Observation, Pose
from cognav.mapping.frontiers import Frontier, find_frontiers, unknown_beyond
from cognav.mapping.instances import (
    InstanceConfig,
    InstanceStore,
    Int64Array,
    Look,
    MapInstance,
)
from cognav.mapping.landmarks import (
    LandmarkConfig,
    LandmarkGraph,
    UnknownLandmarkError,
    build_landmark_graph,
    should_rebuild,
)
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap
from cognav.mapping.rooms import CooccurrenceRoomTyper, RoomTyper
from cognav.mapping.rooms import room_types_for_points as _room_types_for_points
from cognav.mapping.scene_graph import (
    GraphRefiner,
    RelationConfig,
    SceneGraph,
    wall_hint_from_grid,
)
from cognav.mapping.visibility import (
    LOOK_MIN_PX,
    LOOK_TOLERANCE_M,
    detection_scores_on,
    visible_area,
)

__all__ = [
    "TIMING_KEYS",
    "CognitiveMap",
    "CognitiveMapConfig",
]

#: Components timed in :attr:`CognitiveMap.timings` (seconds per call):
#: ``occupancy`` (:meth:`OccupancyMap.update`), ``scene_graph`` (instance fusion and edge
#: update), ``projection`` (instance layer refresh), ``frontiers`` (cells and clusters),
#: ``landmarks`` (landmark graph build), ``room_types`` (typing its nodes) and ``total``
#: (one :meth:`CognitiveMap.update`). ``occupancy``, ``frontiers`` and ``total`` get one entry
#: per update, ``scene_graph`` and ``projection`` one per integrating update, ``landmarks``
#: and ``room_types`` one per build.
TIMING_KEYS: tuple[str, ...] = (
    "occupancy",
    "scene_graph",
    "projection",
    "frontiers",
    "landmarks",
    "room_types",
    "total",
)

_A = TypeVar("_A", bound=npt.NDArray[Any])


class MapOccupancyConfig(OccupancyConfig):
    """:class:`~cognav.mapping.occupancy.OccupancyConfig` with the cognitive map's default
    ``stride`` (2: every second pixel in both directions; see :class:`CognitiveMapConfig`),
    kept when other occupancy settings are overridden."""

    stride: int = Field(default=2, ge=1)


class CognitiveMapConfig(Config):
    """Settings of the cognitive map.

    ``occupancy``, ``instances``, ``relations``, ``landmarks``: the component configs (each
    also given as a mapping of its fields, e.g. from YAML). ``landmark_every``: steps between
    scheduled landmark-graph builds (>= 1; ``None``: the landmark config's ``rebuild_every``,
    10 by default). ``scene_graph_every``: integrate detections every this many steps (1 =
    every step; the detections of skipped steps are dropped). ``frontier_min_cells``:
    smallest kept frontier cluster (cells, >= 1; 10 = 0.5 m at 5 cm);
    ``frontier_max_cells``: longer clusters are split into pieces of about this size (>= 1;
    ``None``: no split). ``room_radius_m``: objects within this distance (m, finite, > 0) of
    a landmark type its room. ``wall_hint_radius_m``: obstacle cells within this distance
    (m, finite, >= 0) of a high, thin instance make it "hang on" the wall.
    ``landmark_clearance_m``: the landmark graph is built on the explored cells farther
    than this (m, finite, >= 0) from every obstacle; ``None``: the occupancy map's
    ``obstacle_dilation`` (the agent radius, 0.18 m). A corridor narrower than twice that
    plus the skeleton's opening breaks the graph, and the frontiers beyond it are no Broad
    Search candidates (no path), although the planner squeezes through at half the radius
    (Tolstoy 0002, Woodbine 0000).
    ``look_min_px`` and ``look_tolerance_m``: a frame is a look at an instance (recorded
    only for the labels :meth:`CognitiveMap.update` is asked to watch) when its voxels that
    the depth image does not hide (a reading at most ``look_tolerance_m`` nearer) cover at
    least ``look_min_px`` pixels (:mod:`cognav.mapping.visibility`).
    ``frontier_pockets``: at each landmark build, measure the unknown space beyond each
    frontier cluster (:func:`~cognav.mapping.frontiers.unknown_beyond`, about 1 ms) into
    the landmarks' ``unknown_m2``; off, every frontier counts as open (``math.inf``). The
    CogNav agent turns it on when Broad Search leaves pockets for last
    (``policy.search.pocket_m2``).
    ``occupancy``: the occupancy map's settings; the cognitive map reads every second pixel
    of the depth image in both directions (``occupancy.stride`` 2, where the occupancy map
    alone reads every pixel): with the Habitat camera (640 x 480, 79 degrees wide) the rays
    lie at most 2.6 cm apart at the 5 m where free space ends, under a 5 cm cell, and the update
    costs a quarter of the pixels. On the 200 training episodes of
    configs/sweep_stride25.yaml CogNav tied (77.0 against 76.5 % SR, +6 -5; with perfect
    labels 88.5 % both, +7 -7) and its occupancy update fell from 2.4 to 1.0 ms a step;
    ``fbe`` lost there (66.0 against 71.5 %, +2 -13) and keeps every pixel.

    Raises:
        ConfigError: naming the field (``cognitive_map.<field>``, nested configs with their
            full dotted path), for a value of the wrong type or out of range.
    """

    _section: ClassVar[str] = "cognitive_map"

    occupancy: MapOccupancyConfig = Field(default_factory=MapOccupancyConfig)
    instances: InstanceConfig = Field(default_factory=InstanceConfig)
    relations: RelationConfig = Field(default_factory=RelationConfig)
    landmarks: LandmarkConfig = Field(default_factory=LandmarkConfig)
    landmark_every: Annotated[int, Field(ge=1)] | None = None
    scene_graph_every: int = Field(default=1, ge=1)
    frontier_min_cells: int = Field(default=10, ge=1)
    frontier_max_cells: Annotated[int, Field(ge=1)] | None = None
    room_radius_m: float = Field(default=2.5, gt=0, allow_inf_nan=False)
    wall_hint_radius_m: float = Field(default=0.2, ge=0, allow_inf_nan=False)
    landmark_clearance_m: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    look_min_px: float = Field(default=LOOK_MIN_PX, gt=0, allow_inf_nan=False)
    look_tolerance_m: float = Field(default=LOOK_TOLERANCE_M, ge=0, allow_inf_nan=False)
    frontier_pockets: bool = False

    @field_validator("occupancy", mode="before")
    @classmethod
    def _map_defaults(cls, v: Any) -> Any:
        """A mapping overrides the cognitive map's occupancy defaults (``stride`` 2); an
        :class:`OccupancyConfig` object is taken with every value it holds."""
        if isinstance(v, OccupancyConfig) and not isinstance(v, MapOccupancyConfig):
            return v.model_dump()
        return v

    @property
    def landmark_period(self) -> int:
        """The effective landmark rebuild period in steps."""
        return self.landmarks.rebuild_every if self.landmark_every is None else self.landmark_every


def _readonly(a: _A) -> _A:
    """A read-only view of an array."""
    v = a.view()
    v.flags.writeable = False
    return v


def _snapshot(inst: MapInstance) -> MapInstance:
    """A copy of an instance that the caller may keep: own label tables and sighting list,
    read-only views of the (shared) voxel arrays."""
    out = copy.copy(inst)
    out.label_votes = dict(inst.label_votes)
    out.label_counts = dict(inst.label_counts)
    out.sightings = list(inst.sightings)
    out.looks = list(inst.looks)
    out.voxels = _readonly(inst.voxels)
    return out


@dataclass(frozen=True)
class _Footprint:
    """Projected cells of one instance: ``rows``/``cols`` int64 and their inclusive box."""

    rows: Int64Array
    cols: Int64Array
    box: tuple[int, int, int, int]  # r0, r1, c0, c1 (inclusive)

    @property
    def size(self) -> int:
        return int(self.rows.size)

    @property
    def slices(self) -> tuple[int, int, int, int]:
        """The box as slice bounds ``(row_start, row_stop, col_start, col_stop)``: every
        cell of the instance layer painted with this footprint's id lies in it."""
        r0, r1, c0, c1 = self.box
        return r0, r1 + 1, c0, c1 + 1


def _boxes_meet(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]


class CognitiveMap:
    """The agent's cognitive map (module docstring): occupancy map, scene graph, frontiers
    and landmark graph, updated together.

    ``refiner`` (the reasoning layer's VLM hook) decides ambiguous relations and merges;
    ``room_typer`` types the landmarks' rooms (default
    :class:`~cognav.mapping.rooms.CooccurrenceRoomTyper`).

    Usage: ``reset(start_pose)`` per episode, then ``update(observation, detections)`` per
    step. Queries before :meth:`reset` raise ``RuntimeError``.
    """

    def __init__(
        self,
        config: CognitiveMapConfig | None = None,
        refiner: GraphRefiner | None = None,
        room_typer: RoomTyper | None = None,
    ) -> None:
        self.config = config or CognitiveMapConfig()
        self.refiner = refiner
        self.room_typer: RoomTyper = room_typer or CooccurrenceRoomTyper()
        self._occupancy = OccupancyMap(self.config.occupancy)
        store = InstanceStore(self.config.instances, judge=refiner)
        self._graph = SceneGraph(store, self.config.relations, refiner)
        #: Wall time (s) per call of each component in :data:`TIMING_KEYS`.
        self.timings: dict[str, list[float]] = {k: [] for k in TIMING_KEYS}
        self._footprints: dict[int, _Footprint] = {}
        self._merges_seen = 0
        self._frontiers: list[Frontier] = []
        self._frontier_tree: cKDTree | None = None
        self._frontier_tree_ok = False
        self._landmarks: LandmarkGraph | None = None
        self._built_frontiers: list[Frontier] = []
        self._room_conf: dict[int, tuple[str, float]] = {}
        self._pose: Pose | None = None
        self._step = -1

    # ------------------------------------------------------------------ episode
    def reset(self, start_pose: Pose) -> None:
        """Forget everything and centre the map frame on ``start_pose`` (a new episode)."""
        self._occupancy.reset(start_pose)
        self._graph.reset()
        for v in self.timings.values():
            v.clear()
        self._footprints.clear()
        self._merges_seen = 0
        self._frontiers = []
        self._frontier_tree = None
        self._frontier_tree_ok = False
        self._landmarks = None
        self._built_frontiers = []
        self._room_conf = {}
        self._pose = start_pose
        self._step = -1

    def update(
        self,
        observation: Observation,
        detections: Sequence[Detection],
        watch: Collection[str] = (),
        beneath: Collection[str] = (),
    ) -> None:
        """Integrate one observation and its detections (module docstring for the order).

        ``watch``: labels whose instances (any detection with one of them) get this frame
        recorded in their :attr:`~cognav.mapping.instances.MapInstance.looks` when they were
        in view (after the scene graph's fusion, so a new instance counts its first frame).
        ``beneath``: labels whose detections get their lower edge judged: does the surface
        continue beneath them (``Sighting.beneath``, :mod:`cognav.mapping.support`)?

        Raises:
            RuntimeError: before :meth:`reset`.
            ValueError: for a depth image or a mask that does not match the camera.
        """
        self._require()
        t_start = time.perf_counter()
        cfg = self.config
        step = self._step + 1
        occ = self._occupancy

        t0 = time.perf_counter()
        occ.update(observation)  # raises before anything changed for a bad depth image
        self._record("occupancy", t0)
        self._step = step
        self._pose = observation.pose

        if step % cfg.scene_graph_every == 0:
            t0 = time.perf_counter()
            hint = wall_hint_from_grid(occ.obstacle, occ.frame, cfg.wall_hint_radius_m)
            changed = self._graph.integrate(
                detections,
                observation.depth,
                observation.camera,
                observation.pose,
                float(observation.tilt),
                step,
                wall_hint=hint,
                beneath=beneath,
            )
            self._record("scene_graph", t0)
            t0 = time.perf_counter()
            self._project(changed)
            self._record("projection", t0)
            if watch:
                self._note_looks(observation, detections, watch, step)

        t0 = time.perf_counter()
        self._update_frontiers()
        self._record("frontiers", t0)

        last = None if self._landmarks is None else self._landmarks.built_step
        if should_rebuild(step, last, cfg.landmark_period):
            self._build_landmarks()
        self._record("total", t_start)

    def rebuild_landmarks(self) -> LandmarkGraph:
        """Build the landmark graph now (on demand, e.g. when the agent arrives somewhere)
        from the current maps and the agent's latest pose; returns it.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        self._require()
        return self._build_landmarks()

    # ---------------------------------------------------------------- internals
    def _note_looks(
        self,
        obs: Observation,
        detections: Sequence[Detection],
        watch: Collection[str],
        step: int,
    ) -> None:
        """Record this frame as a look at each watched instance it saw (``look_min_px``)."""
        cfg = self.config
        for inst in self._graph.store:
            if inst.looks and inst.looks[-1].step == step:
                continue
            if not any(inst.label_counts.get(lab, 0) for lab in watch):
                continue
            area, rows, cols = visible_area(
                inst.points(),
                inst.voxel_size,
                obs.depth,
                obs.camera,
                obs.pose,
                float(obs.tilt),
                cfg.look_tolerance_m,
            )
            if area < cfg.look_min_px:
                continue
            inst.looks.append(Look(step, area, detection_scores_on(detections, rows, cols)))

    def _require(self) -> Pose:
        if self._pose is None:
            raise RuntimeError("CognitiveMap: call reset(start_pose) first")
        return self._pose

    def _record(self, key: str, t0: float) -> None:
        self.timings[key].append(time.perf_counter() - t0)

    def _project(self, changed: Sequence[int]) -> None:
        """Refresh the occupancy instance layer for the instances created, updated or merged
        away in this step. Footprints are painted largest first, so where several overlap
        the smallest shows; unchanged instances overlapping a repainted area are repainted."""
        store = self._graph.store
        occ = self._occupancy
        frame = occ.frame
        new_merges = store.merges[self._merges_seen :]
        self._merges_seen = len(store.merges)
        dirty: list[tuple[int, int, int, int]] = []
        todo = set(changed)
        for keep, drop in new_merges:
            old = self._footprints.pop(drop, None)
            occ.clear_instance(drop, None if old is None else old.slices)
            if old is not None:
                dirty.append(old.box)
            todo.add(store.resolve(keep))
        todo = {i for i in todo if i in store}
        for gone in [i for i in self._footprints if i not in store]:
            old = self._footprints.pop(gone)
            occ.clear_instance(gone, old.slices)
            dirty.append(old.box)
        for iid in sorted(todo):
            old = self._footprints.pop(iid, None)
            if old is not None:
                occ.clear_instance(iid, old.slices)
                dirty.append(old.box)
            rows, cols = store[iid].footprint_cells(frame)
            if rows.size == 0:
                continue
            fp = _Footprint(
                _readonly(rows),
                _readonly(cols),
                (int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max())),
            )
            self._footprints[iid] = fp
            dirty.append(fp.box)
        if not dirty:
            return
        paint = [
            iid
            for iid, fp in self._footprints.items()
            if iid in todo or any(_boxes_meet(fp.box, d) for d in dirty)
        ]
        paint.sort(key=lambda i: (-self._footprints[i].size, i))
        for iid in paint:
            fp = self._footprints[iid]
            occ.mark_instance(np.stack([fp.rows, fp.cols], axis=1), iid)

    def _update_frontiers(self) -> None:
        occ = self._occupancy
        cfg = self.config
        clusters = find_frontiers(
            occ.explored,
            occ.obstacle,
            occ.frame,
            occ.crop_box(1),
            cfg.frontier_min_cells,
            cfg.frontier_max_cells,
        )
        for f in clusters:
            f.cells.flags.writeable = False
        self._frontiers = clusters
        self._frontier_tree = None
        self._frontier_tree_ok = False

    def _build_landmarks(self) -> LandmarkGraph:
        occ = self._occupancy
        cfg = self.config
        pose = self._require()
        step = max(self._step, 0)
        t0 = time.perf_counter()
        # The trajectory cells as world points, found in the written box only (cheaper
        # than handing over the whole M x M mask; the same explored flags).
        r0, r1, c0, c1 = occ.crop_box()
        vr, vc = np.nonzero(occ.visited[r0:r1, c0:c1])
        vx, vy = occ.frame.cells_to_world(vr + r0, vc + c0)
        graph = build_landmark_graph(
            occ.traversable(cfg.landmark_clearance_m),
            occ.frame,
            (pose.x, pose.y),
            instance_cells={i: (fp.rows, fp.cols) for i, fp in self._footprints.items()},
            frontiers=[(f.id, f.cells[:, 0], f.cells[:, 1]) for f in self._frontiers],
            visited=np.stack([vx, vy], axis=1),
            config=self.config.landmarks,
            obstacles=occ.obstacle,
            step=step,
            frontier_unknown_m2=(
                unknown_beyond(
                    occ.explored,
                    occ.obstacle,
                    self._frontiers,
                    occ.frame.resolution,
                    occ.crop_box(1),
                )
                if cfg.frontier_pockets
                else None
            ),
        )
        self._record("landmarks", t0)
        t0 = time.perf_counter()
        nodes = sorted(graph.graph.nodes)
        points = np.array([graph.graph.nodes[n]["xy"] for n in nodes], np.float64).reshape(-1, 2)
        types = _room_types_for_points(
            points, list(self._graph.store), self.config.room_radius_m, self.room_typer
        )
        self._room_conf = {}
        for n, (room, conf) in zip(nodes, types, strict=True):
            graph.set_room_type(n, room)
            self._room_conf[int(n)] = (room, float(conf))
        self._record("room_types", t0)
        nx.freeze(graph.graph)
        self._landmarks = graph
        self._built_frontiers = list(self._frontiers)
        return graph

    # ------------------------------------------------------------------ queries
    @property
    def occupancy(self) -> OccupancyMap:
        """The occupancy map (treat its layers as read-only)."""
        return self._occupancy

    @property
    def scene_graph(self) -> SceneGraph:
        """The scene graph and, as ``scene_graph.store``, the instances (read-only)."""
        return self._graph

    @property
    def frame(self) -> GridFrame:
        """The map's grid frame.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        self._require()
        return self._occupancy.frame

    @property
    def agent_pose(self) -> Pose:
        """The agent's latest pose (the start pose before the first update)."""
        return self._require()

    @property
    def step(self) -> int:
        """Index of the latest update since :meth:`reset` (0 for the first; -1 before it)."""
        return self._step

    def instances(self) -> list[MapInstance]:
        """Copies of the current instances, by id."""
        return [_snapshot(i) for i in self._graph.store]

    def instance(self, instance_id: int) -> MapInstance | None:
        """A copy of the live instance an id stands for (following merges), or None."""
        inst = self._graph.store.get(instance_id)
        return None if inst is None else _snapshot(inst)

    def instances_of(self, label: str, min_share: float = 0.0) -> list[MapInstance]:
        """Copies of the instances whose winning label is ``label`` with at least
        ``min_share`` of the votes, by id."""
        return [_snapshot(i) for i in self._graph.instances_of(label, min_share)]

    def target_candidates(self, category: str, min_share: float = 0.0) -> list[MapInstance]:
        """Copies of the instances that anyone has called ``category``: its vote share is
        above 0 and at least ``min_share`` (the winning label may be another one). Sorted by
        share, then detection count (both descending), then id."""
        found = [
            i
            for i in self._graph.store
            if i.label_share(category) > 0 and i.label_share(category) >= min_share
        ]
        found.sort(key=lambda i: (-i.label_share(category), -i.detection_count, i.id))
        return [_snapshot(i) for i in found]

    def instance_footprint(self, instance_id: int) -> tuple[Int64Array, Int64Array] | None:
        """Read-only rows and cols of the map cells an instance was projected to (its whole
        footprint, including cells a smaller instance shows over), or None."""
        fp = self._footprints.get(self._graph.store.resolve(instance_id))
        return None if fp is None else (fp.rows, fp.cols)

    def instance_footprints(self) -> dict[int, tuple[Int64Array, Int64Array]]:
        """Every projected instance's footprint as :meth:`instance_footprint` gives it:
        live instance id -> read-only ``(rows, cols)``; instances without cells are absent."""
        return {iid: (fp.rows, fp.cols) for iid, fp in self._footprints.items()}

    def frontiers(self) -> list[Frontier]:
        """The latest frontier clusters, largest first (cell arrays read-only)."""
        return list(self._frontiers)

    def nearest_frontier_distance(self, xy: Sequence[float]) -> float:
        """Euclidean distance (m) from world point ``xy`` to the nearest cell of a kept
        frontier cluster; ``math.inf`` without frontiers."""
        if not self._frontier_tree_ok:
            cells = [f.cells for f in self._frontiers]
            self._frontier_tree = (
                cKDTree(np.concatenate(cells).astype(np.float64)) if cells else None
            )
            self._frontier_tree_ok = True
        if self._frontier_tree is None:
            return math.inf
        frame = self._occupancy.frame
        row = (float(xy[1]) - frame.y0) / frame.resolution - 0.5
        col = (float(xy[0]) - frame.x0) / frame.resolution - 0.5
        d, _ = self._frontier_tree.query([row, col])
        return float(d) * frame.resolution

    @property
    def landmarks(self) -> LandmarkGraph | None:
        """The latest landmark graph (its networkx graph frozen), or None before the first
        build."""
        return self._landmarks

    def landmark_frontiers(self) -> list[Frontier]:
        """The frontier clusters the latest landmark graph was built from: a landmark's
        ``frontier_id`` indexes this list (``frontiers()`` changes every step)."""
        return list(self._built_frontiers)

    def landmark_targets(self) -> dict[int, int]:
        """:math:`\\mathcal{D}_t`: landmark id -> the instance it maps to (the live id,
        following merges since the build), for landmarks with an instance target; frontier
        landmarks are ``landmarks.landmarks_for_frontiers()``. Empty without a graph."""
        if self._landmarks is None:
            return {}
        store = self._graph.store
        out: dict[int, int] = {}
        for lm in self._landmarks.landmarks():
            if lm.target is not None:
                iid = store.resolve(lm.target)
                if iid in store:
                    out[lm.id] = iid
        return out

    def room_type_of(self, landmark_id: int) -> str:
        """Room type γ of a landmark (or of the agent's node, id 0) at the latest build;
        ``"unknown"`` when the objects around say nothing.

        Raises:
            UnknownLandmarkError: for an id not in the latest graph (or without a graph).
        """
        return self.room_of(landmark_id)[0]

    def room_of(self, landmark_id: int) -> tuple[str, float]:
        """``(room type, confidence in [0, 1])`` of a landmark, as :meth:`room_type_of`."""
        if self._landmarks is None or landmark_id not in self._room_conf:
            raise UnknownLandmarkError(
                f"landmark {landmark_id!r}: no such landmark in the graph"
                + (" (no graph built yet)" if self._landmarks is None else "")
            )
        return self._room_conf[landmark_id]

    def is_explored(self, xy: Sequence[float]) -> bool:
        """Whether the camera has seen the cell of world point ``xy`` (False off the map)."""
        frame = self._occupancy.frame
        r, c = frame.to_cell(float(xy[0]), float(xy[1]))
        return frame.inside(r, c) and bool(self._occupancy.explored[r, c])

    def timing_summary(self) -> dict[str, dict[str, float]]:
        """Per component with entries: ``n``, ``mean_ms``, ``median_ms``, ``p90_ms``,
        ``total_s``."""
        out: dict[str, dict[str, float]] = {}
        for k, v in self.timings.items():
            if not v:
                continue
            a = np.asarray(v, np.float64)
            out[k] = {
                "n": float(a.size),
                "mean_ms": float(a.mean() * 1e3),
                "median_ms": float(np.median(a) * 1e3),
                "p90_ms": float(np.percentile(a, 90) * 1e3),
                "total_s": float(a.sum()),
            }
        return out
