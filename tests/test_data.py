"""``cognav data fetch``: a local mirror, a loopback HTTP server with Range support (that can
cut a download short), checksums, and the one-line error for missing ``data:`` files."""

from __future__ import annotations

import bz2
import hashlib
import io
import pickle
import threading
import zipfile
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cognav.cli import main
from cognav.core.errors import CognavError
from cognav.data import (
    DATASETS,
    DataError,
    DataFile,
    DataMissingError,
    Dataset,
    data_dir,
    data_path,
    download,
    fetch,
    select_files,
)
from cognav.eval.pairs import load_episodes, match_episodes
from cognav.eval.suite import load_suite
from cognav.scenes.spec import load_scenes
from cognav.sim.episodes import read_episodes, sample_episodes, write_episodes

pytestmark = pytest.mark.usefixtures("no_proxy")

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

FILES = {"train/train_info.pbz2": b"train maps " * 50, "val/content/A.json.gz": b"episodes A"}


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def dataset(url: str = "http://127.0.0.1:1/x.zip", **shas: str) -> Dataset:
    files = tuple(DataFile(p, sha256=shas.get(p.split("/")[-1], sha(d))) for p, d in FILES.items())
    return Dataset("toy", "a toy dataset", url, files)


def zip_bytes(prefix: str = "v1.1/") -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for path, data in FILES.items():
            zf.writestr(prefix + path, data)
    return buf.getvalue()


class _Files(BaseHTTPRequestHandler):
    """Serves ``server.blobs`` with ``Range: bytes=N-`` support; ``server.cut`` ends the next
    full answer after that many bytes (announcing the whole length)."""

    server: Any

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
        pass

    def do_GET(self) -> None:  # noqa: N802
        self.server.ranges.append(self.headers.get("Range"))
        data = self.server.blobs.get(self.path)
        if data is None:
            self.send_error(404)
            return
        start = 0
        rng = self.headers.get("Range")
        if rng and self.server.ranges_ok:
            start = int(rng.removeprefix("bytes=").rstrip("-"))
            if start >= len(data):
                self.send_response(416)
                self.send_header("Content-Range", f"bytes */{len(data)}")
                self.end_headers()
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.server.cut is not None:
            body, self.server.cut = body[: self.server.cut], None
            self.close_connection = True
        self.wfile.write(body)


@pytest.fixture
def http() -> Iterator[Any]:
    server = ThreadingHTTPServer(("127.0.0.1", 0), _Files)
    server.daemon_threads = True
    server.blobs, server.ranges, server.cut, server.ranges_ok = {}, [], None, True
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05})
    thread.start()
    server.base = f"http://127.0.0.1:{server.server_address[1]}"
    yield server
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


def mirror(tmp_path: Path) -> Path:
    root = tmp_path / "mirror"
    for path, data in FILES.items():
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_bytes(data)
    return root


def installed(root: Path) -> dict[str, bytes]:
    return {p: (root / "toy" / p).read_bytes() for p in FILES if (root / "toy" / p).exists()}


def leftovers(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.is_file()] if root.exists() else []


# ------------------------------------------------------------------------------- download


def test_fetch_downloads_the_archive_and_installs_the_checked_files(
    http: Any, tmp_path: Path
) -> None:
    http.blobs["/release.zip"] = zip_bytes()
    ds = dataset(http.base + "/release.zip")
    dest = fetch("toy", dest_root=tmp_path / "data", datasets={"toy": ds}, progress=False)
    assert dest == tmp_path / "data" / "toy"
    assert installed(tmp_path / "data") == FILES
    assert not (tmp_path / "data" / ".downloads" / "toy.zip").exists()  # the archive is gone
    assert http.ranges == [None]
    http.blobs.clear()  # a second fetch keeps what is installed and asks nothing
    fetch("toy", dest_root=tmp_path / "data", datasets={"toy": ds}, progress=False)
    assert http.ranges == [None]


