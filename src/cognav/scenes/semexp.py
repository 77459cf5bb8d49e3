"""Import the SemExp/L3MVN Gibson top-down semantic maps (``*.pbz2``) as :class:`Scene` s.

File format: a bz2-compressed pickle, ``data[scene_name][floor_index]`` is a dict with

* ``floor_height``: Habitat y of the floor (m);
* ``origin``: 2-vector in centimetres; ``origin[1]`` is the Habitat x of map row 0's edge and
  ``origin[0]`` the Habitat z of map column 0's edge;
* ``sem_map``: (16, H, W) array at 5 cm per cell. Channel 0 is the navigable floor (from the
  navmesh, already shrunk by the agent radius, speckled); channels 1-15 are object footprints
  in the order of :data:`SEMEXP_CHANNELS`.

Frame: SemExp map cell ``(r, c)`` has its centre at Habitat ``x = origin[1]/100 + (r+0.5)*0.05``,
``z = origin[0]/100 + (c+0.5)*0.05``, and Habitat ``(hx, hy, hz)`` is world ``(-hz, -hx, hy)``
(:func:`cognav.core.frames.habitat_to_world`). World x therefore decreases with SemExp columns
and world y with SemExp rows: our grid (columns along world x, rows along world y) is the
SemExp map flipped on both axes, ``ours = sem[:, ::-1, ::-1]``, with lower corner
``x0 = -(origin[0]/100 + W*0.05)``, ``y0 = -(origin[1]/100 + H*0.05)``.

Layers built from the map:

* ``navigable``: channel 0 closed with a 3x3 binary closing (2 iterations), minus every object
  footprint (of the kept components; one-cell noise is dropped everywhere, so no invisible
  obstacle remains). Not eroded by the agent radius (the navmesh already is).
* instances: 8-connected components (>= :data:`MIN_COMPONENT_CELLS` cells) of each object
  channel, with an axis-aligned box from the component's extent and an assumed vertical
  interval per category (:data:`SEMEXP_HEIGHTS`; small objects in :data:`SMALL_OBJECT_HEIGHTS`
  stand on the instance below them, or on an unlabelled 0.8 m support; plants and TVs,
  :data:`STACKABLE_CATEGORIES`, stand on a larger floor-standing instance that holds at
  least :data:`MIN_STACK_SUPPORT` of their footprint).
* structure (id 0): every cell that is neither (closed) floor nor an object and lies more
  than ``wall_gap`` metres from the closed floor, split by :func:`structure_layers` into
  walls (``[0, STRUCTURE_HEIGHT)``), furniture along walls and free-standing furniture
  (lower columns); the clearance ring around objects and the margin between an object and
  the floor edge it stops (:data:`MAX_MARGIN_GAP`) are left empty. Then
  :func:`trim_faces` moves every face back to ``face_gap`` (the agent radius, 0.18 m) from
  the closed floor, the margin the navmesh was shrunk by, so walls render where the real
  walls are; a band too thin for two trimmed faces keeps its ridge.
* ``Scene.semexp``: the raw channel 0 and object channels, flipped like the rest
  (:class:`~cognav.scenes.scene.SemexpLayers`), for SemExp's own measurement protocol
  (:mod:`cognav.sim.protocols`).
"""

from __future__ import annotations

import bz2
import collections
import importlib
import io
import math
import numbers
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.errors import CognavError, ExtentError, InputFileError
from cognav.core.frames import (
    MAX_COORDINATE_M,
    MAX_DECOMPRESSED_ENV,
    MAX_EXTENT_ENV,
    GridFrame,
    check_extent,
    max_cells_per_side,
    max_decompressed_bytes,
)
from cognav.scenes.categories import canonical_category
from cognav.scenes.scene import (
    AGENT_RADIUS,
    STRUCTURE_ID,
    ObjectInstance,
    Scene,
    SemexpLayers,
    add_interval,
    empty_columns,
)

