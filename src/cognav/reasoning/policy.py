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
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar, Literal, Protocol

import numpy as np
from pydantic import Field, field_validator

from cognav.core.config import Config
from cognav.core.errors import CognavError, UnknownCategoryError
from cognav.core.types import Pose
from cognav.mapping.instances import VIEW_SEPARATION_M, MapInstance
from cognav.mapping.landmarks import Landmark, LandmarkGraph
from cognav.mapping.occupancy import OccupancyMap
from cognav.reasoning.prompts import STATES, MapView, StateName, as_state
from cognav.reasoning.side_view import side_view_point
from cognav.scenes.categories import (
    ALL_CATEGORIES,
    RESTING_ANY,
    RESTING_CATEGORIES,
    ROOM_TYPES,
    canonical_category,
)

log = logging.getLogger(__name__)

State = StateName
Engine = Literal["evidence", "llm"]


class Relatedness(Protocol):
    """Commonsense scores (see :mod:`cognav.reasoning.commonsense`): higher = more related."""

    def relatedness(self, obj: str, target: str) -> float: ...

    def room_likelihoods(self, target: str, rooms: Sequence[str]) -> dict[str, float]: ...


class SearchConfig(Config):
    """The paper's search refinements of the evidence engine, each behind its own switch
    (all off by default but ``close_look``, on since the sweep of configs/sweep_noisy2.yaml,
    ``context_vs_frontier``, on since configs/ablation_robust.yaml, ``commit``, on since
    configs/ablation_stop.yaml, ``glimpse``, on since configs/ablation_glimpse2.yaml:
    it tied the defaults on SR and gained SPL there and in configs/ablation_glimpse.yaml,
    and ``side_views`` 2, since configs/ablation_side_views.yaml: a tie on SR, +0.1 SPL).

    * ``beyond`` — Broad Search ranks its frontier landmarks by what lies beyond them
      (:func:`beyond_scores`): the target's commonsense likelihood of the room type γ of the
      mapped region the frontier adjoins (relative to the target's likeliest room:
      ``+room_weight / 2`` there, ``-room_weight / 2`` in a room where it never is, 0 for an
      unknown room) plus the relatedness of the objects mapped within ``object_radius_m``
      (``object_weight * tanh`` of the best relatedness), against ``distance_weight`` per
      metre of path, instead of nearest-unexplored;
    * ``room_order`` — Contextual Search orders its landmarks by the room-type likelihood
      of the target (``room_weight * p(room) / max p``) instead of a flat bonus for any
      likely room;
    * ``look_tilt`` — when the target is low or high (``tilt_targets``: category -> camera
      notches, negative looks down), the agent tilts the camera that many notches after its
      first look-around and keeps it there;
    * ``cheap_views`` — Candidate Verification goes to the nearest (path length) unexplored
      view that sees the candidate at least ``min_view_sep_deg`` away from every viewpoint
      it was seen from, the most novel view only when none is that different;
    * ``close_look`` — a candidate under verification with no unexplored view left is
      approached up close (until within ``close_look_m`` of its footprint; 0.5 m, 0.75 m
      before, won configs/sweep_rest12.yaml and configs/sweep_rest12b.yaml) before it is
      refuted, rather than refuted at once: the failure analysis found true targets (share
      1.00) refuted for want of a second landmark facing them;
    * ``close_look_once`` — the close look is done once the planner reports its goal
      reached, even where that leaves the agent farther than ``close_look_m`` (the stop
      region is the nearest reachable cells, up to 1.5 m off when furniture is in the
      way); before, the same close look was asked for again, three times a step, and the
      agent turned in place (Forkland 0000, steps 292-455);
    * ``side_views`` — a candidate under verification with no unexplored landmark view
      left, once the agent stands up close (after ``close_look``'s approach, or when it
      first saw it from there), is seen from a new side up to this many times before it is
      refuted (with no further close look): the agent goes to the point with the shortest
      path (at most 4 m) that sees it from 1.2-2.5 m at a bearing ``min_view_sep_deg``
      away from every viewpoint
      (:func:`~cognav.reasoning.side_view.side_view_point`) and turns to face it on
      arrival. The failure analysis found true beds refuted at first sight: the agent stood
      beside them and no landmark faced them;
    * ``context_once`` — a related object leads Contextual Search until the agent reaches
      (or gives up on) a CS goal at a landmark facing it; then none of its landmarks is a CS
      candidate any more. The failure analysis found agents circling one related object
      from landmark to landmark for hundreds of steps (every landmark that faces it is a
      CS candidate, explored or not);
    * ``context_fresh`` — a landmark facing a related object is a CS candidate only while it
      is a frontier or unexplored (ε false), as room-type landmarks already are;
    * ``context_vs_frontier`` — Contextual Search is chosen only when its best landmark is
      worth more than Broad Search's best (each: its score minus ``distance_weight`` per
      metre of path, minus 2 when explored; CS's score is the relatedness of the object a
      landmark faces plus the room bonus, BS's its ``beyond`` score when that is on), rather
      than whenever a CS landmark exists. Without it a detector's clutter of related objects
      keeps the agent in CS, away from nearer frontiers;
    * ``commit`` — a Broad or Contextual Search goal is kept until it is reached, given up,
      no longer a candidate of its state, or no nearer: a later decision in BS or CS
      re-chooses the landmark within ``commit_radius_m`` of the current goal point (landmark
      ids change when the graph is rebuilt), as ``fbe`` holds its frontier, rather than
      ranking all landmarks afresh every ``decide_every`` steps. A kept goal that the agent
      got no ``commit_progress_m`` closer to (path along the landmark graph) in
      ``commit_patience`` decisions in a row is given up (no landmark near it is a
      candidate again, as for a goal the planner gave up). A candidate of the target (OT, CV, TC)
      still interrupts at once. The failure analysis found 20–30 goal switches in a failed
      episode's 500 steps. The ``llm`` engine's landmark prompt marks that landmark
      (``Current goal: yes``);
    * ``glimpse`` — a detection of the target scored at least ``glimpse_score`` but below
      the map's ``min_score`` (too weak to map an instance) is a *glimpse*: while no
      candidate is mapped, a Broad or Contextual Search decision goes to the landmark
      nearest the latest glimpse (within ``glimpse_radius_m``) to look closer, rather than
      to the search's own choice. The failure analysis found the target first in view at
      step 54 and the first candidate at step 90 on the episodes both agents solve. The
      landmark joins Broad Search's candidates if it was not one, and the ``llm`` engine's
      landmark prompt marks it (``Weak target detection nearby``);
    * ``partial_leads`` — an instance labelled with the target whose mapped points end
      below the category's highest top (``height_limits``) but start above its highest
      bottom (only its upper part seen: the rest hidden behind a nearer obstacle or below
      the camera's view) is no candidate, as before, but a *lead*: while no candidate is
      mapped and no glimpse is pending, it counts as a glimpse at its centroid (with its
      best score), so that the search goes to look closer; each lead is used once. The
      failure analysis found a toilet seen only from its top (0.70-0.80 m) with perfect
      labels, never a candidate and never approached (under the 0.6 m bottom of before
      session 16; with :data:`OCCLUDER_TOP_M` such a toilet is a candidate, and a lead
      starts above 0.9 m);
    * ``accept_leads`` — (with ``partial_leads``) a lead, once used, that has
      ``confirm_views`` distinct views, its top still within the limit, is plausible from
      then on: its lower part stays hidden from every side it was
      seen from. In the same episode 19 detections from 6 views never showed the toilet
      below 0.70 m;
    * ``look_down_when_lost`` — when the agent has nowhere to go (no candidate landmark and
      no frontier at least ``cognav.min_frontier_distance`` away) it tilts the camera down
      one notch while it turns, so that the floor a level camera never sees (within about
      1.4 m) is mapped and frontiers appear; it looks up again before it moves on. The
      failure analysis found agents turning in place for hundreds of steps;
    * ``retry_failed`` — a search goal the agent gave up without reaching it (the planner
      stalled or found it unreachable, or ``commit`` saw no progress) keeps landmarks near it
      out of Broad Search only while another Broad Search candidate is left; when none is,
      they are candidates again, until the agent has given up near the same point
      ``retry_limit`` times (a reached goal stays done at once, as before). The failure
      analysis found a corridor to half of a house given up after one stall in a doorway
      7 m short of it, and the agent out of candidates for the last 180 steps;
    * ``nearest_frontier`` — Broad Search goes to the frontier landmark with the shortest
      path, explored (ε) or not, as nearest-frontier exploration does; by default the
      unexplored ones come first, however far. With perfect labels Broad Search alone found
      3 targets fewer than ``fbe`` on the 50 training episodes;
    * ``close_look_patience`` — (with ``close_look_once``; 0: off) a close look that got
      no ``commit_progress_m`` nearer the candidate's footprint (straight line) in this
      many decisions in a row is over, as if the planner had reported it reached: the next
      decision sees the candidate from a side or refutes it. The failure analysis found
      close looks at one plant going on for 60-130 steps each (Forkland 0000, 341 steps
      in Candidate Verification);
    * ``frontiers_after_context`` — a Contextual Search goal the agent reached keeps landmarks
      near it out of Contextual Search, Observe Target and Verification, as before, but not
      out of Broad Search: a frontier beside a related object the agent went to look at is
      still a frontier. The failure analysis found a bathroom's doorway 0.5 m from a reached
      CS goal never chosen again (Beechwood 0002, toilet).
    * ``unvisited_frontiers`` — a goal the agent reached keeps the frontier landmarks near
      it out of Broad Search only once the agent has passed within ε of them
      (``explored``): a frontier landmark it has not yet been to stays a candidate however
      near a reached goal it lies, as a frontier does for nearest-frontier exploration. The
      failure analysis found the doorway of a corridor to the bathrooms 0.6 m from a
      reached Broad Search goal left out of every later decision (Lakeville 0002, toilet,
      perfect labels: never in view, while fbe saw it at step 165). A frontier landmark
      within ``unvisited_own_m`` of a reached goal is that goal's own landmark (rebuilt
      since) and stays done: a goal the planner reached from afar (its stop region falls
      back to the nearest reachable cells) would otherwise be chosen again and again
      (0: no such rule);
    * ``frontier_gain_m`` — Broad Search prefers wide openings into unexplored space: a
      frontier landmark's path distance counts ``frontier_gain_m * ln(1 + L)`` metres
      less, ``L`` the length (m) of the largest frontier cluster near it
      (:attr:`~cognav.mapping.landmarks.Landmark.frontier_m`; with ``beyond``, that many
      metres' worth of ``distance_weight`` more). A classic information-gain term of
      frontier exploration: a long frontier usually opens onto a room, a short one onto a
      corner behind furniture. 0 turns it off;
    * ``pocket_m2`` — Broad Search leaves pockets for last: a frontier landmark whose
      unknown space beyond is smaller than ``pocket_m2`` square metres
      (:attr:`~cognav.mapping.landmarks.Landmark.unknown_m2`: a component of unknown cells
      enclosed by mapped ones, the shadow behind a table or a bed) ranks with the explored
      ones, after every landmark that opens onto more (the ranking without ``beyond`` and
      ``nearest_frontier``). The failure analysis found an agent
      with perfect labels walking 8 m back to the shadow beside a dining table while the
      bathroom it had passed stayed unseen (Pomaria 0000, toilet). 0 turns it off; off
      since configs/sweep_pocket23.yaml, where 3 and 8 m² lost in every row.
    * ``turn_m_per_rad`` — Broad Search counts the turn a landmark asks for: its path
      costs ``turn_m_per_rad`` metres more per radian the agent turns from its heading to
      set off along it (:meth:`~cognav.mapping.landmarks.LandmarkGraph.turn_from_agent`).
      A turn on the spot takes a step, as a step forward does: with the task's 30° turns
      and 0.25 m steps one step's worth is 0.48 m per radian. The failure analysis found
      47 % of CogNav's steps turns on the spot, 21 % within six steps of a new goal. 0
      turns it off. With ``turn_in_context`` Contextual Search's ranking and Contextual
      against Broad Search count it too. Off since configs/sweep_turn24b.yaml (0.48: a tie,
      +8 −9 with the noisy detector, +7 −7 with perfect labels) and
      configs/sweep_turn24.yaml (with ``turn_in_context``: lost with both detectors);
      0.24 lost with perfect labels in configs/sweep_turn25.yaml (+3 -8; noisy +5 -3);
      fbe counts the turn by default (``fbe.turn_m_per_rad``, where it won).

    The scores of ``beyond`` and ``room_order`` are written into the ``llm`` engine's
    landmark prompt (``Target score``), with ``frontier_gain_m`` each frontier landmark's
    opening (``Near unexplored area: yes (opening 2.4m)``) and with ``pocket_m2`` the area
    beyond a pocket (``Near unexplored area: yes (1.2 square metres unexplored beyond)``),
    so that an LLM sees the same evidence.

    Raises:
        ConfigError: a value out of range, naming ``policy.search.<field>``.
    """

    _section: ClassVar[str] = "policy.search"

    beyond: bool = False
    room_order: bool = False
    look_tilt: bool = False
    cheap_views: bool = False
    close_look: bool = True
    close_look_once: bool = True
    side_views: int = Field(default=2, ge=0, le=8)
    look_down_when_lost: bool = False
    retry_failed: bool = False
    nearest_frontier: bool = False
    close_look_patience: int = Field(default=0, ge=0)
    frontiers_after_context: bool = False
    unvisited_frontiers: bool = False
    unvisited_own_m: float = Field(default=0.3, ge=0.0, allow_inf_nan=False)
    retry_limit: int = Field(default=2, ge=1)
    context_once: bool = False
    context_fresh: bool = False
    context_vs_frontier: bool = True
    commit: bool = True
    commit_radius_m: float = Field(default=1.0, gt=0.0, allow_inf_nan=False)
    commit_progress_m: float = Field(default=0.5, ge=0.0, allow_inf_nan=False)
    commit_patience: int = Field(default=2, ge=1)
    glimpse: bool = True
    partial_leads: bool = False
    accept_leads: bool = False
    glimpse_score: float = Field(default=0.5, ge=0.0, le=1.0)
    glimpse_radius_m: float = Field(default=2.0, gt=0.0, allow_inf_nan=False)
    close_look_m: float = Field(default=0.5, gt=0.0, allow_inf_nan=False)
    room_weight: float = Field(default=1.0, ge=0.0, allow_inf_nan=False)
    object_weight: float = Field(default=0.5, ge=0.0, allow_inf_nan=False)
    object_radius_m: float = Field(default=2.5, gt=0.0, allow_inf_nan=False)
    min_view_sep_deg: float = Field(default=45.0, ge=0.0, le=180.0)
    tilt_targets: dict[str, int] = Field(default_factory=lambda: {"plant": -1, "tv_monitor": 1})
    frontier_gain_m: float = Field(default=0.0, ge=0.0, allow_inf_nan=False)
    pocket_m2: float = Field(default=0.0, ge=0.0, allow_inf_nan=False)
    turn_m_per_rad: float = Field(default=0.0, ge=0.0, allow_inf_nan=False)
    turn_in_context: bool = False

    @property
    def any_scores(self) -> bool:
        """Whether the landmark ranking uses a score the prompt must show."""
        return self.beyond or self.room_order

    def opening_bonus(self, lm: Landmark) -> float:
        """Metres of path a frontier landmark's opening is worth (``frontier_gain_m``)."""
        if self.frontier_gain_m <= 0.0 or not lm.is_frontier:
            return 0.0
        return self.frontier_gain_m * math.log1p(max(lm.frontier_m, 0.0))

    def pocket(self, lm: Landmark) -> bool:
        """Whether a frontier landmark looks only into a pocket (``pocket_m2``; an area of
        0.0, no cluster measured near it, is none)."""
        return lm.is_frontier and 0.0 < lm.unknown_m2 < self.pocket_m2


