"""Benchmark of the embedded renderer (:mod:`cognav.sim.render`).

Run as ``python benchmarks/bench_render.py [--frames N] [--png PATH]``. Builds a 10 m x 8 m
house by hand (five rooms, walls with door gaps and lintels, 22 furniture pieces, some of
them multi-interval: tables on legs, chairs with backs, a TV on a stand, a picture on a
wall), then prints a table of frames/s after warm-up at 640x480 and 160x120, on one numba
thread and on all threads, for both methods and two tilts, and the time to the first frame
in a fresh second process (JIT cache hit). Writes the RGB and depth of one view side by
side to ``/tmp/render_check.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numba
import numpy as np

from cognav.core.frames import GridFrame
from cognav.core.types import Camera, Pose
from cognav.scenes.scene import (
    ObjectInstance,
    Scene,
    add_interval,
    blocking_mask,
    box_mask,
    empty_columns,
    navigable_from_floor,
)
from cognav.sim.render import Frame, RenderMethod, RenderScene, prepare_scene, render

CEILING = 2.6
WALL_T = 0.1
DOOR_TOP = 2.05


class _HouseBuilder:
    """Accumulates walls and furniture into occupancy columns."""

    def __init__(self, frame: GridFrame) -> None:
        self.frame = frame
        self.lo, self.hi, self.ids = empty_columns(frame.shape)
        self.instances: list[ObjectInstance] = []

    def box(
        self, cx: float, cy: float, sx: float, sy: float, z0: float, z1: float, owner: int
    ) -> None:
        mask = box_mask(self.frame, (cx, cy), (sx, sy), 0.0)
        add_interval(self.lo, self.hi, self.ids, mask, z0, z1, owner)

    def wall(self, x0: float, y0: float, x1: float, y1: float, doors: list[float]) -> None:
        """An axis-aligned wall from (x0, y0) to (x1, y1) with 0.9 m doors centred at the
        given positions along it (a lintel above each door)."""
        horizontal = abs(y1 - y0) < 1e-9
        a0, a1 = (x0, x1) if horizontal else (y0, y1)
        cuts = [a0]
        for d in sorted(doors):
            cuts += [d - 0.45, d + 0.45]
        cuts.append(a1)
        for k in range(0, len(cuts), 2):
            s0, s1 = cuts[k], cuts[k + 1]
            self._wall_piece(horizontal, s0, s1, x0, y0, 0.0, CEILING)
        for d in doors:
            self._wall_piece(horizontal, d - 0.45, d + 0.45, x0, y0, DOOR_TOP, CEILING)

    def _wall_piece(
        self, horizontal: bool, s0: float, s1: float, x0: float, y0: float, z0: float, z1: float
    ) -> None:
        mid, length = (s0 + s1) / 2.0, s1 - s0
        if horizontal:
            self.box(mid, y0, length, WALL_T, z0, z1, 0)
        else:
            self.box(x0, mid, WALL_T, length, z0, z1, 0)

    def add(
        self,
        category: str,
        center: tuple[float, float],
        size: tuple[float, float, float],
        bottom: float = 0.0,
        on: int | None = None,
    ) -> int:
        """A furniture box; returns its instance id."""
        k = len(self.instances) + 1
        cx, cy = center
        self.instances.append(
            ObjectInstance(
                id=k,
                category=category,
                center=(cx, cy, bottom + size[2] / 2.0),
                size=size,
                on=on,
            )
        )
        self.box(cx, cy, size[0], size[1], bottom, bottom + size[2], k)
        return k

    def table(self, category: str, center: tuple[float, float], size: tuple[float, float]) -> int:
        """A table: a 4 cm top at 0.72 m on four 5 cm legs."""
        k = len(self.instances) + 1
        cx, cy = center
        self.instances.append(
            ObjectInstance(id=k, category=category, center=(cx, cy, 0.38), size=(*size, 0.76))
        )
        self.box(cx, cy, size[0], size[1], 0.72, 0.76, k)
        for sx in (-1, 1):
            for sy in (-1, 1):
                lx = cx + sx * (size[0] / 2 - 0.05)
                ly = cy + sy * (size[1] / 2 - 0.05)
                self.box(lx, ly, 0.05, 0.05, 0.0, 0.72, k)
        return k

    def chair(self, center: tuple[float, float], back_dir: tuple[int, int]) -> int:
        """A 0.45 m chair: seat at 0.42-0.47 m on legs, a back to 0.95 m on one side."""
        k = len(self.instances) + 1
        cx, cy = center
        self.instances.append(
            ObjectInstance(id=k, category="chair", center=(cx, cy, 0.475), size=(0.45, 0.45, 0.95))
        )
        self.box(cx, cy, 0.45, 0.45, 0.42, 0.47, k)
        for sx in (-1, 1):
            for sy in (-1, 1):
                self.box(cx + sx * 0.2, cy + sy * 0.2, 0.05, 0.05, 0.0, 0.42, k)
        bx, by = back_dir
        if bx != 0:
            self.box(cx + bx * 0.2, cy, 0.05, 0.45, 0.47, 0.95, k)
        else:
            self.box(cx, cy + by * 0.2, 0.45, 0.05, 0.47, 0.95, k)
        return k


def build_house() -> Scene:
    """A hand-built 10 m x 8 m single-floor house with five rooms and 22 objects."""
    frame = GridFrame(x0=-0.5, y0=-0.5, resolution=0.05, shape=(180, 220))
    b = _HouseBuilder(frame)
    # Outer walls (the house spans x 0..10, y 0..8).
    b.wall(0.0, 0.0, 10.0, 0.0, [])
    b.wall(0.0, 8.0, 10.0, 8.0, [])
    b.wall(0.0, 0.0, 0.0, 8.0, [])
    b.wall(10.0, 0.0, 10.0, 8.0, [])
    # Interior walls with doors.
    b.wall(5.0, 0.0, 5.0, 8.0, [2.0, 6.0])  # living | bedroom/office
    b.wall(5.0, 4.0, 10.0, 4.0, [7.5])  # bedroom | office
    b.wall(0.0, 5.0, 3.0, 5.0, [1.8])  # living | bathroom
    b.wall(3.0, 5.0, 3.0, 8.0, [])  # bathroom | kitchen
    # Living room (x 0..5, y 0..5).
    b.add("sofa", (0.55, 2.5), (0.9, 2.0, 0.85))
    stand = b.add("tv_stand", (4.7, 2.5), (0.45, 1.4, 0.5))
    b.add("tv_monitor", (4.75, 2.5), (0.1, 1.1, 0.65), bottom=0.5, on=stand)
    b.table("table", (2.2, 2.5), (0.6, 1.0))
    b.add("plant", (0.45, 0.45), (0.5, 0.5, 1.1))
    b.add("picture", (2.5, 0.08), (1.0, 0.04, 0.6), bottom=1.3)
    b.add("lamp", (0.4, 4.5), (0.35, 0.35, 1.6))
    # Kitchen / dining (x 3..5, y 5..8).
    b.add("refrigerator", (4.6, 7.6), (0.7, 0.7, 1.8))
    b.add("counter", (3.5, 7.65), (0.9, 0.6, 0.9))
    b.table("dining_table", (4.0, 6.2), (0.8, 0.8))
    b.chair((3.4, 6.2), (-1, 0))
    # Bathroom (x 0..3, y 5..8).
    b.add("toilet", (0.4, 7.5), (0.6, 0.4, 0.75))
    b.add("sink", (1.5, 7.75), (0.6, 0.45, 0.85))
    b.add("bathtub", (2.55, 6.5), (0.8, 1.7, 0.55))
    # Bedroom (x 5..10, y 0..4).
    b.add("bed", (8.9, 1.6), (2.1, 1.7, 0.6))
    b.add("nightstand", (9.7, 0.4), (0.45, 0.45, 0.55))
    b.add("wardrobe", (6.2, 0.35), (1.5, 0.6, 2.1))
    b.add("plant", (5.5, 3.5), (0.4, 0.4, 0.9))
    # Office (x 5..10, y 4..8).
    b.table("desk", (8.6, 7.55), (1.4, 0.7))
    b.chair((8.6, 6.9), (0, -1))
    b.add("bookshelf", (9.7, 5.4), (0.45, 1.2, 1.9))
    b.add("sofa", (6.0, 7.5), (1.8, 0.8, 0.8))

    floor = np.zeros(frame.shape, dtype=np.bool_)
    r0, c0 = frame.to_cell(0.0, 0.0)
    r1, c1 = frame.to_cell(10.0, 8.0)
    floor[r0:r1, c0:c1] = True
    blocking = blocking_mask(b.lo, b.hi, b.ids)
    navigable = navigable_from_floor(floor, blocking, frame.resolution)
    return Scene(
        name="bench_house",
        source="benchmark",
        frame=frame,
        navigable=navigable,
        col_lo=b.lo,
        col_hi=b.hi,
        col_id=b.ids,
        instances=b.instances,
        ceiling_height=CEILING,
    )


def bench_poses() -> list[Pose]:
    """A tour: turning in place in each room and walking through the living room."""
    spots = [(2.5, 3.5), (3.0, 1.2), (7.5, 2.5), (7.0, 6.0), (1.5, 6.2), (4.2, 5.6)]
    poses = [Pose(x, y, k * math.pi / 6.0) for x, y in spots for k in range(12)]
    poses += [Pose(1.2 + 0.25 * k, 1.5 + 0.1 * k, 0.3) for k in range(12)]
    return poses


def _fps(
    rs: RenderScene,
    poses: list[Pose],
    cam: Camera,
    tilt: float,
    method: RenderMethod,
    n_frames: int,
) -> float:
    for p in poses[:3]:  # warm-up (JIT, ray tables)
        render(rs, p, tilt, cam, method=method)
    t0 = time.perf_counter()
    for k in range(n_frames):
        render(rs, poses[k % len(poses)], tilt, cam, method=method)
    return n_frames / (time.perf_counter() - t0)


_CHILD = """
import sys, time, json
t0 = time.perf_counter()
sys.path.insert(0, {bench_dir!r})
import bench_render
from cognav.core.types import Camera, Pose
from cognav.sim.render import prepare_scene, render
t1 = time.perf_counter()
scene = bench_render.build_house()
t2 = time.perf_counter()
rs = prepare_scene(scene)
t3 = time.perf_counter()
frame = render(rs, Pose(2.5, 3.5, 0.0), 0.0, Camera())
t4 = time.perf_counter()
print(json.dumps(dict(imports=t1 - t0, build=t2 - t1, prepare=t3 - t2, render=t4 - t3,
                      total=t4 - t0, prepare_render=t4 - t2)))
