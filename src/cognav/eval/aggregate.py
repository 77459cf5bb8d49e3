"""``summary.json``: per-variant means with 95 % confidence intervals, per category, LLM
usage, component timings and failure counts, from the lines of ``results.jsonl``.

Confidence intervals (``"ci95": [lo, hi]``):

* **success rate** — the Wilson score interval for a binomial proportion (z = 1.96); unlike
  the normal approximation it stays inside [0, 1] and is sensible at SR 0 or 1 and for the
  few episodes of a per-category row;
* **SPL, SoftSPL, DistanceToGoal** — percentile bootstrap of the mean, 2 000 resamples from
  a generator seeded with :data:`BOOTSTRAP_SEED`, so the same results give the same summary.
  DistanceToGoal averages the episodes where it is defined (the goal reachable from where
  the agent ended); ``"n"`` says how many.

Timings (``"timings"``, seconds) follow the paper's time table: for each component the mean
time *per call* (a call is one execution of the component: a scene-graph update, a landmark
graph build, one decision, one LLM query, one step for detection/planning/agent/sim/total),
over every call of every episode; ``"timing_calls"`` is the mean number of calls per episode
(the table's "frequency"), ``"timing_totals"`` the mean seconds per episode. The components
and how each episode's numbers are measured are listed in
:data:`cognav.eval.runner.TIMING_COMPONENTS`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Final

import numpy as np

from cognav.eval.failures import FAILURE_KINDS

#: Seed of the bootstrap resampling (fixed: summaries are reproducible).
BOOTSTRAP_SEED: Final = 20240607
#: Bootstrap resamples.
BOOTSTRAP_RESAMPLES: Final = 2000
#: Two-sided 95 % normal quantile.
Z95: Final = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    """Wilson score interval of a proportion ``successes / n``; None for ``n == 0``."""
    if n <= 0:
        return None
    if not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: need 0 <= successes <= n, got {successes}/{n}")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def bootstrap_interval(
    values: Sequence[float],
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = 0.95,
) -> tuple[float, float] | None:
    """Percentile-bootstrap interval of the mean of ``values`` (independent of their order);
    None when empty, the value itself (twice) for a single value."""
    # sorted: the interval must not depend on the order episodes finished in
    a = np.sort(np.asarray(values, dtype=np.float64))
    if a.size == 0:
        return None
    if a.size == 1 or np.all(a == a[0]):
        return (float(a[0]), float(a[0]))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(resamples, a.size))
    means = a[idx].mean(axis=1)
    tail = (1.0 - level) / 2.0 * 100.0
    lo, hi = np.percentile(means, [tail, 100.0 - tail])
    return (float(lo), float(hi))


def _mean(values: Sequence[float]) -> float | None:
    return float(sum(values) / len(values)) if values else None


def _stat(values: Sequence[float], proportion: bool = False) -> dict[str, Any]:
    """``{"mean", "ci95", "n"}`` of ``values`` (Wilson for a 0/1 ``proportion``)."""
    if proportion:
        k = int(round(sum(values)))
        ci = wilson_interval(k, len(values))
    else:
        ci = bootstrap_interval(values)
    return {"mean": _mean(values), "ci95": list(ci) if ci is not None else None, "n": len(values)}


def _timings(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Per component: mean seconds per call, mean calls and mean seconds per episode."""
    totals: dict[str, float] = {}
    calls: dict[str, float] = {}
    for r in records:
        t = r.get("timings") or {}
        c = r.get("timing_calls") or {}
        for k, v in t.items():
            if v is None:
                continue
            totals[k] = totals.get(k, 0.0) + float(v)
            calls[k] = calls.get(k, 0.0) + float(c.get(k, 0) or 0)
    n = max(len(records), 1)
    per_call = {k: (totals[k] / calls[k] if calls[k] > 0 else 0.0) for k in sorted(totals)}
    return {
        "per_call": per_call,
        "calls": {k: calls[k] / n for k in sorted(totals)},
        "totals": {k: totals[k] / n for k in sorted(totals)},
    }


def summarize_variant(records: Sequence[Mapping[str, Any]], agent: str) -> dict[str, Any]:
    """The summary of one variant's result lines (see the module docstring)."""
    succ = [float(bool(r["success"])) for r in records]
    dtgs = [float(r["distance_to_goal"]) for r in records if r.get("distance_to_goal") is not None]
    per_category: dict[str, dict[str, Any]] = {}
    for cat in sorted({str(r["object_category"]) for r in records}):
        rs = [r for r in records if r["object_category"] == cat]
        k = sum(1 for r in rs if r["success"])
        ci = wilson_interval(k, len(rs))
        per_category[cat] = {
            "episodes": len(rs),
            "success": k / len(rs),
            "spl": _mean([float(r["spl"]) for r in rs]),
            "soft_spl": _mean([float(r["soft_spl"]) for r in rs]),
            "success_ci95": list(ci) if ci is not None else None,
        }
    failures: dict[str, int] = dict.fromkeys(FAILURE_KINDS, 0)
    for r in records:
        kind = r.get("failure")
        if kind is not None:
            failures[str(kind)] = failures.get(str(kind), 0) + 1
    n_failed = sum(failures.values())
    prompt = [float(r.get("llm_prompt_tokens", 0)) for r in records]
    completion = [float(r.get("llm_completion_tokens", 0)) for r in records]
    timing = _timings(records)
    return {
        "agent": agent,
        "episodes": len(records),
        "success": _stat(succ, proportion=True),
        "spl": _stat([float(r["spl"]) for r in records]),
        "soft_spl": _stat([float(r["soft_spl"]) for r in records]),
        "distance_to_goal": _stat(dtgs),
        "per_category": per_category,
        "steps": _mean([float(r["steps"]) for r in records]),
        "path_length": _mean([float(r.get("path_length", 0.0)) for r in records]),
        "collisions": _mean([float(r.get("collisions", 0)) for r in records]),
        "wall_time_s": _mean([float(r.get("wall_time_s", 0.0)) for r in records]),
        "llm_calls": _mean([float(r.get("llm_calls", 0)) for r in records]),
        "llm_tokens": _mean([p + c for p, c in zip(prompt, completion, strict=True)]),
        "llm_prompt_tokens": _mean(prompt),
        "llm_completion_tokens": _mean(completion),
        "timings": timing["per_call"],
        "timing_calls": timing["calls"],
        "timing_totals": timing["totals"],
        "failures": failures,
        "failure_share": {k: (v / n_failed if n_failed else 0.0) for k, v in failures.items()},
    }


def summarize_suite(
    records: Iterable[Mapping[str, Any]],
    variants: Mapping[str, str],
    suite: str,
) -> dict[str, Any]:
    """``{"suite": name, "variants": {variant: summary}}`` for the ``variants`` given (name ->
    agent), in that order; records of other variants are left out. A record without a
    ``variant`` field (written by an older ``cognav run``) counts as its agent's."""
    by_variant: dict[str, list[Mapping[str, Any]]] = {name: [] for name in variants}
    for r in records:
        name = str(r.get("variant") or r.get("agent"))
        if name in by_variant:
            by_variant[name].append(r)
    return {
        "suite": suite,
        "variants": {
            name: summarize_variant(by_variant[name], agent) for name, agent in variants.items()
        },
    }
