"""The structure-keeping SQP of warm re-solves (issues 32 and 33): the KKT conditions at its solution checked
independently, Ipopt's optimum on Simulation 1's neighbours, random QPs against Ipopt, caps and bad options."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bistiff.nlp.sqp import REAL_TIME, SQP_STATUSES, SqpOptions, solve_sqp
from bistiff.ocp import Collocation
from bistiff.ocp.attempt import bounds, row_bounds, transcription
from bistiff.ocp.warm import resolve, shifted_guess
from tests.helpers.control import sim1_shifted

METHOD = Collocation(degree=3, scheme="legendre", intervals=(20, 10))


@pytest.fixture(scope="module")
def sim1():
    return sim1_shifted(METHOD)


def _kkt_error(nlp, w, p, lam_x, lam_g, lbw, ubw, lbg, ubg) -> dict:
    """The KKT conditions at (w, lam) from the NLP's own expressions (not the SQP's KKT function)."""
    x, pp = nlp["x"], nlp["p"]
    lag = nlp["f"] + ca.dot(ca.DM(lam_g), nlp["g"])
    grad = np.asarray(ca.Function("gl", [x, pp], [ca.gradient(lag, x)])(w, p)).ravel() + lam_x
    g = np.asarray(ca.Function("g", [x, pp], [nlp["g"]])(w, p)).ravel()
    inside = (w > lbw + 1e-9) & (w < ubw - 1e-9)
    return {"stationarity": float(np.max(np.abs(grad))),
            "rows": float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)),
            "bounds": float(np.max(np.maximum(lbw - w, w - ubw), initial=0.0)),
            "inactive_multipliers": float(np.max(np.abs(lam_x[inside]), initial=0.0)),
            # CasADi's signs: positive at an upper bound, negative at a lower one (pinned variables: either)
            "wrong_sign": float(max(np.max(-lam_x[(w >= ubw - 1e-9) & (lbw < ubw)], initial=0.0),
                                    np.max(lam_x[(w <= lbw + 1e-9) & (lbw < ubw)], initial=0.0)))}


def test_the_shifted_step_meets_the_kkt_conditions_and_ipopts_optimum(sim1):
    """From the plan shifted 5 ms, the SQP converges in at most three steps to a point that meets the KKT
    conditions (checked with the NLP's own expressions): rows to 1e-9, the bounds exactly, stationarity to
    1e-7, bound multipliers of the right sign and zero off the bounds; it is Ipopt's optimum but for Ipopt's
    bound relaxation (1e-8 relative): the same durations to 1e-6 s and speed to 1e-7."""
    problem, r, rest, t = sim1
    tr = transcription(rest, METHOD)
    w0 = shifted_guess(tr, rest, r, t)
    lbw, ubw = bounds(tr, rest)
    lbg, ubg = row_bounds(tr, rest)
    p = tr.parameters(rest.t_f, rest.objective, flow=rest.system.flow_parameters())
    a = solve_sqp(tr, w0, p, (lbw, ubw, lbg, ubg), r.multipliers)
    assert a.status == "Solve_Succeeded" and 1 <= a.iterations <= 3
    err = _kkt_error(tr.nlp, a.w, p, *a.multipliers, lbw, ubw, lbg, ubg)
    assert err["rows"] <= 1e-9 and err["bounds"] == 0.0 and err["stationarity"] <= 1e-7
    assert err["inactive_multipliers"] == 0.0 and err["wrong_sign"] <= 1e-9
    ip = resolve(rest, r, METHOD, elapsed=t)
    sq = resolve(rest, r, METHOD, elapsed=t, solver="sqp")
    assert sq.success and len(sq.history) == 1 and sq.history[0]["solver"] == "sqp" and sq.iterations == a.iterations
    assert [s.duration for s in sq.stages] == pytest.approx([s.duration for s in ip.stages], abs=1e-6)
    assert sq.v_tcp == pytest.approx(ip.v_tcp, rel=1e-7)
    lo, hi = rest.system.input_bounds()
    for s in sq.stages:  # the motor commands within their bounds exactly (Ipopt's may pass them by 1e-8)
        assert np.all(s.U >= np.asarray(lo)[:, None]) and np.all(s.U <= np.asarray(hi)[:, None])


def test_a_neighbouring_horizon_and_the_one_stage_tail(sim1):
    """At t_f = 0.21 s from the 0.2 s optimum, and on the last stage alone (the decoupled motor's command moves
    nothing there: a singular KKT matrix, regularised; the plan's tail has no multipliers of it: Ipopt's call
    first), the SQP lands where Ipopt does."""
    problem, r, _, _ = sim1
    wide = problem.with_(t_f=0.21)
    ip, sq = resolve(wide, r, METHOD), resolve(wide, r, METHOD, solver="sqp")
    assert sq.success and sq.iterations <= 4
    assert sq.v_tcp == pytest.approx(ip.v_tcp, rel=1e-7)
    st = r.stages[1]
    from dataclasses import replace

    tail = replace(r, stages=(replace(st, t_start=0.0),), multipliers=None)
    x = r.replay(problem.system)
    t1 = r.switch_times[0] + 0.004
    one = problem.with_(modes=problem.modes[1:], t_f=0.2 - t1, durations=None, free_durations=True,
                        x0=np.array([np.interp(t1, x.t, x[n]) for n in problem.system.state_names]))
    m1 = replace(METHOD, intervals=(10,))
    first = resolve(one, tail, m1, elapsed=0.004)
    for solver in ("sqp", "rti"):  # no multipliers: Ipopt's call, whatever the solver asked
        cold = resolve(one, tail, m1, elapsed=0.004, solver=solver)
        assert cold.success and len(cold.history) == 1 and "solver" not in cold.history[0]
        assert cold.v_tcp == first.v_tcp
    t2 = 0.005
    x2 = np.array([np.interp(t1 + t2, x.t, x[n]) for n in problem.system.state_names])
    nxt = one.with_(t_f=one.t_f - t2, x0=x2)
    ip, sq = resolve(nxt, first, m1, elapsed=t2), resolve(nxt, first, m1, elapsed=t2, solver="sqp")
    assert sq.success and sq.iterations <= 3
    assert sq.v_tcp == pytest.approx(ip.v_tcp, rel=1e-7)


def test_a_real_time_iteration_is_one_step_and_says_so(sim1):
    """``solver = "rti"``: one SQP step from the shifted plan, its iterate the result (not converged: status
    Real_Time_Iteration, no success, no Ipopt call after it), already within 1e-6 of the converged speed."""
    problem, r, rest, t = sim1
    one = resolve(rest, r, METHOD, elapsed=t, solver="rti", max_iter=5)
    assert one.status == REAL_TIME and not one.success and one.iterations == 1 and len(one.history) == 1
    done = resolve(rest, r, METHOD, elapsed=t, solver="sqp")
    assert done.iterations > 1 and one.v_tcp == pytest.approx(done.v_tcp, rel=1e-6)
    with pytest.raises(ValueError, match="real_time"):
        SqpOptions(real_time=1)


def test_the_cap_and_bad_options(sim1):
    """One step from the shifted plan is not converged: reported as Ipopt names it, and no Ipopt call follows
    (the cap is the caller's budget); bad options are refused."""
    problem, r, rest, t = sim1
    capped = resolve(rest, r, METHOD, elapsed=t, solver="sqp", max_iter=1)
    (only,) = capped.history  # the cap is the caller's budget: no Ipopt call after it
    assert only["solver"] == "sqp" and only["status"] == "Maximum_Iterations_Exceeded" and only["iterations"] == 1
    assert not capped.success and capped.status == "Maximum_Iterations_Exceeded"
    with pytest.raises(ValueError, match="solver"):
        resolve(rest, r, METHOD, elapsed=t, solver="newton")
    for bad in ({"max_iter": 0}, {"max_active": 1.5}, {"refine": -1}, {"tol": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SqpOptions(**bad)


class _Nlp:
    """A bare NLP in the shape of a transcription (what solve_sqp reads of one)."""

    def __init__(self, nlp: dict):
        self.nlp, self.expand = nlp, True


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 8), m=st.integers(0, 3))
def test_random_qps_against_ipopt(seed, n, m):
    """Strictly convex QPs with random bounds, equality rows and an inequality row, from a cold start (no
    multipliers): a solution the SQP reports is Ipopt's to 1e-6 and meets the KKT conditions; where its active
    sets do not settle (a start far from the solution, which a warm re-solve is not) it says so."""
    rng = np.random.default_rng(seed)
    m = min(m, n - 1)  # fewer equality rows than variables
    x, p = ca.SX.sym("x", n), ca.SX.sym("p", 0)
    Q = rng.normal(size=(n, n))
    H = Q @ Q.T + n * np.eye(n)
    c = rng.normal(size=n) * 5
    A = rng.normal(size=(m + 1, n))
    f = 0.5 * ca.mtimes([x.T, ca.DM(H), x]) + ca.dot(ca.DM(c), x)
    nlp = {"x": x, "p": p, "f": f, "g": ca.mtimes(ca.DM(A), x)}
    lbw, ubw = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    x_in = rng.uniform(lbw, ubw)  # a feasible point, so the rows can be met inside the box
    lbg = np.r_[A[:m] @ x_in, -np.inf]
    ubg = np.r_[A[:m] @ x_in, A[m] @ x_in + 0.05]
    ip = ca.nlpsol("ip", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                                        "ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0})
    ref = ip(x0=np.zeros(n), lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    a = solve_sqp(_Nlp(nlp), np.zeros(n), np.zeros(0), (lbw, ubw, lbg, ubg), (np.zeros(n), np.zeros(m + 1)),
                  SqpOptions(max_iter=30))
    assert a.status in SQP_STATUSES
    if a.status != "Solve_Succeeded":  # from a cold start its active sets may not settle: never a false success
        return
    assert a.w == pytest.approx(np.asarray(ref["x"]).ravel(), abs=1e-6)
    err = _kkt_error(nlp, a.w, np.zeros(0), *a.multipliers, lbw, ubw, lbg, ubg)
    assert err["rows"] <= 1e-9 and err["stationarity"] <= 1e-7 and err["wrong_sign"] <= 1e-9


def test_a_nonlinear_problem_with_an_active_bound():
    """Rosenbrock's function with x <= 0.5 from near its constrained optimum (0.5, 0.25): there, in a few steps,
    the bound's multiplier positive (CasADi's sign at an upper bound)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 0)
    nlp = {"x": x, "p": p, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": ca.SX(0, 1)}
    a = solve_sqp(_Nlp(nlp), np.array([0.45, 0.2]), np.zeros(0),
                  (np.array([-2.0, -2.0]), np.array([0.5, 2.0]), np.zeros(0), np.zeros(0)), (np.zeros(2), np.zeros(0)))
    assert a.status == "Solve_Succeeded" and a.iterations <= 8
    assert a.w == pytest.approx([0.5, 0.25], abs=1e-9)
    assert a.multipliers[0][0] == pytest.approx(1.0, abs=1e-7) and a.multipliers[0][1] == 0.0
