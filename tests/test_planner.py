"""FMM planner driven in closed loop with the simulator's kinematics on hand-made grids."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cognav.core.errors import CognavError
from cognav.core.frames import GridFrame
from cognav.core.types import Action, BoolArray, Pose
from cognav.planning.fmm_planner import FMMPlanner, PlannerConfig, PlanResult
from cognav.scenes.scene import navigable_from_floor
from cognav.sim.kinematics import step_forward

M = 200
START = Pose(0.0, 0.0, 0.0)
FRAME = GridFrame(x0=-M * 0.05 / 2, y0=-M * 0.05 / 2, resolution=0.05, shape=(M, M))


def rect(mask: BoolArray, x0: float, x1: float, y0: float, y1: float, value: bool = True) -> None:
    r0, c0 = FRAME.to_cell(x0, y0)
    r1, c1 = FRAME.to_cell(x1, y1)
    mask[r0:r1, c0:c1] = value


def empty() -> BoolArray:
    return np.zeros((M, M), dtype=np.bool_)


def drive(
    planner: FMMPlanner,
    navigable: BoolArray,
    obstacle: BoolArray,
    goal: tuple[float, float] | BoolArray,
    pose: Pose = START,
    max_steps: int = 300,
) -> tuple[Pose, list[PlanResult]]:
    """Apply the planner's actions with Habitat-like kinematics until it stops."""
    explored = ~obstacle
    collided = False
    results: list[PlanResult] = []
    for _ in range(max_steps):
        res = planner.plan(obstacle, explored, pose, goal, FRAME, collided)
        results.append(res)
        collided = False
        if res.action is Action.STOP or res.unreachable:
            break
        if res.action is Action.MOVE_FORWARD:
            pose, collided = step_forward(navigable, FRAME, pose, 0.25)
        elif res.action is Action.TURN_LEFT:
            pose = pose.rotated(math.radians(30.0))
        elif res.action is Action.TURN_RIGHT:
            pose = pose.rotated(-math.radians(30.0))
    return pose, results


def l_corridor() -> BoolArray:
    floor = empty()
    rect(floor, -0.5, 4.0, -0.5, 0.5)  # 1 m wide, along +x
    rect(floor, 3.0, 4.0, -0.5, 4.0)  # then along +y
    return floor


def test_l_shaped_corridor_is_followed_to_the_goal() -> None:
    floor = l_corridor()
    nav = navigable_from_floor(floor, empty(), 0.05)
    goal = (3.5, 3.5)
    pose, results = drive(FMMPlanner(), nav, ~floor, goal)
    assert results[-1].action is Action.STOP and results[-1].reached
    assert math.hypot(pose.x - goal[0], pose.y - goal[1]) <= 0.25 + 0.05
    actions = {r.action for r in results}
    assert {Action.MOVE_FORWARD, Action.TURN_LEFT} <= actions
    # About 6.5 m of path: 26 steps forward plus the turns, with little slack.
    assert len(results) < 45
    dists = [r.distance_m for r in results]
    assert dists[0] == pytest.approx(6.0, abs=0.8)
    assert dists[-1] == 0.0


@pytest.mark.parametrize(("clearance", "min_y"), [(False, 2.7), (True, 2.45)])
def test_goal_region_mask(clearance: bool, min_y: float) -> None:
    # The region starts at y = 3: the agent stops within goal_radius (0.25 m) of it, or
    # with goal_clearance within goal_radius beyond the obstacle growth (0.23 m).
    floor = l_corridor()
    nav = navigable_from_floor(floor, empty(), 0.05)
    region = empty()
    rect(region, 3.0, 4.0, 3.0, 4.0)
    planner = FMMPlanner(PlannerConfig(goal_clearance=clearance))
    pose, results = drive(planner, nav, ~floor, region)
    assert results[-1].reached
    assert pose.y > min_y


def test_reached_immediately_and_stop() -> None:
    res = FMMPlanner().plan(empty(), empty(), START, (0.1, 0.0), FRAME)
    assert res.action is Action.STOP and res.reached and res.distance_m == 0.0


