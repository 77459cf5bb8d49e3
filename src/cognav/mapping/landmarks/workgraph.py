"""The builder's working graph, in crop cells: :class:`WorkGraph` holds the crop's rasters,
the networkx graph under construction and its editing primitives (new nodes, edge splits,
dissolving degree-2 nodes, attaching a point to the graph); :class:`EdgeIndex` keeps the
interior path cells of all edges searchable across edge splits.

Builder node attributes: ``kind``, ``cell`` (crop row, col), ``target``, ``frontier_id``,
``target_dist`` (m), ``cast`` (the target fan was cast); edge attributes: ``length`` (m),
``path`` ((K, 2) int64 interior cells) and ``u0`` (the end ``path`` is ordered from).
"""

from __future__ import annotations

import math
from typing import Any

import networkx as nx
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray
from cognav.mapping.landmarks.config import LandmarkConfig
from cognav.mapping.landmarks.graph import IntPairs, LandmarkKind
from cognav.mapping.landmarks.kernels import (
    cells_in_box,
    find_cell,
    first_free_line,
    mcp_first_end,
    split_lengths,
)

__all__ = ["EMPTY_PATH", "EdgeIndex", "WorkGraph", "step_lengths"]


def step_lengths(seq: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """Cumulative Euclidean length (cells) along a (K, 2) cell sequence, starting at 0."""
    if len(seq) < 2:
        return np.zeros(len(seq), np.float64)
    d = np.hypot(*np.diff(seq.astype(np.float64), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(d)])


#: An empty (0, 2) int64 cell path.
EMPTY_PATH = np.zeros((0, 2), np.int64)
_NO_CELLS = np.zeros(0, np.int64)


class EdgeIndex:
    """Interior path cells of the graph's edges, kept in step with edge splits.

    The cells of all edges lie in flat arrays (cell, edge index, index along the edge's path
    from its first end) with a ``valid`` flag (a cell where an edge was split is a node now);
    ``_pos`` lists per edge index the flat positions of its valid cells, ascending."""

    def __init__(self) -> None:
        self.elist: list[tuple[int, int]] = []
        self.key: dict[frozenset[int], int] = {}
        self._flat: tuple[IntPairs, npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None
        self.valid: npt.NDArray[np.bool_] = np.zeros(0, np.bool_)
        self._points: tuple[IntPairs, npt.NDArray[np.int64]] | None = None
        self._pos: dict[int, npt.NDArray[np.int64]] = {}

    @classmethod
    def from_graph(cls, g: Any) -> EdgeIndex:
        """The index of all edges of a builder graph (edge attributes ``path``, ``u0``)."""
        ix = cls()
        cells, eids, kids = [], [], []
        at = 0
        for u, v, d in g.edges(data=True):
            u0 = d["u0"]
            e = len(ix.elist)
            ix.elist.append((u0, v if u0 == u else u))
            ix.key[frozenset((u, v))] = e
            p = d["path"]
            ix._pos[e] = np.arange(at, at + len(p), dtype=np.int64)
            at += len(p)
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
        self._pos[e] = np.arange(len(eid), len(eid) + len(path), dtype=np.int64)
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
        sel = self._pos.pop(e, _NO_CELLS)
        ku = kid[sel] if self.elist[e][0] == u else n_path - 1 - kid[sel]
        first = ku < k
        eid[sel] = np.where(first, e1, e2)
        kid[sel] = np.where(first, ku, ku - k - 1)
        self.valid[sel[ku == k]] = False
        self._pos[e1] = sel[first]
        self._pos[e2] = sel[ku > k]

    def cells_in_box(self, trav: npt.NDArray[np.uint8], box: tuple[int, int, int, int]) -> IntPairs:
        """The valid cells that are traversable (``trav`` (h, w)) and lie in the box
        ``(row_start, row_stop, col_start, col_stop)``, in the order of :meth:`points`."""
        self._flatten()
        assert self._flat is not None
        out: IntPairs = cells_in_box(self._flat[0], self.valid, trav, *box)
        return out

    def find(self, r: int, c: int) -> tuple[int, int] | None:
        """``(edge index, index along the path from its first end)`` of the first valid
        cell at ``(r, c)`` in the order of :meth:`points`, or None."""
        self._flatten()
        assert self._flat is not None
        cells, eid, kid = self._flat
        j = find_cell(cells, self.valid, r, c)
        return None if j < 0 else (int(eid[j]), int(kid[j]))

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


class WorkGraph:
    """State of one build, in crop cells. Internal nodes are ints from a counter.

    ``trav`` (h, w) bool traversable crop; ``frame`` the map's frame (its resolution, m per
    cell, converts cells to metres); ``lab`` (h, w) int32 target labels (instance id > 0,
    frontier ``-(index + 1)``, 0 none); ``obst`` (h, w) uint8 cells that block target rays;
    ``cfg`` the build parameters. ``g`` is the networkx graph under construction.
    """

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
        self.frame = frame
        self.res = frame.resolution
        self.lab = lab
        self.obst = obst
        self.cfg = cfg
        self.g: Any = nx.Graph()
        self._next = 1
        self._index: EdgeIndex | None = None

    # ---- graph primitives

    def new_node(self, cell: tuple[int, int], kind: LandmarkKind, **attrs: Any) -> int:
        """Add a node of ``kind`` at crop ``cell`` (row, col), default attributes overridden
        by ``attrs``; returns its id."""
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
        """Crop cell (row, col) of node ``n``."""
        c: tuple[int, int] = self.g.nodes[n]["cell"]
        return c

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
        """Add (or replace) edge (u, v) of ``length`` m with (K, 2) interior ``path`` cells
        ordered from u."""
        self.g.add_edge(u, v, length=float(length), path=path, u0=u)

    def split_edge(self, u: int, v: int, k: int, kind: LandmarkKind, **attrs: Any) -> int:
        """Insert a node at interior path cell ``k`` (from u) of edge (u, v)."""
        length = float(self.g.edges[u, v]["length"])
        path = self.path_from(u, v)
        (ru, cu), (rv, cv) = self.cell(u), self.cell(v)
        # cum[k + 1] and cum[-1] of step_lengths(self.seq(u, v)), without the arrays
        at, total = split_lengths(path, ru, cu, rv, cv, k)
        scale = length / total if total > 0 else 0.0
        l1 = at * scale
        n = self.new_node((int(path[k, 0]), int(path[k, 1])), kind, **attrs)
        self.g.remove_edge(u, v)
        self.set_edge(u, n, l1, path[:k])
        self.set_edge(n, v, max(length - l1, 0.0), path[k + 1 :])
        if self._index is not None:
            self._index.split(u, v, k, n, len(path))
        return n

    def reset_index(self) -> None:
        """Drop the edge-cell index; stages that rewire the graph wholesale call this, and
        :meth:`edge_points` rebuilds it on demand."""
        self._index = None

    def dissolvable(self, n: int) -> bool:
        """Whether ``n`` is a degree-2 skeleton node without a target whose two neighbours
        are not already joined (merging it leaves no parallel edge)."""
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
        """Set skeleton nodes' kind from their degree: ``leaf`` at most 1, else ``junction``."""
        for n in self.g.nodes:
            a = self.g.nodes[n]
            if a["kind"] in ("junction", "leaf"):
                a["kind"] = "leaf" if self.g.degree(n) <= 1 else "junction"

    # ---- attaching points to the graph

    def edge_points(self) -> tuple[IntPairs, list[tuple[int, int]], npt.NDArray[np.int64]]:
        """Interior path cells of all edges: (N, 2) cells, the edges ``(u, v)`` and per cell
        ``(edge index, index along the path from u)`` as an (N, 2) array. The index is built
        once and then kept up to date by :meth:`split_edge` and :meth:`attach`; the stages
        that change the graph otherwise reset it."""
        return self._edge_index().points()

    def _edge_index(self) -> EdgeIndex:
        if self._index is None:
            self._index = EdgeIndex.from_graph(self.g)
        return self._index

    def traversable_edge_cells(self, box: tuple[int, int, int, int]) -> IntPairs:
        """The traversable interior path cells of :meth:`edge_points` inside the box
        ``(row_start, row_stop, col_start, col_stop)``, in their order; (K, 2) int64."""
        return self._edge_index().cells_in_box(self.trav_u8, box)

    def edge_cell(self, r: int, c: int) -> tuple[tuple[int, int], int] | None:
        """The first interior path cell of :meth:`edge_points` at ``(r, c)``: its edge
        ``(u, v)`` and index along the path from u; None when no edge runs through it."""
        ix = self._edge_index()
        found = ix.find(r, c)
        if found is None:
            return None
        return ix.elist[found[0]], found[1]

    def attach(self, cell: tuple[int, int], kind: LandmarkKind, **attrs: Any) -> tuple[int, bool]:
        """Add a node at ``cell`` joined to the nearest skeleton point or node it sees along a
        straight traversable segment, else along the shortest traversable path. Returns the
        node and whether it got connected."""
        n = self.new_node(cell, kind, **attrs)
        nodes = self.g.nodes
        others = [m for m in nodes if m != n]
        pts, elist, own = self.edge_points()
        node_cells = np.array([nodes[m]["cell"] for m in others], np.int64).reshape(-1, 2)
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
            j = first_free_line(self.trav_u8, r0, c0, cand[near, 0], cand[near, 1])
            if j >= 0:
                hit = int(near[j])
                length = math.sqrt(float(d2[hit])) * self.res
        path = EMPTY_PATH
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
        """Shortest 8-connected traversable path from ``cell`` to any of the (N, 2)
        candidate cells: ``(candidate index, length m, (K, 2) interior path cells)``, or
        ``(-1, 0.0, EMPTY_PATH)`` when none is reachable."""
        ok = self.trav[cand[:, 0], cand[:, 1]]
        if not ok.any():
            return -1, 0.0, EMPTY_PATH
        idx = np.flatnonzero(ok)
        ends = np.zeros(self.trav.shape, np.uint8)
        ends[cand[idx, 0], cand[idx, 1]] = 1
        # skimage's MCP_Geometric(costs, fully_connected=True).find_costs([cell], ends,
        # find_all_ends=False) and its traceback, as one numba kernel (the same front, heap
        # and ties, without building the MCP object and checking every end per step).
        flat, cost, tb = mcp_first_end(self.trav_u8, int(cell[0]), int(cell[1]), ends)
        if flat < 0 or not np.isfinite(cost):
            return -1, 0.0, EMPTY_PATH
        w = self.trav.shape[1]
        j = int(np.flatnonzero(cand[idx, 0] * w + cand[idx, 1] == flat)[0])
        hit = int(idx[j])
        return hit, float(cost) * self.res, tb[1:-1]

    def snap_to_traversable(self) -> None:
        """Move every non-agent node off the traversable area to the nearest traversable
        cell (step 8 of the build)."""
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
