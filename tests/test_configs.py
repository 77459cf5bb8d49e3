"""Every variant of every suite in ``configs/`` builds an agent that reflects each field of
its spec, and ``--set`` overrides reach the built agent.

An agent is built from a suite's spec the way the runner builds it
(:meth:`~cognav.agents.specs.AgentSpec.build` with a world's ground truth); LLM rows are
built from :func:`~cognav.eval.suite.offline_suite` (answers replayed from ``configs/cache``,
no llama.cpp, no model). No episode runs and no request is made.

Each agent kind has one checker; the fields it checks are listed next to it, and a test
fails when a spec gains a field the checker does not know (so that a new field cannot be
forgotten on its way to the agent).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import pytest
import yaml

from cognav.agents.cognav_agent import CogNavAgent, CogNavConfig
from cognav.agents.fbe import FBEAgent, FBEConfig
from cognav.agents.oracle import OracleAgent
from cognav.agents.random_agent import RandomAgent
from cognav.agents.specs import (
    AgentSpec,
    BuildContext,
    CogNavSpec,
    FBESpec,
    GTDetectorSpec,
    OracleSpec,
    RandomSpec,
)
from cognav.core.types import Camera
from cognav.eval.suite import (
    SuiteConfig,
    apply_override,
    load_suite,
    offline_suite,
    suite_from_mapping,
)
from cognav.perception.sim_detector import GTDetector, SimDetector
from cognav.reasoning.commonsense import CommonsenseScorer, PriorScorer
from cognav.reasoning.llm.config import LLMConfig
from cognav.reasoning.llm.openai_client import OpenAIClient
from cognav.reasoning.llm.replay import ReplayClient
from cognav.reasoning.prompts import PromptBuilder, PromptOptions
from cognav.reasoning.vlm import VLMGraphRefiner
from cognav.scenes.procedural import generate_house
from cognav.sim.env import SimConfig, Simulator
from cognav.testing.fake_openai_server import FakeOpenAIServer

pytestmark = pytest.mark.usefixtures("no_proxy")

REPO = Path(__file__).resolve().parents[1]
SUITE_FILES = sorted((REPO / "configs").glob("*.yaml"))
SEED = 5
#: Fields of every spec that say how a row is run or named (checked by the suite and the
#: runner, not by the agent); ``agent`` is checked by the agent's type.
ROW_FIELDS = {"agent", "name", "max_episodes", "save_traces"}


@pytest.fixture(scope="module")
def world() -> Simulator:
    """A small world whose ground truth the simulated detector and the oracle are built on."""
    return Simulator(generate_house(3), SimConfig(camera=Camera(width=64, height=48)))


@pytest.fixture(autouse=True)
def _at_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)  # suites name their replay caches relative to the repository


@pytest.fixture
def server() -> Iterator[FakeOpenAIServer]:
    """An OpenAI-compatible server on localhost to point ``llm``/``vlm`` sections at (the
    clients are built, never called)."""
    with FakeOpenAIServer() as srv:
        yield srv


def build(spec: AgentSpec, world: Simulator) -> Any:
    return spec.build(BuildContext(SEED, world))


# ---------------------------------------------------------------------------- checkers


def _dump(config: Any, exclude: set[str] | None = None) -> dict[str, Any]:
    return dict(config.model_dump(mode="json", exclude=exclude))


def check_detector(agent: Any, spec: CogNavSpec | FBESpec) -> None:
    """The detector is the kind ``spec.detector`` names with every one of its fields; the
    simulated one also got the run's seed."""
    if isinstance(spec.detector, GTDetectorSpec):
        assert isinstance(agent.detector, GTDetector)
        assert _dump(agent.detector.config) == _dump(spec.detector, exclude={"kind"})
        return
    assert isinstance(agent.detector, SimDetector)
    assert _dump(agent.detector.config) == _dump(spec.detector, exclude={"kind"})
    assert agent.detector.seed == SEED


def check_client(client: Any, live: LLMConfig, built: LLMConfig) -> None:
    """``client`` is the one ``built`` describes; ``live`` is the suite's own section
    (``built`` is its offline replay, or ``live`` itself)."""
    if built.backend == "replay":
        assert isinstance(client, ReplayClient)
        assert client.key_backend == live.backend
        assert client.model == built.model and (not live.model or client.model == live.model)
        assert client.seed == live.seed
        assert live.cache_path is not None and client.cache.path == Path(live.cache_path)
    else:
        assert built == live
        assert isinstance(client, OpenAIClient)  # no cache_path in these sections
        assert client.config == live


#: CogNavSpec fields :func:`check_cognav` checks (beyond :data:`ROW_FIELDS`).
COGNAV_CHECKED = {
    "detector",
    "scorer",
    "policy",
    "prompts",
    "prompt_ablation",
    "llm",
    "vlm",
    *CogNavConfig.model_fields,
}


