"""The policy's ``llm`` engine end to end through a real OpenAI-compatible HTTP server on
localhost (:class:`~cognav.testing.fake_openai_server.FakeOpenAIServer`, real sockets): valid
answers are followed; malformed JSON, states or landmarks that do not exist, HTTP errors,
time-outs and a server that is down end in a logged deterministic fallback to the evidence
engine; a short CogNav episode runs on the LLM and re-runs offline from its replay cache.
"""

from __future__ import annotations

import json
import logging
import re
import socket
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from conftest import T_CHAIR as CHAIR
from conftest import T_DESK as DESK
from conftest import T_FAR as FAR
from conftest import T_FRAME as FRAME
from conftest import T_FRONTIER, T_TRAVERSABLE
from conftest import T_NEAR as NEAR
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cognav.agents.cognav_agent import CogNavAgent
from cognav.core.types import Camera, Pose
from cognav.eval.episode import run_episode
from cognav.mapping.instances import InstanceConfig, InstanceStore
from cognav.mapping.landmarks import build_landmark_graph
from cognav.mapping.scene_graph import SceneGraph
from cognav.perception.sim_detector import SimDetector
from cognav.reasoning.commonsense import PriorScorer
from cognav.reasoning.llm import LLMClient, LLMConfig, make_client
from cognav.reasoning.llm.openai_client import OpenAIClient
from cognav.reasoning.policy import CognitivePolicy, Decision, PolicyConfig
from cognav.reasoning.prompts import STATES, PromptBuilder
from cognav.reasoning.prompts import StaticMapView as View
from cognav.scenes.procedural import generate_house
from cognav.scenes.scene import Scene
from cognav.sim.env import SimConfig, Simulator
from cognav.sim.episodes import Episode, sample_episodes
from cognav.testing.fake_openai_server import FakeOpenAIServer, Reply, ReplySpec

MODEL = "fake-model"


pytestmark = pytest.mark.usefixtures("no_proxy")

# --------------------------------------------------------------------------- a hand-made map
# The T map of conftest: 1 m corridors (bar along x over [0.5, 5.5] at y 3..4, stem down to
# y 0.5 at x 2.5..3.5), a frontier at the bar's west end, a chair beyond its east end and a
# desk (related to chairs) beyond the stem's south end.

_FR, _FC = T_FRONTIER


def make_view(
    objects: Sequence[tuple[npt.NDArray[Any], str, int]],
    pose: Pose = FAR,
    visited: Sequence[tuple[float, float]] = ((1.0, 3.5),),
) -> View:
    """``objects``: (points, label, detections); every detection is seen from FAR."""
    store = InstanceStore(InstanceConfig(merge_every=0))
    step = 0
    for pts, label, n in objects:
        for _ in range(n):
            store.add_points(pts, label, 0.9, FAR, step)
            step += 1
    cells = {i.id: i.footprint_cells(FRAME) for i in store}
    lg = build_landmark_graph(
        T_TRAVERSABLE,
        FRAME,
        (pose.x, pose.y),
        cells,
        frontiers=[(1, _FR, _FC)],
        visited=np.array(visited, dtype=np.float64).reshape(-1, 2),
        step=step,
    )
    graph = SceneGraph(store)
    graph.rebuild(step=step)
    return View(lg, graph, pose, step)


EMPTY = make_view([])
CONTEXT = make_view([(DESK, "desk", 2)])
TARGET = make_view([(DESK, "desk", 2), (CHAIR, "chair", 2)])
VERIFY = make_view([(CHAIR, "chair", 2)], pose=NEAR)


# --------------------------------------------------------------------------- helpers


def client_for(base_url: str, **overrides: Any) -> OpenAIClient:
    settings_: dict[str, Any] = {
        "backend": "openai",
        "model": MODEL,
        "base_url": base_url,
        "timeout_s": 5.0,
        "max_retries": 1,
        "backoff_s": 0.0,
    }
    settings_.update(overrides)
    return OpenAIClient(LLMConfig(**settings_))


def llm_policy(client: LLMClient, **changes: Any) -> CognitivePolicy:
    return CognitivePolicy(
        PolicyConfig(engine="llm", **changes),
        scorer=PriorScorer(),
        client=client,
        prompts=PromptBuilder(),
    )


