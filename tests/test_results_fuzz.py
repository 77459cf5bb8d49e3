"""Fuzzing the two readers of user-editable files: suite YAML (any text or mapping either
loads or raises CognavError) and results.jsonl lines on resume (any line is either kept as
a usable record or reported as one CognavError line naming the file and line number)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cognav.core.errors import CognavError
from cognav.eval.aggregate import summarize_suite
from cognav.eval.progress import SuiteProgress
from cognav.eval.results import RESULT_FIELDS, ResultsStore, read_results, result_key, summarize
from cognav.eval.suite import SuiteConfig, apply_override, load_suite, suite_from_mapping

FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
_json = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)

# ------------------------------------------------------------------------ suites

_TOP_KEYS = [
    "name",
    "scenes",
    "episodes",
    "seed",
    "max_episodes",
    "categories",
    "workers",
    "sim",
    "variants",
    "agents",
    "save_traces",
    "save_frames",
    "frame_every",
    "frame_width",
    "map_every",
    "colour",
]
_VARIANT_KEYS = [
    "name",
    "agent",
    "engine",
    "scorer",
    "states",
    "decide_every",
    "max_episodes",
    "prompt_ablation",
    "llm",
    "policy",
    "prompts",
    "vlm",
    "save_traces",
]
_plausible = st.one_of(
    _json,
    st.sampled_from(
        [
            "cognav",
            "fbe",
            "llm",
            "evidence",
            "prior",
            "replay",
            "llamacpp",
            "openai",
            ["BS", "OT"],
            ["OT"],
            {"backend": "openai", "model": "m"},
            {"decide_every": 0},
            {"enabled_states": "BS"},
            {"ablation": "no_edges"},
            {"max_steps": 0},
            {"camera": {"width": 8}},
            "procedural:0:1",
            "sample:1",
        ]
    ),
)
_variant = st.dictionaries(st.sampled_from(_VARIANT_KEYS), _plausible, max_size=6)
_suite_mapping = st.dictionaries(
    st.sampled_from(_TOP_KEYS),
    st.one_of(_plausible, st.lists(_variant, min_size=0, max_size=3)),
    max_size=8,
)


@FUZZ
@given(data=_suite_mapping)
def test_any_suite_mapping_loads_or_is_one_error(data: dict[str, Any]) -> None:
    try:
        suite = suite_from_mapping(data, where="fuzz.yaml")
    except CognavError as e:
        text = str(e)
        assert text.startswith("fuzz.yaml") and "\n" not in text
        return
    assert isinstance(suite, SuiteConfig) and suite.variants


_VALID = {
    "name": "ok",
    "scenes": "procedural:0:1",
    "episodes": "sample:1",
    "variants": [{"agent": "fbe"}, {"name": "c", "agent": "cognav"}],
}


@FUZZ
@given(
    path=st.lists(
        st.sampled_from(["variants", "0", "1", "c", "sim", "camera", "llm", "policy", "name"]),
        min_size=1,
        max_size=3,
    ),
    value=_plausible,
)
def test_any_override_of_a_good_suite_loads_or_is_one_error(path: list[str], value: Any) -> None:
    """``--set KEY=VALUE`` with any dotted KEY and any JSON VALUE: applied and valid, or
    one error line."""
    data = json.loads(json.dumps(_VALID))
    try:
        apply_override(data, f"{'.'.join(path)}={json.dumps(value)}")
        suite_from_mapping(data, where="s.yaml")
    except CognavError as e:
        assert "\n" not in str(e)
        assert str(e).startswith(("s.yaml", f"--set {'.'.join(path)}"))


@FUZZ
@given(text=st.text(max_size=200))
def test_any_suite_text_loads_or_is_one_error(tmp_path: Path, text: str) -> None:
    path = tmp_path / "suite.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        load_suite(path)
    except CognavError as e:
        assert str(e).startswith(str(path)) and "\n" not in str(e)


@pytest.mark.parametrize(
    "text",
    [
        "name: 2020-13-45\n",  # a YAML date that is no date
        "[" * 1100,  # nesting deeper than the parser's recursion
        "a: !!python/object:os.system ls\n",
        "? [a, b]\n: c\n",
        "\ufeff\x00",
    ],
)
def test_nasty_suite_texts_are_one_error(tmp_path: Path, text: str) -> None:
    path = tmp_path / "suite.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CognavError, match=rf"^{path}"):
        load_suite(path)


# ------------------------------------------------------------------------ results lines

GOOD: dict[str, Any] = {
    "episode_id": "0",
    "scene": "procedural-0",
    "object_category": "chair",
    "success": True,
    "spl": 0.5,
    "soft_spl": 0.6,
    "distance_to_goal": 0.2,
    "steps": 40,
    "wall_time_s": 1.0,
    "path_length": 4.0,
    "collisions": 0,
    "called_stop": True,
    "agent": "fbe",
    "seed": 0,
    "variant": "fbe",
    "timings": {"total": 1.0},
    "timing_calls": {"total": 40},
}


def _line(record: dict[str, Any]) -> str:
    return json.dumps(record, sort_keys=True)


@st.composite
def _mutated_record(draw: st.DrawFn) -> dict[str, Any]:
    """A good record with some fields replaced by anything JSON, or dropped."""
    rec = dict(GOOD)
    rec["episode_id"] = draw(st.text(min_size=1, max_size=5))
    for key in draw(st.lists(st.sampled_from(sorted(GOOD)), max_size=4, unique=True)):
        if draw(st.booleans()):
            del rec[key]
        else:
            rec[key] = draw(_json)
    return rec


_line_bytes = st.one_of(
    _mutated_record().map(lambda r: _line(r).encode()),
    _json.map(lambda v: json.dumps(v).encode()),
    st.text(max_size=60).map(lambda t: t.encode("utf-8")),
    st.binary(max_size=60),
).filter(lambda b: b"\n" not in b)


def _consume(lines: list[dict[str, Any]]) -> None:
    """What resume does with the recorded lines: keys, progress, the summaries."""
    names = sorted({result_key(ln)[0] for ln in lines})
    with SuiteProgress(names, dict.fromkeys(names, 3), lines, quiet=True):
        pass
    summarize_suite(lines, dict.fromkeys(names, "fbe"), "fuzz")
    for name in names:
        summarize([ln for ln in lines if result_key(ln)[0] == name], "fbe")


@FUZZ
@given(middle=_line_bytes)
def test_any_results_line_is_kept_or_named(tmp_path: Path, middle: bytes) -> None:
    path = tmp_path / "results.jsonl"
    last = _line({**GOOD, "episode_id": "z"}).encode()
    before = _line(GOOD).encode() + b"\n" + middle + b"\n" + last + b"\n"
    path.write_bytes(before)
    try:
        lines = read_results(path)
    except CognavError as e:
        assert str(e).startswith(f"{path}:2: ") and "\n" not in str(e)
        assert path.read_bytes() == before  # nothing touched
        return
    assert len(lines) in (2, 3)
    assert {"0", "z"} <= {str(ln["episode_id"]) for ln in lines}
    for ln in lines:
        assert set(RESULT_FIELDS) <= set(ln) and "distance_to_goal" in ln
    _consume(lines)


@FUZZ
@given(tail=_line_bytes)
def test_any_last_line_without_newline_is_kept_cut_or_named(tmp_path: Path, tail: bytes) -> None:
    path = tmp_path / "results.jsonl"
    head = (_line(GOOD) + "\n").encode()
    path.write_bytes(head + tail)
    try:
        lines = read_results(path)
    except CognavError as e:
        assert str(e).startswith(f"{path}:2: ") and "\n" not in str(e)
        return
    with ResultsStore(path):
        pass
    after = path.read_bytes()
    assert after.endswith(b"\n") and after.startswith(head)
    assert read_results(path) == lines  # what was counted is what is in the file
    _consume(lines)


def test_a_bad_date_in_an_override_is_one_error() -> None:
    from cognav.eval.suite import SuiteError

    with pytest.raises(SuiteError, match=r"^--set name: value is not valid YAML"):
        apply_override({"name": "x"}, "name=2020-13-45")
