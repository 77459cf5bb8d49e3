"""``cognav serve``: an agent behind a small JSON-over-HTTP API, for robots.

:class:`RobotServer` wraps the standard library's ``ThreadingHTTPServer`` (no web framework:
the API is five routes of JSON, and a dependency-free server is one less thing to install
on a robot's computer). One request per thread; the agents' work is serialised by one lock,
so concurrent episodes never share an agent's state and results do not depend on timing.

Routes (every one needs ``Authorization: Bearer <COGNAV_TOKEN>``):

========  =========================  ======================================================
method    path                       what
========  =========================  ======================================================
GET       ``/health``                ``{"status": "ok", "agent", "episodes", "limits"}``
POST      ``/episodes``              open an episode (:class:`~.protocol.OpenEpisodeIn`)
GET       ``/episodes/{id}``         its status (steps, last answer)
POST      ``/episodes/{id}/step``    an observation (:class:`~.protocol.StepIn`) -> action, waypoint
DELETE    ``/episodes/{id}``         close it
========  =========================  ======================================================

Security: the token is compared in constant time (:func:`hmac.compare_digest`); bodies are
JSON only, need a ``Content-Length`` and are capped (:attr:`ServerLimits.max_body_bytes`,
413 without reading them); image sizes are capped and checked from their headers before
decoding; every field is validated before a session is touched (one JSON error naming the
field, 4xx, the session unharmed); idle sessions expire; a slow client is cut off after
:attr:`ServerLimits.request_timeout_s`. With a certificate and key (:func:`tls_context`,
``cognav serve --certfile --keyfile``) it speaks HTTPS only (TLS 1.2+, the standard
library's :mod:`ssl`); each connection's handshake runs in its own thread, so a client that
stalls it holds no one else up.
"""

from __future__ import annotations

import contextlib
import hmac
import logging
import re
import secrets
import socket
import ssl
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable
from urllib.parse import urlsplit

from pydantic import Field

from cognav.core.config import Config
from cognav.core.errors import CognavError
from cognav.core.types import Action, Camera, EpisodeInfo, IntArray, Observation, Pose

from .protocol import (
    OpenEpisodeIn,
    ProtocolError,
    StepIn,
    decode_depth,
    decode_instance_ids,
    decode_rgb,
    parse_body,
)

if TYPE_CHECKING:
    from cognav.agents.base import Agent
    from cognav.agents.specs import AgentSpec
    from cognav.sim.geodesic import GoalDistance

__all__ = ["MIN_TOKEN_CHARS", "RobotServer", "ServerLimits", "check_token", "tls_context"]

log = logging.getLogger(__name__)

#: Shortest accepted ``COGNAV_TOKEN``.
MIN_TOKEN_CHARS = 16
TOKEN_ENV = "COGNAV_TOKEN"
_SESSION_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_FORGET_EXPIRED = 1024
FRAME = "world: x forward, y left, z up (m); yaw counter-clockwise from +x (rad)"


class ServerLimits(Config):
    """What a client may ask of the server: ``max_body_bytes`` per request,
    ``max_pixels`` (width x height) and ``max_side`` of the camera, ``max_sessions`` open
    at once, ``idle_timeout_s`` before an untouched session expires, and
    ``request_timeout_s`` for a client to send its request."""

    _section: ClassVar[str] = "serve"
    max_body_bytes: int = Field(default=16 * 1024 * 1024, ge=1024, le=1024**3)
    max_pixels: int = Field(default=1920 * 1080, ge=256)
    max_side: int = Field(default=4096, ge=16, le=4096)
    max_sessions: int = Field(default=8, ge=1, le=1024)
    idle_timeout_s: float = Field(default=300.0, gt=0.0)
    request_timeout_s: float = Field(default=30.0, gt=0.0)


def check_token(token: str | None) -> str:
    """The server's token, checked: set, at least :data:`MIN_TOKEN_CHARS` printable ASCII
    characters without spaces.

    Raises:
        CognavError: one line naming ``COGNAV_TOKEN``.
    """
    hint = (
        "e.g. export COGNAV_TOKEN=$(python -c 'import secrets; print(secrets.token_urlsafe(32))')"
    )
    if not token:
        raise CognavError(
            f"{TOKEN_ENV}: not set; the server refuses to start without a token ({hint})"
        )
    if not (token.isascii() and token.isprintable()) or any(c.isspace() for c in token):
        raise CognavError(f"{TOKEN_ENV}: must be printable ASCII without spaces")
    if len(token) < MIN_TOKEN_CHARS:
        raise CognavError(f"{TOKEN_ENV}: must be at least {MIN_TOKEN_CHARS} characters ({hint})")
    return token


