"""A scripted segmentation server on 127.0.0.1 speaking the remote-detector wire format.

For tests of :class:`cognav.perception.remote.RemoteDetector` (real sockets, no network).
It serves ``POST /detect`` (any path, in fact) on an ephemeral port, in a background thread,
until closed. Answers come from a script: a queue of :class:`DetectorReply` (or plain lists
of detection dicts), or a callable ``(request) -> DetectorReply | list`` that reads the
:class:`DetectRequest` (the decoded RGB frame, the classes, the step) -- e.g.
:func:`colour_segmenter`, a "model" that finds objects in the embedded simulator's frames by
their category colour.

Misbehaviour (:class:`DetectorReply` constructors): an HTTP status (:meth:`~DetectorReply.error`),
a body that is not JSON (:meth:`~DetectorReply.not_json`), a huge body
(:meth:`~DetectorReply.huge`), a request never answered (:meth:`~DetectorReply.hang`) and a
connection closed without an answer (:meth:`~DetectorReply.drop`). Every request is recorded
(:attr:`FakeDetectorServer.requests`)::

    with FakeDetectorServer([[{"label": "chair", "score": 0.9, "box": [0, 0, 4, 4]}]]) as s:
        detector = RemoteDetector.from_url(s.url)
"""

from __future__ import annotations

import base64
import colorsys
import contextlib
import json
import threading
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler
from typing import Any, ClassVar

import cv2
import numpy as np

from cognav.core.errors import CognavError
from cognav.core.types import BoolArray, ByteArray
from cognav.perception.remote import encode_rle
from cognav.scenes.categories import canonical_category, category_colour
from cognav.testing.loopback import LoopbackHTTPServer, LoopbackServer

__all__ = [
    "DetectRequest",
    "DetectorReply",
    "FakeDetectorServer",
    "colour_segmenter",
    "png_mask",
]

_PIECE = 64 * 1024
#: The longest request body the server reads (a bigger one is answered 413).
MAX_REQUEST_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class DetectorReply:
    """One scripted answer: ``detections`` (sent as ``{"detections": [...]}``), or ``status``
    (non-200: an error body), or ``raw`` bytes; ``huge_bytes`` pads a valid answer to that
    size; ``never_answer`` waits until the server closes; ``drop_connection`` closes the
    connection without a response."""

    detections: Sequence[Mapping[str, Any]] = ()
    status: int = 200
    raw: bytes | None = None
    huge_bytes: int = 0
    never_answer: bool = False
    drop_connection: bool = False

    @classmethod
    def error(cls, status: int) -> DetectorReply:
        """An HTTP error status."""
        return cls(status=int(status))

    @classmethod
    def not_json(cls, text: str = "<html>502 Bad Gateway</html>") -> DetectorReply:
        """HTTP 200 ``application/json`` whose body is not JSON."""
        return cls(raw=text.encode("utf-8"))

    @classmethod
    def huge(cls, n_bytes: int) -> DetectorReply:
        """A valid, empty answer padded (inside a string field) to about ``n_bytes`` bytes,
        streamed in 64 KiB pieces."""
        return cls(huge_bytes=int(n_bytes))

    @classmethod
    def hang(cls) -> DetectorReply:
        """A request that is never answered (the client must time out)."""
        return cls(never_answer=True)

    @classmethod
    def drop(cls) -> DetectorReply:
        """The connection is closed without any response."""
        return cls(drop_connection=True)


ReplySpec = DetectorReply | Sequence[Mapping[str, Any]]


@dataclass(frozen=True)
class DetectRequest:
    """A request as the server saw it: ``body`` the JSON (``image`` left out), ``rgb`` the
    decoded uint8 (H, W, 3) frame (None when it did not decode), ``classes`` the prompts."""

    body: dict[str, Any]
    rgb: ByteArray | None
    classes: tuple[str, ...]
    step: int


def png_mask(mask: BoolArray) -> str:
    """A bool mask as the wire's ``mask_png``: base64 of an 8-bit PNG (255 = object)."""
    ok, buf = cv2.imencode(".png", np.asarray(mask, dtype=np.uint8) * 255)
    assert ok
    return base64.b64encode(buf.tobytes()).decode("ascii")


def colour_segmenter(
    *, hue_tolerance: float = 0.004, min_pixels: int = 30, score: float = 0.8
) -> Callable[[DetectRequest], list[dict[str, Any]]]:
    """A stand-in model for the embedded simulator's frames: a requested class is found where
    pixels have its category colour's hue and saturation (the renderer shades instances by
    scaling their category colour, which keeps both); one RLE-masked detection per class
    with at least ``min_pixels`` such pixels."""

    def segment(request: DetectRequest) -> list[dict[str, Any]]:
        if request.rgb is None:
            return []
        hsv = cv2.cvtColor(request.rgb, cv2.COLOR_RGB2HSV_FULL).astype(np.float32)
        hue, sat, val = hsv[..., 0] / 256.0, hsv[..., 1] / 255.0, hsv[..., 2] / 255.0
        out: list[dict[str, Any]] = []
        for prompt in request.classes:
            try:
                category = canonical_category(prompt)
            except CognavError:
                continue
            r, g, b = category_colour(category)
            h, s, _ = colorsys.rgb_to_hsv(r / 255.0, g / 255.0, b / 255.0)
            dh = np.abs(hue - h)
            dh = np.minimum(dh, 1.0 - dh)
            mask = (dh < hue_tolerance) & (np.abs(sat - s) < 0.06) & (val > 0.15)
            if int(mask.sum()) >= min_pixels:
                out.append({"label": prompt, "score": score, "mask": encode_rle(mask)})
        return out

    return segment


