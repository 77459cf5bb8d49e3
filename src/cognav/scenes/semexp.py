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
  stand on the instance below them, or on an unlabelled 0.8 m support).
* structure (id 0, ``[0, STRUCTURE_HEIGHT)``): every cell that is neither (closed) floor nor an
  object and lies more than ``wall_gap`` metres from the closed floor. The gap stands for the
  agent-radius margin the navmesh was shrunk by, so walls render where the real walls are
  (about a radius beyond the navigable edge) rather than on the edge itself.
"""

from __future__ import annotations

import bz2
import io
import math
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.errors import CognavError, InputFileError
from cognav.core.frames import GridFrame
from cognav.scenes.categories import canonical_category
from cognav.scenes.scene import (
    STRUCTURE_ID,
    ObjectInstance,
    Scene,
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
#: Height (m) of structure columns (walls, unlabelled obstacles); also the ceiling height.
STRUCTURE_HEIGHT = 2.6
#: Components with fewer cells are dropped as noise.
MIN_COMPONENT_CELLS = 2
#: Default width (m) of the empty band between the closed floor and the structure.
DEFAULT_WALL_GAP = 0.10

_EIGHT = np.ones((3, 3), dtype=bool)

#: The only globals a SemExp pickle may reference (numpy arrays); anything else is refused,
#: so a hostile file cannot run code when loaded.
_ALLOWED_GLOBALS: frozenset[tuple[str, str]] = frozenset(
    {
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("collections", "OrderedDict"),
    }
)


class _NumpyOnlyUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED_GLOBALS or module.startswith("numpy.dtypes"):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to load global {module}.{name}")


def read_semexp_file(path: str | Path) -> dict[str, dict[int, dict[str, Any]]]:
    """Read and validate a SemExp ``*.pbz2``: ``{scene: {floor: entry}}``.

    Each entry is a dict with ``floor_height`` (float, m), ``origin`` ((2,) float64, cm) and
    ``sem_map`` ((16, H, W) bool).

    Raises:
        InputFileError: the file is missing, not bz2, not a (numpy-only) pickle, or a field is
            missing or malformed; the message names the file and the field.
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
    try:
        raw = bz2.decompress(compressed)
    except (OSError, ValueError, EOFError) as exc:
        raise InputFileError(p, f"not a bz2 file ({exc})") from None
    try:
        data = _NumpyOnlyUnpickler(io.BytesIO(raw)).load()
    except Exception as exc:  # any unpickling failure is a malformed file
        raise InputFileError(p, f"not a SemExp pickle ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, Mapping) or not data:
        raise InputFileError(p, "expected a non-empty dict {scene_name: {floor: {...}}}")
    out: dict[str, dict[int, dict[str, Any]]] = {}
    for scene_name, floors in data.items():
        if not isinstance(scene_name, str):
            raise InputFileError(p, f"scene key {scene_name!r} is not a string")
        if not isinstance(floors, Mapping) or not floors:
            raise InputFileError(p, f"scene {scene_name!r}: expected a non-empty dict of floors")
        out[scene_name] = {}
        for floor, entry in floors.items():
            try:
                floor_idx = int(floor)
            except (TypeError, ValueError):
                raise InputFileError(
                    p, f"scene {scene_name!r}: floor key {floor!r} is not an integer"
                ) from None
            where = f"scene {scene_name!r} floor {floor_idx}"
            out[scene_name][floor_idx] = _validate_entry(p, where, entry)
    return out


def _validate_entry(p: Path, where: str, entry: object) -> dict[str, Any]:
    if not isinstance(entry, Mapping):
        raise InputFileError(p, f"{where}: expected a dict with floor_height, origin, sem_map")
    for key in ("floor_height", "origin", "sem_map"):
        if key not in entry:
            raise InputFileError(p, f"{where}: missing field '{key}'")
    try:
        floor_height = float(entry["floor_height"])
    except (TypeError, ValueError):
        raise InputFileError(p, f"{where}: field 'floor_height' is not a number") from None
    if not math.isfinite(floor_height):
        raise InputFileError(p, f"{where}: field 'floor_height' is not finite")
    try:
        origin = np.asarray(entry["origin"], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputFileError(p, f"{where}: field 'origin' is not numeric") from None
    if origin.shape != (2,) or not np.isfinite(origin).all():
        raise InputFileError(
            p, f"{where}: field 'origin' must be 2 finite numbers (cm), got {entry['origin']!r}"
        )
    sem = entry["sem_map"]
    if not isinstance(sem, np.ndarray):
        raise InputFileError(p, f"{where}: field 'sem_map' is not a numpy array")
    if sem.ndim != 3 or sem.shape[0] != SEMEXP_NUM_CHANNELS or min(sem.shape[1:]) < 1:
        raise InputFileError(
            p,
            f"{where}: field 'sem_map' has shape {sem.shape}, "
            f"expected ({SEMEXP_NUM_CHANNELS}, H, W)",
        )
    if sem.dtype.kind not in "biuf":
        raise InputFileError(p, f"{where}: field 'sem_map' has non-numeric dtype {sem.dtype}")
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


def semexp_scene_from_map(
    name: str,
    sem_map: npt.ArrayLike,
    origin_cm: npt.ArrayLike,
    floor_height: float = 0.0,
    wall_gap: float = DEFAULT_WALL_GAP,
) -> Scene:
    """Build a :class:`Scene` from one SemExp map.

    Args:
        name: scene name (also the prefix of each instance's ``source_name``).
        sem_map: (16, H, W) SemExp map (any numeric dtype; > 0 is set), SemExp orientation.
        origin_cm: the file's ``origin`` (cm).
        floor_height: Habitat y of the floor (m), kept in ``Scene.floor_height``.
        wall_gap: width (m) of the empty band left between the closed floor and structure.
    """
    sem = np.asarray(sem_map) > 0
    if sem.ndim != 3 or sem.shape[0] != SEMEXP_NUM_CHANNELS:
        raise ValueError(f"sem_map must be ({SEMEXP_NUM_CHANNELS}, H, W), got {sem.shape}")
    ours = np.ascontiguousarray(sem[:, ::-1, ::-1])
    h, w = ours.shape[1:]
    frame = semexp_frame(origin_cm, (h, w))
    res = frame.resolution

    pad = 3
    floor = np.pad(ours[0], pad)
    closed = ndimage.binary_closing(floor, structure=np.ones((3, 3), bool), iterations=2)
    closed = np.asarray(closed[pad:-pad, pad:-pad], dtype=np.bool_)

    # kept components per channel: (channel, category, labels, bounding slice, label)
    comps: list[tuple[int, str, npt.NDArray[np.int32], tuple[slice, slice], int]] = []
    objects = np.zeros((h, w), dtype=np.bool_)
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
    navigable = np.asarray(closed & ~objects, dtype=np.bool_)

    col_lo, col_hi, col_id = empty_columns((h, w))
    obstacle = ~closed & ~objects
    if wall_gap > 0 and closed.any():
        dist = ndimage.distance_transform_edt(~closed) * res
        structure = obstacle & (dist > wall_gap + 1e-9)
    else:
        structure = obstacle
    add_interval(col_lo, col_hi, col_id, structure, 0.0, STRUCTURE_HEIGHT, STRUCTURE_ID)

    instances: list[ObjectInstance] = []
    count: dict[int, int] = {}  # per channel, for source names
    # id map of floor-standing instances, to find what small objects stand on
    big_owner = np.zeros((h, w), dtype=np.int32)
    covered = np.zeros((h, w), dtype=np.bool_)
    small = [c for c in comps if c[1] in SMALL_OBJECT_HEIGHTS]
    for ch, category, labels, sl, lab in [c for c in comps if c[1] not in SMALL_OBJECT_HEIGHTS]:
        local = labels[sl] == lab
        lo, hi = SEMEXP_HEIGHTS[category]
        k = count.get(ch, 0)
        count[ch] = k + 1
        inst = _make_instance(len(instances) + 1, category, frame, sl, lo, hi, name, ch, k)
        instances.append(inst)
        add_interval(col_lo[sl], col_hi[sl], col_id[sl], local, lo, hi, inst.id)
        if lo > 0.0:  # an unlabelled stand below (a TV's), where no object is
            below = local & ~covered[sl]
            add_interval(col_lo[sl], col_hi[sl], col_id[sl], below, 0.0, lo, STRUCTURE_ID)
        big_owner[sl][local] = inst.id
        covered[sl] |= local

    for ch, category, labels, sl, lab in small:
        local = labels[sl] == lab
        owners = big_owner[sl][local]
        owners = owners[owners > 0]
        height = SMALL_OBJECT_HEIGHTS[category]
        on: int | None = None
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
    )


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


def load_semexp(path: str | Path, wall_gap: float = DEFAULT_WALL_GAP) -> list[Scene]:
    """Every scene and floor of a SemExp ``*.pbz2``, sorted by scene name then floor.

    Scene names are the file's scene names, with ``f"_{floor}"`` appended for floors > 0.

    Raises:
        InputFileError: see :func:`read_semexp_file`.
    """
    data = read_semexp_file(path)
    scenes: list[Scene] = []
    for scene in sorted(data):
        for floor in sorted(data[scene]):
            e = data[scene][floor]
            scenes.append(
                semexp_scene_from_map(
                    _scene_name(scene, floor),
                    e["sem_map"],
                    e["origin"],
                    e["floor_height"],
                    wall_gap=wall_gap,
                )
            )
    return scenes


def load_semexp_scene(
    path: str | Path, name: str, floor: int = 0, wall_gap: float = DEFAULT_WALL_GAP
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
    e = data[name][floor]
    return semexp_scene_from_map(
        _scene_name(name, floor), e["sem_map"], e["origin"], e["floor_height"], wall_gap=wall_gap
    )


def semexp_cell_of_habitat(position: npt.ArrayLike, origin_cm: npt.ArrayLike) -> tuple[int, int]:
    """SemExp map ``(row, col)`` of a Habitat ``[x, y, z]`` position, as SemExp computes it:
    ``row = int((x - origin[1]/100) * 20)``, ``col = int((z - origin[0]/100) * 20)``."""
    p = np.asarray(position, dtype=np.float64).reshape(3)
    o = np.asarray(origin_cm, dtype=np.float64).reshape(2)
    scale = 1.0 / SEMEXP_RESOLUTION
    return int((p[0] - o[1] / 100.0) * scale), int((p[2] - o[0] / 100.0) * scale)