def test_collision_changes_the_action() -> None:
    planner = FMMPlanner()
    goal = (3.0, 0.0)
    first = planner.plan(empty(), empty(), START, goal, FRAME)
    assert first.action is Action.MOVE_FORWARD
    # The step collided (an obstacle the map does not show): the planner steers away.
    second = planner.plan(empty(), empty(), START, goal, FRAME, collided=True)
    assert second.action in (Action.TURN_LEFT, Action.TURN_RIGHT)
    cmap = planner.collision_map
    assert cmap is not None and cmap[FRAME.to_cell(0.22, 0.0)]


def blocked_walk(planner: FMMPlanner, calls: int) -> list[PlanResult]:
    """``calls`` plans towards (3, 0) from START where turns work and every forward step
    collides without moving; the results after the first plan."""
    goal = (3.0, 0.0)
    pose = START
    res = planner.plan(empty(), empty(), pose, goal, FRAME)
    out = []
    for _ in range(calls):
        if res.action is Action.TURN_LEFT:
            pose = pose.rotated(math.radians(30.0))
        elif res.action is Action.TURN_RIGHT:
            pose = pose.rotated(-math.radians(30.0))
        res = planner.plan(
            empty(), empty(), pose, goal, FRAME, collided=res.action is Action.MOVE_FORWARD
        )
        out.append(res)
    return out


def test_repeated_collisions_trigger_recovery() -> None:
    assert any(r.recovering for r in blocked_walk(FMMPlanner(), 60))


def test_no_progress_triggers_recovery() -> None:
    planner = FMMPlanner(PlannerConfig(stuck_window=6))
    goal = (3.0, 0.0)
    results = [planner.plan(empty(), empty(), START, goal, FRAME) for _ in range(8)]
    # Forward steps that silently do not move the agent (no collision flag).
    assert results[0].action is Action.MOVE_FORWARD
    assert any(r.recovering for r in results)
    assert results[-1].action is not Action.MOVE_FORWARD or results[-1].recovering


def test_an_agent_in_the_grown_margin_steps_ahead_instead_of_turning_back_and_forth() -> None:
    # A 0.5 m corridor: the margin grown around its walls (agent radius plus safety margin,
    # 0.23 m) leaves only a thin free band along the middle. The agent stands 6 cm off it,
    # facing the goal: the straight step and the steps 30 degrees to either side all cross
    # grown cells, yet the path leads straight ahead.
    floor = empty()
    rect(floor, -1.0, 4.0, -0.25, 0.25)
    nav = navigable_from_floor(floor, empty(), 0.05)
    pose, results = drive(FMMPlanner(), nav, ~floor, (3.5, 0.0), pose=Pose(0.0, 0.06, 0.0))
    assert results[-1].reached and pose.x > 3.2
    actions = [r.action for r in results]
    assert actions[0] is Action.MOVE_FORWARD
    turns = (Action.TURN_LEFT, Action.TURN_RIGHT)
    # no turn undone by the next action (before the change: 4 such turns per 0.25 m step,
    # 66 actions in all)
    assert not any(a in turns and b in turns and a is not b for a, b in itertools.pairwise(actions))
    assert len(results) <= 16


@pytest.mark.parametrize(
    ("y", "yaw_deg", "clear"),
    [(0.0, 0.0, True), (0.17, 0.0, False), (0.0, 90.0, False), (0.0, -90.0, True)],
)
def test_the_step_out_of_the_margin_keeps_the_body_clear(
    y: float, yaw_deg: float, clear: bool
) -> None:
    # A wall whose nearest cell centres lie at y = 0.325: 0.325 m from the agent at y = 0
    # (clear along it, and moving away), 0.155 m at y = 0.17 (inside the agent's radius of
    # 0.18 m), and a step towards it ends 0.075 m from it.
    wall = empty()
    rect(wall, -2.0, 2.0, 0.35, 0.6)
    planner = FMMPlanner()
    pose = Pose(0.0, y, math.radians(yaw_deg))
    planner.plan(wall, ~wall, pose, (1.5, -1.0), FRAME)
    assert planner._body_clear(wall, pose, FRAME) is clear


def test_unmapped_obstacle_is_passed_by_collision_recovery() -> None:
    floor = empty()
    rect(floor, -4.0, 4.0, -4.0, 4.0)
    post = empty()
    rect(post, 1.5, 1.7, -0.4, 0.4)  # in the way, and missing from the agent's map
    nav = navigable_from_floor(floor, post, 0.05)
    goal = (3.0, 0.0)
    pose, results = drive(FMMPlanner(), nav, ~floor, goal, max_steps=200)
    assert results[-1].reached
    assert math.hypot(pose.x - goal[0], pose.y - goal[1]) <= 0.3


