"""Agent specs: one typed, validated description per agent, and the one place that builds it.

A spec is a pydantic model (:class:`~cognav.core.config.Config`) keyed on ``agent``; it owns
the configs of its components — detector, map, planner, policy, prompts, ``llm``, ``vlm`` —
and knows how to build its agent (:meth:`AgentSpec.build`), whether it uses a language
model (:meth:`AgentSpec.models`), and what changes its episodes (:meth:`AgentSpec.fingerprint`).

The command line and suite files go through the same path: a mapping (``{"agent": "fbe",
"score_threshold": 0.9}``, a suite's variant, the CLI's flags, ``--set KEY=VALUE``) is
validated by :func:`spec_from_mapping`; an unknown key or a bad value is one
:class:`~cognav.core.config.ConfigError` line naming the dotted key.

Agents available (:data:`AGENT_SPECS`): ``cognav``, ``fbe``, ``oracle`` (privileged: it is
handed the world's ground truth) and ``random``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Self

from pydantic import Field, ValidationError, field_validator, model_validator

from cognav.core.config import Config, ConfigError, FieldProblem, one_line
from cognav.core.errors import CognavError, SpecError
from cognav.perception.remote import RemoteDetectorConfig
from cognav.perception.sim_detector import GTDetectorConfig, SimDetectorConfig
from cognav.reasoning.llm.config import LLMConfig
from cognav.reasoning.policy import PolicyConfig
from cognav.reasoning.prompts import PROMPT_ABLATIONS, STATES, PromptOptions

from .cognav_agent import CogNavConfig
from .fbe import FBEConfig

if TYPE_CHECKING:
    from cognav.perception.base import Detector
    from cognav.reasoning.llm.base import LLMClient
    from cognav.reasoning.policy import CognitivePolicy, Relatedness
    from cognav.sim.base import GroundTruth

    from .base import Agent

__all__ = [
    "AGENT_SPECS",
    "AgentSpec",
    "BuildContext",
    "CogNavSpec",
    "DetectorSpec",
    "GTDetectorSpec",
    "FBESpec",
    "OracleSpec",
    "RandomSpec",
    "RemoteSpec",
    "RemoteDetectorSpec",
    "SimDetectorSpec",
    "agent_names",
    "check_agent",
    "spec_from_mapping",
]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
#: LLM settings that do not change answers (left out of a fingerprint).
NON_SEMANTIC_LLM = (
    "log_path",
    "cache_path",
    "timeout_s",
    "max_retries",
    "backoff_s",
    "n_threads",
    "breaker_failures",
    "breaker_cooldown_s",
    "max_answer_bytes",
)
#: Spec fields that say how a row is run or named, not what its agent does.
_ROW_FIELDS = frozenset({"name", "max_episodes", "save_traces"})


@dataclass(frozen=True)
class BuildContext:
    """What an agent is built from besides its spec: the run's ``seed`` and, where the world
    has it, its :class:`~cognav.sim.base.GroundTruth` (for the simulated detector and for
    privileged agents; None for a robot or any world without it)."""

    seed: int = 0
    truth: GroundTruth | None = None


# ---------------------------------------------------------------------------- detectors


class SimDetectorSpec(SimDetectorConfig):
    """The simulated detector (``kind: sim``): reads the world's instance buffer through the
    calibrated noise model of :class:`~cognav.perception.sim_detector.SimDetectorConfig`."""

    kind: Literal["sim"] = "sim"

    def build(self, ctx: BuildContext, where: str = "detector") -> Detector:
        """The detector for one episode's world."""
        from cognav.perception.sim_detector import SimDetector

        if ctx.truth is None:
            raise CognavError(
                f"{where}.kind: the simulated detector needs a world with ground truth "
                "(the embedded simulator); this world has none"
            )
        config = SimDetectorConfig.model_construct(
            **{k: getattr(self, k) for k in SimDetectorConfig.model_fields}
        )
        return SimDetector.from_truth(ctx.truth, config, seed=ctx.seed)


