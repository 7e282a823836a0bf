"""The real-time iteration (``bistiff.ocp.rti``): the condensed QP is the sparse QP, the optimum is its fixed
point, it converges to the shooting optimum, the feedback phase uses the measurement and builds nothing."""

import tracemalloc

import casadi as ca
import numpy as np
import pytest

from bistiff.experiments.config import shipped
from bistiff.ocp import rti as rti_module
from bistiff.ocp.rti import RealTimeIteration
from bistiff.ocp.shooting import Shooting


def _setup(intervals):
    exp = shipped("sim1")
    problem = exp.problem()
    ms = Shooting(problem, intervals, substeps=2)
    return problem, ms


@pytest.fixture(scope="module")
def sim1_optimum():
    """Simulation 1's shooting optimum (40 + 20 intervals) with its multipliers, and its iteration."""
    problem, ms = _setup((40, 20))
    start = ms.rollout(problem.system.rest_state(), [0.157, 0.043], [np.full((2, 40), 2.0), np.full((2, 20), 2.0)])
    solver = ca.nlpsol("s", "ipopt", ms.nlp, {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                                             "tol": 1e-10, "mu_init": 1e-3,
                                                                             "bound_relax_factor": 0.0}})
    lo, hi = ms.bounds()
    sol = solver(x0=start, p=ms.parameters(), lbx=lo, ubx=hi, lbg=0.0, ubg=0.0)
    assert solver.stats()["success"]
    return problem, ms, RealTimeIteration(ms), np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_g"]).ravel()


def test_the_condensed_qp_is_the_sparse_qp():
    """On a short horizon the feedback's step solves the sparse QP (exact Hessian plus the convexification's
    correction on the durations and commands) of a dense KKT solve, the measured state off the node."""
    problem, ms = _setup((4, 2))
    rti = RealTimeIteration(ms, floor=1e-3)
    w = ms.rollout(problem.system.rest_state(), [0.15, 0.05], [np.full((2, 4), 1.0), np.full((2, 2), -0.5)])
    lam = np.linspace(-0.1, 0.1, rti.ng)
    prep = rti.prepare(w, lam, problem.t_f)
    x_hat = w[rti.y[:rti.nz]] + 1e-3 * np.arange(1, rti.nz + 1)
    step = rti.feedback(prep, x_hat)
    # the sparse QP in delta w, solved as a whole
    nlp = ms.nlp
    L = nlp["f"]
    lam_s = ca.MX.sym("lam", rti.ng)
    hess = ca.Function("h", [nlp["x"], lam_s, nlp["p"]], [ca.hessian(L + ca.dot(lam_s, nlp["g"]), nlp["x"])[0]])
    jac = ca.Function("j", [nlp["x"], nlp["p"]], [ca.jacobian(nlp["g"], nlp["x"]), nlp["g"], ca.gradient(L, nlp["x"])])
    p = ms.parameters(x_hat, problem.t_f)
    H = np.asarray(hess(w, lam, p))
    H[np.ix_(rti.v, rti.v)] += prep.C
    J, g, grad = (np.asarray(a) for a in jac(w, p))
    lo, hi = np.full(rti.nw, -np.inf), np.full(rti.nw, np.inf)
    lo[rti.v], hi[rti.v] = prep.lo, prep.hi
    qp = ca.conic("full", "qpoases", {"h": ca.DM(H).sparsity(), "a": ca.DM(J).sparsity()}, {"printLevel": "none"})
    sol = qp(h=H, g=grad.ravel(), a=J, lba=-g.ravel(), uba=-g.ravel(), lbx=lo, ubx=hi)
    dw = np.asarray(sol["x"]).ravel()
    assert np.abs((step.w - w) - dw).max() < 1e-7 * max(1.0, np.abs(dw).max())
    assert np.abs(step.w[rti.y[:rti.nz]] - x_hat).max() < 1e-12  # the first node is the measurement


def test_the_optimum_is_the_iterations_fixed_point(sim1_optimum):
    """The identity: at the shooting optimum, measured where the plan says, a step moves nothing and the command
    is the plan's."""
    problem, ms, rti, w, lam = sim1_optimum
    step = rti.feedback(rti.prepare(w, lam, problem.t_f), w[rti.y[:rti.nz]])
    assert np.abs(step.w - w).max() < 1e-5
    assert np.abs(step.command - w[rti.v][rti.u0]).max() < 1e-5
    assert ms.speed(step.w) == pytest.approx(ms.speed(w), rel=1e-9)


