"""Landmark-centred prompts of the cognitive map (paper Sec. 3.2 and its supplement).

The cognitive map is put into words one landmark at a time (:func:`describe_landmark`):

* **map-to-landmark**: the object the landmark faces (the landmark-instance mapping
  :math:`\\mathcal{D}_t`) and the other objects whose footprint box lies within
  ``object_radius_m`` of it, each with its scene-graph relation edges
  (``"chair#3 (next to: table#5)"``), the room type γ and the frontier flag δ
  (``"Near unexplored area: yes"``);
* **agent-to-landmark**: direction from the agent's heading, the Dijkstra landmark path from
  the agent (node 0) and its length — ``"Location: {Direction: ahead-left, Path: 0→4→7,
  Distance: 3.2m}"`` — and the explored flag ε.

One landmark is one line, fields separated by ``" | "``::

    Landmark 7 | Faces: sofa#2 (next to: table#5) | Nearby: lamp#4 (on top of: table#5) |
    Room: living room | Near unexplored area: no | Location: {Direction: ahead-left,
    Path: 0→4→7, Distance: 3.2m} | Explored: no

:class:`PromptBuilder` composes the two queries of the paper as chat messages (system +
user): the **state transition** (which of the enabled cognitive states next, with the
number of candidate landmarks each state has now) and the **landmark selection** (which of
the chosen state's candidates next). :func:`STATE_SCHEMA` and :func:`LANDMARK_SCHEMA` are the
JSON schemas of the two answers.

Each component can be switched off for the paper's prompt ablation (Table 4) through
:class:`PromptOptions`; :meth:`PromptOptions.ablation` gives the table's rows.

Templates are text files (``templates/system.txt``, ``state_transition.txt``,
``landmark_selection.txt`` in this package) with ``str.format`` placeholders such as
``{target}``; literal braces are written ``{{`` and ``}}``. ``PromptBuilder(template_dir=...)``
reads all three from another directory instead (:func:`export_templates` writes the defaults
there to start from). Every template is checked when it is loaded: an unknown or missing
required placeholder, an unbalanced brace, or a missing/unreadable file raises
:class:`~cognav.core.errors.InputFileError` naming the file.

Prompts are deterministic: landmarks, objects and relations are listed in a fixed order
and numbers are printed with one decimal, so identical maps give byte-identical prompts
(the replay cache keys on the prompt text).
"""

from __future__ import annotations

import functools
import math
import os
import re
import string
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Literal, Protocol

import numpy as np
from pydantic import Field

from cognav.core.config import Config
from cognav.core.errors import CognavError, InputFileError
from cognav.core.types import Pose
from cognav.mapping.instances import VIEW_SEPARATION_M, MapInstance
from cognav.mapping.landmarks import AGENT_ID, Landmark, LandmarkGraph
from cognav.mapping.scene_graph import WALL_ID, SceneGraph, inverse_relation

__all__ = [
    "LANDMARK_SCHEMA",
    "PROMPT_ABLATIONS",
    "STATES",
    "STATE_CANDIDATES",
    "STATE_DEFINITIONS",
    "STATE_NAMES",
    "STATE_SCHEMA",
    "TEMPLATE_FILES",
    "MapView",
    "Message",
    "PromptBuilder",
    "PromptOptions",
    "StateName",
    "StaticMapView",
    "as_state",
    "describe_landmark",
    "enabled_states",
    "estimate_tokens",
    "export_templates",
]

# --------------------------------------------------------------------------- the five states

StateName = Literal["BS", "CS", "OT", "CV", "TC"]
#: The cognitive states in the paper's order, from exploration to identification.
STATES: tuple[StateName, ...] = ("BS", "CS", "OT", "CV", "TC")
#: Full names.
STATE_NAMES: Mapping[StateName, str] = {
    "BS": "Broad Search",
    "CS": "Contextual Search",
    "OT": "Observe Target",
    "CV": "Candidate Verification",
    "TC": "Target Confirmation",
}
#: The paper's definitions (Sec. 3.3), paraphrased for the prompt.
STATE_DEFINITIONS: Mapping[StateName, str] = {
    "BS": (
        "explore the environment without focusing on any specific object or room "
        "related to the target."
    ),
    "CS": (
        "investigate the rooms likely to contain the target, or examine landmarks "
        "around objects closely related to the target."
    ),
    "OT": "a potential target object has been recognised by the detector; approach it.",
    "CV": "go to additional landmarks around the potential target to verify it.",
    "TC": (
        "the map and the navigation history confirm the potential target as the target; "
        "approach it directly and stop there."
    ),
}
#: What each state's candidate landmarks are (supplement, "State-related landmarks").
STATE_CANDIDATES: Mapping[StateName, str] = {
    "BS": "landmarks near unexplored area",
    "CS": "landmarks facing objects related to the target or in rooms likely to contain it",
    "OT": "landmarks facing the potential target",
    "CV": "landmarks facing the potential target that were not explored yet",
    "TC": "the landmark closest to the confirmed target",
}

_SQUASH = re.compile(r"[\s_\-]+")


