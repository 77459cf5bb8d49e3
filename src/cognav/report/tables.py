"""The paper's tables from an evaluation results folder, as Markdown and HTML.

A results folder is what ``cognav eval --out DIR`` (or ``cognav run``) writes:

* ``DIR/results.jsonl``: one JSON object per finished episode (the
  :class:`cognav.eval.runner.EpisodeRecord` fields, plus ``variant``, ``failure``,
  ``timings`` and ``states`` from ``cognav eval``);
* ``DIR/summary.json`` (optional): per-variant means with 95 % confidence intervals;
* ``DIR/suite.yaml`` (optional): the resolved suite, whose ``variants`` (or ``agents``) list
  tells which variants differ in enabled states, prompt components or LLM;
* ``DIR/episodes/<variant>/<episode_id>/`` (optional): ``trace.json``, ``frames/NNN.jpg``,
  ``maps/NNN.png`` (NNN = the step number).

:func:`load_results` reads the folder; the table builders return :class:`Table` objects
(``to_markdown()``, ``to_html()``):

* :func:`comparison_table` — Table 1: SR, SPL, SoftSPL, DTG with 95 % CIs per variant;
* :func:`category_table` — Table 2: success rate per object category (and their average);
* :func:`state_ablation_table` — Table 3: variants that differ only in their enabled states;
* :func:`prompt_ablation_table` — Table 4: variants that differ only in the prompt ablation;
* :func:`llm_table` — the LLM/VLM swap: variants that differ only in engine/LLM/VLM/scorer;
* :func:`timing_table` — the paper's time table (milliseconds per step per component);
* :func:`failure_table` — the failure breakdown, with the detection/other split.

Every statistic (means, confidence intervals, timings) is computed by
:mod:`cognav.eval.aggregate`, the same functions that write ``summary.json``: the Wilson score
interval for the success rate, the seeded percentile bootstrap of the mean (clipped to the
metric's range) for SPL, SoftSPL and DTG. Intervals are read from ``summary.json`` when its
mean for the variant agrees with ``results.jsonl``, else computed from the records. SR, SPL
and SoftSPL are shown in percent, DTG in metres.
"""

from __future__ import annotations

import html
import json
import logging
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from cognav.core.errors import InputFileError
from cognav.core.redact import redact
from cognav.eval.aggregate import (
    FAILURE_STAGES,
    Estimate,
    Timing,
    failure_analysis,
    mean,
    mean_ci,
    success_ci,
    timing_stats,
)

log = logging.getLogger(__name__)

RESULTS_FILE = "results.jsonl"
SUMMARY_FILE = "summary.json"
SUITE_FILE = "suite.yaml"
EPISODES_DIR = "episodes"

#: The cognitive state codes in the paper's order (the same as
#: :data:`cognav.reasoning.prompts.STATES`; repeated so that reports need no reasoning code).
STATES: tuple[str, ...] = ("BS", "CS", "OT", "CV", "TC")
STATE_NAMES: Mapping[str, str] = {
    "BS": "Broad Search",
    "CS": "Contextual Search",
    "OT": "Observe Target",
    "CV": "Candidate Verification",
    "TC": "Target Confirmation",
}
#: Failure kinds recorded by ``cognav eval`` in each failed episode's ``failure`` field.
FAILURE_KINDS: tuple[str, ...] = (
    "never_detected",
    "wrong_object",
    "timeout",
    "stuck",
    "unreachable",
)
#: The failures the paper attributes to object detection; the others are navigation
#: failures (time budget, stuck, target inaccessible) — the paper's 35.7 % / 64.3 % split.
DETECTION_FAILURES: tuple[str, ...] = ("never_detected", "wrong_object")
#: A failed episode without a (known) ``failure`` field.
UNCLASSIFIED = "unclassified"
#: Rows of the prompt ablation (``prompt_ablation`` values), in the paper's order.
PROMPT_ABLATION_LABELS: Mapping[str, str] = {
    "only_categories": "Only object categories",
    "no_edges": "Remove edges",
    "no_room_type": "Remove room-type",
    "no_spatial": "Remove spatial information",
    "no_history": "Remove navigation history",
    "full": "Complete prompt",
}
#: Per-episode timing components (``timings`` in results.jsonl) in table order (the paper's
#: time table first), with their labels; other components follow in name order.
TIMING_COMPONENTS: Mapping[str, str] = {
    "scene_graph": "Scene graph update",
    "landmark_graph": "Landmark graph update",
    "room_type": "Room-type query",
    "prompting": "Cognitive map prompting",
    "state_reasoning": "State reasoning",
    "detection": "Detection",
    "occupancy": "Occupancy map",
    "frontiers": "Frontiers",
    "map_update": "Map update (all)",
    "planning": "Planning",
    "agent": "Agent (all)",
    "sim": "Simulator",
    "total": "Total",
}

_REQUIRED: Mapping[str, type | tuple[type, ...]] = {
    "episode_id": (str, int),
    "scene": str,
    "object_category": str,
    "success": (bool, int),
    "spl": (int, float),
    "soft_spl": (int, float),
    "steps": int,
}


# --------------------------------------------------------------------------- loading


