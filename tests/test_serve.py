"""The robot server (``cognav serve``) and the ``remote`` agent.

A server runs in a thread on 127.0.0.1 (port 0) with a token; the embedded simulator plays
the robot. The same episodes run in-process and through the server give the same results
(success, steps, path, actions, states, waypoints). Bad input of every kind is one JSON
error naming the field, 4xx, and the session it was aimed at still works afterwards.
"""

from __future__ import annotations

import base64
import http.client
import json
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from cognav.agents.cognav_agent import CogNavAgent
from cognav.agents.specs import BuildContext, RemoteSpec, spec_from_mapping
from cognav.cli import build_parser, main, variant_mapping
from cognav.core.config import ConfigError
from cognav.core.errors import CognavError
from cognav.core.types import Action, Camera, EpisodeInfo, Observation, Pose
from cognav.eval.episode import run_episode
from cognav.scenes.procedural import generate_house
from cognav.serve.app import RobotServer, ServerLimits, check_token
from cognav.serve.client import RemoteAgent
from cognav.serve.protocol import (
    CameraIn,
    ProtocolError,
    decode_depth,
    encode_depth,
    encode_instance_ids,
    encode_rgb,
    image_size,
)
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes

TOKEN = "test-token-0123456789abcdef"
W, H = 64, 48
CAM = {"width": W, "height": H, "hfov_deg": 79.0}


@pytest.fixture(autouse=True)
def _token(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COGNAV_TOKEN", TOKEN)
    for var in ("http_proxy", "HTTP_PROXY", "https_proxy", "HTTPS_PROXY"):
        monkeypatch.delenv(var, raising=False)


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def server(clock: FakeClock) -> Iterator[RobotServer]:
    limits = ServerLimits(max_body_bytes=64 * 1024, max_sessions=3, idle_timeout_s=60.0)
    spec = spec_from_mapping({"agent": "random"})
    with RobotServer(spec, TOKEN, "127.0.0.1", 0, limits=limits, clock=clock) as srv:
        yield srv


def call(
    srv: RobotServer,
    method: str,
    path: str,
    body: Any = None,
    *,
    token: str | None = TOKEN,
    raw: bytes | None = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, Any]]:
    host, port = srv.address
    conn = http.client.HTTPConnection(host, port, timeout=30)
    hdrs = {"Content-Type": "application/json"}
    if token is not None:
        hdrs["Authorization"] = f"Bearer {token}"
    hdrs.update(headers or {})
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    try:
        conn.request(method, path, body=data, headers=hdrs)
        resp = conn.getresponse()
        return resp.status, json.loads(resp.read())
    finally:
        conn.close()


