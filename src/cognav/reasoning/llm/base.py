"""The one LLM client protocol, the logged call record and the call log.

Every backend (OpenAI-compatible HTTP, llama.cpp, replay) implements :class:`LLMClient`:

* ``chat(messages)`` -> the assistant's text;
* ``chat_json(messages, schema)`` -> a ``dict`` validated against a JSON schema (subset, see
  :mod:`cognav.reasoning.llm.jsonparse`), re-asked a bounded number of times;
* ``score(prompt, continuations)`` -> the total natural-log probability of each
  continuation given the prompt;
* ``calls`` -> the in-memory log of :class:`LLMCall` records (every call, failed ones and
  cache hits included), optionally mirrored to a JSONL file by :class:`CallLog`.

A call that fails after its bounded retries raises :class:`LLMError`, whose message names the
endpoint (URL, model file or cache file).

What a :class:`CallLog` keeps is bounded and free of secrets: ``prompt``, ``answer`` and
``error`` are cut to :data:`MAX_LOGGED_CHARS` (with a ``...[cut: N more characters]``
marker, :func:`clip_text`) and every URL in them, and in ``params``, loses its credentials
and key-like query values (:func:`redact_urls`).
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import re
import string
import threading
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from cognav.core.errors import CognavError, InputFileError
from cognav.core.redact import redact, redact_url

__all__ = [
    "CallLog",
    "LLMCall",
    "LLMClient",
    "LLMError",
    "MAX_LOGGED_CHARS",
    "check_kind",
    "clip_text",
    "estimate_tokens",
    "redact_urls",
    "render_messages",
]

#: The kinds of call: free text, schema-validated JSON, log-prob scoring.
_KINDS = ("chat", "json", "score")
#: The most characters of a prompt, answer or error kept in a logged call.
MAX_LOGGED_CHARS = 100_000
_CUT_MARKER = re.compile(r"\.\.\.\[cut: \d+ more characters\]")


def clip_text(text: str, limit: int = MAX_LOGGED_CHARS) -> str:
    """``text`` if it has at most ``limit`` characters, else its first ``limit`` characters
    followed by ``...[cut: N more characters]``. Idempotent: a text this already cut (a
    logged call copied into another log) is returned as it is."""
    if len(text) <= limit:
        return text
    marker = _CUT_MARKER.match(text, limit)
    if marker is not None and marker.end() == len(text):
        return text
    return f"{text[:limit]}...[cut: {len(text) - limit} more characters]"


_SCHEME = frozenset(string.ascii_letters + string.digits + "+.-")
_URL_END = frozenset("'\"<>()[]{}")


def redact_urls(text: str) -> str:
    """:func:`cognav.core.redact.redact_text` in time linear in ``len(text)``.

    The same URLs (``scheme://...`` up to whitespace or a quote/bracket) are passed through
    :func:`cognav.core.redact.redact_url`, but found by scanning from each ``://`` instead of
    by a regular expression, whose backtracking is quadratic on long runs of letters (a
    100 000-character model answer).
    """
    if "://" not in text:
        return text
    out: list[str] = []
    pos = 0  # text[:pos] is written to out
    search = 0
    n = len(text)
    while (k := text.find("://", search)) >= 0:
        start = k
        while start > pos and text[start - 1] in _SCHEME:
            start -= 1
        while start < k and text[start] not in string.ascii_letters:
            start += 1
        end = k + 3
        while end < n and not text[end].isspace() and text[end] not in _URL_END:
            end += 1
        if start == k or end == k + 3:
            search = k + 1
            continue
        out.append(text[pos:start])
        out.append(redact_url(text[start:end]))
        pos = search = end
    out.append(text[pos:])
    return "".join(out)


def _bounded(call: LLMCall) -> LLMCall:
    """``call`` with its texts clipped (:func:`clip_text`) and its URLs redacted."""
    prompt = redact_urls(clip_text(call.prompt))
    answer = redact_urls(clip_text(call.answer))
    error = None if call.error is None else redact_urls(clip_text(call.error))
    params = redact(call.params)
    return replace(call, prompt=prompt, answer=answer, error=error, params=params)


class LLMError(CognavError):
    """A call that failed after its bounded retries; the message names the endpoint."""


@dataclass(frozen=True)
class LLMCall:
    """One logged call (a single request/attempt, or a cache hit).

    ``prompt`` is the full prompt text: for ``chat``/``json`` the messages rendered as JSON
    text (:func:`render_messages`; images appear as ``<image sha256=... bytes=...>``), for
    ``score`` the prompt itself. ``answer`` is the raw text answer (for ``score`` the JSON of
    the scores). Tokens come from the server's usage report or are estimated (about four
    characters per token); ``latency_s`` is wall-clock seconds.
    """

    backend: str
    model: str
    kind: str
    params: dict[str, Any]
    prompt: str
    answer: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float
    ok: bool
    error: str | None = None
    cached: bool = False

    def to_json(self) -> dict[str, Any]:
        """A JSON-safe ``dict`` of every field."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> LLMCall:
        """The inverse of :meth:`to_json` (raises ``KeyError``/``TypeError`` on bad data)."""
        return cls(
            backend=str(data["backend"]),
            model=str(data["model"]),
            kind=str(data["kind"]),
            params=dict(data["params"]),
            prompt=str(data["prompt"]),
            answer=str(data["answer"]),
            prompt_tokens=int(data["prompt_tokens"]),
            completion_tokens=int(data["completion_tokens"]),
            latency_s=float(data["latency_s"]),
            ok=bool(data["ok"]),
            error=None if data.get("error") is None else str(data["error"]),
            cached=bool(data.get("cached", False)),
        )


