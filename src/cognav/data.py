"""Datasets cognav can fetch into its data directory, and the ``data:`` paths that read them.

The data directory is ``$COGNAV_DATA`` (default ``~/.cache/cognav/data``). A path written
``data:REL`` (in a scene SPEC, ``semexp:data:semexp-gibson/train/train_info.pbz2``) means
``<data directory>/REL``; when that file is missing the error is one line naming the fetch
command, e.g. ``…/train_info.pbz2: not found: run `cognav data fetch semexp-gibson```.

``cognav data fetch NAME`` (:func:`fetch`) installs a dataset of :data:`DATASETS`:

* over HTTP(S): the dataset's release archive is downloaded into
  ``<data directory>/.downloads/`` with a rich progress bar, resumably (an interrupted
  download is continued with an HTTP ``Range`` request; a server that ignores it restarts
  from zero), then the listed files are taken out of it;
* ``--from PATH``: from a local mirror, a folder holding the files at their release paths
  (e.g. ``train/train_info.pbz2``) or the release archive itself. A ``SHA256SUMS`` file in
  the mirror (``sha256sum`` format, paths as in the release) is checked too.

Every file is written to a temporary name, its SHA-256 computed while writing, compared with
the manifest (and the mirror's ``SHA256SUMS``), and only then renamed into place
(atomically): a checksum mismatch is a one-line :class:`DataError` and leaves no file.

**Which checksums are known.** The manifest of ``semexp-gibson`` lists SemExp's Gibson
ObjectNav release (``objectnav_gibson_v1.1.zip``, the Google-Drive link of the
Object-Goal-Navigation README): the training semantic maps ``train/train_info.pbz2`` (25
houses), the validation maps ``val/val_info.pbz2`` and the validation episodes
``val/content/<Scene>.json.gz`` for its five validation houses. Only the SHA-256 and size of
``train/train_info.pbz2`` are known here (computed from a copy of that file); the archive's
and the other files' checksums could not be computed on the machine this was written on,
so they are ``None`` (marked ``verified: mirror only`` by ``cognav data fetch --list``): such
files are checked only against a mirror's ``SHA256SUMS``. Fill them in once measured.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import urllib.error
import urllib.request
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from http.client import HTTPException
from pathlib import Path
from typing import IO

from cognav.core.errors import CognavError, InputFileError

__all__ = [
    "DATASETS",
    "DataError",
    "DataFile",
    "DataMissingError",
    "Dataset",
    "data_dir",
    "data_path",
    "fetch",
    "resolve_data_path",
]

#: The environment variable naming the data directory.
DATA_ENV = "COGNAV_DATA"
#: The prefix of a path inside the data directory.
DATA_PREFIX = "data:"
_CHUNK = 1 << 20
_DOWNLOADS = ".downloads"


class DataError(CognavError):
    """A fetch that failed (download, mirror, checksum); the message is one line."""


class DataMissingError(InputFileError):
    """A ``data:`` file that is not there; the message names the fetch command."""


@dataclass(frozen=True)
class DataFile:
    """One file of a dataset: ``path`` relative to the dataset's folder (and to the release
    archive's root, or any folder in it), ``sha256``/``size`` when known (None: unverified
    unless a mirror's ``SHA256SUMS`` lists it)."""

    path: str
    sha256: str | None = None
    size: int | None = None


@dataclass(frozen=True)
class Dataset:
    """A fetchable dataset: its ``files``, the public ``archive_url`` they come in (with the
    archive's ``archive_sha256`` when known) and a line of ``description``."""

    name: str
    description: str
    archive_url: str
    files: tuple[DataFile, ...]
    archive_sha256: str | None = None


_GIBSON_VAL = ("Collierville", "Corozal", "Darden", "Markleeville", "Wiconisco")

#: The datasets ``cognav data fetch`` knows (see the module docstring for their checksums).
DATASETS: dict[str, Dataset] = {
    "semexp-gibson": Dataset(
        name="semexp-gibson",
        description="SemExp's Gibson semantic maps (train, val) and val episodes (ObjectNav v1.1)",
        archive_url=(
            "https://drive.google.com/uc?export=download&id=1tslnZAkH8m3V5nP8pbtBmaR2XEfr8Rau"
        ),
        files=(
            DataFile(
                "train/train_info.pbz2",
                sha256="22f5d697168976b159c0f2e27485f58bb40a87d58c51972de5bc276ae8955513",
                size=127701,
            ),
            DataFile("val/val_info.pbz2"),
            *(DataFile(f"val/content/{scene}.json.gz") for scene in _GIBSON_VAL),
        ),
    ),
}


def data_dir(env: Mapping[str, str] | None = None) -> Path:
    """The data directory: ``$COGNAV_DATA``, else ``~/.cache/cognav/data``."""
    value = (os.environ if env is None else env).get(DATA_ENV, "").strip()
    return Path(value).expanduser() if value else Path.home() / ".cache" / "cognav" / "data"


def _dataset_of(rel: str) -> str | None:
    head = rel.replace("\\", "/").split("/", 1)[0]
    return head if head in DATASETS else None


