"""The OpenAI-compatible client end to end through a real HTTP server on localhost."""

from __future__ import annotations

import json
import logging
import socket
import sys
from pathlib import Path
from typing import Any

import pytest

from cognav.core.errors import CognavError
from cognav.reasoning.llm import (
    CallLog,
    LLMCall,
    LLMConfig,
    LLMConfigError,
    LLMError,
    RecordingClient,
    make_client,
)
from cognav.reasoning.llm.base import estimate_tokens, render_messages
from cognav.reasoning.llm.openai_client import OpenAIClient
from cognav.testing.fake_openai_server import FakeOpenAIServer, Reply, tokenize

STATE_SCHEMA: dict[str, Any] = {
    "title": "transition",
    "type": "object",
    "properties": {
        "state": {"type": "string", "enum": ["BS", "CS", "OT", "CV", "TC"]},
        "reason": {"type": "string"},
    },
    "required": ["state"],
}
MESSAGES = [
    {"role": "system", "content": "You navigate a house."},
    {"role": "user", "content": "Which state next?"},
]


pytestmark = pytest.mark.usefixtures("no_proxy")


def client_for(server: FakeOpenAIServer, **overrides: Any) -> OpenAIClient:
    settings: dict[str, Any] = {
        "backend": "openai",
        "model": "fake-model",
        "base_url": server.base_url,
        "timeout_s": 5.0,
        "max_retries": 2,
        "backoff_s": 0.01,
        "seed": 7,
    }
    settings.update(overrides)
    return OpenAIClient(LLMConfig(**settings))


def test_chat_roundtrip_logs_prompt_answer_tokens_latency() -> None:
    with FakeOpenAIServer(["Broad search first."]) as server:
        client = client_for(server)
        answer = client.chat(MESSAGES, temperature=0.3, max_tokens=32)
        body = server.chat_requests[0].body
    assert answer == "Broad search first."
    assert body is not None
    assert body["model"] == "fake-model"
    assert body["messages"] == MESSAGES
    assert body["temperature"] == 0.3 and body["max_tokens"] == 32 and body["seed"] == 7
    assert "response_format" not in body
    (call,) = client.calls
    assert call.backend == "openai" and call.model == "fake-model" and call.kind == "chat"
    assert call.ok and call.error is None and not call.cached
    assert call.prompt == render_messages(MESSAGES)
    assert "Which state next?" in call.prompt
    assert call.answer == answer
    expected_prompt_tokens = sum(len(tokenize(m["content"])) for m in MESSAGES)
    assert call.prompt_tokens == expected_prompt_tokens
    assert call.completion_tokens == len(tokenize(answer))
    assert call.latency_s > 0
    assert call.params == {"temperature": 0.3, "max_tokens": 32, "seed": 7}
    summary = client.log.summary()
    assert summary["calls"] == 1 and summary["failures"] == 0 and summary["cache_hits"] == 0
    assert summary["prompt_tokens"] == expected_prompt_tokens


def test_tokens_are_estimated_when_the_server_reports_no_usage() -> None:
    with FakeOpenAIServer([Reply("a" * 40, usage=False)]) as server:
        client = client_for(server)
        client.chat(MESSAGES)
    (call,) = client.calls
    assert call.prompt_tokens == estimate_tokens(render_messages(MESSAGES))
    assert call.completion_tokens == 10


def test_default_temperature_comes_from_the_config() -> None:
    with FakeOpenAIServer(["x"]) as server:
        client_for(server, temperature=0.7).chat(MESSAGES)
        body = server.chat_requests[0].body
    assert body is not None and body["temperature"] == 0.7


def test_chat_json_asks_for_json_schema_and_validates() -> None:
    with FakeOpenAIServer(['{"state": "CS", "reason": "a bed suggests a bedroom"}']) as server:
        client = client_for(server)
        value = client.chat_json(MESSAGES, STATE_SCHEMA)
        body = server.chat_requests[0].body
    assert value == {"state": "CS", "reason": "a bed suggests a bedroom"}
    assert body is not None
    fmt = body["response_format"]
    assert fmt["type"] == "json_schema"
    assert fmt["json_schema"]["name"] == "transition"
    assert fmt["json_schema"]["schema"] == STATE_SCHEMA
    assert client.json_mode == "json_schema"
    (call,) = client.calls
    assert call.kind == "json" and call.ok
    assert call.params["response_format"] == "json_schema"
    assert json.loads(call.answer) == value


