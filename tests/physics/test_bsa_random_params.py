"""The BSA invariants for random robots: 1-3 links, random masses, lengths, inertias, stiffnesses, spring
inertias, modes and states (the paper's parameters are only one point of this space)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from tests.physics.helpers import energy_rate


@st.composite
def robots(draw):
    n = draw(st.integers(1, 3))
    links = tuple(b.LinkParams(mass=draw(st.floats(0.1, 10)), length=draw(st.floats(0.1, 1.0)),
                               inertia=draw(st.floats(0.0, 0.2))) for _ in range(n))
    chain = b.ChainParams(links=links, gravity=draw(st.sampled_from([0.0, 9.81])))
    bsa = b.BsaParams(stiffness=tuple(draw(st.floats(1.0, 500.0)) for _ in range(n)),
                      spring_inertia=tuple(draw(st.floats(1e-4, 0.05)) for _ in range(n)))
    system = b.BsaSystem(chain, bsa)
    mode = draw(st.sampled_from(b.all_modes(n)))
    x = np.array([draw(st.floats(-1.5, 1.5)) for _ in range(3 * n)] + [draw(st.floats(-6, 6)) for _ in range(2 * n)])
    u = np.array([draw(st.floats(-2, 2)) for _ in range(n)])
    return system, mode, x, u


@settings(max_examples=20)
@given(robots())
def test_jump_and_power_for_random_robots(case):
    system, mode, x, u = case
    n = system.n
    fl = system.flow(mode)
    C = mode.constraint_matrix()
    x_plus, Lam = (np.asarray(v).ravel() for v in fl.g(x))
    Pi = np.asarray(system.terms()(x)[0])
    dxi_m, dxi_p = x[3 * n:], x_plus[3 * n:]
    np.testing.assert_allclose(C @ dxi_p, 0.0, atol=1e-12 * max(1.0, np.abs(dxi_m).max()))
    np.testing.assert_allclose(Pi @ (dxi_p - dxi_m), C.T @ Lam, atol=1e-9 * max(1.0, np.abs(Pi @ dxi_m).max()))
    assert 0.5 * dxi_p @ Pi @ dxi_p <= 0.5 * dxi_m @ Pi @ dxi_m * (1 + 1e-12) + 1e-14
    np.testing.assert_allclose(np.asarray(fl.g(x_plus)[0]).ravel(), x_plus, atol=1e-11 * max(1, np.abs(x_plus).max()))
    # power balance on the constraint manifold
    dE = float(energy_rate(system, fl.f)(x_plus, u))
    P = float(np.asarray(system.motor_power(x_plus, u)).sum())
    scale = 1.0 + abs(P) + float(np.abs(np.asarray(fl.f(x_plus, u))).max())
    assert abs(dE - P) <= 1e-9 * scale
    # M(q) symmetric positive definite
    M = np.asarray(system.chain.M(x[2 * n:3 * n]))
    assert np.allclose(M, M.T) and np.linalg.eigvalsh(M).min() > 0
