"""RemoteDetector against a scripted local segmentation server (real sockets on 127.0.0.1).

What comes back is validated (labels mapped or dropped, scores clipped, masks of the wrong
size refused) and a dead or misbehaving server costs an empty frame, never an episode."""

from __future__ import annotations

import base64
import logging
import socket
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cognav.agents.cognav_agent import CogNavAgent
from cognav.core.breaker import CircuitOpenError
from cognav.core.config import ConfigError
from cognav.core.errors import CognavError
from cognav.core.types import Camera, Observation, Pose
from cognav.eval.episode import run_episode
from cognav.perception.base import Detector
from cognav.perception.remote import (
    RemoteDetector,
    RemoteDetectorConfig,
    decode_mask,
    decode_rle,
    encode_rle,
)
from cognav.reasoning.commonsense import PriorScorer
from cognav.reasoning.policy import CognitivePolicy, PolicyConfig
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes
from cognav.testing.fake_detector_server import (
    DetectorReply,
    DetectRequest,
    FakeDetectorServer,
    colour_segmenter,
    png_mask,
)

pytestmark = pytest.mark.usefixtures("no_proxy")

H, W = 24, 32


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def frame(step: int = 0) -> Observation:
    rng = np.random.default_rng(step)
    rgb = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
    depth = np.full((H, W), 2.0, dtype=np.float32)
    return Observation(rgb, depth, Pose(0.0, 0.0, 0.0), 0.0, False, step)


def detector(url: str, clock: Clock | None = None, **settings_: Any) -> RemoteDetector:
    options: dict[str, Any] = {"timeout_s": 5.0, "max_retries": 0, "backoff_s": 0.0}
    options.update(settings_)
    return RemoteDetector(RemoteDetectorConfig(url=url, **options), clock=clock or Clock())


def rect(r0: int, r1: int, c0: int, c1: int) -> np.ndarray[Any, Any]:
    m = np.zeros((H, W), dtype=bool)
    m[r0:r1, c0:c1] = True
    return m


@pytest.fixture
def closed_port_url() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/detect"


def warnings_of(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]


# ------------------------------------------------------------------------------ round trip


def test_masks_labels_and_scores_round_trip() -> None:
    chair, sofa, tv, bed = (
        rect(0, 5, 0, 5),
        rect(10, 20, 3, 9),
        rect(2, 4, 20, 30),
        rect(1, 3, 1, 3),
    )
    answer = [
        {"label": "chair", "score": 0.5, "mask": encode_rle(chair)},
        {"label": "Couch", "score": 1.3, "mask": encode_rle(sofa, compressed=True)},
        {"label": "tv monitor", "score": 0.7, "mask_png": png_mask(tv)},
        {"label": "bed", "score": 0.6, "box": [1, 1, 3, 3]},
    ]
    obs = frame(3)
    with FakeDetectorServer([answer]) as server:
        det = detector(server.url, categories=("chair", "sofa", "tv_monitor", "bed"))
        assert isinstance(det, Detector)
        det.reset(0)
        got = det.detect(obs)
        (request,) = server.requests
    assert [d.label for d in got] == ["sofa", "tv_monitor", "bed", "chair"]  # by score
    assert [d.score for d in got] == [1.0, 0.7, 0.6, 0.5]  # 1.3 clipped
    for d, want in zip(got, (sofa, tv, bed, chair), strict=True):
        assert d.mask.dtype == bool and d.mask.shape == (H, W)
        assert np.array_equal(d.mask, want)
    body = request.body
    assert body["version"] == 1 and (body["width"], body["height"]) == (W, H)
    assert body["encoding"] == "png" and body["step"] == 3
    assert request.classes == ("chair", "sofa", "tv monitor", "bed")
    assert request.rgb is not None and np.array_equal(request.rgb, obs.rgb)  # lossless PNG


