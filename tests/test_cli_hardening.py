"""User mistakes end in exit code 2 and one line; nothing recorded is lost; setup errors
surface before any episode runs; no secret reaches what cognav writes; Ctrl-C on a
process pool ends cleanly and resumably."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from cognav.agents.specs import spec_from_mapping
from cognav.cli import main
from cognav.core.errors import CognavError
from cognav.eval import episode as episode_module
from cognav.eval import runner
from cognav.eval.results import read_results, result_key
from cognav.reasoning.llm import preflight
from cognav.reasoning.llm.config import LLMConfig, LLMConfigError
from cognav.reasoning.llm.preflight import check_llm_setup

REPO = Path(__file__).resolve().parents[1]
SECRET = "s3cr3tpw"
CRED_URL = f"http://me:{SECRET}@llm.example:8000/v1"


def _suite(tmp_path: Path, filename: str = "tiny.yaml", **extra: Any) -> Path:
    data: dict[str, Any] = {
        "name": "tiny",
        "scenes": "procedural:0:1",
        "episodes": "sample:2",
        "seed": 0,
        "sim": {"max_steps": 8, "camera": {"width": 64, "height": 48}},
        "variants": [{"name": "fbe", "agent": "fbe"}],
    }
    data.update(extra)
    path = tmp_path / filename
    path.write_text(yaml.safe_dump(data))
    return path


def _one_err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _argv(command: str, out: Path, tmp_path: Path) -> list[str]:
    """``command``'s arguments with ``--out out`` (inputs that would otherwise be fine)."""
    if command == "run":
        return ["run", "--agent", "oracle", "--scenes", "procedural:0:1"] + [
            "--episodes",
            "sample:1",
            "--out",
            str(out),
        ]
    if command == "eval":
        return ["eval", "--config", str(_suite(tmp_path)), "--out", str(out)]
    if command == "demo":
        return ["demo", "--agent", "oracle", "--episodes", "1", "--out", str(out)]
    if command == "report":
        results = tmp_path / "results"
        results.mkdir(exist_ok=True)
        return ["report", str(results), "--out", str(out)]
    if command == "video":
        return ["video", str(tmp_path), "--out", str(out)]
    if command == "scene":
        return ["scene", "show", "procedural:3:1", "--out", str(out)]
    if command == "episodes":
        return ["episodes", "sample", "--scenes", "procedural:3:1", "--per-scene", "1"] + [
            "--out",
            str(out),
        ]
    raise AssertionError(command)


DIR_COMMANDS = ["run", "eval", "demo", "report"]
FILE_COMMANDS = ["video", "scene", "episodes"]


# ------------------------------------------------------------------ output locations