def test_enclosed_goal_is_unreachable() -> None:
    obstacle = empty()
    rect(obstacle, 2.0, 3.0, -0.5, 0.5)
    rect(obstacle, 2.2, 2.8, -0.3, 0.3, value=False)  # a closed box with a hollow inside
    res = FMMPlanner().plan(obstacle, ~obstacle, START, (2.5, 0.0), FRAME)
    assert res.unreachable and not res.reached
    assert res.action is not Action.STOP
    assert res.distance_m == math.inf


def test_goal_inside_a_large_obstacle_is_approached() -> None:
    floor = empty()
    rect(floor, -4.0, 4.0, -4.0, 4.0)
    bed = empty()
    rect(bed, 2.0, 4.0, -1.0, 1.0)
    nav = navigable_from_floor(floor, bed, 0.05)
    obstacle = ~floor | bed
    pose, results = drive(FMMPlanner(), nav, obstacle, (3.0, 0.0))
    assert results[-1].reached
    assert 1.4 < pose.x < 2.0 and abs(pose.y) < 0.5


def test_known_only_planning_refuses_unknown_space() -> None:
    explored = empty()
    rect(explored, -1.0, 1.0, -1.0, 1.0)
    cfg = PlannerConfig(unknown_traversable=False)
    res = FMMPlanner(cfg).plan(empty(), explored, START, (3.0, 0.0), FRAME)
    assert res.unreachable
    res = FMMPlanner().plan(empty(), explored, START, (3.0, 0.0), FRAME)
    assert not res.unreachable and res.action is Action.MOVE_FORWARD


def test_reset_forgets_collisions() -> None:
    planner = FMMPlanner()
    planner.plan(empty(), empty(), START, (3.0, 0.0), FRAME)
    planner.plan(empty(), empty(), START, (3.0, 0.0), FRAME, collided=True)
    assert planner.collision_map is not None and planner.collision_map.any()
    planner.reset()
    assert planner.collision_map is None
    assert planner.plan(empty(), empty(), START, (3.0, 0.0), FRAME).action is Action.MOVE_FORWARD


def test_bad_inputs() -> None:
    planner = FMMPlanner()
    with pytest.raises(ValueError, match="outside the map"):
        planner.plan(empty(), empty(), START, (50.0, 0.0), FRAME)
    with pytest.raises(ValueError, match="empty"):
        planner.plan(empty(), empty(), START, empty(), FRAME)
    with pytest.raises(ValueError, match="match the frame"):
        planner.plan(np.zeros((3, 3), bool), empty(), START, (1.0, 0.0), FRAME)
    with pytest.raises(CognavError, match="planner.goal_radius"):
        PlannerConfig(goal_radius=0.0)


def test_a_blocked_agent_is_reported_stalled_once_per_window() -> None:
    # Every forward step collides (an unmapped wall): the recoveries cannot get the agent
    # out of its spot, so after stall_window calls the result says so, then counts again.
    results = blocked_walk(FMMPlanner(PlannerConfig(stall_window=20)), 59)
    stalled_at = [k for k, r in enumerate(results, start=1) if r.stalled]
    assert stalled_at == [19, 39, 59]


def test_a_moving_agent_never_stalls_and_zero_turns_it_off() -> None:
    floor = empty()
    rect(floor, -4.0, 4.0, -4.0, 4.0)
    nav = navigable_from_floor(floor, empty(), 0.05)
    _, results = drive(FMMPlanner(PlannerConfig(stall_window=10)), nav, ~floor, (3.0, 0.0))
    assert results[-1].reached and not any(r.stalled for r in results)
    planner = FMMPlanner(PlannerConfig(stall_window=0))
    results = [planner.plan(empty(), empty(), START, (3.0, 0.0), FRAME) for _ in range(50)]
    assert not any(r.stalled for r in results)


