"""CPU time per agent step, per component, for ``cognav`` and ``fbe`` on the same episodes.

Run as ``python benchmarks/bench_agent_step.py [--episodes N] [--agents cognav,fbe]
[--detector sim|gt] [--scenes SPEC] [--max-steps S] [--results PATH]``.

Each agent runs the same N episodes (default 6: the first of one sampled episode per scene,
the real Gibson houses when ``../shared/data/gibson_semexp/train_info.pbz2`` exists, else 8
generated houses) serially in this process through :func:`cognav.eval.runner.run_suite`, with
the Habitat task settings (640x480 camera, 500 steps) and every library on one thread. The
components are timed in CPU seconds of this process (``getrusage``, which is precise to the
microsecond and cheap to read; a busy shared machine moves the figures little) by wrapping
their entry points:

* ``occupancy`` :meth:`OccupancyMap.update`; ``scene_graph`` :meth:`SceneGraph.integrate`
  plus the instance-layer projection; ``frontiers`` the cognitive map's frontier update (fbe:
  its frontier search); ``landmarks`` landmark-graph builds with their room types;
  ``map_update`` the whole :meth:`CognitiveMap.update`;
* ``planning`` :meth:`FMMPlanner.plan`; ``detection`` the detector;
* ``agent`` all of ``Agent.act``; ``own`` = agent minus detection (what CogNav itself costs);
  ``sim`` the simulator step with its rendering.

A 30-step warm-up episode per agent (numba compiling or loading its kernels) runs first and
is not counted. Prints CPU ms per call, calls per episode and CPU ms per step for each
component, and the results of every episode (success, steps, SPL, path length and a digest
of the states) so that two code versions can be compared on identical behaviour: run the
script once with ``PYTHONPATH=<other checkout>/src`` and once without, and diff the
``--results`` files.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import os
import resource
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

# One thread everywhere, set before numba or any BLAS starts its pool.
for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMBA_NUM_THREADS",
):
    os.environ[_var] = "1"

from cognav.eval.parallel import limit_threads  # noqa: E402
from cognav.eval.runner import run_suite  # noqa: E402
from cognav.eval.suite import SuiteConfig, suite_from_mapping  # noqa: E402

GIBSON = Path(__file__).resolve().parents[2] / "shared/data/gibson_semexp/train_info.pbz2"
ORDER = (
    "occupancy",
    "scene_graph",
    "frontiers",
    "landmarks",
    "map_update",
    "planning",
    "detection",
    "agent",
    "own",
    "sim",
)


def _cpu_s() -> float:
    """CPU seconds of this process so far."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class _Clock:
    """CPU seconds and calls per component; nested calls of one component count once."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._depth: dict[str, int] = {}

    def reset(self) -> None:
        self.cpu.clear()
        self.calls.clear()

    def wrap(self, owner: Any, name: str, key: str) -> None:
        fn: Callable[..., Any] = getattr(owner, name)

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            depth = self._depth.get(key, 0)
            if depth:
                return fn(*args, **kwargs)
            self._depth[key] = 1
            t0 = _cpu_s()
            try:
                return fn(*args, **kwargs)
            finally:
                self.cpu[key] = self.cpu.get(key, 0.0) + _cpu_s() - t0
                self.calls[key] = self.calls.get(key, 0) + 1
                self._depth[key] = 0

        setattr(owner, name, timed)


def _install(clock: _Clock) -> None:
    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.agents.fbe import FBEAgent
    from cognav.mapping.cognitive_map import CognitiveMap
    from cognav.mapping.occupancy import OccupancyMap
    from cognav.mapping.scene_graph import SceneGraph
    from cognav.perception.sim_detector import GTDetector, SimDetector
    from cognav.planning.fmm_planner import FMMPlanner
    from cognav.sim.env import Simulator

    clock.wrap(OccupancyMap, "update", "occupancy")
    clock.wrap(SceneGraph, "integrate", "scene_graph")
    clock.wrap(CognitiveMap, "_project", "scene_graph")
    clock.wrap(CognitiveMap, "_update_frontiers", "frontiers")
    clock.wrap(FBEAgent, "_nearest_frontier", "frontiers")
    clock.wrap(CognitiveMap, "_build_landmarks", "landmarks")
    clock.wrap(CognitiveMap, "update", "map_update")
    clock.wrap(FMMPlanner, "plan", "planning")
    clock.wrap(SimDetector, "detect", "detection")
    clock.wrap(GTDetector, "detect", "detection")
    clock.wrap(CogNavAgent, "act", "agent")
    clock.wrap(FBEAgent, "act", "agent")
    clock.wrap(Simulator, "step", "sim")


def _suite(
    agent: str,
    args: argparse.Namespace,
    scenes: str,
    episodes: int | None = None,
    max_steps: int | None = None,
) -> SuiteConfig:
    variant: dict[str, Any] = {"name": agent, "agent": agent, "detector": {"kind": args.detector}}
    if agent == "cognav":
        variant["engine"] = "evidence"
    data: dict[str, Any] = {
        "name": f"bench-step-{agent}",
        "scenes": scenes,
        "episodes": "sample:1",
        "seed": 0,
        "max_episodes": episodes or args.episodes,
        "save_traces": False,
        "sim": {
            "max_steps": max_steps or args.max_steps,
            "camera": {"width": args.width, "height": args.height},
        },
        "variants": [variant],
    }
    return suite_from_mapping(data, where="bench")


def _result(line: dict[str, Any]) -> dict[str, Any]:
    states = "".join(s[:2] for s in line.get("states") or [])
    return {
        "episode_id": line["episode_id"],
        "success": line["success"],
        "steps": line["steps"],
        "spl": line["spl"],
        "path_length": line["path_length"],
        "states": hashlib.sha1(states.encode()).hexdigest()[:12],
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--agents", default="cognav,fbe")
    p.add_argument("--detector", default="sim", choices=["sim", "gt"])
    p.add_argument("--scenes", default=None, help="scene SPEC (default: Gibson if present)")
    p.add_argument("--max-steps", type=int, default=500)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--results", default=None, help="write the episodes' results (JSON) here")
    args = p.parse_args()
    limit_threads(1)
    import cognav

    scenes = args.scenes or (f"semexp:{GIBSON}" if GIBSON.exists() else "procedural:0:8")
    print(f"cognav from {Path(cognav.__file__).parent}")
    print(f"scenes {scenes}; {args.episodes} episodes, detector {args.detector}, one thread")
    clock = _Clock()
    _install(clock)
    results: dict[str, list[dict[str, Any]]] = {}
    root = Path(tempfile.mkdtemp(prefix="bench_step_"))
    try:
        for agent in [a.strip() for a in args.agents.split(",") if a.strip()]:
            suite = _suite(agent, args, scenes)
            pairs = suite.load_pairs()
            # warm-up: numba compiles (or loads) its kernels on first use; not counted
            warm = _suite(agent, args, scenes, episodes=1, max_steps=30)
            run_suite(warm, root / f"{agent}-warm", workers=1, quiet=True, pairs=pairs[:1])
            clock.reset()
            run_suite(suite, root / agent, workers=1, quiet=True, pairs=pairs)
            text = (root / agent / "results.jsonl").read_text()
            lines = [json.loads(s) for s in text.splitlines() if s.strip()]
            results[agent] = [_result(ln) for ln in lines]
            steps = sum(int(ln["steps"]) for ln in lines)
            n_ep = max(len(lines), 1)
            cpu, calls = dict(clock.cpu), dict(clock.calls)
            cpu["own"] = cpu.get("agent", 0.0) - cpu.get("detection", 0.0)
            calls["own"] = calls.get("agent", 0)
            print(f"\n{agent}: {len(lines)} episodes, {steps} steps")
            print("| component | CPU ms / call | calls / episode | CPU ms / step |")
            print("|---|---:|---:|---:|")
            for key in ORDER:
                if key not in cpu:
                    continue
                n = max(calls.get(key, 0), 1)
                print(
                    f"| {key} | {cpu[key] / n * 1e3:.2f} | {calls.get(key, 0) / n_ep:.1f} | "
                    f"{cpu[key] / max(steps, 1) * 1e3:.2f} |"
                )
            for r in results[agent]:
                print(
                    f"  {r['episode_id']}: success {r['success']} steps {r['steps']} "
                    f"spl {r['spl']:.4f} path {r['path_length']:.2f} states {r['states']}"
                )
    finally:
        shutil.rmtree(root, ignore_errors=True)
    if args.results:
        Path(args.results).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
