"""Frictional contact model of the switch-and-hold mechanism (Section II-E, eqs. 11-14, Table II).

Each joint i has two friction-disc clutches: a brake (gap velocity g = dpsi_i, the paper's A and C) and a
coupling (g = dpsi_i - dq_i, the paper's B and D); clutch order is [brake_1, coupling_1, brake_2, ...],
lettered A, B, C, D, ... With Gamma_j = dg_j/dxi (constant) and a stick set S (the others slip, D):

    Pi ddxi + eta + tau_k = Gamma_S^T zeta_S + Gamma_D^T zeta_D                              (11)
    zeta_D,j = -s_j M_j(t)   (Coulomb, s_j = sign of the slip velocity g_j)                 (13)
    Gamma_S Pi^-1 Gamma_S^T zeta_S = Gamma_S Pi^-1 (eta + tau_k - Gamma_D^T zeta_D)          (12, jointly)

Eq. (12) as printed gives each sticking torque alone; with two sticking clutches that ignores their
coupling through Pi^-1, so here all sticking torques are solved from one linear system.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.errors import expect
from bistiff.hybrid.constrained import Constraint, eliminate, impulsive_reset
from bistiff.hybrid.modes import TABLE_II, Clutch, Mode, StickSet, clutch_index, clutch_names
from bistiff.model.functions import sx_function

# StickSet, clutch_names and TABLE_II live in hybrid.modes
__all__ = ["FrictionModel", "StickSet", "clutch_names", "TABLE_II"]


@dataclass(frozen=True)
class StickFunctions:
    """Numeric functions of one stick set."""

    mask: int
    f: ca.Function  # (x, u, Mcap, s) -> (z_dot = [xdot; P_motor; P_friction], zeta, g)


class FrictionModel:
    """The BSA system with 2n friction clutches. Uses the BSA's own Pi, eta, tau_k (no second copy)."""

    def __init__(self, bsa: BsaSystem):
        expect("bsa", bsa, BsaSystem, "a BsaSystem (the friction clutches are a BSA's)")
        if bsa.motor_lag > 0:
            raise ValueError("FrictionModel: a BSA with a motor-lag state; the friction simulator takes the lag as "
                             "Controls(lag=...)")
        self.bsa = bsa
        n = bsa.n
        self.n = n
        self.names = clutch_names(n)
        G = np.zeros((2 * n, 2 * n))
        for i in range(n):  # the gap rows are the mode constraint rows (Mode.constraint_matrix) of DEC and SEA
            for c in Clutch:
                one = Mode(tuple(c if k == i else Clutch.DEC for k in range(n)))
                G[clutch_index(i, c)] = one.constraint_matrix()[i]
        self.Gamma = G
        self.Mcap = ca.SX.sym("Mcap", 2 * n)
        self.s = ca.SX.sym("s", 2 * n)
        self._cache: dict[int, StickFunctions] = {}

    @cached_property
    def gap(self) -> ca.Function:
        """``x -> g`` (2n,): the slip velocity of every clutch (rad/s)."""
        return sx_function("gap", [self.bsa.x], [ca.DM(self.Gamma) @ self.bsa.dxi], ["x"], ["g"])

    def stick(self, mask: int) -> StickFunctions:
        """Dynamics with the clutches of ``mask`` sticking and the others slipping with directions s."""
        if mask not in self._cache:
            self._cache[mask] = self._build(mask)
        return self._cache[mask]

    def _build(self, mask: int) -> StickFunctions:
        b = self.bsa
        n2 = 2 * self.n
        S = [j for j in range(n2) if mask >> j & 1]
        D = [j for j in range(n2) if not mask >> j & 1]
        G = ca.DM(self.Gamma)
        bias = b.eta + b.tau_k
        zeta = ca.SX.zeros(n2)
        force = -bias
        if D:
            zD = -self.s[D] * self.Mcap[D]
            force = force + G[D, :].T @ zD
            for k, j in enumerate(D):
                zeta[j] = zD[k]
        ddxi, zS = eliminate(b.Pi, Constraint.of(np.asarray(G[S, :]).reshape(len(S), n2)), force)
        for k, j in enumerate(S):
            zeta[j] = zS[k]
        g = G @ b.dxi
        xdot = ca.vertcat(b.u, b.dxi, ddxi, b.design_rates)  # a designed system's design states are constant
        p_motor = ca.sum1(b.spring_torque * b.u)
        p_fric = -ca.dot(zeta[D], g[D]) if D else ca.SX(0)  # = sum M_j |g_j| >= 0 while slipping
        f = sx_function(f"friction_{mask}", [b.x, b.u, self.Mcap, self.s],
                        [ca.vertcat(xdot, p_motor, p_fric), zeta, g], ["x", "u", "Mcap", "s"],
                        ["z_dot", "zeta", "g"])
        return StickFunctions(mask=mask, f=f)

    def project(self, mask: int) -> ca.Function:
        """Velocity projection enforcing Gamma_S dxi = 0 (for exact sticking at a located zero crossing)."""
        b = self.bsa
        S = [j for j in range(2 * self.n) if mask >> j & 1]
        G = np.asarray(self.Gamma)[S, :].reshape(len(S), 2 * self.n)
        dxi_plus, _ = impulsive_reset(b.Pi, Constraint.of(G), b.dxi)
        return sx_function(f"stick_project_{mask}", [b.x], [ca.vertcat(b.theta, b.xi, dxi_plus, b.design_x)], ["x"],
                           ["x_plus"])
