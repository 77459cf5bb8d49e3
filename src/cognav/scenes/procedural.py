"""Seeded procedural houses: room layout, walls with doors, and furniture by room type.

:func:`generate_house` turns an integer seed into a single-floor :class:`Scene`:

1. **Room types** (3-10 rooms): always a living room and a bedroom, a kitchen and a bathroom
   from 4 rooms up, sometimes a hallway and a dining room, the rest bedrooms, offices and
   bathrooms.
2. **Layout**: a rectangular footprint sized to the rooms' target areas, cut by recursive
   rectangle subdivision (a treemap; the best of many random cuts by a cost on aspect ratio,
   side lengths and which rooms touch), or, with a hallway, a corridor spine with rooms on
   both sides. Coordinates are snapped to 5 cm; the house's min corner is the world origin.
3. **Walls and doors**: walls 0.10-0.14 m thick, full ceiling height (2.6 m), centred on the
   room boundaries; doors are 0.9 m gaps (wider openings between living spaces) along a
   minimum spanning tree of the room adjacency graph, plus sometimes one extra. The outer
   boundary is closed.
4. **Furniture**: per-room recipes (bed with nightstands, sofa facing a TV on a stand, dining
   table with chairs around, counter runs, ...), mostly against walls, out of door zones, not
   overlapping except for stacked objects (which start at their supporter's top). Every
   blocking placement is checked on a local raster to keep the room traversable and every
   goal object within reach; a final pass on the whole house removes what still fails.

All randomness comes from ``numpy.random.default_rng(seed)``: one seed gives one house, bit
for bit. Yaws are multiples of 90 degrees; an object's first size axis is along its yaw
(objects against a wall have their front facing into the room, at ``yaw + pi/2``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from cognav.core.errors import SpecError
from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, FloatArray, IntArray
from cognav.scenes.categories import GOAL_CATEGORIES, ROOM_TYPES
from cognav.scenes.scene import (
    AGENT_HEIGHT,
    AGENT_RADIUS,
    MAX_CLIMB,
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
    polygon_mask,
)

#: Ceiling (and wall) height, metres.
CEILING_HEIGHT = 2.6
#: Free border around the house in the grid, metres.
GRID_MARGIN = 0.5
MIN_ROOMS = 3
MAX_ROOMS = 10
#: Width of an ordinary door gap, metres.
DOOR_WIDTH = 0.9
#: Goal objects must have a navigable cell within this distance (m) of their footprint.
GOAL_REACH = 1.0
#: Resolutions (m per cell) accepted by :func:`generate_house`.
MIN_RESOLUTION = 0.02
MAX_RESOLUTION = 0.1

_SNAP = 0.05
_EPS = 1e-6
#: Shortest shared wall (m) that can take a door with 0.35 m of wall either side.
_MIN_SHARED = 1.6
_DOOR_END_MARGIN = 0.35
#: Door keep-out zone: this far into the room and this far either side of the gap (m).
_DOOR_ZONE_DEPTH = 0.8
_DOOR_ZONE_SIDE = 0.15
_INTERIOR_GAP = 0.02
_OUTER_WALL = 0.14
#: Agent radius used when checking a room stays traversable (a little conservative).
_CHECK_RADIUS = AGENT_RADIUS + 0.02

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1 in metres

#: Wall sides of a room: 0 south (y min), 1 east (x max), 2 north (y max), 3 west (x min).
#: Yaw of an object lying along each wall, its front facing into the room.
_SIDE_YAW = (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi)

_PUBLIC = ("living_room", "dining_room", "kitchen")
_PRIVATE = ("bedroom", "bathroom", "office")
_AREA_RANGE: dict[str, tuple[float, float]] = {
    "living_room": (16.0, 28.0),
    "dining_room": (10.0, 15.0),
    "kitchen": (8.0, 13.0),
    "bedroom": (9.0, 14.0),
    "bathroom": (4.0, 6.5),
    "office": (7.0, 10.0),
}


def generate_house(
    seed: int,
    *,
    n_rooms: int | None = None,
    resolution: float = 0.05,
    name: str | None = None,
) -> Scene:
    """A furnished single-floor house, the same for the same arguments.

    Args:
        seed: any integer; negative seeds are allowed and give their own houses.
        n_rooms: number of rooms, 3-10; ``None`` draws it from the seed.
        resolution: grid cell size in metres (0.02-0.1).
        name: the scene name (default ``"procedural-SEED"``).

    Returns:
        A :class:`Scene` (source ``"procedural"``, ceiling 2.6 m, floor height 0) whose grid
        covers the house plus a 0.5 m margin; rooms have ids ``0..n-1`` (their index in
        ``scene.rooms``), instances ids ``1..N``.

    Raises:
        SpecError: for a seed that is not an integer, ``n_rooms`` outside 3-10 or a
        resolution outside 0.02-0.1 m.
    """
    _validate(seed, n_rooms, resolution)
    rng = np.random.default_rng(seed if seed >= 0 else [-seed, 0x9E3779B9])
    drawn = int(rng.integers(MIN_ROOMS, MAX_ROOMS + 1))
    n = drawn if n_rooms is None else n_rooms
    types = _room_types(rng, n)
    rects = _layout(rng, types)
    doors = _place_doors(rng, types, rects, _adjacency(rects))
    t_in = float(rng.uniform(0.10, 0.14))

    width = max(r[2] for r in rects)
    depth = max(r[3] for r in rects)
    shape = (
        int(math.ceil((depth + 2 * GRID_MARGIN) / resolution - 1e-9)),
        int(math.ceil((width + 2 * GRID_MARGIN) / resolution - 1e-9)),
    )
    frame = GridFrame(x0=-GRID_MARGIN, y0=-GRID_MARGIN, resolution=resolution, shape=shape)
    walls = _wall_mask(frame, rects, doors, t_in, (0.0, 0.0, width, depth))
    room_masks = [polygon_mask(frame, _polygon(r)) for r in rects]
    floor = np.zeros(frame.shape, dtype=np.bool_)
    for m in room_masks:
        floor |= m

    best: _Built | None = None
    for _attempt in range(6):
        items = _furnish_house(rng, types, rects, doors, t_in, (width, depth), frame)
        built = _finalise(frame, walls, floor, room_masks, items)
        if best is None or built.score > best.score:
            best = built
        if built.ok and built.n_goal_categories >= 3:
            break
    assert best is not None

    instances = [_instance(k, it) for k, it in enumerate(best.items, start=1)]
    rooms = [
        Room(id=i, type=t, polygon=_polygon(r))
        for i, (t, r) in enumerate(zip(types, rects, strict=True))
    ]
    return Scene(
        name=name or f"procedural-{seed}",
        source="procedural",
        frame=frame,
        navigable=best.navigable,
        col_lo=best.col_lo,
        col_hi=best.col_hi,
        col_id=best.col_id,
        instances=instances,
        rooms=rooms,
        ceiling_height=CEILING_HEIGHT,
        floor_height=0.0,
    )


# --------------------------------------------------------------------------- validation


def _validate(seed: object, n_rooms: object, resolution: object) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise SpecError(f"procedural house: seed must be an integer, got {seed!r}")
    if n_rooms is not None and (
        isinstance(n_rooms, bool)
        or not isinstance(n_rooms, int | np.integer)
        or not MIN_ROOMS <= int(n_rooms) <= MAX_ROOMS
    ):
        raise SpecError(
            f"procedural house: n_rooms must be an integer {MIN_ROOMS}-{MAX_ROOMS}, got {n_rooms!r}"
        )
    if (
        isinstance(resolution, bool)
        or not isinstance(resolution, int | float)
        or not math.isfinite(float(resolution))
        or not MIN_RESOLUTION <= float(resolution) <= MAX_RESOLUTION
    ):
        raise SpecError(
            f"procedural house: resolution must be {MIN_RESOLUTION}-{MAX_RESOLUTION} m, "
            f"got {resolution!r}"
        )


# --------------------------------------------------------------------------- room types


def _room_types(rng: np.random.Generator, n: int) -> list[str]:
    """``n`` room types: the plausible mix described in the module docstring."""
    types = ["living_room", "bedroom"]
    if n >= 4:
        types += ["kitchen", "bathroom"]
    else:
        types.append("bathroom" if rng.random() < 0.7 else "kitchen")
    if n >= 5 and rng.random() < 0.5:
        types.append("hallway")
    if len(types) < n and n >= 5 and rng.random() < 0.55:
        types.append("dining_room")
    while len(types) < n:
        beds, baths = types.count("bedroom"), types.count("bathroom")
        weights = np.array(
            [
                0.55,
                0.25 if "office" not in types else 0.05,
                0.25 if baths < beds and baths < 3 else 0.0,
                0.12 if "dining_room" not in types else 0.0,
            ]
        )
        options = ("bedroom", "office", "bathroom", "dining_room")
        types.append(options[int(rng.choice(4, p=weights / weights.sum()))])
    assert all(t in ROOM_TYPES for t in types)
    return types


def _target_area(rng: np.random.Generator, room_type: str, first_bedroom: bool) -> float:
    lo, hi = (12.0, 17.0) if first_bedroom else _AREA_RANGE[room_type]
    return float(rng.uniform(lo, hi))


# --------------------------------------------------------------------------- layout


def _snap(v: float) -> float:
    return round(round(v / _SNAP) * _SNAP, 6)


def _polygon(r: Rect) -> npt.NDArray[np.float64]:
    """(4, 2) float64 corners of a rectangle, counter-clockwise."""
    x0, y0, x1, y1 = r
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def _layout(rng: np.random.Generator, types: list[str]) -> list[Rect]:
    """One rectangle per room (same order as ``types``), min corner of the house at (0, 0)."""
    first_bed = types.index("bedroom")
    base = [
        0.0 if t == "hallway" else _target_area(rng, t, i == first_bed) for i, t in enumerate(types)
    ]
    best: list[Rect] = []
    best_cost = math.inf
    corridor = "hallway" in types
    for _ in range(150):
        areas = [a * float(rng.uniform(0.85, 1.2)) for a in base]
        rects = _corridor_try(rng, types, areas) if corridor else _block_try(rng, types, areas)
        cost = _layout_cost(types, rects)
        if cost < best_cost:
            best, best_cost = rects, cost
    if rng.random() < 0.5:  # transpose for variety (layouts are built wide along x)
        best = [(r[1], r[0], r[3], r[2]) for r in best]
    return best


def _zone_order(rng: np.random.Generator, types: list[str], idx: list[int]) -> list[int]:
    """Room indices grouped public/private (shuffled inside each group), groups in random order."""
    pub = [i for i in idx if types[i] in _PUBLIC]
    pri = [i for i in idx if types[i] not in _PUBLIC]
    rng.shuffle(pub)
    rng.shuffle(pri)
    return pub + pri if rng.random() < 0.5 else pri + pub


def _block_try(rng: np.random.Generator, types: list[str], areas: list[float]) -> list[Rect]:
    total = sum(areas)
    aspect = float(rng.uniform(1.0, 1.6))
    w = _snap(math.sqrt(total * aspect))
    d = _snap(total / w)
    out: dict[int, Rect] = {}
    _split(rng, (0.0, 0.0, w, d), areas, _zone_order(rng, types, list(range(len(types)))), out)
    return [out[i] for i in range(len(types))]


def _corridor_try(rng: np.random.Generator, types: list[str], areas: list[float]) -> list[Rect]:
    """A hallway spine along x with public rooms on one side and private rooms on the other."""
    hall = types.index("hallway")
    side_a = [i for i, t in enumerate(types) if t in _PUBLIC]
    side_b = [i for i, t in enumerate(types) if t in _PRIVATE]
    # Balance the two sides' areas by moving movable rooms across.
    while True:
        a_sum = sum(areas[i] for i in side_a)
        b_sum = sum(areas[i] for i in side_b)
        big, small = (side_a, side_b) if a_sum > b_sum else (side_b, side_a)
        diff = abs(a_sum - b_sum)
        movable = [i for i in big if types[i] not in ("living_room",) and len(big) > 1]
        movable = [
            i for i in movable if not (types[i] == "bedroom" and i == types.index("bedroom"))
        ]
        gains = [(abs(diff - 2 * areas[i]), i) for i in movable]
        if not gains:
            break
        new_diff, pick = min(gains)
        if new_diff >= diff - 0.5:
            break
        big.remove(pick)
        small.append(pick)
    a_sum = sum(areas[i] for i in side_a)
    b_sum = sum(areas[i] for i in side_b)
    d_target = float(rng.uniform(3.4, 4.6))
    length = _snap((a_sum + b_sum) / (2.0 * d_target))
    d1 = _snap(min(max(a_sum / length, 2.8), 6.0))
    d2 = _snap(min(max(b_sum / length, 2.8), 6.0))
    hw = _snap(float(rng.uniform(1.25, 1.6)))
    out: dict[int, Rect] = {hall: (0.0, d1, length, round(d1 + hw, 6))}
    _split(rng, (0.0, 0.0, length, d1), areas, _zone_order(rng, types, side_a), out)
    top = round(d1 + hw, 6)
    _split(rng, (0.0, top, length, round(top + d2, 6)), areas, _zone_order(rng, types, side_b), out)
    return [out[i] for i in range(len(types))]


def _split(
    rng: np.random.Generator, rect: Rect, areas: list[float], order: list[int], out: dict[int, Rect]
) -> None:
    """Recursive treemap: cut ``rect`` between consecutive rooms of ``order`` by area."""
    if len(order) == 1:
        out[order[0]] = rect
        return
    vals = np.array([areas[i] for i in order])
    cum = np.cumsum(vals)[:-1] / vals.sum()
    weights = np.exp(-(((cum - 0.5) / 0.2) ** 2)) + 1e-6
    k = int(rng.choice(len(cum), p=weights / weights.sum())) + 1
    frac = float(cum[k - 1])
    x0, y0, x1, y1 = rect
    longer_x = (x1 - x0) >= (y1 - y0)
    cut_x = longer_x if rng.random() < 0.85 else not longer_x
    if cut_x:
        c = min(max(_snap(x0 + frac * (x1 - x0)), x0 + _SNAP), x1 - _SNAP)
        _split(rng, (x0, y0, c, y1), areas, order[:k], out)
        _split(rng, (c, y0, x1, y1), areas, order[k:], out)
    else:
        c = min(max(_snap(y0 + frac * (y1 - y0)), y0 + _SNAP), y1 - _SNAP)
        _split(rng, (x0, y0, x1, c), areas, order[:k], out)
        _split(rng, (x0, c, x1, y1), areas, order[k:], out)


@dataclass(frozen=True)
class _Shared:
    """A wall shared by two rooms: on the line ``x = line`` (``vertical``) or ``y = line``,
    from ``lo`` to ``hi`` along it."""

    vertical: bool
    line: float
    lo: float
    hi: float


def _adjacency(rects: list[Rect], min_len: float = _MIN_SHARED) -> dict[tuple[int, int], _Shared]:
    """Room pairs ``(i, j)``, ``i < j``, sharing at least ``min_len`` metres of wall."""
    out: dict[tuple[int, int], _Shared] = {}
    for i, a in enumerate(rects):
        for j in range(i + 1, len(rects)):
            b = rects[j]
            for line in (a[2], a[0]):
                if abs(line - (b[0] if line == a[2] else b[2])) < _EPS:
                    lo, hi = max(a[1], b[1]), min(a[3], b[3])
                    if hi - lo >= min_len - _EPS:
                        out[(i, j)] = _Shared(True, line, lo, hi)
            for line in (a[3], a[1]):
                if abs(line - (b[1] if line == a[3] else b[3])) < _EPS:
                    lo, hi = max(a[0], b[0]), min(a[2], b[2])
                    if hi - lo >= min_len - _EPS:
                        out[(i, j)] = _Shared(False, line, lo, hi)
    return out


def _layout_cost(types: list[str], rects: list[Rect]) -> float:
    """Lower is better: penalises slivers, over-long rooms and implausible neighbours."""
    cost = 0.0
    for t, (x0, y0, x1, y1) in zip(types, rects, strict=True):
        if t == "hallway":
            continue
        short, long = sorted((x1 - x0, y1 - y0))
        min_side, max_side = (1.8, 3.6) if t == "bathroom" else (2.6, 7.0)
        cost += 4.0 * max(0.0, long / max(short, 0.05) - 2.0) ** 2
        cost += 100.0 * max(0.0, min_side - short) ** 2
        cost += 2.0 * max(0.0, long - max_side) ** 2
    adj = _adjacency(rects)
    n = len(rects)
    if adj:
        rows, cols = zip(*adj, strict=True)
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        n_comp = int(connected_components(graph, directed=False)[0])
    else:
        n_comp = n
    cost += 1000.0 * (n_comp - 1)
    # Bathrooms should not be the only way between other rooms.
    keep = [i for i, t in enumerate(types) if t != "bathroom"]
    sub = [(keep.index(i), keep.index(j)) for i, j in adj if i in keep and j in keep]
    if sub:
        rows2, cols2 = zip(*sub, strict=True)
        g2 = csr_matrix((np.ones(len(rows2)), (rows2, cols2)), shape=(len(keep), len(keep)))
        cost += 5.0 * (int(connected_components(g2, directed=False)[0]) - 1)
    else:
        cost += 5.0 * (len(keep) - 1)
    nbrs: list[set[str]] = [set() for _ in range(n)]
    for i, j in adj:
        nbrs[i].add(types[j])
        nbrs[j].add(types[i])
    for i, t in enumerate(types):
        if t == "kitchen" and not nbrs[i] & {"living_room", "dining_room", "hallway"}:
            cost += 3.0
        if t == "bathroom" and not nbrs[i] & {"hallway", "bedroom", "living_room"}:
            cost += 2.0
        if t == "dining_room" and not nbrs[i] & {"kitchen", "living_room"}:
            cost += 2.0
        if "hallway" in types and t != "hallway" and "hallway" not in nbrs[i]:
            cost += 1.5
    return cost


# --------------------------------------------------------------------------- doors


@dataclass(frozen=True)
class _Door:
    """A gap in the wall between rooms ``a`` and ``b`` (see :class:`_Shared` for the line)."""

    a: int
    b: int
    vertical: bool
    line: float
    lo: float
    hi: float


def _door_pref(t1: str, t2: str) -> float:
    pair = {t1, t2}
    if "hallway" in pair:
        return -1.5
    if "bathroom" in pair:
        if pair == {"bathroom"}:
            return 8.0
        if pair & {"kitchen", "dining_room", "office"}:
            return 5.0
        return 3.0
    if pair == {"kitchen", "dining_room"}:
        return -1.0
    if "living_room" in pair:
        return -0.8
    if pair == {"bedroom"}:
        return 1.0
    if pair == {"bedroom", "kitchen"}:
        return 1.5
    return 0.0


def _place_doors(
    rng: np.random.Generator,
    types: list[str],
    rects: list[Rect],
    adj: dict[tuple[int, int], _Shared],
) -> list[_Door]:
    """Doors along a minimum spanning tree of the adjacency graph (random weights biased
    towards hallway/living-room hubs and away from bathrooms), plus maybe one extra."""
    n = len(rects)
    pairs = sorted(adj)
    weights = {
        p: max(0.1, 2.0 + float(rng.random()) + _door_pref(types[p[0]], types[p[1]])) for p in pairs
    }
    rows = [p[0] for p in pairs]
    cols = [p[1] for p in pairs]
    graph = csr_matrix(([weights[p] for p in pairs], (rows, cols)), shape=(n, n))
    tree = minimum_spanning_tree(graph).tocoo()
    chosen = sorted(
        (min(int(i), int(j)), max(int(i), int(j))) for i, j in zip(tree.row, tree.col, strict=True)
    )
    extra = [p for p in pairs if p not in chosen and "bathroom" not in (types[p[0]], types[p[1]])]
    if extra and rng.random() < 0.35:
        chosen.append(min(extra, key=lambda p: weights[p]))
    doors: list[_Door] = []
    for i, j in chosen:
        s = adj[(i, j)]
        open_plan = {types[i], types[j]} <= {"living_room", "dining_room", "kitchen", "hallway"}
        width = float(rng.uniform(1.2, 1.8)) if open_plan and rng.random() < 0.4 else DOOR_WIDTH
        width = _snap(min(width, s.hi - s.lo - 2 * _DOOR_END_MARGIN))
        lo_ok = s.lo + _DOOR_END_MARGIN
        hi_ok = s.hi - _DOOR_END_MARGIN - width
        r = rng.random()
        if r < 0.35:
            start = lo_ok + float(rng.uniform(0.0, 0.2))
        elif r < 0.7:
            start = hi_ok - float(rng.uniform(0.0, 0.2))
        else:
            start = float(rng.uniform(lo_ok, max(lo_ok, hi_ok)))
        start = min(max(_snap(start), lo_ok), max(lo_ok, hi_ok))
        doors.append(_Door(i, j, s.vertical, s.line, start, round(start + width, 6)))
    return doors


def _wall_mask(
    frame: GridFrame, rects: list[Rect], doors: list[_Door], t_in: float, house: Rect
) -> BoolArray:
    """(H, W) bool: wall cells (room edges, ``t_in`` thick inside, 0.14 m outside) minus doors."""
    mask = np.zeros(frame.shape, dtype=np.bool_)
    for x0, y0, x1, y1 in rects:
        for line, vertical, lo, hi in (
            (y0, False, x0, x1),
            (y1, False, x0, x1),
            (x0, True, y0, y1),
            (x1, True, y0, y1),
        ):
            outer = (
                abs(line - (house[0] if vertical else house[1])) < _EPS
                or abs(line - (house[2] if vertical else house[3])) < _EPS
            )
            t = _OUTER_WALL if outer else t_in
            mid = 0.5 * (lo + hi)
            if vertical:
                mask |= box_mask(frame, (line, mid), (t, hi - lo + t), 0.0)
            else:
                mask |= box_mask(frame, (mid, line), (hi - lo + t, t), 0.0)
    cut = max(_OUTER_WALL, t_in) + 2 * frame.resolution
    for d in doors:
        mid = 0.5 * (d.lo + d.hi)
        if d.vertical:
            mask &= ~box_mask(frame, (d.line, mid), (cut, d.hi - d.lo), 0.0)
        else:
            mask &= ~box_mask(frame, (mid, d.line), (d.hi - d.lo, cut), 0.0)
    return mask


# --------------------------------------------------------------------------- furniture


@dataclass
class _Item:
    """A placed object: world-aligned footprint ``box``, heights ``z0..z1`` (m), ``yaw``.

    ``on`` is the index of the supporting item in the house's item list; ``side``/``u``/``w``
    record the wall it stands against (side, offset along the wall, width along the wall).
    """

    category: str
    box: Rect
    z0: float
    z1: float
    yaw: float
    room: int
    on: int | None = None
    side: int | None = None
    u: float = 0.0
    w: float = 0.0

    @property
    def blocking(self) -> bool:
        return self.z0 < AGENT_HEIGHT and self.z1 > MAX_CLIMB


def _norm_yaw(yaw: float) -> float:
    """One of 0, pi/2, pi, -pi/2."""
    q = int(round(yaw / (0.5 * math.pi))) % 4
    return (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi)[q]


def _overlap(a: Rect, b: Rect, clearance: float = 0.0) -> bool:
    return (
        a[0] < b[2] + clearance - _EPS
        and b[0] < a[2] + clearance - _EPS
        and a[1] < b[3] + clearance - _EPS
        and b[1] < a[3] + clearance - _EPS
    )


def _jit(rng: np.random.Generator, v: float, r: float = 0.08) -> float:
    return round(v * float(rng.uniform(1.0 - r, 1.0 + r)), 3)


@dataclass
class _HouseState:
    has_kitchen: bool
    has_dining: bool
    kitchen_room: bool
    washer: bool = False


class _Furnisher:
    """Places objects in one room, keeping door zones free and the room traversable."""

    def __init__(
        self,
        rng: np.random.Generator,
        index: int,
        room_type: str,
        inner: Rect,
        doors: list[tuple[Rect, tuple[float, float]]],
        items: list[_Item],
        grid: GridFrame,
    ) -> None:
        self.rng = rng
        self.index = index
        self.type = room_type
        self.inner = inner
        self.keepout = [zone for zone, _ in doors]
        self.items = items
        self.res = grid.resolution
        ix0, iy0, ix1, iy1 = inner
        # A local grid aligned with the house grid, so both rasterise boxes the same way.
        resolution = grid.resolution
        pad = 2 * resolution
        r0, c0 = grid.to_cell(ix0 - pad, iy0 - pad)
        r1, c1 = grid.to_cell(ix1 + pad, iy1 + pad)
        shape = (r1 - r0 + 1, c1 - c0 + 1)
        self.frame = GridFrame(
            x0=grid.x0 + c0 * resolution,
            y0=grid.y0 + r0 * resolution,
            resolution=resolution,
            shape=shape,
        )
        self.floor = self._mask(inner)
        self.blocked = np.zeros(shape, dtype=np.bool_)
        rr, cc = np.mgrid[0 : shape[0], 0 : shape[1]]
        self.xs, self.ys = self.frame.cells_to_world(rr, cc)
        base = navigable_from_floor(self.floor, self.blocked, resolution, _CHECK_RADIUS)
        self.base_area = int(base.sum())
        self.seeds: list[tuple[int, int]] = []
        for _, (sx, sy) in doors:
            d2 = (self.xs - sx) ** 2 + (self.ys - sy) ** 2
            d2 = np.where(base, d2, np.inf)
            k = int(np.argmin(d2))
            if math.isfinite(float(d2.flat[k])) and float(d2.flat[k]) < 0.3**2:
                self.seeds.append((k // shape[1], k % shape[1]))

    # -- geometry helpers

    @property
    def width(self) -> float:
        return self.inner[2] - self.inner[0]

    @property
    def depth(self) -> float:
        return self.inner[3] - self.inner[1]

    def wall_len(self, side: int) -> float:
        return self.width if side in (0, 2) else self.depth

    def wall_box(self, side: int, u: float, w: float, d: float, off: float = 0.0) -> Rect:
        """Footprint against wall ``side``: ``u..u+w`` along it, ``off..off+d`` out from it."""
        ix0, iy0, ix1, iy1 = self.inner
        if side == 0:
            return (ix0 + u, iy0 + off, ix0 + u + w, iy0 + off + d)
        if side == 1:
            return (ix1 - off - d, iy0 + u, ix1 - off, iy0 + u + w)
        if side == 2:
            return (ix1 - u - w, iy1 - off - d, ix1 - u, iy1 - off)
        return (ix0 + off, iy1 - u - w, ix0 + off + d, iy1 - u)

    def u_centred(self, side: int, centre: float, w: float) -> float:
        """Offset along wall ``side`` that centres a width ``w`` on world coordinate ``centre``."""
        ix0, iy0, ix1, iy1 = self.inner
        if side == 0:
            return centre - w / 2 - ix0
        if side == 1:
            return centre - w / 2 - iy0
        if side == 2:
            return ix1 - centre - w / 2
        return iy1 - centre - w / 2

    def _mask(self, box: Rect) -> BoolArray:
        cx, cy = 0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])
        return box_mask(self.frame, (cx, cy), (box[2] - box[0], box[3] - box[1]), 0.0)

    def room_items(self) -> list[tuple[int, _Item]]:
        return [(k, it) for k, it in enumerate(self.items) if it.room == self.index]

    # -- checks

    def _fits(self, item: _Item, clearance: float = 0.02) -> bool:
        b = item.box
        if item.on is None:
            ix0, iy0, ix1, iy1 = self.inner
            if b[0] < ix0 - _EPS or b[1] < iy0 - _EPS or b[2] > ix1 + _EPS or b[3] > iy1 + _EPS:
                return False
            if any(_overlap(b, z) for z in self.keepout):
                return False
        else:
            s = self.items[item.on].box
            if b[0] < s[0] - _EPS or b[1] < s[1] - _EPS or b[2] > s[2] + _EPS or b[3] > s[3] + _EPS:
                return False
        for _, other in self.room_items():
            if other.on != item.on:
                continue
            if other.z0 < item.z1 and item.z0 < other.z1 and _overlap(b, other.box, clearance):
                return False
        return item.on is not None or not item.blocking or self._traversable(item)

    def _traversable(self, extra: _Item | None) -> bool:
        """Whether the room stays traversable (doors linked, few pockets, goals in reach)."""
        blocked = self.blocked if extra is None else self.blocked | self._mask(extra.box)
        nav = navigable_from_floor(self.floor, blocked, self.res, _CHECK_RADIUS)
        labels, _ = ndimage.label(nav, structure=np.ones((3, 3), dtype=bool))
        if self.seeds:
            seed_labels = {int(labels[r, c]) for r, c in self.seeds}
            if 0 in seed_labels or len(seed_labels) != 1:
                return False
            lab = seed_labels.pop()
        else:
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            lab = int(sizes.argmax())
            if lab == 0:
                return False
        comp = labels == lab
        area = int(comp.sum())
        if area < 0.85 * int(nav.sum()) or area < 0.3 * self.base_area:
            return False
        goals = [it for _, it in self.room_items() if it.category in GOAL_CATEGORIES]
        if extra is not None and extra.category in GOAL_CATEGORIES:
            goals.append(extra)
        if goals:
            xs, ys = self.xs[comp], self.ys[comp]
            for g in goals:
                x0, y0, x1, y1 = g.box
                dx = np.maximum(np.maximum(x0 - xs, xs - x1), 0.0)
                dy = np.maximum(np.maximum(y0 - ys, ys - y1), 0.0)
                if float(np.min(dx * dx + dy * dy)) > (GOAL_REACH - 0.1) ** 2:
                    return False
        return True

    # -- placing

    def place(
        self,
        category: str,
        box: Rect,
        z0: float,
        height: float,
        yaw: float,
        *,
        on: int | None = None,
        side: int | None = None,
        u: float = 0.0,
        w: float = 0.0,
    ) -> int | None:
        """Add the object if it fits; its item index, or ``None``."""
        item = _Item(
            category=category,
            box=box,
            z0=z0,
            z1=z0 + height,
            yaw=_norm_yaw(yaw),
            room=self.index,
            on=on,
            side=side,
            u=u,
            w=w,
        )
        if not self._fits(item):
            return None
        self.items.append(item)
        if on is None and item.blocking:
            self.blocked |= self._mask(box)
        return len(self.items) - 1

    def rollback(self, mark: int) -> None:
        """Remove every item placed since the item list had ``mark`` entries."""
        del self.items[mark:]
        self.blocked[:] = False
        for _, it in self.room_items():
            if it.on is None and it.blocking:
                self.blocked |= self._mask(it.box)

    def against_wall(
        self,
        category: str,
        w: float,
        d: float,
        h: float,
        *,
        z0: float = 0.0,
        perpendicular: bool = False,
        sides: tuple[int, ...] | None = None,
        where: str = "any",
        tries: int = 25,
    ) -> int | None:
        """Place ``w`` (along the wall) x ``d`` (out from it) x ``h`` against a wall.

        ``where``: ``"any"``, ``"corner"`` (at either end) or ``"centre"`` (near the middle).
        ``perpendicular``: the object's first size axis points into the room (beds, toilets).
        """
        for _ in range(tries):
            choices: list[tuple[int, list[tuple[float, float]]]] = []
            for side in range(4) if sides is None else sides:
                spans = [sp for sp in self.free_spans(side, d, z0, z0 + h) if sp[1] - sp[0] >= w]
                if spans:
                    choices.append((side, spans))
            if not choices:
                return None
            lens = np.array([self.wall_len(c[0]) for c in choices])
            side, spans = choices[int(self.rng.choice(len(choices), p=lens / lens.sum()))]
            length = self.wall_len(side)
            if where == "corner":
                ends = [(a, a < _EPS) for a, _ in spans] + [
                    (b - w, b > length - _EPS) for _, b in spans
                ]
                wts = np.array([3.0 if corner else 1.0 for _, corner in ends])
                u = ends[int(self.rng.choice(len(ends), p=wts / wts.sum()))][0]
            elif where == "centre":
                target = (length - w) / 2 + float(self.rng.normal(0.0, 0.12 * length))
                u = min(
                    (min(max(target, a), b - w) for a, b in spans), key=lambda v: abs(v - target)
                )
            else:
                wts = np.array([b - a - w + 0.01 for a, b in spans])
                a, b = spans[int(self.rng.choice(len(spans), p=wts / wts.sum()))]
                u = float(self.rng.uniform(a, b - w))
            idx = self.at_wall(category, side, u, w, d, h, z0=z0, perpendicular=perpendicular)
            if idx is not None:
                return idx
        return None

    def _project(self, side: int, b: Rect) -> tuple[float, float]:
        """The extent of box ``b`` along wall ``side``, as offsets ``u``."""
        ix0, iy0, ix1, iy1 = self.inner
        if side == 0:
            return b[0] - ix0, b[2] - ix0
        if side == 1:
            return b[1] - iy0, b[3] - iy0
        if side == 2:
            return ix1 - b[2], ix1 - b[0]
        return iy1 - b[3], iy1 - b[1]

    def free_spans(self, side: int, d: float, z0: float, z1: float) -> list[tuple[float, float]]:
        """Offsets ``(u_lo, u_hi)`` along wall ``side`` where a ``d``-deep strip at heights
        ``z0..z1`` is clear of door zones and of the room's floor objects."""
        length = self.wall_len(side)
        strip = self.wall_box(side, 0.0, length, d)
        obstacles = list(self.keepout) + [
            it.box for _, it in self.room_items() if it.on is None and it.z0 < z1 and z0 < it.z1
        ]
        cuts = sorted(
            (ua - 0.025, ub + 0.025)
            for ua, ub in (self._project(side, b) for b in obstacles if _overlap(strip, b, 0.02))
        )
        spans: list[tuple[float, float]] = []
        pos = 0.0
        for ua, ub in cuts:
            if ua > pos:
                spans.append((pos, min(ua, length)))
            pos = max(pos, ub)
        if pos < length:
            spans.append((pos, length))
        return [sp for sp in spans if sp[1] > sp[0]]

    def at_wall(
        self,
        category: str,
        side: int,
        u: float,
        w: float,
        d: float,
        h: float,
        *,
        z0: float = 0.0,
        perpendicular: bool = False,
    ) -> int | None:
        """Place against wall ``side`` at offset ``u`` (see :meth:`wall_box`)."""
        if u < -_EPS or u + w > self.wall_len(side) + _EPS:
            return None
        yaw = _SIDE_YAW[side] + (0.5 * math.pi if perpendicular else 0.0)
        box = self.wall_box(side, u, w, d)
        return self.place(category, box, z0, h, yaw, side=side, u=u, w=w)

    def beside(
        self, ref: int, category: str, w: float, d: float, h: float, *, end: int, gap: float = 0.05
    ) -> int | None:
        """Against the same wall as item ``ref``, next to it (``end`` -1: before, +1: after)."""
        r = self.items[ref]
        if r.side is None:
            return None
        u = r.u - gap - w if end < 0 else r.u + r.w + gap
        return self.at_wall(category, r.side, u, w, d, h)

    def in_front(
        self, ref: int, category: str, w: float, d: float, h: float, *, gap: float
    ) -> int | None:
        """Centred in front of wall item ``ref``, ``gap`` metres out from its front."""
        r = self.items[ref]
        if r.side is None:
            return None
        depth = (r.box[3] - r.box[1]) if r.side in (0, 2) else (r.box[2] - r.box[0])
        u = r.u + (r.w - w) / 2
        box = self.wall_box(r.side, u, w, d, off=depth + gap)
        return self.place(category, box, 0.0, h, _SIDE_YAW[r.side])

    def on_top(
        self, support: int, category: str, w: float, d: float, h: float, *, centre: bool = False
    ) -> int | None:
        """On top of item ``support`` (``w`` along the supporter's first axis)."""
        s = self.items[support]
        along_x = abs(math.cos(s.yaw)) > 0.5
        ex, ey = (w, d) if along_x else (d, w)
        sx0, sy0, sx1, sy1 = s.box
        if ex > sx1 - sx0 or ey > sy1 - sy0:
            return None
        for _ in range(1 if centre else 8):
            if centre:
                cx, cy = 0.5 * (sx0 + sx1), 0.5 * (sy0 + sy1)
            else:
                cx = float(self.rng.uniform(sx0 + ex / 2, sx1 - ex / 2))
                cy = float(self.rng.uniform(sy0 + ey / 2, sy1 - ey / 2))
            box = (cx - ex / 2, cy - ey / 2, cx + ex / 2, cy + ey / 2)
            idx = self.place(category, box, s.z1, h, s.yaw, on=support)
            if idx is not None:
                return idx
        return None

    def hung(
        self, category: str, w: float, h: float, z0: float, *, thick: float = 0.04, tries: int = 20
    ) -> int | None:
        """Hung flat on a wall (pictures, mirrors, clocks) with its bottom at ``z0``."""
        return self.against_wall(category, w, thick, h, z0=z0, tries=tries)

    def hung_over(self, ref: int, category: str, w: float, h: float, z0: float) -> int | None:
        """Hung on the wall above wall item ``ref``, centred on it."""
        r = self.items[ref]
        if r.side is None:
            return None
        return self.at_wall(category, r.side, r.u + (r.w - w) / 2, w, 0.04, h, z0=z0)

    def free_box(self, category: str, box: Rect, h: float, yaw: float) -> int | None:
        return self.place(category, box, 0.0, h, yaw)


