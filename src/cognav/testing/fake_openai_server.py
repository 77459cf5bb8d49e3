"""A scripted OpenAI-compatible HTTP server on 127.0.0.1, for tests (real sockets, no network).

It serves, on an ephemeral port, in a background thread, until closed:

* ``POST /v1/chat/completions`` -- answers from a script: a queue of :class:`Reply` (or
  plain strings), or a callable ``(request_json) -> Reply | str``. A reply can be any text
  (malformed JSON, options that do not exist), an HTTP error status (500, 429, ...) and can
  be delayed (for timeout tests). ``response_format`` ``json_schema`` / ``json_object`` can
  be rejected with HTTP 400, as servers without structured output do; rejected requests do
  not consume the script.
* ``POST /v1/completions`` -- echo + logprobs scoring: the text is split into whitespace-led
  word tokens and each token gets ``token_logprob(context, token)``; ``scoring="missing"``
  answers 404, ``scoring="no_logprobs"`` returns no log-probs.
* ``GET /v1/models`` -- the one model.

Misbehaving servers, for hardening tests (:class:`Reply` constructors): a 200
``application/json`` body that is not JSON (:meth:`Reply.not_json`) or not UTF-8
(:meth:`Reply.not_utf8`), a huge body streamed without being built in memory
(:meth:`Reply.huge`, with or without a ``Content-Length``), a request that is never answered
(:meth:`Reply.hang`), a body sent one byte at a time (:meth:`Reply.trickle`) and a
connection closed without an answer (:meth:`Reply.drop`). :attr:`FakeOpenAIServer.sent_bytes`
records how many body bytes each chat answer actually got onto the wire.

Every request is recorded (:attr:`FakeOpenAIServer.requests`). Use it as a context manager::

    with FakeOpenAIServer(["{\\"state\\": \\"BS\\"}"]) as server:
        config = LLMConfig(backend="openai", model="fake", base_url=server.base_url)
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler
from typing import Any, ClassVar, Literal

from cognav.testing.loopback import LoopbackHTTPServer, LoopbackServer

__all__ = ["FakeOpenAIServer", "RecordedRequest", "Reply", "ReplySpec", "tokenize"]


@dataclass(frozen=True)
class Reply:
    """One scripted chat answer.

    ``content``: the assistant text; ``status``: HTTP status (non-200 sends an OpenAI-style
    error body with ``error``); ``delay_s``: seconds to wait before answering; ``usage``:
    include a ``usage`` block (False: the client must estimate tokens); ``body``: a raw JSON
    body sent instead of the normal one.

    Misbehaviour (use the constructors below): ``raw``: these exact body bytes, with
    ``content_type``; ``huge_bytes``: a chat completion whose content pads the body to this
    many bytes, streamed in 64 KiB pieces (``declare_length`` False: no ``Content-Length``,
    the body ends when the connection closes); ``never_answer``: never answer (until the
    server closes); ``byte_delay_s``: send the body one byte at a time with this pause
    between bytes; ``drop_connection``: close the connection without a response.
    """

    content: str = ""
    status: int = 200
    delay_s: float = 0.0
    error: str = "scripted server error"
    usage: bool = True
    body: Mapping[str, Any] | None = None
    raw: bytes | None = None
    content_type: str = "application/json"
    huge_bytes: int = 0
    declare_length: bool = True
    never_answer: bool = False
    byte_delay_s: float = 0.0
    drop_connection: bool = False

    @classmethod
    def not_json(cls, text: str = "<html><body>502 Bad Gateway</body></html>") -> Reply:
        """HTTP 200 ``application/json`` whose body is ``text`` (not JSON)."""
        return cls(raw=text.encode("utf-8"))

    @classmethod
    def not_utf8(cls) -> Reply:
        """HTTP 200 ``application/json`` whose body is not UTF-8 (Latin-1 bytes in a string)."""
        return cls(raw=b'{"choices": [{"message": {"content": "caf\xe9 \xff\xfe"}}]}')

    @classmethod
    def huge(cls, n_bytes: int, *, declare_length: bool = True) -> Reply:
        """A valid chat completion of about ``n_bytes`` bytes (its content is ``x`` x N)."""
        return cls(huge_bytes=int(n_bytes), declare_length=declare_length)

    @classmethod
    def hang(cls) -> Reply:
        """A request that is never answered (the client must time out)."""
        return cls(never_answer=True)

    @classmethod
    def trickle(cls, content: str, byte_delay_s: float = 0.05) -> Reply:
        """A valid answer sent one byte every ``byte_delay_s`` seconds."""
        return cls(content=content, byte_delay_s=float(byte_delay_s))

    @classmethod
    def drop(cls) -> Reply:
        """The connection is closed without any response."""
        return cls(drop_connection=True)


ReplySpec = Reply | str
ScoringMode = Literal["echo", "no_logprobs", "missing"]


@dataclass(frozen=True)
class RecordedRequest:
    """A request the server received: ``body`` is the parsed JSON (None for GET)."""

    method: str
    path: str
    headers: dict[str, str]
    body: dict[str, Any] | None
    time: float = field(default_factory=time.monotonic)


_TOKEN = re.compile(r"\s*\S+|\s+")
_PIECE = 64 * 1024


def tokenize(text: str) -> list[tuple[str, int]]:
    """Whitespace-led word tokens of ``text`` with their character offsets."""
    return [(m.group(), m.start()) for m in _TOKEN.finditer(text)]


def default_token_logprob(context: str, token: str) -> float:
    """A deterministic stand-in log-probability: longer words are less likely."""
    return -(0.5 + 0.25 * len(token.strip()))


class _Handler(BaseHTTPRequestHandler):
    server: LoopbackHTTPServer

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (stdlib name)
        """Silent (tests read :attr:`FakeOpenAIServer.requests` instead)."""

    def do_GET(self) -> None:  # noqa: N802 (stdlib name)
        self.server.fake._handle(self, "GET")

    def do_POST(self) -> None:  # noqa: N802 (stdlib name)
        self.server.fake._handle(self, "POST")


class FakeOpenAIServer(LoopbackServer):
    """A scripted OpenAI-compatible server (see the module docstring).

    Args:
        script: chat replies, in order, or a callable ``(request_json) -> Reply | str``.
        model: the model id listed by ``/v1/models`` and echoed in responses.
        default: the reply once a queue script is exhausted (None: HTTP 500, and the request
            is noted in :attr:`unexpected`).
        reject_json_schema: answer ``response_format: json_schema`` with HTTP 400.
        reject_json_object: answer ``response_format: json_object`` with HTTP 400.
        scoring: ``"echo"`` (completions with echo + logprobs), ``"no_logprobs"`` (the
            completions endpoint ignores logprobs) or ``"missing"`` (HTTP 404).
        reject_zero_max_tokens: answer completions with ``max_tokens: 0`` with HTTP 400.
        token_logprob: ``(context, token) -> float`` for scoring (default: by word length).
        api_key: require ``Authorization: Bearer <api_key>`` (HTTP 401 otherwise).
    """

    handler: ClassVar[type[BaseHTTPRequestHandler]] = _Handler

    def __init__(
        self,
        script: Iterable[ReplySpec] | Callable[[dict[str, Any]], ReplySpec] = (),
        *,
        model: str = "fake-model",
        default: ReplySpec | None = None,
        reject_json_schema: bool = False,
        reject_json_object: bool = False,
        scoring: ScoringMode = "echo",
        reject_zero_max_tokens: bool = False,
        token_logprob: Callable[[str, str], float] = default_token_logprob,
        api_key: str | None = None,
    ) -> None:
        self.model = model
        self.default = default
        self.reject_json_schema = reject_json_schema
        self.reject_json_object = reject_json_object
        self.scoring: ScoringMode = scoring
        self.reject_zero_max_tokens = reject_zero_max_tokens
        self.token_logprob = token_logprob
        self.api_key = api_key
        self._callable: Callable[[dict[str, Any]], ReplySpec] | None = None
        self._queue: deque[ReplySpec] = deque()
        if callable(script):
            self._callable = script
        else:
            self._queue.extend(script)
        self._lock = threading.Lock()
        self._requests: list[RecordedRequest] = []
        #: Chat requests that found the script exhausted (answered with HTTP 500).
        self.unexpected: list[RecordedRequest] = []
        #: Body bytes written for each chat answer, in order (a client that stops reading
        #: makes a huge answer's count stop short of its size).
        self.sent_bytes: list[int] = []
        super().__init__()

    @property
    def base_url(self) -> str:
        """``http://127.0.0.1:PORT/v1``."""
        return f"http://127.0.0.1:{self.port}/v1"

    # -- script and records

    def push(self, *replies: ReplySpec) -> None:
        """Append replies to a queue script."""
        with self._lock:
            self._queue.extend(replies)

    @property
    def requests(self) -> list[RecordedRequest]:
        """Every request received, in order."""
        with self._lock:
            return list(self._requests)

    def requests_to(self, path_suffix: str) -> list[RecordedRequest]:
        """The POST/GET requests whose path ends with ``path_suffix``."""
        return [r for r in self.requests if r.path.rstrip("/").endswith(path_suffix)]

    @property
    def chat_requests(self) -> list[RecordedRequest]:
        """The chat-completions requests, in order."""
        return self.requests_to("/chat/completions")

    def _next_reply(self, body: dict[str, Any], record: RecordedRequest) -> Reply:
        with self._lock:
            if self._callable is not None:
                spec: ReplySpec | None = None
            elif self._queue:
                spec = self._queue.popleft()
            else:
                spec = self.default
                if spec is None:
                    self.unexpected.append(record)
                    return Reply(status=500, error="fake server: the script is exhausted")
        if self._callable is not None:
            spec = self._callable(body)
        assert spec is not None
        return Reply(content=spec) if isinstance(spec, str) else spec

    # -- HTTP

    def _handle(self, h: _Handler, method: str) -> None:
        # A client that gave up (a timeout test) needs no answer.
        with contextlib.suppress(BrokenPipeError, ConnectionResetError, TimeoutError):
            self._dispatch(h, method)

    def _dispatch(self, h: _Handler, method: str) -> None:
        path = h.path.split("?", 1)[0].rstrip("/")
        body: dict[str, Any] | None = None
        raw = b""
        if method == "POST":
            length = int(h.headers.get("Content-Length") or 0)
            raw = h.rfile.read(length) if length > 0 else b""
        if raw:
            try:
                parsed = json.loads(raw)
            except ValueError:
                parsed = None
            body = parsed if isinstance(parsed, dict) else None
        record = RecordedRequest(method, path, {k.lower(): v for k, v in h.headers.items()}, body)
        with self._lock:
            self._requests.append(record)
        if self.api_key is not None and h.headers.get("Authorization") != f"Bearer {self.api_key}":
            self._error(h, 401, "invalid API key", "invalid_api_key")
            return
        if method == "GET" and path.endswith("/models"):
            self._json(h, 200, {"object": "list", "data": [self._model_entry()]})
            return
        if method != "POST" or (raw and body is None):
            self._error(h, 404 if method != "POST" else 400, f"cannot {method} {path}")
            return
        assert body is not None or not raw
        if path.endswith("/chat/completions"):
            self._chat(h, body or {}, record)
        elif path.endswith("/completions"):
            self._completions(h, body or {})
        else:
            self._error(h, 404, f"no route {path}")

    def _model_entry(self) -> dict[str, Any]:
        return {"id": self.model, "object": "model", "created": 0, "owned_by": "cognav-fake"}

    def _chat(self, h: _Handler, body: dict[str, Any], record: RecordedRequest) -> None:
        fmt = body.get("response_format")
        fmt_type = fmt.get("type") if isinstance(fmt, dict) else None
        if fmt_type == "json_schema" and self.reject_json_schema:
            self._error(h, 400, "response_format json_schema is not supported by this server")
            return
        if fmt_type == "json_object" and self.reject_json_object:
            self._error(h, 400, "response_format json_object is not supported by this server")
            return
        reply = self._next_reply(body, record)
        if reply.delay_s > 0 and self._closing.wait(reply.delay_s):
            return
        if reply.never_answer:
            self._closing.wait()
            return
        if reply.drop_connection:
            h.close_connection = True
            return
        if reply.status != 200:
            self._error(h, reply.status, reply.error)
            return
        if reply.raw is not None:
            self._send_body(h, 200, reply.content_type, reply.raw)
            return
        if reply.huge_bytes > 0:
            self._huge(h, reply)
            return
        if reply.body is not None:
            self._json(h, 200, dict(reply.body))
            return
        prompt_tokens = sum(len(tokenize(_text_of(m.get("content")))) for m in _messages(body))
        out: dict[str, Any] = {
            "id": f"chatcmpl-fake-{len(self._requests)}",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": str(body.get("model", self.model)),
            "choices": [
                {
                    "index": 0,
                    "message": {"role": "assistant", "content": reply.content},
                    "finish_reason": "stop",
                }
            ],
        }
        if reply.usage:
            completion_tokens = len(tokenize(reply.content))
            out["usage"] = {
                "prompt_tokens": prompt_tokens,
                "completion_tokens": completion_tokens,
                "total_tokens": prompt_tokens + completion_tokens,
            }
        if reply.byte_delay_s > 0:
            self._send_body(
                h, 200, "application/json", json.dumps(out).encode("utf-8"), reply.byte_delay_s
            )
            return
        self._json(h, 200, out)

    def _huge(self, h: _Handler, reply: Reply) -> None:
        """A chat completion padded to ``reply.huge_bytes``, written in 64 KiB pieces."""
        head = b'{"id": "chatcmpl-huge", "object": "chat.completion", "created": 0, '
        head += b'"model": "' + self.model.encode("utf-8") + b'", "choices": [{"index": 0, '
        head += b'"message": {"role": "assistant", "content": "'
        tail = b'"}, "finish_reason": "length"}]}'
        pad = max(0, reply.huge_bytes - len(head) - len(tail))
        h.send_response(200)
        h.send_header("Content-Type", "application/json")
        if reply.declare_length:
            h.send_header("Content-Length", str(len(head) + pad + len(tail)))
        else:
            h.close_connection = True
        h.end_headers()
        sent = 0
        try:
            h.wfile.write(head)
            sent += len(head)
            piece = b"x" * _PIECE
            left = pad
            while left > 0 and not self._closing.is_set():
                chunk = piece if left >= _PIECE else piece[:left]
                h.wfile.write(chunk)
                sent += len(chunk)
                left -= len(chunk)
            h.wfile.write(tail)
            sent += len(tail)
            h.wfile.flush()
        finally:
            with self._lock:
                self.sent_bytes.append(sent)

    def _send_body(
        self, h: _Handler, status: int, content_type: str, data: bytes, byte_delay_s: float = 0.0
    ) -> None:
        """``data`` as the body (one byte per ``byte_delay_s`` seconds when > 0)."""
        h.send_response(status)
        h.send_header("Content-Type", content_type)
        h.send_header("Content-Length", str(len(data)))
        h.end_headers()
        sent = 0
        try:
            if byte_delay_s <= 0:
                h.wfile.write(data)
                sent = len(data)
            else:
                h.wfile.flush()
                for i in range(len(data)):
                    if self._closing.wait(byte_delay_s):
                        return
                    h.wfile.write(data[i : i + 1])
                    h.wfile.flush()
                    sent += 1
            h.wfile.flush()
        finally:
            with self._lock:
                self.sent_bytes.append(sent)

    def _completions(self, h: _Handler, body: dict[str, Any]) -> None:
        if self.scoring == "missing":
            self._error(h, 404, "the completions endpoint is not available")
            return
        max_tokens = int(body.get("max_tokens", 16) or 0)
        if max_tokens == 0 and self.reject_zero_max_tokens:
            self._error(h, 400, "max_tokens must be at least 1")
            return
        prompts = body.get("prompt", "")
        texts = [str(p) for p in prompts] if isinstance(prompts, list) else [str(prompts)]
        echo = bool(body.get("echo", False))
        want_logprobs = body.get("logprobs") is not None and self.scoring == "echo"
        choices: list[dict[str, Any]] = []
        prompt_tokens = completion_tokens = 0
        for i, text in enumerate(texts):
            toks = tokenize(text)
            generated = [(" ok", len(text))] if max_tokens > 0 else []
            prompt_tokens += len(toks)
            completion_tokens += len(generated)
            shown = (toks if echo else []) + generated
            lps: list[float | None] = []
            for j, (tok, off) in enumerate(shown):
                if echo and j == 0:
                    lps.append(None)
                else:
                    lps.append(self.token_logprob(text[:off], tok))
            choice: dict[str, Any] = {
                "index": i,
                "text": (text if echo else "") + "".join(t for t, _ in generated),
                "finish_reason": "length",
                "logprobs": None,
            }
            if want_logprobs:
                choice["logprobs"] = {
                    "tokens": [t for t, _ in shown],
                    "token_logprobs": lps,
                    "text_offset": [o for _, o in shown],
                    "top_logprobs": None,
                }
            choices.append(choice)
        self._json(
            h,
            200,
            {
                "id": f"cmpl-fake-{len(self._requests)}",
                "object": "text_completion",
                "created": int(time.time()),
                "model": str(body.get("model", self.model)),
                "choices": choices,
                "usage": {
                    "prompt_tokens": prompt_tokens,
                    "completion_tokens": completion_tokens,
                    "total_tokens": prompt_tokens + completion_tokens,
                },
            },
        )

    @staticmethod
    def _json(h: _Handler, status: int, payload: Mapping[str, Any]) -> None:
        data = json.dumps(payload).encode("utf-8")
        h.send_response(status)
        h.send_header("Content-Type", "application/json")
        h.send_header("Content-Length", str(len(data)))
        h.end_headers()
        h.wfile.write(data)
        h.wfile.flush()

    def _error(
        self, h: _Handler, status: int, message: str, code: str = "invalid_request_error"
    ) -> None:
        self._json(
            h, status, {"error": {"message": message, "type": code, "param": None, "code": code}}
        )


def _messages(body: Mapping[str, Any]) -> Sequence[Mapping[str, Any]]:
    msgs = body.get("messages", [])
    return [m for m in msgs if isinstance(m, Mapping)] if isinstance(msgs, list) else []


def _text_of(content: Any) -> str:
    """The text of a message content (a string, or the text parts of a parts list)."""
    if isinstance(content, str):
        return content
    if isinstance(content, list):
        return " ".join(
            str(p.get("text", "")) for p in content if isinstance(p, Mapping) and "text" in p
        )
    return ""
