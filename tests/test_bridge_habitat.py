"""``cognav run/eval --env habitat`` end to end, with habitat's own episodes and scenes:
a stand-in ``habitat`` package (cognav.testing.habitat_standin.write_fake_habitat, fed by
the embedded simulator) is put first on the import path, so the real code path runs —
habitat.get_config, habitat.make_dataset, habitat.Env — in this process and in workers."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from cognav.cli import main
from cognav.core.errors import CognavError
from cognav.eval.pairs import habitat_items
from cognav.eval.suite import SuiteError, suite_from_mapping
from cognav.sim.episodes import Episode
from cognav.sim.habitat_env import habitat_dataset_episodes
from cognav.testing import habitat_standin
from cognav.testing.habitat_standin import write_fake_habitat

SCENES = "procedural:4:2"  # two generated houses; their names are the scene names


@pytest.fixture
def fake_habitat(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """The stand-in habitat importable here and in spawned worker processes."""
    folder = write_fake_habitat(tmp_path / "fake-habitat")
    monkeypatch.syspath_prepend(str(folder))
    old = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(folder), old) if p))
    for name in ("habitat", "habitat_sim"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    habitat_standin.FINAL_METRICS.clear()
    yield folder
    for name in ("habitat", "habitat_sim"):
        sys.modules.pop(name, None)


def _config(tmp_path: Path, steps: int = 30, **dataset: Any) -> Path:
    cfg = {
        "habitat": {
            "dataset": {"scenes": SCENES, "episodes": "sample:2", "seed": 1, "renumber": True}
            | dataset,
            "environment": {"max_episode_steps": steps},
            "simulator": {
                "agents": {
                    "main_agent": {
                        "sim_sensors": {
                            "rgb_sensor": {"width": 64, "height": 48},
                            "depth_sensor": {"width": 64, "height": 48},
                        }
                    }
                }
            },
        }
    }
    path = tmp_path / "objectnav_standin.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _suite_file(tmp_path: Path, config: Path, **extra: Any) -> Path:
    suite = {
        "name": "hab",
        "env": "habitat",
        "habitat_config": str(config),
        "variants": [{"name": "fbe", "agent": "fbe"}],
    } | extra
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(suite))
    return path


def _lines(out: Path) -> list[dict[str, Any]]:
    text = (out / "results.jsonl").read_text()
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def _expected(config: Path) -> list[Episode]:
    return habitat_dataset_episodes(str(config))


def test_eval_env_habitat_runs_habitats_episodes_with_its_measures_and_resumes(
    fake_habitat: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = _config(tmp_path)
    suite = _suite_file(tmp_path, config, save_traces=True)
    out = tmp_path / "runs" / "hm3d"
    assert main(["eval", "--config", str(suite), "--out", str(out), "--quiet"]) == 0
    lines = _lines(out)
    expected = _expected(config)
    # ids repeat across scenes ("0", "1" in each), as in HM3D: the key is (scene, id)
    assert sorted(e.episode_id for e in expected) == ["0", "0", "1", "1"]
    assert [(ln["scene_id"], ln["episode_id"]) for ln in lines] == [
        (e.scene_id, e.episode_id) for e in expected
    ]
    for ln in lines:
        name = ln["scene"]
        assert ln["scene_id"] == f"standin/{name}/{name}.basis.glb"
        final = habitat_standin.FINAL_METRICS[(ln["scene_id"], ln["episode_id"])]
        assert ln["success"] == (final["success"] > 0.5)
        assert ln["spl"] == pytest.approx(final["spl"])
        assert ln["soft_spl"] == pytest.approx(final["soft_spl"])
        assert ln["distance_to_goal"] == pytest.approx(final["distance_to_goal"])
        assert ln["steps"] <= 30 and ln["protocol"] == "habitat"
        # each scene's episode "0" has its own trace folder, named in trace.json too
        tdir = ln["trace_dir"]
        assert tdir == f"episodes/fbe/{name}/{ln['episode_id']}"
        trace = json.loads((out / tdir / "trace.json").read_text())
        assert trace["record"]["trace_dir"] == tdir
        assert trace["record"]["scene_id"] == ln["scene_id"]
    assert len({ln["trace_dir"] for ln in lines}) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variants"]["fbe"]["episodes"] == 4
    saved = yaml.safe_load((out / "suite.yaml").read_text())
    assert saved["env"] == "habitat" and saved["scenes"] is None
    # resume: the same command runs nothing and records nothing twice
    habitat_standin.FINAL_METRICS.clear()
    capsys.readouterr()
    assert main(["eval", "--config", str(suite), "--out", str(out), "--quiet"]) == 0
    assert habitat_standin.FINAL_METRICS == {}
    assert _lines(out) == lines
    # one lost line is run again, and only that one
    (out / "results.jsonl").write_text("".join(json.dumps(ln) + "\n" for ln in lines[:3]))
    assert main(["eval", "--config", str(suite), "--out", str(out), "--quiet"]) == 0
    assert set(habitat_standin.FINAL_METRICS) == {(lines[3]["scene_id"], lines[3]["episode_id"])}
    again = _lines(out)
    assert [(ln["scene"], ln["episode_id"]) for ln in again] == [
        (ln["scene"], ln["episode_id"]) for ln in lines
    ]
    assert again[3]["spl"] == pytest.approx(lines[3]["spl"])


def test_run_env_habitat_needs_no_scenes_and_refuses_them(
    fake_habitat: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = _config(tmp_path, scenes="procedural:4:1")
    out = tmp_path / "out"
    base = ["run", "--agent", "fbe", "--env", "habitat", "--habitat-config", str(config)]
    assert main([*base, "--out", str(out), "--max-episodes", "1"]) == 0
    (line,) = _lines(out)
    first = _expected(config)[0]
    assert (line["scene_id"], line["episode_id"]) == (first.scene_id, first.episode_id)
    capsys.readouterr()
    for flag, value in (("--scenes", "procedural:0:1"), ("--episodes", "sample:1")):
        code = main([*base, flag, value, "--out", str(tmp_path / "other")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1
        assert f"{flag}: not with --env habitat" in err
        assert not (tmp_path / "other").exists()
    # without habitat, --scenes and --episodes are still required, in one line
    code = main(["run", "--agent", "fbe", "--episodes", "sample:1", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "--scenes is required" in err


def test_workers_each_open_habitat_and_give_the_serial_results(
    fake_habitat: Path, tmp_path: Path
) -> None:
    config = _config(tmp_path, steps=8, scenes="procedural:4:1")
    suite = _suite_file(tmp_path, config)
    serial, pooled = tmp_path / "serial", tmp_path / "pooled"
    assert main(["eval", "--config", str(suite), "--out", str(serial), "--quiet"]) == 0
    argv = ["eval", "--config", str(suite), "--out", str(pooled), "--quiet", "--workers", "2"]
    assert main(argv) == 0
    keys = ("scene", "scene_id", "episode_id", "success", "spl", "steps", "fingerprint")

    def view(out: Path) -> list[tuple[Any, ...]]:
        return sorted(tuple(ln[k] for k in keys) for ln in _lines(out))

    assert view(pooled) == view(serial)
    assert len(view(pooled)) == 2


def test_suite_env_habitat_refuses_scenes_and_episodes_and_filters(
    fake_habitat: Path, tmp_path: Path
) -> None:
    config = _config(tmp_path)
    base = {"name": "s", "env": "habitat", "habitat_config": str(config)}
    base["variants"] = [{"agent": "fbe"}]  # type: ignore[assignment]
    for key, value in (("scenes", "procedural:0:1"), ("episodes", "sample:1")):
        with pytest.raises(SuiteError, match=f"{key}: not with env: habitat"):
            suite_from_mapping({**base, key: value})
    with pytest.raises(SuiteError, match="scenes: required key missing"):
        suite_from_mapping({"name": "s", "episodes": "sample:1", "variants": [{"agent": "fbe"}]})
    everything = _expected(config)
    cat = everything[0].object_category
    only = suite_from_mapping({**base, "categories": [cat]}).load_items()
    assert [i.episode for i in only] == [e for e in everything if e.object_category == cat]
    cut = suite_from_mapping({**base, "max_episodes": 3}).load_items()
    assert [i.episode for i in cut] == everything[:3]
    assert all(i.scene is None for i in cut)
    plain = suite_from_mapping(
        {"name": "s", "scenes": SCENES, "episodes": "sample:2", "variants": [{"agent": "fbe"}]}
    )
    hab = suite_from_mapping(base)
    # results of the embedded simulator never resume as habitat's
    assert plain.fingerprints()["fbe"] != hab.fingerprints()["fbe"]


def test_habitat_dataset_problems_are_one_line(
    fake_habitat: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(CognavError, match="no such file"):
        habitat_dataset_episodes(str(tmp_path / "nope" / "objectnav.yaml"))
    # a relative name goes to habitat (its bundled configs); what it cannot read is one line
    monkeypatch.chdir(tmp_path)
    with pytest.raises(CognavError) as missing:
        habitat_dataset_episodes("benchmark/nav/objectnav/nope.yaml")
    assert "habitat cannot read it" in str(missing.value) and "\n" not in str(missing.value)
    bad = tmp_path / "bad.yaml"
    bad.write_text("habitat: {dataset: {type: PointNav-v1}}\n")
    with pytest.raises(CognavError) as info:
        habitat_dataset_episodes(str(bad))
    assert "cannot load its dataset" in str(info.value) and "\n" not in str(info.value)
    ep = _expected(_config(tmp_path))[0]
    with pytest.raises(CognavError, match="appears twice"):
        habitat_items([ep, ep])
