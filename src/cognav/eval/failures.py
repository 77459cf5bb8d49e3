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

Beyond the label, every episode gets *diagnostics* (:class:`TargetWatch` and
:func:`search_diagnostics`, written to the results line by
:func:`cognav.eval.episode.execute_episode`): the first step the target was **in view**
(visibility, as above, whatever the agent exposes), the first step it was **correctly
detected** (agents that are :class:`~cognav.agents.base.Detecting`), the first step the
agent's map held a **candidate** on a true target (agents that are
:class:`~cognav.agents.base.Candidating`: a mapped instance labelled with the target whose
centroid lies within :attr:`FailureRules.candidate_radius_m` of a view point of the target
category — approaching it would succeed) and the first step it held a *false* one (farther
from every view point), the steps spent in each cognitive state, the path length walked in
Candidate Verification and Target Confirmation (detours to check candidates), and the
decision **flip-flops**: decisions whose goal returns to one chosen earlier and abandoned for
another in between (goals compared by instance id, else within
:attr:`FailureRules.flip_radius_m` of each other).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Final, Literal

import numpy as np
from pydantic import Field

from cognav.agents.base import Candidating, Detecting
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
    candidate_radius_m: float = Field(default=1.25, ge=0.0)
    flip_radius_m: float = Field(default=1.0, ge=0.0)


class TargetWatch:
    """Follows one episode's observations and notes whether (and from which step) the target
    was seen — correctly detected or visible (module docstring) — and, for the diagnostics,
    the first step it was in view, correctly detected, and a true (or false) candidate on the
    agent's map.

    Call :meth:`observe` with every observation the agent gets (``done`` True for the last
    one) and the world's int32 (H, W) instance buffer of that frame (ground truth, from
    :meth:`cognav.sim.base.GroundTruth.instance_ids`; None where the world has none — then
    the target is never counted as seen); an agent that is
    :class:`~cognav.agents.base.Detecting` is read for its detections after it acted, one
    that is :class:`~cognav.agents.base.Candidating` for its target-labelled instances.

    Args:
        target_ids: instance ids (in the instance buffer) of every instance of the target
            category.
        target: the target category name (the label a correct detection carries).
        agent: the agent (for its optional ``last_detections``), or None.
        rules: thresholds.
        goal_offset: world ``(x, y)`` -> metres to the nearest view point of the target
            category (ground truth; None: candidates are not judged).
    """

    def __init__(
        self,
        target_ids: Collection[int],
        target: str,
        agent: object | None = None,
        rules: FailureRules | None = None,
        goal_offset: Callable[[float, float], float] | None = None,
    ) -> None:
        self.rules = rules or FailureRules()
        self.target = target
        self.agent = agent
        self.goal_offset = goal_offset
        self._ids = np.asarray(sorted(int(i) for i in target_ids), dtype=np.int64)
        self._previous: tuple[Observation, IntArray | None] | None = None
        self.first_seen_step: int | None = None
        #: First checked step with the target in view (visibility rule), whatever the agent.
        self.first_visible_step: int | None = None
        #: First step the agent's detections held a correct target detection (Detecting).
        self.first_detected_step: int | None = None
        #: First step the agent's map held a target-labelled instance on a true target.
        self.first_candidate_step: int | None = None
        #: First step the agent's map held a target-labelled instance far from every target.
        self.first_false_candidate_step: int | None = None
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
        rules = self.rules
        due = observation.step % rules.visibility_every == 0 or done
        if self.first_visible_step is None and due and self.visible(observation, ids):
            self.first_visible_step = observation.step
        if previous is not None:
            self._candidates(previous[0].step)
        if isinstance(self.agent, Detecting):
            self.source = "detections"
            if (
                self.first_detected_step is None
                and previous is not None
                and self._detected(self.agent.last_detections, *previous)
            ):
                self.first_detected_step = previous[0].step
            self.first_seen_step = self.first_detected_step
        else:
            self.first_seen_step = self.first_visible_step

    def _candidates(self, step: int) -> None:
        """Judge the agent's target-labelled instances after it acted on ``step``."""
        if self.goal_offset is None or not isinstance(self.agent, Candidating):
            return
        if self.first_candidate_step is not None and self.first_false_candidate_step is not None:
            return
        for x, y in self.agent.target_candidates():
            true = self.goal_offset(float(x), float(y)) <= self.rules.candidate_radius_m
            if true and self.first_candidate_step is None:
                self.first_candidate_step = step
            if not true and self.first_false_candidate_step is None:
                self.first_false_candidate_step = step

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


