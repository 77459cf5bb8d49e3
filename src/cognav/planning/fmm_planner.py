"""Fast Marching planner: geodesic distance field to a goal, turned into discrete actions.

Each :meth:`FMMPlanner.plan` call takes the agent's current map layers (plain arrays), its
pose and a goal (a world point or a boolean goal region) and returns one of the discrete
actions (``move_forward``, ``turn_left``, ``turn_right`` or ``stop``):

1. **Traversability.** Obstacles (the map's, plus the planner's own collision marks) are
   grown by the agent radius plus a safety margin (0.18 + 0.05 m, between 4 and 5 cells at
   5 cm). Unknown cells are traversable
   (optimistic planning, as in SemExp): the map fills in as the agent moves and the field is
   recomputed every call, so a path through unknown space is revised once a wall shows up
   there. ``unknown_traversable=False`` restricts paths to explored cells. The 3 x 3 cells
   around the agent are always traversable (it stands there).
2. **Stop region.** The goal cells grown by ``goal_radius`` (point goals: the disk of that
   radius), minus blocked cells. When nothing of that is traversable (a goal inside a large
   obstacle), the traversable cells nearest to the goal, within ``goal_radius`` of the
   nearest one, are the stop region, provided that nearest one is within
   ``max_goal_offset`` (1.5 m) of the goal; otherwise the goal is unreachable.
3. **Field.** The second-order fast-marching distance from the stop region over the
   traversable cells (a numba port of scikit-fmm's marcher that gives bit-identical values),
   on a window covering the agent, the goal and ``crop_margin`` metres around them, marched
   first only within a narrow band (twice the straight-line agent-goal distance plus 1 m),
   and on past it only if that does not reach the agent. The march stops as soon as the
   cells the planner reads (within the look-ahead and a forward step of the agent) are
   final, and is skipped when the agent is not connected to the stop region at all, so a
   step costs what the field around the agent needs, not the whole window. If the
   agent cannot reach the region in the window, the window grows to everything mapped
   (``unknown`` beyond it is open space anyway); if it still cannot, the obstacles are grown
   by only half the radius ("squeeze" through a gap narrowed by map noise); then collision
   marks within ``forget_radius`` of the agent are forgotten (they may wall it in) and both
   are tried again; then (``forget_all``) every mark. If that fails too, the goal is flagged
   unreachable. With ``margin_detour_m``, a field on which the safety margin lengthens the
   agent's path by more than that is replaced by the field without the margin.
4. **Action.** ``stop`` once the agent's cell is in the stop region or next to it, or
   within one step of it where no straight step in any heading gets closer (a stop region
   squeezed against an obstacle cannot always be entered in 0.25 m steps). Otherwise the field is
   descended from the agent's cell for ``lookahead`` metres to a sub-goal. The agent moves
   forward when the straight 0.25 m step is traversable and the sub-goal lies within half a
   turn (15 degrees) of its heading, or within 1.5 turns if the step still brings it at least
   half a step closer along the field; otherwise it turns (30 degrees per action) towards
   the sub-goal. When the sub-goal lies ahead but the step is blocked, it turns to the side
   whose step makes more progress; when neither side's step is open either and the step
   ahead keeps the agent's body (``agent_radius``) clear of every mapped obstacle, or after
   four alternating turns, it tries the step anyway.
5. **Collisions and getting stuck.** After a ``move_forward`` that collided, the cells just
   ahead of the agent are marked blocked in a planner-local collision map (a patch that
   widens with consecutive collisions), so the next field routes around. After 3
   consecutive collisions, or no progress over ``stuck_window`` calls of which at least half
   moved forward, the planner runs a recovery manoeuvre: turn ``recovery_turns`` times (90
   degrees by default) towards the freer side, then two steps forward; each further recovery
   in the episode turns more and alternates the side.

The planner holds only that per-episode recovery state; call :meth:`FMMPlanner.reset` at the
start of each episode.
"""

from __future__ import annotations

import functools
import math
import sys
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, ClassVar, TypeVar, cast

import cv2
import numba
import numpy as np
import numpy.typing as npt
from pydantic import Field
from scipy import ndimage

from cognav.core.config import Config
from cognav.core.frames import GridFrame
from cognav.core.types import Action, BoolArray, Pose, wrap_angle

__all__ = ["FMMPlanner", "PlanResult", "PlannerConfig"]