# ------------------------------------------------------------------------------ sessions


def tls_context(certfile: str, keyfile: str | None = None) -> ssl.SSLContext:
    """A server-side TLS context (TLS 1.2 or newer) with the PEM certificate chain
    ``certfile`` and its private key ``keyfile`` (None: the key is in ``certfile``).

    Raises:
        CognavError: a missing or unreadable file, or a key that does not match (one line
            naming the file).
    """
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        ctx.load_cert_chain(certfile, keyfile)
    except FileNotFoundError as exc:
        raise CognavError(
            f"--certfile/--keyfile: {exc.filename or certfile}: no such file"
        ) from None
    except (ssl.SSLError, OSError) as exc:
        reason = getattr(exc, "reason", None) or exc.strerror or type(exc).__name__
        raise CognavError(
            f"--certfile {certfile} --keyfile {keyfile or certfile}: cannot load the "
            f"certificate and key ({reason})"
        ) from None
    return ctx


class _RemoteTruth:
    """The :class:`~cognav.sim.base.GroundTruth` a robot can give: the instance table sent
    when the episode opened and the instance buffer of the latest observation (simulated
    perception). Everything else is privileged and unknown here."""

    def __init__(self, categories: Mapping[int, str]) -> None:
        self._categories = dict(categories)
        self._ids: IntArray | None = None

    def set_frame(self, ids: IntArray) -> None:
        self._ids = ids

    def instance_categories(self) -> Mapping[int, str]:
        return self._categories

    def instance_ids(self) -> IntArray | None:
        return self._ids

    def _unknown(self, what: str) -> CognavError:
        return CognavError(f"{what}: privileged world knowledge is not available to a served agent")

    @property
    def turn_angle(self) -> float:
        raise self._unknown("turn_angle")

    @property
    def success_distance(self) -> float:
        raise self._unknown("success_distance")

    def goal_distance(self, category: str) -> GoalDistance:
        raise self._unknown("goal_distance")

    def forward(self, pose: Pose) -> Pose:
        raise self._unknown("forward")


@runtime_checkable
class _HasWaypoint(Protocol):
    @property
    def goal_waypoint(self) -> tuple[float, float] | None: ...


@dataclass
class _Session:
    id: str
    agent: Agent
    info: EpisodeInfo
    camera: Camera
    truth: _RemoteTruth | None
    last_used: float
    next_step: int = 0
    last_reply: dict[str, Any] | None = None
    ended: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)


def agent_view(agent: Agent) -> dict[str, Any]:
    """What a reply tells besides the action: the goal ``waypoint`` (``{"x", "y"}`` in the
    world frame, None when the agent has none), the cognitive ``state``, the chosen
    ``landmark``, the approached ``instance`` and the ``decision_step`` (None for agents
    without decisions)."""
    from cognav.agents.cognav_agent import CogNavAgent

    out: dict[str, Any] = {
        "waypoint": None,
        "state": None,
        "landmark": None,
        "instance": None,
        "decision_step": None,
    }
    if isinstance(agent, _HasWaypoint):
        wp = agent.goal_waypoint
        if wp is not None:
            out["waypoint"] = {"x": float(wp[0]), "y": float(wp[1])}
    if isinstance(agent, CogNavAgent):
        out["state"] = str(agent.policy.state)
        if agent.decisions:
            d = agent.decisions[-1]
            out["landmark"] = d.landmark
            out["instance"] = d.instance
            out["decision_step"] = d.step
    return out


# ------------------------------------------------------------------------------ server


@dataclass(frozen=True)
class Reply:
    """One HTTP answer: status, JSON body, extra headers, and whether to close."""

    status: int
    body: Mapping[str, Any]
    headers: Mapping[str, str] = field(default_factory=dict)
    close: bool = False


def _error(exc: ProtocolError, **headers: str) -> Reply:
    return Reply(exc.status, exc.to_json(), headers)


