"""The scene graph: 3-D instances as nodes, spatial relations as edges.

Nodes are the :class:`~cognav.mapping.instances.MapInstance` objects of an
:class:`~cognav.mapping.instances.InstanceStore`, plus the pseudo-node :data:`WALL_ID`
(0, "wall": the structure the agent only knows from its occupancy map, for "hang on").
An :class:`Edge` reads "``subject`` RELATION ``object``" with a relation from
:data:`RELATIONS` (no edge = "none"); at most one edge per pair.

Geometry decides where it can (:func:`classify_pair`; ``z`` up, metres, boxes are the
instances' axis-aligned voxel bounding boxes). For a subject ``A`` and an object ``B``,
tested in this order (first match wins, both orders of the pair):

* **inside of**: at least ``inside_fraction`` of A's box volume lies in B's box, A's volume
  is at most ``inside_volume_ratio`` of B's, B reaches at least ``touch_m`` above A and A
  sits at least a voxel above B's base (a container, not a support surface; a stool on the
  floor under a table is inside the table's box but not inside the table);
* **on top of**: A is off the floor (bottom >= ``min_support_height``), at least
  ``support_fraction`` of A's footprint columns lie over B's box (grown by one voxel), the
  highest voxel of B under A (B's columns within ``support_margin_m`` of A's box, below
  A's bottom + ``touch_m``) tops out within ``touch_m`` of A's bottom, and at most
  ``max_rising_fraction`` of those columns' voxels of B rise above A's bottom + ``touch_m``
  (a surface under A, not a face beside it). When A's footprint is not over B's box but
  B's top lies within ``touch_m`` of A's bottom, A rises above it and the boxes are within
  ``loose_support_gap_m`` horizontally, B *may* support A (its top is often never seen: a
  counter top above the 0.88 m camera); geometry cannot tell that from an object on the
  neighbouring furniture of the same height, so the pair is only flagged ambiguous;
* **under**: A's footprint lies mostly under B's box, the lowest voxel of B above A's
  region starts more than ``under_gap_m`` above A's top (a vertical gap: a stool under a
  table, shoes under a bed) and B's top is above A's;
* **hang on** (pairs): A is high (bottom > ``hang_min_bottom``), thin (smallest horizontal
  extent <= ``hang_max_thickness``), within ``hang_contact_m`` of B horizontally, and B
  spans A's height range (a mirror on a wardrobe);
* **next to**: horizontal gap between the boxes < ``next_to_m`` and similar heights (their
  vertical ranges overlap by at least ``next_to_vertical_overlap`` of the shorter one);
* otherwise **none**.

"hang on" the wall (edge to :data:`WALL_ID`) needs a :data:`WallHint` from the occupancy
map (:func:`wall_hint_from_grid`); without one a high thin object just gets its "next to"
edges. A decision is *ambiguous* when a feature that decided it (or a higher-priority test
it failed) lies within ``ambiguity_band`` (relative) of its threshold; only ambiguous pairs
go to the :class:`GraphRefiner` (the reasoning layer's VLM), whose answer replaces the
geometric guess unless it is None. Answers are cached per (pair, guess).

Updates are incremental (:meth:`SceneGraph.update`): only pairs involving instances created
or updated this step are recomputed, against neighbours within ``neighbour_radius_m``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal, Protocol

import networkx as nx
import numpy as np
from pydantic import Field

from cognav.core.config import Config
from cognav.core.frames import GridFrame
from cognav.core.types import BoolArray, Camera, Detection, FloatArray, Pose
from cognav.mapping.instances import Float64Array, InstanceStore, MapInstance

__all__ = [
    "RELATIONS",
    "WALL_ID",
    "Edge",
    "GraphRefiner",
    "PairGuess",
    "Relation",
    "RelationConfig",
    "SceneGraph",
    "WallHint",
    "classify_pair",
    "hangs_on_wall",
    "inverse_relation",
    "wall_hint_from_grid",
]

Relation = Literal["next to", "on top of", "inside of", "under", "hang on", "none"]
#: The edge vocabulary of the paper (``"none"`` = no edge).
RELATIONS: tuple[Relation, ...] = ("next to", "on top of", "inside of", "under", "hang on")
_ALL_RELATIONS: frozenset[str] = frozenset((*RELATIONS, "none"))
#: Node id of the structure (walls) in "hang on" edges; instance ids start at 1.
WALL_ID = 0
#: ``is_wall_near(x, y)``: is there structure right next to world point (x, y) (metres)?
WallHint = Callable[[float, float], bool]
EdgeSource = Literal["geometry", "refiner"]


def inverse_relation(relation: Relation) -> Relation:
    """How "B ? A" reads given "A ``relation`` B": on top of <-> under, next to <-> next to;
    "inside of" and "hang on" have no converse in the vocabulary ("none")."""
    if relation == "on top of":
        return "under"
    if relation == "under":
        return "on top of"
    if relation == "next to":
        return "next to"
    return "none"


class GraphRefiner(Protocol):
    """A hook that decides ambiguous cases (the reasoning issue plugs a VLM in).

    ``refine_relation(a, b, geometric_guess)``: the relation that reads "a REL b" (one of
    :data:`RELATIONS` or ``"none"``), or None for no opinion (the guess stands).
    ``same_instance(a, b)``: whether two overlapping parts are one object; None = no
    opinion (they stay apart). Both are called only for ambiguous cases.
    """

    def refine_relation(
        self, a: MapInstance, b: MapInstance, geometric_guess: Relation
    ) -> Relation | None: ...

    def same_instance(self, a: MapInstance, b: MapInstance) -> bool | None: ...


@dataclass(frozen=True)
class Edge:
    """ "``subject`` ``relation`` ``object``" (ids; ``object`` may be :data:`WALL_ID`).
    ``source``: who decided; ``step``: when it was last computed; ``ambiguous``: whether the
    geometry was near a threshold."""

    subject: int
    object: int
    relation: Relation
    source: EdgeSource
    step: int
    ambiguous: bool = False

    @property
    def pair(self) -> frozenset[int]:
        return frozenset((self.subject, self.object))


#: A finite value >= 0 (metres, or a ratio without upper bound).
_Length = Annotated[float, Field(ge=0, allow_inf_nan=False)]
#: A finite fraction in [0, 1].
_Fraction = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]


class RelationConfig(Config):
    """Thresholds of the geometric relations (metres; fractions in [0, 1]); every value is
    finite and >= 0, the ``*_fraction`` / ``*_ratio`` ones also <= 1.

    Raises:
        ConfigError: naming the field (``relations.<field>``), for a bad value or key.
    """

    _section: ClassVar[str] = "relations"

    touch_m: _Length = 0.1
    min_support_height: _Length = 0.1
    support_fraction: _Fraction = 0.5
    support_margin_m: _Length = 0.1
    max_rising_fraction: _Fraction = 0.3
    loose_support_gap_m: _Length = 0.4
    inside_fraction: _Fraction = 0.8
    inside_volume_ratio: _Fraction = 0.5
    under_gap_m: _Length = 0.1
    hang_min_bottom: _Length = 0.8
    hang_max_thickness: _Length = 0.2
    hang_contact_m: _Length = 0.1
    next_to_m: _Length = 0.5
    next_to_vertical_overlap: _Length = 0.2
    ambiguity_band: _Length = 0.2
    neighbour_radius_m: _Length = 1.0


@dataclass(frozen=True)
class PairGuess:
    """The geometric decision for a pair: "``subject`` ``relation`` ``object``"."""

    subject: int
    object: int
    relation: Relation
    ambiguous: bool


# ----------------------------------------------------------------------------- geometry


class _Geo:
    """Per-instance geometry used by the relation tests (metres): the box corners as
    Python floats (``lo0..lo2``, ``hi0..hi2``: the values of ``bbox_min`` / ``bbox_max``),
    its height and volume, the voxel columns' centres and, on first use, the voxels' column
    centres."""

    __slots__ = (
        "_cx",
        "_cy",
        "cols_xy",
        "height",
        "hi0",
        "hi1",
        "hi2",
        "ijk",
        "lo0",
        "lo1",
        "lo2",
        "volume",
        "vs",
    )

    def __init__(self, inst: MapInstance) -> None:
        self.vs = inst.voxel_size
        lo: Float64Array = inst.bbox_min
        hi: Float64Array = inst.bbox_max
        self.lo0, self.lo1, self.lo2 = (float(v) for v in lo)
        self.hi0, self.hi1, self.hi2 = (float(v) for v in hi)
        self.height = float(hi[2] - lo[2])
        self.volume = float(np.prod(hi - lo, dtype=np.float64).item())
        self.ijk = inst.ijk
        cols = inst.columns()
        self.cols_xy: Float64Array = (cols.astype(np.float64) + 0.5) * self.vs
        self._cx: Float64Array | None = None
        self._cy: Float64Array | None = None

    def local(
        self, x0: float, y0: float, x1: float, y1: float
    ) -> tuple[Float64Array, Float64Array]:
        """Bottoms and tops (metres) of this instance's voxels whose column centre lies in
        the horizontal box ``[x0, x1] x [y0, y1]``."""
        if self._cx is None or self._cy is None:
            self._cx = (self.ijk[:, 0] + 0.5) * self.vs
            self._cy = (self.ijk[:, 1] + 0.5) * self.vs
        cx, cy = self._cx, self._cy
        m = (cx >= x0) & (cx <= x1) & (cy >= y0) & (cy <= y1)
        bottoms: Float64Array = self.ijk[m, 2].astype(np.float64) * self.vs
        return bottoms, bottoms + self.vs


def _footprint_over(s: _Geo, o: _Geo, grow: float) -> float:
    """Fraction of ``s``'s voxel columns whose centre lies over ``o``'s box grown by
    ``grow`` metres horizontally."""
    c = s.cols_xy
    inside = (
        (c[:, 0] >= o.lo0 - grow)
        & (c[:, 0] <= o.hi0 + grow)
        & (c[:, 1] >= o.lo1 - grow)
        & (c[:, 1] <= o.hi1 + grow)
    )
    return float(np.count_nonzero(inside)) / max(1, int(c.shape[0]))


def _horizontal_gap(a: _Geo, b: _Geo) -> float:
    """Euclidean gap (metres) between the horizontal extents of two boxes (0 if they meet)."""
    dx = max(0.0, a.lo0 - b.hi0, b.lo0 - a.hi0)
    dy = max(0.0, a.lo1 - b.hi1, b.lo1 - a.hi1)
    return math.hypot(dx, dy)


def _near(value: float, threshold: float, band: float) -> bool:
    """Whether ``value`` lies within ``band * |threshold|`` of ``threshold``."""
    return abs(value - threshold) <= band * abs(threshold)


class _Tests:
    """The relation tests for one ordered pair; each returns (holds, ambiguous)."""

    def __init__(self, cfg: RelationConfig) -> None:
        self.cfg = cfg

    def inside(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        cfg = self.cfg
        # the clipped intersection's volume, multiplied in axis order as np.prod does
        ix = max(min(s.hi0, o.hi0) - max(s.lo0, o.lo0), 0.0)
        iy = max(min(s.hi1, o.hi1) - max(s.lo1, o.lo1), 0.0)
        iz = max(min(s.hi2, o.hi2) - max(s.lo2, o.lo2), 0.0)
        frac = ix * iy * iz / max(s.volume, 1e-12)
        if frac < cfg.inside_fraction * (1 - cfg.ambiguity_band):
            return False, False
        container = s.volume <= cfg.inside_volume_ratio * o.volume
        # o reaches above s, and s is off o's base (a stool on the floor under a table is
        # inside the table's box but not inside the table)
        above = o.hi2 >= s.hi2 + cfg.touch_m
        above = above and s.lo2 >= o.lo2 + s.vs
        holds = frac >= cfg.inside_fraction and container and above
        ambiguous = container and above and _near(frac, cfg.inside_fraction, cfg.ambiguity_band)
        return holds, ambiguous

    def on_top(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        cfg = self.cfg
        band = cfg.ambiguity_band
        bottom = s.lo2
        if bottom < cfg.min_support_height:
            return False, False
        frac = _footprint_over(s, o, s.vs)
        if frac < cfg.support_fraction * (1 - band):
            return self.on_top_loose(s, o)
        grow = cfg.support_margin_m
        bottoms, tops = o.local(s.lo0 - grow, s.lo1 - grow, s.hi0 + grow, s.hi1 + grow)
        if tops.size == 0:
            return self.on_top_loose(s, o)
        # a support is a surface under s, not a face rising beside it (a mirror on a
        # wardrobe's side is not on top of the wardrobe)
        rising = float(np.count_nonzero(bottoms >= bottom + cfg.touch_m)) / tops.size
        if rising > cfg.max_rising_fraction:
            return False, False
        reach = bottom + cfg.touch_m * (1 + band)
        tops = tops[tops <= reach]
        if tops.size == 0:
            return False, False
        gap = bottom - float(tops.max())
        holds = frac >= cfg.support_fraction and gap <= cfg.touch_m
        ambiguous = _near(frac, cfg.support_fraction, band) or _near(gap, cfg.touch_m, band)
        if not holds and frac < cfg.support_fraction:
            _no, loose = self.on_top_loose(s, o)
            ambiguous |= loose
        return holds, ambiguous

    def on_top_loose(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        """A possible support of ``s`` seen only from the side: ``o``'s top lies within
        ``touch_m`` of ``s``'s bottom, ``s`` rises above it, and the boxes are within
        ``loose_support_gap_m`` horizontally (a bottle at the back of a counter whose top,
        above the camera, was never seen). Geometry alone cannot tell it from an object on
        the next piece of furniture of the same height, so it never holds by itself: it
        only makes the pair ambiguous, for the refiner. Returns (False, possible)."""
        cfg = self.cfg
        if cfg.loose_support_gap_m <= 0:
            return False, False
        bottom, top_o = s.lo2, o.hi2
        possible = (
            bottom >= cfg.min_support_height
            and abs(bottom - top_o) <= cfg.touch_m
            and s.hi2 >= top_o + cfg.touch_m
            and _horizontal_gap(s, o) <= cfg.loose_support_gap_m
        )
        return False, possible

    def under(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        cfg = self.cfg
        band = cfg.ambiguity_band
        if o.hi2 <= s.hi2:
            return False, False
        frac = _footprint_over(s, o, s.vs)
        if frac < cfg.support_fraction * (1 - band):
            return False, False
        bottoms, _tops = o.local(s.lo0, s.lo1, s.hi0, s.hi1)
        top = s.hi2
        bottoms = bottoms[bottoms >= top - cfg.touch_m]
        if bottoms.size == 0:
            return False, False
        gap = float(bottoms.min()) - top
        holds = frac >= cfg.support_fraction and gap > cfg.under_gap_m
        ambiguous = _near(frac, cfg.support_fraction, band) or _near(gap, cfg.under_gap_m, band)
        return holds, ambiguous

    def hanging_shape(self, s: _Geo) -> tuple[bool, bool]:
        """Whether ``s`` is high off the floor and thin (a picture, a clock, a mirror)."""
        cfg = self.cfg
        band = cfg.ambiguity_band
        thickness = min(s.hi0 - s.lo0, s.hi1 - s.lo1)
        bottom = s.lo2
        high = bottom > cfg.hang_min_bottom
        thin = thickness <= cfg.hang_max_thickness
        near_high = _near(bottom, cfg.hang_min_bottom, band)
        near_thin = _near(thickness, cfg.hang_max_thickness, band)
        ambiguous = (near_high and (thin or near_thin)) or (near_thin and (high or near_high))
        return high and thin, ambiguous

    def hang(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        cfg = self.cfg
        shape, shape_amb = self.hanging_shape(s)
        if not (shape or shape_amb):
            return False, False
        gap = _horizontal_gap(s, o)
        spans = o.lo2 < s.lo2 and o.hi2 >= s.hi2 - cfg.touch_m
        if not spans:
            return False, False
        holds = shape and gap <= cfg.hang_contact_m
        ambiguous = (shape_amb and gap <= cfg.hang_contact_m) or (
            shape and _near(gap, cfg.hang_contact_m, cfg.ambiguity_band)
        )
        return holds, ambiguous

    def next_to(self, s: _Geo, o: _Geo) -> tuple[bool, bool]:
        cfg = self.cfg
        gap = _horizontal_gap(s, o)
        overlap = min(s.hi2, o.hi2) - max(s.lo2, o.lo2)
        shorter = max(min(s.height, o.height), 1e-9)
        similar = overlap / shorter >= cfg.next_to_vertical_overlap
        holds = similar and gap < cfg.next_to_m
        ambiguous = similar and _near(gap, cfg.next_to_m, cfg.ambiguity_band)
        return holds, ambiguous


def _classify(a_id: int, a: _Geo, b_id: int, b: _Geo, cfg: RelationConfig) -> PairGuess:
    tests = _Tests(cfg)
    lo_id, hi_id = min(a_id, b_id), max(a_id, b_id)
    ambiguous = False
    ordered = ((a_id, a, b_id, b), (b_id, b, a_id, a))
    rel: Relation
    for rel, fn in (
        ("inside of", tests.inside),
        ("on top of", tests.on_top),
        ("under", tests.under),
        ("hang on", tests.hang),
    ):
        for s_id, s, o_id, o in ordered:
            holds, amb = fn(s, o)
            ambiguous |= amb
            if holds:
                return PairGuess(s_id, o_id, rel, ambiguous)
    holds, amb = tests.next_to(a, b)
    ambiguous |= amb
    if holds:
        return PairGuess(lo_id, hi_id, "next to", ambiguous)
    return PairGuess(lo_id, hi_id, "none", ambiguous)


def classify_pair(
    a: MapInstance, b: MapInstance, config: RelationConfig | None = None
) -> PairGuess:
    """The geometric relation between two instances (see the module docstring).

    The result reads "``subject`` ``relation`` ``object``"; for "next to" and "none" the
    subject is the lower id.
    """
    return _classify(a.id, _Geo(a), b.id, _Geo(b), config or RelationConfig())


def hangs_on_wall(
    inst: MapInstance, wall_hint: WallHint | None, config: RelationConfig | None = None
) -> bool:
    """Whether ``inst`` hangs on the wall: high, thin, and ``wall_hint`` reports structure
    next to its centroid. False without a hint."""
    if wall_hint is None:
        return False
    holds, _amb = _Tests(config or RelationConfig()).hanging_shape(_Geo(inst))
    if not holds:
        return False
    c = inst.centroid
    return bool(wall_hint(float(c[0]), float(c[1])))


def wall_hint_from_grid(obstacle: BoolArray, frame: GridFrame, radius_m: float = 0.2) -> WallHint:
    """A :data:`WallHint` from an occupancy map: any ``obstacle`` (H, W) cell of ``frame``
    within ``radius_m`` (a square window) of the queried world point."""
    if obstacle.shape != frame.shape:
        raise ValueError(f"obstacle shape {obstacle.shape} differs from the frame {frame.shape}")
    k = max(0, int(math.ceil(radius_m / frame.resolution)))
    rows, cols = frame.shape

    def is_wall_near(x: float, y: float) -> bool:
        r, c = frame.to_cell(x, y)
        r0, r1 = max(0, r - k), min(rows, r + k + 1)
        c0, c1 = max(0, c - k), min(cols, c + k + 1)
        if r0 >= r1 or c0 >= c1:
            return False
        return bool(obstacle[r0:r1, c0:c1].any())

    return is_wall_near


# ----------------------------------------------------------------------------- the graph


class SceneGraph:
    """Instances (from ``store``) with relation edges, updated incrementally.

    ``refiner`` decides ambiguous relations; if the graph creates its own store, the
    refiner also judges its ambiguous merges.
    """

    def __init__(
        self,
        store: InstanceStore | None = None,
        config: RelationConfig | None = None,
        refiner: GraphRefiner | None = None,
    ) -> None:
        self.store = store if store is not None else InstanceStore(judge=refiner)
        self.config = config or RelationConfig()
        self.refiner = refiner
        self._edges: dict[frozenset[int], Edge] = {}
        self._refined: dict[tuple[int, int, int, str], Relation | None] = {}
        #: Number of refiner calls for relations so far.
        self.refiner_calls = 0

    def reset(self) -> None:
        """Forget all edges and the store's instances (a new episode)."""
        self.store.reset()
        self._edges.clear()
        self._refined.clear()
        self.refiner_calls = 0

    # -- updates
    def integrate(
        self,
        detections: Sequence[Detection],
        depth: FloatArray,
        camera: Camera,
        pose: Pose,
        tilt: float,
        step: int,
        wall_hint: WallHint | None = None,
        beneath: Collection[str] = (),
    ) -> list[int]:
        """Fuse a frame's detections into the store, then update the affected edges.
        Returns the instance ids created or updated. ``beneath``: labels whose detections
        get their lower edge judged (:meth:`InstanceStore.integrate`)."""
        changed = self.store.integrate(detections, depth, camera, pose, tilt, step, beneath)
        self.update(changed, step, wall_hint)
        return changed

    def update(
        self, changed: Iterable[int], step: int, wall_hint: WallHint | None = None
    ) -> set[frozenset[int]]:
        """Recompute the edges of the instances in ``changed`` against their neighbours.

        Edges of instances that no longer exist (merged away) are dropped; an edge whose
        pair moved apart beyond ``neighbour_radius_m`` is recomputed (usually to none).
        Returns the pairs that were recomputed.
        """
        store = self.store
        alive = set(store.ids)
        nodes = alive | {WALL_ID}
        for key in [k for k in self._edges if not k <= nodes]:
            del self._edges[key]
        ids = sorted({store.resolve(i) for i in changed} & alive)
        geo: dict[int, _Geo] = {}

        def g(i: int) -> _Geo:
            if i not in geo:
                geo[i] = _Geo(store[i])
            return geo[i]

        done: set[frozenset[int]] = set()
        for iid in ids:
            partners = set(self.neighbours(iid, self.config.neighbour_radius_m))
            partners |= {o for e in self.edges_of(iid) for o in e.pair if o not in (iid, WALL_ID)}
            for other in sorted(partners):
                key = frozenset((iid, other))
                if key in done:
                    continue
                done.add(key)
                self._set_pair(iid, g(iid), other, g(other), step)
            key = frozenset((iid, WALL_ID))
            done.add(key)
            self._set_wall(iid, g(iid), step, wall_hint)
        return done

    def rebuild(self, step: int, wall_hint: WallHint | None = None) -> None:
        """Recompute every edge."""
        self._edges.clear()
        self.update(self.store.ids, step, wall_hint)

    def _set_pair(self, a_id: int, a: _Geo, b_id: int, b: _Geo, step: int) -> None:
        guess = _classify(a_id, a, b_id, b, self.config)
        relation: Relation = guess.relation
        subject, obj = guess.subject, guess.object
        source: EdgeSource = "geometry"
        if guess.ambiguous and self.refiner is not None:
            cache_key = (min(a_id, b_id), max(a_id, b_id), subject, relation)
            if cache_key not in self._refined:
                self.refiner_calls += 1
                answer = self.refiner.refine_relation(
                    self.store[subject], self.store[obj], relation
                )
                self._refined[cache_key] = answer if answer in _ALL_RELATIONS else None
            answer = self._refined[cache_key]
            if answer is not None:
                relation, source = answer, "refiner"
        key = frozenset((a_id, b_id))
        if relation == "none":
            self._edges.pop(key, None)
        else:
            self._edges[key] = Edge(subject, obj, relation, source, step, guess.ambiguous)

    def _set_wall(self, iid: int, geo: _Geo, step: int, wall_hint: WallHint | None) -> None:
        key = frozenset((iid, WALL_ID))
        supported = any(
            self.relation(iid, other) in ("on top of", "inside of")
            for e in self.edges_of(iid)
            for other in e.pair
            if other not in (iid, WALL_ID)
        )
        hangs = False
        if wall_hint is not None and not supported:
            shape, _amb = _Tests(self.config).hanging_shape(geo)
            if shape:
                c = self.store[iid].centroid
                hangs = bool(wall_hint(float(c[0]), float(c[1])))
        if hangs:
            self._edges[key] = Edge(iid, WALL_ID, "hang on", "geometry", step)
        elif wall_hint is not None or supported:
            self._edges.pop(key, None)

    # -- queries
    def edges(self) -> list[Edge]:
        """All edges, sorted by (subject, object)."""
        return sorted(self._edges.values(), key=lambda e: (e.subject, e.object))

    def edges_of(self, instance_id: int) -> list[Edge]:
        """Edges with ``instance_id`` as subject or object, sorted by (subject, object)."""
        iid = self.store.resolve(instance_id)
        mine = [e for e in self._edges.values() if iid in (e.subject, e.object)]
        return sorted(mine, key=lambda e: (e.subject, e.object))

    def edge(self, a: int, b: int) -> Edge | None:
        """The edge between two nodes, in whichever direction it is stored."""
        return self._edges.get(frozenset((self.store.resolve(a), self.store.resolve(b))))

    def relation(self, a: int, b: int) -> Relation:
        """The relation reading "a REL b" (the converse of a stored "b REL a" where the
        vocabulary has one, see :func:`inverse_relation`); "none" without an edge."""
        e = self.edge(a, b)
        if e is None:
            return "none"
        if e.subject == self.store.resolve(a):
            return e.relation
        return inverse_relation(e.relation)

    def neighbours(self, instance_id: int, radius: float) -> list[int]:
        """Ids of the instances whose box lies within ``radius`` metres (horizontal gap
        between the boxes) of this one's, nearest first."""
        me = self.store[instance_id]
        # The boxes' corners as bbox_min / bbox_max compute them (the same float64
        # products), from the cached integer bounds without building arrays.
        vs = me.voxel_size
        i0, j0, _k0, i1, j1, _k1 = me.bounds
        lo0, lo1 = i0 * vs, j0 * vs
        hi0, hi1 = (i1 + 1.0) * vs, (j1 + 1.0) * vs
        found: list[tuple[float, int]] = []
        for other in self.store:
            if other.id == me.id:
                continue
            ovs = other.voxel_size
            oi0, oj0, _ok0, oi1, oj1, _ok1 = other.bounds
            dx = max(0.0, lo0 - (oi1 + 1.0) * ovs, oi0 * ovs - hi0)
            dy = max(0.0, lo1 - (oj1 + 1.0) * ovs, oj0 * ovs - hi1)
            gap = math.hypot(dx, dy)
            if gap <= radius:
                found.append((gap, other.id))
        return [i for _gap, i in sorted(found)]

    def instances_of(self, label: str, min_share: float = 0.0) -> list[MapInstance]:
        """Instances whose winning label is ``label`` (with at least ``min_share`` of the
        votes), by id."""
        return [i for i in self.store if i.label == label and i.label_share() >= min_share]

    def _name(self, node: int) -> str:
        if node == WALL_ID:
            return "wall"
        return self.store[node].describe_short()

    def describe(self, instance_id: int) -> str:
        """A short text for prompts, e.g. ``"chair (on top of: none; next to: table#3)"``.

        Lists every relation "this REL other" as :meth:`relation` reads it ("on top of" and
        "next to" always, others when present), then "contains" (things inside of it) and
        "carries" (things that hang on it) when present.
        """
        inst = self.store[instance_id]
        targets: dict[str, list[str]] = {r: [] for r in (*RELATIONS, "contains", "carries")}
        for e in self.edges_of(inst.id):
            if e.subject == inst.id:
                targets[e.relation].append(self._name(e.object))
                continue
            inv: str = inverse_relation(e.relation)
            if e.relation == "inside of":
                inv = "contains"
            elif e.relation == "hang on":
                inv = "carries"
            if inv != "none":
                targets[inv].append(self._name(e.subject))
        order = ("on top of", "next to", "inside of", "under", "hang on", "contains", "carries")
        parts = [
            f"{r}: {', '.join(targets[r]) if targets[r] else 'none'}"
            for r in order
            if targets[r] or r in ("on top of", "next to")
        ]
        return f"{inst.label} ({'; '.join(parts)})"

    def to_networkx(self) -> nx.DiGraph:
        """A ``networkx.DiGraph``: nodes are instance ids (attributes ``label``, ``share``,
        ``centroid``) plus :data:`WALL_ID` if used; edges subject -> object with attribute
        ``relation``."""
        graph = nx.DiGraph()
        for inst in self.store:
            graph.add_node(
                inst.id,
                label=inst.label,
                share=inst.label_share(),
                centroid=tuple(float(v) for v in inst.centroid),
            )
        for e in self.edges():
            if e.object == WALL_ID and WALL_ID not in graph:
                graph.add_node(WALL_ID, label="wall", share=1.0, centroid=None)
            graph.add_edge(e.subject, e.object, relation=e.relation, source=e.source)
        return graph