@runtime_checkable
class LLMClient(Protocol):
    """What every LLM backend offers (see the module docstring)."""

    backend: str
    model: str

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int = 256,
    ) -> str:
        """The assistant's text answer to ``messages`` (``{"role", "content"}`` dicts)."""
        ...

    def chat_json(
        self,
        messages: Sequence[Mapping[str, str]],
        schema: Mapping[str, Any],
        *,
        temperature: float = 0.0,
        max_tokens: int = 256,
    ) -> dict[str, Any]:
        """A JSON object answer validated against ``schema``; :class:`LLMError` after retries."""
        ...

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        """Total natural-log probability of each continuation given ``prompt``."""
        ...

    @property
    def calls(self) -> list[LLMCall]:
        """The in-memory call log, oldest first."""
        ...


@dataclass
class CallLog:
    """A list of :class:`LLMCall` records plus an optional JSONL file sink.

    ``sink``: path of a JSONL file; each appended call is written as one line and flushed
    (the file is opened in append mode, so several runs can share it). Thread-safe.
    """

    sink: Path | None = None
    _calls: list[LLMCall] = field(default_factory=list, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.sink is not None:
            self.sink = Path(self.sink)
            try:
                self.sink.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputFileError(
                    self.sink, f"cannot create the call-log folder: {exc}"
                ) from exc

    def append(self, call: LLMCall) -> None:
        """Record ``call`` -- its texts clipped and its URLs redacted (see the module
        docstring) -- and write it to the sink, one line, flushed."""
        call = _bounded(call)
        with self._lock:
            self._calls.append(call)
            if self.sink is not None:
                line = json.dumps(call.to_json(), ensure_ascii=False) + "\n"
                try:
                    with self.sink.open("a", encoding="utf-8") as fh:
                        fh.write(line)
                        fh.flush()
                except OSError as exc:
                    raise InputFileError(self.sink, f"cannot write the call log: {exc}") from exc

    def extend(self, calls: Sequence[LLMCall]) -> None:
        """Record several calls in order."""
        for call in calls:
            self.append(call)

    @property
    def calls(self) -> list[LLMCall]:
        """A copy of the recorded calls, oldest first."""
        with self._lock:
            return list(self._calls)

    def __len__(self) -> int:
        return len(self._calls)

    def __iter__(self) -> Iterator[LLMCall]:
        return iter(self.calls)

    def clear(self) -> None:
        """Forget the in-memory records (the sink file is kept)."""
        with self._lock:
            self._calls.clear()

    def summary(self) -> dict[str, float | int]:
        """Totals: ``calls``, ``prompt_tokens``, ``completion_tokens``, ``latency_s``
        (seconds, summed), ``failures`` (calls with ``ok`` False) and ``cache_hits``."""
        calls = self.calls
        return {
            "calls": len(calls),
            "prompt_tokens": sum(c.prompt_tokens for c in calls),
            "completion_tokens": sum(c.completion_tokens for c in calls),
            "latency_s": float(sum(c.latency_s for c in calls)),
            "failures": sum(1 for c in calls if not c.ok),
            "cache_hits": sum(1 for c in calls if c.cached),
        }


def estimate_tokens(text: str) -> int:
    """A rough token count for servers that report no usage: about 4 characters per token."""
    return 0 if not text else max(1, round(len(text) / 4))


def _image_placeholder(url: str) -> str:
    """``<image sha256=... bytes=...>`` for a ``data:`` URL (the URL itself otherwise)."""
    if not url.startswith("data:"):
        return url
    _, _, payload = url.partition(",")
    try:
        raw = base64.b64decode(payload, validate=False)
    except (binascii.Error, ValueError):
        raw = payload.encode("utf-8", "replace")
    return f"<image sha256={hashlib.sha256(raw).hexdigest()} bytes={len(raw)}>"


def _render_content(content: Any) -> Any:
    if isinstance(content, str):
        return content
    if isinstance(content, Sequence):
        parts: list[Any] = []
        for part in content:
            if isinstance(part, Mapping) and part.get("type") == "image_url":
                image = part.get("image_url")
                url = image.get("url", "") if isinstance(image, Mapping) else str(image)
                parts.append({"type": "image_url", "image_url": _image_placeholder(str(url))})
            elif isinstance(part, Mapping):
                parts.append({str(k): v for k, v in part.items()})
            else:
                parts.append(str(part))
        return parts
    return str(content)


def render_messages(messages: Sequence[Mapping[str, Any]]) -> str:
    """Chat messages as one JSON text (the logged prompt and the replay-cache key).

    Text content is kept verbatim; an image part's ``data:`` URL is replaced by
    ``<image sha256=HEX bytes=N>`` so logs stay small and keys stay deterministic.
    """
    rendered = [
        {"role": str(m.get("role", "")), "content": _render_content(m.get("content", ""))}
        for m in messages
    ]
    return json.dumps(rendered, ensure_ascii=False, separators=(",", ":"))


def check_kind(kind: str) -> str:
    """``kind`` if it is one of ``chat``, ``json``, ``score`` (``ValueError`` otherwise)."""
    if kind not in _KINDS:
        raise ValueError(f"unknown call kind {kind!r} (expected one of {', '.join(_KINDS)})")
    return kind
