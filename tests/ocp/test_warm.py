"""Warm re-solves (issue 32): the neighbour's primal and dual start, shifted along the plan."""

import numpy as np
import pytest

import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.attempt import transcription
from bistiff.ocp.warm import resolve, shifted_guess

METHOD = Collocation(degree=3, scheme="legendre", intervals=(20, 10))


@pytest.fixture(scope="module")
def sim1():
    system = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    problem = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))
    return problem, solve(problem, METHOD)


def test_the_optimum_resolved_from_itself_stays_put(sim1):
    """From its own primal-dual solution the re-solve is converged at once: the same speed, at most a couple
    of iterations (a cold start of the same problem takes the scan and dozens)."""
    problem, r = sim1
    again = resolve(problem, r, METHOD)
    assert again.success and again.history[0]["dual_start"]
    assert again.iterations <= 2 < r.iterations
    assert again.v_tcp == pytest.approx(r.v_tcp, rel=1e-9)


def test_a_shifted_step_is_the_tail_of_the_plan(sim1):
    """Bellman: from the plan's own state 5 ms along, the remaining problem's optimum is the plan's tail (to
    the grid's discretisation), found warm in a few iterations."""
    problem, r = sim1
    x = r.replay(problem.system)
    t = 0.005
    x5 = np.array([np.interp(t, x.t, x[n]) for n in problem.system.state_names])
    rest = problem.with_(t_f=0.2 - t, x0=x5)
    step = resolve(rest, r, METHOD, elapsed=t)
    assert step.success and step.history[0]["dual_start"]
    assert step.iterations <= 10
    assert step.v_tcp == pytest.approx(r.v_tcp, rel=2e-3)
    assert step.switch_times[0] == pytest.approx(r.switch_times[0] - t, abs=2e-3)


def test_shifted_guess_starts_where_the_plan_is(sim1):
    problem, r = sim1
    tr = transcription(problem, METHOD)
    w = shifted_guess(tr, problem, r, 0.0)
    np.testing.assert_allclose(w, tr.pack([{"T": s.duration, "X": s.X, "Xc": s.Xc, "U": s.U} for s in r.stages]),
                               atol=1e-12)
    later = tr.unpack(shifted_guess(tr, problem, r, 0.05))
    assert later[0]["T"] == pytest.approx(r.durations[0] - 0.05) and later[1]["T"] == pytest.approx(r.durations[1])
    with pytest.raises(ValueError, match="stages remain"):
        shifted_guess(tr, problem, r, 0.19)


def test_another_horizon_from_its_neighbour_and_a_cap(sim1):
    """t_f = 0.21 s from the 0.2 s optimum: the optimum of a cold solve, warm; a cap of 1 iteration stops the
    call with Ipopt's status and the cap in the history."""
    problem, r = sim1
    longer = problem.with_(t_f=0.21)
    warm = resolve(longer, r, METHOD)
    cold = solve(longer, METHOD)
    assert warm.success and warm.v_tcp == pytest.approx(cold.v_tcp, rel=1e-6)
    capped = resolve(longer, r, METHOD, max_iter=1)
    assert capped.status == "User_Requested_Stop" and capped.history[0]["iteration_cap"] == 1
    with pytest.raises(ValueError, match="elapsed"):
        resolve(longer, r, METHOD, elapsed=0.3)
