"""The entry point :func:`build_landmark_graph`: checks the inputs, crops them to rasters,
runs the build steps on a :class:`~cognav.mapping.landmarks.workgraph.WorkGraph` (skeleton,
targets, pruning, fusion, instance views, frontier nodes, snapping), joins the agent, sets
the δ / ε flags and exports a :class:`~cognav.mapping.landmarks.graph.LandmarkGraph` in map
cells with ids ``0`` (agent) and ``1..N`` (landmarks by cell). See
:mod:`cognav.mapping.landmarks` for the algorithm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import networkx as nx
import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray
from cognav.mapping.landmarks.config import LandmarkConfig
from cognav.mapping.landmarks.frontier_nodes import cover_frontiers
from cognav.mapping.landmarks.graph import AGENT_ID, LandmarkGraph
from cognav.mapping.landmarks.rasters import (
    Box,
    TargetLabels,
    crop_box,
    label_targets,
    obstacle_raster,
    visited_cells,
)
from cognav.mapping.landmarks.skeleton import build_skeleton_graph, skeleton_of
from cognav.mapping.landmarks.targets import fuse, prune
from cognav.mapping.landmarks.views import ensure_views
from cognav.mapping.landmarks.workgraph import WorkGraph

__all__ = ["build_landmark_graph"]


def _check_rasters(
    traversable: npt.ArrayLike, obstacles: npt.ArrayLike | None, frame: GridFrame
) -> tuple[BoolArray, BoolArray | None]:
    """The (M, M) bool traversable and obstacle arrays.

    Raises:
        ValueError: either does not have the frame's shape.
    """
    trav_full = np.asarray(traversable, dtype=np.bool_)
    if trav_full.shape != frame.shape:
        raise ValueError(f"traversable has shape {trav_full.shape}, expected {frame.shape}")
    obst_full = None if obstacles is None else np.asarray(obstacles, dtype=np.bool_)
    if obst_full is not None and obst_full.shape != frame.shape:
        raise ValueError(f"obstacles has shape {obst_full.shape}, expected {frame.shape}")
    return trav_full, obst_full


def _agent_attrs(xy: tuple[float, float], cell: tuple[int, int]) -> dict[str, Any]:
    """Node attributes of the agent at world ``xy`` (m), map ``cell`` (row, col)."""
    return {
        "id": AGENT_ID,
        "kind": "agent",
        "xy": xy,
        "cell": cell,
        "target": None,
        "frontier_id": None,
        "target_dist": None,
        "is_frontier": False,
        "explored": True,
        "room_type": None,
        "frontier_m": 0.0,
        "unknown_m2": 0.0,
    }


def _build_crop_graph(
    trav: BoolArray,
    frame: GridFrame,
    targets: TargetLabels,
    obst: npt.NDArray[np.uint8],
    cfg: LandmarkConfig,
) -> tuple[WorkGraph, BoolArray]:
    """Steps 1-6 and 8 on the (h, w) traversable crop: the working graph and the (h, w)
    bool skeleton it was built from."""
    wg = WorkGraph(trav, frame, targets.lab, obst, cfg)
    skel = skeleton_of(trav, cfg, frame.resolution)
    build_skeleton_graph(wg, skel)
    prune(wg, targets.frontier_ids)
    fuse(wg, targets.frontier_ids)
    ensure_views(wg, targets.instances)
    cover_frontiers(wg, targets.frontiers)
    wg.snap_to_traversable()
    return wg, skel


def _attach_agent(wg: WorkGraph, acell: tuple[int, int]) -> int | None:
    """Step 7: join the agent at crop cell ``acell`` to the graph (moved to the nearest
    traversable cell first, that distance in m added to its edge). Its node id, or ``None``
    when it is outside the crop or the graph is empty."""
    trav = wg.trav
    h, w = trav.shape
    if not (0 <= acell[0] < h and 0 <= acell[1] < w and wg.g.number_of_nodes()):
        return None
    start = acell
    snap_len = 0.0
    if not trav[start]:
        _, (ir, ic) = ndimage.distance_transform_edt(~trav, return_indices=True)
        start = (int(ir[start]), int(ic[start]))
        snap_len = math.hypot(start[0] - acell[0], start[1] - acell[1]) * wg.res
    agent_node, ok = wg.attach(start, "agent")
    if ok:
        m = next(iter(wg.g.neighbors(agent_node)))
        wg.g.edges[agent_node, m]["length"] += snap_len
    return agent_node


def _within(
    points: npt.NDArray[np.float64], cells: npt.NDArray[np.float64], radius: float
) -> npt.NDArray[np.bool_]:
    """Per (N, 2) point: whether one of the (K, 2) ``cells`` is within ``radius`` (cells)."""
    if len(cells) == 0 or len(points) == 0:
        return np.zeros(len(points), np.bool_)
    d, _ = cKDTree(cells).query(points, distance_upper_bound=radius + 1e-9)
    return np.asarray(np.isfinite(d), dtype=np.bool_)


def _near_max(
    points: npt.NDArray[np.float64],
    targets: TargetLabels,
    values: Sequence[float],
    radius: float,
) -> npt.NDArray[np.float64]:
    """(N,): for each of the (N, 2) map-cell ``points``, the largest of ``values`` (one per
    frontier cluster, in input order) over the clusters with a cell within ``radius``
    cells; 0.0 where none is."""
    out = np.zeros(len(points), np.float64)
    keep = [k for k, c in enumerate(targets.frontier_clusters) if len(c)]
    if len(points) == 0 or not keep:
        return out
    clusters = [targets.frontier_clusters[k] for k in keep]
    # One tree over every frontier cell, each cell carrying its cluster's value.
    cells = np.concatenate(clusters).astype(np.float64)
    value = np.repeat([float(values[k]) for k in keep], [len(c) for c in clusters])
    tree = cKDTree(cells)
    for i, near in enumerate(tree.query_ball_point(points, radius + 1e-9)):
        if near:
            out[i] = float(value[near].max())
    return out


def _openings(
    points: npt.NDArray[np.float64], targets: TargetLabels, radius: float, res: float
) -> npt.NDArray[np.float64]:
    """(N,) metres: for each of the (N, 2) map-cell ``points``, the length (cells times
    ``res``) of the largest frontier cluster with a cell within ``radius`` cells; 0.0 where
    none is."""
    lengths = [len(c) * res for c in targets.frontier_clusters]
    return _near_max(points, targets, lengths, radius)


def _export(
    wg: WorkGraph,
    others: list[int],
    node_cells: npt.NDArray[np.float64],
    flags: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]],
    opening: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    agent_node: int | None,
    agent_attrs: dict[str, Any],
    box: Box,
) -> Any:
    """The exported networkx graph: the agent as :data:`AGENT_ID`, the ``others`` builder
    nodes as ``1..N`` in order, at their (N, 2) map ``node_cells``, with the per-node
    ``(near a frontier, explored)`` flags and ``opening``: (N,) frontier lengths (m) and
    (N,) areas of the unknown beyond (m²); edge ``cells`` in map cells, ordered from the
    smaller exported id."""
    frame = wg.frame
    near_front, explored = flags
    lengths, unknown = opening
    mapping = {n: i + 1 for i, n in enumerate(others)}
    if agent_node is not None:
        mapping[agent_node] = AGENT_ID
    g: Any = nx.Graph()
    for k, n in enumerate(others):
        a = wg.g.nodes[n]
        cell = (int(node_cells[k, 0]), int(node_cells[k, 1]))
        g.add_node(
            mapping[n],
            id=mapping[n],
            kind=a["kind"],
            xy=frame.to_world(*cell),
            cell=cell,
            target=a["target"],
            frontier_id=a["frontier_id"],
            target_dist=a["target_dist"],
            is_frontier=bool(near_front[k]) or a["frontier_id"] is not None,
            explored=bool(explored[k]),
            room_type=None,
            frontier_m=float(lengths[k]),
            unknown_m2=float(unknown[k]),
        )
    g.add_node(AGENT_ID, **agent_attrs)
    offset = np.array([box[0], box[2]], np.int64)
    for u, v, d in wg.g.edges(data=True):
        mu, mv = mapping[u], mapping[v]
        lo = min(mu, mv)
        p = d["path"] if mapping[d["u0"]] == lo else d["path"][::-1]
        g.add_edge(mu, mv, length=float(d["length"]), cells=np.asarray(p, np.int64) + offset)
    return g


def build_landmark_graph(
    traversable: npt.ArrayLike,
    frame: GridFrame,
    agent_xy: Sequence[float],
    instance_cells: Mapping[int, tuple[npt.ArrayLike, npt.ArrayLike]] | None = None,
    frontiers: Sequence[tuple[int, npt.ArrayLike, npt.ArrayLike]] = (),
    visited: npt.ArrayLike | None = None,
    config: LandmarkConfig | None = None,
    *,
    obstacles: npt.ArrayLike | None = None,
    step: int | None = None,
    frontier_unknown_m2: Sequence[float] | None = None,
) -> LandmarkGraph:
    """Build the landmark graph (see :mod:`cognav.mapping.landmarks` for the algorithm).

    Args:
        traversable: (M, M) bool, cells where the agent's centre may stand.
        frame: the map's :class:`GridFrame` (shape (M, M)).
        agent_xy: the agent's world position (m).
        instance_cells: instance id (>= 1) -> (rows, cols) int arrays of its projected
            footprint cells.
        frontiers: ``(frontier_id, rows, cols)`` per frontier cluster.
        visited: the agent's past positions, as an (M, M) bool trajectory mask or (N, 2) world
            x/y (m); sets the explored flag ε.
        config: parameters; default :class:`LandmarkConfig`.
        obstacles: optional (M, M) bool obstacle cells (e.g. the occupancy map's obstacle
            layer); they block target rays, so walls stop them whatever their thickness.
        step: the step number stored as ``built_step``.
        frontier_unknown_m2: per frontier cluster (in ``frontiers``' order), the area (m²)
            of the unknown space beyond it (:func:`cognav.mapping.frontiers.unknown_beyond`);
            a landmark's ``unknown_m2`` is the largest among the clusters near it. None:
            ``math.inf`` for every cluster (no pockets known).

    Returns:
        The :class:`LandmarkGraph`; the agent is node 0, landmarks are ``1..N``.

    Raises:
        ValueError: a raster that does not have the frame's shape, or
            ``frontier_unknown_m2`` without one value per frontier cluster.
    """
    cfg = config if config is not None else LandmarkConfig()
    trav_full, obst_full = _check_rasters(traversable, obstacles, frame)
    areas = None if frontier_unknown_m2 is None else list(frontier_unknown_m2)
    if areas is not None and len(areas) != len(frontiers):
        raise ValueError(
            f"frontier_unknown_m2 has {len(areas)} values for {len(frontiers)} frontier clusters"
        )

    res = frame.resolution
    ax, ay = float(agent_xy[0]), float(agent_xy[1])
    agent_cell = frame.to_cell(ax, ay)
    agent_attrs = _agent_attrs((ax, ay), agent_cell)
    margin = int(math.ceil(max(cfg.reach_m, cfg.view_max_m) / res)) + 2
    box = crop_box(trav_full, [agent_cell] if frame.inside(*agent_cell) else [], margin)
    if box is None:
        g: Any = nx.Graph()
        g.add_node(AGENT_ID, **agent_attrs)
        return LandmarkGraph(g, frame, built_step=step)
    r0, r1, c0, c1 = box
    trav = trav_full[r0:r1, c0:c1]
    targets = label_targets(instance_cells, frontiers, box)
    obst = obstacle_raster(obst_full, targets.lab, box, cfg, res)
    wg, skel = _build_crop_graph(trav, frame, targets, obst, cfg)
    agent_node = _attach_agent(wg, (agent_cell[0] - r0, agent_cell[1] - c0))
    # Landmarks ordered by cell: they become ids 1..N.
    others = sorted((n for n in wg.g.nodes if n != agent_node), key=lambda n: (wg.cell(n), n))
    node_cells = np.array([wg.cell(n) for n in others], np.float64).reshape(-1, 2) + (r0, c0)
    # Near a frontier: within frontier_near_m of one of its cells, i.e. a nonzero opening.
    near = cfg.frontier_near_m / res
    opening = _openings(node_cells, targets, near, res)
    near_front = opening > 0.0
    if areas is None:  # nothing measured: every frontier open
        unknown = np.where(near_front, math.inf, 0.0)
    else:
        unknown = _near_max(node_cells, targets, areas, near)
    explored = _within(node_cells, visited_cells(visited, frame), cfg.explored_m / res)
    g = _export(
        wg,
        others,
        node_cells,
        (near_front, explored),
        (opening, unknown),
        agent_node,
        agent_attrs,
        box,
    )
    sr, sc = np.nonzero(skel)
    skel_cells = np.stack([sr + r0, sc + c0], axis=1).astype(np.int64)
    return LandmarkGraph(g, frame, skeleton_cells=skel_cells, built_step=step)
