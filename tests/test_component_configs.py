"""The component configs as pydantic models (:mod:`cognav.core.config`): one validation
system, errors that name the dotted field, nested configs from mappings, the old defaults."""

from __future__ import annotations

import pickle
import re
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, Field, ValidationError

from cognav.agents.cognav_agent import CogNavConfig
from cognav.agents.fbe import FBEConfig
from cognav.core.config import Config, ConfigError, one_line
from cognav.core.errors import CognavError
from cognav.mapping.cognitive_map import CognitiveMapConfig
from cognav.mapping.instances import VOXEL_SIZE, InstanceConfig
from cognav.mapping.landmarks import LandmarkConfig
from cognav.mapping.occupancy import OccupancyConfig
from cognav.mapping.scene_graph import RelationConfig
from cognav.perception.sim_detector import DEFAULT_CONFUSIONS, SimDetectorConfig
from cognav.planning.fmm_planner import PlannerConfig
from cognav.reasoning.policy import PolicyConfig
from cognav.scenes.categories import ALL_CATEGORIES

CONFIGS: list[type[Config]] = [
    OccupancyConfig,
    InstanceConfig,
    RelationConfig,
    CognitiveMapConfig,
    PlannerConfig,
    SimDetectorConfig,
    FBEConfig,
    CogNavConfig,
]


def _raises(cls: type[Config], message: str, **kwargs: Any) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        cls(**kwargs)
    text = str(info.value)
    assert text.startswith(message), text
    assert "\n" not in text
    assert isinstance(info.value, CognavError) and isinstance(info.value, ValueError)
    return info.value