def _circling(planner: FMMPlanner, goal: tuple[float, float], calls: int) -> list[PlanResult]:
    """``calls`` plans towards ``goal`` from poses on a 1 m circle around START (the agent
    moves, but never gets closer to the goal than the circle allows)."""
    out = []
    for k in range(calls):
        a = 2 * math.pi * k / 12
        pose = Pose(START.x + math.cos(a), START.y + math.sin(a), 0.0)
        out.append(planner.plan(empty(), empty(), pose, goal, FRAME))
    return out


def test_an_agent_that_moves_without_getting_closer_is_reported_stalled() -> None:
    # The agent walks a circle (it never stays in a 0.3 m disc, so the spot rule is quiet);
    # its distance to the goal 3 m away never falls 0.5 m below the best: no progress.
    planner = FMMPlanner(PlannerConfig(stall_window=30, progress_window=20))
    stalled_at = [k for k, r in enumerate(_circling(planner, (3.0, 0.0), 61)) if r.stalled]
    assert stalled_at and stalled_at[0] <= 21
    assert all(b - a >= 20 for a, b in zip(stalled_at, stalled_at[1:], strict=False))
    off = FMMPlanner(PlannerConfig(stall_window=30, progress_window=0))
    assert not any(r.stalled for r in _circling(off, (3.0, 0.0), 61))


