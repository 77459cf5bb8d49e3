"""The command line: outputs, resume, and one-line errors with exit code 2."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest

from cognav.cli import main


def test_scene_show_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map.png"
    assert main(["scene", "show", "procedural:3:1", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "procedural-3" in capsys.readouterr().out


def test_sample_then_run_then_resume(tmp_path: Path) -> None:
    eps = tmp_path / "eps.json.gz"
    assert (
        main(
            [
                "episodes",
                "sample",
                "--scenes",
                "procedural:5:2",
                "--per-scene",
                "2",
                "--out",
                str(eps),
            ]
        )
        == 0
    )
    with gzip.open(eps) as f:
        data = json.loads(f.read())
    assert len(data["episodes"]) == 4
    out = tmp_path / "run"
    args = [
        "run",
        "--agent",
        "oracle",
        "--scenes",
        "procedural:5:2",
        "--episodes",
        str(eps),
        "--max-episodes",
        "3",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 3
    rec = json.loads(lines[0])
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
    ):
        assert key in rec
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {
        "agent",
        "episodes",
        "success",
        "spl",
        "soft_spl",
        "distance_to_goal",
        "per_category",
    }
    assert summary["agent"] == "oracle" and summary["episodes"] == 3
    assert summary["success"] == 1.0
    for cat in summary["per_category"].values():
        assert set(cat) == {"episodes", "success", "spl"}
    # re-running resumes: nothing is duplicated, the missing episode is added
    args[args.index("3")] = "4"
    assert main(args) == 0
    ids = [
        json.loads(line)["episode_id"] for line in (out / "results.jsonl").read_text().splitlines()
    ]
    assert len(ids) == 4 and len(set(ids)) == 4


def test_run_with_sampled_episodes(tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert (
        main(
            [
                "run",
                "--agent",
                "random",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                "sample:1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rec = json.loads((out / "results.jsonl").read_text())
    assert rec["steps"] == 500 and rec["success"] is False


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["scene", "show", "nonsense:1", "--out", "x.png"], "nonsense:1"),
        (["scene", "show", "procedural:a:b", "--out", "x.png"], "procedural:a:b"),
        (["scene", "show", "semexp:/no/such/file.pbz2", "--out", "x.png"], "/no/such/file.pbz2"),
        (["scene", "show", "procthor:/no/such/dir", "--out", "x.png"], "/no/such/dir"),
        (
            [
                "run",
                "--agent",
                "nobody",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                "sample:1",
                "--out",
                "o",
            ],
            "nobody",
        ),
        (
            [
                "run",
                "--agent",
                "random",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                "/no/such/*.json.gz",
                "--out",
                "o",
            ],
            "/no/such/*.json.gz",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(
    argv: list[str],
    needle: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert needle in _error_line(capsys)


def test_corrupt_pbz2_and_episode_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.pbz2"
    bad.write_bytes(b"definitely not bz2")
    assert main(["scene", "show", f"semexp:{bad}", "--out", str(tmp_path / "m.png")]) == 2
    assert str(bad) in _error_line(capsys)
    eps = tmp_path / "eps.json.gz"
    eps.write_bytes(b"not gzip")
    assert (
        main(
            [
                "run",
                "--agent",
                "random",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                str(eps),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert str(eps) in _error_line(capsys)


def _episode_file(path: Path, **overrides: object) -> None:
    ep: dict[str, object] = {
        "episode_id": "0",
        "scene_id": "procedural-1",
        "start_position": [0.0, 0.0, 0.0],
        "start_rotation": [0.0, 0.0, 0.0, 1.0],
        "object_category": "chair",
        "goals": [],
        "info": {},
    }
    ep.update(overrides)
    with gzip.open(path, "wt") as f:
        json.dump({"episodes": [ep]}, f)


def test_unknown_category_and_off_navigable_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    eps = tmp_path / "cat.json.gz"
    _episode_file(eps, object_category="unicorn")
    assert (
        main(
            [
                "run",
                "--agent",
                "random",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                str(eps),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    line = _error_line(capsys)
    assert "unicorn" in line and str(eps) in line
    eps2 = tmp_path / "off.json.gz"
    _episode_file(eps2, start_position=[500.0, 0.0, 500.0])
    assert (
        main(
            [
                "run",
                "--agent",
                "random",
                "--scenes",
                "procedural:1:1",
                "--episodes",
                str(eps2),
                "--out",
                str(tmp_path / "o2"),
            ]
        )
        == 2
    )
    assert "off the navigable area" in _error_line(capsys)
