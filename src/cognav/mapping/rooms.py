"""Room types from the objects around a place.

A :class:`RoomTyper` turns the objects near a place — ``(label, score)`` pairs — into a room
type from :data:`cognav.scenes.categories.ROOM_TYPES` (or ``"unknown"``) with a confidence.
The default, :class:`CooccurrenceRoomTyper`, sums an object -> room prior table
(:data:`ROOM_PRIOR`) weighted by the scores; the reasoning layer can supply an LLM/VLM-scored
typer behind the same protocol. :func:`room_types_for_points` types many places (landmarks)
at once from the map's instances.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from cognav.core.errors import CognavError
from cognav.mapping.instances import MapInstance
from cognav.scenes.categories import ROOM_TYPES

__all__ = [
    "ROOM_PRIOR",
    "UNKNOWN_ROOM",
    "CooccurrenceRoomTyper",
    "RoomTyper",
    "room_types_for_points",
]

#: The room type returned when the objects around say nothing.
UNKNOWN_ROOM = "unknown"

#: Object -> {room type: weight in [0, 1]}: how strongly seeing the object points to each
#: room (a hand-set co-occurrence prior in the spirit of the household-layout statistics
#: that LLM room reasoning relies on). A weight of 1 means "this object alone names the
#: room" (a toilet: bathroom); objects found in many rooms spread small weights. Labels
#: not in the table carry no evidence.
ROOM_PRIOR: Mapping[str, Mapping[str, float]] = {
    # bedroom
    "bed": {"bedroom": 1.0},
    "nightstand": {"bedroom": 0.9},
    "wardrobe": {"bedroom": 0.7, "hallway": 0.15},
    "dresser": {"bedroom": 0.6, "living_room": 0.1},
    # bathroom
    "toilet": {"bathroom": 1.0},
    "bathtub": {"bathroom": 1.0},
    "shower": {"bathroom": 1.0},
    "towel": {"bathroom": 0.8, "kitchen": 0.1},
    "sink": {"bathroom": 0.6, "kitchen": 0.4},
    "mirror": {"bathroom": 0.4, "bedroom": 0.3, "hallway": 0.2},
    "washing_machine": {"bathroom": 0.4, "kitchen": 0.3},
    # kitchen
    "oven": {"kitchen": 1.0},
    "refrigerator": {"kitchen": 1.0},
    "microwave": {"kitchen": 0.9},
    "counter": {"kitchen": 0.9, "bathroom": 0.1},
    "stool": {"kitchen": 0.6, "dining_room": 0.1},
    "bottle": {"kitchen": 0.3, "dining_room": 0.1},
    "cup": {"kitchen": 0.3, "dining_room": 0.2, "living_room": 0.1},
    "cabinet": {"kitchen": 0.3, "bathroom": 0.2, "living_room": 0.1},
    # living room
    "sofa": {"living_room": 1.0},
    "fireplace": {"living_room": 0.9},
    "tv_stand": {"living_room": 0.8, "bedroom": 0.1},
    "tv_monitor": {"living_room": 0.7, "bedroom": 0.2, "office": 0.2},
    "table": {"living_room": 0.5, "dining_room": 0.3, "office": 0.1},
    "plant": {"living_room": 0.4, "dining_room": 0.1, "office": 0.1, "hallway": 0.1},
    "picture": {"living_room": 0.3, "bedroom": 0.15, "hallway": 0.15, "dining_room": 0.1},
    "vase": {"living_room": 0.3, "dining_room": 0.2},
    "lamp": {"living_room": 0.3, "bedroom": 0.3, "office": 0.2},
    "clock": {"living_room": 0.3, "kitchen": 0.2, "hallway": 0.1},
    # dining room
    "dining_table": {"dining_room": 1.0, "kitchen": 0.2},
    "chair": {"dining_room": 0.4, "office": 0.3, "living_room": 0.2, "kitchen": 0.1},
    # office
    "desk": {"office": 1.0, "bedroom": 0.2},
    "laptop": {"office": 0.8, "living_room": 0.1},
    "bookshelf": {"office": 0.6, "living_room": 0.3},
    "book": {"office": 0.4, "living_room": 0.2, "bedroom": 0.2},
    "shelf": {"office": 0.3, "living_room": 0.3, "kitchen": 0.1},
}


class RoomTyper(Protocol):
    """Room type from the objects near a place: ``objects_nearby`` ``(label, score)`` pairs
    (score >= 0, e.g. detection confidence times a distance weight) -> ``(room type,
    confidence in [0, 1])``; the room type is one of ``ROOM_TYPES`` or ``"unknown"``."""

    def room_type(self, objects_nearby: Sequence[tuple[str, float]]) -> tuple[str, float]: ...


class CooccurrenceRoomTyper:
    """Room type by summed co-occurrence evidence.

    Each room's evidence is ``sum(score * prior[label][room])`` over the objects; the answer
    is the room with the most evidence, its confidence the room's share of all evidence
    times ``min(1, total / saturation)`` (little evidence, little confidence). With total
    evidence below ``min_evidence`` the answer is ``("unknown", 0.0)``. Ties go to the room
    listed first in ``ROOM_TYPES``.

    Raises:
        CognavError: if ``prior`` names a room type not in ``ROOM_TYPES`` or a weight is
            outside [0, 1].
    """

    def __init__(
        self,
        prior: Mapping[str, Mapping[str, float]] | None = None,
        min_evidence: float = 0.2,
        saturation: float = 1.0,
    ) -> None:
        table = ROOM_PRIOR if prior is None else prior
        for label, weights in table.items():
            for room, w in weights.items():
                if room not in ROOM_TYPES:
                    raise CognavError(
                        f"room prior[{label!r}]: unknown room type {room!r}; "
                        f"known: {', '.join(ROOM_TYPES)}"
                    )
                if not (math.isfinite(w) and 0.0 <= w <= 1.0):
                    raise CognavError(f"room prior[{label!r}][{room!r}] = {w!r} not in [0, 1]")
        if not min_evidence >= 0 or not saturation > 0:
            raise CognavError("room typer: min_evidence must be >= 0 and saturation > 0")
        self.prior = {k: dict(v) for k, v in table.items()}
        self.min_evidence = float(min_evidence)
        self.saturation = float(saturation)

    def evidence(self, objects_nearby: Sequence[tuple[str, float]]) -> dict[str, float]:
        """Per room type (all of ``ROOM_TYPES``), the summed weighted evidence."""
        out = dict.fromkeys(ROOM_TYPES, 0.0)
        for label, score in objects_nearby:
            s = max(0.0, float(score))
            for room, w in self.prior.get(label, {}).items():
                out[room] += s * w
        return out

    def room_type(self, objects_nearby: Sequence[tuple[str, float]]) -> tuple[str, float]:
        ev = self.evidence(objects_nearby)
        total = sum(ev.values())
        if total < self.min_evidence or total <= 0:
            return UNKNOWN_ROOM, 0.0
        best = max(ROOM_TYPES, key=lambda r: (ev[r], -ROOM_TYPES.index(r)))
        confidence = ev[best] / total * min(1.0, total / self.saturation)
        return best, float(confidence)


def room_types_for_points(
    points_xy: npt.ArrayLike,
    instances: Sequence[MapInstance],
    radius: float = 2.5,
    typer: RoomTyper | None = None,
) -> list[tuple[str, float]]:
    """Room type and confidence for each place (N, 2) world x/y in metres.

    The objects of a place are the instances whose centroid lies within ``radius`` metres
    (horizontally); each enters as ``(instance.label, instance.score *
    instance.label_share() * (1 - 0.5 * d / radius))``, so nearer and surer objects count
    more. ``typer`` defaults to :class:`CooccurrenceRoomTyper`. The map does not know
    walls here, so a place near a doorway hears both rooms; the LLM typer of the reasoning
    layer can do better with the image.

    Raises:
        ValueError: if ``points_xy`` is not (N, 2) or ``radius`` is not positive.
    """
    pts = np.asarray(points_xy, dtype=np.float64)
    if pts.ndim == 1 and pts.size == 2:
        pts = pts.reshape(1, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points_xy must be (N, 2), got shape {pts.shape}")
    if not radius > 0:
        raise ValueError(f"radius must be > 0, got {radius}")
    typer = typer or CooccurrenceRoomTyper()
    if not instances:
        return [typer.room_type([]) for _ in range(pts.shape[0])]
    centres = np.array([inst.centroid[:2] for inst in instances], dtype=np.float64)
    base = np.array([inst.score * inst.label_share() for inst in instances], dtype=np.float64)
    labels = [inst.label for inst in instances]
    d = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1])
    if type(typer) is CooccurrenceRoomTyper and np.isfinite(base).all() and np.isfinite(d).all():
        return _cooccurrence_types(typer, labels, base, d, float(radius))
    out: list[tuple[str, float]] = []
    for row in range(pts.shape[0]):
        near = np.flatnonzero(d[row] <= radius)
        objs = [
            (labels[k], float(base[k] * (1.0 - 0.5 * d[row, k] / radius))) for k in near.tolist()
        ]
        out.append(typer.room_type(objs))
    return out


_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


def _cooccurrence_types(
    typer: CooccurrenceRoomTyper,
    labels: Sequence[str],
    base: npt.NDArray[np.float64],
    d: npt.NDArray[np.float64],
    radius: float,
) -> list[tuple[str, float]]:
    """:func:`room_types_for_points` for a :class:`CooccurrenceRoomTyper` and finite inputs,
    by :func:`_cooccurrence_kernel`: the same sums in the same order, so the same floats.
    ``labels`` and ``base`` (K,) the instances' labels and scores times label shares, ``d``
    (N, K) metres from each place to each instance centroid."""
    rooms = {r: i for i, r in enumerate(ROOM_TYPES)}
    rows: dict[str, int] = {}
    lab_idx = np.empty(len(labels), np.int64)
    for k, label in enumerate(labels):
        lab_idx[k] = rows.setdefault(label, len(rows))
    weight = np.zeros((len(rows), len(ROOM_TYPES)), np.float64)
    has = np.zeros((len(rows), len(ROOM_TYPES)), np.bool_)
    for label, i in rows.items():
        for room, w in typer.prior.get(label, {}).items():
            weight[i, rooms[room]] = w
            has[i, rooms[room]] = True
    best, conf = _cooccurrence_kernel(
        np.ascontiguousarray(d),
        base,
        lab_idx,
        weight,
        has,
        radius,
        typer.min_evidence,
        typer.saturation,
    )
    return [
        (UNKNOWN_ROOM, 0.0) if b < 0 else (ROOM_TYPES[b], float(c))
        for b, c in zip(best.tolist(), conf.tolist(), strict=True)
    ]


@_jit
def _cooccurrence_kernel(
    d: npt.NDArray[np.float64],
    base: npt.NDArray[np.float64],
    lab_idx: npt.NDArray[np.int64],
    weight: npt.NDArray[np.float64],
    has: npt.NDArray[np.bool_],
    radius: float,
    min_evidence: float,
    saturation: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Per place (row of the (N, K) distances ``d`` in metres to the K instances), the room
    :meth:`CooccurrenceRoomTyper.room_type` gives for the instances within ``radius``: the
    index into ``ROOM_TYPES`` (-1 for unknown) and the confidence, (N,) each. ``base`` (K,)
    score times label share, ``lab_idx`` (K,) row of each instance's label in the (L, R)
    prior ``weight`` (``has`` where the prior names the room). Evidence is summed per room
    in instance order and the total in room order, as the Python code does."""
    n, k_max = d.shape
    n_rooms = weight.shape[1]
    best = np.full(n, -1, np.int64)
    conf = np.zeros(n, np.float64)
    ev = np.empty(n_rooms, np.float64)
    for row in range(n):
        ev[:] = 0.0
        for k in range(k_max):
            if not d[row, k] <= radius:
                continue
            score = base[k] * (1.0 - 0.5 * d[row, k] / radius)
            s = score if score > 0.0 else 0.0
            li = lab_idx[k]
            for r in range(n_rooms):
                if has[li, r]:
                    ev[r] += s * weight[li, r]
        total = 0.0
        for r in range(n_rooms):
            total += ev[r]
        if total < min_evidence or total <= 0:
            continue
        b = 0
        for r in range(1, n_rooms):
            if ev[r] > ev[b]:
                b = r
        sat = total / saturation
        best[row] = b
        conf[row] = ev[b] / total * (sat if sat < 1.0 else 1.0)
    return best, conf
