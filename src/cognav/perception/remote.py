"""A detector behind HTTP: each RGB frame goes to a segmentation server, masks come back.

:class:`RemoteDetector` implements the :class:`~cognav.perception.base.Detector` protocol by
posting every frame (and the class list) to a server that wraps a real open-vocabulary
model (Grounding DINO + SAM, YOLO-World, Grounded-SAM, ...). The wire format, version 1, is
specified in ``docs/perception.md`` ("Remote detectors"); in short::

    POST URL   {"version": 1, "width": W, "height": H, "encoding": "png" | "jpeg",
                "image": "<base64 of the encoded RGB frame>", "classes": ["chair", ...],
                "step": N}
    200        {"detections": [{"label": "chair", "score": 0.83,
                                "mask": {"size": [H, W], "counts": [...] | "..."}}, ...]}

where each detection carries exactly one of ``mask`` (COCO RLE, column-major, ``counts`` a
list of run lengths or pycocotools' compressed string), ``mask_png`` (base64 PNG, nonzero =
object) or ``box`` (``[x0, y0, x1, y1]`` pixels, filled as a rectangle).

Everything that comes back is validated: a label is mapped to its canonical category with
:func:`~cognav.scenes.categories.canonical_category` (unknown labels are dropped), a score
must be a finite number and is clipped to [0, 1], a mask must have the frame's size (a PNG's
header is checked before it is decoded) and at least one pixel, a box must be four finite
numbers. Dropped detections are logged (a warning the first time each kind of problem
appears, debug after). Bodies are read up to ``max_response_bytes`` and within
``timeout_s`` overall (a trickling server is cut too).

Failures never end an episode: a refused connection, a timeout, an HTTP 5xx or 429, a body
that is not JSON, too large or of the wrong shape is a failed attempt, retried up to
``max_retries`` times with exponential back-off, and counted by the same
:class:`~cognav.core.breaker.CircuitBreaker` as the LLM client; a frame whose attempts all
fail is an *empty frame* (``[]``) with one warning, and once the circuit is open frames are
empty at once (no request) until the cool-down ends. Another HTTP 4xx (the server refuses
the request; retrying will not help) is an empty frame too, without a retry.
"""

from __future__ import annotations

import base64
import binascii
import json
import logging
import math
import struct
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable, Mapping, Sequence
from http.client import HTTPException
from typing import Annotated, Any, ClassVar, Literal

import cv2
import numpy as np
from pydantic import AfterValidator, Field, field_validator

from cognav.core.breaker import CircuitBreaker
from cognav.core.config import Config
from cognav.core.errors import CognavError, UnknownCategoryError
from cognav.core.redact import redact_text, redact_url, url_has_credentials
from cognav.core.types import BoolArray, Detection, Observation
from cognav.scenes.categories import ALL_CATEGORIES, canonical_category

__all__ = [
    "WIRE_VERSION",
    "RemoteDetector",
    "RemoteDetectorConfig",
    "class_prompt",
    "decode_mask",
    "decode_rle",
    "encode_rle",
]

logger = logging.getLogger(__name__)

#: The version of the wire format this client speaks (sent as ``"version"``).
WIRE_VERSION = 1
#: HTTP statuses worth retrying besides 5xx.
_RETRYABLE = frozenset({408, 429})
_MAX_DELAY_S = 5.0
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_READ_CHUNK = 64 * 1024


def _canonical(name: str) -> str:
    try:
        canon = canonical_category(name)
    except UnknownCategoryError as exc:
        raise ValueError(str(exc)) from None
    if canon != name:
        raise ValueError(f"{name!r} is not a canonical category name; use {canon!r}")
    return name


def _http_url(url: str) -> str:
    parts = urllib.parse.urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.netloc or any(c.isspace() for c in url):
        raise ValueError(f"must be an http:// or https:// URL, got {redact_url(url)!r}")
    if url_has_credentials(url):
        raise ValueError("credentials in the URL are not allowed")
    return url