def test_jpeg_frames_are_sent_when_asked() -> None:
    with FakeDetectorServer([[]]) as server:
        assert detector(server.url, image_format="jpeg", jpeg_quality=80).detect(frame()) == []
        (request,) = server.requests
    assert request.body["encoding"] == "jpeg"
    assert request.rgb is not None and request.rgb.shape == (H, W, 3)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 12),
    st.integers(1, 12),
    st.floats(0.0, 1.0),
    st.integers(0, 2**32 - 1),
    st.booleans(),
)
def test_rle_encodes_and_decodes_any_mask(
    h: int, w: int, p: float, seed: int, compressed: bool
) -> None:
    mask = np.random.default_rng(seed).random((h, w)) < p
    assert np.array_equal(decode_rle(encode_rle(mask, compressed=compressed), (h, w)), mask)


def test_rle_is_column_major_like_coco() -> None:
    mask = np.array([[0, 1], [0, 1], [1, 0]], dtype=bool)  # columns: 0,0,1 then 1,1,0
    assert encode_rle(mask)["counts"] == [2, 3, 1]
    assert encode_rle(np.zeros((2, 2), bool), compressed=True)["counts"] == "4"


@pytest.mark.parametrize(
    ("item", "problem"),
    [
        ({"mask": {"size": [H, W + 1], "counts": [H * (W + 1)]}}, "wrong mask size"),
        ({"mask": {"size": [H, W], "counts": [5, 6]}}, "do not cover"),
        ({"mask": {"size": [H, W], "counts": [-1, H * W + 1]}}, "do not cover"),
        ({"mask": {"size": [H, W], "counts": "\x7f"}}, "out of range"),
        ({"mask": {"size": [H, W], "counts": "P"}}, "truncated"),
        ({"mask": [1, 2]}, "must be an object"),
        ({"mask_png": png_mask(np.ones((H + 1, W), bool))}, "wrong mask size"),
        ({"mask_png": "not base64!"}, "not base64"),
        ({"mask_png": base64.b64encode(b"GIF89a" + bytes(30)).decode()}, "not a PNG"),
        ({"box": [0, 0, float("nan"), 3]}, "bad box"),
        ({"box": [0, 0, 3]}, "bad box"),
        ({}, "no mask"),
    ],
)
def test_malformed_masks_are_refused(item: dict[str, Any], problem: str) -> None:
    with pytest.raises(ValueError, match=problem):
        decode_mask(item, (H, W))


def test_a_png_claiming_a_huge_size_is_refused_before_decoding() -> None:
    ok, buf = cv2.imencode(".png", np.zeros((4, 4), np.uint8))
    data = bytearray(buf.tobytes())
    data[16:24] = (100_000).to_bytes(4, "big") * 2  # IHDR says 100000 x 100000
    with pytest.raises(ValueError, match="100000x100000"):
        decode_mask({"mask_png": base64.b64encode(bytes(data)).decode()}, (H, W))


# --------------------------------------------------------------------- bad detections


