"""The landmark graph: a Reduced Voronoi Diagram of the traversable area with landmark targets.

This is the paper's landmark graph :math:`\\mathcal{L}_t` (supplement, "Details of Landmark
Graph"), built from plain arrays so that it does not depend on how the occupancy map or the
scene graph are stored:

1. **Generalized Voronoi Diagram.** The traversable cells (where the agent's centre may stand)
   are cropped to their bounding box plus a margin, cleaned (a 4-connected binary opening of
   ``open_radius_cells`` removes one-cell jaggies that would grow spurs, but the thin passages
   it would cut between two parts are put back, so connectivity is kept; holes up to
   ``hole_area_m2`` are filled and islands up to ``min_component_m2`` dropped) and skeletonized
   with :func:`skimage.morphology.skeletonize` (Zhang-Suen thinning).
2. **Reduced Voronoi Diagram.** Skeleton pixels with a number of skeleton neighbours other than
   two are node pixels; 8-connected clusters of them are one node each. A numba kernel traces
   the skeleton branches between them; edge lengths are the sum of pixel steps (1 or √2 cells)
   times the resolution, in metres. Degree-2 nodes are dissolved into their edges (except where
   that would create a parallel edge or self-loop: those keep a waypoint node so that loops of
   the skeleton stay loops in the graph). Leaf branches shorter than ``prune_m`` that do not
   point at an instance are pruned (``prune_rounds`` times).
3. **Landmark-instance mapping** :math:`\\mathcal{D}_t`. The *rule*: each leaf casts a fan of
   ``n_rays`` rays, ``±cone_deg`` around its branch direction (from the point ``direction_m``
   back along the branch to the leaf), up to ``reach_m``. A ray stops at the first instance
   or frontier cell (a hit), at an obstacle cell (when ``obstacles`` is given; those within
   ``obstacle_grace_m`` of an instance's cells excepted, as likely undetected parts of it), or
   once it has
   crossed more than ``los_gap_m`` of non-traversable cells (this lets it cross the band the
   agent radius leaves around an object but not a wall with that band on both sides). The
   leaf's target is the nearest hit over the fan (ties: the ray closest to the branch axis);
   ``target_dist`` is that distance in metres. An isolated skeleton point casts 16 rays all
   around.
4. **Fusion.** Leaves with the same target (instance or frontier cluster) are fused greedily,
   closest-to-target first: a leaf within ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (along
   the graph) of an already kept leaf of that target is removed with its branch.
5. **Two views per instance.** An instance with fewer than ``min_views`` landmarks gets
   ``instance_view`` nodes on the skeleton (the branch is split there), at ``view_min_m`` to
   ``view_max_m`` from its footprint, with line of sight (the same ray rule, except that
   other instances' cells neither stop the ray nor count towards ``los_gap_m``: a bottle is
   seen across the counter it stands on) and seeing it from an
   angle at least ``view_sep_deg`` away from its other landmarks (around the footprint's
   centroid); the nearest such point wins. If none qualifies, the point seeing it from the most
   different angle at least ``view_min_sep_m`` from its other landmarks is taken; failing
   skeleton points, traversable cells are tried and connected to the graph like the agent.
6. **Frontiers.** A frontier cluster that no landmark maps to gets a ``frontier`` node at its
   traversable cell nearest to its centroid (connected like the agent), or failing that at the
   skeleton point nearest to the cluster within ``reach_m``.
7. **Agent.** The agent's position is a node (id 0, kind ``"agent"``) joined to the nearest
   skeleton point or node that it sees along a straight traversable segment (of the
   ``attach_candidates`` nearest), else by the shortest traversable path
   (:class:`skimage.graph.MCP_Geometric`) to the skeleton; a branch it joins is split there
   by a ``junction``. The agent is a pendant node, so no landmark-to-landmark path runs
   through it. An agent off the traversable area is first moved to the nearest traversable
   cell (that distance is added to its edge).
8. **Flags.** ``is_frontier`` (δ): the landmark maps to a frontier cluster or lies within
   ``frontier_near_m`` of a frontier cell. ``explored`` (ε): a visited position (trajectory)
   lies within ``explored_m`` of it. ``room_type`` (γ) is left ``None`` for others to fill.

Landmark ids are ``1..N`` ordered by map cell (row, then column); they are not stable across
rebuilds. Paths and distances are networkx Dijkstra over edge lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal, TypeVar, cast

import networkx as nx
import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage.graph import MCP_Geometric
from skimage.morphology import skeletonize

from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray

__all__ = [
    "AGENT_ID",
    "DIRECTIONS",
    "HERE",
    "KINDS",
    "Landmark",
    "LandmarkConfig",
    "LandmarkGraph",
    "LandmarkKind",
    "UnknownLandmarkError",
    "build_landmark_graph",
    "should_rebuild",
]

LandmarkKind = Literal["agent", "junction", "leaf", "instance_view", "frontier"]
#: The node kinds. ``junction``: a skeleton branch point (or a waypoint that keeps a skeleton
#: loop a loop, or the point where the agent's edge joins a branch); ``leaf``: a skeleton end
#: point; ``instance_view``: a point added so that an
#: instance is seen from a second side; ``frontier``: a point added for an unreached frontier.
KINDS: tuple[LandmarkKind, ...] = ("agent", "junction", "leaf", "instance_view", "frontier")
#: Node id of the agent.
AGENT_ID = 0
#: Directions relative to the agent's heading, 45° sectors counter-clockwise from ahead.
DIRECTIONS: tuple[str, ...] = (
    "ahead",
    "ahead-left",
    "left",
    "behind-left",
    "behind",
    "behind-right",
    "right",
    "ahead-right",
)
#: Direction of a landmark closer than ``HERE_M`` to the agent.
HERE = "here"
HERE_M = 0.25

IntPairs = npt.NDArray[np.int64]
_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


class UnknownLandmarkError(CognavError):
    """A landmark id that is not in the graph (e.g. one an LLM made up)."""


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class LandmarkConfig:
    """Parameters of :func:`build_landmark_graph` (metres, degrees, cells where named).

    Raises:
        CognavError: a field out of range; the message names the field.
    """

    #: Rebuild period in steps (see :func:`should_rebuild`).
    rebuild_every: int = 10
    #: Radius (cells) of the 4-connected opening applied before skeletonizing; 0 = none.
    open_radius_cells: int = 1
    #: Non-traversable holes up to this area (m²) are filled before skeletonizing.
    hole_area_m2: float = 0.08
    #: Traversable islands up to this area (m²) are ignored.
    min_component_m2: float = 0.1
    #: Leaf branches shorter than this (m) that point at no instance are pruned.
    prune_m: float = 0.3
    prune_rounds: int = 3
    #: Length (m) of the branch end used for a leaf's direction.
    direction_m: float = 0.5
    #: Range (m), half-angle (deg) and ray count of a leaf's target fan.
    reach_m: float = 1.5
    cone_deg: float = 30.0
    n_rays: int = 5
    #: Non-traversable distance (m) a ray may cross before it is blocked.
    los_gap_m: float = 0.45
    #: With ``obstacles``: obstacle cells this close (m) to an instance's cells do not block.
    obstacle_grace_m: float = 0.15
    #: Leaves of one target closer than ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (graph) fuse.
    fuse_m: float = 1.0
    fuse_graph_m: float = 2.5
    #: Landmarks guaranteed per instance, where the skeleton or traversable cells allow.
    min_views: int = 2
    view_min_m: float = 0.25
    view_max_m: float = 2.0
    view_sep_deg: float = 45.0
    view_min_sep_m: float = 0.75
    #: δ: within this distance (m) of a frontier cell.
    frontier_near_m: float = 1.0
    #: ε: a visited position within this distance (m).
    explored_m: float = 0.75
    #: Nearest skeleton points tried for a straight connection of the agent / added points.
    attach_candidates: int = 12

    def __post_init__(self) -> None:
        positive = {
            "reach_m",
            "direction_m",
            "fuse_m",
            "fuse_graph_m",
            "view_max_m",
            "frontier_near_m",
            "explored_m",
        }
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise CognavError(f"LandmarkConfig.{f.name}: must be a finite number, got {v!r}")
            if f.type in ("int", int) and not isinstance(v, int):
                raise CognavError(f"LandmarkConfig.{f.name}: must be an integer, got {v!r}")
            if v < 0:
                raise CognavError(f"LandmarkConfig.{f.name}: must be >= 0, got {v!r}")
            if f.name in positive and v <= 0:
                raise CognavError(f"LandmarkConfig.{f.name}: must be > 0, got {v!r}")
        if self.rebuild_every < 1:
            raise CognavError(
                f"LandmarkConfig.rebuild_every: must be >= 1, got {self.rebuild_every}"
            )
        if self.n_rays < 1:
            raise CognavError(f"LandmarkConfig.n_rays: must be >= 1, got {self.n_rays}")
        if self.cone_deg > 180:
            raise CognavError(f"LandmarkConfig.cone_deg: must be <= 180, got {self.cone_deg}")
        if self.view_sep_deg > 180:
            raise CognavError(
                f"LandmarkConfig.view_sep_deg: must be <= 180, got {self.view_sep_deg}"
            )
        if self.view_min_m >= self.view_max_m:
            raise CognavError(
                f"LandmarkConfig.view_min_m: must be < view_max_m ({self.view_max_m}), "
                f"got {self.view_min_m}"
            )


def should_rebuild(
    step: int, last_build_step: int | None, every: int = 10, force: bool = False
) -> bool:
    """Whether the landmark graph is due at ``step``: on demand (``force``), when it was never
    built (``last_build_step is None``), or ``every`` steps after the last build."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    return force or last_build_step is None or step - last_build_step >= every


