"""The friction simulator's two helpers: a stick set's integrand with its guards, and the recorder.

``Evaluator`` is one stick set's dynamics on one sub-interval (the right-hand side and every guard at the
same (t, z) cost one call); ``Recorder`` keeps the samples on a global grid, the segments, and builds the
Trajectory (``bistiff.simulate.friction``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import StickSet
from bistiff.simulate.common import columns_for
from bistiff.simulate.fast import FastFunction
from bistiff.simulate.trajectory import Segment, Trajectory

if TYPE_CHECKING:  # the simulator's own types, for annotations (the same room)
    from bistiff.simulate.friction import _Segment, _StickSlip

__all__ = ["Recorder", "Evaluator", "guard"]


class Recorder:
    """Samples on a global grid (plus every piece's ends), segments, and the final Trajectory."""

    def __init__(self, t0: float, dt: float):
        self.t0, self.dt = t0, dt
        self.T: list[np.ndarray] = []
        self.X: list[np.ndarray] = []
        self.U: list[np.ndarray] = []
        self.WS: list[np.ndarray] = []
        self.CAP: list[np.ndarray] = []
        self.labels: list[StickSet] = []
        self.masks: list[int] = []
        self.dirs: list[np.ndarray] = []
        self.segments: list[Segment] = []

    def add(self, t, t_stop, z0, z_end, sol, mask, s, label: StickSet, seg: _Segment) -> None:
        """Record a piece [t, t_stop] of one stick set: its samples on the grid and at its ends."""
        if np.isfinite(self.dt):
            grid = np.arange(np.ceil((t - self.t0) / self.dt - 1e-9), np.floor((t_stop - self.t0) / self.dt + 1e-9) + 1)
            tt = np.unique(np.concatenate([[t], self.t0 + grid * self.dt, [t_stop]]))
        else:  # only where the pieces start and stop
            tt = np.unique([t, t_stop])
        tt = tt[(tt >= t) & (tt <= t_stop)]
        zz = sol.sol(tt).T
        zz[0], zz[-1] = z0, z_end
        self.T.append(tt)
        self.CAP.append(np.array([seg.cap_of(t_) for t_ in tt]))
        self.X.append(zz[:, :-2])
        self.WS.append(zz[:, -2:])
        self.U.append(np.array([seg.u_of(t_) for t_ in tt]))
        self.labels.extend([label] * tt.size)
        self.masks.extend([mask] * tt.size)
        self.dirs.extend([s] * tt.size)
        self.segments.append(Segment(t, t_stop, label))

    def trajectory(self, model: FrictionModel, run: _StickSlip, **meta) -> Trajectory:
        """The Trajectory of everything recorded: states, inputs, clutch torques, gaps, stick flags, losses."""
        tA = np.concatenate(self.T)
        XA, UA = np.vstack(self.X), np.vstack(self.U)
        cols = columns_for(model.bsa, XA, UA)
        WA = np.vstack(self.WS)
        cols["W_motor"], cols["W_friction"] = WA[:, 0], WA[:, 1]
        cap = np.vstack(self.CAP)
        zetas = np.array([run.F(m)(xx, uu, cc, ss)[run.F(m).out["zeta"]]
                          for m, xx, uu, cc, ss in zip(self.masks, XA, UA, cap, self.dirs, strict=True)])
        gaps = np.array([run.gap(xx)[0] for xx in XA])
        for j, nm in enumerate(model.names):
            cols[f"M_{nm}"] = cap[:, j]
            cols[f"zeta_{nm}"] = zetas[:, j]
            cols[f"g_{nm}"] = gaps[:, j]
            cols[f"stick_{nm}"] = np.array([(m >> j) & 1 for m in self.masks], float)
        losses = np.zeros_like(tA)
        for ev in run.events:
            if ev.energy_jump:
                after = tA >= ev.t
                after[np.argmax(after)] = False  # the first sample at the event's instant is the one before it
                losses[after] += ev.energy_jump
        cols["E_projections"] = losses
        merged: list[Segment] = []
        for sg in self.segments:
            if merged and merged[-1].mode == sg.mode:
                merged[-1] = Segment(merged[-1].t_start, sg.t_end, sg.mode)
            elif sg.t_end > sg.t_start or not merged:
                merged.append(sg)
        return Trajectory(t=tA, columns=cols, mode=tuple(self.labels), segments=tuple(merged),
                          events=tuple(run.events),
                          meta={"system": "bsa-friction", "clutches": list(model.names), **meta})


class Evaluator:
    """One stick set's dynamics on one sub-interval, with the last evaluation memoised.

    The right-hand side and every guard at the same (t, z) cost one call.
    """

    def __init__(self, f: FastFunction, u_of, capacity, s):
        self.f, self.u_of, self.capacity, self.s = f, u_of, capacity, s
        self._i_rhs, self._i_zeta, self._i_gap = f.out["z_dot"], f.out["zeta"], f.out["g"]
        self._key: tuple | None = None
        self._val: list = []
        self._cap_t: float | None = None
        self._cap: np.ndarray | None = None

    def cap(self, t):
        """The clutch capacities at t (memoised)."""
        if t != self._cap_t:
            self._cap_t, self._cap = t, self.capacity(t)
        return self._cap

    def _eval(self, t, z):
        key = (t, z.tobytes())
        if key != self._key:
            self._key = key
            self._val = self.f(z[:-2], self.u_of(t), self.cap(t), self.s)
        return self._val

    def rhs(self, t, z):
        """dz/dt at (t, z)."""
        return self._eval(t, z)[self._i_rhs]

    def zeta(self, t, z):
        """The clutch torques at (t, z)."""
        return self._eval(t, z)[self._i_zeta]

    def gap(self, t, z):
        """The clutches' slip velocities at (t, z)."""
        return self._eval(t, z)[self._i_gap]


def guard(fn, direction):
    """``fn`` as a terminal event of ``solve_ivp`` crossing zero in ``direction``."""
    fn.terminal = True
    fn.direction = direction
    return fn
