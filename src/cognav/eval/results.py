"""The results folder's files: ``results.jsonl`` (one checked JSON line per finished
episode; :class:`ResultsStore` is its single, crash-safe writer and :func:`read_results` its
reader), the trace files of an episode, and the per-agent summary of plain runs."""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from cognav.core.errors import CognavError
from cognav.eval.aggregate import summarize_variant

if TYPE_CHECKING:
    pass


from cognav.eval.episode import EpisodeOutput, EpisodeRecord, json_default

log = logging.getLogger(__name__)


RESULTS_FILE = "results.jsonl"
SUMMARY_FILE = "summary.json"


#: Fields every results line must carry, with the JSON types they may have (the
#: :class:`EpisodeRecord` fields that resume, progress and the summaries read).
RESULT_FIELDS: Mapping[str, tuple[type, ...]] = {
    "episode_id": (str, int),
    "scene": (str,),
    "object_category": (str,),
    "success": (bool, int),
    "spl": (int, float),
    "soft_spl": (int, float),
    "steps": (int,),
}
#: Numeric fields a results line may carry (0 when absent).
_OPTIONAL_NUMBERS = (
    "llm_calls",
    "llm_prompt_tokens",
    "llm_completion_tokens",
    "wall_time_s",
    "path_length",
    "collisions",
)


def check_result_line(value: Any, where: str) -> dict[str, Any]:
    """``value`` (one parsed results line) if it is a usable record, else a CognavError
    whose one line starts with ``where`` (``results.jsonl:7``) and names the problem.

    A record is a JSON object with the :data:`RESULT_FIELDS` (``success`` a boolean,
    ``spl``/``soft_spl`` finite numbers, ``steps`` an integer), a ``variant`` or ``agent``
    string, and ``distance_to_goal`` (metres) a number or null."""
    if not isinstance(value, dict):
        raise CognavError(f"{where}: expected a JSON object, got {type(value).__name__}")
    for key, kinds in RESULT_FIELDS.items():
        if key not in value:
            raise CognavError(f"{where}: field {key!r} missing")
        v = value[key]
        if not isinstance(v, kinds) or (kinds != (bool, int) and isinstance(v, bool)):
            raise CognavError(f"{where}: field {key!r}: bad value {short(v)}")
        if isinstance(v, float) and not math.isfinite(v):
            raise CognavError(f"{where}: field {key!r}: bad value {short(v)}")
    name = value.get("variant") or value.get("agent")
    if not isinstance(name, str) or not name:
        raise CognavError(f"{where}: field 'variant' (or 'agent') missing or not a string")
    if "distance_to_goal" not in value:
        raise CognavError(f"{where}: field 'distance_to_goal' missing (null when unreachable)")
    dtg = value["distance_to_goal"]
    if dtg is not None and (not isinstance(dtg, int | float) or isinstance(dtg, bool)):
        raise CognavError(f"{where}: field 'distance_to_goal': bad value {short(dtg)}")
    for key in _OPTIONAL_NUMBERS:
        v = value.get(key, 0)
        if not isinstance(v, int | float) or isinstance(v, bool):
            raise CognavError(f"{where}: field {key!r}: bad value {short(v)}")
    for key in ("timings", "timing_calls"):
        t = value.get(key)
        if t is None:
            continue
        if not isinstance(t, dict) or not all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool))
            for v in t.values()
        ):
            raise CognavError(f"{where}: field {key!r}: expected an object of numbers")
    return value


