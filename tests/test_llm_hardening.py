"""Misbehaving LLM/VLM servers (issue 8): every bad body, timeout or dead server is a logged,
bounded LLMError the callers fall back from -- never another exception, never unbounded."""

from __future__ import annotations

import json
import logging
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cognav.core.breaker import CircuitBreaker, CircuitOpenError
from cognav.core.redact import redact_text
from cognav.reasoning.commonsense import CommonsenseScorer, PriorScorer
from cognav.reasoning.knowledge import offline_scorer
from cognav.reasoning.llm import CallLog, LLMCall, LLMConfig, LLMConfigError, LLMError
from cognav.reasoning.llm.base import MAX_LOGGED_CHARS, clip_text, redact_urls
from cognav.reasoning.llm.openai_client import REASK_QUOTE_CHARS, OpenAIClient
from cognav.reasoning.vlm import VLMClient
from cognav.testing.fake_openai_server import FakeOpenAIServer, Reply

SCHEMA: dict[str, Any] = {
    "title": "transition",
    "type": "object",
    "properties": {"state": {"type": "string", "enum": ["BS", "CS", "OT", "CV", "TC"]}},
    "required": ["state"],
}
MESSAGES = [{"role": "user", "content": "Which state next?"}]
GOOD = json.dumps({"state": "CS"})


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy"):
        monkeypatch.delenv(name, raising=False)
    for name in ("all_proxy", "OPENAI_API_KEY", "OPENAI_BASE_URL"):
        monkeypatch.delenv(name, raising=False)