def as_state(value: str) -> StateName:
    """The state code that ``value`` names: a code (``"bs"``) or a full name
    (``"Broad Search"``, ``"broad_search"``), case-insensitive.

    Raises:
        CognavError: not a state; the message lists the states.
    """
    key = _SQUASH.sub(" ", str(value)).strip().casefold()
    for code in STATES:
        if key in (code.casefold(), STATE_NAMES[code].casefold()):
            return code
    raise CognavError(
        f"state {value!r}: not a cognitive state; use one of {', '.join(STATES)} "
        f"({', '.join(STATE_NAMES[s] for s in STATES)})"
    )


def enabled_states(states: Iterable[str]) -> tuple[StateName, ...]:
    """``states`` as codes in the canonical order, duplicates removed.

    Raises:
        CognavError: an unknown state, or no state at all.
    """
    chosen = {as_state(s) for s in states}
    if not chosen:
        raise CognavError("enabled states: at least one cognitive state is needed")
    return tuple(s for s in STATES if s in chosen)


# --------------------------------------------------------------------------- the map view


class MapView(Protocol):
    """What the prompts read of the cognitive map (read-only; the ``CognitiveMap`` satisfies
    it). ``landmarks`` is None before the first landmark graph is built."""

    @property
    def landmarks(self) -> LandmarkGraph | None: ...

    @property
    def scene_graph(self) -> SceneGraph: ...

    @property
    def agent_pose(self) -> Pose: ...

    @property
    def step(self) -> int: ...

    def instances(self) -> list[MapInstance]: ...


@dataclass(frozen=True)
class StaticMapView:
    """A :class:`MapView` over given parts (tests, offline inspection): ``instances()`` are
    the scene graph's store's instances."""

    landmarks: LandmarkGraph | None
    scene_graph: SceneGraph
    agent_pose: Pose
    step: int = 0

    def instances(self) -> list[MapInstance]:
        return list(self.scene_graph.store)


# --------------------------------------------------------------------------- options

#: The rows of the paper's prompt ablation (Table 4), for :meth:`PromptOptions.ablation`.
PROMPT_ABLATIONS: tuple[str, ...] = (
    "full",
    "only_categories",
    "no_edges",
    "no_room_type",
    "no_spatial",
    "no_history",
)


class PromptOptions(Config):
    """Which prompt components are on, and how much of the map is shown.

    Components (the paper's prompt ablation):

    * ``categories_only``: objects appear as bare category names (``"chair x2, table"``),
      without instance ids or relation edges;
    * ``edges``: scene-graph relation edges of each object (``"(next to: table#5)"``);
    * ``room_type``: the room type γ of each landmark (``"Room: kitchen"``);
    * ``spatial``: direction, landmark path and path distance from the agent
      (``"Location: {...}"``) and the straight-line distance of target candidates; off, the
      landmarks are listed by id instead of nearest first;
    * ``history``: the explored flag ε (``"Explored: yes"``) and the recent decisions.

    Sizes: ``object_radius_m`` (m) — objects whose footprint box lies within it of a
    landmark are its surroundings; at most ``max_objects_per_landmark`` objects (the faced
    one included) and ``max_relations_per_object`` relations per object are listed; at most
    ``max_landmarks`` landmarks are described (candidates first, then the nearest);
    ``max_history`` recent decisions; paths longer than ``max_path_nodes`` nodes are elided
    in the middle; at most ``max_evidence`` target candidates are summarised, with their
    distinct viewpoints counted as the policy counts them (``view_separation_m``, which the
    agent sets from ``policy.view_separation_m``). ``frontier_opening``: a frontier
    landmark's line gives the length of the unexplored opening it looks into
    (``"Near unexplored area: yes (opening 2.4m)"``); the agent turns it on when Broad Search
    ranks by it (``policy.search.frontier_gain_m``). ``frontier_unknown``: a frontier
    landmark that looks into a pocket of unknown space enclosed by mapped cells gives its
    area (``"Near unexplored area: yes (1.2 square metres unexplored beyond)"``; nothing is
    added where the unknown beyond is open); the agent turns it on when Broad Search leaves
    pockets for last (``policy.search.pocket_m2``). ``footprint_depth``: each target
    candidate's line gives how deep its mapped footprint is (``"footprint 0.4m deep"``); the
    agent turns it on when confirmation asks for a depth (``policy.min_depth_m``).
    ``turn``: a landmark's location gives the turn (degrees) from the agent's heading to set
    off along its path (``"Turn: 90°"``); the agent turns it on when Broad Search counts
    turns (``policy.search.turn_m_per_rad``).
    ``blank_score``: a candidate's looks
    recorded by the map (``policy.refute_looks``) count as without a detection when no
    detection of the target on it scored this or more (the agent sets it from
    ``policy.search.glimpse_score``).

    Raises:
        ConfigError: a field of the wrong type or out of range; the message names it.
    """

    _section: ClassVar[str] = "prompts"

    categories_only: bool = False
    edges: bool = True
    room_type: bool = True
    spatial: bool = True
    history: bool = True
    object_radius_m: float = Field(default=1.5, gt=0.0, allow_inf_nan=False)
    max_landmarks: int = Field(default=20, ge=1)
    max_objects_per_landmark: int = Field(default=4, ge=0)
    max_relations_per_object: int = Field(default=2, ge=0)
    max_history: int = Field(default=5, ge=0)
    max_path_nodes: int = Field(default=6, ge=3)
    max_evidence: int = Field(default=3, ge=0)
    view_separation_m: float = Field(default=VIEW_SEPARATION_M, gt=0.0, allow_inf_nan=False)
    frontier_opening: bool = False
    frontier_unknown: bool = False
    footprint_depth: bool = False
    turn: bool = False
    blank_score: float = Field(default=0.5, ge=0.0, le=1.0)

    @classmethod
    def ablation(cls, name: str, base: PromptOptions | None = None) -> PromptOptions:
        """The options of one row of the paper's prompt ablation (:data:`PROMPT_ABLATIONS`),
        on top of ``base`` (default options): ``"only_categories"`` (bare category names, no
        edges, no room type), ``"no_edges"``, ``"no_room_type"``, ``"no_spatial"``,
        ``"no_history"``, or ``"full"``.

        Raises:
            CognavError: an unknown name.
        """
        b = base if base is not None else cls()
        rows: dict[str, dict[str, bool]] = {
            "full": {},
            "only_categories": {"categories_only": True, "edges": False, "room_type": False},
            "no_edges": {"edges": False},
            "no_room_type": {"room_type": False},
            "no_spatial": {"spatial": False},
            "no_history": {"history": False},
        }
        if name not in rows:
            raise CognavError(
                f"prompt ablation {name!r}: unknown; use one of {', '.join(PROMPT_ABLATIONS)}"
            )
        return b.replace(**rows[name])