class RobotServer:
    """Serves the agent ``spec`` describes (see the module docstring).

    Args:
        spec: the agent (not privileged, not ``remote``); one is built per episode.
        token: the bearer token (``COGNAV_TOKEN``), checked by :func:`check_token`.
        host, port: where to listen (port 0: any free port; see :attr:`url`).
        seed: the agents' seed when an episode does not give one.
        limits: :class:`ServerLimits`.
        clock: seconds, monotonic (tests pass a fake one to expire sessions).
        tls: a server-side TLS context (:func:`tls_context`): HTTPS only; None: plain HTTP.

    Raises:
        CognavError: a bad token, an agent that cannot be served, or an address that
            cannot be bound — one line.
    """

    def __init__(
        self,
        spec: AgentSpec,
        token: str | None,
        host: str = "127.0.0.1",
        port: int = 8765,
        *,
        seed: int = 0,
        limits: ServerLimits | None = None,
        clock: Callable[[], float] = time.monotonic,
        tls: ssl.SSLContext | None = None,
    ) -> None:
        self._token = check_token(token).encode("ascii")
        self.tls = tls
        if spec.privileged:
            raise CognavError(
                f"agent {spec.agent}: privileged (needs the world's ground truth); "
                "it cannot be served to a robot"
            )
        if spec.agent == "remote":
            raise CognavError("agent remote: serve the agent itself, not a remote one")
        self.spec = spec
        self.seed = seed
        self.limits = limits or ServerLimits()
        self._clock = clock
        self._sessions: dict[str, _Session] = {}
        self._expired: OrderedDict[str, str] = OrderedDict()
        self._lock = threading.RLock()  # the session table
        self._compute = threading.Lock()  # agents' work, one at a time
        handler = type(
            "_BoundHandler", (_Handler,), {"app": self, "timeout": self.limits.request_timeout_s}
        )
        try:
            self._httpd = _HTTPServer((host, port), handler, self)
        except OSError as exc:
            raise CognavError(
                f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc})"
            ) from None
        self._thread: threading.Thread | None = None

    # ----------------------------------------------------------------- lifecycle
    @property
    def address(self) -> tuple[str, int]:
        """The ``(host, port)`` listened on (the real port when 0 was asked)."""
        host, port = self._httpd.server_address[:2]
        return str(host), int(port)

    @property
    def url(self) -> str:
        """``http://host:port`` (``https://`` with TLS)."""
        host, port = self.address
        scheme = "https" if self.tls is not None else "http"
        return f"{scheme}://[{host}]:{port}" if ":" in host else f"{scheme}://{host}:{port}"

    def serve_forever(self) -> None:
        """Serve until :meth:`shutdown` (or Ctrl-C in the caller)."""
        self._httpd.serve_forever(poll_interval=0.5)

    def start(self) -> RobotServer:
        """Serve from a daemon thread; returns self."""
        self._thread = threading.Thread(target=self.serve_forever, name="cognav-serve", daemon=True)
        self._thread.start()
        return self

    def shutdown(self) -> None:
        """Stop serving and close the socket."""
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout=10)
            self._thread = None
        self._httpd.server_close()

    def __enter__(self) -> RobotServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    @property
    def open_sessions(self) -> int:
        with self._lock:
            return len(self._sessions)

    # ----------------------------------------------------------------- sessions
    def sweep(self) -> None:
        """Drop sessions idle for longer than ``limits.idle_timeout_s``."""
        now = self._clock()
        ttl = self.limits.idle_timeout_s
        with self._lock:
            for sid, s in list(self._sessions.items()):
                if now - s.last_used > ttl:
                    del self._sessions[sid]
                    self._forget(sid, f"expired after {ttl:g} s without a request")
                    log.info("episode %s expired", sid)

    def _forget(self, sid: str, why: str) -> None:
        self._expired[sid] = why
        while len(self._expired) > _FORGET_EXPIRED:
            self._expired.popitem(last=False)

    def _session(self, sid: str) -> _Session:
        with self._lock:
            s = self._sessions.get(sid)
            if s is None:
                if sid in self._expired:
                    raise ProtocolError("episode", f"{sid}: {self._expired[sid]}", 410)
                raise ProtocolError("episode", f"no open episode {sid[:64]!r}", 404)
            s.last_used = self._clock()
            return s

    # ----------------------------------------------------------------- routes
    def authorized(self, header: str | None) -> bool:
        """Whether an ``Authorization`` header carries the token (constant-time compare)."""
        scheme, _, value = (header or "").partition(" ")
        given = value.strip().encode("utf-8", "replace")
        ok = hmac.compare_digest(given, self._token)
        return ok and scheme.lower() == "bearer"

    def route(self, method: str, path: str) -> tuple[str, str | None] | None:
        """``(route, episode id)`` of a request, None for an unknown path."""
        parts = [p for p in urlsplit(path).path.split("/") if p]
        if parts == ["health"]:
            return "health", None
        if parts == ["episodes"]:
            return "episodes", None
        if len(parts) in (2, 3) and parts[0] == "episodes" and _SESSION_ID.match(parts[1]):
            if len(parts) == 2:
                return "episode", parts[1]
            if parts[2] == "step":
                return "step", parts[1]
        return None

    ALLOWED: ClassVar[dict[str, tuple[str, ...]]] = {
        "health": ("GET",),
        "episodes": ("POST",),
        "episode": ("GET", "DELETE"),
        "step": ("POST",),
    }

    def handle(self, method: str, route: str, sid: str | None, body: bytes) -> Reply:
        """Answer one authorized request of a known route."""
        self.sweep()
        try:
            if route == "health":
                return Reply(200, self._health())
            if route == "episodes":
                return self._open(body)
            assert sid is not None
            if route == "step":
                return self._step(sid, body)
            if method == "DELETE":
                return self._close(sid)
            return Reply(200, self._status(self._session(sid)))
        except ProtocolError as exc:
            return _error(exc)

    def _health(self) -> dict[str, Any]:
        return {
            "status": "ok",
            "agent": self.spec.label,
            "episodes": self.open_sessions,
            "frame": FRAME,
            "limits": self.limits.model_dump(mode="json"),
        }

    def _open(self, body: bytes) -> Reply:
        req = parse_body(body, OpenEpisodeIn)
        cam = req.camera
        lim = self.limits
        for name, side in (("width", cam.width), ("height", cam.height)):
            if side > lim.max_side:
                raise ProtocolError(f"camera.{name}", f"at most {lim.max_side} px (got {side})")
        if cam.width * cam.height > lim.max_pixels:
            raise ProtocolError(
                "camera.width",
                f"{cam.width}x{cam.height} is more than the server's {lim.max_pixels} pixels",
            )
        with self._lock:
            self._check_room()
        from cognav.agents.specs import BuildContext

        truth = _RemoteTruth(req.instance_categories()) if req.instances is not None else None
        sid = secrets.token_urlsafe(12)
        info = EpisodeInfo(
            episode_id=req.episode_id or sid,
            scene_id=req.scene_id,
            object_category=req.object_category,
            max_steps=req.max_steps,
        )
        seed = self.seed if req.seed is None else req.seed
        with self._compute:
            try:
                agent = self.spec.build(BuildContext(seed=seed, truth=truth))
            except CognavError as exc:
                where = "instances" if truth is None else "agent"
                raise ProtocolError(
                    where,
                    f"agent {self.spec.label} cannot run this episode ({exc}); with the "
                    "simulated detector send 'instances' here and 'instance_ids' every step",
                ) from None
            agent.reset(info)
        camera = cam.to_camera()
        with self._lock:
            self._check_room()
            self._sessions[sid] = _Session(sid, agent, info, camera, truth, self._clock())
        log.info("episode %s opened (%s)", sid, info.object_category)
        return Reply(
            201,
            {
                "episode": sid,
                "episode_id": info.episode_id,
                "object_category": info.object_category,
                "agent": self.spec.label,
                "max_steps": info.max_steps,
                "seed": seed,
                "camera": {
                    "width": camera.width,
                    "height": camera.height,
                    "hfov_deg": camera.hfov_deg,
                    "height_m": camera.height_m,
                    "min_depth": camera.min_depth,
                    "max_depth": camera.max_depth,
                },
                "idle_timeout_s": self.limits.idle_timeout_s,
                "frame": FRAME,
            },
            {"Location": f"/episodes/{sid}"},
        )

    def _check_room(self) -> None:
        """Make room for one more session: ended episodes go first; 503 when all the
        ``max_sessions`` are running."""
        cap = self.limits.max_sessions
        if len(self._sessions) < cap:
            return
        for sid, s in list(self._sessions.items()):
            if s.ended and len(self._sessions) >= cap:
                del self._sessions[sid]
                self._forget(sid, "closed (it had ended and its place was needed)")
        if len(self._sessions) >= cap:
            raise ProtocolError("episodes", f"{cap} episodes are running; close one first", 503)

    def _status(self, s: _Session) -> dict[str, Any]:
        return {
            "episode": s.id,
            "episode_id": s.info.episode_id,
            "object_category": s.info.object_category,
            "steps": s.next_step,
            "done": s.ended,
            "last": s.last_reply,
        }

    def _close(self, sid: str) -> Reply:
        s = self._session(sid)
        with self._lock:
            self._sessions.pop(sid, None)
            self._forget(sid, "closed")
        return Reply(200, {"episode": sid, "closed": True, "steps": s.next_step})

    def _step(self, sid: str, body: bytes) -> Reply:
        s = self._session(sid)
        req = parse_body(body, StepIn)
        if not s.lock.acquire(timeout=self.limits.request_timeout_s):
            raise ProtocolError("episode", f"{sid}: busy with another step", 409)
        try:
            if req.step is not None and req.step != s.next_step:
                if req.step == s.next_step - 1 and s.last_reply is not None:
                    return Reply(200, s.last_reply)  # a retried request: the same answer
                raise ProtocolError("step", f"expected step {s.next_step} (got {req.step})", 409)
            if s.ended:
                raise ProtocolError("step", f"episode {sid} has ended; open a new one", 409)
            obs, ids = self._observation(s, req)
            with self._compute:
                if s.truth is not None and ids is not None:
                    s.truth.set_frame(ids)
                try:
                    action = Action(s.agent.act(obs))
                    view = agent_view(s.agent)
                except Exception as exc:  # the agent failed: the session cannot go on
                    log.exception("episode %s: the agent failed", sid)
                    with self._lock:
                        self._sessions.pop(sid, None)
                        self._forget(sid, f"closed after an agent error ({type(exc).__name__})")
                    raise ProtocolError(
                        "agent", f"failed ({type(exc).__name__}: {exc}); the episode is closed", 500
                    ) from None
            s.next_step += 1
            done = action == Action.STOP or s.next_step >= s.info.max_steps
            s.ended = done
            reply = {"episode": sid, "step": obs.step, "action": action.value, **view, "done": done}
            s.last_reply = reply
            return Reply(200, reply)
        finally:
            s.lock.release()

    def _observation(self, s: _Session, req: StepIn) -> tuple[Observation, IntArray | None]:
        cam = s.camera
        cap = self.limits.max_body_bytes
        rgb = decode_rgb(req.rgb, cam, cap)
        depth = decode_depth(req.depth, cam, cap)
        ids: IntArray | None = None
        if req.instance_ids is not None:
            if s.truth is None:
                raise ProtocolError("instance_ids", "the episode was opened without 'instances'")
            ids = decode_instance_ids(req.instance_ids, cam, cap)
        elif s.truth is not None:
            raise ProtocolError(
                "instance_ids", "required every step: the episode was opened with 'instances'"
            )
        obs = Observation(
            rgb=rgb,
            depth=depth,
            pose=req.pose.to_pose(),
            tilt=req.tilt,
            collided=req.collided,
            step=s.next_step,
            camera=cam,
        )
        return obs, ids


