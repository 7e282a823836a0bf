"""A rigid, velocity-driven chain: the baseline with no elasticity.

State x = q in R^n; input u = dq in R^n (rad/s). The link rates are the input, so quantities that need
velocities (kinetic energy, TCP velocity) take (x, u). Within an interval of constant u, the motor power
is u^T h(q, u) (= d/dt of kinetic + potential energy, since u^T C u = 1/2 u^T dM/dt u); an input step is an
impulsive change of kinetic energy that the motors supply instantly.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ActuatorKind, ChainParams

__all__ = ["RigidSystem"]


class RigidSystem(System):
    """A rigid chain whose link rates are the inputs (velocity sources), the baseline without elasticity."""

    kind = ActuatorKind.RIGID

    def __init__(self, chain: ChainParams | SpatialChainParams, *, motor_velocity_max: float = 2.0):
        super().__init__(chain)
        if not motor_velocity_max > 0:
            raise ValueError(f"rigid.motor_velocity_max = {motor_velocity_max}: must be > 0 rad/s")
        self.motor_velocity_max = float(motor_velocity_max)
        self.x = self.chain.q
        self.u = ca.SX.sym("dq_cmd", self.n)
        idx = [f"{i + 1}" for i in range(self.n)]
        self.state_names = tuple(f"q{i}" for i in idx)
        self.input_names = tuple(f"dq{i}" for i in idx)

    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Link angles and rates (q, dq) as expressions in (x, u)."""
        # dq is the input; substitute it for the chain's dq symbol
        return self.chain.q, self.u

    def spring_terms(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(spring kinetic, spring potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        z = ca.SX.zeros(self.n)
        return ca.SX(0), z, z, z

    def _motor_power_expr(self) -> ca.SX:
        h = ca.substitute(self.chain.h_expr, self.chain.dq, self.u)
        return self.u * h

    def _build_flow(self, mode: Mode | None) -> Flow:
        f = sx_function("f_rigid", [self.x, self.u], [self.u], ["x", "u"], ["xdot"])
        g = sx_function("g_rigid", [self.x], [self.x, ca.SX.zeros(0, 1)], ["x"], ["x_plus", "Lam"])
        lam = sx_function("lam_rigid", [self.x, self.u], [ca.SX.zeros(0, 1)], ["x", "u"], ["lam"])
        return Flow(mode=None, f=f, g=g, extra=lam)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Link rate bounds, each (n,) in rad/s."""
        b = np.full(self.n, self.motor_velocity_max)
        return -b, b

    def describe(self) -> dict:
        """Parameters, for provenance."""
        return {**super().describe(), "rigid": {"motor_velocity_max": self.motor_velocity_max}}
