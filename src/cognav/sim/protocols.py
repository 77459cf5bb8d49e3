"""Measurement protocols: what the goal is and how an episode is scored.

The simulator takes the protocol from :attr:`cognav.sim.env.SimConfig.protocol`
(``--protocol`` on ``cognav run``, ``sim.protocol`` in a suite); the results line and
:class:`~cognav.sim.measures.EpisodeResult` name it.

* ``habitat`` (default): habitat-lab's ObjectNav task. The goal is the category's *view
  points* (:mod:`cognav.sim.geodesic`), DistanceToGoal the geodesic on the scene's
  ``navigable`` grid to them, success STOP within ``success_distance`` (0.1 m) of one, SPL
  and SoftSPL as habitat-lab (:mod:`cognav.sim.measures`); no sliding.
* ``semexp``: SemExp's own rule for its Gibson episodes (Chaplot et al. 2020,
  ``envs/habitat/objectgoal_env.py``), so that numbers can be set beside the published Gibson
  tables (perception still differs). Only for scenes imported from a SemExp map, whose raw
  layers it needs (:class:`~cognav.scenes.scene.SemexpLayers`):

  - goal region (:func:`semexp_goal_region`): the cells of the category's channel dilated
    by a disk of ``object_boundary`` = 1 m (20 cells at 5 cm; SemExp's
    ``binary_dilation(sem_map[goal_idx + 1], disk(20))``);
  - traversable map (:func:`semexp_traversable`): channel 0 dilated by a disk of 10 cm
    (``binary_dilation(sem_map[0], disk(2))``);
  - DistanceToGoal (:func:`semexp_field`): Fast Marching from the region over the
    traversable map (SemExp's ``FMMPlanner.set_multi_goal``: 0 on every region cell, the
    distance between cell centres elsewhere); success: STOP inside the region (distance 0);
    starting distance: the distance at the start + 1.0 m; SPL ``min(S * d0 / path, 1)``
    (:func:`~cognav.sim.measures.semexp_spl`);
  - sliding on (habitat-sim's default, which SemExp keeps), unless a setting turns it off.

  The agent still moves on the scene's own ``navigable`` grid; only the measures use the
  traversable map. Privileged agents (the oracle) are handed the protocol's goal through
  :meth:`~cognav.sim.base.GroundTruth.goal_distance`: the geodesic on ``navigable`` to the
  region's navigable cells (:func:`semexp_navigation_goal`), with
  :data:`SEMEXP_INSIDE` as the success distance.

Where SemExp reads a cell outside its traversable map it finds ``max + 1``; here such a cell
snaps to its neighbours (:func:`~cognav.sim.geodesic.sample_field`) or is ``inf``.
"""

from __future__ import annotations

import numpy as np
import skfmm
from scipy import ndimage

from cognav.core.errors import CognavError, SpecError
from cognav.core.types import BoolArray, FloatArray
from cognav.scenes.categories import canonical_category
from cognav.scenes.scene import Scene, SemexpLayers
from cognav.sim.geodesic import GoalDistance, geodesic_field
from cognav.sim.measures import PROTOCOLS, SEMEXP_OBJECT_BOUNDARY

__all__ = [
    "PROTOCOLS",
    "SEMEXP_FLOOR_DILATION",
    "SEMEXP_INSIDE",
    "SEMEXP_OBJECT_BOUNDARY",
    "check_protocol",
    "check_scene",
    "default_sliding",
    "disk",
    "semexp_field",
    "semexp_goal",
    "semexp_goal_region",
    "semexp_layers",
    "semexp_navigation_goal",
    "semexp_traversable",
]

#: SemExp dilates channel 0 by this much (m) to get its traversable map (``disk(2)``).
SEMEXP_FLOOR_DILATION = 0.10
#: The success distance (m) a privileged agent is given under ``semexp``: the navigation
#: field (:func:`semexp_navigation_goal`, a :func:`~cognav.sim.geodesic.geodesic_field`) is 0
#: on the region's navigable cells and more than half a cell (0.025 m at 5 cm) elsewhere, so
#: below this it stands inside the region.
SEMEXP_INSIDE = 0.025

_FOUR = ndimage.generate_binary_structure(2, 1)


def check_protocol(name: str) -> str:
    """``name`` when it is a known protocol.

    Raises:
        SpecError: an unknown protocol (one line, listing the known ones).
    """
    if name not in PROTOCOLS:
        raise SpecError(f"protocol: unknown protocol {name!r}; available: {', '.join(PROTOCOLS)}")
    return name


def default_sliding(protocol: str) -> bool:
    """Whether forward steps slide along walls under ``protocol`` unless set otherwise."""
    return check_protocol(protocol) == "semexp"


