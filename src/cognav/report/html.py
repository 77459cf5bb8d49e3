"""``cognav report DIR``: a static HTML report of a results folder.

:func:`build_report` writes one folder (default ``DIR/report/``) that opens from disk with
no server and no network: ``index.html`` (inline CSS and JavaScript, no CDN), the tables
of :mod:`cognav.report.tables` (also as ``tables.md``), the figures of
:mod:`cognav.report.plots` under ``figures/``, and an episode viewer whose data and images
lie under ``viewer/``: ``viewer/<k>.js`` (one per episode, loaded on demand with a
``<script>`` tag, which browsers allow from ``file://``), ``viewer/<k>/frames/NNN.jpg`` and
``viewer/<k>/maps/NNN.png`` (copied, or hard-linked, from the results folder).

The viewer has an episode picker, a step slider that swaps the first-person frame and the
top-down cognitive map, the trajectory up to the step (drawn from the path), a strip of
the cognitive state at every step, the current state, and the decision in force at the
step with the prompt and answer of each of its LLM exchanges. The URL fragment
``#episode=KEY&step=N`` (KEY: ``variant/episode_id``, an episode id, or the picker index)
opens an episode at a step; ``&view=viewer`` hides the other sections; ``&selftest=1``
runs a check that the slider swaps the frame and writes ``pass`` or the problem into
``#selftest[data-result]``.
"""

from __future__ import annotations

import html
import json
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cognav.core.errors import CognavError
from cognav.core.redact import redact
from cognav.report.plots import (
    FAILURE_COLOURS,
    STATE_COLOURS,
    episode_states,
    plot_failures,
    plot_sr_spl,
    plot_state_dynamics,
    read_trace,
    step_images,
)
from cognav.report.tables import (
    STATE_NAMES,
    Results,
    Table,
    all_tables,
    failure_of,
    load_results,
    tables_markdown,
)

REPORT_DIR = "report"
MARKER = ".cognav-report"