def _inner_rect(r: Rect, house: tuple[float, float], t_in: float) -> Rect:
    """The part of room ``r`` inside its walls, with a small gap."""
    x0, y0, x1, y1 = r

    def inset(line: float, bound: float) -> float:
        t = _OUTER_WALL if abs(line - bound) < _EPS else t_in
        return t / 2 + _INTERIOR_GAP

    return (
        x0 + inset(x0, 0.0),
        y0 + inset(y0, 0.0),
        x1 - inset(x1, house[0]),
        y1 - inset(y1, house[1]),
    )


def _room_doors(index: int, r: Rect, doors: list[_Door]) -> list[tuple[Rect, tuple[float, float]]]:
    """For each door of room ``index``: its keep-out zone and a point just inside the door."""
    out: list[tuple[Rect, tuple[float, float]]] = []
    dz, ds, inside = _DOOR_ZONE_DEPTH, _DOOR_ZONE_SIDE, 0.4
    for d in doors:
        if index not in (d.a, d.b):
            continue
        mid = 0.5 * (d.lo + d.hi)
        if d.vertical:
            sign = -1.0 if abs(r[2] - d.line) < _EPS else 1.0
            xa, xb = sorted((d.line, d.line + sign * dz))
            out.append(((xa, d.lo - ds, xb, d.hi + ds), (d.line + sign * inside, mid)))
        else:
            sign = -1.0 if abs(r[3] - d.line) < _EPS else 1.0
            ya, yb = sorted((d.line, d.line + sign * dz))
            out.append(((d.lo - ds, ya, d.hi + ds, yb), (mid, d.line + sign * inside)))
    return out