# --------------------------------------------------------------------------- the graph


@dataclass(frozen=True)
class Landmark:
    """One node of the landmark graph.

    ``xy``: world position (m); ``cell``: its map cell ``(row, col)``; ``target``: the instance
    id it maps to (:math:`\\mathcal{D}_t`) or ``None``; ``frontier_id``: the frontier cluster it
    maps to or ``None``; ``target_dist``: metres from the landmark to that target's nearest
    cell seen (``None`` without a target); ``is_frontier`` (δ), ``explored`` (ε),
    ``room_type`` (γ, filled by the scene graph's room typing, else ``None``).
    """

    id: int
    kind: LandmarkKind
    xy: tuple[float, float]
    cell: tuple[int, int]
    target: int | None
    frontier_id: int | None
    target_dist: float | None
    is_frontier: bool
    explored: bool
    room_type: str | None


class LandmarkGraph:
    """The landmark graph: a networkx ``Graph`` (``self.graph``) with integer node ids.

    Node attributes: ``id``, ``kind``, ``xy`` (world m), ``cell`` (row, col), ``target``,
    ``frontier_id``, ``target_dist``, ``is_frontier``, ``explored``, ``room_type``; edge
    attributes: ``length`` (m) and ``cells`` ((K, 2) int64 map cells of the skeleton path
    strictly between the two ends, ordered from the smaller id). The agent is node
    :data:`AGENT_ID`.
    """

    def __init__(
        self,
        graph: Any,
        frame: GridFrame,
        skeleton_cells: IntPairs | None = None,
        built_step: int | None = None,
    ) -> None:
        self.graph: Any = graph
        self.frame = frame
        #: (N, 2) int64 map cells (row, col) of the skeleton, for drawing.
        self.skeleton_cells: IntPairs = (
            np.zeros((0, 2), np.int64) if skeleton_cells is None else skeleton_cells
        )
        self.built_step = built_step
        self._from_agent: tuple[dict[int, float], dict[int, list[int]]] | None = None

    # ---- nodes

    def __len__(self) -> int:
        return int(self.graph.number_of_nodes())

    def __contains__(self, node: object) -> bool:
        return bool(self.graph.has_node(node))

    def node(self, node: int) -> Landmark:
        """The :class:`Landmark` record of a node (the agent included)."""
        self._check(node)
        a = self.graph.nodes[node]
        return Landmark(
            id=int(node),
            kind=a["kind"],
            xy=a["xy"],
            cell=a["cell"],
            target=a["target"],
            frontier_id=a["frontier_id"],
            target_dist=a["target_dist"],
            is_frontier=a["is_frontier"],
            explored=a["explored"],
            room_type=a["room_type"],
        )

    @property
    def agent(self) -> Landmark:
        """The agent's node."""
        return self.node(AGENT_ID)

    def landmarks(self) -> list[Landmark]:
        """All nodes other than the agent, by id."""
        return [self.node(n) for n in sorted(self.graph.nodes) if n != AGENT_ID]

    def landmarks_for_instance(self, instance_id: int) -> list[Landmark]:
        """Landmarks that map to the instance (:math:`\\mathcal{D}_t(l) = n`)."""
        return [lm for lm in self.landmarks() if lm.target == instance_id]

    def landmarks_for_frontiers(self) -> list[Landmark]:
        """Landmarks with the frontier property δ (the Broad Search candidates)."""
        return [lm for lm in self.landmarks() if lm.is_frontier]

    def nearest_landmark(self, xy: Sequence[float]) -> Landmark | None:
        """The landmark nearest (Euclidean) to a world point; ``None`` if there is none."""
        best: Landmark | None = None
        best_d = math.inf
        for lm in self.landmarks():
            d = math.hypot(lm.xy[0] - float(xy[0]), lm.xy[1] - float(xy[1]))
            if d < best_d:
                best, best_d = lm, d
        return best

    def set_room_type(self, node: int, room_type: str | None) -> None:
        """Fill the room-type slot γ of a landmark."""
        self._check(node)
        self.graph.nodes[node]["room_type"] = room_type

    # ---- edges, paths and distances

    def edges(self) -> list[tuple[int, int, float]]:
        """``(a, b, length_m)`` for every edge, ``a < b``, sorted."""
        return sorted(
            (min(a, b), max(a, b), float(d["length"])) for a, b, d in self.graph.edges(data=True)
        )

    def edge_polylines(self) -> list[npt.NDArray[np.float64]]:
        """(K, 2) world x/y polylines of the edges (ends included), for drawing."""
        out = []
        for a, b, d in self.graph.edges(data=True):
            lo, hi = min(a, b), max(a, b)
            cells = d["cells"]
            xs, ys = self.frame.cells_to_world(cells[:, 0], cells[:, 1])
            pa, pb = self.graph.nodes[lo]["xy"], self.graph.nodes[hi]["xy"]
            out.append(
                np.concatenate([[pa], np.stack([xs, ys], axis=1).reshape(-1, 2), [pb]], axis=0)
            )
        return out

    def path(self, a: int, b: int) -> list[int]:
        """Node ids of the shortest path from ``a`` to ``b`` (both included); ``[]`` if none."""
        self._check(a)
        self._check(b)
        try:
            return [int(n) for n in nx.dijkstra_path(self.graph, a, b, weight="length")]
        except nx.NetworkXNoPath:
            return []

    def distance(self, a: int, b: int) -> float:
        """Shortest-path length (m) from ``a`` to ``b``; ``math.inf`` if not connected."""
        self._check(a)
        self._check(b)
        try:
            return float(nx.dijkstra_path_length(self.graph, a, b, weight="length"))
        except nx.NetworkXNoPath:
            return math.inf

    def _agent_sssp(self) -> tuple[dict[int, float], dict[int, list[int]]]:
        if self._from_agent is None:
            dist, paths = nx.single_source_dijkstra(self.graph, AGENT_ID, weight="length")
            self._from_agent = (
                {int(k): float(v) for k, v in dist.items()},
                {int(k): [int(n) for n in v] for k, v in paths.items()},
            )
        return self._from_agent

    def distances_from_agent(self) -> dict[int, float]:
        """Landmark id -> shortest-path length (m) from the agent (reachable ones only)."""
        return {k: v for k, v in self._agent_sssp()[0].items() if k != AGENT_ID}

    def path_from_agent(self, node: int) -> list[int]:
        """Node ids from the agent (0) to ``node``; ``[]`` if it is not reachable."""
        self._check(node)
        return list(self._agent_sssp()[1].get(node, []))

    def distance_from_agent(self, node: int) -> float:
        """Shortest-path length (m) from the agent; ``math.inf`` if not reachable."""
        self._check(node)
        return self._agent_sssp()[0].get(node, math.inf)

    def direction_from_agent(self, node: int, agent_yaw: float) -> str:
        """Bearing of a landmark relative to the agent's heading, one of :data:`DIRECTIONS`
        (45° sectors centred on ahead, ahead-left, left, ...; world yaw counter-clockwise), or
        :data:`HERE` when it is within ``HERE_M`` of the agent."""
        lm = self.node(node)
        ax, ay = self.graph.nodes[AGENT_ID]["xy"]
        dx, dy = lm.xy[0] - ax, lm.xy[1] - ay
        if math.hypot(dx, dy) < HERE_M:
            return HERE
        rel = math.atan2(dy, dx) - agent_yaw
        sector = int(math.floor((rel + math.pi / 8.0) / (math.pi / 4.0))) % 8
        return DIRECTIONS[sector]

    def _check(self, node: object) -> None:
        if not self.graph.has_node(node):
            raise UnknownLandmarkError(f"landmark {node!r}: no such landmark in the graph")