def short(value: Any, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _parse_results(data: bytes, path: Path) -> tuple[list[dict[str, Any]], bool]:
    """The records of a results.jsonl's bytes, and whether its last line is torn.

    A last line without its newline that does not parse as JSON is torn (a crash mid-write):
    it is left out. Every other line must be a record (:func:`check_result_line`), else a
    CognavError naming ``path`` and the line number. A last line that parses is kept."""
    out: list[dict[str, Any]] = []
    lines = data.split(b"\n")
    tail = lines.pop()  # b"" when the file ends with its newline
    for n, raw in enumerate(lines, 1):
        record = _parse_line(raw, f"{path}:{n}")
        if record is not None:
            out.append(record)
    if not tail.strip():
        return out, False
    try:
        parsed = json.loads(tail.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return out, True
    out.append(check_result_line(parsed, f"{path}:{len(lines) + 1}"))
    return out, False


def _parse_line(raw: bytes, where: str) -> dict[str, Any] | None:
    if not raw.strip():
        return None
    try:
        parsed = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise CognavError(f"{where}: not UTF-8 text; fix or remove this line") from None
    except (json.JSONDecodeError, RecursionError) as e:
        problem = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise CognavError(
            f"{where}: not a JSON line ({problem}); fix or remove this line"
        ) from None
    return check_result_line(parsed, where)


def read_results(path: Path) -> list[dict[str, Any]]:
    """The records in a results.jsonl; a torn last line (from a crash) is skipped.

    Raises:
        CognavError: a line that is not a record (not JSON, not an object, a field missing
            or of the wrong type), naming the file and the line number; or an unreadable
            file. Nothing is changed in the file.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return []
    except OSError as e:
        raise CognavError(f"{path}: cannot read ({e.strerror or e})") from None
    out, torn = _parse_results(data, path)
    if torn:
        log.warning("%s: skipping a torn last line", path)
    return out


def _append(path: Path, record: EpisodeRecord) -> None:
    with path.open("a") as f:
        f.write(json.dumps(asdict(record), sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def summarize(records: Sequence[Mapping[str, Any]], agent: str) -> dict[str, Any]:
    """The flat per-agent summary of ``cognav run`` and ``cognav demo``: the means of
    :func:`cognav.eval.aggregate.summarize_variant` (the one place statistics are
    computed) alone — ``agent, episodes, success, spl, soft_spl, distance_to_goal, steps,
    llm_calls, llm_tokens`` and ``per_category`` (category -> ``episodes, success, spl``)."""
    full = summarize_variant(records, agent)
    return {
        "agent": agent,
        "episodes": full["episodes"],
        **{k: full[k]["mean"] for k in ("success", "spl", "soft_spl", "distance_to_goal")},
        **{k: full[k] for k in ("steps", "llm_calls", "llm_tokens")},
        "per_category": {
            cat: {k: row[k] for k in ("episodes", "success", "spl")}
            for cat, row in full["per_category"].items()
        },
    }


# =========================================================================== suites
#
# ``run_suite`` runs every (variant, scene, episode) of a suite through the workers of
# :mod:`cognav.eval.parallel`; the parent alone writes DIR/results.jsonl (one line per
# finished episode, flushed and fsynced), the trace files and DIR/summary.json.

ERRORS_FILE = "errors.jsonl"


def result_key(line: Mapping[str, Any]) -> tuple[str, str, str]:
    """The resume key of a results line: (variant, scene, episode_id). Lines written by an
    older ``cognav run`` have no variant: their agent's name stands in."""
    return (
        str(line.get("variant") or line.get("agent")),
        str(line["scene"]),
        str(line["episode_id"]),
    )


class ResultsStore:
    """``DIR/results.jsonl``, written by one process: one JSON line per finished episode,
    flushed and fsynced before :meth:`append` returns. Opening repairs the end of the file
    so that the next line starts cleanly: a torn last line (from a crash mid-write, not
    JSON) is cut off; a last line that parses but lost its newline gets the newline (it is
    a finished episode, and :meth:`read` counted it)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh: TextIO | None = None

    def read(self) -> list[dict[str, Any]]:
        return read_results(self.path)

    def __enter__(self) -> ResultsStore:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                _, torn = _parse_results(data, self.path)
                with self.path.open("r+b") as f:
                    if torn:
                        keep = data.rfind(b"\n") + 1
                        log.warning(
                            "%s: cutting off a torn last line (%d bytes)",
                            self.path,
                            len(data) - keep,
                        )
                        f.truncate(keep)
                    else:
                        f.seek(0, os.SEEK_END)
                        f.write(b"\n")
                    f.flush()
                    os.fsync(f.fileno())
        self._fh = self.path.open("a", encoding="utf-8")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def append(self, line: Mapping[str, Any]) -> None:
        if self._fh is None:
            raise RuntimeError("ResultsStore: use it as a context manager")
        self._fh.write(json.dumps(line, sort_keys=True, default=json_default) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_episode_files(out_dir: Path, output: EpisodeOutput) -> None:
    """Write a finished episode's trace files (its folder is replaced whole)."""
    tdir = output.line.get("trace_dir")
    if tdir:
        target = out_dir / str(tdir)
        if target.exists():
            shutil.rmtree(target)
    for rel, data in output.files:
        write_atomic(out_dir / rel, data)
