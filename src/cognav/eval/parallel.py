"""Workers for :func:`cognav.eval.runner.run_suite`: serial, a local process pool, or Ray.

A :class:`Task` is one (variant, scene, episode); a worker (:class:`EpisodeWorker`) runs it
and returns an :class:`Outcome` — the results line and the trace files as bytes, or the
error — to the parent, which alone writes the results folder. Every worker keeps the
:class:`~cognav.sim.env.Simulator` of the last few scenes it ran (their goal-distance fields
are cached inside), so tasks are handed out scene by scene. With ``env: habitat`` each
worker opens one habitat environment from the suite's ``habitat_config`` (habitat loads
each episode's scene itself) and its results lines also carry habitat's ``scene_id``.

* ``workers == 1`` (``local``): the tasks run one after the other in this process;
* ``workers > 1`` (``local``): a :class:`concurrent.futures.ProcessPoolExecutor` with the
  ``spawn`` start method; each worker process limits numba, OpenCV and BLAS to one thread
  (N processes on N cores, no oversubscription) and dies with its parent (Linux
  ``PR_SET_PDEATHSIG``), so a ``kill -9`` of the parent leaves no orphan running. At most
  two tasks per worker are queued at a time, so a kill loses at most the episodes in flight;
* ``ray``: one actor per worker (``num_cpus=1``) on a Ray cluster (``address``, or a local
  one started for the run); scenes go to the object store once and each actor fetches a
  scene only when it does not hold its simulator; an actor that died is replaced and its
  episode reported as an error (retried by the next run). Needs the optional extra
  ``pip install 'cognav[ray]'``; the workers must be able to import cognav (same
  environment, or a Ray ``runtime_env``) and read any LLM cache/model file the suite names.

This module imports nothing heavy at import time (the worker processes set their thread
limits before numba and BLAS start their pools).
"""

from __future__ import annotations

import collections
import ctypes
import importlib
import logging
import multiprocessing
import os
import signal
import socket
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from cognav.core.errors import CognavError

if TYPE_CHECKING:
    from cognav.eval.failures import FailureRules
    from cognav.eval.suite import SuiteConfig
    from cognav.scenes.scene import Scene
    from cognav.sim.base import Env, GroundTruth
    from cognav.sim.episodes import Episode

__all__ = [
    "RAY_MISSING",
    "EpisodeWorker",
    "Outcome",
    "RedactingFormatter",
    "Task",
    "WorkerSpec",
    "limit_threads",
    "own_scene_line",
    "redact_logs",
    "run_tasks",
]

log = logging.getLogger(__name__)

#: The one-line error when ``--backend ray`` is asked for without Ray installed.
RAY_MISSING = (
    "--backend ray needs Ray, which is not installed: pip install 'cognav[ray]' "
    "(or use --backend local)"
)
#: Environment variables that cap the thread pools of BLAS, OpenMP and numba.
THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMBA_NUM_THREADS",
)
#: Tasks queued per worker (one running, one waiting).
QUEUE_PER_WORKER = 2
#: Simulators a worker keeps (least recently used dropped first).
SIM_CACHE = 3


@dataclass(frozen=True)
class Task:
    """One episode to run. ``scene``: the Scene itself (serial and process pool), a
    one-item list holding its Ray object reference (Ray), or None once resolved."""

    index: int
    variant: str
    scene_name: str
    episode: Episode
    scene: Any = None


@dataclass
class Outcome:
    """A finished task: the results ``line`` and trace ``files`` (path relative to the
    results folder, bytes), or ``error`` (the traceback text) when the episode raised."""

    index: int
    variant: str
    scene: str
    episode_id: str
    line: dict[str, Any] | None = None
    files: list[tuple[str, bytes]] = field(default_factory=list)
    error: str | None = None


@dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs besides its tasks, as plain data: the resolved suite
    (``SuiteConfig.model_dump(mode="json")``) and the failure rules."""

    suite: dict[str, Any]
    rules: FailureRules | None = None


def limit_threads(n: int = 1) -> None:
    """Cap numba, OpenCV, BLAS and OpenMP to ``n`` threads in this process."""
    for var in THREAD_VARS:
        os.environ[var] = str(n)
    import cv2
    import numba

    numba.set_num_threads(min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", n))))
    cv2.setNumThreads(n)
    # threadpoolctl (a scikit-learn dependency) caps BLAS pools already started
    importlib.import_module("threadpoolctl").threadpool_limits(n)


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    except OSError:
        log.debug("prctl(PR_SET_PDEATHSIG) unavailable")


class EpisodeWorker:
    """Runs tasks; keeps the simulators of the last :data:`SIM_CACHE` scenes."""

    def __init__(self, spec: WorkerSpec) -> None:
        from cognav.eval.suite import suite_from_mapping

        self.spec = spec
        self.suite: SuiteConfig = suite_from_mapping(spec.suite, where="suite")
        self.sim_config = self.suite.sim.to_config()
        self._sims: collections.OrderedDict[str, tuple[Env, GroundTruth | None]] = (
            collections.OrderedDict()
        )

    def simulator(
        self, name: str, scene: Callable[[], Scene | None]
    ) -> tuple[Env, GroundTruth | None]:
        """The cached environment (and its ground truth) of scene ``name`` (``scene()``
        gives the scene when it is not cached); with an environment that brings its own
        scenes (``habitat``) one environment serves every scene."""
        from cognav.eval.envs import make_env, uses_cognav_scenes

        if not uses_cognav_scenes(self.suite.env):
            name = f"<{self.suite.env}>"
        sim = self._sims.get(name)
        if sim is None:
            sim = make_env(
                self.suite.env,
                scene() if uses_cognav_scenes(self.suite.env) else None,
                self.sim_config,
                habitat_config=self.suite.habitat_config,
            )
            self._sims[name] = sim
            while len(self._sims) > SIM_CACHE:
                self._sims.popitem(last=False)
        self._sims.move_to_end(name)
        return sim

    def run(self, task: Task, scene: Callable[[], Scene | None] | None = None) -> Outcome:
        """Run one task; an exception becomes the outcome's ``error``."""
        from cognav.eval.episode import execute_episode

        out = Outcome(task.index, task.variant, task.scene_name, task.episode.episode_id)
        try:
            env, truth = self.simulator(task.scene_name, scene or (lambda: task.scene))
            result = execute_episode(
                env,
                truth,
                self.suite,
                self.suite.variant(task.variant),
                task.episode,
                self.spec.rules,
            )
        except Exception:  # an episode must not take the whole evaluation down
            out.error = traceback.format_exc(limit=20)
            return out
        out.line = result.line
        out.files = result.files
        if self.suite.env != "sim":
            out.files = own_scene_line(out.line, out.files, task.episode.scene_id)
        return out


def own_scene_line(
    line: dict[str, Any], files: Sequence[tuple[str, bytes]], scene_id: str
) -> list[tuple[str, bytes]]:
    """A results line (changed in place) and its trace files for an environment that brings
    its own scenes (habitat): the line gets habitat's ``scene_id``, and since habitat's
    episode ids repeat across scenes (``"0"``, ``"1"``... per HM3D scene) the trace folder
    ``episodes/<variant>/<episode_id>`` moves to ``episodes/<variant>/<scene>/<episode_id>``
    (also in ``trace.json``'s record). Returns the files at their new paths."""
    import json
    import re

    line["scene_id"] = scene_id
    old = line.get("trace_dir")
    if not old:
        return list(files)
    head, _, leaf = str(old).rpartition("/")
    where = re.sub(r"[^A-Za-z0-9._+-]", "_", str(line["scene"])).lstrip(".") or "_"
    new = f"{head}/{where}/{leaf}"
    line["trace_dir"] = new
    out: list[tuple[str, bytes]] = []
    for path, data in files:
        if path.startswith(f"{old}/"):
            rel = path[len(old) + 1 :]
            if rel == "trace.json":
                doc = json.loads(data)
                if isinstance(doc.get("record"), dict):
                    doc["record"].update(trace_dir=new, scene_id=scene_id)
                data = (json.dumps(doc, separators=(",", ":")) + "\n").encode()
            path = f"{new}/{rel}"
        out.append((path, data))
    return out


# ------------------------------------------------------------------- local pool

_worker: EpisodeWorker | None = None  # one per worker process (set by the initializer)


