"""A chain driven by series elastic actuators of fixed stiffness (always coupled, no spring inertia).

State x = [theta, q, dq] in R^(3n); input u = dtheta in R^n.   M ddq + h + K (q - theta) = 0.
With ``motor_lag`` the motor velocity is a state omega following its command u (``System._motor_states``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System
from bistiff.errors import expect
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ActuatorKind, ChainParams, DesignSpace, SeaParams, as_dict

__all__ = ["SeaSystem"]


class SeaSystem(System):
    """A chain driven by series elastic actuators of fixed stiffness, always coupled to the link."""

    kind = ActuatorKind.SEA

    def __init__(self, chain: ChainParams | SpatialChainParams, sea: SeaParams, design: DesignSpace | None = None,
                 *, motor_lag: float = 0.0):
        super().__init__(chain, design, motor_lag=motor_lag)
        expect("sea", sea, SeaParams, "a SeaParams (bistiff.paper_sea())")
        n = self.n
        if len(sea.stiffness) != n:
            raise ValueError(f"sea.stiffness has {len(sea.stiffness)} entries: must have one per joint ({n})")
        self._design_check(("stiffness",))
        self.params = sea
        self.theta = ca.SX.sym("theta", n)
        self.K = self._designed("stiffness", "lnK", sea.stiffness)  # a number, or exp of a design state
        self.u = ca.SX.sym("dtheta", n)
        self.omega, self.dtheta, self.omega_rate = self._motor_states(self.u)
        self.x = ca.vertcat(self.theta, self.chain.q, self.chain.dq, self.omega, self.design_x)
        idx = [f"{i + 1}" for i in range(n)]
        self.state_names = tuple([f"theta{i}" for i in idx] + [f"q{i}" for i in idx] + [f"dq{i}" for i in idx]) \
            + self.lag_names() + self.design_names()
        self.input_names = tuple(f"dtheta{i}" for i in idx)
        self.spring_torque = self.K * (self.theta - self.chain.q)

    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Link angles and rates (q, dq) as expressions in (x, u)."""
        return self.chain.q, self.chain.dq

    def spring_terms(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(spring kinetic, spring potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        defl = self.theta - self.chain.q
        s_pot = 0.5 * self.K * defl ** 2
        p_out = self.spring_torque * self.chain.dq
        des = self.spring_torque * (self.dtheta - self.chain.dq)
        return ca.SX(0), s_pot, p_out, des

    def _motor_power_expr(self) -> ca.SX:
        return self.spring_torque * self.dtheta

    def _build_flow(self, mode: Mode | None) -> Flow:
        ddq = ca.solve(self.chain.M_expr, self.spring_torque - self.chain.h_expr)
        xdot = ca.vertcat(self.dtheta, self.chain.dq, ddq, self.omega_rate, ca.SX.zeros(self.design_x.numel()))
        f = sx_function("f_sea", [self.x, self.u], [xdot], ["x", "u"], ["xdot"])
        g = sx_function("g_sea", [self.x], [self.x, ca.SX.zeros(0, 1)], ["x"], ["x_plus", "Lam"])
        lam = sx_function("lam_sea", [self.x, self.u], [ca.SX.zeros(0, 1)], ["x", "u"], ["lam"])
        return Flow(mode=None, f=f, g=g, extra=lam)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Motor velocity bounds, each (n,) in rad/s."""
        b = np.full(self.n, self.params.motor_velocity_max)
        return -b, b

    def describe(self) -> dict:
        """Parameters, for provenance."""
        return {**super().describe(), "sea": as_dict(self.params)}
