"""Synthetic recordings for the identification's tests (``bistiff.identify.synthetic``)."""

from bistiff.identify.synthetic import SCHEDULE, record, robot, write_csv

__all__ = ["SCHEDULE", "record", "robot", "write_csv"]
