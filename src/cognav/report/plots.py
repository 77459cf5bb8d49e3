"""Figures of the paper from a results folder (matplotlib, PNG).

* :func:`plot_state_dynamics` — the paper's Fig. 6: the ratio of each cognitive state over
  time steps, per object category, and the state entropy over time steps;
* :func:`plot_failures` — the failure breakdown per variant (never detected, wrong object,
  timeout, stuck, unreachable) with the detection / other split;
* :func:`plot_sr_spl` — SR, SPL and SoftSPL per variant with 95 % confidence intervals.

Per-step states come from each record's ``states`` (``cognav eval``), or from the
episode's ``trace.json`` when the record has none. A state ratio at a time bin is the share
of (episode, step) pairs of the episodes still running in that bin that are in each state;
the entropy of that distribution is in bits (at most log2 5 ≈ 2.32 for five states).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle
from numpy.typing import NDArray

from cognav.core.errors import InputFileError
from cognav.report.tables import (
    DETECTION_FAILURES,
    FAILURE_KINDS,
    STATE_NAMES,
    STATES,
    UNCLASSIFIED,
    Results,
    detection_split,
    failure_breakdown,
    variant_metrics,
)

#: Image files of an episode folder's ``frames/`` and ``maps/``.
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".webp", ".gif")

#: One colour per cognitive state (the HTML viewer uses the same).
STATE_COLOURS: Mapping[str, str] = {
    "BS": "#4e79a7",
    "CS": "#59a14f",
    "OT": "#f28e2b",
    "CV": "#e15759",
    "TC": "#b07aa1",
}
FAILURE_COLOURS: Mapping[str, str] = {
    "never_detected": "#c0392b",
    "wrong_object": "#f1948a",
    "timeout": "#f5b041",
    "stuck": "#d4ac0d",
    "unreachable": "#48c9b0",
    UNCLASSIFIED: "#bab0ac",
}

#: Float arrays of this module (float64).
F64 = NDArray[np.float64]


def read_trace(episode_dir: Path) -> dict[str, Any] | None:
    """``trace.json`` of an episode folder, None when absent.

    Raises:
        InputFileError: the file is not a JSON object.
    """
    path = episode_dir / "trace.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputFileError(path, f"not valid JSON ({str(e).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise InputFileError(path, "expected a JSON object")
    return data


def step_images(folder: Path) -> list[tuple[int, Path]]:
    """(step, file) of the images in ``folder`` whose stem is a step number, by step."""
    if not folder.is_dir():
        return []
    out = []
    for f in folder.iterdir():
        if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES and f.stem.isdigit():
            out.append((int(f.stem), f))
    return sorted(out)


def episode_states(results: Results, record: Mapping[str, Any]) -> list[str] | None:
    """Per-step state codes of an episode: the record's ``states``, else its trace's."""
    states = record.get("states")
    if isinstance(states, list):
        return [str(s) for s in states]
    d = results.episode_dir(record)
    trace = read_trace(d) if d is not None else None
    if trace is not None and isinstance(trace.get("states"), list):
        return [str(s) for s in trace["states"]]
    return None


def state_ratio(state_lists: Sequence[Sequence[str]], bin_steps: int = 20) -> tuple[F64, F64]:
    """State ratios over time.

    Args:
        state_lists: per episode, the state code at each step.
        bin_steps: steps per time bin.

    Returns:
        ``(t, ratio)``: ``t`` (B,) the first step of each bin, ``ratio`` (B, 5) the share of
        each of :data:`STATES` among the (episode, step) pairs in the bin (rows sum to 1).
        Bins run to the longest episode.
    """
    if bin_steps < 1:
        raise ValueError("bin_steps must be >= 1")
    longest = max((len(s) for s in state_lists), default=0)
    n_bins = max(0, math.ceil(longest / bin_steps))
    counts = np.zeros((n_bins, len(STATES)), dtype=float)
    index = {s: i for i, s in enumerate(STATES)}
    for states in state_lists:
        codes = np.array([index.get(s, -1) for s in states], dtype=int)
        steps = np.arange(codes.size)
        ok = codes >= 0
        np.add.at(counts, (steps[ok] // bin_steps, codes[ok]), 1.0)
    totals = counts.sum(axis=1, keepdims=True)
    ratio = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
    return np.arange(n_bins, dtype=float) * bin_steps, ratio


def state_entropy(ratio: F64) -> F64:
    """Entropy (bits) of each row of a (B, S) ratio array -> (B,)."""
    p = np.asarray(ratio, dtype=float)
    logs = np.log2(p, out=np.zeros_like(p), where=p > 0)
    return np.asarray(-(p * logs).sum(axis=1), dtype=float)


def category_states(results: Results, variant: str) -> dict[str, list[list[str]]]:
    """Category -> per-episode state lists of ``variant`` (episodes without states left
    out; categories without any left out)."""
    out: dict[str, list[list[str]]] = {}
    for r in results.of(variant):
        states = episode_states(results, r)
        if states:
            out.setdefault(str(r["object_category"]), []).append(states)
    return dict(sorted(out.items()))


def plot_state_dynamics(
    results: Results, variant: str, out: str | Path, bin_steps: int = 20
) -> Path | None:
    """Fig. 6: per category, the state ratio over time steps (stacked areas), and one panel
    of the state entropy over time steps for every category. None when ``variant`` has no
    per-step states."""
    per_cat = category_states(results, variant)
    if not per_cat:
        return None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cats = list(per_cat)
    ncols = min(4, len(cats))
    nrows = math.ceil(len(cats) / ncols)
    fig = plt.figure(figsize=(3.2 * ncols + 0.4, 2.3 * nrows + 2.8))
    grid = fig.add_gridspec(nrows + 1, ncols, height_ratios=[1.0] * nrows + [1.15])
    colours = [STATE_COLOURS[s] for s in STATES]
    entropy_ax = fig.add_subplot(grid[nrows, :])
    cmap = plt.get_cmap("tab10")
    for i, cat in enumerate(cats):
        ax = fig.add_subplot(grid[i // ncols, i % ncols])
        t, ratio = state_ratio(per_cat[cat], bin_steps)
        centres = t + 0.5 * bin_steps
        bottom = np.zeros(len(t))
        for j in range(len(STATES)):
            ax.bar(t, ratio[:, j], bin_steps, bottom=bottom, align="edge", color=colours[j], lw=0)
            bottom += ratio[:, j]
        ax.set_xlim(0, max(float(t[-1] + bin_steps), 1.0))
        ax.set_ylim(0, 1)
        n = len(per_cat[cat])
        ax.set_title(f"{cat.replace('_', ' ')} ({n} ep.)", fontsize=9)
        ax.tick_params(labelsize=7)
        if i % ncols == 0:
            ax.set_ylabel("state ratio", fontsize=8)
        ent = state_entropy(ratio)
        entropy_ax.plot(centres, ent, "-o", ms=2.5, lw=1.4, color=cmap(i % 10), label=cat)
    longest = max(len(x) for v in per_cat.values() for x in v)
    entropy_ax.set_xlim(0, math.ceil(longest / bin_steps) * bin_steps)
    entropy_ax.set_xlabel("time step", fontsize=8)
    entropy_ax.set_ylabel("state entropy (bits)", fontsize=8)
    entropy_ax.set_ylim(0, math.log2(len(STATES)) * 1.02)
    entropy_ax.tick_params(labelsize=7)
    entropy_ax.grid(alpha=0.3)
    entropy_ax.legend(fontsize=7, ncol=min(6, len(cats)), loc="upper right", frameon=False)
    handles = [
        Rectangle((0, 0), 1, 1, color=STATE_COLOURS[s], label=f"{s} {STATE_NAMES[s]}")
        for s in STATES
    ]
    fig.suptitle(f"{variant}: state ratio and entropy over time steps", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.96),
        ncol=5,
        fontsize=8,
        frameon=False,
    )
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_failures(results: Results, out: str | Path) -> Path | None:
    """Horizontal stacked bars: per variant, the share of episodes that failed in each way;
    each variant's label gives the detection / other split of its failures. None without
    failures."""
    names = [v.name for v in results.variants]
    counts = [failure_breakdown(results.of(n)) for n in names]
    if not any(sum(c.values()) for c in counts):
        return None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    kinds = list(FAILURE_KINDS) + ([UNCLASSIFIED] if any(UNCLASSIFIED in c for c in counts) else [])
    totals = np.array([max(1, len(results.of(n))) for n in names], dtype=float)
    fig, ax = plt.subplots(figsize=(8.0, 0.5 * len(names) + 1.4))
    left = np.zeros(len(names))
    y = np.arange(len(names))
    for k in kinds:
        share = np.array([c.get(k, 0) for c in counts], dtype=float) / totals * 100.0
        label = k.replace("_", " ") + (" (detection)" if k in DETECTION_FAILURES else "")
        ax.barh(y, share, left=left, color=FAILURE_COLOURS[k], label=label, height=0.6)
        left += share
    labels = []
    for name, c in zip(names, counts, strict=True):
        split = detection_split(c)
        labels.append(
            name
            if split is None
            else f"{name}\ndetection {100 * split[0]:.1f} % / other {100 * split[1]:.1f} %"
        )
    ax.set_yticks(y, labels, fontsize=7.5)
    ax.invert_yaxis()
    ax.set_xlim(0, min(100.0, float(left.max()) * 1.15 + 5))
    ax.set_xlabel("episodes (%)", fontsize=8)
    ax.set_title("Failure breakdown (share of all episodes)", fontsize=10)
    ax.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    ax.tick_params(labelsize=7)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_sr_spl(results: Results, out: str | Path) -> Path:
    """Grouped bars of SR, SPL and SoftSPL (%) per variant with 95 % CI error bars."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ms = [variant_metrics(results, v.name) for v in results.variants]
    metrics = [
        ("success", "SR", "#4e79a7"),
        ("spl", "SPL", "#f28e2b"),
        ("soft_spl", "SoftSPL", "#76b7b2"),
    ]
    x = np.arange(len(ms), dtype=float)
    width = 0.8 / len(metrics)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(ms) + 2.5), 3.6))
    for j, (attr, label, colour) in enumerate(metrics):
        est = [getattr(m, attr) for m in ms]
        mean = np.array([100 * (e.mean or 0.0) for e in est])
        lo = np.array([100 * (e.lo if e.lo is not None else (e.mean or 0.0)) for e in est])
        hi = np.array([100 * (e.hi if e.hi is not None else (e.mean or 0.0)) for e in est])
        err = np.vstack([np.clip(mean - lo, 0, None), np.clip(hi - mean, 0, None)])
        pos = x + (j - (len(metrics) - 1) / 2) * width
        ax.bar(pos, mean, width, color=colour, label=label, yerr=err, capsize=2.5)
        for px, v, top in zip(pos, mean, hi, strict=True):
            # the value sits above the error bar, where the bar's cap cannot hide it
            ax.text(px, max(v, top) + 1.0, f"{v:.0f}", ha="center", va="bottom", fontsize=6.5)
    ax.set_xticks(
        x,
        [f"{m.variant} ({m.episodes} ep.)" for m in ms],
        rotation=20 if len(ms) > 3 else 0,
        ha="right" if len(ms) > 3 else "center",
        fontsize=8,
    )
    ax.set_ylim(0, 110)
    ax.set_ylabel("%", fontsize=8)
    ax.set_title("Success rate, SPL and SoftSPL (95 % CI)", fontsize=10)
    ax.legend(fontsize=8, ncol=3, frameon=False, loc="upper right")
    ax.tick_params(labelsize=7)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