def _furnish_house(
    rng: np.random.Generator,
    types: list[str],
    rects: list[Rect],
    doors: list[_Door],
    t_in: float,
    house: tuple[float, float],
    grid: GridFrame,
) -> list[_Item]:
    """All objects of the house, room by room, then extra goal objects if fewer than 3 goal
    categories made it in."""
    items: list[_Item] = []
    state = _HouseState(
        has_kitchen="kitchen" in types,
        has_dining="dining_room" in types,
        kitchen_room="kitchen" in types,
    )
    furnishers: list[_Furnisher] = []
    for i, (t, r) in enumerate(zip(types, rects, strict=True)):
        f = _Furnisher(
            rng, i, t, _inner_rect(r, house, t_in), _room_doors(i, r, doors), items, grid
        )
        furnishers.append(f)
        _RECIPES[t](f, state)
    order = sorted(
        furnishers,
        key=lambda f: (
            ("living_room", "bedroom", "office").index(f.type)
            if f.type in ("living_room", "bedroom", "office")
            else 3
        ),
    )
    for category in ("plant", "chair", "plant", "chair"):
        if len({it.category for it in items} & set(GOAL_CATEGORIES)) >= 3:
            break
        for f in order:
            if category == "plant":
                ok = f.against_wall("plant", 0.4, 0.4, 0.9, where="corner", tries=30)
            else:
                ok = f.against_wall("chair", 0.5, 0.5, 0.9, tries=30)
            if ok is not None:
                break
    return items