def frame(seed: int = 0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    depth = rng.uniform(0.6, 4.0, (H, W)).astype(np.float32)
    return {
        "rgb": encode_rgb(rgb),
        "depth": encode_depth(depth),
        "pose": {"x": 1.0, "y": 2.0, "yaw": 0.5},
        "tilt": 0.0,
        "collided": False,
    }


def open_episode(srv: RobotServer, **extra: Any) -> str:
    status, body = call(
        srv, "POST", "/episodes", {"object_category": "chair", "camera": CAM, **extra}
    )
    assert status == 201, body
    return str(body["episode"])


# ------------------------------------------------------------------- same results remotely


class Recording:
    """Wraps an agent; keeps (action, waypoint, state) per step."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.steps: list[tuple[str, Any, Any]] = []

    def reset(self, info: EpisodeInfo) -> None:
        self.steps = []
        self.agent.reset(info)

    def act(self, obs: Observation) -> Action:
        a = self.agent.act(obs)
        if isinstance(self.agent, CogNavAgent):
            wp = self.agent.goal_waypoint
            way = None if wp is None else {"x": wp[0], "y": wp[1]}
            self.steps.append((a.value, way, self.agent.policy.state))
        else:
            reply = self.agent.last_reply
            self.steps.append((a.value, reply["waypoint"], reply["state"]))
        return a


def test_episodes_through_the_server_match_in_process() -> None:
    scene = generate_house(1)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120), max_steps=60))
    episodes = sample_episodes(scene, 2, seed=0)
    with RobotServer(spec_from_mapping({"agent": "cognav"}), TOKEN, "127.0.0.1", 0) as srv:
        for ep in episodes:
            local = Recording(spec_from_mapping({"agent": "cognav"}).build(BuildContext(0, sim)))
            a = run_episode(sim, local, ep, "cognav", 0)
            remote_agent = spec_from_mapping({"agent": "remote", "url": srv.url}).build(
                BuildContext(0, sim)
            )
            assert isinstance(remote_agent, RemoteAgent)
            remote = Recording(remote_agent)
            b = run_episode(sim, remote, ep, "remote", 0)
            assert a.record.success == b.record.success
            assert a.record.steps == b.record.steps
            assert a.record.spl == b.record.spl
            assert a.path == b.path
            assert local.steps == remote.steps
            assert any(s[1] is not None for s in remote.steps)  # waypoints were answered
            last = remote_agent.last_reply
            assert last is not None and last["done"] == (
                last["action"] == "stop" or b.record.steps == 60
            )
        assert srv.open_sessions == 0  # the client closes a session when its episode ends


def test_cognav_run_through_the_server_matches_in_process(tmp_path: Path) -> None:
    from cognav.eval.runner import run_suite
    from cognav.eval.suite import suite_from_mapping

    with RobotServer(spec_from_mapping({"agent": "cognav"}), TOKEN, "127.0.0.1", 0) as srv:
        suite = suite_from_mapping(
            {
                "name": "remote-vs-local",
                "scenes": "procedural:2:1",
                "episodes": "sample:2",
                "sim": {"max_steps": 40, "camera": {"width": 96, "height": 72}},
                "variants": [
                    {"agent": "cognav", "save_traces": False},
                    {"agent": "remote", "url": srv.url},
                ],
            }
        )
        run_suite(suite, tmp_path, workers=1, quiet=True)
    lines = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    by = {(r["variant"], r["episode_id"]): r for r in lines}
    ids = sorted({r["episode_id"] for r in lines})
    assert len(ids) == 2
    for eid in ids:
        loc, rem = by[("cognav", eid)], by[("remote", eid)]
        for key in ("success", "steps", "path_length", "spl", "collisions", "states"):
            assert loc[key] == rem[key], key


# ------------------------------------------------------------------------------ security


def test_the_server_refuses_to_start_without_a_good_token() -> None:
    spec = spec_from_mapping({"agent": "random"})
    for bad in (None, "", "short", "has spaces in it here"):
        with pytest.raises(CognavError, match="COGNAV_TOKEN"):
            RobotServer(spec, bad, "127.0.0.1", 0)
    with pytest.raises(CognavError, match="privileged"):
        RobotServer(spec_from_mapping({"agent": "oracle"}), TOKEN, "127.0.0.1", 0)
    assert check_token(TOKEN) == TOKEN


def test_cli_serve_without_a_token_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("COGNAV_TOKEN")
    assert main(["serve", "--agent", "random", "--port", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "COGNAV_TOKEN" in err and len(err.splitlines()) == 1


def test_every_route_needs_the_token(server: RobotServer) -> None:
    for token in (None, "wrong-token-0123456789abcdef", TOKEN + "x", ""):
        status, body = call(server, "GET", "/health", token=token)
        assert status == 401 and body["field"] == "authorization"
        status, body = call(server, "POST", "/episodes", {"object_category": "chair"}, token=token)
        assert status == 401
    status, body = call(
        server, "GET", "/health", headers={"Authorization": f"Basic {TOKEN}"}, token=None
    )
    assert status == 401
    status, body = call(server, "GET", "/health")
    assert status == 200 and body["status"] == "ok" and body["agent"] == "random"


# ------------------------------------------------------------------------------ bad input


def test_bad_input_is_a_4xx_naming_the_field_and_the_session_survives(
    server: RobotServer,
) -> None:
    sid = open_episode(server)
    good = frame()
    step = f"/episodes/{sid}/step"
    assert call(server, "POST", step, {**good, "step": 0})[0] == 200

    big = encode_rgb(np.zeros((H + 2, W, 3), dtype=np.uint8))
    wrong_depth = encode_depth(np.ones((H, W - 1), dtype=np.float32))
    jpeg_small = encode_rgb(np.zeros((H, W // 2, 3), dtype=np.uint8), "jpeg")
    depth8 = base64.b64encode(
        cv2.imencode(".png", np.zeros((H, W), np.uint8))[1].tobytes()
    ).decode()
    cases: list[tuple[Any, int, str]] = [
        ({**good, "pose": {"x": float("nan"), "y": 0.0, "yaw": 0.0}}, 422, "pose.x"),
        ({**good, "pose": {"x": 0.0, "y": float("inf"), "yaw": 0.0}}, 422, "pose.y"),
        ({**good, "pose": {"x": 0.0, "y": 0.0}}, 422, "pose.yaw"),
        ({**good, "pose": {"x": "1", "y": 0.0, "yaw": 0.0}}, 422, "pose.x"),
        ({**good, "tilt": 3.0}, 422, "tilt"),
        ({**good, "collided": "yes"}, 422, "collided"),
        ({**good, "rgb": big}, 422, "rgb.data"),
        ({**good, "rgb": {"format": "jpeg", "data": jpeg_small["data"]}}, 422, "rgb.data"),
        ({**good, "rgb": {"format": "png", "data": "!!!not base64"}}, 422, "rgb.data"),
        (
            {**good, "rgb": {"format": "png", "data": base64.b64encode(b"garbage" * 9).decode()}},
            422,
            "rgb.data",
        ),
        ({**good, "rgb": {"format": "gif", "data": "AAAA"}}, 422, "rgb.format"),
        ({**good, "depth": wrong_depth}, 422, "depth.data"),
        ({**good, "depth": {"format": "png16_mm", "data": depth8}}, 422, "depth.data"),
        ({**good, "instance_ids": encode_instance_ids(np.zeros((H, W)))}, 422, "instance_ids"),
        ({**good, "extra": 1}, 422, "extra"),
        ({k: v for k, v in good.items() if k != "rgb"}, 422, "rgb"),
        ({**good, "step": 5}, 409, "step"),
        ([1, 2, 3], 400, "body"),
    ]
    for body, status, field in cases:
        got, answer = call(server, "POST", step, body)
        assert (got, answer["field"]) == (status, field), (field, answer)
        assert answer["error"].startswith(f"{field}:")
    for raw, status in ((b"{not json", 400), (b"\xff\xfe", 400), (b"[" * 50_000, 400)):
        got, answer = call(server, "POST", step, raw=raw)
        assert got == status and answer["field"] == "body"
    got, answer = call(server, "POST", step, raw=b"x" * (70 * 1024))  # over max_body_bytes
    assert got == 413 and answer["field"] == "body"
    got, answer = call(server, "POST", step, good, headers={"Content-Type": "text/plain"})
    assert got == 415 and answer["field"] == "content-type"
    got, answer = call(server, "POST", "/episodes/nosuchsession/step", good)
    assert got == 404 and answer["field"] == "episode"
    got, answer = call(server, "GET", "/nowhere")
    assert got == 404 and answer["field"] == "path"
    got, answer = call(server, "PUT", "/episodes")
    assert got == 405 and answer["field"] == "method"

    # the session is unharmed: the next step is step 1, and a resent step 1 repeats itself
    got, first = call(server, "POST", step, {**good, "step": 1})
    assert got == 200 and first["step"] == 1
    got, again = call(server, "POST", step, {**good, "step": 1})
    assert got == 200 and again == first
    status, st = call(server, "GET", f"/episodes/{sid}")
    assert status == 200 and st["steps"] == 2


def test_bad_episodes_are_refused(server: RobotServer) -> None:
    cases: list[tuple[dict[str, Any], str]] = [
        ({"camera": CAM}, "object_category"),
        ({"object_category": "unicorn", "camera": CAM}, "object_category"),
        ({"object_category": "chair"}, "camera"),
        ({"object_category": "chair", "camera": {"width": W, "height": H}}, "camera.hfov_deg"),
        (
            {"object_category": "chair", "camera": {**CAM, "width": 4000, "height": 4000}},
            "camera.width",
        ),
        ({"object_category": "chair", "camera": {**CAM, "width": 8}}, "camera.width"),
        ({"object_category": "chair", "camera": {**CAM, "max_depth": 0.2}}, "camera.max_depth"),
        (
            {
                "object_category": "chair",
                "camera": {
                    "width": W,
                    "height": H,
                    "intrinsics": {"fx": 40.0, "fy": 60.0, "cx": 31.5, "cy": 23.5},
                },
            },
            "camera.intrinsics.fy",
        ),
        ({"object_category": "chair", "camera": CAM, "instances": {"x": "bed"}}, "instances['x']"),
        ({"object_category": "chair", "camera": CAM, "max_steps": 0}, "max_steps"),
    ]
    for body, field in cases:
        status, answer = call(server, "POST", "/episodes", body)
        assert (status, answer["field"]) == (422, field), answer
    assert server.open_sessions == 0


def test_intrinsics_give_the_same_camera_as_the_hfov() -> None:
    cam = Camera(width=W, height=H, hfov_deg=79.0)
    given = CameraIn.model_validate(
        {
            "width": W,
            "height": H,
            "intrinsics": {"fx": cam.fx, "fy": cam.fx, "cx": cam.cx, "cy": cam.cy},
        }
    ).to_camera()
    assert given.hfov_deg == pytest.approx(79.0)


def test_depth_formats_and_image_headers() -> None:
    cam = Camera(width=W, height=H, min_depth=0.5, max_depth=5.0)
    depth = np.full((H, W), 2.3456, dtype=np.float32)
    depth[0, 0], depth[0, 1], depth[0, 2] = 0.1, 9.0, np.nan
    from cognav.serve.protocol import BlobIn

    exact = decode_depth(BlobIn.model_validate(encode_depth(depth, "float32")), cam, 1 << 20)
    assert exact[1, 1] == np.float32(2.3456)
    assert exact[0, 0] == exact[0, 1] == exact[0, 2] == 0.0  # outside the range, NaN: no reading
    mm = decode_depth(BlobIn.model_validate(encode_depth(depth, "png16_mm")), cam, 1 << 20)
    assert mm[1, 1] == pytest.approx(2.346, abs=1e-6)
    for fmt in ("png", "jpeg"):
        blob = base64.b64decode(encode_rgb(np.zeros((H, W, 3), np.uint8), fmt)["data"])
        assert image_size(blob) == (W, H)
    assert image_size(b"not an image") is None
    with pytest.raises(ProtocolError, match="depth.data"):
        decode_depth(BlobIn.model_validate({"format": "float32", "data": "AAAA"}), cam, 1 << 20)


def test_simulated_perception_needs_instances(clock: FakeClock) -> None:
    spec = spec_from_mapping({"agent": "fbe"})
    with RobotServer(spec, TOKEN, "127.0.0.1", 0, clock=clock) as srv:
        status, answer = call(srv, "POST", "/episodes", {"object_category": "chair", "camera": CAM})
        assert status == 422 and answer["field"] == "instances"
        sid = open_episode(srv, instances={"3": "chair"})
        status, answer = call(srv, "POST", f"/episodes/{sid}/step", frame())
        assert status == 422 and answer["field"] == "instance_ids"
        ids = np.zeros((H, W), np.int32)
        ids[10:20, 10:20] = 3
        for fmt in ("int32", "png16"):
            # each format's first step in an episode of its own: a step after a stop would
            # be refused (409), whatever the format
            sid = open_episode(srv, instances={"3": "chair"})
            body = {**frame(), "instance_ids": encode_instance_ids(ids, fmt)}
            status, answer = call(srv, "POST", f"/episodes/{sid}/step", body)
            assert status == 200, (fmt, answer)
            assert answer["action"] in {a.value for a in Action}


# ----------------------------------------------------------------------------- sessions


def test_idle_sessions_expire_and_the_count_is_capped(
    server: RobotServer, clock: FakeClock
) -> None:
    sids = [open_episode(server) for _ in range(3)]
    status, answer = call(server, "POST", "/episodes", {"object_category": "bed", "camera": CAM})
    assert status == 503 and answer["field"] == "episodes"
    clock.now += 30
    assert call(server, "POST", f"/episodes/{sids[0]}/step", frame())[0] == 200
    clock.now += 40  # sids[1], sids[2]: 70 s idle; sids[0]: 40 s
    status, answer = call(server, "POST", f"/episodes/{sids[1]}/step", frame())
    assert status == 410 and "expired" in answer["error"]
    assert server.open_sessions == 1
    assert call(server, "POST", f"/episodes/{sids[0]}/step", frame())[0] == 200
    status, answer = call(server, "DELETE", f"/episodes/{sids[0]}")
    assert status == 200 and answer["closed"] is True
    assert call(server, "POST", f"/episodes/{sids[0]}/step", frame())[0] == 410
    assert server.open_sessions == 0


def test_an_ended_episode_takes_no_more_steps(server: RobotServer) -> None:
    sid = open_episode(server, max_steps=2)
    assert call(server, "POST", f"/episodes/{sid}/step", frame())[1]["done"] is False
    assert call(server, "POST", f"/episodes/{sid}/step", frame())[1]["done"] is True
    status, answer = call(server, "POST", f"/episodes/{sid}/step", frame())
    assert status == 409 and answer["field"] == "step"


# ------------------------------------------------------------------------------- client


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_dead_server_is_one_clear_line() -> None:
    url = f"http://127.0.0.1:{_closed_port()}"
    agent = RemoteAgent(url, TOKEN, timeout_s=5)
    agent.reset(EpisodeInfo("e", "s", "chair"))
    obs = Observation(
        rgb=np.zeros((H, W, 3), np.uint8),
        depth=np.zeros((H, W), np.float32),
        pose=Pose(0.0, 0.0, 0.0),
        tilt=0.0,
        collided=False,
        step=0,
        camera=Camera(width=W, height=H),
    )
    with pytest.raises(CognavError, match="connection refused") as info:
        agent.act(obs)
    assert url in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(CognavError, match="connection refused"):
        RemoteSpec(url=url).check_setup()


def test_a_wrong_token_is_reported_by_the_client(server: RobotServer) -> None:
    with pytest.raises(CognavError, match="HTTP 401: authorization"):
        RemoteAgent(server.url, "wrong-token-0123456789abcdef").client.health()
    RemoteSpec(url=server.url).check_setup()  # the right token from COGNAV_TOKEN


def test_cli_run_against_a_dead_server_fails_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"http://127.0.0.1:{_closed_port()}"
    out = tmp_path / "out"
    code = main(
        [
            "run",
            "--agent",
            f"remote:{url}",
            "--scenes",
            "procedural:0:1",
            "--episodes",
            "sample:1",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "connection refused" in err and len(err.splitlines()) == 1
    assert not (out / "results.jsonl").exists()


def test_remote_url_in_the_cli_and_the_spec() -> None:
    args = build_parser().parse_args(
        [
            "run",
            "--agent",
            "remote:http://127.0.0.1:9/",
            "--set",
            "timeout_s=5",
            "--scenes",
            "x",
            "--episodes",
            "y",
            "--out",
            "o",
        ]
    )
    assert variant_mapping(args) == {
        "agent": "remote",
        "url": "http://127.0.0.1:9/",
        "timeout_s": 5,
    }
    spec = spec_from_mapping(variant_mapping(args))
    assert isinstance(spec, RemoteSpec) and spec.url == "http://127.0.0.1:9"
    for bad in ("ftp://host", "http://user:pw@host", "http://", "http://h/?q=1"):
        with pytest.raises(ConfigError, match="url"):
            spec_from_mapping({"agent": "remote", "url": bad})