def test_bad_detections_are_dropped_and_logged_the_rest_kept(
    caplog: pytest.LogCaptureFixture,
) -> None:
    good = {"label": "chair", "score": 0.9, "mask": encode_rle(rect(0, 4, 0, 4))}
    answer = [
        good,
        {"label": "unicorn", "score": 0.9, "mask": encode_rle(rect(0, 4, 0, 4))},
        {"label": "bed", "score": 0.9, "mask": encode_rle(np.ones((H // 2, W), bool))},
        {"label": "bed", "score": float("nan"), "box": [0, 0, 4, 4]},
        {"label": "bed", "score": "high", "box": [0, 0, 4, 4]},
        {"label": 7, "score": 0.5, "box": [0, 0, 4, 4]},
        {"label": "bed", "score": 0.5, "box": [40, 40, 50, 50]},  # outside: empty mask
        "not a detection",
    ]
    with FakeDetectorServer([answer, answer]) as server:
        det = detector(server.url)
        with caplog.at_level(logging.DEBUG, logger="cognav.perception.remote"):
            first = det.detect(frame())
            n_warnings = len(warnings_of(caplog))
            second = det.detect(frame(1))
    assert [d.label for d in first] == ["chair"] and [d.label for d in second] == ["chair"]
    assert det.dropped == 14 and det.empty_frames == 0
    warned = warnings_of(caplog)
    assert any("unknown label: 'unicorn'" in m for m in warned)
    assert any("wrong mask size: 12x32, the frame is 24x32" in m for m in warned)
    assert any("bad score" in m for m in warned) and any("empty mask" in m for m in warned)
    assert len(warned) == n_warnings  # the second frame's drops are debug lines only


def test_low_scores_and_excess_detections_are_cut() -> None:
    answer = [
        {"label": "chair", "score": s, "box": [0, 0, 2 + i, 2]}
        for i, s in enumerate((0.2, 0.9, 0.5, 0.8, -0.5))
    ]
    with FakeDetectorServer([answer]) as server:
        got = detector(server.url, min_score=0.3, max_detections=2).detect(frame())
    assert [d.score for d in got] == [0.9, 0.8]


# ----------------------------------------------------------------------- dead servers


def test_a_dead_server_is_one_warning_then_fast_empty_frames(
    closed_port_url: str, caplog: pytest.LogCaptureFixture
) -> None:
    det = detector(closed_port_url, max_retries=2, breaker_failures=3)
    with caplog.at_level(logging.WARNING):
        results = [det.detect(frame(i)) for i in range(5)]
    assert results == [[]] * 5
    assert det.empty_frames == 5 and det.breaker.state == "open"
    warned = warnings_of(caplog)
    assert len(warned) == 1, warned
    assert "connection failed" in warned[0] and "detector server failed 3 times" in warned[0]
    assert isinstance(det.breaker.refusal(), CircuitOpenError)


def test_the_breaker_skips_a_failing_server_then_tries_again() -> None:
    clock = Clock()
    good = [{"label": "chair", "score": 0.9, "box": [0, 0, 4, 4]}]
    script = [DetectorReply.error(500)] * 3 + [good]
    with FakeDetectorServer(script) as server:
        det = detector(
            server.url, clock, max_retries=1, breaker_failures=3, breaker_cooldown_s=30.0
        )
        assert det.detect(frame(0)) == []  # two attempts
        assert det.detect(frame(1)) == []  # the third opens the circuit
        assert det.breaker.state == "open"
        for i in range(2, 6):
            assert det.detect(frame(i)) == []
        assert len(server.requests) == 3  # nothing reached the server while open
        clock.now = 30.0
        assert [d.label for d in det.detect(frame(6))] == ["chair"]
        assert det.breaker.state == "closed" and len(server.requests) == 4


def test_a_refused_request_is_not_retried_and_keeps_the_circuit_closed(
    caplog: pytest.LogCaptureFixture,
) -> None:
    with FakeDetectorServer(default=DetectorReply.error(422)) as server:
        det = detector(server.url, max_retries=3, breaker_failures=1)
        with caplog.at_level(logging.WARNING):
            assert det.detect(frame()) == [] and det.detect(frame(1)) == []
        assert len(server.requests) == 2
    assert det.breaker.state == "closed"
    assert sum("HTTP 422" in m for m in warnings_of(caplog)) == 2


@pytest.mark.parametrize(
    ("reply", "reason"),
    [
        (DetectorReply.not_json(), "not JSON"),
        (DetectorReply(raw=b'{"boxes": []}'), "no 'detections' list"),
        (DetectorReply(raw=b"[1, 2]"), "no 'detections' list"),
        (DetectorReply(raw=b'{"detections": "chair"}'), "no 'detections' list"),
        (DetectorReply.huge(300_000), "max_response_bytes=65536"),
        (DetectorReply.drop(), "connection failed"),
        (DetectorReply.hang(), "timed out after 0.3 s"),
        (DetectorReply.error(503), "HTTP 503"),
    ],
)
def test_garbage_answers_are_logged_empty_frames(
    reply: DetectorReply, reason: str, caplog: pytest.LogCaptureFixture
) -> None:
    good = [{"label": "bed", "score": 0.4, "box": [0, 0, 4, 4]}]
    with FakeDetectorServer([reply, good]) as server:
        det = detector(server.url, timeout_s=0.3, max_response_bytes=65536, breaker_failures=5)
        with caplog.at_level(logging.WARNING):
            assert det.detect(frame()) == []
            assert [d.label for d in det.detect(frame(1))] == ["bed"]  # the server recovers
    warned = warnings_of(caplog)
    assert len(warned) == 1 and reason in warned[0] and "empty frame" in warned[0], warned


def test_a_retry_after_a_bad_answer_uses_the_good_one() -> None:
    good = [{"label": "bed", "score": 0.4, "box": [0, 0, 4, 4]}]
    with FakeDetectorServer([DetectorReply.not_json(), good]) as server:
        det = detector(server.url, max_retries=1)
        assert [d.label for d in det.detect(frame())] == ["bed"]
        assert len(server.requests) == 2 and det.empty_frames == 0


# ---------------------------------------------------------------------------- settings


@pytest.mark.parametrize(
    ("changes", "pattern"),
    [
        ({"url": "ftp://host/x"}, r"^detector\.url: .*http"),
        ({"url": "localhost:8000"}, r"^detector\.url: "),
        ({"categories": ["couch"]}, r"^detector\.categories\[0\]: .*'sofa'"),
        ({"categories": ["unicorn"]}, r"^detector\.categories\[0\]: .*unknown object category"),
        ({"categories": []}, r"^detector\.categories: .*at least one"),
        ({"timeout_s": 0}, r"^detector\.timeout_s: "),
        ({"max_response_bytes": 10}, r"^detector\.max_response_bytes: "),
        ({"colour": 1}, r"^detector\.colour: "),
    ],
)
def test_bad_settings_name_the_field(changes: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        RemoteDetectorConfig(**{"url": "http://127.0.0.1:1/detect", **changes})


def test_a_frame_that_is_not_rgb_is_refused(closed_port_url: str) -> None:
    obs = frame()
    grey = Observation(obs.rgb[..., 0], obs.depth, obs.pose, 0.0, False, 0)
    with pytest.raises(CognavError, match=r"uint8 \(H, W, 3\)"):
        detector(closed_port_url).detect(grey)


# ----------------------------------------------------------------------------- episodes


def test_a_cognav_episode_runs_to_the_end_on_a_remote_detector(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """The colour segmenter finds objects in the simulator's frames; the server is dead for
    steps 10-19 (HTTP 500) and the episode goes on through those empty frames."""
    segment = colour_segmenter()

    def model(request: DetectRequest) -> DetectorReply | list[dict[str, Any]]:
        if 10 <= request.step < 20:
            return DetectorReply.error(500)
        return segment(request)

    scene = generate_house(2, n_rooms=3)
    episode = sample_episodes(scene, 1, seed=0)[0]
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120), max_steps=40))
    policy = CognitivePolicy(PolicyConfig(), scorer=PriorScorer())
    with FakeDetectorServer(model) as server:
        det = detector(server.url, breaker_failures=0)
        agent = CogNavAgent(det, policy, seed=0)
        with caplog.at_level(logging.WARNING, logger="cognav.perception.remote"):
            run = run_episode(sim, agent, episode, "cognav", 0)
        steps = [r.step for r in server.requests]
    assert 0 < run.record.steps <= 40
    assert det.frames == len(steps) > 0 and steps == sorted(steps)
    failed = [s for s in steps if 10 <= s < 20]
    assert det.empty_frames == len(failed) > 0
    assert len(warnings_of(caplog)) == len(failed)
    assert len(agent.map.instances()) > 0  # the remote masks reached the map