#: The highest top of the low furniture that can stand between a camera at eye height and a
#: floor-standing object and hide the object's base (a kitchen counter or a bathroom
#: cabinet, about 0.9 m), in metres above the floor. The mapped bottom of an instance is its
#: lowest *seen* point, so a toilet behind a 0.65 m sink cabinet maps at 0.65-0.80 m: a
#: floor-standing category's highest plausible bottom is at least this.
OCCLUDER_TOP_M = 0.9

#: Goal category -> (highest plausible bottom, highest plausible top) of its mapped points,
#: metres above the floor: furniture stands on the floor (its lowest mapped point may be
#: lifted by what hides its base, up to :data:`OCCLUDER_TOP_M`) and is below head height; a
#: screen or a plant may stand on furniture or shelves. Typical furniture sizes, not
#: measured on any agent's results. (Before session 16 the floor-standing bottoms were
#: 0.6-0.7 m, and a toilet seen only above a cabinet was no candidate:
#: configs/ablation_occluded16.yaml.)
DEFAULT_HEIGHT_LIMITS: Mapping[str, tuple[float, float]] = {
    "chair": (OCCLUDER_TOP_M, 1.6),
    "sofa": (OCCLUDER_TOP_M, 1.6),
    "bed": (OCCLUDER_TOP_M, 1.9),
    "toilet": (OCCLUDER_TOP_M, 1.4),
    "tv_monitor": (1.9, 2.5),
    "plant": (1.9, 2.5),
}


#: ``policy.hanging_share`` judges an instance only once this many of its detections of the
#: target had their lower edge judged.
MIN_HANGING_JUDGED = 2


def _hangs(inst: MapInstance, label: str, share: float, labels: frozenset[str]) -> bool:
    """Whether at least ``share`` (> 0) of ``inst``'s judged detections labelled ``label``,
    and at least :data:`MIN_HANGING_JUDGED` of them, hang on a surface that goes on
    beneath them; False for a label outside ``labels`` or ``share`` 0 (off)."""
    if share <= 0.0 or label not in labels:
        return False
    hanging, judged = inst.hanging(label)
    return judged >= MIN_HANGING_JUDGED and hanging >= share * judged


def _listed(v: Any) -> list[Any] | None:
    """A config value given as a list, a tuple or a comma-separated string, as a list (empty
    items of the string dropped); None for anything else."""
    if isinstance(v, str):
        return [x for x in v.split(",") if x.strip()]
    if isinstance(v, list | tuple):
        return list(v)
    return None