def test_progress_counts_per_goal_and_an_approach_is_progress() -> None:
    # A new goal (its centre more than progress_reset_m away) starts the count again ...
    planner = FMMPlanner(PlannerConfig(stall_window=0, progress_window=20))
    goals = [(3.0, 0.0), (-3.0, 0.0)]
    results = [
        planner.plan(empty(), empty(), START, goals[(k // 15) % 2], FRAME) for k in range(60)
    ]
    assert not any(r.stalled for r in results)
    # ... and an agent that drives to its goal is never stalled.
    floor = empty()
    rect(floor, -4.0, 4.0, -4.0, 4.0)
    nav = navigable_from_floor(floor, empty(), 0.05)
    planner = FMMPlanner(PlannerConfig(stall_window=0, progress_window=8))
    _, results = drive(planner, nav, ~floor, (3.0, 0.0))
    assert results[-1].reached and not any(r.stalled for r in results)


def _object_behind_a_bar() -> tuple[BoolArray, BoolArray, BoolArray]:
    """A 4 m room with an object (0.3 m square at x 2.0-2.3) and a low bar 0.1 m in front of
    it (x 1.8-1.9, 1 m wide): (navigable, obstacle, object cells)."""
    floor = empty()
    rect(floor, -1.0, 4.0, -2.0, 2.0)
    obj = empty()
    rect(obj, 2.0, 2.3, -0.15, 0.15)
    bar = empty()
    rect(bar, 1.8, 1.9, -0.5, 0.5)
    obstacle = ~floor | obj | bar
    nav = navigable_from_floor(floor & ~obj & ~bar, empty(), 0.05)
    return nav, obstacle, obj


def test_goal_clearance_stops_in_front_of_an_object_whose_near_band_is_blocked() -> None:
    # The bar's growth covers the free band 0.25 m in front of the object: without the
    # clearance rule the only stop cells lie beside and behind it, so the agent walks round
    # the bar; with it the stop region reaches out past the growth and it stops in front.
    nav, obstacle, obj = _object_behind_a_bar()
    plain, res_plain = drive(
        FMMPlanner(PlannerConfig(stall_window=0, goal_clearance=False)), nav, obstacle, obj
    )
    clear, res_clear = drive(
        FMMPlanner(PlannerConfig(stall_window=0, goal_clearance=True)), nav, obstacle, obj
    )
    assert res_plain[-1].reached and res_clear[-1].reached
    assert clear.x < 1.8 and abs(clear.y) < 0.6  # in front of the bar
    assert len(res_clear) < len(res_plain)
    assert plain.x > 1.8 or abs(plain.y) > 0.5  # beside or behind it


def test_goal_clearance_leaves_point_goals_alone() -> None:
    floor = empty()
    rect(floor, -4.0, 4.0, -4.0, 4.0)
    nav = navigable_from_floor(floor, empty(), 0.05)
    a, ra = drive(FMMPlanner(PlannerConfig(goal_clearance=False)), nav, ~floor, (3.0, 0.0))
    b, rb = drive(FMMPlanner(PlannerConfig(goal_clearance=True)), nav, ~floor, (3.0, 0.0))
    assert (a.x, a.y, len(ra)) == (b.x, b.y, len(rb))


def _room_with_marked_doorway(planner: FMMPlanner) -> tuple[BoolArray, tuple[float, float]]:
    """A closed 4 m room whose one doorway (0.8 m, 3 m east of the agent) the planner's
    collision marks close, beyond ``forget_radius``; the goal lies outside, past the door."""
    obstacle = empty()
    rect(obstacle, -1.0, 3.2, -2.0, 2.0)
    rect(obstacle, -0.9, 3.0, -1.9, 1.9, value=False)  # the room's inside
    rect(obstacle, 3.0, 3.2, -0.4, 0.4, value=False)  # the doorway in its east wall
    goal = (4.0, 0.0)
    planner.plan(obstacle, ~obstacle, START, goal, FRAME)  # sets up the collision map
    marks = planner.collision_map
    assert marks is not None
    r0, c0 = FRAME.to_cell(3.0, -0.4)
    r1, c1 = FRAME.to_cell(3.2, 0.4)
    marks[r0:r1, c0:c1] = True  # marks left by earlier bumps close the door
    return obstacle, goal


@pytest.mark.parametrize("forget_all", [True, False])
def test_forget_all_drops_far_collision_marks_that_close_the_only_way(forget_all: bool) -> None:
    planner = FMMPlanner(PlannerConfig(forget_all=forget_all))
    obstacle, goal = _room_with_marked_doorway(planner)
    res = planner.plan(obstacle, ~obstacle, START, goal, FRAME)
    marks = planner.collision_map
    assert marks is not None
    if forget_all:
        assert not res.unreachable and res.distance_m < 6.0
        assert not marks.any()
    else:
        assert res.unreachable
        assert marks.any()  # the far marks stay (only those within forget_radius go)


def _wall_with_narrow_door() -> tuple[BoolArray, BoolArray]:
    """A wall at x = 1 from the bottom of the map to y = 2 with a door of 8 cells at y = 0:
    its two middle rows are 4 cells from the jambs, beyond the agent radius (3.6 cells) but
    within the growth with the safety margin (4.6 cells), so the margin closes it.
    The way round the wall's end is about 5.4 m against 2 m through the door."""
    floor = ~empty()
    wall = empty()
    rect(wall, 1.0, 1.1, -5.0, 2.0)
    rect(wall, 1.0, 1.1, -0.19, 0.21, value=False)  # 8 cells
    return floor & ~wall, wall


@pytest.mark.parametrize(
    ("limit", "through_door"), [(None, False), (1.0, True), (2.0, True), (5.0, False)]
)
def test_margin_detour_drops_the_margin_at_a_door_it_closes(
    limit: float | None, through_door: bool
) -> None:
    floor, wall = _wall_with_narrow_door()
    start = Pose(0.0, 0.0, 0.0)  # in line with the door's navigable rows
    goal = (2.0, 0.0)
    planner = FMMPlanner(PlannerConfig(margin_detour_m=limit))
    res = planner.plan(wall, ~wall, start, goal, FRAME)
    if through_door:
        assert res.distance_m < 2.5
    else:
        assert res.distance_m > 4.5  # round the wall's end
    nav = navigable_from_floor(floor, empty(), 0.05)
    pose, results = drive(FMMPlanner(PlannerConfig(margin_detour_m=limit)), nav, wall, goal)
    assert results[-1].reached
    assert len(results) < 25 if through_door else len(results) > 25


def test_margin_detour_keeps_the_margin_in_open_space() -> None:
    # No door anywhere: the field with the margin is the one used (its distance is what a
    # planner without the option gives).
    obstacle = empty()
    rect(obstacle, 1.0, 1.1, -1.0, 1.0)
    a = FMMPlanner(PlannerConfig(margin_detour_m=1.0)).plan(
        obstacle, ~obstacle, START, (2.0, 0.0), FRAME
    )
    b = FMMPlanner().plan(obstacle, ~obstacle, START, (2.0, 0.0), FRAME)
    c = FMMPlanner(PlannerConfig(safety_margin=0.0)).plan(
        obstacle, ~obstacle, START, (2.0, 0.0), FRAME
    )
    assert a.distance_m == b.distance_m
    assert c.distance_m < b.distance_m  # the margin does lengthen this path, by a little