@dataclass(frozen=True)
class VariantInfo:
    """What a variant is, from ``suite.yaml`` (or guessed from its records).

    ``states``: enabled cognitive states in :data:`STATES` order, None for agents without
    a state machine; ``prompt_ablation``: a :data:`PROMPT_ABLATION_LABELS` key or another
    name (None for agents without prompts); ``llm``: a short label of the engine/LLM/VLM;
    ``config``: the variant's suite entry (empty when there is no suite.yaml).
    """

    name: str
    agent: str
    engine: str | None = None
    scorer: str | None = None
    states: tuple[str, ...] | None = None
    prompt_ablation: str | None = None
    llm: str | None = None
    config: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Results:
    """A loaded results folder. ``records`` keep results.jsonl order, each with a
    ``variant`` key (the agent name where the file has none)."""

    root: Path
    records: tuple[dict[str, Any], ...]
    summary: Mapping[str, Any] | None
    suite: Mapping[str, Any] | None
    variants: tuple[VariantInfo, ...]

    @property
    def name(self) -> str:
        """The suite name (summary.json or suite.yaml), else the folder name."""
        for src in (self.summary, self.suite):
            if src is not None and isinstance(src.get("suite") or src.get("name"), str):
                return str(src.get("suite") or src.get("name"))
        return self.root.resolve().name

    def variant(self, name: str) -> VariantInfo:
        """The :class:`VariantInfo` called ``name`` (KeyError when absent)."""
        for v in self.variants:
            if v.name == name:
                return v
        raise KeyError(name)

    def of(self, variant: str) -> list[dict[str, Any]]:
        """The records of one variant."""
        return [r for r in self.records if r["variant"] == variant]

    def categories(self) -> list[str]:
        """Object categories present, sorted."""
        return sorted({str(r["object_category"]) for r in self.records})

    def episode_dir(self, record: Mapping[str, Any]) -> Path | None:
        """The saved folder of a record, when it exists: its ``trace_dir`` (relative to the
        results folder), else ``DIR/episodes/<variant>/<episode_id>``."""
        rel = record.get("trace_dir")
        if isinstance(rel, str) and rel and (self.root / rel).is_dir():
            return self.root / rel
        d = self.root / EPISODES_DIR / str(record["variant"]) / str(record["episode_id"])
        return d if d.is_dir() else None


