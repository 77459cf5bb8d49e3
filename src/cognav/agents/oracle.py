"""The ``oracle``: the one privileged agent. It is handed the simulator explicitly, follows
the geodesic shortest path to the nearest goal view point and stops there.

It validates the world: if the scene, geodesics or kinematics were inconsistent it would
fail to reach the goal or take long detours (a test checks SR 1.0 and SPL >= 0.9).
"""

from __future__ import annotations

import math

from cognav.core.types import Action, EpisodeInfo, Observation, Pose
from cognav.sim.env import Simulator
from cognav.sim.geodesic import GoalDistance
from cognav.sim.kinematics import step_forward

#: A move must shorten the geodesic distance by at least this much (metres) to count.
_MIN_PROGRESS = 0.01


class OracleAgent:
    """Greedy descent of the simulator's geodesic field with the real kinematics.

    Each step it tries a forward step along every reachable heading (multiples of the turn
    angle from the current one) with the simulator's own no-sliding motion, and picks the
    heading whose step ends nearest the goal (geodesically); ties go to fewer turns. If no
    single step makes progress (a doorway corner), it looks two steps ahead. It turns toward
    the chosen heading, or moves when already facing it, and stops inside the success radius.
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self._category = ""

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._category = episode_info.object_category

    def act(self, observation: Observation) -> Action:
        goal = self.sim.goal_distance(self._category)
        pose = observation.pose
        here = goal.distance(pose.x, pose.y)
        if here < self.sim.config.success_distance:
            return Action.STOP
        turns = self._best_turns(pose, goal, here)
        if turns is None:
            return Action.STOP  # nowhere to go that gets closer: give up where we are
        if turns == 0:
            return Action.MOVE_FORWARD
        return Action.TURN_LEFT if turns > 0 else Action.TURN_RIGHT

    def _best_turns(self, pose: Pose, goal: GoalDistance, here: float) -> int | None:
        """Signed number of turns (+ left) to the best heading, or None if none helps."""
        cfg = self.sim.config
        step = math.radians(cfg.turn_angle)
        n = max(1, round(2 * math.pi / step))
        half = n // 2
        candidates = list(range(-half + 1, half + 1))
        best: tuple[float, int, int] | None = None
        for k in candidates:
            d = self._after_step(pose.rotated(k * step), goal)
            key = (d, abs(k), k)
            if d < here - _MIN_PROGRESS and (best is None or key < best):
                best = key
        if best is not None:
            return best[2]
        for k in candidates:  # two-step lookahead
            first = self._moved(pose.rotated(k * step))
            for j in candidates:
                d = self._after_step(first.rotated(j * step), goal)
                key = (d, abs(k) + abs(j), k)
                if d < here - _MIN_PROGRESS and (best is None or key < best):
                    best = key
        return None if best is None else best[2]

    def _moved(self, pose: Pose) -> Pose:
        scene = self.sim.scene
        moved, _ = step_forward(scene.navigable, scene.frame, pose, self.sim.config.forward_step)
        return moved

    def _after_step(self, pose: Pose, goal: GoalDistance) -> float:
        moved = self._moved(pose)
        return goal.distance(moved.x, moved.y)

