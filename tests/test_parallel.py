"""Suites through the workers: results layout, resume, kill -9, process pool, Ray, frames."""

from __future__ import annotations

import io
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from rich.console import Console

from cognav.cli import main
from cognav.core.errors import CognavError
from cognav.eval import episode as episode_module
from cognav.eval.failures import FAILURE_KINDS
from cognav.eval.progress import SuiteProgress
from cognav.eval.results import read_results, result_key
from cognav.eval.runner import run_suite
from cognav.eval.suite import load_suite

REPO = Path(__file__).resolve().parents[1]
SMALL = {
    "episodes": "sample:1",
    "sim.max_steps": 30,
    "sim.camera.width": 96,
    "sim.camera.height": 72,
}
KEYS = ("success", "spl", "soft_spl", "steps", "collisions", "called_stop", "failure", "states")


def _suite_file(tmp_path: Path, **extra: Any) -> Path:
    data: dict[str, Any] = {
        "name": "tiny",
        "scenes": "procedural:0:2",
        "episodes": "sample:1",
        "seed": 0,
        "sim": {"max_steps": 30, "camera": {"width": 96, "height": 72}},
        "variants": [{"name": "fbe", "agent": "fbe"}, {"name": "cognav", "agent": "cognav"}],
    }
    data.update(extra)
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _lines(out: Path) -> list[dict[str, Any]]:
    return read_results(out / "results.jsonl")


