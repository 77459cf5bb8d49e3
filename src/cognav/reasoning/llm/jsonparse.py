"""Robust JSON answers from model text, a small JSON-schema validator, tolerant choices.

* :func:`extract_json` finds a JSON object in model text: the whole text, a fenced code block
  (```` ```json ... ``` ````), or the first ``{...}`` after leading prose; failing strict
  parsing it repairs the common slips of small models (trailing commas, single-quoted
  strings, Python ``True``/``False``/``None``, unquoted keys). Its only error is
  :class:`JSONParseError`.
* :func:`schema_errors` / :func:`validate` check a value against the JSON-schema subset the
  prompts use: ``type`` (object, array, string, integer, number, boolean, null, or a list),
  ``properties``, ``required``, ``additionalProperties`` (bool), ``enum``, ``const``,
  ``items``, ``minItems``/``maxItems``, ``minLength``/``maxLength``,
  ``minimum``/``maximum``. Its error is :class:`SchemaValidationError`.
* :func:`parse_answer` = extract, snap enum strings to their canonical option
  (:func:`coerce_choice`), validate; the first candidate object that validates wins.
* :func:`coerce_choice` matches a model's spelling of a state or landmark name/id against
  the allowed options (case, spacing, ``_``/``-`` and surrounding punctuation ignored).

Both error types derive from :class:`AnswerError` (a ``ValueError``).

Huge or absurd answers cost bounded work and never raise anything else (no
``RecursionError``): at most :data:`MAX_TEXT` characters are searched, at most
:data:`MAX_STARTS` object starts are tried, the repair pass gives up beyond
:data:`MAX_DEPTH` nested brackets, and a candidate object nested deeper than
:data:`MAX_DEPTH` levels is skipped (what the prompts ask for is two levels deep).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

__all__ = [
    "AnswerError",
    "JSONParseError",
    "SchemaValidationError",
    "coerce_choice",
    "conform",
    "extract_json",
    "iter_json_objects",
    "parse_answer",
    "schema_errors",
    "validate",
]

#: At most this many characters of a model answer are searched.
MAX_TEXT = 20_000
#: At most this many ``{`` positions are tried as the start of an object.
MAX_STARTS = 32
#: Candidate objects nested deeper than this (objects and arrays) are skipped.
MAX_DEPTH = 64


class AnswerError(ValueError):
    """A model answer that cannot be used (not JSON, or not matching its schema)."""


class JSONParseError(AnswerError):
    """No JSON object could be found in the text."""


class SchemaValidationError(AnswerError):
    """A JSON value that does not match its schema; ``problems`` lists every mismatch."""

    def __init__(self, problems: Sequence[str]) -> None:
        super().__init__("; ".join(problems) if problems else "does not match the schema")
        self.problems = list(problems)


_FENCE = re.compile(r"```[ \t]*(?:json|JSON|javascript|js)?[ \t]*\r?\n?(.*?)```", re.DOTALL)
_PY_WORDS = {"True": "true", "False": "false", "None": "null"}
_WORD_CHARS = re.compile(r"[A-Za-z0-9_$]")


def _loads_object(text: str) -> dict[str, Any] | None:
    """``json.loads`` of ``text`` if it is an object; None on any failure."""
    try:
        value = json.loads(text)
    except (ValueError, RecursionError):
        return None
    return value if isinstance(value, dict) else None


def _depth_at_most(value: Any, limit: int) -> bool:
    """Whether ``value`` nests objects/arrays at most ``limit`` levels deep (iterative)."""
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Iterable[Any] = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            return False
        stack.extend((child, depth + 1) for child in children)
    return True


def _raw_object_at(text: str, start: int) -> dict[str, Any] | None:
    """The JSON object that strictly starts at ``text[start] == "{"`` (trailing text ignored)."""
    try:
        value, _end = json.JSONDecoder().raw_decode(text, start)
    except (ValueError, RecursionError):
        return None
    return value if isinstance(value, dict) else None


def _repair_from(text: str, start: int) -> str | None:
    """Rewrite the ``{...}`` span starting at ``text[start]`` into strict JSON, or None.

    Walks the characters once, tracking strings (double- or single-quoted) and bracket depth:
    single-quoted strings become JSON strings, bare ``True``/``False``/``None`` become JSON
    literals, bare identifier keys (followed by ``:``) are quoted, commas directly before a
    closing bracket are dropped. Stops at the bracket that closes the opening ``{``; gives up
    (None) beyond :data:`MAX_DEPTH` nested brackets.
    """
    out: list[str] = []
    prev = ""  # the last non-space character written to ``out``
    depth = 0
    i = start
    n = len(text)
    while i < n:
        ch = text[i]
        if ch == '"' or ch == "'":
            j = i + 1
            buf: list[str] = []
            while j < n and text[j] != ch:
                if text[j] == "\\" and j + 1 < n:
                    buf.append(text[j : j + 2])
                    j += 2
                    continue
                if text[j] == "\n":
                    return None
                buf.append(text[j])
                j += 1
            if j >= n:
                return None
            body = "".join(buf)
            if ch == '"':
                out.append('"' + body + '"')
            else:
                try:
                    decoded = json.loads('"' + body.replace("\\'", "'").replace('"', '\\"') + '"')
                except (ValueError, RecursionError):
                    return None
                out.append(json.dumps(decoded, ensure_ascii=False))
            prev = '"'
            i = j + 1
            continue
        if ch in "{[":
            depth += 1
            if depth > MAX_DEPTH:
                return None
            out.append(ch)
            prev = ch
        elif ch in "}]":
            # Drop a trailing comma: the last non-space output is ','.
            k = len(out) - 1
            while k >= 0 and out[k].isspace():
                k -= 1
            if k >= 0 and out[k] == ",":
                del out[k]
            depth -= 1
            out.append(ch)
            prev = ch
            if depth == 0:
                return "".join(out)
        elif _WORD_CHARS.match(ch):
            j = i
            while j < n and _WORD_CHARS.match(text[j]):
                j += 1
            word = text[i:j]
            k = j
            while k < n and text[k] in " \t":
                k += 1
            if word in _PY_WORDS:
                out.append(_PY_WORDS[word])
            elif word[0].isdigit() or word in ("true", "false", "null"):
                out.append(word)
            elif (k < n and text[k] == ":") or prev == ":":
                out.append(json.dumps(word))  # a bare key, or a bare one-word value
            else:
                out.append(word)
            prev = word[-1]
            i = j
            continue
        else:
            out.append(ch)
            if not ch.isspace():
                prev = ch
        i += 1
    return None


def iter_json_objects(text: str) -> Iterator[dict[str, Any]]:
    """Candidate JSON objects in ``text``, most likely first (see the module docstring).

    Never raises; yields nothing when ``text`` holds no recoverable object. Objects nested
    deeper than :data:`MAX_DEPTH` are not yielded.
    """
    for obj in _candidates(text):
        if _depth_at_most(obj, MAX_DEPTH):
            yield obj


def _candidates(text: str) -> Iterator[dict[str, Any]]:
    """Every candidate object of :func:`iter_json_objects`, before the depth check."""
    if not isinstance(text, str):
        return
    text = text[:MAX_TEXT]
    whole = _loads_object(text.strip())
    if whole is not None:
        yield whole
    for m in _FENCE.finditer(text):
        fenced = _loads_object(m.group(1).strip())
        if fenced is not None:
            yield fenced
    starts = [m.start() for m in re.finditer(r"\{", text)][:MAX_STARTS]
    for s in starts:
        obj = _raw_object_at(text, s)
        if obj is not None:
            yield obj
    for s in starts:
        repaired = _repair_from(text, s)
        if repaired is not None:
            obj = _loads_object(repaired)
            if obj is not None:
                yield obj


def extract_json(text: str) -> dict[str, Any]:
    """The first JSON object found in model ``text``.

    Raises:
        JSONParseError: no object could be recovered (the only exception this raises).
    """
    for obj in iter_json_objects(text):
        return obj
    head = text[:80] if isinstance(text, str) else repr(text)[:80]
    raise JSONParseError(f"no JSON object found in the answer (starts {head!r})")


# --- schema subset ---------------------------------------------------------------------------

_TYPE_NAMES = ("object", "array", "string", "integer", "number", "boolean", "null")


def _is_type(value: Any, name: str) -> bool:
    if name == "object":
        return isinstance(value, dict)
    if name == "array":
        return isinstance(value, list)
    if name == "string":
        return isinstance(value, str)
    if name == "boolean":
        return isinstance(value, bool)
    if name == "null":
        return value is None
    if isinstance(value, bool):
        return False
    if name == "integer":
        return isinstance(value, int) or (
            isinstance(value, float) and math.isfinite(value) and value.is_integer()
        )
    if name == "number":
        return isinstance(value, int | float)
    return False


def schema_errors(value: Any, schema: Mapping[str, Any], path: str = "$") -> list[str]:
    """Every way ``value`` fails ``schema`` (subset; see the module docstring), as
    ``"$.field: problem"`` strings; empty when it matches."""
    problems: list[str] = []
    if not isinstance(schema, Mapping):
        return problems
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else list(types)
        if not any(_is_type(value, str(t)) for t in names if t in _TYPE_NAMES):
            return [f"{path}: expected {' or '.join(map(str, names))}, got {_kind(value)}"]
    if "const" in schema and value != schema["const"]:
        problems.append(f"{path}: must be {schema['const']!r}")
    if "enum" in schema:
        options = list(schema["enum"])
        if not any(value == o and type(value) is type(o) for o in options):
            shown = ", ".join(repr(o) for o in options[:12])
            more = ", ..." if len(options) > 12 else ""
            problems.append(f"{path}: {_short(value)} is not one of [{shown}{more}]")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for name in schema.get("required", []):
            if name not in value:
                problems.append(f"{path}: missing required key {name!r}")
        if isinstance(props, Mapping):
            for key, sub in props.items():
                if key in value:
                    problems.extend(schema_errors(value[key], sub, f"{path}.{key}"))
            extra = schema.get("additionalProperties", True)
            if extra is False:
                unknown = [k for k in value if k not in props]
                if unknown:
                    problems.append(f"{path}: unexpected keys {unknown[:5]!r}")
    if isinstance(value, list):
        items = schema.get("items")
        if isinstance(items, Mapping):
            for i, item in enumerate(value):
                problems.extend(schema_errors(item, items, f"{path}[{i}]"))
        if "minItems" in schema and len(value) < int(schema["minItems"]):
            problems.append(f"{path}: needs at least {schema['minItems']} items")
        if "maxItems" in schema and len(value) > int(schema["maxItems"]):
            problems.append(f"{path}: allows at most {schema['maxItems']} items")
    if isinstance(value, str):
        if "minLength" in schema and len(value) < int(schema["minLength"]):
            problems.append(f"{path}: shorter than {schema['minLength']} characters")
        if "maxLength" in schema and len(value) > int(schema["maxLength"]):
            problems.append(f"{path}: longer than {schema['maxLength']} characters")
    if _is_type(value, "number"):
        if "minimum" in schema and value < schema["minimum"]:
            problems.append(f"{path}: below the minimum {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            problems.append(f"{path}: above the maximum {schema['maximum']}")
    return problems


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, dict):
        return "object"
    if isinstance(value, list):
        return "array"
    if isinstance(value, str):
        return "string"
    return "number" if isinstance(value, int | float) else type(value).__name__


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def validate(value: Any, schema: Mapping[str, Any]) -> None:
    """Raise :class:`SchemaValidationError` unless ``value`` matches ``schema``."""
    problems = schema_errors(value, schema)
    if problems:
        raise SchemaValidationError(problems)


def conform(value: Any, schema: Mapping[str, Any]) -> Any:
    """A copy of ``value`` with strings snapped to the ``enum`` option they spell
    (:func:`coerce_choice`), recursively through ``properties`` and ``items``; integers
    given as strings or integral floats become ``int`` where the schema wants an integer,
    ``"yes"``/``"no"``/``"true"``/``"false"`` become booleans where it wants a boolean.
    Values that cannot be snapped are left as they are (validation then reports them)."""
    if not isinstance(schema, Mapping):
        return value
    if isinstance(value, dict):
        props = schema.get("properties", {})
        if isinstance(props, Mapping):
            return {k: conform(v, props[k]) if k in props else v for k, v in value.items()}
        return dict(value)
    if isinstance(value, list):
        items = schema.get("items")
        return [conform(v, items) for v in value] if isinstance(items, Mapping) else list(value)
    if "enum" in schema and isinstance(value, str | int) and not isinstance(value, bool):
        options = [o for o in schema["enum"] if isinstance(o, str)]
        if value not in schema["enum"] and options:
            snapped = coerce_choice(value, options)
            if snapped is not None:
                return snapped
    if schema.get("type") == "boolean" and isinstance(value, str):
        word = _norm(value)
        if word in ("true", "yes", "y"):
            return True
        if word in ("false", "no", "n"):
            return False
    if schema.get("type") == "integer" and not isinstance(value, bool):
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            return int(value)
        if isinstance(value, str) and re.fullmatch(r"\s*[-+]?\d{1,18}\s*", value):
            return int(value)
    return value


def parse_answer(text: str, schema: Mapping[str, Any]) -> dict[str, Any]:
    """The first JSON object in ``text`` that (after :func:`conform`) matches ``schema``.

    Raises:
        JSONParseError: no JSON object in the text.
        SchemaValidationError: objects were found but none matches (problems of the first).
    """
    first_problems: list[str] | None = None
    for obj in iter_json_objects(text):
        fixed = conform(obj, schema)
        problems = schema_errors(fixed, schema)
        if not problems:
            return dict(fixed)
        if first_problems is None:
            first_problems = problems
    if first_problems is None:
        return extract_json(text)  # raises JSONParseError
    raise SchemaValidationError(first_problems)


# --- choices ---------------------------------------------------------------------------------

_SEPARATORS = re.compile(r"[\s_\-]+")
_EDGE_PUNCT = " \t\r\n\"'`.,;:!?()[]{}<>*#"
_TRAILING_INT = re.compile(r"(\d+)$")


def _norm(text: str) -> str:
    return _SEPARATORS.sub(" ", text.strip(_EDGE_PUNCT).casefold()).strip()


def _compact(text: str) -> str:
    return re.sub(r"[^0-9a-z]+", "", text.casefold())


def _trailing_int(text: str) -> int | None:
    m = _TRAILING_INT.search(_compact(text))
    if m is None:
        return None
    digits = m.group(1)
    return int(digits) if len(digits) <= 18 else None


def coerce_choice(value: Any, allowed: Sequence[str]) -> str | None:
    """The option of ``allowed`` that ``value`` names, or None.

    Tried in order, the first rule with exactly one match wins: exact match; equal after
    case-folding, trimming punctuation and collapsing spaces/``_``/``-``; equal on letters and
    digits only (``"NextTo"`` = ``"next to"``); the same trailing number (``"landmark 3"``,
    ``"#3"``, ``3`` -> ``"L3"``); the option appearing as whole words inside the value
    (``"I pick broad search (BS)."`` -> ``"BS"``). Never raises.
    """
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            return None
        value = str(int(value))
    if not isinstance(value, str):
        return None
    options = [o for o in allowed if isinstance(o, str)]
    if value in options:
        return value
    value = value[:1000]
    value_norm, value_compact = _norm(value), _compact(value)
    for key, target in ((_norm, value_norm), (_compact, value_compact)):
        hits = [o for o in options if target and key(o) == target]
        if len(set(hits)) == 1:
            return hits[0]
        if len(set(hits)) > 1:
            return None
    number = _trailing_int(value)
    if number is not None and re.fullmatch(r"[a-z #]*\d+", value_norm):
        hits = [o for o in options if _trailing_int(o) == number]
        if len(set(hits)) == 1:
            return hits[0]
    padded = f" {re.sub(r'[^0-9a-z]+', ' ', value.casefold())} "
    hits = []
    for o in options:
        words = re.sub(r"[^0-9a-z]+", " ", o.casefold()).strip()
        if words and f" {words} " in padded:
            hits.append(o)
    if len(set(hits)) == 1:
        return hits[0]
    return None
