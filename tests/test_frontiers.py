"""Frontier cells and clusters on hand-made layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis.extra.numpy import arrays

from cognav.core.frames import GridFrame
from cognav.mapping.frontiers import (
    cluster_frontiers,
    find_frontiers,
    frontier_cells,
    unknown_beyond,
)

FRAME = GridFrame(x0=-5.0, y0=-5.0, resolution=0.05, shape=(100, 100))


def test_half_explored_map_has_its_frontier_at_the_boundary() -> None:
    explored = np.zeros((100, 100), dtype=np.bool_)
    explored[:, :50] = True
    obstacle = np.zeros_like(explored)
    f = frontier_cells(explored, obstacle)
    assert np.array_equal(np.nonzero(f.any(axis=0))[0], [49])
    assert f[:, 49].all()
    clusters = cluster_frontiers(f, FRAME)
    assert len(clusters) == 1
    c = clusters[0]
    assert c.id == 0 and c.size == 100 and c.cells.shape == (100, 2)
    x_boundary = FRAME.to_world(0, 49)[0]
    assert c.centroid[0] == pytest.approx(x_boundary)
    assert c.centroid[1] == pytest.approx(-2.5)  # the grid spans y -5 .. 0
    assert tuple(c.anchor_cell) in {tuple(rc) for rc in c.cells.tolist()}
    assert c.length_m(0.05) == pytest.approx(5.0)


def test_obstacles_and_map_edges_are_not_frontiers() -> None:
    explored = np.zeros((100, 100), dtype=np.bool_)
    explored[:, :50] = True
    obstacle = np.zeros_like(explored)
    obstacle[20:40, 49] = True  # a wall along part of the boundary
    f = frontier_cells(explored, obstacle)
    assert not f[20:40].any()
    assert f[:20, 49].all() and f[40:, 49].all()
    # Fully explored: the grid's edge does not count as unknown.
    assert not frontier_cells(np.ones((30, 30), bool), np.zeros((30, 30), bool)).any()
    assert cluster_frontiers(np.zeros((100, 100), bool), FRAME) == []


def test_small_clusters_are_dropped_and_clusters_are_sorted() -> None:
    explored = np.zeros((100, 100), dtype=np.bool_)
    explored[10:12, 10:12] = True  # 4 frontier cells
    explored[50:70, 50:70] = True  # 76 frontier cells
    explored[80:85, 10:15] = True  # 16 frontier cells
    f = frontier_cells(explored, np.zeros_like(explored))
    clusters = cluster_frontiers(f, FRAME, min_size_cells=10)
    assert [c.size for c in clusters] == [76, 16]
    assert [c.id for c in clusters] == [0, 1]
    assert len(cluster_frontiers(f, FRAME, min_size_cells=1)) == 3


def test_diagonal_cells_are_one_cluster() -> None:
    mask = np.zeros((100, 100), dtype=np.bool_)
    idx = np.arange(20, 40)
    mask[idx, idx] = True
    clusters = cluster_frontiers(mask, FRAME, min_size_cells=5)
    assert len(clusters) == 1 and clusters[0].size == 20


def test_long_clusters_are_split_deterministically() -> None:
    mask = np.zeros((100, 100), dtype=np.bool_)
    mask[50, :] = True
    a = cluster_frontiers(mask, FRAME, max_size_cells=30)
    b = cluster_frontiers(mask, FRAME, max_size_cells=30)
    assert len(a) == 4
    assert sum(c.size for c in a) == 100
    assert all(c.size <= 35 for c in a)
    cells = np.concatenate([c.cells for c in a])
    assert len({tuple(rc) for rc in cells.tolist()}) == 100
    assert [c.cells.tolist() for c in a] == [c.cells.tolist() for c in b]


def test_bounds_window_gives_the_same_answer() -> None:
    rng = np.random.default_rng(3)
    explored = np.zeros((100, 100), dtype=np.bool_)
    explored[30:60, 20:70] = rng.random((30, 50)) < 0.8
    obstacle = explored & (rng.random((100, 100)) < 0.1)
    full = frontier_cells(explored, obstacle)
    assert np.array_equal(frontier_cells(explored, obstacle, (29, 61, 19, 71)), full)


def test_shape_errors() -> None:
    with pytest.raises(ValueError):
        frontier_cells(np.zeros((3, 3), bool), np.zeros((3, 4), bool))
    with pytest.raises(ValueError):
        cluster_frontiers(np.zeros((3, 3), bool), FRAME)


@settings(max_examples=50, deadline=None)
@given(
    explored=arrays(np.bool_, (12, 15)),
    obstacle=arrays(np.bool_, (12, 15)),
)
def test_frontier_matches_its_definition(explored: np.ndarray, obstacle: np.ndarray) -> None:
    f = frontier_cells(explored, obstacle)
    h, w = explored.shape
    for r in range(h):
        for c in range(w):
            near_unknown = any(
                0 <= r + dr < h and 0 <= c + dc < w and not explored[r + dr, c + dc]
                for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
            )
            expected = bool(explored[r, c] and not obstacle[r, c] and near_unknown)
            assert f[r, c] == expected


def test_find_frontiers_equals_mask_then_clusters() -> None:
    """The windowed search gives exactly the clusters of the full-grid mask, for boxes that
    hold every explored cell (touching the grid's edge or not) and for an empty box."""
    from cognav.mapping.frontiers import find_frontiers

    rng = np.random.default_rng(5)
    frame = GridFrame(x0=-3.0, y0=-3.5, resolution=0.05, shape=(120, 140))
    for trial in range(8):
        explored = np.zeros(frame.shape, dtype=bool)
        r0, c0 = (0, 0) if trial % 3 == 0 else (int(rng.integers(1, 40)), int(rng.integers(1, 40)))
        r1, c1 = r0 + int(rng.integers(20, 80)), c0 + int(rng.integers(20, 100))
        explored[r0:r1, c0:c1] = rng.random((r1 - r0, c1 - c0)) < 0.85
        obstacle = explored & (rng.random(frame.shape) < 0.1)
        box = (max(r0 - 1, 0), r1 + 1, max(c0 - 1, 0), c1 + 1)
        for lo, hi in ((1, None), (10, 25), (3, 40)):
            want = cluster_frontiers(frontier_cells(explored, obstacle, box), frame, lo, hi)
            got = find_frontiers(explored, obstacle, frame, box, lo, hi)
            assert len(got) == len(want)
            for g, w in zip(got, want, strict=True):
                assert np.array_equal(g.cells, w.cells)
                assert (g.id, g.size, g.anchor_cell) == (w.id, w.size, w.anchor_cell)
                assert g.centroid == w.centroid and g.anchor == w.anchor
    empty = np.zeros(frame.shape, dtype=bool)
    assert find_frontiers(empty, empty, frame, (5, 5, 0, 10)) == []
    assert find_frontiers(empty, empty, frame) == []


def test_find_frontiers_orders_ties_as_the_labelled_mask() -> None:
    """Many small clusters of equal size (ties in the size order) on sparse random maps: the
    windowed kernel's clusters and their order are those of ndimage.label on the mask."""
    from cognav.mapping.frontiers import find_frontiers

    rng = np.random.default_rng(11)
    frame = GridFrame(x0=0.0, y0=0.0, resolution=0.05, shape=(60, 70))
    for p in (0.3, 0.5, 0.7):
        explored = rng.random(frame.shape) < p
        obstacle = explored & (rng.random(frame.shape) < 0.2)
        for box in (None, (3, 50, 0, 70), (0, 60, 10, 41)):
            want = cluster_frontiers(frontier_cells(explored, obstacle, box), frame, 1)
            got = find_frontiers(explored, obstacle, frame, box, 1)
            assert [g.cells.tolist() for g in got] == [w.cells.tolist() for w in want]
            assert [(g.centroid, g.anchor) for g in got] == [(w.centroid, w.anchor) for w in want]


def test_the_unknown_beyond_a_shadow_is_its_area_and_beyond_a_doorway_is_open() -> None:
    """A walled room explored but for a 6 x 10-cell shadow behind a table, with a doorway
    onto unknown space: the shadow's frontier borders 60 cells (0.15 m²), the doorway's an
    unknown that reaches the edge of the window (the rest of the house), so inf."""
    explored = np.zeros((100, 100), dtype=np.bool_)
    obstacle = np.zeros_like(explored)
    explored[20:60, 20:60] = True
    obstacle[20:60, 20] = obstacle[20:60, 59] = obstacle[20, 20:60] = obstacle[59, 20:60] = True
    obstacle[59, 35:45] = False  # the doorway, explored floor; beyond it nothing is known
    obstacle[30:34, 30:40] = True  # the table
    explored[34:40, 30:40] = False  # its shadow, enclosed by explored floor
    box = (19, 61, 19, 61)  # every written cell and a ring of unknown around them
    clusters = find_frontiers(explored, obstacle, FRAME, box, min_size_cells=1)
    areas = dict(
        zip(
            (c.anchor_cell for c in clusters),
            unknown_beyond(explored, obstacle, clusters, FRAME.resolution, box),
            strict=True,
        )
    )
    shadow = [a for cell, a in areas.items() if 33 <= cell[0] <= 40]
    door = [a for cell, a in areas.items() if cell[0] >= 58]
    assert shadow == [pytest.approx(60 * 0.05**2)]
    assert door == [math.inf]
    # without a window: the whole grid, whose unknown beyond the doorway reaches its edge
    whole = unknown_beyond(explored, obstacle, clusters, FRAME.resolution)
    assert sorted(whole) == sorted(areas.values())
    assert unknown_beyond(explored, obstacle, [], FRAME.resolution) == []
