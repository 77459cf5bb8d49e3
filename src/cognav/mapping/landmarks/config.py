"""Parameters of the landmark-graph build (:class:`LandmarkConfig`, with its validation) and
the rebuild schedule (:func:`should_rebuild`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from cognav.core.errors import CognavError

__all__ = ["LandmarkConfig", "should_rebuild"]


@dataclass(frozen=True)
class LandmarkConfig:
    """Parameters of :func:`~cognav.mapping.landmarks.build_landmark_graph` (metres, degrees,
    cells where named).

    Raises:
        CognavError: a field out of range; the message names the field.
    """

    #: Rebuild period in steps (see :func:`should_rebuild`).
    rebuild_every: int = 10
    #: Radius (cells) of the 4-connected opening applied before skeletonizing; 0 = none.
    open_radius_cells: int = 1
    #: Non-traversable holes up to this area (m²) are filled before skeletonizing.
    hole_area_m2: float = 0.08
    #: Traversable islands up to this area (m²) are ignored.
    min_component_m2: float = 0.1
    #: Leaf branches shorter than this (m) that point at no instance are pruned.
    prune_m: float = 0.3
    prune_rounds: int = 3
    #: Length (m) of the branch end used for a leaf's direction.
    direction_m: float = 0.5
    #: Range (m), half-angle (deg) and ray count of a leaf's target fan.
    reach_m: float = 1.5
    cone_deg: float = 30.0
    n_rays: int = 5
    #: Non-traversable distance (m) a ray may cross before it is blocked.
    los_gap_m: float = 0.45
    #: With ``obstacles``: obstacle cells this close (m) to an instance's cells do not block.
    obstacle_grace_m: float = 0.15
    #: Leaves of one target closer than ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (graph) fuse.
    fuse_m: float = 1.0
    fuse_graph_m: float = 2.5
    #: Landmarks guaranteed per instance, where the skeleton or traversable cells allow.
    min_views: int = 2
    view_min_m: float = 0.25
    view_max_m: float = 2.0
    view_sep_deg: float = 45.0
    view_min_sep_m: float = 0.75
    #: δ: within this distance (m) of a frontier cell.
    frontier_near_m: float = 1.0
    #: ε: a visited position within this distance (m).
    explored_m: float = 0.75
    #: Nearest skeleton points tried for a straight connection of the agent / added points.
    attach_candidates: int = 12

    def __post_init__(self) -> None:
        positive = {
            "reach_m",
            "direction_m",
            "fuse_m",
            "fuse_graph_m",
            "view_max_m",
            "frontier_near_m",
            "explored_m",
        }
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise CognavError(f"LandmarkConfig.{f.name}: must be a finite number, got {v!r}")
            if f.type in ("int", int) and not isinstance(v, int):
                raise CognavError(f"LandmarkConfig.{f.name}: must be an integer, got {v!r}")
            if v < 0:
                raise CognavError(f"LandmarkConfig.{f.name}: must be >= 0, got {v!r}")
            if f.name in positive and v <= 0:
                raise CognavError(f"LandmarkConfig.{f.name}: must be > 0, got {v!r}")
        if self.rebuild_every < 1:
            raise CognavError(
                f"LandmarkConfig.rebuild_every: must be >= 1, got {self.rebuild_every}"
            )
        if self.n_rays < 1:
            raise CognavError(f"LandmarkConfig.n_rays: must be >= 1, got {self.n_rays}")
        if self.cone_deg > 180:
            raise CognavError(f"LandmarkConfig.cone_deg: must be <= 180, got {self.cone_deg}")
        if self.view_sep_deg > 180:
            raise CognavError(
                f"LandmarkConfig.view_sep_deg: must be <= 180, got {self.view_sep_deg}"
            )
        if self.view_min_m >= self.view_max_m:
            raise CognavError(
                f"LandmarkConfig.view_min_m: must be < view_max_m ({self.view_max_m}), "
                f"got {self.view_min_m}"
            )


def should_rebuild(
    step: int, last_build_step: int | None, every: int = 10, force: bool = False
) -> bool:
    """Whether the landmark graph is due at ``step``: on demand (``force``), when it was never
    built (``last_build_step is None``), or ``every`` steps after the last build."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    return force or last_build_step is None or step - last_build_step >= every
