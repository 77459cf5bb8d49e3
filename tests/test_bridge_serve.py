"""``cognav serve`` as a user starts it: a subprocess with ``COGNAV_TOKEN`` set, driven over
HTTP with cognav.serve.client — 401 without the token, a 4xx JSON error naming the field of
a bad step (the session goes on), and a clean stop (exit 0, socket closed) on SIGTERM and
on SIGINT."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from cognav.core.errors import CognavError
from cognav.core.types import Action, Camera, EpisodeInfo, Observation, Pose
from cognav.serve.client import RemoteAgent, ServerClient
from cognav.serve.protocol import encode_depth, encode_instance_ids, encode_rgb

TOKEN = "bridge-test-token-0123456789"
CAMERA = Camera(width=64, height=48)
#: A safety limit for a server to come up on a loaded machine (not a measured time).
START_LIMIT_S = 120.0


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Served:
    """A ``cognav serve`` subprocess and the URL it printed."""

    def __init__(self, agent: str) -> None:
        env = {**os.environ, "COGNAV_TOKEN": TOKEN}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cognav.cli", "serve", "--agent", agent, "--port", "0"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            # SIGINT as a terminal leaves it, even when the tests run as a shell script's
            # background job (which inherits SIGINT ignored, and Python keeps it so)
            preexec_fn=_sigint_default,
        )
        self._line: list[str] = []
        self._reader = threading.Thread(target=self._read_first_line, daemon=True)
        self._reader.start()

    def _read_first_line(self) -> None:
        assert self.proc.stdout is not None
        self._line.append(self.proc.stdout.readline())

    def url(self) -> str:
        """Wait for the "serving agent ... on URL" line and return the URL."""
        self._reader.join(START_LIMIT_S)
        line = self._line[0] if self._line else ""
        if "serving agent" not in line:
            self.proc.kill()
            _, err = self.proc.communicate()
            pytest.fail(f"cognav serve did not start: {line!r} {err[-800:]!r}")
        return line.split(" on ", 1)[1].split(" ", 1)[0]

    def stop(self, sig: signal.Signals) -> tuple[int, str]:
        """Send ``sig``; the exit code and stderr."""
        self.proc.send_signal(sig)
        _, err = self.proc.communicate(timeout=240)  # a cold numba cache on a loaded CI box
        return self.proc.returncode, err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def servers() -> Iterator[dict[str, Served]]:
    started = {agent: Served(agent) for agent in ("fbe", "cognav")}  # both start at once
    yield started
    for s in started.values():
        s.kill()


def _raw(url: str, method: str, path: str, body: Any = None, token: str | None = TOKEN) -> Any:
    """(status, JSON answer) of one request, errors included."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method=method)
    if token is not None:
        req.add_header("Authorization", f"Bearer {token}")
    if data is not None:
        req.add_header("Content-Type", "application/json")
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(req, timeout=60) as resp:
            return resp.status, json.loads(resp.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def _obs(step: int) -> Observation:
    rng = np.random.default_rng(step)
    return Observation(
        rgb=rng.integers(0, 255, (CAMERA.height, CAMERA.width, 3), dtype=np.uint8),
        depth=np.full((CAMERA.height, CAMERA.width), 2.0, dtype=np.float32),
        pose=Pose(0.25 * step, 0.0, 0.0),
        tilt=0.0,
        collided=False,
        step=step,
        camera=CAMERA,
    )


class _Truth:
    """The robot side's instance table and buffer (the simulated detector's input): one
    chair filling the lower middle of every frame."""

    def instance_categories(self) -> dict[int, str]:
        return {1: "chair"}

    def instance_ids(self) -> Any:
        ids = np.zeros((CAMERA.height, CAMERA.width), dtype=np.int32)
        ids[30:, 20:44] = 1
        return ids


def _step_body(step: int) -> dict[str, Any]:
    obs = _obs(step)
    return {
        "step": step,
        "rgb": encode_rgb(obs.rgb, "png"),
        "depth": encode_depth(obs.depth, "float32"),
        "pose": {"x": obs.pose.x, "y": obs.pose.y, "yaw": obs.pose.yaw},
        "instance_ids": encode_instance_ids(_Truth().instance_ids(), "int32"),
    }


def _refused(url: str) -> bool:
    host, port = url.removeprefix("http://").rsplit(":", 1)
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError:
        return True
    return False


def test_cognav_serve_subprocess_auth_errors_steps_and_signals(
    servers: dict[str, Served],
) -> None:
    url = servers["fbe"].url()
    # no token, a wrong token: 401 with a JSON error, nothing else answered
    for token in (None, "x" * len(TOKEN)):
        status, answer = _raw(url, "GET", "/health", token=token)
        assert status == 401 and isinstance(answer["error"], str)
    assert ServerClient(url, TOKEN).health()["status"] == "ok"
    with pytest.raises(CognavError, match="HTTP 401"):
        ServerClient(url, "wrong-token-but-long-enough").health()

    agent = RemoteAgent(url, TOKEN, truth=_Truth())
    agent.reset(EpisodeInfo("bridge-0", "scene-0", "chair", 50))
    actions = [agent.act(_obs(i)) for i in range(3)]
    assert all(isinstance(a, Action) for a in actions)
    assert [r["step"] for r in agent.replies] == [0, 1, 2]
    sid = agent.session
    assert sid is not None
    # a bad step: 4xx JSON naming the field; the session is unharmed
    bad = _step_body(3)
    bad["pose"]["x"] = "north"
    status, answer = _raw(url, "POST", f"/episodes/{sid}/step", bad)
    assert 400 <= status < 500 and answer["field"].startswith("pose")
    assert "pose" in answer["error"]
    status, answer = _raw(url, "POST", f"/episodes/{sid}/step", {"step": 3, "rgb": "x"})
    assert 400 <= status < 500 and answer["field"] in ("rgb", "depth", "pose")
    assert agent.act(_obs(3)) in set(Action)
    assert agent.last_reply is not None and agent.last_reply["step"] == 3

    # the cognav agent serves too (one step), then stops on Ctrl-C (SIGINT)
    curl = servers["cognav"].url()
    cog = RemoteAgent(curl, TOKEN, truth=_Truth())
    cog.reset(EpisodeInfo("bridge-1", "scene-0", "bed", 50))
    assert cog.act(_obs(0)) in set(Action)
    assert cog.last_reply is not None and "state" in cog.last_reply
    code, err = servers["cognav"].stop(signal.SIGINT)
    assert code == 0 and "stopped" in err and "Traceback" not in err
    assert _refused(curl)

    # SIGTERM (a service manager's stop): exit 0, the socket closed
    code, err = servers["fbe"].stop(signal.SIGTERM)
    assert code == 0 and "stopped" in err and "Traceback" not in err
    assert _refused(url)
