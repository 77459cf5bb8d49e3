"""Evaluation throughput: episodes per minute with 1 and 2 workers, for ``fbe`` and ``cognav``.

Run as ``python benchmarks/bench_eval.py [--episodes N] [--agents fbe,cognav]
[--workers 1,2] [--scenes SPEC] [--max-steps S] [--width W --height H]``.

Each (agent, workers) setting runs the same N episodes (default 8: the first of one sampled
episode per scene) through :func:`cognav.eval.runner.run_suite` — the machinery of
``cognav eval`` — into a fresh results folder, with the Habitat task settings (640x480
camera, 500 steps). Scenes: the 25 real Gibson houses
(``semexp:../shared/data/gibson_semexp/train_info.pbz2``) when that file exists, else 8
generated houses. The wall time counts everything after the scenes and episodes are loaded
(the pool start, the workers' imports and simulators, the episodes, the writes); the
loading itself (same for every setting) is printed apart. With 1 worker the episodes run in
this process (numba's renderer may use both cores); with 2 workers, two processes with one
thread each. The target is >= 10 episodes per minute with 2 workers.

The load average of the machine is printed with each setting: on a shared machine the
numbers move with it. The CPU seconds per episode (this process and its workers) do not
depend on the load much: 120 / that is what two idle cores could sustain.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from cognav.eval.runner import run_suite
from cognav.eval.suite import SuiteConfig, suite_from_mapping

GIBSON = Path(__file__).resolve().parents[2] / "shared/data/gibson_semexp/train_info.pbz2"
#: Issue 11's target for CogNav with 2 workers (the first issue asked for 10).
TARGET_PER_MINUTE = 25.0


def _suite(agent: str, args: argparse.Namespace, scenes: str) -> SuiteConfig:
    data: dict[str, Any] = {
        "name": f"bench-{agent}",
        "scenes": scenes,
        "episodes": "sample:1",
        "seed": 0,
        "max_episodes": args.episodes,
        "sim": {
            "max_steps": args.max_steps,
            "camera": {"width": args.width, "height": args.height},
        },
        "variants": [{"name": agent, "agent": agent}],
    }
    return suite_from_mapping(data, where="bench")


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished children (the pool's workers are
    joined before run_suite returns)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--agents", default="fbe,cognav")
    p.add_argument("--workers", default="1,2")
    p.add_argument("--scenes", default=None, help="scene SPEC (default: Gibson if present)")
    p.add_argument("--max-steps", type=int, default=500)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--keep", default=None, help="keep the results folders under this path")
    args = p.parse_args()
    scenes = args.scenes or (f"semexp:{GIBSON}" if GIBSON.exists() else "procedural:0:8")
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    worker_counts = [int(w) for w in args.workers.split(",")]
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_eval_"))
    print(
        f"scenes {scenes}\n{args.episodes} episodes per setting, {args.width}x{args.height}, "
        f"{args.max_steps} steps max, {os.cpu_count()} CPUs"
    )
    rows: list[tuple[str, int, float, float, float, float, float, float]] = []
    try:
        for agent in agents:
            suite = _suite(agent, args, scenes)
            t0 = time.perf_counter()
            pairs = suite.load_pairs()
            load_s = time.perf_counter() - t0
            print(f"{agent}: loading scenes and episodes {load_s:.1f} s (not counted)")
            for n in worker_counts:
                out = root / f"{agent}-w{n}"
                shutil.rmtree(out, ignore_errors=True)
                load_before = os.getloadavg()
                cpu0 = _cpu_s()
                t0 = time.perf_counter()
                summary = run_suite(suite, out, workers=n, quiet=True, pairs=pairs)
                wall = time.perf_counter() - t0
                cpu = _cpu_s() - cpu0
                v = summary["variants"][agent]
                episodes = int(v["episodes"])
                steps = float(v["steps"] or 0.0)
                rate = episodes / wall * 60.0
                cpu_ep = cpu / max(episodes, 1)
                sr = float(v["success"]["mean"])
                rows.append((agent, n, wall, rate, sr, steps, cpu_ep, load_before[0]))
                print(
                    f"  {n} worker(s): {episodes} episodes in {wall:.1f} s = {rate:.1f}/min "
                    f"(mean {steps:.0f} steps, SR {sr:.2f}, {cpu_ep:.1f} CPU s per episode; "
                    f"load average before {load_before[0]:.1f})",
                    flush=True,
                )
    finally:
        if not args.keep:
            shutil.rmtree(root, ignore_errors=True)

    print()
    print(
        "| agent | workers | wall (s) | episodes/min | vs 1 worker | mean steps | SR "
        "| CPU s / episode | load avg |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    base: dict[str, float] = {}
    for agent, n, wall, rate, sr, steps, cpu_ep, load in rows:
        if n == 1:
            base[agent] = rate
        ratio = f"{rate / base[agent]:.2f}x" if agent in base and n != 1 else ""
        print(
            f"| {agent} | {n} | {wall:.1f} | {rate:.1f} | {ratio} | {steps:.0f} | {sr:.2f} | "
            f"{cpu_ep:.1f} | {load:.1f} |"
        )
    best = {agent: rate for agent, n, _, rate, *_ in rows if n == max(worker_counts)}
    for agent, rate in best.items():
        verdict = "meets" if rate >= TARGET_PER_MINUTE else "misses"
        print(
            f"{agent}: {rate:.1f} episodes/min with {max(worker_counts)} workers "
            f"({verdict} the target of {TARGET_PER_MINUTE:.0f}/min)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
