"""The ``remote`` agent: an HTTP client of ``cognav serve`` that is an
:class:`~cognav.agents.base.Agent`.

``reset(episode_info)`` forgets the last episode (and closes its session on the server);
the first ``act(observation)`` opens an episode (``POST /episodes``, with the observation's
camera), every ``act`` posts the observation (``POST /episodes/{id}/step``) and returns the
server's action. RGB goes as PNG and depth as raw float32 (both lossless), so a run through
the server is the same run as in-process. When the agent is built in a world with ground
truth (the embedded simulator) and ``send_instances`` is on, the world's instance table and
every frame's instance buffer go along, for the served agent's simulated detector.

Every failure — no server, a refused connection, a timeout, an HTTP error, an answer that
is not the protocol's — is one :class:`~cognav.core.errors.CognavError` line naming the URL.
Requests never go through a proxy (``http_proxy`` is ignored); answers are read up to
:data:`MAX_ANSWER_BYTES`.
"""

from __future__ import annotations

import contextlib
import json
import socket
import urllib.error
import urllib.request
from typing import TYPE_CHECKING, Any

from cognav.core.errors import CognavError
from cognav.core.redact import redact_url
from cognav.core.types import Action, Camera, EpisodeInfo, Observation

from .protocol import check_server_url, encode_depth, encode_instance_ids, encode_rgb

if TYPE_CHECKING:
    from cognav.perception.base import InstanceTruth

__all__ = ["MAX_ANSWER_BYTES", "RemoteAgent", "ServerClient"]

#: Longest answer read from the server (bytes).
MAX_ANSWER_BYTES = 1 << 20
#: Retries of a step whose answer was lost (timeout or reset connection): the server
#: repeats its answer for a resent step index, so a retry never takes two steps.
STEP_RETRIES = 1


