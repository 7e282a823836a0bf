"""The plant loop's side of a sampled controller: what differs at run time, and how a controller meets it.

``Disturbance``: the measurement noise and delay, the motor lag, the clutch latency and jitter, the start's offset.
``PlantLoop``: the samples of a controller on a reference's grid, the measured state at each (noise, delay), the
command saturated at the input bounds and passed through the first-order motor lag (exact: between two commands
the velocity relaxes exponentially towards the held one). The LQR's ``SampledController`` and the MPC's
``MpcController`` both compose one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bistiff.actuators.base import System
from bistiff.control.lqr import Reference
from bistiff.simulate.inputs import relaxing

__all__ = ["Disturbance", "PlantLoop"]


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """What differs from the plan at run time (the plant itself is passed to ``run``)."""

    x0_offset: tuple[float, ...] | None = None  # added to the plan's initial state
    motor_lag: float = 0.0  # s, first-order lag of the motor velocity
    motor_start: str = "rest"  # with a lag: the motor at rest at t = 0 ("rest"), or at its first command ("settled")
    noise: float = 0.0  # standard deviation of the measurement noise (state units), per state
    delay: float = 0.0  # s, measurement-to-command delay (rounded to whole samples)
    clutch_latency: float = 0.0  # s, every clutch command this late
    clutch_jitter: tuple[float, ...] = ()  # s, per switch, added to the latency
    seed: int = 0  # of the measurement noise

    def late(self, i: int) -> float:
        """How long after its command switch ``i``'s clutches act: the latency plus its jitter, at least 0 (s)."""
        return max(0.0, self.clutch_latency + (self.clutch_jitter[i] if i < len(self.clutch_jitter) else 0.0))


class PlantLoop:
    """The samples, the measurement and the actuation of one controller's run (module docstring)."""

    def __init__(self, system: System, ref: Reference, disturbance: Disturbance | None = None):
        self.ref = ref
        self.d = disturbance or Disturbance()
        self.lo, self.hi = system.input_bounds()
        self.rng = np.random.default_rng(self.d.seed)
        self.delay_k = int(round(self.d.delay / ref.dt))  # the measurement's delay in whole samples
        self.history: list[np.ndarray] = []  # measured states at the samples
        self.k_last = -1
        self.u_act: np.ndarray | None = None  # the motor velocity (with a lag) at the last call
        self.u_held = np.zeros(system.nu)  # the command held since then
        self.t_last = float(ref.t[0])

    def sample(self, t: float) -> int | None:
        """The index of the sample at t if t is a new one on the reference's grid, else None."""
        k = int(np.floor((t - self.ref.t[0]) / self.ref.dt + 1e-9))
        on_grid = abs(self.ref.t[0] + k * self.ref.dt - t) < 1e-9
        return k if on_grid and k > self.k_last and k < len(self.ref.u) else None

    def measure(self, k: int, x: np.ndarray) -> np.ndarray:
        """Sample ``k``'s measurement of the state ``x`` (with the noise), recorded in ``history``."""
        self.k_last = k
        x_hat = x + (self.rng.normal(0.0, self.d.noise, x.size) if self.d.noise > 0 else 0.0)
        self.history.append(x_hat)
        return x_hat

    def delayed(self, k: int) -> np.ndarray:
        """What the controller reads at sample ``k``: the measurement ``delay`` earlier (the first one before it)."""
        return self.history[max(0, k - self.delay_k)]

    def saturated(self, u: np.ndarray) -> np.ndarray:
        """The command within the input bounds."""
        return np.clip(u, self.lo, self.hi)

    def motor_velocity(self, t: float) -> np.ndarray | None:
        """The motors' velocity at t under the motor lag (the lag's state, as a motor encoder reads it).

        Before the first command: zero if the motors start at rest, None if settled at a command not yet given.
        Without a lag: the command held since the last call.
        """
        if self.d.motor_lag <= 0:
            return self.u_held.copy()
        if self.u_act is None:
            return np.zeros_like(self.u_held) if self.d.motor_start == "rest" else None
        return self.u_held + (self.u_act - self.u_held) * np.exp(-(t - self.t_last) / self.d.motor_lag)

    def lagged(self, t: float, u_cmd: np.ndarray) -> np.ndarray | Callable[[float], np.ndarray]:
        """The input from t on for the command ``u_cmd``: itself, or through the motor lag.

        Exact: the velocity relaxes exponentially towards the held command.
        """
        u: np.ndarray | Callable[[float], np.ndarray] = u_cmd
        if self.d.motor_lag > 0:
            tau = self.d.motor_lag
            if self.u_act is None:  # the motor starts at rest with the robot, or settled at its first command
                self.u_act = np.zeros_like(u_cmd) if self.d.motor_start == "rest" else u_cmd.copy()
                self.u_held = self.u_act.copy()
            self.u_act = self.u_held + (self.u_act - self.u_held) * np.exp(-(t - self.t_last) / tau)
            self.u_held = u_cmd
            u = relaxing(t, self.u_act.copy(), u_cmd, tau)
        self.t_last = t
        return u