def build_report(results_dir: str | Path, out_dir: str | Path | None = None) -> Path:
    """Write the report of ``results_dir`` into ``out_dir`` (default ``results_dir/report``)
    and return the path of its ``index.html``.

    Re-running replaces an earlier report in the same folder (its ``viewer/`` and
    ``figures/`` are removed only when the folder carries the report's marker file).

    Raises:
        InputFileError: the results folder, its results.jsonl or a trace.json is missing
            or corrupt (see :func:`cognav.report.tables.load_results`).
        CognavError: ``out_dir`` exists and is not a folder.
    """
    results = load_results(results_dir)
    out = Path(out_dir) if out_dir is not None else results.root / REPORT_DIR
    if out.exists() and not out.is_dir():
        raise CognavError(f"{out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    if (out / MARKER).exists():
        for sub in ("viewer", "figures"):
            shutil.rmtree(out / sub, ignore_errors=True)
    (out / MARKER).write_text("written by cognav report; viewer/ and figures/ are replaced\n")

    tables = all_tables(results)
    (out / "tables.md").write_text(tables_markdown(results))
    figures = _figures(results, out / "figures")
    index = _write_viewer(results, out / "viewer")
    page = _page(results, tables, figures, index)
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


# --------------------------------------------------------------------------- figures


def _figures(results: Results, folder: Path) -> dict[str, list[tuple[str, str]]]:
    """Section -> [(caption, path relative to index.html)]."""
    figs: dict[str, list[tuple[str, str]]] = {"summary": [], "failures": [], "states": []}
    p = plot_sr_spl(results, folder / "sr_spl.png")
    figs["summary"].append(("SR, SPL and SoftSPL per variant (95 % CI)", _rel(p, folder)))
    f = plot_failures(results, folder / "failures.png")
    if f is not None:
        figs["failures"].append(("Failure breakdown per variant", _rel(f, folder)))
    for i, v in enumerate(results.variants):
        s = plot_state_dynamics(results, v.name, folder / f"states_{i}.png")
        if s is not None:
            figs["states"].append((v.name, _rel(s, folder)))
    return figs


def _rel(path: Path, folder: Path) -> str:
    return f"{folder.name}/{path.relative_to(folder).as_posix()}"


# --------------------------------------------------------------------------- viewer data


def _link_or_copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _path_xyyaw(raw: Any) -> list[list[float]]:
    """A trace's path as [[x, y, yaw], ...] (metres, radians); accepts [x, y, yaw] lists
    or {x, y, yaw} mappings; anything else is dropped."""
    out: list[list[float]] = []
    if not isinstance(raw, list):
        return out
    for p in raw:
        if isinstance(p, Mapping):
            vals = [p.get("x"), p.get("y"), p.get("yaw", 0.0)]
        elif isinstance(p, list | tuple) and len(p) >= 2:
            vals = [p[0], p[1], p[2] if len(p) > 2 else 0.0]
        else:
            continue
        nums = [v for v in vals if isinstance(v, int | float)]
        if len(nums) == len(vals):
            out.append([round(float(v), 4) for v in nums])
    return out


def _text(value: Any) -> str:
    if isinstance(value, str):
        return value
    return json.dumps(value, indent=2, ensure_ascii=False, default=str)


def _decisions(raw: Any) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    if not isinstance(raw, list):
        return out
    for d in raw:
        if not isinstance(d, Mapping):
            continue
        exchanges = []
        for e in d.get("exchanges") or []:
            if not isinstance(e, Mapping):
                continue
            msgs = []
            for m in e.get("messages") or []:
                if isinstance(m, Mapping):
                    msgs.append(
                        {"role": str(m.get("role", "")), "content": _text(m.get("content"))}
                    )
                else:
                    msgs.append({"role": "", "content": _text(m)})
            exchanges.append(
                {
                    "query": str(e.get("query", "")),
                    "messages": msgs,
                    "answer": _text(e.get("answer")),
                }
            )
        goal = d.get("goal_xy")
        out.append(
            {
                "step": int(d.get("step", 0) or 0),
                "state": str(d.get("state", "")),
                "landmark": d.get("landmark"),
                "instance": d.get("instance"),
                "goal_xy": [float(goal[0]), float(goal[1])]
                if isinstance(goal, list | tuple) and len(goal) >= 2
                else None,
                "reason": str(d.get("reason", "") or ""),
                "engine": str(d.get("engine", "") or ""),
                "fallback": d.get("fallback"),
                "exchanges": exchanges,
            }
        )
    return sorted(out, key=lambda d: int(d["step"]))


def _write_viewer(results: Results, folder: Path) -> list[dict[str, Any]]:
    """Write ``viewer/<k>.js`` and the episode images; return the picker index."""
    index: list[dict[str, Any]] = []
    for r in results.records:
        d = results.episode_dir(r)
        if d is None:
            continue
        trace = read_trace(d) or {}
        frames, maps = step_images(d / "frames"), step_images(d / "maps")
        if not trace and not frames and not maps:
            continue
        k = len(index)
        payload_images: dict[str, list[list[Any]]] = {"frames": [], "maps": []}
        for kind, images in (("frames", frames), ("maps", maps)):
            for step, src in images:
                _link_or_copy(src, folder / str(k) / kind / src.name)
                payload_images[kind].append([step, f"viewer/{k}/{kind}/{src.name}"])
        entry = {
            "k": k,
            "key": f"{r['variant']}/{r['episode_id']}",
            "variant": r["variant"],
            "scene": r["scene"],
            "episode_id": r["episode_id"],
            "category": r["object_category"],
            "success": bool(r["success"]),
            "spl": round(float(r["spl"]), 4),
            "steps": int(r["steps"]),
            "failure": failure_of(r),
        }
        payload = {
            **entry,
            "target": str(trace.get("target") or r["object_category"]),
            "states": episode_states(results, r) or [],
            "path": _path_xyyaw(trace.get("path")),
            "decisions": _decisions(trace.get("decisions")),
            **payload_images,
        }
        folder.mkdir(parents=True, exist_ok=True)
        body = json.dumps(redact(payload), ensure_ascii=False, separators=(",", ":"))
        (folder / f"{k}.js").write_text(f"cognavEpisodeLoaded({k},{body});\n", encoding="utf-8")
        index.append({**entry, "frames": len(frames), "maps": len(maps)})
    return index


# --------------------------------------------------------------------------- the page


_SECTION_TITLES: Mapping[str, str] = {
    "comparison": "Comparison",
    "per_category": "Per category",
    "state_ablation": "State ablation",
    "prompt_ablation": "Prompt ablation",
    "llm": "LLM / VLM",
    "timing": "Time",
    "failures": "Failures",
}
_MISSING_NOTES: Mapping[str, str] = {
    "state_ablation": "state ablation (needs CogNav variants that differ only in `states`)",
    "prompt_ablation": "prompt ablation (needs CogNav variants that differ only in "
    "`prompt_ablation`)",
    "llm": "LLM/VLM swap (needs CogNav variants that differ only in engine, LLM or VLM)",
    "timing": "time table (needs per-episode `timings`)",
}


def _json_script(value: Any) -> str:
    """JSON safe inside a ``<script>`` element."""
    text = json.dumps(value, ensure_ascii=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _figure_html(figs: Sequence[tuple[str, str]]) -> str:
    return "\n".join(
        f'<figure><img src="{html.escape(src)}" alt="{html.escape(cap)}" loading="lazy">'
        f"<figcaption>{html.escape(cap)}</figcaption></figure>"
        for cap, src in figs
    )


def _page(
    results: Results,
    tables: Sequence[Table],
    figures: Mapping[str, Sequence[tuple[str, str]]],
    index: Sequence[Mapping[str, Any]],
) -> str:
    by_key = {t.key: t for t in tables}
    sections: list[tuple[str, str, str]] = []  # (id, title, body)
    for key, title in _SECTION_TITLES.items():
        t = by_key.get(key)
        if t is None:
            continue
        body = f'<div class="table-wrap">{t.to_html()}</div>'
        if key == "comparison":
            body += _figure_html(figures.get("summary", []))
        if key == "failures":
            body += _figure_html(figures.get("failures", []))
        sections.append((key, title, body))
    missing = [note for key, note in _MISSING_NOTES.items() if key not in by_key]
    if missing and sections:
        items = "; ".join(html.escape(m) for m in missing)
        sid, title, content = sections[0]
        note = f'<p class="absent" id="absent">Not in this results folder: {items}.</p>'
        sections[0] = (sid, title, content + note)
    state_figs = figures.get("states", [])
    if state_figs:
        parts = []
        for i, (cap, src) in enumerate(state_figs):
            opened = " open" if i == 0 else ""
            parts.append(
                f"<details{opened}><summary>{html.escape(cap)}</summary>"
                f'<img class="wide" src="{html.escape(src)}" alt="state ratio and entropy, '
                f'{html.escape(cap)}" loading="lazy"></details>'
            )
        intro = (
            "<p>The share of each cognitive state among the episodes still running, per "
            "time-step bin and object category, and the entropy of that distribution "
            "(the paper's Fig. 6).</p>"
        )
        sections.append(("states", "State dynamics", intro + "".join(parts)))
    sections.append(("viewer", "Episode viewer", _VIEWER_HTML if index else _NO_VIEWER_HTML))

    nav = "".join(f'<a href="#sec-{sid}">{html.escape(title)}</a>' for sid, title, _ in sections)
    body = "\n".join(
        f'<section id="sec-{sid}"><h2>{html.escape(title)}</h2>\n{content}</section>'
        for sid, title, content in sections
    )
    n_ep = len(results.records)
    n_succ = sum(bool(r["success"]) for r in results.records)
    sub = (
        f"{n_ep} episodes ({n_succ} successful), {len(results.variants)} variant(s), "
        f"{len(results.categories())} categories · {len(index)} with traces · "
        f"generated {time.strftime('%Y-%m-%d %H:%M')} from {results.root.resolve()}"
    )
    config = {
        "stateColours": dict(STATE_COLOURS),
        "stateNames": dict(STATE_NAMES),
        "failureColours": dict(FAILURE_COLOURS),
    }
    return _TEMPLATE.format(
        title=html.escape(f"cognav report — {results.name}"),
        name=html.escape(results.name),
        sub=html.escape(sub),
        nav=nav,
        body=body,
        css=_CSS,
        js=_JS,
        index=_json_script(list(index)),
        config=_json_script(config),
    )


_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="cognav report">
<title>{title}</title>
<style>{css}</style>
</head>
<body>
<header>
<div class="brand">cognav report <span class="suite">{name}</span></div>
<div class="sub">{sub}</div>
<nav>{nav}</nav>
</header>
<main>
{body}
</main>
<script type="application/json" id="cognav-index">{index}</script>
<script type="application/json" id="cognav-config">{config}</script>
<script>{js}</script>
</body>
</html>
"""

_NO_VIEWER_HTML = (
    '<p class="absent">No episode traces in this results folder: run the suite with '
    "<code>save_traces: true</code> (and <code>save_frames: true</code> for the "
    "first-person frames and cognitive maps).</p>"
)

_VIEWER_HTML = """
<div class="controls">
  <label>Episode <select id="episode"></select></label>
  <button id="prev" type="button" title="previous step (←)">◀</button>
  <button id="play" type="button" title="play / pause (space)">▶ play</button>
  <button id="next" type="button" title="next step (→)">▶</button>
  <input type="range" id="step" min="0" max="0" value="0" aria-label="step">
  <span id="step-label" class="step-label">step 0</span>
</div>
<div id="episode-info" class="episode-info"></div>
<div id="strip" class="strip" title="cognitive state at each step (click to jump)">
  <div id="strip-bar" class="strip-bar"></div><div id="strip-marker" class="strip-marker"></div>
</div>
<div id="strip-legend" class="legend"></div>
<div class="panels">
  <figure class="panel"><figcaption>First-person view</figcaption>
    <img id="frame" alt="first-person frame"><div id="frame-none" class="none">no frames saved
    (<code>save_frames: true</code>)</div></figure>
  <figure class="panel"><figcaption>Cognitive map</figcaption>
    <img id="map" alt="top-down cognitive map"><div id="map-none" class="none">no map images
    saved (<code>save_frames: true</code>)</div></figure>
  <figure class="panel"><figcaption>Trajectory (top-down, metres)</figcaption>
    <svg id="traj" xmlns="http://www.w3.org/2000/svg"></svg></figure>
</div>
<div class="decision-row">
  <div class="decision">
    <div class="state-line">State <span id="state" class="state-badge">–</span>
      <span id="state-name" class="state-name"></span></div>
    <div id="decision"></div>
  </div>
  <div class="decision-list"><h3>Decisions</h3><ol id="decisions"></ol></div>
</div>
<div id="selftest" data-result=""></div>
"""

_CSS = """
:root { --ink:#1f2430; --muted:#5b6475; --line:#e3e6eb; --bg:#f4f5f8; --accent:#2f5aa8; }
* { box-sizing: border-box; }
body { margin:0; background:var(--bg); color:var(--ink);
  font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
header { background:#1f2a44; color:#fff; padding:14px 28px 10px; }
header .brand { font-size:20px; font-weight:650; letter-spacing:.2px; }
header .suite { font-weight:400; opacity:.85; margin-left:8px; }
header .sub { font-size:12.5px; opacity:.75; margin-top:2px; }
header nav { margin-top:8px; display:flex; flex-wrap:wrap; gap:4px 16px; }
header nav a { color:#cfe0ff; text-decoration:none; font-size:13px; }
header nav a:hover { text-decoration:underline; }
main { max-width:1280px; margin:0 auto; padding:6px 20px 48px; }
section { background:#fff; border-radius:8px; box-shadow:0 1px 3px rgba(20,30,60,.09);
  padding:12px 20px 16px; margin:16px 0; }
h2 { font-size:17px; margin:4px 0 10px; }
h3 { font-size:14px; margin:0 0 6px; }
.table-wrap { overflow-x:auto; }
table.cognav-table { border-collapse:collapse; font-size:13px; margin:2px 0 4px; }
table.cognav-table caption { text-align:left; font-weight:600; padding:0 0 6px;
  color:var(--muted); }
table.cognav-table th, table.cognav-table td { padding:4px 12px;
  border-bottom:1px solid var(--line);
  text-align:right; white-space:nowrap; font-variant-numeric: tabular-nums; }
table.cognav-table th { background:#f0f3f8; font-weight:600; border-bottom:2px solid #d5dbe5; }
table.cognav-table th.txt, table.cognav-table td.txt { text-align:left; }
table.cognav-table tbody tr:nth-child(even) { background:#fafbfd; }
table.cognav-table tbody tr:hover { background:#eef3fc; }
.table-note { color:var(--muted); font-size:12px; margin:4px 0 8px; max-width:980px; }
figure { margin:10px 0; }
figure img { max-width:100%; height:auto; border:1px solid var(--line); border-radius:4px; }
figcaption { color:var(--muted); font-size:12px; }
img.wide { max-width:100%; height:auto; display:block; margin:6px 0; }
details summary { cursor:pointer; font-weight:600; margin:6px 0; }
ul.absent, p.absent { color:var(--muted); font-size:13px; }
code { background:#f0f2f6; padding:0 3px; border-radius:3px; font-size:12px; }
.controls { display:flex; align-items:center; gap:8px; flex-wrap:wrap; }
.controls select { max-width:520px; font-size:13px; padding:3px 4px; }
.controls button { font-size:13px; padding:3px 10px; border:1px solid #c7cedb; background:#f6f8fb;
  border-radius:4px; cursor:pointer; }
.controls button:hover { background:#e9eef7; }
#step { flex:1; min-width:220px; accent-color:var(--accent); }
.step-label { font-variant-numeric: tabular-nums; min-width:110px; color:var(--muted); }
.episode-info { margin:6px 0 4px; font-size:13px; color:var(--muted); }
.episode-info b { color:var(--ink); }
.ok { color:#1e8449; font-weight:600; } .fail { color:#c0392b; font-weight:600; }
.strip { position:relative; height:16px; margin:6px 0 2px; cursor:pointer;
  border:1px solid var(--line); border-radius:3px; overflow:hidden; background:#eee; }
.strip-bar { display:flex; height:100%; width:100%; }
.strip-bar div { height:100%; }
.strip-marker { position:absolute; top:0; bottom:0; width:2px; background:#111; margin-left:-1px; }
.strip-tick { position:absolute; top:0; height:5px; width:1px; background:rgba(0,0,0,.55); }
.legend { font-size:11.5px; color:var(--muted); display:flex; gap:12px; flex-wrap:wrap;
  margin-bottom:6px; }
.legend span::before { content:""; display:inline-block; width:10px; height:10px; margin-right:4px;
  vertical-align:-1px; border-radius:2px; background:var(--c); }
.panels { display:grid; grid-template-columns: minmax(0,1fr) minmax(0,1.25fr) minmax(0,1fr);
  align-items:start;
  gap:12px; }
.panel { margin:0; background:#fafbfd; border:1px solid var(--line); border-radius:6px;
  padding:6px; }
.panel img { width:100%; height:auto; display:block; border:none; }
.panel svg { width:100%; height:300px; display:block; background:#fff; }
.none { color:var(--muted); font-size:12.5px; padding:40px 8px; text-align:center; display:none; }
.decision-row { display:grid; grid-template-columns: minmax(0,2.2fr) minmax(0,1fr); gap:14px;
  margin-top:12px; }
.state-line { font-size:14px; margin-bottom:6px; }
.state-badge { display:inline-block; padding:1px 9px; border-radius:10px; color:#fff;
  font-weight:700;
  background:#888; margin:0 4px; }
.state-name { color:var(--muted); }
.decision .meta { font-size:13px; margin:4px 0 8px; }
.decision .meta span { margin-right:14px; }
.exchange { border:1px solid var(--line); border-radius:6px; margin:8px 0; padding:6px 10px;
  background:#fcfcfe; }
.exchange h4 { margin:0 0 4px; font-size:13px; }
.msg-role { font-size:11px; text-transform:uppercase; letter-spacing:.5px; color:var(--muted);
  margin-top:4px; }
pre { white-space:pre-wrap; word-break:break-word; font-size:12px; line-height:1.4;
  background:#f5f7fa;
  border-radius:4px; padding:6px 8px; margin:2px 0 6px; max-height:340px; overflow:auto; }
pre.answer { background:#eef7ee; }
.decision-list ol { margin:0; padding-left:0; list-style:none; max-height:520px; overflow:auto;
  font-size:12.5px; }
.decision-list li { padding:2px 6px; border-radius:4px; cursor:pointer; white-space:nowrap;
  overflow:hidden; text-overflow:ellipsis; }
.decision-list li:hover { background:#eef3fc; }
.decision-list li.current { background:#dde7fa; font-weight:600; }
.dot { display:inline-block; width:9px; height:9px; border-radius:50%; margin-right:5px;
  vertical-align:0; }
body.viewer-only main > section:not(#sec-viewer) { display:none; }
@media (max-width: 900px) { .panels, .decision-row { grid-template-columns: 1fr; } }
"""

_JS = r"""
(function () {
  "use strict";
  var INDEX = JSON.parse(document.getElementById("cognav-index").textContent);
  var CONFIG = JSON.parse(document.getElementById("cognav-config").textContent);
  var select = document.getElementById("episode");
  if (!select) { return; }
  var slider = document.getElementById("step");
  var data = {};
  var waiting = {};
  var ep = null;
  var step = 0;
  var timer = null;
  var SVGNS = "http://www.w3.org/2000/svg";

  function $(id) { return document.getElementById(id); }
  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    if (attrs) { for (var k in attrs) { e.setAttribute(k, attrs[k]); } }
    if (text !== undefined && text !== null) { e.textContent = String(text); }
    return e;
  }
  function svg(tag, attrs) {
    var e = document.createElementNS(SVGNS, tag);
    for (var k in attrs) { e.setAttribute(k, attrs[k]); }
    return e;
  }
  function colour(state) { return CONFIG.stateColours[state] || "#888"; }
  function has(v) { return v !== null && v !== undefined; }

  // ---- the picker, grouped by variant
  var groups = {};
  INDEX.forEach(function (e) {
    if (!groups[e.variant]) {
      groups[e.variant] = el("optgroup", {label: e.variant});
      select.appendChild(groups[e.variant]);
    }
    var mark = e.success ? "\u2713" : "\u2717";
    var label = e.episode_id + " \u00b7 " + e.category + " \u00b7 " + mark +
      (e.failure ? " " + e.failure.replace(/_/g, " ") : "") + " \u00b7 " + e.steps + " steps";
    groups[e.variant].appendChild(el("option", {value: String(e.k)}, label));
  });
  var legend = $("strip-legend");
  Object.keys(CONFIG.stateNames).forEach(function (s) {
    var span = el("span", {style: "--c:" + colour(s)}, s + " " + CONFIG.stateNames[s]);
    legend.appendChild(span);
  });

  // ---- loading an episode's data (a script tag works from file://)
  function load(k, then) {
    if (data[k]) { then(data[k]); return; }
    (waiting[k] = waiting[k] || []).push(then);
    if (waiting[k].length > 1) { return; }
    var s = el("script", {src: "viewer/" + k + ".js"});
    s.onerror = function () {
      $("episode-info").textContent = "could not load viewer/" + k + ".js";
    };
    document.head.appendChild(s);
  }
  window.cognavEpisodeLoaded = function (k, d) {
    data[k] = d;
    (waiting[k] || []).forEach(function (f) { f(d); });
    waiting[k] = [];
  };

  function lastSteps(d) {
    var n = Math.max(d.states.length, d.path.length - 1, d.steps, 0);
    d.frames.concat(d.maps).forEach(function (p) { n = Math.max(n, p[0]); });
    return n;
  }
  function latest(list, t) {   // the last [step, x] with step <= t (else the first)
    var lo = 0, hi = list.length - 1, best = -1;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (list[mid][0] <= t) { best = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return list.length ? list[best < 0 ? 0 : best] : null;
  }
  function stateAt(d, t) {
    if (!d.states.length) { return null; }
    return d.states[Math.min(t, d.states.length - 1)];
  }
  function decisionIndexAt(d, t) {
    var best = -1;
    for (var i = 0; i < d.decisions.length; i++) { if (d.decisions[i].step <= t) { best = i; } }
    return best;
  }

  function show(k, t) {
    load(k, function (d) {
      ep = d;
      select.value = String(k);
      slider.max = String(lastSteps(d));
      drawInfo(d);
      drawStrip(d);
      drawDecisionList(d);
      drawTrajectoryBase(d);
      setStep(t === undefined ? 0 : t, true);
    });
  }

  function drawInfo(d) {
    var info = $("episode-info");
    info.innerHTML = "";
    info.appendChild(el("b", null, d.variant));
    info.appendChild(document.createTextNode(" \u00b7 scene " + d.scene + " \u00b7 episode " +
      d.episode_id + " \u00b7 find a "));
    info.appendChild(el("b", null, d.target));
    info.appendChild(document.createTextNode(" \u00b7 "));
    info.appendChild(el("span", {"class": d.success ? "ok" : "fail"},
      d.success ? "success"
        : "failure" + (d.failure ? " (" + d.failure.replace(/_/g, " ") + ")" : "")));
    info.appendChild(document.createTextNode(" \u00b7 SPL " + d.spl.toFixed(2) + " \u00b7 " +
      d.steps + " steps \u00b7 " + d.decisions.length + " decisions"));
  }

  function drawStrip(d) {
    var bar = $("strip-bar");
    bar.innerHTML = "";
    var strip = $("strip");
    Array.prototype.slice.call(strip.querySelectorAll(".strip-tick")).forEach(function (x) {
      x.remove();
    });
    var n = Math.max(1, lastSteps(d) + 1);
    var i = 0;
    while (i < d.states.length) {
      var j = i;
      while (j < d.states.length && d.states[j] === d.states[i]) { j++; }
      var seg = el("div", {title: d.states[i] + " steps " + i + "\u2013" + (j - 1)});
      seg.style.width = (100 * (j - i) / n) + "%";
      seg.style.background = colour(d.states[i]);
      bar.appendChild(seg);
      i = j;
    }
    d.decisions.forEach(function (dec) {
      var tick = el("div", {"class": "strip-tick"});
      tick.style.left = (100 * dec.step / n) + "%";
      strip.appendChild(tick);
    });
  }

  function drawDecisionList(d) {
    var ol = $("decisions");
    ol.innerHTML = "";
    d.decisions.forEach(function (dec, i) {
      var li = el("li", {"data-i": String(i)});
      var dot = el("span", {"class": "dot"});
      dot.style.background = colour(dec.state);
      li.appendChild(dot);
      var goal = has(dec.landmark) ? " \u2192 landmark " + dec.landmark : "";
      if (has(dec.instance)) { goal += " (instance " + dec.instance + ")"; }
      li.appendChild(document.createTextNode("step " + dec.step + " \u00b7 " + dec.state + goal +
        (dec.exchanges.length ? " \u00b7 " + dec.exchanges.length + " LLM" : "")));
      li.title = dec.reason;
      li.addEventListener("click", function () { stop(); setStep(dec.step); });
      ol.appendChild(li);
    });
    if (!d.decisions.length) { ol.appendChild(el("li", null, "no decisions recorded")); }
  }

  // ---- trajectory (SVG, y up)
  var traj = {bounds: null};
  function drawTrajectoryBase(d) {
    var box = $("traj");
    box.innerHTML = "";
    var pts = d.path.slice();
    d.decisions.forEach(function (dec) { if (dec.goal_xy) { pts.push(dec.goal_xy); } });
    if (!pts.length) {
      var t = svg("text", {x: "10", y: "20", "font-size": "12", fill: "#5b6475"});
      t.textContent = "no path recorded";
      box.appendChild(t);
      box.removeAttribute("viewBox");
      traj.bounds = null;
      return;
    }
    var xs = pts.map(function (p) { return p[0]; }), ys = pts.map(function (p) { return p[1]; });
    var x0 = Math.min.apply(null, xs) - 0.6, x1 = Math.max.apply(null, xs) + 0.6;
    var y0 = Math.min.apply(null, ys) - 1.0, y1 = Math.max.apply(null, ys) + 0.6;
    var w = Math.max(x1 - x0, 1.5), h = Math.max(y1 - y0, 1.5);
    box.setAttribute("viewBox", x0 + " " + (-y0 - h) + " " + w + " " + h);
    box.setAttribute("preserveAspectRatio", "xMidYMid meet");
    traj.bounds = [x0, y0, w, h];
    var g = svg("g", {transform: "scale(1,-1)"});
    for (var gx = Math.ceil(x0); gx <= x0 + w; gx++) {
      g.appendChild(svg("line", {x1: gx, y1: y0, x2: gx, y2: y0 + h, stroke: "#eef0f4",
        "stroke-width": 1, "vector-effect": "non-scaling-stroke"}));
    }
    for (var gy = Math.ceil(y0); gy <= y0 + h; gy++) {
      g.appendChild(svg("line", {x1: x0, y1: gy, x2: x0 + w, y2: gy, stroke: "#eef0f4",
        "stroke-width": 1, "vector-effect": "non-scaling-stroke"}));
    }
    var all = d.path.map(function (p) { return p[0] + "," + p[1]; }).join(" ");
    g.appendChild(svg("polyline", {points: all, fill: "none", stroke: "#c9ced8",
      "stroke-width": 1.5, "stroke-dasharray": "4 3", "vector-effect": "non-scaling-stroke"}));
    g.appendChild(svg("polyline", {id: "traj-done", points: "", fill: "none", stroke: "#d62728",
      "stroke-width": 2.2, "vector-effect": "non-scaling-stroke", "stroke-linejoin": "round"}));
    d.decisions.forEach(function (dec, i) {
      if (!dec.goal_xy) { return; }
      g.appendChild(svg("rect", {x: dec.goal_xy[0] - 0.09, y: dec.goal_xy[1] - 0.09, width: 0.18,
        height: 0.18, fill: colour(dec.state), opacity: 0.8, "data-i": String(i)}));
    });
    if (d.path.length) {
      g.appendChild(svg("circle", {cx: d.path[0][0], cy: d.path[0][1], r: 0.14, fill: "#2ca02c"}));
    }
    g.appendChild(svg("circle", {id: "traj-goal", cx: 0, cy: 0, r: 0.26, fill: "none",
      stroke: "#111", "stroke-width": 1.5, "vector-effect": "non-scaling-stroke",
      visibility: "hidden"}));
    g.appendChild(svg("circle", {id: "traj-agent", cx: 0, cy: 0, r: 0.16, fill: "#d62728",
      stroke: "#fff", "stroke-width": 1.5, "vector-effect": "non-scaling-stroke"}));
    g.appendChild(svg("line", {id: "traj-heading", x1: 0, y1: 0, x2: 0, y2: 0, stroke: "#111",
      "stroke-width": 2, "vector-effect": "non-scaling-stroke"}));
    box.appendChild(g);
    var bar = svg("g", {});
    bar.appendChild(svg("line", {x1: x0 + 0.2, y1: -y0 - 0.25, x2: x0 + 1.2, y2: -y0 - 0.25,
      stroke: "#333", "stroke-width": 2, "vector-effect": "non-scaling-stroke"}));
    var label = svg("text", {x: x0 + 0.45, y: -y0 - 0.35, "font-size": Math.max(w, h) / 28,
      fill: "#333"});
    label.textContent = "1 m";
    bar.appendChild(label);
    box.appendChild(bar);
  }
  function drawTrajectoryStep(d, t, dec) {
    if (!traj.bounds || !d.path.length) { return; }
    var n = Math.min(t + 1, d.path.length);
    var done = d.path.slice(0, n).map(function (p) { return p[0] + "," + p[1]; }).join(" ");
    $("traj-done").setAttribute("points", done);
    var p = d.path[n - 1];
    var a = $("traj-agent"); a.setAttribute("cx", p[0]); a.setAttribute("cy", p[1]);
    var hd = $("traj-heading");
    hd.setAttribute("x1", p[0]); hd.setAttribute("y1", p[1]);
    hd.setAttribute("x2", p[0] + 0.4 * Math.cos(p[2]));
    hd.setAttribute("y2", p[1] + 0.4 * Math.sin(p[2]));
    var ring = $("traj-goal");
    if (dec && dec.goal_xy) {
      ring.setAttribute("cx", dec.goal_xy[0]); ring.setAttribute("cy", dec.goal_xy[1]);
      ring.setAttribute("visibility", "visible");
    } else { ring.setAttribute("visibility", "hidden"); }
  }

  function setImage(imgId, noneId, list, t) {
    var img = $(imgId), none = $(noneId);
    var hit = latest(list, t);
    if (!hit) {
      img.style.display = "none"; none.style.display = "block"; img.removeAttribute("src");
      return;
    }
    img.style.display = "block"; none.style.display = "none";
    if (img.getAttribute("src") !== hit[1]) { img.setAttribute("src", hit[1]); }
    img.title = "step " + hit[0];
  }

  function drawDecision(d, i) {
    var box = $("decision");
    box.innerHTML = "";
    Array.prototype.slice.call($("decisions").children).forEach(function (li) {
      li.classList.toggle("current", li.getAttribute("data-i") === String(i));
    });
    if (i < 0) {
      box.appendChild(el("p", {"class": "absent"}, "no decision yet at this step"));
      return;
    }
    var dec = d.decisions[i];
    var meta = el("div", {"class": "meta"});
    meta.appendChild(el("span", null, "decision at step " + dec.step));
    meta.appendChild(el("span", null, "state " + dec.state));
    function add(text, cls) { meta.appendChild(el("span", cls ? {"class": cls} : null, text)); }
    if (has(dec.landmark)) { add("landmark " + dec.landmark); }
    if (has(dec.instance)) { add("instance " + dec.instance); }
    if (dec.goal_xy) {
      add("goal (" + dec.goal_xy[0].toFixed(2) + ", " + dec.goal_xy[1].toFixed(2) + ") m");
    }
    if (dec.engine) { add("engine " + dec.engine); }
    if (dec.fallback) { add("fallback: " + dec.fallback, "fail"); }
    box.appendChild(meta);
    if (dec.reason) { box.appendChild(el("div", {"class": "reason"}, "Reason: " + dec.reason)); }
    if (!dec.exchanges.length) {
      box.appendChild(el("p", {"class": "absent"},
        "no LLM exchange (decided by the " + (dec.engine || "rule") + " engine)"));
    }
    dec.exchanges.forEach(function (x, j) {
      var div = el("div", {"class": "exchange"});
      div.appendChild(el("h4", null, "LLM query " + (j + 1) + ": " + x.query));
      var det = el("details", (j === 0 ? {open: ""} : null));
      var n = x.messages.length;
      var label = "prompt (" + n + " message" + (n === 1 ? "" : "s") + ")";
      det.appendChild(el("summary", null, label));
      x.messages.forEach(function (m) {
        det.appendChild(el("div", {"class": "msg-role"}, m.role || "message"));
        det.appendChild(el("pre", {"class": "prompt"}, m.content));
      });
      div.appendChild(det);
      div.appendChild(el("div", {"class": "msg-role"}, "answer"));
      div.appendChild(el("pre", {"class": "answer"}, x.answer));
      box.appendChild(div);
    });
  }

  var shownDecision = null;
  function setStep(t, force) {
    if (!ep) { return; }
    var max = parseInt(slider.max, 10);
    t = Math.max(0, Math.min(max, parseInt(t, 10) || 0));
    step = t;
    slider.value = String(t);
    $("step-label").textContent = "step " + t + " / " + max;
    $("strip-marker").style.left = (100 * t / Math.max(1, max + 1)) + "%";
    setImage("frame", "frame-none", ep.frames, t);
    setImage("map", "map-none", ep.maps, t);
    var s = stateAt(ep, t);
    var badge = $("state");
    badge.textContent = s || "\u2013";
    badge.style.background = s ? colour(s) : "#888";
    $("state-name").textContent = s ? (CONFIG.stateNames[s] || "") : "no states recorded";
    var i = decisionIndexAt(ep, t);
    var decKey = ep.k + ":" + i;
    if (force || decKey !== shownDecision) { drawDecision(ep, i); shownDecision = decKey; }
    drawTrajectoryStep(ep, t, i >= 0 ? ep.decisions[i] : null);
    writeHash();
  }

  function writeHash() {
    if (!ep) { return; }
    var h = "#episode=" + encodeURIComponent(ep.key) + "&step=" + step;
    if (document.body.classList.contains("viewer-only")) { h += "&view=viewer"; }
    try { history.replaceState(null, "", h); } catch (e) { /* file:// in some browsers */ }
  }
  function findEntry(v) {
    if (v === null || v === undefined) { return null; }
    for (var i = 0; i < INDEX.length; i++) { if (INDEX[i].key === v) { return INDEX[i]; } }
    for (var j = 0; j < INDEX.length; j++) { if (INDEX[j].episode_id === v) { return INDEX[j]; } }
    if (/^\d+$/.test(v) && INDEX[parseInt(v, 10)]) { return INDEX[parseInt(v, 10)]; }
    return null;
  }
  function stop() {
    if (timer) { clearInterval(timer); timer = null; $("play").textContent = "\u25b6 play"; }
  }
  function play() {
    if (timer) { stop(); return; }
    if (step >= parseInt(slider.max, 10)) { setStep(0); }
    $("play").textContent = "\u275a\u275a pause";
    timer = setInterval(function () {
      if (step >= parseInt(slider.max, 10)) { stop(); return; }
      setStep(step + 1);
    }, 125);
  }

  slider.addEventListener("input", function () { stop(); setStep(slider.value); });
  select.addEventListener("change", function () { stop(); show(parseInt(select.value, 10), 0); });
  $("prev").addEventListener("click", function () { stop(); setStep(step - 1); });
  $("next").addEventListener("click", function () { stop(); setStep(step + 1); });
  $("play").addEventListener("click", play);
  $("strip").addEventListener("click", function (ev) {
    var r = this.getBoundingClientRect();
    stop();
    setStep(Math.floor((ev.clientX - r.left) / r.width * (parseInt(slider.max, 10) + 1)));
  });
  document.addEventListener("keydown", function (ev) {
    var tag = ev.target && ev.target.tagName;
    if (tag === "SELECT" || (tag === "INPUT" && ev.target !== slider)) { return; }
    if (ev.key === "ArrowLeft") { stop(); setStep(step - 1); ev.preventDefault(); }
    if (ev.key === "ArrowRight") { stop(); setStep(step + 1); ev.preventDefault(); }
  });

  // ---- self-test: the slider must swap the frame (and the state line must follow)
  function selfTest(done) {
    var out = $("selftest");
    var problems = [];
    var d = ep;
    if (!d) { problems.push("no episode loaded"); }
    else if (d.frames.length < 2 && d.maps.length < 2) {
      problems.push("episode has fewer than 2 frames");
    }
    else {
      var list = d.frames.length >= 2 ? d.frames : d.maps;
      var id = d.frames.length >= 2 ? "frame" : "map";
      var keep = step;
      slider.value = String(list[0][0]);
      slider.dispatchEvent(new Event("input"));
      var a = $(id).getAttribute("src");
      slider.value = String(list[list.length - 1][0]);
      slider.dispatchEvent(new Event("input"));
      var b = $(id).getAttribute("src");
      if (a !== list[0][1]) { problems.push("step " + list[0][0] + " shows " + a); }
      var last = list[list.length - 1];
      if (b !== last[1]) { problems.push("step " + last[0] + " shows " + b); }
      if (a === b) { problems.push("the slider did not change the " + id); }
      if ($("step-label").textContent.indexOf("step " + last[0] + " ") !== 0) {
        problems.push("step label not updated");
      }
      setStep(keep);
    }
    out.setAttribute("data-result", problems.length ? problems.join("; ") : "pass");
    out.textContent = problems.length ? "self-test: " + problems.join("; ") : "";
    if (done) { done(); }
  }
  window.cognavSelfTest = selfTest;

  var params = new URLSearchParams(location.hash.replace(/^#/, ""));
  var viewerOnly = params.get("view") === "viewer";
  if (viewerOnly) { document.body.classList.add("viewer-only"); }
  var wanted = findEntry(params.get("episode")) || INDEX[0];
  var startStep = parseInt(params.get("step") || "0", 10) || 0;
  show(wanted.k, startStep);
  load(wanted.k, function () {
    if (params.get("episode") && !viewerOnly) {
      var sec = document.getElementById("sec-viewer");
      if (sec) { sec.scrollIntoView(); }
    }
    if (params.get("selftest")) { selfTest(); }
  });
})();
"""