def test_a_cut_download_resumes_with_a_range_request(http: Any, tmp_path: Path) -> None:
    blob = bytes(range(256)) * 400
    http.blobs["/big.bin"] = blob
    http.cut = 30_000
    target = tmp_path / "big.bin"
    with pytest.raises(DataError, match=r"run the same command again to resume") as info:
        download(http.base + "/big.bin", target, sha256=sha(blob), progress=False)
    assert "\n" not in str(info.value)
    part = tmp_path / "big.bin.part"
    assert part.stat().st_size == 30_000 and not target.exists()
    download(http.base + "/big.bin", target, sha256=sha(blob), progress=True)
    assert target.read_bytes() == blob and not part.exists()
    assert http.ranges == [None, "bytes=30000-"]


def test_a_server_without_ranges_restarts_from_zero(http: Any, tmp_path: Path) -> None:
    blob = b"abcdef" * 1000
    http.blobs["/f"] = blob
    http.ranges_ok = False
    (tmp_path / "f.part").write_bytes(b"stale bytes")
    assert download(http.base + "/f", tmp_path / "f", progress=False).read_bytes() == blob


def test_a_complete_part_file_is_finished_on_416(http: Any, tmp_path: Path) -> None:
    http.blobs["/f"] = b"0123456789"
    (tmp_path / "f.part").write_bytes(b"0123456789")
    assert download(http.base + "/f", tmp_path / "f", progress=False).read_bytes() == b"0123456789"


def test_a_download_with_the_wrong_checksum_leaves_nothing(http: Any, tmp_path: Path) -> None:
    http.blobs["/f"] = b"tampered"
    with pytest.raises(DataError, match=r"checksum mismatch") as info:
        download(http.base + "/f", tmp_path / "f", sha256=sha(b"original"), progress=False)
    assert "\n" not in str(info.value)
    assert leftovers(tmp_path) == []


def test_an_archive_member_with_the_wrong_checksum_is_not_installed(
    http: Any, tmp_path: Path
) -> None:
    http.blobs["/release.zip"] = zip_bytes(prefix="")
    ds = dataset(http.base + "/release.zip", **{"A.json.gz": sha(b"something else")})
    with pytest.raises(DataError, match=r"A\.json\.gz: checksum mismatch.*nothing installed"):
        fetch("toy", dest_root=tmp_path / "data", datasets={"toy": ds}, progress=False)
    assert "val/content/A.json.gz" not in installed(tmp_path / "data")
    assert not [p for p in leftovers(tmp_path / "data") if p.name.endswith(".tmp")]


def test_an_unreachable_server_is_one_line_naming_from(http: Any, tmp_path: Path) -> None:
    ds = dataset(http.base + "/missing.zip")
    with pytest.raises(DataError, match=r"HTTP 404.*--from PATH"):
        fetch("toy", dest_root=tmp_path, datasets={"toy": ds}, progress=False)


# ---------------------------------------------------------------------------------- mirror


def test_fetch_from_a_mirror_folder_and_its_sha256sums(tmp_path: Path) -> None:
    root = mirror(tmp_path)
    ds = Dataset("toy", "", "http://127.0.0.1:1/none", tuple(DataFile(p) for p in FILES))
    lines = [f"{sha(d)}  {p}" for p, d in FILES.items()]
    (root / "SHA256SUMS").write_text("\n".join(lines) + "\n")
    fetch("toy", source=root, dest_root=tmp_path / "data", datasets={"toy": ds})
    assert installed(tmp_path / "data") == FILES
    bad = [
        f"{sha(b'nope')}  {p}" if p.endswith("A.json.gz") else f"{sha(d)}  {p}"
        for p, d in FILES.items()
    ]
    (root / "SHA256SUMS").write_text("\n".join(bad) + "\n")
    with pytest.raises(DataError, match=r"mirror's SHA256SUMS says"):
        fetch("toy", source=root, dest_root=tmp_path / "other", datasets={"toy": ds})
    assert "val/content/A.json.gz" not in installed(tmp_path / "other")


def test_fetch_from_a_mirrored_archive(tmp_path: Path) -> None:
    archive = tmp_path / "objectnav_gibson_v1.1.zip"
    archive.write_bytes(zip_bytes())
    fetch("toy", source=archive, dest_root=tmp_path / "data", datasets={"toy": dataset()})
    assert installed(tmp_path / "data") == FILES


