"""What to change when Ipopt fails on an experiment's problem: ``hint``, fitted to the problem's keys."""

from __future__ import annotations

from bistiff.experiments.config import Experiment

__all__ = ["hint", "HINTS", "INFEASIBLE"]

HINTS = {
    "Maximum_Iterations_Exceeded": "raise solver.max_iter, or try other method.intervals",
    "Maximum_CpuTime_Exceeded": "the solve hit solver.max_seconds (--max-seconds); raise it",
}
INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed")


def hint(exp: Experiment, status: str) -> str:
    """What to change when Ipopt ends in ``status`` on this experiment's problem (the hint fits the problem)."""
    if status not in INFEASIBLE:
        return HINTS.get(status, "try more method.intervals or other solver options")
    causes = []
    if exp.objective.name == "min_effort":
        causes.append("lower problem.target_speed or lengthen problem.t_f")
    if exp.limits is not None:
        causes.append(f"loosen [limits] ({', '.join(exp.limits.kinds)})")
    if exp.state_bounds:
        causes.append(f"widen problem.state_bounds ({', '.join(exp.state_bounds)})")
    if exp.durations is not None and not exp.free_durations:
        causes.append("free the stage durations (problem.free_durations) or change problem.durations")
    found = "Ipopt found the constraints inconsistent" if status == INFEASIBLE[0] else \
        "Ipopt could not find a point that meets the constraints"
    return f"{found}: {'; '.join(causes)}" if causes else f"{found}: try more method.intervals"
