"""Tables, plots, the HTML report and videos from a results folder that the tests write."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np
import pytest

from cognav.cli import main
from cognav.core.errors import CognavError, InputFileError
from cognav.eval.aggregate import bootstrap_interval
from cognav.report import (
    build_report,
    category_table,
    comparison_table,
    episode_video,
    failure_table,
    llm_table,
    load_results,
    plot_failures,
    plot_sr_spl,
    plot_state_dynamics,
    prompt_ablation_table,
    state_ablation_table,
    state_entropy,
    state_ratio,
    tables_markdown,
    timing_table,
    variant_metrics,
)
from cognav.report.tables import STATES, detection_split, failure_breakdown, mean_ci, success_ci
from cognav.report.video import compose_frames, find_episode_dir

CATEGORIES = ("chair", "bed", "toilet")
FAILURES = ("never_detected", "wrong_object", "timeout", "stuck", "unreachable")

# (name, suite entry, success pattern over 6 episodes)
VARIANTS: list[tuple[str, dict[str, Any], list[bool]]] = [
    ("cognav", {"agent": "cognav", "engine": "evidence"}, [True, True, True, False, True, False]),
    (
        "cognav_bs_ot",
        {"agent": "cognav", "engine": "evidence", "states": ["BS", "OT"]},
        [True, False, False, False, True, False],
    ),
    (
        "cognav_no_edges",
        {"agent": "cognav", "engine": "evidence", "prompt_ablation": "no_edges"},
        [True, True, False, False, True, False],
    ),
    (
        "cognav_llm",
        {
            "agent": "cognav",
            "engine": "llm",
            "llm": {"backend": "replay", "model": "gemma3", "cache_path": "llm_cache.jsonl"},
        },
        [True, True, True, True, True, False],
    ),
    ("fbe", {"agent": "fbe"}, [False, True, False, False, True, False]),
]


def _states(n: int, seed: int) -> list[str]:
    """A plausible state sequence of ``n`` steps: BS, then CS, OT, CV, TC blocks."""
    rng = np.random.default_rng(seed)
    cuts = np.sort(rng.integers(1, max(2, n), size=4))
    out = []
    for t in range(n):
        out.append(STATES[int(np.searchsorted(cuts, t, side="right"))])
    return out


def _frame(step: int, w: int = 96, h: int = 72) -> np.ndarray:
    """A first-person-looking picture: sky/floor gradient and a box moving with the step."""
    img = np.zeros((h, w, 3), dtype=np.uint8)
    img[: h // 2] = (170, 200, 235)
    img[h // 2 :] = (150, 120, 90)
    img[:, :, 0] = np.clip(img[:, :, 0].astype(int) + np.arange(w)[None, :] // 3, 0, 255)
    x = (8 + 6 * step) % (w - 20)
    img[h // 3 : h // 3 + 24, x : x + 18] = (200, 40, 40)
    return img


def _map(step: int, size: int = 80) -> np.ndarray:
    img = np.full((size, size, 3), 230, dtype=np.uint8)
    img[10:70, 10:12] = 60
    img[10:12, 10:70] = 60
    for t in range(step + 1):
        img[40 + t % 20, 20 + 2 * t : 22 + 2 * t] = (214, 39, 40)
    return img


def make_results_dir(
    root: Path,
    n_steps: int = 12,
    frames: bool = True,
    suite: bool = True,
    summary: bool = True,
    n_variants: int = len(VARIANTS),
) -> Path:
    """Write a results folder in the layout of ``cognav eval --out DIR``.

    The first ``n_variants`` of five variants × six episodes (two scenes, three categories);
    per-step states for the
    CogNav variants; a trace, ``n_steps`` frames and maps every 4 steps for the first two
    episodes of the ``cognav`` variant.
    """
    root.mkdir(parents=True, exist_ok=True)
    lines = []
    for vi, (name, entry, pattern) in enumerate(VARIANTS[:n_variants]):
        for i, ok in enumerate(pattern):
            steps = n_steps if i < 2 and name == "cognav" else 20 + 7 * i + vi
            rec: dict[str, Any] = {
                "episode_id": f"house{i % 2}-{i:04d}",
                "scene": f"house{i % 2}",
                "object_category": CATEGORIES[i % 3],
                "success": ok,
                "spl": round(0.3 + 0.1 * i, 3) if ok else 0.0,
                "soft_spl": round(0.4 + 0.05 * i, 3),
                "distance_to_goal": None if (not ok and i == 5) else round(0.2 + 0.5 * i, 3),
                "steps": steps,
                "wall_time_s": 1.5,
                "path_length": 4.0 + i,
                "collisions": i % 2,
                "called_stop": ok,
                "agent": entry["agent"],
                "seed": 0,
                "llm_calls": 3 * i if entry.get("engine") == "llm" else 0,
                "llm_prompt_tokens": 400 * i if entry.get("engine") == "llm" else 0,
                "llm_completion_tokens": 20 * i if entry.get("engine") == "llm" else 0,
                "variant": name,
                "failure": None if ok else FAILURES[(i + vi) % len(FAILURES)],
                "timings": {
                    "scene_graph": 0.02 * steps,
                    "landmark_graph": 0.01 * steps,
                    "prompting": 0.005 * steps,
                    "state_reasoning": 0.003 * steps,
                    "total": 0.05 * steps,
                },
                "states": _states(steps, 31 * vi + i) if entry["agent"] == "cognav" else None,
            }
            lines.append(json.dumps(rec))
            if name == "cognav" and i < 2:
                _write_episode(root / "episodes" / name / rec["episode_id"], rec, frames)
    (root / "results.jsonl").write_text("\n".join(lines) + "\n")
    if suite:
        entries = [{"name": name, **entry} for name, entry, _ in VARIANTS[:n_variants]]
        doc = {"name": "fixture-suite", "seed": 0, "variants": entries}
        import yaml

        (root / "suite.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    if summary:
        s = {
            "suite": "fixture-suite",
            "variants": {
                # agrees with results.jsonl (mean 4/6): its CI is used
                "cognav": {"episodes": 6, "success": {"mean": 4 / 6, "ci95": [0.25, 0.95]}},
                # disagrees (stale): the report recomputes
                "fbe": {"episodes": 6, "success": {"mean": 0.9, "ci95": [0.8, 1.0]}},
            },
        }
        (root / "summary.json").write_text(json.dumps(s))
    return root


def _write_episode(d: Path, rec: dict[str, Any], frames: bool) -> None:
    n = int(rec["steps"])
    states = rec["states"]
    path = [[0.5 + 0.2 * t, 1.0 + 0.1 * t * math.sin(t / 3), 0.1 * t] for t in range(n + 1)]
    decisions = []
    for t in range(0, n, 4):
        decisions.append(
            {
                "step": t,
                "state": states[t],
                "landmark": t // 4,
                "goal_xy": [0.5 + 0.2 * t + 1.0, 1.2],
                "instance": None,
                "goal_is_instance": False,
                "reason": f"frontier {t // 4} leads to the <bedroom> & hall",
                "engine": "llm",
                "fallback": None,
                "candidates": {"BS": [t // 4]},
                "exchanges": [
                    {
                        "query": "state",
                        "messages": [
                            {"role": "system", "content": "You are a navigation agent."},
                            {
                                "role": "user",
                                "content": f"Step {t}: target {rec['object_category']}",
                            },
                        ],
                        "answer": {"state": states[t], "reason": "explore"},
                    }
                ],
            }
        )
    d.mkdir(parents=True, exist_ok=True)
    trace = {
        "target": rec["object_category"],
        "states": states,
        "decisions": decisions,
        "timings_s": {"detection": 0.1, "reasoning": 0.2, "planning": 0.3},
        "map_timings": {},
        "path": path,
        "record": rec,
    }
    (d / "trace.json").write_text(json.dumps(trace))
    if frames:
        (d / "frames").mkdir()
        (d / "maps").mkdir()
        for t in range(n):
            iio.imwrite(d / "frames" / f"{t:03d}.jpg", _frame(t), extension=".jpg")
            if t % 4 == 0:
                iio.imwrite(d / "maps" / f"{t:03d}.png", _map(t), extension=".png")


@pytest.fixture()
def results_dir(tmp_path: Path) -> Path:
    return make_results_dir(tmp_path / "results")


# --------------------------------------------------------------------------- loading


def test_load_results_reads_variants_from_suite(results_dir: Path) -> None:
    res = load_results(results_dir)
    assert res.name == "fixture-suite"
    assert [v.name for v in res.variants] == [v[0] for v in VARIANTS]
    assert len(res.records) == 30
    full = res.variant("cognav")
    assert full.states == STATES and full.prompt_ablation == "full"
    assert res.variant("cognav_bs_ot").states == ("BS", "OT")
    assert res.variant("cognav_llm").llm == "llm: replay:gemma3"
    assert res.variant("fbe").states is None
    assert res.episode_dir(res.of("cognav")[0]) is not None
    assert res.episode_dir(res.of("fbe")[0]) is None


def _suite_dir(tmp_path: Path, entries: list[dict[str, Any]]) -> Path:
    """A results folder with one record per suite entry and that suite.yaml."""
    import yaml

    lines = []
    for i, e in enumerate(entries):
        name = str(e.get("name") or e["agent"])
        rec = {
            "episode_id": f"e{i}",
            "scene": "s",
            "object_category": "chair",
            "success": bool(i % 2),
            "spl": 0.5 * (i % 2),
            "soft_spl": 0.6,
            "distance_to_goal": 0.3,
            "steps": 40,
            "agent": str(e["agent"]),
            "variant": name,
        }
        lines.append(json.dumps(rec))
    (tmp_path / "results.jsonl").write_text("\n".join(lines) + "\n")
    doc = {"name": "s", "variants": entries}
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return tmp_path


def test_variant_info_comes_from_the_agent_spec(tmp_path: Path) -> None:
    # old-format entries (top-level engine/states/decide_every, empty policy/llm/vlm) validate
    d = _suite_dir(
        tmp_path,
        [
            {"name": "full", "agent": "cognav", "policy": {}, "llm": {}, "vlm": {}},
            {
                "name": "two",
                "agent": "cognav",
                "policy": {},
                "llm": {},
                "vlm": {},
                "states": "OT,BS",
            },
            {"name": "ab", "agent": "cognav", "decide_every": 5, "prompt_ablation": "no_edges"},
            {"name": "sc", "agent": "cognav", "scorer": "llm"},
            {"name": "rnd", "agent": "random"},
        ],
    )
    res = load_results(d)
    full, two, ab, sc, rnd = (res.variant(n) for n in ("full", "two", "ab", "sc", "rnd"))
    assert full.states == STATES and full.engine == "evidence" and full.scorer == "embedded"
    assert full.prompt_ablation == "full" and full.llm == "evidence engine (no LLM)"
    assert two.states == ("BS", "OT")  # in the paper's order
    assert ab.prompt_ablation == "no_edges"
    assert sc.llm == "evidence engine (no LLM); scorer llm"
    assert (rnd.agent, rnd.engine, rnd.states, rnd.prompt_ablation, rnd.llm) == (
        "random",
        None,
        None,
        None,
        None,
    )
    st = state_ablation_table(res)  # full and two differ only in their states
    assert st is not None and [r[0].text for r in st.rows] == ["two", "full"]


def test_a_suite_entry_that_does_not_validate_is_shown_by_name(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    d = _suite_dir(
        tmp_path,
        [
            {"name": "full", "agent": "cognav"},
            {"name": "edited", "agent": "cognav", "states": ["BS", "XX"]},
            {"name": "gone", "agent": "greedy"},
        ],
    )
    with caplog.at_level("WARNING", logger="cognav.report.tables"):
        res = load_results(d)
    edited, gone = res.variant("edited"), res.variant("gone")
    assert (edited.agent, edited.states, edited.engine, edited.llm) == ("cognav", None, None, None)
    assert edited.config["states"] == ["BS", "XX"]
    assert gone.agent == "greedy" and gone.states is None
    warned = [r.getMessage() for r in caplog.records]
    assert any("edited" in m and "states" in m and "agent name only" in m for m in warned)
    assert any("gone" in m and "greedy" in m for m in warned)
    assert state_ablation_table(res) is None  # an unvalidated entry is no ablation row
    assert [r[1].text for r in comparison_table(res).rows] == ["cognav", "cognav", "greedy"]


def test_ablations_group_by_having_states_not_by_agent_name(results_dir: Path) -> None:
    from dataclasses import replace

    from cognav.report.tables import ablation_groups

    res = load_results(results_dir)
    renamed = replace(res, variants=tuple(replace(v, agent=f"my_{v.agent}") for v in res.variants))
    groups = ablation_groups(renamed, ("states", "enabled_states"), "states")
    assert [sorted(v.name for v in g) for g in groups] == [["cognav", "cognav_bs_ot"]]
    st = state_ablation_table(renamed)
    assert st is not None and [r[0].text for r in st.rows] == ["cognav_bs_ot", "cognav"]
    stateless = replace(res, variants=tuple(replace(v, states=None) for v in res.variants))
    assert ablation_groups(stateless, ("states", "enabled_states"), "states") == []


def test_states_match_the_reasoning_package() -> None:
    from cognav.reasoning.prompts import STATE_NAMES as REAL_NAMES
    from cognav.reasoning.prompts import STATES as REAL
    from cognav.report.tables import STATE_NAMES

    assert tuple(REAL) == STATES
    assert dict(REAL_NAMES) == dict(STATE_NAMES)


def test_records_without_variant_use_the_agent(tmp_path: Path) -> None:
    rec = {
        "episode_id": "e0",
        "scene": "s",
        "object_category": "chair",
        "success": True,
        "spl": 0.5,
        "soft_spl": 0.6,
        "distance_to_goal": 0.3,
        "steps": 40,
        "agent": "fbe",
    }
    (tmp_path / "results.jsonl").write_text(json.dumps(rec) + "\n" + '{"torn": ')
    res = load_results(tmp_path)
    assert [v.name for v in res.variants] == ["fbe"]
    assert state_ablation_table(res) is None
    assert prompt_ablation_table(res) is None
    assert llm_table(res) is None
    assert timing_table(res) is None


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("[1, 2]\n", "results.jsonl:1: expected a JSON object"),
        ('{"episode_id": "a"}\n', "results.jsonl:1: field 'scene' missing"),
        ("", "no finished episodes"),
    ],
)
def test_bad_results_file_names_line_and_field(tmp_path: Path, content: str, needle: str) -> None:
    (tmp_path / "results.jsonl").write_text(content)
    with pytest.raises(InputFileError, match=re.escape(needle)):
        load_results(tmp_path)


def test_bad_field_value_is_named(results_dir: Path) -> None:
    lines = (results_dir / "results.jsonl").read_text().splitlines()
    bad = json.loads(lines[2])
    bad["spl"] = "high"
    lines[2] = json.dumps(bad)
    (results_dir / "results.jsonl").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=r"results.jsonl:3: field 'spl': bad value 'high'"):
        load_results(results_dir)


def test_missing_folder_file_and_corrupt_summary(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="no such results folder"):
        load_results(tmp_path / "nope")
    with pytest.raises(InputFileError, match=r"results.jsonl: no such file"):
        load_results(tmp_path)
    d = make_results_dir(tmp_path / "r", frames=False)
    (d / "summary.json").write_text("{not json")
    with pytest.raises(InputFileError, match=r"summary.json: not valid JSON"):
        load_results(d)
    (d / "summary.json").unlink()
    (d / "suite.yaml").write_text("variants: {a: [")
    with pytest.raises(InputFileError, match=r"suite.yaml: not valid YAML"):
        load_results(d)


# --------------------------------------------------------------------------- statistics


def test_confidence_intervals() -> None:
    e = success_ci([True] * 7 + [False] * 3)
    assert e.mean == pytest.approx(0.7)
    assert e.lo == pytest.approx(0.3968, abs=1e-3) and e.hi == pytest.approx(0.8922, abs=1e-3)
    m = mean_ci([1.0, 2.0, 3.0])
    assert m.mean == pytest.approx(2.0)
    assert (m.lo, m.hi) == bootstrap_interval([1.0, 2.0, 3.0])  # summary.json's method
    assert 1.0 <= m.lo < 2.0 < m.hi <= 3.0
    assert mean_ci([0.0, 0.0, 0.0, 1.0], 0.0, 0.2).hi == 0.2  # clipped to the range
    assert mean_ci([]).mean is None
    one = mean_ci([5.0])
    assert one.lo == one.hi == 5.0


def test_variant_metrics_prefers_a_consistent_summary(results_dir: Path) -> None:
    res = load_results(results_dir)
    cog = variant_metrics(res, "cognav")
    assert cog.success.mean == pytest.approx(4 / 6)
    assert (cog.success.lo, cog.success.hi) == (0.25, 0.95)  # from summary.json
    fbe = variant_metrics(res, "fbe")
    assert fbe.success.mean == pytest.approx(2 / 6)  # stale summary ignored
    assert fbe.success.lo is not None and fbe.success.lo < 2 / 6 < (fbe.success.hi or 0)
    # DTG averages the reachable episodes only (episode 5 has None)
    dtgs = [0.2 + 0.5 * i for i in range(5)]
    assert cog.distance_to_goal.mean == pytest.approx(float(np.mean(dtgs)))
    assert cog.per_category["chair"][0] == 2
    assert cog.timings["total"].per_step_s == pytest.approx(0.05)
    assert cog.timings["total"].per_call_s == pytest.approx(0.05)  # no timing_calls: per step


def test_timing_table_uses_call_counts(tmp_path: Path) -> None:
    base = {
        "scene": "s",
        "object_category": "chair",
        "success": True,
        "spl": 0.5,
        "soft_spl": 0.5,
        "distance_to_goal": 0.1,
        "steps": 100,
        "agent": "cognav",
        "variant": "cognav",
        "timings": {"scene_graph": 2.0, "state_reasoning": 1.0, "prompting": 0.0},
        "timing_calls": {"scene_graph": 100, "state_reasoning": 10, "prompting": 0},
    }
    lines = [json.dumps({**base, "episode_id": f"e{i}"}) for i in range(2)]
    (tmp_path / "results.jsonl").write_text("\n".join(lines) + "\n")
    t = timing_table(load_results(tmp_path))
    assert t is not None
    cells = {r[0].text: r[1].text for r in t.rows}
    assert cells == {
        "Scene graph update": "20.0 ms × 100.0",
        "Cognitive map prompting": "–",
        "State reasoning": "100.0 ms × 10.0",
    }


# --------------------------------------------------------------------------- tables


def test_comparison_table_markdown_and_html(results_dir: Path) -> None:
    res = load_results(results_dir)
    t = comparison_table(res)
    assert len(t.rows) == 5
    assert t.rows[0][3].text.startswith("66.7 (25.0–95.0)")
    # cognav_llm has the best SR (5/6): bold
    sr_col = [r[3] for r in t.rows]
    assert [c.bold for c in sr_col] == [False, False, False, True, False]
    md = t.to_markdown()
    assert md.count("\n|") == 2 + 5
    assert "**83.3" in md
    h = t.to_html()
    assert h.count("<tr>") == 6 and "<strong>83.3" in h


def test_category_table_average_is_mean_of_categories(results_dir: Path) -> None:
    res = load_results(results_dir)
    t = category_table(res)
    assert t.columns == ("Variant", "bed", "chair", "toilet", "average")
    row = t.rows[0]  # cognav: bed eps 1,4 -> 2/2; chair 0,3 -> 1/2; toilet 2,5 -> 1/2
    assert [c.text for c in row[1:]] == ["100.0 (2)", "50.0 (2)", "50.0 (2)", "66.7"]


def test_state_prompt_and_llm_ablations(results_dir: Path) -> None:
    res = load_results(results_dir)
    st = state_ablation_table(res)
    assert st is not None
    assert [r[0].text for r in st.rows] == ["cognav_bs_ot", "cognav"]  # fewest states first
    assert [c.text for c in st.rows[0][1:6]] == ["✓", "✗", "✓", "✗", "✗"]
    pr = prompt_ablation_table(res)
    assert pr is not None
    assert [r[1].text for r in pr.rows] == ["Remove edges", "Complete prompt"]
    assert pr.rows[0][5].text == "-16.7" and pr.rows[1][5].text == "+0.0"
    lt = llm_table(res)
    assert lt is not None
    assert {r[0].text for r in lt.rows} == {"cognav", "cognav_llm"}
    llm_row = next(r for r in lt.rows if r[0].text == "cognav_llm")
    assert llm_row[1].text == "llm: replay:gemma3" and llm_row[5].text == "7.5"
    assert timing_table(res) is not None
    md = tables_markdown(res)
    for title in ("Table 1", "Table 2", "Table 3", "Table 4", "LLM / VLM", "Failure breakdown"):
        assert title in md


def test_failure_breakdown_and_split(results_dir: Path) -> None:
    res = load_results(results_dir)
    counts = failure_breakdown(res.of("cognav"))
    # cognav (vi=0) fails at i=3 -> FAILURES[3] 'stuck' and i=5 -> FAILURES[0]
    assert counts == {
        "never_detected": 1,
        "wrong_object": 0,
        "timeout": 0,
        "stuck": 1,
        "unreachable": 0,
    }
    assert detection_split(counts) == (0.5, 0.5)
    assert detection_split({k: 0 for k in counts}) is None
    t = failure_table(res)
    assert t.rows[0][1].text == "2/6" and t.rows[0][-1].text == "50.0 / 50.0"
    unk = failure_breakdown([{"success": False}, {"success": False, "failure": "weird"}])
    assert unk["unclassified"] == 2


# --------------------------------------------------------------------------- plots


def test_state_ratio_and_entropy() -> None:
    t, ratio = state_ratio([["BS", "BS", "OT", "OT"], ["BS", "CS"]], bin_steps=2)
    assert list(t) == [0.0, 2.0]
    np.testing.assert_allclose(ratio[0], [0.75, 0.25, 0, 0, 0])
    np.testing.assert_allclose(ratio[1], [0, 0, 1, 0, 0])
    h = state_entropy(ratio)
    assert h[0] == pytest.approx(-(0.75 * math.log2(0.75) + 0.25 * math.log2(0.25)))
    assert h[1] == 0.0
    uniform = state_entropy(np.full((1, 5), 0.2))
    assert uniform[0] == pytest.approx(math.log2(5))


def _not_blank(path: Path) -> None:
    img = np.asarray(iio.imread(path), dtype=float)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert img[..., :3].std() > 10.0


def test_plots_write_pictures(results_dir: Path, tmp_path: Path) -> None:
    res = load_results(results_dir)
    p = plot_state_dynamics(res, "cognav", tmp_path / "states.png")
    assert p is not None
    _not_blank(p)
    assert plot_state_dynamics(res, "fbe", tmp_path / "none.png") is None
    f = plot_failures(res, tmp_path / "fail.png")
    assert f is not None
    _not_blank(f)
    _not_blank(plot_sr_spl(res, tmp_path / "bars.png"))


def test_states_fall_back_to_traces(results_dir: Path, tmp_path: Path) -> None:
    from cognav.report.plots import category_states

    lines = [json.loads(x) for x in (results_dir / "results.jsonl").read_text().splitlines()]
    for rec in lines:
        rec.pop("states")
    (results_dir / "results.jsonl").write_text("\n".join(json.dumps(r) for r in lines) + "\n")
    res = load_results(results_dir)
    per_cat = category_states(res, "cognav")  # only the two traced episodes remain
    assert sum(len(v) for v in per_cat.values()) == 2


# --------------------------------------------------------------------------- the report


def test_build_report_writes_a_self_contained_folder(results_dir: Path) -> None:
    index = build_report(results_dir)
    out = results_dir / "report"
    assert index == out / "index.html"
    page = index.read_text()
    assert "<table" in page and "Ablation of the cognitive states" in page
    assert 'id="step"' in page and 'type="range"' in page
    # nothing from the network: no external script, style, link or image
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    assert "<link" not in page and "@import" not in page
    # the unescaped reason from the trace never reaches the HTML as markup
    assert "<bedroom>" not in page
    for fig in re.findall(r'<img src="([^"]+)"', page):
        assert (out / fig).is_file()
    assert (out / "tables.md").read_text().startswith("## Results: fixture-suite")
    js = (out / "viewer" / "0.js").read_text()
    assert js.startswith("cognavEpisodeLoaded(0,")
    data = json.loads(js[len("cognavEpisodeLoaded(0,") : -len(");\n")])
    assert data["frames"][5] == [5, "viewer/0/frames/005.jpg"]
    assert data["maps"][1] == [4, "viewer/0/maps/004.png"]
    assert data["decisions"][0]["exchanges"][0]["messages"][0]["role"] == "system"
    assert json.loads(data["decisions"][0]["exchanges"][0]["answer"])["state"] in STATES
    assert (out / "viewer" / "0" / "frames" / "005.jpg").is_file()
    assert len(data["path"]) == 13 and len(data["states"]) == 12


def test_rebuilding_replaces_the_report(tmp_path: Path) -> None:
    d = make_results_dir(tmp_path / "r", n_variants=1)
    out = build_report(d).parent
    (out / "viewer" / "stale.js").write_text("x")
    (out / "mine.txt").write_text("kept")
    build_report(d)
    assert not (out / "viewer" / "stale.js").exists()
    assert (out / "mine.txt").exists() and (out / "viewer" / "0.js").exists()


def test_report_without_traces_or_suite(tmp_path: Path) -> None:
    d = make_results_dir(tmp_path / "r", suite=False, summary=False, n_variants=2)
    import shutil

    shutil.rmtree(d / "episodes")
    index = build_report(d, tmp_path / "out")
    page = index.read_text()
    assert "No episode traces" in page
    assert "Not in this results folder: state ablation" in page


def test_report_rejects_a_file_as_out(results_dir: Path, tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(CognavError, match="not a folder"):
        build_report(results_dir, f)


# --------------------------------------------------------------------------- videos


def test_gif_video(results_dir: Path, tmp_path: Path) -> None:
    ep = results_dir / "episodes" / "cognav" / "house0-0000"
    frames = compose_frames(ep, height=72)
    assert len(frames) == 12
    assert len({f.shape for f in frames}) == 1
    assert frames[0].shape[0] == 72 + 26
    out = episode_video(ep, tmp_path / "ep.gif", fps=10)
    gif = iio.imread(out, index=None)
    assert gif.shape[0] == 12
    assert not np.array_equal(gif[0], gif[-1])


def test_mp4_needs_imageio_ffmpeg(
    results_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "imageio_ffmpeg" else real(n, *a)
    )
    ep = results_dir / "episodes" / "cognav" / "house0-0000"
    with pytest.raises(CognavError, match="pip install imageio-ffmpeg"):
        episode_video(ep, tmp_path / "ep.mp4")


def test_mp4_video_when_ffmpeg_is_installed(results_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg", reason="MP4 output needs the optional imageio-ffmpeg")
    ep = results_dir / "episodes" / "cognav" / "house0-0000"
    out = episode_video(ep, tmp_path / "ep.mp4", fps=8, height=72)
    assert out.stat().st_size > 1000


def test_video_errors(results_dir: Path, tmp_path: Path) -> None:
    ep = results_dir / "episodes" / "cognav" / "house0-0000"
    with pytest.raises(CognavError, match="use .gif or .mp4"):
        episode_video(ep, tmp_path / "ep.avi")
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "trace.json").write_text("{}")
    with pytest.raises(InputFileError, match="save_frames: true"):
        episode_video(bare, tmp_path / "x.gif")
    assert find_episode_dir(results_dir, "house0-0000") == ep
    assert find_episode_dir(ep, None) == ep
    with pytest.raises(CognavError, match="no saved episode 'nope'"):
        find_episode_dir(results_dir, "nope")
    with pytest.raises(CognavError, match="no variant 'x'"):
        find_episode_dir(results_dir, "house0-0000", "x")


# --------------------------------------------------------------------------- CLI


def test_cli_report_and_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    results_dir = make_results_dir(tmp_path / "results", n_variants=2)
    assert main(["report", str(results_dir), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "index.html").is_file()
    gif = tmp_path / "v.gif"
    assert main(["video", str(results_dir), "--episode", "house1-0001", "--out", str(gif)]) == 0
    assert gif.stat().st_size > 0
    capsys.readouterr()
    assert main(["report", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such results folder" in err[0]


def test_report_of_a_real_eval_run(tmp_path: Path) -> None:
    """End to end: ``cognav eval`` writes the folder, ``cognav report``/``video`` read it."""
    import yaml

    suite = {
        "name": "tiny",
        "scenes": "procedural:0:1",
        "episodes": "sample:1",
        "seed": 0,
        "sim": {"max_steps": 16, "camera": {"width": 64, "height": 48}},
        "save_frames": True,
        "variants": [{"name": "fbe", "agent": "fbe"}, {"name": "cognav", "agent": "cognav"}],
    }
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(suite))
    out = tmp_path / "run"
    assert main(["eval", "--config", str(cfg), "--out", str(out)]) == 0
    res = load_results(out)
    assert [v.name for v in res.variants] == ["fbe", "cognav"]
    cog = res.of("cognav")[0]
    assert res.episode_dir(cog) is not None and cog["states"]
    index = build_report(out)
    page = index.read_text()
    assert "Table 1" in page and 'id="step"' in page
    k = next(i for i, r in enumerate(res.records) if r["variant"] == "cognav")
    js = (index.parent / "viewer" / f"{k}.js").read_text()
    data = json.loads(js[js.index(",") + 1 : -len(");\n")])
    assert data["states"] == cog["states"]
    assert data["frames"] and (index.parent / data["frames"][-1][1]).is_file()
    assert data["maps"] and data["path"]
    gif = episode_video(res.episode_dir(cog) or out, tmp_path / "ep.gif")
    assert iio.imread(gif, index=None).shape[0] == len(data["frames"])


def test_corrupt_trace_is_named(tmp_path: Path) -> None:
    d = make_results_dir(tmp_path / "r", n_variants=1, frames=False)
    trace = d / "episodes" / "cognav" / "house0-0000" / "trace.json"
    trace.write_text("{oops")
    with pytest.raises(InputFileError, match=r"house0-0000/trace.json: not valid JSON"):
        build_report(d)


def test_a_row_on_fewer_episodes_is_compared_on_its_own_episodes(tmp_path: Path) -> None:
    from cognav.report.tables import comparison_table, subset_comparison_tables

    root = make_results_dir(tmp_path / "r", frames=False, summary=False)
    lines = [json.loads(x) for x in (root / "results.jsonl").read_text().splitlines()]
    kept = [
        ln for ln in lines if ln["variant"] != "cognav_llm" or ln["episode_id"].endswith(("0", "1"))
    ]
    (root / "results.jsonl").write_text("".join(json.dumps(ln) + "\n" for ln in kept))
    res = load_results(root)
    table = comparison_table(res)
    rows = {r[0].text: r for r in table.rows}
    assert rows["cognav_llm"][2].text == "2 †"
    assert not any(c.bold for c in rows["cognav_llm"])
    assert rows["fbe"][2].text == "6" and "†" in table.note
    (sub,) = subset_comparison_tables(res)
    assert sub.title == "Comparison on the 2 episodes of cognav_llm"
    assert [r[0].text for r in sub.rows] == [v.name for v in res.variants]
    assert all(r[2].text == "2" for r in sub.rows)
    llm = variant_metrics(res, "cognav_llm")
    on_sub = {r[0].text: r for r in sub.rows}
    assert on_sub["cognav_llm"][3].text.startswith(f"{100 * llm.success.mean:.1f}")
    # every row ran the same episodes: no † and no extra table
    full = load_results(make_results_dir(tmp_path / "full", frames=False, summary=False))
    assert "†" not in comparison_table(full).note and subset_comparison_tables(full) == []


def test_llm_labels_name_the_model() -> None:
    from cognav.report.tables import _llm_label

    assert _llm_label("llm", {}, None, None) == "llm: llamacpp:Gemma 3 270M (embedded)"
    assert _llm_label("llm", {"cache_path": "a.jsonl"}, None, None).endswith("(embedded)")
    both = _llm_label("llm", {"backend": "openai", "model": "m"}, {"model": "v"}, "prior")
    assert both == "llm: openai:m; VLM openai:v; scorer prior"
    assert _llm_label("evidence", {}, None, None) == "evidence engine (no LLM)"
