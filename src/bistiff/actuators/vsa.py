"""A chain driven by variable stiffness actuators (Section II-C, eq. 10).

State x = [theta, k, q, dq] in R^(4n); input u = [dtheta, dk] in R^(2n) (rad/s, Nm/(rad s)).

    M(q) ddq + h(q, dq) + K (q - theta) = 0,   K = diag(k)

The paper prints K (theta - q) in eq. (9); with the spring potential V_s = 1/2 sum k_i (theta_i - q_i)^2
the generalised spring force is dV_s/dq = K (q - theta), which restores q towards theta. Eq. (10) as
printed, M^-1 (-h - K (theta - q)), has the same sign slip; this package uses the physical sign.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System
from bistiff.errors import expect
from bistiff.hybrid.modes import Mode
from bistiff.model.functions import sx_function
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ActuatorKind, ChainParams, VsaParams, as_dict

__all__ = ["VsaSystem"]


class VsaSystem(System):
    """A chain driven by variable stiffness actuators (eq. 10): motor position and stiffness are inputs."""

    kind = ActuatorKind.VSA

    def __init__(self, chain: ChainParams | SpatialChainParams, vsa: VsaParams):
        super().__init__(chain)
        expect("vsa", vsa, VsaParams, "a VsaParams (bistiff.paper_vsa())")
        n = self.n
        self.params = vsa
        self.theta = ca.SX.sym("theta", n)
        self.k = ca.SX.sym("k", n)
        q, dq = self.chain.q, self.chain.dq
        self.x = ca.vertcat(self.theta, self.k, q, dq)
        self.u_theta = ca.SX.sym("dtheta", n)
        self.u_k = ca.SX.sym("dk", n)
        self.u = ca.vertcat(self.u_theta, self.u_k)
        idx = [f"{i + 1}" for i in range(n)]
        self.state_names = tuple([f"theta{i}" for i in idx] + [f"k{i}" for i in idx] + [f"q{i}" for i in idx]
                                 + [f"dq{i}" for i in idx])
        self.input_names = tuple([f"dtheta{i}" for i in idx] + [f"dk{i}" for i in idx])
        self.spring_torque = self.k * (self.theta - q)

    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Link angles and rates (q, dq) as expressions in (x, u)."""
        return self.chain.q, self.chain.dq

    def spring_terms(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(spring kinetic, spring potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        defl = self.theta - self.chain.q
        s_pot = 0.5 * self.k * defl ** 2
        p_out = self.spring_torque * self.chain.dq
        des = 0.5 * self.u_k * defl ** 2 + self.spring_torque * (self.u_theta - self.chain.dq)
        return ca.SX(0), s_pot, p_out, des

    def _motor_power_expr(self) -> ca.SX:
        defl = self.theta - self.chain.q
        return self.spring_torque * self.u_theta + 0.5 * self.u_k * defl ** 2

    def _build_flow(self, mode: Mode | None) -> Flow:
        dq = self.chain.dq
        ddq = ca.solve(self.chain.M_expr, self.spring_torque - self.chain.h_expr)
        xdot = ca.vertcat(self.u_theta, self.u_k, dq, ddq)
        f = sx_function("f_vsa", [self.x, self.u], [xdot], ["x", "u"], ["xdot"])
        g = sx_function("g_vsa", [self.x], [self.x, ca.SX.zeros(0, 1)], ["x"], ["x_plus", "Lam"])
        lam = sx_function("lam_vsa", [self.x, self.u], [ca.SX.zeros(0, 1)], ["x", "u"], ["lam"])
        return Flow(mode=None, f=f, g=g, extra=lam)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of [motor velocities (rad/s), stiffness rates (Nm/(rad s))], each (2n,)."""
        b = np.concatenate([np.full(self.n, self.params.motor_velocity_max),
                            np.full(self.n, self.params.stiffness_rate_max)])
        return -b, b

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """State bounds, each (nx,): the stiffness within [stiffness_min, stiffness_max], the rest free."""
        lo, hi = super().state_bounds()
        lo[self.n:2 * self.n] = self.params.stiffness_min
        hi[self.n:2 * self.n] = self.params.stiffness_max
        return lo, hi

    def free_initial_states(self) -> tuple[int, ...]:
        """The initial stiffnesses, which the optimiser chooses."""
        return tuple(range(self.n, 2 * self.n))

    def describe(self) -> dict:
        """Parameters, for provenance."""
        return {**super().describe(), "vsa": as_dict(self.params)}
