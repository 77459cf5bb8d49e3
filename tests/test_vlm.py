"""Set-of-Mark rendering and the VLM queries through a scripted OpenAI-compatible server."""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from cognav.core.errors import CognavError
from cognav.reasoning.llm import LLMConfig
from cognav.reasoning.llm.openai_client import OpenAIClient
from cognav.reasoning.som import mark_colour, mark_position, render_som
from cognav.reasoning.vlm import RELATION_OPTIONS, VLMClient, VLMGraphRefiner, png_data_url
from cognav.testing.fake_openai_server import FakeOpenAIServer, RecordedRequest, Reply

pytestmark = pytest.mark.usefixtures("no_proxy")


def frame() -> np.ndarray:
    rgb = np.zeros((60, 80, 3), np.uint8)
    rgb[:, :, 0] = np.arange(80, dtype=np.uint8)[None, :] * 2
    rgb[:, :, 1] = 90
    rgb[:, :, 2] = np.arange(60, dtype=np.uint8)[:, None] * 3
    return rgb


def masks() -> tuple[np.ndarray, np.ndarray]:
    a = np.zeros((60, 80), bool)
    a[10:40, 5:35] = True
    b = np.zeros((60, 80), bool)
    b[30:55, 45:75] = True
    return a, b


def vlm_for(server: FakeOpenAIServer, **overrides: Any) -> VLMClient:
    settings: dict[str, Any] = {
        "backend": "openai",
        "model": "fake-vlm",
        "base_url": server.base_url,
        "max_retries": 1,
        "backoff_s": 0.01,
    }
    settings.update(overrides)
    return VLMClient(OpenAIClient(LLMConfig(**settings)))


def image_of(request: RecordedRequest) -> np.ndarray:
    """The image a chat request carried, decoded from its data URL."""
    body = request.body or {}
    parts = body["messages"][-1]["content"]
    (url,) = [p["image_url"]["url"] for p in parts if p.get("type") == "image_url"]
    assert url.startswith("data:image/png;base64,")
    raw = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
    return np.asarray(cv2.imdecode(raw, cv2.IMREAD_COLOR)[:, :, ::-1])


def text_of(request: RecordedRequest) -> str:
    parts = (request.body or {})["messages"][-1]["content"]
    return " ".join(p["text"] for p in parts if p.get("type") == "text")


# --- SoM -------------------------------------------------------------------------------------


def test_render_som_tints_inside_the_masks_only() -> None:
    rgb = frame()
    a, b = masks()
    original = rgb.copy()
    out = render_som(rgb, [(1, a), (2, b)])
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert np.array_equal(rgb, original)  # the input is not modified
    changed = np.any(out != rgb, axis=2)
    assert changed[a].mean() > 0.95 and changed[b].mean() > 0.95
    near = cv2.dilate((a | b).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    assert not changed[~near].any()
    # Inside each mask (away from the label) the tint pulls towards the mask's colour.
    inner = np.zeros_like(a)
    inner[12:16, 7:11] = True
    tint = np.array(mark_colour(0), float)
    before = np.abs(rgb[inner].astype(float) - tint).sum()
    after = np.abs(out[inner].astype(float) - tint).sum()
    assert after < before


def test_marks_sit_at_the_most_interior_point() -> None:
    a, b = masks()
    row, col = mark_position(a)
    assert a[row, col] and 20 <= row <= 29 and 15 <= col <= 24
    band = np.zeros((40, 100), bool)
    band[30:40, :] = True  # cut by the bottom edge: the mark goes to the middle
    row, col = mark_position(band)
    assert band[row, col] and 40 <= col <= 60
    ring = np.zeros((50, 50), bool)
    yy, xx = np.mgrid[:50, :50]
    r2 = (yy - 25) ** 2 + (xx - 25) ** 2
    ring[(r2 < 20**2) & (r2 > 10**2)] = True
    row, col = mark_position(ring)
    assert ring[row, col]
    with pytest.raises(ValueError):
        mark_position(np.zeros((5, 5), bool))


def test_label_is_drawn_at_the_mark() -> None:
    rgb = np.full((120, 160, 3), 128, np.uint8)
    mask = np.zeros((120, 160), bool)
    mask[20:100, 30:130] = True
    out = render_som(rgb, [(7, mask)], alpha=0.0, contour_px=1)
    row, col = mark_position(mask)
    patch = out[row - 3 : row + 4, col - 3 : col + 4].reshape(-1, 3)
    # alpha 0: only the label box (filled in the mark colour, with ink) changes the centre.
    assert np.any(np.all(patch == np.array(mark_colour(0)), axis=1))
    # Inside the mask, away from the outline and the label, nothing changes at alpha 0.
    assert np.array_equal(out[30, 40], rgb[30, 40])


def test_render_som_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError):
        render_som(np.zeros((4, 4), np.uint8), [])
    with pytest.raises(ValueError):
        render_som(np.zeros((4, 4, 3), np.uint8), [(1, np.ones((3, 3), bool))])
    empty = render_som(np.zeros((4, 4, 3), np.uint8), [(1, np.zeros((4, 4), bool))])
    assert not empty.any()


def test_png_data_url_is_lossless() -> None:
    rgb = frame()
    url = png_data_url(rgb)
    raw = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
    assert np.array_equal(cv2.imdecode(raw, cv2.IMREAD_COLOR)[:, :, ::-1], rgb)


