"""The start of an experiment's motion: at rest at ``q0``, springs relaxed or holding gravity.

``start = "rest"``: at rest at q0 with every spring relaxed (theta = psi = q0); the paper's start (q0 = 0,
hanging, where gravity loads no joint). ``start = "equilibrium"``: at rest at q0 with the springs of the first
stage's coupled joints pre-deflected to hold gravity, K_i (theta_i - psi_i) = g_i(q0), so that the motion at
t = 0 with zero input has zero acceleration. A joint whose clutch is decoupled in the first stage (DEC: the
link is free, its spring braked) cannot hold a gravity load: refused naming the joint and its torque. The
default is "equilibrium" where gravity loads a joint at q0, else "rest" (the same state there).

An SEA holds gravity with its spring as a coupled BSA does; a rigid chain holds any load (its joint rates are
the inputs). Refused: the VSA (its initial stiffness is the optimiser's choice) and a designed stiffness (the
deflection would move with it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bistiff.actuators.base import LOAD_TOL, System
from bistiff.errors import ConfigError
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.params import ActuatorKind

__all__ = ["START_READINGS", "start_state", "default_start"]

START_READINGS = ("rest", "equilibrium")


def default_start(system: System, q0: ArrayLike | None) -> str:
    """The default start: "equilibrium" where gravity loads a joint at q0, else "rest"."""
    q = np.zeros(system.n) if q0 is None else np.asarray(q0, float)
    return "equilibrium" if np.abs(system.gravity_torques(q)).max() > LOAD_TOL else "rest"


def _stiffness(system: System) -> np.ndarray:
    import casadi as ca

    k = getattr(system, "K", None)
    if system.kind == ActuatorKind.VSA:
        raise ConfigError("robot.start = \"equilibrium\": the vsa's initial stiffness is the optimiser's choice, so "
                          "its spring's deflection is not fixed; give robot.start = \"rest\"")
    if not isinstance(k, ca.DM):
        raise ConfigError(f"robot.start = \"equilibrium\": the {system.kind} actuator's stiffness is designed (the "
                          "deflection that holds gravity would move with it); give robot.start = \"rest\"")
    return np.asarray(k, float).ravel()


def start_state(system: System, q0: ArrayLike | None, start: str, first: Mode | None) -> np.ndarray:
    """The state at t = 0 (module docstring); ConfigError for a loaded joint that cannot be held."""
    x = system.rest_state()
    n = system.n
    q = np.zeros(n) if q0 is None else np.asarray(q0, float)
    names = system.state_names
    for prefix in ("q", "theta", "psi"):
        for i in range(n):
            if f"{prefix}{i + 1}" in names:
                x[names.index(f"{prefix}{i + 1}")] = q[i]
    if start == "rest" or system.kind == ActuatorKind.RIGID:
        return x
    g = system.gravity_torques(q)
    joint_names = getattr(system.chain_params, "names", ()) or tuple(f"joint {i + 1}" for i in range(n))
    if first is not None:
        for i, c in enumerate(first.clutches):
            if c is Clutch.DEC and abs(g[i]) > LOAD_TOL:
                raise ConfigError(f"robot.start = \"equilibrium\": {joint_names[i]} is decoupled (DEC) in the first "
                                  f"stage {first.name}, its link free, and gravity loads it with {g[i]:.4g} Nm at q0: "
                                  "start in a mode that couples it (SEA), or at a q0 that does not load it")
    K = _stiffness(system)
    for i in range(n):
        if f"theta{i + 1}" in names:
            x[names.index(f"theta{i + 1}")] = q[i] + g[i] / K[i]  # K (theta - q) = g: the spring holds the link
    return x