# --------------------------------------------------------------------------- text helpers

_RELATION_ORDER: tuple[str, ...] = (
    "on top of",
    "next to",
    "inside of",
    "under",
    "hang on",
    "contains",
    "carries",
)


def _words(name: str) -> str:
    """A category or room name for the prompt: ``"living_room"`` -> ``"living room"``."""
    return name.strip().replace("_", " ")


def _yes_no(flag: bool) -> str:
    return "yes" if flag else "no"


def _num(x: float) -> str:
    """One decimal, never ``-0.0``."""
    s = f"{x:.1f}"
    return "0.0" if s == "-0.0" else s


def _one_line(text: str, limit: int = 200) -> str:
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 1] + "…"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _id_list(ids: Sequence[int], limit: int = 12) -> str:
    shown = ", ".join(str(i) for i in ids[:limit])
    return shown if len(ids) <= limit else f"{shown} and {len(ids) - limit} more"


class _Renderer:
    """Renders landmarks of one map view; caches the per-view lookups."""

    def __init__(self, view: MapView, options: PromptOptions) -> None:
        self.view = view
        self.opt = options
        self.graph = view.landmarks
        insts = sorted(view.instances(), key=lambda i: i.id)
        self.by_id: dict[int, MapInstance] = {i.id: i for i in insts}
        self.ids = np.array([i.id for i in insts], dtype=np.int64)
        self.lo = np.array([i.bbox_min[:2] for i in insts], dtype=np.float64).reshape(-1, 2)
        self.hi = np.array([i.bbox_max[:2] for i in insts], dtype=np.float64).reshape(-1, 2)
        self._relations: dict[int, list[tuple[str, int]]] | None = None
        self._dist: dict[int, float] | None = None
        #: While rendering a block: objects whose relations were already given.
        self._described: set[int] | None = None
        #: Landmark id -> the evidence engine's search score, shown as ``Target score``.
        self.scores: Mapping[int, float] = {}
        #: The landmark at the current search goal (``policy.search.commit``), if any.
        self.current: int | None = None
        #: The landmark nearest a glimpse of the target and its score (``search.glimpse``).
        self.glimpse: tuple[int, float] | None = None

    # -- graph
    def need_graph(self) -> LandmarkGraph:
        if self.graph is None:
            raise CognavError("prompt: the cognitive map has no landmark graph yet")
        return self.graph

    def distance(self, lm_id: int) -> float:
        if self._dist is None:
            self._dist = self.need_graph().distances_from_agent()
        return self._dist.get(lm_id, math.inf)

    def by_distance(self, ids: Iterable[int]) -> list[int]:
        """Unique ids, nearest (path length) first, unreachable last, ties by id."""
        return sorted(set(ids), key=lambda i: (self.distance(i), i))

    # -- objects
    def relations(self, iid: int) -> list[tuple[str, int]]:
        """``(relation as read from iid, other node)`` pairs in the fixed order."""
        if self._relations is None:
            rel: dict[int, list[tuple[str, int]]] = {}
            for e in self.view.scene_graph.edges():
                rel.setdefault(e.subject, []).append((e.relation, e.object))
                if e.object == WALL_ID:
                    continue
                inv: str = inverse_relation(e.relation)
                if e.relation == "inside of":
                    inv = "contains"
                elif e.relation == "hang on":
                    inv = "carries"
                if inv != "none":
                    rel.setdefault(e.object, []).append((inv, e.subject))
            order = {r: k for k, r in enumerate(_RELATION_ORDER)}
            self._relations = {
                k: sorted(set(v), key=lambda p: (order.get(p[0], len(order)), p[1]))
                for k, v in rel.items()
            }
        return self._relations.get(iid, [])

    def name(self, iid: int) -> str:
        if iid == WALL_ID:
            return "wall"
        inst = self.by_id.get(iid)
        label = _words(inst.label) if inst is not None else "object"
        return f"{label}#{iid}"

    def category(self, iid: int) -> str:
        inst = self.by_id.get(iid)
        return _words(inst.label) if inst is not None else "object"

    def object_text(self, iid: int) -> str:
        if self.opt.categories_only:
            return self.category(iid)
        text = self.name(iid)
        if not self.opt.edges or self.opt.max_relations_per_object == 0:
            return text
        if self._described is not None:
            if iid in self._described:
                return text
            self._described.add(iid)
        groups: dict[str, list[str]] = {}
        for rel, other in self.relations(iid)[: self.opt.max_relations_per_object]:
            groups.setdefault(rel, []).append(self.name(other))
        if not groups:
            return text
        inner = "; ".join(f"{rel}: {', '.join(names)}" for rel, names in groups.items())
        return f"{text} ({inner})"

    def nearby(self, lm: Landmark, exclude: int | None) -> list[int]:
        """Ids of instances whose xy box lies within the radius of the landmark, nearest
        first (ties by id), ``exclude`` left out."""
        if self.ids.size == 0:
            return []
        p = np.array(lm.xy, dtype=np.float64)
        d = np.maximum(np.maximum(self.lo - p, p - self.hi), 0.0)
        gap = np.hypot(d[:, 0], d[:, 1])
        keep = gap <= self.opt.object_radius_m
        order = np.lexsort((self.ids, gap))
        return [int(self.ids[k]) for k in order if keep[k] and int(self.ids[k]) != exclude]

    # -- one landmark
    def describe(self, lm_id: int) -> str:
        graph = self.need_graph()
        if lm_id == AGENT_ID:
            raise CognavError(f"landmark {AGENT_ID} is the agent, not a landmark")
        lm = graph.node(lm_id)
        opt = self.opt
        parts = [f"Landmark {lm.id}"]
        budget = opt.max_objects_per_landmark
        faced = lm.target if lm.target is not None and lm.target in self.by_id else None
        if faced is not None and budget > 0:
            faces = self.object_text(faced)
            inst = self.by_id[faced]
            hanging, judged = inst.hanging(inst.label)
            if judged:  # judged only when the policy weighs it (policy.context_hanging)
                faces += (
                    f" [the surface goes on beneath it in {hanging} of {_count(judged, 'view')}]"
                )
            parts.append(f"Faces: {faces}")
            budget -= 1
        near = self.nearby(lm, faced)[:budget]
        if opt.categories_only:
            counts: dict[str, int] = {}
            for iid in near:
                cat = self.category(iid)
                counts[cat] = counts.get(cat, 0) + 1
            items = [c if n == 1 else f"{c} x{n}" for c, n in counts.items()]
        else:
            items = [self.object_text(i) for i in near]
        if items:
            parts.append(f"Nearby: {', '.join(items)}")
        if opt.room_type:
            parts.append(f"Room: {_words(lm.room_type) if lm.room_type else 'unknown'}")
        near_text = _yes_no(lm.is_frontier)
        if opt.frontier_opening and lm.is_frontier and lm.frontier_m > 0.0:
            near_text += f" (opening {_num(lm.frontier_m)}m)"
        if opt.frontier_unknown and lm.is_frontier and 0.0 < lm.unknown_m2 < math.inf:
            near_text += f" ({_num(lm.unknown_m2)} square metres unexplored beyond)"
        parts.append(f"Near unexplored area: {near_text}")
        if opt.spatial:
            parts.append(f"Location: {{{self.location(lm)}}}")
        if opt.history:
            parts.append(f"Explored: {_yes_no(lm.explored)}")
        if lm.id in self.scores:
            parts.append(f"Target score: {float(self.scores[lm.id]):.2f}")
        if self.current is not None and lm.id == self.current:
            parts.append("Current goal: yes")
        if self.glimpse is not None and lm.id == self.glimpse[0]:
            parts.append(f"Weak target detection nearby: score {self.glimpse[1]:.2f}")
        return " | ".join(parts)

    def location(self, lm: Landmark) -> str:
        graph = self.need_graph()
        direction = graph.direction_from_agent(lm.id, self.view.agent_pose.yaw)
        path = graph.path_from_agent(lm.id)
        dist = self.distance(lm.id)
        if not path or not math.isfinite(dist):
            return f"Direction: {direction}, Path: none, Distance: unreachable"
        nodes = [str(n) for n in path]
        m = self.opt.max_path_nodes
        if len(nodes) > m:
            nodes = [nodes[0], "…", *nodes[-(m - 2) :]]
        if self.opt.turn:
            turn = math.degrees(graph.turn_from_agent(lm.id, self.view.agent_pose.yaw))
            direction += f", Turn: {round(turn)}°"
        return f"Direction: {direction}, Path: {'→'.join(nodes)}, Distance: {_num(dist)}m"

    def landmark_block(self, ids: Sequence[int]) -> str:
        if self.graph is None or not ids:
            return "none known yet."
        order = self.by_distance(ids) if self.opt.spatial else sorted(set(ids))
        self._described = set()
        try:
            return "\n".join(self.describe(i) for i in order)
        finally:
            self._described = None

    # -- target evidence
    def evidence(self, target: str) -> str:
        t = target.strip()
        found = [i for i in self.by_id.values() if i.label_votes.get(t, 0.0) > 0.0]
        found.sort(key=lambda i: (-i.label_share(t), i.id))
        if not found or self.opt.max_evidence == 0:
            return f"No object labelled {_words(t)} has been detected yet."
        lines = [f"Detected objects that may be the {_words(t)}:"]
        for inst in found[: self.opt.max_evidence]:
            total = sum(inst.label_votes.values())
            votes = sorted(inst.label_votes.items(), key=lambda kv: (-kv[1], kv[0]))[:3]
            vote_text = ", ".join(f"{_words(k)} {round(100.0 * v / total)}%" for k, v in votes)
            sep = self.opt.view_separation_m
            views = int(inst.distinct_viewpoints(min_separation_m=sep).shape[0])
            bits = [
                f"- {self.name(inst.id)}: votes {vote_text}",
                f"{_count(inst.detection_count, 'detection')} from "
                f"{_count(views, 'distinct viewpoint')}",
                f"height {_num(float(inst.bbox_min[2]))}-{_num(float(inst.bbox_max[2]))}m",
            ]
            if self.opt.footprint_depth:
                bits.append(f"footprint {_num(inst.depth_m())}m deep")
            if inst.label_counts.get(t, 0):
                bits.append(f"best score {inst.best_score(t):.2f}")
            if inst.looks:  # recorded only when the policy weighs them (refute_looks)
                blank = inst.blank_looks(t, self.opt.blank_score)
                bits.append(
                    f"in view {_count(len(inst.looks), 'time')}, {blank} without a detection"
                )
            hanging, judged = inst.hanging(t)
            if judged:  # judged only when the policy weighs it (hanging_share)
                bits.append(
                    f"the surface goes on beneath it in {hanging} of {_count(judged, 'view')}"
                )
            if self.opt.spatial:
                pose = self.view.agent_pose
                c = inst.centroid
                away = math.hypot(float(c[0]) - pose.x, float(c[1]) - pose.y)
                bits.append(f"{_num(away)}m away")
            if self.graph is not None:
                facing = [lm.id for lm in self.graph.landmarks_for_instance(inst.id)]
                bits.append(f"landmarks facing it: {_id_list(facing) if facing else 'none'}")
            lines.append("; ".join(bits))
        return "\n".join(lines)