class RemoteDetectorConfig(Config):
    """Settings of :class:`RemoteDetector` (errors name ``detector.<field>``)."""

    _section: ClassVar[str] = "detector"

    #: The segmentation server's endpoint (the whole URL frames are posted to).
    url: Annotated[str, AfterValidator(_http_url)]
    #: Canonical categories asked for (sent as text prompts, ``_`` read as a space).
    categories: tuple[Annotated[str, AfterValidator(_canonical)], ...] = ALL_CATEGORIES
    #: Seconds one attempt may take, connection and whole body included.
    timeout_s: float = Field(default=10.0, gt=0)
    #: Further attempts after a failed one (transport error, timeout, 5xx/429, bad body).
    max_retries: int = Field(default=1, ge=0)
    #: First retry delay in seconds, doubled at each retry (at most 5 s).
    backoff_s: float = Field(default=0.2, ge=0)
    #: Consecutive failed attempts that open the circuit (0: never open it).
    breaker_failures: int = Field(default=3, ge=0)
    #: Seconds the server is skipped (frames empty at once) once the circuit is open.
    breaker_cooldown_s: float = Field(default=30.0, gt=0)
    #: Largest answer body read; a longer one is a failed attempt.
    max_response_bytes: int = Field(default=16 * 1024 * 1024, ge=1024)
    #: How the frame is encoded (PNG is lossless; JPEG is ~10x smaller).
    image_format: Literal["png", "jpeg"] = "png"
    #: JPEG quality (1-100) when ``image_format`` is ``jpeg``.
    jpeg_quality: int = Field(default=90, ge=1, le=100)
    #: Detections scoring below this (after clipping to [0, 1]) are dropped.
    min_score: float = Field(default=0.0, ge=0, le=1)
    #: At most this many detections per frame are kept (the highest scores).
    max_detections: int = Field(default=100, ge=1)

    @field_validator("categories")
    @classmethod
    def _some_categories(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("must name at least one category")
        return value


def class_prompt(category: str) -> str:
    """The text sent for a canonical category (``"tv_monitor"`` -> ``"tv monitor"``); it maps
    back through :func:`~cognav.scenes.categories.canonical_category`."""
    return category.replace("_", " ")


# ------------------------------------------------------------------------------- masks


class _Dropped(Exception):
    """One detection of an answer is unusable; the message says why (its kind first)."""


def encode_rle(mask: BoolArray, *, compressed: bool = False) -> dict[str, Any]:
    """COCO RLE of a bool (H, W) mask: ``{"size": [H, W], "counts": ...}``, runs taken in
    column-major order starting with a (possibly empty) run of zeros; ``compressed`` gives
    pycocotools' string form instead of a list of ints."""
    h, w = mask.shape
    flat = np.asarray(mask, dtype=bool).ravel(order="F").astype(np.int8)
    change = np.flatnonzero(np.diff(flat)) + 1
    edges = np.concatenate(([0], change, [flat.size]))
    counts = np.diff(edges).tolist()
    if flat.size and flat[0]:
        counts = [0, *counts]
    if not compressed:
        return {"size": [int(h), int(w)], "counts": [int(c) for c in counts]}
    out: list[str] = []
    for i, c in enumerate(counts):
        x = int(c) - (int(counts[i - 2]) if i > 2 else 0)
        more = True
        while more:
            ch = x & 0x1F
            x >>= 5
            more = x != -1 if ch & 0x10 else x != 0
            if more:
                ch |= 0x20
            out.append(chr(ch + 48))
    return {"size": [int(h), int(w)], "counts": "".join(out)}


def _rle_string_counts(s: str) -> list[int]:
    counts: list[int] = []
    p = 0
    while p < len(s):
        x = 0
        k = 0
        more = True
        while more:
            if p >= len(s) or k > 12:
                raise _Dropped("bad mask: truncated RLE string")
            c = ord(s[p]) - 48
            if not 0 <= c < 64:
                raise _Dropped("bad mask: RLE string has a character out of range")
            x |= (c & 0x1F) << (5 * k)
            more = bool(c & 0x20)
            p += 1
            k += 1
            if not more and c & 0x10:
                x |= -1 << (5 * k)
        if len(counts) > 2:
            x += counts[-2]
        counts.append(x)
    return counts


def decode_rle(rle: object, shape: tuple[int, int]) -> BoolArray:
    """The bool mask of a COCO RLE (list or compressed string ``counts``) of ``shape``.

    Raises:
        ValueError: the RLE is malformed or not of ``shape`` (the message says which).
    """
    try:
        return _decode_rle(rle, shape)
    except _Dropped as exc:
        raise ValueError(str(exc)) from None


def _decode_rle(rle: object, shape: tuple[int, int]) -> BoolArray:
    h, w = shape
    if not isinstance(rle, Mapping):
        raise _Dropped("bad mask: 'mask' must be an object {size, counts}")
    size = rle.get("size")
    if (
        not isinstance(size, list)
        or len(size) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in size)
    ):
        raise _Dropped("bad mask: 'size' must be [height, width]")
    if (size[0], size[1]) != (h, w):
        raise _Dropped(f"wrong mask size: {size[0]}x{size[1]}, the frame is {h}x{w}")
    raw = rle.get("counts")
    if isinstance(raw, str):
        if len(raw) > 8 * (h * w + 1):
            raise _Dropped("bad mask: RLE string longer than the frame allows")
        counts = _rle_string_counts(raw)
    elif isinstance(raw, list):
        if len(raw) > h * w + 1 or not all(
            isinstance(c, int) and not isinstance(c, bool) for c in raw
        ):
            raise _Dropped("bad mask: 'counts' must be a list of integers")
        counts = [int(c) for c in raw]
    else:
        raise _Dropped("bad mask: 'counts' must be a list or a string")
    if any(c < 0 for c in counts) or sum(counts) != h * w:
        raise _Dropped(f"bad mask: run lengths do not cover the {h}x{w} frame")
    values = np.arange(len(counts)) % 2 == 1
    flat = np.repeat(values, counts)
    return np.ascontiguousarray(flat.reshape((h, w), order="F"))


