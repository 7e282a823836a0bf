"""Synthetic recordings of a BSA robot from bistiff's event-driven simulator, to try an identification on.

A multisine of motor velocity commands within the motor bound, a clutch schedule, the clutches acting
``latency`` after their commands, the motors lagging by ``lag`` (from their first command), and Gaussian
sensor noise on the measured channels; ``write_csv`` writes a recording as a robot's log would be.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.hybrid.modes import Mode
from bistiff.identify.recording import Recording, write_recording
from bistiff.params import paper_bsa, paper_chain
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["SCHEDULE", "Noise", "robot", "record", "play", "write_csv", "truth_experiment"]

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


DT = 1e-3  # s, the recordings' sample interval (1 kHz)


def record(system: BsaSystem, *, duration: float = 1.0, seed: int = 0, noise: float = 1e-4,
           latency: float = 0.0, lag: float = 0.0, channels: tuple[str, ...] = ("q1", "q2", "theta1", "theta2"),
           schedule: tuple[tuple[float, str], ...] = SCHEDULE, engine: str = "bistiff") -> Recording:
    """A recording of ``system`` (module docstring), named ``rec<seed>.csv``, made by ``engine`` (``play``).

    The clutch commands at ``schedule``'s fractions of the duration.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + DT / 2, DT)
    freqs = (1.3, 2.9, 4.7, 7.1)
    u = np.column_stack([sum(0.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in freqs)
                         for _ in range(system.n)])
    u = np.clip(u, -2.0, 2.0)
    cmds = [(tc * duration, Mode.parse(m, system.n)) for tc, m in schedule]
    modes = tuple([m for tc, m in cmds if tc <= tk + 1e-12][-1] for tk in t)
    commands = Recording(name=f"rec{seed}.csv", t=t, modes=modes, u=u, measured={})
    return play(system, commands, Noise(noise, rng), latency=latency, lag=lag, channels=channels, engine=engine)


@dataclass(frozen=True)
class Noise:
    """Gaussian sensor noise: its standard deviation and the generator drawing it."""

    std: float
    rng: np.random.Generator


ENGINES = ("bistiff", "mujoco")


def play(system: BsaSystem, commands: Recording, noise: Noise, *, latency: float = 0.0, lag: float = 0.0,
         channels: tuple[str, ...] = ("q1", "q2", "theta1", "theta2"), engine: str = "bistiff") -> Recording:
    """``commands`` (a recording's t, modes and u: e.g. ``bistiff excite``'s) played on ``system``, recorded.

    Every clutch command acts ``latency`` late, the motors lag by ``lag``; the channels are sampled at the
    commands' times with the noise added. ``engine``: bistiff's event-driven simulator, or MuJoCo's replay of
    the exported model (``bistiff.mujoco``: another engine's physics, its clutches joint equalities).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    t, cmds = commands.t, [(float(commands.t[0]), commands.modes[0]), *((tc, m) for tc, _, m in commands.switches())]
    sched = Schedule(tuple([cmds[0]] + [(tc + latency, m) for tc, m in cmds[1:]]))
    if engine == "mujoco":
        from bistiff.mujoco.replay import replay

        plant = system.with_motor_lag(lag) if lag > 0 else system
        tr = replay(plant, plant.rest_state(), Controls(t, commands.u[:-1]), sched).trajectory
    else:
        controls = Controls(t, commands.u[:-1], lag=lag) if lag > 0 else Controls(t, commands.u[:-1])
        tr = simulate(system, system.rest_state(), controls, sched, samples_per_interval=1, rtol=1e-10, atol=1e-12)
    keep = np.concatenate([tr.t[1:] != tr.t[:-1], [True]])
    measured = {}
    for c in channels:
        if c.startswith("tau_spring"):
            i = int(c[10:]) - 1
            v = system.params.stiffness[i] * (tr[f"theta{i + 1}"] - tr[f"psi{i + 1}"])
        else:
            v = tr[c]
        measured[c] = np.interp(t, tr.t[keep], v[keep]) + noise.rng.normal(0.0, noise.std, t.size)
    return replace(commands, measured=measured)


def write_csv(rec: Recording, path: str | Path) -> None:
    """The recording as a CSV file a robot would write (``bistiff.identify.recording.write_recording``)."""
    write_recording(rec, path)


def truth_experiment(identified_toml: Path, truth: dict[str, float]):
    """The plant synthetic recordings were made on, as an experiment: an identified file with the truth put in.

    ``truth``: ``mass1``, ``stiffness2``, ``motor_lag``, ... (as examples/identify/truth.json has them); the
    other values are the file's.
    """
    import tomllib

    from bistiff.experiments.config import parse

    data = tomllib.loads(Path(identified_toml).read_text())
    act = data["actuator"]
    for name, value in truth.items():
        base = name.rstrip("0123456789")
        if base in ("mass", "inertia", "com"):
            data["links"][int(name[len(base):]) - 1][base] = value
        elif base in ("stiffness", "spring_inertia"):
            act[base][int(name[len(base):]) - 1] = value
        else:
            act[name] = value
    return parse(data)