# ------------------------------------------------------------------------- bad values


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (OccupancyConfig, {"size": 4}, "occupancy.size: must be >= 8 (got 4)"),
        (OccupancyConfig, {"resolution": 0.0}, "occupancy.resolution: must be > 0 (got 0.0)"),
        (
            OccupancyConfig,
            {"obstacle_min_height": 1.2, "obstacle_max_height": 1.0},
            "occupancy.obstacle_max_height: must be > obstacle_min_height (1.2), got 1.0",
        ),
        (OccupancyConfig, {"obstacle_min_height": -0.1}, "occupancy.obstacle_min_height: "),
        (OccupancyConfig, {"stride": 0}, "occupancy.stride: must be >= 1 (got 0)"),
        (InstanceConfig, {"stride": 0}, "instances.stride: must be >= 1 (got 0)"),
        (InstanceConfig, {"dbscan_radial_scale": 1.5}, "instances.dbscan_radial_scale: "),
        (InstanceConfig, {"overlap_dilation": 4}, "instances.overlap_dilation: must be <= 3"),
        (InstanceConfig, {"similar_labels": {("sofa", "bed"): 1.5}}, "instances.similar_labels"),
        (InstanceConfig, {"similar_labels": {"sofa": 0.5}}, "instances.similar_labels.sofa: "),
        (RelationConfig, {"support_fraction": 1.5}, "relations.support_fraction: must be <= 1"),
        (RelationConfig, {"next_to_m": -1.0}, "relations.next_to_m: must be >= 0 (got -1.0)"),
        (RelationConfig, {"touch_m": float("inf")}, "relations.touch_m: must be a finite"),
        (CognitiveMapConfig, {"landmark_every": 0}, "cognitive_map.landmark_every: "),
        (CognitiveMapConfig, {"room_radius_m": 0.0}, "cognitive_map.room_radius_m: "),
        (CognitiveMapConfig, {"occupancy": {"size": 4}}, "cognitive_map.occupancy.size: "),
        (
            CognitiveMapConfig,
            {"instances": {"stride": 0}},
            "cognitive_map.instances.stride: must be >= 1 (got 0)",
        ),
        (
            CognitiveMapConfig,
            {"relations": {"inside_fraction": 2}},
            "cognitive_map.relations.inside_fraction: must be <= 1 (got 2)",
        ),
        (
            CognitiveMapConfig,
            {"landmarks": {"n_rays": 0}},
            "cognitive_map.landmarks.n_rays: must be >= 1",
        ),
        (CognitiveMapConfig, {"landmarks": None}, "cognitive_map.landmarks: must be a "),
        (PlannerConfig, {"turn_angle": -1}, "planner.turn_angle: must be > 0 (got -1)"),
        (PlannerConfig, {"turn_angle": 180}, "planner.turn_angle: must be < 180 (got 180)"),
        (PlannerConfig, {"agent_radius": -0.1}, "planner.agent_radius: must be >= 0"),
        (PlannerConfig, {"recovery_turns": 0}, "planner.recovery_turns: must be >= 1 (got 0)"),
        (PlannerConfig, {"goal_radius": float("nan")}, "planner.goal_radius: must be > 0"),
        (SimDetectorConfig, {"p_max": 1.5}, "detector.p_max: must be <= 1 (got 1.5)"),
        (PolicyConfig, {"verify_radius": -1.0}, "policy.verify_radius: must be >= 0 (got -1.0)"),
        (PolicyConfig, {"confirm_detections": -2}, "policy.confirm_detections: must be >= 0"),
        (PolicyConfig, {"room_min_probability": 1.5}, "policy.room_min_probability: must be <="),
        (PolicyConfig, {"distance_weight": float("inf")}, "policy.distance_weight: must be a"),
        (PolicyConfig, {"search": {"retry_limit": 0}}, "policy.search.retry_limit: must be >= 1"),
        (
            SimDetectorConfig,
            {"false_positive_rate": -0.1},
            "detector.false_positive_rate: must be >= 0 (got -0.1)",
        ),
        (
            SimDetectorConfig,
            {"confusions": {"couch": {"bed": 0.1}}},
            "detector.confusions.couch: 'couch' is not a canonical category name (use 'sofa')",
        ),
        (
            SimDetectorConfig,
            {"confusions": {"sofa": {"bed": 1.1}}},
            "detector.confusions.sofa.bed: must be <= 1 (got 1.1)",
        ),
        (
            SimDetectorConfig,
            {"confusions": {"sofa": {"bed": 0.7, "chair": 0.6}}},
            "detector.confusions.sofa: probabilities sum to 1.300 > 1",
        ),
        (
            SimDetectorConfig,
            {"confusions": {"sofa": {"sofa": 0.1}}},
            "detector.confusions.sofa: a category cannot be confused with itself",
        ),
        (
            SimDetectorConfig,
            {"false_positive_categories": ()},
            "detector.false_positive_categories: must not be empty",
        ),
        (
            SimDetectorConfig,
            {"false_positive_categories": ("chair", "couch")},
            "detector.false_positive_categories[1]: 'couch' is not a canonical",
        ),
        (
            SimDetectorConfig,
            {"false_positive_radius_px": (60.0, 15.0)},
            "detector.false_positive_radius_px: need 0 < min <= max",
        ),
        (
            SimDetectorConfig,
            {"erosion_area_px": (-1.0, 5.0)},
            "detector.erosion_area_px: need 0 <= first <= second",
        ),
        (FBEConfig, {"max_goal_failures": 0}, "fbe.max_goal_failures: must be >= 1 (got 0)"),
        (FBEConfig, {"planner": {"turn_angle": 0}}, "fbe.planner.turn_angle: must be > 0"),
        (FBEConfig, {"occupancy": {"stride": 0}}, "fbe.occupancy.stride: must be >= 1"),
        (CogNavConfig, {"max_unreachable": 0}, "cognav.max_unreachable: must be >= 1 (got 0)"),
        (
            CogNavConfig,
            {"map": {"occupancy": {"size": 4}}},
            "cognav.map.occupancy.size: must be >= 8 (got 4)",
        ),
        (CogNavConfig, {"planner": {"forward_step": -1}}, "cognav.planner.forward_step: "),
    ],
)
def test_a_bad_value_names_the_dotted_field(
    cls: type[Config], kwargs: dict[str, Any], message: str
) -> None:
    _raises(cls, message, **kwargs)


@pytest.mark.parametrize("cls", CONFIGS)
def test_an_unknown_key_is_refused(cls: type[Config]) -> None:
    section = cls._section
    _raises(cls, f"{section}.no_such_key: unknown key", no_such_key=1)
    with pytest.raises(ConfigError, match=rf"^{section}\.no_such_key: unknown key"):
        cls.from_mapping({"no_such_key": 1})