def evidence_choice(view: View, target: str = "chair", **changes: Any) -> Decision:
    """What the evidence engine decides on ``view`` with a fresh memory."""
    return CognitivePolicy(PolicyConfig(**changes), scorer=PriorScorer()).decide(view, target, 0)


def answer(state: str, reason: str = "scripted") -> str:
    return json.dumps({"state": state, "reason": reason})


def pick(landmark: object, reason: str = "scripted") -> str:
    return json.dumps({"landmark": landmark, "reason": reason})


def assert_fallback(d: Decision, view: View, target: str = "chair", **changes: Any) -> None:
    ev = evidence_choice(view, target, **changes)
    assert d.fallback and d.engine == "llm"
    assert d.reason.startswith("fallback: ")
    assert (d.state, d.landmark, d.goal_xy, d.instance, d.goal_is_instance) == (
        ev.state,
        ev.landmark,
        ev.goal_xy,
        ev.instance,
        ev.goal_is_instance,
    )


@pytest.fixture
def closed_port_url() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


# --------------------------------------------------------------------------- valid answers


def test_valid_answers_choose_the_state_and_the_landmark() -> None:
    bs = EMPTY.landmarks
    assert bs is not None
    (front,) = [lm.id for lm in bs.landmarks() if lm.is_frontier]
    with FakeOpenAIServer([answer("BS"), pick(front, "explore west")]) as server:
        client = client_for(server.base_url)
        d = llm_policy(client).decide(EMPTY, "chair", 3)
        requests = server.chat_requests
    assert (d.state, d.landmark, d.engine, d.fallback) == ("BS", front, "llm", False)
    assert d.goal_xy == bs.node(front).xy
    assert [e["query"] for e in d.exchanges] == ["state", "landmark"]
    assert d.exchanges[1]["answer"] == {"landmark": front, "reason": "explore west"}
    assert len(requests) == 2
    body = requests[0].body
    assert body is not None and body["model"] == MODEL
    assert body["response_format"]["type"] == "json_schema"
    schema = body["response_format"]["json_schema"]["schema"]
    assert schema["properties"]["state"]["enum"] == list(STATES)
    assert "Target object: chair" in body["messages"][-1]["content"]
    lm_schema = requests[1].body["response_format"]["json_schema"]["schema"]  # type: ignore[index]
    assert lm_schema["properties"]["landmark"]["enum"] == [front]
    summary = client.log.summary()
    assert summary["calls"] == 2 and summary["failures"] == 0
    assert summary["prompt_tokens"] > 0 and summary["completion_tokens"] > 0
    json.dumps(d.to_dict())  # prompts and answers are part of the trace


def test_the_llm_may_overrule_the_evidence_engine() -> None:
    ev = evidence_choice(TARGET)
    assert ev.state == "OT"
    cs = sorted(ev.candidates["CS"])
    assert cs
    # loosely spelled answers are snapped to the schema: "cs" -> "CS", "7" -> 7
    with FakeOpenAIServer([answer(" cs "), pick(str(cs[-1]))]) as server:
        d = llm_policy(client_for(server.base_url)).decide(TARGET, "chair", 0)
    assert (d.state, d.landmark, d.fallback) == ("CS", cs[-1], False)
    assert d.instance is None  # CS approaches no instance


def test_the_llm_answer_is_followed_through_text_mode() -> None:
    """A server without structured output: the schema goes into the prompt, the answer is
    parsed from the text (code fences and all) and validated."""
    ev = evidence_choice(TARGET)
    cs = sorted(ev.candidates["CS"])
    fenced = "```json\n" + answer("CS") + "\n```"
    with FakeOpenAIServer(
        [fenced, "Sure! " + pick(cs[0])], reject_json_schema=True, reject_json_object=True
    ) as server:
        client = client_for(server.base_url)
        d = llm_policy(client).decide(TARGET, "chair", 0)
    assert (d.state, d.landmark, d.fallback) == ("CS", cs[0], False)
    assert client.json_mode == "text"


