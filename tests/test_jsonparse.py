"""Robust JSON extraction, the schema subset, tolerant choices; fuzzed with hypothesis."""

from __future__ import annotations

import contextlib
import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.reasoning.llm.jsonparse import (
    MAX_DEPTH,
    AnswerError,
    JSONParseError,
    SchemaValidationError,
    coerce_choice,
    conform,
    extract_json,
    iter_json_objects,
    parse_answer,
    schema_errors,
    validate,
)

SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "state": {"type": "string", "enum": ["BS", "CS", "OT", "CV", "TC"]},
        "landmark": {"type": "integer", "minimum": 0},
        "confident": {"type": "boolean"},
        "objects": {"type": "array", "items": {"type": "string"}, "maxItems": 3},
    },
    "required": ["state"],
    "additionalProperties": False,
}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"state": "BS"}', {"state": "BS"}),
        ('  \n{"a": [1, 2, {"b": null}]}\n', {"a": [1, 2, {"b": None}]}),
        (
            'Sure! Here is my answer:\n```json\n{"state": "CS"}\n```\nHope it helps.',
            {"state": "CS"},
        ),
        ('```\n{"x": 1}\n```', {"x": 1}),
        (
            'I choose {"state": "OT", "landmark": 3} because it is close.',
            {"state": "OT", "landmark": 3},
        ),
        (
            '{"state": "CV", "objects": ["bed", "lamp",],}',
            {"state": "CV", "objects": ["bed", "lamp"]},
        ),
        ("{'state': 'TC', 'note': \"it's here\"}", {"state": "TC", "note": "it's here"}),
        (
            "{'ok': True, 'missing': None, 'bad': False}",
            {"ok": True, "missing": None, "bad": False},
        ),
        ("{state: BS, landmark: 2}", {"state": "BS", "landmark": 2}),
        ('{"text": "braces } inside { strings"} tail }', {"text": "braces } inside { strings"}),
        ('noise {not json} then {"state": "BS"}', {"state": "BS"}),
    ],
)
def test_extract_json_recovers_common_model_answers(text: str, expected: dict[str, Any]) -> None:
    assert extract_json(text) == expected


@pytest.mark.parametrize(
    "text", ["", "no braces", "[1, 2, 3]", '"just a string"', "{", "{'a': }", "}{", "{" * 5000]
)
def test_extract_json_raises_the_documented_error(text: str) -> None:
    with pytest.raises(JSONParseError):
        extract_json(text)


def test_deep_nesting_does_not_escape_as_recursion_error() -> None:
    text = '{"a": ' + "[" * 100_000 + "]" * 100_000 + "}"
    try:
        value = extract_json(text)
    except JSONParseError:
        return
    assert isinstance(value, dict)


def test_schema_subset() -> None:
    assert schema_errors({"state": "BS", "landmark": 2, "confident": True}, SCHEMA) == []
    assert schema_errors({"state": "BS", "landmark": 2.0}, SCHEMA) == []
    problems = schema_errors({"state": "XX", "landmark": -1, "extra": 1}, SCHEMA)
    assert any("$.state" in p and "XX" in p for p in problems)
    assert any("$.landmark" in p and "minimum" in p for p in problems)
    assert any("unexpected keys" in p for p in problems)
    assert schema_errors({}, SCHEMA) == ["$: missing required key 'state'"]
    assert schema_errors({"state": "BS", "confident": 1}, SCHEMA) == [
        "$.confident: expected boolean, got number"
    ]
    assert schema_errors({"state": "BS", "landmark": True}, SCHEMA)  # bool is no integer
    assert schema_errors({"state": "BS", "objects": ["a", "b", "c", "d"]}, SCHEMA)
    assert schema_errors({"state": "BS", "objects": ["a", 2]}, SCHEMA) == [
        "$.objects[1]: expected string, got number"
    ]
    assert schema_errors(None, {"type": ["string", "null"]}) == []
    with pytest.raises(SchemaValidationError) as info:
        validate([], SCHEMA)
    assert info.value.problems == ["$: expected object, got array"]


def test_parse_answer_snaps_and_validates() -> None:
    text = "Answer: {'state': 'broad_search (bs)', 'landmark': '4', 'confident': 'yes'}"
    assert parse_answer(text, SCHEMA) == {"state": "BS", "landmark": 4, "confident": True}
    # The first object fails the schema, the second passes: the second wins.
    assert parse_answer('{"foo": 1} {"state": "TC"}', SCHEMA) == {"state": "TC"}
    with pytest.raises(SchemaValidationError, match="missing required key 'state'"):
        parse_answer('{"foo": 1}', SCHEMA)
    with pytest.raises(JSONParseError):
        parse_answer("nothing", SCHEMA)


