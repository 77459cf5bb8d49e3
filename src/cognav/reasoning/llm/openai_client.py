"""A client for any OpenAI-compatible server (vLLM, Ollama, llama.cpp server, hosted APIs).

:class:`OpenAIClient` wraps the ``openai`` package with the behaviour cognav needs:

* **bounded retries** of transport failures, timeouts and HTTP 408/409/429/5xx, with
  exponential backoff (``backoff_s * 2**k``), each retry logged (``logging.warning``) with
  the endpoint; then :class:`~cognav.reasoning.llm.base.LLMError` naming the endpoint;
* **structured output**: :meth:`chat_json` asks for ``response_format`` ``json_schema``
  first; if the server rejects it (HTTP 400/404/422/501) it falls back to ``json_object``,
  then to plain text with the schema in the prompt, and remembers what the server supports.
  Every answer is parsed robustly and validated
  (:func:`~cognav.reasoning.llm.jsonparse.parse_answer`); an invalid answer is re-asked up
  to ``max_retries`` times with a short corrective user message, then LLMError;
* **scoring** through the legacy completions endpoint (``echo=True, logprobs=1,
  max_tokens=0``), which vLLM and the llama.cpp server implement; a server that does not is
  reported as LLMError ``"... does not support scoring"`` (remembered, so later calls fail
  at once);
* **a call log**: every request (failed attempts included) is an
  :class:`~cognav.reasoning.llm.base.LLMCall` with the server's token usage (or an estimate of
  about four characters per token) and its latency. An attempt that never reached a server
  (connection refused, circuit open) is logged ``ok=False`` with its error and 0 tokens;
* **a circuit breaker** (:class:`~cognav.core.breaker.CircuitBreaker`): after
  ``breaker_failures`` consecutive failed attempts the server is skipped for
  ``breaker_cooldown_s`` -- calls raise
  :class:`~cognav.core.breaker.CircuitOpenError` at once, so a dead or hung server
  costs one call's retries, not ``(retries + 1) x timeout`` at every decision;
* **bounded answers**: at most ``max_answer_bytes`` of a body are read (an HTTP client that
  stops reading there; the body must also arrive within ``timeout_s`` once its headers have);
  a body that is larger, slower, not JSON, not UTF-8 or not a completion object is a failed
  attempt (retried, then LLMError), never an exception of another type. An invalid answer is
  quoted back in the corrective re-ask cut to :data:`REASK_QUOTE_CHARS` characters.

The API key comes only from the environment variable named by ``LLMConfig.api_key_env``;
it is never logged, and URLs are logged only redacted (:func:`cognav.core.redact.redact_url`).
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import math
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import httpx2
import openai

from cognav.core.breaker import CircuitBreaker, CircuitOpenError
from cognav.core.redact import redact_text, redact_url, url_has_credentials
from cognav.reasoning.llm.base import (
    CallLog,
    LLMCall,
    LLMError,
    clip_text,
    estimate_tokens,
    render_messages,
)
from cognav.reasoning.llm.config import LLMConfig, LLMConfigError
from cognav.reasoning.llm.jsonparse import AnswerError, parse_answer

__all__ = ["JSON_MODES", "REASK_QUOTE_CHARS", "OpenAIClient"]

logger = logging.getLogger(__name__)

#: The structured-output modes tried in order by :meth:`OpenAIClient.chat_json`.
JSON_MODES: tuple[str, ...] = ("json_schema", "json_object", "text")
_RETRYABLE = frozenset({408, 409, 425, 429})
_REJECTED = frozenset({400, 404, 405, 415, 422, 501})
_MAX_DELAY_S = 30.0
#: The most characters of an invalid answer quoted back in a corrective re-ask.
REASK_QUOTE_CHARS = 2000
#: Transport failures that happen before the request reaches a server.
_UNREACHED = (httpx2.ConnectError, httpx2.ConnectTimeout, httpx2.PoolTimeout, httpx2.ProxyError)
#: Headers that describe the raw body, dropped once the body is read and decoded.
_BODY_HEADERS = frozenset({"content-encoding", "content-length", "transfer-encoding"})


class _RedactingFilter(logging.Filter):
    """Redacts the URLs in the HTTP library's own log lines (it logs every request URL)."""

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        redacted = redact_text(message)
        if redacted != message:
            record.msg, record.args = redacted, ()
        return True


