"""habitat-lab ObjectNav measures: Success, SPL, SoftSPL, DistanceToGoal bookkeeping."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cognav.sim.measures import (
    SUCCESS_DISTANCE,
    EpisodeMeasures,
    is_success,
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
