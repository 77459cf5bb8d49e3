"""``cognav data fetch procthor``: the manifest entry, a local mirror in tmp_path (a tiny
house written here in ProcTHOR's format, never the project's shared copy), the
``procthor:data:procthor`` scene SPEC and its one-line errors naming the fetch command."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from test_procthor import _write_dir

from cognav.cli import main
from cognav.data import DATASETS, DataError, DataFile, DataMissingError, Dataset, fetch
from cognav.scenes.spec import load_scenes

pytestmark = pytest.mark.usefixtures("no_proxy")

PROCTHOR_FILES = {"asset-database.json"} | {f"house_{i}.json" for i in range(5)}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _toy_manifest(mirror: Path) -> dict[str, Dataset]:
    """The procthor entry with the checksums of the toy mirror's files."""
    files = tuple(
        DataFile(p.name, sha256=_sha(p), size=p.stat().st_size) for p in sorted(mirror.iterdir())
    )
    real = DATASETS["procthor"]
    return {"procthor": Dataset("procthor", real.description, None, files, None, real.how_to_get)}


def test_manifest_lists_the_six_files_with_known_checksums() -> None:
    ds = DATASETS["procthor"]
    assert {f.path for f in ds.files} == PROCTHOR_FILES
    for f in ds.files:
        assert f.sha256 is not None and len(f.sha256) == 64
        assert int(f.sha256, 16) >= 0 and f.size is not None and f.size > 0
    assert ds.archive_url is None and "allenai/procthor" in ds.how_to_get


def test_fetch_from_a_local_mirror_then_the_data_spec_loads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mirror = _write_dir(tmp_path / "mirror")
    (mirror / "house_1.json").write_bytes((mirror / "house_0.json").read_bytes())
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path / "data"))
    with pytest.raises(DataMissingError) as info:
        load_scenes("procthor:data:procthor")
    assert "cognav data fetch procthor" in str(info.value) and "\n" not in str(info.value)
    table = _toy_manifest(mirror)
    dest = fetch("procthor", source=mirror, datasets=table, progress=False)
    assert dest == tmp_path / "data" / "procthor"
    assert sorted(p.name for p in dest.iterdir()) == sorted(p.name for p in mirror.iterdir())
    scenes = load_scenes("procthor:data:procthor")
    assert [s.name for s in scenes] == [s.name for s in load_scenes(f"procthor:{mirror}")]
    assert len(scenes) == 2
    # a part fetched without the asset database: the error names the fetch command
    (dest / "asset-database.json").unlink()
    with pytest.raises(DataMissingError, match="cognav data fetch procthor"):
        load_scenes("procthor:data:procthor")


def test_checksums_of_the_real_manifest_refuse_other_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    for name in PROCTHOR_FILES:  # right names, wrong bytes
        (mirror / name).write_text("{}")
    code = main(["data", "fetch", "procthor", "--from", str(mirror), "--dir", str(tmp_path / "d")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "sha256" in err.lower()
    assert not list((tmp_path / "d").rglob("*.json"))


def test_no_download_without_from_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(DataError, match="--from DIR"):
        fetch("procthor", dest_root=tmp_path, progress=False)
    assert main(["data", "fetch", "procthor", "--dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no download" in err and "allenai" in err
    assert main(["data", "fetch", "--list"]) == 0
    listed = capsys.readouterr().out
    assert "procthor:" in listed and "house_4.json (98571 bytes; sha256 known)" in listed