_REDACTING_FILTER = _RedactingFilter()
if not any(isinstance(f, _RedactingFilter) for f in logging.getLogger("httpx2").filters):
    logging.getLogger("httpx2").addFilter(_REDACTING_FILTER)


class _AnswerLimitError(Exception):
    """An HTTP body over ``max_answer_bytes``, or slower than the body deadline."""


class _BadResponse(Exception):
    """A body that parsed but is not the object the endpoint returns (e.g. no ``choices``)."""


#: What a misbehaving server's body can raise inside the ``openai`` package (JSON that is not
#: JSON or not UTF-8, absurd nesting, the wrong shapes) or in the capped reader.
_BAD_BODY: tuple[type[BaseException], ...] = (
    _AnswerLimitError,
    _BadResponse,
    ValueError,  # json.JSONDecodeError, UnicodeDecodeError, pydantic errors
    RecursionError,
    TypeError,
    AttributeError,
    KeyError,
    IndexError,
    OverflowError,
    httpx2.HTTPError,
    openai.APIResponseValidationError,
)


def _read_capped(
    response: httpx2.Response,
    max_bytes: int,
    timeout_s: float,
    clock: Callable[[], float] = time.monotonic,
) -> bytes:
    """The decoded body of a streamed ``response``, reading at most ``max_bytes`` of it.

    Raises:
        _AnswerLimitError: the declared or decoded length exceeds ``max_bytes`` (reading
            stops there), or the body took longer than ``timeout_s`` seconds to arrive.
    """
    declared = response.headers.get("content-length", "").strip()
    if declared.isdigit() and int(declared) > max_bytes:
        raise _AnswerLimitError(
            f"the answer is {int(declared)} bytes, over the limit of {max_bytes} bytes "
            "(llm.max_answer_bytes)"
        )
    deadline = clock() + timeout_s
    chunks: list[bytes] = []
    total = 0
    for chunk in response.iter_bytes():
        total += len(chunk)
        if total > max_bytes:
            raise _AnswerLimitError(
                f"the answer exceeds the limit of {max_bytes} bytes (llm.max_answer_bytes); cut off"
            )
        if clock() > deadline:
            raise _AnswerLimitError(f"the answer body took over {timeout_s:g} s to arrive; cut off")
        chunks.append(chunk)
    return b"".join(chunks)