def test_an_incomplete_mirror_is_refused(tmp_path: Path) -> None:
    root = mirror(tmp_path)
    (root / "val/content/A.json.gz").unlink()
    with pytest.raises(DataError, match=r"mirror lacks val/content/A\.json\.gz"):
        fetch("toy", source=root, dest_root=tmp_path / "data", datasets={"toy": dataset()})


def test_the_manifest_knows_the_train_maps_checksum() -> None:
    (train,) = [f for f in DATASETS["semexp-gibson"].files if f.path == "train/train_info.pbz2"]
    assert train.sha256 is not None and len(train.sha256) == 64 and train.size == 127701


# ------------------------------------------------------------- data directory and SPECs


def test_the_data_directory_comes_from_cognav_data(tmp_path: Path) -> None:
    assert data_dir({"COGNAV_DATA": str(tmp_path)}) == tmp_path
    assert data_dir({}) == Path.home() / ".cache" / "cognav" / "data"


def test_a_missing_data_file_names_the_fetch_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path))
    with pytest.raises(DataMissingError) as info:
        load_scenes("semexp:data:semexp-gibson/train/train_info.pbz2")
    message = str(info.value)
    assert message == (
        f"{tmp_path}/semexp-gibson/train/train_info.pbz2: not found: "
        "run `cognav data fetch semexp-gibson`"
    )
    with pytest.raises(CognavError, match="inside the data directory"):
        data_path("../outside")
    out = tmp_path / "map.png"
    spec = "semexp:data:semexp-gibson/train/train_info.pbz2"
    assert main(["scene", "show", spec, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "run `cognav data fetch semexp-gibson`" in err


def test_the_cli_fetches_from_a_mirror(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(DATASETS, "toy", dataset())
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path / "data"))
    assert main(["data", "fetch", "toy", "--from", str(mirror(tmp_path))]) == 0
    assert "installed in" in capsys.readouterr().out
    assert installed(tmp_path / "data") == FILES
    assert data_path("toy/train/train_info.pbz2").read_bytes() == FILES["train/train_info.pbz2"]
    assert main(["data", "fetch", "nosuch"]) == 2
    assert "unknown dataset 'nosuch'" in capsys.readouterr().err
    assert main(["data", "fetch", "--list"]) == 0
    assert "verified: mirror only" in capsys.readouterr().out


# ------------------------------------------------------------ --only and flat mirrors


def flat(tmp_path: Path, names: dict[str, bytes]) -> Path:
    root = tmp_path / "flat"
    root.mkdir(exist_ok=True)
    for name, data in names.items():
        (root / name).write_bytes(data)
    return root


def test_only_selects_top_folders_paths_and_globs() -> None:
    ds = Dataset(
        "toy",
        "",
        "http://127.0.0.1:1/none",
        (DataFile("train/t.pbz2"), DataFile("val/v.pbz2"), DataFile("val/content/A.json.gz")),
    )

    def paths(*only: str) -> list[str]:
        return [f.path for f in select_files(ds, list(only))]

    assert paths("train") == ["train/t.pbz2"]
    assert paths("val") == ["val/v.pbz2", "val/content/A.json.gz"]
    assert paths("val/content") == paths("val/content/*.json.gz") == ["val/content/A.json.gz"]
    assert paths("A.json.gz") == paths("A*") == ["val/content/A.json.gz"]
    assert (
        paths("train,val/v.pbz2") == paths("train", "val/v.pbz2") == ["train/t.pbz2", "val/v.pbz2"]
    )
    assert select_files(ds, None) == ds.files
    with pytest.raises(DataError, match=r"--only 'tra': no file of toy matches \(train/t\.pbz2"):
        select_files(ds, ["tra"])
    with pytest.raises(DataError, match="--only: expected"):
        select_files(ds, [" , "])


def test_only_train_from_a_flat_folder_checks_the_known_checksum(tmp_path: Path) -> None:
    ds = dataset()
    src = flat(tmp_path, {"train_info.pbz2": FILES["train/train_info.pbz2"]})
    with pytest.raises(DataError, match=r"mirror lacks val/content/A\.json\.gz.*--only"):
        fetch("toy", source=src, dest_root=tmp_path / "data", datasets={"toy": ds})
    assert leftovers(tmp_path / "data") == []
    fetch("toy", source=src, dest_root=tmp_path / "data", datasets={"toy": ds}, only=["train"])
    assert installed(tmp_path / "data") == {"train/train_info.pbz2": FILES["train/train_info.pbz2"]}
    (src / "train_info.pbz2").write_bytes(b"not the training maps")
    with pytest.raises(DataError, match=r"train_info\.pbz2: checksum mismatch.*the manifest"):
        fetch("toy", source=src, dest_root=tmp_path / "other", datasets={"toy": ds}, only=["train"])
    assert leftovers(tmp_path / "other") == []


def test_a_single_file_of_the_manifest_installs_itself(tmp_path: Path) -> None:
    ds = dataset()
    src = flat(tmp_path, {"A.json.gz": FILES["val/content/A.json.gz"]}) / "A.json.gz"
    fetch("toy", source=src, dest_root=tmp_path / "data", datasets={"toy": ds})
    assert installed(tmp_path / "data") == {"val/content/A.json.gz": FILES["val/content/A.json.gz"]}
    with pytest.raises(DataError, match=r"is only val/content/A\.json\.gz; lacks train/"):
        fetch("toy", source=src, dest_root=tmp_path / "data", datasets={"toy": ds}, only=["train"])
    other = flat(tmp_path, {"notes.txt": b"hello"}) / "notes.txt"
    with pytest.raises(DataError, match=r"neither a zip archive nor a file of toy"):
        fetch("toy", source=other, dest_root=tmp_path / "data", datasets={"toy": ds})


def test_files_without_a_checksum_are_copied_with_an_unverified_note(tmp_path: Path) -> None:
    ds = Dataset("toy", "", "http://127.0.0.1:1/none", tuple(DataFile(p) for p in FILES))
    src = flat(tmp_path, {"A.json.gz": b"episodes A", "train_info.pbz2": b"maps"})
    (src / "SHA256SUMS").write_text(f"{sha(b'maps')}  train_info.pbz2\n")  # base names too
    notes: list[str] = []
    fetch("toy", source=src, dest_root=tmp_path / "data", datasets={"toy": ds}, note=notes.append)
    assert installed(tmp_path / "data") == {
        "train/train_info.pbz2": b"maps",
        "val/content/A.json.gz": b"episodes A",
    }
    (line,) = notes  # the train maps were checked against SHA256SUMS
    assert "val/content/A.json.gz: unverified" in line and str(src / "A.json.gz") in line


def test_a_mirror_laid_out_like_the_data_directory(tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    (copy / "toy" / "train").mkdir(parents=True)
    (copy / "toy" / "train" / "train_info.pbz2").write_bytes(FILES["train/train_info.pbz2"])
    dest = fetch(
        "toy", source=copy, dest_root=tmp_path / "data", datasets={"toy": dataset()}, only=["train"]
    )
    assert (dest / "train" / "train_info.pbz2").read_bytes() == FILES["train/train_info.pbz2"]


def test_a_partial_download_keeps_the_archive_for_the_rest(http: Any, tmp_path: Path) -> None:
    http.blobs["/release.zip"] = zip_bytes()
    ds = dataset(http.base + "/release.zip")
    root = tmp_path / "data"
    fetch("toy", dest_root=root, datasets={"toy": ds}, progress=False, only=["train"])
    assert list(installed(root)) == ["train/train_info.pbz2"]
    assert (root / ".downloads" / "toy.zip").exists()
    fetch("toy", dest_root=root, datasets={"toy": ds}, progress=False, only=["val"])
    assert installed(root) == FILES and not (root / ".downloads" / "toy.zip").exists()
    assert http.ranges == [None]  # the second part came from the kept archive


def test_the_real_manifest_checks_the_training_maps_from_a_flat_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path / "data"))
    src = flat(tmp_path, {"train_info.pbz2": b"a tiny stand-in, not SemExp's maps"})
    assert main(["data", "fetch", "semexp-gibson", "--only", "train", "--from", str(src)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "checksum mismatch" in err and "the manifest" in err
    assert leftovers(tmp_path / "data") == []


def test_the_cli_takes_only_repeated_and_as_a_comma_list(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    ds = Dataset("toy", "", "http://127.0.0.1:1/none", tuple(DataFile(p) for p in FILES))
    monkeypatch.setitem(DATASETS, "toy", ds)
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path / "data"))
    src = str(flat(tmp_path, {"train_info.pbz2": b"maps", "A.json.gz": b"eps"}))
    assert main(["data", "fetch", "toy", "--only", "train", "--from", src]) == 0
    captured = capsys.readouterr()
    assert "installed in" in captured.out and "train/train_info.pbz2: unverified" in captured.err
    assert main(["data", "fetch", "toy", "--only", "train,val", "--from", src]) == 0
    assert main(["data", "fetch", "toy", "--only", "nope", "--only", "train", "--from", src]) == 2
    assert "--only 'nope'" in capsys.readouterr().err
    assert installed(tmp_path / "data") == {
        "train/train_info.pbz2": b"maps",
        "val/content/A.json.gz": b"eps",
    }


# ------------------------------------------------------- data: SPECs of episodes, configs


def tiny_gibson(path: Path) -> Path:
    """A SemExp-format map of one 4 m x 5 m floor with a chair and a bed."""
    sem = np.zeros((16, 80, 100), dtype=np.float64)
    sem[0, 5:75, 5:95] = 1.0
    sem[1, 10:16, 10:18] = 1.0  # chair
    sem[4, 55:70, 70:90] = 1.0  # bed
    for ch in (1, 4):
        sem[0][sem[ch] > 0] = 0.0
    data = {"Tiny": {0: {"floor_height": 0.0, "origin": np.array([0, 0]), "sem_map": sem}}}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bz2.compress(pickle.dumps(data)))
    return path