#: Map resolution of the SemExp files (m per cell).
SEMEXP_RESOLUTION = 0.05
#: Number of channels in ``sem_map``.
SEMEXP_NUM_CHANNELS = 16
#: Raw category names of channels 1..15, in channel order.
SEMEXP_CHANNELS: tuple[str, ...] = (
    "chair",
    "couch",
    "potted plant",
    "bed",
    "toilet",
    "tv",
    "dining-table",
    "oven",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "cup",
    "bottle",
)
#: Assumed vertical interval ``(lo, hi)`` in metres above the floor of each (canonical)
#: floor-standing category; the maps store no heights. ``tv_monitor`` is a 0.6 m screen on a
#: 0.5 m stand (the stand is added as structure where no other object lies below).
SEMEXP_HEIGHTS: dict[str, tuple[float, float]] = {
    "chair": (0.0, 0.9),
    "sofa": (0.0, 0.85),
    "plant": (0.0, 0.8),
    "bed": (0.0, 0.6),
    "toilet": (0.0, 0.75),
    "tv_monitor": (0.5, 1.1),
    "dining_table": (0.0, 0.75),
    "oven": (0.0, 0.9),
    "sink": (0.0, 0.9),
    "refrigerator": (0.0, 1.8),
}
#: Heights (m) of small objects, which stand on top of the instance their footprint overlaps
#: most, or else on an unlabelled support (structure) of :data:`SMALL_SUPPORT_HEIGHT`.
SMALL_OBJECT_HEIGHTS: dict[str, float] = {
    "book": 0.25,
    "clock": 0.3,
    "vase": 0.3,
    "cup": 0.12,
    "bottle": 0.3,
}
#: Top (m) of the unlabelled support below a small object with no labelled object beneath.
SMALL_SUPPORT_HEIGHT = 0.8
#: Height (m) of walls (full-height structure columns); also the ceiling height.
STRUCTURE_HEIGHT = 2.6
#: Height (m) of unlabelled furniture standing in a recess of the floor along a wall
#: (kitchen and bathroom counters, base cabinets, dressers: the 0.9 m counter standard).
WALL_FURNITURE_HEIGHT = 0.9
#: Height (m) of unlabelled furniture standing free in a room (tables, desks, islands,
#: nightstands: the 0.72-0.76 m table and desk standard).
FREE_FURNITURE_HEIGHT = 0.75
#: Obstacle cells within this distance (m) of both an object footprint and the closed floor
#: are the clearance ring the navmesh leaves around the object (agent radius 0.18 m plus
#: about a cell of rasterisation on either side): they are left empty.
CLEARANCE_RING = 0.25
#: Structure bands at most this wide (m) are walls: a wall up to ~0.34 m thick (drywall
#: 0.10-0.15 m, brick 0.23-0.30 m) plus the 2 x 0.08 m of navmesh margin the default
#: ``wall_gap`` leaves on its two sides. Furniture bands are wider: a 0.6 m counter or a
#: 0.4 m nightstand plus its margins.
MAX_WALL_BAND = 0.5
#: Structure farther than this (m) from any floor or object is wall (or outside the house):
#: furniture is reached from the floor and is at most ~0.8 m deep (desks, counters 0.6 m,
#: wardrobes 0.6 m) beyond the 0.18 m navmesh margin.
MAX_FURNITURE_REACH = 1.0
#: A stretch of non-floor cells along a row or column with floor at both ends, at most this
#: long (m) and with floor in front of it (across, within :data:`MAX_FURNITURE_REACH`), is a
#: recess of the floor's edge: furniture along a wall (a kitchen run is 2-4 m long), where
#: the floor beside it reaches further, up to the wall.
MAX_RECESS_LENGTH = 4.0
#: A free-standing thin structure piece at least this long (m; the bounding box diagonal) is
#: a wall (a partition); shorter thin pieces are parts of furniture.
MIN_WALL_LENGTH = 1.0
#: An object that no floor comes within :data:`CLEARANCE_RING` of, but a floor edge comes
#: within this distance (m, edge to edge) of, is what stops the floor there: the navmesh keeps
#: the agent radius (0.18 m) from it, and the map's 5 cm rasterisation of both the object and
#: the sampled floor adds up to a cell on each side plus the speckle the closing leaves. The
#: cells between them are its margin, left empty.
MAX_MARGIN_GAP = 0.35
#: Goal categories that people stand on furniture (a potted plant on a table, a counter or
#: a toilet tank; a TV on a cabinet); chairs, sofas, beds and toilets stand on the floor.
STACKABLE_CATEGORIES: frozenset[str] = frozenset({"plant", "tv_monitor"})
#: A stackable object whose footprint lies at least this much (fraction of its cells) inside
#: a larger floor-standing instance's footprint stands on top of it: its centre of mass is
#: over that instance, and two solids cannot share the space below.
MIN_STACK_SUPPORT = 0.5
#: Components with fewer cells are dropped as noise.
MIN_COMPONENT_CELLS = 2
#: Default width (m) of the empty band between the closed floor and the structure while
#: walls and furniture are told apart (the rule's band widths assume it).
DEFAULT_WALL_GAP = 0.10
#: Default distance (m) from the closed floor within which structure faces are then trimmed
#: (:func:`trim_faces`): the navmesh stops the agent's centre an agent radius (0.18 m) short
#: of every wall and piece of furniture, so their faces lie that far beyond the floor's edge.
DEFAULT_FACE_GAP = AGENT_RADIUS

_EIGHT = np.ones((3, 3), dtype=bool)

#: Of all the maps in one file together, at most this many times the area of the largest
#: grid (:func:`cognav.core.frames.max_cells_per_side` squared; 20 M cells by default, 8 times
#: the 25 Gibson training houses), since every map becomes a scene in memory.
MAX_FILE_AREA_FACTOR = 5
#: Bound on the bytes of one array that a pickle may create before filling it (numpy's own
#: pickles create an empty array and fill it from data in the stream).
_MAX_RECONSTRUCT_BYTES = 1 << 20


class _Marker:
    """Stands in for ``numpy.ndarray`` in a pickle: only :func:`_reconstruct` accepts it, so a
    pickle cannot call ``ndarray(shape)`` to allocate an array of any size."""

    def __repr__(self) -> str:
        return "numpy.ndarray"


_NDARRAY = _Marker()


def _numpy_module(name: str) -> Any:
    """``numpy._core.<name>`` (numpy 2) or ``numpy.core.<name>`` (numpy 1)."""
    try:
        return importlib.import_module(f"numpy._core.{name}")
    except ImportError:  # numpy 1.x
        return importlib.import_module(f"numpy.core.{name}")


_multiarray = _numpy_module("multiarray")
_numeric = _numpy_module("numeric")


