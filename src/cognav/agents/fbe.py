"""The ``fbe`` baseline: frontier-based exploration, then approach the first detection.

This is the classic two-state process of SemExp/L3MVN-style modular agents that CogNav
improves on: *explore* (go to the nearest frontier of the occupancy map) until the detector
reports the target category, then *approach* (plan to the detected object's map cells) and
stop on arrival. It trusts the first detection — with a noisy detector it makes real false
stops, which is the failure mode CogNav's verification states address.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from pydantic import Field, field_validator

from cognav.core.config import Config
from cognav.core.geometry import backproject
from cognav.core.types import Action, ByteArray, Detection, EpisodeInfo, Observation, Pose
from cognav.mapping.frontiers import Frontier, cluster_frontiers, frontier_cells, near_banned
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap
from cognav.mapping.support import HANGING_SHARE, beneath_share
from cognav.perception.base import Detector
from cognav.planning.fmm_planner import FMMPlanner, PlannerConfig, PlanResult, distance_to_cells
from cognav.scenes.categories import RESTING_CATEGORIES

#: fbe's planner ``safety_margin`` (m) and ``margin_detour_m`` (m, None: off): the winners
#: of configs/sweep_margin_detour19.yaml on 200 training episodes (session 19; session 13's
#: configs/sweep_margin.yaml had chosen no margin on 50).
FBE_SAFETY_MARGIN = 0.05
FBE_MARGIN_DETOUR_M: float | None = None


class FBEConfig(Config):
    """``score_threshold``: detections of the target below it are ignored (in [0, 1]; the
    default 0.95 won configs/sweep_faces26.yaml on the 200 training episodes, in the world
    whose walls stand an agent radius beyond the floor (session 26): SR 70.5 % against
    66.0 % at 0.8, 68.5 % at 0.85 and 66.5 % at 0.9, SemExp's own, which had won
    configs/sweep_fbe_hanging21.yaml before (66.5 % against 64.5 % at 0.8, 62.0 % at 0.85
    and 66.0 % at 0.95); 0.8 had won the sweep after the detector's calibration step E,
    configs/sweep_noisy2.yaml, on 50 episodes);
    ``min_frontier_distance``: frontiers nearer than this (m, >= 0) are skipped (the unseen
    ring around a level camera); ``min_frontier_cells``: smaller frontier clusters are
    dropped (>= 1; 20 won the sweep of configs/sweep_fbe_search.yaml: SR 60 % against 58 %
    at 10, 42-54 % at 5, 30 and 40; with ``fallback_frontiers`` 10 won again,
    configs/sweep_fbe_fallback.yaml: 60.0 / 28.8 against 60.0 / 25.3); ``initial_spin``:
    turn a full circle first to map the surroundings;
    ``max_goal_failures``: unreachable plans before a frontier goal is abandoned (>= 1);
    ``stall_stop_m``: when the planner stalls (``planner.stall_window``) while approaching
    the detection, stop if the agent stands within this distance (m) of its cells, else
    give the detection up; a stalled frontier goal is abandoned;
    ``stop_in_view_m``: while approaching, stop as soon as a target detection at or above
    ``score_threshold`` is in the current frame and the agent stands within this distance
    (m) of the approached detection's cells, rather than only in the planner's stop region;
    0 turns it off (CogNav has the same rule; 0.75 m for both since configs/ablation_stop.yaml,
    and fbe kept it when configs/sweep_stop.yaml swept both agents: CogNav took 1.0 m);
    ``fallback_frontiers``: when no frontier cluster of ``min_frontier_cells`` qualifies,
    go to the nearest smaller one (then to the nearest at any distance) rather than turn
    in place: with a level camera the floor within about 1.4 m stays unseen, and after the
    first look-around its frontiers can be all small pieces (session 11 found fbe at 20
    cells turning in place from step 12 to 500; on, it gained or tied at every threshold
    and frontier size of configs/sweep_fbe_fallback.yaml);
    ``lift_bans``: when every frontier lies near a banned goal, the bans of goals given up
    (stalled or unreachable, not reached) are lifted and the nearest frontier is chosen
    again, rather than turning in place for the rest of the episode (CogNav has the same
    rule, ``cognav.lift_bans``);
    ``reject_hanging``: a detection of a target that rests on the floor or on furniture
    (:data:`~cognav.scenes.categories.RESTING_CATEGORIES`) is ignored when the surface it
    lies on goes on straight down beneath it (:func:`~cognav.mapping.support.beneath_share`
    at least :data:`~cognav.mapping.support.HANGING_SHARE`): a patch of wall, not an
    object; the same judgement CogNav's ``policy.hanging_share`` weighs, here per frame
    (fbe keeps no instances); on since configs/sweep_fbe_hanging21.yaml (at 0.8: +10 −0 on
    the 200 training episodes, at 0.9: +11 −1);
    ``turn_m_per_rad``: a frontier's distance counts that many metres more per radian the
    agent turns from its heading to face its anchor (0: off), as CogNav's Broad Search may
    count the turn to a landmark (``policy.search.turn_m_per_rad``); fbe measures its
    distances in a straight line, so the turn is the straight line's too. A turn on the
    spot takes a step, as a step forward does: 0.48 is one 30° turn's worth of 0.25 m
    steps. On since configs/sweep_fbe_turn24.yaml and configs/sweep_fbe_turn24b.yaml (200
    training episodes at 0.9: 66.5 % SR without it, 69.5 % at 0.24, 71.5 % at 0.48,
    67.0 % at 0.96; at 0.48, 65.0 % at 0.8 and 70.0 % at 0.95);
    ``occupancy`` / ``planner``: the map's and the planner's configs (or mappings of their
    fields). fbe's planner has its own defaults for ``safety_margin`` and
    ``margin_detour_m`` (:data:`FBE_SAFETY_MARGIN`, :data:`FBE_MARGIN_DETOUR_M`, also when a
    mapping sets other planner fields): on the 200 training episodes of
    configs/sweep_margin_detour19.yaml a 0.05 m margin without the detour rule won (59.5 %
    SR against 55.5 % with no margin, 58.5 % and 56.0 % with the rule at 1 m and 2 m),
    where CogNav's planner won with the rule at 2 m (the planner's default). Session 13's
    configs/sweep_margin.yaml had chosen no margin for fbe on 50 episodes (62.0 % against
    60.0 % at 0.05). Measured again in session 26's world (configs/sweep_faces26.yaml and
    configs/sweep_faces26b.yaml): at 0.9 no margin 66.5 %, the margin 66.5 %, the margin
    with the 2 m rule 69.5 %; at 0.95 the margin 70.5 %, with the rule 69.5 %; at 0.85
    68.5 % and 68.0 %: the margin without the rule stays.

    Raises:
        ConfigError: naming the field (``fbe.<field>``, nested ones with their dotted path).
    """

    _section: ClassVar[str] = "fbe"

    score_threshold: float = Field(default=0.95, ge=0, le=1)
    min_frontier_distance: float = Field(default=1.0, ge=0)
    min_frontier_cells: int = Field(default=10, ge=1)
    initial_spin: bool = True
    max_goal_failures: int = Field(default=3, ge=1)
    stall_stop_m: float = Field(default=0.9, ge=0)
    stop_in_view_m: float = Field(default=0.75, ge=0, allow_inf_nan=False)
    fallback_frontiers: bool = True
    lift_bans: bool = True
    reject_hanging: bool = True
    turn_m_per_rad: float = Field(default=0.48, ge=0, allow_inf_nan=False)
    occupancy: OccupancyConfig = Field(default_factory=OccupancyConfig)
    planner: PlannerConfig = Field(
        default_factory=lambda: PlannerConfig(
            safety_margin=FBE_SAFETY_MARGIN, margin_detour_m=FBE_MARGIN_DETOUR_M
        )
    )

    @field_validator("planner", mode="before")
    @classmethod
    def _fbe_margin(cls, v: Any) -> Any:
        """A planner mapping without ``safety_margin`` or ``margin_detour_m`` gets fbe's."""
        if isinstance(v, Mapping):
            return {
                "safety_margin": FBE_SAFETY_MARGIN,
                "margin_detour_m": FBE_MARGIN_DETOUR_M,
                **v,
            }
        return v