def _by_key(lines: list[dict[str, Any]]) -> dict[tuple[str, str, str], dict[str, Any]]:
    return {result_key(ln): ln for ln in lines}


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The smoke suite, made smaller, run once serially: (suite file, results folder)."""
    tmp = tmp_path_factory.mktemp("serial")
    cfg = tmp / "smoke.yaml"  # configs/smoke.yaml, one episode per house, shorter and smaller
    smoke = load_suite(REPO / "configs" / "smoke.yaml", [f"{k}={v}" for k, v in SMALL.items()])
    cfg.write_text(smoke.to_yaml())
    out = tmp / "out"
    run_suite(load_suite(cfg), out, quiet=True)
    return cfg, out


def test_results_layout(serial: tuple[Path, Path]) -> None:
    cfg, out = serial
    lines = _lines(out)
    assert len(lines) == 4 and len(_by_key(lines)) == 4
    assert {ln["variant"] for ln in lines} == {"fbe", "cognav"}
    for ln in lines:
        for key in (
            "episode_id",
            "scene",
            "object_category",
            "success",
            "spl",
            "soft_spl",
            "distance_to_goal",
            "steps",
            "wall_time_s",
            "agent",
            "llm_calls",
            "variant",
            "failure",
            "timings",
            "timing_calls",
            "states",
            "fingerprint",
            "trace_dir",
        ):
            assert key in ln, key
        assert ln["failure"] is None if ln["success"] else ln["failure"] in FAILURE_KINDS
        assert ln["steps"] <= 30 and ln["timings"]["total"] > 0
    for ln in lines:
        if ln["variant"] == "cognav":
            assert len(ln["states"]) == ln["steps"]
            assert {"scene_graph", "landmark_graph", "room_type", "prompting"} <= set(ln["timings"])
            trace = json.loads((out / ln["trace_dir"] / "trace.json").read_text())
            assert {"states", "decisions", "path", "record", "frames", "maps"} <= set(trace)
            assert trace["record"]["episode_id"] == ln["episode_id"]
            assert len(trace["path"]) == ln["steps"] + 1 and len(trace["path"][0]) == 3
        else:
            assert ln["states"] is None and ln["trace_dir"] is None
    assert not (out / "episodes" / "fbe").exists()  # traces by default for cognav only
    suite = yaml.safe_load((out / "suite.yaml").read_text())
    assert suite["name"] == "smoke" and suite["sim"]["camera"]["width"] == 96
    summary = json.loads((out / "summary.json").read_text())
    assert summary["suite"] == "smoke" and list(summary["variants"]) == ["fbe", "cognav"]
    cog = summary["variants"]["cognav"]
    assert cog["episodes"] == 2 and set(cog["failures"]) == set(FAILURE_KINDS)
    for metric in ("success", "spl", "soft_spl", "distance_to_goal"):
        assert set(cog[metric]) >= {"mean", "ci95"}
    assert cog["timings"]["scene_graph"] > 0 and cog["timing_calls"]["landmark_graph"] > 0


def test_rerun_resumes_without_duplicates(serial: tuple[Path, Path], tmp_path: Path) -> None:
    cfg, done = serial
    out = tmp_path / "out"
    shutil.copytree(done, out)
    before = (out / "results.jsonl").read_bytes()
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert (out / "results.jsonl").read_bytes() == before  # nothing re-run
    # a torn last line (a crash mid-write) is cut off and its episode re-run
    data = before.splitlines(keepends=True)
    (out / "results.jsonl").write_bytes(b"".join(data[:-1]) + data[-1][:25])
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    lines = _lines(out)
    assert len(lines) == 4 and len(_by_key(lines)) == 4
    assert (out / "results.jsonl").read_bytes().count(b"\n") == 4


def test_changed_variant_settings_are_refused(
    serial: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg, done = serial
    out = tmp_path / "out"
    shutil.copytree(done, out)
    argv = ["eval", "--config", str(cfg), "--out", str(out), "--quiet"]
    assert main([*argv, "--set", "variants.cognav.decide_every=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'cognav'" in err[0] and "other settings" in err[0]


def test_episode_errors_are_logged_and_retried(
    serial: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg, done = serial
    out = tmp_path / "out"
    shutil.copytree(done, out)
    keep = [ln for ln in _lines(out) if ln["variant"] == "fbe" or ln["scene"] != "procedural-1"]
    (out / "results.jsonl").write_text("".join(json.dumps(ln) + "\n" for ln in keep))
    real = episode_module.execute_episode

    def flaky(
        sim: Any, truth: Any, suite: Any, variant: Any, episode: Any, rules: Any = None
    ) -> Any:
        if variant.label == "cognav" and sim.scene_name == "procedural-1":
            raise RuntimeError("simulated crash")
        return real(sim, truth, suite, variant, episode, rules)

    monkeypatch.setattr(episode_module, "execute_episode", flaky)
    with pytest.raises(CognavError, match="1 episode"):
        run_suite(load_suite(cfg), out, quiet=True)
    assert len(_lines(out)) == 3
    err = [json.loads(x) for x in (out / "errors.jsonl").read_text().splitlines()]
    assert err[0]["variant"] == "cognav" and "simulated crash" in err[0]["error"]
    assert json.loads((out / "summary.json").read_text())["variants"]["cognav"]["episodes"] == 1
    monkeypatch.setattr(episode_module, "execute_episode", real)
    run_suite(load_suite(cfg), out, quiet=True)
    assert len(_by_key(_lines(out))) == 4


def test_kill_9_then_resume_on_two_workers_gives_the_serial_results(
    serial: tuple[Path, Path], tmp_path: Path
) -> None:
    """``kill -9`` of a 2-worker ``cognav eval`` after its first result loses only the
    episodes in flight; the re-run (a process pool again) adds the rest, none twice, and
    every episode equals its serial run."""
    cfg, done = serial
    out = tmp_path / "out"
    results = out / "results.jsonl"
    cmd = [sys.executable, "-m", "cognav.cli", "eval", "--config", str(cfg), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "2", "--quiet"],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    first = _lines(out)
    assert 1 <= len(first) < 4
    assert main([*cmd[3:], "--workers", "2", "--quiet"]) == 0
    lines = _lines(out)
    assert len(lines) == 4 and len(_by_key(lines)) == 4  # all there, none twice
    got, want = _by_key(lines), _by_key(_lines(done))
    assert set(got) == set(want) and got.keys() >= _by_key(first).keys()
    for key, line in want.items():
        assert {k: got[key][k] for k in KEYS} == {k: line[k] for k in KEYS}, key


def test_a_variant_can_run_only_the_first_pairs(tmp_path: Path) -> None:
    """``max_episodes`` on a variant (a slow LLM row) runs a prefix of the suite's pairs;
    the other rows run all of them, and the summary counts each row's own episodes."""
    variants = [
        {"name": "random", "agent": "random"},
        {"name": "random-2", "agent": "random", "max_episodes": 2},
    ]
    cfg = _suite_file(tmp_path, episodes="sample:2", variants=variants)
    out = tmp_path / "out"
    summary = run_suite(load_suite(cfg), out, quiet=True)
    lines = _lines(out)
    full = [(ln["scene"], ln["episode_id"]) for ln in lines if ln["variant"] == "random"]
    cut = [(ln["scene"], ln["episode_id"]) for ln in lines if ln["variant"] == "random-2"]
    assert len(full) == 4 and len(cut) == 2
    pairs = [(s.name, e.episode_id) for s, e in load_suite(cfg).load_pairs()]
    assert sorted(cut) == sorted(pairs[:2])
    assert summary["variants"]["random-2"]["episodes"] == 2
    assert summary["variants"]["random"]["episodes"] == 4
    # a re-run with the row cut to 1 finds nothing to do and keeps both recorded lines
    again = _suite_file(
        tmp_path, episodes="sample:2", variants=[variants[0], variants[1] | {"max_episodes": 1}]
    )
    run_suite(load_suite(again), out, quiet=True)
    assert len(_lines(out)) == 6