Goal = tuple[float, float] | BoolArray
#: A goal in map cells: an (M, M) bool mask, or one ``(row, col)`` cell (a point goal).
_GoalCells = BoolArray | tuple[int, int]
Window = tuple[int, int, int, int]
_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` keeping the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


def _jit_helper(fn: _F) -> _F:
    """:func:`_jit` without numba's reference counting, for the march's helpers, which it
    calls per cell and which allocate nothing: with it, every call of a function taking
    arrays costs an atomic increment and decrement per array (a fifth of the march)."""
    njit: Any = numba.njit  # the stubs do not know the flag
    return cast(_F, njit(cache=True, _nrt=False)(fn))


# ------------------------------------------------------------------ fast marching
#
# A port of scikit-fmm's second-order distance marcher (``skfmm.distance(phi, dx=1,
# order=2, narrow=band)`` on a masked ``phi`` that is 0 on the stop cells and 1 elsewhere):
# the same point updates, the same binary heap (so ties are broken in the same order) and
# the same narrow-band rule, operation for operation, so that its values are bit-identical
# to scikit-fmm's. What it adds is the stopping rule of the planner: the planner reads the
# field only within ``radius`` cells of the agent (the descent to the sub-goal and the
# forward steps), so the march stops as soon as every unmasked cell there is frozen, and
# the cells it has not frozen read ``inf``, as unreached ones do. It also emulates the
# planner's "narrow band first, everything if that does not reach the agent" in one march:
# the full march performs the same operations as the narrow one up to the band, so the
# march just carries on past the band while the agent's cell is not frozen.

_FAR = 0
_NARROW = 1
_FROZEN = 2
_MASK = 3
_MAX_DOUBLE = sys.float_info.max
_AA = 9.0 / 4.0
_ONE_THIRD = 1.0 / 3.0


@_jit_helper
def _update_point(
    i: int,
    row: int,
    col: int,
    h: int,
    w: int,
    flag: npt.NDArray[np.int8],
    dist: npt.NDArray[np.float64],
) -> float:
    """scikit-fmm's ``distanceMarcher::updatePointOrderTwo`` (dx = 1, phi > 0): the value
    of point ``i`` (at ``row``, ``col``) from its frozen neighbours; where its quadratic
    has no root, the first-order update (and where that has none, the position of its
    minimum)."""
    a = 0.0
    b = 0.0
    c = 0.0
    a1 = 0.0
    b1 = 0.0
    c1 = 0.0
    for dim in range(2):
        if dim == 0:
            pos = row
            size = h
            shift = w
        else:
            pos = col
            size = w
            shift = 1
        value1 = _MAX_DOUBLE
        value2 = _MAX_DOUBLE
        for j in (-1, 1):
            if 0 <= pos + j < size:
                naddr = i + j * shift
                if flag[naddr] == _FROZEN and abs(dist[naddr]) < abs(value1):
                    value1 = dist[naddr]
                    if 0 <= pos + 2 * j < size:
                        naddr2 = i + 2 * j * shift
                        if flag[naddr2] == _FROZEN and (
                            (dist[naddr2] <= value1 and value1 >= 0)
                            or (dist[naddr2] >= value1 and value1 <= 0)
                        ):
                            value2 = dist[naddr2]
        if value2 < _MAX_DOUBLE:
            tp = _ONE_THIRD * (4 * value1 - value2)
            a += 1.0 * _AA
            b -= 1.0 * 2 * _AA * tp
            c += 1.0 * _AA * (tp * tp)
        elif value1 < _MAX_DOUBLE:
            a += 1.0
            b -= 1.0 * 2 * value1
            c += 1.0 * (value1 * value1)
        # updatePointOrderOne's terms: the nearest frozen neighbour only
        if value1 < _MAX_DOUBLE:
            a1 += 1.0
            b1 -= 1.0 * 2 * value1
            c1 += 1.0 * (value1 * value1)
    c -= 1
    det = b * b - 4 * a * c
    if det >= 0:
        return (-b + math.sqrt(det)) / 2.0 / a
    c1 -= 1
    det = b1 * b1 - 4 * a1 * c1
    if det >= 0:
        return (-b1 + math.sqrt(det)) / 2.0 / a1
    return -b1 / (2.0 * a1)


@_jit_helper
def _sift_down(
    heap: npt.NDArray[np.int64],
    back: npt.NDArray[np.int64],
    hdist: npt.NDArray[np.float64],
    start: int,
    pos: int,
) -> None:
    item = heap[pos]
    while pos > start:
        parent_pos = (pos - 1) >> 1
        parent = heap[parent_pos]
        if hdist[item] < hdist[parent]:
            heap[pos] = parent
            back[parent] = pos
            pos = parent_pos
            continue
        break
    heap[pos] = item
    back[item] = pos


@_jit_helper
def _sift_up(
    heap: npt.NDArray[np.int64],
    back: npt.NDArray[np.int64],
    hdist: npt.NDArray[np.float64],
    length: int,
    pos: int,
) -> None:
    start = pos
    item = heap[pos]
    child = 2 * pos + 1
    while child < length:
        right = child + 1
        if right < length and not (hdist[heap[child]] < hdist[heap[right]]):
            child = right
        heap[pos] = heap[child]
        back[heap[child]] = pos
        pos = child
        child = 2 * pos + 1
    heap[pos] = item
    _sift_down(heap, back, hdist, start, pos)


@_jit_helper
def _connected(
    flag: npt.NDArray[np.int8],
    h: int,
    w: int,
    agent: int,
    seen: npt.NDArray[np.int8],
    qa: npt.NDArray[np.int64],
    qb: npt.NDArray[np.int64],
) -> bool:
    """Whether the agent's cell is 4-connected to a frozen (stop) cell through unmasked
    cells: a breadth-first search from both ends, one cell at a time from each, which ends
    when they meet or when either side runs out (so it costs about the smaller of the two
    components). The march reaches no cell outside the stop cells' component. ``seen``,
    ``qa`` and ``qb``: scratch space of at least ``h * w`` cells (``seen`` is cleared
    here)."""
    n = h * w
    seen[:n] = 0  # 1: from the stop cells, 2: from the agent
    na = 0
    for i in range(n):
        if flag[i] == _FROZEN:
            qa[na] = i
            seen[i] = 1
            na += 1
    if seen[agent] == 1:
        return True
    qb[0] = agent
    seen[agent] = 2
    nb = 1
    ha = 0
    hb = 0
    while ha < na and hb < nb:
        for side in range(2):
            if side == 0:
                i = qa[ha]
                ha += 1
                me = 1
            else:
                i = qb[hb]
                hb += 1
                me = 2
            row = i // w
            col = i - row * w
            for k in range(4):
                if k == 0:
                    if row == 0:
                        continue
                    j = i - w
                elif k == 1:
                    if row + 1 >= h:
                        continue
                    j = i + w
                elif k == 2:
                    if col == 0:
                        continue
                    j = i - 1
                else:
                    if col + 1 >= w:
                        continue
                    j = i + 1
                if flag[j] == _MASK:
                    continue
                if seen[j] == 0:
                    seen[j] = me
                    if me == 1:
                        qa[na] = j
                        na += 1
                    else:
                        qb[nb] = j
                        nb += 1
                elif seen[j] != me:
                    return True
    return False


class _MarchWork:
    """Scratch arrays of the march, kept between calls and grown as windows need: fresh
    arrays of a window's size cost more in page faults than the march itself."""

    def __init__(self) -> None:
        self.i8: npt.NDArray[np.int8] = np.zeros((2, 0), dtype=np.int8)
        self.i64: npt.NDArray[np.int64] = np.zeros((9, 0), dtype=np.int64)
        self.f64: npt.NDArray[np.float64] = np.zeros((2, 0), dtype=np.float64)

    def reserve(self, n: int) -> None:
        """Room for ``n`` cells (the arrays grow by at least a half when they grow)."""
        if self.i8.shape[1] < n:
            cap = max(n, self.i8.shape[1] * 3 // 2)
            self.i8 = np.zeros((2, cap), dtype=np.int8)
            self.i64 = np.zeros((9, cap), dtype=np.int64)
            self.f64 = np.zeros((2, cap), dtype=np.float64)


def _march_kernel(
    blocked: npt.NDArray[np.bool_],
    stop: npt.NDArray[np.bool_],
    band: float,
    agent_r: int,
    agent_c: int,
    radius: int,
    work: _MarchWork | None = None,
) -> npt.NDArray[np.float64]:
    """Distance (cells) from the ``stop`` cells over the cells not ``blocked``; ``inf``
    where not frozen.

    ``band`` > 0: march only up to that value (scikit-fmm's ``narrow``), and past it while
    the agent's cell ``(agent_r, agent_c)`` is not frozen (``agent_r < 0``: no agent, stop
    at the band); ``band`` < 0: march only up to ``-band``, frozen agent or not (a cap: the
    caller only wants values below it). ``radius`` >= 0: stop once every unmasked cell
    within that many cells (chessboard) of the agent is frozen. With an agent that the
    march cannot reach (not 4-connected to a stop cell), only the stop cells are set: the
    caller needs no more.
    ``work``: scratch space to use (and grow); a fresh one when None."""
    if work is None:
        work = _MarchWork()
    work.reserve(blocked.size)
    out: npt.NDArray[np.float64] = _march_core(
        np.ascontiguousarray(blocked, dtype=np.bool_),
        np.ascontiguousarray(stop, dtype=np.bool_),
        float(band),
        int(agent_r),
        int(agent_c),
        int(radius),
        work.i8,
        work.i64,
        work.f64,
    )
    return out


@_jit
def _march_core(
    blocked: npt.NDArray[np.bool_],
    stop: npt.NDArray[np.bool_],
    band: float,
    agent_r: int,
    agent_c: int,
    radius: int,
    wi8: npt.NDArray[np.int8],
    wi64: npt.NDArray[np.int64],
    wf64: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """:func:`_march_kernel` on the scratch rows ``wi8`` (2, >= n), ``wi64`` (9, >= n) and
    ``wf64`` (2, >= n) for the n cells of the window."""
    h, w = blocked.shape
    n = h * w
    flag = wi8[0]
    dist = np.full(n, np.inf)
    tent = wf64[0]
    bl = blocked.ravel()
    st = stop.ravel()
    n_stop = 0
    for i in range(n):
        if bl[i]:
            flag[i] = _MASK
        elif st[i]:
            flag[i] = _FROZEN
            dist[i] = 0.0
            n_stop += 1
        else:
            flag[i] = _FAR
    agent = agent_r * w + agent_c if agent_r >= 0 else -1
    # cells of the agent's neighbourhood still to freeze
    left = -1
    r0 = r1 = c0 = c1 = 0
    if agent >= 0 and radius >= 0:
        r0, r1 = max(agent_r - radius, 0), min(agent_r + radius + 1, h)
        c0, c1 = max(agent_c - radius, 0), min(agent_c + radius + 1, w)
        left = 0
        for r in range(r0, r1):
            for c in range(c0, c1):
                if flag[r * w + c] == _FAR:
                    left += 1
        if left == 0:
            return dist.reshape(h, w)
    if n_stop == 0 or (agent >= 0 and not _connected(flag, h, w, agent, wi8[1], wi64[0], wi64[1])):
        return dist.reshape(h, w)  # the march would not reach the agent
    # initalizeNarrow: far points next to a frozen one, in flat order
    cand = np.empty(4 * n_stop, dtype=np.int64)
    k = 0
    for i in range(n):
        if flag[i] == _FROZEN:
            row = i // w
            col = i - row * w
            if row > 0 and flag[i - w] == _FAR:
                cand[k] = i - w
                k += 1
            if row + 1 < h and flag[i + w] == _FAR:
                cand[k] = i + w
                k += 1
            if col > 0 and flag[i - 1] == _FAR:
                cand[k] = i - 1
                k += 1
            if col + 1 < w and flag[i + 1] == _FAR:
                cand[k] = i + 1
                k += 1
    cand = np.sort(cand[:k])
    heap = wi64[0]  # heap position -> list index
    back = wi64[1]  # list index -> heap position
    hdist = wf64[1]  # list index -> value
    haddr = wi64[2]  # list index -> grid address
    ptr = wi64[3]  # grid address -> list index
    length = 0
    listed = 0
    last = -1
    for q in range(k):
        i = cand[q]
        if i == last:
            continue
        last = i
        flag[i] = _NARROW
        row = i // w
        d = _update_point(i, row, i - row * w, h, w, flag, dist)
        tent[i] = d
        heap[length] = listed
        haddr[listed] = i
        hdist[listed] = abs(d)
        back[listed] = length
        ptr[i] = listed
        listed += 1
        length += 1
        _sift_down(heap, back, hdist, 0, length - 1)
    frozen = wi64[4]
    frozen_r = wi64[5]
    frozen_c = wi64[6]
    while length > 0:
        loc = heap[0]
        value = hdist[loc]
        addr = haddr[loc]
        heap[0] = heap[length - 1]
        back[heap[0]] = 0
        length -= 1
        _sift_up(heap, back, hdist, length, 0)
        if band != 0 and abs(value) > abs(band):
            if band < 0 or agent < 0 or flag[agent] == _FROZEN:
                break
            band = 0.0  # the full march does what the narrow one did so far: go on
        n_frozen = 0
        while True:
            flag[addr] = _FROZEN
            dist[addr] = tent[addr]
            row = addr // w
            col = addr - row * w
            frozen[n_frozen] = addr
            frozen_r[n_frozen] = row
            frozen_c[n_frozen] = col
            n_frozen += 1
            if left > 0 and r0 <= row < r1 and c0 <= col < c1:
                left -= 1
            if length > 0 and value == hdist[heap[0]]:
                loc = heap[0]
                addr = haddr[loc]
                heap[0] = heap[length - 1]
                back[heap[0]] = 0
                length -= 1
                _sift_up(heap, back, hdist, length, 0)
            else:
                break
        if left == 0:
            break
        for q in range(n_frozen):
            addr = frozen[q]
            row = frozen_r[q]
            col = frozen_c[q]
            for dim in range(2):
                if dim == 0:
                    pos = row
                    size = h
                    shift = w
                else:
                    pos = col
                    size = w
                    shift = 1
                for j in (-1, 1):
                    if 0 <= pos + j < size:
                        naddr = addr + j * shift
                        if dim == 0:
                            nrow = row + j
                            ncol = col
                        else:
                            nrow = row
                            ncol = col + j
                        f = flag[naddr]
                        if f == _NARROW:
                            d = _update_point(naddr, nrow, ncol, h, w, flag, dist)
                            if d != 0:
                                # heap::set
                                li = ptr[naddr]
                                old = hdist[li]
                                hp = back[li]
                                hdist[li] = abs(d)
                                if abs(d) > old:
                                    _sift_up(heap, back, hdist, length, hp)
                                if hdist[heap[hp]] == abs(d):
                                    _sift_down(heap, back, hdist, 0, hp)
                                tent[naddr] = d
                        elif f == _FAR:
                            d = _update_point(naddr, nrow, ncol, h, w, flag, dist)
                            if d != 0:
                                tent[naddr] = d
                                flag[naddr] = _NARROW
                                heap[length] = listed
                                haddr[listed] = naddr
                                hdist[listed] = abs(d)
                                back[listed] = length
                                ptr[naddr] = listed
                                listed += 1
                                length += 1
                                _sift_down(heap, back, hdist, 0, length - 1)
                        # the far point of the second-order stencil, over a frozen one
                        if f == _FROZEN and 0 <= pos + 2 * j < size:
                            naddr2 = addr + 2 * j * shift
                            if flag[naddr2] == _NARROW:
                                if dim == 0:
                                    d = _update_point(naddr2, row + 2 * j, col, h, w, flag, dist)
                                else:
                                    d = _update_point(naddr2, row, col + 2 * j, h, w, flag, dist)
                                if d != 0:
                                    li = ptr[naddr2]
                                    old = hdist[li]
                                    hp = back[li]
                                    hdist[li] = abs(d)
                                    if abs(d) > old:
                                        _sift_up(heap, back, hdist, length, hp)
                                    if hdist[heap[hp]] == abs(d):
                                        _sift_down(heap, back, hdist, 0, hp)
                                    tent[naddr2] = d
    return dist.reshape(h, w)


class PlannerConfig(Config):
    """Planner settings; lengths in metres, angles in degrees.

    ``agent_radius``: obstacle growth; ``forward_step`` / ``turn_angle``: the simulator's
    action sizes; ``goal_radius``: stop within this distance of the goal; ``crop_margin``:
    margin of the planning window around agent and goal; ``lookahead``: distance of the
    sub-goal along the descent path; ``unknown_traversable``: plan through unknown cells;
    ``stuck_window`` / ``stuck_distance``: no progress (moved less than that over that many
    calls) triggers recovery; ``max_consecutive_collisions``: so do that many collisions in a
    row; ``collision_depth``: length (along the heading) of a collision patch, which starts
    at ``agent_radius`` ahead of the agent with half-width ``collision_half_width`` (plus
    that much per further consecutive collision, up to 3 times); ``recovery_turns``: turns of
    the first recovery manoeuvre; ``max_goal_offset``: how far from a blocked goal the
    nearest traversable cells may lie to serve as its stop region; ``safety_margin``: extra
    obstacle growth beyond the agent radius (keeps paths off walls); ``forget_radius``: when
    no path exists, collision marks this close to the agent are dropped and planning retried;
    ``forget_all``: when there is still none, every collision mark is dropped and planning
    retried once more (the failure analysis found marks 3 m away closing the only doorway
    out of a room, and the agent turning in place for 350 steps, Benevolence 0001).
    ``stall_window`` / ``stall_distance``: when the agent has stayed within
    ``stall_distance`` of one spot over the last ``stall_window`` calls (recoveries
    included), the result says ``stalled``: the planner cannot get it any closer, and the
    agent should settle for where it stands or choose another goal (0 turns it off).
    ``progress_window`` / ``progress_distance``: the result also says ``stalled`` when the
    geodesic distance to one goal has not fallen ``progress_distance`` below its best for
    ``progress_window`` calls: the agent moves but does not get closer (a goal seen
    through a gap that the map keeps closing, a route that keeps changing). A goal is the
    same while the centre of its bounding box stays within ``progress_reset_m`` of where it
    was when counting started (0 turns it off; 60 by default since
    configs/ablation_stop.yaml, where it tied fbe's SR and gained it SPL and changed no
    CogNav episode).
    ``goal_clearance``: for a region goal (an object's cells, which the map also holds as
    obstacle), ``goal_radius`` is measured from the obstacle growth around it rather than
    from its cells: the stop region is the free cells within ``goal_radius`` plus the growth
    (``agent_radius + safety_margin``) of the region. Off, the stop region is the free cells
    within ``goal_radius`` (0.25 m) of the object, a band one or two cells wide outside the
    0.23 m growth that the object's own cells and anything standing near it block, so an
    agent half a metre from its target can be sent round a wall to a stop cell on the far
    side. On by default: on 50 training episodes (configs/ablation_clearance.yaml) it took
    CogNav from 62 % / 21.0 % (SR / SPL) to 66 % / 26.1 % and fbe from 58 % / 24.9 % to
    58 % / 26.0 %.
    ``margin_detour_m``: when the safety margin makes the agent's path to the goal more
    than this many metres longer than the path without it (a doorway or a bathroom's way
    in that the margin's growth closes, and a long way round through unknown space), the
    field without the margin is used for that step (None: never). The field without the
    margin is marched only when the path with it exceeds the straight-line distance by
    more than this, so open space costs nothing extra. The failure analysis of session 19
    found it in toilets: in Stockman 0004 the margin closed the narrow way into the
    bathroom and the planner sent the agent on an 11 m detour, 2.6 m without it.

    Ranges: ``turn_angle`` in (0, 180); ``forward_step``, ``goal_radius``, ``lookahead``,
    ``stuck_distance``, ``collision_depth``, ``collision_half_width`` and ``max_goal_offset``
    > 0; ``agent_radius``, ``crop_margin``, ``safety_margin``, ``forget_radius`` and
    ``margin_detour_m`` >= 0;
    ``stuck_window``, ``max_consecutive_collisions`` and ``recovery_turns`` >= 1.

    Raises:
        ConfigError: naming the field (``planner.<field>``), for a bad value or key.
    """

    _section: ClassVar[str] = "planner"

    agent_radius: float = Field(default=0.18, ge=0)
    forward_step: float = Field(default=0.25, gt=0)
    turn_angle: float = Field(default=30.0, gt=0, lt=180)
    goal_radius: float = Field(default=0.25, gt=0)
    crop_margin: float = Field(default=3.0, ge=0)
    lookahead: float = Field(default=0.5, gt=0)
    unknown_traversable: bool = True
    stuck_window: int = Field(default=8, ge=1)
    stuck_distance: float = Field(default=0.1, gt=0)
    max_consecutive_collisions: int = Field(default=3, ge=1)
    collision_depth: float = Field(default=0.1, gt=0)
    collision_half_width: float = Field(default=0.1, gt=0)
    recovery_turns: int = Field(default=3, ge=1)
    max_goal_offset: float = Field(default=1.5, gt=0)
    safety_margin: float = Field(default=0.05, ge=0)
    forget_radius: float = Field(default=1.0, ge=0)
    forget_all: bool = True
    stall_window: int = Field(default=30, ge=0)
    stall_distance: float = Field(default=0.3, gt=0)
    progress_window: int = Field(default=60, ge=0)
    progress_distance: float = Field(default=0.5, gt=0)
    progress_reset_m: float = Field(default=1.0, gt=0)
    goal_clearance: bool = True
    margin_detour_m: float | None = Field(default=2.0, ge=0)


@dataclass(frozen=True)
class PlanResult:
    """One planning step.

    ``action``: what to do now; ``reached``: the agent has arrived (``action`` is ``stop``):
    it is in the stop region or within one cell of it, or within one forward step of it with
    no straight step in any heading bringing it closer; ``distance_m``: geodesic distance
    (metres) from the agent to the stop region (0 inside it), ``inf`` when unreachable;
    ``unreachable``: no path exists even when squeezing (``action`` is then ``turn_left``, to
    look around; choose another goal); ``subgoal``: world ``(x, y)`` the agent is steering
    to, if any; ``recovering``: the action comes from a collision/stuck recovery manoeuvre;
    ``stalled``: the agent has not left a ``stall_distance`` disc over the last
    ``stall_window`` calls, or has not got ``progress_distance`` closer to the goal over
    the last ``progress_window`` calls (reported once, then the count starts again).
    """

    action: Action
    reached: bool
    distance_m: float
    unreachable: bool
    subgoal: tuple[float, float] | None = None
    recovering: bool = False
    stalled: bool = False


def distance_to_cells(
    rows: npt.ArrayLike, cols: npt.ArrayLike, frame: GridFrame, x: float, y: float
) -> float:
    """Straight-line distance (m) from world ``(x, y)`` to the nearest of the cells
    ``(rows, cols)`` of ``frame`` (their centres; ``inf`` for no cell)."""
    wx, wy = frame.cells_to_world(rows, cols)
    if wx.size == 0:
        return math.inf
    return float(np.hypot(wx - x, wy - y).min())


@functools.lru_cache(maxsize=16)
def _disk(radius_cells: float) -> npt.NDArray[np.uint8]:
    """The (2r + 1, 2r + 1) uint8 disk of ``radius_cells`` (cached, read-only)."""
    r = int(math.floor(radius_cells))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disk = (yy * yy + xx * xx) <= radius_cells * radius_cells + 1e-9
    out = np.asarray(disk, dtype=np.uint8)
    out.flags.writeable = False
    return out


def _dilate(mask: BoolArray, radius_cells: float) -> BoolArray:
    if radius_cells < 1.0 or not mask.any():
        return mask.copy()
    out = cv2.dilate(mask.astype(np.uint8), _disk(radius_cells))
    return np.asarray(out > 0, dtype=np.bool_)


def _dilate_local(mask: BoolArray, radius_cells: float) -> tuple[BoolArray, Window | None]:
    """:func:`_dilate` of a mask, dilating only the set cells' bounding box grown by the
    radius (nothing beyond it can be set), and that box as slice bounds (None when the mask
    came back as a copy)."""
    if radius_cells < 1.0 or not mask.any():
        return mask.copy(), None
    h, w = mask.shape
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    r = int(math.floor(radius_cells))
    a0, a1 = max(int(rows[0]) - r, 0), min(int(rows[-1]) + r + 1, h)
    b0, b1 = max(int(cols[0]) - r, 0), min(int(cols[-1]) + r + 1, w)
    out = np.zeros((h, w), dtype=np.bool_)
    grown = cv2.dilate(mask[a0:a1, b0:b1].astype(np.uint8), _disk(radius_cells))
    out[a0:a1, b0:b1] = grown > 0
    return out, (a0, a1, b0, b1)


def _goal_window(goal: _GoalCells, window: Window) -> BoolArray:
    """The goal's cells in ``window`` as an (h, w) bool mask (a view of a mask goal)."""
    r0, r1, c0, c1 = window
    if isinstance(goal, np.ndarray):
        return goal[r0:r1, c0:c1]
    out = np.zeros((r1 - r0, c1 - c0), dtype=np.bool_)
    r, c = goal
    if r0 <= r < r1 and c0 <= c < c1:
        out[r - r0, c - c0] = True
    return out


@dataclass(frozen=True, eq=False)
class _Field:
    """A distance field on a window: ``dist`` (h, w) float64 cells (inf where unreachable),
    ``blocked`` (h, w) bool, ``stop`` (h, w) bool stop region, ``window`` its placement,
    ``straight`` the straight-line distance (cells) from the agent to the stop region."""

    dist: npt.NDArray[np.float64]
    blocked: BoolArray
    stop: BoolArray
    window: Window
    straight: float


class _FieldCache:
    """The last few marches, keyed by everything a march depends on (the blocked and stop
    cells of the window, the band, the agent's cell and the read radius): an agent turning
    on the spot, or asking for the same goal twice in a step, plans on identical inputs,
    and then gets the same (read-only) field back without marching again."""

    size = 8

    def __init__(self) -> None:
        self._entries: deque[
            tuple[tuple[Any, ...], BoolArray, BoolArray, npt.NDArray[np.float64]]
        ] = deque(maxlen=self.size)
        #: Calls answered from the cache, and all calls (since construction).
        self.hits = 0
        self.calls = 0
        self._work = _MarchWork()

    def clear(self) -> None:
        self._entries.clear()

    def march(
        self, blocked: BoolArray, stop: BoolArray, band: float, ar: int, ac: int, radius: int
    ) -> npt.NDArray[np.float64]:
        key = (blocked.shape, band, ar, ac, radius)
        self.calls += 1
        for k, b, s, dist in self._entries:
            if k == key and np.array_equal(b, blocked) and np.array_equal(s, stop):
                self.hits += 1
                return dist
        dist = _march_kernel(blocked, stop, band, ar, ac, radius, self._work)
        dist.flags.writeable = False
        self._entries.append((key, blocked.copy(), stop.copy(), dist))
        return dist


_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass
class _Progress:
    """``progress_window`` bookkeeping: the goal's box centre (world m) when counting
    started, the best geodesic distance (m) to it since, and calls since that best."""

    x: float
    y: float
    best: float
    calls: int


class FMMPlanner:
    """Fast Marching planner to discrete actions (see the module docstring)."""

    def __init__(self, config: PlannerConfig | None = None) -> None:
        self.config = config or PlannerConfig()
        self._collision: BoolArray | None = None
        self._frame: GridFrame | None = None
        self._last_action: Action | None = None
        self._consecutive = 0
        self._recovery: deque[Action] = deque()
        self._recoveries = 0
        self._history: deque[tuple[float, float, bool]] = deque()
        self._actions: deque[Action] = deque(maxlen=4)
        self._fields = _FieldCache()
        self._spots: deque[tuple[float, float]] = deque()
        self._progress: _Progress | None = None
        self._no_progress_now = False

    def reset(self) -> None:
        """Forget the collision map and the recovery state (call at each episode start)."""
        self._collision = None
        self._frame = None
        self._last_action = None
        self._consecutive = 0
        self._recovery.clear()
        self._recoveries = 0
        self._history.clear()
        self._actions.clear()
        self._fields.clear()
        self._spots.clear()
        self._progress = None

    @property
    def collision_map(self) -> BoolArray | None:
        """(M, M) bool cells the planner marked blocked after collisions (None before the
        first :meth:`plan`)."""
        return self._collision

    # ------------------------------------------------------------------ plan
    def plan(
        self,
        obstacle: BoolArray,
        explored: BoolArray,
        pose: Pose,
        goal: Goal,
        frame: GridFrame,
        collided: bool = False,
    ) -> PlanResult:
        """The next action towards ``goal``.

        Args:
            obstacle: (M, M) bool obstacle cells of the agent's map.
            explored: (M, M) bool explored cells (used only with
                ``unknown_traversable=False``).
            pose: the agent's world pose.
            goal: a world ``(x, y)`` point in metres, or an (M, M) bool goal region.
            frame: the map's grid frame.
            collided: the last observation's collision flag.

        Raises:
            ValueError: for layers or a goal mask that do not match ``frame``, an empty goal
                mask, or a goal point or agent outside the map.
        """
        shape = frame.shape
        if obstacle.shape != shape or explored.shape != shape:
            raise ValueError(
                f"obstacle {obstacle.shape} / explored {explored.shape} must match the frame "
                f"{shape}"
            )
        agent = frame.to_cell(pose.x, pose.y)
        if not frame.inside(*agent):
            raise ValueError(f"agent at ({pose.x:.2f}, {pose.y:.2f}) is outside the map")
        if self._collision is None or self._frame != frame:
            self._collision = np.zeros(shape, dtype=np.bool_)
            self._frame = frame
        goal_mask, goal_box = self._goal_region(goal, frame)
        self._no_progress_now = False
        self._observe(pose, collided, frame)
        self._spots.append((pose.x, pose.y))
        while len(self._spots) > max(self.config.stall_window, 1):
            self._spots.popleft()

        fld = self._field(obstacle, explored, agent, goal_mask, goal_box, frame)
        res = frame.resolution
        if fld is None:
            return self._emit(
                PlanResult(Action.TURN_LEFT, reached=False, distance_m=math.inf, unreachable=True)
            )
        ar, ac = agent[0] - fld.window[0], agent[1] - fld.window[2]
        d_agent = float(fld.dist[ar, ac])
        self._no_progress_now = self._no_progress(goal_box, frame, d_agent * res)
        if self._arrived(fld, (ar, ac), pose, frame):
            self._recovery.clear()
            return self._emit(
                PlanResult(Action.STOP, reached=True, distance_m=d_agent * res, unreachable=False)
            )
        sub = self._subgoal(fld, (ar, ac))
        sx, sy = frame.to_world(sub[0] + fld.window[0], sub[1] + fld.window[2])
        err = (
            wrap_angle(math.atan2(sy - pose.y, sx - pose.x) - pose.yaw) if sub != (ar, ac) else 0.0
        )
        if self._recovery:
            action = self._recovery.popleft()
            return self._emit(
                PlanResult(
                    action,
                    reached=False,
                    distance_m=d_agent * res,
                    unreachable=False,
                    subgoal=(sx, sy),
                    recovering=True,
                )
            )
        if self._needs_recovery():
            self._start_recovery(err, fld, (ar, ac), pose, frame)
            action = self._recovery.popleft()
            return self._emit(
                PlanResult(
                    action,
                    reached=False,
                    distance_m=d_agent * res,
                    unreachable=False,
                    subgoal=(sx, sy),
                    recovering=True,
                )
            )
        turn = math.radians(self.config.turn_angle)
        half_turn = turn / 2.0 + 1e-6
        ahead = self._step_cost(fld, pose, pose.yaw, frame)
        progress = ahead <= d_agent - 0.5 * self.config.forward_step / res
        if ahead < math.inf and (abs(err) <= half_turn or (abs(err) <= 1.5 * turn and progress)):
            action = Action.MOVE_FORWARD
        elif abs(err) <= half_turn:
            # The path leads ahead but the straight step is blocked: turn to the heading
            # whose step makes more progress. When no straight step is open on either side
            # either, and the step ahead keeps the agent's body clear of every mapped
            # obstacle (only the safety margin grown around a wall is in the way, and the
            # path bends out of it), a turn would only be undone by the next call: step
            # ahead, as four alternating turns would end up doing.
            left = self._step_cost(fld, pose, pose.yaw + turn, frame)
            right = self._step_cost(fld, pose, pose.yaw - turn, frame)
            if self._oscillating() or (
                left == right == math.inf and self._body_clear(obstacle, pose, frame)
            ):
                action = Action.MOVE_FORWARD
            elif left != right:
                action = Action.TURN_LEFT if left < right else Action.TURN_RIGHT
            else:
                action = Action.TURN_LEFT if err >= 0 else Action.TURN_RIGHT
        else:
            action = Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT
        return self._emit(
            PlanResult(
                action, reached=False, distance_m=d_agent * res, unreachable=False, subgoal=(sx, sy)
            )
        )

    def _emit(self, result: PlanResult) -> PlanResult:
        self._last_action = result.action
        self._actions.append(result.action)
        if not result.reached:
            stalled = self._stalled()
            if stalled or self._no_progress_now:
                result = replace(result, stalled=True)
        return result

    def _no_progress(self, goal_box: Window, frame: GridFrame, distance_m: float) -> bool:
        """``progress_window``: whether ``distance_m`` (the geodesic distance to the goal
        whose bounding box is ``goal_box``) has not fallen ``progress_distance`` below its
        best over the last ``progress_window`` calls with that goal (then counting starts
        again from here)."""
        n = self.config.progress_window
        if n <= 0 or not math.isfinite(distance_m):
            return False
        r0, r1, c0, c1 = goal_box
        cx, cy = frame.to_world((r0 + r1 - 1) / 2.0, (c0 + c1 - 1) / 2.0)
        p = self._progress
        if p is None or math.hypot(cx - p.x, cy - p.y) > self.config.progress_reset_m:
            self._progress = _Progress(float(cx), float(cy), distance_m, 0)
            return False
        if distance_m < p.best - self.config.progress_distance:
            p.best, p.calls = distance_m, 0
            return False
        p.calls += 1
        if p.calls >= n:
            p.best, p.calls = distance_m, 0
            return True
        return False

    def _stalled(self) -> bool:
        """Whether the last ``stall_window`` calls all stood within ``stall_distance`` of
        the first of them (then the count starts again)."""
        n = self.config.stall_window
        if n <= 0 or len(self._spots) < n:
            return False
        x0, y0 = self._spots[0]
        if all(math.hypot(x - x0, y - y0) <= self.config.stall_distance for x, y in self._spots):
            self._spots.clear()
            return True
        return False

    # ------------------------------------------------------------ goal region
    def _goal_region(self, goal: Goal, frame: GridFrame) -> tuple[_GoalCells, Window]:
        """The goal as an (M, M) mask or, for a point, its cell, and its bounding window
        (row/col slice bounds)."""
        if isinstance(goal, np.ndarray):
            if goal.shape != frame.shape:
                raise ValueError(f"goal mask {goal.shape} does not match the frame {frame.shape}")
            mask = np.asarray(goal, dtype=np.bool_)
            rows = np.flatnonzero(mask.any(axis=1))
            if rows.size == 0:
                raise ValueError("goal mask is empty")
            cols = np.flatnonzero(mask.any(axis=0))
            return mask, (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)
        gx, gy = float(goal[0]), float(goal[1])
        r, c = frame.to_cell(gx, gy)
        if not frame.inside(r, c):
            raise ValueError(f"goal ({gx:.2f}, {gy:.2f}) is outside the map")
        return (r, c), (r, r + 1, c, c + 1)

    # ------------------------------------------------------------------ field
    def _field(
        self,
        obstacle: BoolArray,
        explored: BoolArray,
        agent: tuple[int, int],
        goal: _GoalCells,
        goal_box: Window,
        frame: GridFrame,
    ) -> _Field | None:
        cfg = self.config
        res = frame.resolution
        h, w = frame.shape
        rad = (cfg.agent_radius + cfg.safety_margin) / res
        margin = int(math.ceil(cfg.crop_margin / res)) + int(math.ceil(cfg.goal_radius / res))
        ar, ac = agent
        r0 = min(ar, goal_box[0]) - margin
        r1 = max(ar + 1, goal_box[1]) + margin
        c0 = min(ac, goal_box[2]) - margin
        c1 = max(ac + 1, goal_box[3]) + margin
        crop = (max(r0, 0), min(r1, h), max(c0, 0), min(c1, w))
        fld = self._solve(obstacle, explored, agent, goal, crop, rad, frame)
        if fld is not None and np.isfinite(fld.dist[ar - crop[0], ac - crop[2]]):
            return self._margin_detour(fld, obstacle, explored, agent, goal, frame)
        # Grow the window to everything mapped (beyond it lies unknown, open space).
        known = obstacle | explored | self._collision_map()
        rows = np.flatnonzero(known.any(axis=1))
        cols = np.flatnonzero(known.any(axis=0))
        if rows.size:
            r0, r1 = min(r0, int(rows[0]) - margin), max(r1, int(rows[-1]) + 1 + margin)
            c0, c1 = min(c0, int(cols[0]) - margin), max(c1, int(cols[-1]) + 1 + margin)
        wide = (max(r0, 0), min(r1, h), max(c0, 0), min(c1, w))
        squeeze = cfg.agent_radius / 2.0 / res
        attempts = [(wide, rad), (wide, squeeze)]
        if wide == crop:
            attempts = attempts[1:]
        for window, radius in attempts:
            fld = self._solve(obstacle, explored, agent, goal, window, radius, frame)
            if fld is not None and np.isfinite(fld.dist[ar - window[0], ac - window[2]]):
                if radius == rad:
                    return self._margin_detour(fld, obstacle, explored, agent, goal, frame)
                return fld
        # Collision marks can wall the agent in: forget those near it and try once more;
        # with ``forget_all``, then forget every mark (one can close the only doorway).
        forgets: list[Callable[[], bool]] = [lambda: self._forget_collisions(agent, frame)]
        if cfg.forget_all:
            forgets.append(self._forget_all_collisions)
        for forget in forgets:
            if not forget():
                continue
            for window, radius in ((wide, rad), (wide, squeeze)):
                fld = self._solve(obstacle, explored, agent, goal, window, radius, frame)
                if fld is not None and np.isfinite(fld.dist[ar - window[0], ac - window[2]]):
                    return fld
        return None

    def _margin_detour(
        self,
        fld: _Field,
        obstacle: BoolArray,
        explored: BoolArray,
        agent: tuple[int, int],
        goal: _GoalCells,
        frame: GridFrame,
    ) -> _Field:
        """``fld`` (marched with the safety margin), or the field without the margin on the
        same window when the margin makes the agent's path more than ``margin_detour_m``
        longer (a doorway that the margin closes; see :class:`PlannerConfig`)."""
        cfg = self.config
        limit = cfg.margin_detour_m
        if limit is None or cfg.safety_margin <= 0.0:
            return fld
        res = frame.resolution
        r0, _, c0, _ = fld.window
        ar, ac = agent[0] - r0, agent[1] - c0
        d = float(fld.dist[ar, ac])
        if (d - fld.straight) * res <= limit:
            return fld  # no path without the margin can be shorter by more than the limit
        # Only a path shorter than d - limit matters: march no further (plus the cells the
        # planner reads around the agent).
        cap = d - limit / res + 2.0 * self._read_radius(frame)
        bare = self._solve(
            obstacle, explored, agent, goal, fld.window, cfg.agent_radius / res, frame, cap
        )
        if bare is None or not np.isfinite(bare.dist[ar, ac]):
            return fld
        if (d - float(bare.dist[ar, ac])) * res > limit:
            return bare
        return fld

    def _forget_all_collisions(self) -> bool:
        """Clear every collision mark; whether there were any."""
        cmap = self._collision_map()
        if not cmap.any():
            return False
        cmap[...] = False
        return True

    def _forget_collisions(self, agent: tuple[int, int], frame: GridFrame) -> bool:
        """Clear collision marks within ``forget_radius`` of the agent; whether any were."""
        cmap = self._collision_map()
        k = int(math.ceil(self.config.forget_radius / frame.resolution))
        ar, ac = agent
        r0, r1 = max(ar - k, 0), min(ar + k + 1, cmap.shape[0])
        c0, c1 = max(ac - k, 0), min(ac + k + 1, cmap.shape[1])
        sub = cmap[r0:r1, c0:c1]
        if not sub.any():
            return False
        sub[...] = False
        return True

    def _collision_map(self) -> BoolArray:
        assert self._collision is not None
        return self._collision

    def _solve(
        self,
        obstacle: BoolArray,
        explored: BoolArray,
        agent: tuple[int, int],
        goal: _GoalCells,
        window: Window,
        radius_cells: float,
        frame: GridFrame,
        cap_cells: float | None = None,
    ) -> _Field | None:
        """The field on ``window`` with obstacles grown by ``radius_cells``; ``cap_cells``:
        march only up to that distance (cells beyond it stay ``inf``)."""
        cfg = self.config
        r0, r1, c0, c1 = window
        blocked = _dilate(
            obstacle[r0:r1, c0:c1] | self._collision_map()[r0:r1, c0:c1], radius_cells
        )
        if not cfg.unknown_traversable:
            blocked |= ~explored[r0:r1, c0:c1]
        ar, ac = agent[0] - r0, agent[1] - c0
        blocked[max(ar - 1, 0) : ar + 2, max(ac - 1, 0) : ac + 2] = False
        g = _goal_window(goal, window)
        reach = cfg.goal_radius / frame.resolution
        if cfg.goal_clearance and isinstance(goal, np.ndarray):
            reach += radius_cells
        grown, near = _dilate_local(g, reach)
        stop = grown & ~blocked
        if not stop.any():
            near = None
            free = ~blocked
            if not free.any():
                return None
            if g.any():
                edt = ndimage.distance_transform_edt(~g)
            else:
                return None
            dmin = float(edt[free].min())
            if dmin * frame.resolution > cfg.max_goal_offset:
                return None
            stop = free & (edt <= dmin + cfg.goal_radius / frame.resolution)
        # March only as far as the agent is likely to be (twice the straight-line distance
        # plus 1 m); march everything if the agent lies beyond that band.
        if near is None:
            sr, sc = np.nonzero(stop)
        else:  # every stop cell lies in the grown goal's box
            sr, sc = np.nonzero(stop[near[0] : near[1], near[2] : near[3]])
            sr, sc = sr + near[0], sc + near[2]
        straight = float(np.sqrt(((sr - ar) ** 2 + (sc - ac) ** 2).min()))
        band = 2.0 * straight + 1.0 / frame.resolution
        if band >= max(blocked.shape) * 1.5:
            band = 0.0
        if cap_cells is not None:
            band = -max(cap_cells, 1.0)
        filled = self._fields.march(blocked, stop, band, ar, ac, self._read_radius(frame))
        return _Field(dist=filled, blocked=blocked, stop=stop, window=window, straight=straight)

    def _read_radius(self, frame: GridFrame) -> int:
        """Chessboard radius (cells) around the agent within which :meth:`plan` reads the
        field: the descent to the sub-goal (``lookahead``, plus the neighbours it compares)
        and the ends of forward steps, with a margin for rounding."""
        cfg = self.config
        res = frame.resolution
        return max(math.ceil(cfg.lookahead / res), math.ceil(cfg.forward_step / res)) + 3

    # ---------------------------------------------------------------- steering
    def _subgoal(self, fld: _Field, start: tuple[int, int]) -> tuple[int, int]:
        """Descend the field from ``start`` for ``lookahead`` metres (window cells)."""
        frame = self._frame
        assert frame is not None
        d = fld.dist
        h, w = d.shape
        r, c = start
        travelled = 0.0
        limit = self.config.lookahead / frame.resolution
        while travelled < limit and not fld.stop[r, c]:
            best = d[r, c]
            nxt: tuple[int, int] | None = None
            for dr, dc in _NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w and d[rr, cc] < best:
                    best = d[rr, cc]
                    nxt = (rr, cc)
            if nxt is None:
                break
            travelled += math.hypot(nxt[0] - r, nxt[1] - c)
            r, c = nxt
        return r, c

    def _step_cost(self, fld: _Field, pose: Pose, yaw: float, frame: GridFrame) -> float:
        """Field value (cells) where a forward step along ``yaw`` ends; ``inf`` if the
        straight step leaves the window or crosses a blocked cell."""
        res = frame.resolution
        n = max(1, int(math.ceil(self.config.forward_step / (0.5 * res))))
        ca, sa = math.cos(yaw), math.sin(yaw)
        r0, _, c0, _ = fld.window
        h, w = fld.blocked.shape
        r = c = 0
        for i in range(1, n + 1):
            dd = self.config.forward_step * i / n
            r, c = frame.to_cell(pose.x + dd * ca, pose.y + dd * sa)
            r, c = r - r0, c - c0
            if not (0 <= r < h and 0 <= c < w) or fld.blocked[r, c]:
                return math.inf
        return float(fld.dist[r, c])

    def _body_clear(self, obstacle: BoolArray, pose: Pose, frame: GridFrame) -> bool:
        """Whether the straight forward step from ``pose`` keeps the agent's centre farther
        than ``agent_radius`` (m) from the centre of every obstacle cell of ``obstacle``
        (the map's (M, M) bool grid) and of the planner's collision map, all along the
        step (sampled every half cell): the safety margin aside, nothing mapped is hit."""
        cfg = self.config
        res = frame.resolution
        reach = cfg.forward_step + cfg.agent_radius + res
        r0, c0 = frame.to_cell(pose.x - reach, pose.y - reach)
        r1, c1 = frame.to_cell(pose.x + reach, pose.y + reach)
        r0, c0 = max(r0, 0), max(c0, 0)
        r1, c1 = min(r1 + 1, frame.shape[0]), min(c1 + 1, frame.shape[1])
        if r0 >= r1 or c0 >= c1:
            return False
        crop = obstacle[r0:r1, c0:c1] | self._collision_map()[r0:r1, c0:c1]
        rows, cols = np.nonzero(crop)
        rows, cols = rows + r0, cols + c0
        n = max(1, int(math.ceil(cfg.forward_step / (0.5 * res))))
        ca, sa = math.cos(pose.yaw), math.sin(pose.yaw)
        return all(
            distance_to_cells(rows, cols, frame, pose.x + d * ca, pose.y + d * sa)
            > cfg.agent_radius
            for d in (cfg.forward_step * i / n for i in range(1, n + 1))
        )

    def _arrived(self, fld: _Field, agent: tuple[int, int], pose: Pose, frame: GridFrame) -> bool:
        """In the stop region, next to it (within one cell), or within one step of it with
        no single straight step in any heading that gets closer."""
        d = float(fld.dist[agent])
        if fld.stop[agent] or d <= 1.0:
            return True
        if d * frame.resolution > self.config.forward_step:
            return False
        n = max(1, int(round(360.0 / self.config.turn_angle)))
        turn = math.radians(self.config.turn_angle)
        return all(self._step_cost(fld, pose, pose.yaw + k * turn, frame) >= d for k in range(n))

    def _oscillating(self) -> bool:
        """Whether the last four actions alternated left and right turns."""
        last = list(self._actions)
        if len(last) < 4:
            return False
        turns = (Action.TURN_LEFT, Action.TURN_RIGHT)
        return all(a in turns for a in last) and all(
            last[i] is not last[i + 1] for i in range(len(last) - 1)
        )

    # ------------------------------------------------------ collisions, stuck
    def _observe(self, pose: Pose, collided: bool, frame: GridFrame) -> None:
        """Book-keeping of the previous action's outcome."""
        forward = self._last_action is Action.MOVE_FORWARD
        if forward and collided:
            self._consecutive += 1
            self._mark_collision(pose, frame)
            if self._recovery:  # a recovery step ran into something: start over
                self._recovery.clear()
        elif forward:
            self._consecutive = 0
        if self._last_action is not None:
            self._history.append((pose.x, pose.y, forward))
        while len(self._history) > self.config.stuck_window:
            self._history.popleft()

    def _mark_collision(self, pose: Pose, frame: GridFrame) -> None:
        cfg = self.config
        assert self._collision is not None
        grow = min(self._consecutive, 4)
        half_w = cfg.collision_half_width * grow
        ca, sa = math.cos(pose.yaw), math.sin(pose.yaw)
        res = frame.resolution
        n_a = max(2, int(math.ceil(cfg.collision_depth / (0.5 * res))) + 1)
        n_b = max(2, int(math.ceil(2 * half_w / (0.5 * res))) + 1)
        for a in np.linspace(cfg.agent_radius, cfg.agent_radius + cfg.collision_depth, n_a):
            for b in np.linspace(-half_w, half_w, n_b):
                x = pose.x + a * ca - b * sa
                y = pose.y + a * sa + b * ca
                r, c = frame.to_cell(x, y)
                if frame.inside(r, c):
                    self._collision[r, c] = True

    def _needs_recovery(self) -> bool:
        cfg = self.config
        if self._consecutive >= cfg.max_consecutive_collisions:
            return True
        if len(self._history) < cfg.stuck_window:
            return False
        xs = np.array([p[0] for p in self._history])
        ys = np.array([p[1] for p in self._history])
        n_forward = sum(1 for p in self._history if p[2])
        spread = float(np.hypot(xs - xs[0], ys - ys[0]).max())
        return spread < cfg.stuck_distance and 2 * n_forward >= len(self._history)

    def _start_recovery(
        self, err: float, fld: _Field, agent: tuple[int, int], pose: Pose, frame: GridFrame
    ) -> None:
        cfg = self.config
        self._recoveries += 1
        side = 1 if err > 1e-3 else -1 if err < -1e-3 else self._freer_side(fld, pose, frame)
        if self._recoveries % 2 == 0:
            side = -side
        n_turns = min(cfg.recovery_turns * self._recoveries, int(round(360.0 / cfg.turn_angle)))
        turn = Action.TURN_LEFT if side > 0 else Action.TURN_RIGHT
        self._recovery.extend([turn] * n_turns + [Action.MOVE_FORWARD] * 2)
        self._consecutive = 0
        self._history.clear()

    def _freer_side(self, fld: _Field, pose: Pose, frame: GridFrame) -> int:
        """+1 (left) or -1 (right): the side with more unblocked cells within 1 m."""
        r0, _, c0, _ = fld.window
        h, w = fld.blocked.shape
        counts = {1: 0, -1: 0}
        ca, sa = math.cos(pose.yaw), math.sin(pose.yaw)
        for side in (1, -1):
            for a in np.linspace(-0.5, 0.5, 11):
                for b in np.linspace(0.2, 1.0, 9):
                    x = pose.x + a * ca - side * b * sa
                    y = pose.y + a * sa + side * b * ca
                    r, c = frame.to_cell(x, y)
                    r, c = r - r0, c - c0
                    if 0 <= r < h and 0 <= c < w and not fld.blocked[r, c]:
                        counts[side] += 1
        return 1 if counts[1] >= counts[-1] else -1