# -- recipes (one per room type); sizes are jittered by a few percent


def _maybe(f: _Furnisher, p: float) -> bool:
    return bool(f.rng.random() < p)


def _plant(f: _Furnisher, p: float) -> None:
    if _maybe(f, p):
        f.against_wall(
            "plant", _jit(f.rng, 0.4), _jit(f.rng, 0.4), _jit(f.rng, 0.9, 0.2), where="corner"
        )


def _picture(f: _Furnisher, p: float) -> None:
    if _maybe(f, p):
        f.hung("picture", _jit(f.rng, 0.7, 0.25), _jit(f.rng, 0.55, 0.2), _jit(f.rng, 1.25, 0.05))


def _clock(f: _Furnisher, p: float) -> None:
    if _maybe(f, p):
        f.hung("clock", 0.3, 0.3, 1.8, thick=0.06)


def _shelf(f: _Furnisher, p: float) -> None:
    if _maybe(f, p):
        f.hung("shelf", _jit(f.rng, 0.8, 0.2), 0.04, _jit(f.rng, 1.5, 0.05), thick=0.25)


def _small_on(f: _Furnisher, support: int | None, category: str, p: float) -> None:
    sizes = {
        "vase": (0.15, 0.15, 0.3),
        "plant": (0.25, 0.25, 0.3),
        "book": (0.22, 0.16, 0.05),
        "cup": (0.08, 0.08, 0.1),
        "bottle": (0.07, 0.07, 0.25),
        "lamp": (0.25, 0.25, 0.45),
        "clock": (0.15, 0.08, 0.15),
        "laptop": (0.35, 0.25, 0.03),
        "microwave": (0.5, 0.35, 0.3),
    }
    if support is not None and _maybe(f, p):
        w, d, h = sizes[category]
        f.on_top(support, category, w, d, h)