def check_cognav(agent: Any, spec: CogNavSpec, built: CogNavSpec, raw: Mapping[str, Any]) -> None:
    """``agent`` (built from ``built``: ``spec`` or its offline copy) reflects ``spec`` and
    the suite's raw variant mapping ``raw`` (the shortcuts as written)."""
    assert isinstance(agent, CogNavAgent)
    assert agent.seed == SEED
    check_detector(agent, spec)
    # config fields, and the components built from them
    # the map measures pockets when Broad Search reads them (policy.search.pocket_m2)
    pockets = spec.map.frontier_pockets or spec.policy.search.pocket_m2 > 0
    expected_map = spec.map.model_copy(update={"frontier_pockets": pockets})
    for field in CogNavConfig.model_fields:
        want = expected_map if field == "map" else getattr(spec, field)
        assert getattr(agent.config, field) == want, field
    assert agent.map.config == expected_map
    assert agent.map.occupancy.config == spec.map.occupancy
    assert agent.map.scene_graph.config == spec.map.relations
    assert agent.map.scene_graph.store.config == spec.map.instances
    assert agent.planner.config == spec.planner
    # the policy, with the shortcuts as the suite wrote them
    policy = agent.policy
    assert policy.config == spec.policy and policy.evidence.config == spec.policy
    assert policy.config.engine == raw.get("engine", "evidence")
    if raw.get("decide_every") is not None:
        assert policy.config.decide_every == raw["decide_every"]
    states = raw.get("states")
    if states is not None:
        written = states.split(",") if isinstance(states, str) else states
        assert list(policy.config.enabled_states) == [s.strip().upper() for s in written]
    # prompts (the llm engine's) with the ablation applied
    expected = spec.prompts
    if spec.prompt_ablation is not None:
        expected = PromptOptions.ablation(spec.prompt_ablation, spec.prompts)
    # and a candidate's views counted as the policy counts them
    # ... and frontier openings shown when Broad Search ranks by them, pockets when it
    # leaves them for last, footprint depths when confirmation asks for one, turns when the
    # searches count them, and looks counted without a detection as the policy's glimpse
    # score counts them
    search = spec.policy.search
    expected = expected.model_copy(
        update={
            "view_separation_m": spec.policy.view_separation_m,
            "frontier_opening": expected.frontier_opening or search.frontier_gain_m > 0,
            "frontier_unknown": expected.frontier_unknown or search.pocket_m2 > 0,
            "footprint_depth": expected.footprint_depth
            or any(v > 0 for v in spec.policy.min_depth_m.values()),
            "turn": expected.turn or search.turn_m_per_rad > 0,
            "blank_score": search.glimpse_score,
        }
    )
    assert spec.prompt_options() == expected
    if policy.config.engine == "llm":
        assert isinstance(policy.prompts, PromptBuilder)
        assert policy.prompts.options == expected
        check_client(policy.client, spec.llm, built.llm)
    else:
        assert policy.prompts is None and policy.client is None
    # the commonsense scorer
    scorer = policy.evidence.scorer
    if spec.scorer == "prior":
        assert isinstance(scorer, PriorScorer)
    elif spec.scorer == "llm":
        assert isinstance(scorer, CommonsenseScorer)
        check_client(scorer.client, spec.llm, built.llm)
        if policy.client is not None:
            assert scorer.client is policy.client  # one client (one call log) per model
    else:  # embedded: the shipped table
        assert isinstance(scorer, CommonsenseScorer | PriorScorer)
        assert not isinstance(getattr(scorer, "client", None), OpenAIClient | ReplayClient)
    # the models it calls, and the VLM refiner iff a vlm section is set
    uses_llm = policy.config.engine == "llm" or spec.scorer == "llm"
    models = {"llm"} if uses_llm else set()
    assert set(spec.models()) == models | ({"vlm"} if spec.vlm is not None else set())
    if spec.vlm is None:
        assert agent.refiner is None and agent.map.refiner is None
    else:
        assert built.vlm is not None
        assert isinstance(agent.refiner, VLMGraphRefiner)
        assert agent.map.refiner is agent.refiner
        assert agent.map.scene_graph.refiner is agent.refiner
        assert agent.map.scene_graph.store.judge is agent.refiner
        check_client(agent.refiner.vlm.client, spec.vlm, built.vlm)


#: FBESpec fields :func:`check_fbe` checks (beyond :data:`ROW_FIELDS`).
FBE_CHECKED = {"detector", *FBEConfig.model_fields}


def check_fbe(agent: Any, spec: FBESpec, raw: Mapping[str, Any]) -> None:
    assert isinstance(agent, FBEAgent)
    assert agent.seed == SEED
    check_detector(agent, spec)
    for field in FBEConfig.model_fields:
        assert getattr(agent.config, field) == getattr(spec, field), field
    if "score_threshold" in raw:
        assert agent.config.score_threshold == raw["score_threshold"]
    assert agent.map.config == spec.occupancy
    assert agent.planner.config == spec.planner


