"""Design the actuator with the motion: co-optimised parameters, Pareto fronts, the actuator map."""

from bistiff.design.core import DesignOptimum, co_optimise, grid, replay_speed, start_designs, with_design

__all__ = ["DesignOptimum", "co_optimise", "grid", "replay_speed", "start_designs", "with_design"]
