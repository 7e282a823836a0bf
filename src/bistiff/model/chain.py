"""The planar serial chain of n revolute links: the spatial chain (``bistiff.model.spatial``) in its plane.

Notation: q in R^n are relative joint angles (q = 0: every link hangs straight down), dq their rates.
Absolute link angle phi_i = q_1 + ... + q_i, measured from the downward vertical, counter-clockwise.
Link i has mass m_i, length l_i, centre of mass at distance c_i from its proximal joint and inertia J_i
about its centre of mass. The TCP is the distal end of the last link.

    M(q) ddq + h(q, dq) = tau,   h = C(q, dq) dq + dV/dq

One model path: ``Chain(params)`` is the ``SpatialChain`` of ``from_planar(params)`` (the plane x-z, the
joints about -y), so M(q) comes from the same composite-rigid-body algorithm and h(q, dq) from the same
recursive Newton-Euler algorithm as a URDF arm's. Parallel joints compose into one rotation by the sum of
their angles, so the planar expressions are as small as a planar derivation's. What the planar chain adds is
the view in its plane: the TCP position, Jacobian and velocity and the chain's points in 2-D (x right, y up).
The tests compare M and h with the two-link closed form, with Lagrange's equations applied to the energies
and with pinocchio.
"""

from __future__ import annotations

import casadi as ca

from bistiff.model.spatial import SpatialChain, from_planar
from bistiff.params import ChainParams

__all__ = ["Chain"]

_PLANE = [0, 2]  # the spatial chain's x and z: the plane's horizontal and vertical


class Chain(SpatialChain):
    """Symbolic link-side model of a planar chain (expressions in ``q`` and ``dq``; functions built once)."""

    def __init__(self, params: ChainParams, uncertain: ca.SX | None = None):
        super().__init__(from_planar(params), uncertain)
        self.planar_params = params
        self.tcp_expr = self.tcp_expr[_PLANE]
        self.jacobian_expr = self.jacobian_expr[_PLANE, :]
        self.tcp_velocity_expr = self.tcp_velocity_expr[_PLANE]
        self.points_expr = self.points_expr[_PLANE, :]  # base, joints, TCP: the one forward kinematics

    # M, h, energy, tcp, tcp_velocity: ChainFunctions (model.functions); link_points: SpatialChain