def test_conform_leaves_unknown_values_alone() -> None:
    value = conform({"state": "swim", "landmark": 2.5}, SCHEMA)
    assert value == {"state": "swim", "landmark": 2.5}


@pytest.mark.parametrize(
    ("value", "allowed", "expected"),
    [
        ("BS", ["BS", "CS"], "BS"),
        ("bs", ["BS", "CS"], "BS"),
        ("  Bs. ", ["BS", "CS"], "BS"),
        ("next_to", ["next to", "on top of"], "next to"),
        ("ON-TOP-OF", ["next to", "on top of"], "on top of"),
        ("OnTopOf", ["next to", "on top of"], "on top of"),
        ("landmark 3", ["L1", "L3", "L12"], "L3"),
        ("#12", ["L1", "L3", "L12"], "L12"),
        (3, ["L1", "L3"], "L3"),
        (3.0, ["1", "3"], "3"),
        ("I pick candidate verification (CV).", ["BS", "CS", "CV"], "CV"),
        ("living room", ["living_room", "kitchen"], "living_room"),
        ("garage", ["living_room", "kitchen"], None),
        ("BS or CS", ["BS", "CS"], None),
        ("", ["BS"], None),
        (None, ["BS"], None),
        (True, ["True"], None),
        (2.5, ["2", "3"], None),
        ({"a": 1}, ["a"], None),
    ],
)
def test_coerce_choice(value: Any, allowed: list[str], expected: str | None) -> None:
    assert coerce_choice(value, allowed) == expected


# --- fuzzing ---------------------------------------------------------------------------------

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**12), max_value=10**12)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20)
)
json_values = st.recursive(
    json_scalars,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=12,
)
json_objects = st.dictionaries(st.text(max_size=8), json_values, max_size=5)
noise = st.text(alphabet=st.characters(blacklist_characters="{}`"), max_size=60)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300))
def test_arbitrary_text_raises_only_the_documented_error(text: str) -> None:
    try:
        value = extract_json(text)
    except JSONParseError:
        return
    assert isinstance(value, dict)


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="{}[]\"':,0123456789abc TrueFalsNn\\\n", max_size=120))
def test_brace_soup_raises_only_the_documented_error(text: str) -> None:
    with contextlib.suppress(JSONParseError):
        assert isinstance(extract_json(text), dict)
    with contextlib.suppress(AnswerError):
        parse_answer(text, SCHEMA)


@settings(max_examples=200, deadline=None)
@given(noise, json_objects, noise, st.booleans())
def test_valid_json_embedded_in_noise_is_recovered(
    before: str, obj: dict[str, Any], after: str, fenced: bool
) -> None:
    payload = json.dumps(obj, indent=1 if fenced else None)
    text = f"{before}```json\n{payload}\n```{after}" if fenced else before + payload + after
    assert extract_json(text) == obj


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.text(max_size=40), st.integers(), st.floats(), st.none(), st.booleans()))
def test_coerce_choice_never_raises(value: Any) -> None:
    result = coerce_choice(value, ["BS", "CS", "L3", "next to", "living_room"])
    assert result is None or result in ["BS", "CS", "L3", "next to", "living_room"]


@settings(max_examples=100, deadline=None)
@given(json_values)
def test_schema_errors_never_raise(value: Any) -> None:
    assert isinstance(schema_errors(value, SCHEMA), list)
    conform(value, SCHEMA)


@pytest.mark.parametrize(
    "text",
    [
        "{" * 20_000,
        '{"state": ' + "[" * 5_000 + "]" * 5_000 + "}",
        '{"a":' * 5_000 + "1" + "}" * 5_000,
        "{'state': " + "{'a': " * 3_000 + "1" + "}" * 3_000 + "}",
        '{"state": "BS", "extra": ' + "[" * 900 + "]" * 900 + "}",
        "x" * 2_000_000,
    ],
    ids=["open_braces", "deep_array", "deep_objects", "deep_repair", "deep_extra", "huge"],
)
def test_huge_or_deeply_nested_answers_are_answer_errors(text: str) -> None:
    schema = {"type": "object", "properties": {"state": {"enum": ["BS", "CS"]}}}
    with pytest.raises(AnswerError):
        parse_answer(text, schema)
    assert list(iter_json_objects(text)) == []


def test_nesting_up_to_the_limit_is_accepted() -> None:
    inner: object = 1
    for _ in range(MAX_DEPTH - 1):
        inner = [inner]
    ok = {"state": "BS", "extra": inner}
    assert parse_answer("Sure: " + json.dumps(ok), {"type": "object"}) == ok
    too_deep = {"state": "BS", "extra": [inner]}
    with pytest.raises(JSONParseError):
        parse_answer(json.dumps(too_deep), {"type": "object"})