def _dining_set(f: _Furnisher, length: float, width: float, per_side: int) -> int | None:
    """A table in the open floor with chairs around it; the table's index or ``None``."""
    chair = 0.45
    ix0, iy0, ix1, iy1 = f.inner
    long_x = f.width >= f.depth
    if _maybe(f, 0.2):
        long_x = not long_x
    ex, ey = (length, width) if long_x else (width, length)
    for _ in range(12):
        cx = 0.5 * (ix0 + ix1) + float(f.rng.uniform(-0.2, 0.2)) * max(0.0, f.width - ex)
        cy = 0.5 * (iy0 + iy1) + float(f.rng.uniform(-0.2, 0.2)) * max(0.0, f.depth - ey)
        box = (cx - ex / 2, cy - ey / 2, cx + ex / 2, cy + ey / 2)
        mark = len(f.items)
        table = f.free_box("dining_table", box, 0.75, 0.0 if long_x else 0.5 * math.pi)
        if table is None:
            continue
        placed = 0
        g = 0.05
        seats: list[tuple[Rect, float]] = []
        for k in range(per_side):
            t = box[0] + (k + 0.5) * ex / per_side if long_x else box[1] + (k + 0.5) * ey / per_side
            if long_x:
                seats.append(((t - chair / 2, box[1] - g - chair, t + chair / 2, box[1] - g), 0.0))
                seats.append(
                    ((t - chair / 2, box[3] + g, t + chair / 2, box[3] + g + chair), math.pi)
                )
            else:
                seats.append(
                    ((box[0] - g - chair, t - chair / 2, box[0] - g, t + chair / 2), -0.5 * math.pi)
                )
                seats.append(
                    ((box[2] + g, t - chair / 2, box[2] + g + chair, t + chair / 2), 0.5 * math.pi)
                )
        if long_x:
            seats.append(
                ((box[0] - g - chair, cy - chair / 2, box[0] - g, cy + chair / 2), -0.5 * math.pi)
            )
            seats.append(
                ((box[2] + g, cy - chair / 2, box[2] + g + chair, cy + chair / 2), 0.5 * math.pi)
            )
        else:
            seats.append(((cx - chair / 2, box[1] - g - chair, cx + chair / 2, box[1] - g), 0.0))
            seats.append(
                ((cx - chair / 2, box[3] + g, cx + chair / 2, box[3] + g + chair), math.pi)
            )
        ends = seats[2 * per_side :]
        for seat, yaw in seats[: 2 * per_side] + [e for e in ends if _maybe(f, 0.5)]:
            if f.free_box("chair", seat, 0.9, yaw) is not None:
                placed += 1
        if placed >= 2:
            return table
        f.rollback(mark)
    return None


