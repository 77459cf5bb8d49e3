"""The planner's fast-marching kernel against scikit-fmm, and its field cache."""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt
import pytest
import skfmm

from cognav.core.frames import GridFrame
from cognav.core.types import Action, BoolArray, Pose
from cognav.planning.fmm_planner import FMMPlanner, _march_kernel, _MarchWork

M = 160
FRAME = GridFrame(x0=-M * 0.05 / 2, y0=-M * 0.05 / 2, resolution=0.05, shape=(M, M))


def skfmm_field(blocked: BoolArray, stop: BoolArray, band: float) -> npt.NDArray[np.float64]:
    """The reference: scikit-fmm's distance (cells) from the stop cells, inf where masked or
    not reached (``band`` 0: no narrow band)."""
    phi = np.ma.MaskedArray(np.ones(blocked.shape), mask=blocked)
    phi[stop] = 0.0
    d = skfmm.distance(phi, dx=1.0, narrow=band) if band else skfmm.distance(phi, dx=1.0)
    return np.asarray(np.ma.filled(np.ma.asarray(d, dtype=np.float64), np.inf))


def random_case(
    rng: np.random.Generator,
) -> tuple[BoolArray, BoolArray, tuple[int, int], float]:
    h, w = (int(v) for v in rng.integers(8, 140, 2))
    seeds = (rng.random((h, w)) < rng.uniform(0.002, 0.05)).astype(np.uint8)
    size = int(rng.integers(1, 7))
    blocked = np.asarray(cv2.dilate(seeds, np.ones((size, size), np.uint8)) > 0)
    ar, ac = int(rng.integers(0, h)), int(rng.integers(0, w))
    blocked[max(ar - 1, 0) : ar + 2, max(ac - 1, 0) : ac + 2] = False
    stop = np.zeros((h, w), dtype=np.bool_)
    r, c = int(rng.integers(0, h)), int(rng.integers(0, w))
    stop[max(r - 2, 0) : r + 3, max(c - 3, 0) : c + 4] = True
    stop &= ~blocked
    if not stop.any():
        stop[ar, ac] = True
    sr, sc = np.nonzero(stop)
    band = 2.0 * float(np.sqrt(((sr - ar) ** 2 + (sc - ac) ** 2).min())) + 20.0
    if rng.random() < 0.3:
        band = 0.0
    return blocked, stop, (ar, ac), band


