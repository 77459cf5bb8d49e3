"""Commonsense scores: how related an object is to the target, which room holds what.

Two implementations of one interface (:class:`CommonsenseModel`):

* :class:`CommonsenseScorer` asks any client with a ``score(prompt, continuations)`` method
  (the contract's ``LLMClient.score``: total natural-log probability of each continuation)
  for the likelihood of short statements and *calibrates* them as pointwise mutual
  information (PMI): the log-probability of a statement about the target minus that of the
  same statement about a neutral "item". Raw likelihoods prefer short, frequent words
  ("kitchen" over "living room"); PMI cancels that prior. With the embedded Gemma 3 270M
  base model PMI puts most common objects in the right room where raw likelihood does not
  (``benchmarks/bench_commonsense.py`` measures both).
* :class:`PriorScorer` needs no model: a small hand-written object/room co-occurrence table.
  It is the fallback when no scoring backend is available (no local model installed, or an
  HTTP server that cannot return log-probabilities).

All scores are deterministic. :class:`CommonsenseScorer` caches every statement score in
memory and, optionally, in a JSON file, so a repeated query costs no model call.

Names may be cognav categories (``"tv_monitor"``, ``"living_room"``) or free text; they are
rendered for prompts by :func:`render_name` (``"living_room"`` -> ``"living room"``).
"""

from __future__ import annotations

import json
import logging
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

from cognav.core.errors import CognavError, InputFileError, UnknownCategoryError
from cognav.core.redact import redact_text
from cognav.scenes.categories import ROOM_TYPES, canonical_category

__all__ = [
    "CACHE_FORMAT",
    "CommonsenseModel",
    "CommonsenseScorer",
    "PriorScorer",
    "ROOM_AFFINITY",
    "ROOM_TEMPLATES",
    "RoomBenchmark",
    "load_room_benchmark",
    "room_accuracy",
    "ScoringClient",
    "ScoringUnavailable",
    "indefinite",
    "render_name",
    "softmax",
]

log = logging.getLogger(__name__)

#: Identifies a commonsense cache file.
CACHE_FORMAT = "cognav-commonsense-cache"
_CACHE_VERSION = 1

_RENDER: dict[str, str] = {
    "tv_monitor": "television",
    "tv_stand": "TV stand",
    "plant": "potted plant",
}

#: Room statements, as the prompt before the room (`` {room}.`` follows). ``{target}`` is the
#: rendered name, ``{a_target}`` the same with its indefinite article. The room PMI is the
#: mean over these templates: with Gemma 3 270M the three-template mean placed 20 of 22
#: held-out household objects (not in the benchmark) in their room against 16-17 of 22 for
#: any single template (see ``benchmarks/bench_commonsense.py``).
ROOM_TEMPLATES: tuple[str, ...] = (
    "The {target} is usually found in the",
    "In most homes, the {target} is in the",
    "You would find {a_target} in the",
)
ROOM_CONTINUATION = " {room}."
#: Relatedness statement: prompt ``{A_obj}`` (capitalised, with article), continuation.
NEAR_PROMPT = "{A_obj} is usually found near"
NEAR_CONTINUATION = " {a_target}."
#: The neutral subject that calibrates a statement (its PMI baseline).
NEUTRAL_SUBJECT = "item"


def render_name(name: str) -> str:
    """A category or room name as words: ``"living_room"`` -> ``"living room"``."""
    key = name.strip()
    if key in _RENDER:
        return _RENDER[key]
    return key.replace("_", " ")


def indefinite(phrase: str) -> str:
    """``phrase`` with its indefinite article: ``"oven"`` -> ``"an oven"``."""
    article = "an" if phrase[:1].lower() in "aeiou" else "a"
    return f"{article} {phrase}"


def softmax(values: Mapping[str, float], temperature: float = 1.0) -> dict[str, float]:
    """Softmax of a mapping's values (numerically stable); keys kept in order.

    Args:
        values: name -> score (nats).
        temperature: divides the scores; must be > 0.

    Returns:
        name -> probability; the probabilities sum to 1. Empty in, empty out.
    """
    if temperature <= 0.0:
        raise CognavError(f"softmax temperature must be > 0, got {temperature}")
    if not values:
        return {}
    top = max(values.values())
    exps = {k: math.exp((v - top) / temperature) for k, v in values.items()}
    total = sum(exps.values())
    return {k: e / total for k, e in exps.items()}