def _counter_run(f: _Furnisher, max_len: float) -> tuple[int, int] | None:
    """A run of counter units (counters, a sink, an oven) along a free stretch of wall;
    the (first, last) item index of the run."""
    gap = 0.03
    for _ in range(6):
        options = [
            (side, sp)
            for side in range(4)
            for sp in f.free_spans(side, 0.6, 0.0, 0.9)
            if sp[1] - sp[0] >= 1.5
        ]
        if not options:
            return None
        wts = np.array([(sp[1] - sp[0]) ** 2 for _, sp in options])
        side, (a, b) = options[int(f.rng.choice(len(options), p=wts / wts.sum()))]
        run = min(b - a, float(f.rng.uniform(2.0, max_len)))
        fixed = [("oven", 0.6), ("sink", 0.8)]
        f.rng.shuffle(fixed)
        n_counters = 3 if run >= 3.0 else 2
        rest = max(0.0, run - 1.4 - gap * (n_counters + 1))
        cuts = np.sort(f.rng.uniform(0.0, rest, n_counters - 1))
        seg = np.diff(np.concatenate([[0.0], cuts, [rest]]))
        units = [("counter", round(float(x), 3)) for x in seg]
        mixed = [units[0], fixed[0], units[1], fixed[1]] + units[2:]
        mixed = [(c, w) for c, w in mixed if w >= 0.3]
        u = a if _maybe(f, 0.5) else b - run
        mark = len(f.items)
        first = last = -1
        for cat, w in mixed:
            idx = f.at_wall(cat, side, u, w, 0.6, 0.9)
            if idx is not None:
                first = idx if first < 0 else first
                last = idx
            u += w + gap
        placed = [it.category for it in f.items[mark:]]
        if len(placed) >= 2 and "oven" in placed:
            return first, last
        f.rollback(mark)
    return None


def _kitchen_units(f: _Furnisher, max_len: float) -> None:
    run = _counter_run(f, max_len)
    if run is None:  # no long free wall: single units wherever they fit
        units = [
            k
            for k in (
                f.against_wall("oven", 0.6, 0.6, 0.9),
                f.against_wall("sink", 0.8, 0.6, 0.9),
                f.against_wall("counter", 0.8, 0.6, 0.9),
            )
            if k is not None
        ]
        if units:
            run = (min(units), max(units))
    fridge = None
    if run is not None:
        first, last = run
        fridge = f.beside(last, "refrigerator", 0.7, 0.7, 1.8, end=1, gap=0.03)
        if fridge is None:
            fridge = f.beside(first, "refrigerator", 0.7, 0.7, 1.8, end=-1, gap=0.03)
        counters = [k for k in range(first, last + 1) if f.items[k].category == "counter"]
        if counters:
            _small_on(f, counters[int(f.rng.integers(len(counters)))], "microwave", 0.7)
            _small_on(f, counters[int(f.rng.integers(len(counters)))], "cup", 0.35)
            _small_on(f, counters[int(f.rng.integers(len(counters)))], "bottle", 0.3)
    if fridge is None:
        f.against_wall("refrigerator", 0.7, 0.7, 1.8, where="corner")