def load_results(root: str | Path) -> Results:
    """Read a results folder (see the module docstring).

    Raises:
        InputFileError: the folder or its results.jsonl is missing, a line is not a JSON
            object or lacks a required field, or summary.json / suite.yaml is corrupt.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputFileError(root, "no such results folder")
    # secrets (URL credentials, keys) never reach a table, a plot or the page
    records = [redact(r) for r in _read_records(root / RESULTS_FILE)]
    summary = redact(_read_json_optional(root / SUMMARY_FILE))
    suite = redact(_read_suite(root / SUITE_FILE))
    entries = _suite_variants(suite, root / SUITE_FILE)
    order: list[str] = [str(e["name"]) for e in entries]
    for r in records:
        if r["variant"] not in order:
            order.append(r["variant"])
    present = {r["variant"] for r in records}
    by_name = {str(e["name"]): e for e in entries}
    variants = []
    for name in order:
        if name not in present:
            continue
        agent = next(str(r.get("agent", name)) for r in records if r["variant"] == name)
        variants.append(_variant_info(name, agent, by_name.get(name)))
    return Results(root, tuple(records), summary, suite, tuple(variants))


def _read_records(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        raise InputFileError(path, "no such file (run `cognav eval ... --out DIR` first)")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise InputFileError(path, f"cannot read ({e})") from None
    out: list[dict[str, Any]] = []
    seen: set[tuple[str, str, str]] = set()
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            log.warning("%s:%d: skipping a torn line", path, n)
            continue
        where = f"{path}:{n}"
        if not isinstance(rec, dict):
            raise InputFileError(where, "expected a JSON object per line")
        for key, kind in _REQUIRED.items():
            if key not in rec:
                raise InputFileError(where, f"field {key!r} missing")
            if not isinstance(rec[key], kind):
                raise InputFileError(where, f"field {key!r}: bad value {rec[key]!r}")
        dtg = rec.get("distance_to_goal")
        if dtg is not None and not isinstance(dtg, int | float):
            raise InputFileError(where, f"field 'distance_to_goal': bad value {dtg!r}")
        states = rec.get("states")
        if states is not None and not (
            isinstance(states, list) and all(isinstance(s, str) for s in states)
        ):
            raise InputFileError(where, "field 'states': expected a list of state codes or null")
        rec["episode_id"] = str(rec["episode_id"])
        rec["variant"] = str(rec.get("variant") or rec.get("agent") or "agent")
        key3 = (rec["variant"], rec["scene"], rec["episode_id"])
        if key3 in seen:
            log.warning("%s: duplicate episode %s, keeping the first", where, key3)
            continue
        seen.add(key3)
        out.append(rec)
    if not out:
        raise InputFileError(path, "no finished episodes recorded")
    return out


def _read_json_optional(path: Path) -> Mapping[str, Any] | None:
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputFileError(path, f"not valid JSON ({str(e).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise InputFileError(path, "expected a JSON object")
    return data


def _read_suite(path: Path) -> Mapping[str, Any] | None:
    if not path.exists():
        return None
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise InputFileError(path, f"not valid YAML ({str(e).splitlines()[0]})") from None
    if data is None:
        return None
    if not isinstance(data, dict):
        raise InputFileError(path, "expected a mapping")
    return data


def _suite_variants(suite: Mapping[str, Any] | None, path: Path) -> list[Mapping[str, Any]]:
    if suite is None:
        return []
    raw = suite.get("variants", suite.get("agents"))
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise InputFileError(path, "field 'variants': expected a list")
    out: list[Mapping[str, Any]] = []
    for i, e in enumerate(raw):
        if not isinstance(e, dict) or "name" not in e and "agent" not in e:
            raise InputFileError(path, f"field 'variants[{i}]': expected a mapping with a name")
        out.append({**e, "name": str(e.get("name") or e["agent"])})
    return out


def _llm_label(engine: str | None, llm: Any, vlm: Any, scorer: str | None) -> str:
    def describe(cfg: Any, default_backend: str) -> str:
        if isinstance(cfg, Mapping):
            model = cfg.get("model") or cfg.get("model_path")
            backend = cfg.get("backend", default_backend)
            if backend == "llamacpp" and not model:
                model = "Gemma 3 270M (embedded)"
            parts = [str(p) for p in (backend, model) if p]
            return ":".join(parts) if parts else "default"
        return str(cfg)

    if engine == "evidence":
        label = "evidence engine (no LLM)"
    elif engine is None:  # an agent without a decision engine that calls models
        label = describe(llm, "llamacpp") if llm else ""
    else:
        label = f"{engine}: {describe(llm or {}, 'llamacpp')}"
    if vlm:
        label += f"{'; ' if label else ''}VLM {describe(vlm, 'openai')}"
    if scorer and scorer != "embedded":
        label += f"; scorer {scorer}"
    return label


def _variant_info(name: str, agent: str, entry: Mapping[str, Any] | None) -> VariantInfo:
    """What the variant ``name`` is: its suite entry (or, without one, the ``agent`` of its
    records with that agent's defaults) validated into its agent spec, whose
    :meth:`~cognav.agents.specs.AgentSpec.describe` gives engine, scorer, states, prompt
    ablation and models. An entry that does not validate (an unknown agent, an old or
    hand-edited suite.yaml) is shown by its agent's name alone, with a warning."""
    from cognav.agents.specs import spec_from_mapping
    from cognav.core.errors import CognavError

    cfg = dict(entry or {})
    agent = str(cfg.get("agent", agent))
    try:
        # the row's name is the report's label, not part of what the agent is
        spec = spec_from_mapping({**{k: v for k, v in cfg.items() if k != "name"}, "agent": agent})
    except CognavError as exc:
        source = "its suite.yaml entry" if entry is not None else f"agent {agent!r}"
        log.warning(
            "variant %s: %s does not validate (%s); shown by agent name only", name, source, exc
        )
        return VariantInfo(name=name, agent=agent, config=cfg)
    d = spec.describe()
    models: Mapping[str, Any] = d["models"]
    engine, scorer = d["engine"], d["scorer"]
    llm = _llm_label(engine, models.get("llm"), models.get("vlm"), scorer)
    return VariantInfo(
        name=name,
        agent=spec.agent,
        engine=engine,
        scorer=scorer,
        states=tuple(s for s in STATES if s in d["states"]) if d["states"] is not None else None,
        prompt_ablation=d["prompt_ablation"],
        llm=llm if engine is not None or models else None,
        config=cfg,
    )


# --------------------------------------------------------------------------- statistics


def _timings(rs: Sequence[Mapping[str, Any]]) -> dict[str, Timing]:
    """:func:`cognav.eval.aggregate.timing_stats` in table order (:data:`TIMING_COMPONENTS`
    first, then the others by name)."""
    stats = timing_stats(rs)
    order = [c for c in TIMING_COMPONENTS if c in stats]
    return {c: stats[c] for c in order + [c for c in stats if c not in TIMING_COMPONENTS]}


@dataclass(frozen=True)
class VariantMetrics:
    """Aggregates of one variant. Rates in [0, 1]; DTG in metres; ``timings``: component ->
    :class:`Timing`; ``per_category``: category -> (episodes, success rate, SPL);
    ``failures``: kind -> failed episodes."""

    variant: str
    agent: str
    episodes: int
    success: Estimate
    spl: Estimate
    soft_spl: Estimate
    distance_to_goal: Estimate
    steps: float
    llm_calls: float
    llm_tokens: float
    per_category: Mapping[str, tuple[int, float, float]]
    failures: Mapping[str, int]
    timings: Mapping[str, Timing]


def _from_summary(
    summary: Mapping[str, Any] | None, variant: str, key: str, mine: Estimate, episodes: int
) -> Estimate:
    """summary.json's estimate for ``key`` when it agrees with the records' mean."""
    if summary is None or mine.mean is None:
        return mine
    entry = summary.get("variants", {}).get(variant) if isinstance(summary, Mapping) else None
    if not isinstance(entry, Mapping) or entry.get("episodes") != episodes:
        return mine
    value = entry.get(key)
    if not isinstance(value, Mapping):
        return mine
    m, ci = value.get("mean"), value.get("ci95")
    if not isinstance(m, int | float) or not abs(float(m) - mine.mean) <= 1e-6:
        return mine
    if not (
        isinstance(ci, list | tuple)
        and len(ci) == 2
        and all(isinstance(c, int | float) for c in ci)
    ):
        return mine
    return Estimate(float(m), float(ci[0]), float(ci[1]))


def failure_of(record: Mapping[str, Any]) -> str | None:
    """The failure kind of a record: None on success, :data:`UNCLASSIFIED` if unknown."""
    if record.get("success"):
        return None
    kind = record.get("failure")
    return str(kind) if kind in FAILURE_KINDS else UNCLASSIFIED


def variant_metrics(results: Results, variant: str) -> VariantMetrics:
    """Aggregate the records of ``variant`` (see :class:`VariantMetrics`)."""
    rs = results.of(variant)
    n = len(rs)
    success = success_ci([bool(r["success"]) for r in rs])
    spl = mean_ci([float(r["spl"]) for r in rs], 0.0, 1.0)
    soft = mean_ci([float(r["soft_spl"]) for r in rs], 0.0, 1.0)
    dtg = mean_ci((r.get("distance_to_goal") for r in rs), 0.0)
    s = results.summary
    per_category: dict[str, tuple[int, float, float]] = {}
    for cat in sorted({str(r["object_category"]) for r in rs}):
        cr = [r for r in rs if r["object_category"] == cat]
        per_category[cat] = (
            len(cr),
            sum(1 for r in cr if r["success"]) / len(cr),
            mean(float(r["spl"]) for r in cr) or 0.0,
        )
    failures = Counter(k for r in rs if (k := failure_of(r)) is not None)
    return VariantMetrics(
        variant=variant,
        agent=str(rs[0].get("agent", variant)) if rs else variant,
        episodes=n,
        success=_from_summary(s, variant, "success", success, n),
        spl=_from_summary(s, variant, "spl", spl, n),
        soft_spl=_from_summary(s, variant, "soft_spl", soft, n),
        distance_to_goal=_from_summary(s, variant, "distance_to_goal", dtg, n),
        steps=mean(float(r["steps"]) for r in rs) or 0.0,
        llm_calls=mean(float(r.get("llm_calls", 0) or 0) for r in rs) or 0.0,
        llm_tokens=mean(
            float(r.get("llm_prompt_tokens") or 0) + float(r.get("llm_completion_tokens") or 0)
            for r in rs
        )
        or 0.0,
        per_category=per_category,
        failures=dict(failures),
        timings=_timings(rs),
    )


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True)
class Cell:
    """One table cell: its text, whether it is the column's best, and a tooltip."""

    text: str
    bold: bool = False
    title: str = ""