def describe_landmark(view: MapView, landmark_id: int, options: PromptOptions | None = None) -> str:
    """The one-line landmark-centred text of one landmark (see the module docstring).

    Raises:
        CognavError: the view has no landmark graph, ``landmark_id`` is the agent, or
            (:class:`~cognav.mapping.landmarks.UnknownLandmarkError`) not in the graph.
    """
    return _Renderer(view, options if options is not None else PromptOptions()).describe(
        int(landmark_id)
    )


# --------------------------------------------------------------------------- schemas and tokens

Message = dict[str, str]


def STATE_SCHEMA(enabled: Iterable[str]) -> dict[str, Any]:
    """JSON schema of the state-transition answer: ``{"state": one of the enabled codes,
    "reason": text}``."""
    codes = list(enabled_states(enabled))
    return {
        "title": "cognitive_state",
        "type": "object",
        "properties": {
            "state": {"type": "string", "enum": codes},
            "reason": {"type": "string", "maxLength": 160},
        },
        "required": ["state", "reason"],
    }


def LANDMARK_SCHEMA(candidates: Iterable[int]) -> dict[str, Any]:
    """JSON schema of the landmark-selection answer: ``{"landmark": one of the candidate
    ids (integer, ascending in the enum), "reason": text}``.

    Raises:
        CognavError: no candidates.
    """
    ids = _candidate_ids(candidates)
    return {
        "title": "landmark_choice",
        "type": "object",
        "properties": {
            "landmark": {"type": "integer", "enum": ids},
            "reason": {"type": "string", "maxLength": 160},
        },
        "required": ["landmark", "reason"],
    }


