"""The robot server's wire format: request bodies, their validation, and the image codecs.

Every request body is one JSON object. :func:`parse_body` turns the raw bytes into a
validated model or raises :class:`ProtocolError`, whose ``field`` names the offending key by
its dotted path (``pose.x``, ``camera.intrinsics.fy``, ``depth.data``) and whose ``status``
is the HTTP status to answer with (400 malformed, 422 invalid). Nothing about a session is
touched before a body has been fully validated and its images decoded.

Frames and units: poses are in the world frame of :mod:`cognav.core.types` — any fixed
odometry frame of the robot, x forward, y left, z up, metres; ``yaw`` in radians,
counter-clockwise about +z, 0 along +x. The waypoints the server answers are in the same
frame. ``tilt``: camera pitch in radians, positive up.

Images travel base64-encoded inside the JSON (``{"format": ..., "data": ...}``):

* ``rgb``: ``png`` or ``jpeg`` (colour; converted to RGB);
* ``depth``: ``png16_mm`` (16-bit single-channel PNG, millimetres) or ``float32`` (raw
  little-endian float32, row-major, metres); 0, NaN, infinities and values outside the
  camera's ``[min_depth, max_depth]`` mean "no reading" (stored as 0);
* ``instance_ids`` (simulated perception only): ``png16`` (16-bit single-channel PNG) or
  ``int32`` (raw little-endian int32, row-major); 0 = no object.

Every image must have exactly the camera's size; PNG and JPEG sizes are read from their
headers before anything is decoded.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
from typing import Any, ClassVar, Literal, TypeVar
from urllib.parse import urlsplit

import numpy as np
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from cognav.core.config import Config, FieldProblem, one_line
from cognav.core.errors import CognavError, UnknownCategoryError
from cognav.core.types import Camera, FloatArray, IntArray, Pose, wrap_angle
from cognav.scenes.categories import canonical_category

__all__ = [
    "MAX_INSTANCES",
    "BlobIn",
    "CameraIn",
    "IntrinsicsIn",
    "OpenEpisodeIn",
    "PoseIn",
    "ProtocolError",
    "StepIn",
    "check_server_url",
    "decode_depth",
    "decode_instance_ids",
    "decode_rgb",
    "encode_depth",
    "encode_instance_ids",
    "encode_rgb",
    "image_size",
    "parse_body",
]

#: Most instances an episode may declare (simulated perception).
MAX_INSTANCES = 65535
#: Largest image side the protocol accepts at all (the server's limits may be lower).
MAX_SIDE = 4096
#: Largest |x|, |y| of a pose (m).
MAX_COORD_M = 1.0e5
#: How far the principal point may be from the image centre, and fy from fx (pixels).
_CENTRE_TOLERANCE_PX = 2.0
_FOCAL_TOLERANCE = 0.01
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class ProtocolError(CognavError):
    """A request the server refuses: ``field`` (dotted path, ``body`` for the whole body),
    the one-line ``message`` (which starts with the field) and the HTTP ``status``."""

    def __init__(self, field: str, problem: str, status: int = 422) -> None:
        self.field = field
        self.status = status
        self.problem = problem
        super().__init__(f"{field}: {problem}")

    def to_json(self) -> dict[str, Any]:
        """The error body: ``{"error": "<field>: <problem>", "field": ..., "status": ...}``."""
        return {"error": str(self), "field": self.field, "status": self.status}


# ------------------------------------------------------------------------------ models


class IntrinsicsIn(Config):
    """Pinhole intrinsics in pixels. The agent assumes square pixels (``fy`` within 1 % of
    ``fx``) and a centred principal point (``cx``, ``cy`` within 2 px of the centre)."""

    _section: ClassVar[str] = "camera.intrinsics"
    fx: float = Field(allow_inf_nan=False, gt=0.0)
    fy: float = Field(allow_inf_nan=False, gt=0.0)
    cx: float = Field(allow_inf_nan=False)
    cy: float = Field(allow_inf_nan=False)


class CameraIn(Config):
    """The robot's RGB-D camera: image size, ``hfov_deg`` *or* ``intrinsics``, mounting
    height ``height_m`` (m above the floor) and the depth range (m)."""

    _section: ClassVar[str] = "camera"
    width: int = Field(ge=16, le=MAX_SIDE)
    height: int = Field(ge=16, le=MAX_SIDE)
    hfov_deg: float | None = None
    intrinsics: IntrinsicsIn | None = None
    height_m: float = Field(default=0.88, allow_inf_nan=False, gt=0.0, le=10.0)
    min_depth: float = Field(default=0.5, allow_inf_nan=False, ge=0.0)
    max_depth: float = Field(default=5.0, allow_inf_nan=False, gt=0.0, le=100.0)

    @field_validator("hfov_deg")
    @classmethod
    def _hfov(cls, v: float | None) -> float | None:
        if v is not None and not (math.isfinite(v) and 0.0 < v < 180.0):
            raise ValueError(f"must be a number in (0, 180) degrees (got {v!r})")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> CameraIn:
        if (self.hfov_deg is None) == (self.intrinsics is None):
            raise FieldProblem(".hfov_deg", "give exactly one of hfov_deg and intrinsics")
        if self.max_depth <= self.min_depth:
            raise FieldProblem(".max_depth", "must be greater than min_depth")
        k = self.intrinsics
        if k is not None:
            if abs(k.fy - k.fx) > _FOCAL_TOLERANCE * k.fx:
                raise FieldProblem(
                    ".intrinsics.fy", f"must equal fx within 1 % (square pixels; got {k.fy!r})"
                )
            for name, value, size in (("cx", k.cx, self.width), ("cy", k.cy, self.height)):
                centre = (size - 1) / 2.0
                if abs(value - centre) > _CENTRE_TOLERANCE_PX:
                    raise FieldProblem(
                        f".intrinsics.{name}",
                        f"must be the image centre {centre} within {_CENTRE_TOLERANCE_PX} px "
                        f"(got {value!r})",
                    )
        return self

    def to_camera(self) -> Camera:
        """The :class:`~cognav.core.types.Camera` the agent sees."""
        if self.hfov_deg is not None:
            hfov = self.hfov_deg
        else:
            assert self.intrinsics is not None
            hfov = math.degrees(2.0 * math.atan((self.width / 2.0) / self.intrinsics.fx))
        return Camera(
            width=self.width,
            height=self.height,
            hfov_deg=hfov,
            height_m=self.height_m,
            min_depth=self.min_depth,
            max_depth=self.max_depth,
        )


class OpenEpisodeIn(Config):
    """``POST /episodes``: the target, the camera and, optionally, the episode's id (seeds
    the agent's per-episode randomness), scene id, step budget, seed and — for simulated
    perception only — ``instances`` (instance id -> category of the ids the robot will send
    in ``instance_ids``)."""

    _section: ClassVar[str] = ""
    object_category: str = Field(min_length=1, max_length=64)
    camera: CameraIn
    episode_id: str | None = Field(default=None, min_length=1, max_length=200)
    scene_id: str = Field(default="", max_length=200)
    max_steps: int = Field(default=500, ge=1, le=100_000)
    seed: int | None = Field(default=None, ge=0, le=2**63 - 1)
    instances: dict[str, str] | None = None

    @field_validator("object_category")
    @classmethod
    def _category(cls, v: str) -> str:
        try:
            return canonical_category(v)
        except UnknownCategoryError as exc:
            raise ValueError(str(exc)) from None

    @field_validator("instances")
    @classmethod
    def _instances(cls, v: dict[str, str] | None) -> dict[str, str] | None:
        if v is None:
            return None
        if len(v) > MAX_INSTANCES:
            raise ValueError(f"at most {MAX_INSTANCES} instances (got {len(v)})")
        out: dict[str, str] = {}
        for key, name in v.items():
            if not (key.isascii() and key.isdigit() and 0 < len(key) <= 10):
                raise FieldProblem(f"[{key[:20]!r}]", "instance ids are decimal integers > 0")
            iid = int(key)
            if not 0 < iid < 2**31:
                raise FieldProblem(f"[{key!r}]", "instance ids are integers in 1 .. 2**31-1")
            try:
                out[str(iid)] = canonical_category(name)
            except UnknownCategoryError as exc:
                raise FieldProblem(f"[{key!r}]", str(exc)) from None
        return out

    def instance_categories(self) -> dict[int, str]:
        """``instances`` with integer keys (empty when none were given)."""
        return {int(k): c for k, c in (self.instances or {}).items()}


class BlobIn(Config):
    """An encoded image: ``format`` and base64 ``data``."""

    _section: ClassVar[str] = "blob"
    format: str
    data: str = Field(min_length=1)


class RGBIn(BlobIn):
    format: Literal["png", "jpeg"]


class DepthIn(BlobIn):
    format: Literal["png16_mm", "float32"]


class InstanceIdsIn(BlobIn):
    format: Literal["png16", "int32"]


class PoseIn(Config):
    """A planar pose in the world frame (m, rad)."""

    _section: ClassVar[str] = "pose"
    x: float = Field(allow_inf_nan=False, ge=-MAX_COORD_M, le=MAX_COORD_M)
    y: float = Field(allow_inf_nan=False, ge=-MAX_COORD_M, le=MAX_COORD_M)
    yaw: float = Field(allow_inf_nan=False, ge=-1000.0, le=1000.0)

    def to_pose(self) -> Pose:
        """The pose, ``yaw`` wrapped to [-pi, pi] only when it lies outside."""
        yaw = self.yaw if -math.pi <= self.yaw <= math.pi else wrap_angle(self.yaw)
        return Pose(self.x, self.y, yaw)


class StepIn(Config):
    """``POST /episodes/{id}/step``: one observation. ``step`` (optional) must be the next
    step's index (0 first); resending the previous index repeats the previous answer (a
    retried request), any other index is refused."""

    _section: ClassVar[str] = ""
    step: int | None = Field(default=None, ge=0)
    rgb: RGBIn
    depth: DepthIn
    pose: PoseIn
    tilt: float = Field(
        default=0.0, allow_inf_nan=False, ge=-math.pi / 2 - 1e-6, le=math.pi / 2 + 1e-6
    )
    collided: bool = False
    instance_ids: InstanceIdsIn | None = None


# ------------------------------------------------------------------------------ parsing

_M = TypeVar("_M", bound=BaseModel)


def parse_body(raw: bytes, model: type[_M]) -> _M:
    """``raw`` (a request body) as ``model``.

    Raises:
        ProtocolError: 400 for a body that is not one UTF-8 JSON object, 422 naming the
            first field that does not validate.
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ProtocolError("body", "not UTF-8 text", 400) from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise ProtocolError("body", "JSON nested too deeply", 400) from None
    except ValueError as exc:  # JSONDecodeError, or an integer too long to convert
        first = str(exc).splitlines()[0][:120]
        raise ProtocolError("body", f"not valid JSON ({first})", 400) from None
    if not isinstance(data, dict):
        raise ProtocolError("body", f"must be a JSON object (got {type(data).__name__})", 400)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        line = one_line(exc, "", model=model)
        field, _, problem = line.partition(": ")
        raise ProtocolError(field or "body", problem or line, 422) from None
    except RecursionError:
        raise ProtocolError("body", "JSON nested too deeply", 400) from None