@dataclass(frozen=True)
class Table:
    """A titled table; ``key`` names it (``comparison``, ``per_category``, ...).
    ``text_columns``: how many leading columns hold text (left-aligned; the others hold
    numbers and are right-aligned)."""

    key: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    note: str = ""
    text_columns: int = 1

    def _left(self, i: int) -> bool:
        return i < self.text_columns

    def to_markdown(self) -> str:
        """A GitHub-flavoured Markdown table under a ``###`` heading, note below."""

        def md(c: Cell) -> str:
            t = c.text.replace("|", "\\|")
            return f"**{t}**" if c.bold and t else t

        lines = [f"### {self.title}", ""]
        lines.append("| " + " | ".join(self.columns) + " |")
        lines.append(
            "|"
            + "|".join(":---" if self._left(i) else "---:" for i in range(len(self.columns)))
            + "|"
        )
        for row in self.rows:
            lines.append("| " + " | ".join(md(c) for c in row) + " |")
        if self.note:
            lines += ["", self.note]
        return "\n".join(lines) + "\n"

    def to_html(self) -> str:
        """A ``<table>`` (class ``cognav-table``) with a caption and the note below."""
        out = [f'<table class="cognav-table" id="table-{html.escape(self.key)}">']
        out.append(f"<caption>{html.escape(self.title)}</caption>")
        heads = []
        for i, name in enumerate(self.columns):
            cls = ' class="txt"' if self._left(i) else ""
            heads.append(f"<th{cls}>{html.escape(name)}</th>")
        out.append("<thead><tr>" + "".join(heads))
        out.append("</tr></thead><tbody>")
        for row in self.rows:
            cells = []
            for i, c in enumerate(row):
                t = html.escape(c.text)
                t = f"<strong>{t}</strong>" if c.bold else t
                attrs = ' class="txt"' if self._left(i) else ""
                attrs += f' title="{html.escape(c.title)}"' if c.title else ""
                cells.append(f"<td{attrs}>{t}</td>")
            out.append("<tr>" + "".join(cells) + "</tr>")
        out.append("</tbody></table>")
        if self.note:
            out.append(f'<p class="table-note">{html.escape(self.note)}</p>')
        return "\n".join(out)


def _pct(e: Estimate, ci: bool = True) -> str:
    if e.mean is None:
        return "–"
    s = f"{100 * e.mean:.1f}"
    if ci and e.lo is not None and e.hi is not None and e.lo != e.hi:
        s += f" ({100 * e.lo:.1f}–{100 * e.hi:.1f})"
    return s


def _metres(e: Estimate, ci: bool = True) -> str:
    if e.mean is None:
        return "–"
    s = f"{e.mean:.2f}"
    if ci and e.lo is not None and e.hi is not None and e.lo != e.hi:
        s += f" ({e.lo:.2f}–{e.hi:.2f})"
    return s


def _best(values: Sequence[float | None], higher: bool = True) -> list[bool]:
    """Which entries are the best (ties included); none when fewer than two values are known
    or all are equal."""
    known = [v for v in values if v is not None]
    if len(known) < 2 or max(known) - min(known) < 1e-12:
        return [False] * len(values)
    target = max(known) if higher else min(known)
    return [v is not None and abs(v - target) < 1e-12 for v in values]


