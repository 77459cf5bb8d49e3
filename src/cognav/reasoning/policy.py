"""The cognitive policy: five cognitive states, their candidate landmarks, two engines.

States (paper Sec. 3.3 and supplement "State-related landmarks"):

* **BS** Broad Search — candidates :math:`L_{frontier}`: landmarks with the frontier flag δ.
* **CS** Contextual Search — :math:`L_{relevant}`: landmarks whose target is an object
  related to the goal category, or whose room type γ is a room likely to hold it.
* **OT** Observe Target — :math:`L_{target}`: landmarks whose target is an instance
  labelled with the goal category.
* **CV** Candidate Verification — :math:`L_{verify}`: the OT landmarks not yet explored (ε
  false): other views of the candidate.
* **TC** Target Confirmation — the candidate is confirmed; the agent approaches it directly
  and stops on arrival.

A decision is taken every ``decide_every`` steps and on arrival at the current goal. Two
transition engines sit behind :class:`CognitivePolicy`:

* ``evidence`` (the embedded default): transitions from map evidence — label-vote share,
  distinct viewpoints, detection count — and landmarks ranked by distance and commonsense
  relatedness scores;
* ``llm`` (the paper): the generative LLM picks the next state from the state prompt, then a
  landmark among that state's candidates. Any answer that is not valid, names a state or
  landmark that does not exist, or a client error, falls back (logged) to the evidence
  engine's choice: an episode never dies of its LLM.

Any subset of states that includes BS can be enabled (the paper's state ablation). The
stopping state is TC when enabled, else OT (approach the first candidate and stop).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, Protocol

from pydantic import Field, field_validator

from cognav.core.config import Config
from cognav.core.errors import CognavError
from cognav.core.types import Pose
from cognav.mapping.instances import MapInstance
from cognav.mapping.landmarks import Landmark, LandmarkGraph
from cognav.reasoning.prompts import STATES, MapView, StateName, as_state
from cognav.scenes.categories import ALL_CATEGORIES, ROOM_TYPES

log = logging.getLogger(__name__)

State = StateName
Engine = Literal["evidence", "llm"]


class Relatedness(Protocol):
    """Commonsense scores (see :mod:`cognav.reasoning.commonsense`): higher = more related."""

    def relatedness(self, obj: str, target: str) -> float: ...

    def room_likelihoods(self, target: str, rooms: Sequence[str]) -> dict[str, float]: ...


class PolicyConfig(Config):
    """Policy settings.

    ``enabled_states``: any subset containing BS. ``decide_every``: K, steps between
    decisions (also on arrival). Evidence thresholds: a target-labelled instance is a
    *candidate* when its vote share for the target is >= ``candidate_share``; it is
    *confirmed* with share >= ``confirm_share``, >= ``confirm_detections`` detections and
    (when CV is enabled) >= ``confirm_views`` distinct viewpoints; in CV it is *refuted*
    when its share falls below ``refute_share`` or no unexplored view is left unconfirmed.
    ``relevant_top_k``: how many categories count as related to the target (by the scorer);
    ``room_min_probability``: a room type counts as likely for the target at or above it.
    ``done_radius``: landmarks within this distance (m) of a goal point the agent reached or
    gave up on (:meth:`CognitivePolicy.goal_done`) are no longer BS, CS, OT or CV candidates.
    """

    _section: ClassVar[str] = "policy"

    enabled_states: tuple[State, ...] = STATES
    engine: Engine = "evidence"
    decide_every: int = Field(default=10, ge=1)
    candidate_share: float = Field(default=0.5, ge=0.0, le=1.0)
    confirm_share: float = Field(default=0.6, ge=0.0, le=1.0)
    confirm_detections: int = 4
    confirm_views: int = 2
    refute_share: float = Field(default=0.4, ge=0.0, le=1.0)
    verify_radius: float = 2.0
    relevant_top_k: int = 6
    room_min_probability: float = 0.25
    distance_weight: float = 0.15
    done_radius: float = Field(default=0.75, ge=0.0, allow_inf_nan=False)

    @field_validator("enabled_states", mode="before")
    @classmethod
    def _upper(cls, v: Any) -> Any:
        if isinstance(v, str):
            v = [x for x in v.split(",") if x.strip()]
        if isinstance(v, list | tuple):
            return tuple(str(x).strip().upper() if isinstance(x, str) else x for x in v)
        return v

    @field_validator("enabled_states")
    @classmethod
    def _bs_needed(cls, v: tuple[State, ...]) -> tuple[State, ...]:
        if "BS" not in v:
            raise ValueError("Broad Search (BS) is always needed")
        return v

    @property
    def stop_state(self) -> State:
        return "TC" if "TC" in self.enabled_states else "OT"


@dataclass(frozen=True)
class Decision:
    """One decision: the state, the chosen landmark (id in the graph of that step, or None),
    the world goal handed to the planner, and the instance approached in OT/CV/TC.
    ``goal_is_instance``: plan to the instance's cells rather than a point. ``fallback``:
    the engine's answer was unusable and the evidence engine decided; ``exchanges`` holds
    the prompts and answers."""

    step: int
    state: State
    landmark: int | None
    goal_xy: tuple[float, float] | None
    instance: int | None
    goal_is_instance: bool
    reason: str
    engine: str
    fallback: bool = False
    candidates: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    exchanges: tuple[Mapping[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "state": self.state,
            "landmark": self.landmark,
            "goal_xy": list(self.goal_xy) if self.goal_xy else None,
            "instance": self.instance,
            "goal_is_instance": self.goal_is_instance,
            "reason": self.reason,
            "engine": self.engine,
            "fallback": self.fallback,
            "candidates": {k: list(v) for k, v in self.candidates.items()},
            "exchanges": [dict(e) for e in self.exchanges],
        }


@dataclass
class EpisodeMemory:
    """What the policy remembers within an episode (reset per episode)."""

    state: State = "BS"
    refuted: set[int] = field(default_factory=set)
    approached: set[int] = field(default_factory=set)
    history: list[str] = field(default_factory=list)
    relevant: tuple[str, ...] | None = None
    likely_rooms: tuple[str, ...] | None = None
    #: Goal points (world x, y m) the agent reached or gave up on.
    done: list[tuple[float, float]] = field(default_factory=list)
    #: The instance under Candidate Verification (kept until confirmed or refuted).
    verifying: int | None = None


def _share(inst: MapInstance, target: str) -> float:
    return float(inst.label_share(target))


def _views(inst: MapInstance) -> int:
    return len(inst.distinct_viewpoints())


class Candidates:
    """The candidate landmark sets of one decision (ids in ``graph``). BS, CS, OT and CV
    leave out landmarks within ``done_radius`` m of the goals in ``memory.done``; TC keeps
    every landmark facing the candidate."""

    def __init__(
        self,
        graph: LandmarkGraph | None,
        target: str,
        instances: Sequence[MapInstance],
        memory: EpisodeMemory,
        candidate: MapInstance | None,
        done_radius: float = 0.0,
    ) -> None:
        self.graph = graph
        self.by_state: dict[str, list[Landmark]] = {s: [] for s in STATES}
        if graph is None:
            return
        everything = graph.landmarks()
        lms = [lm for lm in everything if math.isfinite(graph.distance_from_agent(lm.id))]
        if not lms:  # the agent node is cut off from the graph: judge by straight lines
            lms = everything
        by_id = {i.id: i for i in instances}
        relevant = set(memory.relevant or ())
        rooms = set(memory.likely_rooms or ())
        done = memory.done if done_radius > 0 else []

        def fresh(lm: Landmark) -> bool:
            return all(math.hypot(lm.xy[0] - x, lm.xy[1] - y) > done_radius for x, y in done)

        self.by_state["BS"] = [lm for lm in lms if lm.is_frontier and fresh(lm)]
        self.by_state["CS"] = [
            lm
            for lm in lms
            if (
                (lm.target in by_id and by_id[lm.target].label in relevant)
                or (lm.room_type in rooms and (lm.is_frontier or not lm.explored))
            )
            and fresh(lm)
        ]
        if candidate is not None:
            facing = [lm for lm in lms if lm.target == candidate.id]
            self.by_state["OT"] = [lm for lm in facing if fresh(lm)]
            self.by_state["CV"] = [lm for lm in facing if not lm.explored and fresh(lm)]
            self.by_state["TC"] = facing

    def ids(self) -> dict[str, tuple[int, ...]]:
        return {s: tuple(lm.id for lm in v) for s, v in self.by_state.items()}


def _distances(graph: LandmarkGraph, pose: Pose) -> dict[int, float]:
    """Landmark id -> metres from the agent along the graph, or (when the graph does not
    reach a landmark) the straight-line distance plus a 5 m penalty."""
    along = graph.distances_from_agent()
    out: dict[int, float] = {}
    for lm in graph.landmarks():
        d = along.get(lm.id, math.inf)
        out[lm.id] = (
            d if math.isfinite(d) else math.hypot(lm.xy[0] - pose.x, lm.xy[1] - pose.y) + 5.0
        )
    return out


class EvidenceEngine:
    """Deterministic transitions from map evidence; landmarks ranked by scores."""

    def __init__(self, config: PolicyConfig, scorer: Relatedness | None) -> None:
        self.config = config
        self.scorer = scorer

    # ------------------------------------------------------------ knowledge
    def prepare(self, target: str, memory: EpisodeMemory) -> None:
        """Fill the per-episode relevant categories and likely rooms (cached scores)."""
        if memory.relevant is not None:
            return
        if self.scorer is None:
            memory.relevant, memory.likely_rooms = (), ()
            return
        others = [c for c in ALL_CATEGORIES if c != target]
        scored = sorted(others, key=lambda c: (-self.scorer.relatedness(c, target), c))  # type: ignore[union-attr]
        memory.relevant = tuple(scored[: self.config.relevant_top_k])
        probs = self.scorer.room_likelihoods(target, ROOM_TYPES)
        best = max(probs, key=lambda r: (probs[r], r)) if probs else None
        memory.likely_rooms = tuple(
            sorted(
                r for r, p in probs.items() if p >= self.config.room_min_probability or r == best
            )
        )

    def candidate(
        self, instances: Sequence[MapInstance], target: str, memory: EpisodeMemory
    ) -> MapInstance | None:
        """The instance under verification while it is neither refuted nor merged away
        (whatever its share now: :meth:`next_state` refutes it), else the best unrefuted
        target-labelled instance (share x log(1 + detections))."""
        if memory.verifying is not None and memory.verifying not in memory.refuted:
            for inst in instances:
                if inst.id == memory.verifying:
                    return inst
        best: tuple[float, int, MapInstance] | None = None
        for inst in instances:
            if inst.id in memory.refuted or inst.label != target:
                continue
            share = _share(inst, target)
            if share < self.config.candidate_share:
                continue
            key = (share * math.log1p(inst.detection_count), -inst.id, inst)
            if best is None or key[:2] > best[:2]:
                best = key
        return None if best is None else best[2]

    def confirmed(self, inst: MapInstance, target: str) -> bool:
        cfg = self.config
        ok = (
            _share(inst, target) >= cfg.confirm_share
            and inst.detection_count >= cfg.confirm_detections
        )
        if "CV" in cfg.enabled_states:
            ok = ok and _views(inst) >= cfg.confirm_views
        return ok

    # ----------------------------------------------------------- transition
    def next_state(
        self,
        view: MapView,
        target: str,
        memory: EpisodeMemory,
        candidate: MapInstance | None,
        cands: Candidates,
    ) -> tuple[State, str]:
        """The next state and a one-line reason."""
        cfg = self.config
        enabled = cfg.enabled_states
        if candidate is not None:
            share = _share(candidate, target)
            near = self._near(view.agent_pose, candidate)
            if self.confirmed(candidate, target):
                return cfg.stop_state, (
                    f"{target}#{candidate.id} confirmed: share {share:.2f}, "
                    f"{candidate.detection_count} detections, {_views(candidate)} views"
                )
            if "CV" in enabled and (near or memory.state == "CV"):
                if memory.state == "CV" and share < cfg.refute_share:
                    memory.refuted.add(candidate.id)
                    return self._search_state(
                        cands
                    ), f"{target}#{candidate.id} refuted: share {share:.2f}"
                if cands.by_state["CV"]:
                    return (
                        "CV",
                        f"verify {target}#{candidate.id} from another view (share {share:.2f})",
                    )
                memory.refuted.add(candidate.id)
                return self._search_state(cands), (
                    f"{target}#{candidate.id} not confirmed and no unexplored view left"
                )
            if near and "CV" not in enabled and cfg.stop_state == "TC":
                memory.refuted.add(candidate.id)
                return self._search_state(cands), f"{target}#{candidate.id} not confirmed up close"
            if "OT" in enabled:
                return "OT", f"approach candidate {target}#{candidate.id} (share {share:.2f})"
        return self._search_state(cands), (
            "related objects or rooms in view"
            if cands.by_state["CS"] and "CS" in enabled
            else "no sign of the target yet"
        )

    def _search_state(self, cands: Candidates) -> State:
        if "CS" in self.config.enabled_states and cands.by_state["CS"]:
            return "CS"
        return "BS"

    def _near(self, pose: Pose, inst: MapInstance) -> bool:
        cx, cy = float(inst.centroid[0]), float(inst.centroid[1])
        return math.hypot(cx - pose.x, cy - pose.y) <= self.config.verify_radius

    # ------------------------------------------------------------ landmarks
    def rank(
        self,
        state: State,
        cands: Candidates,
        view: MapView,
        target: str,
        candidate: MapInstance | None,
        memory: EpisodeMemory,
    ) -> list[Landmark]:
        """The state's candidate landmarks, best first."""
        graph = cands.graph
        pool = cands.by_state[state]
        if graph is None or not pool:
            return []
        dist = _distances(graph, view.agent_pose)
        w = self.config.distance_weight
        if state == "BS":
            return sorted(pool, key=lambda lm: (lm.explored, dist.get(lm.id, math.inf), lm.id))
        if state == "CS":
            by_id = {i.id: i for i in view.instances()}
            rooms = set(memory.likely_rooms or ())

            def score(lm: Landmark) -> float:
                s = 0.0
                if lm.target in by_id and self.scorer is not None:
                    s += self.scorer.relatedness(by_id[lm.target].label, target)
                if lm.room_type in rooms:
                    s += 1.0
                if lm.explored:
                    s -= 2.0
                return s - w * dist.get(lm.id, math.inf)

            return sorted(pool, key=lambda lm: (-score(lm), lm.id))
        if state == "CV" and candidate is not None:
            seen = candidate.viewpoints
            cx, cy = float(candidate.centroid[0]), float(candidate.centroid[1])

            def novelty(lm: Landmark) -> float:
                ang = math.atan2(lm.xy[1] - cy, lm.xy[0] - cx)
                if len(seen) == 0:
                    return math.pi
                diffs = [
                    abs(
                        math.remainder(
                            ang - math.atan2(float(v[1]) - cy, float(v[0]) - cx), 2 * math.pi
                        )
                    )
                    for v in seen
                ]
                return min(diffs)

            return sorted(
                pool, key=lambda lm: (-novelty(lm) + w * dist.get(lm.id, math.inf), lm.id)
            )
        # OT / TC: nearest to the instance, then to the agent
        return sorted(
            pool,
            key=lambda lm: (
                lm.target_dist if lm.target_dist is not None else math.inf,
                dist.get(lm.id, math.inf),
                lm.id,
            ),
        )


