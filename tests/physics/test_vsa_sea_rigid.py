"""Physics of the VSA (eq. 10), SEA and rigid systems: energy, power balance, spring sign."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.helpers.physics import energy_rate, integrate

small = st.floats(-1.0, 1.0)


@given(st.lists(small, min_size=2, max_size=2), st.lists(st.floats(0, 100), min_size=2, max_size=2),
       st.lists(st.floats(-3, 3), min_size=2, max_size=2), st.lists(st.floats(-5, 5), min_size=2, max_size=2),
       st.lists(st.floats(-2, 2), min_size=2, max_size=2), st.lists(st.floats(-650, 650), min_size=2, max_size=2))
def test_vsa_power_balance(vsa, theta, k, q, dq, ut, uk):
    """dE/dt = sum K_i (theta_i - q_i) dtheta_i + 1/2 dK_i (theta_i - q_i)^2 (Section II-D)."""
    x = np.array(theta + k + q + dq)
    u = np.array(ut + uk)
    dE = float(energy_rate(vsa, vsa.flow().f)(x, u))
    d = np.array(theta) - np.array(q)
    P = float(np.sum(np.array(k) * d * np.array(ut) + 0.5 * np.array(uk) * d**2))
    assert float(np.asarray(vsa.motor_power(x, u)).sum()) == pytest.approx(P, rel=1e-13, abs=1e-12)
    assert abs(dE - P) <= 1e-9 * (1 + abs(P) + float(np.abs(np.asarray(vsa.flow().f(x, u))).max()))
    P_out, dEs, P_in = (np.asarray(v).ravel() for v in vsa.spring_power(x, u))
    np.testing.assert_allclose(P_in, P_out + dEs, atol=1e-12)
    np.testing.assert_allclose(P_in.sum(), P, rtol=1e-12, atol=1e-10)


def test_vsa_energy_conserved_unforced(vsa):
    x0 = np.array([0.3, -0.4, 60.0, 30.0, 0.5, -1.0, 2.0, -3.0])
    _, xs = integrate(vsa.flow().f, x0, np.zeros(4), 1.0)
    E = np.array([vsa.total_energy(x) for x in xs])
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])


def test_vsa_spring_restores(vsa):
    """Eq. (9)'s sign question: theta1 > q1 at rest, at the bottom: ddq1 > 0 (towards theta)."""
    x = np.zeros(8)
    x[0], x[2] = 0.1, 50.0
    xdot = np.asarray(vsa.flow().f(x, np.zeros(4))).ravel()
    assert xdot[6] > 0


def test_sea_energy_and_power(sea):
    x0 = np.array([0.2, -0.1, 0.4, 0.3, 1.0, -2.0])
    _, xs = integrate(sea.flow().f, x0, np.zeros(2), 1.0)
    E = np.array([sea.total_energy(x) for x in xs])
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])
    u = np.array([1.5, -0.7])
    dE = float(energy_rate(sea, sea.flow().f)(x0, u))
    assert dE == pytest.approx(float(np.asarray(sea.motor_power(x0, u)).sum()), rel=1e-10)


def test_sea_is_a_harmonic_oscillator_for_small_motion():
    """One link, no gravity: q oscillates at sqrt(K / (J + m c^2)) around a fixed motor angle."""
    import bistiff as b

    chain = b.ChainParams(links=(b.LinkParams(mass=1.0, length=0.5, inertia=0.01),), gravity=0.0)
    sea = b.SeaSystem(chain, b.SeaParams(stiffness=(4.0,)))
    omega = np.sqrt(4.0 / (0.01 + 1.0 * 0.25**2))
    t_end = 1.3
    _, xs = integrate(sea.flow().f, [0.0, 0.1, 0.0], [0.0], t_end)
    assert xs[-1][1] == pytest.approx(0.1 * np.cos(omega * t_end), abs=1e-10)


def test_rigid_power_balance(rigid):
    """Within an interval of constant input, dE/dt = u^T h(q, u)."""
    x, u = np.array([0.4, -0.3]), np.array([1.2, -2.0])
    dE = float(energy_rate(rigid, rigid.flow().f)(x, u))
    assert dE == pytest.approx(float(np.asarray(rigid.motor_power(x, u)).sum()), rel=1e-12)


def test_spring_books_of_the_sea_and_the_vsa_by_hand(sea, vsa):
    """Section II-D by hand: P_out = tau dq (the spring's power into the link), dE_s = tau (dtheta - dq) (SEA;
    the VSA adds 1/2 dk (theta - q)^2), P_in = P_out + dE_s; neither spring has kinetic energy of its own."""
    x, u = np.array([0.2, -0.1, 0.4, 0.3, 1.0, -2.0]), np.array([1.5, -0.7])
    K = np.asarray(sea.params.stiffness)  # the paper's 100 Nm/rad
    tau = K * (x[:2] - x[2:4])
    P_out, dEs, P_in = (np.asarray(v).ravel() for v in sea.spring_power(x, u))
    np.testing.assert_allclose(P_out, tau * x[4:6], rtol=1e-12)
    np.testing.assert_allclose(dEs, tau * (u - x[4:6]), rtol=1e-12)
    np.testing.assert_allclose(P_in, P_out + dEs, rtol=1e-12)
    assert float(sea.energy(x, u)[1]) == 0.0  # spring kinetic
    xv = np.array([0.2, -0.1, 40.0, 60.0, 0.4, 0.3, 1.0, -2.0])
    uv = np.array([1.5, -0.7, 100.0, -50.0])
    tau_v = xv[2:4] * (xv[:2] - xv[4:6])
    P_out, dEs, _ = (np.asarray(v).ravel() for v in vsa.spring_power(xv, uv))
    np.testing.assert_allclose(P_out, tau_v * xv[6:8], rtol=1e-12)
    np.testing.assert_allclose(dEs, tau_v * (uv[:2] - xv[6:8]) + 0.5 * uv[2:4] * (xv[:2] - xv[4:6]) ** 2, rtol=1e-12)
    assert float(vsa.energy(xv, uv)[1]) == 0.0