def test_an_unknown_key_suggests_the_closest_field() -> None:
    err = _raises(PlannerConfig, "planner.turn_angel: unknown key", turn_angel=30)
    assert "did you mean 'turn_angle'?" in str(err)
    err = _raises(
        CogNavConfig, "cognav.map.occupancy.sise: unknown key", map={"occupancy": {"sise": 1}}
    )
    assert "'size'" in str(err)


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (PlannerConfig, {"turn_angle": "30"}, "planner.turn_angle: must be a number (got '30')"),
        (PlannerConfig, {"turn_angle": True}, "planner.turn_angle: must be a number (got True)"),
        (PlannerConfig, {"stuck_window": 8.0}, "planner.stuck_window: must be an integer"),
        (PlannerConfig, {"unknown_traversable": "no"}, "planner.unknown_traversable: must be"),
        (OccupancyConfig, {"size": "960"}, "occupancy.size: must be an integer (got '960')"),
        (CognitiveMapConfig, {"scene_graph_every": 1.5}, "cognitive_map.scene_graph_every: "),
        (CognitiveMapConfig, {"occupancy": 5}, "cognitive_map.occupancy: must be a mapping"),
        (
            SimDetectorConfig,
            {"false_positive_radius_px": [15, "60"]},
            "detector.false_positive_radius_px[1]: must be a number (got '60')",
        ),
        (
            SimDetectorConfig,
            {"confusions": {"sofa": {"bed": "0.1"}}},
            "detector.confusions.sofa.bed: must be a number (got '0.1')",
        ),
        (SimDetectorConfig, {"false_positive_radius_px": "ab"}, "detector.false_positive_radius"),
        (FBEConfig, {"initial_spin": 1}, "fbe.initial_spin: must be true or false (got 1)"),
    ],
)
def test_a_wrong_type_is_refused_not_coerced(
    cls: type[Config], kwargs: dict[str, Any], message: str
) -> None:
    _raises(cls, message, **kwargs)


# ------------------------------------------------------------------ building from data


def test_nested_mappings_build_nested_configs() -> None:
    cfg = CognitiveMapConfig.from_mapping({"occupancy": {"size": 480}})
    assert isinstance(cfg.occupancy, OccupancyConfig)
    assert cfg.occupancy.model_dump() == OccupancyConfig(size=480, stride=2).model_dump()
    assert cfg.instances == InstanceConfig()
    agent = CogNavConfig.from_mapping(
        {
            "map": {"occupancy": {"size": 480}, "landmarks": {"rebuild_every": 5}},
            "planner": {"turn_angle": 15},
        }
    )
    assert agent.map.occupancy.size == 480
    assert agent.map.landmarks == LandmarkConfig(rebuild_every=5)
    assert agent.map.landmark_period == 5
    assert agent.planner == PlannerConfig(turn_angle=15.0)
    fbe = FBEConfig.from_mapping({"occupancy": {"stride": 2}, "planner": {"goal_radius": 0.5}})
    assert fbe.occupancy.stride == 2 and fbe.planner.goal_radius == 0.5
    assert CognitiveMapConfig.from_mapping(None) == CognitiveMapConfig()


def test_from_mapping_takes_the_prefix_and_refuses_a_non_mapping() -> None:
    with pytest.raises(ConfigError, match=r"^agent\.map\.occupancy\.size: must be >= 8"):
        CognitiveMapConfig.from_mapping({"occupancy": {"size": 4}}, where="agent.map")
    with pytest.raises(ConfigError, match=r"^planner: must be a mapping \(got \[1, 2\]\)"):
        PlannerConfig.from_mapping([1, 2])  # type: ignore[arg-type]


def test_lists_fill_tuple_fields_and_are_stored_as_tuples() -> None:
    cfg = SimDetectorConfig.from_mapping(
        {"false_positive_radius_px": [10, 20], "false_positive_categories": ["chair", "bed"]}
    )
    assert cfg.false_positive_radius_px == (10.0, 20.0)
    assert cfg.false_positive_categories == ("chair", "bed")
    assert isinstance(cfg.false_positive_radius_px, tuple)


def test_similar_labels_take_tuple_keys_and_pipe_strings() -> None:
    from_python = InstanceConfig(similar_labels={("sofa", "bed"): 0.5})
    from_yaml = InstanceConfig.from_mapping({"similar_labels": {"sofa|bed": 0.5}})
    assert from_python == from_yaml
    assert from_yaml.similar_labels == {("sofa", "bed"): 0.5}
    assert from_yaml.semantic("bed", "sofa") == 0.5
    with pytest.raises(ConfigError, match=r"^instances\.similar_labels\['a\|b\|c'\]: "):
        InstanceConfig.from_mapping({"similar_labels": {"a|b|c": 0.5}})