@pytest.mark.parametrize("seed", range(6))
def test_kernel_is_bit_identical_to_scikit_fmm(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(25):
        blocked, stop, _agent, band = random_case(rng)
        ref = skfmm_field(blocked, stop, band)
        got = _march_kernel(blocked, stop, band, -1, -1, -1)
        assert np.array_equal(ref, got)


def test_reused_scratch_space_gives_the_same_fields() -> None:
    """One scratch space shared by marches on windows of changing size (as the planner's
    field cache does) gives what a fresh one gives, with and without agent and radius."""
    rng = np.random.default_rng(7)
    work = _MarchWork()
    for _ in range(40):
        blocked, stop, (ar, ac), band = random_case(rng)
        for args in ((band, -1, -1, -1), (band, ar, ac, -1), (band, ar, ac, 13)):
            fresh = _march_kernel(blocked, stop, *args)
            shared = _march_kernel(blocked, stop, *args, work)
            assert np.array_equal(fresh, shared)


@pytest.mark.parametrize("seed", range(6))
def test_early_stop_keeps_the_cells_near_the_agent(seed: int) -> None:
    """Narrow band, then everything if the agent is not reached (the planner's rule); with
    the early stop, every cell within the read radius of a reachable agent is the same."""
    rng = np.random.default_rng(100 + seed)
    radius = 13
    for _ in range(25):
        blocked, stop, (ar, ac), band = random_case(rng)
        ref = skfmm_field(blocked, stop, band)
        if not np.isfinite(ref[ar, ac]):
            ref = skfmm_field(blocked, stop, 0.0)
        full = _march_kernel(blocked, stop, band, ar, ac, -1)
        got = _march_kernel(blocked, stop, band, ar, ac, radius)
        near = (
            slice(max(ar - radius, 0), ar + radius + 1),
            slice(max(ac - radius, 0), ac + radius + 1),
        )
        if np.isfinite(ref[ar, ac]):
            assert np.array_equal(ref, full)
            assert np.array_equal(ref[near], got[near])
        else:  # unreachable agent: it stays unreached, nothing else is needed
            assert not np.isfinite(got[ar, ac])
            assert not np.isfinite(full[ar, ac])


@pytest.mark.parametrize("seed", range(4))
def test_a_capped_march_stops_at_the_cap_whether_or_not_it_reached_the_agent(seed: int) -> None:
    """A negative band caps the march (the margin-detour check's use): every value up to
    the cap is the full march's, nothing beyond it is set, also when the agent lies beyond."""
    rng = np.random.default_rng(300 + seed)
    for _ in range(25):
        blocked, stop, (ar, ac), _band = random_case(rng)
        ref = skfmm_field(blocked, stop, 0.0)
        if not np.isfinite(ref[ar, ac]) or ref[ar, ac] < 4.0:
            continue  # an unreachable agent leaves only the stop cells set (tested above)
        for cap in (0.5 * ref[ar, ac], ref[ar, ac] + 3.0):  # the agent beyond, then within
            got = _march_kernel(blocked, stop, -cap, ar, ac, -1)
            within = ref <= cap
            assert np.array_equal(got[within], ref[within])
            # the march ends with the first value past the cap: nothing far beyond is set
            assert np.all(got[np.isfinite(got)] <= cap + 1.5)
            assert np.isfinite(got[ar, ac]) == (ref[ar, ac] <= cap)


def _walls() -> BoolArray:
    obstacle = np.zeros((M, M), dtype=np.bool_)
    obstacle[60:64, 20:120] = True
    obstacle[90:140, 100:104] = True
    return obstacle


def test_cached_plan_equals_a_fresh_plan_after_map_changes() -> None:
    """A planner that reuses fields gives, call for call, what a planner that marches every
    time gives, also when the map changes between calls."""
    obstacle = _walls()
    explored = ~obstacle
    goal = (2.5, 2.0)
    pose = Pose(-2.0, -2.5, 0.3)
    cached = FMMPlanner()
    fresh = FMMPlanner()
    fresh._fields.march = _march_kernel  # type: ignore[method-assign,assignment]
    for k in range(60):
        if k == 15:
            obstacle = obstacle.copy()
            obstacle[30:60, 70:74] = True  # a new wall between the agent and the goal
        if k == 30:
            obstacle = obstacle.copy()
            obstacle[30:60, 70:74] = False
        want = fresh.plan(obstacle, explored, pose, goal, FRAME)
        got = cached.plan(obstacle, explored, pose, goal, FRAME)
        assert got == want
        if got.action is Action.TURN_LEFT:
            pose = pose.rotated(math.radians(30.0))
        elif got.action is Action.TURN_RIGHT:
            pose = pose.rotated(-math.radians(30.0))
        elif got.action is Action.MOVE_FORWARD:
            step = (0.25 * math.cos(pose.yaw), 0.25 * math.sin(pose.yaw))
            pose = Pose(pose.x + step[0], pose.y + step[1], pose.yaw)
        else:
            break
    assert cached._fields.hits > 0  # turning on the spot reused fields


def test_cache_tells_apart_inputs_that_differ() -> None:
    planner = FMMPlanner()
    obstacle = _walls()
    explored = ~obstacle
    pose = Pose(-2.0, -2.5, 0.0)
    a = planner.plan(obstacle, explored, pose, (2.5, 2.0), FRAME)
    b = planner.plan(obstacle, explored, pose, (2.5, 2.0), FRAME)
    assert a == b and planner._fields.hits == 1
    moved = obstacle.copy()
    moved[:, 40:44] = True  # the agent is walled off from the goal now
    moved[0:2, 40:44] = False
    c = planner.plan(moved, ~moved, pose, (2.5, 2.0), FRAME)
    assert planner._fields.hits == 1
    assert c.distance_m > a.distance_m


def test_local_goal_dilation_matches_the_whole_window() -> None:
    """Dilating only around the goal cells gives the whole window's dilation, and every
    set cell lies in the box it reports."""
    from cognav.planning.fmm_planner import _dilate, _dilate_local

    rng = np.random.default_rng(4)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 80, 2))
        mask = np.zeros((h, w), np.bool_)
        k = int(rng.integers(0, 6))
        mask[rng.integers(0, h, k), rng.integers(0, w, k)] = True
        radius = float(rng.choice([0.5, 1.0, 2.5, 5.0, 7.3]))
        got, box = _dilate_local(mask, radius)
        want = _dilate(mask, radius)
        assert np.array_equal(got, want)
        if box is not None:
            inside = np.zeros_like(got)
            inside[box[0] : box[1], box[2] : box[3]] = True
            assert not (got & ~inside).any()
