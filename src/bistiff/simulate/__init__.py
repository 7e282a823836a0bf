"""Event-driven simulation of the switched-impulsive systems (ideal clutches) and of the friction model.

The package is callable as its main function: ``bistiff.simulate(system, x0, controls, schedule)`` is
``bistiff.simulate.ideal.simulate`` (the facade's ``b.simulate`` and this package share the name).
"""

import sys
import types

from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Event, Segment, Trajectory

__all__ = ["simulate", "Controls", "Schedule", "Trajectory", "Event", "Segment"]


class _Callable(types.ModuleType):
    """The package's class: callable as ``simulate`` (``bistiff.simulate`` is the package once imported)."""

    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


sys.modules[__name__].__class__ = _Callable
