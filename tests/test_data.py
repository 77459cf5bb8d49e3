"""``cognav data fetch``: a local mirror, a loopback HTTP server with Range support (that can
cut a download short), checksums, and the one-line error for missing ``data:`` files."""

from __future__ import annotations

import hashlib
import io
import threading
import zipfile
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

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
)
from cognav.scenes.spec import load_scenes

pytestmark = pytest.mark.usefixtures("no_proxy")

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