class RedactingFormatter(logging.Formatter):
    """Log lines with URL credentials and key-like query values hidden
    (:func:`cognav.core.redact.redact_text`), around another formatter."""

    def __init__(self, inner: logging.Formatter | None = None) -> None:
        super().__init__()
        self.inner = inner or logging.Formatter()

    def format(self, record: logging.LogRecord) -> str:
        from cognav.core.redact import redact_text

        return redact_text(self.inner.format(record))


def redact_logs(level: int = logging.WARNING) -> None:
    """Make this process's log lines on stderr go through :class:`RedactingFormatter`
    (configuring the root logger at ``level`` when nothing did yet)."""
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    for handler in logging.getLogger().handlers:
        if not isinstance(handler.formatter, RedactingFormatter):
            handler.setFormatter(RedactingFormatter(handler.formatter))


def _init_worker(spec: WorkerSpec) -> None:
    global _worker
    _die_with_parent()
    redact_logs()
    # Ctrl-C reaches the whole process group; the parent alone answers it (and kills us)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_threads(1)
    _worker = EpisodeWorker(spec)


def _run_in_worker(task: Task) -> Outcome:
    if _worker is None:
        raise RuntimeError("worker process not initialised")
    return _worker.run(task)


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while worker processes are started, so that they inherit the
    ignoring from their first instruction (a Ctrl-C during their start-up must not print
    their tracebacks); the parent's handler is back when the block ends. A no-op outside
    the main thread, where Python cannot change signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _kill_workers(executor: ProcessPoolExecutor, processes: Sequence[Any]) -> None:
    """Stop the pool now: cancel what is queued and SIGKILL our own worker processes (by
    their handles), then reap them so that none is left behind."""
    executor.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        try:
            proc.kill()
        except (OSError, ValueError):  # already gone, or its handle closed
            continue
    for proc in processes:
        try:
            proc.join(timeout=5)
        except (OSError, ValueError, AssertionError):
            continue


@contextmanager
def _thread_env() -> Iterator[None]:
    """Thread caps in the environment while the pool spawns its workers (restored after)."""
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    os.environ.update(dict.fromkeys(THREAD_VARS, "1"))
    try:
        yield
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def _run_serial(
    tasks: Sequence[Task], spec: WorkerSpec, on_outcome: Callable[[Outcome], None]
) -> None:
    worker = EpisodeWorker(spec)
    for task in tasks:
        on_outcome(worker.run(task))


def _run_pool(
    tasks: Sequence[Task],
    spec: WorkerSpec,
    on_outcome: Callable[[Outcome], None],
    workers: int,
) -> None:
    ctx = multiprocessing.get_context("spawn")
    queue = iter(tasks)
    pending: dict[Future[Outcome], Task] = {}
    processes: list[Any] = []
    with _thread_env():
        executor = ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(spec,)
        )
    try:

        def submit_next() -> None:
            task = next(queue, None)
            if task is not None:
                # A submit may start a worker (while fewer than ``workers`` run): only then
                # is SIGINT ignored, so that a Ctrl-C after start-up is never lost.
                if len(processes) < workers:
                    with _thread_env(), _sigint_ignored():
                        pending[executor.submit(_run_in_worker, task)] = task
                else:
                    pending[executor.submit(_run_in_worker, task)] = task
                # the handles, while the executor still has them (shutdown forgets them)
                for proc in list((getattr(executor, "_processes", None) or {}).values()):
                    if proc not in processes:
                        processes.append(proc)

        for _ in range(workers * QUEUE_PER_WORKER):
            submit_next()
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: pending[f].index):
                task = pending.pop(fut)
                try:
                    outcome = fut.result()
                except BrokenProcessPool:
                    raise CognavError(
                        "a worker process died (killed or out of memory) while running "
                        f"{task.variant} {task.episode.episode_id}; finished episodes are "
                        "saved: re-run the same command to resume"
                    ) from None
                on_outcome(outcome)
                submit_next()
    except BaseException:  # Ctrl-C (KeyboardInterrupt), a dead worker, an error
        _kill_workers(executor, processes)
        raise
    executor.shutdown(wait=True)


# ------------------------------------------------------------------------- ray


