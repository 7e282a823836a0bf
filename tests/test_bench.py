"""The benchmark code's own structure (no timing is asserted anywhere): the fatrop row reorders bistiff's NLP."""

import numpy as np
import pytest

import bistiff as b


def test_fatrop_row_solves_bistiffs_own_nlp_reordered():
    """``benchmarks.ocp_bench.fatrop_vsa`` hands fatrop the transcription's NLP with the variables and rows
    permuted stage by stage; fatrop accepts the structure, converges, and its optimum satisfies bistiff's
    (unpermuted) constraints, so the reorder tracks the transcription's layout."""
    import importlib

    from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem

    ob = pytest.importorskip("benchmarks.ocp_bench")
    vsa = b.VsaSystem(b.paper_chain(), b.paper_vsa())
    r = ob.fatrop_vsa(vsa, 8, 1)
    assert r["status"] == "fatrop converged" and r["iterations"] > 0
    assert r["max_violation"] < 1e-6  # bistiff's own rows, in bistiff's order, at fatrop's solution
    S = importlib.import_module("bistiff.ocp.solve")
    pr = OcpProblem(system=vsa, t_f=0.2, objective=MaxTcpSpeed(), modes=(None,))
    ipopt = S.run(S.transcription(pr, Collocation(intervals=8)), b.ocp.IpoptOptions(), pr,
                  S.rollout_guess(S.transcription(pr, Collocation(intervals=8)), pr, (0.2,)))
    # a local optimum of the same problem: not faster than what Ipopt finds by more than the grid's spread
    assert 0.9 * np.sqrt(-ipopt.f) < r["v_tcp"] < 1.1 * np.sqrt(-ipopt.f)


def test_stagewise_nlp_is_bistiffs_with_the_elapsed_time_as_a_state():
    """``benchmarks.fatrop_bench.stagewise`` on a two-stage BSA: every bistiff variable once, the rows bistiff's
    (but the horizon row) in node order plus one elapsed-time row per node, the jump's step row and tau_end = t_f;
    at a consistent z (``start``) the objective and the rows are bistiff's and the new rows vanish; fatrop
    solves it to bistiff's constraints, at the optimum Ipopt finds from the same start."""
    import casadi as ca

    from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem
    from bistiff.ocp.attempt import run, transcription
    from bistiff.ocp.guesses import rollout_guess

    fb = pytest.importorskip("benchmarks.fatrop_bench")
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(),
                    modes=(b.Mode.parse("SEA-DEC"), b.Mode.parse("DEC-SEA")))
    tr = transcription(pr, Collocation(intervals=(6, 3)))
    sw = fb.stagewise(tr, pr)
    assert sorted(i for i in sw.order if i >= 0) == list(range(tr.nw))
    assert len(sw.nx) == 6 + 1 + 3 + 1 and len(sw.rows) == tr.lbg.size - 1 + len(sw.nx) - 1 + 1 + 1
    assert sum(sw.nx) + sum(sw.nu) == len(sw.order) and sum(sw.ng) + sum(sw.nx[1:]) == len(sw.rows)
    par = tr.parameters(0.2, pr.objective, flow=bsa.flow_parameters())
    rng = np.random.default_rng(3)
    w = rollout_guess(tr, pr, (0.15, 0.05)) + 1e-2 * rng.standard_normal(tr.nw)
    for L in tr.layouts:  # on the step chains (equal steps per stage), where tau_end = sum_k N_k h_k
        w[L.h] = w[L.h.start]
    z = sw.start(w)
    assert np.array_equal(sw.bistiff(z), w)
    ours = ca.Function("ours", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
    theirs = ca.Function("theirs", [sw.nlp["x"], sw.nlp["p"]], [sw.nlp["f"], sw.nlp["g"]])
    (f0, g0), (f1, g1) = ours(w, par), theirs(z, par)
    g0, g1 = np.asarray(g0).ravel(), np.asarray(g1).ravel()
    assert float(f0) == float(f1)
    kept = [k for k, r in enumerate(sw.rows) if r[0] == "g"]
    np.testing.assert_array_equal(g1[kept], g0[[sw.rows[k][1] for k in kept]])
    new = [k for k, r in enumerate(sw.rows) if r[0] in ("tau", "v")]
    assert np.abs(g1[new]).max() < 1e-15
    end = next(k for k, r in enumerate(sw.rows) if r[0] == "end")
    assert abs(g1[end] - g0[tr.i_horizon]) < 1e-15  # tau_end - t_f is the horizon row's value
    r = fb.fatrop_run(sw, fb.fatrop_solver(sw, 500), rollout_guess(tr, pr, (0.15, 0.05)), par)
    assert r["status"] == "fatrop converged" and r["max_violation"] < 1e-6
    ipopt = run(tr, b.ocp.IpoptOptions(), pr, rollout_guess(tr, pr, (0.15, 0.05)))
    assert abs(r["v_tcp"] - float(tr.speed_fn(ipopt.w))) < 1e-6


def test_the_fair_peer_starts_where_bistiff_starts():
    """``plain_opti`` from ``same_start``: at its initial point the peer's objective (-v^2) and the largest
    violation of its collocation rows are bistiff's at the rollout start, so a "fair" row times the formulation
    and the implementation from one start (an interval's end state from the wrong rollout column broke this)."""
    import casadi as ca

    from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem
    from bistiff.ocp.attempt import bounds, row_bounds, transcription
    from bistiff.ocp.guesses import rollout_guess

    ob = pytest.importorskip("benchmarks.ocp_bench")
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    modes = (b.Mode.parse("SEA-DEC"), b.Mode.parse("DEC-SEA"))
    grid = (8, 4)
    start = ob.same_start(bsa, modes, grid)
    opti, speed = ob.plain_opti_problem(bsa, modes, grid, start)
    at = opti.initial()
    f_peer = float(opti.debug.value(opti.f, at))
    g = np.asarray(opti.debug.value(opti.g, at)).ravel()
    lbg, ubg = (np.asarray(opti.debug.value(v, at)).ravel() for v in (opti.lbg, opti.ubg))
    peer_violation = float(np.max(np.maximum(lbg - g, g - ubg)))

    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    tr = transcription(pr, Collocation(intervals=grid))
    w0 = rollout_guess(tr, pr, start["durations"])
    par = tr.parameters(0.2, pr.objective, flow=bsa.flow_parameters())
    ours = ca.Function("ours", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
    f0, g0 = ours(w0, par)
    g0 = np.asarray(g0).ravel()
    lo, hi = row_bounds(tr, pr, free_horizon=True)
    lbw, ubw = bounds(tr, pr, None)
    assert np.all((lbw <= w0) & (w0 <= ubw))
    our_violation = float(np.max(np.maximum(lo - g0, g0 - hi)))
    assert f_peer == pytest.approx(float(f0), rel=1e-9)
    assert peer_violation == pytest.approx(our_violation, rel=1e-6)
    assert peer_violation > 1e-6  # a rollout is not a collocation solution: the check compares something
