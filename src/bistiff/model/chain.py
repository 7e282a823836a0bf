"""Planar serial chain of n revolute links, as CasADi SX expressions built once.

Notation: q in R^n are relative joint angles (q = 0: every link hangs straight down), dq their rates.
Absolute link angle phi_i = q_1 + ... + q_i, measured from the downward vertical, counter-clockwise.
Link i has mass m_i, length l_i, centre of mass at distance c_i from its proximal joint and inertia J_i
about its centre of mass. The TCP is the distal end of the last link.

    M(q) ddq + h(q, dq) = tau,   h = C(q, dq) dq + dV/dq   (Lagrange, derived symbolically)
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca

from bistiff.params import ChainParams

__all__ = ["Chain"]


class Chain:
    """Symbolic link-side model. Expressions are in the symbols ``q`` and ``dq``; functions are SX, built once."""

    def __init__(self, params: ChainParams):
        self.params = params
        n = params.n
        self.n = n
        self.q = ca.SX.sym("q", n)
        self.dq = ca.SX.sym("dq", n)
        q, dq = self.q, self.dq
        g = params.gravity

        phi = [ca.sum1(q[: i + 1]) for i in range(n)]
        joint = ca.SX.zeros(2, 1)
        kinetic = 0
        potential = 0
        M = ca.SX.zeros(n, n)
        for i, link in enumerate(params.links):
            e = ca.vertcat(ca.sin(phi[i]), -ca.cos(phi[i]))
            p_com = joint + link.com_distance * e
            J_com = ca.jacobian(p_com, q)
            J_rot = ca.jacobian(phi[i], q)
            M += link.mass * (J_com.T @ J_com) + link.inertia * (J_rot.T @ J_rot)
            potential += link.mass * g * p_com[1]
            joint = joint + link.length * e
        M = ca.simplify(M)
        kinetic = 0.5 * dq.T @ M @ dq
        # h = d/dt(dT/ddq) - dT/dq + dV/dq - M ddq = (d(M dq)/dq) dq - dT/dq + dV/dq
        h = ca.jacobian(M @ dq, q) @ dq - ca.gradient(kinetic, q) + ca.gradient(potential, q)

        self.M_expr = M
        self.h_expr = h
        self.kinetic_expr = kinetic
        self.potential_expr = potential
        self.tcp_expr = joint
        self.jacobian_expr = ca.jacobian(joint, q)
        self.tcp_velocity_expr = self.jacobian_expr @ dq

    # Functions (each an SX Function of (q) or (q, dq)).
    @cached_property
    def M(self) -> ca.Function:
        """Mass matrix M(q), n x n, kg m^2."""
        return ca.Function("M", [self.q], [self.M_expr], ["q"], ["M"])

    @cached_property
    def h(self) -> ca.Function:
        """Coriolis, centrifugal and gravity torques h(q, dq), Nm."""
        return ca.Function("h", [self.q, self.dq], [self.h_expr], ["q", "dq"], ["h"])

    @cached_property
    def energy(self) -> ca.Function:
        """Link kinetic and gravity potential energy (J); potential is zero at the joint-1 height."""
        return ca.Function("link_energy", [self.q, self.dq], [self.kinetic_expr, self.potential_expr],
                           ["q", "dq"], ["kinetic", "potential"])

    @cached_property
    def tcp(self) -> ca.Function:
        """TCP position (2,), m, and TCP Jacobian (2 x n)."""
        return ca.Function("tcp", [self.q], [self.tcp_expr, self.jacobian_expr], ["q"], ["p", "J"])

    @cached_property
    def tcp_velocity(self) -> ca.Function:
        """TCP velocity (2,), m/s, and TCP speed |J dq|, m/s."""
        v = self.tcp_velocity_expr
        return ca.Function("tcp_velocity", [self.q, self.dq], [v, ca.norm_2(v)], ["q", "dq"], ["v", "speed"])

    def link_points(self) -> ca.Function:
        """Joint and TCP positions (2 x (n + 1)), for sketches of the motion."""
        pts = [ca.SX.zeros(2, 1)]
        phi = 0
        for i, link in enumerate(self.params.links):
            phi = phi + self.q[i]
            pts.append(pts[-1] + link.length * ca.vertcat(ca.sin(phi), -ca.cos(phi)))
        return ca.Function("link_points", [self.q], [ca.horzcat(*pts)], ["q"], ["points"])
