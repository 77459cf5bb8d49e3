"""Suite files: validation with errors naming the key, --set overrides, the example configs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from cognav.agents.specs import CogNavSpec
from cognav.cli import main
from cognav.core.errors import CognavError, InputFileError
from cognav.eval.runner import check_suite_setup
from cognav.eval.suite import (
    SuiteConfig,
    SuiteError,
    apply_override,
    load_suite,
    suite_from_mapping,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _base() -> dict[str, Any]:
    return {
        "name": "t",
        "scenes": "procedural:0:1",
        "episodes": "sample:2",
        "variants": [{"name": "fbe", "agent": "fbe"}, {"name": "cog", "agent": "cognav"}],
    }


def _write(tmp_path: Path, data: dict[str, Any], name: str = "suite.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_example_configs_validate(path: Path) -> None:
    suite = load_suite(path)
    assert suite.variants and len({v.label for v in suite.variants}) == len(suite.variants)
    # the resolved suite round-trips through its YAML copy
    again = suite_from_mapping(yaml.safe_load(suite.to_yaml()))
    assert again == suite


def test_smoke_config_is_small() -> None:
    suite = load_suite(CONFIGS / "smoke.yaml")
    assert {v.agent for v in suite.variants} == {"fbe", "cognav"}
    assert suite.sim.camera.width <= 160 and suite.sim.max_steps <= 100
    cfg = suite.sim.to_config()
    assert cfg.camera.width == suite.sim.camera.width and cfg.max_steps == suite.sim.max_steps


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"colour": "blue"}, "colour: unknown key"),
        ({"workers": -1}, "workers"),
        ({"seed": -1}, "seed: Input should be greater than or equal to 0"),
        ({"sim": {"max_steps": 0}}, "sim.max_steps"),
        ({"sim": {"camera": {"widht": 10}}}, "sim.camera.widht: unknown key"),
        ({"sim": {"camera": {"min_depth": 6.0}}}, "sim.camera"),
        ({"variants": []}, "variants"),
        ({"max_episodes": "many"}, "max_episodes"),
        ({"categories": ["unicorn"]}, "unicorn"),
    ],
)
def test_bad_top_level_values_name_the_key(change: dict[str, Any], needle: str) -> None:
    data = _base() | change
    with pytest.raises(SuiteError) as e:
        suite_from_mapping(data, where="s.yaml")
    msg = str(e.value)
    assert msg.startswith("s.yaml: ") and needle in msg and "\n" not in msg


@pytest.mark.parametrize(
    ("variant", "needle"),
    [
        ({"agent": "cognav", "engin": "llm"}, "variants[1].engin: unknown key"),
        ({"agent": "cognav", "engine": "gpt"}, "variants[1].engine"),
        ({"agent": "nobody"}, "nobody"),
        ({"agent": "cognav", "states": ["CS", "OT"]}, "Broad Search"),
        ({"agent": "cognav", "states": ["BS", "XX"]}, "XX"),
        ({"agent": "cognav", "prompt_ablation": "no_words"}, "no_words"),
        ({"agent": "cognav", "decide_every": 0}, "variants[1].decide_every"),
        ({"agent": "cognav", "policy": {"colour": 1}}, "variants[1].policy.colour: unknown key"),
        ({"agent": "cognav", "policy": {"confirm_share": 2.0}}, "confirm_share"),
        ({"agent": "cognav", "prompts": {"max_landmarks": 0}}, "max_landmarks"),
        (
            {"agent": "cognav", "engine": "llm", "llm": {"backend": "replay", "modl": "x"}},
            "variants[1].llm.modl",
        ),
        ({"agent": "cognav", "vlm": {"base_url": "ftp://x"}}, "variants[1].vlm.base_url"),
        ({"agent": "cognav", "vlm": {"backend": "llamacpp"}}, "variants[1].vlm.backend"),
        ({"name": "fbe", "agent": "random"}, "two variants are named 'fbe'"),
        ({"name": "bad name!", "agent": "random"}, "variants[1].name"),
    ],
)
def test_bad_variants_name_the_key(variant: dict[str, Any], needle: str) -> None:
    data = _base()
    data["variants"] = [{"name": "fbe", "agent": "fbe"}, variant]
    with pytest.raises(SuiteError) as e:
        suite_from_mapping(data, where="s.yaml")
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_agents_is_an_alias_of_variants_and_names_default_to_the_agent() -> None:
    data = _base()
    data["agents"] = [{"agent": "fbe"}, {"agent": "random"}]
    del data["variants"]
    suite = suite_from_mapping(data)
    assert [v.label for v in suite.variants] == ["fbe", "random"]
    with pytest.raises(SuiteError, match="two variants are named 'fbe'"):
        suite_from_mapping(_base() | {"variants": [{"agent": "fbe"}, {"agent": "fbe"}]})


def test_variant_options_carry_states_decisions_and_ablation() -> None:
    data = _base()
    data["variants"] = [
        {
            "name": "x",
            "agent": "cognav",
            "states": ["bs", "OT"],
            "decide_every": 5,
            "prompt_ablation": "no_edges",
            "policy": {"confirm_views": 3},
        }
    ]
    v = suite_from_mapping(data).variants[0]
    assert isinstance(v, CogNavSpec)
    assert v.policy.enabled_states == ("BS", "OT") and v.policy.decide_every == 5
    assert v.policy.confirm_views == 3
    assert v.prompt_ablation == "no_edges"
    assert not v.prompt_options().edges


def test_overrides_address_keys_list_items_and_variants_by_name() -> None:
    data = _base()
    apply_override(data, "sim.camera.width=160")
    apply_override(data, "sim.max_steps=40")
    apply_override(data, "variants.cog.engine=evidence")
    apply_override(data, "variants.0.save_traces=true")
    apply_override(data, "agents.cog.states=[BS, CS]")
    apply_override(data, "scenes=[procedural:0:1, procedural:5:1]")
    apply_override(data, "max_episodes=")
    suite = suite_from_mapping(data)
    assert suite.sim.camera.width == 160 and suite.sim.max_steps == 40
    assert suite.variants[0].save_traces is True
    cog = suite.variants[1]
    assert isinstance(cog, CogNavSpec) and cog.policy.enabled_states == ("BS", "CS")
    assert suite.scene_specs == ["procedural:0:1", "procedural:5:1"]
    assert suite.max_episodes is None


@pytest.mark.parametrize(
    ("assignment", "needle"),
    [
        ("sim.max_steps", "expected KEY=VALUE"),
        ("=3", "expected KEY=VALUE"),
        ("variants.nobody.engine=llm", "no list item 'nobody'"),
        ("variants.7.engine=llm", "no list item '7'"),
        ("name.first=x", "name is not a mapping"),
        ("sim.max_steps=[1", "not valid YAML"),
    ],
)
def test_bad_overrides(assignment: str, needle: str) -> None:
    with pytest.raises(SuiteError, match=None) as e:
        apply_override(_base(), assignment)
    assert needle in str(e.value)


def test_an_override_of_a_yaml_alias_changes_one_variant(tmp_path: Path) -> None:
    p = tmp_path / "a.yaml"
    p.write_text(
        "name: a\nscenes: procedural:0:1\nepisodes: sample:1\nvariants:\n"
        "  - {name: one, agent: cognav, policy: &p {decide_every: 5}}\n"
        "  - {name: two, agent: cognav, policy: *p}\n"
    )
    suite = load_suite(p, ["variants.two.policy.decide_every=7"])
    one, two = suite.variants
    assert isinstance(one, CogNavSpec) and isinstance(two, CogNavSpec)
    assert one.policy.decide_every == 5 and two.policy.decide_every == 7


def test_override_errors_and_unknown_keys_name_the_file(tmp_path: Path) -> None:
    p = _write(tmp_path, _base())
    with pytest.raises(SuiteError) as e:
        load_suite(p, ["sim.speed=3"])
    assert str(e.value).startswith(str(p)) and "sim.speed: unknown key" in str(e.value)
    with pytest.raises(InputFileError, match="no such file"):
        load_suite(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InputFileError, match="not valid YAML"):
        load_suite(bad)
    bad.write_text("- a list\n")
    with pytest.raises(InputFileError, match="expected a mapping"):
        load_suite(bad)


def test_fingerprints_follow_what_changes_episodes() -> None:
    base = suite_from_mapping(_base())
    fp = base.fingerprints()
    same = _base()
    same["variants"][1]["llm"] = {"log_path": "calls.jsonl"}  # not used by the evidence engine
    same["workers"] = 2
    same["save_frames"] = True
    assert suite_from_mapping(same).fingerprints() == fp
    other = _base()
    other["variants"][1]["decide_every"] = 5
    changed = suite_from_mapping(other).fingerprints()
    assert changed["fbe"] == fp["fbe"] and changed["cog"] != fp["cog"]
    vlm = _base()
    vlm["variants"][1]["vlm"] = {"base_url": "http://127.0.0.1:9/v1", "model": "m"}
    assert suite_from_mapping(vlm).fingerprints()["cog"] != fp["cog"]
    other = _base() | {"sim": {"max_steps": 100}}
    moved = suite_from_mapping(other).fingerprints()
    assert all(moved[k] != fp[k] for k in fp)


def test_traces_default_to_cognav_variants() -> None:
    suite = suite_from_mapping(_base())
    assert [suite.traces_for(v) for v in suite.variants] == [False, True]
    suite = suite_from_mapping(_base() | {"save_traces": False})
    assert [suite.traces_for(v) for v in suite.variants] == [False, False]
    suite = suite_from_mapping(_base() | {"save_frames": True})
    assert [suite.traces_for(v) for v in suite.variants] == [True, True]


def test_load_pairs_filters_categories_and_cuts(tmp_path: Path) -> None:
    suite = suite_from_mapping(_base() | {"episodes": "sample:4"})
    pairs = suite.load_pairs()
    assert len(pairs) == 4
    cat = pairs[0][1].object_category
    only = suite_from_mapping(_base() | {"episodes": "sample:4", "categories": [cat]})
    assert {e.object_category for _, e in only.load_pairs()} == {cat}
    cut = suite_from_mapping(_base() | {"episodes": "sample:4", "max_episodes": 3})
    assert [e.episode_id for _, e in cut.load_pairs()] == [e.episode_id for _, e in pairs[:3]]
    dup = suite_from_mapping(_base() | {"scenes": ["procedural:0:1", "procedural:0:1"]})
    with pytest.raises(CognavError, match="two scenes are named"):
        dup.load_pairs()


def test_a_missing_replay_cache_is_found_before_any_episode(tmp_path: Path) -> None:
    llm = {"backend": "replay", "model": "m", "cache_path": "/no/such/cache.jsonl"}
    data = _base()
    data["variants"][1] = {"agent": "cognav", "engine": "llm", "llm": llm}
    suite = suite_from_mapping(data)  # valid as a file: the cache may exist elsewhere
    with pytest.raises(CognavError, match=r"variants\[1\]\.llm\.cache_path: .*no/such/cache"):
        check_suite_setup(suite)
    assert not (tmp_path / "results.jsonl").exists()


def test_cli_eval_bad_config_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _base()
    data["variants"][1]["engine"] = "gpt"
    p = _write(tmp_path, data)
    assert main(["eval", "--config", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(p) in err[0] and "variants[1].engine" in err[0]
    p = _write(tmp_path, _base())
    assert main(["eval", "--config", str(p), "--set", "bogus=1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus: unknown key" in err[0]
    assert not (tmp_path / "o").exists()  # nothing written before the suite is valid


def test_suite_config_is_frozen() -> None:
    suite = suite_from_mapping(_base())
    with pytest.raises(Exception):  # noqa: B017 - pydantic's frozen-instance error
        suite.name = "other"  # type: ignore[misc]
    assert isinstance(suite, SuiteConfig)


@pytest.mark.parametrize("name", ["table1_comparison", "table4_prompts", "llm_swap"])
def test_the_shipped_llm_rows_replay_from_their_committed_caches(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every LLM row of the shipped configs has a committed, non-empty answer cache and
    turns into an offline replay row (``cognav eval --replay``) with a model name."""
    from cognav.eval.suite import offline_suite

    monkeypatch.chdir(CONFIGS.parent)  # the configs' paths are relative to the repository
    suite = load_suite(CONFIGS / f"{name}.yaml")
    llm_rows = [v for v in suite.variants if v.uses_llm]
    assert llm_rows
    offline = offline_suite(suite)
    for v in offline.variants:
        if v.uses_llm:
            assert isinstance(v, CogNavSpec)
            assert v.llm.backend == "replay" and v.llm.model
            assert v.llm.replay_backend == "llamacpp"
            assert v.llm.cache_path is not None
            assert (CONFIGS.parent / v.llm.cache_path).stat().st_size > 0
    # rows without an LLM are left as they were
    assert [v.label for v in offline.variants] == [v.label for v in suite.variants]