def _kitchen(f: _Furnisher, state: _HouseState) -> None:
    _kitchen_units(f, 4.2)
    dining = None
    if not state.has_dining:
        dining = _dining_set(f, 1.2, 0.8, 2)
        if dining is not None:
            state.has_dining = True
            _small_on(f, dining, "vase", 0.3)
    if dining is None and f.width > 3.3 and f.depth > 3.3 and _maybe(f, 0.5):
        _island(f)
    if not any(it.category == "stool" for _, it in f.room_items()) and _maybe(f, 0.5):
        f.against_wall("stool", 0.4, 0.4, 0.65)
    if (
        not state.washer
        and _maybe(f, 0.25)
        and f.against_wall("washing_machine", 0.6, 0.6, 0.85) is not None
    ):
        state.washer = True
    _clock(f, 0.35)
    _shelf(f, 0.3)
    _plant(f, 0.15)
    if _maybe(f, 0.2):
        f.against_wall("cabinet", 0.6, 0.6, 2.0, where="corner")


def _island(f: _Furnisher) -> None:
    """A free-standing counter with stools along one side."""
    ix0, iy0, ix1, iy1 = f.inner
    long_x = f.width >= f.depth
    ex, ey = (1.4, 0.7) if long_x else (0.7, 1.4)
    for _ in range(8):
        cx = 0.5 * (ix0 + ix1) + float(f.rng.uniform(-0.3, 0.3))
        cy = 0.5 * (iy0 + iy1) + float(f.rng.uniform(-0.3, 0.3))
        box = (cx - ex / 2, cy - ey / 2, cx + ex / 2, cy + ey / 2)
        mark = len(f.items)
        if f.free_box("counter", box, 0.9, 0.0 if long_x else 0.5 * math.pi) is None:
            continue
        stools = 0
        for k in (-1, 1):
            s = 0.4
            if long_x:
                sx = cx + k * 0.35
                sbox = (sx - s / 2, box[3] + 0.05, sx + s / 2, box[3] + 0.05 + s)
            else:
                sy = cy + k * 0.35
                sbox = (box[2] + 0.05, sy - s / 2, box[2] + 0.05 + s, sy + s / 2)
            if f.free_box("stool", sbox, 0.65, 0.0) is not None:
                stools += 1
        if stools:
            return
        f.rollback(mark)


def _living_room(f: _Furnisher, state: _HouseState) -> None:
    longest = max(f.width, f.depth)
    long_sides = tuple(s for s in range(4) if f.wall_len(s) >= longest - _EPS)
    sofa = f.against_wall(
        "sofa",
        _jit(f.rng, 2.0, 0.1),
        0.9,
        0.85,
        where="centre",
        sides=long_sides if _maybe(f, 0.8) else None,
        tries=20,
    )
    if sofa is None:
        sofa = f.against_wall("sofa", 1.5, 0.85, 0.85, tries=40)
    coffee = None
    stand = None
    if sofa is not None:
        s = f.items[sofa]
        assert s.side is not None
        coffee = f.in_front(sofa, "table", 1.0, 0.5, 0.45, gap=0.4)
        opposite = (s.side + 2) % 4
        centre = 0.5 * (s.box[0] + s.box[2]) if s.side in (0, 2) else 0.5 * (s.box[1] + s.box[3])
        for shift in (0.0, 0.3, -0.3, 0.6, -0.6, 1.0, -1.0):
            u = f.u_centred(opposite, centre + shift, 1.4)
            stand = f.at_wall("tv_stand", opposite, u, 1.4, 0.45, 0.5)
            if stand is not None:
                break
        if _maybe(f, 0.5):
            f.beside(sofa, "lamp", 0.35, 0.35, 1.6, end=1 if _maybe(f, 0.5) else -1)
        if _maybe(f, 0.6):
            f.hung_over(sofa, "picture", _jit(f.rng, 0.9, 0.15), 0.6, 1.2)
    if stand is None:
        stand = f.against_wall("tv_stand", 1.2, 0.45, 0.5)
    if stand is not None:
        f.on_top(stand, "tv_monitor", _jit(f.rng, 1.0, 0.15), 0.1, 0.6, centre=True)
    else:
        f.hung("tv_monitor", 1.0, 0.6, 1.0, thick=0.08)
    if coffee is not None:
        _small_on(f, coffee, "vase", 0.3)
        _small_on(f, coffee, "book", 0.3)
        _small_on(f, coffee, "cup", 0.15)
    if _maybe(f, 0.35):
        fire = f.against_wall("fireplace", 1.5, 0.5, 1.1, where="centre")
        _small_on(f, fire, "clock", 0.3)
        _small_on(f, fire, "vase", 0.3)
    if _maybe(f, 0.5):
        f.against_wall("bookshelf", _jit(f.rng, 1.0, 0.2), 0.35, 1.9)
    if _maybe(f, 0.5):
        f.against_wall("chair", 0.8, 0.8, 0.9)
    _plant(f, 0.75)
    _plant(f, 0.25)
    _picture(f, 0.4)
    _clock(f, 0.2)
    _shelf(f, 0.2)
    if _maybe(f, 0.25):
        cab = f.against_wall("cabinet", 1.0, 0.45, 0.8)
        _small_on(f, cab, "vase", 0.4)
    if not state.has_kitchen:
        _kitchen_units(f, 3.0)
        state.has_kitchen = True
    if not state.has_dining and _maybe(f, 0.35 if state.kitchen_room else 0.7):
        table = _dining_set(f, 1.2, 0.8, 2)
        if table is not None:
            state.has_dining = True
            _small_on(f, table, "plant", 0.4)


def _bedroom(f: _Furnisher, state: _HouseState) -> None:
    double = min(f.width, f.depth) >= 2.8 and (f.index == 0 or _maybe(f, 0.6))
    bed = None
    for bw in (1.6, 1.4, 0.95) if double else (0.95,):
        bed = f.against_wall("bed", bw, 2.0, 0.55, perpendicular=True, where="centre", tries=40)
        if bed is not None:
            break
    if bed is not None:
        bw = f.items[bed].w
        ends = (-1, 1) if bw > 1.2 else ((-1,) if _maybe(f, 0.5) else (1,))
        for end in ends:
            ns = f.beside(bed, "nightstand", 0.45, 0.4, 0.55, end=end)
            _small_on(f, ns, "lamp", 0.6)
            _small_on(f, ns, "book", 0.25)
            _small_on(f, ns, "clock", 0.15)
        if _maybe(f, 0.5):
            f.hung_over(bed, "picture", _jit(f.rng, 0.9, 0.2), 0.5, 1.25)
    if _maybe(f, 0.85):
        f.against_wall("wardrobe", _jit(f.rng, 1.4, 0.25), 0.6, 2.1, where="corner")
    if _maybe(f, 0.45):
        dresser = f.against_wall("dresser", 1.2, 0.5, 0.8)
        if dresser is not None:
            if _maybe(f, 0.35):
                f.hung_over(dresser, "mirror", 0.8, 0.7, 1.1)
            if _maybe(f, 0.2):
                f.on_top(dresser, "tv_monitor", 0.8, 0.1, 0.5, centre=True)
            _small_on(f, dresser, "vase", 0.2)
    if _maybe(f, 0.3):
        _desk_corner(f, 1.1, 0.55)
    if _maybe(f, 0.15):
        f.against_wall("chair", 0.5, 0.5, 0.9, where="corner")
    _plant(f, 0.25)
    _clock(f, 0.1)
    _shelf(f, 0.15)


def _desk_corner(f: _Furnisher, w: float, d: float) -> int | None:
    """A desk against a wall with a chair in front and maybe a laptop on it."""
    for _ in range(6):
        mark = len(f.items)
        desk = f.against_wall("desk", w, d, 0.75, tries=10)
        if desk is None:
            return None
        if f.in_front(desk, "chair", 0.5, 0.5, 0.95, gap=0.05) is not None:
            _small_on(f, desk, "laptop", 0.5)
            return desk
        f.rollback(mark)
    return None