def test_the_stop_state_chosen_by_the_llm_approaches_the_instance() -> None:
    with FakeOpenAIServer([answer("TC")]) as server:
        d = llm_policy(client_for(server.base_url)).decide(TARGET, "chair", 0)
        n_requests = len(server.chat_requests)
    assert d.state == "TC" and not d.fallback and d.engine == "llm"
    assert d.goal_is_instance and d.instance is not None
    assert n_requests == 1  # no landmark query: TC goes to the landmark nearest the target


def test_verification_landmark_from_the_llm() -> None:
    ev = evidence_choice(VERIFY)
    assert ev.state == "CV"
    cv = sorted(ev.candidates["CV"])
    with FakeOpenAIServer([answer("CV"), pick(cv[-1])]) as server:
        d = llm_policy(client_for(server.base_url)).decide(VERIFY, "chair", 0)
    assert (d.state, d.landmark, d.instance, d.fallback) == ("CV", cv[-1], ev.instance, False)


# --------------------------------------------------------------------------- invalid answers


BAD_SCRIPTS: dict[str, list[ReplySpec]] = {
    "not json": ["I think we should explore the kitchen {"],
    "empty answer": [""],
    "unknown state": [answer("XX")],
    "state of the wrong type": [json.dumps({"state": 3, "reason": "r"})],
    "landmark not offered": [answer("BS"), pick(999)],
    "landmark not a number": [answer("BS"), pick("the kitchen")],
    "http 500": [Reply(status=500), Reply(status=500)],
    "http 500 on the landmark": [answer("BS"), Reply(status=503), Reply(status=503)],
    "http 400": [Reply(status=400, error="bad request")],
}


@pytest.mark.parametrize("case", sorted(BAD_SCRIPTS))
def test_invalid_answers_fall_back_to_the_evidence_engine(
    case: str, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="cognav.reasoning.policy")
    with FakeOpenAIServer(BAD_SCRIPTS[case], default=Reply(status=500)) as server:
        client = client_for(server.base_url, max_retries=0)
        d = llm_policy(client).decide(EMPTY, "chair", 0)
    assert_fallback(d, EMPTY)
    assert any("falling back" in r.getMessage() for r in caplog.records)
    assert client.log.summary()["failures"] >= 1


@pytest.mark.parametrize(
    "reply",
    [Reply.not_json(), Reply.not_utf8(), Reply.huge(3_000_000), Reply.drop()],
    ids=["not_json", "not_utf8", "huge", "dropped"],
)
def test_an_unusable_http_body_falls_back_instead_of_killing_the_episode(reply: Reply) -> None:
    with FakeOpenAIServer(default=reply) as server:
        client = client_for(server.base_url, max_retries=1)
        policy = llm_policy(client)
        for view in (EMPTY, TARGET):
            policy.reset()
            assert_fallback(policy.decide(view, "chair", 0), view)
    assert not any(c.ok for c in client.log.calls)


def test_retries_are_bounded_then_fall_back() -> None:
    script: list[ReplySpec] = ["nope", "still not json", "no"]
    with FakeOpenAIServer(script, default=Reply(status=500)) as server:
        client = client_for(server.base_url, max_retries=2)
        d = llm_policy(client).decide(CONTEXT, "chair", 0)
        n_requests = len(server.chat_requests)
    assert_fallback(d, CONTEXT)
    assert n_requests == 3  # max_retries + 1 answered requests, then the fallback
    assert not server.unexpected


def test_a_retry_that_succeeds_is_no_fallback() -> None:
    cs = sorted(evidence_choice(CONTEXT).candidates["CS"])
    script: list[ReplySpec] = [Reply(status=500), "garbage", answer("CS"), pick(cs[0])]
    with FakeOpenAIServer(script) as server:
        client = client_for(server.base_url, max_retries=2)
        d = llm_policy(client).decide(CONTEXT, "chair", 0)
        assert not server.unexpected
    assert (d.state, d.landmark, d.fallback) == ("CS", cs[0], False)
    assert [c.ok for c in client.calls] == [False, False, True, True]


def test_a_landmark_query_that_fails_falls_back_after_a_valid_state() -> None:
    with FakeOpenAIServer([answer("CS")], default=Reply(status=500)) as server:
        client = client_for(server.base_url, max_retries=1)
        d = llm_policy(client).decide(CONTEXT, "chair", 0)
    assert d.exchanges and d.exchanges[0]["answer"]["state"] == "CS"
    assert_fallback(d, CONTEXT)


