"""Import ProcTHOR house JSON files (``house_*.json`` + ``asset-database.json``) as scenes.

Frame: ProcTHOR (Unity) is y-up with the floor plan in x/z. We use the same convention as for
Habitat, world ``(x, y, z) = (-z, -x, y)`` (:func:`procthor_to_world`). Unity is left-handed,
so the imported house is the mirror image of the house as AI2-THOR renders it; geometry,
topology, distances and every object's pose are consistent within the imported scene, which
is all navigation needs. An object's ``rotation.y`` of ``a`` degrees becomes the world yaw
``+a`` (radians) of its box, whose length axis is the asset's local z (``boundingBox.z``) and
whose width is the asset's local x.

What becomes what (5 cm grid with a 0.5 m margin around the floor):

* rooms: ``floorPolygon`` -> :class:`Room` (type via :data:`ROOM_TYPE_MAP`); the floor is the
  union of the room polygons.
* walls: each wall quad (two floor corners, a height) -> a :data:`WALL_THICKNESS` structure
  band centred on the wall line, from the floor to the wall's top. Walls marked
  ``"empty": true`` are open connections between rooms and are not drawn. Walls listed twice
  (once per room side, once as exterior) are merged. Holes (``holePolygon``, in ``wall0``'s frame:
  x along the wall from its first floor corner, y up) are cut into every wall collinear with
  ``wall0`` that they overlap: a door removes ``[0, top)`` (a lintel remains above), a window
  removes only its band ``[bottom, top)`` (wall below and above). Doors with ``openness`` 0
  (closed doors, typically the exterior door) are not cut.
* objects (and their ``children``, with ``on`` = the parent's instance id): box from the asset's
  ``boundingBox`` (metres, asset frame), ``position`` = the box centre (checked on real
  houses: a dresser's y is half its height, a TV on a stand starts at the stand's top),
  tilts about x/z (a baseball bat lying down) are folded into the box's extents. Objects whose
  type is in :data:`PROCTHOR_CATEGORIES` become instances; unmapped objects of at least
  :data:`MIN_OBSTACLE_VOLUME` become structure (id 0) and smaller ones are dropped. Thin
  wall-mounted objects (paintings, wall TVs) lying wholly inside a wall band are moved out of
  the band, onto its room-side face, so they stay visible.
* navigable = ``largest_component(navigable_from_floor(floor, blocking_mask(...), res))``.
"""

from __future__ import annotations

import json
import logging
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from cognav.core.errors import ExtentError, InputFileError
from cognav.core.frames import (
    MAX_COORDINATE_M,
    MAX_DECOMPRESSED_ENV,
    GridFrame,
    check_extent,
    max_decompressed_bytes,
)
from cognav.core.types import BoolArray
from cognav.scenes.categories import ROOM_TYPES
from cognav.scenes.scene import (
    STRUCTURE_ID,
    ObjectInstance,
    Room,
    Scene,
    add_interval,
    blocking_mask,
    box_mask,
    empty_columns,
    largest_component,
    navigable_from_floor,
    point_in_polygon,
    polygon_mask,
)

log = logging.getLogger(__name__)