class CognitivePolicy:
    """Decides the cognitive state and the next goal (see the module docstring).

    ``client`` and ``prompts`` are needed by the ``llm`` engine only; ``scorer`` gives the
    commonsense relatedness used by CS candidates and landmark ranking (None: CS has only
    room-type evidence and is mostly skipped).
    """

    def __init__(
        self,
        config: PolicyConfig | None = None,
        scorer: Relatedness | None = None,
        client: Any = None,
        prompts: Any = None,
    ) -> None:
        self.config = config or PolicyConfig()
        self.evidence = EvidenceEngine(self.config, scorer)
        self.client = client
        self.prompts = prompts
        if self.config.engine == "llm" and (client is None or prompts is None):
            raise CognavError("policy.engine 'llm' needs an LLM client and a PromptBuilder")
        self.memory = EpisodeMemory()

    def reset(self) -> None:
        self.memory = EpisodeMemory()

    def goal_done(self, decision: Decision) -> None:
        """Note that the agent reached ``decision``'s goal point or gave up on it: landmarks
        near it are no longer BS, CS, OT or CV candidates (instance goals are not noted)."""
        if decision.goal_xy is not None and not decision.goal_is_instance:
            self.memory.done.append((float(decision.goal_xy[0]), float(decision.goal_xy[1])))

    @property
    def state(self) -> State:
        return self.memory.state

    def decide(self, view: MapView, target: str, step: int) -> Decision:
        """Take one decision from the current map."""
        mem = self.memory
        self.evidence.prepare(target, mem)
        instances = view.instances()
        radius = self.config.done_radius
        candidate = self.evidence.candidate(instances, target, mem)
        cands = Candidates(view.landmarks, target, instances, mem, candidate, radius)
        state, reason = self.evidence.next_state(view, target, mem, candidate, cands)
        # a refutation inside next_state may change the candidate
        if candidate is not None and candidate.id in mem.refuted:
            mem.verifying = None
            candidate = self.evidence.candidate(instances, target, mem)
            cands = Candidates(view.landmarks, target, instances, mem, candidate, radius)
        ranked = self.evidence.rank(state, cands, view, target, candidate, mem)
        decision = self._evidence_decision(step, state, ranked, candidate, cands, reason, view)
        if self.config.engine == "llm":
            decision = self._llm_decision(step, view, target, candidate, cands, decision)
        mem.state = decision.state
        mem.verifying = decision.instance if decision.state == "CV" else None
        if decision.instance is not None:
            mem.approached.add(decision.instance)
        where = (
            f"landmark {decision.landmark}"
            if decision.landmark is not None
            else (f"{target}#{decision.instance}" if decision.goal_is_instance else "no goal")
        )
        mem.history.append(f"step {step}: {decision.state} -> {where}")
        return decision

    def _evidence_decision(
        self,
        step: int,
        state: State,
        ranked: list[Landmark],
        candidate: MapInstance | None,
        cands: Candidates,
        reason: str,
        view: MapView,
        engine: str = "evidence",
    ) -> Decision:
        inst_id = candidate.id if candidate is not None and state in ("OT", "CV", "TC") else None
        if state == "TC" or (state == "OT" and self.config.stop_state == "OT" and candidate):
            # approach the instance itself; the agent stops on arrival
            assert candidate is not None
            lm = ranked[0] if ranked else None
            return Decision(
                step,
                state,
                lm.id if lm else None,
                (float(candidate.centroid[0]), float(candidate.centroid[1])),
                candidate.id,
                True,
                reason,
                engine,
                candidates=cands.ids(),
            )
        if ranked:
            lm = ranked[0]
            return Decision(
                step, state, lm.id, lm.xy, inst_id, False, reason, engine, candidates=cands.ids()
            )
        if state in ("OT", "CV") and candidate is not None:
            return Decision(
                step,
                state,
                None,
                (float(candidate.centroid[0]), float(candidate.centroid[1])),
                candidate.id,
                True,
                reason + " (no landmark: go to the instance)",
                engine,
                candidates=cands.ids(),
            )
        return Decision(
            step,
            "BS",
            None,
            None,
            None,
            False,
            reason + " (no candidate landmark)",
            engine,
            candidates=cands.ids(),
        )

    # ------------------------------------------------------------------ llm
    def _llm_decision(
        self,
        step: int,
        view: MapView,
        target: str,
        candidate: MapInstance | None,
        cands: Candidates,
        fallback: Decision,
    ) -> Decision:
        from cognav.reasoning.llm.jsonparse import coerce_choice

        enabled = [s for s in STATES if s in self.config.enabled_states]
        ids = cands.ids()
        exchanges: list[dict[str, Any]] = []
        mem = self.memory
        try:
            msgs, schema = self.prompts.state_query(
                view, target, mem.state, list(mem.history), ids, enabled=enabled
            )
            ans = self.client.chat_json(msgs, schema)
            exchanges.append({"query": "state", "messages": msgs, "answer": ans})
            chosen = coerce_choice(str(ans.get("state", "")), enabled)
            if chosen is None:
                return self._fall_back(
                    fallback, exchanges, f"LLM state {ans.get('state')!r} is not one of {enabled}"
                )
            state = as_state(chosen)
            if state in ("OT", "CV", "TC") and candidate is None:
                return self._fall_back(
                    fallback, exchanges, f"LLM chose {state} but no candidate {target} is mapped"
                )
            reason = str(ans.get("reason", ""))[:300]
            if state == "TC" or (state == "OT" and self.config.stop_state == "OT"):
                ranked = self.evidence.rank(state, cands, view, target, candidate, mem)
                d = self._evidence_decision(
                    step, state, ranked, candidate, cands, reason, view, "llm"
                )
                return _with(d, exchanges)
            pool = list(ids[state])
            if not pool:
                return self._fall_back(
                    fallback, exchanges, f"LLM chose {state}, which has no candidate landmark"
                )
            msgs2, schema2, offered = self.prompts.landmark_query(
                view, target, state, pool, list(mem.history)
            )
            ans2 = self.client.chat_json(msgs2, schema2)
            exchanges.append({"query": "landmark", "messages": msgs2, "answer": ans2})
            choice = coerce_choice(str(ans2.get("landmark", "")), [str(i) for i in offered])
            if choice is None:
                return self._fall_back(
                    fallback, exchanges, f"LLM landmark {ans2.get('landmark')!r} is not a candidate"
                )
            assert cands.graph is not None
            lm = cands.graph.node(int(choice))
            inst_id = candidate.id if candidate is not None and state in ("OT", "CV") else None
            return Decision(
                step,
                state,
                lm.id,
                lm.xy,
                inst_id,
                False,
                reason,
                "llm",
                candidates=ids,
                exchanges=tuple(exchanges),
            )
        except CognavError as e:  # LLMError after the client's bounded retries, bad prompts
            return self._fall_back(fallback, exchanges, f"LLM call failed: {e}")

    def _fall_back(self, fallback: Decision, exchanges: list[dict[str, Any]], why: str) -> Decision:
        log.warning("policy: %s; falling back to the evidence engine (%s)", why, fallback.state)
        return Decision(
            fallback.step,
            fallback.state,
            fallback.landmark,
            fallback.goal_xy,
            fallback.instance,
            fallback.goal_is_instance,
            f"fallback: {why}; {fallback.reason}",
            "llm",
            fallback=True,
            candidates=fallback.candidates,
            exchanges=tuple(exchanges),
        )


def _with(d: Decision, exchanges: list[dict[str, Any]]) -> Decision:
    return Decision(
        d.step,
        d.state,
        d.landmark,
        d.goal_xy,
        d.instance,
        d.goal_is_instance,
        d.reason,
        d.engine,
        d.fallback,
        d.candidates,
        tuple(exchanges),
    )