def _metric_cells(
    ms: Sequence[VariantMetrics], ci: bool, compared: Sequence[bool] | None = None
) -> list[list[Cell]]:
    """SR, SPL, SoftSPL, DTG cells for each variant, best in bold (among the ``compared``
    variants only, when given)."""
    cols: list[list[Cell]] = [[] for _ in ms]
    specs: list[tuple[str, bool]] = [
        ("success", True),
        ("spl", True),
        ("soft_spl", True),
        ("distance_to_goal", False),
    ]
    for attr, higher in specs:
        ests = [getattr(m, attr) for m in ms]
        means = [e.mean for e in ests]
        if compared is not None:
            means = [v if keep else None for v, keep in zip(means, compared, strict=True)]
        best = _best(means, higher)
        for i, e in enumerate(ests):
            text = _metres(e, ci) if attr == "distance_to_goal" else _pct(e, ci)
            cols[i].append(Cell(text, best[i], "mean (95 % CI)" if ci else ""))
    return cols


_CI_NOTE = (
    "SR, SPL and SoftSPL in %, DTG (distance to goal at the end) in metres; "
    "95 % confidence intervals in brackets; best in bold."
)


def episode_sets(results: Results) -> dict[str, frozenset[tuple[str, str]]]:
    """Each variant's episodes as a set of (scene, episode_id)."""
    return {
        v.name: frozenset((str(r["scene"]), str(r["episode_id"])) for r in results.of(v.name))
        for v in results.variants
    }


def _partial_variants(
    sets: Mapping[str, frozenset[tuple[str, str]]], names: Sequence[str]
) -> set[str]:
    """The variants of ``names`` that ran other episodes than the one with the most (a slow
    LLM row cut with ``max_episodes``): their numbers are not comparable with the rest.
    ``sets``: :func:`episode_sets` of the results."""
    if not names:
        return set()
    full = max((sets[n] for n in names), key=len)
    return {n for n in names if sets[n] != full}


_PARTIAL_NOTE = (
    " † ran fewer episodes than the other rows: not compared here (see the comparison "
    "on its episodes)."
)


def comparison_table(
    results: Results,
    variants: Sequence[str] | None = None,
    *,
    key: str = "comparison",
    title: str = "Comparison across agents and variants (Table 1)",
) -> Table:
    """Table 1: every variant (or ``variants``) with SR, SPL, SoftSPL, DTG (95 % CIs),
    mean steps and LLM calls per episode. A variant that ran fewer episodes than the others
    is marked † and left out of the best-in-bold comparison."""
    names = list(variants) if variants is not None else [v.name for v in results.variants]
    ms = [variant_metrics(results, v) for v in names]
    partial = _partial_variants(episode_sets(results), names)
    compared = [n not in partial for n in names]
    rows = []
    for m, cells in zip(ms, _metric_cells(ms, ci=True, compared=compared), strict=True):
        rows.append(
            (
                Cell(m.variant),
                Cell(m.agent),
                Cell(f"{m.episodes} †" if m.variant in partial else str(m.episodes)),
                *cells,
                Cell(f"{m.steps:.0f}"),
                Cell(f"{m.llm_calls:.1f}"),
            )
        )
    return Table(
        key,
        title,
        (
            "Variant",
            "Agent",
            "Episodes",
            "SR (%)",
            "SPL (%)",
            "SoftSPL (%)",
            "DTG (m)",
            "Steps",
            "LLM calls",
        ),
        tuple(rows),
        _CI_NOTE
        + " Steps and LLM calls are means per episode."
        + (_PARTIAL_NOTE if partial else ""),
        text_columns=2,
    )


def subset_comparison_tables(results: Results) -> list[Table]:
    """For each variant that ran only part of the episodes (†), the comparison table of
    every variant on exactly those episodes (the rows that ran them all)."""
    names = [v.name for v in results.variants]
    sets = episode_sets(results)
    partial = _partial_variants(sets, names)
    seen: list[frozenset[tuple[str, str]]] = []
    tables = []
    for name in names:
        if name not in partial or sets[name] in seen or not sets[name]:
            continue
        subset = sets[name]
        seen.append(subset)
        cover = [n for n in names if subset <= sets[n]]
        if len(cover) < 2:
            continue
        sub = replace(
            results,
            records=tuple(
                r for r in results.records if (str(r["scene"]), str(r["episode_id"])) in subset
            ),
            summary=None,
        )
        tables.append(
            comparison_table(
                sub,
                cover,
                key=f"comparison_{name}",
                title=f"Comparison on the {len(subset)} episodes of {name}",
            )
        )
    return tables


def category_table(results: Results, variants: Sequence[str] | None = None) -> Table:
    """Table 2: success rate (%) per object category and their average (the mean of the
    per-category rates, as in the paper), episodes per cell in brackets."""
    names = list(variants) if variants is not None else [v.name for v in results.variants]
    cats = results.categories()
    ms = [variant_metrics(results, v) for v in names]
    grid: list[list[float | None]] = []
    for m in ms:
        row: list[float | None] = [
            m.per_category[c][1] if c in m.per_category else None for c in cats
        ]
        known = [v for v in row if v is not None]
        row.append(mean(known))
        grid.append(row)
    best_cols = [_best([grid[i][j] for i in range(len(ms))]) for j in range(len(cats) + 1)]
    rows = []
    for i, m in enumerate(ms):
        cells = [Cell(m.variant)]
        for j in range(len(cats) + 1):
            v = grid[i][j]
            if v is None:
                cells.append(Cell("–"))
                continue
            text = f"{100 * v:.1f}"
            if j < len(cats):
                text += f" ({m.per_category[cats[j]][0]})"
            cells.append(Cell(text, best_cols[j][i]))
        rows.append(tuple(cells))
    return Table(
        "per_category",
        "Success rate per object category (Table 2)",
        ("Variant", *[c.replace("_", " ") for c in cats], "average"),
        tuple(rows),
        "Success rate in %, episodes in brackets; 'average' is the mean over categories.",
    )


