"""Constrained dynamics and the impulsive reset on random inertias and constraint sets, against the
saddle-point (KKT) system solved by numpy: no constraint, some, and every coordinate locked."""

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bistiff.hybrid.constrained import Constraint, eliminate, impulsive_reset, null_basis
from tests.helpers.physics import clutch_rows


@st.composite
def cases(draw):
    n = draw(st.integers(1, 3))  # joints; xi = [psi, q] has 2n coordinates
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    A = rng.normal(size=(2 * n, 2 * n))
    Pi = A @ A.T + 0.1 * np.eye(2 * n)  # symmetric positive definite
    C = clutch_rows(n, lambda: draw(st.lists(st.sampled_from(["brake", "coupling"]), unique=True, max_size=2)))
    return Pi, C, rng.normal(size=2 * n), rng.normal(size=2 * n)


def numeric(Pi, C, f, v):
    """Evaluate the model's functions for a numeric Pi, constraint, force and velocity."""
    m = Pi.shape[0]
    P, b, dxi = ca.SX.sym("P", m, m), ca.SX.sym("b", m), ca.SX.sym("v", m)
    con = Constraint.of(C)
    ddxi, lam = eliminate(P, con, b)
    dxi_plus, Lam = impulsive_reset(P, con, dxi)
    fn = ca.Function("t", [P, b, dxi], [ddxi, lam, dxi_plus, Lam])
    return [np.asarray(o).ravel() for o in fn(Pi, f, v)]


def kkt(Pi, C, rhs):
    m = C.shape[0]
    K = np.block([[Pi, -C.T], [C, np.zeros((m, m))]])
    sol = np.linalg.lstsq(K, np.concatenate([rhs, np.zeros(m)]), rcond=None)[0]
    return sol[:Pi.shape[0]], sol[Pi.shape[0]:]


@settings(max_examples=60)
@given(cases())
def test_against_the_saddle_point_system(case):
    """ddxi and lam of Pi ddxi = f + C^T lam, C ddxi = 0; the reset Pi dxi+ = Pi dxi- + C^T Lam, C dxi+ = 0.

    With C empty the flow is Pi^-1 f and the reset the identity; with every coordinate locked both are zero.
    """
    Pi, C, f, v = case
    ddxi, lam, dxi_plus, Lam = numeric(Pi, C, f, v)
    ref_a, ref_lam = kkt(Pi, C, f)
    ref_v, ref_Lam = kkt(Pi, C, Pi @ v)
    np.testing.assert_allclose(ddxi, ref_a, atol=1e-9 * (1 + np.abs(ref_a).max()))  # achieved ~1e-14
    np.testing.assert_allclose(dxi_plus, ref_v, atol=1e-9 * (1 + np.abs(ref_v).max()))
    assert lam.shape == (C.shape[0],) and Lam.shape == (C.shape[0],)
    if C.shape[0]:
        np.testing.assert_allclose(lam, ref_lam, atol=1e-8 * (1 + np.abs(ref_lam).max()))
        np.testing.assert_allclose(Lam, ref_Lam, atol=1e-8 * (1 + np.abs(ref_Lam).max()))
    else:
        np.testing.assert_allclose(ddxi, np.linalg.solve(Pi, f), rtol=1e-10)
        np.testing.assert_array_equal(dxi_plus, v)
    if np.linalg.matrix_rank(C) == Pi.shape[0]:  # everything locked
        np.testing.assert_allclose(ddxi, 0.0, atol=1e-14)
        np.testing.assert_allclose(dxi_plus, 0.0, atol=1e-14)


def test_null_basis_of_integer_rows_is_exact():
    """A brake and a coupling on joint 1 of 2, a coupling on joint 2: ker C = span(e_4), exactly."""
    C = np.array([[1.0, 0, 0, 0], [1, 0, -1, 0], [0, 1, 0, -1]])
    N = null_basis(C.astype(int))  # integer input works too
    assert N.dtype == float and N.shape == (4, 1)
    np.testing.assert_array_equal(N.ravel(), [0.0, 1.0, 0.0, 1.0])
    np.testing.assert_array_equal(null_basis(np.zeros((0, 3))), np.eye(3))


@given(st.integers(1, 4), st.integers(2, 6), st.data())
def test_null_basis_of_any_small_integer_matrix(m, k, data):
    """Any matrix of small integers (not only clutch rows, pivots other than 1): C N = 0, full rank."""
    entries = data.draw(st.lists(st.integers(-3, 3), min_size=m * k, max_size=m * k))
    C = np.array(entries, float).reshape(m, k)
    N = null_basis(C)
    assert N.shape == (k, k - np.linalg.matrix_rank(C))
    np.testing.assert_allclose(C @ N, 0.0, atol=1e-12)
    if N.shape[1]:
        assert np.linalg.matrix_rank(N) == N.shape[1]