def _reconstruct(subtype: object, shape: object, dtype: object) -> Any:
    """numpy's ``_reconstruct(ndarray, shape, dtype)``, for plain arrays of bounded size."""
    if subtype is not _NDARRAY:
        raise pickle.UnpicklingError(f"_reconstruct of {subtype!r}: only numpy.ndarray")
    dims = shape if isinstance(shape, tuple) else (shape,)
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in dims):
        raise pickle.UnpicklingError(f"_reconstruct: bad shape {shape!r}")
    dt = np.dtype(dtype)  # type: ignore[call-overload]
    if math.prod(dims) * dt.itemsize > _MAX_RECONSTRUCT_BYTES:
        raise pickle.UnpicklingError(f"_reconstruct: array of shape {shape!r} is too large")
    return _multiarray._reconstruct(np.ndarray, dims, dt)


def _codecs_encode(obj: object, encoding: object = "utf-8", errors: object = "strict") -> bytes:
    """``_codecs.encode`` as protocol-2 pickles use it for bytes: latin-1 text only."""
    if not isinstance(obj, str) or encoding not in ("latin1", "latin-1") or errors != "strict":
        raise pickle.UnpicklingError("_codecs.encode: only latin-1 text")
    return obj.encode("latin-1")


#: The only globals a SemExp pickle may reference, exact ``(module, name)`` pairs, as numpy
#: 1.x (``numpy.core``) and 2.x (``numpy._core``) write arrays, dtypes and scalars with any
#: protocol (0-5; protocols 0-2 add ``_codecs.encode`` for the bytes). Each maps to a fixed
#: object, nothing is imported or looked up by name, and dotted names are refused, so a
#: hostile file cannot reach anything else when loaded.
_ALLOWED_GLOBALS: dict[tuple[str, str], Any] = {
    ("numpy.core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy._core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy.core.multiarray", "scalar"): _multiarray.scalar,
    ("numpy._core.multiarray", "scalar"): _multiarray.scalar,
    ("numpy.core.numeric", "_frombuffer"): _numeric._frombuffer,
    ("numpy._core.numeric", "_frombuffer"): _numeric._frombuffer,
    ("numpy", "ndarray"): _NDARRAY,
    ("numpy", "dtype"): np.dtype,
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("_codecs", "encode"): _codecs_encode,
}


class _NumpyOnlyUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if "." not in name:
            found = _ALLOWED_GLOBALS.get((module, name))
            if found is not None:
                return found
        raise pickle.UnpicklingError(f"refusing to load global {module}.{name}")


def _short(value: object, limit: int = 60) -> str:
    """A one-line ``repr`` of ``value`` cut to ``limit`` characters, for error messages."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    try:
        text = " ".join(repr(value).split())  # one line: numpy reprs span several
    except Exception:  # a repr that fails (too deep, broken object) is still an answer
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _label(name: str) -> str:
    """A scene name as it appears in messages: as is when printable, else its repr."""
    return name if name and name.isprintable() and len(name) <= 80 else _short(name, 80)


def _bz2_decompress(p: Path, data: bytes, limit: int) -> bytes:
    """Every bz2 stream in ``data``, refusing more than ``limit`` bytes of output."""
    chunks: list[bytes] = []
    total = 0
    dec = bz2.BZ2Decompressor()
    chunk = dec.decompress(data, max_length=limit + 1)
    while True:
        chunks.append(chunk)
        total += len(chunk)
        if total > limit:
            raise InputFileError(
                p,
                f"decompresses to more than {limit // (1024 * 1024)} MiB "
                f"(set {MAX_DECOMPRESSED_ENV} to change the bound)",
            )
        if dec.eof:
            rest = dec.unused_data
            if not rest:
                return b"".join(chunks)
            dec = bz2.BZ2Decompressor()
            chunk = dec.decompress(rest, max_length=limit + 1 - total)
        elif dec.needs_input:
            raise EOFError("compressed data ended before the end-of-stream marker")
        else:
            chunk = dec.decompress(b"", max_length=limit + 1 - total)


def read_semexp_file(path: str | Path) -> dict[str, dict[int, dict[str, Any]]]:
    """Read and validate a SemExp ``*.pbz2``: ``{scene: {floor: entry}}``.

    Each entry is a dict with ``floor_height`` (float, m), ``origin`` ((2,) float64, cm) and
    ``sem_map`` ((16, H, W) bool). The file may decompress to at most
    :func:`~cognav.core.frames.max_decompressed_bytes`; each map may be at most the grid bound
    (:func:`~cognav.core.frames.check_extent`, 2000 x 2000 cells by default) and all maps
    together :data:`MAX_FILE_AREA_FACTOR` times that area.

    Raises:
        InputFileError: the file is missing, not bz2, too large, not a (numpy-only) pickle, or
            a field is missing or malformed; the message names the file and the field, e.g.
            ``"houses.pbz2: Allensville[0].sem_map: expected (16, H, W), got (3,)"``.
    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "file not found")
    try:
        compressed = p.read_bytes()
    except OSError as exc:
        raise InputFileError(p, f"cannot read ({exc.strerror or exc})") from None
    if not compressed:
        raise InputFileError(p, "empty file")
    limit = max_decompressed_bytes()
    try:
        raw = _bz2_decompress(p, compressed, limit)
    except (OSError, ValueError, EOFError) as exc:
        raise InputFileError(p, f"not a bz2 file ({exc})") from None
    del compressed
    try:
        data = _NumpyOnlyUnpickler(io.BytesIO(raw)).load()
    except Exception as exc:  # any unpickling failure is a malformed file
        msg = _short(str(exc), 120)
        raise InputFileError(p, f"not a SemExp pickle ({type(exc).__name__}: {msg})") from None
    del raw
    if not isinstance(data, Mapping) or not data:
        raise InputFileError(p, "expected a non-empty dict {scene_name: {floor: {...}}}")
    out: dict[str, dict[int, dict[str, Any]]] = {}
    budget = MAX_FILE_AREA_FACTOR * max_cells_per_side() ** 2
    cells = 0
    for scene_name, floors in data.items():
        if not isinstance(scene_name, str):
            raise InputFileError(p, f"scene key {_short(scene_name)} is not a string")
        label = _label(scene_name)
        if not isinstance(floors, Mapping) or not floors:
            raise InputFileError(p, f"{label}: expected a non-empty dict of floors")
        out[scene_name] = {}
        for floor, entry in floors.items():
            if isinstance(floor, bool) or not isinstance(floor, int | np.integer | str):
                raise InputFileError(p, f"{label}: floor key {_short(floor)} is not an integer")
            try:
                floor_idx = int(floor)
            except (TypeError, ValueError, OverflowError):
                raise InputFileError(
                    p, f"{label}: floor key {_short(floor)} is not an integer"
                ) from None
            where = f"{label}[{floor_idx}]"
            if floor_idx in out[scene_name]:
                raise InputFileError(p, f"{where}: floor {floor_idx} is given twice")
            checked = _validate_entry(p, where, entry)
            cells += int(checked["sem_map"].shape[1] * checked["sem_map"].shape[2])
            if cells > budget:
                raise InputFileError(
                    p,
                    f"{where}: the maps hold more than {budget} cells in all "
                    f"({MAX_FILE_AREA_FACTOR} times the grid bound; set {MAX_EXTENT_ENV} "
                    "to change it)",
                )
            out[scene_name][floor_idx] = checked
    return out