class ServerClient:
    """JSON requests to a ``cognav serve`` at ``url`` with the bearer ``token``.

    Raises:
        CognavError: from the constructor, for a bad URL or no token.
    """

    def __init__(self, url: str, token: str | None, timeout_s: float = 30.0) -> None:
        try:
            self.url = check_server_url(url)
        except ValueError as exc:
            raise CognavError(f"agent remote: url {redact_url(url)}: {exc}") from None
        if not token:
            raise CognavError("agent remote: COGNAV_TOKEN is not set (the server's token)")
        self._token = token
        self.timeout_s = timeout_s
        self._opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))

    def request(self, method: str, path: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
        """The JSON answer of ``method path`` (``body`` as JSON).

        Raises:
            CognavError: one line naming the URL (and the server's error, for HTTP 4xx/5xx).
        """
        where = f"{redact_url(self.url)}{path}"
        data = None if body is None else json.dumps(body, allow_nan=False).encode()
        req = urllib.request.Request(f"{self.url}{path}", data=data, method=method)
        req.add_header("Authorization", f"Bearer {self._token}")
        req.add_header("Accept", "application/json")
        if data is not None:
            req.add_header("Content-Type", "application/json")
        try:
            with self._opener.open(req, timeout=self.timeout_s) as resp:
                raw = resp.read(MAX_ANSWER_BYTES + 1)
        except urllib.error.HTTPError as exc:
            detail = _error_detail(exc)
            raise CognavError(
                f"agent remote: {method} {where}: HTTP {exc.code}: {detail}"
            ) from None
        except urllib.error.URLError as exc:
            reason = exc.reason
            if isinstance(reason, ConnectionRefusedError):
                text = "connection refused (is `cognav serve` running there?)"
            elif isinstance(reason, TimeoutError | socket.timeout):
                text = f"no answer within {self.timeout_s:g} s"
            else:
                text = str(reason)
            raise _Unreachable(f"agent remote: {method} {where}: {text}") from None
        except (TimeoutError, ConnectionError, OSError) as exc:
            if isinstance(exc, TimeoutError):
                text = f"no answer within {self.timeout_s:g} s"
            else:
                text = f"{type(exc).__name__}: {exc}"
            raise _Unreachable(f"agent remote: {method} {where}: {text}") from None
        if len(raw) > MAX_ANSWER_BYTES:
            raise CognavError(f"agent remote: {where}: answer longer than {MAX_ANSWER_BYTES} bytes")
        try:
            answer = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise CognavError(f"agent remote: {where}: the answer is not JSON") from None
        if not isinstance(answer, dict):
            raise CognavError(f"agent remote: {where}: the answer is not a JSON object")
        return answer

    def health(self) -> dict[str, Any]:
        """``GET /health`` (checks the server is up and the token is right)."""
        return self.request("GET", "/health")


class _Unreachable(CognavError):
    """No answer came back (the request may or may not have reached the server)."""


def _error_detail(exc: urllib.error.HTTPError) -> str:
    try:
        raw = exc.read(MAX_ANSWER_BYTES)
        body = json.loads(raw.decode("utf-8"))
        if isinstance(body, dict) and isinstance(body.get("error"), str):
            return " ".join(body["error"].split())[:300]
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        pass
    return str(exc.reason)


def camera_json(camera: Camera) -> dict[str, Any]:
    """The ``camera`` object of ``POST /episodes`` for ``camera``."""
    return {
        "width": camera.width,
        "height": camera.height,
        "hfov_deg": camera.hfov_deg,
        "height_m": camera.height_m,
        "min_depth": camera.min_depth,
        "max_depth": camera.max_depth,
    }


class RemoteAgent:
    """The agent served at ``url`` (see the module docstring).

    Args:
        url: the server's root (``http://127.0.0.1:8765``).
        token: its bearer token (``COGNAV_TOKEN``).
        timeout_s: per request.
        truth: the world's instance table and buffers (simulated perception), or None.
        seed: sent with each episode (the served agent's seed).
    """

    def __init__(
        self,
        url: str,
        token: str | None,
        *,
        timeout_s: float = 30.0,
        truth: InstanceTruth | None = None,
        seed: int = 0,
    ) -> None:
        self.client = ServerClient(url, token, timeout_s)
        self.truth = truth
        self.seed = seed
        self._info: EpisodeInfo | None = None
        self._session: str | None = None
        self.replies: list[dict[str, Any]] = []

    @property
    def session(self) -> str | None:
        """The server's id of the current episode (None before the first step)."""
        return self._session

    @property
    def last_reply(self) -> dict[str, Any] | None:
        """The server's latest answer (action, waypoint, state, landmark, ...)."""
        return self.replies[-1] if self.replies else None

    def reset(self, episode_info: EpisodeInfo) -> None:
        self.close()
        self._info = episode_info
        self.replies = []

    def close(self) -> None:
        """Close the current episode on the server (best effort: it expires anyway)."""
        sid, self._session = self._session, None
        if sid is not None:
            with contextlib.suppress(CognavError):
                self.client.request("DELETE", f"/episodes/{sid}")

    def _open(self, obs: Observation) -> str:
        info = self._info
        if info is None:
            raise CognavError("agent remote: act() before reset()")
        body: dict[str, Any] = {
            "object_category": info.object_category,
            "episode_id": info.episode_id,
            "scene_id": info.scene_id,
            "max_steps": info.max_steps,
            "seed": self.seed,
            "camera": camera_json(obs.camera),
        }
        if self.truth is not None:
            body["instances"] = {str(k): v for k, v in self.truth.instance_categories().items()}
        answer = self.client.request("POST", "/episodes", body)
        sid = answer.get("episode")
        if not isinstance(sid, str):
            raise CognavError(f"agent remote: {self.client.url}: no episode id in the answer")
        return sid

    def act(self, observation: Observation) -> Action:
        if self._session is None:
            self._session = self._open(observation)
        body: dict[str, Any] = {
            "step": observation.step,
            "rgb": encode_rgb(observation.rgb, "png"),
            "depth": encode_depth(observation.depth, "float32"),
            "pose": {
                "x": observation.pose.x,
                "y": observation.pose.y,
                "yaw": observation.pose.yaw,
            },
            "tilt": observation.tilt,
            "collided": observation.collided,
        }
        if self.truth is not None:
            ids = self.truth.instance_ids()
            if ids is None:
                raise CognavError("agent remote: the world gave no instance buffer")
            body["instance_ids"] = encode_instance_ids(ids, "int32")
        path = f"/episodes/{self._session}/step"
        for attempt in range(STEP_RETRIES + 1):
            try:
                answer = self.client.request("POST", path, body)
                break
            except _Unreachable:
                if attempt == STEP_RETRIES:
                    raise
        try:
            action = Action(str(answer.get("action")))
        except ValueError:
            raise CognavError(
                f"agent remote: {self.client.url}: unknown action {answer.get('action')!r}"
            ) from None
        self.replies.append(answer)
        if answer.get("done") is True:  # the server's episode is over: free its place
            self.close()
        return action

    def trace(self) -> dict[str, Any]:
        """The served agent's states per step and the server's answers (without images)."""
        return {
            "target": self._info.object_category if self._info else "",
            "states": [r.get("state") for r in self.replies],
            "decisions": [],
            "timings_s": {},
            "map_timings": {},
            "remote": {
                "url": redact_url(self.client.url),
                "episode": self.replies[-1].get("episode") if self.replies else None,
                "replies": list(self.replies),
            },
        }