class PolicyConfig(Config):
    """Policy settings.

    ``enabled_states``: any subset containing BS. ``decide_every``: K, steps between
    decisions (also on arrival). ``react``: also decide at once when the target evidence a
    decision acts on changes between decisions (:meth:`CognitivePolicy.evidence_changed`: a
    candidate appears or is lost, or it becomes confirmed or stops being so), rather than at
    the next of every K steps; a change of which instance is the candidate does not count.
    Evidence thresholds: a target-labelled instance is a
    *candidate* when its vote share for the target is >= ``candidate_share``; it is
    *confirmed* with share >= ``confirm_share``, >= ``confirm_detections`` detections and
    (when CV is enabled) >= ``confirm_views`` distinct viewpoints (two are one view when
    within ``view_separation_m`` of each other and within 30° of bearing from the
    instance; a large value, e.g. 100: only a new bearing is a new view; the ``llm``
    engine's prompt counts views the same way), and (``confirm_score`` >
    0; 0.9 with ``map.instances.min_score`` 0.8 and ``search.close_look`` won the sweep of
    configs/sweep_noisy2.yaml, 0.85 tied it on SR and won on SPL in configs/
    sweep_thresholds.yaml) at least one detection of the target scored >=
    ``confirm_score``; in CV it is *refuted*
    when its share falls below ``refute_share`` or no unexplored view is left unconfirmed.
    ``confirm_share`` 0.45 (0.6 before) won configs/sweep_confirm.yaml and
    configs/sweep_confirm2.yaml, where ``refute_share`` and ``confirm_views`` kept theirs;
    it lies below ``candidate_share``, which a new candidate needs, and so matters for the
    instance under verification, kept whatever its share until refuted. ``candidate_share``
    0.6 (0.5 before) won configs/sweep_candidate.yaml on SPL at the same SR (0.4 tied 0.5).
    ``relevant_top_k``: how many categories count as related to the target (by the scorer);
    ``relevant_min_detections``: a related object leads Contextual Search only once it has
    been detected that often (1: at once; more ignores objects seen in one frame, the
    detector's clutter); ``relevant_min_views``: ... and only once it has been seen from
    that many distinct views (:meth:`MapInstance.distinct_viewpoints` with
    ``view_separation_m``; 1: one view is enough). A real object is detected again from
    most new views, while a hallucination or a confusion belongs to a view: the same
    multi-view check that confirms a target, applied to the objects that lead the search.
    The failure analysis found Contextual Search in failed toilet episodes led mostly by
    false objects (a "bathtub" on a sofa, a "shower" on a chair);
    ``context_categories``: the categories that may count as related (None: every
    detector category), e.g. the categories a dataset annotates: in a world that holds
    objects of those alone, every detection of another category is the detector's
    invention, however related it would be in a real house (the SemExp Gibson maps
    annotate 15; a "bathtub" there is never a bathtub). The ``llm`` engine sees the same
    candidates.
    ``room_min_probability``: a room type counts as likely for the target at or above it.
    ``distance_weight``: the cost per metre of path against a landmark's search score
    (Contextual Search's ranking, and Contextual against Broad Search); 0.3 won the sweep
    of configs/sweep_search.yaml (0.05, 0.15, 0.3, 0.5).
    ``done_radius``: landmarks within this distance (m) of a goal point the agent reached or
    gave up on (:meth:`CognitivePolicy.goal_done`) are no longer BS, CS, OT or CV candidates.
    ``search``: the search refinements (:class:`SearchConfig`).
    ``give_up_after``: an instance the agent approached (OT, CV, TC) and gave up on that
    many times (the planner stalled short of it or could not reach it) is dropped as if
    refuted (0: never; the failure analysis found agents re-approaching an instance they
    could not reach for hundreds of steps; 1, 2 before, won configs/sweep_rest12.yaml and
    configs/sweep_rest12b.yaml). ``keep_confirmed``: Target Confirmation keeps
    the instance it is approaching while it stays confirmed, rather than switching to
    another confirmed instance with a higher score.
    ``reconsider_refuted``: a refuted instance whose evidence has since grown to what
    confirms a candidate (share, detections, views, score, plausible height) is no longer
    refuted, once per instance: a refutation for want of a view or of a second detection
    is made on thin evidence, which later views can overturn (off: it lost an episode on
    the 50 training episodes of configs/ablation_reconsider.yaml, and one net on the 200 of
    configs/ablation_reconsider16b.yaml; the first version, which also re-approached
    instances given up at once, won one net there, configs/ablation_reconsider16.yaml).
    Instances dropped for failed approaches are left to ``retry_given_up_m``. The failure
    analysis found a
    true plant refuted with 2 detections from 1 view that later had 11 detections from 4
    views at a share of 0.91, and was never approached again.
    ``redecide_after_refute``: when a refutation in this decision leaves another candidate,
    the state is decided again with it (once), rather than falling to a search state until
    the next decision (the failure analysis found a toilet's second instance, 0.22 m from
    the refuted first, left for Contextual Search and merged into the refuted one four
    steps later; Shelbyville 0002, training set).
    ``merge_unrefutes``: a refutation judges the evidence an instance held then; when an
    instance that was not refuted merges into a refuted one, the survivor holds evidence
    nobody judged, so it is no longer refuted (once per instance; not one dropped for
    failed approaches, which ``retry_given_up_m`` handles). The failure analysis found one
    toilet mapped as two instances 0.22 m apart: the first refuted on one view, the second,
    with the close detections, merged into it four steps later and inherited the
    refutation (Shelbyville 0002, training set).
    ``retry_given_up_m``: an instance dropped after ``give_up_after`` failed approaches
    (not refuted for its evidence) that the confirmation rule confirms becomes a candidate
    again, once, when the agent stands within this distance (m, straight line to its mapped
    footprint) of it, e.g. its search led it there by another way; 0 turns it off. The
    failure analysis found a confirmed toilet given up when the route to it kept changing,
    and the agent 0.4 m from it with it in view 200 steps later, searching on (Stockman
    0004, perfect labels). 2 m (the ``verify_radius``) since configs/ablation_verify15.yaml:
    on 200 training episodes +1 −0 with the noisy detector (66.5 / 28.8 against 66.0 /
    28.6) and +4 −0 with perfect labels (82.5 / 39.2 against 80.5 / 38.6).
    ``refute_looks``: (0: off) a candidate that verification would refute for want of
    evidence (not confirmed, no unexplored view left) is refuted for good only when the map
    recorded at least this many *looks* at it since its verification began: frames in
    which its mapped voxels were in view, unhidden by the depth image and large enough for
    a detector (:mod:`cognav.mapping.visibility`), detected or not. With fewer, the
    verification never had it in the picture, and it is refuted *for now*: the next
    detection of the target fused into it (or into an instance it merges with) makes it a
    candidate again, with a fresh verification (close look and side views), once per
    instance. The failure analysis found a toilet refuted after a 32-step close look in
    which it was never in the camera (Shelbyville 0002, training set); its later close
    detections fused into the refuted instance and the agent searched on until the time
    ran out. What it costs: a persistent false plant whose side view recorded no look at it
    was refuted for now, detected again, confirmed, and stopped at (Hanson 0002); off since
    configs/sweep_refute_looks20.yaml (at best +1 -1). The agent asks the map to record
    looks at the target's instances only when this is on; the ``llm`` engine's prompt then
    shows them (``in view 3 times, 2 without a detection``, counted with
    ``search.glimpse_score``).
    ``height_limits``: category -> (highest bottom, highest top) in metres above the floor
    of a plausible instance of it (:data:`DEFAULT_HEIGHT_LIMITS`); a target-labelled
    instance whose mapped points start or end higher is no candidate (a hallucination on an
    upper wall); categories not listed are not checked, ``{}`` turns the check off.
    ``min_depth_m``: category -> the least depth (m) of a confirmed instance's mapped
    footprint along its thinnest axis (:meth:`~cognav.mapping.instances.MapInstance.depth_m`);
    a thinner one stays a candidate, to be verified from more views, and is refuted when
    they run out. A chair, a sofa, a bed or a toilet seen from eye height shows its seat,
    mattress or bowl from above and maps deep; a patch of wall maps about a voxel deep.
    The failure analysis found 8 of the 16 wrong-object stops of the 200 training episodes
    at hallucinations on walls that the hanging judgement had not caught, their footprints
    0.00-0.20 m deep, against 0.32-2.89 m for 30 true targets stopped at. ``{}``: off;
    off since configs/sweep_depth23.yaml, where 0.15 and 0.25 m halved the wrong stops and
    doubled the timeouts (true targets are often thin when first confirmable).
    ``hanging_share``: (0: off; 0.5 since configs/sweep_hanging21.yaml) a target of
    :data:`RESTING_CATEGORIES` (things that rest on
    the floor or on furniture, never hung on a wall) is no candidate when at least this
    share of its detections whose lower edge the map could judge, and at least
    :data:`MIN_HANGING_JUDGED` of them, *hang*: the surface they lie on goes on straight
    down beneath them (:mod:`cognav.mapping.support`), as a wall does below a patch of
    it, where an object has the floor in front of its base or whatever hides the base.
    The failure analysis found 21 of the 26 wrong-object stops of the 200 training
    episodes at detections painted on walls (the detector's surface hallucinations). On
    those episodes 0.5 gained 11 and lost none with the noisy detector (SR 68.0 -> 73.5 %,
    wrong-object stops 26 -> 10; 0.8: +10 -0) and changed none with perfect labels. The
    agent asks the map to judge the target's detections only when this is on; the ``llm``
    engine's prompt then shows the count (``the surface goes on beneath it in 3 of 4
    views``).
    ``context_hanging``: (with ``hanging_share``) a related object of a category that
    stands on the floor and is not wall-mounted (:data:`RESTING_CATEGORIES` and
    :data:`~cognav.scenes.categories.RESTING_CONTEXT`) leads Contextual Search only while
    its own judged detections do not hang by the same rule: the failure analysis found the
    search drawn away from bathrooms by made-up related objects (a diagnostic run without
    the detector's false positives had 2 % of the never-in-view toilet episodes' steps in
    Contextual Search, against 27 % with them). The agent then asks the map to judge every
    detection of those categories.
    """

    _section: ClassVar[str] = "policy"

    enabled_states: tuple[State, ...] = STATES
    engine: Engine = "evidence"
    decide_every: int = Field(default=10, ge=1)
    react: bool = False
    candidate_share: float = Field(default=0.6, ge=0.0, le=1.0)
    confirm_share: float = Field(default=0.45, ge=0.0, le=1.0)
    confirm_detections: int = Field(default=4, ge=0)
    view_separation_m: float = Field(default=VIEW_SEPARATION_M, gt=0)
    redecide_after_refute: bool = False
    merge_unrefutes: bool = False
    confirm_views: int = Field(default=2, ge=0)
    confirm_score: float = Field(default=0.85, ge=0.0, le=1.0)
    refute_share: float = Field(default=0.4, ge=0.0, le=1.0)
    verify_radius: float = Field(default=2.0, ge=0.0, allow_inf_nan=False)
    relevant_top_k: int = Field(default=6, ge=0)
    relevant_min_detections: int = Field(default=1, ge=1)
    relevant_min_views: int = Field(default=1, ge=1)
    context_categories: tuple[str, ...] | None = None
    room_min_probability: float = Field(default=0.25, ge=0.0, le=1.0)
    distance_weight: float = Field(default=0.3, ge=0.0, allow_inf_nan=False)
    done_radius: float = Field(default=0.75, ge=0.0, allow_inf_nan=False)
    give_up_after: int = Field(default=1, ge=0)
    keep_confirmed: bool = True
    reconsider_refuted: bool = False
    retry_given_up_m: float = Field(default=2.0, ge=0.0, allow_inf_nan=False)
    refute_looks: int = Field(default=0, ge=0)
    hanging_share: float = Field(default=0.5, ge=0.0, le=1.0)
    context_hanging: bool = False
    search: SearchConfig = Field(default_factory=SearchConfig)
    height_limits: Mapping[str, tuple[float, float]] = Field(
        default_factory=lambda: dict(DEFAULT_HEIGHT_LIMITS)
    )
    min_depth_m: Mapping[str, Annotated[float, Field(ge=0.0, allow_inf_nan=False)]] = Field(
        default_factory=dict
    )

    @field_validator("context_categories", mode="before")
    @classmethod
    def _categories(cls, v: Any) -> Any:
        items = _listed(v)
        if items is None:
            return v
        out = []
        for x in items:
            try:
                out.append(canonical_category(str(x).strip()))
            except UnknownCategoryError as e:
                raise ValueError(str(e)) from None
        return tuple(dict.fromkeys(out))

    @field_validator("enabled_states", mode="before")
    @classmethod
    def _upper(cls, v: Any) -> Any:
        items = _listed(v)
        if items is None:
            return v
        return tuple(str(x).strip().upper() if isinstance(x, str) else x for x in items)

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
    #: Refuted instances made candidates again (``reconsider_refuted``; once each).
    reinstated: set[int] = field(default_factory=set)
    #: Instances refuted for now (``refute_looks``) -> their detections of the target then.
    deferred: dict[int, int] = field(default_factory=dict)
    #: Instances made candidates again after a refutation for now (once each).
    undeferred: set[int] = field(default_factory=set)
    #: Instance id -> the step of the decision that began its verification (CV), kept
    #: until it is refuted for now (``refute_looks``).
    cv_since: dict[int, int] = field(default_factory=dict)
    #: How many of the instance store's merges ``merge_unrefutes`` has looked at.
    merges_seen: int = 0
    approached: set[int] = field(default_factory=set)
    history: list[str] = field(default_factory=list)
    relevant: tuple[str, ...] | None = None
    likely_rooms: tuple[str, ...] | None = None
    #: p(room | target) over ROOM_TYPES (the scorer's room likelihoods; empty without one).
    room_probs: dict[str, float] = field(default_factory=dict)
    #: Landmark id -> the search score of the last ranking (``SearchConfig``), if any.
    scores: dict[int, float] = field(default_factory=dict)
    #: Goal points (world x, y m) the agent reached or gave up on.
    done: list[tuple[float, float]] = field(default_factory=list)
    #: Goal points (world x, y m) the agent gave up on without reaching them
    #: (``search.retry_failed``; then they are not in ``done`` until given up repeatedly).
    failed: list[tuple[float, float]] = field(default_factory=list)
    #: Contextual Search goal points (world x, y m) the agent reached
    #: (``search.frontiers_after_context``; then they are not in ``done``): no CS, OT or CV
    #: candidates near them, but Broad Search frontiers still are.
    context_reached: list[tuple[float, float]] = field(default_factory=list)
    #: The instance under Candidate Verification (kept until confirmed or refuted).
    verifying: int | None = None
    #: The related instance the current CS goal's landmark faces (``context_once``).
    context_goal: int | None = None
    #: Related instances that no longer lead Contextual Search (``context_once``).
    context_done: set[int] = field(default_factory=set)
    #: Instance id -> how often the agent gave up approaching it (``give_up_after``).
    given_up: dict[int, int] = field(default_factory=dict)
    #: The instance Target Confirmation approaches (``keep_confirmed``).
    confirming: int | None = None
    #: The current search goal that ``search.commit`` keeps: state, world x, y (m), the
    #: shortest path (m) from the agent to it at a decision so far, decisions since it last
    #: got shorter.
    committed: tuple[State, float, float, float, int] | None = None
    #: The latest glimpse of the target (world x, y m, score), ``search.glimpse``.
    glimpse: tuple[float, float, float] | None = None
    #: The target evidence after the last decision (``react``): whether a candidate is
    #: mapped, and whether it is confirmed.
    evidence_key: tuple[bool, bool] | None = None
    #: Instances already used as leads (``search.partial_leads``).
    leads_done: set[int] = field(default_factory=set)
    #: Leads looked at closely and accepted as plausible (``search.accept_leads``).
    leads_accepted: set[int] = field(default_factory=set)
    #: Instance id -> side views tried (``search.side_views``).
    side_views: dict[int, int] = field(default_factory=dict)
    #: The side view (world x, y m) chosen by the current decision's transition, if any.
    side_goal: tuple[float, float] | None = None
    #: The side view under way (instance id, world x, y m) until reached or given up.
    side_active: tuple[int, float, float] | None = None
    #: Instance id -> the side view points (world x, y m) chosen for it so far.
    side_tried: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    #: Candidates whose close look (``search.close_look``) ended at the planner's stop
    #: region, within ``close_look_m`` or not (the nearest reachable point): not repeated.
    close_done: set[int] = field(default_factory=set)
    #: The close look under way (``search.close_look_patience``): instance id, the nearest
    #: the agent got to its footprint (m), decisions since it last got nearer.
    close_track: tuple[int, float, int] | None = None