class GTDetectorSpec(GTDetectorConfig):
    """Perfect labels for ablations (``kind: gt``,
    :class:`~cognav.perception.sim_detector.GTDetector`): the same visibility rule
    (``min_area_px``), no misses above it, no confusions, no false positives."""

    kind: Literal["gt"] = "gt"

    def build(self, ctx: BuildContext, where: str = "detector") -> Detector:
        """The detector for one episode's world."""
        from cognav.perception.sim_detector import GTDetector

        if ctx.truth is None:
            raise CognavError(
                f"{where}.kind: the gt detector needs a world with ground truth "
                "(the embedded simulator); this world has none"
            )
        config = GTDetectorConfig.model_construct(
            **{k: getattr(self, k) for k in GTDetectorConfig.model_fields}
        )
        return GTDetector.from_truth(ctx.truth, config)


class RemoteDetectorSpec(RemoteDetectorConfig):
    """A segmentation server over HTTP (``kind: remote``,
    :class:`~cognav.perception.remote.RemoteDetector`; wire format in docs/perception.md):
    needs no ground truth, so it works in any world. A dead server is a logged empty frame."""

    kind: Literal["remote"] = "remote"

    def build(self, ctx: BuildContext, where: str = "detector") -> Detector:
        """The client for one episode (its circuit breaker is per detector)."""
        from cognav.perception.remote import RemoteDetector

        config = RemoteDetectorConfig.model_construct(
            **{k: getattr(self, k) for k in RemoteDetectorConfig.model_fields}
        )
        return RemoteDetector(config)


#: Detector kinds, by the value of their ``kind`` field.
DETECTOR_KINDS: dict[str, type[SimDetectorSpec | GTDetectorSpec | RemoteDetectorSpec]] = {
    "sim": SimDetectorSpec,
    "gt": GTDetectorSpec,
    "remote": RemoteDetectorSpec,
}

#: The ``detector`` field of agent specs: one of :data:`DETECTOR_KINDS`, keyed on ``kind``.
DetectorSpec = SimDetectorSpec | GTDetectorSpec | RemoteDetectorSpec


def detector_spec(value: Any) -> Any:
    """A ``detector`` value validated by the spec its ``kind`` names (``sim`` when it names
    none); specs pass through. Used as the ``detector`` fields' before-validator.

    Raises:
        FieldProblem: an unknown kind (``.kind``), or the first problem inside the
        detector's own fields (``.p_max``, ...), so the message names ``detector.<field>``.
    """
    if isinstance(value, SimDetectorSpec | GTDetectorSpec | RemoteDetectorSpec):
        return value
    if not isinstance(value, Mapping):
        raise FieldProblem("", f"must be a mapping with a 'kind' (got {value!r})")
    kind = value.get("kind", "sim")
    if not isinstance(kind, str) or kind not in DETECTOR_KINDS:
        raise FieldProblem(
            ".kind", f"unknown detector kind {kind!r}; use one of {', '.join(DETECTOR_KINDS)}"
        )
    cls = DETECTOR_KINDS[kind]
    try:
        return cls.model_validate(dict(value))
    except ValidationError as exc:
        path, _, problem = one_line(exc, "", model=cls).partition(": ")
        if exc.errors(include_url=False)[0]["type"] == "extra_forbidden":
            problem += f" for a detector of kind {kind!r}"
        subpath = "" if path == "config" else ("" if path[:1] == "[" else ".") + path
        raise FieldProblem(subpath, problem or "invalid value") from None


# -------------------------------------------------------------------------------- base


