"""Constraint-torque elimination (eq. 3) and the impulsive velocity reset (eqs. 5, 7), symbolically.

For Pi(xi) ddxi + eta + tau_k = C^T lam with C dxi = 0 (C constant, so C ddxi = 0):

    lam = (C Pi^-1 C^T)^-1 C Pi^-1 (eta + tau_k)                           (3)
    ddxi = Pi^-1 (C^T lam - eta - tau_k)                                     (6)

and at a switch into the mode with constraint C, integrating over the impact instant,

    Lam = -(C Pi^-1 C^T)^-1 C dxi^-,   dxi^+ = dxi^- + Pi^-1 C^T Lam         (5)

which is the Pi-orthogonal projection of dxi^- onto ker C: it conserves the momentum Pi dxi in every
direction that C leaves free and never increases the kinetic energy.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["eliminate", "impulsive_reset"]


def eliminate(Pi_inv: ca.SX, C: ca.DM, rhs: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return (ddxi, lam) for Pi ddxi = rhs + C^T lam, C ddxi = 0, where rhs = -(eta + tau_k)."""
    if C.shape[0] == 0:
        return Pi_inv @ rhs, ca.SX.zeros(0, 1)
    A = C @ Pi_inv @ C.T
    lam = -ca.solve(A, C @ Pi_inv @ rhs)
    return Pi_inv @ (rhs + C.T @ lam), lam


def impulsive_reset(Pi_inv: ca.SX, C: ca.DM, dxi: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return (dxi_plus, Lam) for the impact that enforces C dxi_plus = 0."""
    if C.shape[0] == 0:
        return dxi, ca.SX.zeros(0, 1)
    A = C @ Pi_inv @ C.T
    Lam = -ca.solve(A, C @ dxi)
    return dxi + Pi_inv @ C.T @ Lam, Lam