def _ids(values: Iterable[int], what: str) -> list[int]:
    """Unique landmark ids, ascending.

    Raises:
        CognavError: a value that is not an integer id; the message names ``what``.
    """
    ids: set[int] = set()
    for c in values:
        if isinstance(c, bool) or not isinstance(c, int | np.integer):
            raise CognavError(f"{what}: {c!r} is not a landmark id")
        ids.add(int(c))
    return sorted(ids)


def _candidate_ids(candidates: Iterable[int]) -> list[int]:
    ids = _ids(candidates, "landmark candidates")
    if not ids:
        raise CognavError("landmark candidates: the candidate set is empty")
    return ids


def estimate_tokens(messages: Sequence[Mapping[str, str]]) -> int:
    """A rough token count of chat messages: about four characters per token of content,
    plus four tokens of framing per message."""
    return sum(4 + math.ceil(len(str(m.get("content", ""))) / 4) for m in messages)


# --------------------------------------------------------------------------- templates

#: Template kind -> file name.
TEMPLATE_FILES: Mapping[str, str] = {
    "system": "system.txt",
    "state": "state_transition.txt",
    "landmark": "landmark_selection.txt",
}
#: Template kind -> (required placeholders, optional placeholders).
_PLACEHOLDERS: Mapping[str, tuple[frozenset[str], frozenset[str]]] = {
    "system": (frozenset(), frozenset({"legend", "target"})),
    "state": (
        frozenset({"target", "states", "landmarks"}),
        frozenset({"step", "current_state", "evidence", "history", "answer_format"}),
    ),
    "landmark": (
        frozenset({"target", "state", "choices", "landmarks"}),
        frozenset(
            {"step", "state_definition", "candidate_set", "evidence", "history", "answer_format"}
        ),
    ),
}
_BLANK_RUNS = re.compile(r"\n{3,}")