def test_episode_specs_read_data_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path))
    scenes = load_scenes("procedural:3:1")
    content = tmp_path / "semexp-gibson" / "val" / "content"
    spec = "data:semexp-gibson/val/content/*.json.gz"
    with pytest.raises(DataMissingError) as info:
        load_episodes(spec, scenes, seed=0)
    assert str(info.value) == (
        f"{content}/*.json.gz: not found: run `cognav data fetch semexp-gibson`"
    )
    with pytest.raises(DataMissingError, match="run `cognav data fetch semexp-gibson`"):
        read_episodes("data:semexp-gibson/val/content/House.json.gz")
    written = sample_episodes(scenes[0], 2, seed=1)
    content.mkdir(parents=True)
    write_episodes(content / "House.json.gz", written, {scenes[0].name: scenes[0]})
    for spec_ in (
        spec,
        "data:semexp-gibson/val/content/House.json.gz",
        "data:semexp-gibson/val/content",
    ):
        got = load_episodes(spec_, scenes, seed=0)
        assert [e.episode_id for e in got] == [e.episode_id for e in written]
        assert {e.source for e in got} == {str(content / "House.json.gz")}
    assert len(match_episodes(scenes, read_episodes(spec))) == 2
    with pytest.raises(CognavError, match="inside the data directory"):
        read_episodes("data:../elsewhere/*.json.gz")


@pytest.mark.parametrize(
    "name", ["table1_comparison", "table3_states", "table4_prompts", "llm_swap"]
)
def test_the_gibson_configs_read_the_data_directory(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    suite = load_suite(CONFIGS / f"{name}.yaml")
    assert suite.scene_specs == ["semexp:data:semexp-gibson/train/train_info.pbz2"]
    text = (CONFIGS / f"{name}.yaml").read_text()
    assert "cognav data fetch semexp-gibson --only train" in text and "--from DIR" in text
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path / "missing"))
    with pytest.raises(DataMissingError, match="run `cognav data fetch semexp-gibson`"):
        suite.load_pairs()
    monkeypatch.setenv("COGNAV_DATA", str(tmp_path))
    tiny_gibson(tmp_path / "semexp-gibson" / "train" / "train_info.pbz2")  # no checksum check
    pairs = suite.load_pairs()
    assert pairs and {scene.name for scene, _ in pairs} == {"Tiny"}