class _HTTPServer(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], handler: type[_Handler], app: RobotServer):
        self.app = app
        super().__init__(address, handler)

    def service_actions(self) -> None:  # called by serve_forever between polls
        self.app.sweep()

    def finish_request(self, request: Any, client_address: Any) -> None:
        """With TLS, the handshake in this connection's thread (bounded by the request
        timeout); a failed one closes the connection quietly."""
        tls = self.app.tls
        if tls is None:
            super().finish_request(request, client_address)
            return
        request.settimeout(self.app.limits.request_timeout_s)
        try:
            wrapped = tls.wrap_socket(request, server_side=True)
        except (ssl.SSLError, OSError) as exc:  # plain HTTP, a bad client, a stall
            log.debug("TLS handshake with %s failed: %s", client_address, exc)
            return
        try:
            super().finish_request(wrapped, client_address)
        finally:
            with contextlib.suppress(OSError):
                wrapped.shutdown(socket.SHUT_WR)
            wrapped.close()


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "cognav-serve"
    sys_version = ""
    app: ClassVar[RobotServer]

    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_POST(self) -> None:
        self._dispatch("POST")

    def do_DELETE(self) -> None:
        self._dispatch("DELETE")

    def do_PUT(self) -> None:
        self._dispatch("PUT")

    def do_PATCH(self) -> None:
        self._dispatch("PATCH")

    def log_message(self, format: str, *args: Any) -> None:
        log.info("%s %s", self.address_string(), format % args)

    def _dispatch(self, method: str) -> None:
        app = self.app
        try:
            reply = self._answer(method, app)
        except Exception:  # never a traceback to the client, never a dead thread
            log.exception("request failed")
            reply = Reply(500, ProtocolError("server", "internal error", 500).to_json(), close=True)
        self._send(reply)

    def _answer(self, method: str, app: RobotServer) -> Reply:
        if not app.authorized(self.headers.get("Authorization")):
            err = ProtocolError("authorization", "missing or wrong bearer token", 401)
            return Reply(401, err.to_json(), {"WWW-Authenticate": "Bearer"}, close=True)
        found = app.route(method, self.path)
        if found is None:
            return Reply(
                404,
                ProtocolError("path", f"no such route {self.path[:80]!r}", 404).to_json(),
                close=True,
            )
        route, sid = found
        allowed = app.ALLOWED[route]
        if method not in allowed:
            err = ProtocolError(
                "method", f"{method} not allowed here; use {', '.join(allowed)}", 405
            )
            return Reply(405, err.to_json(), {"Allow": ", ".join(allowed)}, close=True)
        body = b""
        if method == "POST":
            got = self._read_body(app.limits.max_body_bytes)
            if isinstance(got, Reply):
                return got
            body = got
        return app.handle(method, route, sid, body)

    def _read_body(self, cap: int) -> bytes | Reply:
        if self.headers.get("Transfer-Encoding"):
            err = ProtocolError("body", "chunked bodies are not accepted; send Content-Length", 411)
            return Reply(411, err.to_json(), close=True)
        length_text = self.headers.get("Content-Length")
        if length_text is None:
            return Reply(
                411, ProtocolError("body", "Content-Length required", 411).to_json(), close=True
            )
        try:
            length = int(length_text)
        except ValueError:
            length = -1
        if length < 0:
            err = ProtocolError("body", f"bad Content-Length {length_text[:20]!r}", 400)
            return Reply(400, err.to_json(), close=True)
        if length > cap:
            err = ProtocolError("body", f"{length} bytes is more than the server's {cap}", 413)
            return Reply(413, err.to_json(), close=True)
        ctype = (self.headers.get("Content-Type") or "").split(";")[0].strip().lower()
        if ctype != "application/json":
            self.rfile.read(length)
            err = ProtocolError("content-type", "must be application/json", 415)
            return Reply(415, err.to_json())
        try:
            body = self.rfile.read(length)
        except TimeoutError:
            return Reply(408, ProtocolError("body", "sent too slowly", 408).to_json(), close=True)
        if len(body) != length:
            return Reply(
                400, ProtocolError("body", "shorter than Content-Length", 400).to_json(), close=True
            )
        return body

    def _send(self, reply: Reply) -> None:
        import json

        try:
            data = json.dumps(reply.body, allow_nan=False, separators=(",", ":")).encode()
        except ValueError:  # a non-finite number from the agent: never invalid JSON out
            log.error("an answer held a non-finite number: %r", reply.body)
            err = ProtocolError("server", "internal error (non-finite number)", 500)
            reply = Reply(500, err.to_json(), close=True)
            data = json.dumps(reply.body).encode()
        try:
            self.send_response(reply.status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            for key, value in reply.headers.items():
                self.send_header(key, value)
            if reply.close:
                self.send_header("Connection", "close")
                self.close_connection = True
            self.end_headers()
            self.wfile.write(data)
        except OSError:  # the client went away
            self.close_connection = True
