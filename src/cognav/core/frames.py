"""Frame conventions and conversions.

* **World** (ours): x forward, y left, z up; metres; yaw counter-clockwise about +z.
* **Habitat**: x right, y up, z backward (the camera looks along -z). A Habitat point
  ``(hx, hy, hz)`` is the world point ``(-hz, -hx, hy)``. Habitat agent rotations are
  quaternions about +y; a Habitat heading of angle ``a`` about +y equals a world yaw of ``a``
  (both are counter-clockwise seen from above, and Habitat's forward -z maps to world +x).
* **Map cells**: a :class:`GridFrame` puts cell ``(row, col)`` with its lower corner at
  ``(x0 + col * res, y0 + row * res)``; columns grow with world x and rows with world y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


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
