"""The ``cognav`` command line.

Every user mistake (a missing or corrupt file, an unknown spec, category or agent) ends the
command with exit code 2 and one line on stderr naming the file or field.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from cognav.core.errors import CognavError, SpecError
from cognav.scenes.scene import Scene
from cognav.scenes.spec import SCENE_SPEC_HELP, load_scenes

if TYPE_CHECKING:
    from cognav.eval.runner import EpisodeRecord
    from cognav.sim.episodes import Episode

console = Console(stderr=True)

DEMO_EPISODES = 3


def load_episodes(spec: str, scenes: Sequence[Scene], seed: int) -> list[Episode]:
    """Episode SPEC: ``sample:N`` (N per scene, seeded) or a path/glob of ``.json.gz`` files."""
    from cognav.sim.episodes import read_episodes, sample_episodes

    if spec.startswith("sample:"):
        n = spec.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise SpecError(f"episode spec {spec!r}: expected sample:N with N >= 1")
        out: list[Episode] = []
        for i, scene in enumerate(scenes):
            out.extend(sample_episodes(scene, int(n), seed=seed + 1000 * i))
        return out
    return read_episodes(spec)


def _cmd_scene_show(args: argparse.Namespace) -> int:
    from cognav.report.maps import save_scene_map

    scenes = load_scenes(args.spec)
    if args.name is not None:
        chosen = [s for s in scenes if s.name == args.name]
        if not chosen:
            raise CognavError(
                f"{args.spec}: no scene named {args.name!r}; "
                f"available: {', '.join(s.name for s in scenes)}"
            )
        scene = chosen[0]
    else:
        if not 0 <= args.index < len(scenes):
            raise CognavError(
                f"{args.spec}: --index {args.index} out of range 0..{len(scenes) - 1}"
            )
        scene = scenes[args.index]
    out = save_scene_map(scene, args.out)
    cats = sorted(scene.categories())
    print(
        f"{scene.name}: {len(scene.instances)} objects ({', '.join(cats)}), "
        f"{len(scene.rooms)} rooms, {scene.navigable.sum() * scene.frame.resolution**2:.1f} "
        f"m² navigable -> {out}"
    )
    return 0


def _cmd_episodes_sample(args: argparse.Namespace) -> int:
    from cognav.sim.episodes import sample_episodes, write_episodes

    scenes = load_scenes(args.scenes)
    episodes: list[Episode] = []
    for i, scene in enumerate(scenes):
        episodes.extend(sample_episodes(scene, args.per_scene, seed=args.seed + 1000 * i))
    write_episodes(args.out, episodes, {s.name: s for s in scenes})
    print(f"wrote {len(episodes)} episodes for {len(scenes)} scenes -> {args.out}")
    return 0


def _run(
    agent: str, scenes_spec: str, episodes_spec: str, out: Path, max_episodes: int | None, seed: int
) -> dict[str, object]:
    from cognav.agents.registry import AGENTS, agent_names, make_agent
    from cognav.eval.runner import match_episodes, run_agent

    if agent not in AGENTS:  # before loading anything heavy
        raise SpecError(f"unknown agent {agent!r}; available: {', '.join(agent_names())}")
    scenes = load_scenes(scenes_spec)
    pairs = match_episodes(scenes, load_episodes(episodes_spec, scenes, seed))
    if max_episodes is not None:
        pairs = pairs[:max_episodes]

    def progress(rec: EpisodeRecord) -> None:
        mark = "[green]✓[/]" if rec.success else "[red]✗[/]"
        console.print(
            f"{mark} {rec.scene} {rec.episode_id} {rec.object_category}: "
            f"spl={rec.spl:.2f} steps={rec.steps} ({rec.wall_time_s:.1f}s)"
        )

    return run_agent(
        agent, pairs, out, lambda sim, s: make_agent(agent, sim, s), seed=seed, progress=progress
    )


def _cmd_run(args: argparse.Namespace) -> int:
    summary = _run(
        args.agent, args.scenes, args.episodes, Path(args.out), args.max_episodes, args.seed
    )
    print(
        f"{summary['agent']}: {summary['episodes']} episodes, success {summary['success']:.3f}, "
        f"SPL {summary['spl']:.3f} -> {Path(args.out) / 'results.jsonl'}, "
        f"{Path(args.out) / 'summary.json'}"
    )
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from cognav.demo import run_demo

    outputs = run_demo(Path(args.out), agent=args.agent, episodes=args.episodes)
    print("demo outputs:")
    for name, path in outputs.items():
        print(f"  {name}: {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cognav", description="Zero-shot ObjectNav (CogNav).")
    p.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="run the best agent on a bundled generated house")
    d.add_argument("--out", default="cognav-demo", help="output folder (default: cognav-demo)")
    d.add_argument("--agent", default="oracle")
    d.add_argument("--episodes", type=int, default=DEMO_EPISODES)
    d.set_defaults(func=_cmd_demo)

    sc = sub.add_parser("scene", help="inspect scenes")
    scs = sc.add_subparsers(dest="scene_command", required=True)
    show = scs.add_parser("show", help="draw a scene's top-down map")
    show.add_argument("spec", help=SCENE_SPEC_HELP)
    show.add_argument("--out", required=True, help="PNG file")
    show.add_argument("--index", type=int, default=0, help="which scene of the spec (default 0)")
    show.add_argument("--name", default=None, help="pick the scene by name instead")
    show.set_defaults(func=_cmd_scene_show)

    ep = sub.add_parser("episodes", help="episode files")
    eps = ep.add_subparsers(dest="episodes_command", required=True)
    sample = eps.add_parser("sample", help="sample episodes into a Habitat .json.gz")
    sample.add_argument("--scenes", required=True, help=SCENE_SPEC_HELP)
    sample.add_argument("--per-scene", type=int, required=True)
    sample.add_argument("--seed", type=int, default=0)
    sample.add_argument("--out", required=True)
    sample.set_defaults(func=_cmd_episodes_sample)

    r = sub.add_parser("run", help="run one agent on episodes")
    r.add_argument("--agent", required=True)
    r.add_argument("--scenes", required=True, help=SCENE_SPEC_HELP)
    r.add_argument("--episodes", required=True, help="sample:N, or a path/glob of .json.gz")
    r.add_argument("--max-episodes", type=int, default=None)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", required=True)
    r.set_defaults(func=_cmd_run)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.func(args))
    except CognavError as e:
        print(f"cognav: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cognav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
