"""Planning: the Fast Marching planner from map layers and a goal to discrete actions."""

from cognav.planning.fmm_planner import FMMPlanner, PlannerConfig, PlanResult, distance_to_cells

__all__ = ["FMMPlanner", "PlanResult", "PlannerConfig", "distance_to_cells"]
