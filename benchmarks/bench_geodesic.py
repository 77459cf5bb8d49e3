"""Benchmark: geodesic field (scikit-fmm) for a 20 m x 20 m house at 5 cm (400 x 400 cells).

Run as ``python benchmarks/bench_geodesic.py``. Builds a house-like navigable map (a 4 x 4
grid of 5 m rooms with 1 m doors), then times ``geodesic_field`` from one goal region, the
whole ``GoalDistance.build`` (view points + field) on a generated 10-room house, and, as a
same-run baseline, a plain scipy Euclidean distance transform of the same grid.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from scipy import ndimage

from cognav.scenes.procedural import generate_house
from cognav.sim.geodesic import GoalDistance, geodesic_field


def _house_grid(rooms: int = 4, room_cells: int = 100, wall: int = 3, door: int = 20) -> np.ndarray:
    n = rooms * room_cells
    nav = np.ones((n, n), dtype=bool)
    for k in range(1, rooms):
        nav[k * room_cells - wall // 2 : k * room_cells + wall - wall // 2, :] = False
        nav[:, k * room_cells - wall // 2 : k * room_cells + wall - wall // 2] = False
        for j in range(rooms):
            mid = j * room_cells + room_cells // 2
            nav[k * room_cells - 2 : k * room_cells + 3, mid - door // 2 : mid + door // 2] = True
            nav[mid - door // 2 : mid + door // 2, k * room_cells - 2 : k * room_cells + 3] = True
    return nav


def _median_ms(fn: object, repeats: int) -> float:
    assert callable(fn)
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times)


def main() -> None:
    nav = _house_grid()
    sources = np.zeros_like(nav)
    sources[20:30, 20:30] = True
    fmm = _median_ms(lambda: geodesic_field(nav, sources, 0.05), 10)
    edt = _median_ms(lambda: ndimage.distance_transform_edt(nav), 10)
    scene = generate_house(3, n_rooms=10)
    cat = sorted(scene.categories() & {"chair", "bed", "sofa", "toilet", "plant", "tv_monitor"})[0]
    build = _median_ms(lambda: GoalDistance.build(scene, cat), 5)
    print(
        f"geodesic field, 20 m x 20 m at 5 cm ({nav.shape[0]}x{nav.shape[1]} cells): "
        f"{fmm:.1f} ms  (scipy EDT of the same grid: {edt:.1f} ms, ratio {fmm / edt:.1f}x)"
    )
    print(
        f"GoalDistance.build ({cat}, generated 10-room house, {scene.frame.shape[0]}x"
        f"{scene.frame.shape[1]} cells, view points + field): {build:.1f} ms"
    )


if __name__ == "__main__":
    main()
