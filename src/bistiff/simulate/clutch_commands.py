"""Clutch torque capacities M_j(t): piecewise-linear ramps between 0 and M_max (Section III-C, Sim. 3)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bistiff.hybrid.modes import clutch_index, clutch_names
from bistiff.params import ClutchParams
from bistiff.simulate.inputs import Schedule

__all__ = ["ClutchCommands"]


@dataclass(frozen=True)
class ClutchCommands:
    """Per clutch, capacity breakpoints (times, values), held flat outside them."""

    names: tuple[str, ...]
    times: tuple[np.ndarray, ...]
    values: tuple[np.ndarray, ...]

    def capacity(self, t: float) -> np.ndarray:
        """Capacity of every clutch at time t (2n,), Nm."""
        return np.array([np.interp(t, ts, vs) for ts, vs in zip(self.times, self.values, strict=True)])

    def linear_on(self, a: float, b: float) -> Callable[[float], np.ndarray]:
        """Capacities as a fast callable valid on [a, b], a segment with no breakpoint inside (linear there)."""
        m_a, m_b = self.capacity(a), self.capacity(b)
        slope = (m_b - m_a) / (b - a) if b > a else np.zeros_like(m_a)
        return lambda t: m_a + slope * (t - a)

    def breakpoints(self) -> np.ndarray:
        """Times at which some clutch's ramp starts or ends, s."""
        return np.unique(np.concatenate(self.times))

    def open_on(self, a: float, b: float) -> np.ndarray:
        """Clutches whose capacity is zero throughout [a, b] (piecewise linear: check the ends and midpoint)."""
        m = np.array([self.capacity(t) for t in (a, 0.5 * (a + b), b)])
        return np.all(m <= 0.0, axis=0)

    @classmethod
    def from_schedule(cls, schedule: Schedule, clutch: ClutchParams, *, advance: float = 0.0) -> ClutchCommands:
        """Commands that realise an ideal mode schedule.

        At each switch (``advance`` s early) the clutch of a joint that changes state releases (M_max -> 0 over
        t_separate) and the other engages (0 -> M_max over t_connect): at the same time with
        ``clutch.engage = "with_release"``, or once the release is complete with ``"after_release"`` (the
        paper's sentence allows both). The initial mode's clutches are fully engaged from the start.
        """
        n = schedule.modes[0].n
        names = clutch_names(n)
        t0 = schedule.times[0]
        pts: list[list[tuple[float, float]]] = [[] for _ in names]
        first = schedule.modes[0]
        delay = clutch.t_separate if clutch.engage == "after_release" else 0.0
        for i, c in enumerate(first.clutches):
            on = clutch_index(i, c)
            pts[on].append((t0, clutch.torque_max))
            pts[on ^ 1].append((t0, 0.0))
        prev = first
        for t_sw, mode in schedule.entries[1:]:
            ts = t_sw - advance
            if ts < t0:
                raise ValueError(f"switch at {t_sw} s advanced by {advance} s falls before the start {t0} s")
            for i, (a, b) in enumerate(zip(prev.clutches, mode.clutches, strict=True)):
                if a is b:
                    continue
                off, on = clutch_index(i, a), clutch_index(i, b)
                pts[off] += [(ts, clutch.torque_max), (ts + clutch.t_separate, 0.0)]
                pts[on] += [(ts + delay, 0.0), (ts + delay + clutch.t_connect, clutch.torque_max)]
            prev = mode
        times, values = [], []
        for p in pts:
            ts_ = np.array([a for a, _ in p])
            order = np.argsort(ts_, kind="stable")
            times.append(ts_[order])
            values.append(np.array([v for _, v in p])[order])
        return cls(names=names, times=tuple(times), values=tuple(values))
