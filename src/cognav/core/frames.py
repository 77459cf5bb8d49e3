"""Frame conventions and conversions.

* **World** (ours): x forward, y left, z up; metres; yaw counter-clockwise about +z.
* **Habitat**: x right, y up, z backward (the camera looks along -z). A Habitat point
  ``(hx, hy, hz)`` is the world point ``(-hz, -hx, hy)``. Habitat agent rotations are
  quaternions about +y; a Habitat heading of angle ``a`` about +y equals a world yaw of ``a``
  (both are counter-clockwise seen from above, and Habitat's forward -z maps to world +x).
* **Map cells**: a :class:`GridFrame` puts cell ``(row, col)`` with its lower corner at
  ``(x0 + col * res, y0 + row * res)``; columns grow with world x and rows with world y.

**Grid bound.** Every grid (a scene's, a map's) is at most :func:`max_extent_m` metres a
side (default :data:`DEFAULT_MAX_EXTENT_M` = 100 m; the environment variable
``COGNAV_MAX_EXTENT_M`` overrides it) and at most that extent at
:data:`REFERENCE_RESOLUTION` (5 cm) in cells a side, i.e. 2000 x 2000 cells by default.
:class:`GridFrame` refuses anything larger (and non-finite corners or cell sizes) with an
:class:`~cognav.core.errors.ExtentError`, so a hostile or broken file cannot make cognav
allocate gigabytes: loaders check the extent with :func:`check_extent` before they build
a frame, and no grid exists without a frame.

**Decompression bound.** Compressed inputs (``*.pbz2``, ``*.json.gz``) and JSON files are
read up to :func:`max_decompressed_bytes` (default :data:`DEFAULT_MAX_DECOMPRESSED_MB` =
2048 MiB; the environment variable ``COGNAV_MAX_DECOMPRESSED_MB`` overrides it), so a
small compressed "bomb" cannot fill memory either.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cognav.core.errors import CognavError, ExtentError

#: Default bound (m) on each side of any grid.
DEFAULT_MAX_EXTENT_M = 100.0
#: Environment variable that overrides :data:`DEFAULT_MAX_EXTENT_M` (metres, > 0).
MAX_EXTENT_ENV = "COGNAV_MAX_EXTENT_M"
#: Cell size (m) at which the extent bound is also a bound on cells a side
#: (100 m at 5 cm: 2000 cells).
REFERENCE_RESOLUTION = 0.05
#: Bound (m) on the magnitude of a grid's corner coordinates.
MAX_COORDINATE_M = 1e6
#: Default bound (MiB) on the decompressed size of an input file.
DEFAULT_MAX_DECOMPRESSED_MB = 2048.0
#: Environment variable that overrides :data:`DEFAULT_MAX_DECOMPRESSED_MB` (MiB, > 0).
MAX_DECOMPRESSED_ENV = "COGNAV_MAX_DECOMPRESSED_MB"


def _positive_env(name: str, default: float, unit: str) -> float:
    raw = os.environ.get(name, "").strip()
    if not raw:
        return default
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise CognavError(
            f"environment variable {name}: expected a positive number of {unit}, got {raw!r}"
        )
    return value


def max_decompressed_bytes() -> int:
    """The bound (bytes) on an input file's decompressed size:
    ``COGNAV_MAX_DECOMPRESSED_MB`` MiB if set, else 2048 MiB.

    Raises:
        CognavError: if the environment variable is set but not a positive finite number.
    """
    mb = _positive_env(MAX_DECOMPRESSED_ENV, DEFAULT_MAX_DECOMPRESSED_MB, "MiB")
    return max(1, int(mb * 1024 * 1024))


def max_extent_m() -> float:
    """The bound (m) on each side of a grid: ``COGNAV_MAX_EXTENT_M`` if set, else 100 m.

    Raises:
        CognavError: if the environment variable is set but not a positive finite number.
    """
    return _positive_env(MAX_EXTENT_ENV, DEFAULT_MAX_EXTENT_M, "metres")


def max_cells_per_side() -> int:
    """The bound on cells a side of a grid: :func:`max_extent_m` at 5 cm (2000 by default)."""
    return max(1, int(math.floor(max_extent_m() / REFERENCE_RESOLUTION + 1e-9)))


def check_extent(width_m: float, height_m: float, resolution: float) -> tuple[int, int]:
    """Check a grid of ``width_m`` (world x) by ``height_m`` (world y) metres at
    ``resolution`` m per cell against the bound, before anything is allocated.

    Returns:
        ``(rows, cols)``: the cells needed, ``ceil(size / resolution)`` a side.

    Raises:
        ExtentError: a size or the resolution is not finite, a size is negative, or the grid
            is larger than :func:`max_extent_m` metres or :func:`max_cells_per_side` cells
            a side. The message gives both sizes (2 decimals) and the bound.
    """
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ExtentError(f"grid resolution must be a positive number of metres, got {resolution}")
    if not (math.isfinite(width_m) and math.isfinite(height_m)):
        raise ExtentError(f"grid extent is not finite ({width_m} x {height_m} m)")
    if width_m < 0.0 or height_m < 0.0:
        raise ExtentError(f"grid extent is negative ({width_m:.2f} x {height_m:.2f} m)")
    limit = max_extent_m()
    cells = max_cells_per_side()
    if max(width_m, height_m) > limit * (1.0 + 1e-9):
        raise ExtentError(
            f"area of {width_m:.2f} x {height_m:.2f} m exceeds the {limit:g} m x {limit:g} m "
            f"bound (set {MAX_EXTENT_ENV} to change it)"
        )
    rows = int(math.ceil(height_m / resolution - 1e-9))
    cols = int(math.ceil(width_m / resolution - 1e-9))
    if max(rows, cols) > cells:
        raise ExtentError(
            f"grid of {rows} x {cols} cells at {resolution:g} m exceeds the bound of {cells} "
            f"cells a side (set {MAX_EXTENT_ENV} to change it)"
        )
    return rows, cols


def habitat_to_world(p: Sequence[float]) -> tuple[float, float, float]:
    """Habitat ``[x, y, z]`` (y up) to world ``(x, y, z)`` (z up), metres."""
    hx, hy, hz = float(p[0]), float(p[1]), float(p[2])
    return (-hz, -hx, hy)


def world_to_habitat(p: Sequence[float]) -> tuple[float, float, float]:
    """World ``(x, y, z)`` (z up) to Habitat ``[x, y, z]`` (y up), metres."""
    x, y, z = float(p[0]), float(p[1]), float(p[2])
    return (-y, z, -x)


def quaternion_to_yaw(q: Sequence[float]) -> float:
    """World yaw (radians) of a Habitat rotation quaternion about the up (+y) axis.

    Accepts both orders used in the wild: Habitat's ``[x, y, z, w]`` and numpy-quaternion's
    ``[w, x, y, z]`` (SemExp's Gibson episode files). For a pure rotation about +y exactly
    two components can be non-zero: the scalar and y. In ``[x, y, z, w]`` they sit at
    indices 1 and 3, in ``[w, x, y, z]`` at 0 and 2; the zero pattern tells the order.
    The two patterns never both fit a unit quaternion, so the order is never ambiguous.

    Raises:
        ValueError: if ``q`` does not have 4 finite components or is not about the up axis.
    """
    if len(q) != 4:
        raise ValueError(f"rotation quaternion must have 4 components, got {len(q)}")
    a = [float(v) for v in q]
    if not all(math.isfinite(v) for v in a):
        raise ValueError("rotation quaternion has non-finite components")
    norm = math.sqrt(sum(v * v for v in a))
    if norm < 1e-9:
        raise ValueError("rotation quaternion has zero length")
    a = [v / norm for v in a]
    eps = 1e-4
    xyzw_ok = abs(a[0]) < eps and abs(a[2]) < eps  # [x, y, z, w]: x and z are zero
    wxyz_ok = abs(a[1]) < eps and abs(a[3]) < eps  # [w, x, y, z]: x and z are zero
    if xyzw_ok and not wxyz_ok:
        w, y = a[3], a[1]
    elif wxyz_ok and not xyzw_ok:
        w, y = a[0], a[2]
    else:
        raise ValueError(f"rotation quaternion {list(q)} is not a rotation about the up axis")
    return math.atan2(2.0 * w * y, w * w - y * y)


def yaw_to_quaternion(yaw: float) -> list[float]:
    """Habitat ``[x, y, z, w]`` quaternion for a world yaw (rotation about Habitat +y)."""
    return [0.0, math.sin(yaw / 2.0), 0.0, math.cos(yaw / 2.0)]


@dataclass(frozen=True)
class GridFrame:
    """A 2-D grid over the world's x/y plane.

    ``x0, y0``: world coordinates (metres) of the lower corner of cell ``(0, 0)``;
    ``resolution``: cell size in metres; ``shape``: ``(rows, cols)``.
    """

    x0: float
    y0: float
    resolution: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        """Refuse non-finite or far-away corners, bad cell sizes and grids over the bound.

        Raises:
            ExtentError: see :func:`check_extent`; also for ``|x0|`` or ``|y0|`` above
                :data:`MAX_COORDINATE_M` and a ``shape`` that is not two integers >= 0.
        """
        for name, value in (("x0", self.x0), ("y0", self.y0), ("resolution", self.resolution)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ExtentError(f"grid {name} must be a number, got {value!r}")
        for name, value in (("x0", self.x0), ("y0", self.y0)):
            if not (math.isfinite(value) and abs(value) <= MAX_COORDINATE_M):
                raise ExtentError(
                    f"grid corner {name} = {value:.6g} m is not within +-{MAX_COORDINATE_M:g} m"
                )
        shape = tuple(self.shape)
        if len(shape) != 2 or not all(
            isinstance(n, numbers.Integral) and not isinstance(n, bool) and int(n) >= 0
            for n in shape
        ):
            raise ExtentError(f"grid shape must be two integers >= 0, got {self.shape!r}")
        rows, cols = int(shape[0]), int(shape[1])
        res = float(self.resolution)
        if not (math.isfinite(res) and res > 0.0):
            raise ExtentError(f"grid resolution must be a positive number of metres, got {res}")
        limit_cells = max_cells_per_side()
        if max(rows, cols) > limit_cells:
            raise ExtentError(
                f"grid of {rows} x {cols} cells exceeds the bound of {limit_cells} cells a side "
                f"(set {MAX_EXTENT_ENV} to change it)"
            )
        check_extent(cols * res, rows * res, res)
        object.__setattr__(self, "shape", (rows, cols))

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        """The ``(row, col)`` of the cell containing world point ``(x, y)`` (may be outside)."""
        return (
            int(math.floor((y - self.y0) / self.resolution)),
            int(math.floor((x - self.x0) / self.resolution)),
        )

    def to_world(self, row: float, col: float) -> tuple[float, float]:
        """World ``(x, y)`` of the centre of cell ``(row, col)``."""
        return (
            self.x0 + (col + 0.5) * self.resolution,
            self.y0 + (row + 0.5) * self.resolution,
        )

    def cells_to_world(
        self, rows: npt.ArrayLike, cols: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Vectorised :meth:`to_world`: arrays of rows and cols to arrays of x and y."""
        r = np.asarray(rows, dtype=np.float64)
        c = np.asarray(cols, dtype=np.float64)
        return self.x0 + (c + 0.5) * self.resolution, self.y0 + (r + 0.5) * self.resolution

    def world_to_cells(
        self, xs: npt.ArrayLike, ys: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Vectorised :meth:`to_cell`."""
        x = np.asarray(xs, dtype=np.float64)
        y = np.asarray(ys, dtype=np.float64)
        return (
            np.floor((y - self.y0) / self.resolution).astype(np.int64),
            np.floor((x - self.x0) / self.resolution).astype(np.int64),
        )

    def inside(self, row: int, col: int) -> bool:
        """Whether ``(row, col)`` is a cell of this grid."""
        return 0 <= row < self.shape[0] and 0 <= col < self.shape[1]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` in metres, for ``imshow(origin="lower")``."""
        return (
            self.x0,
            self.x0 + self.shape[1] * self.resolution,
            self.y0,
            self.y0 + self.shape[0] * self.resolution,
        )