@dataclass(frozen=True)
class _Template:
    kind: str
    path: str
    text: str

    def render(self, values: Mapping[str, str]) -> str:
        out = self.text.format_map(values)
        lines = [line.rstrip() for line in out.splitlines()]
        return _BLANK_RUNS.sub("\n\n", "\n".join(lines)).strip()


def _check_template(kind: str, text: str, path: str) -> _Template:
    required, optional = _PLACEHOLDERS[kind]
    found: set[str] = set()
    try:
        parsed = list(string.Formatter().parse(text))
    except ValueError as e:
        raise InputFileError(
            path, f"bad placeholder syntax ({e}); write literal braces as {{{{ and }}}}"
        ) from None
    for _literal, field, spec, conv in parsed:
        if field is None:
            continue
        if field not in required | optional:
            allowed = ", ".join("{" + n + "}" for n in sorted(required | optional))
            raise InputFileError(
                path,
                f"unknown placeholder {{{field}}}; this template may use {allowed} "
                "(write literal braces as {{ and }})",
            )
        if spec or conv:
            raise InputFileError(path, f"placeholder {{{field}}}: no format spec or conversion")
        found.add(field)
    missing = sorted(required - found)
    if missing:
        raise InputFileError(
            path, f"missing placeholder(s) {', '.join('{' + m + '}' for m in missing)}"
        )
    return _Template(kind, path, text)


@functools.cache
def _default_template(kind: str) -> _Template:
    res = resources.files("cognav.reasoning").joinpath("templates", TEMPLATE_FILES[kind])
    try:
        text = res.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:  # a broken installation
        raise InputFileError(str(res), f"cannot read the packaged template ({e})") from None
    return _check_template(kind, text, str(res))


def _read_template(kind: str, directory: Path) -> _Template:
    path = directory / TEMPLATE_FILES[kind]
    if not path.is_file():
        names = ", ".join(TEMPLATE_FILES.values())
        raise InputFileError(path, f"no such template file (a template directory holds {names})")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputFileError(path, "not UTF-8 text") from None
    except OSError as e:
        raise InputFileError(path, f"cannot read ({e.strerror or e})") from None
    return _check_template(kind, text, str(path))


def export_templates(directory: str | os.PathLike[str], overwrite: bool = False) -> list[Path]:
    """Write the packaged templates into ``directory`` (created if needed) to be edited and
    passed as ``PromptBuilder(template_dir=directory)``. Returns the written paths.

    Raises:
        InputFileError: a file exists and ``overwrite`` is false, or it cannot be written.
    """
    d = Path(directory)
    out: list[Path] = []
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputFileError(d, f"cannot create the directory ({e.strerror or e})") from None
    for kind, name in TEMPLATE_FILES.items():
        path = d / name
        if path.exists() and not overwrite:
            raise InputFileError(path, "exists already (pass overwrite=True to replace it)")
        try:
            path.write_text(_default_template(kind).text, encoding="utf-8")
        except OSError as e:
            raise InputFileError(path, f"cannot write ({e.strerror or e})") from None
        out.append(path)
    return out


# --------------------------------------------------------------------------- the builder


