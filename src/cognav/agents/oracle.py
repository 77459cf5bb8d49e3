"""The ``oracle``: the one privileged agent. It is handed the simulator explicitly, follows
the geodesic shortest path to the nearest goal view point and stops there.

It validates the world: if the scene, geodesics or kinematics were inconsistent it would
fail to reach the goal or take long detours (a test checks SR 1.0 and SPL >= 0.9).
"""

from __future__ import annotations

import math

import numpy as np

from cognav.core.frames import GridFrame
from cognav.core.types import Action, BoolArray, EpisodeInfo, Observation, wrap_angle
from cognav.sim.env import Simulator

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class OracleAgent:
    """Shortest-path follower on the simulator's geodesic field.

    Each step it traces the steepest descent of the distance field from its cell for up to
    ``lookahead`` metres, aims at the farthest point of that trace that it can see in a
    straight navigable line, turns if the heading error exceeds half a turn, else moves.
    """

    def __init__(self, sim: Simulator, lookahead: float = 1.0) -> None:
        self.sim = sim
        self.lookahead = lookahead
        self._category = ""

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._category = episode_info.object_category

    def act(self, observation: Observation) -> Action:
        goal = self.sim.goal_distance(self._category)
        pose = observation.pose
        cfg = self.sim.config
        if goal.distance(pose.x, pose.y) < cfg.success_distance:
            return Action.STOP
        target = self._waypoint(pose.x, pose.y)
        if target is None:
            return Action.STOP
        desired = math.atan2(target[1] - pose.y, target[0] - pose.x)
        err = wrap_angle(desired - pose.yaw)
        half_turn = math.radians(cfg.turn_angle) / 2.0
        if err > half_turn:
            return Action.TURN_LEFT
        if err < -half_turn:
            return Action.TURN_RIGHT
        return Action.MOVE_FORWARD

    def _waypoint(self, x: float, y: float) -> tuple[float, float] | None:
        """The farthest visible point on the steepest-descent trace, in world metres."""
        scene = self.sim.scene
        frame = scene.frame
        field = self.sim.goal_distance(self._category).field
        row, col = frame.to_cell(x, y)
        if not frame.inside(row, col) or not np.isfinite(field[row, col]):
            return None
        trace: list[tuple[int, int]] = []
        r, c = row, col
        for _ in range(int(self.lookahead / frame.resolution)):
            best = (float(field[r, c]), r, c)
            for dr, dc in _NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if frame.inside(rr, cc) and field[rr, cc] < best[0]:
                    best = (float(field[rr, cc]), rr, cc)
            if (best[1], best[2]) == (r, c):
                break
            r, c = best[1], best[2]
            trace.append((r, c))
        if not trace:
            return frame.to_world(row, col)
        for r, c in reversed(trace):
            tx, ty = frame.to_world(r, c)
            if _line_navigable(scene.navigable, frame, x, y, tx, ty):
                return tx, ty
        return frame.to_world(*trace[0])


def _line_navigable(
    navigable: BoolArray, frame: GridFrame, x0: float, y0: float, x1: float, y1: float
) -> bool:
    """Whether the straight segment between two world points stays on navigable cells."""
    n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (frame.resolution / 2.0)))
    for i in range(n + 1):
        t = i / n
        r, c = frame.to_cell(x0 + t * (x1 - x0), y0 + t * (y1 - y0))
        if not frame.inside(r, c) or not navigable[r, c]:
            return False
    return True
