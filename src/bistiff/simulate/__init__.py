"""Event-driven simulation of the switched-impulsive systems (ideal clutches) and of the friction model."""

from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Event, Segment, Trajectory

__all__ = ["simulate", "Controls", "Schedule", "Trajectory", "Event", "Segment"]