def _share(inst: MapInstance, target: str) -> float:
    return float(inst.label_share(target))


def _best_evidence(
    instances: Iterable[MapInstance],
    target: str,
    min_share: float,
    accept: Callable[[MapInstance], bool],
) -> MapInstance | None:
    """The ``target``-labelled instance with share >= ``min_share`` that ``accept`` takes
    and that has the most evidence (share x log(1 + detections); ties: the lower id)."""
    best: tuple[float, int, MapInstance] | None = None
    for inst in instances:
        if inst.label != target or not accept(inst):
            continue
        share = _share(inst, target)
        if share < min_share:
            continue
        key = (share * math.log1p(inst.detection_count), -inst.id, inst)
        if best is None or key[:2] > best[:2]:
            best = key
    return None if best is None else best[2]


def _footprint_distance(pose: Pose, inst: MapInstance) -> float:
    """Straight-line distance (m) from the agent to the instance's nearest occupied column
    (to its centroid when it has none)."""
    xy = inst.footprint_xy()
    if len(xy) == 0:
        return math.hypot(float(inst.centroid[0]) - pose.x, float(inst.centroid[1]) - pose.y)
    return float(np.hypot(xy[:, 0] - pose.x, xy[:, 1] - pose.y).min())


def _views(inst: MapInstance, separation_m: float) -> int:
    """The instance's distinct views (:meth:`MapInstance.distinct_viewpoints`): two
    viewpoints are one view when within ``separation_m`` of each other and within 30° of
    bearing from the instance (a large value: only a new bearing makes a new view)."""
    return len(inst.distinct_viewpoints(min_separation_m=separation_m))


