"""The ``oracle``: the one privileged agent. It is handed the world's
:class:`~cognav.sim.base.GroundTruth` explicitly, follows
the geodesic shortest path to the nearest goal view point and stops there.

It validates the world: if the scene, geodesics or kinematics were inconsistent it would
fail to reach the goal or take long detours (a test checks SR 1.0 and SPL >= 0.9).
"""

from __future__ import annotations

import math

from cognav.core.types import Action, EpisodeInfo, Observation, Pose
from cognav.sim.base import GroundTruth
from cognav.sim.geodesic import GoalDistance

#: A move must shorten the geodesic distance by at least this much (metres) to count.
_MIN_PROGRESS = 0.01
#: Moves looked ahead when no single step gets closer (narrow doorways).
_MAX_DEPTH = 3


class OracleAgent:
    """Greedy descent of the simulator's geodesic field with the real kinematics.

    Each step it tries a forward step along every reachable heading (multiples of the turn
    angle from the current one) with the simulator's own no-sliding motion, and picks the
    heading whose step ends nearest the goal (geodesically); ties go to fewer turns. If no
    single step makes progress (a doorway corner), it looks up to three steps ahead. It turns toward
    the chosen heading, or moves when already facing it, and stops inside the success radius.
    """

    def __init__(self, truth: GroundTruth) -> None:
        self.truth = truth
        self._category = ""

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._category = episode_info.object_category

    def act(self, observation: Observation) -> Action:
        goal = self.truth.goal_distance(self._category)
        pose = observation.pose
        here = goal.distance(pose.x, pose.y)
        if here < self.truth.success_distance:
            return Action.STOP
        turns = self._best_turns(pose, goal, here)
        if turns is None:
            return Action.STOP  # nowhere to go that gets closer: give up where we are
        if turns == 0:
            return Action.MOVE_FORWARD
        return Action.TURN_LEFT if turns > 0 else Action.TURN_RIGHT

    def _best_turns(self, pose: Pose, goal: GoalDistance, here: float) -> int | None:
        """Signed number of turns (+ left) toward the best heading, or None if none helps.

        Searches sequences of (turn, forward) moves, one step deep first and up to
        ``_MAX_DEPTH`` when no shorter sequence gets closer; the first turn of the best
        sequence is returned.
        """
        step = self.truth.turn_angle
        half = max(1, round(2 * math.pi / step)) // 2
        turns = range(-half + 1, half + 1)
        # Each node: (pose after its moves, first turn, total turns).
        nodes: list[tuple[Pose, int, int]] = [(pose, 0, 0)]
        for depth in range(_MAX_DEPTH):
            grown: list[tuple[Pose, int, int]] = []
            seen: set[tuple[int, int, int]] = set()
            for p, first, total in nodes:
                for k in turns:
                    q = self.truth.forward(p.rotated(k * step))
                    key = (round(q.x * 100), round(q.y * 100), round(q.yaw * 100))
                    if key in seen:
                        continue
                    seen.add(key)
                    grown.append((q, k if depth == 0 else first, total + abs(k)))
            best = min(
                ((goal.distance(q.x, q.y), total, first) for q, first, total in grown),
                default=None,
            )
            if best is not None and best[0] < here - _MIN_PROGRESS:
                return best[2]
            nodes = grown
        return None