class FBEAgent:
    """Frontier exploration + approach-first-detection (see the module docstring)."""

    def __init__(self, detector: Detector, config: FBEConfig | None = None, seed: int = 0) -> None:
        self.detector = detector
        self.config = config or FBEConfig()
        self.seed = seed
        self.map = OccupancyMap(self.config.occupancy)
        self.planner = FMMPlanner(self.config.planner)
        self._target = ""
        self._goal_cells: np.ndarray | None = None  # (M, M) bool: the detected target
        self._frontier_goal: tuple[float, float] | None = None
        self._banned: list[tuple[float, float]] = []
        self._given_up: list[tuple[float, float]] = []  # the banned goals given up
        self._failures = 0
        self._spin_left = 0
        self._started = False
        self.state = "explore"
        self._last_detections: list[Detection] = []
        self._goal_xy: tuple[float, float] | None = None

    @property
    def last_detections(self) -> Sequence[Detection]:
        """The detector's output for the frame the agent last acted on (empty while it
        approaches a detection: it runs no detector then)."""
        return tuple(self._last_detections)

    def target_candidates(self) -> list[tuple[float, float]]:
        """World (x, y) of the detection it approaches (the centroid of its map cells)."""
        return [] if self._goal_xy is None or self._goal_cells is None else [self._goal_xy]

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._target = episode_info.object_category
        self.detector.reset(self.seed ^ zlib.crc32(episode_info.episode_id.encode()))
        self.planner.reset()
        self._goal_cells = None
        self._frontier_goal = None
        self._banned = []
        self._given_up = []
        self._failures = 0
        self._spin_left = (
            round(360 / self.config.planner.turn_angle) if self.config.initial_spin else 0
        )
        self._started = False
        self.state = "explore"
        self._last_detections = []
        self._goal_xy = None

    # ------------------------------------------------------------------ step
    def act(self, observation: Observation) -> Action:
        if not self._started:
            self.map.reset(observation.pose)
            self._started = True
        self.map.update(observation)
        self._last_detections = []
        if self._goal_cells is None:
            self._last_detections = self.detector.detect(observation)
            hit = self._first_target_detection(self._last_detections, observation)
            if hit is not None:
                self._goal_cells = hit
                rows, cols = np.nonzero(hit)
                x, y = self.map.frame.to_world(float(np.mean(rows)), float(np.mean(cols)))
                self._goal_xy = (float(x), float(y))
                self.state = "approach"
        if self._goal_cells is not None and self._in_view_and_near(observation):
            return Action.STOP
        if self._goal_cells is not None:
            res = self._plan(observation, self._goal_cells)
            if res.reached:
                return Action.STOP
            if res.stalled:  # the planner cannot get closer: stop if close enough
                pose = observation.pose
                rows, cols = np.nonzero(self._goal_cells)
                near = distance_to_cells(rows, cols, self.map.frame, pose.x, pose.y)
                if near <= self.config.stall_stop_m:
                    return Action.STOP
            elif not res.unreachable:
                return res.action
            self._goal_cells = None  # cannot get there: forget it and keep exploring
            self.state = "explore"
        if self._spin_left > 0:
            self._spin_left -= 1
            return Action.TURN_LEFT
        return self._explore(observation)

    def _in_view_and_near(self, obs: Observation) -> bool:
        """``stop_in_view_m``: whether a target detection at or above ``score_threshold`` is in
        this frame and the agent stands within ``stop_in_view_m`` of the approached cells."""
        limit = self.config.stop_in_view_m
        if limit <= 0.0 or self._goal_cells is None:
            return False
        if not self._last_detections:
            self._last_detections = self.detector.detect(obs)
        if not any(self._usable(d, obs) for d in self._last_detections):
            return False
        rows, cols = np.nonzero(self._goal_cells)
        return distance_to_cells(rows, cols, self.map.frame, obs.pose.x, obs.pose.y) <= limit

    def map_picture(self, path: Sequence[Pose], target_px: int = 480) -> ByteArray:
        """The occupancy map around the explored area, world y up (``path`` and
        ``target_px`` are not drawn on it: the picture is the map's own)."""
        return np.ascontiguousarray(np.flipud(self.map.visualize(self.map.crop_box())))

    def decision_steps(self) -> None:
        """None: frontier exploration takes no decisions (its map is drawn on a schedule)."""
        return None

    def _plan(self, obs: Observation, goal: tuple[float, float] | np.ndarray) -> PlanResult:
        return self.planner.plan(
            self.map.obstacle, self.map.explored, obs.pose, goal, self.map.frame, obs.collided
        )

    def _usable(self, det: Detection, obs: Observation) -> bool:
        """Whether ``det`` is a detection of the target to act on: at or above
        ``score_threshold`` and (``reject_hanging``) not hanging on a surface."""
        if det.label != self._target or det.score < self.config.score_threshold:
            return False
        if not self.config.reject_hanging or self._target not in RESTING_CATEGORIES:
            return True
        share = beneath_share(det.mask, obs.depth, obs.camera, obs.pose, obs.tilt)
        return share is None or share < HANGING_SHARE

    def _first_target_detection(
        self, detections: list[Detection], obs: Observation
    ) -> np.ndarray | None:
        """Map cells of the best-scoring target detection in this frame, if any."""
        for det in detections:  # sorted by score, highest first
            if not self._usable(det, obs):
                continue
            pts = backproject(obs.depth, obs.camera, obs.pose, obs.tilt, mask=det.mask, stride=2)
            if len(pts) == 0:
                continue
            rows, cols = self.map.frame.world_to_cells(pts[:, 0], pts[:, 1])
            m = self.map.frame.shape
            ok = (rows >= 0) & (rows < m[0]) & (cols >= 0) & (cols < m[1])
            if not ok.any():
                continue
            cells = np.zeros(m, dtype=np.bool_)
            cells[rows[ok], cols[ok]] = True
            return cells
        return None

    # ------------------------------------------------------------- explore
    def _explore(self, obs: Observation) -> Action:
        for _ in range(3):
            if self._frontier_goal is None:
                self._frontier_goal = self._nearest_frontier(obs)
                self._failures = 0
            if self._frontier_goal is None:
                return Action.TURN_LEFT  # nothing left to explore: look around
            res = self._plan(obs, self._frontier_goal)
            if res.reached or res.stalled:
                self._banned.append(self._frontier_goal)
                if not res.reached:
                    self._given_up.append(self._frontier_goal)
                self._frontier_goal = None
                continue
            if res.unreachable:
                self._failures += 1
                if self._failures >= self.config.max_goal_failures:
                    self._banned.append(self._frontier_goal)
                    self._given_up.append(self._frontier_goal)
                    self._frontier_goal = None
                    continue
            return res.action
        return Action.TURN_LEFT

    def _nearest_frontier(self, obs: Observation) -> tuple[float, float] | None:
        """The anchor of the nearest frontier cluster of at least ``min_frontier_cells``, at
        least ``min_frontier_distance`` away and not near a banned goal; with
        ``fallback_frontiers``, when there is none, the nearest such cluster of any size,
        then the nearest one at any distance; with ``lift_bans``, when every cluster is near
        a banned goal, the bans of goals given up (stalled or unreachable, not reached) are
        cleared first. None when no frontier qualifies."""
        m = self.map
        cfg = self.config
        mask = frontier_cells(m.explored, m.obstacle, bounds=m.crop_box(1))
        smallest = 1 if cfg.fallback_frontiers else cfg.min_frontier_cells
        clusters: list[Frontier] = cluster_frontiers(mask, m.frame, min_size_cells=smallest)
        lift = cfg.lift_bans and bool(self._given_up) and bool(clusters)
        if lift and all(near_banned(fr.anchor, self._banned) for fr in clusters):
            self._banned = [b for b in self._banned if b not in self._given_up]
            self._given_up = []
        pose = obs.pose

        def turn(xy: tuple[float, float]) -> float:  # radians to face it
            if cfg.turn_m_per_rad <= 0.0:
                return 0.0
            bearing = math.atan2(xy[1] - pose.y, xy[0] - pose.x)
            return abs(math.remainder(bearing - pose.yaw, 2.0 * math.pi))

        open_ = [
            (math.hypot(fr.anchor[0] - pose.x, fr.anchor[1] - pose.y), fr.size, fr.anchor)
            for fr in clusters
            if not near_banned(fr.anchor, self._banned)
        ]
        tiers = [(cfg.min_frontier_cells, cfg.min_frontier_distance)]
        if cfg.fallback_frontiers:
            tiers += [(1, cfg.min_frontier_distance), (1, 0.0)]
        for min_cells, min_dist in tiers:
            ok = [
                (d + cfg.turn_m_per_rad * turn(xy), xy)
                for d, size, xy in open_
                if size >= min_cells and d >= min_dist
            ]
            if ok:
                return min(ok, key=lambda t: t[0])[1]
        return None