def test_confusions_are_plain_nested_dicts_in_their_given_order() -> None:
    rows = {"vase": {"plant": 0.1}, "sofa": {"chair": 0.05, "bed": 0.05}}
    cfg = SimDetectorConfig(confusions=rows)
    assert cfg.confusions == rows
    assert list(cfg.confusions) == ["vase", "sofa"]
    assert list(cfg.confusions["sofa"]) == ["chair", "bed"]


def test_an_int_for_a_float_field_becomes_that_float() -> None:
    cfg = PlannerConfig(turn_angle=30)
    assert cfg.turn_angle == 30.0 and isinstance(cfg.turn_angle, float)
    assert cfg == PlannerConfig()


# ------------------------------------------------------------------ the old defaults


def test_defaults_are_the_old_defaults() -> None:
    occ = OccupancyConfig()
    assert (occ.size, occ.resolution, occ.stride) == (960, 0.05, 1)
    assert (occ.obstacle_min_height, occ.obstacle_max_height) == (0.10, 1.00)
    assert (occ.free_ray_height, occ.max_free_range) == (0.50, 5.0)
    assert (occ.footprint_radius, occ.obstacle_dilation) == (0.15, 0.18)
    inst = InstanceConfig()
    assert (inst.voxel_size, inst.stride, inst.min_points) == (VOXEL_SIZE, 4, 40)
    assert (inst.semantic_weight, inst.match_threshold, inst.max_voxels) == (0.45, 0.75, 12000)
    assert (inst.merge_every, dict(inst.similar_labels)) == (5, {})
    rel = RelationConfig()
    assert (rel.touch_m, rel.support_fraction, rel.inside_fraction) == (0.1, 0.5, 0.8)
    assert (rel.next_to_m, rel.ambiguity_band, rel.neighbour_radius_m) == (0.5, 0.2, 1.0)
    plan = PlannerConfig()
    assert (plan.agent_radius, plan.forward_step, plan.turn_angle) == (0.18, 0.25, 30.0)
    assert (plan.goal_radius, plan.lookahead, plan.unknown_traversable) == (0.25, 0.5, True)
    assert (plan.stuck_window, plan.max_consecutive_collisions, plan.recovery_turns) == (8, 3, 3)
    assert (plan.safety_margin, plan.forget_radius, plan.max_goal_offset) == (0.05, 1.0, 1.5)
    # forget_all: on since configs/ablation_unstick.yaml (session 15)
    assert plan.forget_all is True
    # margin_detour_m: CogNav's winner of configs/sweep_margin_detour19.yaml (session 19)
    assert plan.margin_detour_m == 2.0
    det = SimDetectorConfig()
    # false_positive_rate: the calibration's (docs/perception.md, issue 10)
    assert (det.p_max, det.area_scale_px, det.false_positive_rate) == (0.97, 1500.0, 0.20)
    assert (det.near_range_m, det.range_decay_m, det.min_area_px) == (2.5, 3.5, 60.0)
    assert det.false_positive_categories == ALL_CATEGORIES  # over every class (issue 10)
    assert det.false_positive_radius_px == (15.0, 60.0)
    assert det.erosion_area_px == (2500.0, 25000.0)
    assert det.confusions == {k: dict(v) for k, v in DEFAULT_CONFUSIONS.items()}
    # the score model's defaults are the detector calibration's (docs/perception.md), not the
    # refactor's: they are checked by the calibration benchmark, not pinned here
    cmap = CognitiveMapConfig()
    assert (cmap.landmark_every, cmap.scene_graph_every, cmap.frontier_min_cells) == (None, 1, 10)
    assert (cmap.frontier_max_cells, cmap.room_radius_m, cmap.wall_hint_radius_m) == (
        None,
        2.5,
        0.2,
    )
    assert cmap.landmarks == LandmarkConfig() and cmap.landmark_period == 10
    # the cognitive map reads every second pixel (configs/sweep_stride25.yaml, session 25)
    assert cmap.occupancy.model_dump() == {**occ.model_dump(), "stride": 2}
    assert cmap.relations == rel
    fbe = FBEConfig()
    # score_threshold: the winner of configs/sweep_faces26.yaml (session 26's world; 0.9 had
    # won configs/sweep_fbe_hanging21.yaml in session 21, 0.8 configs/sweep_noisy2.yaml);
    # reject_hanging: of configs/sweep_fbe_hanging21.yaml;
    # min_frontier_cells and fallback_frontiers: of configs/sweep_fbe_fallback.yaml (session
    # 11); stop_in_view_m: fbe kept 0.75 in configs/sweep_stop.yaml, CogNav took 1.0
    assert fbe.reject_hanging
    assert (fbe.score_threshold, fbe.min_frontier_distance, fbe.min_frontier_cells) == (
        0.95,
        1.0,
        10,
    )
    assert (fbe.fallback_frontiers, fbe.stop_in_view_m) == (True, 0.75)
    assert (fbe.initial_spin, fbe.max_goal_failures) == (True, 3)
    # fbe's planner: a 0.05 m margin never dropped, the winner of
    # configs/sweep_margin_detour19.yaml (session 19; session 13 had chosen no margin)
    assert fbe.occupancy == occ
    assert fbe.planner == plan.model_copy(update={"safety_margin": 0.05, "margin_detour_m": None})
    agent = CogNavConfig()
    assert (agent.initial_spin, agent.max_unreachable, agent.min_frontier_distance) == (
        True,
        2,
        1.0,
    )
    assert agent.map == cmap and agent.planner == plan
    assert agent.stop_in_view_m == 1.0
    # face_confirmed: on since configs/ablation_face_confirmed.yaml (session 13)
    assert (agent.face_confirmed, agent.face_frontier_m) == (True, 0.0)
    # frontier_goals: on since configs/ablation_frontier_goals.yaml (session 14)
    assert agent.frontier_goals is True
    # lift_bans (both agents): on since configs/ablation_unstick.yaml (session 15)
    assert agent.lift_bans is True and fbe.lift_bans is True
    # retry_given_up_m: 2 m since configs/ablation_verify15.yaml (session 15);
    # merge_same_label measured there and left off
    assert PolicyConfig().retry_given_up_m == 2.0
    assert cmap.instances.merge_same_label is False and cmap.landmark_clearance_m is None
    # session 16: floor-standing targets' highest bottom 0.9 m (configs/ablation_occluded16),
    # reconsider_refuted still off (configs/ablation_reconsider16b), views as before
    # (configs/ablation_views16)
    from cognav.reasoning.policy import OCCLUDER_TOP_M

    limits = PolicyConfig().height_limits
    assert OCCLUDER_TOP_M == 0.9
    assert all(limits[c][0] == 0.9 for c in ("chair", "sofa", "bed", "toilet"))
    assert PolicyConfig().reconsider_refuted is False
    assert PolicyConfig().view_separation_m == 0.5
    assert PolicyConfig().redecide_after_refute is False  # configs/ablation_redecide16
    # session 21: detections hanging on a wall make no candidate (configs/sweep_hanging21)
    assert PolicyConfig().hanging_share == 0.5 and PolicyConfig().refute_looks == 0
    # session 17, each measured and left off: configs/ablation_unrefute17,
    # configs/ablation_leads17, configs/ablation_opening17
    assert PolicyConfig().merge_unrefutes is False
    assert PolicyConfig().relevant_min_views == 1
    assert PolicyConfig().relevant_min_detections == 1
    assert PolicyConfig().search.frontier_gain_m == 0.0


