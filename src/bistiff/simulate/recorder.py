"""The friction simulator's recorder: samples on a global grid, the segments, and the final Trajectory."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import StickSet
from bistiff.simulate.common import columns_for
from bistiff.simulate.fast import FastFunction
from bistiff.simulate.trajectory import Event, Segment, Trajectory

__all__ = ["Recorder"]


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

    def add(self, t, t_stop, z0, z_end, sol, s, label: StickSet, u_of: Callable, cap_of: Callable) -> None:
        """Record a piece [t, t_stop] of one stick set: its samples on the grid and at its ends.

        ``u_of(t)`` and ``cap_of(t)``: the motor input and the clutch capacities over the piece.
        """
        if np.isfinite(self.dt):
            grid = np.arange(np.ceil((t - self.t0) / self.dt - 1e-9), np.floor((t_stop - self.t0) / self.dt + 1e-9) + 1)
            tt = np.unique(np.concatenate([[t], self.t0 + grid * self.dt, [t_stop]]))
        else:  # only where the pieces start and stop
            tt = np.unique([t, t_stop])
        tt = tt[(tt >= t) & (tt <= t_stop)]
        zz = sol.sol(tt).T
        zz[0], zz[-1] = z0, z_end
        self.T.append(tt)
        self.CAP.append(np.array([cap_of(t_) for t_ in tt]))
        self.X.append(zz[:, :-2])
        self.WS.append(zz[:, -2:])
        self.U.append(np.array([u_of(t_) for t_ in tt]))
        self.labels.extend([label] * tt.size)
        self.masks.extend([label.mask] * tt.size)
        self.dirs.extend([s] * tt.size)
        self.segments.append(Segment(t, t_stop, label))

    def trajectory(self, model: FrictionModel, *, dynamics: Callable[[int], FastFunction], gap: FastFunction,
                   events: Sequence[Event], **meta) -> Trajectory:
        """The Trajectory of everything recorded: states, inputs, clutch torques, gaps, stick flags, losses.

        ``dynamics(mask)``: a stick set's dynamics (for the clutch torques), ``gap``: the slip velocities,
        ``events``: the stick/slip event log.
        """
        tA = np.concatenate(self.T)
        XA, UA = np.vstack(self.X), np.vstack(self.U)
        cols = columns_for(model.bsa, XA, UA)
        WA = np.vstack(self.WS)
        cols["W_motor"], cols["W_friction"] = WA[:, 0], WA[:, 1]
        cap = np.vstack(self.CAP)
        zetas = np.array([dynamics(m)(xx, uu, cc, ss)[dynamics(m).out["zeta"]]
                          for m, xx, uu, cc, ss in zip(self.masks, XA, UA, cap, self.dirs, strict=True)])
        gaps = np.array([gap(xx)[0] for xx in XA])
        for j, nm in enumerate(model.names):
            cols[f"M_{nm}"] = cap[:, j]
            cols[f"zeta_{nm}"] = zetas[:, j]
            cols[f"g_{nm}"] = gaps[:, j]
            cols[f"stick_{nm}"] = np.array([(m >> j) & 1 for m in self.masks], float)
        losses = np.zeros_like(tA)
        for ev in events:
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
                          events=tuple(events),
                          meta={"system": "bsa-friction", "clutches": list(model.names), **meta})