@pytest.mark.parametrize("command", DIR_COMMANDS)
def test_out_folder_that_is_a_file(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "taken"
    out.write_text("mine\n")
    assert main(_argv(command, out, tmp_path)) == 2
    line = _one_err_line(capsys)
    assert str(out) in line and "not a folder" in line
    assert out.read_text() == "mine\n"


@pytest.mark.parametrize("command", DIR_COMMANDS + FILE_COMMANDS)
def test_out_under_a_file(command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "plain.txt"
    blocker.write_text("x")
    suffix = {"video": "v.gif", "scene": "m.png", "episodes": "e.json.gz"}.get(command, "d")
    out = blocker / "sub" / suffix
    assert main(_argv(command, out, tmp_path)) == 2
    line = _one_err_line(capsys)
    assert str(out) in line and str(blocker) in line and "is a file" in line


@pytest.mark.parametrize("command", DIR_COMMANDS + FILE_COMMANDS)
def test_out_in_a_read_only_folder(
    command: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A folder without write permission (root may write anywhere, so the permission check
    itself, os.access, answers "no" for this folder)."""
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path: Any, mode: int, *args: Any, **kwargs: Any) -> bool:
        if Path(path) == locked and mode & os.W_OK:
            return False
        return real_access(path, mode, *args, **kwargs)

    monkeypatch.setattr(os, "access", access)
    suffix = {"video": "v.gif", "scene": "m.png", "episodes": "e.json.gz"}.get(command, "d")
    out = locked / suffix
    assert main(_argv(command, out, tmp_path)) == 2
    line = _one_err_line(capsys)
    assert str(locked) in line and "not writable" in line
    assert list(locked.iterdir()) == []


def test_out_folder_that_cannot_be_created_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past the up-front check, a folder the OS refuses to create is still one line."""

    def refuse(self: Path, *args: Any, **kwargs: Any) -> None:
        raise PermissionError(13, "Permission denied", str(self))

    out = tmp_path / "new"
    monkeypatch.setattr(Path, "mkdir", refuse)
    with pytest.raises(CognavError, match=r"--out .*new: cannot create the folder"):
        runner.make_output_dir(out)


def test_an_os_error_on_a_path_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import cognav.report.maps as maps

    def full(*args: Any, **kwargs: Any) -> Path:
        raise OSError(28, "No space left on device", str(tmp_path / "m.png"))

    monkeypatch.setattr(maps, "save_scene_map", full)
    assert main(["scene", "show", "procedural:3:1", "--out", str(tmp_path / "m.png")]) == 2
    line = _one_err_line(capsys)
    assert "m.png" in line and "No space left" in line


# ------------------------------------------------------------------ numbers


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["run", "--agent", "fbe", "--scenes", "p", "--episodes", "e", "--out", "o"], "--seed"),
        (
            ["episodes", "sample", "--scenes", "p", "--out", "o.json.gz", "--per-scene", "1"],
            "--seed",
        ),
        (["episodes", "sample", "--scenes", "p", "--out", "o.json.gz"], "--per-scene"),
        (["demo"], "--episodes"),
        (["video", "d", "--out", "v.gif"], "--every"),
        (["video", "d", "--out", "v.gif"], "--fps"),
        (["run", "--agent", "fbe", "--scenes", "p", "--episodes", "e", "--out", "o"], "--workers"),
        (["scene", "show", "p", "--out", "m.png"], "--index"),
    ],
)
def test_bad_numbers_are_one_line(
    argv: list[str], flag: str, capsys: pytest.CaptureFixture[str]
) -> None:
    value = "0" if flag in ("--every", "--fps", "--per-scene", "--episodes") else "-1"
    with pytest.raises(SystemExit) as exc:
        main([*argv, flag, value])
    assert exc.value.code == 2
    line = _one_err_line(capsys)
    assert flag in line and value in line


def test_a_non_number_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--episodes", "three"])
    assert exc.value.code == 2
    assert "'three'" in _one_err_line(capsys)


# ------------------------------------------------------------------ scene show


def test_scene_show_refuses_a_file_that_is_not_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.txt"
    assert main(["scene", "show", "procedural:3:1", "--out", str(out)]) == 2
    line = _one_err_line(capsys)
    assert str(out) in line and ".png" in line
    assert not out.exists()


