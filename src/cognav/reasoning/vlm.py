"""Set-of-Mark queries to a vision-language model, and the scene-graph refiner that uses them.

:class:`VLMClient` sends OpenAI-compatible image messages (the frame as a base64 PNG
``data:`` URL) through any client with a ``chat_json`` that accepts image parts
(:class:`~cognav.reasoning.llm.openai_client.OpenAIClient`, or a recording/replay client
around one), asking for schema-validated JSON:

* :meth:`VLMClient.room_type` -- which of the candidate room types the frame shows;
* :meth:`VLMClient.relation` -- the relation "[a] REL [b]" between two marked instances, REL
  one of :data:`RELATION_OPTIONS`;
* :meth:`VLMClient.same_instance` -- whether two marked segments are one object.

Every query is logged by the underlying client. A failed query (server down, timeouts,
answers that stay invalid after the bounded re-asks) is logged as a warning and answers
None: "no opinion", the deterministic fallback under which the geometric/scored defaults
stand. The OpenAI-compatible client brings the same protections as for the LLM: answers
capped at ``max_answer_bytes``, unusable bodies retried, and a circuit breaker that skips a
dead server for ``breaker_cooldown_s`` (its queries then answer None at once, logged once
per opening).

:class:`VLMGraphRefiner` adapts a VLMClient to the scene graph's refiner hook
(``refine_relation(a, b, geometric_guess)``, ``same_instance(a, b)``): give it the current
frame and the instance masks with :meth:`VLMGraphRefiner.set_frame`; it renders the two
instances as marks 1 and 2 (:func:`~cognav.reasoning.som.render_som`) and asks.
"""

from __future__ import annotations

import base64
import logging
from collections.abc import Mapping, Sequence
from typing import Any, Literal, Protocol, cast

import cv2
import numpy as np

from cognav.core.breaker import CircuitOpenError
from cognav.core.errors import CognavError
from cognav.core.redact import redact_text
from cognav.core.types import BoolArray, ByteArray
from cognav.reasoning.llm.base import LLMCall
from cognav.reasoning.llm.config import LLMConfig
from cognav.reasoning.llm.jsonparse import coerce_choice
from cognav.reasoning.som import render_som

__all__ = [
    "RELATION_OPTIONS",
    "Relation",
    "VLMClient",
    "VLMGraphRefiner",
    "VisionClient",
    "png_data_url",
]

logger = logging.getLogger(__name__)

Relation = Literal["next to", "on top of", "inside of", "under", "hang on", "none"]
#: The paper's relation vocabulary ("none" = no relation).
RELATION_OPTIONS: tuple[Relation, ...] = (
    "next to",
    "on top of",
    "inside of",
    "under",
    "hang on",
    "none",
)

_SYSTEM = (
    "You are the eyes of a household robot. You look at one camera image and answer the "
    "question about it with a JSON object only."
)


class VisionClient(Protocol):
    """A client whose ``chat_json`` accepts OpenAI image parts in message content."""

    backend: str
    model: str

    def chat_json(
        self,
        messages: Sequence[Mapping[str, Any]],
        schema: Mapping[str, Any],
        *,
        temperature: float = 0.0,
        max_tokens: int = 256,
    ) -> dict[str, Any]: ...

    @property
    def calls(self) -> list[LLMCall]: ...


def _check_rgb(rgb: ByteArray) -> ByteArray:
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8 or img.size == 0:
        raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {img.shape} {img.dtype}")
    return img


def png_data_url(rgb: ByteArray) -> str:
    """``data:image/png;base64,...`` of an ``(H, W, 3)`` uint8 RGB image (lossless, exact)."""
    img = _check_rgb(rgb)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1]))
    if not ok:
        raise ValueError("PNG encoding failed")
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def _image_message(rgb: ByteArray, question: str) -> list[dict[str, Any]]:
    return [
        {"role": "system", "content": _SYSTEM},
        {
            "role": "user",
            "content": [
                {"type": "text", "text": question},
                {"type": "image_url", "image_url": {"url": png_data_url(rgb)}},
            ],
        },
    ]


