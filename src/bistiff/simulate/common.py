"""Pieces shared by the ideal and the frictional simulators: numeric functions per system, sample columns."""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from bistiff.actuators.base import System, clear_system_caches
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.simulate.fast import FastFunction

__all__ = ["numeric", "columns_for", "held", "DEFAULT_RTOL", "DEFAULT_ATOL"]

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-11

def clear_cache() -> None:
    """Forget everything built so far (``bistiff.clear_caches``)."""
    clear_system_caches("numeric")


class Numeric:
    """Fast numeric versions of a system's symbolic functions, made once per system."""

    def __init__(self, system: System):
        self.system = system
        x, u = system.x, system.u
        E = system.energy(x, u)
        p, v, speed = system.tcp(x, u)
        P = system.motor_power(x, u)
        Pout, dEs, Pin = system.spring_power(x, u)
        self.observe = FastFunction(sx_function(
            "observe", [x, u], [E, ca.vertcat(p, v, speed), P, Pout, Pin], ["x", "u"],
            ["E", "tcp", "P", "P_out", "P_in"]))
        self._flows: dict = {}
        self._jumps: dict = {}

    def flow_with_work(self, mode: Mode | None) -> FastFunction:
        """``(x, u) -> [xdot; quadratures]`` for a mode.

        The quadratures, integrated with the state, are the total motor work and, per
        actuator, the positive and negative parts of its power (``WORK_COLUMNS``).
        """
        if mode not in self._flows:
            s = self.system
            xdot = s.flow(mode).f(s.x, s.u)
            P = s.motor_power(s.x, s.u)
            quad = ca.vertcat(ca.sum1(P), ca.fmax(P, 0), ca.fmin(P, 0))
            self._flows[mode] = FastFunction(
                sx_function("f_work", [s.x, s.u], [ca.vertcat(xdot, quad)], ["x", "u"], ["z"]))
        return self._flows[mode]

    @property
    def work_columns(self) -> tuple[str, ...]:
        n = self.system.n
        return ("W_motor",) + tuple(f"W_pos{i + 1}" for i in range(n)) + tuple(f"W_neg{i + 1}" for i in range(n))

    def jump(self, mode: Mode | None) -> FastFunction:
        if mode not in self._jumps:
            self._jumps[mode] = FastFunction(self.system.flow(mode).g)
        return self._jumps[mode]


def numeric(system: System) -> Numeric:
    """The system's numeric functions (made once per system)."""
    c = system.cache("numeric")
    if "functions" not in c:
        c["functions"] = Numeric(system)
    return c["functions"]


def columns_for(system: System, xs: np.ndarray, us: np.ndarray) -> dict[str, np.ndarray]:
    """Named columns for samples xs (K, nx), us (K, nu): states, inputs, energies, TCP, powers."""
    obs = numeric(system).observe
    rows = [obs(x, u) for x, u in zip(xs, us, strict=True)]
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(system.state_names):
        cols[name] = xs[:, j].copy()
    for j, name in enumerate(system.input_names):
        cols[name] = us[:, j].copy()
    E = np.array([r[0] for r in rows])
    for j, name in enumerate(system.energy_names):
        cols[f"E_{name}"] = E[:, j]
    cols["E_total"] = E.sum(axis=1)
    tcp = np.array([r[1] for r in rows])
    d = (tcp.shape[1] - 1) // 2  # 2 (planar: x right, y up) or 3 (spatial: the URDF's x, y, z, z up)
    for j, axis in enumerate("xyz"[:d]):
        cols[f"tcp_{axis}"], cols[f"tcp_v{axis}"] = tcp[:, j], tcp[:, d + j]
    cols["v_tcp"] = tcp[:, -1]
    n = system.n
    for name, idx in (("P_motor", 2), ("P_out", 3), ("P_in", 4)):
        arr = np.array([r[idx] for r in rows]).reshape(-1, n)
        for i in range(n):
            cols[f"{name}{i + 1}"] = arr[:, i]
    return cols


def held(u: np.ndarray) -> Callable[[float], np.ndarray]:
    """The input u held on an interval (a sampled controller's zero-order hold)."""
    return lambda t: u
