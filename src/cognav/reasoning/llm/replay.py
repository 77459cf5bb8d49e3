"""Record and replay LLM answers: an evaluation re-runs offline, bit for bit.

:class:`ReplayCache` is a JSONL file (one JSON object per line; a ``.json`` file holding a
list of such objects is read too, and rewritten whole on each new entry) that maps a key --
the sha256 of ``(backend, model, kind, params, prompt)``, :func:`cache_key` -- to the answer
text and its token counts.

* :class:`RecordingClient` wraps a live client: a miss calls it and appends the answer (one
  line, flushed); a hit returns the recorded answer (logged with ``cached=True``).
* :class:`ReplayClient` answers from the cache only: a miss raises
  :class:`~cognav.reasoning.llm.base.LLMError` naming the cache file and the prompt's head.

Same prompts -> same keys -> same answers -> same decisions. Appends are safe across threads
and processes (one ``write`` of one line per entry, ``O_APPEND``); duplicate keys are
tolerated (the first entry wins); an unreadable line -- a torn last line after a crash -- is
skipped with a warning.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from cognav.core.errors import InputFileError
from cognav.reasoning.llm.base import (
    CallLog,
    LLMCall,
    LLMClient,
    LLMError,
    check_kind,
    estimate_tokens,
    render_messages,
)
from cognav.reasoning.llm.jsonparse import AnswerError, parse_answer

__all__ = ["CacheEntry", "RecordingClient", "ReplayCache", "ReplayClient", "cache_key"]

logger = logging.getLogger(__name__)

try:  # POSIX advisory locks; elsewhere appends fall back to the in-process lock only.
    import fcntl as _fcntl
except ImportError:  # pragma: no cover - Windows
    _fcntl = None  # type: ignore[assignment]


def _lock_file(fd: int) -> None:
    """Take an exclusive advisory lock on ``fd`` (released when ``fd`` is closed)."""
    if _fcntl is not None:
        _fcntl.flock(fd, _fcntl.LOCK_EX)


#: Characters of the prompt stored with each entry (for people reading the file).
PROMPT_HEAD = 160


def cache_key(backend: str, model: str, kind: str, params: Mapping[str, Any], prompt: str) -> str:
    """The sha256 hex digest of the canonical JSON of ``[backend, model, kind, params, prompt]``."""
    blob = json.dumps(
        [backend, model, check_kind(kind), dict(params), prompt],
        sort_keys=True,
        ensure_ascii=False,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """One recorded answer: ``answer`` is the raw text (JSON text for ``json``/``score``)."""

    key: str
    backend: str
    model: str
    kind: str
    prompt_head: str
    answer: str
    prompt_tokens: int
    completion_tokens: int

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "backend": self.backend,
            "model": self.model,
            "kind": self.kind,
            "prompt_head": self.prompt_head,
            "answer": self.answer,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CacheEntry:
        """Raises ``KeyError``/``TypeError``/``ValueError`` on a malformed record."""
        if not isinstance(data["key"], str) or not isinstance(data["answer"], str):
            raise TypeError("key and answer must be strings")
        return cls(
            key=data["key"],
            backend=str(data.get("backend", "")),
            model=str(data.get("model", "")),
            kind=str(data.get("kind", "")),
            prompt_head=str(data.get("prompt_head", "")),
            answer=data["answer"],
            prompt_tokens=int(data.get("prompt_tokens", 0)),
            completion_tokens=int(data.get("completion_tokens", 0)),
        )


class ReplayCache:
    """The answers recorded in one file (created on the first :meth:`put` if absent).

    Args:
        path: a ``.jsonl`` file (anything but ``.json``) or a ``.json`` file.

    Raises:
        InputFileError: the file cannot be read, or it is not empty and no line of it is a
            cache entry.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._entries: dict[str, CacheEntry] = {}
        self._lock = threading.Lock()
        self._json_array = self.path.suffix.lower() == ".json"
        if self.path.exists():
            self._load()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    def get(self, key: str) -> CacheEntry | None:
        """The entry recorded under ``key`` (the first one if recorded twice)."""
        return self._entries.get(key)

    def entries(self) -> list[CacheEntry]:
        """Every entry, in file order."""
        with self._lock:
            return list(self._entries.values())

    def backends_of(self, model: str) -> list[str]:
        """The distinct backends recorded for ``model``, sorted."""
        return sorted({e.backend for e in self.entries() if e.model == model})

    def put(self, entry: CacheEntry) -> None:
        """Record ``entry`` (appended as one flushed line; a known key is kept as it is)."""
        with self._lock:
            if entry.key in self._entries:
                return
            self._entries[entry.key] = entry
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                if self._json_array:
                    self._rewrite_json()
                else:
                    self._append_line(json.dumps(entry.to_json(), ensure_ascii=False))
            except OSError as exc:
                raise InputFileError(self.path, f"cannot write the replay cache: {exc}") from exc

    # -- file I/O

    def _append_line(self, line: str) -> None:
        data = (line + "\n").encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            # Other writers (threads with their own cache object, or other processes) append
            # to the same file: the torn-line check and the write must be one critical section.
            _lock_file(fd)
            size = os.fstat(fd).st_size
            if size > 0:
                # A torn last line (a crash mid-write) must not swallow this entry.
                with self.path.open("rb") as fh:
                    fh.seek(size - 1)
                    if fh.read(1) != b"\n":
                        data = b"\n" + data
            os.write(fd, data)
        finally:
            os.close(fd)

    def _rewrite_json(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        payload = [e.to_json() for e in self._entries.values()]
        tmp.write_text(json.dumps(payload, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, self.path)

    def _load(self) -> None:
        try:
            text = self.path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputFileError(self.path, f"cannot read the replay cache: {exc}") from exc
        if self._json_array:
            self._load_json(text)
            return
        lines = text.splitlines()
        bad = 0
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                entry = CacheEntry.from_json(json.loads(line))
            except (ValueError, KeyError, TypeError, RecursionError):
                bad += 1
                where = "torn last line" if number == len(lines) else "unreadable line"
                logger.warning("%s: skipping %s %d of the replay cache", self.path, where, number)
                continue
            self._entries.setdefault(entry.key, entry)
        if bad and not self._entries:
            raise InputFileError(self.path, "not a replay cache (no line is a JSON cache entry)")

    def _load_json(self, text: str) -> None:
        try:
            data = json.loads(text) if text.strip() else []
        except (ValueError, RecursionError) as exc:
            raise InputFileError(self.path, f"not JSON: {exc}") from None
        if isinstance(data, Mapping):
            data = data.get("entries", [])
        if not isinstance(data, list):
            raise InputFileError(self.path, "expected a JSON list of cache entries")
        for i, item in enumerate(data):
            try:
                entry = CacheEntry.from_json(item)
            except (ValueError, KeyError, TypeError) as exc:
                raise InputFileError(self.path, f"entry {i}: not a cache entry ({exc})") from None
            self._entries.setdefault(entry.key, entry)


def _json_params(
    temperature: float | None, max_tokens: int, seed: int | None, schema: Mapping[str, Any] | None
) -> dict[str, Any]:
    params: dict[str, Any] = {"temperature": temperature, "max_tokens": int(max_tokens)}
    if seed is not None:
        params["seed"] = seed
    if schema is not None:
        params["schema"] = dict(schema)
    return params


class _CachedClient:
    """Shared lookup and logging of the recording and the replaying client."""

    backend: str
    model: str

    def __init__(self, cache: ReplayCache, key_backend: str, model: str, seed: int | None) -> None:
        self.cache = cache
        self.key_backend = key_backend
        self.model = model
        self.seed = seed
        self._log = CallLog()

    @property
    def calls(self) -> list[LLMCall]:
        """Every logged call (cache hits with ``cached=True``), oldest first."""
        return self._log.calls

    @property
    def log(self) -> CallLog:
        return self._log

    def _lookup(
        self, kind: str, params: dict[str, Any], prompt: str
    ) -> tuple[str, CacheEntry | None, float]:
        t0 = time.perf_counter()
        key = cache_key(self.key_backend, self.model, kind, params, prompt)
        return key, self.cache.get(key), time.perf_counter() - t0

    def _log_hit(
        self, kind: str, params: dict[str, Any], prompt: str, entry: CacheEntry, latency: float
    ) -> None:
        self._log.append(
            LLMCall(
                self.backend,
                self.model,
                kind,
                _loggable(params),
                prompt,
                entry.answer,
                entry.prompt_tokens,
                entry.completion_tokens,
                latency,
                True,
                None,
                True,
            )
        )

    def _log_failure(
        self, kind: str, params: dict[str, Any], prompt: str, answer: str, error: str
    ) -> None:
        self._log.append(
            LLMCall(
                self.backend,
                self.model,
                kind,
                _loggable(params),
                prompt,
                answer,
                estimate_tokens(prompt),
                0,
                0.0,
                False,
                error,
                False,
            )
        )

    def _decode_json(
        self, entry: CacheEntry, schema: Mapping[str, Any], params: dict[str, Any], prompt: str
    ) -> dict[str, Any]:
        try:
            return parse_answer(entry.answer, schema)
        except AnswerError as exc:
            msg = f"{self.cache.path}: recorded answer {entry.key[:12]} is not valid: {exc}"
            self._log_failure("json", params, prompt, entry.answer, msg)
            raise LLMError(msg) from None

    def _decode_scores(
        self, entry: CacheEntry, n: int, params: dict[str, Any], prompt: str
    ) -> list[float]:
        try:
            values = json.loads(entry.answer)
            scores = [float(v) for v in values]
        except (ValueError, TypeError):
            scores = []
        if len(scores) != n:
            msg = f"{self.cache.path}: recorded scores {entry.key[:12]} are not {n} numbers"
            self._log_failure("score", params, prompt, entry.answer, msg)
            raise LLMError(msg)
        return scores


def _loggable(params: Mapping[str, Any]) -> dict[str, Any]:
    """Params for the call log: a schema is logged by its title only."""
    out = dict(params)
    schema = out.get("schema")
    if isinstance(schema, Mapping):
        out["schema"] = str(schema.get("title") or "answer")
    return out


class RecordingClient(_CachedClient):
    """A live client whose every answer is recorded in (and first looked up from) a cache.

    Args:
        inner: the live client (its ``backend`` and ``model`` go into the keys).
        cache: the cache to read and append to.
        seed: the sampling seed of ``inner`` (part of the keys; None: not part of them).
        log: this client's call log (default: a new in-memory one). On a miss the inner
            client's calls for it (failed attempts included) are copied here; a hit is
            logged with ``cached=True`` and the recorded token counts.
    """

    def __init__(
        self,
        inner: LLMClient,
        cache: ReplayCache,
        *,
        seed: int | None = None,
        log: CallLog | None = None,
    ) -> None:
        super().__init__(cache, inner.backend, inner.model, seed)
        self.inner = inner
        self.backend = inner.backend
        if log is not None:
            self._log = log

    def chat(
        self,
        messages: Sequence[Mapping[str, Any]],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> str:
        params = _json_params(temperature, max_tokens, self.seed, None)
        prompt = render_messages(messages)
        key, entry, latency = self._lookup("chat", params, prompt)
        if entry is not None:
            self._log_hit("chat", params, prompt, entry, latency)
            return entry.answer
        start = len(self.inner.calls)
        try:
            answer = self.inner.chat(
                cast(Sequence[Mapping[str, str]], messages),
                **_kw(temperature),
                max_tokens=max_tokens,
            )
        finally:
            self._copy_inner(start)
        self._record(key, "chat", prompt, answer, start)
        return answer

    def chat_json(
        self,
        messages: Sequence[Mapping[str, Any]],
        schema: Mapping[str, Any],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> dict[str, Any]:
        params = _json_params(temperature, max_tokens, self.seed, schema)
        prompt = render_messages(messages)
        key, entry, latency = self._lookup("json", params, prompt)
        if entry is not None:
            value = self._decode_json(entry, schema, params, prompt)
            self._log_hit("json", params, prompt, entry, latency)
            return value
        start = len(self.inner.calls)
        try:
            value = self.inner.chat_json(
                cast(Sequence[Mapping[str, str]], messages),
                schema,
                **_kw(temperature),
                max_tokens=max_tokens,
            )
        finally:
            self._copy_inner(start)
        self._record(key, "json", prompt, json.dumps(value, ensure_ascii=False), start)
        return value

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        conts = [str(c) for c in continuations]
        if not conts:
            return []
        params: dict[str, Any] = {"continuations": conts}
        key, entry, latency = self._lookup("score", params, prompt)
        if entry is not None:
            scores = self._decode_scores(entry, len(conts), params, prompt)
            self._log_hit("score", params, prompt, entry, latency)
            return scores
        start = len(self.inner.calls)
        try:
            scores = [float(s) for s in self.inner.score(prompt, conts)]
        finally:
            self._copy_inner(start)
        self._record(key, "score", prompt, json.dumps(scores), start)
        return scores

    def _copy_inner(self, start: int) -> None:
        self._log.extend(self.inner.calls[start:])

    def _record(self, key: str, kind: str, prompt: str, answer: str, start: int) -> None:
        ok_calls = [c for c in self.inner.calls[start:] if c.ok]
        p = sum(c.prompt_tokens for c in ok_calls) if ok_calls else estimate_tokens(prompt)
        c = sum(c.completion_tokens for c in ok_calls) if ok_calls else estimate_tokens(answer)
        self.cache.put(
            CacheEntry(key, self.key_backend, self.model, kind, prompt[:PROMPT_HEAD], answer, p, c)
        )


def _kw(temperature: float | None) -> dict[str, float]:
    """Pass ``temperature`` on only when given (None = the inner client's default)."""
    return {} if temperature is None else {"temperature": float(temperature)}


class ReplayClient(_CachedClient):
    """Answers from a :class:`ReplayCache` only (offline); ``backend`` is ``"replay"``.

    Args:
        cache: the recorded cache.
        backend: the backend the answers were recorded from (``"openai"``, ``"llamacpp"``);
            None: the one backend recorded for ``model`` in the cache.
        model: the recorded model name.
        seed: the seed the recording used (must match to find the keys).
    """

    def __init__(
        self,
        cache: ReplayCache,
        backend: str | None,
        model: str,
        *,
        seed: int | None = None,
        log: CallLog | None = None,
    ) -> None:
        if backend is None:
            found = cache.backends_of(model)
            if len(found) != 1:
                what = "no answers" if not found else f"answers from {', '.join(found)}"
                raise LLMError(
                    f"{cache.path}: the cache has {what} for model {model!r}; "
                    "set llm.replay_backend to the recorded backend"
                )
            backend = found[0]
        super().__init__(cache, backend, model, seed)
        self.backend = "replay"
        if log is not None:
            self._log = log

    def _miss(self, kind: str, params: dict[str, Any], prompt: str, key: str) -> LLMError:
        head = prompt[:120]
        msg = (
            f"{self.cache.path}: no recorded {kind} answer for {self.key_backend}/{self.model} "
            f"(key {key[:12]}); prompt starts {head!r}"
        )
        self._log_failure(kind, params, prompt, "", msg)
        return LLMError(msg)

    def chat(
        self,
        messages: Sequence[Mapping[str, Any]],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> str:
        params = _json_params(temperature, max_tokens, self.seed, None)
        prompt = render_messages(messages)
        key, entry, latency = self._lookup("chat", params, prompt)
        if entry is None:
            raise self._miss("chat", params, prompt, key)
        self._log_hit("chat", params, prompt, entry, latency)
        return entry.answer

    def chat_json(
        self,
        messages: Sequence[Mapping[str, Any]],
        schema: Mapping[str, Any],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> dict[str, Any]:
        params = _json_params(temperature, max_tokens, self.seed, schema)
        prompt = render_messages(messages)
        key, entry, latency = self._lookup("json", params, prompt)
        if entry is None:
            raise self._miss("json", params, prompt, key)
        value = self._decode_json(entry, schema, params, prompt)
        self._log_hit("json", params, prompt, entry, latency)
        return value

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        conts = [str(c) for c in continuations]
        if not conts:
            return []
        params: dict[str, Any] = {"continuations": conts}
        key, entry, latency = self._lookup("score", params, prompt)
        if entry is None:
            raise self._miss("score", params, prompt, key)
        scores = self._decode_scores(entry, len(conts), params, prompt)
        self._log_hit("score", params, prompt, entry, latency)
        return scores