"""


def second_process_first_frame() -> tuple[dict[str, float], float]:
    """Spawn a fresh interpreter that imports, prepares and renders one 640x480 frame."""
    code = _CHILD.format(bench_dir=os.path.dirname(os.path.abspath(__file__)))
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    wall = time.perf_counter() - t0
    return json.loads(out.strip().splitlines()[-1]), wall


def write_check_png(frame: Frame, path: str, max_depth: float) -> None:
    """RGB and a colour-mapped depth (black = no reading) side by side."""
    import imageio.v3 as iio
    from matplotlib import colormaps

    d = np.clip(frame.depth / max_depth, 0.0, 1.0)
    dep = (colormaps["viridis"](d)[..., :3] * 255).astype(np.uint8)
    dep[frame.depth == 0.0] = 0
    iio.imwrite(path, np.concatenate([frame.rgb, dep], axis=1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames per measurement")
    parser.add_argument("--png", default="/tmp/render_check.png")
    args = parser.parse_args()

    scene = build_house()
    t0 = time.perf_counter()
    rs = prepare_scene(scene)
    t_prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    render(rs, Pose(2.5, 3.5, 0.0), 0.0, Camera())
    t_first = time.perf_counter() - t0
    poses = bench_poses()
    n_threads = numba.get_num_threads()  # all threads unless NUMBA_NUM_THREADS says less
    print(
        f"scene: {scene.frame.shape[1]}x{scene.frame.shape[0]} cells at "
        f"{scene.frame.resolution} m, {len(scene.instances)} instances, "
        f"{rs.n_intervals} intervals; prepare_scene {t_prep * 1e3:.1f} ms; "
        f"first render in this process {t_first:.2f} s (JIT compile or cache load)"
    )
    print(f"{len(poses)} poses cycled; numba threads available: {n_threads}")
    print()
    header = f"{'resolution':>10} {'method':>8} {'tilt':>6} {'fps 1 thread':>13} "
    header += f"{'fps ' + str(n_threads) + ' threads':>14}"
    print(header)
    print("-" * len(header))
    for w, h in ((640, 480), (160, 120)):
        cam = Camera(width=w, height=h)
        for method in ("columns", "rays"):
            for tilt_deg in (0.0, -30.0):
                tilt = math.radians(tilt_deg)
                n = args.frames if method == "columns" else max(args.frames // 10, 10)
                numba.set_num_threads(1)
                f1 = _fps(rs, poses, cam, tilt, method, n)
                numba.set_num_threads(n_threads)
                fa = _fps(rs, poses, cam, tilt, method, n)
                print(f"{w}x{h:<6} {method:>8} {tilt_deg:>6.0f} {f1:>13.1f} {fa:>14.1f}")
    print()
    child, wall = second_process_first_frame()
    print("second process, first 640x480 frame (JIT cache):")
    print(
        f"  inside the process: {child['total']:.3f} s (imports {child['imports']:.3f}, "
        f"build scene {child['build']:.3f}, prepare {child['prepare']:.3f}, "
        f"first render {child['render']:.3f}); whole subprocess wall time {wall:.3f} s"
    )
    cam = Camera()
    frame = render(rs, Pose(2.5, 3.5, 0.0), 0.0, cam)
    write_check_png(frame, args.png, cam.max_depth)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
