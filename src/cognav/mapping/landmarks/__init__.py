"""The landmark graph: a Reduced Voronoi Diagram of the traversable area with landmark targets.

This is the paper's landmark graph :math:`\\mathcal{L}_t` (supplement, "Details of Landmark
Graph"), built from plain arrays so that it does not depend on how the occupancy map or the
scene graph are stored:

1. **Generalized Voronoi Diagram.** The traversable cells (where the agent's centre may stand)
   are cropped to their bounding box plus a margin, cleaned (a 4-connected binary opening of
   ``open_radius_cells`` removes one-cell jaggies that would grow spurs, but the thin passages
   it would cut between two parts are put back, so connectivity is kept; holes up to
   ``hole_area_m2`` are filled and islands up to ``min_component_m2`` dropped) and skeletonized
   as :func:`skimage.morphology.skeletonize` does it (Zhang-Suen thinning; pixel for pixel
   by a numba kernel that visits only the border pixels).
2. **Reduced Voronoi Diagram.** Skeleton pixels with a number of skeleton neighbours other than
   two are node pixels; 8-connected clusters of them are one node each. A numba kernel traces
   the skeleton branches between them; edge lengths are the sum of pixel steps (1 or √2 cells)
   times the resolution, in metres. Degree-2 nodes are dissolved into their edges (except where
   that would create a parallel edge or self-loop: those keep a waypoint node so that loops of
   the skeleton stay loops in the graph). Leaf branches shorter than ``prune_m`` that do not
   point at an instance are pruned (``prune_rounds`` times).
3. **Landmark-instance mapping** :math:`\\mathcal{D}_t`. The *rule*: each leaf casts a fan of
   ``n_rays`` rays, ``±cone_deg`` around its branch direction (from the point ``direction_m``
   back along the branch to the leaf), up to ``reach_m``. A ray stops at the first instance
   or frontier cell (a hit), at an obstacle cell (when ``obstacles`` is given; those within
   ``obstacle_grace_m`` of an instance's cells excepted, as likely undetected parts of it), or
   once it has
   crossed more than ``los_gap_m`` of non-traversable cells (this lets it cross the band the
   agent radius leaves around an object but not a wall with that band on both sides). The
   leaf's target is the nearest hit over the fan (ties: the ray closest to the branch axis);
   ``target_dist`` is that distance in metres. An isolated skeleton point casts 16 rays all
   around.
4. **Fusion.** Leaves with the same target (instance or frontier cluster) are fused greedily,
   closest-to-target first: a leaf within ``fuse_m`` (Euclidean) and ``fuse_graph_m`` (along
   the graph) of an already kept leaf of that target is removed with its branch.
5. **Two views per instance.** An instance with fewer than ``min_views`` landmarks gets
   ``instance_view`` nodes on the skeleton (the branch is split there), at ``view_min_m`` to
   ``view_max_m`` from its footprint, with line of sight (the same ray rule, except that
   other instances' cells neither stop the ray nor count towards ``los_gap_m``: a bottle is
   seen across the counter it stands on) and seeing it from an
   angle at least ``view_sep_deg`` away from its other landmarks (around the footprint's
   centroid); the nearest such point wins. If none qualifies, the point seeing it from the most
   different angle at least ``view_min_sep_m`` from its other landmarks is taken; failing
   skeleton points, traversable cells are tried and connected to the graph like the agent.
6. **Frontiers.** A frontier cluster that no landmark maps to gets a ``frontier`` node at its
   traversable cell nearest to its centroid (connected like the agent), or failing that at the
   skeleton point nearest to the cluster within ``reach_m``.
7. **Agent.** The agent's position is a node (id 0, kind ``"agent"``) joined to the nearest
   skeleton point or node that it sees along a straight traversable segment (of the
   ``attach_candidates`` nearest), else by the shortest traversable path
   (:class:`skimage.graph.MCP_Geometric`) to the skeleton; a branch it joins is split there
   by a ``junction``. The agent is a pendant node, so no landmark-to-landmark path runs
   through it. An agent off the traversable area is first moved to the nearest traversable
   cell (that distance is added to its edge).
8. **Flags.** ``is_frontier`` (δ): the landmark maps to a frontier cluster or lies within
   ``frontier_near_m`` of a frontier cell. ``explored`` (ε): a visited position (trajectory)
   lies within ``explored_m`` of it. ``room_type`` (γ) is left ``None`` for others to fill.

Landmark ids are ``1..N`` ordered by map cell (row, then column); they are not stable across
rebuilds. Paths and distances are networkx Dijkstra over edge lengths in metres.

Layout (one job per module): :mod:`~cognav.mapping.landmarks.config` (the parameters and
the rebuild schedule), :mod:`~cognav.mapping.landmarks.graph` (the graph data structure and
its queries), :mod:`~cognav.mapping.landmarks.kernels` (the numba kernels),
:mod:`~cognav.mapping.landmarks.rasters` (the inputs as crop rasters),
:mod:`~cognav.mapping.landmarks.workgraph` (the builder's working graph and its editing
primitives), one module per group of steps (:mod:`~cognav.mapping.landmarks.skeleton` 1-2,
:mod:`~cognav.mapping.landmarks.targets` 3-4, :mod:`~cognav.mapping.landmarks.views` 5,
:mod:`~cognav.mapping.landmarks.frontier_nodes` 6) and
:mod:`~cognav.mapping.landmarks.builder` (the entry point, steps 7-8 and the export).
"""

from cognav.mapping.landmarks.builder import build_landmark_graph
from cognav.mapping.landmarks.config import LandmarkConfig, should_rebuild
from cognav.mapping.landmarks.graph import (
    AGENT_ID,
    DIRECTIONS,
    HERE,
    KINDS,
    Landmark,
    LandmarkGraph,
    LandmarkKind,
    UnknownLandmarkError,
)
from cognav.mapping.landmarks.graph import HERE_M as HERE_M
from cognav.mapping.landmarks.graph import IntPairs as IntPairs

__all__ = [
    "AGENT_ID",
    "DIRECTIONS",
    "HERE",
    "KINDS",
    "Landmark",
    "LandmarkConfig",
    "LandmarkGraph",
    "LandmarkKind",
    "UnknownLandmarkError",
    "build_landmark_graph",
    "should_rebuild",
]
