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

:meth:`CognitiveMap.visualize` draws a top-down picture (world y up) of everything.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar

import cv2
import networkx as nx
import numpy as np
import numpy.typing as npt
from pydantic import Field
from scipy.spatial import cKDTree

from cognav.core.config import Config
from cognav.core.errors import InputFileError
from cognav.core.frames import GridFrame
from cognav.core.types import ByteArray, Detection, Observation, Pose
from cognav.mapping.frontiers import Frontier, cluster_frontiers, frontier_cells
from cognav.mapping.instances import InstanceConfig, InstanceStore, Int64Array, MapInstance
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
from cognav.scenes.categories import category_colour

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
_RGB = tuple[int, int, int]

# Colours of :meth:`CognitiveMap.visualize` (RGB).
_UNKNOWN: _RGB = (228, 228, 228)
_FREE: _RGB = (255, 255, 255)
_OBSTACLE: _RGB = (75, 75, 75)
_FRONTIER: _RGB = (0, 170, 255)
_PATH: _RGB = (230, 40, 40)
_AGENT: _RGB = (200, 0, 0)
_EDGE: _RGB = (90, 110, 200)
_FRONTIER_LINE: _RGB = (0, 130, 210)
_LANDMARK_TEXT: _RGB = (20, 20, 110)
_TARGET: _RGB = (255, 0, 160)
_KIND_COLOUR: dict[str, _RGB] = {
    "junction": (60, 80, 190),
    "leaf": (20, 140, 60),
    "instance_view": (150, 60, 200),
    "frontier": (240, 130, 0),
    "agent": _AGENT,
}
_FONT = cv2.FONT_HERSHEY_SIMPLEX
#: Pictures narrower than this (pixels) are padded so that the caption fits.
_MIN_WIDTH = 600
_HALO = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))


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

    Raises:
        ConfigError: naming the field (``cognitive_map.<field>``, nested configs with their
            full dotted path), for a value of the wrong type or out of range.
    """

    _section: ClassVar[str] = "cognitive_map"

    occupancy: OccupancyConfig = Field(default_factory=OccupancyConfig)
    instances: InstanceConfig = Field(default_factory=InstanceConfig)
    relations: RelationConfig = Field(default_factory=RelationConfig)
    landmarks: LandmarkConfig = Field(default_factory=LandmarkConfig)
    landmark_every: Annotated[int, Field(ge=1)] | None = None
    scene_graph_every: int = Field(default=1, ge=1)
    frontier_min_cells: int = Field(default=10, ge=1)
    frontier_max_cells: Annotated[int, Field(ge=1)] | None = None
    room_radius_m: float = Field(default=2.5, gt=0, allow_inf_nan=False)
    wall_hint_radius_m: float = Field(default=0.2, ge=0, allow_inf_nan=False)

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

    def update(self, observation: Observation, detections: Sequence[Detection]) -> None:
        """Integrate one observation and its detections (module docstring for the order).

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
            )
            self._record("scene_graph", t0)
            t0 = time.perf_counter()
            self._project(changed)
            self._record("projection", t0)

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
            occ.clear_instance(drop)
            if old is not None:
                dirty.append(old.box)
            todo.add(store.resolve(keep))
        todo = {i for i in todo if i in store}
        for gone in [i for i in self._footprints if i not in store]:
            old = self._footprints.pop(gone)
            occ.clear_instance(gone)
            dirty.append(old.box)
        for iid in sorted(todo):
            old = self._footprints.pop(iid, None)
            if old is not None:
                occ.clear_instance(iid)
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
        mask = frontier_cells(occ.explored, occ.obstacle, occ.crop_box(1))
        clusters = cluster_frontiers(
            mask, occ.frame, cfg.frontier_min_cells, cfg.frontier_max_cells
        )
        for f in clusters:
            f.cells.flags.writeable = False
        self._frontiers = clusters
        self._frontier_tree = None
        self._frontier_tree_ok = False

    def _build_landmarks(self) -> LandmarkGraph:
        occ = self._occupancy
        pose = self._require()
        step = max(self._step, 0)
        t0 = time.perf_counter()
        # The trajectory cells as world points, found in the written box only (cheaper
        # than handing over the whole M x M mask; the same explored flags).
        r0, r1, c0, c1 = occ.crop_box()
        vr, vc = np.nonzero(occ.visited[r0:r1, c0:c1])
        vx, vy = occ.frame.cells_to_world(vr + r0, vc + c0)
        graph = build_landmark_graph(
            occ.traversable(),
            occ.frame,
            (pose.x, pose.y),
            instance_cells={i: (fp.rows, fp.cols) for i, fp in self._footprints.items()},
            frontiers=[(f.id, f.cells[:, 0], f.cells[:, 1]) for f in self._frontiers],
            visited=np.stack([vx, vy], axis=1),
            config=self.config.landmarks,
            obstacles=occ.obstacle,
            step=step,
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

    # ------------------------------------------------------------ visualisation
    def visualize(
        self,
        target: str | None = None,
        path: Sequence[Pose] | None = None,
        highlight_landmark: int | None = None,
        margin_m: float = 1.0,
        max_scale: int = 4,
        target_px: int = 900,
    ) -> ByteArray:
        """A top-down RGB picture (H, W, 3) uint8 of the map around the explored area,
        world y up and x to the right, with a caption and legend bar on top.

        Cells: unknown light grey, explored free white, obstacles dark grey, frontier
        clusters sky blue, the trajectory layer red (when no ``path`` is given). Instances:
        their projected cells in the category colour over a paler convex hull, with a
        ``label#id`` text; instances whose winning label is ``target`` are boxed in magenta
        with a larger label. Landmark graph: edges as thin blue polylines, landmarks as dots
        coloured by kind with their ids, a line from every landmark to its target (instance
        centroid or frontier anchor; thick magenta for target-category instances);
        ``highlight_landmark`` gets a ring. ``path`` poses are drawn as a red polyline; the
        agent's pose as a red arrow. The crop (``margin_m`` around everything written, the
        agent and the path) is scaled up by an integer factor (at most ``max_scale``)
        towards ``target_px`` pixels on its longer side.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        pose = self._require()
        occ = self._occupancy
        view = _View.around(
            occ,
            [(p.x, p.y) for p in (path or ())] + [(pose.x, pose.y)],
            margin_m,
            max_scale,
            target_px,
        )
        store = self._graph.store
        target_ids = {i.id for i in store if target is not None and i.label == target}
        img = view.upscale(self._cell_image(view, trajectory=path is None))
        for iid in sorted(target_ids):
            fp = self._footprints.get(iid)
            if fp is not None:
                a = view.cell_px(fp.box[1] + 1.0, fp.box[2])
                b = view.cell_px(fp.box[0], fp.box[3] + 1.0)
                pad = max(2, view.scale)
                cv2.rectangle(img, (a[0] - pad, a[1] - pad), (b[0] + pad, b[1] + pad), _TARGET, 2)
        self._draw_landmark_lines(img, view, target_ids)
        thick = 2 if view.scale >= 2 else 1
        if path:
            pts = np.array([view.px(p.x, p.y) for p in path], np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, _PATH, thick, cv2.LINE_AA)
        ax, ay = view.px(pose.x, pose.y)
        arrow = max(12, 7 * view.scale)
        tip = (
            int(round(ax + arrow * math.cos(pose.yaw))),
            int(round(ay - arrow * math.sin(pose.yaw))),
        )
        cv2.circle(img, (ax, ay), max(3, 2 * view.scale), _AGENT, -1, cv2.LINE_AA)
        cv2.arrowedLine(img, (ax, ay), tip, _AGENT, thick, cv2.LINE_AA, tipLength=0.35)
        labels = _Labels(img.shape[1], img.shape[0])
        self._draw_landmark_dots(img, view, highlight_landmark, labels, ids=False)
        self._draw_instance_labels(view, target_ids, labels)
        self._draw_landmark_dots(img, view, highlight_landmark, labels, ids=True)
        labels.draw(img)
        if img.shape[1] < _MIN_WIDTH:  # room for the caption: pad on the right
            filler = np.empty((img.shape[0], _MIN_WIDTH - img.shape[1], 3), np.uint8)
            filler[...] = _UNKNOWN
            img = np.concatenate([img, filler], axis=1)
        return np.ascontiguousarray(
            np.concatenate([self._caption(img.shape[1], target, len(target_ids)), img])
        )

    def _cell_image(self, view: _View, trajectory: bool) -> ByteArray:
        """(h, w, 3) uint8 RGB of the crop's cells, map row order (not flipped)."""
        occ = self._occupancy
        r0, r1, c0, c1 = view.box
        h, w = r1 - r0, c1 - c0
        sl = (slice(r0, r1), slice(c0, c1))
        img = np.empty((h, w, 3), np.uint8)
        img[...] = _UNKNOWN
        img[occ.explored[sl]] = _FREE
        img[occ.obstacle[sl]] = _OBSTACLE
        for f in self._frontiers:
            rr, cc = f.cells[:, 0] - r0, f.cells[:, 1] - c0
            ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            img[rr[ok], cc[ok]] = _FRONTIER
        if trajectory:
            img[occ.visited[sl]] = _PATH
        store = self._graph.store
        colours: dict[int, _RGB] = {i.id: category_colour(i.label) for i in store}
        # Pale convex hulls (largest first, like the instance layer), then the cells.
        hull_ids = np.zeros((h, w), np.int32)
        for iid in sorted(self._footprints, key=lambda i: (-self._footprints[i].size, i)):
            fp = self._footprints[iid]
            pts = np.stack([fp.cols - c0, fp.rows - r0], axis=1).astype(np.int32)
            if pts.shape[0] >= 3:
                cv2.fillConvexPoly(hull_ids, cv2.convexHull(pts.reshape(-1, 1, 2)), int(iid))
        ids = occ.instance_ids[sl]
        for layer, alpha in ((hull_ids, 0.45), (ids, 1.0)):
            has = layer > 0
            if not has.any():
                continue
            pal = np.zeros((int(layer.max()) + 1, 3), np.float64)
            for iid, col in colours.items():
                if iid < pal.shape[0]:
                    pal[iid] = col
            sel = has & np.isin(layer, list(colours))
            mixed = alpha * pal[layer[sel]] + (1.0 - alpha) * img[sel].astype(np.float64)
            img[sel] = np.clip(np.rint(mixed), 0, 255).astype(np.uint8)
        return img

    def _draw_landmark_lines(self, img: ByteArray, view: _View, target_ids: set[int]) -> None:
        """Landmark graph edges and landmark -> target lines."""
        lg = self._landmarks
        if lg is None:
            return
        store = self._graph.store
        for line in lg.edge_polylines():
            pts = np.array([view.px(float(x), float(y)) for x, y in line], np.int32)
            cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, _EDGE, 1, cv2.LINE_AA)
        fronts = {f.id: f for f in self._built_frontiers}
        for lm in lg.landmarks():
            end: tuple[float, float] | None = None
            colour: _RGB = _FRONTIER_LINE
            width = 1
            if lm.target is not None:
                hit = store.get(lm.target)
                if hit is not None:
                    cxy = hit.centroid
                    end = (float(cxy[0]), float(cxy[1]))
                    if hit.id in target_ids:
                        colour, width = _TARGET, 3 if view.scale >= 2 else 2
                    else:
                        colour = _darker(category_colour(hit.label), 0.8)
            elif lm.frontier_id is not None and lm.frontier_id in fronts:
                end = fronts[lm.frontier_id].anchor
            if end is not None:
                cv2.line(img, view.px(*lm.xy), view.px(*end), colour, width, cv2.LINE_AA)

    def _draw_landmark_dots(
        self,
        img: ByteArray,
        view: _View,
        highlight: int | None,
        labels: _Labels,
        ids: bool,
    ) -> None:
        """Landmark dots (``ids=False``; labels avoid them) or their id labels (queued)."""
        lg = self._landmarks
        if lg is None:
            return
        rad = max(2, view.scale + 1)
        font = 0.33 if view.scale < 2 else 0.38
        for lm in lg.landmarks():
            p = view.px(*lm.xy)
            if not ids:
                cv2.circle(img, p, rad, _KIND_COLOUR.get(lm.kind, _EDGE), -1, cv2.LINE_AA)
                if lm.id == highlight:
                    cv2.circle(img, p, rad + 6, _TARGET, 2, cv2.LINE_AA)
                labels.block((p[0] - rad, p[1] - rad, p[0] + rad, p[1] + rad))
                continue
            big = lm.id == highlight
            labels.add(
                str(lm.id),
                p,
                0.55 if big else font,
                _TARGET if big else _LANDMARK_TEXT,
                thickness=2 if big else 1,
                anchor_gap=rad + 1,
            )

    def _draw_instance_labels(self, view: _View, target_ids: set[int], labels: _Labels) -> None:
        """Queue ``label#id`` at each projected instance's centroid; target instances first
        (they get the best places), larger and in magenta."""
        font = 0.36 if view.scale < 2 else 0.45
        store = self._graph.store
        for inst in sorted(store, key=lambda i: (i.id not in target_ids, i.id)):
            if inst.id not in self._footprints:
                continue
            cen = inst.centroid
            is_t = inst.id in target_ids
            labels.add(
                f"{inst.label.replace('_', ' ')}#{inst.id}",
                view.px(float(cen[0]), float(cen[1])),
                font * (1.25 if is_t else 1.0),
                _TARGET if is_t else _darker(category_colour(inst.label)),
                thickness=2 if is_t else 1,
            )

    def _caption(self, width: int, target: str | None, n_targets: int) -> ByteArray:
        """(44, width, 3) uint8 bar: the state on the first line, the legend on the second."""
        lg = self._landmarks
        text = f"step {max(self._step, 0)}"
        if target is not None:
            text += f" | target {target.replace('_', ' ')}: {n_targets} found"
        text += f" | instances {len(self._graph.store)} | frontiers {len(self._frontiers)}"
        if lg is not None:
            text += f" | landmarks {len(lg) - 1} (built at step {lg.built_step})"
        bar = np.full((44, width, 3), 255, np.uint8)
        cv2.putText(bar, text, (4, 15), _FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
        x = 4
        legend: list[tuple[str, _RGB, bool]] = [
            ("junction", _KIND_COLOUR["junction"], True),
            ("leaf", _KIND_COLOUR["leaf"], True),
            ("instance view", _KIND_COLOUR["instance_view"], True),
            ("frontier lm", _KIND_COLOUR["frontier"], True),
            ("frontier", _FRONTIER, False),
            ("obstacle", _OBSTACLE, False),
            ("path/agent", _PATH, False),
        ]
        for name, colour, dot in legend:
            if dot:
                cv2.circle(bar, (x + 5, 33), 5, colour, -1, cv2.LINE_AA)
            else:
                cv2.rectangle(bar, (x, 28), (x + 10, 38), colour, -1)
            cv2.putText(bar, name, (x + 14, 37), _FONT, 0.38, (40, 40, 40), 1, cv2.LINE_AA)
            x += 14 + cv2.getTextSize(name, _FONT, 0.38, 1)[0][0] + 12
            if x > width - 60:
                break
        return bar

    def save_png(
        self,
        path: str | Path,
        target: str | None = None,
        trajectory: Sequence[Pose] | None = None,
        highlight_landmark: int | None = None,
    ) -> Path:
        """Write :meth:`visualize` (``trajectory`` is its ``path``) to a PNG; returns the path.

        Raises:
            InputFileError: if the file cannot be written.
        """
        out = Path(path)
        img = self.visualize(target, trajectory, highlight_landmark)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            ok = cv2.imwrite(str(out), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        except (OSError, cv2.error) as exc:
            raise InputFileError(out, f"cannot write the map picture: {exc}") from exc
        if not ok:
            raise InputFileError(out, "cannot write the map picture (cv2.imwrite failed)")
        return out


_Box = tuple[int, int, int, int]  # x0, y0, x1, y1 pixels


@dataclass(frozen=True)
class _View:
    """A picture's crop ``box`` (row_start, row_stop, col_start, col_stop) of the map,
    drawn ``scale`` pixels per cell with world y up."""

    frame: GridFrame
    box: tuple[int, int, int, int]
    scale: int

    @classmethod
    def around(
        cls,
        occ: OccupancyMap,
        points: Sequence[tuple[float, float]],
        margin_m: float,
        max_scale: int,
        target_px: int,
    ) -> _View:
        frame = occ.frame
        m = occ.config.size
        mg = int(math.ceil(max(margin_m, 0.0) / frame.resolution))
        r0, r1, c0, c1 = occ.crop_box(mg)
        if occ.bounds is None:  # nothing written yet: just the points
            r0, r1, c0, c1 = m, 0, m, 0
        for x, y in points:
            r, c = frame.to_cell(x, y)
            r0, r1 = max(min(r0, r - mg), 0), min(max(r1, r + mg + 1), m)
            c0, c1 = max(min(c0, c - mg), 0), min(max(c1, c + mg + 1), m)
        if r1 <= r0 or c1 <= c0:
            r0, r1, c0, c1 = 0, m, 0, m
        scale = int(max(1, min(max_scale, target_px // max(r1 - r0, c1 - c0))))
        return cls(frame, (r0, r1, c0, c1), scale)

    def upscale(self, cells: ByteArray) -> ByteArray:
        """Flip a (h, w, 3) cell image to y up and repeat every cell ``scale`` times."""
        img = cells[::-1]
        if self.scale > 1:
            img = np.repeat(np.repeat(img, self.scale, axis=0), self.scale, axis=1)
        return np.ascontiguousarray(img)

    def cell_px(self, row: float, col: float) -> tuple[int, int]:
        """Pixel ``(x, y)`` of a continuous cell position (cell ``(r, c)`` spans
        ``[r, r + 1) x [c, c + 1)``)."""
        r0, r1, c0, _ = self.box
        return int(round((col - c0) * self.scale)), int(round((r1 - r0 - (row - r0)) * self.scale))

    def px(self, x: float, y: float) -> tuple[int, int]:
        """Pixel ``(x, y)`` of a world point (metres)."""
        f = self.frame
        return self.cell_px((y - f.y0) / f.resolution, (x - f.x0) / f.resolution)


def _darker(c: _RGB, f: float = 0.55) -> _RGB:
    return (int(c[0] * f), int(c[1] * f), int(c[2] * f))


class _Labels:
    """Text labels placed greedily so that they do not overlap, then drawn together.

    :meth:`add` places a label at the first free spot near its anchor (earlier labels have
    priority); :meth:`draw` paints them in reverse order, so that where no spot was free the
    label placed first (the more important one) stays on top. ``width``/``height``: the
    image size in pixels.
    """

    def __init__(self, width: int, height: int) -> None:
        self.width = width
        self.height = height
        self.boxes: list[_Box] = []
        self.queue: list[tuple[str, tuple[int, int], float, _RGB, int]] = []

    def block(self, box: _Box) -> None:
        """Keep labels off a pixel box ``(x0, y0, x1, y1)``."""
        self.boxes.append(box)

    def _free(self, b: _Box) -> bool:
        return not any(
            p[0] < b[2] and b[0] < p[2] and p[1] < b[3] and b[1] < p[3] for p in self.boxes
        )

    def add(
        self,
        text: str,
        at: tuple[int, int],
        scale: float,
        colour: _RGB,
        thickness: int = 1,
        anchor_gap: int | None = None,
    ) -> None:
        """Place ``text`` near pixel ``at``: centred on it (or just above, below, beside),
        or with ``anchor_gap`` beside it (the four corners, then above and below, then
        twice as far); the first spot that overlaps no earlier box wins, else the first."""
        (tw, th), base = cv2.getTextSize(text, _FONT, scale, thickness)
        step_y = th + base + 2
        x, y = at
        if anchor_gap is None:
            cx, cy = x - tw // 2, y + th // 2
            origins = [(cx, cy + k * step_y) for k in (0, 1, -1, 2, -2)]
            origins += [
                (cx + sx * (tw // 2 + 4), cy + k * step_y) for k in (0, 1, -1) for sx in (1, -1)
            ]
        else:
            origins = []
            for g in (anchor_gap, 2 * anchor_gap + th):
                origins += [
                    (x + g, y - g),
                    (x + g, y + g + th),
                    (x - g - tw, y - g),
                    (x - g - tw, y + g + th),
                    (x - tw // 2, y - g - base - 1),
                    (x - tw // 2, y + g + th + 1),
                ]

        def clamp(o: tuple[int, int]) -> tuple[tuple[int, int], _Box]:
            ox = int(min(max(o[0], 1), max(self.width - tw - 1, 1)))
            oy = int(min(max(o[1], th + 1), max(self.height - base - 1, th + 1)))
            return (ox, oy), (ox - 1, oy - th - 1, ox + tw + 1, oy + base)

        spots = [clamp(o) for o in origins]
        origin, box = next((s for s in spots if self._free(s[1])), spots[0])
        self.boxes.append(box)
        self.queue.append((text, origin, scale, colour, thickness))

    def draw(self, img: ByteArray) -> None:
        """Paint the queued labels with a white halo, the first placed last."""
        white = (255, 255, 255)
        for text, (x, y), scale, colour, thickness in reversed(self.queue):
            # The halo: the same text shifted by one pixel each way (a thicker stroke would
            # not do: OpenCV 5's font advances thicker glyphs further).
            for dx, dy in _HALO:
                cv2.putText(
                    img, text, (x + dx, y + dy), _FONT, scale, white, thickness, cv2.LINE_AA
                )
            cv2.putText(img, text, (x, y), _FONT, scale, colour, thickness, cv2.LINE_AA)
