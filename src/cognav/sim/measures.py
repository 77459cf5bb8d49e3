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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

#: Success distance (m) to the nearest view point in habitat-lab's HM3D ObjectNav config.
SUCCESS_DISTANCE = 0.1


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


@dataclass(frozen=True)
class EpisodeResult:
    """The measures of one finished episode.

    Distances in metres; ``distance_to_goal`` and ``shortest_path_length`` are ``inf`` when
    the goal cannot be reached. ``steps`` counts :meth:`EpisodeMeasures.update` calls.
    """

    success: bool
    spl: float
    soft_spl: float
    distance_to_goal: float
    path_length: float
    steps: int
    shortest_path_length: float
    called_stop: bool

    def to_dict(self) -> dict[str, float | int | bool | None]:
        """A JSON-safe dict: non-finite floats become ``None``."""
        out: dict[str, float | int | bool | None] = {}
        for key, value in asdict(self).items():
            if isinstance(value, float) and not math.isfinite(value):
                out[key] = None
            else:
                out[key] = value
        return out


class EpisodeMeasures:
    """Accumulates one episode's path and computes the habitat-lab measures at the end.

    Call :meth:`reset` with the start position and DistanceToGoal there, :meth:`update` with
    the agent's position after every step, and :meth:`finish` once the episode ends.
    """

    def __init__(self, success_distance: float = SUCCESS_DISTANCE) -> None:
        if not (math.isfinite(success_distance) and success_distance > 0.0):
            raise ValueError(f"success_distance must be positive, got {success_distance}")
        self.success_distance = success_distance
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
        success = is_success(called_stop, dtg, self.success_distance)
        return EpisodeResult(
            success=success,
            spl=spl(success, self._start_distance, self._path_length),
            soft_spl=soft_spl(dtg, self._start_distance, self._path_length),
            distance_to_goal=float(dtg),
            path_length=self._path_length,
            steps=self._steps,
            shortest_path_length=self._start_distance,
            called_stop=bool(called_stop),
        )
