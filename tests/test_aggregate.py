"""Summary statistics with confidence intervals, failure rules, the target watch, timings."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from cognav.core.types import Camera, Detection, Observation, Pose
from cognav.eval.aggregate import (
    Estimate,
    bootstrap_interval,
    mean_ci,
    success_ci,
    summarize_suite,
    summarize_variant,
    timing_stats,
    wilson_interval,
)
from cognav.eval.episode import EpisodeRecord, EpisodeRun, episode_timings
from cognav.eval.failures import (
    FAILURE_KINDS,
    FailureRules,
    TargetWatch,
    classify_failure,
    is_stuck,
)


def test_wilson_matches_known_values() -> None:
    lo, hi = wilson_interval(5, 10)  # type: ignore[misc]
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)  # type: ignore[misc]
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)  # type: ignore[misc]
    assert hi == 1.0 and lo == pytest.approx(0.7225, abs=1e-4)
    assert wilson_interval(0, 0) is None
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_wilson_is_scipys_and_stays_in_the_unit_interval() -> None:
    from scipy import stats

    for n in (1, 2, 7, 40):
        for k in range(n + 1):
            ci = wilson_interval(k, n)
            ref = stats.binomtest(k, n).proportion_ci(method="wilson")
            assert ci == pytest.approx((ref.low, ref.high), abs=1e-12)
            assert ci is not None and 0.0 <= ci[0] <= k / n <= ci[1] <= 1.0
    # narrower than Clopper-Pearson (which guarantees >= 95 %) at a handful of episodes
    exact = stats.binomtest(2, 4).proportion_ci(method="exact")
    lo, hi = wilson_interval(2, 4)  # type: ignore[misc]
    assert exact.low < lo and hi < exact.high


def test_success_and_mean_estimates() -> None:
    e = success_ci([True] * 7 + [False] * 3)
    assert e.mean == pytest.approx(0.7) and (e.lo, e.hi) == wilson_interval(7, 10)
    assert success_ci([]) == Estimate(None)
    m = mean_ci([0.0, 1.0, None, math.inf, 0.5], 0.0, 1.0)  # None and inf left out
    assert m.mean == pytest.approx(0.5)
    assert (m.lo, m.hi) == bootstrap_interval([0.0, 1.0, 0.5])
    assert mean_ci([0.0, 0.0, 0.0, 1.0], 0.0, 0.2).hi == 0.2  # clipped to the range
    assert mean_ci([]) == Estimate(None)
    assert m.as_json(3) == {"mean": m.mean, "ci95": [m.lo, m.hi], "n": 3}
    assert Estimate(None).as_json(0) == {"mean": None, "ci95": None, "n": 0}


def test_timing_stats_counts_calls_and_steps() -> None:
    records = [
        {"steps": 10, "timings": {"a": 2.0, "b": 1.0}, "timing_calls": {"a": 4, "b": 0}},
        {"steps": 30, "timings": {"a": 6.0}},  # no call counts: a call is a step
        {"steps": 50},  # no timings at all: not part of the means
    ]
    t = timing_stats(records)
    assert list(t) == ["a", "b"]
    assert t["a"].per_call_s == pytest.approx(8.0 / 34)
    assert t["a"].calls_per_episode == pytest.approx(34 / 2)
    assert t["a"].per_episode_s == pytest.approx(4.0)
    assert t["a"].per_step_s == pytest.approx(8.0 / 40)
    assert t["b"].per_call_s == 0.0 and t["b"].calls_per_episode == 0.0  # never called
    assert t["b"].per_episode_s == pytest.approx(0.5)
    assert timing_stats([{"steps": 3}]) == {}


def test_bootstrap_is_seeded_and_brackets_the_mean() -> None:
    rng = np.random.default_rng(1)
    values = list(rng.random(40))
    a = bootstrap_interval(values)
    assert a == bootstrap_interval(values)  # fixed seed: reproducible
    assert a == bootstrap_interval(values[::-1])  # whatever order the episodes finished in
    assert a is not None and a[0] < float(np.mean(values)) < a[1]
    wide = bootstrap_interval(values[:8])
    assert wide is not None and wide[1] - wide[0] > a[1] - a[0]
    assert bootstrap_interval([]) is None
    assert bootstrap_interval([0.3]) == (0.3, 0.3)
    assert bootstrap_interval([0.5, 0.5, 0.5]) == (0.5, 0.5)


def _line(i: int, **kw: Any) -> dict[str, Any]:
    line: dict[str, Any] = {
        "variant": "v",
        "agent": "cognav",
        "scene": "s",
        "episode_id": f"s-{i}",
        "object_category": "chair" if i % 2 else "bed",
        "success": False,
        "spl": 0.0,
        "soft_spl": 0.1,
        "distance_to_goal": 2.0,
        "steps": 500,
        "path_length": 10.0,
        "collisions": 3,
        "wall_time_s": 5.0,
        "llm_calls": 4,
        "llm_prompt_tokens": 100,
        "llm_completion_tokens": 10,
        "failure": "timeout",
        "timings": {"scene_graph": 2.0, "prompting": 1.0},
        "timing_calls": {"scene_graph": 100, "prompting": 10},
    }
    line.update(kw)
    return line


def test_summarize_variant_counts_ci_categories_failures_and_timings() -> None:
    lines = [
        _line(0, success=True, spl=0.8, soft_spl=0.9, distance_to_goal=0.05, failure=None),
        _line(1, success=True, spl=0.6, soft_spl=0.7, distance_to_goal=0.0, failure=None),
        _line(2, failure="never_detected", distance_to_goal=None),
        _line(3, failure="wrong_object", timings={"scene_graph": 4.0}, timing_calls={}),
    ]
    s = summarize_variant(lines, "cognav")
    assert s["agent"] == "cognav" and s["episodes"] == 4
    assert s["success"]["mean"] == 0.5 and s["success"]["n"] == 4
    lo, hi = s["success"]["ci95"]
    assert (lo, hi) == pytest.approx(wilson_interval(2, 4))  # type: ignore[arg-type]
    assert s["spl"]["mean"] == pytest.approx(0.35)
    assert s["spl"]["ci95"][0] <= 0.35 <= s["spl"]["ci95"][1]
    assert s["distance_to_goal"]["n"] == 3  # the unreachable end is left out
    assert s["distance_to_goal"]["mean"] == pytest.approx((0.05 + 0.0 + 2.0) / 3)
    assert set(s["per_category"]) == {"bed", "chair"}
    assert s["per_category"]["bed"]["episodes"] == 2 and s["per_category"]["bed"]["success"] == 0.5
    assert s["failures"] == {
        "unreachable": 0,
        "wrong_object": 1,
        "stuck": 0,
        "never_detected": 1,
        "timeout": 0,
    }
    assert s["failure_share"]["never_detected"] == 0.5
    assert s["llm_calls"] == 4.0 and s["llm_tokens"] == 110.0
    # scene graph: 10 s in 4 episodes over 300 counted calls, plus 500 for the episode
    # without call counts (a call is a step there)
    assert s["timings"]["scene_graph"] == pytest.approx(10.0 / 800)
    assert s["timing_calls"]["scene_graph"] == pytest.approx(800 / 4)
    assert s["timing_totals"]["scene_graph"] == pytest.approx(10.0 / 4)
    assert s["timing_calls"]["prompting"] == pytest.approx(30 / 4)
    assert s["timings"]["prompting"] == pytest.approx(3.0 / 30)


def test_summarize_suite_orders_variants_and_reads_old_lines() -> None:
    old = _line(0)
    del old["variant"]
    old["agent"] = "fbe"
    lines = [_line(1), old, _line(2, variant="other")]
    s = summarize_suite(lines, {"fbe": "fbe", "v": "cognav", "empty": "random"}, "suite-x")
    assert s["suite"] == "suite-x" and list(s["variants"]) == ["fbe", "v", "empty"]
    assert s["variants"]["fbe"]["episodes"] == 1 and s["variants"]["v"]["episodes"] == 1
    empty = s["variants"]["empty"]
    assert empty["episodes"] == 0 and empty["success"]["mean"] is None
    assert empty["success"]["ci95"] is None


# ------------------------------------------------------------------ failures


def _classify(**kw: Any) -> str | None:
    args: dict[str, Any] = {
        "success": False,
        "called_stop": False,
        "distance_to_goal": 3.0,
        "start_distance_to_goal": 5.0,
        "target_seen": True,
        "path": [(0.1 * i, 0.0) for i in range(501)],
        "collisions": 0,
        "steps": 500,
    }
    args.update(kw)
    return classify_failure(**args)


def test_failure_rules_in_order() -> None:
    assert _classify(success=True) is None
    assert _classify(start_distance_to_goal=None) == "unreachable"
    assert _classify(distance_to_goal=math.inf, called_stop=True) == "unreachable"
    assert _classify(called_stop=True) == "wrong_object"
    assert _classify(called_stop=True, collisions=400) == "wrong_object"
    assert _classify(collisions=200) == "stuck"
    assert _classify(path=[(0.0, 0.0)] * 400 + [(0.004 * i, 0.0) for i in range(101)]) == "stuck"
    assert _classify(target_seen=False) == "never_detected"
    assert _classify(target_seen=False, collisions=200) == "stuck"
    assert _classify() == "timeout"
    assert set(FAILURE_KINDS) == {
        "never_detected",
        "wrong_object",
        "timeout",
        "stuck",
        "unreachable",
    }


def test_is_stuck_thresholds() -> None:
    rules = FailureRules(stuck_min_collisions=20, stuck_collision_share=0.25, stuck_window=10)
    moving = [Pose(0.25 * i, 0.0, 0.0) for i in range(60)]
    assert not is_stuck(moving, collisions=14, steps=59, rules=rules)
    assert is_stuck(moving, collisions=20, steps=59, rules=rules)  # >= 20 and >= 25 % of 59
    assert not is_stuck(moving, collisions=19, steps=40, rules=rules)  # fewer than 20
    still = moving[:40] + [Pose(10.0, 0.1 * (i % 2), 0.0) for i in range(11)]
    assert is_stuck(still, collisions=0, steps=50, rules=rules)
    assert not is_stuck(moving[:5], collisions=0, steps=4, rules=rules)  # shorter than a window
    with pytest.raises(Exception, match="visibility_every"):
        FailureRules(visibility_every=0)


def _obs(step: int, ids: np.ndarray, depth: float = 2.0) -> Observation:
    h, w = ids.shape
    cam = Camera(width=w, height=h)
    return Observation(
        rgb=np.zeros((h, w, 3), np.uint8),
        depth=np.full((h, w), depth, np.float32),
        pose=Pose(0.0, 0.0, 0.0),
        tilt=0.0,
        collided=False,
        step=step,
        camera=cam,
        instance_ids=ids.astype(np.int32),
    )


def test_target_watch_visibility_scales_with_the_image_and_checks_sparsely() -> None:
    ids = np.zeros((120, 160), np.int32)  # 1/16 of 640x480: 500 px -> 31.25 px needed
    ids[:4, :8] = 7  # 32 px of the target
    watch = TargetWatch([7, 9], "chair")
    watch.observe(_obs(3, ids))  # not a checked step
    assert not watch.seen
    watch.observe(_obs(5, ids, depth=0.0))  # out of the camera's range
    assert not watch.seen
    watch.observe(_obs(10, ids))
    assert watch.seen and watch.first_seen_step == 10 and watch.source == "visibility"
    small = np.zeros((120, 160), np.int32)
    small[:3, :8] = 9  # 24 px: too few
    w2 = TargetWatch([9], "chair")
    w2.observe(_obs(0, small))
    assert not w2.seen and w2.visible_pixels(_obs(0, small)) == 24
    w3 = TargetWatch([7], "chair")
    w3.observe(_obs(7, ids), done=True)  # the last frame is always checked
    assert w3.first_seen_step == 7
    other = np.full((120, 160), 3, np.int32)
    w4 = TargetWatch([7], "chair")
    w4.observe(_obs(0, other))
    assert not w4.seen


class _Exposing:
    """An agent that exposes the detections of the observation it last acted on."""

    def __init__(self) -> None:
        self.last_detections: list[Detection] = []


def test_target_watch_uses_exposed_detections_when_there_are_some() -> None:
    ids = np.zeros((60, 80), np.int32)
    ids[10:30, 10:30] = 7  # the target, well visible
    ids[40:50, 40:60] = 3  # another object
    agent = _Exposing()
    watch = TargetWatch([7], "chair", agent=agent)
    watch.observe(_obs(0, ids))
    assert not watch.seen and watch.source == "detections"  # visibility is not used
    wrong = np.zeros_like(ids, dtype=bool)
    wrong[40:50, 40:60] = True
    agent.last_detections = [Detection(wrong, "chair", 0.9)]  # a chair label on object 3
    watch.observe(_obs(1, ids))
    assert not watch.seen
    right = np.zeros_like(ids, dtype=bool)
    right[12:28, 12:28] = True
    agent.last_detections = [Detection(right, "sofa", 0.9), Detection(right, "chair", 0.5)]
    watch.observe(_obs(2, ids))
    assert watch.seen and watch.first_seen_step == 1  # the observation the agent acted on


def _run(steps: int = 100, llm_calls: int = 0, wall: float = 4.0) -> EpisodeRun:
    rec = EpisodeRecord(
        episode_id="e",
        scene="s",
        object_category="chair",
        success=False,
        spl=0.0,
        soft_spl=0.0,
        distance_to_goal=1.0,
        steps=steps,
        wall_time_s=wall,
        path_length=1.0,
        collisions=0,
        called_stop=False,
        agent="cognav",
        seed=0,
        llm_calls=llm_calls,
    )
    return EpisodeRun(rec, [], 2.0, act_s=3.0, sim_s=0.5)


def _trace() -> dict[str, Any]:
    return {
        "decisions": [{}] * 10,
        "timings_s": {"detection": 0.2, "reasoning": 1.5, "planning": 0.7},
        "map_timings": {
            "scene_graph": {"n": 100, "total_s": 0.8},
            "projection": {"n": 100, "total_s": 0.2},
            "landmarks": {"n": 12, "total_s": 0.6},
            "room_types": {"n": 12, "total_s": 0.1},
            "occupancy": {"n": 100, "total_s": 0.3},
            "frontiers": {"n": 100, "total_s": 0.1},
            "total": {"n": 100, "total_s": 2.0},
        },
    }


def test_episode_timings_split_prompting_from_llm_time() -> None:
    secs, calls = episode_timings(_trace(), _run(llm_calls=16), "llm", llm_latency_s=1.2)
    assert secs["scene_graph"] == pytest.approx(1.0) and calls["scene_graph"] == 100
    assert secs["landmark_graph"] == pytest.approx(0.6) and calls["landmark_graph"] == 12
    assert secs["room_type"] == pytest.approx(0.1)
    assert secs["state_reasoning"] == pytest.approx(1.2) and calls["state_reasoning"] == 16
    assert secs["prompting"] == pytest.approx(0.3) and calls["prompting"] == 10
    assert secs["agent"] == 3.0 and secs["sim"] == 0.5 and secs["total"] == 4.0
    assert calls["detection"] == calls["planning"] == calls["total"] == 100
    ev, ev_calls = episode_timings(_trace(), _run(), "evidence", llm_latency_s=0.0)
    assert ev["prompting"] == 0.0 and ev_calls["prompting"] == 0
    assert ev["state_reasoning"] == pytest.approx(1.5) and ev_calls["state_reasoning"] == 10
    bare, bare_calls = episode_timings(None, _run(), "evidence", 0.0)
    assert set(bare) == {"agent", "sim", "total"} and bare_calls["sim"] == 100


def test_flat_summary_is_the_means_of_summarize_variant() -> None:
    from cognav.eval.results import summarize

    lines = [
        _line(0, success=True, spl=0.8, soft_spl=0.9, distance_to_goal=0.05, failure=None),
        _line(1, distance_to_goal=None),
        _line(2),
    ]
    flat, full = summarize(lines, "fbe"), summarize_variant(lines, "fbe")
    assert flat["agent"] == "fbe" and flat["episodes"] == 3
    for key in ("success", "spl", "soft_spl", "distance_to_goal"):
        assert flat[key] == full[key]["mean"]
    assert flat["success"] == pytest.approx(1 / 3)
    assert flat["distance_to_goal"] == pytest.approx(2.05 / 2)
    assert flat["steps"] == 500.0 and flat["llm_tokens"] == 110.0
    assert flat["per_category"] == {
        "bed": {"episodes": 2, "success": 0.5, "spl": pytest.approx(0.4)},
        "chair": {"episodes": 1, "success": 0.0, "spl": 0.0},
    }
