"""LLM clients behind one protocol, and the factory that builds one from its config.

Backends (``LLMConfig.backend``):

* ``openai`` -- :class:`~cognav.reasoning.llm.openai_client.OpenAIClient`, any
  OpenAI-compatible HTTP server;
* ``llamacpp`` -- ``cognav.reasoning.llm.llamacpp_client.LlamaCppClient``, a local GGUF
  (needs the ``[local-llm]`` extra);
* ``replay`` -- :class:`~cognav.reasoning.llm.replay.ReplayClient`, recorded answers only.

With ``cache_path`` set, a live backend is wrapped in a
:class:`~cognav.reasoning.llm.replay.RecordingClient` that records every answer there.
"""

from __future__ import annotations

import importlib
from typing import Any, cast

from cognav.core.errors import CognavError
from cognav.reasoning.llm.base import CallLog, LLMCall, LLMClient, LLMError, render_messages
from cognav.reasoning.llm.config import LLMConfig, LLMConfigError
from cognav.reasoning.llm.replay import RecordingClient, ReplayCache, ReplayClient

__all__ = [
    "CallLog",
    "LLMCall",
    "LLMClient",
    "LLMConfig",
    "LLMConfigError",
    "LLMError",
    "RecordingClient",
    "ReplayCache",
    "ReplayClient",
    "make_client",
    "render_messages",
]

_LOCAL_LLM_HINT = "llamacpp backend needs the [local-llm] extra: pip install 'cognav[local-llm]'"


def _live_client(config: LLMConfig) -> LLMClient:
    if config.backend == "openai":
        from cognav.reasoning.llm.openai_client import OpenAIClient

        return OpenAIClient(config)
    try:
        module = importlib.import_module("cognav.reasoning.llm.llamacpp_client")
        factory: Any = module.LlamaCppClient
    except (ImportError, AttributeError) as exc:
        raise CognavError(_LOCAL_LLM_HINT) from exc
    return cast(LLMClient, factory(config))


def make_client(config: LLMConfig) -> LLMClient:
    """The client ``config`` describes (see the module docstring).

    ``openai`` -> OpenAIClient; ``llamacpp`` -> LlamaCppClient (imported lazily; a missing
    extra is a CognavError naming it); ``replay`` -> ReplayClient over ``cache_path``
    (``replay_backend`` None: the one backend recorded for ``model``). A live backend with
    ``cache_path`` is wrapped in a RecordingClient; then the wrapper's log (not the inner
    client's) writes ``log_path``, so each call is written once.

    Raises:
        CognavError: a backend that cannot be built (missing extra, API key, cache file).
    """
    if config.backend == "replay":
        assert config.cache_path is not None  # checked by LLMConfig
        cache = ReplayCache(config.cache_path)
        if not len(cache):
            raise CognavError(
                f"{config.cache_path}: the replay cache is empty or missing "
                "(record it first with a live backend and llm.cache_path set)"
            )
        return ReplayClient(
            cache,
            config.replay_backend,
            config.model,
            seed=config.seed,
            log=CallLog(config.log_path),
        )
    if config.cache_path is None:
        return _live_client(config)
    inner = _live_client(config.model_copy(update={"log_path": None}))
    return RecordingClient(
        inner, ReplayCache(config.cache_path), seed=config.seed, log=CallLog(config.log_path)
    )
