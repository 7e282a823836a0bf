"""Constrained dynamics (eq. 3, 6) and the impulsive velocity reset (eqs. 5, 7), solved, never inverted.

For Pi(xi) ddxi + eta + tau_k = C^T lam with C dxi = 0 (C constant in a mode, so C ddxi = 0), the paper
writes the solution with Pi^-1:

    lam = (C Pi^-1 C^T)^-1 C Pi^-1 (eta + tau_k)                           (3)
    ddxi = Pi^-1 (C^T lam - eta - tau_k)                                     (6)

and at a switch into the mode with constraint C, integrating over the impact instant,

    Lam = -(C Pi^-1 C^T)^-1 C dxi^-,   dxi^+ = dxi^- + Pi^-1 C^T Lam         (5)

which is the Pi-orthogonal projection of dxi^- onto ker C: it conserves the momentum Pi dxi in every
direction that C leaves free and never increases the kinetic energy.

Here the same quantities come from a basis N of ker C (C N = 0, N of full column rank), which turns the
saddle-point system into one symmetric positive definite solve of the size of the free coordinates:

    (N^T Pi N) a = N^T rhs,   ddxi = N a,   lam = (C C^T)^-1 C (Pi ddxi - rhs)
    (N^T Pi N) v = N^T Pi dxi^-,   dxi^+ = N v,   Lam = (C C^T)^-1 C Pi (dxi^+ - dxi^-)

with rhs = -(eta + tau_k). The two are equal in exact arithmetic (both are the unique solution of the
constrained equations); the second builds no symbolic inverse of the mass matrix, whose expression grows
with the number of links far faster than a factorised solve. C C^T is constant (or diagonal) here.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Constraint", "null_basis", "eliminate", "impulsive_reset"]


def null_basis(C: np.ndarray) -> np.ndarray:
    """A basis of ker C (columns), from the reduced row echelon form: exact for matrices of 0 and +-1."""
    C = np.asarray(C, dtype=float)
    rows, cols = C.shape
    R = C.copy()
    pivots: list[int] = []
    r = 0
    for j in range(cols):
        if r == rows:
            break
        p = r + int(np.argmax(np.abs(R[r:, j])))
        if abs(R[p, j]) < 1e-12:
            continue
        R[[r, p]] = R[[p, r]]
        R[r] /= R[r, j]
        for k in range(rows):
            if k != r and R[k, j] != 0.0:
                R[k] -= R[k, j] * R[r]
        pivots.append(j)
        r += 1
    free = [j for j in range(cols) if j not in pivots]
    N = np.zeros((cols, len(free)))
    for k, j in enumerate(free):
        N[j, k] = 1.0
        for i, pj in enumerate(pivots):
            N[pj, k] = -R[i, j]
    return N


@dataclass(frozen=True)
class Constraint:
    """C dxi = 0 with a basis N of its kernel; either may be symbolic (the relaxed clutches)."""

    C: ca.DM | ca.SX
    N: ca.DM | ca.SX

    @classmethod
    def of(cls, C: np.ndarray) -> Constraint:
        """A constant constraint matrix, its kernel basis computed exactly."""
        C = np.asarray(C, dtype=float).reshape(-1, np.shape(C)[-1])
        return cls(C=ca.sparsify(ca.DM(C)), N=ca.sparsify(ca.DM(null_basis(C))))

    def _solve_free(self, Pi: ca.SX, b: ca.SX) -> ca.SX:
        """N a with (N^T Pi N) a = N^T b: the part of Pi^-1 b that the constraint leaves free."""
        N = self.N
        if N.shape[1] == 0:
            return ca.SX.zeros(N.shape[0], 1)
        return N @ ca.solve(N.T @ Pi @ N, N.T @ b)

    def _multiplier(self, residual: ca.SX) -> ca.SX:
        """The multiplier lam with C^T lam = residual (the residual lies in range C^T)."""
        C = self.C
        return ca.solve(C @ C.T, C @ residual)


def eliminate(Pi: ca.SX, con: Constraint, rhs: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return (ddxi, lam) for Pi ddxi = rhs + C^T lam, C ddxi = 0, where rhs = -(eta + tau_k)."""
    if con.C.shape[0] == 0:
        return ca.densify(ca.solve(Pi, rhs)), ca.SX.zeros(0, 1)
    ddxi = con._solve_free(Pi, rhs)
    return ca.densify(ddxi), ca.densify(con._multiplier(Pi @ ddxi - rhs))


def impulsive_reset(Pi: ca.SX, con: Constraint, dxi: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return (dxi_plus, Lam) for the impact that enforces C dxi_plus = 0."""
    if con.C.shape[0] == 0:
        return dxi, ca.SX.zeros(0, 1)
    dxi_plus = con._solve_free(Pi, Pi @ dxi)
    return ca.densify(dxi_plus), ca.densify(con._multiplier(Pi @ (dxi_plus - dxi)))
