"""Parameters of the landmark-graph build (:class:`LandmarkConfig`, with its validation) and
the rebuild schedule (:func:`should_rebuild`)."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field, model_validator

from cognav.core.config import Config

__all__ = ["LandmarkConfig", "should_rebuild"]


class LandmarkConfig(Config):
    """Parameters of :func:`~cognav.mapping.landmarks.build_landmark_graph` (metres, degrees,
    cells where named). Every field is a finite number >= 0.

    Raises:
        ConfigError: a field out of range; the message names the field.
    """

    _section: ClassVar[str] = "landmarks"

    #: Rebuild period in steps (see :func:`should_rebuild`).
    rebuild_every: int = Field(default=10, ge=1)
    #: Radius (cells) of the 4-connected opening applied before skeletonizing; 0 = none.
    open_radius_cells: int = Field(default=1, ge=0)
    #: Non-traversable holes up to this area (m²) are filled before skeletonizing.
    hole_area_m2: float = Field(default=0.08, ge=0.0, allow_inf_nan=False)
    #: Traversable islands up to this area (m²) are ignored.
    min_component_m2: float = Field(default=0.1, ge=0.0, allow_inf_nan=False)
    #: Leaf branches shorter than this (m) that point at no instance are pruned.
    prune_m: float = Field(default=0.3, ge=0.0, allow_inf_nan=False)
    prune_rounds: int = Field(default=3, ge=0)
    #: Length (m) of the branch end used for a leaf's direction.
    direction_m: float = Field(default=0.5, gt=0.0, allow_inf_nan=False)
    #: Range (m), half-angle (deg) and ray count of a leaf's target fan.
    reach_m: float = Field(default=1.5, gt=0.0, allow_inf_nan=False)
    cone_deg: float = Field(default=30.0, ge=0.0, le=180.0)
    n_rays: int = Field(default=5, ge=1)
    #: Non-traversable distance (m) a ray may cross before it is blocked.
    los_gap_m: float = Field(default=0.45, ge=0.0, allow_inf_nan=False)
    #: With ``obstacles``: obstacle cells this close (m) to an instance's cells do not block.
    obstacle_grace_m: float = Field(default=0.15, ge=0.0, allow_inf_nan=False)
    #: Leaves of one target closer than ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (graph) fuse.
    fuse_m: float = Field(default=1.0, gt=0.0, allow_inf_nan=False)
    fuse_graph_m: float = Field(default=2.5, gt=0.0, allow_inf_nan=False)
    #: Landmarks guaranteed per instance, where the skeleton or traversable cells allow.
    min_views: int = Field(default=2, ge=0)
    view_min_m: float = Field(default=0.25, ge=0.0, allow_inf_nan=False)
    view_max_m: float = Field(default=2.0, gt=0.0, allow_inf_nan=False)
    view_sep_deg: float = Field(default=45.0, ge=0.0, le=180.0)
    view_min_sep_m: float = Field(default=0.75, ge=0.0, allow_inf_nan=False)
    #: δ: within this distance (m) of a frontier cell.
    frontier_near_m: float = Field(default=1.0, gt=0.0, allow_inf_nan=False)
    #: ε: a visited position within this distance (m).
    explored_m: float = Field(default=0.75, gt=0.0, allow_inf_nan=False)
    #: Nearest skeleton points tried for a straight connection of the agent / added points.
    attach_candidates: int = Field(default=12, ge=0)

    @model_validator(mode="after")
    def _view_range(self) -> LandmarkConfig:
        if self.view_min_m >= self.view_max_m:
            raise ValueError(
                f"view_min_m: must be < view_max_m ({self.view_max_m}), got {self.view_min_m}"
            )
        return self


def should_rebuild(
    step: int, last_build_step: int | None, every: int = 10, force: bool = False
) -> bool:
    """Whether the landmark graph is due at ``step``: on demand (``force``), when it was never
    built (``last_build_step is None``), or ``every`` steps after the last build."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    return force or last_build_step is None or step - last_build_step >= every