def test_frames_and_maps_are_saved_small(tmp_path: Path) -> None:
    cfg = _suite_file(tmp_path, save_frames=True, frame_every=5, frame_width=64, max_episodes=1)
    out = tmp_path / "out"
    run_suite(load_suite(cfg), out, quiet=True)
    for ln in _lines(out):
        tdir = out / ln["trace_dir"]
        trace = json.loads((tdir / "trace.json").read_text())
        steps = [f["step"] for f in trace["frames"]]
        assert steps[0] == 0 and steps[-1] == ln["steps"]
        assert all(s % 5 == 0 for s in steps[:-1])
        img = cv2.imread(str(tdir / trace["frames"][0]["file"]))
        assert img is not None and img.shape[1] == 64 and img.shape[0] == 48  # from 96x72
        assert trace["maps"], ln["variant"]
        png = cv2.imread(str(tdir / trace["maps"][0]["file"]))
        assert png is not None and png.shape[2] == 3
        if ln["variant"] == "cognav":
            decided = {d["step"] for d in trace["decisions"]}
            assert {m["step"] for m in trace["maps"]} <= decided
        assert sorted(p.name for p in (tdir / "frames").iterdir()) == sorted(
            Path(f["file"]).name for f in trace["frames"]
        )


def test_progress_bar_on_a_terminal() -> None:
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=120)
    line = {
        "variant": "fbe",
        "scene": "s",
        "episode_id": "s-0",
        "object_category": "chair",
        "success": True,
        "spl": 0.5,
        "steps": 10,
        "wall_time_s": 1.0,
        "failure": None,
    }
    with SuiteProgress(["fbe"], {"fbe": 2}, [line], console=console) as progress:
        assert progress.bar is not None
        progress.finished(dict(line, episode_id="s-1", success=False, spl=0.0, failure="timeout"))
    text = buf.getvalue()
    assert "SR 0.50 SPL 0.25" in text and "2/2" in text
    quiet = io.StringIO()
    with SuiteProgress(["fbe"], {"fbe": 1}, [], Console(file=quiet), quiet=True) as p:
        p.finished(line)
    assert quiet.getvalue() == ""


def test_ray_backend_without_ray_is_one_line(
    serial: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cfg, _ = serial
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    argv = ["eval", "--config", str(cfg), "--out", str(tmp_path / "o"), "--backend", "ray"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cognav[ray]" in err[0]


@pytest.fixture
def local_ray() -> Iterator[Any]:
    """A local Ray instance on two CPUs, shut down afterwards (skipped where the ``[ray]``
    extra is not installed). The runner finds it started and uses it as it is."""
    ray = pytest.importorskip("ray", reason="Ray not installed (pip install -e '.[ray]')")
    assert not ray.is_initialized()
    ray.init(
        num_cpus=2,
        object_store_memory=128 * 1024**2,
        include_dashboard=False,
        logging_level=logging.WARNING,
        log_to_driver=False,
        configure_logging=True,
    )
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_backend_gives_the_serial_results(
    serial: tuple[Path, Path], tmp_path: Path, local_ray: Any
) -> None:
    cfg, done = serial
    out = tmp_path / "out"
    run_suite(load_suite(cfg), out, workers=2, backend="ray", quiet=True)
    got, want = _by_key(_lines(out)), _by_key(_lines(done))
    assert set(got) == set(want)
    for key, line in want.items():
        assert {k: got[key][k] for k in KEYS} == {k: line[k] for k in KEYS}, key
    assert local_ray.is_initialized()  # the runner used this instance and left it running


def test_run_is_a_one_variant_suite(tmp_path: Path) -> None:
    out = tmp_path / "r"
    argv = [
        "run",
        "--agent",
        "fbe",
        "--scenes",
        "procedural:0:1",
        "--episodes",
        "sample:2",
        "--max-episodes",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["agent"] == "fbe" and summary["episodes"] == 1  # the flat keys stay
    assert summary["variants"]["fbe"]["episodes"] == 1
    assert (out / "suite.yaml").exists()
    argv[argv.index("1")] = "2"
    assert main(argv) == 0
    lines = _lines(out)
    assert len(lines) == 2 and len(_by_key(lines)) == 2
    assert np.isfinite([ln["spl"] for ln in lines]).all()


def test_two_runs_never_write_one_folder(serial: tuple[Path, Path], tmp_path: Path) -> None:
    fcntl = pytest.importorskip("fcntl")
    cfg, _ = serial
    out = tmp_path / "out"
    out.mkdir()
    with (out / ".lock").open("a") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)  # another run holds it
        with pytest.raises(CognavError, match="another cognav run"):
            run_suite(load_suite(cfg), out, quiet=True)
    assert not (out / "results.jsonl").exists()