class Clock:
    """A hand-driven monotonic clock (seconds)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def client_for(base_url: str, clock: Clock | None = None, **overrides: Any) -> OpenAIClient:
    settings_: dict[str, Any] = {
        "backend": "openai",
        "model": "fake-model",
        "base_url": base_url,
        "timeout_s": 5.0,
        "max_retries": 1,
        "backoff_s": 0.0,
        "breaker_failures": 0,
    }
    settings_.update(overrides)
    config = LLMConfig(**settings_)
    return OpenAIClient(config) if clock is None else OpenAIClient(config, clock=clock)


@pytest.fixture
def closed_port_url() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


# --------------------------------------------------------------------------- 1. bad bodies

BAD_BODIES = {
    "not_json": Reply.not_json(),
    "not_utf8": Reply.not_utf8(),
    "json_list": Reply(raw=b"[1, 2, 3]"),
    "no_choices": Reply(body={"object": "chat.completion"}),
    "deeply_nested": Reply(raw=b"[" * 200_000 + b"]" * 200_000),
    "text_plain": Reply(raw=b"upstream error", content_type="text/plain"),
    "dropped": Reply.drop(),
}


@pytest.mark.parametrize("name", sorted(BAD_BODIES))
def test_an_unusable_body_is_retried_then_an_llm_error(name: str) -> None:
    with FakeOpenAIServer(default=BAD_BODIES[name]) as server:
        client = client_for(server.base_url, max_retries=2)
        with pytest.raises(LLMError, match=r"^http://127\.0\.0\.1:\d+/v1: json request .* 3 att"):
            client.chat_json(MESSAGES, SCHEMA)
        assert len(server.chat_requests) == 3
    calls = client.calls
    assert len(calls) == 3 and not any(c.ok for c in calls)
    assert all(c.answer == "" and c.completion_tokens == 0 for c in calls)
    expected = "connection failed" if name == "dropped" else "unusable answer"
    assert all(c.error is not None and expected in c.error for c in calls)


@pytest.mark.parametrize("name", ["not_json", "not_utf8", "no_choices"])
def test_one_bad_body_then_a_good_answer_succeeds(name: str) -> None:
    with FakeOpenAIServer([BAD_BODIES[name], GOOD]) as server:
        client = client_for(server.base_url)
        assert client.chat_json(MESSAGES, SCHEMA) == {"state": "CS"}
        assert len(server.chat_requests) == 2
    assert [c.ok for c in client.calls] == [False, True]


def test_an_unusable_score_body_is_an_llm_error_not_a_crash() -> None:
    with FakeOpenAIServer(token_logprob=lambda context, token: float("nan")) as server:
        client = client_for(server.base_url)
        with pytest.raises(LLMError, match="does not support scoring"):
            client.score("The bed is in the", [" bedroom."])


body_bytes = st.one_of(
    st.binary(max_size=300),
    st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
        max_leaves=12,
    ).map(lambda v: json.dumps(v).encode("utf-8")),
    st.builds(
        lambda content, usage: json.dumps(
            {"choices": [{"message": {"content": content}}], "usage": usage}
        ).encode("utf-8"),
        st.one_of(st.text(max_size=60), st.integers(), st.none(), st.just(GOOD)),
        st.one_of(
            st.none(),
            st.dictionaries(
                st.sampled_from(["prompt_tokens", "completion_tokens"]),
                st.one_of(st.integers(), st.text(max_size=3), st.booleans()),
            ),
        ),
    ),
)


def test_fuzzed_server_bodies_give_a_valid_answer_or_an_llm_error() -> None:
    current: list[bytes] = [b""]
    with FakeOpenAIServer(lambda _body: Reply(raw=current[0])) as server:
        client = client_for(server.base_url, max_retries=0)

        @settings(
            max_examples=60,
            deadline=None,
            suppress_health_check=[HealthCheck.function_scoped_fixture],
        )
        @given(body=body_bytes)
        def check(body: bytes) -> None:
            current[0] = body
            try:
                value = client.chat_json(MESSAGES, SCHEMA)
            except LLMError:
                return
            assert value["state"] in SCHEMA["properties"]["state"]["enum"]

        check()
    for call in client.calls:
        assert call.prompt_tokens >= 0 and call.completion_tokens >= 0


# --------------------------------------------------------------------------- 2. --scorer llm


def test_scorer_llm_against_a_dead_server_falls_back_to_the_offline_scores(
    closed_port_url: str, caplog: pytest.LogCaptureFixture
) -> None:
    client = client_for(closed_port_url, max_retries=0, timeout_s=1.0, breaker_failures=3)
    scorer = CommonsenseScorer(client, fallback=offline_scorer())  # what --scorer llm builds
    reference = offline_scorer()
    with caplog.at_level(logging.WARNING):
        value = scorer.relatedness("nightstand", "bed")
        likelihoods = scorer.room_likelihoods("toilet", ["bathroom", "kitchen"])
    assert value == reference.relatedness("nightstand", "bed")
    assert likelihoods == reference.room_likelihoods("toilet", ["bathroom", "kitchen"])
    assert scorer.client_failures >= 1 and scorer.fallback_queries >= 1
    warnings = [r.getMessage() for r in caplog.records if "answering such queries" in r.message]
    assert len(warnings) == 1 and "could not score" in warnings[0]


def test_a_scoring_client_with_bad_values_falls_back() -> None:
    class Broken:
        backend, model = "fake", "broken"

        def __init__(self, values: list[float]) -> None:
            self.values = values

        def score(self, prompt: str, continuations: Any) -> list[float]:
            return list(self.values)

    prior = PriorScorer()
    for values in ([0.0], [float("nan")] * 7):
        scorer = CommonsenseScorer(Broken(values), fallback=prior)
        assert scorer.room_pmi("sofa") == prior.room_pmi("sofa")
        assert scorer.client_failures == 1


# --------------------------------------------------------------------------- 3. circuit breaker


def test_breaker_opens_after_n_failures_and_logs_once_per_opening(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = Clock()
    breaker = CircuitBreaker(
        "http://me:pw@host:8000/v1?api_key=SECRET",
        failure_threshold=3,
        cooldown_s=60.0,
        clock=clock,
    )
    with caplog.at_level(logging.WARNING):
        for _ in range(2):
            assert breaker.allow()
            breaker.record_failure("boom")
        assert breaker.state == "closed"
        assert breaker.allow()
        breaker.record_failure("boom")
        assert breaker.state == "open" and not breaker.allow() and not breaker.allow()
        breaker.record_failure("late failure of an attempt allowed before the opening")
    opened = [r.getMessage() for r in caplog.records]
    assert len(opened) == 1 and "3 times in a row" in opened[0]
    assert "SECRET" not in opened[0] and "pw" not in opened[0] and "host:8000" in opened[0]
    assert breaker.refused == 2 and breaker.retry_in() == 60.0
    clock.now = 59.0
    assert not breaker.allow()
    clock.now = 60.0
    assert breaker.state == "half_open"
    assert breaker.allow() and not breaker.allow()  # one trial at a time
    breaker.record_failure("still down")
    assert breaker.state == "open" and breaker.openings == 2
    clock.now = 120.0
    assert breaker.allow()
    breaker.record_success()
    assert breaker.state == "closed" and breaker.consecutive_failures == 0
    assert isinstance(breaker.refusal(), CircuitOpenError)


def test_breaker_threshold_zero_never_opens_and_bad_settings_are_refused() -> None:
    breaker = CircuitBreaker("x", failure_threshold=0)
    for _ in range(10):
        assert breaker.allow()
        breaker.record_failure()
    assert breaker.state == "closed" and breaker.consecutive_failures == 10
    with pytest.raises(ValueError, match="failure_threshold"):
        CircuitBreaker("x", failure_threshold=-1)
    with pytest.raises(ValueError, match="cooldown_s"):
        CircuitBreaker("x", cooldown_s=0.0)


@pytest.mark.parametrize(
    ("key", "value", "pattern"),
    [
        ("breaker_failures", -1, r"^llm\.breaker_failures: .*greater than or equal to 0"),
        ("breaker_cooldown_s", 0, r"^llm\.breaker_cooldown_s: .*greater than 0"),
        ("max_answer_bytes", 10, r"^llm\.max_answer_bytes: .*greater than or equal to 1024"),
    ],
)
def test_breaker_and_cap_settings_are_validated(key: str, value: Any, pattern: str) -> None:
    with pytest.raises(LLMConfigError, match=pattern):
        LLMConfig.from_mapping({"backend": "openai", "model": "m", key: value})


def test_a_failing_server_is_skipped_for_the_cool_down_then_tried_again() -> None:
    clock = Clock()
    script = [Reply(status=500)] * 3 + [GOOD]
    with FakeOpenAIServer(script) as server:
        client = client_for(
            server.base_url, clock, max_retries=2, breaker_failures=3, breaker_cooldown_s=60.0
        )
        with pytest.raises(LLMError, match="circuit open") as first:
            client.chat_json(MESSAGES, SCHEMA)
        assert not isinstance(first.value, CircuitOpenError)  # the real reason, HTTP 500
        assert "HTTP 500" in str(first.value)
        with pytest.raises(CircuitOpenError, match=r"circuit open after 3 consecutive"):
            client.chat_json(MESSAGES, SCHEMA)
        with pytest.raises(CircuitOpenError):
            client.score("The bed is in the", [" bedroom."])
        assert len(server.requests) == 3  # nothing reached the server while open
        clock.now = 60.0
        assert client.chat_json(MESSAGES, SCHEMA) == {"state": "CS"}
        assert client.breaker.state == "closed"
    refused = [c for c in client.calls if c.error is not None and "circuit open" in c.error]
    assert len(refused) == 2
    assert all(not c.ok and c.prompt_tokens == 0 and c.latency_s == 0.0 for c in refused)


def test_a_hung_server_costs_one_calls_retries_then_fails_fast() -> None:
    with FakeOpenAIServer(default=Reply.hang()) as server:
        client = client_for(server.base_url, timeout_s=0.3, max_retries=1, breaker_failures=2)
        with pytest.raises(LLMError, match="timed out"):
            client.chat_json(MESSAGES, SCHEMA)
        for _ in range(5):
            with pytest.raises(CircuitOpenError):
                client.chat(MESSAGES)
        assert len(server.chat_requests) == 2


def test_refused_connections_are_failures_with_zero_tokens(closed_port_url: str) -> None:
    client = client_for(closed_port_url, max_retries=2, breaker_failures=3)
    for _ in range(3):
        with pytest.raises(LLMError):
            client.chat_json(MESSAGES, SCHEMA)
    summary = client.log.summary()
    assert summary["calls"] == 5 and summary["failures"] == 5  # 3 attempts + 2 refused
    assert summary["prompt_tokens"] == 0 and summary["completion_tokens"] == 0


def test_the_vlm_has_the_same_breaker(closed_port_url: str) -> None:
    inner = client_for(closed_port_url, max_retries=1, breaker_failures=2)
    vlm = VLMClient(inner)
    rgb = np.zeros((8, 8, 3), dtype=np.uint8)
    assert vlm.room_type(rgb, ["kitchen", "bedroom"]) is None
    assert vlm.relation(rgb, 1, 2) is None
    assert vlm.same_instance(rgb, 1, 2) is None
    assert vlm.failures == 3
    errors = [c.error or "" for c in vlm.calls]
    assert len(errors) == 4 and sum("circuit open" in e for e in errors) == 2


# --------------------------------------------------------------------------- 4. size caps


@pytest.mark.parametrize("declare_length", [True, False])
def test_a_50_mb_answer_is_cut_off_not_read_logged_or_resent(
    tmp_path: Path, declare_length: bool
) -> None:
    size = 50_000_000
    log_path = tmp_path / "calls.jsonl"
    with FakeOpenAIServer(default=Reply.huge(size, declare_length=declare_length)) as server:
        client = client_for(server.base_url, max_retries=1, log_path=log_path)
        with pytest.raises(LLMError, match="max_answer_bytes"):
            client.chat_json(MESSAGES, SCHEMA)
        sent = list(server.sent_bytes)
        requests = server.chat_requests
    assert len(requests) == 2
    assert all(s < size // 2 for s in sent)  # the client stopped reading
    assert log_path.stat().st_size < 20_000
    second = requests[1].body
    assert second is not None and len(json.dumps(second)) < 5_000  # nothing huge re-sent


def test_max_answer_bytes_is_configurable() -> None:
    with FakeOpenAIServer([Reply("y" * 5000), "small"]) as server:
        client = client_for(server.base_url, max_retries=0, max_answer_bytes=2048)
        with pytest.raises(LLMError, match="2048 bytes"):
            client.chat(MESSAGES)
        assert client.chat(MESSAGES) == "small"


def test_a_body_that_trickles_in_is_cut_off_after_the_timeout() -> None:
    with FakeOpenAIServer(default=Reply.trickle(GOOD, byte_delay_s=0.05)) as server:
        client = client_for(server.base_url, timeout_s=0.3, max_retries=0)
        with pytest.raises(LLMError, match="took over 0.3 s"):
            client.chat_json(MESSAGES, SCHEMA)


def test_long_texts_are_clipped_in_the_call_log_but_returned_whole(tmp_path: Path) -> None:
    long_answer = "z" * 300_000
    log_path = tmp_path / "calls.jsonl"
    with FakeOpenAIServer([long_answer]) as server:
        client = client_for(server.base_url, log_path=log_path)
        assert client.chat(MESSAGES) == long_answer
    call = client.calls[0]
    assert call.ok and len(call.answer) < MAX_LOGGED_CHARS + 100
    assert call.answer.endswith(f"...[cut: {300_000 - MAX_LOGGED_CHARS} more characters]")
    assert call.completion_tokens == 1  # the server's usage is kept
    record = json.loads(log_path.read_text(encoding="utf-8").splitlines()[0])
    assert record["answer"] == call.answer


def test_a_corrective_reask_quotes_the_bad_answer_cut() -> None:
    with FakeOpenAIServer(["not json " * 20_000, GOOD]) as server:
        client = client_for(server.base_url)
        assert client.chat_json(MESSAGES, SCHEMA) == {"state": "CS"}
        body = server.chat_requests[1].body
    assert body is not None
    quoted = [m["content"] for m in body["messages"] if m["role"] == "assistant"]
    assert len(quoted) == 1
    assert quoted[0] == clip_text("not json " * 20_000, REASK_QUOTE_CHARS)
    assert len(quoted[0]) < REASK_QUOTE_CHARS + 50


def test_clip_text_keeps_short_texts_and_marks_cut_ones() -> None:
    assert clip_text("abc", 3) == "abc"
    assert clip_text("abcdef", 3) == "abc...[cut: 3 more characters]"
    assert clip_text(clip_text("abcdef", 3), 3) == "abc...[cut: 3 more characters]"


def test_a_cut_call_copied_into_another_log_keeps_its_one_marker() -> None:
    first, second = CallLog(), CallLog()
    first.append(LLMCall("b", "m", "chat", {}, "p", "a" * 150_000, 1, 1, 0.0, True))
    second.extend(first.calls)
    answer = second.calls[0].answer
    assert answer == first.calls[0].answer
    assert answer.count("[cut:") == 1 and answer.endswith("[cut: 50000 more characters]")


# --------------------------------------------------------------------------- 5. secrets


@pytest.mark.parametrize("where", ["llm", "vlm"])
def test_credentials_in_base_url_are_refused_without_echoing_them(where: str) -> None:
    data = {"backend": "openai", "model": "m", "base_url": "http://user:s3cr3t@host:8000/v1"}
    with pytest.raises(LLMConfigError) as err:
        LLMConfig.from_mapping(data, where)
    assert str(err.value) == (
        f"{where}.base_url: credentials in the URL are not allowed; put the key in the "
        "variable named by api_key_env"
    )
    assert "s3cr3t" not in str(err.value)


def test_credentials_in_openai_base_url_env_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "k")
    monkeypatch.setenv("OPENAI_BASE_URL", "http://me:hunter2@127.0.0.1:9/v1")
    with pytest.raises(LLMConfigError, match="^OPENAI_BASE_URL: credentials") as err:
        OpenAIClient(LLMConfig(backend="openai", model="m"))
    assert "hunter2" not in str(err.value)


@pytest.mark.parametrize("name", ["HOME", "PATH", "USER", "sk_live_abcdef123456"])
def test_api_key_env_must_name_a_key_variable(name: str) -> None:
    with pytest.raises(LLMConfigError, match=r"^llm\.api_key_env: must name the variable") as e:
        LLMConfig.from_mapping({"api_key_env": name})
    assert name not in str(e.value)


@pytest.mark.parametrize("name", ["OPENAI_API_KEY", "VLLM_TOKEN", "my_api_key", "HF_TOKEN"])
def test_key_like_variable_names_are_accepted(name: str) -> None:
    assert LLMConfig.from_mapping({"api_key_env": name}).api_key_env == name


def test_urls_are_redacted_in_errors_log_lines_and_call_records(
    closed_port_url: str, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    log_path = tmp_path / "calls.jsonl"
    url = closed_port_url + "?api_key=SECRET123"
    client = client_for(url, max_retries=1, breaker_failures=2, log_path=log_path)
    assert "SECRET123" not in client.endpoint
    with caplog.at_level(logging.DEBUG), pytest.raises(LLMError) as err:
        client.chat(MESSAGES)
    assert "SECRET123" not in str(err.value)
    assert caplog.records and not any("SECRET123" in r.getMessage() for r in caplog.records)
    assert "SECRET123" not in log_path.read_text(encoding="utf-8")


def test_the_call_log_redacts_what_any_client_appends(tmp_path: Path) -> None:
    log = CallLog(tmp_path / "log.jsonl")
    log.append(
        LLMCall(
            "b",
            "m",
            "chat",
            {"url": "http://u:pw@h/x?token=T0K"},
            "see http://u:pw@h/x",
            "ok",
            1,
            1,
            0.0,
            False,
            "failed at http://u:pw@h/x?token=T0K",
        )
    )
    text = (tmp_path / "log.jsonl").read_text(encoding="utf-8")
    assert "pw" not in text and "T0K" not in text and "http://***@h/x" in text


url_like = st.lists(
    st.sampled_from(["a", "Z", "1", "+", ".", "-", ":", "/", "://", " ", "'", "@", "?", "key="]),
    max_size=25,
).map("".join)


@settings(max_examples=300, deadline=None)
@given(text=url_like)
def test_redact_urls_finds_the_same_urls_as_redact_text(text: str) -> None:
    assert redact_urls(text) == redact_text(text)


def test_redact_urls_handles_long_model_texts() -> None:
    text = "z" * 100_000 + "://u:pw@h/x " + "y" * 100_000
    assert redact_urls(text) == "z" * 100_000 + "://***@h/x " + "y" * 100_000
