"""``CogNavAgent``: perception -> cognitive map -> cognitive policy -> FMM planner.

Every step the detector's detections update the cognitive map. Every ``decide_every`` steps,
on arrival at the current goal, when the goal turns out unreachable, and (``policy.react``)
when a target candidate appears, is lost or becomes confirmed, the policy takes a
decision (state + landmark, see :mod:`cognav.reasoning.policy`); the FMM planner turns the
goal into actions. On arrival in the stopping state (Target Confirmation) the agent stops.
The agent keeps a trace of its decisions (states, prompts, answers) for reports.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from cognav.core.config import Config
from cognav.core.geometry import backproject
from cognav.core.types import (
    Action,
    BoolArray,
    ByteArray,
    Detection,
    EpisodeInfo,
    Observation,
    Pose,
    wrap_angle,
)
from cognav.mapping.cognitive_map import CognitiveMap, CognitiveMapConfig
from cognav.mapping.frontiers import Frontier, find_frontiers, near_banned
from cognav.perception.base import Detector
from cognav.planning.fmm_planner import FMMPlanner, PlannerConfig, PlanResult, distance_to_cells
from cognav.reasoning.policy import CognitivePolicy, Decision
from cognav.report.cognitive_map_view import draw_cognitive_map
from cognav.scenes.categories import RESTING_ANY, RESTING_CATEGORIES


class CogNavConfig(Config):
    """``initial_spin``: look around (a full turn) before the first decision;
    ``max_unreachable``: consecutive unreachable plans before a new decision is forced
    (>= 1); ``min_frontier_distance``: the fallback frontier goal (when a decision has no
    goal) is at least this far (m, >= 0); ``stall_stop_m``: when the planner stalls
    (``planner.stall_window``) on the way to a confirmed target, stop if the agent stands
    within this distance (m) of its mapped cells, else give the goal up and decide again;
    ``hold_fallback``: the fallback frontier goal is chosen the way ``fbe`` chooses its
    goals: held until it is reached, stalls or stays unreachable, then banned (frontiers
    within 0.5 m of a banned goal are skipped), and the nearest frontier at any distance
    when none is ``min_frontier_distance`` away. Without it the fallback is re-chosen every
    step, and the failure analysis found agents in small rooms flipping between two
    frontiers, or turning in place beside frontiers nearer than 1 m, for hundreds of steps;
    ``stop_in_view_m``: in the stop state (Target Confirmation), stop as soon as the
    confirmed instance is detected in the current frame and the agent stands within this
    distance (m) of its mapped cells, rather than only in the planner's stop region
    (``planner.goal_radius`` from the obstacle growth around it); 0 turns it off. A
    success needs the agent within 1 m of the object where it can see it (habitat-lab's view
    points), and the planner's region is often walled off by what stands around the object;
    ``fbe`` has the same rule (0.75 m for both since configs/ablation_stop.yaml; CogNav 1.0 m
    since configs/sweep_stop.yaml, where both agents' values were swept: fbe keeps 0.75 m);
    ``face_frontier_m``: on arrival at a Broad or Contextual Search goal, turn towards the
    nearest frontier cluster whose anchor lies within this distance (m) of the agent, at
    most half a turn, before the next decision; 0 turns it off. The failure analysis found
    a bathroom's doorway 0.5 m from a reached Contextual Search goal never looked through:
    the agent had arrived facing the related objects, and landmarks near a reached goal are
    no candidates any more (Beechwood 0002, toilet);
    ``face_confirmed``: in the stop state, an agent within ``stop_in_view_m`` of the
    confirmed instance's mapped cells that does not detect it in the current frame first
    turns towards it, once per spot (again once it stands 0.5 m from where it turned), so
    that ``stop_in_view_m`` can stop it there, rather than follow the planner round the
    furniture to its stop region. The failure analysis found agents 0.9 m from a confirmed
    plant led away on a detour, timing out. On by default since
    configs/ablation_face_confirmed.yaml: on the training houses the same successes, +0.6
    points of SPL with the noisy detector (74.0 / 36.1 against 74.0 / 35.5), the same with
    perfect labels;
    ``frontier_goals``: a Broad Search decision's landmark is still what the policy chose
    and notes as done, but the planner heads for the anchor of the frontier cluster the
    landmark maps to (a cell on the frontier itself, as ``fbe``'s goals are) rather than
    for the landmark's skeleton node, so that the agent arrives at the edge of the unknown
    facing into it. The failure analysis found CogNav reaching skeleton nodes beside the
    doorways of bathrooms and turning away (Klickitat 0001, Lakeville 0002, toilets, perfect
    labels), where ``fbe`` walked into them. On by default since
    configs/ablation_frontier_goals.yaml: on 200 training episodes 66.0 / 28.6 against
    64.0 / 27.9 with the noisy detector (+7 −3 episodes), the same SR with perfect labels
    (80.5, SPL 38.6 against 39.2);
    ``lift_bans``: with ``hold_fallback``, when every frontier lies near a banned goal the
    bans of goals given up (unreachable or stalled, not reached) are lifted and the nearest
    frontier is chosen again, rather than turning in place for the rest of the episode: a
    goal given up from one spot is often reachable from another, or once more of the map is
    known (a goal reached stays banned: choosing it again would reach it again at once).
    The failure analysis found CogNav turning in place for 400 steps beside reachable
    frontiers, all banned (Woodbine 0000, Benevolence 0001);
    ``fallback_frontiers``: when no frontier cluster the map keeps (``map.frontier_min_cells``)
    qualifies as the fallback goal, the nearest cluster of any size is taken, as ``fbe``'s
    ``fallback_frontiers`` does, rather than turning in place with nowhere to go. The failure
    analysis found CogNav turning in place for 463 steps in a room whose only way out the
    map showed as a frontier of a few cells (Newfields 0002, sofa, both detectors), where
    ``fbe`` walked out and found the sofa;
    ``map`` / ``planner``: the cognitive map's and the
    planner's configs (or mappings of their fields).

    Raises:
        ConfigError: naming the field (``cognav.<field>``, nested ones with their dotted
            path, e.g. ``cognav.map.occupancy.size``).
    """

    _section: ClassVar[str] = "cognav"

    initial_spin: bool = True
    max_unreachable: int = Field(default=2, ge=1)
    min_frontier_distance: float = Field(default=1.0, ge=0)
    map: CognitiveMapConfig = Field(default_factory=CognitiveMapConfig)
    planner: PlannerConfig = Field(default_factory=PlannerConfig)
    stall_stop_m: float = Field(default=0.9, ge=0)
    hold_fallback: bool = True
    stop_in_view_m: float = Field(default=1.0, ge=0, allow_inf_nan=False)
    face_frontier_m: float = Field(default=0.0, ge=0, allow_inf_nan=False)
    face_confirmed: bool = True
    frontier_goals: bool = True
    lift_bans: bool = True
    fallback_frontiers: bool = True


class CogNavAgent:
    """The CogNav agent (see the module docstring)."""

    def __init__(
        self,
        detector: Detector,
        policy: CognitivePolicy,
        config: CogNavConfig | None = None,
        seed: int = 0,
        cognitive_map: CognitiveMap | None = None,
        refiner: Any = None,
    ) -> None:
        self.detector = detector
        self.policy = policy
        self.config = config or CogNavConfig()
        self.seed = seed
        self.map = cognitive_map or CognitiveMap(self.config.map)
        #: A VLM refiner (``set_frame(rgb, masks_by_instance_id)``) shown each frame, if any.
        self.refiner = refiner
        self.planner = FMMPlanner(self.config.planner)
        self._target = ""
        self._usage_at_reset: dict[str, int] = {}
        self._decision: Decision | None = None
        self._last_decision_step = -(10**9)
        self._unreachable = 0
        self._spin_left = 0
        self._tilt_left = 0
        self._lost_tilt = 0
        self._face_turns = 0
        self._confirm_face: tuple[int, float, float, int] | None = None
        self._fallback: tuple[float, float] | None = None
        self._frontier_goal: tuple[float, float] | None = None
        self._banned: list[tuple[float, float]] = []
        self._given_up: list[tuple[float, float]] = []  # the banned goals given up
        self._started = False
        self.decisions: list[Decision] = []
        self.states: list[str] = []
        self.timings: dict[str, float] = {"detection": 0.0, "reasoning": 0.0, "planning": 0.0}
        self._last_detections: list[Detection] = []

    @property
    def last_detections(self) -> Sequence[Detection]:
        """The detector's output for the frame the agent last acted on (read-only)."""
        return tuple(self._last_detections)

    def target_candidates(self) -> list[tuple[float, float]]:
        """World (x, y) of the mapped instances labelled with the target (for the failure
        analysis; the policy's own candidate is the best of them)."""
        if not self._started:
            return []
        return [
            (float(i.centroid[0]), float(i.centroid[1]))
            for i in self.map.instances_of(self._target)
        ]

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._target = episode_info.object_category
        self._usage_at_reset = _log_totals(self.policy.client)
        self.detector.reset(self.seed ^ zlib.crc32(episode_info.episode_id.encode()))
        self.policy.reset()
        self.planner.reset()
        self._decision = None
        self._last_decision_step = -(10**9)
        self._unreachable = 0
        turns = round(360 / self.config.planner.turn_angle)
        self._spin_left = turns if self.config.initial_spin else 0
        search = self.policy.config.search
        self._tilt_left = search.tilt_targets.get(self._target, 0) if search.look_tilt else 0
        self._lost_tilt = 0
        self._face_turns = 0
        self._confirm_face = None
        self._fallback = None
        self._frontier_goal = None
        self._banned = []
        self._given_up = []
        self._started = False
        self.decisions = []
        self.states = []
        self.timings = {"detection": 0.0, "reasoning": 0.0, "planning": 0.0}
        self._last_detections = []

    # ------------------------------------------------------------------ step
    def act(self, observation: Observation) -> Action:
        if not self._started:
            self.map.reset(observation.pose)
            self._started = True
        t0 = time.perf_counter()
        detections = self.detector.detect(observation)
        self.timings["detection"] += time.perf_counter() - t0
        self._last_detections = list(detections)
        if self.policy.config.search.glimpse:
            self._note_glimpses(observation, detections)
        if self.refiner is not None:
            self.refiner.set_frame(
                observation.rgb, self._masks_by_instance(observation, detections)
            )
        watch = (self._target,) if self.policy.config.refute_looks > 0 else ()
        pc = self.policy.config
        beneath: frozenset[str] | tuple[str, ...] = (
            (self._target,) if pc.hanging_share > 0 and self._target in RESTING_CATEGORIES else ()
        )
        if pc.hanging_share > 0 and pc.context_hanging:
            beneath = RESTING_ANY

        self.map.update(observation, detections, watch, beneath)
        action = self._act(observation)
        self.states.append(self.policy.state)
        return action

    def _act(self, obs: Observation) -> Action:
        if self._spin_left > 0:
            self._spin_left -= 1
            return Action.TURN_LEFT
        if self._tilt_left != 0:  # a low or high target: tilt the camera once, then search
            up = self._tilt_left > 0
            self._tilt_left += -1 if up else 1
            return Action.LOOK_UP if up else Action.LOOK_DOWN
        step = obs.step
        due = step - self._last_decision_step >= self.policy.config.decide_every
        if not due and self._decision is not None and self.policy.config.react:
            due = self.policy.evidence_changed(self.map, self._target)
        if self._decision is None or due:
            self._decide(step)
        for _ in range(3):  # arrival or a dead goal triggers a fresh decision at once
            decision = self._decision
            assert decision is not None
            goal = self._goal(decision)
            fallback = goal is None
            if goal is None:
                goal = self._fallback_goal(obs)
            if goal is None:
                if self.policy.config.search.look_down_when_lost and self._lost_tilt == 0:
                    # a level camera never sees the floor within ~1.4 m: look down so that
                    # the map frees it and frontiers appear, then turn around
                    self._lost_tilt = 1
                    return Action.LOOK_DOWN
                return Action.TURN_LEFT  # nothing mapped to go to: look around
            if self._lost_tilt > 0:  # somewhere to go again: the camera back up first
                self._lost_tilt = 0
                return Action.LOOK_UP
            stop_goal = decision.state == self.policy.config.stop_state
            if stop_goal and decision.goal_is_instance and self._in_view_and_near(obs, decision):
                return Action.STOP
            if stop_goal and decision.goal_is_instance:
                turn = self._face_confirmed(obs.pose, decision)
                if turn is not None:
                    return turn
            res = self._plan(obs, goal)
            if res.reached:
                if stop_goal and decision.goal_is_instance:
                    return Action.STOP
                turn = self._face_candidate(obs.pose, decision) or self._face_frontier(
                    obs.pose, decision
                )
                if turn is not None:
                    return turn
                self._drop_fallback(fallback)
                self.policy.goal_done(decision)  # so that it is not chosen again at once
                self._decide(step)
                continue
            if res.stalled:  # the planner cannot get closer: settle or choose again
                if stop_goal and self._near_instance(obs.pose, decision.instance):
                    return Action.STOP
                self._drop_fallback(fallback, reached=False)
                self.policy.goal_done(decision, reached=False)
                self._decide(step)
                continue
            if res.unreachable:
                self._unreachable += 1
                if self._unreachable >= self.config.max_unreachable:
                    self._unreachable = 0
                    self._drop_fallback(fallback, reached=False)
                    self.policy.goal_done(decision, reached=False)
                    self._decide(step)
                    continue
            else:
                self._unreachable = 0
            return res.action
        return Action.TURN_LEFT

    def _fallback_goal(self, obs: Observation) -> tuple[float, float] | None:
        """The frontier goal of a decision without one (``hold_fallback``: the held one)."""
        if not self.config.hold_fallback:
            return self._nearest_frontier(obs.pose)
        if self._fallback is None:
            self._fallback = self._nearest_frontier(obs.pose)
        return self._fallback

    def _drop_fallback(self, used: bool, reached: bool = True) -> None:
        """Ban the held fallback goal after it was reached or (``reached`` False) given up
        (``hold_fallback``); only bans of goals given up can be lifted (``lift_bans``)."""
        if used and self._fallback is not None:
            self._banned.append(self._fallback)
            if not reached:
                self._given_up.append(self._fallback)
            self._fallback = None

    def _decide(self, step: int) -> None:
        graph = self.map.landmarks
        if graph is None or graph.built_step != self.map.step:
            self.map.rebuild_landmarks()  # decide on a fresh landmark graph (once per step)
        t0 = time.perf_counter()
        decision = self.policy.decide(self.map, self._target, step)
        self.timings["reasoning"] += time.perf_counter() - t0
        self._decision = decision
        self._frontier_goal = self._frontier_anchor(decision)
        self._face_turns = 0  # face_frontier_m: each decision's arrival has its own half turn
        self._last_decision_step = step
        self.decisions.append(decision)

    def _note_glimpses(self, obs: Observation, detections: Sequence[Detection]) -> None:
        """``policy.search.glimpse``: the best weak target detection of this frame (scored
        from ``glimpse_score`` up to the map's ``min_score``), as the median of its points."""
        lo = self.policy.config.search.glimpse_score
        hi = self.config.map.instances.min_score
        for det in detections:  # highest score first
            if det.label != self._target or not lo <= det.score < hi:
                continue
            pts = backproject(obs.depth, obs.camera, obs.pose, obs.tilt, mask=det.mask, stride=4)
            if len(pts) == 0:
                continue
            x, y = float(np.median(pts[:, 0])), float(np.median(pts[:, 1]))
            self.policy.note_glimpse((x, y), float(det.score))
            return

    def _in_view_and_near(self, obs: Observation, decision: Decision) -> bool:
        """``stop_in_view_m``: whether the decision's instance got a detection of the target
        in this frame and the agent stands within ``stop_in_view_m`` of its mapped cells."""
        limit = self.config.stop_in_view_m
        if limit <= 0.0 or decision.instance is None:
            return False
        inst = self.map.instance(decision.instance)
        if inst is None or not inst.sightings:
            return False
        now = self.map.step
        seen = False
        for s in reversed(inst.sightings):  # sorted by step: only this step's are looked at
            if s.step != now:
                break
            if s.label == self._target:
                seen = True
                break
        if not seen:
            return False
        cells = self.map.instance_footprint(decision.instance)
        if cells is None or len(cells[0]) == 0:
            return False
        near = distance_to_cells(cells[0], cells[1], self.map.frame, obs.pose.x, obs.pose.y)
        return near <= limit

    def _face_candidate(self, pose: Pose, decision: Decision) -> Action | None:
        """``policy.search.side_views``: on arrival at a Candidate Verification point goal,
        the turn towards the candidate's centroid while it lies more than half a turn off
        the heading; None once it is faced (or for any other decision)."""
        if (
            self.policy.config.search.side_views <= 0
            or decision.state != "CV"
            or decision.goal_is_instance
            or decision.instance is None
        ):
            return None
        inst = self.map.instance(decision.instance)
        if inst is None:
            return None
        bearing = math.atan2(float(inst.centroid[1]) - pose.y, float(inst.centroid[0]) - pose.x)
        err = wrap_angle(bearing - pose.yaw)
        if abs(err) <= math.radians(self.config.planner.turn_angle) / 2.0:
            return None
        return Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT

    def _face_frontier(self, pose: Pose, decision: Decision) -> Action | None:
        """``face_frontier_m``: on arrival at a BS or CS point goal, the turn towards the
        nearest frontier cluster anchored within ``face_frontier_m`` while it lies more than
        half a turn off the heading, at most half a full turn in all; None once faced,
        without such a frontier, or for any other decision."""
        limit = self.config.face_frontier_m
        if limit <= 0.0 or decision.state not in ("BS", "CS") or decision.goal_is_instance:
            return None
        turn = math.radians(self.config.planner.turn_angle)
        if self._face_turns >= round(math.pi / turn):
            return None
        near = [
            (math.hypot(f.anchor[0] - pose.x, f.anchor[1] - pose.y), f.id, f)
            for f in self.map.frontiers()
        ]
        near = [t for t in near if t[0] <= limit]
        if not near:
            return None
        f = min(near, key=lambda t: (t[0], t[1]))[2]
        bearing = math.atan2(f.centroid[1] - pose.y, f.centroid[0] - pose.x)
        err = wrap_angle(bearing - pose.yaw)
        if abs(err) <= turn / 2.0:
            return None
        self._face_turns += 1
        return Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT

    def _face_confirmed(self, pose: Pose, decision: Decision) -> Action | None:
        """``face_confirmed``: the turn towards the stop state's instance while the agent
        stands within ``stop_in_view_m`` of its cells and it lies more than half a turn off
        the heading; None when farther, once faced or after a full turn at this spot (until
        it stands 0.5 m from there), or off.
        (Called only when the instance is not detected in this frame near enough to stop.)"""
        limit = self.config.stop_in_view_m
        iid = decision.instance
        if not self.config.face_confirmed or limit <= 0.0 or iid is None:
            return None
        inst = self.map.instance(iid)
        cells = self.map.instance_footprint(iid)
        if inst is None or cells is None or len(cells[0]) == 0:
            return None
        near = distance_to_cells(cells[0], cells[1], self.map.frame, pose.x, pose.y)
        if near > limit:
            return None
        turn = math.radians(self.config.planner.turn_angle)
        spot = self._confirm_face
        if spot is None or spot[0] != iid or math.hypot(pose.x - spot[1], pose.y - spot[2]) > 0.5:
            spot = (iid, pose.x, pose.y, 0)
        if spot[3] >= round(2 * math.pi / turn):
            self._confirm_face = spot
            return None
        bearing = math.atan2(float(inst.centroid[1]) - pose.y, float(inst.centroid[0]) - pose.x)
        err = wrap_angle(bearing - pose.yaw)
        if abs(err) <= turn / 2.0:  # faced: not again at this spot (no back-and-forth)
            self._confirm_face = (iid, spot[1], spot[2], round(2 * math.pi / turn))
            return None
        self._confirm_face = (iid, spot[1], spot[2], spot[3] + 1)
        return Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT

    def _near_instance(self, pose: Pose, instance: int | None) -> bool:
        """Whether ``pose`` is within ``stall_stop_m`` of the instance's mapped cells."""
        cells = None if instance is None else self.map.instance_footprint(instance)
        if cells is None:
            return False
        near = distance_to_cells(cells[0], cells[1], self.map.frame, pose.x, pose.y)
        return near <= self.config.stall_stop_m

    def _frontier_anchor(self, d: Decision) -> tuple[float, float] | None:
        """``frontier_goals``: the anchor (world x, y in m) of the frontier cluster that a
        Broad Search decision's landmark maps to in the graph it was chosen on; None for
        other decisions, a landmark without a frontier, or when off."""
        graph = self.map.landmarks
        if (
            not self.config.frontier_goals
            or d.state != "BS"
            or d.goal_is_instance
            or d.landmark is None
            or graph is None
            or d.landmark not in graph
        ):
            return None
        fid = graph.node(d.landmark).frontier_id
        clusters = self.map.landmark_frontiers()
        if fid is None or not 0 <= fid < len(clusters):
            return None
        ax, ay = clusters[fid].anchor
        return (float(ax), float(ay))

    def _goal(self, d: Decision) -> tuple[float, float] | BoolArray | None:
        if d is self._decision and self._frontier_goal is not None:
            return self._frontier_goal
        if d.goal_is_instance and d.instance is not None:
            cells = self.map.instance_footprint(d.instance)
            if cells is not None and len(cells[0]):
                mask = np.zeros(self.map.frame.shape, dtype=np.bool_)
                mask[cells[0], cells[1]] = True
                return mask
        return d.goal_xy

    def _masks_by_instance(
        self, obs: Observation, detections: Sequence[Detection]
    ) -> dict[int, BoolArray]:
        """Each detection's mask keyed by the mapped instance its pixels land on (majority of
        the occupancy map's instance layer under a sample of its back-projected pixels), so a
        VLM can be shown Set-of-Mark marks of instances it is asked about."""
        if self.map.step < 0 or not detections:
            return {}
        occ = self.map.occupancy
        out: dict[int, BoolArray] = {}
        for det in detections:
            pts = backproject(obs.depth, obs.camera, obs.pose, obs.tilt, mask=det.mask, stride=4)
            if len(pts) == 0:
                continue
            rows, cols = occ.frame.world_to_cells(pts[:, 0], pts[:, 1])
            m = occ.frame.shape
            ok = (rows >= 0) & (rows < m[0]) & (cols >= 0) & (cols < m[1])
            ids = occ.instance_ids[rows[ok], cols[ok]]
            ids = ids[ids > 0]
            if len(ids):
                iid = int(np.bincount(ids).argmax())
                out[iid] = out[iid] | det.mask if iid in out else det.mask
        return out

    def _nearest_frontier(self, pose: Pose) -> tuple[float, float] | None:
        """Fallback goal when the decision has none: the nearest frontier at least
        ``min_frontier_distance`` away (the unseen ring around a level camera is skipped);
        with ``hold_fallback`` none near a banned goal, and the nearest one at any distance
        when none is that far; with ``lift_bans`` too, when every frontier is near a banned
        goal, the bans of goals given up (not of goals reached) are cleared first; with
        ``fallback_frontiers``, when the map's clusters give no goal, the same choice among
        the clusters of any size."""
        best = self._nearest_of(self.map.frontiers(), pose)
        if best is None and self.config.fallback_frontiers:
            occ = self.map.occupancy
            small = find_frontiers(
                occ.explored, occ.obstacle, occ.frame, occ.crop_box(1), min_size_cells=1
            )
            best = self._nearest_of(small, pose)
        return best

    def _nearest_of(self, frontiers: Sequence[Frontier], pose: Pose) -> tuple[float, float] | None:
        """:meth:`_nearest_frontier`'s choice among ``frontiers`` (bans lifted as it says)."""
        hold = self.config.hold_fallback
        lift = hold and self.config.lift_bans and bool(self._given_up) and bool(frontiers)
        if lift and all(near_banned(fr.anchor, self._banned) for fr in frontiers):
            self._banned = [b for b in self._banned if b not in self._given_up]
            self._given_up = []
        best: tuple[float, tuple[float, float]] | None = None
        near: tuple[float, tuple[float, float]] | None = None
        for fr in frontiers:
            ax, ay = fr.anchor
            if hold and near_banned(fr.anchor, self._banned):
                continue
            d = math.hypot(ax - pose.x, ay - pose.y)
            if d >= self.config.min_frontier_distance and (best is None or d < best[0]):
                best = (d, fr.anchor)
            if near is None or d < near[0]:
                near = (d, fr.anchor)
        if best is None and hold:
            best = near
        return None if best is None else best[1]

    def _plan(self, obs: Observation, goal: tuple[float, float] | BoolArray) -> PlanResult:
        t0 = time.perf_counter()
        occ = self.map.occupancy
        res = self.planner.plan(occ.obstacle, occ.explored, obs.pose, goal, occ.frame, obs.collided)
        self.timings["planning"] += time.perf_counter() - t0
        return res

    # ------------------------------------------------------------------ goal
    @property
    def goal_waypoint(self) -> tuple[float, float] | None:
        """The world ``(x, y)`` the planner is currently heading for, read-only: the decided
        point (``frontier_goals``: its frontier's anchor), the centroid of the approached
        instance's mapped cells, or the fallback frontier when the decision has no goal; None
        before the first decision (the initial look-around) or when nothing is mapped to go
        to."""
        d = self._decision
        if d is None:
            return None
        if self._frontier_goal is not None:
            return self._frontier_goal
        if d.goal_is_instance and d.instance is not None:
            cells = self.map.instance_footprint(d.instance)
            if cells is not None and len(cells[0]):
                x, y = self.map.frame.to_world(float(np.mean(cells[0])), float(np.mean(cells[1])))
                return (float(x), float(y))
        if d.goal_xy is not None:
            return (float(d.goal_xy[0]), float(d.goal_xy[1]))
        if self.config.hold_fallback and self._fallback is not None:
            return self._fallback
        best = self._nearest_frontier(self.map.agent_pose)
        return None if best is None else (float(best[0]), float(best[1]))

    # ----------------------------------------------------------------- usage
    def llm_usage(self) -> dict[str, int]:
        """LLM calls and tokens spent since :meth:`reset` (zeros for the evidence engine)."""
        now = _log_totals(self.policy.client)
        return {k: now[k] - self._usage_at_reset.get(k, 0) for k in now}

    def llm_latency_s(self) -> float:
        """Seconds the policy's client has waited for answers since it was built."""
        return float(_log_summary(self.policy.client).get("latency_s", 0.0))

    # -------------------------------------------------------------- pictures
    def map_picture(self, path: Sequence[Pose], target_px: int = 480) -> ByteArray:
        """The cognitive map (world y up) with the target's instances and ``path``."""
        return draw_cognitive_map(
            self.map, target=self._target, path=list(path), max_scale=2, target_px=target_px
        )

    def decision_steps(self) -> list[int]:
        """Steps at which the policy decided, in order."""
        return [d.step for d in self.decisions]

    # ----------------------------------------------------------------- trace
    def trace(self) -> dict[str, Any]:
        """States per step, decisions (with prompts and answers) and component timings."""
        return {
            "target": self._target,
            "states": list(self.states),
            "decisions": [d.to_dict() for d in self.decisions],
            "timings_s": dict(self.timings),
            "map_timings": self.map.timing_summary(),
        }


def _log_summary(client: Any) -> dict[str, Any]:
    """The summary of a client's call log (empty without a client or a log)."""
    log = getattr(client, "log", None)
    return dict(log.summary()) if log is not None and hasattr(log, "summary") else {}


def _log_totals(client: Any) -> dict[str, int]:
    """``llm_calls``, ``llm_prompt_tokens``, ``llm_completion_tokens`` of a client's call log."""
    summary = _log_summary(client)
    return {
        "llm_calls": int(summary.get("calls", 0)),
        "llm_prompt_tokens": int(summary.get("prompt_tokens", 0)),
        "llm_completion_tokens": int(summary.get("completion_tokens", 0)),
    }
