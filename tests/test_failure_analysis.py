"""The failure analysis: per-episode diagnostics (in view, detected, candidate, steps per
state, verification detours, flip-flops), their aggregation and the report's table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cognav.agents.base import Candidating, Detecting
from cognav.core.types import Camera, Detection, Observation, Pose
from cognav.eval.aggregate import FAILURE_STAGES, failure_analysis, failure_stage
from cognav.eval.failures import TargetWatch, search_diagnostics
from cognav.eval.results import read_results
from cognav.eval.runner import run_suite
from cognav.eval.suite import load_suite
from cognav.report.tables import failure_analysis_table, load_results


def _obs(step: int, ids: np.ndarray) -> Observation:
    h, w = ids.shape
    return Observation(
        rgb=np.zeros((h, w, 3), np.uint8),
        depth=np.full((h, w), 2.0, np.float32),
        pose=Pose(0.0, 0.0, 0.0),
        tilt=0.0,
        collided=False,
        camera=Camera(width=w, height=h),
        step=step,
        instance_ids=ids,
    )


class _Agent:
    """Exposes detections and candidates, as CogNavAgent does."""

    def __init__(self) -> None:
        self.last_detections: list[Detection] = []
        self.cands: list[tuple[float, float]] = []

    def target_candidates(self) -> list[tuple[float, float]]:
        return list(self.cands)


def test_watch_notes_view_detection_and_candidates_separately() -> None:
    ids = np.zeros((120, 160), np.int32)
    ids[20:60, 20:60] = 7  # the target, well in view
    agent = _Agent()
    assert isinstance(agent, Detecting) and isinstance(agent, Candidating)
    # the only target is at x = 5 m: a candidate within 1.25 m of it is true
    watch = TargetWatch([7], "chair", agent=agent, goal_offset=lambda x, y: abs(x - 5.0))
    watch.observe(_obs(0, ids))
    assert watch.first_visible_step == 0  # in view although never detected
    assert not watch.seen and watch.source == "detections"
    agent.cands = [(0.0, 0.0)]  # a chair mapped far from the real one
    watch.observe(_obs(1, ids))
    assert watch.first_false_candidate_step == 0 and watch.first_candidate_step is None
    mask = np.zeros_like(ids, dtype=bool)
    mask[25:55, 25:55] = True
    agent.last_detections = [Detection(mask, "chair", 0.8)]
    agent.cands = [(0.0, 0.0), (5.5, 1.0)]
    watch.observe(_obs(2, ids))
    assert watch.first_detected_step == 1 and watch.first_seen_step == 1
    assert watch.first_candidate_step == 1


def test_diagnostics_count_states_detours_and_flip_flops() -> None:
    states = ["BS", "BS", "CV", "CV", "BS", "TC"]
    path = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 3.0), (2.0, 4.0), (2.5, 4.0)]
    a, b = [0.0, 5.0], [5.0, 0.0]
    decisions: list[dict[str, Any]] = [
        {"goal_xy": a, "goal_is_instance": False, "instance": None},
        {"goal_xy": [0.2, 5.1], "goal_is_instance": False, "instance": None},  # same goal
        {"goal_xy": b, "goal_is_instance": False, "instance": None},  # switch
        {"goal_xy": a, "goal_is_instance": False, "instance": None},  # back to a: flip-flop
        {"goal_xy": [2.0, 4.0], "goal_is_instance": True, "instance": 3},  # switch
        {"goal_xy": None, "goal_is_instance": False, "instance": None},  # no goal
    ]
    d = search_diagnostics(states, decisions, path)
    assert d.steps_per_state == {"BS": 3, "CV": 2, "TC": 1}
    assert d.verify_path_m == 3.0  # CV: steps 2 and 3, (2,0)->(2,1)->(2,3): 1 + 2 m
    assert d.confirm_path_m == 0.5
    assert d.decisions == 6 and d.goal_switches == 3 and d.flip_flops == 1
    assert search_diagnostics(None, [], path).steps_per_state == {}


def test_failure_stages_and_their_counts() -> None:
    base = {"success": False, "steps": 500, "agent": "cognav", "target_seen_by": "detections"}
    recs = [
        {**base, "target_first_visible_step": None, "target_first_detected_step": None},
        {**base, "target_first_visible_step": 40, "target_first_detected_step": None},
        {
            **base,
            "target_first_visible_step": 40,
            "target_first_detected_step": 45,
            "target_first_candidate_step": None,
            "false_candidate_first_step": 60,
        },
        {
            **base,
            "target_first_visible_step": 40,
            "target_first_detected_step": 45,
            "target_first_candidate_step": 50,
            "steps_per_state": {"BS": 300, "CV": 200},
            "verify_path_m": 12.0,
            "flip_flops": 3,
        },
        {**base, "success": True, "target_first_visible_step": 3},
        {"success": False, "steps": 500, "agent": "cognav"},  # an old line: no diagnostics
    ]
    assert [failure_stage(r) for r in recs] == [*FAILURE_STAGES, None, None]
    fa = failure_analysis(recs)
    assert fa["failed"] == 4 and fa["stages"] == dict.fromkeys(FAILURE_STAGES, 1)
    assert fa["false_candidate"] == 1
    assert fa["failed_means"]["steps_per_state"] == {"BS": 300.0, "CV": 200.0}
    assert fa["failed_means"]["verify_path_m"] == 12.0 and fa["all"]["episodes"] == 5


def test_a_suite_writes_diagnostics_and_the_report_tabulates_them(tmp_path: Path) -> None:
    data = {
        "name": "diag",
        "scenes": "procedural:0:1",
        "episodes": "sample:2",
        "seed": 0,
        "sim": {"max_steps": 80, "camera": {"width": 96, "height": 72}},
        "variants": [{"name": "fbe", "agent": "fbe"}, {"name": "cognav", "agent": "cognav"}],
    }
    cfg = tmp_path / "diag.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    run_suite(load_suite(cfg), out, quiet=True)
    lines = read_results(out / "results.jsonl")
    assert len(lines) == 4
    for ln in lines:
        for key in ("target_first_visible_step", "target_first_detected_step", "flip_flops"):
            assert key in ln
        assert ln["target_seen_by"] == "detections"
        if ln["success"]:
            assert ln["target_first_detected_step"] is not None
        if ln["variant"] == "cognav":
            assert sum(ln["steps_per_state"].values()) == ln["steps"]
            assert ln["decisions"] >= 1 and ln["verify_path_m"] >= 0.0
            if ln["success"]:
                assert ln["target_first_candidate_step"] is not None
        else:
            assert ln["steps_per_state"] is None
    table = failure_analysis_table(load_results(out))
    assert table is not None and [r[0].text for r in table.rows] == ["fbe", "cognav"]


def _timeline_record(variant: str, i: int, ok: bool, visible: int, cand: int, steps: int) -> str:
    import json

    rec = {
        "episode_id": f"h-{i:04d}",
        "scene": "h",
        "object_category": "chair",
        "success": ok,
        "spl": 0.5 if ok else 0.0,
        "soft_spl": 0.5,
        "distance_to_goal": 0.0 if ok else 3.0,
        "steps": steps,
        "wall_time_s": 1.0,
        "path_length": steps / 10,
        "collisions": 0,
        "called_stop": ok,
        "agent": "fbe" if variant != "cognav" else "cognav",
        "seed": 0,
        "llm_calls": 0,
        "llm_prompt_tokens": 0,
        "llm_completion_tokens": 0,
        "variant": variant,
        "failure": None if ok else "timeout",
        "target_first_visible_step": visible,
        "target_first_detected_step": visible + 1,
        "target_first_candidate_step": cand,
    }
    return json.dumps(rec)


def test_timeline_table_compares_the_episodes_every_variant_solves(tmp_path: Path) -> None:
    """Only the episodes that all variants with a success solve count: a variant that
    solves none (``random``) is left out rather than emptying the table."""
    from cognav.report.tables import timeline_table

    lines = [
        # fbe solves episodes 0, 1, 2; cognav 0 and 2 (later); random none
        _timeline_record("fbe", 0, True, 10, 20, 30),
        _timeline_record("fbe", 1, True, 10, 20, 40),
        _timeline_record("fbe", 2, True, 30, 40, 50),
        _timeline_record("cognav", 0, True, 20, 40, 70),
        _timeline_record("cognav", 1, False, 20, 40, 500),
        _timeline_record("cognav", 2, True, 40, 60, 90),
        _timeline_record("random", 0, False, 5, 6, 500),
        _timeline_record("random", 1, False, 5, 6, 500),
        _timeline_record("random", 2, False, 5, 6, 500),
    ]
    (tmp_path / "results.jsonl").write_text("\n".join(lines) + "\n")
    table = timeline_table(load_results(tmp_path))
    assert table is not None and "2 episodes" in table.title
    got = {r[0].text: [c.text for c in r[1:]] for r in table.rows}
    assert set(got) == {"fbe", "cognav"}
    # fbe over episodes 0 and 2: in view (10+30)/2, detected 21, candidate 30, after 10,
    # steps 40, path 4.0 m
    assert got["fbe"] == ["20", "21", "30", "10", "40", "4.0"]
    assert got["cognav"] == ["30", "31", "50", "30", "80", "8.0"]
    # each solves an episode the other does not: no table
    crossed = [
        _timeline_record("fbe", 0, False, 10, 20, 500),
        _timeline_record("fbe", 1, True, 10, 20, 40),
        _timeline_record("cognav", 0, True, 20, 40, 70),
        _timeline_record("cognav", 1, False, 20, 40, 500),
    ]
    (tmp_path / "results.jsonl").write_text("\n".join(crossed) + "\n")
    assert timeline_table(load_results(tmp_path)) is None