# --- VLM queries -----------------------------------------------------------------------------


def test_room_type_sends_the_frame_and_snaps_the_answer() -> None:
    rgb = frame()
    with FakeOpenAIServer(['{"room": "Living Room"}']) as server:
        vlm = vlm_for(server)
        room = vlm.room_type(rgb, ["kitchen", "living_room", "bedroom"])
        (request,) = server.chat_requests
    assert room == "living_room"
    assert np.array_equal(image_of(request), rgb)
    assert "living room" in text_of(request)
    fmt = (request.body or {})["response_format"]
    assert fmt["json_schema"]["schema"]["properties"]["room"]["enum"] == [
        "kitchen",
        "living_room",
        "bedroom",
    ]
    (call,) = vlm.calls
    assert call.ok and "<image sha256=" in call.prompt and "base64" not in call.prompt


def test_relation_and_same_instance_queries() -> None:
    rgb = frame()
    a, b = masks()
    marked = render_som(rgb, [(1, a), (2, b)])
    with FakeOpenAIServer(['{"relation": "on_top_of"}', '{"same": "yes"}']) as server:
        vlm = vlm_for(server)
        relation = vlm.relation(marked, 1, 2, label_a="cup", label_b="table")
        same = vlm.same_instance(marked, 1, 2)
        requests = server.chat_requests
    assert relation == "on top of"
    assert same is True
    assert "object [1] (a cup)" in text_of(requests[0]) and "[2]" in text_of(requests[0])
    schema = (requests[0].body or {})["response_format"]["json_schema"]["schema"]
    assert schema["properties"]["relation"]["enum"] == list(RELATION_OPTIONS)
    assert np.array_equal(image_of(requests[1]), marked)


def test_invalid_options_fall_back_to_no_opinion_after_retries() -> None:
    with FakeOpenAIServer(default='{"relation": "levitating above"}') as server:
        vlm = vlm_for(server, max_retries=1)
        assert vlm.relation(frame(), 1, 2) is None
        assert len(server.chat_requests) == 2
    assert vlm.failures == 1


def test_a_down_server_is_no_opinion_not_a_crash() -> None:
    with FakeOpenAIServer(default=Reply(status=500)) as server:
        vlm = vlm_for(server, max_retries=0)
        assert vlm.room_type(frame(), ["kitchen"]) is None
        assert vlm.same_instance(frame(), 1, 2) is None
    assert vlm.failures == 2
    assert all(not c.ok for c in vlm.calls)


@dataclass
class Obj:
    id: int
    label: str


def test_graph_refiner_uses_the_frame_masks() -> None:
    rgb = frame()
    a, b = masks()

    def answer(request: dict[str, Any]) -> str:
        text = json.dumps(request["messages"])
        return (
            '{"same": false}'
            if "same single physical object" in text
            else '{"relation": "next to"}'
        )

    with FakeOpenAIServer(answer) as server:
        refiner = VLMGraphRefiner(vlm_for(server))
        chair, table, lamp = Obj(4, "chair"), Obj(9, "table"), Obj(11, "lamp")
        assert refiner.refine_relation(chair, table, "none") is None  # no frame yet
        assert not server.requests
        refiner.set_frame(rgb, {4: a, 9: b})
        assert refiner.refine_relation(chair, table, "none") == "next to"
        assert refiner.same_instance(chair, table) is False
        assert refiner.refine_relation(chair, lamp, "next to") is None  # lamp not visible
        requests = server.chat_requests
    assert len(requests) == 2 and refiner.queries == 2
    shown = image_of(requests[0])
    assert np.array_equal(shown, render_som(rgb, [(1, a), (2, b)]))
    assert "(a chair)" in text_of(requests[0]) and "(a table)" in text_of(requests[0])
    refiner.clear_frame()
    assert refiner.same_instance(chair, table) is None
    with pytest.raises(ValueError):
        refiner.set_frame(rgb, {4: np.zeros((3, 3), bool)})


def test_vlm_replays_offline(tmp_path: Path) -> None:
    cache = tmp_path / "vlm.jsonl"
    rgb = frame()
    with FakeOpenAIServer(['{"room": "bedroom"}']) as server:
        live = VLMClient.from_config(
            LLMConfig(
                backend="openai", model="fake-vlm", base_url=server.base_url, cache_path=cache
            )
        )
        assert live.room_type(rgb, ["kitchen", "bedroom"]) == "bedroom"
    assert "base64" not in cache.read_text()
    offline = VLMClient.from_config(LLMConfig(backend="replay", model="fake-vlm", cache_path=cache))
    assert offline.room_type(rgb, ["kitchen", "bedroom"]) == "bedroom"
    other = rgb.copy()
    other[0, 0] = 255 - other[0, 0]
    assert offline.room_type(other, ["kitchen", "bedroom"]) is None  # a new image misses


def test_vlm_refuses_a_backend_without_images() -> None:
    with pytest.raises(CognavError, match="takes no images"):
        VLMClient.from_config(LLMConfig(backend="llamacpp"))


def test_write_som_example(tmp_path: Path) -> None:
    a, b = masks()
    out = render_som(frame(), [(1, a), (2, b)])
    path = tmp_path / "som.png"
    assert cv2.imwrite(str(path), out[:, :, ::-1])
    assert np.array_equal(cv2.imread(str(path))[:, :, ::-1], out)