#: ProcTHOR ``objectType`` -> cognav category. ArmChair counts as chair (HM3D/mpcat40 file
#: armchairs under chair); Ottoman/Footstool as stool; SideTable/CoffeeTable as table.
#: Types not listed are unmapped: obstacles (structure) when large enough, else dropped.
PROCTHOR_CATEGORIES: dict[str, str] = {
    "Bed": "bed",
    "Sofa": "sofa",
    "ArmChair": "chair",
    "Chair": "chair",
    "Toilet": "toilet",
    "Television": "tv_monitor",
    "HousePlant": "plant",
    "Dresser": "dresser",
    "Fridge": "refrigerator",
    "Sink": "sink",
    "SinkBasin": "sink",
    "CounterTop": "counter",
    "DiningTable": "dining_table",
    "CoffeeTable": "table",
    "SideTable": "table",
    "Desk": "desk",
    "Shelf": "shelf",
    "ShelvingUnit": "bookshelf",
    "Painting": "picture",
    "FloorLamp": "lamp",
    "DeskLamp": "lamp",
    "Stool": "stool",
    "Ottoman": "stool",
    "Footstool": "stool",
    "TVStand": "tv_stand",
    "Bathtub": "bathtub",
    "BathtubBasin": "bathtub",
    "ShowerCurtain": "shower",
    "ShowerDoor": "shower",
    "Mirror": "mirror",
    "Towel": "towel",
    "HandTowel": "towel",
    "WashingMachine": "washing_machine",
    "Microwave": "microwave",
    "Oven": "oven",
    "Cabinet": "cabinet",
    "Laptop": "laptop",
    "Book": "book",
    "AlarmClock": "clock",
    "Vase": "vase",
    "Cup": "cup",
    "Mug": "cup",
    "Bottle": "bottle",
    "WineBottle": "bottle",
}
#: Object types that are openings, not obstacles (never rasterised).
SKIPPED_TYPES: frozenset[str] = frozenset({"Doorway", "Doorframe", "Window"})
#: ProcTHOR ``roomType`` -> cognav room type.
ROOM_TYPE_MAP: dict[str, str] = {
    "Bedroom": "bedroom",
    "Bathroom": "bathroom",
    "Kitchen": "kitchen",
    "LivingRoom": "living_room",
}
#: Thickness (m) of the structure band drawn for each wall.
WALL_THICKNESS = 0.10
#: Grid resolution (m) and margin (m) around the floor's bounding box.
PROCTHOR_RESOLUTION = 0.05
GRID_MARGIN = 0.5
#: Unmapped objects with a smaller box volume (m^3; 1 litre) are dropped, larger ones become
#: structure obstacles.
MIN_OBSTACLE_VOLUME = 0.001
#: Collinearity tolerance (m) when matching a hole to the walls it cuts.
_LINE_TOL = 0.02
#: Deepest nesting of ``children`` accepted (real houses nest 1-2 levels).
MAX_OBJECT_DEPTH = 32

#: ``assetId -> (objectType, (size_x, size_y, size_z))``, sizes in metres in the asset frame.
AssetDatabase = dict[str, tuple[str, tuple[float, float, float]]]


def procthor_to_world(p: Sequence[float]) -> tuple[float, float, float]:
    """ProcTHOR ``(x, y, z)`` (y up) to world ``(x, y, z)`` (z up): ``(-z, -x, y)``, metres."""
    return (-float(p[2]), -float(p[0]), float(p[1]))


# --------------------------------------------------------------------------------------------
# reading


