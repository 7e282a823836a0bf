"""Planar serial chain of n revolute links, as CasADi SX expressions built once.

Notation: q in R^n are relative joint angles (q = 0: every link hangs straight down), dq their rates.
Absolute link angle phi_i = q_1 + ... + q_i, measured from the downward vertical, counter-clockwise.
Link i has mass m_i, length l_i, centre of mass at distance c_i from its proximal joint and inertia J_i
about its centre of mass. The TCP is the distal end of the last link.

    M(q) ddq + h(q, dq) = tau,   h = C(q, dq) dq + dV/dq

M(q) comes from composite inertias (O(n^2), where the Jacobian form sum m_i J_ci^T J_ci + J_i J_wi^T J_wi
costs O(n^3)) and h(q, dq) from the recursive Newton-Euler algorithm (gravity as an upward acceleration of
the base; O(n), where differentiating M dq costs O(n^4)). The tests compare M with the Jacobian form and
with the recursion's columns, and h with Lagrange's equations applied to the energies.
"""

from __future__ import annotations

import casadi as ca

from bistiff.model.functions import ChainFunctions
from bistiff.params import ChainParams

__all__ = ["Chain", "inverse_dynamics", "mass_matrix"]


def mass_matrix(params: ChainParams, e: list, joints: list) -> ca.SX:
    """M(q) by composite inertias (planar), from the link directions e_i and the joint positions.

    For i <= j, M_ij = sum over links k >= j of [J_k + m_k (p_ck - p_j) . (p_ck - p_i)]
                     = A_j + B_j . (p_j - p_i),
    with A_j the inertia of links j..n about joint j and B_j their first moment of mass about it, both
    accumulated from the tip inwards. O(n^2) entries of O(1) size, where the Jacobian form
    M = sum m_k J_ck^T J_ck + J_k J_wk^T J_wk costs O(n^3).
    """
    n = params.n
    A: list = [None] * n
    B: list = [None] * n
    mass_out = 0.0  # mass of links j+1..n
    A_next, B_next = ca.SX(0), ca.SX.zeros(2, 1)
    for j in reversed(range(n)):
        link = params.links[j]
        r = link.com_distance * e[j]  # own centre of mass from joint j
        d = link.length * e[j]  # joint j+1 from joint j
        A[j] = (link.inertia + link.mass * link.com_distance ** 2 + A_next + 2 * ca.dot(B_next, d)
                + mass_out * link.length ** 2)
        B[j] = link.mass * r + B_next + mass_out * d
        A_next, B_next = A[j], B[j]
        mass_out += link.mass
    M = ca.SX.zeros(n, n)
    for j in range(n):
        M[j, j] = A[j]
        for i in range(j):
            M[i, j] = M[j, i] = A[j] + ca.dot(B[j], joints[j] - joints[i])
    return M


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """z-component of the planar cross product a x b."""
    return a[0] * b[1] - a[1] * b[0]


def inverse_dynamics(params: ChainParams, q: ca.SX, dq: ca.SX, ddq: ca.SX) -> ca.SX:
    """Joint torques M(q) ddq + h(q, dq) by the recursive Newton-Euler algorithm (planar, O(n)).

    Outward: the angular rate w_i and acceleration a_i of each link and the linear acceleration of its joint
    and centre of mass, the base accelerating upwards at g (which is gravity). Inward: the force f_i the link
    before exerts on link i at its joint, and the moment about that joint, tau_i.
    """
    n = params.n
    w = al = 0
    acc = ca.vertcat(0, params.gravity)  # joint 1 (the base), gravity as an upward acceleration
    phi = 0
    frames = []
    for i, link in enumerate(params.links):
        phi = phi + q[i]
        w = w + dq[i]
        al = al + ddq[i]
        e = ca.vertcat(ca.sin(phi), -ca.cos(phi))  # along the link, joint to tip
        t = ca.vertcat(ca.cos(phi), ca.sin(phi))  # de/dphi
        along = al * t - w ** 2 * e  # acceleration of a point at unit distance along the link, relative
        frames.append((link, e, al, acc + link.com_distance * along))
        acc = acc + link.length * along
    tau = [ca.SX(0)] * n
    f_next = ca.SX.zeros(2, 1)
    m_next = ca.SX(0)
    for i in reversed(range(n)):
        link, e, al_i, acc_com = frames[i]
        f_com = link.mass * acc_com
        m_next = (link.inertia * al_i + _cross(link.com_distance * e, f_com) + m_next
                  + _cross(link.length * e, f_next))
        f_next = f_com + f_next
        tau[i] = m_next
    return ca.vertcat(*tau)


class Chain(ChainFunctions):
    """Symbolic link-side model. Expressions are in the symbols ``q`` and ``dq``; functions are SX, built once."""

    def __init__(self, params: ChainParams):
        self.params = params
        n = params.n
        self.n = n
        self.q = ca.SX.sym("q", n)
        self.dq = ca.SX.sym("dq", n)
        q, dq = self.q, self.dq
        g = params.gravity

        phi: list = []
        for i in range(n):
            phi.append(q[i] if i == 0 else phi[-1] + q[i])
        e = [ca.vertcat(ca.sin(a), -ca.cos(a)) for a in phi]
        joints = [ca.SX.zeros(2, 1)]  # joint i's position, then the TCP
        potential = 0
        for i, link in enumerate(params.links):
            potential += link.mass * g * (joints[i][1] - link.com_distance * ca.cos(phi[i]))
            joints.append(joints[i] + link.length * e[i])
        joint = joints[-1]
        M = mass_matrix(params, e, joints)
        kinetic = 0.5 * dq.T @ M @ dq
        h = inverse_dynamics(params, q, dq, ca.SX.zeros(n))

        self.M_expr = M
        self.h_expr = h
        self.kinetic_expr = kinetic
        self.potential_expr = potential
        self.points_expr = ca.horzcat(*joints)  # base, joints, TCP: the one forward kinematics
        self.tcp_expr = joint
        self.jacobian_expr = ca.jacobian(joint, q)
        self.tcp_velocity_expr = self.jacobian_expr @ dq

    # M, h, energy, tcp, tcp_velocity: ChainFunctions (model.functions)
    def link_points(self) -> ca.Function:
        """Base, joint and TCP positions (2 x (n + 1)), m: the kinematics M(q) and the TCP are built on."""
        fn = self.__dict__.get("_link_points")
        if fn is None:
            fn = self.__dict__["_link_points"] = ca.Function("link_points", [self.q], [self.points_expr], ["q"],
                                                             ["points"])
        return fn
