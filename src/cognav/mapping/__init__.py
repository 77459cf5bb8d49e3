"""The agent's online maps: occupancy, frontiers (and, from other modules, instances, the
scene graph, landmarks and the cognitive map)."""

from cognav.mapping.frontiers import Frontier, cluster_frontiers, frontier_cells
from cognav.mapping.occupancy import OccupancyConfig, OccupancyMap, dilate_cells

__all__ = [
    "Frontier",
    "OccupancyConfig",
    "OccupancyMap",
    "cluster_frontiers",
    "dilate_cells",
    "frontier_cells",
]
