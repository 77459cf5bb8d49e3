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
* ``--from PATH``: from a local mirror: a folder laid out like the data directory (the
  files at their release paths, ``train/train_info.pbz2``, directly or under
  ``semexp-gibson/``), a *flat* folder holding some of the files by their base names
  (``train_info.pbz2``), one such file, or the release archive itself. A ``SHA256SUMS`` file
  in the mirror (``sha256sum`` format, paths as in the release or base names) is checked too.

``--only train|val|PATTERN`` (repeatable, or a comma list) fetches a part of the manifest:
a top folder (``train``, ``val``, ``val/content``), a path or a glob on the path or the base
name (``val/content/*.json.gz``, ``Darden*``). The mirror must hold every file of that
selection (all of the manifest without ``--only``; a single ``--from FILE`` selects itself).
A download keeps the release archive in ``.downloads/`` until every file is installed.

Every file is written to a temporary name, its SHA-256 computed while writing, compared with
the manifest (and the mirror's ``SHA256SUMS``), and only then renamed into place
(atomically): a checksum mismatch is a one-line :class:`DataError` and leaves no file.
A file whose checksum is known neither to the manifest nor to the mirror's ``SHA256SUMS``
is installed with a printed note that it is **unverified** (cognav cannot check it; the
note names the file and where it came from), rather than refused.

**Which checksums are known.** The manifest of ``semexp-gibson`` lists SemExp's Gibson
ObjectNav release (``objectnav_gibson_v1.1.zip``, the Google-Drive link of the
Object-Goal-Navigation README): the training semantic maps ``train/train_info.pbz2`` (25
houses), the validation maps ``val/val_info.pbz2`` and the validation episodes
``val/content/<Scene>.json.gz`` for its five validation houses. Only the SHA-256 and size of
``train/train_info.pbz2`` are known here (computed from a copy of that file); the archive's
and the other files' checksums could not be computed on the machine this was written on,
so they are ``None`` (marked ``verified: mirror only`` by ``cognav data fetch --list``): such
files are checked only against a mirror's ``SHA256SUMS``. Fill them in once measured.

The manifest of ``procthor`` lists five ProcTHOR houses (``house_0.json`` ... ``house_4.json``,
houses of AI2's ProcTHOR-10K set, ``prior.load_dataset("procthor-10k")`` /
github.com/allenai/procthor-10k, Apache-2.0) and the asset database they reference
(``asset-database.json``, ``procthor/databases/asset-database.json`` of
github.com/allenai/procthor). All six SHA-256s and sizes are known (computed from the copies
this project develops against). No public archive holds exactly these files, so there is
no download: ``cognav data fetch procthor --from DIR`` installs them from a folder holding
them (:data:`Dataset.how_to_get` says where to get them). Scene SPEC:
``procthor:data:procthor``.
"""

from __future__ import annotations

import fnmatch
import glob
import hashlib
import os
import sys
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
    "resolve_data_glob",
    "resolve_data_path",
    "select_files",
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
    archive's ``archive_sha256`` when known; None: no archive, ``--from`` only, and
    ``how_to_get`` says where the files come from) and a line of ``description``."""

    name: str
    description: str
    archive_url: str | None
    files: tuple[DataFile, ...]
    archive_sha256: str | None = None
    how_to_get: str = ""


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
    "procthor": Dataset(
        name="procthor",
        description="5 ProcTHOR-10K houses (4 rooms each) and ProcTHOR's asset database",
        archive_url=None,
        how_to_get=(
            "house_N.json from ProcTHOR-10K (prior.load_dataset('procthor-10k'), "
            "github.com/allenai/procthor-10k), asset-database.json from github.com/allenai/"
            "procthor (procthor/databases/asset-database.json)"
        ),
        files=(
            DataFile(
                "asset-database.json",
                sha256="a292c54a227e16b27db81e6bc105c863e674cd6c1ec892d231886ea7604395d4",
                size=1497002,
            ),
            DataFile(
                "house_0.json",
                sha256="401557ac19cb5324243b0a012556edeaff078668184083558a3ce0676fe191e5",
                size=68415,
            ),
            DataFile(
                "house_1.json",
                sha256="a79626d5c02c7a8910d13e0b409a734f4404464cf53f5190db4dbf7e3aad80b6",
                size=94776,
            ),
            DataFile(
                "house_2.json",
                sha256="039deb6a0e12e5f5ef3b5ca3de4b8d1e1ea3c2a45c6a4813fd257c2c8934dab1",
                size=91024,
            ),
            DataFile(
                "house_3.json",
                sha256="c9e32dba19f9a5098f17ce97d77eb89ebd1da5c0af8509bc0299612ff2388c64",
                size=74509,
            ),
            DataFile(
                "house_4.json",
                sha256="b15ba46859965f33a14d9c739beef11ff6620ff8ca69d6ced0bf8b4e8419c76e",
                size=98571,
            ),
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
    path = _inside(rel)
    if must_exist and not path.exists():
        raise _missing(rel, path)
    return path


def _inside(rel: str) -> Path:
    parts = Path(rel).parts
    if not rel or Path(rel).is_absolute() or ".." in parts:
        raise CognavError(f"{DATA_PREFIX}{rel}: expected a path inside the data directory")
    return data_dir() / rel


def _missing(rel: str, path: Path) -> DataMissingError:
    name = _dataset_of(rel)
    hint = (
        f"run `cognav data fetch {name}`" if name else f"put it under {DATA_ENV} (now {data_dir()})"
    )
    return DataMissingError(path, f"not found: {hint}")


def resolve_data_path(text: str) -> Path:
    """``text`` as a path: ``data:REL`` through :func:`data_path` (must exist), anything else
    as written."""
    if text.startswith(DATA_PREFIX):
        return data_path(text[len(DATA_PREFIX) :])
    return Path(text)


def resolve_data_glob(text: str) -> str:
    """``text`` (a path or a glob, as episode SPECs are written) with a ``data:REL`` prefix
    made ``<data directory>/REL``; anything else is returned as written.

    Raises:
        DataMissingError: a ``data:`` path that is not there, or a ``data:`` glob that
            matches nothing (the message names the fetch command).
        CognavError: ``REL`` is absolute or climbs out with ``..``.
    """
    if not text.startswith(DATA_PREFIX):
        return text
    rel = text[len(DATA_PREFIX) :]
    path = _inside(rel)
    if any(ch in rel for ch in "*?["):
        if not any(Path(p).is_file() for p in glob.glob(str(path))):
            raise _missing(rel, path)
    elif not path.exists():
        raise _missing(rel, path)
    return str(path)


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
    listed = sums.get(f.path, sums.get(_base(f.path)))
    if listed is not None:
        out.append((listed, "the mirror's SHA256SUMS"))
    return out


def _base(path: str) -> str:
    return path.rsplit("/", 1)[-1]


#: Called with each one-line note of a fetch (an unverified file); default: printed to stderr.
Note = Callable[[str], None]


def _print_note(line: str) -> None:
    print(line, file=sys.stderr)


def _copy(
    source: IO[bytes], f: DataFile, dest: Path, sums: Mapping[str, str], origin: str, note: Note
) -> None:
    expected = _expected(f, sums)
    _install(source, dest / f.path, expected, f.size)
    if not expected:
        note(
            f"{dest / f.path}: unverified (no known sha256 in the manifest or a SHA256SUMS); "
            f"copied from {origin}"
        )


def _split(patterns: Sequence[str]) -> list[str]:
    return [p.strip() for item in patterns for p in item.split(",") if p.strip()]


def select_files(dataset: Dataset, only: Sequence[str] | None) -> tuple[DataFile, ...]:
    """The files of ``dataset`` that ``only`` selects (all of them for None): each pattern
    (a comma list counts as several) is a top folder (``train``, ``val/content``), a path, or
    a glob on the path or on the base name (``val/content/*.json.gz``, ``Darden*``).

    Raises:
        DataError: a pattern that selects no file (the message lists the files).
    """
    if only is None:
        return dataset.files
    patterns = _split(only)
    if not patterns:
        raise DataError("--only: expected train, val or a PATTERN of the manifest's paths")
    chosen: set[str] = set()
    for pattern in patterns:
        p = pattern.replace("\\", "/").strip("/")
        hits = [
            f.path
            for f in dataset.files
            if f.path == p
            or f.path.startswith(p + "/")
            or fnmatch.fnmatchcase(f.path, p)
            or fnmatch.fnmatchcase(_base(f.path), p)
        ]
        if not hits:
            paths = ", ".join(f.path for f in dataset.files)
            raise DataError(f"--only {pattern!r}: no file of {dataset.name} matches ({paths})")
        chosen.update(hits)
    return tuple(f for f in dataset.files if f.path in chosen)


def _member(names: Sequence[str], rel: str) -> str | None:
    for name in names:
        if name == rel or name.endswith("/" + rel):
            return name
    return None


def _from_archive(
    archive: Path, files: Sequence[DataFile], dest: Path, sums: Mapping[str, str], note: Note
) -> None:
    try:
        zf = zipfile.ZipFile(archive)
    except (OSError, zipfile.BadZipFile) as exc:
        raise DataError(f"{archive}: not a readable zip archive ({exc})") from None
    with zf:
        names = [i.filename for i in zf.infolist() if not i.is_dir()]
        for f in files:
            member = _member(names, f.path)
            if member is None:
                raise DataError(f"{archive}: has no {f.path}; nothing more installed")
            with zf.open(member) as src:
                _copy(src, f, dest, sums, f"{archive}:{member}", note)


def _unique_bases(files: Sequence[DataFile]) -> set[str]:
    bases = [_base(f.path) for f in files]
    return {b for b in bases if bases.count(b) == 1}


def _in_mirror(mirror: Path, dataset: Dataset, f: DataFile, flat_ok: bool) -> Path | None:
    """Where ``mirror`` (a folder) holds ``f``: at its release path, under the dataset's
    name (a copy of a data directory), or by its base name (a flat folder)."""
    candidates = [mirror / f.path, mirror / dataset.name / f.path]
    if flat_ok:
        candidates.append(mirror / _base(f.path))
    return next((c for c in candidates if c.is_file()), None)


def _single(dataset: Dataset, path: Path) -> DataFile | None:
    """The file of ``dataset`` that a ``--from FILE`` is by its base name (None: another
    file, e.g. the archive)."""
    if not path.is_file() or path.name not in _unique_bases(dataset.files):
        return None
    return next(f for f in dataset.files if _base(f.path) == path.name)


def _from_mirror(
    mirror: Path,
    dataset: Dataset,
    files: Sequence[DataFile],
    dest: Path,
    note: Note,
    only_given: bool,
) -> None:
    if mirror.is_file():
        own = _single(dataset, mirror)
        if own is not None:
            missing = [f.path for f in files if f != own]
            if missing:
                raise DataError(
                    f"{mirror}: is only {own.path}; lacks {', '.join(missing[:3])}; "
                    "nothing installed"
                )
            with mirror.open("rb") as src:
                _copy(src, own, dest, {}, str(mirror), note)
            return
        if zipfile.is_zipfile(mirror):
            _from_archive(mirror, files, dest, {}, note)
            return
        bases = ", ".join(_base(f.path) for f in dataset.files)
        raise DataError(
            f"{mirror}: neither a zip archive nor a file of {dataset.name} by name ({bases})"
        )
    if not mirror.is_dir():
        raise DataError(f"{mirror}: --from needs a mirror folder, a file of it or the archive")
    sums = _read_sums(mirror)
    flat = _unique_bases(dataset.files)
    found = {f.path: _in_mirror(mirror, dataset, f, _base(f.path) in flat) for f in files}
    missing = [p for p, where in found.items() if where is None]
    if missing:
        more = f" (+{len(missing) - 3} more)" if len(missing) > 3 else ""
        hint = "" if only_given else "; fetch a part with --only train|val|PATTERN"
        raise DataError(
            f"{mirror}: mirror lacks {', '.join(missing[:3])}{more}; nothing installed{hint}"
        )
    for f in files:
        where = found[f.path]
        assert where is not None
        with where.open("rb") as src:
            _copy(src, f, dest, sums, str(where), note)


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
    only: Sequence[str] | None = None,
    note: Note | None = None,
) -> Path:
    """Install dataset ``name`` (the files ``only`` selects, :func:`select_files`; all by
    default) into ``dest_root / name`` (default: the data directory) from ``source`` (a
    mirror folder, a flat folder or file, or the archive), else by downloading its archive
    (``url`` overrides the manifest's). Files already installed with the right checksum are
    kept. ``note`` receives a line per file installed without any checksum to check it
    against (default: printed to stderr).

    Returns:
        The dataset's folder.

    Raises:
        DataError: an unknown name, an ``only`` that selects nothing, a failed download, a
            bad mirror or a checksum mismatch.
    """
    table = DATASETS if datasets is None else datasets
    if name not in table:
        raise DataError(f"unknown dataset {name!r}; known: {', '.join(sorted(table))}")
    dataset = table[name]
    files = select_files(dataset, only)
    own = None if source is None or only is not None else _single(dataset, source)
    if own is not None:
        files = (own,)  # a single file of the manifest selects itself
    tell = _print_note if note is None else note
    root = data_dir() if dest_root is None else dest_root
    dest = root / name
    todo = [f for f in files if not _installed(f, dest)]
    if not todo:
        return dest
    if source is not None:
        _from_mirror(source, dataset, todo, dest, tell, only_given=only is not None)
        return dest
    archive = root / _DOWNLOADS / f"{name}.zip"
    if not archive.exists():
        where = url or dataset.archive_url
        if where is None:
            raise DataError(
                f"{name}: no download (no public archive holds these files); get them "
                f"({dataset.how_to_get or 'see cognav data fetch --list'}) and run "
                f"`cognav data fetch {name} --from DIR`"
            )
        download(where, archive, sha256=dataset.archive_sha256, progress=progress)
    _from_archive(archive, todo, dest, {}, tell)
    if all(_installed(f, dest) for f in dataset.files):
        archive.unlink()  # kept while a part (--only) is still to come
    return dest


def _installed(f: DataFile, dest: Path) -> bool:
    path = dest / f.path
    if not path.is_file():
        return False
    return f.sha256 is None or _sha256_of(path) == f.sha256


def describe(datasets: Mapping[str, Dataset] | None = None) -> list[str]:
    """One line per dataset and per file: path, size, and whether its checksum is known."""
    lines: list[str] = []
    for ds in (DATASETS if datasets is None else datasets).values():
        lines.append(f"{ds.name}: {ds.description}")
        if ds.archive_url is None:
            lines.append(f"  (no download: --from DIR only; {ds.how_to_get})")
        for f in ds.files:
            known = "sha256 known" if f.sha256 else "verified: mirror only"
            size = f"{f.size} bytes" if f.size is not None else "size unknown"
            lines.append(f"  {f.path} ({size}; {known})")
    return lines