def semexp_layers(scene: Scene) -> SemexpLayers:
    """The scene's raw SemExp layers.

    Raises:
        CognavError: the scene was not imported from a SemExp map (one line naming it).
    """
    if scene.semexp is None:
        raise CognavError(
            f"protocol semexp: scene {scene.name} ({scene.source}) is not a SemExp map; "
            "the semexp protocol needs a semexp:FILE.pbz2 scene"
        )
    return scene.semexp


def check_scene(protocol: str, scene: Scene) -> None:
    """Refuse a scene ``protocol`` cannot measure (see :func:`semexp_layers`)."""
    if check_protocol(protocol) == "semexp":
        semexp_layers(scene)


def disk(radius_cells: int) -> BoolArray:
    """skimage's ``morphology.disk(r)``: (2r+1, 2r+1) bool, cells with ``i² + j² <= r²``."""
    r = int(radius_cells)
    ii, jj = np.mgrid[-r : r + 1, -r : r + 1]
    return np.asarray(ii * ii + jj * jj <= r * r, dtype=np.bool_)


def _dilate(mask: BoolArray, radius_m: float, resolution: float) -> BoolArray:
    r = int(round(radius_m / resolution))
    if r <= 0 or not mask.any():
        return np.asarray(mask, dtype=np.bool_).copy()
    return np.asarray(ndimage.binary_dilation(mask, structure=disk(r)), dtype=np.bool_)


def semexp_goal_region(
    layers: SemexpLayers,
    category: str,
    resolution: float,
    object_boundary: float = SEMEXP_OBJECT_BOUNDARY,
) -> BoolArray:
    """(H, W) bool: the category's cells dilated by a disk of ``object_boundary`` metres."""
    return _dilate(layers.category(canonical_category(category)), object_boundary, resolution)


def semexp_traversable(
    layers: SemexpLayers, resolution: float, dilation: float = SEMEXP_FLOOR_DILATION
) -> BoolArray:
    """(H, W) bool: channel 0 dilated by a disk of ``dilation`` metres."""
    return _dilate(layers.floor, dilation, resolution)


def semexp_field(traversable: BoolArray, region: BoolArray, resolution: float) -> FloatArray:
    """SemExp's ``fmm_dist`` in metres: 0 on every region cell (traversable or not), the Fast
    Marching distance between cell centres on traversable cells 4-connected to the region
    (through traversable or region cells), ``inf`` elsewhere.

    Raises:
        ValueError: arrays not of one 2-D shape.
    """
    trav = np.asarray(traversable, dtype=np.bool_)
    goal = np.asarray(region, dtype=np.bool_)
    if trav.ndim != 2 or trav.shape != goal.shape:
        raise ValueError(f"traversable {trav.shape} and region {goal.shape} must be one 2-D shape")
    out = np.full(trav.shape, np.inf, dtype=np.float32)
    if not goal.any():
        return out
    out[goal] = 0.0
    open_ = trav | goal
    labels, _ = ndimage.label(open_, structure=_FOUR)
    area = np.isin(labels, np.unique(labels[goal]))
    targets = area & ~goal
    if not targets.any():
        return out
    phi = np.ma.MaskedArray(np.where(goal, 0.0, 1.0), mask=~area)
    dist = skfmm.distance(phi, dx=float(resolution))
    values = np.ma.filled(dist, np.inf).astype(np.float64)
    reached = targets & ~np.ma.getmaskarray(dist) & np.isfinite(values)
    out[reached] = values[reached].astype(np.float32)
    return out


def semexp_goal(scene: Scene, category: str) -> GoalDistance:
    """The ``semexp`` DistanceToGoal of ``category`` in ``scene``: :func:`semexp_field` from
    the goal region over the traversable map (``view_points`` holds the region).

    Raises:
        CognavError: not a SemExp scene.
    """
    layers = semexp_layers(scene)
    cat = canonical_category(category)
    res = scene.frame.resolution
    region = semexp_goal_region(layers, cat, res)
    fld = semexp_field(semexp_traversable(layers, res), region, res)
    ids = tuple(inst.id for inst in scene.instances_of(cat))
    return GoalDistance(scene.name, cat, scene.frame, fld, region, ids)


def semexp_navigation_goal(scene: Scene, category: str) -> GoalDistance:
    """The ``semexp`` goal for a privileged agent: the geodesic on the scene's ``navigable``
    grid (where the agent really moves) to the goal region's navigable cells.

    Raises:
        CognavError: not a SemExp scene.
    """
    layers = semexp_layers(scene)
    cat = canonical_category(category)
    res = scene.frame.resolution
    targets = semexp_goal_region(layers, cat, res) & scene.navigable
    fld = geodesic_field(scene.navigable, targets, res)
    ids = tuple(inst.id for inst in scene.instances_of(cat))
    return GoalDistance(scene.name, cat, scene.frame, fld, targets, ids)
