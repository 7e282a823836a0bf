"""Energy and power-flow analysis of trajectories (Section II-D)."""

from bistiff.analysis.power import WorkSummary, work_summary

__all__ = ["work_summary", "WorkSummary"]