class _CappedHttpClient(openai.DefaultHttpxClient):
    """The ``openai`` package's HTTP client, reading at most ``max_bytes`` of each answer.

    Every non-streamed answer is read by :func:`_read_capped` (decoded chunk by chunk, so an
    oversized body is dropped after ``max_bytes``, not held whole in memory) and handed to
    the ``openai`` package as a read response.
    """

    def __init__(self, *, max_bytes: int, body_timeout_s: float, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.max_bytes = int(max_bytes)
        self.body_timeout_s = float(body_timeout_s)

    def send(self, request: httpx2.Request, *, stream: bool = False, **kwargs: Any) -> Any:
        response = super().send(request, stream=True, **kwargs)
        if stream:
            return response
        try:
            body = _read_capped(response, self.max_bytes, self.body_timeout_s)
        finally:
            response.close()
        headers = [
            (k, v) for k, v in response.headers.multi_items() if k.lower() not in _BODY_HEADERS
        ]
        capped = httpx2.Response(
            response.status_code,
            headers=headers,
            content=body,
            request=request,
            extensions=response.extensions,
        )
        capped.elapsed = response.elapsed
        return capped


def _check_choices(resp: Any) -> None:
    """Raise :class:`_BadResponse` unless ``resp`` is a completion object with a ``choices``
    list (a text body, a JSON list, an object without ``choices``)."""
    if isinstance(resp, str | bytes) or not isinstance(getattr(resp, "choices", None), list):
        raise _BadResponse("the answer is not a completion object (no 'choices' list)")


class LLMCircuitOpenError(CircuitOpenError, LLMError):
    """A call refused because the server's circuit is open: an LLMError, like every failure."""


class _Rejected(LLMError):
    """The server answered a non-retryable HTTP error (a request it will not serve)."""

    def __init__(self, message: str, status: int, detail: str) -> None:
        super().__init__(message)
        self.status = status
        self.detail = detail


def _schema_name(schema: Mapping[str, Any]) -> str:
    name = re.sub(r"[^A-Za-z0-9_-]+", "_", str(schema.get("title") or "answer"))[:64]
    return name or "answer"


def _content(resp: Any) -> str:
    """The first choice's message text ('' when the server sent none)."""
    try:
        content = resp.choices[0].message.content
    except (AttributeError, IndexError, TypeError):
        return ""
    return content if isinstance(content, str) else ""


def _usage(resp: Any, prompt: str, answer: str) -> tuple[int, int]:
    """(prompt_tokens, completion_tokens) from the response's usage, else estimated."""
    usage = getattr(resp, "usage", None)
    p = _count(getattr(usage, "prompt_tokens", None))
    c = _count(getattr(usage, "completion_tokens", None))
    return (
        p if p is not None else estimate_tokens(prompt),
        c if c is not None else estimate_tokens(answer),
    )


def _count(value: Any) -> int | None:
    """A usage field as a token count (a non-negative int, not a bool); None otherwise."""
    if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
        return int(value)
    return None


def _with_schema_hint(
    messages: list[dict[str, Any]], schema: Mapping[str, Any]
) -> list[dict[str, Any]]:
    """``messages`` with the schema spelled out at the end of the last user message."""
    hint = "\n\nAnswer with only a JSON object that matches this JSON schema:\n" + json.dumps(
        schema, ensure_ascii=False
    )
    out = [dict(m) for m in messages]
    for m in reversed(out):
        if m.get("role") != "user":
            continue
        content = m.get("content")
        if isinstance(content, str):
            m["content"] = content + hint
        elif isinstance(content, list):
            m["content"] = [*content, {"type": "text", "text": hint.strip()}]
        else:
            continue
        return out
    return [*out, {"role": "user", "content": hint.strip()}]


def _corrective(problem: str, schema: Mapping[str, Any]) -> str:
    return (
        f"Your previous answer could not be used: {problem[:300]}. Reply with only a JSON "
        f"object that matches this JSON schema: {json.dumps(schema, ensure_ascii=False)}"
    )


def _continuation_logprob(lp: Any, start: int, end: int) -> float | None:
    """Sum of the token log-probs covering characters ``[start, end)`` of the echoed text.

    ``lp`` is a completions ``logprobs`` object (``tokens``, ``token_logprobs``,
    ``text_offset``). A token counts when it starts inside the range; if none does (one token
    straddles the boundary), the token that overlaps the range's start counts. None when the
    echo is missing (the first token does not start at offset 0), has no log-probs, is
    malformed (wrong types) or sums to a non-finite value.
    """
    try:
        value = _logprob_sum(lp, start, end)
    except (TypeError, ValueError, OverflowError, AttributeError):
        return None  # a malformed logprobs object: no usable log-probs
    return value if value is not None and math.isfinite(value) else None


def _logprob_sum(lp: Any, start: int, end: int) -> float | None:
    """:func:`_continuation_logprob` without the guard against malformed objects."""
    tokens = list(getattr(lp, "tokens", None) or [])
    logprobs = list(getattr(lp, "token_logprobs", None) or [])
    offsets = getattr(lp, "text_offset", None)
    if not tokens or len(logprobs) != len(tokens):
        return None
    if offsets is None or len(offsets) != len(tokens):
        offsets, pos = [], 0
        for tok in tokens:
            offsets.append(pos)
            pos += len(str(tok))
    offsets = [int(o) for o in offsets]
    if offsets[0] != 0:
        return None
    picked = [i for i, off in enumerate(offsets) if start <= off < end]
    if not picked:
        picked = [
            i
            for i, off in enumerate(offsets)
            if off < start < off + max(1, len(str(tokens[i]))) and off < end
        ][:1]
    values = [logprobs[i] for i in picked if logprobs[i] is not None]
    if not picked or len(values) != len(picked):
        return None
    return float(sum(float(v) for v in values))


class OpenAIClient:
    """An :class:`~cognav.reasoning.llm.base.LLMClient` over an OpenAI-compatible server.

    Args:
        config: the settings (``base_url``, ``model``, ``api_key_env``, ``timeout_s``,
            ``max_retries``, ``backoff_s``, ``temperature``, ``seed``, ``log_path``,
            ``breaker_failures``, ``breaker_cooldown_s``, ``max_answer_bytes``).
        log: the call log to append to (default: a new one with ``config.log_path`` as sink).
        clock: monotonic seconds for the circuit breaker (tests inject a fake one).
        what: what the server is, in the breaker's log line (``"VLM server"``).

    Raises:
        LLMConfigError: no API key for the hosted API, or ``$OPENAI_BASE_URL`` carries
            credentials.

    Messages may carry OpenAI image parts (``{"type": "image_url", ...}``) in their content,
    as :class:`~cognav.reasoning.vlm.VLMClient` sends.
    """

    backend = "openai"

    def __init__(
        self,
        config: LLMConfig,
        *,
        log: CallLog | None = None,
        clock: Callable[[], float] = time.monotonic,
        what: str = "LLM server",
    ) -> None:
        self.config = config
        self.model = config.model
        self._log = log if log is not None else CallLog(config.log_path)
        http_client = _CappedHttpClient(
            max_bytes=config.max_answer_bytes,
            body_timeout_s=config.timeout_s,
            timeout=config.timeout_s,
        )
        self._client: Any = openai.OpenAI(
            api_key=config.api_key(),
            base_url=config.base_url,
            timeout=config.timeout_s,
            max_retries=0,
            http_client=http_client,
        )
        raw_endpoint = str(self._client.base_url).rstrip("/")
        if url_has_credentials(raw_endpoint):
            self._client.close()
            raise LLMConfigError(
                "OPENAI_BASE_URL: credentials in the URL are not allowed; put the key in the "
                "variable named by api_key_env"
            )
        #: The API root the requests go to, redacted (named in every error and log line).
        self.endpoint = redact_url(raw_endpoint)
        #: Skips the server after ``breaker_failures`` consecutive failed attempts.
        self.breaker = CircuitBreaker(
            self.endpoint,
            failure_threshold=config.breaker_failures,
            cooldown_s=config.breaker_cooldown_s,
            clock=clock,
            what=what,
            error=LLMCircuitOpenError,
        )
        self._json_mode = 0
        self._scoring_ok: bool | None = None
        self._score_max_tokens = 0
        self._batch_scoring = True

    def close(self) -> None:
        """Close the HTTP connection pool (the client is unusable afterwards)."""
        self._client.close()

    def __enter__(self) -> OpenAIClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- protocol -------------------------------------------------------------------------

    @property
    def calls(self) -> list[LLMCall]:
        """Every logged call, oldest first."""
        return self._log.calls

    @property
    def log(self) -> CallLog:
        """The call log (with its totals: ``log.summary()``)."""
        return self._log

    @property
    def json_mode(self) -> str:
        """The structured-output mode currently used (``json_schema``, ``json_object``,
        ``text``): the first the server accepted."""
        return JSON_MODES[self._json_mode]

    def chat(
        self,
        messages: Sequence[Mapping[str, Any]],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> str:
        """The assistant's text answer to ``messages``.

        ``temperature`` None: ``config.temperature``. Raises LLMError after the bounded
        retries.
        """
        msgs = [dict(m) for m in messages]
        params = self._params(temperature, max_tokens)
        prompt = render_messages(msgs)
        resp, latency = self._send(
            "chat", params, prompt, lambda: self._create(msgs, params), check=_check_choices
        )
        answer = _content(resp)
        self._log_ok("chat", params, prompt, answer, resp, latency)
        return answer

    def chat_json(
        self,
        messages: Sequence[Mapping[str, Any]],
        schema: Mapping[str, Any],
        *,
        temperature: float | None = None,
        max_tokens: int = 256,
    ) -> dict[str, Any]:
        """A JSON object answer validated against ``schema`` (see the module docstring).

        Makes at most ``max_retries + 1`` answered requests (plus one rejected request per
        unsupported ``response_format`` the first time); raises LLMError when none is valid.
        """
        schema = dict(schema)
        convo = [dict(m) for m in messages]
        attempts = self.config.max_retries + 1
        problem = ""
        attempt = 0
        while attempt < attempts:
            mode = JSON_MODES[self._json_mode]
            sent = convo if mode == "json_schema" else _with_schema_hint(convo, schema)
            params = {
                **self._params(temperature, max_tokens),
                "schema": _schema_name(schema),
                "response_format": mode,
                "attempt": attempt + 1,
            }
            prompt = render_messages(sent)
            fmt = self._response_format(mode, schema)
            try:
                resp, latency = self._send(
                    "json",
                    params,
                    prompt,
                    functools.partial(self._create, sent, params, fmt),
                    check=_check_choices,
                )
            except _Rejected as exc:
                if mode == "text" or exc.status not in _REJECTED:
                    raise
                self._json_mode += 1
                logger.warning(
                    "%s: the server rejects response_format %r (HTTP %d: %s); using %r from now on",
                    self.endpoint,
                    mode,
                    exc.status,
                    exc.detail[:120],
                    JSON_MODES[self._json_mode],
                )
                continue
            answer = _content(resp)
            try:
                value = parse_answer(answer, schema)
            except AnswerError as exc:
                problem = str(exc)
                self._log_fail("json", params, prompt, answer, resp, latency, problem)
                convo = [
                    *convo,
                    {"role": "assistant", "content": clip_text(answer, REASK_QUOTE_CHARS)},
                    {"role": "user", "content": _corrective(problem, schema)},
                ]
                attempt += 1
                if attempt < attempts:
                    logger.warning(
                        "%s: answer %d/%d from %s is not valid (%s); asking again",
                        self.endpoint,
                        attempt,
                        attempts,
                        self.model,
                        problem[:120],
                    )
                continue
            self._log_ok(
                "json", params, prompt, json.dumps(value, ensure_ascii=False), resp, latency
            )
            return value
        raise LLMError(
            f"{self.endpoint}: no valid JSON answer from model {self.model!r} after "
            f"{attempts} attempts ({problem[:200]})"
        )

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        """Total natural-log probability of each continuation given ``prompt``.

        Uses the completions endpoint with ``echo=True, logprobs=1, max_tokens=0`` (retried
        with ``max_tokens=1`` if the server refuses 0; generated tokens are ignored). Raises
        LLMError ``"... does not support scoring"`` when the server has no such endpoint or
        returns no prompt log-probs.
        """
        conts = [str(c) for c in continuations]
        if not conts:
            return []
        if self._scoring_ok is False:
            raise self._no_scoring("unsupported (found on an earlier call)")
        texts = [prompt + c for c in conts]
        params: dict[str, Any] = {
            "continuations": conts,
            "echo": True,
            "logprobs": 1,
            "max_tokens": self._score_max_tokens,
        }
        scores: list[float | None] | None = None
        if self._batch_scoring:
            scores = self._score_request(prompt, params, texts)
            if scores is None:
                self._batch_scoring = False
        if scores is None:
            scores = []
            for text, cont in zip(texts, conts, strict=True):
                got = self._score_request(prompt, {**params, "continuations": [cont]}, [text])
                if got is None:
                    raise self._no_scoring("the server returned no choice for the prompt")
                scores.extend(got)
        result = [s for s in scores if s is not None]
        if len(result) != len(scores):
            self._scoring_ok = False
            raise self._no_scoring("the response has no echoed prompt log-probs")
        self._scoring_ok = True
        return result

    def models(self) -> list[str]:
        """The model ids the server lists (``GET /models``); a quick connection check."""
        resp, _latency = self._send(
            "chat", {"request": "models"}, "", self._client.models.list, log=False
        )
        data = getattr(resp, "data", None) or []
        return [str(getattr(m, "id", m)) for m in data]

    # -- internals ------------------------------------------------------------------------

    def _params(self, temperature: float | None, max_tokens: int) -> dict[str, Any]:
        t = self.config.temperature if temperature is None else float(temperature)
        params: dict[str, Any] = {"temperature": t, "max_tokens": int(max_tokens)}
        if self.config.seed is not None:
            params["seed"] = self.config.seed
        return params

    @staticmethod
    def _response_format(mode: str, schema: Mapping[str, Any]) -> dict[str, Any] | None:
        if mode == "json_schema":
            return {
                "type": "json_schema",
                "json_schema": {"name": _schema_name(schema), "schema": dict(schema)},
            }
        if mode == "json_object":
            return {"type": "json_object"}
        return None

    def _create(
        self,
        messages: list[dict[str, Any]],
        params: Mapping[str, Any],
        response_format: dict[str, Any] | None = None,
    ) -> Any:
        kwargs: dict[str, Any] = {
            "model": self.model,
            "messages": messages,
            "temperature": params["temperature"],
            "max_tokens": params["max_tokens"],
        }
        if "seed" in params:
            kwargs["seed"] = params["seed"]
        if response_format is not None:
            kwargs["response_format"] = response_format
        return self._client.chat.completions.create(**kwargs)

    def _score_request(
        self, prompt: str, params: dict[str, Any], texts: list[str]
    ) -> list[float | None] | None:
        """The continuation log-prob of each of ``texts`` (None where the response has no
        echoed log-probs); None if the server returned the wrong number of choices."""

        def send() -> Any:
            return self._client.completions.create(
                model=self.model,
                prompt=texts if len(texts) > 1 else texts[0],
                echo=True,
                logprobs=1,
                max_tokens=self._score_max_tokens,
                temperature=0.0,
            )

        try:
            resp, latency = self._send("score", params, prompt, send, check=_check_choices)
        except _Rejected as exc:
            if (
                self._score_max_tokens == 0
                and exc.status in (400, 422)
                and "max_tokens" in exc.detail
            ):
                self._score_max_tokens = 1
                return self._score_request(prompt, {**params, "max_tokens": 1}, texts)
            if exc.status in _REJECTED:
                self._scoring_ok = False
                raise self._no_scoring(f"HTTP {exc.status}: {exc.detail[:160]}") from None
            raise
        choices = list(getattr(resp, "choices", None) or [])
        with contextlib.suppress(TypeError, ValueError, OverflowError):  # malformed indices:
            choices.sort(key=lambda c: int(getattr(c, "index", 0) or 0))  # the server's order
        if len(choices) != len(texts):
            self._log_fail("score", params, prompt, "", resp, latency, "wrong number of choices")
            return None
        scores = [
            _continuation_logprob(getattr(c, "logprobs", None), len(prompt), len(t))
            for c, t in zip(choices, texts, strict=True)
        ]
        answer = json.dumps(scores)
        if any(s is None for s in scores):
            self._log_fail("score", params, prompt, answer, resp, latency, "no prompt log-probs")
        else:
            self._log_ok("score", params, prompt, answer, resp, latency)
        return scores

    def _no_scoring(self, why: str) -> LLMError:
        return LLMError(
            f"{self.endpoint} (model {self.model!r}) does not support scoring "
            f"(completions with echo and logprobs): {why}"
        )

    def _send(
        self,
        kind: str,
        params: Mapping[str, Any],
        prompt: str,
        request: Callable[[], Any],
        *,
        log: bool = True,
        check: Callable[[Any], None] | None = None,
    ) -> tuple[Any, float]:
        """``request()`` with the bounded retries; returns (response, latency_s).

        ``check(response)`` raises :class:`_BadResponse` for a body of the wrong shape (a
        failed attempt, like a transport failure). Every failed attempt is logged and counted
        by the circuit breaker; once it is open no further attempt is made.

        Raises:
            _Rejected: a non-retryable HTTP status (an LLMError).
            CircuitOpenError: the circuit was open before the first attempt (an LLMError).
            LLMError: authentication failed, or the retries are spent (or the circuit opened).
        """
        attempts = self.config.max_retries + 1
        why = ""
        made = 0
        for attempt in range(attempts):
            if not self.breaker.allow():
                refusal = self.breaker.refusal()
                if made:
                    break  # opened by another thread's failures: stop with the last reason
                if log:
                    self._log_error(kind, params, prompt, 0.0, str(refusal), reached=False)
                raise refusal
            made += 1
            t0 = time.perf_counter()
            reached = True
            try:
                resp = request()
                if check is not None:
                    check(resp)
            except openai.APIStatusError as exc:
                latency = time.perf_counter() - t0
                status = int(exc.status_code)
                detail = redact_text(_detail(exc))
                if log:
                    self._log_error(kind, params, prompt, latency, f"HTTP {status}: {detail}")
                if status in (401, 403):
                    self.breaker.record_success()  # the server answers; the key is wrong
                    present = "set" if os.environ.get(self.config.api_key_env) else "not set"
                    raise LLMError(
                        f"{self.endpoint}: authentication failed (HTTP {status}); the API key "
                        f"is read from the environment variable {self.config.api_key_env} "
                        f"({present})"
                    ) from None
                if status not in _RETRYABLE and status < 500:
                    self.breaker.record_success()
                    raise _Rejected(
                        f"{self.endpoint}: HTTP {status} from model {self.model!r}: {detail}",
                        status,
                        detail,
                    ) from None
                why = f"HTTP {status}: {detail}"
            except openai.APITimeoutError as exc:
                latency = time.perf_counter() - t0
                reached = not isinstance(exc.__cause__, _UNREACHED)
                why = f"timed out after {self.config.timeout_s:g} s"
                if log:
                    self._log_error(kind, params, prompt, latency, why, reached=reached)
            except openai.APIConnectionError as exc:
                latency = time.perf_counter() - t0
                reached = not isinstance(exc.__cause__, _UNREACHED)
                why = redact_text(f"connection failed ({exc.__cause__ or exc})")
                if log:
                    self._log_error(kind, params, prompt, latency, why, reached=reached)
            except _BAD_BODY as exc:
                latency = time.perf_counter() - t0
                own = isinstance(exc, _AnswerLimitError | _BadResponse)
                detail = str(exc) if own else f"{type(exc).__name__}: {exc}"
                why = redact_text(f"unusable answer ({detail[:300]})")
                if log:
                    self._log_error(kind, params, prompt, latency, why)
            except openai.OpenAIError as exc:
                latency = time.perf_counter() - t0
                why = redact_text(f"{type(exc).__name__}: {exc}")
                if log:
                    self._log_error(kind, params, prompt, latency, why)
                raise LLMError(f"{self.endpoint}: {kind} request failed: {why}") from None
            else:
                self.breaker.record_success()
                return resp, time.perf_counter() - t0
            self.breaker.record_failure(why)
            if self.breaker.state == "open":
                break  # fail fast: the caller falls back at once
            if attempt + 1 < attempts:
                delay = min(_MAX_DELAY_S, self.config.backoff_s * 2.0**attempt)
                logger.warning(
                    "%s: %s request %d/%d failed (%s); retrying in %.2f s",
                    self.endpoint,
                    kind,
                    attempt + 1,
                    attempts,
                    why[:160],
                    delay,
                )
                time.sleep(delay)
        opened = "; circuit open, skipping the server" if self.breaker.state == "open" else ""
        raise LLMError(
            f"{self.endpoint}: {kind} request to model {self.model!r} failed after "
            f"{made} attempt{'s' if made > 1 else ''}: {why[:200]}{opened}"
        )

    def _log_ok(
        self,
        kind: str,
        params: Mapping[str, Any],
        prompt: str,
        answer: str,
        resp: Any,
        latency: float,
    ) -> None:
        p, c = _usage(resp, prompt, answer)
        self._log.append(
            LLMCall(
                self.backend, self.model, kind, dict(params), prompt, answer, p, c, latency, True
            )
        )

    def _log_fail(
        self,
        kind: str,
        params: Mapping[str, Any],
        prompt: str,
        answer: str,
        resp: Any,
        latency: float,
        error: str,
    ) -> None:
        p, c = _usage(resp, prompt, answer)
        self._log.append(
            LLMCall(
                self.backend,
                self.model,
                kind,
                dict(params),
                prompt,
                answer,
                p,
                c,
                latency,
                False,
                error,
            )
        )

    def _log_error(
        self,
        kind: str,
        params: Mapping[str, Any],
        prompt: str,
        latency: float,
        error: str,
        *,
        reached: bool = True,
    ) -> None:
        """A failed attempt; ``reached`` False (connection refused, circuit open): 0 tokens."""
        self._log.append(
            LLMCall(
                self.backend,
                self.model,
                kind,
                dict(params),
                prompt,
                "",
                estimate_tokens(prompt) if reached else 0,
                0,
                latency,
                False,
                error,
            )
        )


def _detail(exc: openai.APIStatusError) -> str:
    """The server's error message (from an OpenAI-style error body when there is one)."""
    body = getattr(exc, "body", None)
    if isinstance(body, Mapping):
        err = body.get("error", body)
        if isinstance(err, Mapping) and err.get("message"):
            return str(err["message"])[:300]
        if isinstance(err, str):
            return err[:300]
    return str(getattr(exc, "message", exc))[:300]
