"""The QP solved ahead for a predicted active set (``bistiff.ocp.parametric_qp``): when its guess holds it is the
QP solver's solution; when it does not, the check catches it and the solver gives the solution."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bistiff.ocp.parametric_qp import ParametricQp


def _qp(seed: int, n: int = 12, nd: int = 3):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.1 * np.eye(n)
    a = np.zeros(n)
    a[:2] = 1.0  # the horizon row: the first two variables (the durations) sum to r
    return H, rng.normal(size=n), rng.normal(size=(n, nd)), a, -np.full(n, 0.3), np.full(n, 0.3), rng


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_the_guessed_active_set_of_the_solution_gives_the_solution(seed):
    """Guessing the solver's own active set at d: the prepared solution is the solver's, found without it."""
    H, g0, G, a, lo, hi, rng = _qp(seed)
    qp = ParametricQp(a)
    d = rng.normal(size=G.shape[1]) * 0.1
    blind = qp.prepare(H, g0, G, 0.05, lo, hi, lower=np.zeros(a.size, bool), upper=np.zeros(a.size, bool))
    ref = qp.solve(blind, d, predicted=False)  # the solver alone
    assert ref.path == "solver"
    lower, upper = ref.x <= lo + 1e-9, ref.x >= hi - 1e-9
    data = qp.prepare(H, g0, G, 0.05, lo, hi, lower=lower, upper=upper)
    sol = qp.solve(data, d)
    assert sol.path == "predicted"
    assert np.abs(sol.x - ref.x).max() < 1e-7
    assert sol.nu == pytest.approx(ref.nu, abs=1e-6)
    assert abs(a @ sol.x - 0.05) < 1e-9 and np.all(sol.x >= lo - 1e-9) and np.all(sol.x <= hi + 1e-9)


def test_a_wrong_guess_is_caught_and_solved_by_the_solver():
    """A guess with no active bound where the solution has some (a primal violation), and a guess with a bound
    active where the solution leaves it (a multiplier of the wrong sign): both go to the solver, whose solution
    they return."""
    H, g0, G, a, lo, hi, rng = _qp(3)
    qp = ParametricQp(a)
    none = np.zeros(a.size, bool)
    d = np.zeros(G.shape[1])
    ref = qp.solve(qp.prepare(H, 10 * g0, G, 0.05, lo, hi, lower=none, upper=none), d, predicted=False)
    assert np.sum((ref.x <= lo + 1e-9) | (ref.x >= hi - 1e-9)) >= 2  # the strong gradient pushes onto bounds
    sol = qp.solve(qp.prepare(H, 10 * g0, G, 0.05, lo, hi, lower=none, upper=none), d)
    assert sol.path == "solver" and np.abs(sol.x - ref.x).max() < 1e-9
    # the unconstrained-by-bounds solution of a weak gradient, guessed onto every upper bound after the durations
    weak = 1e-3 * g0
    up = np.zeros(a.size, bool)
    up[2:] = True
    sol = qp.solve(qp.prepare(H, weak, G, 0.05, lo, hi, lower=none, upper=up), d)
    assert sol.path == "solver" and np.all(sol.x[2:] < hi[2:] - 1e-3)


def test_no_free_variable_in_the_equality_means_no_guess():
    H, g0, G, a, lo, hi, _ = _qp(5)
    both = np.zeros(a.size, bool)
    both[:2] = True
    data = ParametricQp(a).prepare(H, g0, G, 0.05, lo, hi, lower=both, upper=np.zeros(a.size, bool))
    assert data.affine is None


def test_an_infeasible_qp_is_a_failed_status_not_an_exception():
    """The durations bounded to [-0.3, 0.3] cannot sum to 1: the solver fails, and the solution says so with no
    step (a controller's loop goes on with the plan it has)."""
    H, g0, G, a, lo, hi, _ = _qp(7)
    qp = ParametricQp(a)
    none = np.zeros(a.size, bool)
    sol = qp.solve(qp.prepare(H, g0, G, 1.0, lo, hi, lower=none, upper=none), np.zeros(G.shape[1]))
    assert sol.path == "failed" and sol.status.startswith("daqp: ") and not np.any(sol.x)
    ok = qp.solve(qp.prepare(H, g0, G, 0.05, lo, hi, lower=none, upper=none), np.zeros(G.shape[1]), predicted=False)
    assert ok.path == "solver"  # the same solver solves the next QP