def test_a_state_the_map_cannot_carry_out_falls_back() -> None:
    # OT with no candidate instance, CS with no candidate landmark
    for state in ("OT", "CV", "TC", "CS"):
        with FakeOpenAIServer([answer(state)]) as server:
            d = llm_policy(client_for(server.base_url)).decide(EMPTY, "chair", 0)
        assert_fallback(d, EMPTY)
        assert d.exchanges[0]["answer"]["state"] == state


def test_a_disabled_state_is_not_offered_and_falls_back() -> None:
    enabled = ("BS", "OT")
    with FakeOpenAIServer([answer("CS")]) as server:
        d = llm_policy(client_for(server.base_url, max_retries=0), enabled_states=enabled).decide(
            CONTEXT, "chair", 0
        )
        body = server.chat_requests[0].body
    assert body is not None
    enum = body["response_format"]["json_schema"]["schema"]["properties"]["state"]["enum"]
    assert enum == list(enabled)
    assert_fallback(d, CONTEXT, enabled_states=enabled)


def test_a_server_that_times_out_falls_back() -> None:
    with FakeOpenAIServer([Reply(answer("BS"), delay_s=3.0)]) as server:
        client = client_for(server.base_url, timeout_s=0.3, max_retries=0)
        d = llm_policy(client).decide(EMPTY, "chair", 0)
    assert_fallback(d, EMPTY)
    assert "timed out" in d.reason


def test_a_server_that_is_down_falls_back(closed_port_url: str) -> None:
    client = client_for(closed_port_url, max_retries=1, timeout_s=1.0, breaker_failures=0)
    policy = llm_policy(client)
    for view in (EMPTY, CONTEXT, TARGET, VERIFY):
        policy.reset()
        d = policy.decide(view, "chair", 0)
        assert_fallback(d, view)
        assert "connection failed" in d.reason
    calls = client.log.calls
    assert len(calls) == 8 and not any(c.ok for c in calls)  # (1 + 1 retry) x 4
    assert all(c.prompt_tokens == 0 and c.completion_tokens == 0 for c in calls)


def test_a_down_server_opens_the_circuit_and_later_decisions_fail_fast(
    closed_port_url: str,
) -> None:
    now = [0.0]
    config = LLMConfig(
        backend="openai",
        model=MODEL,
        base_url=closed_port_url,
        timeout_s=1.0,
        max_retries=2,
        backoff_s=0.0,
        breaker_failures=3,
        breaker_cooldown_s=60.0,
    )
    client = OpenAIClient(config, clock=lambda: now[0])
    policy = llm_policy(client)
    decisions = []
    for view in (EMPTY, CONTEXT, TARGET, VERIFY):
        policy.reset()
        decisions.append(policy.decide(view, "chair", 0))
        assert_fallback(decisions[-1], view)
    assert "connection failed" in decisions[0].reason
    assert all("circuit open" in d.reason for d in decisions[1:])
    calls = client.log.calls
    assert len(calls) == 3 + 3  # one call's attempts, then one refused call per decision
    assert [("circuit open" in (c.error or "")) for c in calls] == [False] * 3 + [True] * 3
    assert not any(c.ok for c in calls)
    assert sum(c.prompt_tokens + c.completion_tokens for c in calls) == 0
    now[0] = 61.0  # the cool-down is over: one trial attempt, which fails and re-opens
    policy.reset()
    assert_fallback(policy.decide(EMPTY, "chair", 0), EMPTY)
    assert len(client.log.calls) == 7 and client.breaker.openings == 2


def test_the_fallback_is_deterministic(closed_port_url: str) -> None:
    def run() -> list[dict[str, Any]]:
        policy = llm_policy(client_for(closed_port_url, max_retries=0, timeout_s=1.0))
        return [policy.decide(v, "chair", k).to_dict() for k, v in enumerate((EMPTY, TARGET))]

    assert run() == run()


# --------------------------------------------------------------------------- fuzzing

