"""Record and replay: a run re-executes offline with the same answers and decisions."""

from __future__ import annotations

import json
import logging
import threading
from pathlib import Path
from typing import Any

import pytest

from cognav.core.errors import InputFileError
from cognav.reasoning.llm import LLMConfig, LLMError, make_client
from cognav.reasoning.llm.base import LLMClient
from cognav.reasoning.llm.openai_client import OpenAIClient
from cognav.reasoning.llm.replay import (
    CacheEntry,
    RecordingClient,
    ReplayCache,
    ReplayClient,
    cache_key,
)
from cognav.testing.fake_openai_server import FakeOpenAIServer, Reply

SCHEMA: dict[str, Any] = {
    "title": "transition",
    "type": "object",
    "properties": {
        "state": {"type": "string", "enum": ["BS", "CS", "OT", "CV"]},
        "landmark": {"type": "integer"},
    },
    "required": ["state", "landmark"],
}


pytestmark = pytest.mark.usefixtures("no_proxy")


def live_config(server: FakeOpenAIServer, **overrides: Any) -> LLMConfig:
    settings: dict[str, Any] = {
        "backend": "openai",
        "model": "fake-model",
        "base_url": server.base_url,
        "max_retries": 1,
        "backoff_s": 0.01,
        "seed": 3,
    }
    settings.update(overrides)
    return LLMConfig(**settings)


def scripted(request: dict[str, Any]) -> str:
    """A deterministic 'model' whose answer depends on the prompt it gets."""
    text = json.dumps(request["messages"])
    step = text.count("step")
    states = ["BS", "CS", "OT", "CV"]
    return json.dumps({"state": states[(len(text) + step) % 4], "landmark": len(text) % 7})


def run_episode(client: LLMClient, steps: int = 6) -> list[tuple[str, int, float]]:
    """A toy decision loop: each prompt depends on the previous decisions."""
    history: list[str] = []
    decisions: list[tuple[str, int, float]] = []
    for t in range(steps):
        prompt = f"step {t}; history: {', '.join(history) or 'none'}; choose a state."
        answer = client.chat_json([{"role": "user", "content": prompt}], SCHEMA)
        scores = client.score(
            f"After {answer['state']} the chair is in the", [" kitchen", " bedroom"]
        )
        decisions.append((answer["state"], answer["landmark"], scores[0] - scores[1]))
        history.append(f"{answer['state']}@{answer['landmark']}")
    return decisions


def test_record_then_replay_offline_is_bit_for_bit(tmp_path: Path) -> None:
    cache_path = tmp_path / "run.jsonl"
    with FakeOpenAIServer(scripted) as server:
        recorder = make_client(live_config(server, cache_path=cache_path))
        assert isinstance(recorder, RecordingClient)
        live = run_episode(recorder)
        chat = recorder.chat([{"role": "user", "content": "say hi"}], max_tokens=8)
        n_live_requests = len(server.requests)
        # A second live run with the same cache is served from it: no new request.
        again = make_client(live_config(server, cache_path=cache_path))
        assert run_episode(again) == live
        assert len(server.requests) == n_live_requests
        assert all(c.cached for c in again.calls)
    # The server is gone: replay answers everything from the file alone.
    replay = make_client(
        LLMConfig(backend="replay", model="fake-model", cache_path=cache_path, seed=3)
    )
    assert isinstance(replay, ReplayClient)
    assert run_episode(replay) == live
    assert replay.chat([{"role": "user", "content": "say hi"}], max_tokens=8) == chat
    assert all(c.cached and c.ok and c.backend == "replay" for c in replay.calls)
    recorded_tokens = sum(c.prompt_tokens for c in recorder.calls if c.ok)
    assert sum(c.prompt_tokens for c in replay.calls) == recorded_tokens


def test_replay_miss_names_the_cache_file_and_the_prompt(tmp_path: Path) -> None:
    cache = ReplayCache(tmp_path / "c.jsonl")
    cache.put(CacheEntry("k" * 64, "openai", "m", "chat", "x", "y", 1, 1))
    client = ReplayClient(cache, None, "m")
    with pytest.raises(LLMError) as info:
        client.chat_json([{"role": "user", "content": "Where is the sofa?"}], SCHEMA)
    message = str(info.value)
    assert str(tmp_path / "c.jsonl") in message
    assert "Where is the sofa?" in message
    assert client.calls[-1].ok is False
    with pytest.raises(LLMError, match="no recorded score answer"):
        client.score("p", [" a"])


def test_replay_needs_the_recorded_backend_when_ambiguous(tmp_path: Path) -> None:
    cache = ReplayCache(tmp_path / "c.jsonl")
    cache.put(CacheEntry("a" * 64, "openai", "m", "chat", "x", "y", 1, 1))
    cache.put(CacheEntry("b" * 64, "llamacpp", "m", "chat", "x", "y", 1, 1))
    with pytest.raises(LLMError, match="replay_backend"):
        ReplayClient(cache, None, "m")
    assert ReplayClient(cache, "openai", "m").key_backend == "openai"