def _png_size(data: bytes) -> tuple[int, int]:
    if len(data) < 24 or not data.startswith(_PNG_SIGNATURE) or data[12:16] != b"IHDR":
        raise _Dropped("bad mask: 'mask_png' is not a PNG")
    width, height = struct.unpack(">II", data[16:24])
    return int(height), int(width)


def _decode_png(text: object, shape: tuple[int, int]) -> BoolArray:
    if not isinstance(text, str):
        raise _Dropped("bad mask: 'mask_png' must be a base64 string")
    try:
        data = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise _Dropped("bad mask: 'mask_png' is not base64") from None
    size = _png_size(data)  # checked before decoding: no decompression bombs
    if size != shape:
        raise _Dropped(f"wrong mask size: {size[0]}x{size[1]}, the frame is {shape[0]}x{shape[1]}")
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.shape[:2] != shape:
        raise _Dropped("bad mask: 'mask_png' does not decode")
    mask = img != 0 if img.ndim == 2 else np.any(img != 0, axis=2)
    return np.ascontiguousarray(mask)


def _finite_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _box_mask(box: object, shape: tuple[int, int]) -> BoolArray:
    if not isinstance(box, list) or len(box) != 4 or not all(_finite_number(v) for v in box):
        raise _Dropped("bad box: 'box' must be [x0, y0, x1, y1] (finite pixels)")
    h, w = shape
    x0, y0, x1, y1 = (float(v) for v in box)
    c0, c1 = int(max(0, math.floor(min(x0, x1)))), int(min(w, math.ceil(max(x0, x1))))
    r0, r1 = int(max(0, math.floor(min(y0, y1)))), int(min(h, math.ceil(max(y0, y1))))
    mask = np.zeros(shape, dtype=bool)
    if c1 > c0 and r1 > r0:
        mask[r0:r1, c0:c1] = True
    return mask


def decode_mask(item: Mapping[str, Any], shape: tuple[int, int]) -> BoolArray:
    """The mask of one answered detection (``mask`` RLE, else ``mask_png``, else ``box``).

    Raises:
        ValueError: none is given, or the one given is malformed or of the wrong size.
    """
    try:
        return _mask_of(item, shape)
    except _Dropped as exc:
        raise ValueError(str(exc)) from None


def _mask_of(item: Mapping[str, Any], shape: tuple[int, int]) -> BoolArray:
    if "mask" in item:
        return _decode_rle(item["mask"], shape)
    if "mask_png" in item:
        return _decode_png(item["mask_png"], shape)
    if "box" in item:
        return _box_mask(item["box"], shape)
    raise _Dropped("no mask: a detection needs 'mask', 'mask_png' or 'box'")


# ---------------------------------------------------------------------------- detector


class _Failed(Exception):
    """One attempt failed; ``retry`` says whether another attempt may help."""

    def __init__(self, why: str, *, retry: bool = True) -> None:
        super().__init__(why)
        self.retry = retry