@dataclass(frozen=True)
class SearchDiagnostics:
    """Where an episode's steps went (module docstring). ``steps_per_state``: state ->
    steps the agent spent in it (empty for agents without states); ``verify_path_m`` /
    ``confirm_path_m``: metres walked in CV / TC; ``decisions``: decisions taken;
    ``goal_switches``: decisions whose goal differs from the previous one;
    ``flip_flops``: decisions returning to a goal abandoned earlier."""

    steps_per_state: dict[str, int] = field(default_factory=dict)
    verify_path_m: float = 0.0
    confirm_path_m: float = 0.0
    decisions: int = 0
    goal_switches: int = 0
    flip_flops: int = 0

    def as_json(self) -> dict[str, Any]:
        return {
            "steps_per_state": dict(self.steps_per_state),
            "verify_path_m": round(self.verify_path_m, 3),
            "confirm_path_m": round(self.confirm_path_m, 3),
            "decisions": self.decisions,
            "goal_switches": self.goal_switches,
            "flip_flops": self.flip_flops,
        }


def _goal_key(d: Mapping[str, Any]) -> tuple[str, float, float] | None:
    """A decision's goal: ("i", id, 0) for an instance goal, ("p", x, y) for a point."""
    inst = d.get("instance")
    if d.get("goal_is_instance") and inst is not None:
        return ("i", float(inst), 0.0)
    xy = d.get("goal_xy")
    if xy is None or len(xy) < 2:
        return None
    return ("p", float(xy[0]), float(xy[1]))


def _same_goal(a: tuple[str, float, float], b: tuple[str, float, float], radius: float) -> bool:
    if a[0] != b[0]:
        return False
    if a[0] == "i":
        return a[1] == b[1]
    return math.hypot(a[1] - b[1], a[2] - b[2]) <= radius


def search_diagnostics(
    states: Sequence[str] | None,
    decisions: Sequence[Mapping[str, Any]],
    path: Sequence[Pose] | Sequence[tuple[float, float]],
    rules: FailureRules | None = None,
) -> SearchDiagnostics:
    """The :class:`SearchDiagnostics` of one episode from the agent's trace: ``states`` (the
    state after each step; step ``i`` moves the agent from ``path[i]`` to ``path[i + 1]``),
    ``decisions`` (:meth:`cognav.reasoning.policy.Decision.to_dict` dicts, in order) and
    ``path`` (poses or (x, y) metres, the start first)."""
    rules = rules or FailureRules()
    xy = [(p.x, p.y) if isinstance(p, Pose) else (float(p[0]), float(p[1])) for p in path]
    per_state: dict[str, int] = {}
    verify = confirm = 0.0
    for i, st in enumerate(states or ()):
        per_state[st] = per_state.get(st, 0) + 1
        if i + 1 < len(xy) and st in ("CV", "TC"):
            seg = math.hypot(xy[i + 1][0] - xy[i][0], xy[i + 1][1] - xy[i][1])
            if st == "CV":
                verify += seg
            else:
                confirm += seg
    switches = flips = 0
    history: list[tuple[str, float, float]] = []
    for d in decisions:
        key = _goal_key(d)
        if key is None:
            continue
        if history and _same_goal(key, history[-1], rules.flip_radius_m):
            continue
        if history:
            switches += 1
        if any(_same_goal(key, old, rules.flip_radius_m) for old in history[:-1]):
            flips += 1
        history.append(key)
    return SearchDiagnostics(
        steps_per_state=per_state,
        verify_path_m=verify,
        confirm_path_m=confirm,
        decisions=len(decisions),
        goal_switches=switches,
        flip_flops=flips,
    )