class Candidates:
    """The candidate landmark sets of one decision (ids in ``graph``). BS, CS, OT and CV
    leave out landmarks within ``done_radius`` m of the goals in ``memory.done`` (CS, OT and
    CV also of those in ``memory.context_reached``); TC keeps
    every landmark facing the candidate. Landmarks near the goals in ``memory.failed`` are
    left out too, but for Broad Search only while another candidate is left. A landmark
    facing a related object is a CS candidate unless the object is in
    ``memory.context_done`` and (``fresh_context``) unless it is explored and no frontier,
    once it has ``min_detections`` detections and ``min_views`` distinct views (two
    viewpoints are one view within ``view_separation_m`` on one bearing).
    With ``spare_unvisited`` (``search.unvisited_frontiers``), a frontier landmark that is
    not ``explored`` stays a Broad Search candidate near the goals in ``memory.done``, unless
    it lies within ``own_m`` m of one (that goal's own landmark, rebuilt)."""

    def __init__(
        self,
        graph: LandmarkGraph | None,
        target: str,
        instances: Sequence[MapInstance],
        memory: EpisodeMemory,
        candidate: MapInstance | None,
        done_radius: float = 0.0,
        min_detections: int = 1,
        fresh_context: bool = False,
        spare_unvisited: bool = False,
        own_m: float = 0.3,
        min_views: int = 1,
        view_separation_m: float = VIEW_SEPARATION_M,
        hanging_leads: float = 0.0,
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

        failed = memory.failed if done_radius > 0 else []

        def clear_of(lm: Landmark, points: Sequence[tuple[float, float]]) -> bool:
            return all(math.hypot(lm.xy[0] - x, lm.xy[1] - y) > done_radius for x, y in points)

        reached_cs = memory.context_reached if done_radius > 0 else []

        def own_goal(lm: Landmark) -> bool:  # the reached goal's own landmark, rebuilt
            return own_m > 0 and any(
                math.hypot(lm.xy[0] - x, lm.xy[1] - y) <= own_m for x, y in done
            )

        def fresh_bs(lm: Landmark) -> bool:
            spared = spare_unvisited and not lm.explored and not own_goal(lm)
            return (spared or clear_of(lm, done)) and clear_of(lm, failed)

        def fresh(lm: Landmark) -> bool:
            return clear_of(lm, done) and clear_of(lm, failed) and clear_of(lm, reached_cs)

        self.by_state["BS"] = [lm for lm in lms if lm.is_frontier and fresh_bs(lm)]
        if not self.by_state["BS"] and failed:  # search.retry_failed: try them again
            self.by_state["BS"] = [lm for lm in lms if lm.is_frontier and clear_of(lm, done)]
        views: dict[int, int] = {}

        def seen_enough(iid: int) -> bool:  # relevant_min_views
            if min_views <= 1:
                return True
            if iid not in views:
                views[iid] = _views(by_id[iid], view_separation_m)
            return views[iid] >= min_views

        self.by_state["CS"] = [
            lm
            for lm in lms
            if (
                (
                    lm.target in by_id
                    and by_id[lm.target].label in relevant
                    and not _hangs(
                        by_id[lm.target], by_id[lm.target].label, hanging_leads, RESTING_ANY
                    )
                    and by_id[lm.target].detection_count >= min_detections
                    and lm.target not in memory.context_done
                    and (not fresh_context or lm.is_frontier or not lm.explored)
                    and seen_enough(lm.target)
                )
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


def _search_costs(graph: LandmarkGraph, pose: Pose, m_per_rad: float) -> dict[int, float]:
    """Landmark id -> the path cost (m) of the searches' rankings: :func:`_distances` plus
    ``m_per_rad`` metres per radian of the turn to set off towards the landmark
    (``search.turn_m_per_rad``; 0: the distances alone)."""
    dist = _distances(graph, pose)
    if m_per_rad <= 0.0:
        return dist
    return {i: d + m_per_rad * graph.turn_from_agent(i, pose.yaw) for i, d in dist.items()}


def _nearest_landmark(
    landmarks: Iterable[Landmark], x: float, y: float, radius: float
) -> Landmark | None:
    """The landmark nearest world (x, y) m within ``radius`` m (ties: lower id), or None."""
    best: tuple[float, int, Landmark] | None = None
    for lm in landmarks:
        d = math.hypot(lm.xy[0] - x, lm.xy[1] - y)
        if d <= radius and (best is None or (d, lm.id) < best[:2]):
            best = (d, lm.id, lm)
    return None if best is None else best[2]


def _path_to(graph: LandmarkGraph, lm_id: int, pose: Pose) -> float:
    """Metres from the agent to a landmark along the graph, or (when the graph does not
    reach it) the straight-line distance plus a 5 m penalty, as :func:`_distances`."""
    d = graph.distance_from_agent(lm_id)
    if math.isfinite(d):
        return float(d)
    lm = graph.node(lm_id)
    return math.hypot(lm.xy[0] - pose.x, lm.xy[1] - pose.y) + 5.0


def room_score(room: str | None, probs: Mapping[str, float], weight: float) -> float:
    """``weight * p(room | target) / max_r p(r | target)`` (0 for an unknown room or
    without likelihoods): the room-type ordering of :class:`SearchConfig`."""
    if not probs or room is None or room not in probs:
        return 0.0
    top = max(probs.values())
    return weight * probs[room] / top if top > 0 else 0.0


def beyond_scores(
    landmarks: Sequence[Landmark],
    instances: Sequence[MapInstance],
    target: str,
    room_probs: Mapping[str, float],
    scorer: Relatedness | None,
    search: SearchConfig,
) -> dict[int, float]:
    """Landmark id -> what lies beyond it, for Broad Search (:class:`SearchConfig`
    ``beyond``): ``room_score - room_weight / 2`` for a known room type (so +w/2 in the
    target's likeliest room, -w/2 where it never is, 0 for an unknown room), plus
    ``object_weight * tanh(best relatedness)`` of the objects mapped within
    ``object_radius_m`` (an object labelled with the target counts as related by 2 nats)."""
    out: dict[int, float] = {}
    centres = [(float(i.centroid[0]), float(i.centroid[1]), i.label) for i in instances]
    rel_cache: dict[str, float] = {}

    def rel(label: str) -> float:
        if label == target:
            return 2.0
        if scorer is None:
            return 0.0
        if label not in rel_cache:
            rel_cache[label] = float(scorer.relatedness(label, target))
        return rel_cache[label]

    r = search.object_radius_m
    for lm in landmarks:
        s = 0.0
        if lm.room_type is not None and lm.room_type in room_probs:
            s += room_score(lm.room_type, room_probs, search.room_weight) - search.room_weight / 2
        near = [rel(lab) for x, y, lab in centres if math.hypot(x - lm.xy[0], y - lm.xy[1]) <= r]
        if near:
            s += search.object_weight * math.tanh(max(near))
        out[lm.id] = round(s, 4)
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
        pool = self.config.context_categories or ALL_CATEGORIES
        others = [c for c in pool if c != target]
        scored = sorted(others, key=lambda c: (-self.scorer.relatedness(c, target), c))  # type: ignore[union-attr]
        memory.relevant = tuple(scored[: self.config.relevant_top_k])
        probs = self.scorer.room_likelihoods(target, ROOM_TYPES)
        memory.room_probs = {str(r): float(v) for r, v in probs.items()}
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
        keep = memory.verifying
        if keep is None and self.config.keep_confirmed:
            keep = memory.confirming
        if keep is not None and keep not in memory.refuted:
            for inst in instances:
                if inst.id == keep and (
                    keep == memory.verifying or self.confirmed(inst, target, memory)
                ):
                    return inst
        return _best_evidence(
            instances,
            target,
            self.config.candidate_share,
            lambda i: i.id not in memory.refuted and self.plausible(i, target, memory),
        )

    def plausible(
        self, inst: MapInstance, target: str, memory: EpisodeMemory | None = None
    ) -> bool:
        """Whether the instance's mapped points lie at heights a ``target`` can have
        (``height_limits``; True for an unlisted category, and for a lead that
        ``search.accept_leads`` accepted in ``memory``)."""
        if self.hangs(inst, target):
            return False
        limits = self.config.height_limits.get(target)
        if limits is None:
            return True
        if memory is not None and inst.id in memory.leads_accepted:
            return float(inst.bbox_max[2]) <= limits[1]
        bottom, top = float(inst.bbox_min[2]), float(inst.bbox_max[2])
        return bottom <= limits[0] and top <= limits[1]

    def hangs(self, inst: MapInstance, target: str) -> bool:
        """``hanging_share``: whether enough of the instance's judged detections of the
        ``target`` (a :data:`RESTING_CATEGORIES` one) hang on a surface that goes on
        beneath them."""
        return _hangs(inst, target, self.config.hanging_share, RESTING_CATEGORIES)

    def confirmed(
        self, inst: MapInstance, target: str, memory: EpisodeMemory | None = None
    ) -> bool:
        cfg = self.config
        ok = (
            self.plausible(inst, target, memory)
            and _share(inst, target) >= cfg.confirm_share
            and inst.detection_count >= cfg.confirm_detections
        )
        if "CV" in cfg.enabled_states:
            ok = ok and _views(inst, cfg.view_separation_m) >= cfg.confirm_views
        if cfg.confirm_score > 0.0:
            ok = ok and inst.best_score(target) >= cfg.confirm_score
        least = cfg.min_depth_m.get(target, 0.0)
        return ok and (least <= 0.0 or inst.depth_m() >= least)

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
        if candidate is not None and self.hangs(candidate, target):
            memory.refuted.add(candidate.id)
            hanging, judged = candidate.hanging(target)
            return self._search_state(cands), (
                f"{target}#{candidate.id} refuted: in {hanging} of {judged} views the surface "
                f"goes on beneath it, as a wall does, not under a {target.replace('_', ' ')}"
            )
        if candidate is not None and not self.plausible(candidate, target, memory):
            memory.refuted.add(candidate.id)
            bottom, top = float(candidate.bbox_min[2]), float(candidate.bbox_max[2])
            return self._search_state(cands), (
                f"{target}#{candidate.id} refuted: it spans {bottom:.2f}-{top:.2f} m above "
                f"the floor, not where a {target.replace('_', ' ')} can be"
            )
        if candidate is not None:
            share = _share(candidate, target)
            nviews = _views(candidate, cfg.view_separation_m)
            near = self._near(view.agent_pose, candidate)
            if self.confirmed(candidate, target, memory):
                return cfg.stop_state, (
                    f"{target}#{candidate.id} confirmed: share {share:.2f}, "
                    f"{candidate.detection_count} detections, {nviews} views"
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
                sided = memory.side_views.get(candidate.id, 0) > 0
                if (
                    cfg.search.close_look
                    and not sided
                    and not (cfg.search.close_look_once and candidate.id in memory.close_done)
                    and not self._close(view.agent_pose, candidate)
                ):
                    return "CV", (
                        f"verify {target}#{candidate.id} up close: no unexplored view left "
                        f"(share {share:.2f})"
                    )
                side = self._side_view(view, candidate, memory)
                if side is not None:
                    memory.side_goal = side
                    return "CV", (
                        f"verify {target}#{candidate.id} from another side: no unexplored "
                        f"view left (share {share:.2f}, {nviews} views, "
                        f"best score {candidate.best_score(target):.2f})"
                    )
                memory.refuted.add(candidate.id)
                why = (
                    f"{target}#{candidate.id} not confirmed and no unexplored view left "
                    f"({nviews} views, {candidate.detection_count} detections, "
                    f"best score {candidate.best_score(target):.2f})"
                )
                since = memory.cv_since.get(candidate.id, -1)
                looks = sum(1 for lk in candidate.looks if lk.step >= since)
                if (
                    cfg.refute_looks > 0
                    and looks < cfg.refute_looks
                    and candidate.id not in memory.undeferred
                ):
                    memory.deferred[candidate.id] = candidate.label_counts.get(target, 0)
                    why += (
                        f", refuted for now: in view {looks} times while verified; "
                        "a candidate again when detected again"
                    )
                return self._search_state(cands), why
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

    def _side_view(
        self, view: MapView, inst: MapInstance, memory: EpisodeMemory
    ) -> tuple[float, float] | None:
        """``search.side_views``: the cheapest point that sees ``inst`` from a new side
        (:func:`side_view_point` on the map's occupancy), or None when the instance used its
        side views, the view has no occupancy map, or no such point is mapped."""
        search = self.config.search
        active = memory.side_active
        if active is not None and active[0] == inst.id:  # under way: keep it
            return (active[1], active[2])
        if memory.side_views.get(inst.id, 0) >= search.side_views:
            return None
        occ = getattr(view, "occupancy", None)
        if not isinstance(occ, OccupancyMap):
            return None
        pose = view.agent_pose
        tried = memory.side_tried.setdefault(inst.id, [])
        # a new side: away from every viewpoint, every side view tried and the agent
        seen = np.concatenate(
            [inst.viewpoints[:, :2], np.array(tried + [(pose.x, pose.y)], dtype=np.float64)]
        )
        point = side_view_point(
            occ.traversable(),
            occ.obstacle,
            occ.frame,
            (float(inst.centroid[0]), float(inst.centroid[1])),
            inst.footprint_xy(),
            seen,
            (pose.x, pose.y),
            min_sep_rad=math.radians(search.min_view_sep_deg),
        )
        if point is not None:
            memory.side_views[inst.id] = memory.side_views.get(inst.id, 0) + 1
            memory.side_active = (inst.id, point[0], point[1])
            tried.append(point)
        return point

    def _close(self, pose: Pose, inst: MapInstance) -> bool:
        """Whether the agent stands within ``search.close_look_m`` of the instance's
        footprint (its nearest occupied column)."""
        if len(inst.columns()) == 0:  # cached, unlike the world coordinates
            return self._near(pose, inst)
        return _footprint_distance(pose, inst) <= self.config.search.close_look_m

    def _near(self, pose: Pose, inst: MapInstance) -> bool:
        cx, cy = float(inst.centroid[0]), float(inst.centroid[1])
        return math.hypot(cx - pose.x, cy - pose.y) <= self.config.verify_radius

    # ------------------------------------------------------------ landmarks
    def context_score(
        self,
        lm: Landmark,
        by_id: Mapping[int, MapInstance],
        target: str,
        memory: EpisodeMemory,
    ) -> float:
        """A CS landmark's context score: the relatedness of the object it faces, plus the
        room-type bonus (``room_order``: the likelihood ratio; else 1 in a likely room),
        minus 2 when it is explored."""
        search = self.config.search
        s = 0.0
        if lm.target is not None and lm.target in by_id and self.scorer is not None:
            s += self.scorer.relatedness(by_id[lm.target].label, target)
        if search.room_order:
            s += room_score(lm.room_type, memory.room_probs, search.room_weight)
        elif lm.room_type in set(memory.likely_rooms or ()):
            s += 1.0
        if lm.explored:
            s -= 2.0
        return s

    def context_beats_frontier(
        self, cands: Candidates, view: MapView, target: str, memory: EpisodeMemory
    ) -> tuple[bool, str]:
        """``search.context_vs_frontier``: whether the best CS landmark's value (context
        score minus ``distance_weight`` per metre) beats the best BS landmark's (minus the
        same distance cost, minus 2 when explored; plus its ``beyond`` score when that is
        on), and a one-line reason."""
        graph = cands.graph
        cs, bs = cands.by_state["CS"], cands.by_state["BS"]
        if graph is None or not cs or not bs:
            return bool(cs), "related objects or rooms in view"
        search = self.config.search
        dist = _search_costs(
            graph, view.agent_pose, search.turn_m_per_rad if search.turn_in_context else 0.0
        )
        w = self.config.distance_weight
        by_id = {i.id: i for i in view.instances()}
        cs_best = max(self.context_score(lm, by_id, target, memory) - w * dist[lm.id] for lm in cs)
        extra: dict[int, float] = {}
        if self.config.search.beyond:
            extra = beyond_scores(
                bs, view.instances(), target, memory.room_probs, self.scorer, self.config.search
            )
        bs_best = max(
            extra.get(lm.id, 0.0) - w * dist[lm.id] - (2.0 if lm.explored else 0.0) for lm in bs
        )
        if cs_best > bs_best:
            return True, f"related objects or rooms in view (value {cs_best:.2f} > {bs_best:.2f})"
        return False, (
            f"related objects or rooms in view, but a frontier is worth more "
            f"({bs_best:.2f} >= {cs_best:.2f})"
        )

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
        search = self.config.search
        memory.scores = {}
        if search.turn_m_per_rad > 0.0 and (
            state == "BS" or (state == "CS" and search.turn_in_context)
        ):
            dist = _search_costs(graph, view.agent_pose, search.turn_m_per_rad)
        if state == "BS":
            if search.beyond:
                beyond = beyond_scores(
                    pool, view.instances(), target, memory.room_probs, self.scorer, search
                )
                memory.scores = beyond

                def value(lm: Landmark) -> float:
                    near = dist.get(lm.id, math.inf) - search.opening_bonus(lm)
                    return beyond.get(lm.id, 0.0) - w * near

                return sorted(pool, key=lambda lm: (lm.explored, -value(lm), lm.id))

            def path(lm: Landmark) -> float:  # metres, less the opening's worth
                return dist.get(lm.id, math.inf) - search.opening_bonus(lm)

            if search.nearest_frontier:
                return sorted(pool, key=lambda lm: (path(lm), lm.id))
            return sorted(pool, key=lambda lm: (lm.explored or search.pocket(lm), path(lm), lm.id))
        if state == "CS":
            by_id = {i.id: i for i in view.instances()}

            def score(lm: Landmark) -> float:
                return self.context_score(lm, by_id, target, memory)

            if search.room_order:
                memory.scores = {lm.id: score(lm) for lm in pool}
            return sorted(
                pool, key=lambda lm: (-(score(lm) - w * dist.get(lm.id, math.inf)), lm.id)
            )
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

            if search.cheap_views:
                sep = math.radians(search.min_view_sep_deg)
                return sorted(
                    pool,
                    key=lambda lm: (
                        novelty(lm) < sep,
                        dist.get(lm.id, math.inf) if novelty(lm) >= sep else -novelty(lm),
                        lm.id,
                    ),
                )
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

    def goal_done(self, decision: Decision, reached: bool = True) -> None:
        """Note that the agent reached ``decision``'s goal point or (``reached`` False) gave
        up on it: landmarks near it are no longer BS, CS, OT or CV candidates (instance goals
        are not noted); an instance given up ``give_up_after`` times is dropped."""
        inst = decision.instance
        if not reached and inst is not None and self.config.give_up_after > 0:
            n = self.memory.given_up.get(inst, 0) + 1
            self.memory.given_up[inst] = n
            if n >= self.config.give_up_after:
                log.info("policy: gave up on instance %d %d times: dropped", inst, n)
                self.memory.refuted.add(inst)
        if decision.goal_xy is not None and not decision.goal_is_instance:
            xy = (float(decision.goal_xy[0]), float(decision.goal_xy[1]))
            if reached and decision.state == "CS" and self.config.search.frontiers_after_context:
                self.memory.context_reached.append(xy)
            elif reached:
                self.memory.done.append(xy)
            else:
                self._gave_up_at(xy)
            g = self.memory.glimpse
            near = self.config.search.glimpse_radius_m
            if (
                g is not None
                and math.hypot(decision.goal_xy[0] - g[0], decision.goal_xy[1] - g[1]) <= near
            ):
                self.memory.glimpse = None  # looked closer (or could not): the glimpse is spent
        self.memory.committed = None
        if decision.state == "CV":
            self.memory.side_active = None
            if reached and decision.goal_is_instance and inst is not None:
                self.memory.close_done.add(inst)  # as close as the planner gets it
        if decision.state == "CS" and self.memory.context_goal is not None:
            self.memory.context_done.add(self.memory.context_goal)
            self.memory.context_goal = None

    def _track_close_look(self, instances: Sequence[MapInstance], pose: Pose) -> None:
        """``search.close_look_patience``, before a decision: end the close look under way
        (``memory.close_done``) after that many decisions without getting
        ``commit_progress_m`` nearer its instance."""
        mem, search = self.memory, self.config.search
        track = mem.close_track
        if search.close_look_patience == 0 or track is None:
            return
        iid, best, misses = track
        inst = next((i for i in instances if i.id == iid), None)
        if inst is None or iid in mem.close_done:
            mem.close_track = None
            return
        now = _footprint_distance(pose, inst)
        if now <= best - search.commit_progress_m:
            mem.close_track = (iid, now, 0)
            return
        misses += 1
        if misses >= search.close_look_patience:
            log.info("policy: close look at #%d no nearer in %d decisions: over", iid, misses)
            mem.close_done.add(iid)
            mem.close_track = None
            return
        mem.close_track = (iid, best, misses)

    def _close_look_after(
        self, decision: Decision, instances: Sequence[MapInstance], pose: Pose
    ) -> tuple[int, float, int] | None:
        """The close look to track after ``decision``: the one under way if the decision
        goes on with it, a fresh one for a new close look (a CV decision that goes to the
        instance itself), else None."""
        if self.config.search.close_look_patience == 0:
            return None
        iid = decision.instance
        if decision.state != "CV" or not decision.goal_is_instance or iid is None:
            return None
        old = self.memory.close_track
        if old is not None and old[0] == iid:
            return old
        inst = next((i for i in instances if i.id == iid), None)
        return None if inst is None else (iid, _footprint_distance(pose, inst), 0)

    def _reconsider(self, instances: Sequence[MapInstance], target: str) -> None:
        """``reconsider_refuted``: un-refute (once each) the refuted instances that the
        confirmation rule would confirm now, but not those dropped for failed approaches
        (``give_up_after``; :meth:`_retry_given_up` tries those again when near)."""
        mem = self.memory
        limit = self.config.give_up_after
        for inst in instances:
            if inst.id not in mem.refuted or inst.id in mem.reinstated:
                continue
            if limit > 0 and mem.given_up.get(inst.id, 0) >= limit:
                continue
            if inst.label == target and self.evidence.confirmed(inst, target, mem):
                log.info("policy: %s#%d refuted before, confirmed by new evidence", target, inst.id)
                mem.refuted.discard(inst.id)
                mem.reinstated.add(inst.id)

    def _undefer(self, instances: Sequence[MapInstance], target: str) -> None:
        """``refute_looks``: an instance refuted for now that has since gained a detection of
        the target is a candidate again, with a fresh verification (its looks counted
        afresh, a new close look and side views; once each). One merged away is forgotten:
        the survivor's own evidence is judged."""
        mem = self.memory
        if not mem.deferred:
            return
        by_id = {i.id: i for i in instances}
        for iid, count in list(mem.deferred.items()):
            inst = by_id.get(iid)
            if inst is None:  # merged into another: that one judges the evidence now
                del mem.deferred[iid]
                continue
            if inst.label_counts.get(target, 0) <= count:
                continue
            log.info("policy: %s#%d refuted for now, detected again: a candidate", target, iid)
            del mem.deferred[iid]
            mem.undeferred.add(iid)
            mem.refuted.discard(iid)
            mem.cv_since.pop(iid, None)
            mem.close_done.discard(iid)
            mem.side_views.pop(iid, None)
            mem.side_tried.pop(iid, None)

    def _unrefute_merged(self, merges: Sequence[tuple[int, int]]) -> None:
        """``merge_unrefutes``: for each ``(kept, removed)`` merge of the instance store not
        looked at yet, a refuted survivor that absorbed an unrefuted instance is no longer
        refuted (once each; not one dropped for failed approaches)."""
        mem = self.memory
        limit = self.config.give_up_after
        for keep, drop in merges[mem.merges_seen :]:
            if keep not in mem.refuted or drop in mem.refuted or keep in mem.reinstated:
                continue
            if limit > 0 and mem.given_up.get(keep, 0) >= limit:
                continue
            log.info("policy: #%d refuted before, absorbed #%d: judged again", keep, drop)
            mem.refuted.discard(keep)
            mem.reinstated.add(keep)
        mem.merges_seen = len(merges)

    def _retry_given_up(self, instances: Sequence[MapInstance], target: str, pose: Pose) -> None:
        """``retry_given_up_m``: un-drop (once each) the instances dropped for failed
        approaches that the confirmation rule confirms and the agent now stands near."""
        mem = self.memory
        limit = self.config.give_up_after
        for inst in instances:
            if inst.id not in mem.refuted or inst.id in mem.reinstated or limit == 0:
                continue
            if mem.given_up.get(inst.id, 0) < limit or inst.label != target:
                continue
            if _footprint_distance(pose, inst) > self.config.retry_given_up_m:
                continue
            if self.evidence.confirmed(inst, target, mem):
                log.info("policy: %s#%d given up before, near it again: retried", target, inst.id)
                mem.refuted.discard(inst.id)
                mem.reinstated.add(inst.id)
                mem.given_up[inst.id] = 0

    def _gave_up_at(self, xy: tuple[float, float]) -> None:
        """Note a goal point (world x, y m) given up without reaching it: done at once, or
        (``search.retry_failed``) failed, and done once given up ``search.retry_limit`` times
        within ``done_radius`` of it."""
        mem = self.memory
        if not self.config.search.retry_failed:
            mem.done.append(xy)
            return
        radius = self.config.done_radius
        before = sum(1 for x, y in mem.failed if math.hypot(xy[0] - x, xy[1] - y) <= radius)
        mem.failed.append(xy)
        if before + 1 >= self.config.search.retry_limit:
            mem.done.append(xy)

    @property
    def state(self) -> State:
        return self.memory.state

    def evidence_key(self, view: MapView, target: str) -> tuple[bool, bool]:
        """What a decision acts on of the target evidence: whether the evidence engine has a
        candidate for ``target`` (:meth:`EvidenceEngine.candidate`, with this episode's
        refutations and kept instances) and whether it is confirmed. Reads the map's
        instances without copying them."""
        instances = list(view.scene_graph.store)
        cand = self.evidence.candidate(instances, target, self.memory)
        return (
            cand is not None,
            cand is not None and self.evidence.confirmed(cand, target, self.memory),
        )

    def evidence_changed(self, view: MapView, target: str) -> bool:
        """Whether :meth:`evidence_key` differs from what it was after the last decision
        (``react``); False before the first decision."""
        last = self.memory.evidence_key
        return last is not None and self.evidence_key(view, target) != last

    def decide(self, view: MapView, target: str, step: int) -> Decision:
        """Take one decision from the current map."""
        mem = self.memory
        self.evidence.prepare(target, mem)
        self._track_commitment(view)
        instances = view.instances()
        radius = self.config.done_radius
        if self.config.reconsider_refuted:
            self._reconsider(instances, target)
        if self.config.merge_unrefutes:
            self._unrefute_merged(view.scene_graph.store.merges)
        if self.config.refute_looks > 0:
            self._undefer(instances, target)
        if self.config.retry_given_up_m > 0.0:
            self._retry_given_up(instances, target, view.agent_pose)
        self._track_close_look(instances, view.agent_pose)
        candidate = self.evidence.candidate(instances, target, mem)
        k = self.config.relevant_min_detections
        kv = self.config.relevant_min_views
        sep = self.config.view_separation_m
        fresh = self.config.search.context_fresh
        spare = self.config.search.unvisited_frontiers
        own = self.config.search.unvisited_own_m

        def candidates(candidate: MapInstance | None) -> Candidates:
            return Candidates(
                view.landmarks, target, instances, mem, candidate, radius, k, fresh, spare, own,
                kv, sep, self.config.hanging_share if self.config.context_hanging else 0.0,
            )  # fmt: skip

        cands = candidates(candidate)
        rounds = 2 if self.config.redecide_after_refute else 1
        reasons: list[str] = []
        for _ in range(rounds):
            state, reason = self.evidence.next_state(view, target, mem, candidate, cands)
            if state == "CS" and self.config.search.context_vs_frontier:
                ok, why = self.evidence.context_beats_frontier(cands, view, target, mem)
                if not ok:
                    state, reason = "BS", why
            reasons.append(reason)
            # a refutation inside next_state may change the candidate
            if candidate is None or candidate.id not in mem.refuted:
                break
            mem.verifying = None
            candidate = self.evidence.candidate(instances, target, mem)
            cands = candidates(candidate)
            if candidate is None:
                break
        reason = "; ".join(reasons)
        ranked = self.evidence.rank(state, cands, view, target, candidate, mem)
        if self.config.search.commit and state in ("BS", "CS"):
            state, ranked, reason = self._keep_goal(state, ranked, cands, reason)
        if self.config.search.glimpse and state in ("BS", "CS") and candidate is None:
            if self.config.search.partial_leads:
                self._accept_leads(instances)
                if mem.glimpse is None:
                    self._lead_as_glimpse(instances, target)
            state, ranked, reason = self._look_closer(state, ranked, view, reason, cands)
        decision = self._evidence_decision(step, state, ranked, candidate, cands, reason, view)
        if self.config.engine == "llm":
            decision = self._llm_decision(step, view, target, candidate, cands, decision)
        mem.side_goal = None
        mem.state = decision.state
        mem.verifying = decision.instance if decision.state == "CV" else None
        if mem.verifying is not None:
            mem.cv_since.setdefault(mem.verifying, step)
        stop = self.config.stop_state
        mem.confirming = decision.instance if decision.state == stop else None
        mem.context_goal = None
        if self.config.search.context_once and decision.state == "CS":
            mem.context_goal = self._related_target(view, decision, instances)
        if decision.instance is not None:
            mem.approached.add(decision.instance)
        mem.committed = self._commitment_after(decision, view)
        mem.close_track = self._close_look_after(decision, instances, view.agent_pose)
        if self.config.react:
            mem.evidence_key = self.evidence_key(view, target)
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
        side = self.memory.side_goal
        if state == "CV" and candidate is not None and side is not None:
            return Decision(
                step, state, None, side, candidate.id, False, reason, engine, candidates=cands.ids()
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

    def _near_goal(self, landmarks: Iterable[Landmark], x: float, y: float) -> Landmark | None:
        """The landmark nearest (x, y) within ``search.commit_radius_m`` (ties: lower id)."""
        return _nearest_landmark(landmarks, x, y, self.config.search.commit_radius_m)

    def _track_commitment(self, view: MapView) -> None:
        """``search.commit``, before a decision: note whether the agent got
        ``commit_progress_m`` nearer the kept goal; give it up (as a goal the planner gave up)
        after ``commit_patience`` decisions in a row without."""
        mem, search = self.memory, self.config.search
        graph = view.landmarks
        if not search.commit or mem.committed is None or graph is None:
            return
        prev, x, y, best, misses = mem.committed
        lm = self._near_goal(graph.landmarks(), x, y)
        if lm is None:
            mem.committed = None
            return
        now = _path_to(graph, lm.id, view.agent_pose)
        if now <= best - search.commit_progress_m:
            mem.committed = (prev, x, y, now, 0)
            return
        misses += 1
        if misses >= search.commit_patience:
            log.info(
                "policy: no nearer the %s goal (%.1f, %.1f) in %d decisions", prev, x, y, misses
            )
            self._gave_up_at((x, y))
            mem.committed = None
            return
        mem.committed = (prev, x, y, best, misses)

    def _commitment_after(
        self, decision: Decision, view: MapView
    ) -> tuple[State, float, float, float, int] | None:
        """The search goal to keep after ``decision``: the tracked one when the decision kept
        it (moved to the landmark's new position), a fresh one for a new BS or CS landmark
        goal, else None."""
        graph = view.landmarks
        if decision.state not in ("BS", "CS") or decision.landmark is None or graph is None:
            return None
        assert decision.goal_xy is not None
        gx, gy = float(decision.goal_xy[0]), float(decision.goal_xy[1])
        old = self.memory.committed
        radius = self.config.search.commit_radius_m
        if (
            old is not None
            and old[0] == decision.state
            and math.hypot(gx - old[1], gy - old[2]) <= radius
        ):
            return (decision.state, gx, gy, old[3], old[4])
        return (decision.state, gx, gy, _path_to(graph, decision.landmark, view.agent_pose), 0)

    def committed_landmark(self, cands: Candidates) -> tuple[State, Landmark] | None:
        """``search.commit``: the state of the current search goal and the landmark of that
        state's candidates nearest its goal point, if one lies within ``commit_radius_m``."""
        kept = self.memory.committed
        if not self.config.search.commit or kept is None or cands.graph is None:
            return None
        lm = self._near_goal(cands.by_state[kept[0]], kept[1], kept[2])
        return None if lm is None else (kept[0], lm)

    def _keep_goal(
        self, state: State, ranked: list[Landmark], cands: Candidates, reason: str
    ) -> tuple[State, list[Landmark], str]:
        """``search.commit``: a BS or CS decision keeps the current search goal (its state and
        the landmark at it) while that is still a candidate; else ``state`` and ``ranked``."""
        kept = self.committed_landmark(cands)
        if kept is None:
            return state, ranked, reason
        prev, lm = kept
        rest = [r for r in ranked if r.id != lm.id] if prev == state else []
        return prev, [lm, *rest], f"keep the current goal (landmark {lm.id}); {reason}"

    def note_glimpse(self, xy: tuple[float, float], score: float) -> None:
        """``search.glimpse``: remember a weak detection of the target at world ``xy`` (m)."""
        self.memory.glimpse = (float(xy[0]), float(xy[1]), float(score))

    def _accept_leads(self, instances: Sequence[MapInstance]) -> None:
        """``search.accept_leads``: the leads used so far that have ``confirm_views``
        distinct views become plausible (``memory.leads_accepted``)."""
        if not self.config.search.accept_leads:
            return
        mem = self.memory
        sep = self.config.view_separation_m
        for inst in instances:
            if inst.id in mem.leads_done and _views(inst, sep) >= self.config.confirm_views:
                mem.leads_accepted.add(inst.id)

    def _lead_as_glimpse(self, instances: Sequence[MapInstance], target: str) -> None:
        """``search.partial_leads``: make the best unused lead (a target-labelled instance
        seen only from its upper part: :class:`SearchConfig`) the pending glimpse."""
        limits = self.config.height_limits.get(target)
        if limits is None:
            return
        mem = self.memory
        lo, hi = limits

        def usable(inst: MapInstance) -> bool:
            bottom, top = float(inst.bbox_min[2]), float(inst.bbox_max[2])
            unused = inst.id not in mem.refuted and inst.id not in mem.leads_done
            return unused and bottom > lo and top <= hi

        lead = _best_evidence(instances, target, self.config.candidate_share, usable)
        if lead is None:
            return
        mem.leads_done.add(lead.id)
        cx, cy = float(lead.centroid[0]), float(lead.centroid[1])
        mem.glimpse = (cx, cy, float(lead.best_score(target)))
        low = float(lead.bbox_min[2])
        log.info("policy: %s#%d seen only from above %.2f m: a lead", target, lead.id, low)

    def _glimpse_landmark(self, view: MapView) -> tuple[int, float] | None:
        """``search.glimpse``: (landmark id, score) of the landmark nearest the latest glimpse
        of the target, as :meth:`_look_closer` chooses it, or None."""
        g = self.memory.glimpse
        if not self.config.search.glimpse or g is None or view.landmarks is None:
            return None
        lm = self._glimpse_target(view.landmarks, g[0], g[1])
        return None if lm is None else (lm.id, g[2])

    def _glimpse_target(self, graph: LandmarkGraph, gx: float, gy: float) -> Landmark | None:
        """The landmark nearest (gx, gy) within ``glimpse_radius_m`` and not within
        ``done_radius`` of a goal already reached or given up (ties: lower id)."""
        radius = self.config.done_radius
        fresh = [
            lm
            for lm in graph.landmarks()
            if all(
                math.hypot(lm.xy[0] - x, lm.xy[1] - y) > radius
                for x, y in (*self.memory.done, *self.memory.context_reached)
            )
        ]
        return _nearest_landmark(fresh, gx, gy, self.config.search.glimpse_radius_m)

    def _look_closer(
        self,
        state: State,
        ranked: list[Landmark],
        view: MapView,
        reason: str,
        cands: Candidates,
    ) -> tuple[State, list[Landmark], str]:
        """``search.glimpse``: Broad Search to the landmark nearest the latest glimpse of the
        target (within ``glimpse_radius_m``, not near a goal already reached or given up),
        which becomes one of Broad Search's candidates (``cands``) if it was not, so that the
        ``llm`` engine's landmark prompt offers it too; else ``state`` and ``ranked``."""
        g = self.memory.glimpse
        graph = view.landmarks
        if g is None or graph is None:
            return state, ranked, reason
        gx, gy, score = g
        lm = self._glimpse_target(graph, gx, gy)
        if lm is None:  # no landmark near it yet: the glimpse waits
            return state, ranked, reason
        if all(c.id != lm.id for c in cands.by_state["BS"]):
            cands.by_state["BS"].append(lm)
        return (
            "BS",
            [lm, *[r for r in ranked if r.id != lm.id]],
            (f"look closer at a glimpse of the target (score {score:.2f}); {reason}"),
        )

    def _related_target(
        self, view: MapView, decision: Decision, instances: Sequence[MapInstance]
    ) -> int | None:
        """The related instance that the landmark of a CS ``decision`` faces, if any."""
        graph = view.landmarks
        if graph is None or decision.landmark is None:
            return None
        target = graph.node(decision.landmark).target
        relevant = set(self.memory.relevant or ())
        for inst in instances:
            if inst.id == target and inst.label in relevant:
                return inst.id
        return None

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
            scores = self._prompt_scores(state, cands, view, target, candidate)
            kept = self.committed_landmark(cands)
            extra: dict[str, Any] = {}
            if scores:
                extra["scores"] = scores
            if kept is not None and kept[0] == state:
                extra["current"] = kept[1].id
            near = self._glimpse_landmark(view) if candidate is None else None
            if near is not None:
                extra["glimpse"] = near
            msgs2, schema2, offered = self.prompts.landmark_query(
                view, target, state, pool, list(mem.history), **extra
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

    def _prompt_scores(
        self,
        state: State,
        cands: Candidates,
        view: MapView,
        target: str,
        candidate: MapInstance | None,
    ) -> dict[int, float]:
        """The evidence engine's search scores of ``state``'s candidates (empty when no
        :class:`SearchConfig` score is on for it), for the landmark prompt."""
        search = self.config.search
        if not ((state == "BS" and search.beyond) or (state == "CS" and search.room_order)):
            return {}
        self.evidence.rank(state, cands, view, target, candidate, self.memory)
        return dict(self.memory.scores)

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