class _Handler(BaseHTTPRequestHandler):
    server: LoopbackHTTPServer

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (stdlib name)
        """Silent (tests read :attr:`FakeDetectorServer.requests` instead)."""

    def do_POST(self) -> None:  # noqa: N802 (stdlib name)
        self.server.fake._handle(self)


class FakeDetectorServer(LoopbackServer):
    """A scripted remote-detector server (see the module docstring).

    Args:
        script: replies in order, or a callable ``(DetectRequest) -> reply``.
        default: the reply once a queue script is exhausted (None: HTTP 500).
    """

    handler: ClassVar[type[BaseHTTPRequestHandler]] = _Handler

    def __init__(
        self,
        script: Iterable[ReplySpec] | Callable[[DetectRequest], ReplySpec] = (),
        *,
        default: ReplySpec | None = None,
    ) -> None:
        self.default = default
        self._callable: Callable[[DetectRequest], ReplySpec] | None = None
        self._queue: deque[ReplySpec] = deque()
        if callable(script):
            self._callable = script
        else:
            self._queue.extend(script)
        self._lock = threading.Lock()
        self._requests: list[DetectRequest] = []
        super().__init__()

    @property
    def url(self) -> str:
        """``http://127.0.0.1:PORT/detect``."""
        return f"http://127.0.0.1:{self.port}/detect"

    def push(self, *replies: ReplySpec) -> None:
        """Append replies to a queue script."""
        with self._lock:
            self._queue.extend(replies)

    @property
    def requests(self) -> list[DetectRequest]:
        """Every request received, in order."""
        with self._lock:
            return list(self._requests)

    def _next(self, request: DetectRequest) -> DetectorReply:
        with self._lock:
            if self._callable is not None:
                spec: ReplySpec | None = None
            elif self._queue:
                spec = self._queue.popleft()
            else:
                spec = self.default if self.default is not None else DetectorReply.error(500)
        if self._callable is not None:
            spec = self._callable(request)
        assert spec is not None
        return spec if isinstance(spec, DetectorReply) else DetectorReply(detections=spec)

    def _handle(self, h: _Handler) -> None:
        with contextlib.suppress(BrokenPipeError, ConnectionResetError, TimeoutError):
            self._dispatch(h)

    def _dispatch(self, h: _Handler) -> None:
        length = int(h.headers.get("Content-Length") or 0)
        if not 0 < length <= MAX_REQUEST_BYTES:
            self._send(h, 413, b'{"error": "no body or too large"}')
            return
        raw = h.rfile.read(length)
        try:
            body = json.loads(raw)
        except ValueError:
            body = None
        if not isinstance(body, dict):
            self._send(h, 400, b'{"error": "not a JSON object"}')
            return
        request = DetectRequest(
            body={k: v for k, v in body.items() if k != "image"},
            rgb=_decode_image(body.get("image")),
            classes=tuple(str(c) for c in body.get("classes") or ()),
            step=int(body.get("step") or 0),
        )
        with self._lock:
            self._requests.append(request)
        reply = self._next(request)
        if reply.drop_connection:
            h.close_connection = True
            with contextlib.suppress(OSError):
                h.connection.shutdown(2)
            return
        if reply.never_answer:
            self._closing.wait()
            return
        if reply.status != 200:
            self._send(h, reply.status, json.dumps({"error": "scripted error"}).encode())
            return
        if reply.raw is not None:
            self._send(h, 200, reply.raw)
            return
        payload = json.dumps({"detections": list(reply.detections)}).encode()
        if reply.huge_bytes > len(payload):
            self._send_huge(h, reply.huge_bytes)
            return
        self._send(h, 200, payload)

    def _send(self, h: _Handler, status: int, data: bytes) -> None:
        h.send_response(status)
        h.send_header("Content-Type", "application/json")
        h.send_header("Content-Length", str(len(data)))
        h.end_headers()
        h.wfile.write(data)

    def _send_huge(self, h: _Handler, n_bytes: int) -> None:
        head, tail = b'{"detections": [], "pad": "', b'"}'
        pad = n_bytes - len(head) - len(tail)
        h.send_response(200)
        h.send_header("Content-Type", "application/json")
        h.close_connection = True  # no Content-Length: the body ends with the connection
        h.end_headers()
        h.wfile.write(head)
        piece = b"x" * _PIECE
        while pad > 0 and not self._closing.is_set():
            n = min(pad, _PIECE)
            h.wfile.write(piece[:n])
            pad -= n
        h.wfile.write(tail)


def _decode_image(text: object) -> ByteArray | None:
    if not isinstance(text, str):
        return None
    try:
        data = base64.b64decode(text, validate=True)
    except ValueError:
        return None
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        return None
    return np.ascontiguousarray(bgr[..., ::-1], dtype=np.uint8)
