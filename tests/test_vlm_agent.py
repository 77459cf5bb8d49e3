"""A VLM configured for the CogNav agent is shown Set-of-Mark frames of mapped instances and
answers the scene graph's ambiguous relation/merge queries over a real localhost server."""

from __future__ import annotations

import json
from typing import Any

from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core import Camera
from cognav.eval.episode import run_episode
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import sample_episodes
from cognav.testing.fake_openai_server import FakeOpenAIServer


def _answer(request: dict[str, Any]) -> str:
    text = json.dumps(request.get("messages", []))
    if "same" in text.lower() and "instance" in text.lower():
        return '{"same": "no"}'
    return '{"relation": "next to"}'


def test_vlm_refiner_is_consulted_with_images() -> None:
    scene = generate_house(3, n_rooms=4)
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120), max_steps=40))
    # Its first 40 steps raise an ambiguous query; perfect labels, so that the query does not
    # hang on the noise model's calibration.
    ep = sample_episodes(scene, 1, seed=5)[0]
    with FakeOpenAIServer(_answer, default='{"relation": "next to"}') as server:
        vlm = {"model": "fake-vlm", "base_url": server.base_url, "max_retries": 0}
        spec = spec_from_mapping({"agent": "cognav", "vlm": vlm, "detector": {"kind": "gt"}})
        agent = spec.build(BuildContext(0, sim))
        run = run_episode(sim, agent, ep, "cognav", 0)
        assert run.record.steps > 0
        images = [r for r in server.chat_requests if "image_url" in json.dumps(r.body)]
        assert images, "the VLM never received a Set-of-Mark image"
    refiner = getattr(agent, "refiner", None)
    assert refiner is not None
