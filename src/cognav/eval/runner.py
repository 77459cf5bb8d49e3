"""Run agents on episodes and record Habitat measures; run whole evaluation suites.

``DIR/results.jsonl`` gets one JSON line per finished episode, appended, flushed and fsynced
as each episode ends (so an interrupted run loses at most the episodes in flight);
re-running into the same folder skips episodes already recorded. ``DIR/summary.json``
aggregates them.

* :func:`run_episode` runs one episode of an agent in any :class:`~cognav.sim.base.Env`;
* :func:`run_suite` runs a :class:`~cognav.eval.suite.SuiteConfig` (scenes x episodes x
  variants; with ``env: habitat`` habitat's own dataset episodes x variants) through the
  workers of :mod:`cognav.eval.parallel` — the machinery behind both ``cognav eval`` and
  ``cognav run``. Its results folder::

      DIR/suite.yaml        the resolved suite (after --set overrides)
      DIR/results.jsonl     one line per finished episode (see execute_episode)
      DIR/summary.json      per variant, with 95 % CIs (cognav.eval.aggregate)
      DIR/errors.jsonl      episodes that raised (retried by the next run)
      DIR/episodes/<variant>/<episode_id>/trace.json, frames/NNN.jpg, maps/NNN.png
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console

from cognav.core.errors import CognavError
from cognav.core.redact import redact, redact_text
from cognav.eval.failures import FailureRules
from cognav.eval.pairs import RunItem, items_of_pairs
from cognav.scenes.scene import Scene
from cognav.sim.episodes import Episode

if TYPE_CHECKING:
    from cognav.eval.suite import SuiteConfig

from cognav.eval.episode import (
    EpisodeOutput,
    json_default,
)
from cognav.eval.progress import SuiteProgress
from cognav.eval.results import (
    ERRORS_FILE,
    RESULTS_FILE,
    SUMMARY_FILE,
    ResultsStore,
    result_key,
    short,
    summarize,
    write_atomic,
    write_episode_files,
)

log = logging.getLogger(__name__)

LOCK_FILE = ".lock"
SUITE_FILE = "suite.yaml"


def suite_yaml(suite: SuiteConfig) -> str:
    """``DIR/suite.yaml``: the resolved suite as YAML, with every secret (URL credentials,
    key-like query values) replaced by ``***`` (:func:`cognav.core.redact.redact`)."""
    import yaml

    data = redact(suite.model_dump(mode="json"))
    return str(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))


def run_suite(
    suite: SuiteConfig,
    out_dir: Path,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    quiet: bool = False,
    console: Console | None = None,
    rules: FailureRules | None = None,
    pairs: Sequence[tuple[Scene, Episode]] | None = None,
    items: Sequence[RunItem] | None = None,
) -> dict[str, Any]:
    """Run every (variant, scene, episode) of ``suite`` not yet in ``out_dir/results.jsonl``
    and write ``suite.yaml``, the results, the traces and ``summary.json``.

    Resume: episodes whose (variant, scene, episode_id) is already recorded are skipped, so
    re-running the same command after a crash or ``kill -9`` only runs what is missing.
    A variant whose settings changed since its lines were recorded (another fingerprint) is
    an error. Episodes that raise are logged to ``errors.jsonl`` and the command fails at
    the end (after writing the summary); re-running retries them.

    ``workers``: None = ``suite.workers``; 0 = one per CPU (``local``) or per cluster CPU
    (``ray``). ``backend``: ``local`` (process pool; one worker runs in this process) or
    ``ray`` (``address``: the cluster, None = start a local one). ``pairs``: the (scene,
    episode) pairs when already loaded, or ``items`` the episodes to run (default:
    :meth:`SuiteConfig.load_items`: the paired scenes and episodes, or with ``env:
    habitat`` habitat's own dataset; each worker opens its own environment).

    Returns the summary (see :mod:`cognav.eval.aggregate`; a one-variant suite also gets
    :func:`summarize`'s flat keys at the top level).
    """
    if backend not in ("local", "ray"):
        raise CognavError(f"--backend {backend!r}: use local or ray")
    n_workers = suite.workers if workers is None else workers
    if n_workers < 0:
        raise CognavError(f"--workers {n_workers}: must be >= 0")
    check_suite_setup(suite)  # a missing backend or key: once, not once per episode
    if items is None:  # every input error surfaces before anything runs
        items = items_of_pairs(pairs) if pairs is not None else suite.load_items()
    make_output_dir(out_dir)
    with _exclusive(out_dir):
        return _run_suite_locked(
            suite, out_dir, items, n_workers, backend, address, quiet, console, rules
        )


def check_suite_setup(suite: SuiteConfig) -> None:
    """Check, before any episode runs, that every variant's LLM/VLM can work here
    (:meth:`cognav.agents.specs.AgentSpec.check_setup`; no server is contacted).

    Raises:
        CognavError: one line naming the suite, the variant and the field.
    """
    for i, v in enumerate(suite.variants):
        try:
            v.check_setup(where=f"variants[{i}].")
        except CognavError as e:
            raise CognavError(f"suite {suite.name}: variant {v.label!r}: {e}") from None


def make_output_dir(path: Path, flag: str = "--out") -> None:
    """Create the results folder ``path`` (and its parents), or raise a CognavError naming
    it: a file in the way, a parent that is a file, no permission."""
    if path.exists() and not path.is_dir():
        raise CognavError(f"{flag} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CognavError(f"{flag} {path}: cannot create the folder ({e.strerror or e})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise CognavError(f"{flag} {path}: the folder is not writable")


@contextmanager
def _exclusive(out_dir: Path) -> Iterator[None]:
    """Hold ``DIR/.lock`` (an advisory ``flock``, released by the kernel even on
    ``kill -9``) so that two runs never write one results folder at once."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    with (out_dir / LOCK_FILE).open("a") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise CognavError(
                f"{out_dir}: another cognav run is writing this results folder"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _run_suite_locked(
    suite: SuiteConfig,
    out_dir: Path,
    items: Sequence[RunItem],
    n_workers: int,
    backend: str,
    address: str | None,
    quiet: bool,
    console: Console | None,
    rules: FailureRules | None,
) -> dict[str, Any]:
    from cognav.eval.aggregate import summarize_suite
    from cognav.eval.parallel import Task, WorkerSpec, run_tasks

    prints = suite.fingerprints()
    store = ResultsStore(out_dir / RESULTS_FILE)
    existing = store.read()
    done: set[tuple[str, str, str]] = set()
    for line in existing:
        key = result_key(line)
        fp = line.get("fingerprint")
        if key[0] in prints and fp is not None and fp != prints[key[0]]:
            raise CognavError(
                f"{store.path}: variant {key[0]!r} was recorded with other settings "
                f"(fingerprint {short(fp)}, now {prints[key[0]]}); write to another --out, "
                "rename the variant, or remove its lines to re-run it"
            )
        done.add(key)
    # only now that the recorded lines are known to belong to this suite
    write_atomic(out_dir / SUITE_FILE, suite_yaml(suite).encode())
    names = [v.label for v in suite.variants]
    tasks: list[Task] = []
    totals = dict.fromkeys(names, 0)
    wanted: set[tuple[str, str, str]] = set()
    for i, item in enumerate(items):
        episode = item.episode
        for variant in suite.variants:
            name = variant.label
            if variant.max_episodes is not None and i >= variant.max_episodes:
                continue
            totals[name] += 1
            key = (name, item.scene_name, episode.episode_id)
            wanted.add(key)
            if key not in done:
                tasks.append(Task(len(tasks), name, item.scene_name, episode, item.scene))
    recorded = [line for line in existing if result_key(line) in wanted]
    errors: list[str] = []
    errors_path = out_dir / ERRORS_FILE
    with store, SuiteProgress(names, totals, recorded, console, quiet) as progress:

        def on_outcome(outcome: Any) -> None:
            if outcome.error is not None:
                errors.append(f"{outcome.variant} {outcome.scene} {outcome.episode_id}")
                error = redact_text(outcome.error)
                with errors_path.open("a", encoding="utf-8") as f:
                    f.write(
                        json.dumps(
                            {
                                "variant": outcome.variant,
                                "scene": outcome.scene,
                                "episode_id": outcome.episode_id,
                                "error": error,
                            }
                        )
                        + "\n"
                    )
                progress.failed(outcome.variant, outcome.scene, outcome.episode_id, error)
                return
            output = EpisodeOutput(redact(outcome.line), outcome.files)
            write_episode_files(out_dir, output)
            store.append(output.line)
            progress.finished(output.line)

        if tasks:
            spec = WorkerSpec(suite=suite.model_dump(mode="json"), rules=rules)
            run_tasks(tasks, spec, on_outcome, workers=n_workers, backend=backend, address=address)
    lines = [line for line in store.read() if result_key(line) in wanted]
    summary = summarize_suite(lines, {v.label: v.agent for v in suite.variants}, suite.name)
    if len(suite.variants) == 1:
        v = suite.variants[0]
        summary = {
            **summarize([ln for ln in lines if result_key(ln)[0] == v.label], v.agent),
            **summary,
        }
    write_atomic(
        out_dir / SUMMARY_FILE,
        (json.dumps(redact(summary), indent=2, default=json_default) + "\n").encode(),
    )
    if errors:
        raise CognavError(
            f"{len(errors)} episode(s) failed with an error (first: {errors[0]}); details in "
            f"{errors_path}; re-run the same command to retry them"
        )
    return summary
