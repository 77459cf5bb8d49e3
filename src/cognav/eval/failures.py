"""Why an episode failed: one label per failed episode, from what happened in it.

The labels (the paper's failure breakdown, "target never detected" against "target
inaccessible", refined), checked in this order — the first rule that holds wins:

1. ``unreachable`` — the goal cannot be reached: DistanceToGoal is undefined (no geodesic
   path to any view point of the target category) at the start or where the agent ended.
2. ``wrong_object`` — the agent called STOP but not within the success distance of a view
   point of the target category (a false stop: at a wrong object, a confused or
   hallucinated detection, or near the target but not close enough).
3. ``stuck`` — the step budget ran out while the agent was stuck: at least
   :attr:`FailureRules.stuck_collision_share` of its steps (and at least
   :attr:`FailureRules.stuck_min_collisions` steps) collided, or during its last
   :attr:`FailureRules.stuck_window` steps it never got more than
   :attr:`FailureRules.stuck_radius_m` metres from where that window started.
4. ``never_detected`` — the step budget ran out and the target was never *seen*
   (definition below): an exploration or perception failure.
5. ``timeout`` — the step budget ran out although the target had been seen at some point:
   the agent did not get to it, or did not trust it enough to stop.

"The target was seen" (:class:`TargetWatch`): when the agent exposes its latest detections
(an attribute ``last_detections``: the :class:`~cognav.core.types.Detection` list of the
observation it last acted on), the target is seen when a detection labelled with the target
category lies mostly (more than half of its mask's pixels) on an instance of that category
— a *correct* detection. Agents that expose nothing (``CogNavAgent`` and ``FBEAgent`` keep
their detections to themselves) are judged by visibility instead: in a checked frame (every
:attr:`FailureRules.visibility_every`-th step, and the last one) at least
:attr:`FailureRules.visible_pixels` pixels (for a 640x480 image; scaled with the image
area) belong to an instance of the target category and have a depth inside the camera's
range. At 500 such pixels the simulated detector finds a near object in about a quarter of
the frames, so a target visible that long is one the detector had a fair chance to report.
The observation's own instance buffer is read: nothing is rendered again.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from typing import Any, ClassVar, Final, Literal

import numpy as np
from pydantic import Field

from cognav.agents.base import Detecting
from cognav.core.config import Config
from cognav.core.types import Detection, IntArray, Observation, Pose

FailureKind = Literal["never_detected", "wrong_object", "timeout", "stuck", "unreachable"]

#: Every failure label, in the order the rules are tried (see the module docstring).
FAILURE_KINDS: Final[tuple[FailureKind, ...]] = (
    "unreachable",
    "wrong_object",
    "stuck",
    "never_detected",
    "timeout",
)

#: The image area the pixel thresholds refer to (640x480).
REFERENCE_PIXELS: Final = 640 * 480


class FailureRules(Config):
    """Thresholds of the failure rules (module docstring). Lengths in metres.

    Raises:
        ConfigError: a value out of range, naming ``failures.<field>``.
    """

    _section: ClassVar[str] = "failures"

    visibility_every: int = Field(default=5, ge=1)
    visible_pixels: float = Field(default=500.0, gt=0.0)
    stuck_collision_share: float = Field(default=0.25, gt=0.0, le=1.0)
    stuck_min_collisions: int = Field(default=20, ge=0)
    stuck_window: int = Field(default=100, ge=2)
    stuck_radius_m: float = Field(default=0.5, ge=0.0)


class TargetWatch:
    """Follows one episode's observations and notes whether (and from which step) the target
    was seen — correctly detected or visible (module docstring).

    Call :meth:`observe` with every observation the agent gets (``done`` True for the last
    one) and the world's int32 (H, W) instance buffer of that frame (ground truth, from
    :meth:`cognav.sim.base.GroundTruth.instance_ids`; None where the world has none — then
    the target is never counted as seen); an agent that is
    :class:`~cognav.agents.base.Detecting` is read for its detections after it acted.

    Args:
        target_ids: instance ids (in the instance buffer) of every instance of the target
            category.
        target: the target category name (the label a correct detection carries).
        agent: the agent (for its optional ``last_detections``), or None.
        rules: thresholds.
    """

    def __init__(
        self,
        target_ids: Collection[int],
        target: str,
        agent: object | None = None,
        rules: FailureRules | None = None,
    ) -> None:
        self.rules = rules or FailureRules()
        self.target = target
        self.agent = agent
        self._ids = np.asarray(sorted(int(i) for i in target_ids), dtype=np.int64)
        self._previous: tuple[Observation, IntArray | None] | None = None
        self.first_seen_step: int | None = None
        #: "detections" when the agent exposes them, else "visibility".
        self.source: Literal["detections", "visibility"] = "visibility"

    @property
    def seen(self) -> bool:
        return self.first_seen_step is not None

    def observe(
        self, observation: Observation, done: bool = False, ids: IntArray | None = None
    ) -> None:
        """Note one observation (after the agent acted on the previous one) and its instance
        buffer ``ids`` (default: ``observation.instance_ids``, for hand-made frames)."""
        if ids is None:
            ids = observation.instance_ids
        previous, self._previous = self._previous, (observation, ids)
        if self.seen:
            return
        if isinstance(self.agent, Detecting):
            self.source = "detections"
            if previous is not None and self._detected(self.agent.last_detections, *previous):
                self.first_seen_step = previous[0].step
            return
        rules = self.rules
        due = observation.step % rules.visibility_every == 0 or done
        if due and self.visible(observation, ids):
            self.first_seen_step = observation.step

    def visible_pixels(self, observation: Observation, ids: IntArray | None = None) -> int:
        """Pixels of target instances with an in-range depth (0 without an id buffer)."""
        if ids is None:
            ids = observation.instance_ids
        if ids is None or self._ids.size == 0:
            return 0
        mask = np.isin(ids, self._ids)
        if observation.depth.shape == ids.shape:
            mask &= observation.depth > 0.0  # depth is 0 outside the camera's range
        return int(np.count_nonzero(mask))

    def visible(self, observation: Observation, ids: IntArray | None = None) -> bool:
        """Whether at least the (area-scaled) threshold of target pixels is in view."""
        if ids is None:
            ids = observation.instance_ids
        if ids is None:
            return False
        need = max(1.0, self.rules.visible_pixels * ids.size / REFERENCE_PIXELS)
        return self.visible_pixels(observation, ids) >= need

    def _detected(
        self, detections: Sequence[Any], observation: Observation, ids: IntArray | None
    ) -> bool:
        if ids is None:
            return False
        for det in detections:
            if not isinstance(det, Detection) or det.label != self.target:
                continue
            if det.mask.shape != ids.shape:
                continue
            hits = ids[det.mask]
            if hits.size and 2 * int(np.count_nonzero(np.isin(hits, self._ids))) > hits.size:
                return True
        return False


def is_stuck(
    path: Sequence[Pose] | Sequence[tuple[float, float]],
    collisions: int,
    steps: int,
    rules: FailureRules | None = None,
) -> bool:
    """The ``stuck`` rule: many collisions, or no progress over the last window of steps.

    ``path``: the agent's positions, one per step plus the start (poses or (x, y) metres).
    """
    rules = rules or FailureRules()
    if steps > 0 and collisions >= max(
        rules.stuck_min_collisions, rules.stuck_collision_share * steps
    ):
        return True
    if len(path) < rules.stuck_window + 1:
        return False
    xy = np.asarray(
        [(p.x, p.y) if isinstance(p, Pose) else (float(p[0]), float(p[1])) for p in path],
        dtype=np.float64,
    )
    window = xy[-(rules.stuck_window + 1) :]
    reach = float(np.max(np.hypot(window[:, 0] - window[0, 0], window[:, 1] - window[0, 1])))
    return reach <= rules.stuck_radius_m


def classify_failure(
    *,
    success: bool,
    called_stop: bool,
    distance_to_goal: float | None,
    start_distance_to_goal: float | None,
    target_seen: bool,
    path: Sequence[Pose] | Sequence[tuple[float, float]],
    collisions: int,
    steps: int,
    rules: FailureRules | None = None,
) -> FailureKind | None:
    """The failure label of an episode (None for a success); the rules are in the module
    docstring. Distances in metres, None (or inf/NaN) where the goal is unreachable."""
    if success:
        return None

    def undefined(d: float | None) -> bool:
        return d is None or not math.isfinite(d)

    if undefined(start_distance_to_goal) or undefined(distance_to_goal):
        return "unreachable"
    if called_stop:
        return "wrong_object"
    if is_stuck(path, collisions, steps, rules):
        return "stuck"
    if not target_seen:
        return "never_detected"
    return "timeout"