def test_json_schema_falls_back_to_json_object_then_text_and_remembers() -> None:
    with FakeOpenAIServer(
        ['{"state": "OT"}', '```json\n{"state": "CV"}\n```'],
        reject_json_schema=True,
        reject_json_object=True,
    ) as server:
        client = client_for(server)
        first = client.chat_json(MESSAGES, STATE_SCHEMA)
        assert len(server.chat_requests) == 3
        second = client.chat_json(MESSAGES, STATE_SCHEMA)
        requests = server.chat_requests
    assert first == {"state": "OT"} and second == {"state": "CV"}
    formats = [(r.body or {}).get("response_format", {}).get("type") for r in requests]
    assert formats == ["json_schema", "json_object", None, None]
    assert client.json_mode == "text"
    # Plain-text mode spells the schema out in the last user message.
    last_user = (requests[-1].body or {})["messages"][-1]
    assert last_user["role"] == "user"
    assert "JSON schema" in last_user["content"] and '"enum"' in last_user["content"]
    assert [c.ok for c in client.calls] == [False, False, True, True]


def test_json_object_mode_when_only_json_schema_is_rejected() -> None:
    with FakeOpenAIServer(['{"state": "BS"}'], reject_json_schema=True) as server:
        client = client_for(server)
        assert client.chat_json(MESSAGES, STATE_SCHEMA) == {"state": "BS"}
        formats = [(r.body or {}).get("response_format", {}).get("type") for r in server.requests]
    assert formats == ["json_schema", "json_object"]
    assert client.json_mode == "json_object"


def test_malformed_answer_gets_a_corrective_retry() -> None:
    script = ["I think we should search broadly!", '{"state": "FLY"}', '{"state": "BS",}']
    with FakeOpenAIServer(script) as server:
        client = client_for(server, max_retries=2)
        value = client.chat_json(MESSAGES, STATE_SCHEMA)
        requests = server.chat_requests
    assert value == {"state": "BS"}
    assert len(requests) == 3
    second = (requests[1].body or {})["messages"]
    assert second[: len(MESSAGES)] == MESSAGES
    assert second[-2] == {"role": "assistant", "content": script[0]}
    assert second[-1]["role"] == "user" and "could not be used" in second[-1]["content"]
    third = (requests[2].body or {})["messages"]
    assert third[-2] == {"role": "assistant", "content": script[1]}
    assert "FLY" in third[-1]["content"]
    oks = [c.ok for c in client.calls]
    assert oks == [False, False, True]
    assert client.calls[1].error is not None and "FLY" in client.calls[1].error


def test_always_malformed_raises_after_exactly_max_retries_plus_one_attempts() -> None:
    with FakeOpenAIServer(default="no json here, sorry") as server:
        client = client_for(server, max_retries=3)
        with pytest.raises(LLMError) as info:
            client.chat_json(MESSAGES, STATE_SCHEMA)
        n_requests = len(server.chat_requests)
    assert n_requests == 4
    assert server.base_url in str(info.value)
    assert "after 4 attempts" in str(info.value)
    assert client.log.summary()["failures"] == 4


def test_a_loosely_spelled_option_is_snapped_to_the_enum() -> None:
    with FakeOpenAIServer(["{'state': 'candidate verification (cv)'}"]) as server:
        client = client_for(server)
        assert client.chat_json(MESSAGES, STATE_SCHEMA) == {"state": "CV"}
        assert len(server.chat_requests) == 1


def test_http_500_is_retried_with_backoff_then_succeeds(caplog: pytest.LogCaptureFixture) -> None:
    script = [Reply(status=500), Reply(status=503, error="overloaded"), "fine"]
    with FakeOpenAIServer(script) as server, caplog.at_level(logging.WARNING):
        client = client_for(server, max_retries=2)
        assert client.chat(MESSAGES) == "fine"
        assert len(server.chat_requests) == 3
        base_url = server.base_url
    retries = [r for r in caplog.records if "retrying" in r.getMessage()]
    assert len(retries) == 2
    assert all(base_url in r.getMessage() for r in retries)
    assert [c.ok for c in client.calls] == [False, False, True]
    assert client.calls[1].error is not None and "503" in client.calls[1].error


def test_http_500_forever_raises_naming_the_endpoint() -> None:
    with FakeOpenAIServer(default=Reply(status=500)) as server:
        client = client_for(server, max_retries=1)
        with pytest.raises(LLMError) as info:
            client.chat(MESSAGES)
        assert len(server.chat_requests) == 2
        assert server.base_url in str(info.value)
    assert "HTTP 500" in str(info.value)


def test_timeout_raises_naming_the_endpoint() -> None:
    with FakeOpenAIServer(default=Reply("late", delay_s=3.0)) as server:
        client = client_for(server, timeout_s=0.2, max_retries=1)
        with pytest.raises(LLMError) as info:
            client.chat(MESSAGES)
        base_url = server.base_url
    assert base_url in str(info.value)
    assert "timed out" in str(info.value)
    assert [c.ok for c in client.calls] == [False, False]