@pytest.mark.parametrize(
    ("cls", "names"),
    [
        (PlannerConfig, ["agent_radius", "forward_step", "turn_angle", "goal_radius"]),
        (CogNavConfig, ["initial_spin", "max_unreachable", "min_frontier_distance", "map"]),
        (FBEConfig, ["score_threshold", "min_frontier_distance", "min_frontier_cells"]),
        (CognitiveMapConfig, ["occupancy", "instances", "relations", "landmarks"]),
    ],
)
def test_field_order_is_kept(cls: type[Config], names: list[str]) -> None:
    assert list(cls.model_fields)[: len(names)] == names


def test_the_default_configs_are_fresh_objects() -> None:
    a, b = SimDetectorConfig(), SimDetectorConfig()
    assert a.confusions is not b.confusions
    assert CogNavConfig().map is not CogNavConfig().map


# ------------------------------------------------------------ immutability and copies


def test_configs_are_frozen() -> None:
    cfg = PlannerConfig()
    with pytest.raises(ValidationError):
        cfg.turn_angle = 45.0


def test_replace_validates_and_keeps_the_other_fields() -> None:
    cfg = PlannerConfig(goal_radius=0.5)
    new = cfg.replace(turn_angle=15)
    assert (new.turn_angle, new.goal_radius) == (15.0, 0.5)
    assert cfg.turn_angle == 30.0
    with pytest.raises(ConfigError, match=r"^planner\.turn_angle: must be > 0 \(got 0\)"):
        cfg.replace(turn_angle=0)
    agent = CogNavConfig(max_unreachable=4)
    moved = agent.replace(map={"occupancy": {"size": 480}})
    assert moved.map.occupancy.size == 480 and moved.max_unreachable == 4
    assert agent.replace(initial_spin=False).map is agent.map


