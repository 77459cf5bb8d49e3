"""The ``cognav`` command line.

Every user mistake (a missing or corrupt file, an unknown spec, category or agent) ends the
command with exit code 2 and one line on stderr naming the file or field.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from rich.console import Console

from cognav.core.errors import CognavError
from cognav.core.redact import redact_text
from cognav.eval.parallel import redact_logs
from cognav.scenes.spec import SCENE_SPEC_HELP, load_scenes

if TYPE_CHECKING:
    from cognav.sim.episodes import Episode

console = Console(stderr=True)

DEMO_EPISODES = 3
#: The picture format ``cognav scene show`` writes.
PNG_SUFFIX = ".png"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {redact_text(message)} (see {self.prog} --help)\n")


def _int_at_least(low: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


def _positive_float(text: str) -> float:
    """An argparse ``type``: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text}")
    return value


def _nearest_existing(path: Path) -> Path:
    """``path`` itself or its nearest ancestor that exists (absolute)."""
    here = Path(os.path.abspath(path))
    for candidate in (here, *here.parents):
        if candidate.exists():
            return candidate
    return here.parents[-1] if here.parents else here


def _check_parent_writable(path: Path, flag: str) -> None:
    """The folder that will hold ``path`` exists or can be created, and is writable."""
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise CognavError(f"{flag} {path}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise CognavError(f"{flag} {path}: {base} is not writable")


def check_out_dir(path: Path, flag: str = "--out") -> None:
    """Check, before any work, that the output folder ``path`` can be written: it is a
    writable folder, or it does not exist and its nearest existing ancestor is a writable
    folder. Nothing is created.

    Raises:
        CognavError: one line naming ``flag`` and the path.
    """
    if path.exists():
        if not path.is_dir():
            raise CognavError(f"{flag} {path}: exists and is not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise CognavError(f"{flag} {path}: the folder is not writable")
        return
    _check_parent_writable(path, flag)


def check_out_file(path: Path, flag: str = "--out") -> None:
    """Check, before any work, that the output file ``path`` can be written: not a folder,
    not read-only, and its folder exists (or can be created) and is writable.

    Raises:
        CognavError: one line naming ``flag`` and the path.
    """
    if path.is_dir():
        raise CognavError(f"{flag} {path}: is a folder; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise CognavError(f"{flag} {path}: the file is not writable")
    _check_parent_writable(path, flag)


def scene_map_path(out: Path, scene_name: str) -> Path:
    """Where ``cognav scene show --out OUT`` writes: ``OUT`` when it names a ``.png`` file,
    ``OUT/<scene>.png`` when ``OUT`` is an existing folder.

    Raises:
        CognavError: any other file name (the map is a PNG).
    """
    if out.is_dir():
        return out / f"{scene_name}{PNG_SUFFIX}"
    if out.suffix.lower() != PNG_SUFFIX:
        raise CognavError(
            f"--out {out}: scene show writes a PNG picture; name the file *.png "
            "(or give an existing folder)"
        )
    return out


def _cmd_scene_show(args: argparse.Namespace) -> int:
    from cognav.report.maps import save_scene_map

    out_arg = Path(args.out)
    if not out_arg.is_dir():
        scene_map_path(out_arg, "")  # a wrong file name fails before the scenes load
        check_out_file(out_arg)
    else:
        check_out_dir(out_arg)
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
    out = save_scene_map(scene, scene_map_path(out_arg, scene.name))
    cats = sorted(scene.categories())
    print(
        f"{scene.name}: {len(scene.instances)} objects ({', '.join(cats)}), "
        f"{len(scene.rooms)} rooms, {scene.navigable.sum() * scene.frame.resolution**2:.1f} "
        f"m² navigable -> {out}"
    )
    return 0


def _cmd_episodes_sample(args: argparse.Namespace) -> int:
    from cognav.sim.episodes import sample_episodes, write_episodes

    check_out_file(Path(args.out))
    scenes = load_scenes(args.scenes)
    episodes: list[Episode] = []
    for i, scene in enumerate(scenes):
        episodes.extend(sample_episodes(scene, args.per_scene, seed=args.seed + 1000 * i))
    write_episodes(args.out, episodes, {s.name: s for s in scenes})
    print(f"wrote {len(episodes)} episodes for {len(scenes)} scenes -> {args.out}")
    return 0


def variant_mapping(args: argparse.Namespace) -> dict[str, Any]:
    """The variant the agent flags describe — ``agent`` plus only the flags given — with
    every ``--set KEY=VALUE`` applied (dotted keys, YAML values), validated by the agent's
    spec (:func:`cognav.agents.specs.spec_from_mapping`) like a suite's variant.

    Raises:
        CognavError: one line naming the flag or the dotted key.
    """
    from cognav.agents.specs import check_agent, spec_from_mapping
    from cognav.eval.suite import apply_override

    variant: dict[str, Any] = {"agent": args.agent}
    if args.agent.startswith("remote:"):  # remote:URL, an agent served by `cognav serve`
        variant = {"agent": "remote", "url": args.agent[len("remote:") :]}
    check_agent(variant["agent"])
    for flag in ("engine", "scorer", "decide_every", "prompt_ablation"):
        value = getattr(args, flag)
        if value is not None:
            variant[flag] = value
    if getattr(args, "detector", None) is not None:
        kind, _, url = str(args.detector).partition(":")
        variant["detector"] = {"kind": kind, "url": url} if kind == "remote" else {"kind": kind}
    if args.states:
        variant["states"] = [s.strip().upper() for s in args.states.split(",") if s.strip()]
    llm: dict[str, Any] = {}
    if args.llm_config:
        llm.update(_read_yaml_mapping(Path(args.llm_config)))
    for key in ("backend", "model", "base_url", "cache_path", "model_path", "log_path"):
        value = getattr(args, f"llm_{key}")
        if value is not None:
            llm[key] = value
    if llm:
        variant["llm"] = llm
    if args.vlm_base_url is not None:
        variant["vlm"] = {"backend": "openai", "base_url": args.vlm_base_url}
        if args.vlm_model is not None:
            variant["vlm"]["model"] = args.vlm_model
    for assignment in args.set or ():
        apply_override(variant, assignment)
    try:
        spec_from_mapping(variant)  # a bad flag or --set fails here, before anything loads
    except CognavError as e:
        raise CognavError(f"agent {args.agent}: {e}") from None
    return variant


def _read_yaml_mapping(path: Path) -> dict[str, object]:
    import yaml

    from cognav.core.errors import InputFileError

    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputFileError(path, "no such file") from None
    except (OSError, yaml.YAMLError) as e:
        raise InputFileError(path, f"not valid YAML ({str(e).splitlines()[0]})") from None
    if isinstance(data, dict) and isinstance(data.get("llm"), dict):
        data = data["llm"]
    if not isinstance(data, dict):
        raise InputFileError(path, "expected a mapping of LLM settings (or an 'llm:' section)")
    return {str(k): v for k, v in data.items()}


def _detector_choice(text: str) -> str:
    """``--detector``: ``sim``, ``gt`` or ``remote:URL``."""
    if text in ("sim", "gt") or (text.startswith("remote:") and len(text) > len("remote:")):
        return text
    raise argparse.ArgumentTypeError(f"{text!r}: use sim, gt or remote:URL")


def _add_agent_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("agent settings (any field of the agent's spec with --set)")
    g.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a field of the agent's spec (dotted, YAML value), e.g. score_threshold=0.9, "
        "detector.false_positive_rate=0.02, planner.turn_angle=30; repeatable",
    )
    g.add_argument(
        "--detector",
        type=_detector_choice,
        default=None,
        metavar="sim|gt|remote:URL",
        help="the agent's detector: sim (the calibrated noisy one, default), gt (perfect "
        "labels, for ablations; same as --set detector.kind=gt) or remote:URL (an HTTP "
        "segmentation server, wire format in docs/perception.md)",
    )
    g.add_argument(
        "--engine",
        choices=["evidence", "llm"],
        default=None,
        help="CogNav's state-transition engine (default: evidence)",
    )
    g.add_argument(
        "--scorer",
        choices=["embedded", "prior", "llm"],
        default=None,
        help="CogNav's commonsense scores (default: embedded Gemma 3 270M PMI scores)",
    )
    g.add_argument("--states", default=None, help="enabled states, e.g. BS,OT (ablation)")
    g.add_argument(
        "--decide-every", type=_int_at_least(1), default=None, help="steps between decisions"
    )
    g.add_argument(
        "--prompt-ablation",
        default=None,
        help="only_categories, no_edges, no_room_type, no_spatial or no_history",
    )
    g.add_argument("--llm-config", default=None, help="YAML file with LLM settings")
    g.add_argument("--llm-backend", default=None, help="openai, llamacpp or replay")
    g.add_argument("--llm-model", default=None)
    g.add_argument("--llm-base-url", default=None, help="OpenAI-compatible API root")
    g.add_argument("--llm-cache-path", default=None, help="replay cache (records when live)")
    g.add_argument("--llm-model-path", default=None, help="GGUF file for llamacpp")
    g.add_argument("--llm-log-path", default=None, help="JSONL log of every LLM call")
    g.add_argument(
        "--vlm-base-url",
        default=None,
        help="OpenAI-compatible vision server for Set-of-Mark graph queries",
    )
    g.add_argument("--vlm-model", default=None, help="model name on the vision server")


def _run(
    variant: Mapping[str, Any],
    scenes_spec: str | None,
    episodes_spec: str | None,
    out: Path,
    max_episodes: int | None,
    seed: int,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    quiet: bool = False,
    protocol: str | None = None,
    env: str | None = None,
    habitat_config: str | None = None,
) -> dict[str, object]:
    """``cognav run``: a one-variant suite through :func:`cognav.eval.runner.run_suite`
    (``protocol``: the measurement protocol, ``sim.protocol``; None: the default;
    ``scenes_spec``/``episodes_spec`` None with ``env`` habitat: habitat's own episodes)."""
    from cognav.eval.runner import run_suite
    from cognav.eval.suite import suite_from_mapping

    agent = str(variant["agent"])
    data: dict[str, Any] = {"name": f"run-{agent}"}
    if scenes_spec is not None:
        data["scenes"] = scenes_spec
    if episodes_spec is not None:
        data["episodes"] = episodes_spec
    data |= {
        "seed": seed,
        "max_episodes": max_episodes,
        "workers": workers,
        "variants": [{"name": agent, **variant}],
    }
    if protocol is not None:
        data["sim"] = {"protocol": protocol}
    if env is not None:
        data["env"] = env
    if habitat_config is not None:
        data["habitat_config"] = habitat_config
    suite = suite_from_mapping(data, where="cognav run")
    return run_suite(suite, out, backend=backend, address=address, quiet=quiet, console=console)


def _cmd_eval(args: argparse.Namespace) -> int:
    from cognav.eval.results import RESULTS_FILE, SUMMARY_FILE
    from cognav.eval.runner import run_suite
    from cognav.eval.suite import load_suite, offline_suite

    out = Path(args.out)
    check_out_dir(out)
    suite = load_suite(args.config, args.set or ())
    if args.replay:
        suite = offline_suite(suite)
    summary = run_suite(
        suite,
        out,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        quiet=args.quiet,
        console=console,
    )
    variants: dict[str, dict[str, object]] = summary["variants"]
    for name, v in variants.items():
        sr = v["success"]
        spl = v["spl"]
        assert isinstance(sr, dict) and isinstance(spl, dict)
        if sr["mean"] is None:
            print(f"{name}: no episodes")
            continue
        lo, hi = sr["ci95"]
        print(
            f"{name}: {v['episodes']} episodes, success {sr['mean']:.3f} "
            f"[{lo:.3f}, {hi:.3f}], SPL {spl['mean']:.3f}"
        )
    print(f"-> {out / RESULTS_FILE}, {out / SUMMARY_FILE}")
    return 0


def check_run_sources(env: str | None, scenes: str | None, episodes: str | None) -> None:
    """``cognav run``'s episode sources: ``--scenes`` and ``--episodes`` with the embedded
    simulator; neither with ``--env habitat``, whose episodes and scenes are habitat's own
    dataset (refused rather than ignored: a user who names scenes expects them to run).

    Raises:
        CognavError: one line naming the flag.
    """
    if env == "habitat":
        for flag, value in (("--scenes", scenes), ("--episodes", episodes)):
            if value is not None:
                raise CognavError(
                    f"cognav run: {flag}: not with --env habitat (the episodes and scenes are "
                    "those of habitat's dataset in --habitat-config; choose them there)"
                )
        return
    for flag, value in (("--scenes", scenes), ("--episodes", episodes)):
        if value is None:
            raise CognavError(
                f"cognav run: {flag} is required (with --env habitat the episodes come from "
                "--habitat-config)"
            )


def _cmd_run(args: argparse.Namespace) -> int:
    check_out_dir(Path(args.out))
    check_run_sources(args.env, args.scenes, args.episodes)
    summary = _run(
        variant_mapping(args),
        args.scenes,
        args.episodes,
        Path(args.out),
        args.max_episodes,
        args.seed,
        workers=1 if args.workers is None else args.workers,
        backend=args.backend,
        address=args.address,
        quiet=args.quiet,
        protocol=args.protocol,
        env=args.env,
        habitat_config=args.habitat_config,
    )
    print(
        f"{summary['agent']}: {summary['episodes']} episodes, success {summary['success']:.3f}, "
        f"SPL {summary['spl']:.3f} -> {Path(args.out) / 'results.jsonl'}, "
        f"{Path(args.out) / 'summary.json'}"
    )
    return 0


def _add_worker_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("workers")
    g.add_argument(
        "--workers",
        type=_int_at_least(0),
        default=None,
        help="parallel workers (default: the suite's, 1 for run; 0 = one per CPU)",
    )
    g.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local process pool (default) or Ray (the [ray] extra)",
    )
    g.add_argument("--address", default=None, help="Ray cluster address (default: start one)")
    g.add_argument("--quiet", action="store_true", help="no progress bar or per-episode lines")


def _cmd_demo(args: argparse.Namespace) -> int:
    from cognav.demo import run_demo

    check_out_dir(Path(args.out))
    outputs = run_demo(Path(args.out), variant=variant_mapping(args), episodes=args.episodes)
    print("demo outputs:")
    for name, path in outputs.items():
        print(f"  {name}: {path}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from cognav.report.html import REPORT_DIR, build_report

    if args.out:
        check_out_dir(Path(args.out))
    elif Path(args.dir).is_dir():
        check_out_dir(Path(args.dir) / REPORT_DIR, flag="report folder")
    index = build_report(Path(args.dir), Path(args.out) if args.out else None)
    print(f"report -> {index} (open it in a browser; no server needed)")
    return 0


def _cmd_video(args: argparse.Namespace) -> int:
    from cognav.report.video import episode_video, find_episode_dir

    check_out_file(Path(args.out))
    episode_dir = find_episode_dir(Path(args.dir), args.episode, args.variant)
    out = episode_video(episode_dir, Path(args.out), fps=args.fps, every=args.every)
    print(f"video of {episode_dir} -> {out}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from cognav.agents.specs import spec_from_mapping
    from cognav.serve.app import TOKEN_ENV, RobotServer, ServerLimits, tls_context

    if args.keyfile is not None and args.certfile is None:
        raise CognavError("cognav serve: --keyfile needs --certfile (the certificate)")
    tls = tls_context(args.certfile, args.keyfile) if args.certfile is not None else None
    variant = variant_mapping(args)
    limits = ServerLimits(
        max_body_bytes=int(args.max_body_mb * 1024 * 1024),
        max_sessions=args.max_sessions,
        idle_timeout_s=args.idle_timeout,
    )
    server = RobotServer(
        spec_from_mapping(variant),
        os.environ.get(TOKEN_ENV),
        args.host,
        args.port,
        seed=args.seed,
        limits=limits,
        tls=tls,
    )
    if tls is None and args.host not in ("127.0.0.1", "localhost", "::1"):
        console.print(
            f"[yellow]warning:[/] listening on {args.host}: plain HTTP, anyone on the network "
            "sees the token and the images; use --certfile/--keyfile (HTTPS) or an SSH tunnel"
        )
    print(f"serving agent {variant['agent']} on {server.url} (Ctrl-C stops)", flush=True)
    previous = _stop_on_sigterm()
    try:
        server.serve_forever()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (a service manager's stop)
        print("cognav serve: stopped; open episodes were dropped", file=sys.stderr, flush=True)
    finally:
        server.shutdown()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _stop_on_sigterm() -> Any:
    """Make SIGTERM stop ``cognav serve`` like Ctrl-C (socket closed, exit 0); returns the
    previous handler (None outside the main thread, where Python sets no handlers)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def _cmd_data_fetch(args: argparse.Namespace) -> int:
    from cognav.data import data_dir, describe, fetch

    if args.list:
        print("\n".join(describe()))
        return 0
    if args.name is None:
        raise CognavError("data fetch: name a dataset (see `cognav data fetch --list`)")
    root = Path(args.dir) if args.dir is not None else data_dir()
    source = Path(args.source) if args.source is not None else None
    dest = fetch(
        args.name,
        source=source,
        dest_root=root,
        progress=sys.stderr.isatty(),
        only=args.only,
    )
    print(f"{args.name}: installed in {dest}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cognav", description="Zero-shot ObjectNav (CogNav).")
    p.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser(
        "demo", help="run CogNav on a bundled generated house, with pictures and traces"
    )
    d.add_argument("--out", default="cognav-demo", help="output folder (default: cognav-demo)")
    d.add_argument("--agent", default="cognav")
    d.add_argument("--episodes", type=_int_at_least(1), default=DEMO_EPISODES)
    _add_agent_flags(d)
    d.set_defaults(func=_cmd_demo)

    sc = sub.add_parser("scene", help="inspect scenes")
    scs = sc.add_subparsers(dest="scene_command", required=True)
    show = scs.add_parser("show", help="draw a scene's top-down map")
    show.add_argument("spec", help=SCENE_SPEC_HELP)
    show.add_argument("--out", required=True, help="PNG file, or a folder (gets SCENE.png)")
    show.add_argument(
        "--index", type=_int_at_least(0), default=0, help="which scene of the spec (default 0)"
    )
    show.add_argument("--name", default=None, help="pick the scene by name instead")
    show.set_defaults(func=_cmd_scene_show)

    ep = sub.add_parser("episodes", help="episode files")
    eps = ep.add_subparsers(dest="episodes_command", required=True)
    sample = eps.add_parser("sample", help="sample episodes into a Habitat .json.gz")
    sample.add_argument("--scenes", required=True, help=SCENE_SPEC_HELP)
    sample.add_argument("--per-scene", type=_int_at_least(1), required=True)
    sample.add_argument("--seed", type=_int_at_least(0), default=0)
    sample.add_argument("--out", required=True)
    sample.set_defaults(func=_cmd_episodes_sample)

    r = sub.add_parser("run", help="run one agent on episodes")
    r.add_argument("--agent", required=True)
    r.add_argument(
        "--scenes", default=None, help=f"{SCENE_SPEC_HELP} (required unless --env habitat)"
    )
    r.add_argument(
        "--episodes",
        default=None,
        help="sample:N, or a path/glob of .json.gz (required unless --env habitat, which "
        "runs habitat's own episodes)",
    )
    r.add_argument("--max-episodes", type=_int_at_least(1), default=None)
    r.add_argument("--seed", type=_int_at_least(0), default=0)
    r.add_argument("--out", required=True)
    r.add_argument(
        "--protocol",
        default=None,
        help="measures: habitat (default; view points, 0.1 m) or semexp (SemExp's Gibson rule)",
    )
    r.add_argument(
        "--env",
        default=None,
        help="where episodes run: sim (default, the embedded simulator) or habitat",
    )
    r.add_argument(
        "--habitat-config", default=None, help="habitat-lab task config YAML (--env habitat)"
    )
    _add_agent_flags(r)
    _add_worker_flags(r)
    r.set_defaults(func=_cmd_run)

    ev = sub.add_parser(
        "eval", help="run a suite (scenes x episodes x variants) from a YAML file, resumable"
    )
    ev.add_argument("--config", required=True, help="suite YAML file (see configs/)")
    ev.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a suite key (dotted, YAML value), e.g. sim.max_steps=100; repeatable",
    )
    ev.add_argument("--out", required=True, help="results folder (re-running resumes)")
    ev.add_argument(
        "--replay",
        action="store_true",
        help="answer every LLM/VLM from its recorded llm.cache_path (offline, no model)",
    )
    _add_worker_flags(ev)
    ev.set_defaults(func=_cmd_eval)

    sv = sub.add_parser(
        "serve", help="serve an agent over HTTP for a robot (token in COGNAV_TOKEN)"
    )
    sv.add_argument("--agent", default="cognav")
    sv.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    sv.add_argument("--port", type=_int_at_least(0), default=8765, help="default 8765")
    sv.add_argument("--seed", type=_int_at_least(0), default=0)
    sv.add_argument(
        "--idle-timeout", type=_positive_float, default=300.0, help="seconds (default 300)"
    )
    sv.add_argument("--max-sessions", type=_int_at_least(1), default=8)
    sv.add_argument("--max-body-mb", type=_positive_float, default=16.0)
    sv.add_argument(
        "--certfile", default=None, help="PEM certificate (chain): serve HTTPS only (TLS 1.2+)"
    )
    sv.add_argument(
        "--keyfile", default=None, help="PEM private key of --certfile (default: in --certfile)"
    )
    _add_agent_flags(sv)
    sv.set_defaults(func=_cmd_serve)

    rep = sub.add_parser("report", help="static HTML report of a results folder")
    rep.add_argument("dir", help="results folder (cognav eval/run --out DIR)")
    rep.add_argument("--out", default=None, help="report folder (default: DIR/report)")
    rep.set_defaults(func=_cmd_report)

    vid = sub.add_parser("video", help="GIF or MP4 of one episode's saved frames")
    vid.add_argument("dir", help="results folder, or one episode folder")
    vid.add_argument("--episode", default=None, help="episode id (in DIR/episodes/<variant>/)")
    vid.add_argument("--variant", default=None, help="variant, when several have the episode")
    vid.add_argument("--out", required=True, help="FILE.gif, or FILE.mp4 (needs imageio-ffmpeg)")
    vid.add_argument("--fps", type=_positive_float, default=8.0)
    vid.add_argument("--every", type=_int_at_least(1), default=1, help="keep every N-th step")
    vid.set_defaults(func=_cmd_video)

    data = sub.add_parser("data", help="datasets in the data directory ($COGNAV_DATA)")
    datas = data.add_subparsers(dest="data_command", required=True)
    fetch = datas.add_parser("fetch", help="download (resumable) or copy a dataset, checked")
    fetch.add_argument("name", nargs="?", default=None, help="dataset, e.g. semexp-gibson")
    fetch.add_argument(
        "--from",
        dest="source",
        default=None,
        help="local mirror: a folder laid out like the data directory, a flat folder or file "
        "holding some files by base name, or the release zip (files without a known sha256 "
        "are copied with an 'unverified' note)",
    )
    fetch.add_argument(
        "--only",
        action="append",
        default=None,
        metavar="train|val|PATTERN",
        help="fetch only these files (a top folder, a path or a glob; repeatable, or a comma list)",
    )
    fetch.add_argument("--dir", default=None, help="data directory (default: $COGNAV_DATA)")
    fetch.add_argument("--list", action="store_true", help="list the datasets and their files")
    fetch.set_defaults(func=_cmd_data_fetch)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    redact_logs()
    try:
        return int(args.func(args))
    except CognavError as e:
        print(f"cognav: error: {_one_line(str(e))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cognav: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        if e.filename is None:  # not about a path the user gave: a real failure
            raise
        problem = e.strerror or type(e).__name__
        print(f"cognav: error: {_one_line(f'{e.filename}: {problem}')}", file=sys.stderr)
        return 2


def _one_line(message: str) -> str:
    """``message`` redacted (no URL credentials or keys) and on one line."""
    return " ".join(redact_text(message).split()) or "error"


if __name__ == "__main__":
    raise SystemExit(main())
