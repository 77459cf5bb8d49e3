"""The landmark graph as a data structure, and its queries.

:class:`LandmarkGraph` wraps a networkx ``Graph`` with integer node ids (the agent is
:data:`AGENT_ID`, landmarks ``1..N``); :class:`Landmark` is one node's record. Queries:
landmarks by instance or frontier flag, nearest landmark, Dijkstra paths and distances over
edge lengths in metres (from the agent: one single-source run, cached), and bearings relative
to the agent's heading as :data:`DIRECTIONS` strings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import networkx as nx
import numpy as np
import numpy.typing as npt

from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame

__all__ = [
    "AGENT_ID",
    "DIRECTIONS",
    "HERE",
    "HERE_M",
    "KINDS",
    "IntPairs",
    "Landmark",
    "LandmarkGraph",
    "LandmarkKind",
    "UnknownLandmarkError",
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

#: (N, 2) int64 map or crop cells (row, col).
IntPairs = npt.NDArray[np.int64]


class UnknownLandmarkError(CognavError):
    """A landmark id that is not in the graph (e.g. one an LLM made up)."""


@dataclass(frozen=True)
class Landmark:
    """One node of the landmark graph.

    ``xy``: world position (m); ``cell``: its map cell ``(row, col)``; ``target``: the instance
    id it maps to (:math:`\\mathcal{D}_t`) or ``None``; ``frontier_id``: the frontier cluster it
    maps to or ``None``; ``target_dist``: metres from the landmark to that target's nearest
    cell seen (``None`` without a target); ``is_frontier`` (δ), ``explored`` (ε),
    ``room_type`` (γ, filled by the scene graph's room typing, else ``None``);
    ``frontier_m``: the length (m) of the largest frontier cluster with a cell within
    ``frontier_near_m`` of the landmark (the width of the unexplored opening it looks
    into; 0.0 when none is); ``unknown_m2``: the area (m²) of the unknown space beyond the
    frontier clusters within ``frontier_near_m`` of it, the largest among them
    (:func:`cognav.mapping.frontiers.unknown_beyond`: ``math.inf`` where one opens onto
    the unknown round the mapped part of the house; a small area is a shadow behind
    furniture; 0.0 when no cluster is near).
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
    frontier_m: float = 0.0
    unknown_m2: float = 0.0


class LandmarkGraph:
    """The landmark graph: a networkx ``Graph`` (``self.graph``) with integer node ids.

    Node attributes: ``id``, ``kind``, ``xy`` (world m), ``cell`` (row, col), ``target``,
    ``frontier_id``, ``target_dist``, ``is_frontier``, ``explored``, ``room_type``,
    ``frontier_m``, ``unknown_m2``; edge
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
            frontier_m=float(a.get("frontier_m", 0.0)),
            unknown_m2=float(a.get("unknown_m2", 0.0)),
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

    def departure_xy(self, node: int, reach_m: float = 1.0) -> tuple[float, float] | None:
        """Where the shortest path from the agent to ``node`` first lies ``reach_m`` or more
        (straight line) from the agent: world ``(x, y)`` m on the edges' skeleton cells or
        at a node, the node itself when the whole path stays nearer; the direction the
        agent sets off in. None for the agent's own node or a node it cannot reach."""
        self._check(node)
        path = self.path_from_agent(node)
        if len(path) < 2:
            return None
        ax, ay = self.graph.nodes[AGENT_ID]["xy"]
        r2 = reach_m * reach_m
        for a, b in zip(path[:-1], path[1:], strict=True):
            cells = self.graph.edges[a, b]["cells"]
            if len(cells):
                xs, ys = self.frame.cells_to_world(cells[:, 0], cells[:, 1])
                if a > b:  # the cells run from the smaller id
                    xs, ys = xs[::-1], ys[::-1]
                far = np.flatnonzero((xs - ax) ** 2 + (ys - ay) ** 2 >= r2)
                if far.size:
                    return float(xs[far[0]]), float(ys[far[0]])
            bx, by = self.graph.nodes[b]["xy"]
            if (bx - ax) ** 2 + (by - ay) ** 2 >= r2:
                return float(bx), float(by)
        bx, by = self.graph.nodes[path[-1]]["xy"]
        return float(bx), float(by)

    def turn_from_agent(self, node: int, agent_yaw: float, reach_m: float = 1.0) -> float:
        """Radians (0..pi) the agent turns from its heading ``agent_yaw`` to set off
        towards ``node`` (:meth:`departure_xy`; the straight line to the node when the
        graph does not reach it); 0 within ``HERE_M`` of the agent."""
        self._check(node)
        ax, ay = self.graph.nodes[AGENT_ID]["xy"]
        to = self.departure_xy(node, reach_m) if node != AGENT_ID else None
        if to is None:
            to = self.graph.nodes[node]["xy"]
        dx, dy = float(to[0]) - ax, float(to[1]) - ay
        if math.hypot(dx, dy) < HERE_M:
            return 0.0
        return abs(math.remainder(math.atan2(dy, dx) - agent_yaw, 2.0 * math.pi))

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