def _signature(v: VariantInfo, drop: Iterable[str]) -> str:
    """A variant's configuration without its name and the ``drop`` keys (for grouping)."""
    cfg = {k: val for k, val in v.config.items() if k != "name" and k not in drop}
    for nested in ("policy", "prompts"):
        sub = cfg.get(nested)
        if isinstance(sub, Mapping):
            cfg[nested] = {k: x for k, x in sub.items() if k not in drop}
    base = {
        "agent": v.agent,
        "engine": v.engine,
        "scorer": v.scorer,
        "states": v.states,
        "prompt_ablation": v.prompt_ablation,
        "llm": v.llm,
    }
    for k in drop:
        base.pop(k, None)
    return json.dumps({"base": base, "config": cfg}, sort_keys=True, default=str)


def ablation_groups(results: Results, keys: Sequence[str], attr: str) -> list[list[VariantInfo]]:
    """The variants of agents with a state machine (``states`` not None, from their spec's
    ``describe()``) grouped by everything but ``keys``; the groups whose ``attr`` takes at
    least two values (these are an ablation over ``attr``)."""
    groups: dict[str, list[VariantInfo]] = {}
    for v in results.variants:
        if v.states is None:  # agents without a state machine are no ablation of one
            continue
        groups.setdefault(_signature(v, keys), []).append(v)
    return [g for g in groups.values() if len({getattr(v, attr) for v in g}) >= 2]


def state_ablation_table(results: Results) -> Table | None:
    """Table 3: CogNav variants that differ only in their enabled states (fewest states
    first, all five last), or None when the suite has no such variants."""
    groups = ablation_groups(results, ("states", "enabled_states"), "states")
    if not groups:
        return None
    chosen = [v for g in groups for v in sorted(g, key=lambda v: (len(v.states or ()), v.states))]
    ms = [variant_metrics(results, v.name) for v in chosen]
    rows = []
    for v, m, cells in zip(chosen, ms, _metric_cells(ms, ci=False), strict=True):
        marks = [Cell("✓" if s in (v.states or ()) else "✗") for s in STATES]
        rows.append((Cell(v.name), *marks, cells[0], cells[1], cells[3], Cell(str(m.episodes))))
    return Table(
        "state_ablation",
        "Ablation of the cognitive states (Table 3)",
        ("Variant", *STATES, "SR (%)", "SPL (%)", "DTG (m)", "Episodes"),
        tuple(rows),
        "BS Broad Search, CS Contextual Search, OT Observe Target, CV Candidate Verification, "
        "TC Target Confirmation (✓ enabled). Best in bold.",
    )


def prompt_ablation_table(results: Results) -> Table | None:
    """Table 4: CogNav variants that differ only in the prompt ablation (paper's row order,
    complete prompt last, with the SR change against it), or None without such variants."""
    groups = ablation_groups(results, ("prompt_ablation", "ablation"), "prompt_ablation")
    if not groups:
        return None
    order = list(PROMPT_ABLATION_LABELS)

    def rank(v: VariantInfo) -> tuple[int, str]:
        a = v.prompt_ablation or "full"
        return (order.index(a) if a in order else len(order) - 1, a)

    rows = []
    for g in groups:
        chosen = sorted(g, key=rank)
        ms = [variant_metrics(results, v.name) for v in chosen]
        full = next(
            (m for v, m in zip(chosen, ms, strict=True) if v.prompt_ablation == "full"), None
        )
        for v, m, cells in zip(chosen, ms, _metric_cells(ms, ci=False), strict=True):
            a = v.prompt_ablation or "full"
            delta = "–"
            if full is not None and m.success.mean is not None and full.success.mean is not None:
                delta = f"{100 * (m.success.mean - full.success.mean):+.1f}"
            rows.append(
                (
                    Cell(v.name),
                    Cell(PROMPT_ABLATION_LABELS.get(a, a)),
                    cells[0],
                    cells[1],
                    cells[3],
                    Cell(delta),
                    Cell(str(m.episodes)),
                )
            )
    return Table(
        "prompt_ablation",
        "Ablation of the prompt components (Table 4)",
        ("Variant", "Prompt", "SR (%)", "SPL (%)", "DTG (m)", "ΔSR", "Episodes"),
        tuple(rows),
        "ΔSR: change of the success rate (points) against the complete prompt. Best in bold.",
        text_columns=2,
    )