@runtime_checkable
class ScoringClient(Protocol):
    """What :class:`CommonsenseScorer` needs of a client: ``LLMClient.score`` and its names."""

    backend: str
    model: str

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        """Total natural-log probability of each continuation given the prompt."""
        ...


class CommonsenseModel(Protocol):
    """The commonsense interface shared by :class:`CommonsenseScorer` and :class:`PriorScorer`."""

    def relatedness(self, obj: str, target: str) -> float:
        """PMI-like relatedness (nats) of ``obj`` to ``target``; > 0 related, ~0 unrelated."""
        ...

    def colocation(self, obj: str, target: str) -> float:
        """Same-room PMI (nats) of two objects from their room distributions."""
        ...

    def relatedness_many(self, objects: Sequence[str], target: str) -> dict[str, float]:
        """:meth:`relatedness` of each object to one target."""
        ...

    def room_pmi(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """Calibrated (PMI, nats) score of ``target`` being in each room."""
        ...

    def room_likelihoods(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """Probability over ``rooms`` that ``target`` is found there (sums to 1)."""
        ...

    def room_from_objects(
        self, objects: Sequence[str], rooms: Sequence[str] = ROOM_TYPES
    ) -> dict[str, float]:
        """Probability over ``rooms`` of the room that contains all of ``objects``."""
        ...


def _check_rooms(rooms: Sequence[str]) -> list[str]:
    out = list(dict.fromkeys(rooms))
    if not out:
        raise CognavError("commonsense: the list of rooms is empty")
    return out


def _objects_to_rooms(
    model: CommonsenseModel, objects: Iterable[str], rooms: list[str], temperature: float
) -> dict[str, float]:
    total = dict.fromkeys(rooms, 0.0)
    for obj in objects:
        pmi = model.room_pmi(obj, rooms)
        for room in rooms:
            total[room] += pmi[room]
    return softmax(total, temperature)


class CommonsenseScorer:
    """Calibrated (PMI) commonsense scores from a language model's ``score()``.

    Statements and their calibration (``T`` = target, ``O`` = object, ``R`` = room, ``t``
    one of the ``room_templates``, mean over them)::

        room_pmi(T)[R]    = mean_t log P(" R." | t(T)) - log P(" R." | t("item"))
                            e.g. t(T) = "The T is usually found in the"
        colocation(O, T)  = log(n_rooms * sum_R p(R|O) p(R|T)),  p = room_likelihoods
        statement_relatedness(O, T) = log P(" a T." | "A O is usually found near")
                                    - log P(" a T." | "An item is usually found near")

    ``relatedness`` is ``colocation`` by default: with Gemma 3 270M the statement form ranks
    generic furniture (sofa, chair) first for almost any target, while co-location ranks
    nightstand/dresser/lamp first for a bed and bathtub/towel/sink for a toilet.

    Object names are canonicalised first (``"couch"`` -> ``"sofa"``, see
    :func:`cognav.scenes.categories.canonical_category`; other names are kept as they are).

    Args:
        client: anything with ``backend``, ``model`` and ``score(prompt, continuations)``;
            None: only cached statements can be answered (see ``fallback``).
        cache_path: optional JSON file; read if it exists, rewritten (atomically) after
            each batch of new scores. Entries are kept per ``backend/model``.
        fallback: answers a query (room_pmi, room_logprobs, statement relatedness) whose
            statements are neither cached nor scorable because ``client`` is None,
            unavailable or failing (a dead server, an open circuit, bad scores: all
            :class:`ScoringUnavailable`; logged once); e.g. a :class:`PriorScorer`.
        model_key: the ``backend/model`` key of the cache entries (default: the client's).
        temperature: softmax temperature (nats) for the room distributions.
        room_templates: room statement prompts (default :data:`ROOM_TEMPLATES`).
        relatedness_mode: ``"rooms"`` (:meth:`colocation`) or ``"statement"``.

    Raises:
        InputFileError: ``cache_path`` exists but is not a commonsense cache file.
    """

    def __init__(
        self,
        client: ScoringClient | None,
        cache_path: str | Path | None = None,
        *,
        fallback: CommonsenseModel | None = None,
        model_key: str | None = None,
        temperature: float = 1.0,
        room_templates: Sequence[str] = ROOM_TEMPLATES,
        relatedness_mode: Literal["rooms", "statement"] = "rooms",
    ) -> None:
        if relatedness_mode not in ("rooms", "statement"):
            raise CognavError(
                f"commonsense: relatedness_mode must be 'rooms' or 'statement', "
                f"got {relatedness_mode!r}"
            )
        self.relatedness_mode = relatedness_mode
        if temperature <= 0.0:
            raise CognavError(f"commonsense temperature must be > 0, got {temperature}")
        self.room_templates = tuple(room_templates)
        if not self.room_templates:
            raise CognavError("commonsense: room_templates is empty")
        for template in self.room_templates:
            try:
                template.format(target="x", a_target="a x")
            except (KeyError, IndexError, ValueError) as exc:
                raise CognavError(
                    f"commonsense: bad room template {template!r} (use {{target}} or "
                    f"{{a_target}}): {exc}"
                ) from exc
        if model_key is None:
            if client is None:
                raise CognavError("commonsense: give a scoring client or a table's model_key")
            model_key = f"{client.backend}/{client.model}"
        self.client = client
        self.fallback = fallback
        self.temperature = temperature
        self.cache_path = Path(cache_path) if cache_path is not None else None
        self._key = model_key
        self._all: dict[str, dict[str, dict[str, float]]] = {}
        if self.cache_path is not None and self.cache_path.exists():
            self._all = _read_cache(self.cache_path)
        self._cache: dict[str, dict[str, float]] = self._all.setdefault(self._key, {})
        self.hits = 0
        self.misses = 0
        self.client_calls = 0
        #: Client calls that failed (server down, circuit open, bad scores).
        self.client_failures = 0
        self.fallback_queries = 0
        self._warned = False

    @classmethod
    def from_table(
        cls,
        path: str | Path,
        *,
        fallback: CommonsenseModel | None = None,
        client: ScoringClient | None | Literal["embedded"] = "embedded",
        **options: Any,
    ) -> CommonsenseScorer:
        """A scorer over a read-only table of precomputed statement scores.

        ``path`` is a commonsense cache file with one ``backend/model`` entry (e.g. the
        shipped ``reasoning/data/gemma_pmi_cache.json``, written by
        ``benchmarks/bench_commonsense.py --write-table``). Statements missing from it go to
        ``client``: ``"embedded"`` (default) loads the embedded Gemma 3 270M through
        llama.cpp on the first miss, if the ``[local-llm]`` extra is installed; otherwise
        (or with None) ``fallback`` answers those queries.

        Raises:
            InputFileError: the table is missing, malformed or holds no single model.
        """
        table = _read_cache(Path(path)) if Path(path).is_file() else None
        if table is None:
            raise InputFileError(path, "commonsense table not found")
        keys = [k for k, v in table.items() if v]
        if len(keys) != 1:
            raise InputFileError(path, f"expected one backend/model entry, found {len(keys)}")
        live: ScoringClient | None
        live = _EmbeddedClient(keys[0]) if client == "embedded" else client
        scorer = cls(live, None, fallback=fallback, model_key=keys[0], **options)
        scorer._all = table
        scorer._cache = table[keys[0]]
        return scorer

    # ---- statement scores -------------------------------------------------------------

    def statement_scores(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        """Cached ``client.score``: log P(continuation | prompt) for each continuation (nats).

        Only the continuations not yet cached go to the client, in one call.

        Raises:
            ScoringUnavailable: not cached and no client, or the client failed (an
                ``LLMError`` after its retries, an open circuit) or answered the wrong number
                of values or a non-finite one; the queries then go to ``fallback``.
        """
        known = self._cache.get(prompt, {})
        missing = list(dict.fromkeys(c for c in continuations if c not in known))
        self.hits += len(continuations) - len(missing)
        if missing:
            if self.client is None:
                raise ScoringUnavailable(
                    f"commonsense: {prompt!r} is not in the {self._key} table and no "
                    "scoring client is configured"
                )
            self.client_calls += 1
            try:
                values = self.client.score(prompt, missing)
            except ScoringUnavailable:
                self.client_failures += 1
                raise
            except CognavError as exc:  # LLMError after the client's retries, circuit open
                self.client_failures += 1
                raise ScoringUnavailable(
                    f"commonsense: {self._key} could not score {prompt!r}: {redact_text(str(exc))}"
                ) from exc
            if len(values) != len(missing):
                self.client_failures += 1
                raise ScoringUnavailable(
                    f"{self._key}: score() returned {len(values)} values for "
                    f"{len(missing)} continuations"
                )
            if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
                self.client_failures += 1
                raise ScoringUnavailable(
                    f"{self._key}: score() returned a value that is not a finite number for "
                    f"{prompt!r}"
                )
            known = self._cache.setdefault(prompt, known)
            for cont, value in zip(missing, values, strict=True):
                known[cont] = float(value)
            self.misses += len(missing)
            self.save()
        return [known[c] for c in continuations]

    def save(self) -> None:
        """Write the cache file (no-op without ``cache_path``)."""
        if self.cache_path is None:
            return
        _write_cache(self.cache_path, self._all)

    # ---- rooms ---------------------------------------------------------------------------

    def _room_scores(self, subject: str, rooms: list[str]) -> dict[str, float]:
        """Mean over the room templates of log P(" room." | template(subject)), nats."""
        conts = [ROOM_CONTINUATION.format(room=render_name(r)) for r in rooms]
        total = dict.fromkeys(rooms, 0.0)
        for template in self.room_templates:
            prompt = template.format(target=subject, a_target=indefinite(subject))
            for room, value in zip(rooms, self.statement_scores(prompt, conts), strict=True):
                total[room] += value
        return {r: v / len(self.room_templates) for r, v in total.items()}

    def _fallback(self, exc: ScoringUnavailable) -> CommonsenseModel:
        if self.fallback is None:
            raise exc
        self.fallback_queries += 1
        if not self._warned:
            self._warned = True
            log.warning("%s; answering such queries with %s", exc, type(self.fallback).__name__)
        return self.fallback

    def room_logprobs(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """Raw (uncalibrated) mean log P(" room." | template(target)) of each room, nats.

        (From the fallback, when used: its :meth:`room_pmi`.)
        """
        room_list = _check_rooms(rooms)
        try:
            return self._room_scores(_subject(target), room_list)
        except ScoringUnavailable as exc:
            return self._fallback(exc).room_pmi(target, room_list)

    def room_pmi(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """PMI (nats) of each room for ``target``: its statements minus the neutral ones."""
        room_list = _check_rooms(rooms)
        try:
            raw = self._room_scores(_subject(target), room_list)
            neutral = self._room_scores(NEUTRAL_SUBJECT, room_list)
        except ScoringUnavailable as exc:
            return self._fallback(exc).room_pmi(target, room_list)
        return {r: raw[r] - neutral[r] for r in room_list}

    def room_likelihoods(
        self, target: str, rooms: Sequence[str] = ROOM_TYPES, *, calibrated: bool = True
    ) -> dict[str, float]:
        """Softmax over ``rooms`` of :meth:`room_pmi` (or of the raw log-probs)."""
        if calibrated:
            return softmax(self.room_pmi(target, rooms), self.temperature)
        return softmax(self.room_logprobs(target, rooms), self.temperature)

    def room_from_objects(
        self, objects: Sequence[str], rooms: Sequence[str] = ROOM_TYPES
    ) -> dict[str, float]:
        """Softmax over ``rooms`` of the summed per-object room PMIs.

        Every entry of ``objects`` counts (pass distinct categories to count each once);
        no objects gives the uniform distribution.
        """
        return _objects_to_rooms(self, objects, _check_rooms(rooms), self.temperature)

    # ---- objects -------------------------------------------------------------------------

    def colocation(self, obj: str, target: str) -> float:
        """Same-room PMI (nats) of two objects from their room distributions.

        ``log(n_rooms * sum_r p(r|obj) p(r|target))`` over :data:`ROOM_TYPES`, with ``p`` =
        :meth:`room_likelihoods`: 0 for independent objects, > 0 when they share rooms.
        Costs the room statements of each object once (cached), then nothing per pair.
        """
        return _colocation(self, obj, target)

    def statement_relatedness(self, obj: str, target: str) -> float:
        """PMI (nats) of "A obj is usually found near a target." against "An item ..."."""
        return self.statement_relatedness_many([obj], target)[obj]

    def statement_relatedness_many(self, objects: Sequence[str], target: str) -> dict[str, float]:
        """:meth:`statement_relatedness` of each object to one target (baseline scored once)."""
        cont = NEAR_CONTINUATION.format(a_target=indefinite(_subject(target)))
        neutral_prompt = NEAR_PROMPT.format(A_obj=_capital(indefinite(NEUTRAL_SUBJECT)))
        out: dict[str, float] = {}
        for obj in dict.fromkeys(objects):
            try:
                (neutral,) = self.statement_scores(neutral_prompt, [cont])
                prompt = NEAR_PROMPT.format(A_obj=_capital(indefinite(_subject(obj))))
                (value,) = self.statement_scores(prompt, [cont])
                out[obj] = value - neutral
            except ScoringUnavailable as exc:
                out[obj] = self._fallback(exc).relatedness(obj, target)
        return out

    def relatedness(self, obj: str, target: str) -> float:
        """Relatedness (nats) of ``obj`` to ``target``: :meth:`colocation` by default,
        :meth:`statement_relatedness` with ``relatedness_mode="statement"``."""
        if self.relatedness_mode == "statement":
            return self.statement_relatedness(obj, target)
        return self.colocation(obj, target)

    def relatedness_many(self, objects: Sequence[str], target: str) -> dict[str, float]:
        """:meth:`relatedness` of each object to one target."""
        if self.relatedness_mode == "statement":
            return self.statement_relatedness_many(objects, target)
        return {obj: self.colocation(obj, target) for obj in dict.fromkeys(objects)}


def _colocation(model: CommonsenseModel, obj: str, target: str) -> float:
    rooms = list(ROOM_TYPES)
    pa = model.room_likelihoods(obj, rooms)
    pb = model.room_likelihoods(target, rooms)
    return math.log(len(rooms) * sum(pa[r] * pb[r] for r in rooms))


class ScoringUnavailable(CognavError):
    """A statement is not cached and there is no (working) scoring client."""


class _EmbeddedClient:
    """Scores with the embedded Gemma 3 270M, loaded on first use; unavailable without the
    ``[local-llm]`` extra (then :class:`ScoringUnavailable`)."""

    def __init__(self, key: str) -> None:
        self.backend, _, self.model = key.partition("/")
        self._client: ScoringClient | None = None
        self._error: str | None = None

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        if self._client is None and self._error is None:
            try:
                from cognav.reasoning.llm.config import LLMConfig
                from cognav.reasoning.llm.llamacpp_client import LlamaCppClient

                client = LlamaCppClient(LLMConfig(backend="llamacpp"))
                if f"{client.backend}/{client.model}" != f"{self.backend}/{self.model}":
                    raise CognavError(
                        f"the embedded model is {client.model}, the table is for {self.model}"
                    )
                self._client = client
            except CognavError as exc:
                self._error = str(exc)
        if self._client is None:
            raise ScoringUnavailable(f"commonsense: no live scorer for {prompt!r}: {self._error}")
        return self._client.score(prompt, continuations)


def _subject(name: str) -> str:
    """A category's canonical rendered name (``"couch"`` -> ``"sofa"``); others as given."""
    try:
        return render_name(canonical_category(name))
    except UnknownCategoryError:
        return render_name(name)


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _read_cache(path: Path) -> dict[str, dict[str, dict[str, float]]]:
    try:
        data: Any = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputFileError(path, f"cannot read the commonsense cache ({exc.strerror})") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"not a JSON commonsense cache ({exc})") from exc
    if not isinstance(data, dict) or data.get("format") != CACHE_FORMAT:
        raise InputFileError(path, f"not a commonsense cache (field 'format' != {CACHE_FORMAT!r})")
    if data.get("version") != _CACHE_VERSION:
        raise InputFileError(path, f"unsupported commonsense cache version {data.get('version')!r}")
    entries = data.get("entries")
    if not isinstance(entries, dict):
        raise InputFileError(path, "field 'entries' must be an object")
    out: dict[str, dict[str, dict[str, float]]] = {}
    for model_key, prompts in entries.items():
        if not isinstance(prompts, dict):
            raise InputFileError(path, f"entries[{model_key!r}] must be an object")
        model_out: dict[str, dict[str, float]] = {}
        for prompt, conts in prompts.items():
            if not isinstance(conts, dict) or not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in conts.values()
            ):
                raise InputFileError(
                    path, f"entries[{model_key!r}][{prompt!r}] must map text to numbers"
                )
            model_out[str(prompt)] = {str(c): float(v) for c, v in conts.items()}
        out[str(model_key)] = model_out
    return out


def _write_cache(path: Path, entries: Mapping[str, Mapping[str, Mapping[str, float]]]) -> None:
    payload = {"format": CACHE_FORMAT, "version": _CACHE_VERSION, "entries": entries}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(payload, fh, indent=1, sort_keys=True)
            fh.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; a cache is shareable data
        os.replace(tmp, path)
    except OSError as exc:
        raise InputFileError(path, f"cannot write the commonsense cache ({exc.strerror})") from exc


# ---- the model-free fallback ------------------------------------------------------------

#: Hand-written affinity (0 = never, 3 = typical) of each category to each room type, in the
#: order of :data:`cognav.scenes.categories.ROOM_TYPES`:
#: bedroom, bathroom, kitchen, living_room, dining_room, office, hallway.
ROOM_AFFINITY: dict[str, tuple[int, int, int, int, int, int, int]] = {
    "chair": (1, 0, 1, 2, 3, 3, 1),
    "bed": (3, 0, 0, 0, 0, 0, 0),
    "plant": (1, 1, 1, 2, 1, 1, 2),
    "toilet": (0, 3, 0, 0, 0, 0, 0),
    "tv_monitor": (2, 0, 0, 3, 0, 1, 0),
    "sofa": (1, 0, 0, 3, 0, 1, 0),
    "sink": (0, 3, 3, 0, 0, 0, 0),
    "bathtub": (0, 3, 0, 0, 0, 0, 0),
    "shower": (0, 3, 0, 0, 0, 0, 0),
    "nightstand": (3, 0, 0, 0, 0, 0, 0),
    "wardrobe": (3, 0, 0, 0, 0, 0, 1),
    "oven": (0, 0, 3, 0, 0, 0, 0),
    "refrigerator": (0, 0, 3, 0, 0, 0, 0),
    "counter": (0, 1, 3, 0, 0, 0, 0),
    "dining_table": (0, 0, 2, 1, 3, 0, 0),
    "table": (0, 0, 2, 2, 2, 1, 0),
    "desk": (2, 0, 0, 0, 0, 3, 0),
    "bookshelf": (1, 0, 0, 2, 0, 3, 0),
    "cabinet": (1, 2, 2, 1, 1, 1, 1),
    "fireplace": (0, 0, 0, 3, 1, 0, 0),
    "picture": (2, 0, 0, 2, 2, 1, 2),
    "lamp": (2, 0, 0, 2, 0, 2, 0),
    "stool": (0, 1, 3, 0, 1, 0, 0),
    "tv_stand": (1, 0, 0, 3, 0, 0, 0),
    "dresser": (3, 0, 0, 0, 0, 0, 0),
    "vase": (0, 0, 0, 2, 2, 0, 1),
    "book": (2, 0, 0, 2, 0, 2, 0),
    "clock": (0, 0, 2, 2, 1, 1, 1),
    "cup": (0, 0, 3, 0, 2, 1, 0),
    "bottle": (0, 1, 3, 0, 1, 0, 0),
    "towel": (0, 3, 1, 0, 0, 0, 0),
    "mirror": (2, 3, 0, 0, 0, 0, 2),
    "washing_machine": (0, 2, 2, 0, 0, 0, 0),
    "microwave": (0, 0, 3, 0, 0, 0, 0),
    "laptop": (1, 0, 0, 1, 0, 3, 0),
    "shelf": (1, 1, 1, 1, 0, 2, 0),
}

#: Object pairs that stand next to each other, beyond sharing a room (symmetric).
NEAR_PAIRS: frozenset[frozenset[str]] = frozenset(
    frozenset(p)
    for p in [
        ("bed", "nightstand"),
        ("bed", "lamp"),
        ("bed", "dresser"),
        ("tv_monitor", "tv_stand"),
        ("tv_monitor", "sofa"),
        ("sofa", "table"),
        ("chair", "table"),
        ("chair", "dining_table"),
        ("chair", "desk"),
        ("desk", "laptop"),
        ("desk", "lamp"),
        ("toilet", "sink"),
        ("toilet", "bathtub"),
        ("sink", "mirror"),
        ("sink", "counter"),
        ("oven", "counter"),
        ("oven", "microwave"),
        ("refrigerator", "counter"),
        ("bookshelf", "book"),
        ("fireplace", "sofa"),
        ("stool", "counter"),
        ("towel", "bathtub"),
        ("towel", "shower"),
        ("plant", "vase"),
    ]
)

_NEAR_BONUS = math.log(2.0)


class PriorScorer:
    """Commonsense from :data:`ROOM_AFFINITY` and :data:`NEAR_PAIRS`; no language model.

    The fallback when no scoring backend is available. With ``p(r|c)`` the affinity row of
    category ``c`` smoothed by ``alpha`` and normalised over the rooms asked for::

        room_pmi(c)[r]    = log p(r|c) - log(1 / n_rooms)
        colocation(a, b)  = log(n_rooms * sum_r p(r|a) p(r|b))
        relatedness(a, b) = colocation(a, b)  (+ log 2 for a near pair)

    Names resolve through :func:`cognav.scenes.categories.canonical_category`; an unknown
    name or room has the uniform (zero-PMI) profile.

    Args:
        alpha: additive smoothing of the affinity counts (> 0).
        temperature: softmax temperature for the room distributions.
    """

    def __init__(self, alpha: float = 0.25, temperature: float = 1.0) -> None:
        if alpha <= 0.0 or temperature <= 0.0:
            raise CognavError("PriorScorer: alpha and temperature must be > 0")
        self.alpha = alpha
        self.temperature = temperature

    @staticmethod
    def _category(name: str) -> str | None:
        try:
            return canonical_category(name)
        except UnknownCategoryError:
            return None

    def _profile(self, name: str, rooms: list[str]) -> dict[str, float]:
        cat = self._category(name)
        row = ROOM_AFFINITY.get(cat) if cat is not None else None
        weights: dict[str, float] = {}
        for room in rooms:
            key = room.strip().lower().replace(" ", "_")
            w = 0.0
            if row is not None and key in ROOM_TYPES:
                w = float(row[ROOM_TYPES.index(key)])
            weights[room] = w + self.alpha
        if row is None:
            weights = dict.fromkeys(rooms, 1.0)
        total = sum(weights.values())
        return {r: w / total for r, w in weights.items()}

    def room_pmi(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """log p(room|target) + log n_rooms for each room (nats)."""
        room_list = _check_rooms(rooms)
        prof = self._profile(target, room_list)
        base = math.log(len(room_list))
        return {r: math.log(p) + base for r, p in prof.items()}

    def room_likelihoods(self, target: str, rooms: Sequence[str] = ROOM_TYPES) -> dict[str, float]:
        """Softmax over ``rooms`` of :meth:`room_pmi`."""
        return softmax(self.room_pmi(target, rooms), self.temperature)

    def room_from_objects(
        self, objects: Sequence[str], rooms: Sequence[str] = ROOM_TYPES
    ) -> dict[str, float]:
        """Softmax over ``rooms`` of the summed per-object room PMIs (uniform if none)."""
        return _objects_to_rooms(self, objects, _check_rooms(rooms), self.temperature)

    def colocation(self, obj: str, target: str) -> float:
        """Same-room PMI (nats): ``log(n_rooms * sum_r p(r|obj) p(r|target))``."""
        rooms = list(ROOM_TYPES)
        pa = self._profile(obj, rooms)
        pb = self._profile(target, rooms)
        return math.log(len(rooms) * sum(pa[r] * pb[r] for r in rooms))

    def relatedness(self, obj: str, target: str) -> float:
        """:meth:`colocation` plus ``log 2`` for a :data:`NEAR_PAIRS` pair (nats)."""
        value = self.colocation(obj, target)
        ca, cb = self._category(obj), self._category(target)
        if ca is not None and cb is not None and frozenset((ca, cb)) in NEAR_PAIRS:
            value += _NEAR_BONUS
        return value

    def relatedness_many(self, objects: Sequence[str], target: str) -> dict[str, float]:
        """:meth:`relatedness` of each object to one target."""
        return {obj: self.relatedness(obj, target) for obj in dict.fromkeys(objects)}


# ---- the object -> room benchmark -------------------------------------------------------


@dataclass(frozen=True)
class RoomBenchmark:
    """A fixed object -> room list: ``pairs[i] = (object, accepted rooms)``."""

    rooms: tuple[str, ...]
    pairs: tuple[tuple[str, tuple[str, ...]], ...]


def load_room_benchmark(
    path: str | Path | None = None, split: Literal["pairs", "dev_pairs"] = "pairs"
) -> RoomBenchmark:
    """Read an object -> room list (default: the packaged ``object_room_benchmark.json``).

    The file holds ``{"rooms": [...], "pairs": [[object, room | [room, ...]], ...]}`` and
    optionally ``"dev_pairs"`` in the same form (held-out objects for choosing templates);
    ``split`` picks which list is returned.

    Raises:
        InputFileError: missing file, bad JSON, or a bad field (named in the message).
    """
    if path is None:
        ref = resources.files("cognav.reasoning").joinpath("data/object_room_benchmark.json")
        where: object = "cognav/reasoning/data/object_room_benchmark.json"
        try:
            text = ref.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputFileError(where, f"packaged benchmark missing ({exc})") from exc
    else:
        where = path
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise InputFileError(path, f"cannot read ({exc.strerror})") from exc
    try:
        data: Any = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(where, f"not JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise InputFileError(where, "must be a JSON object with 'rooms' and 'pairs'")
    rooms = data.get("rooms")
    if not isinstance(rooms, list) or not rooms or not all(isinstance(r, str) for r in rooms):
        raise InputFileError(where, "field 'rooms' must be a non-empty list of names")
    raw_pairs = data.get(split)
    if not isinstance(raw_pairs, list) or not raw_pairs:
        raise InputFileError(where, f"field {split!r} must be a non-empty list")
    pairs: list[tuple[str, tuple[str, ...]]] = []
    for i, item in enumerate(raw_pairs):
        ok = isinstance(item, list) and len(item) == 2 and isinstance(item[0], str)
        accepted = item[1] if ok else None
        if isinstance(accepted, str):
            accepted = [accepted]
        if (
            not ok
            or not isinstance(accepted, list)
            or not accepted
            or not all(isinstance(r, str) and r in rooms for r in accepted)
        ):
            raise InputFileError(
                where, f"{split}[{i}] must be [object, room or [rooms]] with rooms from 'rooms'"
            )
        pairs.append((item[0], tuple(accepted)))
    return RoomBenchmark(rooms=tuple(rooms), pairs=tuple(pairs))


def room_accuracy(
    predict: Callable[[str, Sequence[str]], Mapping[str, float]], bench: RoomBenchmark
) -> tuple[float, list[tuple[str, str, bool]]]:
    """Share of objects whose top-scored room is an accepted one.

    Args:
        predict: ``(object, rooms) -> {room: score}`` (e.g. ``scorer.room_pmi``).
        bench: the object -> room list.

    Returns:
        ``(accuracy in [0, 1], [(object, predicted room, correct), ...])``; ties go to the
        room listed first.
    """
    rows: list[tuple[str, str, bool]] = []
    for obj, accepted in bench.pairs:
        scores = predict(obj, bench.rooms)
        best = max(bench.rooms, key=lambda r: scores[r])
        rows.append((obj, best, best in accepted))
    return sum(1 for r in rows if r[2]) / len(rows), rows
