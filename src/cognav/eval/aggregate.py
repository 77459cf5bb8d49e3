"""Every statistic of a results folder, computed here and only here: ``summary.json``
(:func:`summarize_suite`, :func:`summarize_variant`), the legacy flat summary of ``cognav
run``/``cognav demo`` (:func:`cognav.eval.results.summarize`) and the report's tables and
plots (:mod:`cognav.report.tables`) all call the functions below.

Confidence intervals (``"ci95": [lo, hi]``, :class:`Estimate`):

* **success rate** (:func:`wilson_interval`, :func:`success_ci`) — the Wilson score interval
  for a binomial proportion at 95 %, in closed form (the same interval as
  :func:`scipy.stats.binomtest`'s ``proportion_ci(method="wilson")``, to 1e-12, without
  the second it takes to import ``scipy.stats``). Wilson rather than Clopper-Pearson (``"exact"``):
  Clopper-Pearson guarantees *at least* 95 % coverage and so is too wide for the handful of
  episodes of a per-category row or an LLM row cut with ``max_episodes`` (its coverage there
  is often 98-99 %), while Wilson's coverage stays close to the nominal 95 % for small n
  (Brown, Cai & DasGupta, *Interval Estimation for a Binomial Proportion*, 2001); unlike the
  normal (Wald) approximation it stays inside [0, 1] and is sensible at SR 0 or 1. It is
  also the interval summary.json has always reported, so older summaries mean the same;
* **SPL, SoftSPL, DistanceToGoal** (:func:`bootstrap_interval`, :func:`mean_ci`) —
  percentile bootstrap of the mean, 2 000 resamples from a generator seeded with
  :data:`BOOTSTRAP_SEED` (the same results give the same interval, whatever order the
  episodes finished in), clipped to the metric's range. Non-finite values are left out;
  DistanceToGoal averages the episodes where it is defined (the goal reachable from where
  the agent ended); ``"n"`` says how many.

Timings (:func:`timing_stats`; ``"timings"`` in summary.json, seconds) follow the paper's
time table: for each component the mean time *per call* (a call is one execution of the
component: a scene-graph update, a landmark graph build, one decision, one LLM query, one
step for detection/planning/agent/sim/total), over every call of every episode that has
``timings``; ``"timing_calls"`` is the mean number of calls per such episode (the table's
"frequency"), ``"timing_totals"`` the mean seconds per such episode. Where a record does not
count a component's calls (``timing_calls`` absent, or without that component: results
written before calls were counted), a call is a step. The components and how each
episode's numbers are measured are listed in :data:`cognav.eval.episode.TIMING_COMPONENTS`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any, Final, TypeGuard

import numpy as np

from cognav.eval.failures import FAILURE_KINDS

#: Seed of the bootstrap resampling (fixed: summaries are reproducible).
BOOTSTRAP_SEED: Final = 20240607
#: Bootstrap resamples.
BOOTSTRAP_RESAMPLES: Final = 2000
#: Confidence level of every interval.
LEVEL: Final = 0.95
#: The two-sided normal quantile of :data:`LEVEL` (1.95996...).
_Z: Final = NormalDist().inv_cdf(0.5 + LEVEL / 2.0)


@dataclass(frozen=True)
class Estimate:
    """A mean with its 95 % confidence interval (all None without data)."""

    mean: float | None
    lo: float | None = None
    hi: float | None = None

    def as_json(self, n: int) -> dict[str, Any]:
        """``{"mean", "ci95", "n"}`` (summary.json's form)."""
        ci = [self.lo, self.hi] if self.lo is not None and self.hi is not None else None
        return {"mean": self.mean, "ci95": ci, "n": n}


@functools.lru_cache(maxsize=4096)
def wilson_interval(successes: int, n: int) -> tuple[float, float] | None:
    """The 95 % Wilson score interval of a proportion ``successes / n`` (see the module
    docstring), with ``z`` the normal quantile of :data:`LEVEL`; None for ``n == 0``.

    Raises:
        ValueError: ``successes`` outside ``[0, n]``.
    """
    if n <= 0:
        return None
    if not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: need 0 <= successes <= n, got {successes}/{n}")
    z = _Z
    p = successes / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    lo = 0.0 if successes == 0 else min(max(center - half, 0.0), 1.0)
    hi = 1.0 if successes == n else min(max(center + half, 0.0), 1.0)
    return (lo, hi)


def bootstrap_interval(
    values: Sequence[float],
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = LEVEL,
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


def mean(values: Iterable[float]) -> float | None:
    """The arithmetic mean (None when empty): every mean of a summary or a table."""
    x = [float(v) for v in values]
    return float(sum(x) / len(x)) if x else None


def success_ci(successes: Sequence[bool]) -> Estimate:
    """Success rate with its Wilson interval (:func:`wilson_interval`; fractions in [0, 1])."""
    n = len(successes)
    if n == 0:
        return Estimate(None)
    k = sum(1 for s in successes if s)
    ci = wilson_interval(k, n)
    assert ci is not None
    return Estimate(k / n, ci[0], ci[1])


def mean_ci(
    values: Iterable[float | None], lo: float = -math.inf, hi: float = math.inf
) -> Estimate:
    """Mean of the finite ``values`` with its percentile-bootstrap 95 % interval
    (:func:`bootstrap_interval`), clipped to the metric's range [lo, hi] (a single value: a
    zero-width interval)."""
    x = [float(v) for v in values if v is not None and math.isfinite(v)]
    m = mean(x)
    if m is None:
        return Estimate(None)
    ci = bootstrap_interval(x)
    assert ci is not None
    return Estimate(m, max(lo, ci[0]), min(hi, ci[1]))


@dataclass(frozen=True)
class Timing:
    """One component's time over the episodes that have ``timings``: mean seconds per call,
    mean calls per episode (the paper's "frequency"), mean seconds per episode and per
    step (see the module docstring)."""

    per_call_s: float
    calls_per_episode: float
    per_episode_s: float
    per_step_s: float


def _number(v: Any) -> TypeGuard[int | float]:
    return isinstance(v, int | float) and not isinstance(v, bool)


def timing_stats(records: Sequence[Mapping[str, Any]]) -> dict[str, Timing]:
    """Per component (in name order), its :class:`Timing` over the ``records`` that carry
    a ``timings`` object; empty when none does."""
    timed = [r for r in records if isinstance(r.get("timings"), Mapping)]
    if not timed:
        return {}
    steps = [max(1, int(r.get("steps", 0) or 0)) for r in timed]
    names = sorted({str(c) for r in timed for c in r["timings"]})
    out: dict[str, Timing] = {}
    for c in names:
        secs, calls = 0.0, 0.0
        for r, n_steps in zip(timed, steps, strict=True):
            v = r["timings"].get(c)
            if not _number(v):
                continue
            secs += float(v)
            counts = r.get("timing_calls")
            n = counts.get(c) if isinstance(counts, Mapping) else None
            calls += float(n) if _number(n) else float(n_steps)
        out[c] = Timing(
            per_call_s=secs / calls if calls > 0 else 0.0,
            calls_per_episode=calls / len(timed),
            per_episode_s=secs / len(timed),
            per_step_s=secs / sum(steps),
        )
    return out


def summarize_variant(records: Sequence[Mapping[str, Any]], agent: str) -> dict[str, Any]:
    """The summary of one variant's result lines (see the module docstring)."""
    dtgs = [float(r["distance_to_goal"]) for r in records if r.get("distance_to_goal") is not None]
    dtgs = [d for d in dtgs if math.isfinite(d)]
    per_category: dict[str, dict[str, Any]] = {}
    for cat in sorted({str(r["object_category"]) for r in records}):
        rs = [r for r in records if r["object_category"] == cat]
        sr = success_ci([bool(r["success"]) for r in rs])
        per_category[cat] = {
            "episodes": len(rs),
            "success": sr.mean,
            "spl": mean(float(r["spl"]) for r in rs),
            "soft_spl": mean(float(r["soft_spl"]) for r in rs),
            "success_ci95": [sr.lo, sr.hi],
        }
    failures: dict[str, int] = dict.fromkeys(FAILURE_KINDS, 0)
    for r in records:
        kind = r.get("failure")
        if kind is not None:
            failures[str(kind)] = failures.get(str(kind), 0) + 1
    n_failed = sum(failures.values())
    prompt = [float(r.get("llm_prompt_tokens", 0)) for r in records]
    completion = [float(r.get("llm_completion_tokens", 0)) for r in records]
    timing = timing_stats(records)
    n = len(records)
    return {
        "agent": agent,
        "episodes": n,
        "success": success_ci([bool(r["success"]) for r in records]).as_json(n),
        "spl": mean_ci([float(r["spl"]) for r in records], 0.0, 1.0).as_json(n),
        "soft_spl": mean_ci([float(r["soft_spl"]) for r in records], 0.0, 1.0).as_json(n),
        "distance_to_goal": mean_ci(dtgs, 0.0).as_json(len(dtgs)),
        "per_category": per_category,
        "steps": mean(float(r["steps"]) for r in records),
        "path_length": mean(float(r.get("path_length", 0.0)) for r in records),
        "collisions": mean(float(r.get("collisions", 0)) for r in records),
        "wall_time_s": mean(float(r.get("wall_time_s", 0.0)) for r in records),
        "llm_calls": mean(float(r.get("llm_calls", 0)) for r in records),
        "llm_tokens": mean(p + c for p, c in zip(prompt, completion, strict=True)),
        "llm_prompt_tokens": mean(prompt),
        "llm_completion_tokens": mean(completion),
        "timings": {k: t.per_call_s for k, t in timing.items()},
        "timing_calls": {k: t.calls_per_episode for k, t in timing.items()},
        "timing_totals": {k: t.per_episode_s for k, t in timing.items()},
        "failures": failures,
        "failure_share": {k: (v / n_failed if n_failed else 0.0) for k, v in failures.items()},
        "failure_analysis": failure_analysis(records),
    }


#: The stages of the failure funnel (:func:`failure_stage`), in order.
FAILURE_STAGES: Final = (
    "never_in_view",
    "in_view_never_detected",
    "detected_never_candidate",
    "candidate_not_reached",
)


def _step(r: Mapping[str, Any], key: str) -> int | None:
    v = r.get(key)
    return int(v) if _number(v) else None


def failure_stage(r: Mapping[str, Any]) -> str | None:
    """How far a failed episode got towards its target (None for a success or a record
    without diagnostics): ``never_in_view`` (the target never visible to the simulator's
    camera), ``in_view_never_detected`` (visible, never correctly detected), then
    ``detected_never_candidate`` (detected, but no mapped target-labelled object ever lay
    on a true target) and ``candidate_not_reached`` (the map held a true candidate and the
    agent did not succeed). Agents that expose no detections skip the detection stage, and
    agents that expose no candidates the candidate stage."""
    if r.get("success") or "target_first_visible_step" not in r:
        return None
    if _step(r, "target_first_visible_step") is None and not (
        _step(r, "target_first_detected_step") is not None
        or _step(r, "target_first_candidate_step") is not None
    ):
        return "never_in_view"
    if r.get("target_seen_by") == "detections" and _step(r, "target_first_detected_step") is None:
        return "in_view_never_detected"
    if _step(r, "target_first_candidate_step") is None and r.get("agent") != "random":
        return "detected_never_candidate"
    return "candidate_not_reached"


def failure_analysis(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The failure analysis of one variant (diagnostics of :mod:`cognav.eval.failures`):
    over the failed episodes with diagnostics, how many reached each
    :data:`FAILURE_STAGES` stage, how many held a false candidate, the mean steps per
    cognitive state, metres walked in CV and TC, goal switches and flip-flops; the same
    means over every episode under ``"all"``. Empty counts (``"failed": 0``) without
    diagnostics."""
    diag = [r for r in records if "target_first_visible_step" in r]
    failed = [r for r in diag if not r.get("success")]

    def means(rs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        states = sorted({str(k) for r in rs for k in (r.get("steps_per_state") or {})})
        traced = [r for r in rs if isinstance(r.get("steps_per_state"), Mapping)]
        return {
            "episodes": len(rs),
            "steps": mean(float(r["steps"]) for r in rs),
            "steps_per_state": {
                s: mean(float(r["steps_per_state"].get(s, 0)) for r in traced) for s in states
            },
            "verify_path_m": mean(
                float(r["verify_path_m"]) for r in rs if _number(r.get("verify_path_m"))
            ),
            "confirm_path_m": mean(
                float(r["confirm_path_m"]) for r in rs if _number(r.get("confirm_path_m"))
            ),
            "goal_switches": mean(
                float(r["goal_switches"]) for r in rs if _number(r.get("goal_switches"))
            ),
            "flip_flops": mean(float(r["flip_flops"]) for r in rs if _number(r.get("flip_flops"))),
        }

    stages = dict.fromkeys(FAILURE_STAGES, 0)
    for r in failed:
        st = failure_stage(r)
        if st is not None:
            stages[st] += 1
    return {
        "failed": len(failed),
        "stages": stages,
        "false_candidate": sum(
            1 for r in failed if _step(r, "false_candidate_first_step") is not None
        ),
        "failed_means": means(failed),
        "all": means(diag),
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