def llm_table(results: Results) -> Table | None:
    """The LLM/VLM swap: CogNav variants that differ only in engine, LLM, VLM or scorer,
    with LLM calls and tokens per episode; None without such variants."""
    keys = ("engine", "llm", "vlm", "scorer")
    groups = ablation_groups(results, keys, "llm")
    if not groups:
        return None
    rows = []
    for g in groups:
        ms = [variant_metrics(results, v.name) for v in g]
        for v, m, cells in zip(g, ms, _metric_cells(ms, ci=True), strict=True):
            total = m.timings.get("total")
            step_ms = total.per_step_s * 1000.0 if total is not None else None
            rows.append(
                (
                    Cell(v.name),
                    Cell(v.llm or "–"),
                    cells[0],
                    cells[1],
                    cells[3],
                    Cell(f"{m.llm_calls:.1f}"),
                    Cell(f"{m.llm_tokens:.0f}"),
                    Cell(f"{step_ms:.0f}" if step_ms else "–"),
                    Cell(str(m.episodes)),
                )
            )
    return Table(
        "llm",
        "Swapping the LLM / VLM",
        (
            "Variant",
            "Engine / model",
            "SR (%)",
            "SPL (%)",
            "DTG (m)",
            "LLM calls",
            "Tokens",
            "ms/step",
            "Episodes",
        ),
        tuple(rows),
        "LLM calls and tokens (prompt + completion) are means per episode; ms/step is the "
        "mean wall time of a step. 95 % CIs in brackets; best in bold.",
        text_columns=2,
    )


def timing_table(results: Results) -> Table | None:
    """The paper's time table: per component (rows) and variant (columns), the mean time
    per call and the mean calls per episode (the paper's "frequency"); None when no record
    has timings."""
    ms = [variant_metrics(results, v.name) for v in results.variants]
    ms = [m for m in ms if m.timings]
    if not ms:
        return None
    names = {c for m in ms for c in m.timings}
    comps = [c for c in TIMING_COMPONENTS if c in names] + sorted(names - set(TIMING_COMPONENTS))
    rows = []
    for c in comps:
        cells = [Cell(TIMING_COMPONENTS.get(c, c.replace("_", " ")))]
        for m in ms:
            t = m.timings.get(c)
            if t is None or t.calls_per_episode <= 0:
                cells.append(Cell("–"))
                continue
            cells.append(
                Cell(
                    f"{1000 * t.per_call_s:.1f} ms × {t.calls_per_episode:.1f}",
                    title=f"{t.per_episode_s:.2f} s per episode, "
                    f"{1000 * t.per_step_s:.1f} ms per step",
                )
            )
        rows.append(tuple(cells))
    return Table(
        "timing",
        "Time per component",
        ("Component", *[m.variant for m in ms]),
        tuple(rows),
        "Mean wall time per call × mean calls per episode (the paper's time and frequency); "
        "where the results do not count calls, a call is a step.",
    )