def check_agent(agent: Any, spec: AgentSpec, built: AgentSpec, raw: Mapping[str, Any]) -> None:
    """Dispatch on the spec's kind; every kind of agent a suite can hold has a checker."""
    if isinstance(spec, CogNavSpec):
        assert isinstance(built, CogNavSpec)
        check_cognav(agent, spec, built, raw)
    elif isinstance(spec, FBESpec):
        check_fbe(agent, spec, raw)
    elif isinstance(spec, RandomSpec):
        assert isinstance(agent, RandomAgent) and agent.seed == SEED
    elif isinstance(spec, OracleSpec):
        assert isinstance(agent, OracleAgent)
    else:  # pragma: no cover - a new agent kind
        pytest.fail(f"no checker for agent {spec.agent!r}: add one to tests/test_configs.py")


def check_suite(
    suite: SuiteConfig,
    raw_variants: list[Mapping[str, Any]],
    world: Simulator,
    offline: bool = True,
) -> int:
    """Build every variant (from its offline replay copy unless ``offline`` is False: live
    clients, never called) and check it; returns how many were checked."""
    built_suite = offline_suite(suite) if offline else suite
    assert len(suite.variants) == len(built_suite.variants) == len(raw_variants)
    for spec, built, raw in zip(suite.variants, built_suite.variants, raw_variants, strict=True):
        assert spec.agent == raw["agent"]
        check_agent(build(built, world), spec, built, raw)
    return len(suite.variants)


# ---------------------------------------------------------------------------- the suites


def test_the_checkers_know_every_spec_field() -> None:
    assert set(CogNavSpec.model_fields) - ROW_FIELDS == COGNAV_CHECKED
    assert set(FBESpec.model_fields) - ROW_FIELDS == FBE_CHECKED
    assert set(RandomSpec.model_fields) == set(OracleSpec.model_fields) == ROW_FIELDS


def test_there_are_suites_to_check() -> None:
    names = {p.name for p in SUITE_FILES}
    assert {"smoke.yaml", "table1_comparison.yaml", "table4_prompts.yaml"} <= names


@pytest.mark.parametrize("path", SUITE_FILES, ids=[p.stem for p in SUITE_FILES])
def test_every_variant_builds_the_agent_its_spec_describes(path: Path, world: Simulator) -> None:
    raw = yaml.safe_load(path.read_text())
    suite = load_suite(path)
    assert check_suite(suite, raw["variants"], world) >= 1


def test_the_prompt_ablation_rows_build_distinct_prompts(world: Simulator) -> None:
    suite = offline_suite(load_suite(REPO / "configs" / "table4_prompts.yaml"))
    options = [build(spec, world).policy.prompts.options for spec in suite.variants]
    assert len({o.model_dump_json() for o in options}) == len(options)
    assert options[-1] == PromptOptions()  # the "full" row


def test_variants_written_in_the_test_reach_their_agents(
    server: FakeOpenAIServer, world: Simulator
) -> None:
    """Fields the shipped suites leave at their defaults: a vlm section, a live llm, the llm
    and prior scorers, nested map / planner / detector / occupancy settings."""
    live = {"backend": "openai", "model": "fake-model", "base_url": server.base_url}
    variants: list[dict[str, Any]] = [
        {
            "name": "everything",
            "agent": "cognav",
            "engine": "llm",
            "states": "BS,CS,OT",
            "decide_every": 7,
            "scorer": "llm",
            "prompt_ablation": "no_edges",
            "prompts": {"room_type": False},
            "llm": {**live, "max_retries": 0, "seed": 11},
            "vlm": {"model": "fake-vlm", "base_url": server.base_url, "max_retries": 1},
            "detector": {"p_max": 0.9, "false_positive_rate": 0.0},
            "map": {"occupancy": {"size": 480}, "relations": {"neighbour_radius_m": 1.0}},
            "planner": {"turn_angle": 15.0},
            "policy": {
                "confirm_views": 3,
                "view_separation_m": 2.0,
                "search": {"frontier_gain_m": 1.5},
            },
            "initial_spin": False,
            "max_unreachable": 3,
            "min_frontier_distance": 0.5,
        },
        {"name": "vlm-only", "agent": "cognav", "vlm": {"model": "v", "base_url": server.base_url}},
        {"name": "prior", "agent": "cognav", "scorer": "prior"},
        {
            "name": "fbe-tuned",
            "agent": "fbe",
            "score_threshold": 0.9,
            "min_frontier_cells": 5,
            "initial_spin": False,
            "max_goal_failures": 1,
            "occupancy": {"size": 400, "obstacle_dilation": 0.1},
            "planner": {"goal_radius": 0.4},
            "detector": {"min_area_px": 30.0},
        },
        {"name": "random", "agent": "random"},
        {"name": "oracle", "agent": "oracle"},
    ]
    data = {"name": "written", "scenes": "procedural:0:1", "episodes": "sample:1"}
    data["variants"] = variants
    suite = suite_from_mapping(data)
    assert check_suite(suite, variants, world, offline=False) == len(variants)
    # and the values asked for are the ones the agents hold
    everything, vlm_only, _prior, fbe, *_ = (build(s, world) for s in suite.variants)
    assert everything.policy.config.enabled_states == ("BS", "CS", "OT")
    assert everything.policy.prompts.options.room_type is False
    assert everything.policy.prompts.options.edges is False  # no_edges on top
    # the prompt counts a candidate's views as the policy does
    assert everything.policy.prompts.options.view_separation_m == 2.0
    # ... and shows the frontier openings its Broad Search ranks by
    assert everything.policy.prompts.options.frontier_opening is True
    assert vlm_only.policy.config.search.frontier_gain_m == 0.0
    assert everything.refiner.vlm.client.config.model == "fake-vlm"
    assert everything.policy.client.config.seed == 11
    assert everything.map.occupancy.config.size == 480
    assert everything.planner.config.turn_angle == 15.0
    assert everything.detector.config.p_max == 0.9
    assert isinstance(vlm_only.refiner, VLMGraphRefiner)
    assert fbe.config.score_threshold == 0.9 and fbe.map.config.size == 400
    assert fbe.detector.config.min_area_px == 30.0