def _bathroom(f: _Furnisher, state: _HouseState) -> None:
    f.against_wall("toilet", 0.45, 0.7, 0.75, perpendicular=True, tries=30)
    sink = f.against_wall("sink", 0.6, 0.45, 0.85, tries=20)
    tub = None
    if max(f.width, f.depth) >= 1.75 and _maybe(f, 0.55):
        tub = f.against_wall("bathtub", 1.7, 0.75, 0.55, where="corner", tries=20)
    if tub is None and f.against_wall("shower", 0.9, 0.9, 2.1, where="corner") is None:
        f.against_wall("shower", 0.8, 0.8, 2.1, where="corner")
    if sink is not None:
        if _maybe(f, 0.7):
            f.hung_over(sink, "mirror", 0.6, 0.7, 1.15)
        _small_on(f, sink, "bottle", 0.3)
        _small_on(f, sink, "cup", 0.2)
    if _maybe(f, 0.7):
        f.hung("towel", 0.5, 0.6, 1.0, thick=0.05)
    if (
        not state.washer
        and _maybe(f, 0.3)
        and f.against_wall("washing_machine", 0.6, 0.6, 0.85) is not None
    ):
        state.washer = True
    if _maybe(f, 0.2):
        f.against_wall("cabinet", 0.6, 0.35, 0.8)
    _shelf(f, 0.2)
    _plant(f, 0.1)


def _dining_room(f: _Furnisher, state: _HouseState) -> None:
    big = min(f.width, f.depth) >= 3.0 and max(f.width, f.depth) >= 3.8
    table = _dining_set(f, 1.8 if big else 1.6, 0.9, 3 if big else 2)
    if table is None:
        table = _dining_set(f, 1.2, 0.8, 2)
    if table is not None:
        _small_on(f, table, "plant" if _maybe(f, 0.5) else "vase", 0.7)
    if _maybe(f, 0.7):
        cab = f.against_wall("cabinet", _jit(f.rng, 1.2, 0.15), 0.45, 0.9)
        _small_on(f, cab, "vase", 0.3)
        _small_on(f, cab, "bottle", 0.3)
    _picture(f, 0.6)
    _plant(f, 0.4)
    _clock(f, 0.3)
    if _maybe(f, 0.2):
        f.against_wall("lamp", 0.35, 0.35, 1.6, where="corner")


def _office(f: _Furnisher, state: _HouseState) -> None:
    desk = _desk_corner(f, 1.4, 0.7)
    if desk is not None:
        if _maybe(f, 0.4):
            f.on_top(desk, "tv_monitor", 0.55, 0.18, 0.45)
        _small_on(f, desk, "lamp", 0.3)
        _small_on(f, desk, "book", 0.3)
        _small_on(f, desk, "cup", 0.3)
    if _maybe(f, 0.8):
        f.against_wall("bookshelf", _jit(f.rng, 1.0, 0.2), 0.35, 1.9)
    _plant(f, 0.5)
    if _maybe(f, 0.4):
        f.against_wall("cabinet", 0.5, 0.6, 1.0, where="corner")
    _shelf(f, 0.3)
    _picture(f, 0.4)
    if _maybe(f, 0.15):
        f.against_wall("sofa", 1.6, 0.8, 0.8)


def _hallway(f: _Furnisher, state: _HouseState) -> None:
    if _maybe(f, 0.6):
        cab = f.against_wall("cabinet", _jit(f.rng, 1.0, 0.2), 0.35, 0.9)
        _small_on(f, cab, "lamp", 0.2)
        _small_on(f, cab, "vase", 0.3)
    _picture(f, 0.7)
    _picture(f, 0.4)
    _plant(f, 0.4)
    if _maybe(f, 0.3):
        f.hung("mirror", 0.6, 0.9, 1.0)
    _clock(f, 0.2)
    _shelf(f, 0.3)


_RECIPES = {
    "living_room": _living_room,
    "bedroom": _bedroom,
    "kitchen": _kitchen,
    "bathroom": _bathroom,
    "dining_room": _dining_room,
    "office": _office,
    "hallway": _hallway,
}


# --------------------------------------------------------------------------- assembly


@dataclass
class _Built:
    items: list[_Item]
    col_lo: FloatArray
    col_hi: FloatArray
    col_id: IntArray
    navigable: BoolArray
    ok: bool
    n_goal_categories: int

    @property
    def score(self) -> tuple[bool, int, int]:
        return (self.ok, self.n_goal_categories, len(self.items))


def _size_and_centre(it: _Item) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    x0, y0, x1, y1 = it.box
    ex, ey = x1 - x0, y1 - y0
    s0, s1 = (ex, ey) if abs(math.cos(it.yaw)) > 0.5 else (ey, ex)
    centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (it.z0 + it.z1))
    return centre, (s0, s1, it.z1 - it.z0)


def _instance(k: int, it: _Item) -> ObjectInstance:
    centre, size = _size_and_centre(it)
    return ObjectInstance(
        id=k,
        category=it.category,
        center=centre,
        size=size,
        yaw=it.yaw,
        on=None if it.on is None else it.on + 1,
        room=it.room,
        source_name=f"{it.category}_{k}",
    )


def _rasterise(
    frame: GridFrame, walls: BoolArray, items: list[_Item]
) -> tuple[FloatArray, FloatArray, IntArray]:
    lo, hi, ids = empty_columns(frame.shape)
    add_interval(lo, hi, ids, walls, 0.0, CEILING_HEIGHT, STRUCTURE_ID)
    for k, it in enumerate(items, start=1):
        centre, size = _size_and_centre(it)
        mask = box_mask(frame, (centre[0], centre[1]), (size[0], size[1]), it.yaw)
        add_interval(lo, hi, ids, mask, it.z0, it.z1, k)
    return lo, hi, ids


def _without(items: list[_Item], drop: set[int]) -> list[_Item]:
    """The items minus ``drop`` and everything (transitively) standing on them; ``on`` remapped."""
    drop = set(drop)
    changed = True
    while changed:
        changed = False
        for k, it in enumerate(items):
            if k not in drop and it.on is not None and it.on in drop:
                drop.add(k)
                changed = True
    new_index: dict[int, int] = {}
    out: list[_Item] = []
    for k, it in enumerate(items):
        if k in drop:
            continue
        new_index[k] = len(out)
        out.append(replace(it, on=None if it.on is None else new_index[it.on]))
    return out


def _finalise(
    frame: GridFrame,
    walls: BoolArray,
    floor: BoolArray,
    room_masks: list[BoolArray],
    items: list[_Item],
) -> _Built:
    """Rasterise, compute the navigable area, and remove objects until every room is reached
    and every goal object has a navigable cell within :data:`GOAL_REACH`."""
    res = frame.resolution
    ok = False
    for _ in range(60):
        lo, hi, ids = _rasterise(frame, walls, items)
        nav = largest_component(
            navigable_from_floor(floor, blocking_mask(lo, hi, ids), res, AGENT_RADIUS)
        )
        bad_room = next((i for i, m in enumerate(room_masks) if not (m & nav).any()), None)
        if bad_room is not None:
            victims = [
                k
                for k, it in enumerate(items)
                if it.room == bad_room and it.on is None and it.blocking
            ]
            if not victims:
                break
            items = _without(items, {victims[-1]})
            continue
        reach = ndimage.distance_transform_edt(~nav) * res
        bad: set[int] = set()
        for k, it in enumerate(items, start=1):
            if it.category not in GOAL_CATEGORIES:
                continue
            cells = (ids == k).any(axis=2)
            if not cells.any() or float(reach[cells].min()) > GOAL_REACH:
                bad.add(k - 1)
        if bad:
            items = _without(items, bad)
            continue
        ok = True
        break
    if not ok:
        lo, hi, ids = _rasterise(frame, walls, items)
        nav = largest_component(navigable_from_floor(floor, blocking_mask(lo, hi, ids), res))
    n_goals = len({it.category for it in items} & set(GOAL_CATEGORIES))
    return _Built(items, lo, hi, ids, nav, ok, n_goals)
