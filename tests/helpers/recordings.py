"""Synthetic recordings for the identification's tests (``bistiff.identify.synthetic``), and their truth."""

from bistiff.identify.synthetic import SCHEDULE, record, robot, truth_experiment, write_csv

__all__ = ["SCHEDULE", "record", "robot", "write_csv", "truth_experiment"]
