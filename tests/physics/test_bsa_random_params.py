"""The BSA invariants for random robots: 1-3 links, random masses, lengths, inertias, stiffnesses, spring
inertias, modes and states (the paper's parameters are only one point of this space)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers.physics import clutch_rows, draw_bsa_case, energy_rate


@st.composite
def robots(draw):
    return draw_bsa_case(draw, st)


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


def _kkt(Pi, C, rhs):
    """Solve Pi a = rhs + C^T lam, C a = 0 as one saddle-point system (numpy, the paper's eq. 3 / 6)."""
    m = C.shape[0]
    K = np.block([[Pi, -C.T], [C, np.zeros((m, m))]])
    sol = np.linalg.solve(K, np.concatenate([rhs, np.zeros(m)]))
    return sol[:Pi.shape[0]], sol[Pi.shape[0]:]


@settings(max_examples=30)
@given(robots())
def test_flow_and_jump_equal_the_saddle_point_solution(case):
    """The kernel-basis solve of the model equals the saddle-point (KKT) solution of eqs. (3), (5), (6)."""
    system, mode, x, u = case
    n = system.n
    fl = system.flow(mode)
    C = mode.constraint_matrix()
    x = np.asarray(fl.g(x)[0]).ravel()  # on the constraint
    Pi, bias = (np.asarray(v) for v in system.terms()(x))
    ddxi, lam = _kkt(Pi, C, -bias.ravel())
    xdot = np.asarray(fl.f(x, u)).ravel()
    scale = max(1.0, np.abs(ddxi).max())
    np.testing.assert_allclose(xdot[3 * n:], ddxi, atol=1e-9 * scale)
    np.testing.assert_allclose(np.asarray(fl.extra(x, u)).ravel(), lam, atol=1e-9 * max(1.0, np.abs(lam).max()))
    # the jump: dxi+ - dxi- = Pi^-1 C^T Lam with C dxi+ = 0
    rng = np.random.default_rng(0)
    dxi_m = rng.uniform(-5, 5, 2 * n)
    xm = np.concatenate([x[:3 * n], dxi_m])
    dxi_p, Lam = _kkt(Pi, C, Pi @ dxi_m)  # Pi dxi+ = Pi dxi- + C^T Lam, C dxi+ = 0
    x_plus, Lam_model = (np.asarray(v).ravel() for v in fl.g(xm))
    np.testing.assert_allclose(x_plus[3 * n:], dxi_p, atol=1e-10 * max(1.0, np.abs(dxi_m).max()))
    np.testing.assert_allclose(Lam_model, Lam, atol=1e-9 * max(1.0, np.abs(Lam).max()))


@given(st.integers(1, 6), st.data())
def test_null_basis_spans_the_kernel(n, data):
    """null_basis(C): C N = 0 exactly and N has full column rank 2n - rank(C), for clutch-row matrices."""
    from bistiff.hybrid.constrained import null_basis

    C = clutch_rows(n, lambda: data.draw(st.lists(st.sampled_from(["brake", "coupling"]), unique=True, max_size=2)))
    N = null_basis(C)
    assert np.array_equal(C @ N, np.zeros((C.shape[0], N.shape[1])))
    assert N.shape[1] == 2 * n - np.linalg.matrix_rank(C) if len(C) else N.shape[1] == 2 * n
    assert np.linalg.matrix_rank(N) == N.shape[1]