def test_dead_server_fails_quickly_and_bounded() -> None:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    base_url = f"http://127.0.0.1:{port}/v1"
    client = OpenAIClient(
        LLMConfig(backend="openai", model="m", base_url=base_url, max_retries=2, backoff_s=0.01)
    )
    with pytest.raises(LLMError) as info:
        client.chat_json(MESSAGES, STATE_SCHEMA)
    assert base_url in str(info.value)
    assert "connection failed" in str(info.value)
    assert len(client.calls) == 3 and not any(c.ok for c in client.calls)


def _expected_score(prompt: str, continuation: str) -> float:
    text = prompt + continuation
    return sum(
        -(0.5 + 0.25 * len(tok.strip())) for tok, off in tokenize(text) if off >= len(prompt)
    )


def test_score_uses_completions_echo_logprobs() -> None:
    prompt = "A bed is usually found in the"
    conts = [" bedroom", " kitchen", " dining room"]
    with FakeOpenAIServer() as server:
        client = client_for(server)
        scores = client.score(prompt, conts)
        (request,) = server.requests_to("/completions")
    assert scores == pytest.approx([_expected_score(prompt, c) for c in conts])
    body = request.body or {}
    assert body["echo"] is True and body["logprobs"] == 1 and body["max_tokens"] == 0
    assert body["prompt"] == [prompt + c for c in conts]
    (call,) = client.calls
    assert call.kind == "score" and call.ok and call.prompt == prompt
    assert json.loads(call.answer) == pytest.approx(scores)
    assert call.params["continuations"] == conts


def test_score_ranks_by_the_servers_logprobs() -> None:
    def logprob(context: str, token: str) -> float:
        return -0.1 if token.strip() == "kitchen" else -4.0

    with FakeOpenAIServer(token_logprob=logprob) as server:
        scores = client_for(server).score("The stove is in the", [" bathroom", " kitchen"])
    assert scores[1] > scores[0]


def test_score_retries_with_one_token_when_zero_is_refused() -> None:
    prompt = "A towel hangs in the"
    with FakeOpenAIServer(reject_zero_max_tokens=True) as server:
        client = client_for(server)
        scores = client.score(prompt, [" bathroom"])
        again = client.score(prompt, [" garage"])
        bodies = [r.body or {} for r in server.requests_to("/completions")]
    assert scores == pytest.approx([_expected_score(prompt, " bathroom")])
    assert again == pytest.approx([_expected_score(prompt, " garage")])
    assert [b["max_tokens"] for b in bodies] == [0, 1, 1]


@pytest.mark.parametrize("mode", ["missing", "no_logprobs"])
def test_score_on_a_server_without_scoring_raises_and_remembers(mode: Any) -> None:
    with FakeOpenAIServer(scoring=mode) as server:
        client = client_for(server)
        with pytest.raises(LLMError, match="does not support scoring"):
            client.score("p", [" a", " b"])
        n = len(server.requests)
        with pytest.raises(LLMError, match="does not support scoring"):
            client.score("p", [" c"])
        assert len(server.requests) == n
    assert client.score("p", []) == []