def _describe(mark: int, label: str | None) -> str:
    return f"object [{mark}]" + (f" (a {label.replace('_', ' ')})" if label else "")


class VLMClient:
    """Set-of-Mark queries through a :class:`VisionClient` (see the module docstring).

    Args:
        client: the client that carries the image messages.
        temperature: sampling temperature of every query.
        max_tokens: answer budget of every query.

    ``failures`` counts the queries that fell back to None.
    """

    def __init__(self, client: VisionClient, *, temperature: float = 0.0, max_tokens: int = 64):
        self.client = client
        self.temperature = float(temperature)
        self.max_tokens = int(max_tokens)
        self.failures = 0

    @classmethod
    def from_config(cls, config: LLMConfig) -> VLMClient:
        """A VLMClient over the client ``config`` describes (an ``openai`` server, or
        ``replay`` of one); ``llamacpp`` has no image input and is refused."""
        if config.backend == "llamacpp":
            raise CognavError(
                "vlm.backend: the VLM needs an OpenAI-compatible server (backend 'openai') "
                "or a replay cache (backend 'replay'); 'llamacpp' takes no images"
            )
        from cognav.reasoning.llm import make_client

        return cls(cast(VisionClient, make_client(config)))

    @property
    def calls(self) -> list[LLMCall]:
        """The underlying client's call log."""
        return self.client.calls

    def _ask(self, what: str, rgb: ByteArray, question: str, schema: Mapping[str, Any]) -> Any:
        """The answer's single property, or None after a logged failure."""
        messages = _image_message(rgb, question)
        try:
            answer = self.client.chat_json(
                messages, schema, temperature=self.temperature, max_tokens=self.max_tokens
            )
        except CircuitOpenError as exc:  # the breaker logged the opening once
            self.failures += 1
            logger.debug("VLM %s query skipped, no opinion: %s", what, redact_text(str(exc)))
            return None
        except CognavError as exc:
            self.failures += 1
            logger.warning("VLM %s query failed, no opinion: %s", what, redact_text(str(exc)))
            return None
        key = next(iter(schema["properties"]))
        return answer.get(key)

    def room_type(self, rgb: ByteArray, candidates: Sequence[str]) -> str | None:
        """Which of ``candidates`` (room names) the ``(H, W, 3)`` uint8 frame shows; None on
        failure."""
        options = [str(c) for c in candidates]
        if not options:
            return None
        shown = [o.replace("_", " ") for o in options]
        question = (
            "Which type of room does this image show? Choose exactly one of: "
            + ", ".join(shown)
            + '. Answer as {"room": "<one of the options>"}.'
        )
        schema = {
            "title": "room_type",
            "type": "object",
            "properties": {"room": {"type": "string", "enum": options}},
            "required": ["room"],
        }
        value = self._ask("room_type", rgb, question, schema)
        return coerce_choice(value, options) if value is not None else None

    def relation(
        self,
        rgb_marked: ByteArray,
        id_a: int,
        id_b: int,
        candidates: Sequence[str] = RELATION_OPTIONS,
        *,
        label_a: str | None = None,
        label_b: str | None = None,
    ) -> str | None:
        """The relation that reads "[id_a] REL [id_b]" in a Set-of-Mark image, REL one of
        ``candidates``; None on failure."""
        options = [str(c) for c in candidates]
        a, b = _describe(id_a, label_a), _describe(id_b, label_b)
        question = (
            f"The objects in the image are marked with numbered labels. How is {a} placed "
            f"relative to {b}? Complete '[{id_a}] <relation> [{id_b}]' with exactly one of: "
            + ", ".join(options)
            + '. Answer as {"relation": "<one of the options>"}.'
        )
        schema = {
            "title": "relation",
            "type": "object",
            "properties": {"relation": {"type": "string", "enum": options}},
            "required": ["relation"],
        }
        value = self._ask("relation", rgb_marked, question, schema)
        return coerce_choice(value, options) if value is not None else None

    def same_instance(
        self,
        rgb_marked: ByteArray,
        id_a: int,
        id_b: int,
        *,
        label_a: str | None = None,
        label_b: str | None = None,
    ) -> bool | None:
        """Whether marked segments ``id_a`` and ``id_b`` are parts of one object; None on
        failure."""
        a, b = _describe(id_a, label_a), _describe(id_b, label_b)
        question = (
            f"The segments in the image are marked with numbered labels. Are {a} and {b} "
            'parts of the same single physical object? Answer as {"same": true} or '
            '{"same": false}.'
        )
        schema = {
            "title": "same_instance",
            "type": "object",
            "properties": {"same": {"type": "boolean"}},
            "required": ["same"],
        }
        value = self._ask("same_instance", rgb_marked, question, schema)
        return value if isinstance(value, bool) else None