def test_scene_show_into_a_folder_writes_the_scene_png_inside(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "maps"
    folder.mkdir()
    assert main(["scene", "show", "procedural:3:1", "--out", str(folder)]) == 0
    png = folder / "procedural-3.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "maps.png").exists()
    assert str(png) in capsys.readouterr().out


# ------------------------------------------------------------------ results on resume


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny suite run once: (suite file, results folder) with two results lines."""
    tmp = tmp_path_factory.mktemp("finished")
    cfg = _suite(tmp)
    out = tmp / "out"
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert len(read_results(out / "results.jsonl")) == 2
    return cfg, out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize(
    ("bad", "needle"),
    [
        ("[1, 2, 3]", "expected a JSON object"),
        ('{"scene": "procedural-0", "episode_id": "9"}', "'object_category' missing"),
        ('{"variant": "fbe"', "not a JSON line"),
        ("42", "expected a JSON object"),
    ],
)
def test_a_bad_results_line_is_named_and_nothing_is_lost(
    finished: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    bad: str,
    needle: str,
) -> None:
    cfg, done = finished
    out = _copy(done, tmp_path / "out")
    results = out / "results.jsonl"
    good = results.read_text().splitlines()
    text = f"{good[0]}\n{bad}\n{good[1]}\n"
    results.write_text(text)
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    line = _one_err_line(capsys)
    assert f"{results}:2" in line and needle in line
    assert results.read_text() == text  # the other lines are all still there


def test_a_parsed_last_line_without_newline_is_kept(
    finished: tuple[Path, Path], tmp_path: Path
) -> None:
    cfg, done = finished
    out = _copy(done, tmp_path / "out")
    results = out / "results.jsonl"
    data = results.read_bytes()
    results.write_bytes(data.rstrip(b"\n"))  # a crash between the line and its newline
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert results.read_bytes() == data  # kept, newline added, nothing re-run


def test_a_torn_last_line_is_cut_and_re_run(finished: tuple[Path, Path], tmp_path: Path) -> None:
    cfg, done = finished
    out = _copy(done, tmp_path / "out")
    results = out / "results.jsonl"
    lines = results.read_bytes().splitlines(keepends=True)
    results.write_bytes(lines[0] + lines[1][:30])
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    got = read_results(results)
    assert len(got) == 2 and len({result_key(x) for x in got}) == 2
    assert results.read_bytes().count(b"\n") == 2


def test_changed_settings_leave_suite_yaml_alone(
    finished: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg, done = finished
    out = _copy(done, tmp_path / "out")
    before = (out / "suite.yaml").read_bytes()
    argv = ["eval", "--config", str(cfg), "--out", str(out), "--quiet"]
    assert main([*argv, "--set", "sim.max_steps=9"]) == 2
    assert "other settings" in _one_err_line(capsys)
    assert (out / "suite.yaml").read_bytes() == before


# ------------------------------------------------------------------ LLM setup up front


def _no_llama(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any, **kwargs: Any) -> Any:
        return None if name == "llama_cpp" else real(name, *args, **kwargs)

    monkeypatch.setattr(preflight.importlib.util, "find_spec", find_spec)


def test_check_llm_setup_names_what_is_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_llama(monkeypatch)
    with pytest.raises(LLMConfigError, match=r"^llm\.backend: llamacpp needs llama-cpp-python"):
        check_llm_setup(LLMConfig(backend="llamacpp"))
    monkeypatch.undo()
    monkeypatch.setattr(preflight, "_installed", lambda module: True)
    gguf = tmp_path / "absent.gguf"
    with pytest.raises(LLMConfigError, match=r"^llm\.model_path: .*absent\.gguf: no such GGUF"):
        check_llm_setup(LLMConfig(backend="llamacpp", model_path=gguf))
    gguf.write_bytes(b"GGUF")
    check_llm_setup(LLMConfig(backend="llamacpp", model_path=gguf))
    with pytest.raises(LLMConfigError, match=r"^llm\.model_path .*no_such_pkg_xyz.*not installed"):
        check_llm_setup(
            LLMConfig(backend="llamacpp", model_path=Path("pkg:no_such_pkg_xyz/m.gguf"))
        )
    monkeypatch.delenv("COGNAV_TEST_NO_KEY", raising=False)
    hosted = LLMConfig(backend="openai", model="gpt-x", api_key_env="COGNAV_TEST_NO_KEY")
    with pytest.raises(LLMConfigError, match=r"^vlm\.api_key_env: .*COGNAV_TEST_NO_KEY"):
        check_llm_setup(hosted, where="vlm")
    monkeypatch.setenv("COGNAV_TEST_NO_KEY", "k")
    check_llm_setup(hosted)
    local = LLMConfig(backend="openai", model="m", base_url="http://127.0.0.1:9/v1")
    monkeypatch.delenv("COGNAV_TEST_NO_KEY")
    check_llm_setup(local)  # a self-hosted server needs no key, and is not contacted
    replay = LLMConfig(backend="replay", model="m", cache_path=tmp_path / "none.jsonl")
    with pytest.raises(LLMConfigError, match=r"^llm\.cache_path: .*none\.jsonl: no such replay"):
        check_llm_setup(replay)


def test_options_without_an_llm_need_no_setup(monkeypatch: pytest.MonkeyPatch) -> None:
    _no_llama(monkeypatch)
    spec_from_mapping({"agent": "cognav"}).check_setup()
    spec_from_mapping({"agent": "fbe"}).check_setup()
    with pytest.raises(LLMConfigError, match=r"^variants\[0\]\.llm\.backend: llamacpp"):
        spec_from_mapping({"agent": "cognav", "scorer": "llm"}).check_setup(where="variants[0].")


def test_run_with_llm_engine_and_no_llama_fails_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_llama(monkeypatch)
    out = tmp_path / "out"
    argv = ["run", "--agent", "cognav", "--engine", "llm", "--scenes", "procedural:0:1"]
    assert main([*argv, "--episodes", "sample:1", "--out", str(out)]) == 2
    line = _one_err_line(capsys)
    assert "llm.backend: llamacpp needs llama-cpp-python: pip install 'cognav[local-llm]'" in line
    assert not (out / "results.jsonl").exists() and not (out / "errors.jsonl").exists()


def test_eval_with_the_hosted_api_and_no_key_fails_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("COGNAV_TEST_NO_KEY", raising=False)
    llm = {"backend": "openai", "model": "gpt-x", "api_key_env": "COGNAV_TEST_NO_KEY"}
    variant = {"name": "llm", "agent": "cognav", "engine": "llm", "llm": llm}
    cfg = _suite(tmp_path, variants=[{"name": "fbe", "agent": "fbe"}, variant])
    out = tmp_path / "out"
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    line = _one_err_line(capsys)
    assert "'llm'" in line and "variants[1].llm.api_key_env" in line
    assert "COGNAV_TEST_NO_KEY" in line
    assert not (out / "results.jsonl").exists() and not (out / "errors.jsonl").exists()


def test_demo_with_a_vlm_on_the_hosted_api_and_no_key_fails_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    from cognav.demo import run_demo

    out = tmp_path / "demo"
    with pytest.raises(LLMConfigError, match=r"^vlm\.api_key_env: .*OPENAI_API_KEY"):
        run_demo(out, {"agent": "cognav", "vlm": {"model": "gpt-4o"}}, episodes=1)
    assert not out.exists()


# ------------------------------------------------------------------ secrets


def test_no_secret_reaches_anything_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Credentials in fields that are not validated as URLs (a suite's name, an unused
    llm section, an episode's error) never reach suite.yaml, the results, errors.jsonl,
    summary.json, stderr or the report."""
    bad = {"name": "cog", "agent": "cognav", "llm": {"base_url": CRED_URL}}
    refused = _suite(tmp_path, filename="r.yaml", variants=[bad])
    assert main(["eval", "--config", str(refused), "--out", str(tmp_path / "r")]) == 2
    assert "credentials in the URL are not allowed" in capsys.readouterr().err  # never echoed
    variant = {"name": "cog", "agent": "cognav"}
    cfg = _suite(
        tmp_path,
        filename="s.yaml",
        **{"name": f"see {CRED_URL}?api_key=abc123", "variants": [{"agent": "fbe"}, variant]},
    )
    real = episode_module.execute_episode

    def flaky(
        sim: Any, truth: Any, suite: Any, variant: Any, episode: Any, rules: Any = None
    ) -> Any:
        if variant.label == "fbe":
            raise RuntimeError(f"cannot reach {CRED_URL}/chat")
        return real(sim, truth, suite, variant, episode, rules)

    monkeypatch.setattr(episode_module, "execute_episode", flaky)
    out = tmp_path / "out"
    assert main(["eval", "--config", str(cfg), "--out", str(out)]) == 2  # one episode failed
    err = capsys.readouterr().err
    assert (out / "errors.jsonl").exists() and "cannot reach" in (out / "errors.jsonl").read_text()
    monkeypatch.setattr(episode_module, "execute_episode", real)
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    err += capsys.readouterr().err
    written = [
        p
        for p in out.rglob("*")
        if p.is_file() and p.suffix in (".yaml", ".json", ".jsonl", ".html", ".js", ".md")
    ]
    assert {"suite.yaml", "summary.json", "errors.jsonl", "index.html"} <= {p.name for p in written}
    for path in written:
        text = path.read_text(errors="replace")
        assert SECRET not in text and "abc123" not in text, path
    assert SECRET not in err and "***@llm.example" in err
    assert "***@llm.example" in (out / "suite.yaml").read_text()


def test_the_error_line_is_redacted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _suite(tmp_path)
    argv = ["eval", "--config", str(cfg), "--out", str(tmp_path / "o")]
    assert main([*argv, "--set", f"variants.fbe.agent={CRED_URL}"]) == 2
    line = _one_err_line(capsys)
    assert "unknown agent" in line and SECRET not in line and "***@llm.example" in line


# ------------------------------------------------------------------ Ctrl-C


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out.extend(int(x) for x in text)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_ctrl_c_on_two_workers_stops_cleanly_and_resumes(tmp_path: Path) -> None:
    """SIGINT to the whole process group (what Ctrl-C does) after the first result: the
    command says "interrupted" on one line, exits 130 and leaves no worker behind; the
    same command then finishes the suite with every episode once."""
    cfg = _suite(tmp_path, scenes="procedural:0:2", episodes="sample:3")
    cfg_data = yaml.safe_load(cfg.read_text())
    # Long enough that the five episodes after the first cannot finish before the signal.
    cfg_data["sim"]["max_steps"] = 300
    cfg.write_text(yaml.safe_dump(cfg_data))
    out = tmp_path / "out"
    results = out / "results.jsonl"
    cmd = [sys.executable, "-m", "cognav.cli", "eval", "--config", str(cfg), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "2", "--quiet"],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        # SIGINT as a terminal leaves it, even when the tests run as a shell script's
        # background job (which inherits SIGINT ignored, and Python keeps it so)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        workers = _children(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130
    assert err.decode().strip().splitlines() == ["cognav: interrupted"]
    assert workers
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers)
    first = read_results(results)
    assert 1 <= len(first) < 6
    assert main([*cmd[3:], "--workers", "2", "--quiet"]) == 0
    lines = read_results(results)
    keys = [result_key(x) for x in lines]
    assert len(keys) == 6 and len(set(keys)) == 6
    assert {result_key(x) for x in first} <= set(keys)
    assert json.loads((out / "summary.json").read_text())["variants"]["fbe"]["episodes"] == 6


def test_sigint_is_ignored_only_while_workers_start(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The pool ignores SIGINT only around the submits that start a worker process: one per
    worker, not one per episode, so a Ctrl-C after the first result cannot fall into an
    ignored window (it once did, under load: the command finished with 0)."""
    from cognav.eval import parallel

    entered: list[int] = []
    real = parallel._sigint_ignored

    def counting() -> Any:
        entered.append(1)
        return real()

    monkeypatch.setattr(parallel, "_sigint_ignored", counting)
    cfg = _suite(tmp_path, scenes="procedural:0:2", episodes="sample:3")
    out = tmp_path / "out"
    assert main(["eval", "--config", str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert len(read_results(out / "results.jsonl")) == 6
    assert len(entered) == 2


def test_log_lines_are_redacted() -> None:
    import io
    import logging

    from cognav.eval.parallel import redact_logs

    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        redact_logs()
        redact_logs()  # idempotent: one wrapper, not two
        logging.getLogger("cognav.test").warning("retrying %s", CRED_URL)
    finally:
        root.removeHandler(handler)
    assert stream.getvalue() == "retrying http://***@llm.example:8000/v1\n"