def _short(value: object, limit: int = 60) -> str:
    """A one-line ``repr`` of ``value`` cut to ``limit`` characters, for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _read_json(path: Path) -> Any:
    """The JSON in ``path``; every failure (missing, too large, not UTF-8, not JSON, an
    integer over Python's digit limit, nesting too deep) is an :class:`InputFileError`."""
    if not path.is_file():
        raise InputFileError(path, "file not found")
    limit = max_decompressed_bytes()
    try:
        size = path.stat().st_size
        if size > limit:
            raise InputFileError(
                path,
                f"larger than {limit // (1024 * 1024)} MiB "
                f"(set {MAX_DECOMPRESSED_ENV} to change the bound)",
            )
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(
            path, f"not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        ) from None
    except ValueError as exc:  # e.g. an integer literal over sys.get_int_max_str_digits()
        raise InputFileError(path, f"not valid JSON ({_short(str(exc), 100)})") from None
    except RecursionError:
        raise InputFileError(path, "not valid JSON (nested too deeply)") from None


def _num(path: Path, where: str, value: object) -> float:
    """A finite number within +-:data:`~cognav.core.frames.MAX_COORDINATE_M` (1e6)."""
    ok = not isinstance(value, bool) and isinstance(value, int | float)
    number = math.nan
    if ok:
        try:
            number = float(value)  # type: ignore[arg-type]
        except OverflowError:  # an integer too large for a float
            number = math.nan
    if not (math.isfinite(number) and abs(number) <= MAX_COORDINATE_M):
        raise InputFileError(
            path,
            f"field '{where}' must be a finite number within +-{MAX_COORDINATE_M:g}, "
            f"got {_short(value)}",
        )
    return number


def _xyz(path: Path, where: str, value: object) -> tuple[float, float, float]:
    if not isinstance(value, Mapping):
        raise InputFileError(path, f"field '{where}' must be an object with x, y, z")
    out = []
    for k in ("x", "y", "z"):
        if k not in value:
            raise InputFileError(path, f"field '{where}' is missing '{k}'")
        out.append(_num(path, f"{where}.{k}", value[k]))
    return (out[0], out[1], out[2])


def _list(path: Path, where: str, value: object) -> list[Any]:
    if not isinstance(value, list):
        raise InputFileError(path, f"field '{where}' must be a list")
    return value


def load_asset_database(path: str | Path) -> AssetDatabase:
    """Read ``asset-database.json`` (``{objectType: [asset, ...]}``).

    Returns ``{assetId: (objectType, (size_x, size_y, size_z))}`` with the bounding-box sizes
    in metres in the asset's own frame (y up).

    Raises:
        InputFileError: missing file, invalid JSON, or a malformed asset (names the field).
    """
    p = Path(path)
    data = _read_json(p)
    if not isinstance(data, Mapping):
        raise InputFileError(p, "expected an object {objectType: [assets]}")
    out: AssetDatabase = {}
    for type_name, assets in data.items():
        for i, asset in enumerate(_list(p, f"{type_name}", assets)):
            where = f"{type_name}[{i}]"
            if not isinstance(asset, Mapping):
                raise InputFileError(p, f"field '{where}' must be an object")
            for key in ("assetId", "boundingBox"):
                if key not in asset:
                    raise InputFileError(p, f"field '{where}' is missing '{key}'")
            asset_id = asset["assetId"]
            if not isinstance(asset_id, str):
                raise InputFileError(p, f"field '{where}.assetId' must be a string")
            obj_type = asset.get("objectType", type_name)
            if not isinstance(obj_type, str):
                raise InputFileError(p, f"field '{where}.objectType' must be a string")
            size = _xyz(p, f"{where}.boundingBox", asset["boundingBox"])
            if min(size) < 0:
                raise InputFileError(p, f"field '{where}.boundingBox' has a negative size")
            out[asset_id] = (obj_type, size)
    return out


# --------------------------------------------------------------------------------------------
# walls


@dataclass
class _Wall:
    """A unique wall: floor segment ``a -> b`` in ProcTHOR x/z, height, holes along it."""

    a: npt.NDArray[np.float64]
    b: npt.NDArray[np.float64]
    height: float
    #: (t0, t1, y0, y1): removed for ``t0 <= t <= t1`` (m from ``a``) and ``y0 <= y < y1``.
    holes: list[tuple[float, float, float, float]] = field(default_factory=list)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @property
    def direction(self) -> npt.NDArray[np.float64]:
        return np.asarray((self.b - self.a) / max(self.length, 1e-9), dtype=np.float64)


def _wall_corners(
    path: Path, where: str, wall: Mapping[str, Any]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """First and second floor corner (x/z) and height of a wall polygon."""
    poly = _list(path, f"{where}.polygon", wall.get("polygon"))
    pts = [_xyz(path, f"{where}.polygon[{i}]", q) for i, q in enumerate(poly)]
    if len(pts) < 4:
        raise InputFileError(path, f"field '{where}.polygon' needs 4 corners, got {len(pts)}")
    ys = [q[1] for q in pts]
    y_lo, y_hi = min(ys), max(ys)
    bottom = [np.array([q[0], q[2]]) for q in pts if q[1] - y_lo < 1e-6]
    if len(bottom) < 2 or float(np.linalg.norm(bottom[1] - bottom[0])) < 1e-6:
        raise InputFileError(path, f"field '{where}.polygon' has no two distinct floor corners")
    return bottom[0], bottom[1], y_hi - y_lo


def _wall_key(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> tuple[float, ...]:
    pa = (round(float(a[0]), 3), round(float(a[1]), 3))
    pb = (round(float(b[0]), 3), round(float(b[1]), 3))
    lo, hi = sorted([pa, pb])
    return (*lo, *hi)


def _parse_walls(
    path: Path, house: Mapping[str, Any]
) -> tuple[list[_Wall], dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]]:
    """Unique walls, and each wall id's own (first corner, second corner)."""
    unique: dict[tuple[float, ...], _Wall] = {}
    by_id: dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = {}
    for i, wall in enumerate(_list(path, "walls", house.get("walls", []))):
        where = f"walls[{i}]"
        if not isinstance(wall, Mapping):
            raise InputFileError(path, f"field '{where}' must be an object")
        a, b, height = _wall_corners(path, where, wall)
        wall_id = wall.get("id")
        if isinstance(wall_id, str):
            by_id[wall_id] = (a, b)
        if wall.get("empty") is True:
            continue  # an open connection between two rooms: no wall
        key = _wall_key(a, b)
        if key in unique:
            unique[key].height = max(unique[key].height, height)
        else:
            unique[key] = _Wall(np.array(key[:2]), np.array(key[2:]), height)
    return list(unique.values()), by_id


def _cut_holes(
    path: Path,
    house: Mapping[str, Any],
    walls: list[_Wall],
    by_id: Mapping[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]],
) -> None:
    """Add every door/window hole to the unique walls it overlaps (in place)."""
    for kind in ("doors", "windows"):
        for i, hole in enumerate(_list(path, kind, house.get(kind, []))):
            where = f"{kind}[{i}]"
            if not isinstance(hole, Mapping):
                raise InputFileError(path, f"field '{where}' must be an object")
            if kind == "doors":
                openness = hole.get("openness")
                if openness is not None and _num(path, f"{where}.openness", openness) <= 0.0:
                    continue  # a closed door stays wall
            wall0 = hole.get("wall0")
            if not isinstance(wall0, str) or wall0 not in by_id:
                raise InputFileError(path, f"field '{where}.wall0' names no wall: {wall0!r}")
            poly = _list(path, f"{where}.holePolygon", hole.get("holePolygon"))
            pts = [_xyz(path, f"{where}.holePolygon[{k}]", q) for k, q in enumerate(poly)]
            if len(pts) < 2:
                raise InputFileError(path, f"field '{where}.holePolygon' needs 2 corners")
            t0, t1 = min(q[0] for q in pts), max(q[0] for q in pts)
            y0, y1 = min(q[1] for q in pts), max(q[1] for q in pts)
            if kind == "doors":
                y0 = min(y0, 0.0)
            s, e = by_id[wall0]
            u = (e - s) / max(float(np.linalg.norm(e - s)), 1e-9)
            p0, p1 = s + u * t0, s + u * t1
            for w in walls:
                d = w.direction
                normal = np.array([-d[1], d[0]])
                if abs(abs(float(d @ u)) - 1.0) > 1e-3:
                    continue
                if abs(float((p0 - w.a) @ normal)) > _LINE_TOL:
                    continue
                ta, tb = sorted((float((p0 - w.a) @ d), float((p1 - w.a) @ d)))
                if tb < 0.0 or ta > w.length:
                    continue
                w.holes.append((ta, tb, y0, y1))


def _solid_intervals(
    height: float, cuts: Sequence[tuple[float, float]]
) -> list[tuple[float, float]]:
    """``[0, height)`` minus the union of the ``cuts`` (each ``(y0, y1)``)."""
    out: list[tuple[float, float]] = []
    y = 0.0
    for c0, c1 in sorted(cuts):
        if c0 > y:
            out.append((y, min(c0, height)))
        y = max(y, c1)
        if y >= height:
            break
    if y < height:
        out.append((y, height))
    return [(lo, hi) for lo, hi in out if hi - lo > 1e-6]


def _world_xy(p: npt.NDArray[np.float64]) -> tuple[float, float]:
    """ProcTHOR floor point (x, z) to world (x, y)."""
    return (-float(p[1]), -float(p[0]))


def _rasterise_walls(
    frame: GridFrame,
    walls: list[_Wall],
    col_lo: npt.NDArray[np.float32],
    col_hi: npt.NDArray[np.float32],
    col_id: npt.NDArray[np.int32],
) -> BoolArray:
    """Draw every wall (minus its holes) as structure; returns the (H, W) wall band mask."""
    band = np.zeros(frame.shape, dtype=np.bool_)
    for w in walls:
        ax, ay = _world_xy(w.a)
        bx, by = _world_xy(w.b)
        yaw = math.atan2(by - ay, bx - ax)
        mask = box_mask(
            frame,
            (0.5 * (ax + bx), 0.5 * (ay + by)),
            (w.length + WALL_THICKNESS, WALL_THICKNESS),
            yaw,
        )
        band |= mask
        rows, cols = np.nonzero(mask)
        xs, ys = frame.cells_to_world(rows, cols)
        t = (xs - ax) * math.cos(yaw) + (ys - ay) * math.sin(yaw)
        # group the cells by which holes cover them
        covers = np.zeros((len(rows), len(w.holes)), dtype=bool)
        for j, (t0, t1, _, _) in enumerate(w.holes):
            covers[:, j] = (t >= t0) & (t <= t1)
        patterns, inverse = np.unique(covers, axis=0, return_inverse=True)
        for g, pattern in enumerate(patterns):
            cuts = [(w.holes[j][2], w.holes[j][3]) for j in np.flatnonzero(pattern)]
            sel = inverse.reshape(-1) == g
            cell_mask = np.zeros(frame.shape, dtype=np.bool_)
            cell_mask[rows[sel], cols[sel]] = True
            for lo, hi in _solid_intervals(w.height, cuts):
                add_interval(col_lo, col_hi, col_id, cell_mask, lo, hi, STRUCTURE_ID)
    return band


# --------------------------------------------------------------------------------------------
# objects


def _rot_x(deg: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(deg: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def object_box(
    position: tuple[float, float, float],
    rotation: tuple[float, float, float],
    size: tuple[float, float, float],
) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    """World box of a ProcTHOR object.

    Args:
        position: box centre, ProcTHOR ``(x, y, z)`` (m).
        rotation: Euler angles ``(x, y, z)`` in degrees (Unity applies z, then x, then y).
        size: asset bounding box ``(x, y, z)`` sizes (m).

    Returns:
        ``(center, size, yaw)``: world centre (m), ``(length, width, height)`` (m; length along
        ``yaw`` = the asset's local z after any x/z tilt, width = local x) and yaw (rad).
    """
    half = 0.5 * np.asarray(size, dtype=np.float64)
    tilt = _rot_x(rotation[0]) @ _rot_z(rotation[2])
    ext = np.abs(tilt) @ half  # half extents along the yawed local x, y, z
    yaw = math.remainder(math.radians(rotation[1]), 2.0 * math.pi)
    center = procthor_to_world(position)
    return center, (2.0 * float(ext[2]), 2.0 * float(ext[0]), 2.0 * float(ext[1])), yaw


@dataclass
class _Placed:
    source_id: str
    obj_type: str
    category: str | None
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    parent: int | None  # index into the placed list


def _walk_objects(
    path: Path,
    objects: list[Any],
    assets: Mapping[str, tuple[str, tuple[float, float, float]]],
    where: str,
    parent: int | None,
    out: list[_Placed],
    depth: int = 0,
) -> None:
    if depth > MAX_OBJECT_DEPTH:
        raise InputFileError(
            path, f"field '{where}': objects nested more than {MAX_OBJECT_DEPTH} levels deep"
        )
    for i, obj in enumerate(objects):
        here = f"{where}[{i}]"
        if not isinstance(obj, Mapping):
            raise InputFileError(path, f"field '{here}' must be an object")
        asset_id = obj.get("assetId")
        if not isinstance(asset_id, str):
            raise InputFileError(path, f"field '{here}.assetId' must be a string")
        children = _list(path, f"{here}.children", obj.get("children", []))
        if asset_id not in assets:
            log.warning("%s: %s: unknown assetId %r, object dropped", path, here, asset_id)
            _walk_objects(path, children, assets, f"{here}.children", None, out, depth + 1)
            continue
        obj_type, size = assets[asset_id]
        if obj_type in SKIPPED_TYPES:
            continue
        position = _xyz(path, f"{here}.position", obj.get("position"))
        rot = obj.get("rotation", {"x": 0.0, "y": 0.0, "z": 0.0})
        rotation = _xyz(path, f"{here}.rotation", rot)
        center, box, yaw = object_box(position, rotation, size)
        source_id = obj.get("id")
        out.append(
            _Placed(
                source_id=source_id if isinstance(source_id, str) else asset_id,
                obj_type=obj_type,
                category=PROCTHOR_CATEGORIES.get(obj_type),
                center=center,
                size=box,
                yaw=yaw,
                parent=parent,
            )
        )
        _walk_objects(path, children, assets, f"{here}.children", len(out) - 1, out, depth + 1)


def _move_out_of_walls(
    frame: GridFrame, placed: _Placed, band: BoolArray, floor: BoolArray, walls: list[_Wall]
) -> None:
    """Shift a thin object that lies wholly inside a wall band onto the band's room side."""
    cx, cy, cz = placed.center
    length, width, _ = placed.size
    mask = box_mask(frame, (cx, cy), (length, width), placed.yaw)
    if not mask.any() or (mask & ~band).any() or not walls:
        return
    best: tuple[float, npt.NDArray[np.float64], float] | None = None
    for w in walls:
        ax, ay = _world_xy(w.a)
        bx, by = _world_xy(w.b)
        d = np.array([bx - ax, by - ay]) / max(w.length, 1e-9)
        rel = np.array([cx - ax, cy - ay])
        t = float(rel @ d)
        if t < -WALL_THICKNESS or t > w.length + WALL_THICKNESS:
            continue
        normal = np.array([-d[1], d[0]])
        dist = float(rel @ normal)
        if best is None or abs(dist) < abs(best[0]):
            best = (dist, normal, t)
    if best is None:
        return
    dist, normal, _ = best
    axis_l = np.array([math.cos(placed.yaw), math.sin(placed.yaw)])
    axis_w = np.array([-axis_l[1], axis_l[0]])
    depth = abs(float(axis_l @ normal)) * length + abs(float(axis_w @ normal)) * width
    offset = 0.5 * WALL_THICKNESS + 0.5 * depth + 0.5 * frame.resolution + 1e-3

    def on_floor(sign: float) -> bool:
        px, py = np.array([cx, cy]) + normal * (sign * offset - dist)
        r, c = frame.to_cell(float(px), float(py))
        return frame.inside(r, c) and bool(floor[r, c])

    sign = 1.0 if dist >= 0 else -1.0
    if not on_floor(sign) and on_floor(-sign):
        sign = -sign
    new_xy = np.array([cx, cy]) + normal * (sign * offset - dist)
    placed.center = (float(new_xy[0]), float(new_xy[1]), cz)


# --------------------------------------------------------------------------------------------
# houses


def _parse_rooms(path: Path, house: Mapping[str, Any]) -> list[Room]:
    if "rooms" not in house:
        raise InputFileError(path, "missing field 'rooms'")
    rooms_raw = _list(path, "rooms", house["rooms"])
    if not rooms_raw:
        raise InputFileError(path, "field 'rooms' is empty")
    rooms: list[Room] = []
    for i, room in enumerate(rooms_raw):
        where = f"rooms[{i}]"
        if not isinstance(room, Mapping):
            raise InputFileError(path, f"field '{where}' must be an object")
        raw_type = room.get("roomType")
        if not isinstance(raw_type, str):
            raise InputFileError(path, f"field '{where}.roomType' must be a string")
        snake = re.sub(r"(?<!^)(?=[A-Z])", "_", raw_type).lower()
        room_type = ROOM_TYPE_MAP.get(raw_type, snake)
        if room_type not in ROOM_TYPES:
            raise InputFileError(
                path,
                f"field '{where}.roomType' {raw_type!r} is not one of {', '.join(ROOM_TYPE_MAP)}",
            )
        poly = _list(path, f"{where}.floorPolygon", room.get("floorPolygon"))
        pts = [_xyz(path, f"{where}.floorPolygon[{k}]", q) for k, q in enumerate(poly)]
        if len(pts) < 3:
            raise InputFileError(path, f"field '{where}.floorPolygon' needs >= 3 points")
        polygon = np.array([procthor_to_world(q)[:2] for q in pts], dtype=np.float64)
        rooms.append(Room(id=i, type=room_type, polygon=polygon))
    return rooms


def _house_frame(path: Path, rooms: list[Room], resolution: float) -> GridFrame:
    """The grid over the rooms plus :data:`GRID_MARGIN`; refused (naming the file) before
    anything is allocated when it is over the grid bound of :mod:`cognav.core.frames`."""
    allpts = np.concatenate([r.polygon for r in rooms])
    lo = np.floor((allpts.min(axis=0) - GRID_MARGIN) / resolution) * resolution
    hi = allpts.max(axis=0) + GRID_MARGIN
    try:
        check_extent(float(hi[0] - lo[0]), float(hi[1] - lo[1]), resolution)
        cols, rows = np.ceil((hi - lo) / resolution).astype(int)
        return GridFrame(float(lo[0]), float(lo[1]), resolution, (int(rows), int(cols)))
    except ExtentError as exc:
        raise InputFileError(path, f"field 'rooms': the floor plan is too large: {exc}") from None


def load_procthor_house(
    path: str | Path,
    assets: Mapping[str, tuple[str, tuple[float, float, float]]],
    resolution: float = PROCTHOR_RESOLUTION,
) -> Scene:
    """One ProcTHOR ``house_*.json`` as a :class:`Scene` (name = the file's stem).

    Args:
        path: the house JSON.
        assets: the asset database, from :func:`load_asset_database`.
        resolution: grid cell size (m).

    Raises:
        InputFileError: missing/corrupt JSON, no ``rooms``, a malformed field (named), a
            coordinate beyond +-1e6 m, or a floor plan over the grid bound (100 m a side by
            default, ``COGNAV_MAX_EXTENT_M``).

    Objects whose ``assetId`` is not in ``assets`` are logged as warnings and dropped.
    """
    p = Path(path)
    house = _read_json(p)
    if not isinstance(house, Mapping):
        raise InputFileError(p, "expected a JSON object (a ProcTHOR house)")
    rooms = _parse_rooms(p, house)
    frame = _house_frame(p, rooms, resolution)

    floor = np.zeros(frame.shape, dtype=np.bool_)
    for room in rooms:
        floor |= polygon_mask(frame, room.polygon)
    # close one-cell seams where two room polygons meet on a cell centre
    floor |= np.asarray(ndimage.binary_closing(np.pad(floor, 2)), dtype=np.bool_)[2:-2, 2:-2]

    walls, by_id = _parse_walls(p, house)
    _cut_holes(p, house, walls, by_id)
    col_lo, col_hi, col_id = empty_columns(frame.shape)
    band = _rasterise_walls(frame, walls, col_lo, col_hi, col_id)

    placed: list[_Placed] = []
    _walk_objects(p, _list(p, "objects", house.get("objects", [])), assets, "objects", None, placed)

    instances: list[ObjectInstance] = []
    inst_of: dict[int, int] = {}  # placed index -> instance id
    for idx, obj in enumerate(placed):
        length, width, height = obj.size
        if obj.category is None and length * width * height < MIN_OBSTACLE_VOLUME:
            continue
        _move_out_of_walls(frame, obj, band, floor, walls)
        cx, cy, cz = obj.center
        mask = box_mask(frame, (cx, cy), (length, width), obj.yaw)
        lo, hi = cz - 0.5 * height, cz + 0.5 * height
        if obj.category is None:
            add_interval(col_lo, col_hi, col_id, mask, lo, hi, STRUCTURE_ID)
            continue
        on = inst_of.get(obj.parent) if obj.parent is not None else None
        room_id = next((r.id for r in rooms if point_in_polygon(cx, cy, r.polygon)), None)
        inst = ObjectInstance(
            id=len(instances) + 1,
            category=obj.category,
            center=obj.center,
            size=obj.size,
            yaw=obj.yaw,
            on=on,
            room=room_id,
            source_name=obj.source_id,
        )
        instances.append(inst)
        inst_of[idx] = inst.id
        add_interval(col_lo, col_hi, col_id, mask, lo, hi, inst.id)

    blocking = blocking_mask(col_lo, col_hi, col_id)
    navigable = largest_component(navigable_from_floor(floor, blocking, resolution))
    ceiling = max((w.height for w in walls), default=2.6)
    ceiling = max(ceiling, float(col_hi.max()))  # float32 columns may round up
    return Scene(
        name=p.stem,
        source="procthor",
        frame=frame,
        navigable=navigable,
        col_lo=col_lo,
        col_hi=col_hi,
        col_id=col_id,
        instances=instances,
        rooms=rooms,
        ceiling_height=float(ceiling),
        floor_height=0.0,
    )


def _natural_key(path: Path) -> tuple[int, str]:
    m = re.search(r"(\d+)$", path.stem)
    return (int(m.group(1)) if m else -1, path.name)


def load_procthor_dir(directory: str | Path) -> list[Scene]:
    """Every ``house_*.json`` in a directory (numeric order), with the
    ``asset-database.json`` beside them.

    Raises:
        InputFileError: the directory, the asset database or any house is missing/corrupt.
    """
    d = Path(directory)
    if not d.is_dir():
        raise InputFileError(d, "directory not found")
    db_path = d / "asset-database.json"
    if not db_path.is_file():
        raise InputFileError(db_path, "file not found (it must sit beside the house files)")
    houses = sorted(d.glob("house_*.json"), key=_natural_key)
    if not houses:
        raise InputFileError(d, "no house_*.json files")
    assets = load_asset_database(db_path)
    return [load_procthor_house(h, assets) for h in houses]