def test_keys_depend_on_every_part() -> None:
    base = cache_key("openai", "m", "json", {"temperature": 0.0}, "prompt")
    assert base == cache_key("openai", "m", "json", {"temperature": 0.0}, "prompt")
    assert len(base) == 64
    others = [
        cache_key("llamacpp", "m", "json", {"temperature": 0.0}, "prompt"),
        cache_key("openai", "m2", "json", {"temperature": 0.0}, "prompt"),
        cache_key("openai", "m", "chat", {"temperature": 0.0}, "prompt"),
        cache_key("openai", "m", "json", {"temperature": 0.5}, "prompt"),
        cache_key("openai", "m", "json", {"temperature": 0.0}, "prompt!"),
    ]
    assert base not in others and len(set(others)) == len(others)


def test_a_different_schema_or_temperature_misses(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    with FakeOpenAIServer(default='{"state": "BS", "landmark": 1}') as server:
        recorder = make_client(live_config(server, cache_path=path))
        recorder.chat_json([{"role": "user", "content": "q"}], SCHEMA)
    replay = ReplayClient(ReplayCache(path), "openai", "fake-model", seed=3)
    assert replay.chat_json([{"role": "user", "content": "q"}], SCHEMA) == {
        "state": "BS",
        "landmark": 1,
    }
    with pytest.raises(LLMError):
        replay.chat_json([{"role": "user", "content": "q"}], SCHEMA, temperature=0.9)
    with pytest.raises(LLMError):
        replay.chat_json([{"role": "user", "content": "q"}], {**SCHEMA, "title": "other"})


def test_failed_live_calls_are_not_recorded(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    with FakeOpenAIServer(default=Reply(status=500)) as server:
        recorder = make_client(live_config(server, cache_path=path))
        with pytest.raises(LLMError):
            recorder.chat([{"role": "user", "content": "q"}])
    assert not path.exists() or path.read_text() == ""
    assert [c.ok for c in recorder.calls] == [False, False]  # the inner attempts, copied


def test_torn_last_line_is_skipped_with_a_warning_and_appends_still_work(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "c.jsonl"
    good = CacheEntry("a" * 64, "openai", "m", "chat", "p", "answer a", 3, 2)
    path.write_text(json.dumps(good.to_json()) + "\n" + '{"key": "bbbb", "ans')
    with caplog.at_level(logging.WARNING):
        cache = ReplayCache(path)
    assert len(cache) == 1 and cache.get("a" * 64) == good
    assert any("torn last line 2" in r.getMessage() for r in caplog.records)
    cache.put(CacheEntry("c" * 64, "openai", "m", "chat", "p", "answer c", 1, 1))
    reloaded = ReplayCache(path)
    assert [e.key for e in reloaded.entries()] == ["a" * 64, "c" * 64]


def test_duplicate_keys_are_tolerated_first_wins(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    first = CacheEntry("d" * 64, "openai", "m", "chat", "p", "first", 1, 1)
    second = CacheEntry("d" * 64, "openai", "m", "chat", "p", "second", 1, 1)
    path.write_text(json.dumps(first.to_json()) + "\n" + json.dumps(second.to_json()) + "\n")
    cache = ReplayCache(path)
    assert len(cache) == 1 and cache.get("d" * 64) == first


def test_concurrent_appends_from_many_writers_lose_nothing(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    writers = [ReplayCache(path) for _ in range(6)]

    def write(w: int) -> None:
        for i in range(25):
            key = cache_key("openai", "m", "chat", {"w": w}, f"prompt {i}")
            writers[w].put(CacheEntry(key, "openai", "m", "chat", "p", f"{w}:{i}", 1, 1))

    threads = [threading.Thread(target=write, args=(w,)) for w in range(len(writers))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    lines = path.read_text().splitlines()
    assert len(lines) == 150
    assert len(ReplayCache(path)) == 150


def test_a_file_that_is_no_cache_is_an_input_error(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    path.write_text("this is not\na replay cache\n")
    with pytest.raises(InputFileError, match="not a replay cache"):
        ReplayCache(path)
    bad_json = tmp_path / "c.json"
    bad_json.write_text("{broken")
    with pytest.raises(InputFileError, match="c.json: not JSON"):
        ReplayCache(bad_json)


def test_json_array_cache_files_work(tmp_path: Path) -> None:
    path = tmp_path / "cache.json"
    cache = ReplayCache(path)
    entry = CacheEntry("e" * 64, "openai", "m", "score", "p", "[-1.5, -2.0]", 4, 0)
    cache.put(entry)
    assert isinstance(json.loads(path.read_text()), list)
    client = ReplayClient(ReplayCache(path), "openai", "m")
    assert client.cache.get("e" * 64) == entry


def test_a_hand_edited_invalid_answer_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    messages = [{"role": "user", "content": "q"}]
    with FakeOpenAIServer(default='{"state": "OT", "landmark": 2}') as server:
        inner = OpenAIClient(live_config(server))
        RecordingClient(inner, ReplayCache(path), seed=3).chat_json(messages, SCHEMA)
    entry = json.loads(path.read_text())
    entry["answer"] = '{"state": "nowhere"}'
    path.write_text(json.dumps(entry) + "\n")
    replay = ReplayClient(ReplayCache(path), "openai", "fake-model", seed=3)
    with pytest.raises(LLMError, match="is not valid"):
        replay.chat_json(messages, SCHEMA)