# --------------------------------------------------------------------------- numba kernels


@_jit
def _trace_edges(
    skel: npt.NDArray[np.uint8],
    lab: npt.NDArray[np.int32],
    node_r: npt.NDArray[np.int64],
    node_c: npt.NDArray[np.int64],
) -> tuple[
    npt.NDArray[np.int32],
    npt.NDArray[np.int32],
    npt.NDArray[np.float64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int64],
    npt.NDArray[np.int32],
    npt.NDArray[np.int32],
    npt.NDArray[np.int64],
]:
    """Trace the skeleton branches between node pixels.

    ``skel`` (h, w) 1 on skeleton pixels; ``lab`` (h, w) node-cluster label (> 0) on node
    pixels, 0 elsewhere; ``node_r/node_c`` the node pixels. Returns per edge the two cluster
    labels, the length in cells, the [start, end) span of its interior pixels in the returned
    ``path_r/path_c`` buffers and its two end pixels ``(r_a, c_a, r_b, c_b)`` (E, 4). A branch
    met from both ends is traced once; branches between adjacent clusters appear once from
    each side.
    """
    h, w = skel.shape
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    n_nodes = node_r.shape[0]
    max_e = 8 * n_nodes + 1
    ea = np.empty(max_e, np.int32)
    eb = np.empty(max_e, np.int32)
    elen = np.empty(max_e, np.float64)
    ps = np.empty(max_e, np.int64)
    pe = np.empty(max_e, np.int64)
    ends = np.empty((max_e, 4), np.int64)
    n_skel = 0
    for r in range(h):
        for c in range(w):
            if skel[r, c]:
                n_skel += 1
    path_r = np.empty(n_skel + 1, np.int32)
    path_c = np.empty(n_skel + 1, np.int32)
    visited = np.zeros((h, w), np.uint8)
    ne = 0
    npth = 0
    for i in range(n_nodes):
        r0 = node_r[i]
        c0 = node_c[i]
        a = lab[r0, c0]
        for k in range(8):
            r1 = r0 + dr[k]
            c1 = c0 + dc[k]
            if r1 < 0 or r1 >= h or c1 < 0 or c1 >= w or skel[r1, c1] == 0:
                continue
            b = lab[r1, c1]
            if b == a:
                continue
            step = 1.0 if dr[k] == 0 or dc[k] == 0 else 1.4142135623730951
            if b > 0:
                ea[ne] = a
                eb[ne] = b
                elen[ne] = step
                ps[ne] = npth
                pe[ne] = npth
                ends[ne, 0] = r0
                ends[ne, 1] = c0
                ends[ne, 2] = r1
                ends[ne, 3] = c1
                ne += 1
                continue
            if visited[r1, c1]:
                continue
            start = npth
            length = step
            pr = r0
            pc = c0
            cr = r1
            cc = c1
            end = -1
            while True:
                visited[cr, cc] = 1
                path_r[npth] = cr
                path_c[npth] = cc
                npth += 1
                nr = -1
                nc = -1
                ns = 0.0
                for m in range(8):
                    r2 = cr + dr[m]
                    c2 = cc + dc[m]
                    if r2 < 0 or r2 >= h or c2 < 0 or c2 >= w or skel[r2, c2] == 0:
                        continue
                    if r2 == pr and c2 == pc:
                        continue
                    nr = r2
                    nc = c2
                    ns = 1.0 if dr[m] == 0 or dc[m] == 0 else 1.4142135623730951
                    break
                if nr < 0:
                    break
                length += ns
                if lab[nr, nc] > 0:
                    end = lab[nr, nc]
                    break
                if visited[nr, nc]:
                    break
                pr = cr
                pc = cc
                cr = nr
                cc = nc
            if end > 0:
                ea[ne] = a
                eb[ne] = end
                elen[ne] = length
                ps[ne] = start
                pe[ne] = npth
                ends[ne, 0] = r0
                ends[ne, 1] = c0
                ends[ne, 2] = nr
                ends[ne, 3] = nc
                ne += 1
    return (
        ea[:ne],
        eb[:ne],
        elen[:ne],
        ps[:ne],
        pe[:ne],
        path_r[:npth],
        path_c[:npth],
        ends[:ne],
    )


@_jit
def _march(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    r0: float,
    c0: float,
    ur: float,
    uc: float,
    max_len: float,
    gap: float,
    want: int,
) -> tuple[int, float]:
    """March a ray from cell ``(r0, c0)`` along unit ``(ur, uc)`` (cells) for ``max_len`` cells.

    Returns ``(code, distance)`` of the first cell with ``lab != 0`` (with ``want != 0``: the
    first with ``lab == want``; other labelled cells are crossed freely: a bottle is seen across
    the counter it stands on), or ``(0, -1)`` when the ray is blocked by an obstacle cell, by
    more than ``gap`` cells of unlabelled non-traversable travel, or leaves the map.
    """
    h, w = lab.shape
    t = 0.0
    crossed = 0.0
    step = 0.5
    while t <= max_len:
        r = int(math.floor(r0 + t * ur + 0.5))
        c = int(math.floor(c0 + t * uc + 0.5))
        if r < 0 or r >= h or c < 0 or c >= w:
            return 0, -1.0
        code = lab[r, c]
        if code != 0 and (want == 0 or code == want):
            return code, t
        if obst[r, c]:
            return 0, -1.0
        if trav[r, c] == 0 and code == 0:
            crossed += step
            if crossed > gap:
                return 0, -1.0
        t += step
    return 0, -1.0


@_jit
def _cast_fan(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    r0: float,
    c0: float,
    angles: npt.NDArray[np.float64],
    offsets: npt.NDArray[np.float64],
    max_len: float,
    gap: float,
) -> tuple[int, float]:
    """Nearest hit over rays at ``angles`` (rad, in the row/col plane: row = sin, col = cos);
    ties go to the smaller ``|offset|``. Returns ``(code, distance)`` or ``(0, -1)``."""
    best_code = 0
    best_d = 1e30
    best_off = 1e30
    for i in range(angles.shape[0]):
        code, d = _march(
            lab, trav, obst, r0, c0, math.sin(angles[i]), math.cos(angles[i]), max_len, gap, 0
        )
        if code != 0:
            off = abs(offsets[i])
            if d < best_d - 1e-9 or (abs(d - best_d) <= 1e-9 and off < best_off):
                best_code = code
                best_d = d
                best_off = off
    if best_code == 0:
        return 0, -1.0
    return best_code, best_d


@_jit
def _sees_many(
    lab: npt.NDArray[np.int32],
    trav: npt.NDArray[np.uint8],
    obst: npt.NDArray[np.uint8],
    rs: npt.NDArray[np.int64],
    cs: npt.NDArray[np.int64],
    trs: npt.NDArray[np.int64],
    tcs: npt.NDArray[np.int64],
    want: int,
    gap: float,
) -> npt.NDArray[np.bool_]:
    """Per start cell: whether a ray towards its target cell reaches a ``lab == want`` cell."""
    n = rs.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        dr = float(trs[i] - rs[i])
        dc = float(tcs[i] - cs[i])
        d = math.sqrt(dr * dr + dc * dc)
        if d < 1e-9:
            out[i] = lab[rs[i], cs[i]] == want
            continue
        code, _ = _march(
            lab, trav, obst, float(rs[i]), float(cs[i]), dr / d, dc / d, d + 1.0, gap, want
        )
        out[i] = code == want
    return out


