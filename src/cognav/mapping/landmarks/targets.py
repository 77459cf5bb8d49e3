"""Steps 3-4 of the build: the landmark-instance mapping (each leaf's target fan, cast once
per leaf), pruning short leaf branches that point at nothing, and fusing leaves of one target.
Operates on a :class:`~cognav.mapping.landmarks.workgraph.WorkGraph`; angles in radians in the
row/col plane (row = sin, col = cos), distances in metres unless named cells.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import networkx as nx
import numpy as np

from cognav.mapping.landmarks.kernels import cast_fan
from cognav.mapping.landmarks.workgraph import WorkGraph, step_lengths

__all__ = ["assign_targets", "cast_target", "fuse", "leaf_direction", "prune"]


# --------------------------------------------------------------------------- 3: targets


def leaf_direction(wg: WorkGraph, n: int) -> float | None:
    """Angle (rad, row = sin, col = cos) from the branch towards the leaf; None if isolated."""
    if wg.g.degree(n) == 0:
        return None
    v = next(iter(wg.g.neighbors(n)))
    seq = wg.seq(n, v)
    cum = step_lengths(seq) * wg.res
    k = int(np.searchsorted(cum, wg.cfg.direction_m))
    k = min(max(k, 1), len(seq) - 1)
    d = seq[0] - seq[k]
    if d[0] == 0 and d[1] == 0:
        return None
    return math.atan2(float(d[0]), float(d[1]))


def cast_target(wg: WorkGraph, n: int) -> tuple[int, float]:
    """Cast leaf ``n``'s target fan (``n_rays`` rays ``±cone_deg`` around its branch
    direction, 16 all around for an isolated point) up to ``reach_m``. Returns ``(code,
    distance m)``: code > 0 an instance id, < 0 ``-(frontier index + 1)``, 0 no hit (then
    the distance is negative)."""
    cfg = wg.cfg
    r0, c0 = wg.cell(n)
    theta = leaf_direction(wg, n)
    if theta is None:
        angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
        offsets = np.zeros(16)
    else:
        half = math.radians(cfg.cone_deg)
        offsets = np.linspace(-half, half, cfg.n_rays) if cfg.n_rays > 1 else np.zeros(1)
        angles = theta + offsets
    code, d = cast_fan(
        wg.lab,
        wg.trav_u8,
        wg.obst,
        float(r0),
        float(c0),
        angles,
        offsets,
        cfg.reach_m / wg.res,
        cfg.los_gap_m / wg.res,
    )
    return int(code), float(d) * wg.res


def assign_targets(wg: WorkGraph, frontier_ids: Sequence[int]) -> None:
    """Give every leaf not cast yet its target (instance ``target`` or ``frontier_id`` from
    ``frontier_ids`` by index) and ``target_dist`` (m); each leaf is cast once."""
    for n in list(wg.g.nodes):
        a = wg.g.nodes[n]
        if a["kind"] != "leaf" or a["cast"]:
            continue
        a["cast"] = True
        code, d = cast_target(wg, n)
        if code > 0:
            a["target"], a["target_dist"] = code, d
        elif code < 0:
            a["frontier_id"], a["target_dist"] = frontier_ids[-code - 1], d


def prune(wg: WorkGraph, frontier_ids: Sequence[int]) -> None:
    """Remove leaf branches shorter than ``prune_m`` that point at no instance (and hang off
    a node of degree >= 3), ``prune_rounds`` times or until none goes; targets are assigned
    before each round and after the last."""
    cfg = wg.cfg
    wg.reset_index()
    for _ in range(cfg.prune_rounds):
        assign_targets(wg, frontier_ids)
        leaves = []
        for n in wg.g.nodes:
            if wg.g.nodes[n]["kind"] == "leaf" and wg.g.degree(n) == 1:
                v = next(iter(wg.g.neighbors(n)))
                leaves.append((float(wg.g.edges[n, v]["length"]), n))
        removed = False
        for length, n in sorted(leaves):
            if length >= cfg.prune_m or wg.g.nodes[n]["target"] is not None:
                continue
            v = next(iter(wg.g.neighbors(n)))
            if wg.g.degree(v) < 3:
                continue
            wg.g.remove_node(n)
            removed = True
        wg.dissolve_all()
        wg.classify()
        if not removed:
            break
    assign_targets(wg, frontier_ids)


# --------------------------------------------------------------------------- 4: fusion


def fuse(wg: WorkGraph, frontier_ids: Sequence[int], rounds: int = 3) -> None:
    """Fuse leaves of one target; a junction left as a stub by a fusion becomes a leaf,
    gets its own target and may fuse in the next round."""
    wg.reset_index()
    for _ in range(rounds):
        assign_targets(wg, frontier_ids)
        if not _fuse_once(wg):
            break
        wg.dissolve_all()
        wg.classify()
    assign_targets(wg, frontier_ids)


def _fusion_groups(wg: WorkGraph) -> dict[tuple[str, int], list[int]]:
    """Leaves by target: ``("i", instance id)`` or ``("f", frontier id)`` -> node ids."""
    groups: dict[tuple[str, int], list[int]] = {}
    for n in wg.g.nodes:
        a = wg.g.nodes[n]
        if a["kind"] != "leaf":
            continue
        if a["target"] is not None:
            groups.setdefault(("i", int(a["target"])), []).append(n)
        elif a["frontier_id"] is not None:
            groups.setdefault(("f", int(a["frontier_id"])), []).append(n)
    return groups


def _fusion_order(wg: WorkGraph, members: list[int]) -> list[int]:
    """Indices into ``members`` (leaves of one target), closest to the target first;
    near-ties (0.1 m bins of ``target_dist``) go to the most central (cells from the group's
    mean), then to the smaller id."""
    cells = np.array([wg.cell(m) for m in members], np.float64)
    spread = np.hypot(*(cells - cells.mean(axis=0)).T)
    return sorted(
        range(len(members)),
        key=lambda i: (
            round(wg.g.nodes[members[i]]["target_dist"] / 0.1),
            spread[i],
            members[i],
        ),
    )


def _fuses_with(wg: WorkGraph, m: int, kept: list[int]) -> bool:
    """Whether leaf ``m`` lies within ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (along the
    graph) of one of the ``kept`` leaves of its target."""
    cfg = wg.cfg
    rm, cm = wg.cell(m)
    for k in kept:
        rk, ck = wg.cell(k)
        if math.hypot(rm - rk, cm - ck) * wg.res > cfg.fuse_m:
            continue
        try:
            gd = nx.dijkstra_path_length(wg.g, k, m, weight="length")
        except nx.NetworkXNoPath:
            continue
        if gd <= cfg.fuse_graph_m:
            return True
    return False


def _fuse_once(wg: WorkGraph) -> bool:
    """One fusion pass over all targets' leaf groups; whether a leaf was removed."""
    groups = _fusion_groups(wg)
    removed = False
    for key in sorted(groups):
        members = groups[key]
        if len(members) < 2:
            continue
        kept: list[int] = []
        for i in _fusion_order(wg, members):
            m = members[i]
            if _fuses_with(wg, m, kept) and wg.g.degree(m) <= 1:
                wg.g.remove_node(m)
                removed = True
            else:
                kept.append(m)
    return removed