def _validate_entry(p: Path, where: str, entry: object) -> dict[str, Any]:
    if not isinstance(entry, Mapping):
        raise InputFileError(p, f"{where}: expected a dict with floor_height, origin, sem_map")
    for key in ("floor_height", "origin", "sem_map"):
        if key not in entry:
            raise InputFileError(p, f"{where}: missing field '{key}'")
    height_raw = entry["floor_height"]
    if (
        isinstance(height_raw, np.ndarray)
        and height_raw.size == 1
        and height_raw.dtype.kind in "iuf"
    ):
        height_raw = height_raw.reshape(-1)[0]
    if isinstance(height_raw, bool) or not isinstance(height_raw, numbers.Real):
        raise InputFileError(
            p, f"{where}.floor_height: expected a number (m), got {_short(height_raw)}"
        )
    try:
        floor_height = float(height_raw)
    except (TypeError, ValueError, OverflowError):
        floor_height = math.nan
    if not (math.isfinite(floor_height) and abs(floor_height) <= MAX_COORDINATE_M):
        raise InputFileError(
            p, f"{where}.floor_height: expected a finite height (m), got {_short(height_raw)}"
        )
    origin_raw = entry["origin"]
    if not isinstance(origin_raw, np.ndarray | list | tuple):
        raise InputFileError(
            p, f"{where}.origin: expected 2 finite numbers (cm), got {_short(origin_raw)}"
        )
    try:
        origin = np.asarray(origin_raw, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError, RecursionError):
        origin = np.zeros(0)
    if origin.shape != (2,) or not np.isfinite(origin).all():
        raise InputFileError(
            p, f"{where}.origin: expected 2 finite numbers (cm), got {_short(origin_raw)}"
        )
    sem = entry["sem_map"]
    if not isinstance(sem, np.ndarray):
        raise InputFileError(
            p, f"{where}.sem_map: expected a numpy array, got {type(sem).__name__}"
        )
    if sem.ndim != 3 or sem.shape[0] != SEMEXP_NUM_CHANNELS or min(sem.shape[1:]) < 1:
        raise InputFileError(
            p, f"{where}.sem_map: expected ({SEMEXP_NUM_CHANNELS}, H, W), got {sem.shape}"
        )
    if sem.dtype.kind not in "biuf":
        raise InputFileError(
            p, f"{where}.sem_map: expected a bool/int/float array, got dtype {sem.dtype}"
        )
    h, w = int(sem.shape[1]), int(sem.shape[2])
    try:
        check_extent(w * SEMEXP_RESOLUTION, h * SEMEXP_RESOLUTION, SEMEXP_RESOLUTION)
    except ExtentError as exc:
        raise InputFileError(p, f"{where}.sem_map: {sem.shape}: {exc}") from None
    try:
        semexp_frame(origin, (h, w))
    except ExtentError as exc:
        raise InputFileError(p, f"{where}.origin: {exc}") from None
    return {"floor_height": floor_height, "origin": origin, "sem_map": sem > 0}


def semexp_frame(origin_cm: npt.ArrayLike, shape: tuple[int, int]) -> GridFrame:
    """The world :class:`GridFrame` of our (flipped) grid for a SemExp map.

    ``origin_cm``: the file's ``origin`` (cm); ``shape``: the map's ``(H, W)``.
    """
    o = np.asarray(origin_cm, dtype=np.float64).reshape(2)
    h, w = shape
    return GridFrame(
        x0=-(float(o[0]) / 100.0 + w * SEMEXP_RESOLUTION),
        y0=-(float(o[1]) / 100.0 + h * SEMEXP_RESOLUTION),
        resolution=SEMEXP_RESOLUTION,
        shape=(h, w),
    )