# ------------------------------------------------------------------------------ images


def _b64(data: str, field: str, max_bytes: int) -> bytes:
    if len(data) > (max_bytes * 4) // 3 + 4:
        raise ProtocolError(field, f"longer than {max_bytes} decoded bytes allow", 413)
    try:
        return base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise ProtocolError(field, "not valid base64", 422) from None


def _png_header(blob: bytes) -> tuple[int, int, int, int] | None:
    """``(width, height, bit_depth, colour_type)`` from a PNG's IHDR, None if not a PNG."""
    if len(blob) < 33 or blob[:8] != _PNG_SIGNATURE or blob[12:16] != b"IHDR":
        return None
    width = int.from_bytes(blob[16:20], "big")
    height = int.from_bytes(blob[20:24], "big")
    return width, height, blob[24], blob[25]


_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def _jpeg_size(blob: bytes) -> tuple[int, int] | None:
    """``(width, height)`` from a JPEG's start-of-frame segment, None if none is found."""
    if blob[:2] != b"\xff\xd8":
        return None
    i = 2
    n = len(blob)
    while i + 4 <= n:
        if blob[i] != 0xFF:
            return None
        marker = blob[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD8:  # markers without a length
            i += 2
            continue
        length = int.from_bytes(blob[i + 2 : i + 4], "big")
        if marker in _SOF:
            if i + 9 > n:
                return None
            height = int.from_bytes(blob[i + 5 : i + 7], "big")
            width = int.from_bytes(blob[i + 7 : i + 9], "big")
            return width, height
        if length < 2:
            return None
        i += 2 + length
    return None


def image_size(blob: bytes) -> tuple[int, int] | None:
    """``(width, height)`` of a PNG or JPEG read from its header (nothing is decoded);
    None when ``blob`` is neither."""
    png = _png_header(blob)
    if png is not None:
        return png[0], png[1]
    return _jpeg_size(blob)


def _check_size(found: tuple[int, int] | None, camera: Camera, field: str, kind: str) -> None:
    if found is None:
        raise ProtocolError(field, f"not a {kind} image (no readable header)")
    if found != (camera.width, camera.height):
        raise ProtocolError(
            field,
            f"image is {found[0]}x{found[1]}, the episode's camera is "
            f"{camera.width}x{camera.height}",
        )


def _imdecode(blob: bytes, flags: int, field: str) -> Any:
    import cv2

    img = cv2.imdecode(np.frombuffer(blob, dtype=np.uint8), flags)
    if img is None:
        raise ProtocolError(field, "could not be decoded")
    return img


def decode_rgb(blob: BlobIn, camera: Camera, max_bytes: int, field: str = "rgb") -> Any:
    """The uint8 (H, W, 3) RGB image of a ``png``/``jpeg`` blob of the camera's size."""
    import cv2

    data = _b64(blob.data, f"{field}.data", max_bytes)
    if blob.format == "png":
        header = _png_header(data)
        _check_size(None if header is None else header[:2], camera, f"{field}.data", "PNG")
    else:
        _check_size(_jpeg_size(data), camera, f"{field}.data", "JPEG")
    img = _imdecode(data, cv2.IMREAD_COLOR, f"{field}.data")
    if img.shape[:2] != (camera.height, camera.width) or img.ndim != 3:
        raise ProtocolError(f"{field}.data", f"decoded to shape {img.shape}")
    return np.ascontiguousarray(img[..., ::-1], dtype=np.uint8)


def _raw(data: bytes, camera: Camera, dtype: str, field: str) -> Any:
    need = camera.width * camera.height * 4
    if len(data) != need:
        raise ProtocolError(
            field,
            f"{len(data)} bytes; {camera.width}x{camera.height} {dtype} needs {need}",
        )
    return np.frombuffer(data, dtype=np.dtype(dtype).newbyteorder("<")).reshape(
        camera.height, camera.width
    )


def _png16(data: bytes, camera: Camera, field: str) -> Any:
    import cv2

    header = _png_header(data)
    _check_size(None if header is None else header[:2], camera, field, "PNG")
    assert header is not None
    if header[2] != 16 or header[3] != 0:
        raise ProtocolError(
            field, f"must be a 16-bit greyscale PNG (bit depth {header[2]}, colour {header[3]})"
        )
    img = _imdecode(data, cv2.IMREAD_UNCHANGED, field)
    if img.dtype != np.uint16 or img.shape != (camera.height, camera.width):
        raise ProtocolError(field, f"decoded to {img.dtype} {img.shape}")
    return img


def decode_depth(blob: BlobIn, camera: Camera, max_bytes: int, field: str = "depth") -> FloatArray:
    """The float32 (H, W) depth in metres of a ``png16_mm``/``float32`` blob; readings
    outside ``[min_depth, max_depth]`` and non-finite ones become 0."""
    data = _b64(blob.data, f"{field}.data", max_bytes)
    if blob.format == "float32":
        depth = _raw(data, camera, "float32", f"{field}.data").astype(np.float32)
    else:
        depth = _png16(data, camera, f"{field}.data").astype(np.float32) / np.float32(1000.0)
    ok = np.isfinite(depth) & (depth >= camera.min_depth) & (depth <= camera.max_depth)
    return np.where(ok, depth, np.float32(0.0)).astype(np.float32)


def decode_instance_ids(
    blob: BlobIn, camera: Camera, max_bytes: int, field: str = "instance_ids"
) -> IntArray:
    """The int32 (H, W) instance buffer of a ``png16``/``int32`` blob (0 = no object)."""
    data = _b64(blob.data, f"{field}.data", max_bytes)
    if blob.format == "int32":
        ids = _raw(data, camera, "int32", f"{field}.data").astype(np.int32)
    else:
        ids = _png16(data, camera, f"{field}.data").astype(np.int32)
    if ids.size and int(ids.min()) < 0:
        raise ProtocolError(f"{field}.data", "instance ids must be >= 0")
    return np.asarray(ids, dtype=np.int32)


# ------------------------------------------------------------------------------ encoders


def encode_rgb(rgb: Any, fmt: str = "png", quality: int = 90) -> dict[str, str]:
    """``{"format", "data"}`` of a uint8 (H, W, 3) RGB image (``png`` is lossless)."""
    import cv2

    bgr = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8)[..., ::-1])
    if fmt == "png":
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    elif fmt == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    else:
        raise CognavError(f"rgb format {fmt!r}: use png or jpeg")
    if not ok:
        raise CognavError("could not encode the RGB image")
    return {"format": fmt, "data": base64.b64encode(buf.tobytes()).decode("ascii")}