# ---------------------------------------------------------------------------- --set


def _smoke_agent(world: Simulator, *overrides: str) -> Callable[[str], Any]:
    """The smoke suite with ``overrides`` applied (through ``apply_override``, as ``--set``
    does): its agents by variant name."""
    data = yaml.safe_load((REPO / "configs" / "smoke.yaml").read_text())
    for assignment in overrides:
        apply_override(data, assignment)
    suite = suite_from_mapping(data)
    check_suite(suite, data["variants"], world, offline=False)
    return lambda name: build(suite.variant(name), world)


OVERRIDES: list[tuple[str, Callable[[Any], Any], Any]] = [
    ("variants.fbe.score_threshold=0.75", lambda a: a.config.score_threshold, 0.75),
    ("variants.fbe.detector.p_max=0.8", lambda a: a.detector.config.p_max, 0.8),
    ("variants.fbe.occupancy.size=320", lambda a: a.map.config.size, 320),
    ("variants.fbe.planner.turn_angle=15", lambda a: a.planner.config.turn_angle, 15.0),
    ("variants.cognav.decide_every=9", lambda a: a.policy.config.decide_every, 9),
    ("variants.cognav.states=[BS,OT]", lambda a: a.policy.config.enabled_states, ("BS", "OT")),
    ("variants.cognav.scorer=prior", lambda a: type(a.policy.evidence.scorer), PriorScorer),
    ("variants.cognav.initial_spin=false", lambda a: a.config.initial_spin, False),
    ("variants.cognav.policy.confirm_views=4", lambda a: a.policy.config.confirm_views, 4),
    (
        "variants.cognav.detector.false_positive_rate=0.35",
        lambda a: a.detector.config.false_positive_rate,
        0.35,
    ),
    (
        "variants.cognav.map.occupancy.resolution=0.1",
        lambda a: a.map.occupancy.config.resolution,
        0.1,
    ),
    (
        "variants.cognav.map.instances.max_voxels=500",
        lambda a: a.map.scene_graph.store.config.max_voxels,
        500,
    ),
    ("variants.cognav.planner.goal_radius=0.5", lambda a: a.planner.config.goal_radius, 0.5),
]


@pytest.mark.parametrize(("override", "read", "value"), OVERRIDES, ids=[o[0] for o in OVERRIDES])
def test_an_override_changes_the_built_agent(
    override: str, read: Callable[[Any], Any], value: Any, world: Simulator
) -> None:
    variant = override.split(".")[1]
    before = read(_smoke_agent(world)(variant))
    after = read(_smoke_agent(world, override)(variant))
    assert before != value
    assert after == value


def test_a_vlm_override_gives_the_agent_a_refiner(
    server: FakeOpenAIServer, world: Simulator
) -> None:
    assert _smoke_agent(world)("cognav").refiner is None
    agents = _smoke_agent(
        world,
        "variants.cognav.vlm.model=fake-vlm",
        f"variants.cognav.vlm.base_url={server.base_url}",
    )
    refiner = agents("cognav").refiner
    assert isinstance(refiner, VLMGraphRefiner)
    assert refiner.vlm.client.config.model == "fake-vlm"
    assert refiner.vlm.client.config.base_url == server.base_url