def test_it_converges_to_the_shooting_optimum(sim1_optimum):
    """From commands 10 % off and a switch 7 ms early, a few steps reach the optimum (the durations' trust region
    keeps the first ones in the neighbourhood)."""
    problem, ms, rti, w_opt, _ = sim1_optimum
    T, _, U = ms.unpack(w_opt)
    w = ms.rollout(problem.system.rest_state(), [T[0] - 0.007, T[1] + 0.007], [np.clip(0.9 * u, -2, 2) for u in U])
    lam = np.zeros(rti.ng)
    for _ in range(8):
        step = rti.feedback(rti.prepare(w, lam, problem.t_f), problem.system.rest_state())
        w, lam = step.w, step.lam
    assert ms.speed(w) == pytest.approx(ms.speed(w_opt), rel=1e-8)
    assert ms.unpack(w)[0][0] == pytest.approx(T[0], abs=1e-6)


def test_the_feedback_uses_the_measurement_and_builds_nothing(sim1_optimum, monkeypatch):
    """A measured state off the plan changes the command; the feedback phase constructs no CasADi function, no
    solver, no derivative, no condensing and no factorisation (everything it calls was built or computed before)."""
    problem, ms, rti, w, lam = sim1_optimum
    prep = rti.prepare(w, lam, problem.t_f)

    def built(*_a, **_k):
        raise AssertionError("built in the feedback phase")

    for name in ("Function", "conic", "qpsol", "nlpsol"):
        monkeypatch.setattr(ca, name, built)
    monkeypatch.setattr(rti_module.np.linalg, "eigh", built)  # no convexification
    monkeypatch.setattr(rti.blocks, "evaluate", built)  # no derivative evaluated
    monkeypatch.setattr(rti, "_chain", built)  # no condensing
    monkeypatch.setattr(rti.qp, "prepare", built)  # no QP prepared
    x_hat = w[rti.y[:rti.nz]].copy()
    x_hat[8] += 0.05  # the first link 0.05 rad/s faster than planned
    step = rti.feedback(prep, x_hat)
    moved = step.w
    nominal = rti.feedback(prep, w[rti.y[:rti.nz]])
    assert np.abs(moved - nominal.w).max() > 1e-6  # the plan moves with the measurement
    assert moved[rti.y[8]] == pytest.approx(x_hat[8], abs=1e-12)
    with pytest.raises(RuntimeError, match="fed back again"):  # its arrays now hold the later step's
        step.dv  # noqa: B018


def test_the_feedback_allocates_no_array(sim1_optimum):
    """On the predicted path the feedback writes into arrays the preparation allocated: while it runs, the memory
    Python traces (numpy's arrays included) rises by less than one array of the QP's size."""
    problem, ms, rti, w, lam = sim1_optimum
    prep = rti.prepare(w, lam, problem.t_f)
    x_hat = w[rti.y[:rti.nz]].copy()
    x_hat[8] += 0.05
    rti.feedback(prep, x_hat)  # once before: what a first call creates (method caches) is not the feedback's
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        step = rti.feedback(prep, x_hat)
        rise = tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()
    assert step.path == "predicted"
    assert rise < 8 * rti.nv, rise  # bytes: an array of nv floats is 8 nv


def test_compiled_and_interpreted_blocks_give_the_same_commands(sim1_optimum):
    """The per-interval functions as machine code (``compiled``; make test installs gcc) and interpreted: the same
    blocks (to the last bits: the C does the virtual machine's operations in its order) and the same commands."""
    problem, ms, rti, w, lam = sim1_optimum
    fast = RealTimeIteration(ms, compiled=True)
    assert fast.compiled and not rti.compiled
    a, b = rti.blocks.evaluate(w, lam), fast.blocks.evaluate(w, lam)
    for name in ("PhiT", "res", "BT", "c", "H_int", "H_end", "grad_f"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= 1e-12 * max(1.0, np.abs(x).max()), name
    x_hat = w[rti.y[:rti.nz]] + 1e-3 * np.arange(1, rti.nz + 1)
    s = rti.feedback(rti.prepare(w, lam, problem.t_f), x_hat)
    t = fast.feedback(fast.prepare(w, lam, problem.t_f), x_hat)
    assert np.abs(s.command - t.command).max() < 1e-10 and np.abs(s.dv - t.dv).max() < 1e-10


def test_near_the_plan_the_prepared_qp_solution_is_the_solvers(sim1_optimum):
    """A measurement off the plan: the QP solved ahead on the guessed active set (``path == "predicted"``) is the
    QP solver's solution of the same QP."""
    problem, ms, rti, w, lam = sim1_optimum
    prep = rti.prepare(w, lam, problem.t_f)
    x_hat = w[rti.y[:rti.nz]].copy()
    x_hat[8] += 0.05
    step = rti.feedback(prep, x_hat)
    ref = rti.qp.solve(prep.qp, step.dx0, predicted=False)
    assert step.path == "predicted" and ref.path == "solver"
    assert np.abs(step.dv - ref.x).max() < 1e-8 * max(1.0, np.abs(ref.x).max())