class RemoteDetector:
    """The :class:`~cognav.perception.base.Detector` of a segmentation server (see the
    module docstring for the protocol and the failure rules).

    Args:
        config: the server and its limits.
        clock: monotonic seconds for the circuit breaker (tests inject a fake one).
        sleep: the back-off between retries (tests inject a no-op).

    Attributes:
        breaker: the endpoint's :class:`~cognav.core.breaker.CircuitBreaker`.
        frames: frames asked for; ``empty_frames``: those that failed (no answer used);
            ``dropped``: detections refused by validation.
    """

    def __init__(
        self,
        config: RemoteDetectorConfig,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.config = config
        #: The endpoint, redacted (named in every log line).
        self.endpoint = redact_url(config.url)
        self.breaker = CircuitBreaker(
            config.url,
            failure_threshold=config.breaker_failures,
            cooldown_s=config.breaker_cooldown_s,
            clock=clock,
            what="detector server",
        )
        self._sleep = sleep
        self._classes = [class_prompt(c) for c in config.categories]
        self._warned: set[str] = set()
        self.frames = 0
        self.empty_frames = 0
        self.dropped = 0

    @classmethod
    def from_url(cls, url: str, **settings: Any) -> RemoteDetector:
        """A detector for ``url`` with other settings by keyword (validated).

        Raises:
            ConfigError: naming ``detector.<field>``.
        """
        return cls(RemoteDetectorConfig(url=url, **settings))

    def reset(self, seed: int) -> None:
        """A new episode: nothing to re-seed (the server is deterministic or not on its own);
        the circuit breaker keeps its state across episodes."""

    def detect(self, observation: Observation) -> list[Detection]:
        """The server's detections of ``observation.rgb``, validated, highest score first;
        ``[]`` when the server cannot be used for this frame (logged)."""
        self.frames += 1
        rgb = np.asarray(observation.rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise CognavError(
                f"{self.endpoint}: the frame must be uint8 (H, W, 3), got {rgb.shape}"
            )
        shape = (int(rgb.shape[0]), int(rgb.shape[1]))
        if not self.breaker.allow():
            self.empty_frames += 1
            logger.debug(
                "%s: circuit open; step %d is an empty frame", self.endpoint, observation.step
            )
            return []
        body = self._request_body(rgb, observation.step)
        answer = self._post(body, observation.step)
        if answer is None:
            self.empty_frames += 1
            return []
        return self._detections(answer, shape, observation.step)

    # ------------------------------------------------------------------------ transport

    def _request_body(self, rgb: np.ndarray[Any, Any], step: int) -> bytes:
        bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
        if self.config.image_format == "png":
            ok, buf = cv2.imencode(".png", bgr)
        else:
            ok, buf = cv2.imencode(
                ".jpg", bgr, [int(cv2.IMWRITE_JPEG_QUALITY), self.config.jpeg_quality]
            )
        if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
            raise CognavError(f"{self.endpoint}: could not encode the frame")
        payload = {
            "version": WIRE_VERSION,
            "width": int(rgb.shape[1]),
            "height": int(rgb.shape[0]),
            "encoding": self.config.image_format,
            "image": base64.b64encode(buf.tobytes()).decode("ascii"),
            "classes": self._classes,
            "step": int(step),
        }
        return json.dumps(payload).encode("utf-8")

    def _post(self, body: bytes, step: int) -> dict[str, Any] | None:
        """The parsed answer, or None after the attempts failed (logged once)."""
        attempts = self.config.max_retries + 1
        openings = self.breaker.openings
        why = "circuit open"
        for attempt in range(attempts):
            if attempt and not self.breaker.allow():
                break
            try:
                answer = self._attempt(body)
            except _Failed as exc:
                why = str(exc)
                if not exc.retry:  # the server answered: it is alive but refuses this request
                    self.breaker.record_success()
                    self._warn_frame(step, why)
                    return None
                self.breaker.record_failure(why)
                if self.breaker.state == "open":
                    break
                if attempt + 1 < attempts:
                    delay = min(_MAX_DELAY_S, self.config.backoff_s * 2.0**attempt)
                    logger.debug(
                        "%s: attempt %d/%d failed (%s); retrying in %.2f s",
                        self.endpoint,
                        attempt + 1,
                        attempts,
                        why,
                        delay,
                    )
                    if delay > 0:
                        self._sleep(delay)
                continue
            self.breaker.record_success()
            return answer
        if self.breaker.openings > openings:
            # the breaker has logged its opening, with the last reason, once
            logger.debug("%s: step %d is an empty frame (%s)", self.endpoint, step, why)
        else:
            self._warn_frame(step, why)
        return None

    def _warn_frame(self, step: int, why: str) -> None:
        logger.warning(
            "%s: detector server failed at step %d (%s); empty frame", self.endpoint, step, why
        )

    def _attempt(self, body: bytes) -> dict[str, Any]:
        cfg = self.config
        request = urllib.request.Request(
            cfg.url,
            data=body,
            method="POST",
            headers={"Content-Type": "application/json", "Accept": "application/json"},
        )
        deadline = time.monotonic() + cfg.timeout_s
        try:
            with urllib.request.urlopen(request, timeout=cfg.timeout_s) as resp:
                raw = self._read(resp, deadline)
        except urllib.error.HTTPError as exc:
            status = int(exc.code)
            exc.close()
            retry = status >= 500 or status in _RETRYABLE
            raise _Failed(f"HTTP {status}", retry=retry) from None
        except TimeoutError:
            raise _Failed(f"timed out after {cfg.timeout_s:g} s") from None
        except (urllib.error.URLError, HTTPException, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            if isinstance(reason, TimeoutError):
                raise _Failed(f"timed out after {cfg.timeout_s:g} s") from None
            raise _Failed(redact_text(f"connection failed ({reason})")) from None
        try:
            answer = json.loads(raw)
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise _Failed(f"unusable answer (not JSON: {raw[:60]!r})") from None
        if not isinstance(answer, dict) or not isinstance(answer.get("detections"), list):
            raise _Failed("unusable answer (no 'detections' list)")
        return answer

    def _read(self, resp: Any, deadline: float) -> bytes:
        limit = self.config.max_response_bytes
        length = resp.headers.get("Content-Length")
        if length is not None and length.isdigit() and int(length) > limit:
            raise _Failed(f"answer of {int(length)} bytes exceeds max_response_bytes={limit}")
        chunks: list[bytes] = []
        total = 0
        while True:
            if time.monotonic() > deadline:
                raise _Failed(f"timed out after {self.config.timeout_s:g} s (body too slow)")
            chunk = resp.read1(_READ_CHUNK) if hasattr(resp, "read1") else resp.read(_READ_CHUNK)
            if not chunk:
                break
            total += len(chunk)
            if total > limit:
                raise _Failed(f"answer exceeds max_response_bytes={limit}")
            chunks.append(chunk)
        return b"".join(chunks)

    # ----------------------------------------------------------------------- validation

    def _detections(
        self, answer: Mapping[str, Any], shape: tuple[int, int], step: int
    ) -> list[Detection]:
        out: list[Detection] = []
        items: Sequence[Any] = answer["detections"]
        for item in items:
            try:
                out.append(self._detection(item, shape))
            except _Dropped as exc:
                self._drop(step, str(exc))
        out = [d for d in out if d.score >= self.config.min_score]
        out.sort(key=lambda d: -d.score)
        return out[: self.config.max_detections]

    def _detection(self, item: object, shape: tuple[int, int]) -> Detection:
        if not isinstance(item, Mapping):
            raise _Dropped("bad detection: not an object")
        label = item.get("label")
        if not isinstance(label, str):
            raise _Dropped("bad label: 'label' must be a string")
        try:
            category = canonical_category(label)
        except UnknownCategoryError:
            raise _Dropped(f"unknown label: {label[:40]!r}") from None
        score = item.get("score")
        if (
            not isinstance(score, int | float)
            or isinstance(score, bool)
            or not math.isfinite(score)
        ):
            raise _Dropped("bad score: 'score' must be a finite number")
        mask = _mask_of(item, shape)
        if not mask.any():
            raise _Dropped("empty mask")
        return Detection(mask=mask, label=category, score=float(min(1.0, max(0.0, score))))

    def _drop(self, step: int, why: str) -> None:
        self.dropped += 1
        kind = why.split(":", 1)[0]
        if kind in self._warned:
            logger.debug("%s: step %d: dropped a detection (%s)", self.endpoint, step, why)
            return
        self._warned.add(kind)
        logger.warning(
            "%s: step %d: dropped a detection (%s); later drops of this kind are logged at "
            "debug level",
            self.endpoint,
            step,
            why,
        )
