"""ObjectNav episode measures, following habitat-lab (``habitat/tasks/nav/nav.py``) exactly.

* **DistanceToGoal** ``d``: geodesic distance (m) from the agent to the nearest view point of
  any goal instance (:class:`cognav.sim.geodesic.GoalDistance`).
* **Success**: the agent called STOP and ``d < success_distance`` (strictly; 0.1 m in the
  HM3D ObjectNav configs, measured to the *view points*, so within about 1 m of the object).
* **SPL**: ``success * d0 / max(d0, p)`` where ``d0`` is DistanceToGoal at reset (the
  shortest path length) and ``p`` the path length, the sum of the Euclidean displacements of
  every step (the agent can never beat the shortest path, and ``max`` clamps it if
  discretisation makes it look as if it did).
* **SoftSPL**: ``max(0, 1 - d / d0) * d0 / max(d0, p)``, independent of STOP.

Edge cases habitat-lab leaves to a division by zero are defined here as limits: the ratio
``d0 / max(d0, p)`` is 1 when ``d0 == p == 0`` (the agent started on a view point and never
moved), and with ``d0 == 0`` the soft progress is 1 if ``d == 0`` and 0 otherwise.
Non-finite distances (a goal the agent cannot reach) give success False, SPL 0 and SoftSPL 0.
Distances stay ``inf`` inside :class:`EpisodeResult`; :meth:`EpisodeResult.to_dict` writes
non-finite numbers as ``None`` so results are valid JSON.

SemExp's own measures for its Gibson episodes (``envs/habitat/objectgoal_env.py`` of
Chaplot et al. 2020, ``get_metrics``), the ``semexp`` protocol of
:mod:`cognav.sim.protocols`; there DistanceToGoal ``d`` is the Fast Marching distance on
SemExp's traversable map to the *goal region* (the category's cells dilated by
``object_boundary`` = 1 m), 0 inside it:

* **Success** (:func:`semexp_success`): the agent called STOP and ``d == 0`` (it stands in
  the goal region). SemExp's environment also scores an episode that times out inside the
  region; here, as in habitat-lab, STOP is required.
* **starting distance** (:func:`semexp_start_distance`): ``d0 = d_start + object_boundary``.
* **SPL** (:func:`semexp_spl`): ``min(success * d0 / p, 1)``.
* **SoftSPL**: SemExp reports none; habitat-lab's formula over the protocol's ``d``
  (:func:`soft_spl` with ``d_start``, not ``d0``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

#: Success distance (m) to the nearest view point in habitat-lab's HM3D ObjectNav config.
SUCCESS_DISTANCE = 0.1
#: SemExp's ``object_boundary`` (m): the goal region's dilation, added to the start distance.
SEMEXP_OBJECT_BOUNDARY = 1.0
#: The measurement protocols (:mod:`cognav.sim.protocols`).
PROTOCOLS: tuple[str, ...] = ("habitat", "semexp")


def _check_length(name: str, value: float) -> None:
    if math.isnan(value) or value < 0.0:
        raise ValueError(f"{name} must be a non-negative distance in metres, got {value}")


def _efficiency(shortest: float, path_length: float) -> float:
    """``shortest / max(shortest, path_length)``, 1.0 when both are 0."""
    denom = max(shortest, path_length)
    if denom <= 0.0:
        return 1.0
    return shortest / denom


def is_success(
    called_stop: bool, distance_to_goal: float, success_distance: float = SUCCESS_DISTANCE
) -> bool:
    """habitat-lab ``Success``: STOP called and ``distance_to_goal < success_distance``."""
    return (
        bool(called_stop)
        and math.isfinite(distance_to_goal)
        and (distance_to_goal < success_distance)
    )


def spl(success: bool, shortest: float, path_length: float) -> float:
    """habitat-lab ``SPL``: ``success * shortest / max(shortest, path_length)``.

    Args:
        success: whether the episode succeeded.
        shortest: DistanceToGoal at the start (m).
        path_length: metres actually travelled (sum of per-step displacements).

    Raises:
        ValueError: on a negative or NaN distance.
    """
    _check_length("shortest", shortest)
    _check_length("path_length", path_length)
    if not success or not math.isfinite(shortest) or not math.isfinite(path_length):
        return 0.0
    return _efficiency(shortest, path_length)


def soft_spl(distance_to_goal: float, start_distance: float, path_length: float) -> float:
    """habitat-lab ``SoftSPL``:
    ``max(0, 1 - distance_to_goal / start_distance) * start_distance / max(start_distance,
    path_length)``.

    Args:
        distance_to_goal: DistanceToGoal at the end of the episode (m).
        start_distance: DistanceToGoal at the start (m).
        path_length: metres actually travelled.

    Raises:
        ValueError: on a negative or NaN distance.
    """
    _check_length("distance_to_goal", distance_to_goal)
    _check_length("start_distance", start_distance)
    _check_length("path_length", path_length)
    if not (
        math.isfinite(distance_to_goal)
        and math.isfinite(start_distance)
        and math.isfinite(path_length)
    ):
        return 0.0
    if start_distance <= 0.0:
        progress = 1.0 if distance_to_goal <= 0.0 else 0.0
    else:
        progress = max(0.0, 1.0 - distance_to_goal / start_distance)
    return progress * _efficiency(start_distance, path_length)


def semexp_success(called_stop: bool, distance_to_goal: float) -> bool:
    """SemExp ``success``: STOP called and the agent inside the goal region, i.e. its
    DistanceToGoal to the region is exactly 0 (SemExp: ``fmm_dist == 0``)."""
    return bool(called_stop) and distance_to_goal == 0.0


def semexp_start_distance(
    distance_to_region: float, object_boundary: float = SEMEXP_OBJECT_BOUNDARY
) -> float:
    """SemExp ``starting_distance``: the FMM distance (m) from the start to the goal region
    plus ``object_boundary`` (``inf`` stays ``inf``).

    Raises:
        ValueError: on a negative or NaN distance.
    """
    _check_length("distance_to_region", distance_to_region)
    _check_length("object_boundary", object_boundary)
    return distance_to_region + object_boundary


def semexp_spl(success: bool, shortest: float, path_length: float) -> float:
    """SemExp ``spl``: ``min(success * shortest / path_length, 1)``.

    ``shortest`` is :func:`semexp_start_distance`; a success with no path at all (the agent
    started inside the region) is 1, the limit; non-finite distances give 0.

    Raises:
        ValueError: on a negative or NaN distance.
    """
    _check_length("shortest", shortest)
    _check_length("path_length", path_length)
    if not success or not math.isfinite(shortest) or not math.isfinite(path_length):
        return 0.0
    if path_length <= 0.0:
        return 1.0
    return min(shortest / path_length, 1.0)


@dataclass(frozen=True)
class EpisodeResult:
    """The measures of one finished episode.

    Distances in metres; ``distance_to_goal`` and ``shortest_path_length`` are ``inf`` when
    the goal cannot be reached. ``steps`` counts :meth:`EpisodeMeasures.update` calls.
    ``protocol`` names the measurement protocol (``habitat`` or ``semexp``).
    """

    success: bool
    spl: float
    soft_spl: float
    distance_to_goal: float
    path_length: float
    steps: int
    shortest_path_length: float
    called_stop: bool
    protocol: str = "habitat"

    def to_dict(self) -> dict[str, float | int | bool | str | None]:
        """A JSON-safe dict: non-finite floats become ``None``."""
        out: dict[str, float | int | bool | str | None] = {}
        for key, value in asdict(self).items():
            if isinstance(value, float) and not math.isfinite(value):
                out[key] = None
            else:
                out[key] = value
        return out


class EpisodeMeasures:
    """Accumulates one episode's path and computes the measures of ``protocol`` at the end:
    habitat-lab's (``success_distance`` applies) or SemExp's (module docstring).

    Call :meth:`reset` with the start position and the protocol's DistanceToGoal there,
    :meth:`update` with the agent's position after every step, and :meth:`finish` once the
    episode ends.
    """

    def __init__(
        self, success_distance: float = SUCCESS_DISTANCE, *, protocol: str = "habitat"
    ) -> None:
        if not (math.isfinite(success_distance) and success_distance > 0.0):
            raise ValueError(f"success_distance must be positive, got {success_distance}")
        if protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
        self.success_distance = success_distance
        self.protocol = protocol
        self._started = False
        self._last: tuple[float, float] = (0.0, 0.0)
        self._start_distance = math.inf
        self._path_length = 0.0
        self._steps = 0

    def reset(self, start_xy: Sequence[float], dtg_start: float) -> None:
        """Start an episode at world ``start_xy`` (m) with DistanceToGoal ``dtg_start`` (m)."""
        _check_length("dtg_start", dtg_start)
        self._last = (float(start_xy[0]), float(start_xy[1]))
        self._start_distance = float(dtg_start)
        self._path_length = 0.0
        self._steps = 0
        self._started = True

    def update(self, xy: Sequence[float]) -> None:
        """Record the agent's world position (m) after a step."""
        if not self._started:
            raise RuntimeError("EpisodeMeasures.update called before reset")
        x, y = float(xy[0]), float(xy[1])
        self._path_length += math.hypot(x - self._last[0], y - self._last[1])
        self._last = (x, y)
        self._steps += 1

    @property
    def path_length(self) -> float:
        """Metres travelled so far."""
        return self._path_length

    @property
    def steps(self) -> int:
        """Steps recorded so far."""
        return self._steps

    def finish(self, called_stop: bool, dtg: float) -> EpisodeResult:
        """The measures, given whether STOP was called and the final DistanceToGoal (m)."""
        if not self._started:
            raise RuntimeError("EpisodeMeasures.finish called before reset")
        _check_length("dtg", dtg)
        start, path = self._start_distance, self._path_length
        if self.protocol == "semexp":
            success = semexp_success(called_stop, dtg)
            shortest = semexp_start_distance(start)
            score = semexp_spl(success, shortest, path)
        else:
            success = is_success(called_stop, dtg, self.success_distance)
            shortest = start
            score = spl(success, shortest, path)
        return EpisodeResult(
            success=success,
            spl=score,
            soft_spl=soft_spl(dtg, start, path),
            distance_to_goal=float(dtg),
            path_length=path,
            steps=self._steps,
            shortest_path_length=shortest,
            called_stop=bool(called_stop),
            protocol=self.protocol,
        )
