"""Planning: the Fast Marching planner from map layers and a goal to discrete actions."""

from cognav.planning.fmm_planner import FMMPlanner, PlannerConfig, PlanResult

__all__ = ["FMMPlanner", "PlanResult", "PlannerConfig"]