def test_api_key_comes_from_the_named_env_var_and_is_never_logged(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    secret = "sk-test-5ecret-value-0123456789"
    monkeypatch.setenv("COGNAV_TEST_KEY", secret)
    log_path = tmp_path / "calls.jsonl"
    with FakeOpenAIServer(['{"state": "TC"}'], api_key=secret) as server:
        client = client_for(server, api_key_env="COGNAV_TEST_KEY", log_path=log_path)
        assert client.chat_json(MESSAGES, STATE_SCHEMA) == {"state": "TC"}
        headers = server.requests[0].headers
    assert headers["authorization"] == f"Bearer {secret}"
    text = log_path.read_text()
    assert secret not in text
    assert all(secret not in repr(c) for c in client.calls)
    assert secret not in repr(client.config)


def test_missing_key_for_a_server_that_requires_one_names_the_variable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("COGNAV_TEST_KEY", raising=False)
    with FakeOpenAIServer(["x"], api_key="sk-needed") as server:
        client = client_for(server, api_key_env="COGNAV_TEST_KEY")
        with pytest.raises(LLMError) as info:
            client.chat(MESSAGES)
        assert server.requests[0].headers["authorization"] == "Bearer EMPTY"
    message = str(info.value)
    assert "COGNAV_TEST_KEY" in message and "not set" in message and "401" in message
    assert "sk-needed" not in message


def test_hosted_api_without_a_key_is_a_config_error() -> None:
    with pytest.raises(LLMConfigError, match="OPENAI_API_KEY"):
        OpenAIClient(LLMConfig(backend="openai", model="gpt-4o-mini"))


def test_call_log_jsonl_sink_round_trips(tmp_path: Path) -> None:
    sink = tmp_path / "logs" / "calls.jsonl"
    with FakeOpenAIServer(["one", Reply(status=500), "two"]) as server:
        client = client_for(server, log_path=sink)
        client.chat(MESSAGES)
        client.chat(MESSAGES)
    lines = sink.read_text().splitlines()
    assert len(lines) == 3
    restored = [LLMCall.from_json(json.loads(line)) for line in lines]
    assert restored == client.calls
    assert [c.ok for c in restored] == [True, False, True]


def test_call_log_summary_totals() -> None:
    log = CallLog()
    log.append(LLMCall("openai", "m", "chat", {}, "p", "a", 10, 2, 0.5, True))
    log.append(LLMCall("openai", "m", "json", {}, "p", "", 4, 0, 0.25, False, "bad"))
    log.append(LLMCall("replay", "m", "json", {}, "p", "{}", 3, 1, 0.0, True, None, True))
    assert log.summary() == {
        "calls": 3,
        "prompt_tokens": 17,
        "completion_tokens": 3,
        "latency_s": 0.75,
        "failures": 1,
        "cache_hits": 1,
    }


def test_models_lists_the_servers_model() -> None:
    with FakeOpenAIServer(model="qwen-test") as server:
        assert client_for(server, model="qwen-test").models() == ["qwen-test"]


def test_render_messages_replaces_images_with_their_hash() -> None:
    url = "data:image/png;base64,aGVsbG8="
    text = render_messages(
        [
            {
                "role": "user",
                "content": [
                    {"type": "text", "text": "hi"},
                    {"type": "image_url", "image_url": {"url": url}},
                ],
            }
        ]
    )
    assert "aGVsbG8=" not in text
    assert (
        "<image sha256=2cf24dba5fb0a30e26e83b2ac5b9e29e1b161e5c1fa7425e73043362938b9824 bytes=5>"
        in text
    )


# --- configuration and the factory ----------------------------------------------------------


def test_unknown_config_key_names_it() -> None:
    with pytest.raises(LLMConfigError) as info:
        LLMConfig.from_mapping({"backend": "openai", "model": "m", "temprature": 0.2})
    message = str(info.value)
    assert message.startswith("llm.temprature: unknown key")
    assert "\n" not in message


def test_bad_config_value_names_the_field() -> None:
    with pytest.raises(LLMConfigError, match=r"^vlm\.timeout_s: .*greater than 0"):
        LLMConfig.from_mapping({"backend": "openai", "model": "m", "timeout_s": -1}, "vlm")
    with pytest.raises(LLMConfigError, match=r"^llm\.api_key_env: must be the NAME"):
        LLMConfig.from_mapping({"api_key_env": "sk-abc-123"})
    with pytest.raises(LLMConfigError, match=r"^llm: backend 'openai' needs 'model'"):
        LLMConfig.from_mapping({"backend": "openai"})
    with pytest.raises(LLMConfigError, match=r"^llm\.base_url: "):
        LLMConfig.from_mapping({"backend": "openai", "model": "m", "base_url": "localhost:8000"})
    with pytest.raises(LLMConfigError, match=r"^llm\.backend: "):
        LLMConfig.from_mapping({"backend": "gpt"})


def test_with_updates_validates() -> None:
    config = LLMConfig(backend="openai", model="m", base_url="http://127.0.0.1:9/v1/")
    assert config.base_url == "http://127.0.0.1:9/v1"
    assert config.with_updates(max_retries=5).max_retries == 5
    with pytest.raises(LLMConfigError, match="max_retries"):
        config.with_updates(max_retries=-1)


def test_make_client_builds_each_backend(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with FakeOpenAIServer(["hello"]) as server:
        live = make_client(LLMConfig(backend="openai", model="m", base_url=server.base_url))
        assert isinstance(live, OpenAIClient)
        recording = make_client(
            LLMConfig(
                backend="openai",
                model="m",
                base_url=server.base_url,
                cache_path=tmp_path / "c.jsonl",
            )
        )
        assert isinstance(recording, RecordingClient)
        assert recording.chat(MESSAGES) == "hello"
    with pytest.raises(CognavError, match="empty or missing"):
        make_client(LLMConfig(backend="replay", model="m", cache_path=tmp_path / "none.jsonl"))
    monkeypatch.setitem(sys.modules, "cognav.reasoning.llm.llamacpp_client", None)
    with pytest.raises(CognavError, match=r"\[local-llm\] extra"):
        make_client(LLMConfig(backend="llamacpp"))