class AgentSpec(Config, ABC):
    """Fields every agent spec has: ``name`` (the row's name; default the agent's),
    ``max_episodes`` (this row runs only the first N episodes of a suite) and ``save_traces``
    (write ``trace.json`` per episode; None: the agent's default)."""

    _section: ClassVar[str] = "agent"
    #: Handed the world's ground truth (only the oracle).
    privileged: ClassVar[bool] = False
    #: One line for ``--help`` and errors.
    description: ClassVar[str] = ""
    #: Whether episodes get a trace.json unless the suite says otherwise.
    traces_by_default: ClassVar[bool] = False

    agent: str
    name: str | None = None
    max_episodes: int | None = Field(default=None, ge=1)
    save_traces: bool | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str | None) -> str | None:
        if v is not None and not _NAME.match(v):
            raise ValueError(
                "must start with a letter or digit and hold only letters, digits and . _ + -"
            )
        return v

    @property
    def label(self) -> str:
        """The row's name (the agent's name when none was given)."""
        return self.name or self.agent

    def models(self) -> dict[str, LLMConfig]:
        """The language/vision models this spec will call, by field (``llm``, ``vlm``)."""
        return {}

    @property
    def uses_llm(self) -> bool:
        """Whether building or running the agent calls a language or vision model."""
        return bool(self.models())

    def check_setup(self, where: str = "") -> None:
        """Check, before any episode, that every model this spec calls can work on this
        machine (:func:`~cognav.reasoning.llm.preflight.check_llm_setup`; no server is
        contacted). ``where`` prefixes the sections in messages (``"variants[1]."``).

        Raises:
            LLMConfigError: one line naming the section and field.
        """
        from cognav.reasoning.llm.preflight import check_llm_setup

        for key, cfg in self.models().items():
            check_llm_setup(cfg, where=f"{where}{key}")

    @property
    def engine(self) -> str | None:
        """The decision engine (``evidence`` | ``llm``) of agents that have one."""
        return None

    def describe(self) -> dict[str, Any]:
        """What a report shows of this agent, by key: ``engine`` (None without one),
        ``scorer``, ``states`` (enabled cognitive states, None for agents without a state
        machine), ``prompt_ablation`` (None for agents without prompts) and ``models``
        (field -> JSON-safe LLM/VLM settings of the models it calls)."""
        return {
            "engine": self.engine,
            "scorer": None,
            "states": None,
            "prompt_ablation": None,
            "models": {k: c.model_dump(mode="json") for k, c in self.models().items()},
        }

    def with_models(self, models: Mapping[str, LLMConfig]) -> Self:
        """A copy whose model fields are replaced (``--replay`` swaps in replay clients)."""
        return self.replace(**dict(models)) if models else self

    def semantics(self) -> dict[str, Any]:
        """Everything that changes this agent's episodes, as JSON-safe data."""
        data = self.model_dump(mode="json", exclude=set(_ROW_FIELDS))
        for key in ("llm", "vlm"):
            data.pop(key, None)
        for key, cfg in self.models().items():
            dump = cfg.model_dump(mode="json")
            data[key] = {k: v for k, v in dump.items() if k not in NON_SEMANTIC_LLM}
        return data

    def fingerprint(self, **context: Any) -> str:
        """A short hash of :meth:`semantics` plus ``context`` (simulator settings, seed)."""
        blob = json.dumps({**self.semantics(), **context}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    @abstractmethod
    def build(self, ctx: BuildContext) -> Agent:
        """The agent this spec describes, for one world."""


# ------------------------------------------------------------------------------ agents


class RandomSpec(AgentSpec):
    """Uniformly random moves; never stops early."""

    description: ClassVar[str] = "uniformly random moves; never stops early"
    agent: Literal["random"] = "random"

    def build(self, ctx: BuildContext) -> Agent:
        from .random_agent import RandomAgent

        return RandomAgent(seed=ctx.seed)


class OracleSpec(AgentSpec):
    """The privileged shortest-path follower (validates the world)."""

    description: ClassVar[str] = "privileged shortest-path follower (validates the world)"
    privileged: ClassVar[bool] = True
    agent: Literal["oracle"] = "oracle"

    def build(self, ctx: BuildContext) -> Agent:
        from .oracle import OracleAgent

        if ctx.truth is None:
            raise CognavError("agent oracle: needs a world with ground truth (the simulator)")
        return OracleAgent(ctx.truth)


class FBESpec(AgentSpec, FBEConfig):
    """Frontier exploration that approaches the first target detection scoring at least
    ``score_threshold`` and stops (every :class:`~cognav.agents.fbe.FBEConfig` field, plus
    ``detector``)."""

    _section: ClassVar[str] = "fbe"
    description: ClassVar[str] = "frontier exploration, approach the first detection, stop"
    agent: Literal["fbe"] = "fbe"
    detector: DetectorSpec = Field(default_factory=SimDetectorSpec)

    _detector = field_validator("detector", mode="before")(detector_spec)

    def build(self, ctx: BuildContext) -> Agent:
        from .fbe import FBEAgent

        config = FBEConfig.model_construct(**{k: getattr(self, k) for k in FBEConfig.model_fields})
        return FBEAgent(self.detector.build(ctx), config, seed=ctx.seed)


#: Commonsense scorers of the CogNav policy.
Scorer = Literal["embedded", "prior", "llm"]


class CogNavSpec(AgentSpec, CogNavConfig):
    """CogNav: cognitive map + five-state policy (every
    :class:`~cognav.agents.cognav_agent.CogNavConfig` field — ``map``, ``planner``, … — plus
    ``detector``, ``policy``, ``prompts``, ``scorer``, ``llm`` and ``vlm``).

    Shortcuts, folded into ``policy`` when the spec is validated: ``engine`` (``evidence`` |
    ``llm``), ``states`` (a subset of BS CS OT CV TC, BS required) and ``decide_every``.
    ``prompt_ablation`` names one of the paper's prompt ablations. ``llm``: the model the
    ``llm`` engine and the ``llm`` scorer call (default: the embedded Gemma 3 270M through
    llama.cpp); ``vlm``: an OpenAI-compatible vision model for the scene graph's Set-of-Mark
    queries (None: geometric defaults).
    """

    _section: ClassVar[str] = "cognav"
    description: ClassVar[str] = "CogNav: cognitive map + five-state policy"
    traces_by_default: ClassVar[bool] = True
    agent: Literal["cognav"] = "cognav"
    detector: DetectorSpec = Field(default_factory=SimDetectorSpec)

    _detector = field_validator("detector", mode="before")(detector_spec)
    scorer: Scorer = "embedded"
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    prompts: PromptOptions = Field(default_factory=PromptOptions)
    prompt_ablation: str | None = None
    llm: LLMConfig = Field(default_factory=LLMConfig)
    vlm: LLMConfig | None = None

    @model_validator(mode="before")
    @classmethod
    def _fold_shortcuts(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        out = dict(data)
        moved = {}
        if "engine" in out:
            engine = out.pop("engine")
            if engine not in ("evidence", "llm"):
                raise FieldProblem(".engine", f"must be 'evidence' or 'llm' (got {engine!r})")
            moved["engine"] = engine
        if "states" in out:
            states = out.pop("states")
            if states is not None:
                try:
                    moved["enabled_states"] = _states(states)
                except ValueError as exc:
                    raise FieldProblem(".states", str(exc)) from None
        if "decide_every" in out:
            every = out.pop("decide_every")
            if every is not None:
                if isinstance(every, bool) or not isinstance(every, int) or every < 1:
                    raise FieldProblem(".decide_every", f"must be an integer >= 1 (got {every!r})")
                moved["decide_every"] = every
        if moved:
            policy = out.get("policy")
            if policy is None or isinstance(policy, Mapping):
                out["policy"] = {**(policy or {}), **moved}
            else:  # a PolicyConfig instance
                out["policy"] = {**dict(policy), **moved}
        return out

    @field_validator("prompt_ablation")
    @classmethod
    def _ablation(cls, v: str | None) -> str | None:
        if v is not None and v not in PROMPT_ABLATIONS:
            raise ValueError(f"unknown prompt ablation {v!r}; use one of {list(PROMPT_ABLATIONS)}")
        return v

    @field_validator("llm", mode="before")
    @classmethod
    def _llm(cls, v: Any) -> Any:
        return {} if v is None else v

    @field_validator("vlm", mode="before")
    @classmethod
    def _vlm(cls, v: Any) -> Any:
        if v is None or (isinstance(v, Mapping) and not v):
            return None
        if isinstance(v, Mapping):
            if v.get("backend", "openai") == "llamacpp":
                raise FieldProblem(
                    ".backend", "llamacpp takes no images; use an openai-compatible server"
                )
            return {"backend": "openai", **v}
        return v

    # ----------------------------------------------------------------- views
    @property
    def engine(self) -> str | None:
        return self.policy.engine

    def models(self) -> dict[str, LLMConfig]:
        out: dict[str, LLMConfig] = {}
        if self.policy.engine == "llm" or self.scorer == "llm":
            out["llm"] = self.llm
        if self.vlm is not None:
            out["vlm"] = self.vlm
        return out

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "scorer": self.scorer,
            "states": tuple(self.policy.enabled_states),
            "prompt_ablation": self.prompt_ablation or "full",
        }

    def prompt_options(self) -> PromptOptions:
        """The prompt options with ``prompt_ablation`` applied, counting a candidate's
        views as the policy does (``policy.view_separation_m``), showing frontier
        openings when Broad Search ranks by them (``policy.search.frontier_gain_m``), the
        area of pockets when it leaves them for last (``policy.search.pocket_m2``), the
        depth of candidates' footprints when confirmation asks for one
        (``policy.min_depth_m``) and each landmark's turn when the searches count turns
        (``policy.search.turn_m_per_rad``)."""
        opts = self.prompts
        if self.prompt_ablation is not None:
            opts = PromptOptions.ablation(self.prompt_ablation, opts)
        return opts.model_copy(
            update={
                "view_separation_m": self.policy.view_separation_m,
                "frontier_opening": opts.frontier_opening or self.policy.search.frontier_gain_m > 0,
                "frontier_unknown": opts.frontier_unknown or self.policy.search.pocket_m2 > 0,
                "footprint_depth": opts.footprint_depth
                or any(v > 0 for v in self.policy.min_depth_m.values()),
                "turn": opts.turn or self.policy.search.turn_m_per_rad > 0,
                "blank_score": self.policy.search.glimpse_score,
            }
        )

    def semantics(self) -> dict[str, Any]:
        from cognav.reasoning.policy import SearchConfig

        data = super().semantics()
        data["prompts"] = self.prompt_options().model_dump(mode="json")
        data.pop("prompt_ablation", None)
        policy = data.get("policy")
        # the search refinements, all off, change nothing: fingerprints stay as they were
        if isinstance(policy, dict) and policy.get("search") == SearchConfig().model_dump(
            mode="json"
        ):
            del policy["search"]
        return data

    def build(self, ctx: BuildContext) -> Agent:
        from cognav.mapping.cognitive_map import CognitiveMap

        from .cognav_agent import CogNavAgent

        refiner = _refiner(self.vlm) if self.vlm is not None else None
        fields = {k: getattr(self, k) for k in CogNavConfig.model_fields}
        if self.policy.search.pocket_m2 > 0:  # Broad Search reads the unknown beyond frontiers
            fields["map"] = self.map.model_copy(update={"frontier_pockets": True})
        config = CogNavConfig.model_construct(**fields)
        return CogNavAgent(
            self.detector.build(ctx),
            self._policy_object(),
            config=config,
            seed=ctx.seed,
            cognitive_map=CognitiveMap(config.map, refiner=refiner) if refiner else None,
            refiner=refiner,
        )

    def _policy_object(self) -> CognitivePolicy:
        from cognav.reasoning.policy import CognitivePolicy
        from cognav.reasoning.prompts import PromptBuilder

        scorer = _scorer(self.scorer, self.llm if self.scorer == "llm" else None)
        if self.policy.engine != "llm":
            return CognitivePolicy(self.policy, scorer=scorer)
        return CognitivePolicy(
            self.policy,
            scorer=scorer,
            client=shared_client(self.llm),
            prompts=PromptBuilder(self.prompt_options()),
        )


class RemoteSpec(AgentSpec):
    """An agent served over HTTP by ``cognav serve`` (``--agent remote:URL``): ``url`` the
    server's root, ``timeout_s`` per request, ``send_instances`` whether the world's
    instance table and buffers go along (simulated perception, when the world has them).
    The token comes from ``COGNAV_TOKEN``. See :mod:`cognav.serve.client`."""

    _section: ClassVar[str] = "remote"
    description: ClassVar[str] = "an agent served by `cognav serve` over HTTP (remote:URL)"
    agent: Literal["remote"] = "remote"
    url: str
    timeout_s: float = Field(default=30.0, gt=0.0, le=600.0)
    send_instances: bool = True

    @field_validator("url")
    @classmethod
    def _url(cls, v: str) -> str:
        from cognav.serve.protocol import check_server_url

        return check_server_url(v)

    def check_setup(self, where: str = "") -> None:
        """The token is set and the server answers ``GET /health`` (one request)."""
        import os

        from cognav.serve.client import ServerClient

        ServerClient(self.url, os.environ.get("COGNAV_TOKEN"), self.timeout_s).health()

    def build(self, ctx: BuildContext) -> Agent:
        import os

        from cognav.serve.client import RemoteAgent

        return RemoteAgent(
            self.url,
            os.environ.get("COGNAV_TOKEN"),
            timeout_s=self.timeout_s,
            truth=ctx.truth if self.send_instances else None,
            seed=ctx.seed,
        )


# ---------------------------------------------------------------- shared clients, scorers


@functools.lru_cache(maxsize=8)
def shared_client(config: LLMConfig) -> LLMClient:
    """The client for ``config``, built once per process and shared by every agent (a run
    over many scenes loads a local model once and keeps one call log)."""
    from cognav.reasoning.llm import make_client

    return make_client(config)


@functools.lru_cache(maxsize=8)
def _scorer(kind: str, llm: LLMConfig | None) -> Relatedness:
    from cognav.reasoning.commonsense import CommonsenseScorer, PriorScorer
    from cognav.reasoning.knowledge import embedded_scorer, offline_scorer

    if kind == "prior":
        return PriorScorer()
    if kind == "llm" and llm is not None:
        # A failing server (down, circuit open, no log-probs) is logged once and its
        # queries answered by the shipped table / the prior: the episode goes on.
        return CommonsenseScorer(shared_client(llm), fallback=offline_scorer())
    return embedded_scorer()


def _refiner(vlm: LLMConfig) -> Any:
    from cognav.reasoning.vlm import VLMClient, VLMGraphRefiner

    return VLMGraphRefiner(VLMClient(shared_client(vlm)))


# ---------------------------------------------------------------------------- helpers


def _states(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [s for s in value.split(",") if s.strip()]
    if not isinstance(value, list | tuple):
        raise ValueError(f"expected a list of states, got {value!r}")
    out = tuple(str(s).strip().upper() for s in value)
    bad = [s for s in out if s not in STATES]
    if bad:
        raise ValueError(f"unknown state(s) {bad}; use a subset of {list(STATES)}")
    if "BS" not in out:
        raise ValueError("Broad Search (BS) is always needed")
    return out


# ---------------------------------------------------------------------------- the union

#: Every agent spec, by agent name.
AGENT_SPECS: dict[str, type[AgentSpec]] = {
    "cognav": CogNavSpec,
    "fbe": FBESpec,
    "oracle": OracleSpec,
    "random": RandomSpec,
    "remote": RemoteSpec,
}


def agent_names() -> list[str]:
    """Names of the available agents, sorted."""
    return sorted(AGENT_SPECS)


def check_agent(name: str) -> None:
    """Raise SpecError for an unknown agent name."""
    if name not in AGENT_SPECS:
        raise SpecError(f"unknown agent {name!r}; available: {', '.join(agent_names())}")


def spec_from_mapping(data: Mapping[str, Any], where: str = "") -> AgentSpec:
    """Validate a variant mapping (``agent`` plus that agent's fields) into its spec.

    ``where``: the prefix of error paths (e.g. ``"suite.yaml: variants[1]"``).

    Raises:
        SpecError: no or an unknown ``agent``.
        ConfigError: one line naming the dotted key, for any other bad key or value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or 'variant'}: must be a mapping (got {data!r})")
    name = data.get("agent")
    prefix = f"{where}." if where else ""
    if not isinstance(name, str) or name not in AGENT_SPECS:
        raise SpecError(
            f"{prefix}agent: {'missing' if name is None else f'unknown agent {name!r}'}; "
            f"available: {', '.join(agent_names())}"
        )
    kind = AGENT_SPECS[name]
    try:
        return kind.model_validate(dict(data))
    except ValidationError as exc:
        raise ConfigError(one_line(exc, where, model=kind)) from None
