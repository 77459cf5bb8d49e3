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
  about four characters per token) and its latency.

The API key comes only from the environment variable named by ``LLMConfig.api_key_env``;
it is never logged.
"""

from __future__ import annotations

import functools
import json
import logging
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import openai

from cognav.reasoning.llm.base import CallLog, LLMCall, LLMError, estimate_tokens, render_messages
from cognav.reasoning.llm.config import LLMConfig
from cognav.reasoning.llm.jsonparse import AnswerError, parse_answer

__all__ = ["JSON_MODES", "OpenAIClient"]

logger = logging.getLogger(__name__)

#: The structured-output modes tried in order by :meth:`OpenAIClient.chat_json`.
JSON_MODES: tuple[str, ...] = ("json_schema", "json_object", "text")
_RETRYABLE = frozenset({408, 409, 425, 429})
_REJECTED = frozenset({400, 404, 405, 415, 422, 501})
_MAX_DELAY_S = 30.0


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
    p = getattr(usage, "prompt_tokens", None)
    c = getattr(usage, "completion_tokens", None)
    return (
        int(p) if isinstance(p, int) else estimate_tokens(prompt),
        int(c) if isinstance(c, int) else estimate_tokens(answer),
    )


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
    echo is missing (the first token does not start at offset 0) or has no log-probs.
    """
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
            ``max_retries``, ``backoff_s``, ``temperature``, ``seed``, ``log_path``).
        log: the call log to append to (default: a new one with ``config.log_path`` as sink).

    Messages may carry OpenAI image parts (``{"type": "image_url", ...}``) in their content,
    as :class:`~cognav.reasoning.vlm.VLMClient` sends.
    """

    backend = "openai"

    def __init__(self, config: LLMConfig, *, log: CallLog | None = None) -> None:
        self.config = config
        self.model = config.model
        self._log = log if log is not None else CallLog(config.log_path)
        self._client: Any = openai.OpenAI(
            api_key=config.api_key(),
            base_url=config.base_url,
            timeout=config.timeout_s,
            max_retries=0,
        )
        #: The API root the requests go to (named in every error).
        self.endpoint = str(self._client.base_url).rstrip("/")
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
        resp, latency = self._send("chat", params, prompt, lambda: self._create(msgs, params))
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
                    "json", params, prompt, functools.partial(self._create, sent, params, fmt)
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
                    {"role": "assistant", "content": answer},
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
            resp, latency = self._send("score", params, prompt, send)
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
        choices.sort(key=lambda c: int(getattr(c, "index", 0) or 0))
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
    ) -> tuple[Any, float]:
        """``request()`` with the bounded retries; returns (response, latency_s).

        Failed attempts are logged. Raises :class:`_Rejected` (an LLMError) for a
        non-retryable HTTP status, LLMError when the retries are spent.
        """
        attempts = self.config.max_retries + 1
        for attempt in range(attempts):
            t0 = time.perf_counter()
            try:
                resp = request()
            except openai.APIStatusError as exc:
                latency = time.perf_counter() - t0
                status = int(exc.status_code)
                detail = _detail(exc)
                if log:
                    self._log_error(kind, params, prompt, latency, f"HTTP {status}: {detail}")
                if status in (401, 403):
                    present = "set" if os.environ.get(self.config.api_key_env) else "not set"
                    raise LLMError(
                        f"{self.endpoint}: authentication failed (HTTP {status}); the API key "
                        f"is read from the environment variable {self.config.api_key_env} "
                        f"({present})"
                    ) from None
                if status not in _RETRYABLE and status < 500:
                    raise _Rejected(
                        f"{self.endpoint}: HTTP {status} from model {self.model!r}: {detail}",
                        status,
                        detail,
                    ) from None
                why = f"HTTP {status}: {detail}"
            except openai.APITimeoutError:
                latency = time.perf_counter() - t0
                why = f"timed out after {self.config.timeout_s:g} s"
                if log:
                    self._log_error(kind, params, prompt, latency, why)
            except openai.APIConnectionError as exc:
                latency = time.perf_counter() - t0
                why = f"connection failed ({exc.__cause__ or exc})"
                if log:
                    self._log_error(kind, params, prompt, latency, why)
            except openai.OpenAIError as exc:
                latency = time.perf_counter() - t0
                why = f"{type(exc).__name__}: {exc}"
                if log:
                    self._log_error(kind, params, prompt, latency, why)
                raise LLMError(f"{self.endpoint}: {kind} request failed: {why}") from None
            else:
                return resp, time.perf_counter() - t0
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
        raise LLMError(
            f"{self.endpoint}: {kind} request to model {self.model!r} failed after "
            f"{attempts} attempt{'s' if attempts > 1 else ''}: {why[:200]}"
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
        self, kind: str, params: Mapping[str, Any], prompt: str, latency: float, error: str
    ) -> None:
        self._log.append(
            LLMCall(
                self.backend,
                self.model,
                kind,
                dict(params),
                prompt,
                "",
                estimate_tokens(prompt),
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
