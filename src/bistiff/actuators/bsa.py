"""A chain of n links driven by bi-stiffness actuators (Section II-A/B).

State x = [theta, psi, q, dpsi, dq] in R^(5n)  (= [theta, xi, dxi], xi = [psi, q]); input u = dtheta in
R^n (rad/s, ideal motor velocity source). With ``motor_lag`` the motor velocity is a state omega (after dq)
following its command u through a first-order lag (``System._motor_states``). Mode p fixes each clutch
(DEC/SEA), constraint C_p dxi = 0.

    Pi(xi) ddxi + eta(xi, dxi) + tau_k = C_p^T lam,   Pi = blkdiag(B, M(q)),  eta = [0; h(q, dq)]

The spring potential is V_s = 1/2 sum K_i (theta_i - psi_i)^2, so the generalised spring force is
tau_k = dV_s/dxi = [K (psi - theta); 0]. The paper prints tau_k = [K (theta - psi); 0], which with this
left-hand-side placement would push psi away from theta (an unstable spring); this package uses the
physical sign, checked by the energy tests (tests/physics/test_bsa.py::test_spring_restores).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from bistiff.actuators.base import Flow, System
from bistiff.errors import expect
from bistiff.hybrid.constrained import Constraint, eliminate, impulsive_reset
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.model.functions import sx_function
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ActuatorKind, BsaParams, ChainParams, DesignSpace, as_dict

__all__ = ["BsaSystem"]


class BsaSystem(System):
    """BSA-driven chain. ``flow(mode)`` gives f_p, g_p (jump into p) and lam_p."""

    kind = ActuatorKind.BSA
    hybrid = True

    def __init__(self, chain: ChainParams | SpatialChainParams, bsa: BsaParams, design: DesignSpace | None = None,
                 *, motor_lag: float = 0.0, uncertain: bool = False):
        """The BSA chain; ``uncertain``: with the relative errors of its parameters as constant states.

        Every link's mass, inertia and centre of mass and every joint's stiffness and spring inertia
        (``e_mass1``, ..., after the others: a problem's x0 gives their values), the robustness samples' errors
        (``bistiff.robustness.spec``).
        """
        super().__init__(chain, design, motor_lag=motor_lag, uncertain=uncertain)
        expect("bsa", bsa, BsaParams, "a BsaParams (bistiff.paper_bsa())")
        n = self.n
        if len(bsa.stiffness) != n:
            raise ValueError(f"bsa.stiffness has {len(bsa.stiffness)} entries: must have one per joint ({n})")
        self._design_check(("stiffness", "spring_inertia"))
        self.params = bsa
        self.theta = ca.SX.sym("theta", n)
        self.psi = ca.SX.sym("psi", n)
        self.dpsi = ca.SX.sym("dpsi", n)
        self.xi = ca.vertcat(self.psi, self.chain.q)
        self.dxi = ca.vertcat(self.dpsi, self.chain.dq)
        # K_i and J_s,i: numbers, or (with ``design``) exp of constant states appended to x
        self.K = self._uncertain_value("stiffness", bsa.stiffness) if uncertain else \
            self._designed("stiffness", "lnK", bsa.stiffness)
        self.Js = self._uncertain_value("spring_inertia", bsa.spring_inertia) if uncertain else \
            self._designed("spring_inertia", "lnJs", bsa.spring_inertia)
        self.u = ca.SX.sym("dtheta", n)
        self.omega, self.dtheta, self.omega_rate = self._motor_states(self.u)
        self.x = ca.vertcat(self.theta, self.xi, self.dxi, self.omega, self.design_x)
        idx = [f"{i + 1}" for i in range(n)]
        self.state_names = tuple(
            [f"theta{i}" for i in idx] + [f"psi{i}" for i in idx] + [f"q{i}" for i in idx]
            + [f"dpsi{i}" for i in idx] + [f"dq{i}" for i in idx]) + self.lag_names() + self.design_names()
        self.input_names = tuple(f"dtheta{i}" for i in idx)

        B = ca.diag(self.Js)
        M = self.chain.M_expr
        self.Pi = ca.diagcat(B, M)
        self.eta = ca.vertcat(ca.SX.zeros(n), self.chain.h_expr)
        self.spring_torque = self.K * (self.theta - self.psi)  # torque the spring exerts on its output
        self.tau_k = ca.vertcat(-self.spring_torque, ca.SX.zeros(n))  # = dV_s / dxi
        self.design_rates = ca.SX.zeros(self.design_x.numel())  # the design states' rates

    def link_motion(self) -> tuple[ca.SX, ca.SX]:
        """Link angles and rates (q, dq) as expressions in (x, u)."""
        return self.chain.q, self.chain.dq

    def spring_terms(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(spring kinetic, spring potential per joint, P_out per joint, dE_s per joint) in (x, u)."""
        s_kin = 0.5 * ca.sum1(self.Js * self.dpsi ** 2)
        s_pot = 0.5 * self.K * (self.theta - self.psi) ** 2
        p_out = self.spring_torque * self.dpsi  # the spring's output end moves with psi (braked: no work)
        des = self.spring_torque * (self.dtheta - self.dpsi)
        return s_kin, s_pot, p_out, des

    def _motor_power_expr(self) -> ca.SX:
        return self.spring_torque * self.dtheta

    @property
    def has_clutches(self) -> bool:
        """A BSA's clutches: a brake and a coupling per joint."""
        return True

    def _measures(self, mode: Any) -> dict[str, ca.Function]:
        """The spring's measures and, in a mode, the clutch torques of eq. (3).

        ``brake_torque``: lam_i at joints whose clutch is DEC (zero elsewhere); ``coupling_torque``: at joints in SEA.
        """
        out = super()._measures(mode)
        if isinstance(mode, Mode):
            lam = self.flow(mode).extra(self.x, self.u)
            dec = ca.DM([1.0 if c is Clutch.DEC else 0.0 for c in mode.clutches])
            out["brake_torque"] = ca.Function("brake_torque", [self.x, self.u], [dec * lam])
            out["coupling_torque"] = ca.Function("coupling_torque", [self.x, self.u], [(1 - dec) * lam])
        return out

    def _build_flow(self, mode: Mode | None) -> Flow:
        if mode is None:  # an internal invariant, not bad input
            raise AssertionError("expected mode is not None")
        con = Constraint.of(mode.constraint_matrix())
        ddxi, lam = eliminate(self.Pi, con, -(self.eta + self.tau_k))
        dxi_plus, Lam = impulsive_reset(self.Pi, con, self.dxi)
        xdot = ca.vertcat(self.dtheta, self.dxi, ddxi, self.omega_rate, self.design_rates)
        x_plus = ca.vertcat(self.theta, self.xi, dxi_plus, self.omega, self.design_x)
        tag = mode.name.replace("-", "_")
        return Flow(
            mode=mode,
            f=sx_function(f"f_{tag}", [self.x, self.u], [xdot], ["x", "u"], ["xdot"]),
            g=sx_function(f"g_{tag}", [self.x], [x_plus, Lam], ["x"], ["x_plus", "Lam"]),
            extra=sx_function(f"lam_{tag}", [self.x, self.u], [lam], ["x", "u"], ["lam"]),
        )

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Motor velocity bounds, each (n,) in rad/s."""
        b = np.full(self.n, self.params.motor_velocity_max)
        return -b, b

    def describe(self) -> dict:
        """Parameters, for provenance."""
        return {**super().describe(), "bsa": as_dict(self.params)}

    @cached_property
    def relaxed(self) -> Flow:
        """The clutches as continuous variables c in [0, 1]^n (contact-implicit optimisation).

        Joint i's constraint row is e_i^T dxi - c_i e_(n+i)^T dxi = 0 (c = 0: DEC, c = 1: SEA), in place of C_p
        in the same flow map (eq. 3, 6) and impulsive reset (eq. 5). ``f(x, u, c)``, ``g(x, c)``.
        """
        n = self.n
        c = ca.SX.sym("c", n)
        # kernel of C: dpsi = c * dq, so dxi = [diag(c); I] dq
        con = Constraint(C=ca.horzcat(ca.SX.eye(n), -ca.diag(c)), N=ca.vertcat(ca.diag(c), ca.SX.eye(n)))
        ddxi, lam = eliminate(self.Pi, con, -(self.eta + self.tau_k))
        dxi_plus, Lam = impulsive_reset(self.Pi, con, self.dxi)
        return Flow(
            mode=None,
            f=sx_function("f_relaxed", [self.x, self.u, c],
                          [ca.vertcat(self.dtheta, self.dxi, ddxi, self.omega_rate, self.design_rates)],
                          ["x", "u", "c"], ["xdot"]),
            g=sx_function("g_relaxed", [self.x, c],
                          [ca.vertcat(self.theta, self.xi, dxi_plus, self.omega, self.design_x), Lam],
                          ["x", "c"], ["x_plus", "Lam"]),
            extra=sx_function("lam_relaxed", [self.x, self.u, c], [lam], ["x", "u", "c"], ["lam"]),
        )

    # Building blocks for the frictional clutch model (same expressions, no second copy).
    def terms(self) -> ca.Function:
        """(x) -> (Pi, eta + tau_k): the generalised inertia and the bias forces of eq. (1)."""
        return sx_function("bsa_terms", [self.x], [self.Pi, self.eta + self.tau_k], ["x"], ["Pi", "bias"])

