"""Build a :class:`~cognav.reasoning.policy.CognitivePolicy` from agent options.

Clients and scorers are built once per process and shared by every agent built here, so a
run over many scenes loads a local model once and keeps one call log.
"""

from __future__ import annotations

import functools
import logging
from typing import TYPE_CHECKING, Any

from cognav.core.errors import CognavError
from cognav.reasoning.policy import CognitivePolicy, PolicyConfig, Relatedness

if TYPE_CHECKING:
    from cognav.agents.registry import AgentOptions
    from cognav.reasoning.llm.base import LLMClient

log = logging.getLogger(__name__)

SCORERS = ("embedded", "prior", "llm")


def _freeze(d: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in d.items()))


@functools.lru_cache(maxsize=8)
def _client(frozen: tuple[tuple[str, Any], ...]) -> LLMClient:
    from cognav.reasoning.llm import make_client
    from cognav.reasoning.llm.config import LLMConfig

    return make_client(LLMConfig.from_mapping(dict(frozen)))


def llm_client(settings: dict[str, Any]) -> LLMClient:
    """The (shared) LLM client for these settings."""
    return _client(_freeze(settings))


@functools.lru_cache(maxsize=8)
def _scorer(kind: str, frozen: tuple[tuple[str, Any], ...]) -> Relatedness:
    from cognav.reasoning.commonsense import CommonsenseScorer, PriorScorer

    if kind == "prior":
        return PriorScorer()
    if kind == "llm":
        from cognav.reasoning.knowledge import offline_scorer

        # A failing server (down, circuit open, no log-probs) is logged once and its
        # queries answered by the shipped table / the prior: the episode goes on.
        return CommonsenseScorer(_client(frozen), fallback=offline_scorer())
    from cognav.reasoning.knowledge import embedded_scorer

    return embedded_scorer()


def build_policy(options: AgentOptions) -> CognitivePolicy:
    """The policy the options describe (engine, scorer, state subset, prompt options)."""
    from cognav.reasoning.prompts import PromptBuilder, PromptOptions

    if options.scorer not in SCORERS:
        raise CognavError(f"scorer: {options.scorer!r} is not one of {', '.join(SCORERS)}")
    try:
        cfg = PolicyConfig(engine=options.engine, **options.policy)  # type: ignore[arg-type]
    except TypeError as e:
        raise CognavError(f"policy: {e}") from None
    scorer = _scorer(options.scorer, _freeze(options.llm))
    if cfg.engine != "llm":
        return CognitivePolicy(cfg, scorer=scorer)
    prompt_opts = dict(options.prompts)
    ablation = prompt_opts.pop("ablation", None)
    try:
        popts = (
            PromptOptions.ablation(str(ablation), PromptOptions(**prompt_opts))
            if ablation
            else PromptOptions(**prompt_opts)
        )
    except TypeError as e:
        raise CognavError(f"prompts: {e}") from None
    return CognitivePolicy(
        cfg, scorer=scorer, client=llm_client(options.llm), prompts=PromptBuilder(popts)
    )


def build_refiner(settings: dict[str, Any]) -> Any:
    """A :class:`~cognav.reasoning.vlm.VLMGraphRefiner` over the (shared) client for these
    VLM settings (an OpenAI-compatible server that takes image messages)."""
    from cognav.reasoning.llm.config import LLMConfig
    from cognav.reasoning.vlm import VLMClient, VLMGraphRefiner

    if settings.get("backend", "openai") == "llamacpp":
        raise CognavError("vlm.backend: llamacpp takes no images; use an openai-compatible server")
    full = {"backend": "openai", **settings}
    LLMConfig.from_mapping(full, "vlm")  # a bad VLM setting is named as vlm.FIELD
    return VLMGraphRefiner(VLMClient(llm_client(full)))