def data_path(rel: str, *, must_exist: bool = True) -> Path:
    """``<data directory>/rel``.

    Raises:
        DataMissingError: ``must_exist`` and nothing is there; the message names the
            command that fetches it (or says how to set the data directory).
        CognavError: ``rel`` is absolute or climbs out with ``..``.
    """
    parts = Path(rel).parts
    if not rel or Path(rel).is_absolute() or ".." in parts:
        raise CognavError(f"{DATA_PREFIX}{rel}: expected a path inside the data directory")
    path = data_dir() / rel
    if must_exist and not path.exists():
        name = _dataset_of(rel)
        hint = (
            f"run `cognav data fetch {name}`"
            if name
            else f"put it under {DATA_ENV} (now {data_dir()})"
        )
        raise DataMissingError(path, f"not found: {hint}")
    return path


def resolve_data_path(text: str) -> Path:
    """``text`` as a path: ``data:REL`` through :func:`data_path` (must exist), anything else
    as written."""
    if text.startswith(DATA_PREFIX):
        return data_path(text[len(DATA_PREFIX) :])
    return Path(text)


# ------------------------------------------------------------------------------ fetching


def _sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(_CHUNK), b""):
            h.update(block)
    return h.hexdigest()


def _read_sums(mirror: Path) -> dict[str, str]:
    sums = mirror / "SHA256SUMS"
    if not sums.is_file():
        return {}
    out: dict[str, str] = {}
    for n, line in enumerate(sums.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        digest, _, name = line.strip().partition(" ")
        name = name.strip().lstrip("*").removeprefix("./")
        if len(digest) != 64 or not name:
            raise DataError(f"{sums}:{n}: expected '<sha256>  <path>'")
        out[name] = digest.lower()
    return out


@contextmanager
def _progress(enabled: bool, what: str, total: int | None) -> Iterator[Callable[[int], None]]:
    if not enabled:
        yield lambda n: None
        return
    from rich.progress import (
        BarColumn,
        DownloadColumn,
        Progress,
        TimeRemainingColumn,
        TransferSpeedColumn,
    )

    columns = (BarColumn(), DownloadColumn(), TransferSpeedColumn(), TimeRemainingColumn())
    with Progress("[progress.description]{task.description}", *columns, transient=True) as bar:
        task = bar.add_task(what, total=total)
        yield lambda n: bar.advance(task, n)


def _install(
    source: IO[bytes], target: Path, expected: Sequence[tuple[str, str]], size: int | None
) -> None:
    """Copy ``source`` to ``target`` through a temporary file, checking every ``(sha256,
    where-it-comes-from)`` of ``expected`` and ``size``; nothing is left on a mismatch."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    tmp = Path(tmp_name)
    try:
        h = hashlib.sha256()
        n = 0
        with os.fdopen(fd, "wb") as out:
            for block in iter(lambda: source.read(_CHUNK), b""):
                h.update(block)
                out.write(block)
                n += len(block)
        digest = h.hexdigest()
        for want, origin in expected:
            if digest != want:
                raise DataError(
                    f"{target}: checksum mismatch (sha256 {digest[:12]}…, {origin} says "
                    f"{want[:12]}…); nothing installed"
                )
        if size is not None and n != size:
            raise DataError(f"{target}: {n} bytes, expected {size}; nothing installed")
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def _expected(f: DataFile, sums: Mapping[str, str]) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    if f.sha256 is not None:
        out.append((f.sha256, "the manifest"))
    if f.path in sums:
        out.append((sums[f.path], "the mirror's SHA256SUMS"))
    return out


def _member(names: Sequence[str], rel: str) -> str | None:
    for name in names:
        if name == rel or name.endswith("/" + rel):
            return name
    return None


def _from_archive(archive: Path, dataset: Dataset, dest: Path, sums: Mapping[str, str]) -> None:
    try:
        zf = zipfile.ZipFile(archive)
    except (OSError, zipfile.BadZipFile) as exc:
        raise DataError(f"{archive}: not a readable zip archive ({exc})") from None
    with zf:
        names = [i.filename for i in zf.infolist() if not i.is_dir()]
        for f in dataset.files:
            member = _member(names, f.path)
            if member is None:
                raise DataError(f"{archive}: has no {f.path}; nothing more installed")
            with zf.open(member) as src:
                _install(src, dest / f.path, _expected(f, sums), f.size)


def _from_mirror(mirror: Path, dataset: Dataset, dest: Path) -> None:
    if mirror.is_file():
        _from_archive(mirror, dataset, dest, {})
        return
    if not mirror.is_dir():
        raise DataError(f"{mirror}: --from needs a mirror folder or the release archive")
    sums = _read_sums(mirror)
    missing = [f.path for f in dataset.files if not (mirror / f.path).is_file()]
    if missing:
        raise DataError(f"{mirror}: mirror lacks {', '.join(missing[:3])}; nothing installed")
    for f in dataset.files:
        with (mirror / f.path).open("rb") as src:
            _install(src, dest / f.path, _expected(f, sums), f.size)


def download(
    url: str,
    target: Path,
    *,
    sha256: str | None = None,
    progress: bool = True,
    timeout_s: float = 60.0,
) -> Path:
    """Download ``url`` to ``target``, resuming ``target.part`` if an earlier try was cut,
    then rename it into place (checked against ``sha256`` when given).

    Raises:
        DataError: the server failed, the body ended early or the checksum differs (the
            partial file is kept for a resume, a mismatching one is deleted).
    """
    part = target.with_name(target.name + ".part")
    target.parent.mkdir(parents=True, exist_ok=True)
    have = part.stat().st_size if part.exists() else 0
    headers = {"User-Agent": "cognav-data-fetch"}
    if have:
        headers["Range"] = f"bytes={have}-"
    request = urllib.request.Request(url, headers=headers)
    try:
        resp = urllib.request.urlopen(request, timeout=timeout_s)
    except urllib.error.HTTPError as exc:
        exc.close()
        if exc.code == 416 and have:  # nothing left to send: the part is complete
            return _finish(part, target, sha256)
        raise DataError(f"{url}: HTTP {exc.code} ({exc.reason}); try --from PATH") from None
    except (urllib.error.URLError, OSError) as exc:
        why = getattr(exc, "reason", exc)
        raise DataError(f"{url}: download failed ({why}); try --from PATH") from None
    with resp:
        status = int(resp.status)
        if status == 206:
            start = have
            total = _content_range_total(resp.headers.get("Content-Range"))
        else:
            start = 0  # the server ignored the Range header (or there was none)
            length = resp.headers.get("Content-Length")
            total = int(length) if length and length.isdigit() else None
        mode = "ab" if start else "wb"
        with part.open(mode) as out, _progress(progress, target.name, total) as advance:
            advance(start)
            try:
                for block in iter(lambda: resp.read(_CHUNK), b""):
                    out.write(block)
                    advance(len(block))
            except (OSError, ValueError, HTTPException) as exc:
                raise DataError(
                    f"{url}: download cut after {out.tell()} bytes ({exc}); run the same "
                    "command again to resume"
                ) from None
            got = out.tell()
    if total is not None and got < total:
        raise DataError(
            f"{url}: download cut after {got} of {total} bytes; run the same command again "
            "to resume"
        )
    return _finish(part, target, sha256)


def _content_range_total(value: str | None) -> int | None:
    if not value or "/" not in value:
        return None
    tail = value.rsplit("/", 1)[1].strip()
    return int(tail) if tail.isdigit() else None


def _finish(part: Path, target: Path, sha256: str | None) -> Path:
    if sha256 is not None:
        digest = _sha256_of(part)
        if digest != sha256:
            part.unlink(missing_ok=True)
            raise DataError(
                f"{target}: checksum mismatch (sha256 {digest[:12]}…, expected {sha256[:12]}…); "
                "the download was deleted"
            )
    os.replace(part, target)
    return target


def fetch(
    name: str,
    *,
    source: Path | None = None,
    dest_root: Path | None = None,
    datasets: Mapping[str, Dataset] | None = None,
    url: str | None = None,
    progress: bool = True,
) -> Path:
    """Install dataset ``name`` into ``dest_root / name`` (default: the data directory) from
    ``source`` (a mirror folder or archive), else by downloading its archive (``url``
    overrides the manifest's). Files already installed with the right checksum are kept.

    Returns:
        The dataset's folder.

    Raises:
        DataError: an unknown name, a failed download, a bad mirror or a checksum mismatch.
    """
    table = DATASETS if datasets is None else datasets
    if name not in table:
        raise DataError(f"unknown dataset {name!r}; known: {', '.join(sorted(table))}")
    dataset = table[name]
    root = data_dir() if dest_root is None else dest_root
    dest = root / name
    if _installed(dataset, dest):
        return dest
    if source is not None:
        _from_mirror(source, dataset, dest)
        return dest
    archive = root / _DOWNLOADS / f"{name}.zip"
    if not archive.exists():
        download(
            url or dataset.archive_url, archive, sha256=dataset.archive_sha256, progress=progress
        )
    _from_archive(archive, dataset, dest, {})
    archive.unlink()
    return dest


def _installed(dataset: Dataset, dest: Path) -> bool:
    for f in dataset.files:
        path = dest / f.path
        if not path.is_file():
            return False
        if f.sha256 is not None and _sha256_of(path) != f.sha256:
            return False
    return True


def describe(datasets: Mapping[str, Dataset] | None = None) -> list[str]:
    """One line per dataset and per file: path, size, and whether its checksum is known."""
    lines: list[str] = []
    for ds in (DATASETS if datasets is None else datasets).values():
        lines.append(f"{ds.name}: {ds.description}")
        for f in ds.files:
            known = "sha256 known" if f.sha256 else "verified: mirror only"
            size = f"{f.size} bytes" if f.size is not None else "size unknown"
            lines.append(f"  {f.path} ({size}; {known})")
    return lines
