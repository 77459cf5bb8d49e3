"""habitat-lab ObjectNav measures: Success, SPL, SoftSPL, DistanceToGoal bookkeeping."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cognav.sim.measures import (
    SEMEXP_OBJECT_BOUNDARY,
    SUCCESS_DISTANCE,
    EpisodeMeasures,
    is_success,
    semexp_spl,
    semexp_start_distance,
    semexp_success,
    soft_spl,
    spl,
)

INF = math.inf


def test_success_is_stop_and_strictly_within_distance() -> None:
    assert SUCCESS_DISTANCE == 0.1
    assert is_success(True, 0.0)
    assert is_success(True, 0.0999)
    assert not is_success(True, 0.1)  # habitat-lab uses a strict "<"
    assert not is_success(False, 0.0)  # no STOP, no success
    assert not is_success(True, INF)
    assert is_success(True, 0.4, success_distance=0.5)


def test_spl_hand_cases() -> None:
    assert spl(True, 5.0, 10.0) == pytest.approx(0.5)
    assert spl(True, 5.0, 5.0) == 1.0
    assert spl(False, 5.0, 5.0) == 0.0
    # A path "shorter" than the shortest (grid discretisation) is clamped by the max.
    assert spl(True, 5.0, 4.0) == 1.0
    # Started on a view point: 1 if it never moved, 0 if it wandered and came back.
    assert spl(True, 0.0, 0.0) == 1.0
    assert spl(True, 0.0, 2.0) == 0.0
    assert spl(True, INF, 3.0) == 0.0
    with pytest.raises(ValueError):
        spl(True, -1.0, 1.0)
    with pytest.raises(ValueError):
        spl(True, 1.0, math.nan)


def test_soft_spl_hand_cases() -> None:
    # Habitat: max(0, 1 - d / d0) * d0 / max(d0, p)
    assert soft_spl(1.0, 4.0, 8.0) == pytest.approx(0.75 * 0.5)
    assert soft_spl(0.0, 4.0, 4.0) == 1.0
    assert soft_spl(2.0, 4.0, 1.0) == pytest.approx(0.5)  # p < d0 is clamped
    assert soft_spl(6.0, 4.0, 3.0) == 0.0  # further away than at the start
    assert soft_spl(0.0, 0.0, 0.0) == 1.0
    assert soft_spl(0.5, 0.0, 0.0) == 0.0
    assert soft_spl(0.0, 0.0, 1.0) == 0.0
    assert soft_spl(INF, 4.0, 1.0) == 0.0
    assert soft_spl(1.0, INF, 1.0) == 0.0
    with pytest.raises(ValueError):
        soft_spl(-0.1, 1.0, 1.0)


@given(
    st.booleans(),
    st.floats(0.0, 50.0),
    st.floats(0.0, 50.0),
    st.floats(0.0, 100.0),
)
def test_measures_are_in_unit_range(stop: bool, d: float, d0: float, p: float) -> None:
    s = is_success(stop, d)
    value = spl(s, d0, p)
    soft = soft_spl(d, d0, p)
    assert 0.0 <= value <= 1.0
    assert 0.0 <= soft <= 1.0
    if not s:
        assert value == 0.0
    else:
        assert soft <= value + 1e-12  # progress <= 1 scales the same efficiency


def test_episode_measures_accumulates_path() -> None:
    m = EpisodeMeasures()
    m.reset((0.0, 0.0), 2.0)
    for xy in [(0.25, 0.0), (0.5, 0.0), (0.5, 0.0), (0.5, 0.25), (0.5, 0.5)]:
        m.update(xy)
    assert m.steps == 5
    assert m.path_length == pytest.approx(1.0)
    res = m.finish(True, 0.05)
    assert res.success and res.called_stop
    assert res.spl == 1.0  # 1 m travelled against a 2 m shortest path: clamped
    assert res.soft_spl == pytest.approx(1.0 - 0.05 / 2.0)
    assert res.path_length == pytest.approx(1.0)
    assert res.shortest_path_length == 2.0 and res.distance_to_goal == 0.05
    assert res.steps == 5


def test_episode_measures_failure_and_json() -> None:
    m = EpisodeMeasures()
    m.reset((1.0, 1.0), 3.0)
    m.update((4.0, 5.0))  # 5 m
    res = m.finish(False, 1.5)
    assert not res.success and res.spl == 0.0
    assert res.soft_spl == pytest.approx(0.5 * 3.0 / 5.0)
    # Reset starts over.
    m.reset((0.0, 0.0), INF)
    m.update((1.0, 0.0))
    res = m.finish(True, INF)
    assert not res.success and res.spl == 0.0 and res.soft_spl == 0.0
    assert math.isinf(res.distance_to_goal)
    d = res.to_dict()
    assert d["distance_to_goal"] is None and d["shortest_path_length"] is None
    assert d["path_length"] == 1.0 and d["steps"] == 1 and d["success"] is False
    json.dumps(d, allow_nan=False)


def test_episode_measures_misuse() -> None:
    m = EpisodeMeasures()
    with pytest.raises(RuntimeError):
        m.update((0.0, 0.0))
    with pytest.raises(RuntimeError):
        m.finish(True, 0.0)
    with pytest.raises(ValueError):
        EpisodeMeasures(success_distance=0.0)
    m.reset((0.0, 0.0), 1.0)
    with pytest.raises(ValueError):
        m.finish(True, -1.0)


# ------------------------------------------------------------------ SemExp's protocol


def test_semexp_success_is_stop_inside_the_region() -> None:
    assert semexp_success(True, 0.0)
    assert not semexp_success(True, 0.01)  # outside the region, however close
    assert not semexp_success(False, 0.0)  # no STOP, no success
    assert not semexp_success(True, INF)


def test_semexp_start_distance_adds_the_object_boundary() -> None:
    assert SEMEXP_OBJECT_BOUNDARY == 1.0
    assert semexp_start_distance(3.05) == pytest.approx(4.05)
    assert semexp_start_distance(0.0) == 1.0
    assert semexp_start_distance(INF) == INF
    with pytest.raises(ValueError):
        semexp_start_distance(-1.0)


def test_semexp_spl_is_clipped_at_one() -> None:
    assert semexp_spl(True, 4.0, 8.0) == pytest.approx(0.5)
    assert semexp_spl(True, 4.05, 3.25) == 1.0  # d0 includes the 1 m: it can exceed p
    assert semexp_spl(False, 4.0, 4.0) == 0.0
    assert semexp_spl(True, 1.0, 0.0) == 1.0  # started inside, never moved: the limit
    assert semexp_spl(True, INF, 3.0) == 0.0
    # habitat's SPL never lets the ratio exceed 1 either, but through max(d0, p)
    assert spl(True, 4.05, 3.25) == 1.0


@given(
    d0=st.floats(0.0, 50.0),
    p=st.floats(0.0, 100.0),
    success=st.booleans(),
)
def test_semexp_spl_is_in_the_unit_interval(d0: float, p: float, success: bool) -> None:
    value = semexp_spl(success, semexp_start_distance(d0), p)
    assert 0.0 <= value <= 1.0
    if not success:
        assert value == 0.0


def test_episode_measures_under_semexp() -> None:
    m = EpisodeMeasures(protocol="semexp")
    m.reset((0.0, 0.0), 2.0)  # 2 m from the region
    for i in range(1, 9):
        m.update((0.25 * i, 0.0))
    res = m.finish(True, 0.0)
    assert res.protocol == "semexp" and res.success
    assert res.shortest_path_length == pytest.approx(3.0)
    assert res.spl == 1.0  # min(3.0 / 2.0, 1)
    assert res.soft_spl == pytest.approx(1.0)  # habitat's formula over the region distance
    assert EpisodeMeasures().protocol == "habitat"
    m = EpisodeMeasures()
    m.reset((0.0, 0.0), 2.0)
    assert m.finish(True, 0.0).protocol == "habitat"
    with pytest.raises(ValueError, match="protocol"):
        EpisodeMeasures(protocol="gibson")
    assert json.loads(json.dumps(res.to_dict()))["protocol"] == "semexp"
