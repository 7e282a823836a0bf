"""Hybrid-system building blocks: clutch modes, constraint-torque elimination, impulsive jumps."""

from bistiff.hybrid.modes import Clutch, Mode, all_modes

__all__ = ["Clutch", "Mode", "all_modes"]