class PromptBuilder:
    """Builds the state-transition and landmark-selection chat messages.

    ``options``: which components are on (:class:`PromptOptions`). ``template_dir``: a
    directory holding all three template files (:data:`TEMPLATE_FILES`) to use instead of
    the packaged ones; they are read and checked once, here.

    Raises:
        InputFileError: a template file is missing, unreadable, or has a bad placeholder.
    """

    def __init__(
        self,
        options: PromptOptions | None = None,
        template_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        self.options = options if options is not None else PromptOptions()
        self.template_dir = Path(template_dir) if template_dir is not None else None
        if self.template_dir is None:
            self._templates = {k: _default_template(k) for k in TEMPLATE_FILES}
        else:
            if not self.template_dir.is_dir():
                raise InputFileError(self.template_dir, "no such template directory")
            self._templates = {k: _read_template(k, self.template_dir) for k in TEMPLATE_FILES}
        self._system = self._templates["system"]

    @property
    def template_paths(self) -> dict[str, str]:
        """Template kind -> the file it was read from."""
        return {k: t.path for k, t in self._templates.items()}

    # -- shared parts
    def legend(self, scores: bool = False, current: bool = False, glimpse: bool = False) -> str:
        """What the fields of a landmark line mean, for the enabled components (``scores``:
        the landmark lines carry the evidence engine's ``Target score``; ``current``: one
        line is marked ``Current goal``; ``glimpse``: one line carries ``Weak target detection
        nearby``)."""
        opt = self.options
        near = f"- Nearby: other objects within {_num(opt.object_radius_m)}m"
        if opt.categories_only:
            near += " (categories only)"
        elif opt.edges:
            near += "; spatial relations in parentheses, at first mention"
        lines = ["Landmark fields:", "- Faces: the object the landmark looks at", near]
        if opt.room_type:
            lines.append("- Room: room type")
        lines.append("- Near unexplored area: unexplored space is close by")
        if opt.spatial:
            lines.append(
                "- Location: direction from the robot's heading, landmark path from the robot, "
                "path length"
            )
        if opt.history:
            lines.append("- Explored: the robot has been there")
        if scores:
            lines.append(
                "- Target score: how likely the target lies there or beyond, from the room "
                "type's commonsense likelihood and the related objects nearby (higher is "
                "more likely; the path length is not included)"
            )
        if current:
            lines.append(
                "- Current goal: the robot is on its way there (keeping a goal until it is "
                "reached saves walking back and forth)"
            )
        if glimpse:
            lines.append(
                "- Weak target detection nearby: the target may have been seen near there, "
                "too faintly to map it (a closer look may confirm it)"
            )
        return "\n".join(lines)

    def _messages(
        self,
        user: _Template,
        values: dict[str, str],
        scores: bool = False,
        current: bool = False,
        glimpse: bool = False,
    ) -> list[Message]:
        legend = self.legend(scores, current, glimpse)
        system = self._system.render({"legend": legend, "target": values["target"]})
        return [
            {"role": "system", "content": system},
            {"role": "user", "content": user.render(values)},
        ]

    def _history(self, history: Sequence[str]) -> str:
        opt = self.options
        if not opt.history:
            return ""
        entries = [_one_line(h) for h in history if str(h).strip()]
        entries = entries[-opt.max_history :] if opt.max_history else []
        if not entries:
            return "Recent decisions: none yet."
        return "Recent decisions (oldest first):\n" + "\n".join(f"- {h}" for h in entries)

    def shortlist(self, view: MapView, candidates: Iterable[int]) -> list[int]:
        """The candidates the landmark prompt offers: unique, nearest first (ties by id),
        at most ``max_landmarks``. Build the answer schema from these when the candidate set
        may be larger than that (:meth:`landmark_query` does).

        Raises:
            CognavError: no landmark graph, no candidates, or an id not in the graph.
        """
        ids = _candidate_ids(candidates)
        r = _Renderer(view, self.options)
        graph = r.need_graph()
        for i in ids:
            graph.node(i)  # raises UnknownLandmarkError
            if i == AGENT_ID:
                raise CognavError(f"landmark candidates: {AGENT_ID} is the agent")
        return r.by_distance(ids)[: self.options.max_landmarks]

    def context_landmarks(
        self, view: MapView, candidates_by_state: Mapping[str, Sequence[int]]
    ) -> list[int]:
        """The landmarks the state prompt describes: the candidates of the given states,
        nearest first, then the nearest other reachable landmarks, ``max_landmarks`` in all."""
        graph = view.landmarks
        if graph is None:
            return []
        r = _Renderer(view, self.options)
        cands: set[int] = set()
        for state, ids in candidates_by_state.items():
            for i in _ids(ids, f"candidates of {state}"):
                graph.node(i)  # raises UnknownLandmarkError
                cands.add(i)
        cands.discard(AGENT_ID)
        first = r.by_distance(cands)
        rest = [
            i
            for i in r.by_distance(lm.id for lm in graph.landmarks())
            if i not in cands and math.isfinite(r.distance(i))
        ]
        return (first + rest)[: self.options.max_landmarks]

    # -- the state-transition query
    def state_prompt(
        self,
        view: MapView,
        target: str,
        current_state: str | None,
        history: Sequence[str],
        candidates_by_state: Mapping[str, Sequence[int]],
        *,
        enabled: Iterable[str] | None = None,
    ) -> list[Message]:
        """Chat messages asking for the next cognitive state.

        ``candidates_by_state``: state code -> the landmark ids of its candidate set now.
        ``enabled``: the states the LLM may choose (default: the keys of
        ``candidates_by_state``); only these appear in the prompt, each with its definition
        and candidate count. Pair the answer with ``STATE_SCHEMA(enabled)``.

        Raises:
            CognavError: an unknown state, a candidate id not in the graph.
        """
        states = enabled_states(candidates_by_state.keys() if enabled is None else enabled)
        by_state: dict[StateName, list[int]] = {s: [] for s in states}
        for key, ids in candidates_by_state.items():
            code = as_state(key)
            if code in by_state:
                by_state[code] = _ids(ids, f"candidates of {code}")
        lines = []
        for s in states:
            ids = by_state[s]
            have = f"{len(ids)} ({_id_list(ids)})" if ids else "none"
            lines.append(f"- {s} ({STATE_NAMES[s]}): {STATE_DEFINITIONS[s]} Candidates: {have}.")
        r = _Renderer(view, self.options)
        shown = self.context_landmarks(view, {s: by_state[s] for s in states})
        cur = "none yet" if current_state is None else as_state(current_state)
        cur_text = cur if cur == "none yet" else f"{cur} ({STATE_NAMES[cur]})"
        answer = (
            'Answer with a JSON object: {"state": "<one of '
            + ", ".join(states)
            + '>", "reason": "<one short sentence>"}'
        )
        values = {
            "target": _words(target),
            "step": str(int(view.step)),
            "current_state": cur_text,
            "states": "\n".join(lines),
            "evidence": r.evidence(target),
            "landmarks": r.landmark_block(shown),
            "history": self._history(history),
            "answer_format": answer,
        }
        return self._messages(self._templates["state"], values)

    def state_query(
        self,
        view: MapView,
        target: str,
        current_state: str | None,
        history: Sequence[str],
        candidates_by_state: Mapping[str, Sequence[int]],
        *,
        enabled: Iterable[str] | None = None,
    ) -> tuple[list[Message], dict[str, Any]]:
        """:meth:`state_prompt` and its matching :func:`STATE_SCHEMA`."""
        states = enabled_states(candidates_by_state.keys() if enabled is None else enabled)
        msgs = self.state_prompt(
            view, target, current_state, history, candidates_by_state, enabled=states
        )
        return msgs, STATE_SCHEMA(states)

    # -- the landmark-selection query
    def landmark_prompt(
        self,
        view: MapView,
        target: str,
        state: str,
        candidates: Sequence[int],
        history: Sequence[str],
        scores: Mapping[int, float] | None = None,
        current: int | None = None,
        glimpse: tuple[int, float] | None = None,
    ) -> list[Message]:
        """Chat messages asking to choose one landmark of :meth:`shortlist` ``(candidates)``
        (all of them when there are at most ``max_landmarks``) for ``state``. Pair the answer
        with ``LANDMARK_SCHEMA(candidates)`` (or :meth:`landmark_query`). ``scores``: landmark
        id -> the evidence engine's search score (:class:`~cognav.reasoning.policy.
        SearchConfig`), shown on each landmark line as ``Target score`` (None or empty: the
        prompt is the one without scores, word for word). ``current``: the landmark at the
        robot's current search goal (``policy.search.commit``), marked ``Current goal: yes``
        when offered (None: no mark, the prompt word for word as without it). ``glimpse``:
        (landmark id, score) of the landmark nearest a weak detection of the target
        (``policy.search.glimpse``), marked ``Weak target detection nearby`` when offered.

        Raises:
            CognavError: an unknown state, no landmark graph, no candidates, an id not in the
                graph.
        """
        code = as_state(state)
        offered = self.shortlist(view, candidates)
        r = _Renderer(view, self.options)
        r.scores = dict(scores or {})
        r.current = current if current in offered else None
        r.glimpse = glimpse if glimpse is not None and glimpse[0] in offered else None
        choices = ", ".join(str(i) for i in sorted(offered))
        answer = (
            'Answer with a JSON object: {"landmark": <one of '
            + choices
            + '>, "reason": "<one short sentence>"}'
        )
        values = {
            "target": _words(target),
            "step": str(int(view.step)),
            "state": f"{code} ({STATE_NAMES[code]})",
            "state_definition": STATE_DEFINITIONS[code],
            "candidate_set": STATE_CANDIDATES[code],
            "landmarks": r.landmark_block(offered),
            "evidence": r.evidence(target),
            "history": self._history(history),
            "choices": choices,
            "answer_format": answer,
        }
        return self._messages(
            self._templates["landmark"],
            values,
            bool(r.scores),
            r.current is not None,
            r.glimpse is not None,
        )

    def landmark_query(
        self,
        view: MapView,
        target: str,
        state: str,
        candidates: Sequence[int],
        history: Sequence[str],
        scores: Mapping[int, float] | None = None,
        current: int | None = None,
        glimpse: tuple[int, float] | None = None,
    ) -> tuple[list[Message], dict[str, Any], list[int]]:
        """:meth:`landmark_prompt`, its :func:`LANDMARK_SCHEMA` and the offered ids (the
        shortlist, ascending), consistent even when the candidates exceed ``max_landmarks``.
        With ``scores``, the shortlist keeps the best-scored candidates (ties: nearest first)
        rather than the nearest. ``current`` (the landmark at the current search goal) is
        always offered when it is a candidate, and so is ``glimpse``'s landmark."""
        if scores:
            ids = _candidate_ids(candidates)
            if len(set(ids)) > self.options.max_landmarks:
                r = _Renderer(view, self.options)
                ids = sorted(
                    set(ids), key=lambda i: (-float(scores.get(i, 0.0)), r.distance(i), i)
                )[: self.options.max_landmarks]
            offered = sorted(self.shortlist(view, ids))
        else:
            offered = sorted(self.shortlist(view, candidates))
        pool = set(candidates)
        for must in (current, None if glimpse is None else glimpse[0]):
            if must is not None and must not in offered and must in pool:
                offered = sorted([*offered[: max(self.options.max_landmarks - 1, 0)], must])
        msgs = self.landmark_prompt(
            view, target, state, offered, history, scores=scores, current=current, glimpse=glimpse
        )
        return msgs, LANDMARK_SCHEMA(offered), offered
