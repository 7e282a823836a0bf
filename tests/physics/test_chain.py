"""M(q) of the planar chain: symmetric positive definite, and equal to the hand-derived 2-link closed form."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.model import Chain

angles = st.floats(-math.pi, math.pi)
positive = st.floats(0.05, 10.0)


def closed_form_M(p: b.ChainParams, q2: float) -> np.ndarray:
    """Two-link planar arm, relative angles, inertias about the centres of mass (textbook form)."""
    l1 = p.links[0].length
    m1, m2 = p.links[0].mass, p.links[1].mass
    c1, c2 = p.links[0].com_distance, p.links[1].com_distance
    J1, J2 = p.links[0].inertia, p.links[1].inertia
    m11 = J1 + J2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * math.cos(q2))
    m12 = J2 + m2 * (c2**2 + l1 * c2 * math.cos(q2))
    m22 = J2 + m2 * c2**2
    return np.array([[m11, m12], [m12, m22]])


def closed_form_h(p: b.ChainParams, q, dq) -> np.ndarray:
    l1 = p.links[0].length
    m1, m2 = p.links[0].mass, p.links[1].mass
    c1, c2 = p.links[0].com_distance, p.links[1].com_distance
    g = p.gravity
    s2 = math.sin(q[1])
    hc = m2 * l1 * c2 * s2
    cor = np.array([-hc * (2 * dq[0] * dq[1] + dq[1] ** 2), hc * dq[0] ** 2])
    grav = np.array([
        (m1 * c1 + m2 * l1) * g * math.sin(q[0]) + m2 * c2 * g * math.sin(q[0] + q[1]),
        m2 * c2 * g * math.sin(q[0] + q[1]),
    ])
    return cor + grav


@st.composite
def chains(draw, n=None):
    """Random chains; the centre of mass anywhere on the link (or the mid-link default), so that a model
    that ignored ``com`` fails the closed form."""
    n = draw(st.integers(1, 4)) if n is None else n
    links = []
    for _ in range(n):
        length = draw(st.floats(0.1, 1.0))
        com = draw(st.one_of(st.none(), st.floats(0.0, 1.0).map(lambda f, length=length: f * length)))
        links.append(b.LinkParams(mass=draw(positive), length=length, inertia=draw(st.floats(1e-3, 0.5)), com=com))
    return b.ChainParams(links=tuple(links), gravity=draw(st.floats(0.0, 20.0)))


def test_one_link_pendulum_with_offset_centre_of_mass():
    """One link, centre of mass 0.1 m from the joint of a 0.5 m link: M = J + m c^2, gravity m g c sin q."""
    chain = Chain(b.ChainParams(links=(b.LinkParams(mass=2.0, length=0.5, inertia=0.01, com=0.1),), gravity=9.81))
    assert float(chain.M([0.7])) == pytest.approx(0.01 + 2.0 * 0.1**2, rel=1e-14)
    assert float(chain.h([0.7], [3.0])) == pytest.approx(2.0 * 9.81 * 0.1 * math.sin(0.7), rel=1e-14)


@given(chains(), st.data())
def test_mass_matrix_symmetric_positive_definite(params, data):
    chain = Chain(params)
    q = data.draw(st.lists(angles, min_size=params.n, max_size=params.n))
    M = np.asarray(chain.M(q))
    assert np.allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


@given(chains(n=2), angles, angles, st.floats(-20, 20), st.floats(-20, 20))
def test_two_link_matches_closed_form(params, q1, q2, dq1, dq2):
    chain = Chain(params)
    M = np.asarray(chain.M([q1, q2]))
    np.testing.assert_allclose(M, closed_form_M(params, q2), rtol=1e-12, atol=1e-12)
    h = np.asarray(chain.h([q1, q2], [dq1, dq2])).ravel()
    np.testing.assert_allclose(h, closed_form_h(params, [q1, q2], [dq1, dq2]), rtol=1e-10, atol=1e-9)


def test_tcp_hangs_down_at_rest():
    chain = Chain(b.paper_chain())
    p, J = chain.tcp([0.0, 0.0])
    np.testing.assert_allclose(np.asarray(p).ravel(), [0.0, -0.68], atol=1e-15)
    # at q = 0 a positive dq1 moves the TCP in +x at speed (l1 + l2) dq1
    np.testing.assert_allclose(np.asarray(J), [[0.68, 0.34], [0.0, 0.0]], atol=1e-15)


def test_tcp_speed_is_norm_of_jacobian_times_rate():
    chain = Chain(b.paper_chain())
    q, dq = [0.3, -1.1], [2.0, -5.0]
    _, J = chain.tcp(q)
    v, speed = chain.tcp_velocity(q, dq)
    np.testing.assert_allclose(np.asarray(v).ravel(), np.asarray(J) @ dq, atol=1e-13)
    assert float(speed) == np.linalg.norm(np.asarray(J) @ dq)


def lagrangian_h(chain: Chain):
    """h = d/dt(dT/ddq) - dT/dq + dV/dq = (d(M dq)/dq) dq - dT/dq + dV/dq, from the energies (the other
    formulation: the model computes h by recursive Newton-Euler)."""
    import casadi as ca

    q, dq = chain.q, chain.dq
    T, V = chain.kinetic_expr, chain.potential_expr
    h = ca.jacobian(ca.gradient(T, dq), q) @ dq - ca.gradient(T, q) + ca.gradient(V, q)
    return ca.Function("h_lagrange", [q, dq], [h])


@settings(max_examples=40)
@given(chains(n=None), st.data())
def test_newton_euler_h_equals_lagrangian(params, data):
    """The recursive Newton-Euler h(q, dq) equals Lagrange's equations applied to the chain's energies."""
    chain = Chain(params)
    n = params.n
    q = data.draw(st.lists(angles, min_size=n, max_size=n))
    dq = data.draw(st.lists(st.floats(-20, 20), min_size=n, max_size=n))
    h = np.asarray(chain.h(q, dq)).ravel()
    ref = np.asarray(lagrangian_h(chain)(q, dq)).ravel()
    np.testing.assert_allclose(h, ref, rtol=1e-11, atol=1e-10 * max(1.0, np.abs(ref).max()))  # achieved ~1e-14


def test_newton_euler_mass_matrix_columns():
    """inverse_dynamics(e_k) at dq = 0 without gravity is M(q) e_k: the recursion and the composite-rigid-body
    algorithm agree."""
    import casadi as ca

    rng = np.random.default_rng(3)
    links = tuple(b.LinkParams(mass=rng.uniform(0.2, 3), length=rng.uniform(0.1, 0.5), inertia=rng.uniform(0, 0.1),
                               com=rng.uniform(0.01, 0.1)) for _ in range(6))
    params = b.ChainParams(links=links, gravity=0.0)
    chain = Chain(params)
    ddq = ca.SX.sym("ddq", 6)
    tau = ca.Function("id", [chain.q, chain.dq, ddq], [chain.inverse_dynamics(ddq)])
    q = rng.uniform(-3, 3, 6)
    M = np.asarray(chain.M(q))
    cols = np.column_stack([np.asarray(tau(q, np.zeros(6), e)).ravel() for e in np.eye(6)])
    np.testing.assert_allclose(cols, M, rtol=1e-12, atol=1e-13)


@settings(max_examples=30)
@given(chains(n=None), st.data())
def test_composite_inertia_mass_matrix_equals_jacobian_form(params, data):
    """M(q) = sum_k m_k J_ck^T J_ck + J_k J_wk^T J_wk, built here from the centres of mass' Jacobians."""
    import casadi as ca

    chain = Chain(params)
    q = chain.q
    M = ca.SX.zeros(params.n, params.n)
    joint, phi = ca.SX.zeros(2, 1), 0
    for i, link in enumerate(params.links):
        phi = phi + q[i]
        e = ca.vertcat(ca.sin(phi), -ca.cos(phi))
        Jc, Jw = ca.jacobian(joint + link.com_distance * e, q), ca.jacobian(phi, q)
        M += link.mass * Jc.T @ Jc + link.inertia * Jw.T @ Jw
        joint = joint + link.length * e
    qv = data.draw(st.lists(angles, min_size=params.n, max_size=params.n))
    ref = np.asarray(ca.Function("M_jac", [q], [M])(qv))
    np.testing.assert_allclose(np.asarray(chain.M(qv)), ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())


def test_link_points_and_rest_potential():
    """The sketch points are the joints and the TCP; the potential is zero at joint 1's height, so hanging
    at rest it is -g sum m_i (depth of the centre of mass i)."""
    p = b.ChainParams(links=(b.LinkParams(mass=2.0, length=0.5, inertia=0.01, com=0.1),
                             b.LinkParams(mass=1.0, length=0.3, inertia=0.02)), gravity=9.81)
    chain = Chain(p)
    np.testing.assert_allclose(np.asarray(chain.link_points()([0.0, 0.0])), [[0, 0, 0], [0, -0.5, -0.8]], atol=1e-15)
    q = [0.4, -1.1]
    pts = np.asarray(chain.link_points()(q))
    np.testing.assert_allclose(pts[:, -1], np.asarray(chain.tcp(q)[0]).ravel(), atol=1e-14)
    np.testing.assert_allclose(pts[:, 1], [0.5 * math.sin(0.4), -0.5 * math.cos(0.4)], atol=1e-14)
    _, V = chain.energy([0.0, 0.0], [0.0, 0.0])
    assert float(V) == pytest.approx(-9.81 * (2.0 * 0.1 + 1.0 * (0.5 + 0.15)), rel=1e-14)
