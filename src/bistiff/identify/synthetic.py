"""Synthetic recordings of a BSA robot from bistiff's event-driven simulator, to try an identification on.

A multisine of motor velocity commands within the motor bound, a clutch schedule, the clutches acting
``latency`` after their commands, the motors lagging by ``lag`` (from their first command), and Gaussian
sensor noise on the measured channels; ``write_csv`` writes a recording as a robot's log would be.
"""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.hybrid.modes import Mode
from bistiff.identify.recording import Recording
from bistiff.params import paper_bsa, paper_chain
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["SCHEDULE", "robot", "record", "write_csv"]

SCHEDULE = ((0.0, "SEA-SEA"), (0.25, "SEA-DEC"), (0.5, "DEC-SEA"), (0.75, "SEA-SEA"))  # fractions of the duration


def robot(mass: tuple[float, ...] = (1.0, 1.0), stiffness: tuple[float, ...] = (1.0, 1.0),
          inertia: tuple[float, ...] = (1.0, 1.0), spring_inertia: tuple[float, ...] = (1.0, 1.0), *,
          com: tuple[float, ...] = (1.0, 1.0)) -> BsaSystem:
    """The paper's robot with its masses, inertias, stiffnesses and spring inertias scaled by these factors."""
    ch, b = paper_chain(), paper_bsa()
    links = tuple(replace(lk, mass=lk.mass * m, inertia=lk.inertia * j,
                          com=(lk.length / 2 if lk.com is None else lk.com) * c)
                  for lk, m, j, c in zip(ch.links, mass, inertia, com, strict=True))
    return BsaSystem(replace(ch, links=links),
                     replace(b, stiffness=tuple(k * s for k, s in zip(b.stiffness, stiffness, strict=True)),
                             spring_inertia=tuple(j * s for j, s in zip(b.spring_inertia, spring_inertia,
                                                                        strict=True))))


def record(system: BsaSystem, *, duration: float = 1.0, dt: float = 1e-3, seed: int = 0, noise: float = 1e-4,
           latency: float = 0.0, lag: float = 0.0, channels: tuple[str, ...] = ("q1", "q2", "theta1", "theta2"),
           schedule: tuple[tuple[float, str], ...] = SCHEDULE) -> Recording:
    """A recording of ``system`` (module docstring), named ``rec<seed>.csv``.

    The clutch commands at ``schedule``'s fractions of the duration.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + dt / 2, dt)
    freqs = (1.3, 2.9, 4.7, 7.1)
    u = np.column_stack([sum(0.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in freqs)
                         for _ in range(system.n)])
    u = np.clip(u, -2.0, 2.0)
    cmds = [(tc * duration, Mode.parse(m, system.n)) for tc, m in schedule]
    sched = Schedule(tuple([cmds[0]] + [(tc + latency, m) for tc, m in cmds[1:]]))
    controls = Controls(t, u[:-1], lag=lag) if lag > 0 else Controls(t, u[:-1])
    tr = simulate(system, system.rest_state(), controls, sched, samples_per_interval=1, rtol=1e-10, atol=1e-12)
    keep = np.concatenate([tr.t[1:] != tr.t[:-1], [True]])
    measured = {}
    for c in channels:
        if c.startswith("tau_spring"):
            i = int(c[10:]) - 1
            v = system.params.stiffness[i] * (tr[f"theta{i + 1}"] - tr[f"psi{i + 1}"])
        else:
            v = tr[c]
        measured[c] = np.interp(t, tr.t[keep], v[keep]) + rng.normal(0.0, noise, t.size)
    modes = tuple([m for tc, m in cmds if tc <= tk + 1e-12][-1] for tk in t)
    return Recording(name=f"rec{seed}.csv", t=t, modes=modes, u=u, measured=measured)


def write_csv(rec: Recording, path: str | Path) -> None:
    """The recording as a CSV file a robot would write."""
    cols = ["t", "mode", *(f"u{i + 1}" for i in range(rec.u.shape[1])), *rec.measured]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(rec.samples):
            w.writerow([repr(float(rec.t[k])), rec.modes[k].name, *(repr(float(x)) for x in rec.u[k]),
                        *(repr(float(rec.measured[c][k])) for c in rec.measured)])