def failure_breakdown(records: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Failed episodes per kind (:data:`FAILURE_KINDS`, then :data:`UNCLASSIFIED` if any)."""
    counts = Counter(k for r in records if (k := failure_of(r)) is not None)
    out = {k: counts.get(k, 0) for k in FAILURE_KINDS}
    if counts.get(UNCLASSIFIED):
        out[UNCLASSIFIED] = counts[UNCLASSIFIED]
    return out


def detection_split(counts: Mapping[str, int]) -> tuple[float, float] | None:
    """(detection share, other share) of the classified failures, in [0, 1]; None when no
    failure is classified. Detection = :data:`DETECTION_FAILURES`."""
    det = sum(counts.get(k, 0) for k in DETECTION_FAILURES)
    other = sum(counts.get(k, 0) for k in FAILURE_KINDS if k not in DETECTION_FAILURES)
    total = det + other
    return None if total == 0 else (det / total, other / total)


def failure_table(results: Results) -> Table:
    """Failure breakdown per variant: failed/total episodes, failures of each kind (count
    and share of the failures), and the detection / other split."""
    any_unclassified = any(failure_of(r) == UNCLASSIFIED for r in results.records)
    kinds = list(FAILURE_KINDS) + ([UNCLASSIFIED] if any_unclassified else [])
    rows = []
    for v in results.variants:
        rs = results.of(v.name)
        counts = failure_breakdown(rs)
        failed = sum(counts.values())
        cells = [Cell(v.name), Cell(f"{failed}/{len(rs)}")]
        for k in kinds:
            c = counts.get(k, 0)
            cells.append(Cell(f"{c} ({100 * c / failed:.0f} %)" if failed and c else str(c)))
        split = detection_split(counts)
        cells.append(Cell("–" if split is None else f"{100 * split[0]:.1f} / {100 * split[1]:.1f}"))
        rows.append(tuple(cells))
    return Table(
        "failures",
        "Failure breakdown",
        ("Variant", "Failed", *[k.replace("_", " ") for k in kinds], "Detection / other (%)"),
        tuple(rows),
        "never detected: the target category was never (correctly) detected; wrong object: "
        "stopped at a wrong object; timeout: the step budget ran out; stuck: no progress; "
        "unreachable: the target could not be reached. Detection = never detected + wrong "
        "object; other = timeout + stuck + unreachable (the paper's 35.7 % / 64.3 % split).",
    )


def failure_analysis_table(results: Results) -> Table | None:
    """The failure analysis per variant (:func:`cognav.eval.aggregate.failure_analysis`):
    how far each failed episode got (never in view, in view but never detected, detected
    but never a true candidate, a true candidate not reached), false candidates, and where
    the failed episodes' steps went; None when no record carries diagnostics."""
    rows = []
    for v in results.variants:
        fa = failure_analysis(results.of(v.name))
        if not fa["failed_means"]["episodes"] and not fa["all"]["episodes"]:
            continue
        fm = fa["failed_means"]
        per_state = fm["steps_per_state"] or {}
        states = " · ".join(f"{k} {per_state[k]:.0f}" for k in per_state)

        def num(x: float | None, fmt: str = "{:.1f}") -> str:
            return "–" if x is None else fmt.format(x)

        paths = (
            "–"
            if fm["verify_path_m"] is None
            else f"{fm['verify_path_m']:.1f} / {num(fm['confirm_path_m'])}"
        )
        rows.append(
            (
                Cell(v.name),
                Cell(f"{fa['failed']}/{fa['all']['episodes']}"),
                *[Cell(str(fa["stages"][k])) for k in FAILURE_STAGES],
                Cell(str(fa["false_candidate"])),
                Cell(states or "–"),
                Cell(paths),
                Cell(num(fm["goal_switches"])),
                Cell(num(fm["flip_flops"])),
            )
        )
    if not rows:
        return None
    return Table(
        "failure_analysis",
        "Failure analysis",
        (
            "Variant",
            "Failed",
            "never in view",
            "in view, never detected",
            "detected, no true candidate",
            "true candidate, not reached",
            "false candidate",
            "steps per state (failed, mean)",
            "CV / TC path (m)",
            "goal switches",
            "flip-flops",
        ),
        tuple(rows),
        "Over the failed episodes: the furthest each got — the target never in the camera's "
        "view (simulator truth), in view but never correctly detected, detected but no mapped "
        "target-labelled object ever on a true target, or a true candidate mapped and not "
        "reached; false candidate: a mapped target-labelled object far from every target at "
        "some point. Means per failed episode: steps in each cognitive state, metres walked in "
        "Candidate Verification / Target Confirmation, goal switches, and flip-flops "
        "(decisions returning to a goal abandoned earlier).",
    )


_TIMELINE_FIELDS = (
    "target_first_visible_step",
    "target_first_detected_step",
    "target_first_candidate_step",
)


def timeline_table(results: Results) -> Table | None:
    """Where the steps go on the episodes that every variant solves (those with the
    diagnostics of :func:`failure_analysis_table`, at least one success and all the
    episodes of the fullest one): per variant, the mean step at which the target was first
    in view, first correctly detected and first a true candidate, the mean number of steps
    from that candidate to the end, the mean episode length (steps) and path (m). None when
    no episode is solved by all of them."""
    names = [
        v.name
        for v in results.variants
        if any(r.get("success") for r in results.of(v.name))
        and any(r.get("target_first_visible_step") is not None for r in results.of(v.name))
    ]
    sets = episode_sets(results)
    names = [n for n in names if n not in _partial_variants(sets, names)]
    if not names:
        return None
    solved: dict[str, dict[tuple[str, str], Mapping[str, Any]]] = {
        n: {
            (str(r["scene"]), str(r["episode_id"])): r
            for r in results.of(n)
            if r.get("success") and all(r.get(f) is not None for f in _TIMELINE_FIELDS)
        }
        for n in names
    }
    common = set.intersection(*(set(d) for d in solved.values()))
    if not common:
        return None
    rows = []
    for n in names:
        rs = [solved[n][k] for k in sorted(common)]

        def mean(values: Iterable[float]) -> float:
            vals = list(values)
            return sum(vals) / len(vals)

        first = [mean(float(r[f]) for r in rs) for f in _TIMELINE_FIELDS]
        after = mean(float(r["steps"]) - float(r["target_first_candidate_step"]) for r in rs)
        steps = mean(float(r["steps"]) for r in rs)
        path = mean(float(r.get("path_length") or 0.0) for r in rs)
        rows.append(
            (
                Cell(n),
                *[Cell(f"{x:.0f}") for x in first],
                Cell(f"{after:.0f}"),
                Cell(f"{steps:.0f}"),
                Cell(f"{path:.1f}"),
            )
        )
    return Table(
        "timeline",
        f"Where the steps go (the {len(common)} episode{'s' if len(common) != 1 else ''} "
        "every variant solves)",
        (
            "Variant",
            "first in view (step)",
            "first detected",
            "first true candidate",
            "steps after it",
            "steps",
            "path (m)",
        ),
        tuple(rows),
        "Means over the episodes that every variant here solves: the step at which the "
        "target was first in the camera's view (simulator truth), first correctly detected, "
        "and first a mapped true candidate; the steps from that candidate to the stop; the "
        "episode's steps and path length.",
    )


def all_tables(results: Results) -> list[Table]:
    """Every table that the results support, in report order."""
    tables: list[Table | None] = [
        comparison_table(results),
        *subset_comparison_tables(results),
        category_table(results),
        state_ablation_table(results),
        prompt_ablation_table(results),
        llm_table(results),
        timing_table(results),
        failure_table(results),
        failure_analysis_table(results),
        timeline_table(results),
    ]
    return [t for t in tables if t is not None]


def tables_markdown(results: Results) -> str:
    """All tables as one Markdown document (for a README's Results section)."""
    head = f"## Results: {results.name}\n\n{len(results.records)} episodes, "
    head += f"{len(results.variants)} variant(s).\n\n"
    return head + "\n".join(t.to_markdown() for t in all_tables(results))


def tables_html(results: Results) -> str:
    """All tables as HTML fragments, one after another."""
    return "\n".join(t.to_html() for t in all_tables(results))