def test_scalar_configs_hash_and_compare_by_value() -> None:
    for cls in (OccupancyConfig, RelationConfig, PlannerConfig):
        assert hash(cls()) == hash(cls()) and cls() == cls()
    assert len({PlannerConfig(), PlannerConfig(turn_angle=30), PlannerConfig(turn_angle=15)}) == 2
    assert PlannerConfig() != PlannerConfig(turn_angle=15)


@pytest.mark.parametrize("cls", CONFIGS)
def test_configs_pickle(cls: type[Config]) -> None:
    cfg = cls()
    assert pickle.loads(pickle.dumps(cfg)) == cfg


def test_methods_and_properties_survive() -> None:
    det = SimDetectorConfig()
    assert det.detection_probability(1e9, 0.0) == pytest.approx(0.97)
    assert det.erosion_radius(100.0) == 1 and det.erosion_radius(1e6) == 3
    inst = InstanceConfig(similar_labels={("sofa", "bed"): 1.0})
    assert inst.required_overlap("bed", "sofa") == pytest.approx(0.3)
    assert CognitiveMapConfig(landmark_every=3).landmark_period == 3


# --------------------------------------------------------------------- one_line reuse


class _Spec(BaseModel):
    planner: PlannerConfig = Field(default_factory=PlannerConfig)
    items: list[int] = Field(default_factory=list)


def test_one_line_names_paths_inside_another_model() -> None:
    with pytest.raises(ValidationError) as info:
        _Spec.model_validate({"planner": {"turn_angle": -1}})
    assert one_line(info.value, "agent") == "agent.planner.turn_angle: must be > 0 (got -1)"
    with pytest.raises(ValidationError) as info:
        _Spec.model_validate({"items": [1, "x"]})
    assert re.match(r"^agent\.items\[1\]: must be an integer", one_line(info.value, "agent"))
    with pytest.raises(ValidationError) as info:
        _Spec.model_validate({"planner": {"turn_angel": 1}})
    line = one_line(info.value, "", model=_Spec)
    assert line.startswith("planner.turn_angel: unknown key (did you mean 'turn_angle'?)")


# ------------------------------------------------------------------- no other errors

_SCALARS = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6)
    | st.sampled_from(["sofa", "chair", "couch", "sofa|bed", "|", "a|b|c", "bed"])
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(
            st.sampled_from(["sofa", "bed", "chair", "couch", "size", "stride", "x", "a|b"])
            | st.text(max_size=4),
            inner,
            max_size=3,
        )
    ),
    max_leaves=8,
)


def _mappings(cls: type[Config]) -> st.SearchStrategy[dict[str, Any]]:
    names = [*cls.model_fields, "bogus"]
    return st.dictionaries(st.sampled_from(names), _VALUES, max_size=4)


@pytest.mark.parametrize("cls", CONFIGS)
@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_random_mappings_build_a_config_or_raise_config_error(
    cls: type[Config], data: st.DataObject
) -> None:
    mapping = data.draw(_mappings(cls))
    try:
        cfg = cls.from_mapping(mapping)
    except ConfigError as e:
        text = str(e)
        assert text.startswith(cls._section) and "\n" not in text
        return
    assert isinstance(cfg, cls)
    assert cls(**mapping) == cfg