@_jit
def _first_free_line(
    trav: npt.NDArray[np.uint8],
    r0: int,
    c0: int,
    rs: npt.NDArray[np.int64],
    cs: npt.NDArray[np.int64],
) -> int:
    """Index of the first candidate cell joined to ``(r0, c0)`` by a straight segment of
    traversable cells (the start cell excepted), or -1."""
    for i in range(rs.shape[0]):
        dr = float(rs[i] - r0)
        dc = float(cs[i] - c0)
        d = math.sqrt(dr * dr + dc * dc)
        n = int(math.ceil(d * 2.0))
        ok = True
        for k in range(1, n + 1):
            t = k / n
            r = int(math.floor(r0 + t * dr + 0.5))
            c = int(math.floor(c0 + t * dc + 0.5))
            if trav[r, c] == 0:
                ok = False
                break
        if ok:
            return i
    return -1


# --------------------------------------------------------------------------- the builder


def _step_lengths(seq: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """Cumulative Euclidean length (cells) along a (K, 2) cell sequence, starting at 0."""
    if len(seq) < 2:
        return np.zeros(len(seq), np.float64)
    d = np.hypot(*np.diff(seq.astype(np.float64), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(d)])


_EMPTY_PATH = np.zeros((0, 2), np.int64)
#: Stride (cells) of the traversable cells tried as instance viewpoints off the skeleton.
_FREE_VIEW_STRIDE = 3


class _EdgeIndex:
    """Interior path cells of the graph's edges, kept in step with edge splits."""

    def __init__(self) -> None:
        self.elist: list[tuple[int, int]] = []
        self.key: dict[frozenset[int], int] = {}
        self._flat: tuple[IntPairs, npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None
        self.valid: npt.NDArray[np.bool_] = np.zeros(0, np.bool_)
        self._points: tuple[IntPairs, npt.NDArray[np.int64]] | None = None

    @classmethod
    def from_graph(cls, g: Any) -> _EdgeIndex:
        """The index of all edges of a builder graph (edge attributes ``path``, ``u0``)."""
        ix = cls()
        cells, eids, kids = [], [], []
        for u, v, d in g.edges(data=True):
            u0 = d["u0"]
            e = len(ix.elist)
            ix.elist.append((u0, v if u0 == u else u))
            ix.key[frozenset((u, v))] = e
            p = d["path"]
            cells.append(p)
            eids.append(np.full(len(p), e, np.int64))
            kids.append(np.arange(len(p), dtype=np.int64))
        if cells:
            ix._flat = (np.concatenate(cells), np.concatenate(eids), np.concatenate(kids))
            ix.valid = np.ones(len(ix._flat[1]), np.bool_)
        return ix

    def add(self, u: int, v: int, path: IntPairs) -> None:
        """Register edge (u, v) whose interior ``path`` is ordered from u."""
        self._flatten()
        self._points = None
        e = len(self.elist)
        self.elist.append((u, v))
        self.key[frozenset((u, v))] = e
        if len(path) == 0:
            return
        assert self._flat is not None
        cells, eid, kid = self._flat
        self._flat = (
            np.concatenate([cells, path]),
            np.concatenate([eid, np.full(len(path), e, np.int64)]),
            np.concatenate([kid, np.arange(len(path), dtype=np.int64)]),
        )
        self.valid = np.concatenate([self.valid, np.ones(len(path), np.bool_)])

    def split(self, u: int, v: int, k: int, n: int, n_path: int) -> None:
        """Edge (u, v) was split at its path cell ``k`` (from u) into (u, n) and (n, v)."""
        self._flatten()
        self._points = None
        assert self._flat is not None
        e = self.key.pop(frozenset((u, v)))
        e1, e2 = len(self.elist), len(self.elist) + 1
        self.elist += [(u, n), (n, v)]
        self.key[frozenset((u, n))] = e1
        self.key[frozenset((n, v))] = e2
        _, eid, kid = self._flat
        sel = np.flatnonzero(eid == e)
        ku = kid[sel] if self.elist[e][0] == u else n_path - 1 - kid[sel]
        eid[sel] = np.where(ku < k, e1, e2)
        kid[sel] = np.where(ku < k, ku, ku - k - 1)
        self.valid[sel[ku == k]] = False

    def _flatten(self) -> None:
        if self._flat is None:
            self._flat = (
                np.zeros((0, 2), np.int64),
                np.zeros(0, np.int64),
                np.zeros(0, np.int64),
            )

    def points(self) -> tuple[IntPairs, list[tuple[int, int]], npt.NDArray[np.int64]]:
        self._flatten()
        assert self._flat is not None
        if self._points is None:
            cells, eid, kid = self._flat
            m = self.valid
            self._points = (cells[m], np.stack([eid[m], kid[m]], axis=1))
        return self._points[0], self.elist, self._points[1]


class _Builder:
    """State of one build, in crop cells. Internal nodes are ints from a counter."""

    def __init__(
        self,
        trav: BoolArray,
        frame: GridFrame,
        lab: npt.NDArray[np.int32],
        obst: npt.NDArray[np.uint8],
        cfg: LandmarkConfig,
    ) -> None:
        self.trav = trav
        self.trav_u8 = trav.astype(np.uint8)
        self.res = frame.resolution
        self.lab = lab
        self.obst = obst
        self.cfg = cfg
        self.g: Any = nx.Graph()
        self._next = 1
        self._index: _EdgeIndex | None = None
        self._pool: tuple[IntPairs, BoolArray] | None = None

    # ---- graph primitives

    def new_node(self, cell: tuple[int, int], kind: LandmarkKind, **attrs: Any) -> int:
        n = self._next
        self._next += 1
        base: dict[str, Any] = {
            "kind": kind,
            "cell": (int(cell[0]), int(cell[1])),
            "target": None,
            "frontier_id": None,
            "target_dist": None,
            "cast": False,
        }
        base.update(attrs)
        self.g.add_node(n, **base)
        return n

    def cell(self, n: int) -> tuple[int, int]:
        return cast(tuple[int, int], self.g.nodes[n]["cell"])

    def path_from(self, u: int, v: int) -> npt.NDArray[np.int64]:
        """Interior path cells of edge (u, v), ordered from u."""
        d = self.g.edges[u, v]
        p: npt.NDArray[np.int64] = d["path"]
        return p if d["u0"] == u else p[::-1]

    def seq(self, u: int, v: int) -> npt.NDArray[np.int64]:
        """Cells from u to v, both ends included."""
        return np.concatenate(
            [np.array([self.cell(u)], np.int64), self.path_from(u, v), [self.cell(v)]], axis=0
        )

    def set_edge(self, u: int, v: int, length: float, path: npt.NDArray[np.int64]) -> None:
        self.g.add_edge(u, v, length=float(length), path=path, u0=u)

    def split_edge(self, u: int, v: int, k: int, kind: LandmarkKind, **attrs: Any) -> int:
        """Insert a node at interior path cell ``k`` (from u) of edge (u, v)."""
        length = float(self.g.edges[u, v]["length"])
        path = self.path_from(u, v)
        seq = self.seq(u, v)
        cum = _step_lengths(seq)
        scale = length / cum[-1] if cum[-1] > 0 else 0.0
        l1 = cum[k + 1] * scale
        n = self.new_node((int(path[k, 0]), int(path[k, 1])), kind, **attrs)
        self.g.remove_edge(u, v)
        self.set_edge(u, n, l1, path[:k])
        self.set_edge(n, v, max(length - l1, 0.0), path[k + 1 :])
        if self._index is not None:
            self._index.split(u, v, k, n, len(path))
        return n

    def add_skeleton_edge(self, a: int, b: int, length: float, path: npt.NDArray[np.int64]) -> None:
        """Add a traced branch, keeping loops and parallel branches as waypoint nodes."""
        if a == b:
            if len(path) < 3:
                return
            i1, i2 = len(path) // 3, (2 * len(path)) // 3
            seq = np.concatenate([[self.cell(a)], path, [self.cell(a)]], axis=0)
            cum = _step_lengths(seq)
            scale = length / cum[-1] if cum[-1] > 0 else 0.0
            n1 = self.new_node((int(path[i1, 0]), int(path[i1, 1])), "junction")
            n2 = self.new_node((int(path[i2, 0]), int(path[i2, 1])), "junction")
            self.set_edge(a, n1, cum[i1 + 1] * scale, path[:i1])
            self.set_edge(n1, n2, (cum[i2 + 1] - cum[i1 + 1]) * scale, path[i1 + 1 : i2])
            self.set_edge(n2, a, (cum[-1] - cum[i2 + 1]) * scale, path[i2 + 1 :])
            return
        if not self.g.has_edge(a, b):
            self.set_edge(a, b, length, path)
            return
        old = self.g.edges[a, b]
        old_len = float(old["length"])
        if length < old_len:
            old_path = self.path_from(a, b)
            self.g.remove_edge(a, b)
            self.set_edge(a, b, length, path)
            length, path = old_len, old_path
        if len(path) == 0:
            return
        k = len(path) // 2
        seq = np.concatenate([[self.cell(a)], path, [self.cell(b)]], axis=0)
        cum = _step_lengths(seq)
        scale = length / cum[-1] if cum[-1] > 0 else 0.0
        m = self.new_node((int(path[k, 0]), int(path[k, 1])), "junction")
        self.set_edge(a, m, cum[k + 1] * scale, path[:k])
        self.set_edge(m, b, (cum[-1] - cum[k + 1]) * scale, path[k + 1 :])

    def dissolvable(self, n: int) -> bool:
        a = self.g.nodes[n]
        if a["kind"] not in ("junction", "leaf") or a["target"] is not None:
            return False
        if a["frontier_id"] is not None or self.g.degree(n) != 2:
            return False
        u, v = list(self.g.neighbors(n))
        return not self.g.has_edge(u, v)

    def dissolve_all(self) -> None:
        """Merge degree-2 skeleton nodes into their edges."""
        for n in list(self.g.nodes):
            if self.g.has_node(n) and self.dissolvable(n):
                u, v = list(self.g.neighbors(n))
                length = self.g.edges[u, n]["length"] + self.g.edges[n, v]["length"]
                path = np.concatenate(
                    [self.path_from(u, n), np.array([self.cell(n)], np.int64), self.path_from(n, v)]
                )
                self.g.remove_node(n)
                self.set_edge(u, v, length, path)

    def classify(self) -> None:
        for n in self.g.nodes:
            a = self.g.nodes[n]
            if a["kind"] in ("junction", "leaf"):
                a["kind"] = "leaf" if self.g.degree(n) <= 1 else "junction"

    # ---- 1-2: skeleton to reduced graph

    def build_skeleton_graph(self, skel: BoolArray) -> None:
        self._index = None
        k8 = np.ones((3, 3), np.int32)
        s = skel.astype(np.int32)
        deg = ndimage.convolve(s, k8, mode="constant") - s
        node_mask = skel & (deg != 2)
        # Skeleton components without any node pixel (pure loops) get one.
        comp, n_comp = ndimage.label(skel, structure=k8)
        if n_comp:
            has = np.zeros(n_comp + 1, np.bool_)
            has[comp[node_mask]] = True
            missing = np.flatnonzero(~has[1:]) + 1
            if len(missing):
                flat = comp.ravel()
                order = np.argsort(flat, kind="stable")
                firsts = np.searchsorted(flat[order], missing)
                idx = order[firsts]
                node_mask.ravel()[idx] = True
        lab, n_lab = ndimage.label(node_mask, structure=k8)
        lab = lab.astype(np.int32)
        nr, nc = np.nonzero(node_mask)
        if n_lab == 0:
            return
        ids = lab[nr, nc]
        cnt = np.bincount(ids, minlength=n_lab + 1).astype(np.float64)
        mr = np.bincount(ids, weights=nr, minlength=n_lab + 1) / np.maximum(cnt, 1)
        mc = np.bincount(ids, weights=nc, minlength=n_lab + 1) / np.maximum(cnt, 1)
        dd = (nr - mr[ids]) ** 2 + (nc - mc[ids]) ** 2
        order = np.lexsort((dd, ids))
        first = order[np.searchsorted(ids[order], np.arange(1, n_lab + 1))]
        node_of = np.zeros(n_lab + 1, np.int64)
        for lbl in range(1, n_lab + 1):
            j = first[lbl - 1]
            node_of[lbl] = self.new_node((int(nr[j]), int(nc[j])), "junction")
        ea, eb, elen, ps, pe, pr, pc, ends = _trace_edges(
            skel.astype(np.uint8), lab, nr.astype(np.int64), nc.astype(np.int64)
        )
        paths = np.stack([pr, pc], axis=1).astype(np.int64)
        # Lengths run from cluster representative to cluster representative.
        rep_r, rep_c = nr[first], nc[first]
        ia, ib = ea.astype(np.int64) - 1, eb.astype(np.int64) - 1
        extra = np.hypot(ends[:, 0] - rep_r[ia], ends[:, 1] - rep_c[ia]) + np.hypot(
            ends[:, 2] - rep_r[ib], ends[:, 3] - rep_c[ib]
        )
        for i in range(len(ea)):
            self.add_skeleton_edge(
                int(node_of[ea[i]]),
                int(node_of[eb[i]]),
                float(elen[i] + extra[i]) * self.res,
                paths[ps[i] : pe[i]],
            )
        self.dissolve_all()
        self.classify()

    # ---- 3: landmark-instance mapping

    def leaf_direction(self, n: int) -> float | None:
        """Angle (rad, row = sin, col = cos) from the branch towards the leaf; None if isolated."""
        if self.g.degree(n) == 0:
            return None
        v = next(iter(self.g.neighbors(n)))
        seq = self.seq(n, v)
        cum = _step_lengths(seq) * self.res
        k = int(np.searchsorted(cum, self.cfg.direction_m))
        k = min(max(k, 1), len(seq) - 1)
        d = seq[0] - seq[k]
        if d[0] == 0 and d[1] == 0:
            return None
        return math.atan2(float(d[0]), float(d[1]))

    def cast_target(self, n: int) -> tuple[int, float]:
        cfg = self.cfg
        r0, c0 = self.cell(n)
        theta = self.leaf_direction(n)
        if theta is None:
            angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
            offsets = np.zeros(16)
        else:
            half = math.radians(cfg.cone_deg)
            offsets = np.linspace(-half, half, cfg.n_rays) if cfg.n_rays > 1 else np.zeros(1)
            angles = theta + offsets
        code, d = _cast_fan(
            self.lab,
            self.trav_u8,
            self.obst,
            float(r0),
            float(c0),
            angles,
            offsets,
            cfg.reach_m / self.res,
            cfg.los_gap_m / self.res,
        )
        return int(code), float(d) * self.res

    def assign_targets(self, frontier_ids: Sequence[int]) -> None:
        for n in list(self.g.nodes):
            a = self.g.nodes[n]
            if a["kind"] != "leaf" or a["cast"]:
                continue
            a["cast"] = True
            code, d = self.cast_target(n)
            if code > 0:
                a["target"], a["target_dist"] = code, d
            elif code < 0:
                a["frontier_id"], a["target_dist"] = frontier_ids[-code - 1], d

    def prune(self, frontier_ids: Sequence[int]) -> None:
        cfg = self.cfg
        self._index = None
        for _ in range(cfg.prune_rounds):
            self.assign_targets(frontier_ids)
            leaves = []
            for n in self.g.nodes:
                if self.g.nodes[n]["kind"] == "leaf" and self.g.degree(n) == 1:
                    v = next(iter(self.g.neighbors(n)))
                    leaves.append((float(self.g.edges[n, v]["length"]), n))
            removed = False
            for length, n in sorted(leaves):
                if length >= cfg.prune_m or self.g.nodes[n]["target"] is not None:
                    continue
                v = next(iter(self.g.neighbors(n)))
                if self.g.degree(v) < 3:
                    continue
                self.g.remove_node(n)
                removed = True
            self.dissolve_all()
            self.classify()
            if not removed:
                break
        self.assign_targets(frontier_ids)

    # ---- 4: fusion

    def fuse(self, frontier_ids: Sequence[int], rounds: int = 3) -> None:
        """Fuse leaves of one target; a junction left as a stub by a fusion becomes a leaf,
        gets its own target and may fuse in the next round."""
        self._index = None
        for _ in range(rounds):
            self.assign_targets(frontier_ids)
            if not self._fuse_once():
                break
            self.dissolve_all()
            self.classify()
        self.assign_targets(frontier_ids)

    def _fuse_once(self) -> bool:
        cfg = self.cfg
        groups: dict[tuple[str, int], list[int]] = {}
        for n in self.g.nodes:
            a = self.g.nodes[n]
            if a["kind"] != "leaf":
                continue
            if a["target"] is not None:
                groups.setdefault(("i", int(a["target"])), []).append(n)
            elif a["frontier_id"] is not None:
                groups.setdefault(("f", int(a["frontier_id"])), []).append(n)
        removed = False
        for key in sorted(groups):
            members = groups[key]
            if len(members) < 2:
                continue
            # Closest to the target first; near-ties (0.1 m bins) go to the most central.
            cells = np.array([self.cell(m) for m in members], np.float64)
            spread = np.hypot(*(cells - cells.mean(axis=0)).T)
            order = sorted(
                range(len(members)),
                key=lambda i: (
                    round(self.g.nodes[members[i]]["target_dist"] / 0.1),
                    spread[i],
                    members[i],
                ),
            )
            kept: list[int] = []
            for i in order:
                m = members[i]
                rm, cm = self.cell(m)
                fused = False
                for k in kept:
                    rk, ck = self.cell(k)
                    if math.hypot(rm - rk, cm - ck) * self.res > cfg.fuse_m:
                        continue
                    try:
                        gd = nx.dijkstra_path_length(self.g, k, m, weight="length")
                    except nx.NetworkXNoPath:
                        continue
                    if gd <= cfg.fuse_graph_m:
                        fused = True
                        break
                if fused and self.g.degree(m) <= 1:
                    self.g.remove_node(m)
                    removed = True
                else:
                    kept.append(m)
        return removed

    # ---- candidates on the skeleton

    def edge_points(self) -> tuple[IntPairs, list[tuple[int, int]], npt.NDArray[np.int64]]:
        """Interior path cells of all edges: (N, 2) cells, the edges ``(u, v)`` and per cell
        ``(edge index, index along the path from u)`` as an (N, 2) array. The index is built
        once and then kept up to date by :meth:`split_edge` and :meth:`attach`; the stages
        that change the graph otherwise reset it."""
        if self._index is None:
            self._index = _EdgeIndex.from_graph(self.g)
        return self._index.points()

    def attach(self, cell: tuple[int, int], kind: LandmarkKind, **attrs: Any) -> tuple[int, bool]:
        """Add a node at ``cell`` joined to the nearest skeleton point or node it sees along a
        straight traversable segment, else along the shortest traversable path. Returns the
        node and whether it got connected."""
        n = self.new_node(cell, kind, **attrs)
        others = [m for m in self.g.nodes if m != n]
        pts, elist, own = self.edge_points()
        node_cells = np.array([self.cell(m) for m in others], np.int64).reshape(-1, 2)
        cand = np.concatenate([node_cells, pts], axis=0)
        if len(cand) == 0:
            return n, False
        r0, c0 = cell
        d2 = (cand[:, 0] - r0) ** 2 + (cand[:, 1] - c0) ** 2
        k = min(self.cfg.attach_candidates, len(cand))
        near = np.argpartition(d2, k - 1)[:k]
        near = near[np.argsort(d2[near], kind="stable")]
        hit = -1
        length = 0.0
        if self.trav[r0, c0]:
            j = _first_free_line(self.trav_u8, r0, c0, cand[near, 0], cand[near, 1])
            if j >= 0:
                hit = int(near[j])
                length = math.sqrt(float(d2[hit])) * self.res
        path = _EMPTY_PATH
        if hit < 0:
            hit, length, path = self._geodesic(cell, cand)
            if hit < 0:
                return n, False
        if hit < len(others):
            m = others[hit]
        else:
            e, i = own[hit - len(others)]
            u, v = elist[int(e)]
            if d2[hit] == 0 and kind != "agent":
                # The cell is on the skeleton: the new node splits that branch itself (the
                # agent stays a pendant node, so that no path runs through it).
                self.g.remove_node(n)
                return self.split_edge(u, v, int(i), kind, **attrs), True
            m = self.split_edge(u, v, int(i), "junction")
        self.set_edge(n, m, length, path)
        if self._index is not None:
            self._index.add(n, m, path)
        return n, True

    def _geodesic(
        self, cell: tuple[int, int], cand: IntPairs
    ) -> tuple[int, float, npt.NDArray[np.int64]]:
        """Shortest 8-connected traversable path from ``cell`` to any candidate cell."""
        costs = np.where(self.trav, 1.0, np.inf)
        costs[cell] = 1.0
        ok = self.trav[cand[:, 0], cand[:, 1]]
        if not ok.any():
            return -1, 0.0, _EMPTY_PATH
        idx = np.flatnonzero(ok)
        mcp = MCP_Geometric(costs, fully_connected=True)
        cum, _ = mcp.find_costs([cell], ends=[tuple(c) for c in cand[idx]], find_all_ends=False)
        vals = cum[cand[idx, 0], cand[idx, 1]]
        j = int(np.argmin(vals))
        if not np.isfinite(vals[j]):
            return -1, 0.0, _EMPTY_PATH
        hit = int(idx[j])
        tb = np.array(mcp.traceback(tuple(cand[hit])), np.int64).reshape(-1, 2)
        return hit, float(vals[j]) * self.res, tb[1:-1]

    # ---- 5: views per instance

    def ensure_views(self, instance_cells: Mapping[int, IntPairs]) -> None:
        """Give every instance ``min_views`` landmarks where possible (module docstring, 5)."""
        cfg = self.cfg
        if cfg.min_views == 0:
            return
        by_target: dict[int, list[int]] = {}
        for n in self.g.nodes:
            t = self.g.nodes[n]["target"]
            if t is not None:
                by_target.setdefault(int(t), []).append(n)
        for iid in sorted(instance_cells):
            fp = instance_cells[iid]
            views = by_target.get(iid, [])
            if len(fp) == 0 or len(views) >= cfg.min_views:
                continue
            for on_skeleton in (True, False):
                cells, dist = self._view_candidates(iid, fp, on_skeleton)
                alive = np.ones(len(cells), np.bool_)
                while len(views) < cfg.min_views and alive.any():
                    j = self._pick_view(cells, dist, alive, fp.mean(axis=0), views)
                    if j is None:
                        break
                    alive[j] = False
                    node = self._place_view(iid, cells[j], float(dist[j]), on_skeleton)
                    if node is not None:
                        views.append(node)
                if len(views) >= cfg.min_views:
                    break

    def _view_candidates(
        self, iid: int, fp: IntPairs, on_skeleton: bool
    ) -> tuple[IntPairs, npt.NDArray[np.float64]]:
        """Traversable skeleton points (or traversable cells) from ``view_min_m`` to
        ``view_max_m`` of the footprint that see it; their distances in cells."""
        cfg = self.cfg
        h, w = self.trav.shape
        vmax = cfg.view_max_m / self.res
        vmin = cfg.view_min_m / self.res
        lo = np.maximum(fp.min(axis=0) - int(vmax) - 1, 0)
        hi = np.minimum(fp.max(axis=0) + int(vmax) + 2, (h, w))
        empty = (_EMPTY_PATH, np.zeros(0, np.float64))
        if on_skeleton:
            pts = self.edge_points()[0]
            if self._pool is None or self._pool[0] is not pts:
                self._pool = (pts, self.trav[pts[:, 0], pts[:, 1]])
            pr, pc = pts[:, 0], pts[:, 1]
            keep = self._pool[1] & (pr >= lo[0]) & (pr < hi[0]) & (pc >= lo[1]) & (pc < hi[1])
            pts = pts[keep]
        else:
            # Every third cell (15 cm at 5 cm cells) is plenty for a viewpoint.
            k = _FREE_VIEW_STRIDE
            rr, cc = np.nonzero(self.trav[lo[0] : hi[0] : k, lo[1] : hi[1] : k])
            pts = np.stack([rr * k + lo[0], cc * k + lo[1]], axis=1).astype(np.int64)
        if len(pts) == 0:
            return empty
        dist, near = cKDTree(fp).query(pts, distance_upper_bound=vmax)
        ok = np.isfinite(dist) & (dist >= vmin)
        pts, dist, near = pts[ok], dist[ok], near[ok]
        if len(pts) == 0:
            return empty
        tgt = fp[near]
        sees = _sees_many(
            self.lab,
            self.trav_u8,
            self.obst,
            pts[:, 0],
            pts[:, 1],
            tgt[:, 0],
            tgt[:, 1],
            iid,
            cfg.los_gap_m / self.res,
        )
        return pts[sees], dist[sees].astype(np.float64)

    def _pick_view(
        self,
        cells: IntPairs,
        dist: npt.NDArray[np.float64],
        alive: npt.NDArray[np.bool_],
        centre: npt.NDArray[np.float64],
        views: list[int],
    ) -> int | None:
        """The nearest candidate at least ``view_sep_deg`` (around the footprint centroid)
        from every existing view; else the one of most different angle that is at least
        ``view_min_sep_m`` from them; None if there is none."""
        cfg = self.cfg
        idx = np.flatnonzero(alive)
        pts = cells[idx].astype(np.float64)
        ang = np.arctan2(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
        sep = np.full(len(idx), math.pi)
        far = np.full(len(idx), np.inf)
        for v in views:
            rv, cv = self.cell(v)
            av = math.atan2(rv - centre[0], cv - centre[1])
            sep = np.minimum(sep, np.abs((ang - av + math.pi) % (2.0 * math.pi) - math.pi))
            far = np.minimum(far, np.hypot(pts[:, 0] - rv, pts[:, 1] - cv))
        d = dist[idx]
        good = np.flatnonzero(sep >= math.radians(cfg.view_sep_deg) - 1e-9)
        if len(good):
            return int(idx[good[np.argmin(d[good])]])
        spaced = np.flatnonzero(far * self.res >= cfg.view_min_sep_m)
        if len(spaced) == 0:
            return None
        return int(idx[spaced[np.lexsort((d[spaced], -sep[spaced]))[0]]])

    def _place_view(
        self, iid: int, cell: npt.NDArray[np.int64], dist: float, on_skeleton: bool
    ) -> int | None:
        """Add an ``instance_view`` node at a skeleton point (splitting its edge) or at a
        traversable cell (attached like the agent)."""
        attrs = {"target": iid, "target_dist": dist * self.res, "cast": True}
        r, c = int(cell[0]), int(cell[1])
        if on_skeleton:
            pts, elist, own = self.edge_points()
            hit = np.flatnonzero((pts[:, 0] == r) & (pts[:, 1] == c))
            if len(hit) == 0:
                return None  # the point became a node for another instance
            e, i = own[hit[0]]
            u, v = elist[int(e)]
            return self.split_edge(u, v, int(i), "instance_view", **attrs)
        n, ok = self.attach((r, c), "instance_view", **attrs)
        if not ok:
            self.g.remove_node(n)
            return None
        return n

    # ---- 6: frontiers

    def cover_frontiers(self, frontiers: Sequence[tuple[int, IntPairs]]) -> None:
        have = {self.g.nodes[n]["frontier_id"] for n in self.g.nodes}
        reach = self.cfg.reach_m / self.res
        for fid, cells in frontiers:
            if fid in have or len(cells) == 0:
                continue
            centre = cells.mean(axis=0)
            tr = self.trav[cells[:, 0], cells[:, 1]]
            attrs = {"frontier_id": fid, "cast": True}
            if tr.any():
                free = cells[tr]
                j = int(np.argmin(np.hypot(free[:, 0] - centre[0], free[:, 1] - centre[1])))
                n, ok = self.attach((int(free[j, 0]), int(free[j, 1])), "frontier", **attrs)
                if ok:
                    self.g.nodes[n]["target_dist"] = 0.0
                    have.add(fid)
                    continue
                self.g.remove_node(n)
            pts, elist, own = self.edge_points()
            if len(pts) == 0:
                continue
            dist, near = cKDTree(cells).query(pts, distance_upper_bound=reach)
            okp = np.isfinite(dist) & self.trav[pts[:, 0], pts[:, 1]]
            if not okp.any():
                continue
            p = int(np.flatnonzero(okp)[np.argmin(dist[okp])])
            e, i = own[p]
            u, v = elist[int(e)]
            self.split_edge(
                u, v, int(i), "frontier", target_dist=float(dist[p]) * self.res, **attrs
            )
            have.add(fid)

    # ---- 8: snapping

    def snap_to_traversable(self) -> None:
        bad = [
            n
            for n in self.g.nodes
            if self.g.nodes[n]["kind"] != "agent" and not self.trav[self.cell(n)]
        ]
        if not bad or not self.trav.any():
            return
        _, (ir, ic) = ndimage.distance_transform_edt(~self.trav, return_indices=True)
        for n in bad:
            r, c = self.cell(n)
            self.g.nodes[n]["cell"] = (int(ir[r, c]), int(ic[r, c]))


# --------------------------------------------------------------------------- entry point


def _crop_box(
    trav: BoolArray, extra: Iterable[tuple[int, int]], margin: int
) -> tuple[int, int, int, int] | None:
    rows = np.flatnonzero(trav.any(axis=1))
    if len(rows) == 0:
        return None
    cols = np.flatnonzero(trav.any(axis=0))
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    for r, c in extra:
        r0, r1, c0, c1 = min(r0, r), max(r1, r + 1), min(c0, c), max(c1, c + 1)
    h, w = trav.shape
    return max(r0 - margin, 0), min(r1 + margin, h), max(c0 - margin, 0), min(c1 + margin, w)


def _clean(trav: BoolArray, cfg: LandmarkConfig, res: float) -> BoolArray:
    """Opening (that keeps thin passages which join two opened parts), small-hole filling and
    small-island removal of a traversable crop."""
    t = trav
    if cfg.open_radius_cells > 0:
        t = ndimage.binary_opening(
            t, structure=ndimage.generate_binary_structure(2, 1), iterations=cfg.open_radius_cells
        )
        t = t | _bridges(trav, t)
    k4 = ndimage.generate_binary_structure(2, 1)
    max_hole = cfg.hole_area_m2 / (res * res)
    if max_hole >= 1:
        holes, nh = ndimage.label(~t, structure=k4)
        if nh:
            size = np.bincount(holes.ravel())
            border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
            small = size <= max_hole
            small[0] = False
            small[border] = False
            t = t | small[holes]
    min_comp = cfg.min_component_m2 / (res * res)
    if min_comp >= 1:
        comp, nc = ndimage.label(t, structure=np.ones((3, 3), np.int32))
        if nc:
            size = np.bincount(comp.ravel())
            keep = size > min_comp
            keep[0] = False
            t = keep[comp]
    return np.asarray(t, dtype=np.bool_)


def _bridges(orig: BoolArray, opened: BoolArray) -> BoolArray:
    """Cells the opening removed that belong to a removed piece touching two or more parts of
    the opened set (a doorway narrower than the opening), so that adding them back keeps the
    traversable area's connectivity; removed bumps touching one part stay removed."""
    k8 = np.ones((3, 3), np.int32)
    none = np.zeros_like(orig)
    removed = orig & ~opened
    if not removed.any():
        return none
    parts, n_parts = ndimage.label(opened, structure=k8)
    if n_parts < 2:
        return none
    comps, _ = ndimage.label(orig, structure=k8)
    # Parts per original component: nothing was cut if every component holds at most one.
    pairs = np.unique(comps[opened] * (n_parts + 1) + parts[opened])
    if len(np.unique(pairs // (n_parts + 1))) == len(pairs):
        return none
    pieces, n_pieces = ndimage.label(removed, structure=k8)
    big = n_parts + 1
    hi = ndimage.maximum_filter(parts, size=3, mode="constant", cval=0)
    lo = ndimage.minimum_filter(np.where(parts > 0, parts, big), size=3, mode="constant", cval=big)
    pid = pieces[removed]
    order = np.argsort(pid, kind="stable")
    pid = pid[order]
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]])
    piece_hi = np.maximum.reduceat(hi[removed][order], starts)
    piece_lo = np.minimum.reduceat(lo[removed][order], starts)
    bridge = np.zeros(n_pieces + 1, np.bool_)
    bridge[pid[starts]] = (piece_lo < big) & (piece_lo < piece_hi)
    return np.asarray(bridge[pieces], dtype=np.bool_)


#: :func:`skimage.morphology.skeletonize` (Zhang-Suen thinning), typed: (H, W) bool -> bool.
_skeletonize = cast(Callable[[BoolArray], BoolArray], skeletonize)


def _visited_cells(visited: npt.ArrayLike | None, frame: GridFrame) -> npt.NDArray[np.float64]:
    """(N, 2) float64 (row, col) of visited positions from a mask or (N, 2) world x/y."""
    if visited is None:
        return np.zeros((0, 2), np.float64)
    v = np.asarray(visited)
    if v.dtype == np.bool_:
        if v.shape != frame.shape:
            raise ValueError(f"visited mask has shape {v.shape}, expected {frame.shape}")
        rr, cc = np.nonzero(v)
        return np.stack([rr, cc], axis=1).astype(np.float64)
    v = v.astype(np.float64).reshape(-1, 2)
    rows = (v[:, 1] - frame.y0) / frame.resolution - 0.5
    cols = (v[:, 0] - frame.x0) / frame.resolution - 0.5
    return np.stack([rows, cols], axis=1)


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
) -> LandmarkGraph:
    """Build the landmark graph (see the module docstring for the algorithm).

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

    Returns:
        The :class:`LandmarkGraph`; the agent is node 0, landmarks are ``1..N``.
    """
    cfg = config if config is not None else LandmarkConfig()
    trav_full = np.asarray(traversable, dtype=np.bool_)
    if trav_full.shape != frame.shape:
        raise ValueError(f"traversable has shape {trav_full.shape}, expected {frame.shape}")
    obst_full = None if obstacles is None else np.asarray(obstacles, dtype=np.bool_)
    if obst_full is not None and obst_full.shape != frame.shape:
        raise ValueError(f"obstacles has shape {obst_full.shape}, expected {frame.shape}")
    res = frame.resolution
    ax, ay = float(agent_xy[0]), float(agent_xy[1])
    agent_cell = frame.to_cell(ax, ay)

    g: Any = nx.Graph()
    agent_attrs: dict[str, Any] = {
        "id": AGENT_ID,
        "kind": "agent",
        "xy": (ax, ay),
        "cell": agent_cell,
        "target": None,
        "frontier_id": None,
        "target_dist": None,
        "is_frontier": False,
        "explored": True,
        "room_type": None,
    }
    margin = int(math.ceil(max(cfg.reach_m, cfg.view_max_m) / res)) + 2
    extra = [agent_cell] if frame.inside(*agent_cell) else []
    box = _crop_box(trav_full, extra, margin)
    if box is None:
        g.add_node(AGENT_ID, **agent_attrs)
        return LandmarkGraph(g, frame, built_step=step)
    r0, r1, c0, c1 = box
    trav = trav_full[r0:r1, c0:c1]
    h, w = trav.shape

    # Target label image: instance id > 0, frontier -(index + 1).
    lab = np.zeros((h, w), np.int32)
    crop_instances: dict[int, IntPairs] = {}
    for iid, (rows, cols) in (instance_cells or {}).items():
        if int(iid) < 1:
            raise ValueError(f"instance ids must be >= 1, got {iid}")
        rr = np.asarray(rows, np.int64) - r0
        cc = np.asarray(cols, np.int64) - c0
        inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        cells = np.stack([rr[inside], cc[inside]], axis=1)
        crop_instances[int(iid)] = cells
        lab[cells[:, 0], cells[:, 1]] = int(iid)
    frontier_ids: list[int] = []
    crop_frontiers: list[tuple[int, IntPairs]] = []
    all_frontier_cells: list[npt.NDArray[np.int64]] = []
    for k, (fid, rows, cols) in enumerate(frontiers):
        rr = np.asarray(rows, np.int64)
        cc = np.asarray(cols, np.int64)
        all_frontier_cells.append(np.stack([rr, cc], axis=1).reshape(-1, 2))
        rr, cc = rr - r0, cc - c0
        inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        cells = np.stack([rr[inside], cc[inside]], axis=1)
        frontier_ids.append(int(fid))
        crop_frontiers.append((int(fid), cells))
        free = lab[cells[:, 0], cells[:, 1]] == 0
        lab[cells[free, 0], cells[free, 1]] = -(k + 1)
    obst = np.zeros((h, w), np.uint8)
    if obst_full is not None:
        # Obstacle cells next to an instance are likely parts of it the detector missed:
        # within ``obstacle_grace_m`` of an instance cell they do not block rays.
        grace = int(round(cfg.obstacle_grace_m / res))
        near_inst = lab > 0
        if grace > 0 and near_inst.any():
            near_inst = ndimage.binary_dilation(near_inst, iterations=grace)
        obst = (obst_full[r0:r1, c0:c1] & ~near_inst & (lab == 0)).astype(np.uint8)

    b = _Builder(trav, frame, lab, obst, cfg)
    cleaned = _clean(trav, cfg, res)
    skel = _skeletonize(cleaned) if cleaned.any() else np.zeros_like(cleaned)
    b.build_skeleton_graph(np.asarray(skel, dtype=np.bool_))
    b.prune(frontier_ids)
    b.fuse(frontier_ids)
    b.ensure_views(crop_instances)
    b.cover_frontiers(crop_frontiers)
    b.snap_to_traversable()

    # Agent.
    acell = (agent_cell[0] - r0, agent_cell[1] - c0)
    agent_node: int | None = None
    if 0 <= acell[0] < h and 0 <= acell[1] < w and b.g.number_of_nodes():
        start = acell
        snap_len = 0.0
        if not trav[start]:
            _, (ir, ic) = ndimage.distance_transform_edt(~trav, return_indices=True)
            start = (int(ir[start]), int(ic[start]))
            snap_len = math.hypot(start[0] - acell[0], start[1] - acell[1]) * res
        agent_node, ok = b.attach(start, "agent")
        if ok:
            m = next(iter(b.g.neighbors(agent_node)))
            b.g.edges[agent_node, m]["length"] += snap_len
    # Relabel: agent 0, landmarks by cell.
    others = sorted((n for n in b.g.nodes if n != agent_node), key=lambda n: (b.cell(n), n))
    mapping = {n: i + 1 for i, n in enumerate(others)}
    if agent_node is not None:
        mapping[agent_node] = AGENT_ID

    front_cells = (
        np.concatenate(all_frontier_cells) if all_frontier_cells else np.zeros((0, 2), np.int64)
    )
    front_tree = cKDTree(front_cells.astype(np.float64)) if len(front_cells) else None
    vis = _visited_cells(visited, frame)
    vis_tree = cKDTree(vis) if len(vis) else None

    node_cells = np.array([b.cell(n) for n in others], np.float64).reshape(-1, 2) + (r0, c0)
    near_front = np.zeros(len(others), np.bool_)
    if front_tree is not None and len(others):
        d, _ = front_tree.query(node_cells, distance_upper_bound=cfg.frontier_near_m / res + 1e-9)
        near_front = np.isfinite(d)
    explored = np.zeros(len(others), np.bool_)
    if vis_tree is not None and len(others):
        d, _ = vis_tree.query(node_cells, distance_upper_bound=cfg.explored_m / res + 1e-9)
        explored = np.isfinite(d)
    for k, n in enumerate(others):
        a = b.g.nodes[n]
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
        )
    g.add_node(AGENT_ID, **agent_attrs)
    offset = np.array([r0, c0], np.int64)
    for u, v, d in b.g.edges(data=True):
        mu, mv = mapping[u], mapping[v]
        lo = min(mu, mv)
        p = d["path"] if mapping[d["u0"]] == lo else d["path"][::-1]
        g.add_edge(mu, mv, length=float(d["length"]), cells=np.asarray(p, np.int64) + offset)
    sr, sc = np.nonzero(skel)
    skel_cells = np.stack([sr + r0, sc + c0], axis=1).astype(np.int64)
    return LandmarkGraph(g, frame, skeleton_cells=skel_cells, built_step=step)
