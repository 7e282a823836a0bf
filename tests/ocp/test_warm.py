"""Warm re-solves (issue 32): the neighbour's primal and dual start, shifted along the plan."""

import numpy as np
import pytest

import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.attempt import transcription
from bistiff.ocp.layout import StageValues
from bistiff.ocp.warm import carried_multipliers, resolve, shifted_guess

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


def _tail(problem, r):
    """The problem that remains after the plan's switch (an MPC's after its first stage), its NLP and method."""
    from dataclasses import replace

    rest = problem.with_(modes=problem.modes[1:], t_f=problem.t_f - r.durations[0], x0=r.stages[1].X[:, 0],
                         durations=None, free_durations=True)
    method = replace(METHOD, intervals=METHOD.intervals[1:])
    stage = replace(r.stages[1], t_start=0.0)
    return rest, method, transcription(rest, method), stage


def test_multipliers_carried_across_the_switch_are_the_tails(sim1):
    """Bellman in the dual: the optimum's multipliers carried onto the one-stage problem after the switch
    (``carried_multipliers``: row by row, the jump into the stage as its initial state's bound) with the plan's
    tail meet that problem's KKT conditions, so the SQP re-solve from them is done in at most one step and
    Ipopt's in at most two; a start of another grid or no stage dropped is refused."""
    from dataclasses import replace

    from bistiff.nlp.kkt import kkt

    problem, r = sim1
    rest, method, tail, stage = _tail(problem, r)
    lam_x, lam_g = carried_multipliers(transcription(problem, METHOD), tail, 1, r.multipliers)
    w = shifted_guess(tail, rest, replace(r, stages=(stage,)), 0.0)
    p = tail.parameters(rest.t_f, rest.objective, flow=rest.system.flow_parameters())
    grad, g, _, grad_lag = kkt(tail).check(w, p, lam_g)
    assert np.max(np.abs(grad_lag + lam_x)) <= 1e-8 * max(1.0, np.max(np.abs(grad)))  # measured 4e-11 (35 without
    # the jump's multiplier on the initial state)
    plan = replace(r, stages=(stage,), multipliers=(lam_x, lam_g))
    for solver, most in (("sqp", 1), ("ipopt", 2)):
        again = resolve(rest, plan, method, solver=solver)
        assert again.success and again.history[0]["dual_start"] and again.iterations <= most, solver
        assert again.v_tcp == pytest.approx(r.v_tcp, rel=1e-7)
    with pytest.raises(ValueError, match="same grid"):
        carried_multipliers(transcription(problem, METHOD), tail, 0, r.multipliers)
    other = transcription(problem, Collocation(intervals=(20, 12)))
    with pytest.raises(ValueError, match="same grid"):
        carried_multipliers(other, tail, 1, (np.zeros(other.nw), np.zeros(other.lbg.size)))
    with pytest.raises(ValueError, match="multipliers"):
        carried_multipliers(transcription(problem, METHOD), tail, 1, (lam_x, lam_g))


def test_every_row_is_tagged_once_in_order(sim1):
    """``Transcription.row_tags`` (what ``carried_multipliers`` maps by) covers g block by block, in order: each
    stage's defects and continuity, the jumps into the later stages, the equal steps, the horizon."""
    problem, _ = sim1
    tr = transcription(problem, METHOD)
    ends = [0] + [start + size for _, _, start, size in tr.row_tags]
    assert [start for _, _, start, _ in tr.row_tags] == ends[:-1] and ends[-1] == tr.lbg.size
    kinds = {(stage, kind) for stage, kind, _, _ in tr.row_tags}
    assert {(0, "defects"), (1, "defects"), (0, "continuity"), (1, "jump"), (None, "horizon")} <= kinds
    assert (0, "jump") not in kinds


def test_shifted_guess_starts_where_the_plan_is(sim1):
    problem, r = sim1
    tr = transcription(problem, METHOD)
    w = shifted_guess(tr, problem, r, 0.0)
    np.testing.assert_allclose(w, tr.pack([StageValues(T=s.duration, X=s.X, Xc=s.Xc, U=s.U) for s in r.stages]),
                               atol=1e-12)
    later = tr.unpack(shifted_guess(tr, problem, r, 0.05))
    assert later[0].T == pytest.approx(r.durations[0] - 0.05) and later[1].T == pytest.approx(r.durations[1])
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


def test_at_normalised_is_each_intervals_collocation_polynomial():
    """The shift's states: at a node the node, at a collocation point that point, and between them the degree-d
    polynomial through the interval's start and collocation points (here fitted independently by numpy)."""
    from bistiff.ocp.result import StageSolution

    rng = np.random.default_rng(3)
    N, d, nx = 5, 3, 4
    tau = np.array([0.155051025721682, 0.644948974278318, 1.0])
    st = StageSolution(mode=None, t_start=0.0, duration=0.3, X=rng.normal(size=(nx, N + 1)),
                       Xc=rng.normal(size=(nx, N * d)), U=np.zeros((2, N)), _tau=tau)
    st.X[:, 1:] = st.Xc[:, d - 1::d]  # continuous, as a solution is: Radau's last point is the next node
    nodes = np.arange(N + 1) / N
    assert np.array_equal(st.at_normalised(nodes), st.X)
    colloc = ((np.arange(N)[:, None] + tau[None, :]) / N).ravel()
    assert np.allclose(st.at_normalised(colloc), st.Xc, rtol=0, atol=1e-12)
    s = rng.uniform(0.0, 1.0, 200)
    got = st.at_normalised(s)
    for i, si in enumerate(s):
        k = min(int(si * N), N - 1)
        pts = np.concatenate([[0.0], tau])
        vals = np.column_stack([st.X[:, k], st.Xc[:, k * d:(k + 1) * d]])
        want = [np.polyval(np.polyfit(pts, v, d), si * N - k) for v in vals]
        assert np.allclose(got[:, i], want, rtol=0, atol=1e-10)


def test_a_sweep_neighbour_is_resolved_primal_dual_or_solved_from_its_guess(sim1):
    """``from_neighbour``: a solution of the same stages with its multipliers is re-solved warm (one Ipopt call,
    the dual start); a motion padded with rest (a stage more, no multipliers) is an initial guess for solve()."""
    from bistiff.ocp.warm import from_neighbour

    problem, r = sim1
    near = from_neighbour(problem.with_(t_f=0.21), r, METHOD)
    assert near.success and [h["step"] for h in near.history] == ["warm re-solve"]
    assert near.history[0]["dual_start"]
    assert near.v_tcp == pytest.approx(solve(problem.with_(t_f=0.21), METHOD).v_tcp, rel=1e-7)
    padded = from_neighbour(problem.with_(t_f=0.25), r.rest_first(0.05), METHOD)
    assert padded.success and "warm re-solve" not in [h["step"] for h in padded.history]