class Labelled(Protocol):
    """What the refiner reads of a map instance: its ``id`` and its ``label``."""

    @property
    def id(self) -> int: ...

    @property
    def label(self) -> str: ...


_RELATION_BY_NAME: dict[str, Relation] = {r: r for r in RELATION_OPTIONS}


class VLMGraphRefiner:
    """The scene graph's refiner hook, answered by a VLM on the current frame.

    Duck-typed on instances with ``.id`` and ``.label``. Without a frame, or when either
    instance has no (large enough) mask in it, the answer is None (no opinion).

    Args:
        vlm: the VLM client.
        min_mask_pixels: masks smaller than this are not shown to the VLM.
    """

    def __init__(self, vlm: VLMClient, *, min_mask_pixels: int = 20) -> None:
        self.vlm = vlm
        self.min_mask_pixels = int(min_mask_pixels)
        self._rgb: ByteArray | None = None
        self._masks: dict[int, BoolArray] = {}
        #: Queries sent to the VLM so far.
        self.queries = 0

    def set_frame(self, rgb: ByteArray, masks_by_instance_id: Mapping[int, BoolArray]) -> None:
        """The frame (``(H, W, 3)`` uint8 RGB) and each visible instance's ``(H, W)`` bool
        mask in it, keyed by instance id; replaces the previous frame."""
        img = _check_rgb(rgb)
        masks: dict[int, BoolArray] = {}
        for iid, mask in masks_by_instance_id.items():
            m = np.asarray(mask, dtype=bool)
            if m.shape != img.shape[:2]:
                raise ValueError(f"mask of instance {iid} has shape {m.shape}, not {img.shape[:2]}")
            masks[int(iid)] = m
        self._rgb = img
        self._masks = masks

    def clear_frame(self) -> None:
        """Forget the frame (answers are None until the next :meth:`set_frame`)."""
        self._rgb = None
        self._masks = {}

    def _pair_image(self, a: Labelled, b: Labelled) -> ByteArray | None:
        if self._rgb is None:
            return None
        ma, mb = self._masks.get(int(a.id)), self._masks.get(int(b.id))
        if ma is None or mb is None:
            return None
        if int(ma.sum()) < self.min_mask_pixels or int(mb.sum()) < self.min_mask_pixels:
            return None
        return render_som(self._rgb, [(1, ma), (2, mb)])

    def refine_relation(self, a: Labelled, b: Labelled, geometric_guess: str) -> Relation | None:
        """The relation reading "a REL b" per the VLM, or None (no opinion)."""
        image = self._pair_image(a, b)
        if image is None:
            return None
        self.queries += 1
        answer = self.vlm.relation(image, 1, 2, label_a=a.label, label_b=b.label)
        return _RELATION_BY_NAME.get(answer) if answer is not None else None

    def same_instance(self, a: Labelled, b: Labelled) -> bool | None:
        """Whether a and b are one object per the VLM, or None (no opinion)."""
        image = self._pair_image(a, b)
        if image is None:
            return None
        self.queries += 1
        return self.vlm.same_instance(image, 1, 2, label_a=a.label, label_b=b.label)
