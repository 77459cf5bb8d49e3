"""The build's inputs as crop rasters: the crop box around the traversable area, the target
label image (instances and frontier clusters), the obstacle cells that block target rays and
the visited positions in cells. Full-map arrays are (M, M); crops are (h, w)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray
from cognav.mapping.landmarks.config import LandmarkConfig
from cognav.mapping.landmarks.graph import IntPairs

__all__ = ["Box", "TargetLabels", "crop_box", "label_targets", "obstacle_raster", "visited_cells"]

#: The 4-connected cross (``ndimage.binary_dilation``'s default structure) as a cv2 kernel.
_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)

#: A crop box ``(r0, r1, c0, c1)`` in map cells: rows ``r0:r1``, columns ``c0:c1``.
Box = tuple[int, int, int, int]


def crop_box(trav: BoolArray, extra: Iterable[tuple[int, int]], margin: int) -> Box | None:
    """Bounding box of the (M, M) traversable cells and the ``extra`` cells (row, col), grown
    by ``margin`` cells and clipped to the map; ``None`` when nothing is traversable."""
    rows = np.flatnonzero(trav.any(axis=1))
    if len(rows) == 0:
        return None
    cols = np.flatnonzero(trav.any(axis=0))
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    for r, c in extra:
        r0, r1, c0, c1 = min(r0, r), max(r1, r + 1), min(c0, c), max(c1, c + 1)
    h, w = trav.shape
    return max(r0 - margin, 0), min(r1 + margin, h), max(c0 - margin, 0), min(c1 + margin, w)


@dataclass(frozen=True)
class TargetLabels:
    """What rays can hit, in crop cells.

    ``lab``: (h, w) int32, instance id (> 0) on its footprint, ``-(k + 1)`` on the cells of
    the k-th frontier cluster not covered by an instance, 0 elsewhere; ``instances``:
    instance id -> (K, 2) int64 crop cells of its footprint inside the crop;
    ``frontier_ids``: the clusters' ids in input order (``k`` -> id); ``frontiers``:
    ``(frontier_id, (K, 2) int64 crop cells)`` per cluster; ``frontier_clusters``: each
    cluster's (K, 2) int64 map cells (uncropped), in input order (``frontier_map_cells``:
    all of them in one array).
    """

    lab: npt.NDArray[np.int32]
    instances: dict[int, IntPairs]
    frontier_ids: list[int]
    frontiers: list[tuple[int, IntPairs]]
    frontier_clusters: tuple[IntPairs, ...] = ()

    @property
    def frontier_map_cells(self) -> IntPairs:
        """(F, 2) int64 map cells of all clusters (uncropped), in input order."""
        if not self.frontier_clusters:
            return np.zeros((0, 2), np.int64)
        return np.concatenate(self.frontier_clusters)


def label_targets(
    instance_cells: Mapping[int, tuple[npt.ArrayLike, npt.ArrayLike]] | None,
    frontiers: Sequence[tuple[int, npt.ArrayLike, npt.ArrayLike]],
    box: Box,
) -> TargetLabels:
    """Rasterize the instances' footprints (id -> (rows, cols) map cells) and the frontier
    clusters (``(frontier_id, rows, cols)`` map cells) into the crop ``box``.

    Raises:
        ValueError: an instance id below 1.
    """
    r0, r1, c0, c1 = box
    h, w = r1 - r0, c1 - c0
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
    return TargetLabels(
        lab, crop_instances, frontier_ids, crop_frontiers, tuple(all_frontier_cells)
    )


def obstacle_raster(
    obstacles: BoolArray | None,
    lab: npt.NDArray[np.int32],
    box: Box,
    cfg: LandmarkConfig,
    res: float,
) -> npt.NDArray[np.uint8]:
    """(h, w) uint8 crop cells that stop target rays: the (M, M) ``obstacles`` inside
    ``box`` (all zero without them), less the labelled cells of ``lab`` and the cells within
    ``obstacle_grace_m`` (``res`` m per cell) of an instance."""
    r0, r1, c0, c1 = box
    obst = np.zeros(lab.shape, np.uint8)
    if obstacles is not None:
        # Obstacle cells next to an instance are likely parts of it the detector missed:
        # within ``obstacle_grace_m`` of an instance cell they do not block rays.
        grace = int(round(cfg.obstacle_grace_m / res))
        near_inst = lab > 0
        if grace > 0 and near_inst.any():
            # ndimage.binary_dilation(near_inst, iterations=grace): the cross, grace times
            u = near_inst.astype(np.uint8)
            border = cv2.BORDER_CONSTANT
            grown = cv2.dilate(u, _CROSS, iterations=grace, borderType=border, borderValue=0)
            near_inst = np.asarray(grown > 0, dtype=np.bool_)
        obst = (obstacles[r0:r1, c0:c1] & ~near_inst & (lab == 0)).astype(np.uint8)
    return obst


def visited_cells(visited: npt.ArrayLike | None, frame: GridFrame) -> npt.NDArray[np.float64]:
    """(N, 2) float64 (row, col) map cells of visited positions, from an (M, M) bool mask or
    (N, 2) world x/y (m).

    Raises:
        ValueError: a mask whose shape is not the frame's.
    """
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