_json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda kids: (
        st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=6), kids, max_size=3)
    ),
    max_leaves=6,
)
_answers = st.one_of(
    st.text(max_size=60),
    _json_values.map(json.dumps),
    st.fixed_dictionaries(
        {
            "state": st.sampled_from([*STATES, "bs", "Broad Search", "XX", ""]) | st.integers(),
            "landmark": st.integers(-3, 40) | st.text(max_size=5),
            "reason": st.text(max_size=20) | st.integers(),
        }
    ).map(json.dumps),
    st.sampled_from(["```json\n{", '{"state": "BS"', "null", "[]", '{"state": null}']),
)


class _Holder:
    """The fuzzed answers the server gives, one after another."""

    def __init__(self) -> None:
        self.answers: list[str] = []

    def __call__(self, body: dict[str, Any]) -> ReplySpec:
        return self.answers.pop(0) if self.answers else ""


@pytest.fixture(scope="module")
def fuzz_server() -> Iterator[tuple[FakeOpenAIServer, _Holder]]:
    holder = _Holder()
    with FakeOpenAIServer(holder) as server:
        yield server, holder


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(first=_answers, second=_answers, which=st.sampled_from(["EMPTY", "TARGET", "VERIFY"]))
def test_fuzzed_answers_never_crash_decide(
    fuzz_server: tuple[FakeOpenAIServer, _Holder], first: str, second: str, which: str
) -> None:
    server, holder = fuzz_server
    view = {"EMPTY": EMPTY, "TARGET": TARGET, "VERIFY": VERIFY}[which]
    holder.answers = [first, second]
    client = client_for(server.base_url, max_retries=0)
    d = llm_policy(client).decide(view, "chair", 0)
    assert d.state in STATES and d.engine == "llm"
    if d.fallback:
        assert_fallback(d, view)
    else:
        assert d.landmark is not None or d.goal_is_instance
        if d.landmark is not None:
            assert d.landmark in d.candidates[d.state]
    json.dumps(d.to_dict())


# --------------------------------------------------------------------------- an episode


_STATE_LINE = re.compile(r"^- (BS|CS|OT|CV|TC) \(.*Candidates: (none|\d+)", re.M)


def schema_picker(body: dict[str, Any]) -> ReplySpec:
    """A "model" that reads the request: the answer schema's enum gives the options; for the
    state it prefers OT, then CS, then BS among those the prompt lists with candidates."""
    fmt = body.get("response_format") or {}
    schema = fmt.get("json_schema", {}).get("schema", {})
    props = schema.get("properties", {})
    if "landmark" in props:
        return pick(props["landmark"]["enum"][0], "the nearest offered")
    text = str(body["messages"][-1]["content"])
    have = {s for s, n in _STATE_LINE.findall(text) if n != "none"}
    options = props.get("state", {}).get("enum", ["BS"])
    for s in ("OT", "CS", "BS"):
        if s in have and s in options:
            return answer(s, "following the map")
    return answer("BS", "nothing better")


@dataclass
class EpisodeOutcome:
    decisions: list[dict[str, Any]]
    path: list[Pose]
    steps: int


_SCENE: list[tuple[Scene, Episode]] = []


def small_episode() -> tuple[Scene, Episode]:
    if not _SCENE:
        scene = generate_house(2, n_rooms=3)
        _SCENE.append((scene, sample_episodes(scene, 1, seed=0)[0]))
    return _SCENE[0]


def run_llm_episode(client: LLMClient, max_steps: int = 60) -> tuple[CogNavAgent, EpisodeOutcome]:
    scene, episode = small_episode()
    sim = Simulator(scene, SimConfig(camera=Camera(width=160, height=120), max_steps=max_steps))
    detector = SimDetector.from_truth(sim, seed=0)
    agent = CogNavAgent(detector, llm_policy(client, decide_every=5), seed=0)
    run = run_episode(sim, agent, episode, "cognav", 0)
    outcome = EpisodeOutcome([d.to_dict() for d in agent.decisions], run.path, run.record.steps)
    return agent, outcome


def test_a_cognav_episode_runs_on_the_llm_engine() -> None:
    with FakeOpenAIServer(schema_picker) as server:
        client = client_for(server.base_url, max_retries=0)
        agent, out = run_llm_episode(client)
        n_requests = len(server.chat_requests)
    assert 0 < out.steps <= 60
    assert out.decisions and all(d["engine"] == "llm" for d in out.decisions)
    followed = [d for d in out.decisions if not d["fallback"]]
    assert followed, "the LLM's answers were never used"
    assert any(e["query"] == "landmark" for d in followed for e in d["exchanges"])
    summary = client.log.summary()
    assert summary["calls"] == n_requests > 0
    assert summary["failures"] == 0
    assert summary["prompt_tokens"] > 0 and summary["completion_tokens"] > 0
    trace = agent.trace()
    assert len(trace["states"]) == out.steps
    json.dumps(trace)