def encode_depth(depth: Any, fmt: str = "float32") -> dict[str, str]:
    """``{"format", "data"}`` of a float32 (H, W) depth image in metres (``float32`` is
    exact; ``png16_mm`` rounds to millimetres)."""
    import cv2

    d = np.asarray(depth, dtype=np.float32)
    if fmt == "float32":
        raw = np.ascontiguousarray(d, dtype="<f4").tobytes()
    elif fmt == "png16_mm":
        mm = np.clip(np.nan_to_num(d, nan=0.0, posinf=0.0) * 1000.0 + 0.5, 0, 65535)
        ok, buf = cv2.imencode(".png", mm.astype(np.uint16))
        if not ok:
            raise CognavError("could not encode the depth image")
        raw = buf.tobytes()
    else:
        raise CognavError(f"depth format {fmt!r}: use float32 or png16_mm")
    return {"format": fmt, "data": base64.b64encode(raw).decode("ascii")}


def encode_instance_ids(ids: Any, fmt: str = "int32") -> dict[str, str]:
    """``{"format", "data"}`` of an int (H, W) instance buffer."""
    import cv2

    a = np.asarray(ids)
    if fmt == "int32":
        raw = np.ascontiguousarray(a, dtype="<i4").tobytes()
    elif fmt == "png16":
        if a.size and (int(a.min()) < 0 or int(a.max()) > 65535):
            raise CognavError("instance ids outside 0..65535 need the int32 format")
        ok, buf = cv2.imencode(".png", a.astype(np.uint16))
        if not ok:
            raise CognavError("could not encode the instance buffer")
        raw = buf.tobytes()
    else:
        raise CognavError(f"instance_ids format {fmt!r}: use int32 or png16")
    return {"format": fmt, "data": base64.b64encode(raw).decode("ascii")}


# ------------------------------------------------------------------------------ URLs


def check_server_url(url: str) -> str:
    """``url`` (``http(s)://host[:port][/prefix]``) without a trailing slash.

    Raises:
        ValueError: another scheme, no host, credentials, a query or a fragment in it.
    """
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https"):
        raise ValueError(f"must be an http:// or https:// URL (got {url[:60]!r})")
    if not parts.hostname:
        raise ValueError("has no host")
    if parts.username is not None or parts.password is not None:
        raise ValueError("must not hold credentials; the token comes from COGNAV_TOKEN")
    if parts.query or parts.fragment:
        raise ValueError("must not have a query or a fragment")
    try:
        _ = parts.port
    except ValueError:
        raise ValueError("has an invalid port") from None
    return url.rstrip("/")