class _RayWorker:
    """The Ray actor body: an :class:`EpisodeWorker` that fetches scenes lazily."""

    def __init__(self, spec: WorkerSpec) -> None:
        limit_threads(1)
        self.worker = EpisodeWorker(spec)

    def run(self, task: Task) -> Outcome:
        ray = importlib.import_module("ray")
        holder = task.scene

        def fetch() -> Scene | None:
            scene: Scene | None = ray.get(holder[0]) if isinstance(holder, list) else holder
            return scene

        return self.worker.run(replace(task, scene=None), fetch)


def _import_ray() -> Any:
    try:
        return importlib.import_module("ray")
    except ImportError:
        raise CognavError(RAY_MISSING) from None


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast (Ray itself retries for minutes) when ``HOST:PORT`` or ``ray://HOST:PORT``
    does not accept connections; ``auto``/``local`` are left to Ray."""
    if address in ("auto", "local"):
        return
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise CognavError(f"--address {address!r}: expected HOST:PORT, ray://HOST:PORT or auto")
    try:
        socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)), timeout_s).close()
    except OSError as e:
        raise CognavError(f"--address {address}: cannot reach the Ray cluster ({e})") from None


def _run_ray(
    tasks: Sequence[Task],
    spec: WorkerSpec,
    on_outcome: Callable[[Outcome], None],
    workers: int,
    address: str | None,
) -> None:
    ray = _import_ray()
    started = not ray.is_initialized()
    if started and address is not None:
        _check_reachable(address)
    if started:
        try:
            ray.init(
                address=address,
                include_dashboard=False,
                logging_level=logging.WARNING,
                configure_logging=True,
            )
        except Exception as e:  # a bad address, no cluster there
            raise CognavError(f"--address {address}: cannot connect to Ray ({e})") from None
    try:
        n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        n = min(n, len(tasks))
        actor_cls = ray.remote(num_cpus=1)(_RayWorker)
        actors = [actor_cls.remote(spec) for _ in range(n)]
        refs: dict[str, Any] = {}
        queue = collections.deque(tasks)
        last_scene: list[str | None] = [None] * n
        inflight: dict[Any, tuple[int, Task]] = {}

        def dispatch(i: int) -> None:
            if not queue:
                return
            pick = 0
            for j, t in enumerate(queue):  # keep an actor on its scene when possible
                if j >= 64:
                    break
                if t.scene_name == last_scene[i]:
                    pick = j
                    break
            task = queue[pick]
            del queue[pick]
            last_scene[i] = task.scene_name
            if task.scene is None:  # an environment with its own scenes (habitat)
                ref = actors[i].run.remote(task)
            else:
                if task.scene_name not in refs:
                    refs[task.scene_name] = ray.put(task.scene)
                ref = actors[i].run.remote(replace(task, scene=[refs[task.scene_name]]))
            inflight[ref] = (i, task)

        for i in range(n):
            dispatch(i)
        while inflight:
            ready, _ = ray.wait(list(inflight), num_returns=1)
            for ref in ready:
                i, task = inflight.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as e:  # the actor died: replace it, report the episode
                    outcome = Outcome(
                        task.index,
                        task.variant,
                        task.scene_name,
                        task.episode.episode_id,
                        error=f"Ray worker failed: {type(e).__name__}: {e}",
                    )
                    actors[i] = actor_cls.remote(spec)
                    last_scene[i] = None
                on_outcome(outcome)
                dispatch(i)
    finally:
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------ entry


def run_tasks(
    tasks: Sequence[Task],
    spec: WorkerSpec,
    on_outcome: Callable[[Outcome], None],
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
) -> None:
    """Run ``tasks`` and hand each :class:`Outcome` to ``on_outcome`` in this process as it
    arrives (see the module docstring). ``workers`` 0: one per CPU (cluster CPUs for Ray).

    Raises:
        CognavError: Ray missing or unreachable, a worker process that died.
    """
    if not tasks:
        return
    if backend == "ray":
        _run_ray(tasks, spec, on_outcome, workers, address)
        return
    if backend != "local":
        raise CognavError(f"--backend {backend!r}: use local or ray")
    if address is not None:
        raise CognavError("--address is for --backend ray")
    n = workers if workers > 0 else (os.cpu_count() or 1)
    n = min(n, len(tasks))
    if n <= 1:
        _run_serial(tasks, spec, on_outcome)
    else:
        _run_pool(tasks, spec, on_outcome, n)