def test_a_recorded_episode_replays_offline_bit_for_bit(tmp_path: Path) -> None:
    cache = tmp_path / "llm_cache.jsonl"
    with FakeOpenAIServer(schema_picker) as server:
        live_cfg = LLMConfig(
            backend="openai",
            model=MODEL,
            base_url=server.base_url,
            max_retries=0,
            timeout_s=5.0,
            cache_path=cache,
        )
        recorder = make_client(live_cfg)
        _, live = run_llm_episode(recorder, max_steps=40)
        recorded = len(server.chat_requests)
    # the server is closed now: only the cache can answer
    assert recorded > 0 and cache.is_file()
    replay = make_client(LLMConfig(backend="replay", model=MODEL, cache_path=cache))
    assert replay.backend == "replay"
    _, offline = run_llm_episode(replay, max_steps=40)
    assert offline.path == live.path
    assert offline.steps == live.steps
    assert offline.decisions == live.decisions
    calls = replay.calls
    assert calls and all(c.cached and c.ok for c in calls)
    assert len(calls) == recorded


def test_a_recorded_suite_re_runs_offline_with_replay(tmp_path: Path) -> None:
    """``cognav eval --replay`` answers every LLM row from its recorded cache: with the
    server gone, the episodes, their decisions and the results are those of the live run."""
    import yaml

    from cognav.cli import main
    from cognav.eval.results import read_results

    cache = tmp_path / "answers.jsonl"
    cfg = tmp_path / "suite.yaml"
    live_out, offline_out = tmp_path / "live", tmp_path / "offline"

    def write_suite(base_url: str) -> None:
        llm = {"backend": "openai", "model": MODEL, "base_url": base_url, "max_retries": 0}
        variant = {"name": "llm", "agent": "cognav", "engine": "llm", "decide_every": 5}
        suite = {
            "name": "offline",
            "scenes": "procedural:2:1",
            "episodes": "sample:2",
            "seed": 0,
            "sim": {"max_steps": 40, "camera": {"width": 160, "height": 120}},
            "variants": [variant | {"llm": llm | {"cache_path": str(cache)}}],
        }
        cfg.write_text(yaml.safe_dump(suite))

    with FakeOpenAIServer(schema_picker) as server:
        write_suite(server.base_url)
        assert main(["eval", "--config", str(cfg), "--out", str(live_out), "--quiet"]) == 0
        asked = len(server.chat_requests)
    assert asked > 0 and cache.is_file()
    assert (
        main(["eval", "--config", str(cfg), "--replay", "--out", str(offline_out), "--quiet"]) == 0
    )
    keys = ("scene", "episode_id", "success", "spl", "steps", "distance_to_goal", "failure")
    live = sorted(tuple(ln[k] for k in keys) for ln in read_results(live_out / "results.jsonl"))
    offline = sorted(
        tuple(ln[k] for k in keys) for ln in read_results(offline_out / "results.jsonl")
    )
    assert len(live) == 2 and offline == live
    for ln in read_results(live_out / "results.jsonl"):
        t_live = json.loads((live_out / ln["trace_dir"] / "trace.json").read_text())
        t_off = json.loads((offline_out / ln["trace_dir"] / "trace.json").read_text())
        assert [d["state"] for d in t_off["decisions"]] == [d["state"] for d in t_live["decisions"]]
        assert t_off["states"] == t_live["states"]


def test_replay_needs_a_recorded_cache(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    from cognav.cli import main

    suite = {
        "name": "nocache",
        "scenes": "procedural:2:1",
        "episodes": "sample:1",
        "variants": [
            {"agent": "cognav", "engine": "llm", "llm": {"backend": "openai", "model": MODEL}}
        ],
    }
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml.safe_dump(suite))
    assert main(["eval", "--config", str(cfg), "--replay", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "llm.cache_path: not set" in err[0]