def _disk_fits(mask: npt.NDArray[np.bool_], radius_cells: float) -> npt.NDArray[np.bool_]:
    """(H, W) bool: cells of ``mask`` covered by a disk of ``radius_cells`` lying inside it
    (a morphological opening by a disk, through two distance transforms)."""
    if not mask.any():
        return np.zeros(mask.shape, dtype=np.bool_)
    centres = np.asarray(
        ndimage.distance_transform_edt(np.pad(mask, 1)) > radius_cells, dtype=np.bool_
    )[1:-1, 1:-1]
    if not centres.any():
        return np.zeros(mask.shape, dtype=np.bool_)
    reach = ndimage.distance_transform_edt(~centres)
    return np.asarray(mask & (reach <= radius_cells), dtype=np.bool_)


def _runs(grid: npt.NDArray[np.bool_]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Per cell of ``grid`` (H, W) bool, along its row: ``(gap, near)``, the length (cells) of
    the stretch of False cells it lies in when True cells close it at both ends (else a
    large number), and its distance (cells) to the nearest True cell of the row."""
    n = grid.shape[1]
    big = 4 * n + 4
    idx = np.broadcast_to(np.arange(n), grid.shape)
    prev = np.maximum.accumulate(np.where(grid, idx, -big), axis=1)
    nxt = np.minimum.accumulate(np.where(grid, idx, big)[:, ::-1], axis=1)[:, ::-1]
    closed_both = (prev >= 0) & (nxt < n)
    gap = np.where(closed_both, nxt - prev - 1, big)
    near = np.minimum(idx - prev, nxt - idx)
    return gap.astype(np.int64), near.astype(np.int64)


def _recessed(
    floor: npt.NDArray[np.bool_], max_length: int, max_depth: int
) -> npt.NDArray[np.bool_]:
    """(H, W) bool: non-floor cells in a recess of the floor's edge: on a stretch of at most
    ``max_length`` non-floor cells along a row (column) with floor at both ends, at most
    ``max_depth`` cells from the floor along the column (row), i.e. in front of it, and on a
    column (row) stretch longer than ``2 * max_depth`` cells, i.e. backed by a wall, not in
    a band between two floors."""
    gap_r, near_r = _runs(floor)
    gap_c, near_c = (a.T for a in _runs(np.ascontiguousarray(floor.T)))
    # in front: floor within max_depth across; behind: no floor within 2 * max_depth across
    # (a band between two floors is a wall, or a wall with built-ins on both sides)
    along_rows = (gap_r <= max_length) & (near_c <= max_depth) & (gap_c > 2 * max_depth)
    along_cols = (gap_c <= max_length) & (near_r <= max_depth) & (gap_r > 2 * max_depth)
    return np.asarray(~floor & (along_rows | along_cols), dtype=np.bool_)


def structure_layers(
    closed: npt.NDArray[np.bool_],
    objects: npt.NDArray[np.bool_],
    wall_gap: float = DEFAULT_WALL_GAP,
    resolution: float = SEMEXP_RESOLUTION,
    object_ids: npt.NDArray[np.int32] | None = None,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Split a SemExp map's unlabelled obstacles into walls and furniture.

    Args:
        closed: (H, W) bool, the closed navigable floor.
        objects: (H, W) bool, the kept object footprints.
        wall_gap: width (m) of the empty band left between the closed floor and structure.
        resolution: cell size (m).
        object_ids: (H, W) int, which object (1, 2, ...) each footprint cell belongs to, 0
            elsewhere; by default each 8-connected component of ``objects`` is one object.

    Returns:
        ``(walls, wall_furniture, free_furniture)``, three disjoint (H, W) bool masks, for
        columns of :data:`STRUCTURE_HEIGHT`, :data:`WALL_FURNITURE_HEIGHT` and
        :data:`FREE_FURNITURE_HEIGHT`. Obstacle cells (neither floor nor object) that are in
        none of them are empty: the ``wall_gap`` band along the floor's edge and the
        clearance ring (:data:`CLEARANCE_RING`) around objects, and, for an object that no
        floor comes within the ring of, the cells between it and a floor edge at most
        :data:`MAX_MARGIN_GAP` from it (the object's margin).

    The rule (heights in the docs' *Structure* section): a structure cell is wall when it
    lies in a band at most :data:`MAX_WALL_BAND` wide (a wall between two floors), farther
    than :data:`MAX_FURNITURE_REACH` from any floor or object, or in a structure component
    joined to those (the house's walls and outside) but not in a recess of the floor
    (:data:`MAX_RECESS_LENGTH`); such a recess is furniture along a wall. A component away
    from the walls is free-standing furniture unless it is a long thin partition
    (:data:`MIN_WALL_LENGTH`). Thin bits of furniture shorter than that stay furniture.
    """
    h, w = closed.shape
    empty = np.zeros((h, w), dtype=np.bool_)
    obstacle = ~closed & ~objects
    if not obstacle.any():
        return empty, empty.copy(), empty.copy()
    stand = closed | objects
    if not stand.any():
        return obstacle.copy(), empty, empty.copy()
    d_floor = ndimage.distance_transform_edt(~closed) * resolution
    structure = obstacle & (d_floor > wall_gap + 1e-9) if wall_gap > 0 else obstacle.copy()
    if objects.any():
        d_obj, (near_r, near_c) = ndimage.distance_transform_edt(~objects, return_indices=True)
        d_obj = d_obj * resolution
        ring = (d_obj <= CLEARANCE_RING + 1e-9) & (d_floor <= CLEARANCE_RING + 1e-9)
        # between an object that no floor reaches within the ring and the floor edge it stops
        # (their gap at most MAX_MARGIN_GAP); an object the floor reaches is reached from
        # there, and a floor across a thin wall behind it is another room's
        if object_ids is None:
            comp, n_comp = ndimage.label(objects, structure=_EIGHT)
        else:
            comp = np.where(objects, object_ids, 0)
            n_comp = int(comp.max())
        gap = ndimage.minimum(d_floor, comp, index=np.arange(1, n_comp + 1))
        stranded = np.concatenate([[False], np.asarray(gap) > CLEARANCE_RING + 1e-9])
        lens = d_obj + d_floor <= MAX_MARGIN_GAP + resolution + 1e-9
        margin = lens & stranded[comp[near_r, near_c]]
        structure &= ~ring
    else:
        margin = np.zeros((h, w), dtype=np.bool_)
    d_stand = ndimage.distance_transform_edt(~stand) * resolution
    deep = structure & (d_stand > MAX_FURNITURE_REACH + 1e-9)
    thick = _disk_fits(structure, 0.5 * MAX_WALL_BAND / resolution)
    thin = structure & ~thick
    recess = _recessed(
        stand,
        int(round(MAX_RECESS_LENGTH / resolution)),
        int(round(MAX_FURNITURE_REACH / resolution)),
    )

    labels, n = ndimage.label(structure, structure=_EIGHT)
    border = np.zeros(n + 1, dtype=np.bool_)
    for edge in (labels[0], labels[-1], labels[:, 0], labels[:, -1]):
        border[edge] = True
    border[np.unique(labels[deep])] = True
    border[0] = False
    walled = border[labels]  # components joined to the outside or to deep structure

    walls = deep | (walled & thick & ~recess)
    wall_furniture = walled & thick & recess & ~deep
    free_furniture = ~walled & thick
    # thin pieces: walls when long or touching a wall, else part of the furniture they touch
    tlabels, tn = ndimage.label(thin, structure=_EIGHT)
    if tn:
        grown = ndimage.grey_dilation(tlabels, footprint=_EIGHT)
        touches_wall = np.zeros(tn + 1, dtype=np.bool_)
        touches_wall[np.unique(grown[walls])] = True
        touches_wall[0] = False
        long_piece = np.zeros(tn + 1, dtype=np.bool_)
        for lab, sl in enumerate(ndimage.find_objects(tlabels), start=1):
            if sl is not None:
                ext = math.hypot(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start)
                long_piece[lab] = ext * resolution >= MIN_WALL_LENGTH
        is_wall = (touches_wall | long_piece)[tlabels] & thin
        walls |= is_wall
        rest = thin & ~is_wall
        wall_furniture |= rest & walled
        free_furniture |= rest & ~walled
    # the objects' margins are emptied last, so that they do not cut a wall off from the
    # walls it joins (which would make the rest of it furniture)
    return (
        np.asarray(walls & ~margin, dtype=np.bool_),
        np.asarray(wall_furniture & ~margin, dtype=np.bool_),
        np.asarray(free_furniture & ~margin, dtype=np.bool_),
    )


def trim_faces(
    layers: tuple[npt.NDArray[np.bool_], ...],
    closed: npt.NDArray[np.bool_],
    face_gap: float = DEFAULT_FACE_GAP,
    resolution: float = SEMEXP_RESOLUTION,
) -> tuple[npt.NDArray[np.bool_], ...]:
    """Move structure faces back to ``face_gap`` metres from the closed floor.

    Habitat's navmesh keeps the agent's centre an agent radius from every wall and piece of
    furniture, so a wall's face lies that far beyond the floor's edge; the classification in
    :func:`structure_layers` leaves a narrower band (``wall_gap``) for its band widths. Each
    layer's cells within ``face_gap`` of the closed floor (cell centres) are emptied, except
    the ridge of the structure (cells at least as far from the floor as each of their 8
    neighbours that is structure), so a band between two floors that is too thin for the
    trimmed face keeps its middle and never opens.

    Args:
        layers: disjoint (H, W) bool structure masks (walls, furniture, ...).
        closed: (H, W) bool, the closed navigable floor.
        face_gap: distance (m) from the floor within which faces are trimmed (0: none).
        resolution: cell size (m).

    Returns:
        The layers, trimmed, in the same order (new arrays).
    """
    if face_gap <= 0 or not closed.any():
        return tuple(np.asarray(m, dtype=np.bool_).copy() for m in layers)
    structure = np.zeros(closed.shape, dtype=np.bool_)
    for m in layers:
        structure |= m
    d_floor = ndimage.distance_transform_edt(~closed) * resolution
    around = ndimage.maximum_filter(np.where(structure, d_floor, -1.0), footprint=_EIGHT)
    ridge = structure & (d_floor >= around - 1e-9)
    keep = (d_floor > face_gap + 1e-9) | ridge
    return tuple(np.asarray(m & keep, dtype=np.bool_) for m in layers)


def semexp_scene_from_map(
    name: str,
    sem_map: npt.ArrayLike,
    origin_cm: npt.ArrayLike,
    floor_height: float = 0.0,
    wall_gap: float = DEFAULT_WALL_GAP,
    face_gap: float = DEFAULT_FACE_GAP,
) -> Scene:
    """Build a :class:`Scene` from one SemExp map.

    Args:
        name: scene name (also the prefix of each instance's ``source_name``).
        sem_map: (16, H, W) SemExp map (any numeric dtype; > 0 is set), SemExp orientation.
        origin_cm: the file's ``origin`` (cm).
        floor_height: Habitat y of the floor (m), kept in ``Scene.floor_height``.
        wall_gap: width (m) of the empty band left between the closed floor and structure
            while walls and furniture are told apart.
        face_gap: structure faces then lie this far (m) from the closed floor
            (:func:`trim_faces`; the navmesh's agent radius by default).

    Raises:
        ValueError: ``sem_map`` is not (16, H, W).
        ExtentError: the map is larger than the grid bound or its origin is not finite.
    """
    raw = np.asarray(sem_map)
    if raw.ndim != 3 or raw.shape[0] != SEMEXP_NUM_CHANNELS:
        raise ValueError(f"sem_map must be ({SEMEXP_NUM_CHANNELS}, H, W), got {raw.shape}")
    h, w = int(raw.shape[1]), int(raw.shape[2])
    frame = semexp_frame(origin_cm, (h, w))  # refuses a grid over the bound, before allocating
    sem = raw > 0
    ours = np.ascontiguousarray(sem[:, ::-1, ::-1])
    res = frame.resolution

    pad = 3
    floor = np.pad(ours[0], pad)
    closed = ndimage.binary_closing(floor, structure=np.ones((3, 3), bool), iterations=2)
    closed = np.asarray(closed[pad:-pad, pad:-pad], dtype=np.bool_)

    # kept components per channel: (channel, category, labels, bounding slice, label)
    comps: list[tuple[int, str, npt.NDArray[np.int32], tuple[slice, slice], int]] = []
    objects = np.zeros((h, w), dtype=np.bool_)
    object_ids = np.zeros((h, w), dtype=np.int32)
    for ch, raw_name in enumerate(SEMEXP_CHANNELS, start=1):
        labels, n = ndimage.label(ours[ch], structure=_EIGHT)
        if n == 0:
            continue
        category = canonical_category(raw_name)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        for lab, sl in enumerate(ndimage.find_objects(labels), start=1):
            if sl is not None and sizes[lab] >= MIN_COMPONENT_CELLS:
                comps.append((ch, category, labels, sl, lab))
                objects[sl] |= labels[sl] == lab
                object_ids[sl][labels[sl] == lab] = len(comps)
    navigable = np.asarray(closed & ~objects, dtype=np.bool_)

    col_lo, col_hi, col_id = empty_columns((h, w))
    layers = trim_faces(
        structure_layers(closed, objects, wall_gap, res, object_ids), closed, face_gap, res
    )
    for mask, height in zip(
        layers,
        (STRUCTURE_HEIGHT, WALL_FURNITURE_HEIGHT, FREE_FURNITURE_HEIGHT),
        strict=True,
    ):
        add_interval(col_lo, col_hi, col_id, mask, 0.0, height, STRUCTURE_ID)

    instances: list[ObjectInstance] = []
    count: dict[int, int] = {}  # per channel, for source names
    # id map of floor-standing instances, to find what small objects stand on
    big_owner = np.zeros((h, w), dtype=np.int32)
    covered = np.zeros((h, w), dtype=np.bool_)
    small = [c for c in comps if c[1] in SMALL_OBJECT_HEIGHTS]
    big = [c for c in comps if c[1] not in SMALL_OBJECT_HEIGHTS]
    # instances that stand on the floor (ids follow ``big``), for stackable objects to rest on
    base_owner = np.zeros((h, w), dtype=np.int32)
    base_cells = np.zeros(len(big) + 1, dtype=np.int64)
    for i, (_, category, labels, sl, lab) in enumerate(big, start=1):
        if category not in STACKABLE_CATEGORIES:
            local = labels[sl] == lab
            base_owner[sl][local] = i
            base_cells[i] = int(local.sum())
    for i, (ch, category, labels, sl, lab) in enumerate(big, start=1):
        local = labels[sl] == lab
        lo, hi = SEMEXP_HEIGHTS[category]
        on: int | None = None
        if category in STACKABLE_CATEGORIES:
            on = _support(base_owner[sl][local], base_cells, int(local.sum()))
            if on is not None:
                base_top = SEMEXP_HEIGHTS[big[on - 1][1]][1]
                lo, hi = base_top, base_top + (hi - lo)
        k = count.get(ch, 0)
        count[ch] = k + 1
        inst = _make_instance(i, category, frame, sl, lo, hi, name, ch, k, on=on)
        instances.append(inst)
        add_interval(col_lo[sl], col_hi[sl], col_id[sl], local, lo, hi, inst.id)
        if lo > 0.0 and on is None:  # an unlabelled stand below (a TV's), where no object is
            below = local & ~covered[sl]
            add_interval(col_lo[sl], col_hi[sl], col_id[sl], below, 0.0, lo, STRUCTURE_ID)
        big_owner[sl][local] = inst.id
        covered[sl] |= local

    for ch, category, labels, sl, lab in small:
        local = labels[sl] == lab
        owners = big_owner[sl][local]
        owners = owners[owners > 0]
        height = SMALL_OBJECT_HEIGHTS[category]
        on = None
        if len(owners):
            on = int(np.bincount(owners).argmax())
            lo = instances[on - 1].top
        else:
            lo = SMALL_SUPPORT_HEIGHT
            add_interval(col_lo[sl], col_hi[sl], col_id[sl], local, 0.0, lo, STRUCTURE_ID)
        k = count.get(ch, 0)
        count[ch] = k + 1
        inst = _make_instance(
            len(instances) + 1, category, frame, sl, lo, lo + height, name, ch, k, on=on
        )
        instances.append(inst)
        add_interval(col_lo[sl], col_hi[sl], col_id[sl], local, lo, lo + height, inst.id)

    return Scene(
        name=name,
        source="semexp",
        frame=frame,
        navigable=navigable,
        col_lo=col_lo,
        col_hi=col_hi,
        col_id=col_id,
        instances=instances,
        rooms=[],
        ceiling_height=STRUCTURE_HEIGHT,
        floor_height=float(floor_height),
        semexp=_raw_layers(ours),
    )


def _support(
    owners: npt.NDArray[np.int32], owner_cells: npt.NDArray[np.int64], cells: int
) -> int | None:
    """The floor-standing instance a stackable object of ``cells`` footprint cells stands on:
    the one below most of its cells (``owners``, the base instance id under each footprint
    cell, 0 where none), when it covers at least :data:`MIN_STACK_SUPPORT` of them and has
    the larger footprint (``owner_cells[id]``); else ``None`` (it stands on the floor)."""
    under = owners[owners > 0]
    if len(under) == 0 or cells == 0:
        return None
    votes = np.bincount(under)
    best = int(votes.argmax())
    if votes[best] < MIN_STACK_SUPPORT * cells or owner_cells[best] <= cells:
        return None
    return best


def _raw_layers(ours: npt.NDArray[np.bool_]) -> SemexpLayers:
    """The raw channels of a flipped map (``ours``, (16, H, W) bool) as :class:`SemexpLayers`:
    channel 0 and each object channel by canonical category."""
    channels = {
        canonical_category(raw_name): np.ascontiguousarray(ours[ch])
        for ch, raw_name in enumerate(SEMEXP_CHANNELS, start=1)
    }
    return SemexpLayers(floor=np.ascontiguousarray(ours[0]), channels=channels)


def _make_instance(
    inst_id: int,
    category: str,
    frame: GridFrame,
    sl: tuple[slice, slice],
    lo: float,
    hi: float,
    scene_name: str,
    channel: int,
    k: int,
    on: int | None = None,
) -> ObjectInstance:
    res = frame.resolution
    r0, r1 = sl[0].start, sl[0].stop
    c0, c1 = sl[1].start, sl[1].stop
    cx = frame.x0 + 0.5 * (c0 + c1) * res
    cy = frame.y0 + 0.5 * (r0 + r1) * res
    return ObjectInstance(
        id=inst_id,
        category=category,
        center=(cx, cy, 0.5 * (lo + hi)),
        size=((c1 - c0) * res, (r1 - r0) * res, hi - lo),
        yaw=0.0,
        on=on,
        room=None,
        source_name=f"{scene_name}:{channel}:{k}",
    )


def _scene_name(scene: str, floor: int) -> str:
    return scene if floor == 0 else f"{scene}_{floor}"


def _entry_scene(
    entry: Mapping[str, Any], scene: str, floor: int, wall_gap: float, face_gap: float
) -> Scene:
    """The :class:`Scene` of one checked file entry (``data[scene][floor]``)."""
    return semexp_scene_from_map(
        _scene_name(scene, floor),
        entry["sem_map"],
        entry["origin"],
        entry["floor_height"],
        wall_gap=wall_gap,
        face_gap=face_gap,
    )


def load_semexp(
    path: str | Path, wall_gap: float = DEFAULT_WALL_GAP, face_gap: float = DEFAULT_FACE_GAP
) -> list[Scene]:
    """Every scene and floor of a SemExp ``*.pbz2``, sorted by scene name then floor.

    Scene names are the file's scene names, with ``f"_{floor}"`` appended for floors > 0.

    Raises:
        InputFileError: see :func:`read_semexp_file`.
    """
    data = read_semexp_file(path)
    scenes: list[Scene] = []
    for scene in sorted(data):
        for floor in sorted(data[scene]):
            scenes.append(_entry_scene(data[scene][floor], scene, floor, wall_gap, face_gap))
    return scenes


def load_semexp_scene(
    path: str | Path,
    name: str,
    floor: int = 0,
    wall_gap: float = DEFAULT_WALL_GAP,
    face_gap: float = DEFAULT_FACE_GAP,
) -> Scene:
    """One scene (and floor) of a SemExp ``*.pbz2``.

    ``name`` is the file's scene name; a name as :func:`load_semexp` writes it for an upper
    floor (``"Scene_1"``) is accepted too when ``floor`` is left at 0.

    Raises:
        InputFileError: see :func:`read_semexp_file`.
        CognavError: unknown scene name or floor (the message lists the available ones).
    """
    data = read_semexp_file(path)
    if name not in data:
        base, _, suffix = name.rpartition("_")
        if floor == 0 and base in data and suffix.isdigit() and int(suffix) in data[base]:
            name, floor = base, int(suffix)
        else:
            raise CognavError(
                f"{path}: unknown scene {name!r}; available: {', '.join(sorted(data))}"
            )
    if floor not in data[name]:
        floors = ", ".join(str(f) for f in sorted(data[name]))
        raise CognavError(f"{path}: scene {name!r} has no floor {floor}; floors: {floors}")
    return _entry_scene(data[name][floor], name, floor, wall_gap, face_gap)


def semexp_cell_of_habitat(position: npt.ArrayLike, origin_cm: npt.ArrayLike) -> tuple[int, int]:
    """SemExp map ``(row, col)`` of a Habitat ``[x, y, z]`` position, as SemExp computes it:
    ``row = int((x - origin[1]/100) * 20)``, ``col = int((z - origin[0]/100) * 20)``."""
    p = np.asarray(position, dtype=np.float64).reshape(3)
    o = np.asarray(origin_cm, dtype=np.float64).reshape(2)
    scale = 1.0 / SEMEXP_RESOLUTION
    return int((p[0] - o[1] / 100.0) * scale), int((p[2] - o[0] / 100.0) * scale)
