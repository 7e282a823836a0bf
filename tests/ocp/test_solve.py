"""Optimal control: convergence, replay in the simulator, agreement of transcriptions, bad problems rejected."""

import numpy as np
import pytest

from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, MinEffort, OcpProblem, SolveFailed, solve
from bistiff.simulate import simulate

PAPER_MODES = ("SEA-DEC", "DEC-SEA")
COARSE = Collocation(intervals=(12, 6))


@pytest.fixture(scope="module")
def bsa_result(bsa):
    return solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES), COARSE)


def test_bsa_max_speed_converges_to_a_launch(bsa_result):
    r = bsa_result
    assert r.success and r.status == "Solve_Succeeded"
    assert tuple(m.name for m in r.mode_sequence) == PAPER_MODES
    assert 0.1 < r.switch_times[0] < 0.2  # the launch comes late in the horizon (paper: 0.157 s)
    assert r.v_tcp == pytest.approx(3.125523, abs=1e-5)  # regression pin of the 12 + 6 grid (3.1255 at 40 + 20)
    assert sum(r.durations) == pytest.approx(0.2, abs=1e-9)
    lo, hi = -2.0 - 1e-7, 2.0 + 1e-7
    assert all(lo <= u <= hi for s in r.stages for u in s.U.ravel())


def test_replay_matches_optimiser(bsa, bsa_result):
    """The optimal controls and switching times, fed to the simulator, give the optimiser's final speed."""
    r = bsa_result
    tr = simulate(bsa, r.x0, r.controls(), r.schedule())
    assert tr.final("v_tcp") == pytest.approx(r.v_tcp, rel=1e-6)  # achieved 9.4e-9


def test_free_durations_beat_or_match_any_fixed_switch(bsa, bsa_result):
    """The free-duration optimum is at least as good as the fixed-switch optimum at nearby switch times."""
    for tp in (bsa_result.switch_times[0] - 0.01, bsa_result.switch_times[0] + 0.01):
        pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES, free_durations=False,
                        durations=(tp, 0.2 - tp))
        assert solve(pr, COARSE).v_tcp <= bsa_result.v_tcp + 1e-6


def test_legendre_and_radau_agree(bsa, bsa_result):
    radau = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES),
                  Collocation(scheme="radau", intervals=(12, 6)))
    assert radau.v_tcp == pytest.approx(bsa_result.v_tcp, rel=2e-3)
    assert radau.switch_times[0] == pytest.approx(bsa_result.switch_times[0], abs=2e-3)


def test_vsa_single_stage_with_free_initial_stiffness(vsa):
    r = solve(OcpProblem(system=vsa, t_f=0.2, objective=MaxTcpSpeed()), Collocation(intervals=16))
    # regression pins of 16 intervals: the rollout's optimum, and the better one solve() reports (DOWN_FROM)
    (starts,) = [h["starts"] for h in r.history if h.get("step") == "starts"]
    assert starts[0]["start"] == "rollout" and starts[0]["v_tcp"] == pytest.approx(3.107553, abs=1e-5)
    assert r.success and r.v_tcp == pytest.approx(3.715226, abs=1e-5)
    k = np.concatenate([r.stages[0].X[2:4].ravel(), r.stages[0].Xc[2:4].ravel()])
    assert k.min() >= -1e-5 and k.max() <= 100 + 1e-5  # Ipopt relaxes bounds by 1e-8 relative
    assert 0 <= r.x0[2] <= 100 and r.x0[3] <= 100
    tr = simulate(vsa, r.x0, r.controls())
    assert tr.final("v_tcp") == pytest.approx(r.v_tcp, rel=5e-5)  # achieved 4.4e-7


def test_min_effort_reaches_target(bsa):
    pr = OcpProblem(system=bsa, t_f=0.3, objective=MinEffort(target_speed=2.0), modes=PAPER_MODES)
    r = solve(pr, COARSE)
    assert r.success
    assert r.v_tcp == pytest.approx(2.0, abs=1e-6)
    assert r.effort < 0.3  # less than full-range inputs throughout (2 inputs x 0.3 s x 1)


def test_failure_reported_with_ipopt_status(bsa):
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    with pytest.raises(SolveFailed, match="Maximum_Iterations_Exceeded") as info:
        solve(pr, COARSE, IpoptOptions(max_iter=2), strategy="direct")
    assert info.value.result.status == "Maximum_Iterations_Exceeded"
    r = solve(pr, COARSE, IpoptOptions(max_iter=2), strategy="direct", throw=False)
    assert not r.success and r.iterations == 2


@pytest.mark.parametrize("kwargs, message", [
    ({"t_f": -1.0}, "t_f"),
    ({"modes": ("SEA-DEC", "SEA-DEC")}, "follows itself"),
    ({"modes": ("SEA-FOO",)}, "DEC or SEA"),
    ({"modes": ("SEA",)}, "names 1 joints"),
    ({"free_durations": False, "durations": (0.1, 0.2)}, "sum to t_f"),
])
def test_bad_problems_rejected(bsa, kwargs, message):
    base = {"system": bsa, "t_f": 0.2, "objective": MaxTcpSpeed(), "modes": PAPER_MODES}
    with pytest.raises(ValueError, match=message):
        OcpProblem(**{**base, **kwargs})


def test_collocation_sample_matches_replay(bsa, bsa_result):
    """The collocation polynomials, sampled densely, follow the simulated trajectory (same controls)."""
    t, q2 = bsa_result.sample("q2", per_interval=4)
    tr = simulate(bsa, bsa_result.x0, bsa_result.controls(), bsa_result.schedule())
    q2_sim = np.interp(t, tr.t, tr["q2"])
    assert np.abs(q2 - q2_sim).max() < 1e-4  # rad; achieved 4.0e-6
    tc, q2c = bsa_result.sample("q2", grid="control")
    assert np.allclose(q2c, np.concatenate([s.X[bsa.index("q2")] for s in bsa_result.stages]), atol=1e-14)
    tu, u1 = bsa_result.sample("dtheta1", grid="control")
    expected = np.concatenate([np.append(s.U[0], s.U[0, -1]) for s in bsa_result.stages])  # interval values
    assert np.array_equal(tu, tc) and np.array_equal(u1, expected)


def test_warm_start_from_neighbouring_horizon(bsa, bsa_result):
    """A result for t_f = 0.2 s seeds t_f = 0.22 s (scaled in time): converges to a faster launch."""
    pr = OcpProblem(system=bsa, t_f=0.22, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    r = solve(pr, COARSE, initial_guess=bsa_result)
    assert r.success and r.v_tcp > bsa_result.v_tcp


def test_free_horizon_within_bounds(bsa):
    """Minimum effort for 2 m/s with the horizon free in [0.2, 0.5] s: more time costs less, so the
    optimum takes all of it."""
    pr = OcpProblem(system=bsa, t_f=0.3, t_f_bounds=(0.2, 0.5), objective=MinEffort(target_speed=2.0),
                    modes=PAPER_MODES)
    r = solve(pr, COARSE)
    assert r.success and r.v_tcp == pytest.approx(2.0, abs=1e-6)
    assert r.t_f == pytest.approx(0.5, abs=1e-4)


def test_state_bounds_are_respected(bsa, bsa_result):
    """Keep link 2 within |q2| <= 0.4 rad: the bound holds on the grid and the optimum is slower."""
    q2_free = max(np.abs(s.X[5]).max() for s in bsa_result.stages)
    assert q2_free > 0.4  # the unconstrained motion goes further
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES,
                    state_bounds={"q2": (-0.4, 0.4)})
    r = solve(pr, COARSE)
    assert r.success
    for s in r.stages:
        assert np.abs(s.X[5]).max() <= 0.4 + 1e-6 and np.abs(s.Xc[5]).max() <= 0.4 + 1e-6
    assert r.v_tcp < bsa_result.v_tcp
    with pytest.raises(ValueError, match="no state 'q9'"):
        OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES, state_bounds={"q9": (0, 1)})


def test_a_failed_free_step_is_reported_as_such(bsa, monkeypatch):
    """When the free-duration step fails, the result is the pinned-duration step's and says so: it does not
    pass as a free optimum (the durations sit on the scan grid)."""
    import importlib

    W = importlib.import_module("bistiff.ocp.windows")  # the free-duration step's module
    monkeypatch.setattr(W, "WINDOW_MAX_ITER", 1)  # every trust-region step is stopped after its second iteration
    r = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES), COARSE)
    assert r.reported_step == "fixed durations" and not r.durations_optimised
    last = r.history[-1]
    # the cap stops Ipopt through the iteration callback (one solver serves the pinned step and the windows)
    assert last["step"] == "free durations" and last["status"] == "User_Requested_Stop"
    assert last["iteration_cap"] == 1 and last["iterations"] == 2
    d = r.to_dict()
    assert d["durations_optimised"] is False and d["reported_step"] == "fixed durations"
    scan_switches = {h["durations"][0] for h in r.history if h["step"] == "scan"}
    assert any(abs(r.switch_times[0] - s) < 1e-12 for s in scan_switches)  # on the scan grid, not optimised


def test_free_result_is_reported_as_optimised(bsa_result):
    assert bsa_result.reported_step == "free durations" and bsa_result.durations_optimised


def test_four_stage_sequence_found_without_given_durations(bsa):
    """DEC-DEC -> SEA-DEC -> SEA-SEA -> DEC-SEA at t_f = 0.2 s: the optimum 3.4254 m/s (durations 0.0804,
    0.0741, 0.0251, 0.0204 s) was reached only from the contact-implicit durations; the multi-start over the
    durations simplex finds it alone (12 intervals per stage; 40 give the same, see docs/ocp.md)."""
    seq = ("DEC-DEC", "SEA-DEC", "SEA-SEA", "DEC-SEA")
    r = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=seq), Collocation(intervals=12))
    assert r.success and r.v_tcp == pytest.approx(3.4254, abs=2e-4)
    assert r.durations == pytest.approx((0.0804, 0.0741, 0.0251, 0.0204), abs=2e-4)


def test_progress_and_interrupt_without_signal_handlers(bsa):
    """solve(progress=...) sees Ipopt's iterations; a KeyboardInterrupt (Ctrl-C) during a solve comes out of
    solve() as one, whether it lands in Ipopt or in the progress listener, and no signal handler is needed."""
    seen = []

    def listener(k, f, seconds):
        seen.append((k, f, seconds))

    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    solve(pr, COARSE, progress=listener)
    ks = [k for k, _, _ in seen]
    assert ks[0] == 1 and all(b > a or b == 1 for a, b in zip(ks, ks[1:], strict=False))  # restarts per call
    assert len(seen) > 50

    def interrupt(k, f, seconds):
        if k == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve(pr, COARSE, progress=interrupt)
    r = solve(pr, COARSE)  # the solvers are fine afterwards
    assert r.success


def test_clutch_capacity_binds_and_the_simulator_confirms_it(bsa):
    """Sim. 1 with every clutch limited to 30 Nm: its ideal plan needs 35.2 Nm (a coupling, at the launch);
    the limited plan holds at most 30 Nm at every collocation point, is slower, and the simulator's replay
    reaches the same speed while its own constraint torques (eq. 3 along the replay) stay at 30 Nm."""
    from bistiff.ocp.problem import Limits
    from bistiff.simulate import simulate

    free = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA")),
                 Collocation(intervals=(16, 8)))
    assert free.max_clutch_torque > 34.0  # measured 35.2 on this grid
    lim = Limits(brake_torque=30.0, coupling_torque=30.0)
    r = solve(OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"), limits=lim),
              Collocation(intervals=(16, 8)))
    assert r.success and r.max_clutch_torque <= 30.0 + 1e-6 and r.max_clutch_torque > 29.99  # it binds
    assert r.v_tcp < free.v_tcp - 0.1  # measured 2.814 vs 3.125 m/s
    tr = simulate(bsa, r.x0, r.controls(), r.schedule(), samples_per_interval=20)
    assert tr.final("v_tcp") == pytest.approx(r.v_tcp, rel=1e-7)  # measured 2.3e-9
    xs = np.column_stack([tr[n] for n in bsa.state_names])
    us = np.column_stack([tr[n] for n in bsa.input_names])
    lam = [np.abs(np.asarray(bsa.flow(m).extra(x, u)).ravel()).max()
           for x, u, m in zip(xs, us, tr.mode, strict=True) if m is not None]
    assert max(lam) <= 30.0 * (1 + 1e-2)  # between collocation points it may overshoot (measured: 30.029)


def test_limits_are_validated(bsa, vsa):
    from bistiff.ocp.problem import Limits

    with pytest.raises(ValueError, match="limits.spring_energy = -1: must be > 0 J"):
        Limits(spring_energy=-1.0)
    with pytest.raises(ValueError, match="limits.link_speed has 3 entries"):
        OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"),
                   limits=Limits(link_speed=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="limits.brake_torque: only for the bsa"):
        OcpProblem(system=vsa, t_f=0.2, objective=MaxTcpSpeed(), limits=Limits(brake_torque=3.0))


def test_one_solver_serves_the_pinned_step_and_the_windows():
    """The trust-region steps' iteration limit is a cap on the call, not other solver options: a fresh system's
    solve() builds one solver for its grid, and a cap that a call stays within changes nothing."""
    import importlib

    import bistiff as b

    S = importlib.import_module("bistiff.ocp.solve")
    fresh = b.BsaSystem(b.paper_chain(), b.paper_bsa())  # nothing cached for it yet
    pr = OcpProblem(system=fresh, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    r = solve(pr, COARSE)
    assert r.success and [h["step"] for h in r.history].count("free durations") >= 1
    assert len(S.transcription(pr, COARSE).solvers) == 1
    tr = S.transcription(pr, COARSE)
    w0 = S.rollout_guess(tr, pr, (0.16, 0.04))
    free = S.run(tr, IpoptOptions(), pr, w0)
    within = S.run(tr, IpoptOptions(), pr, w0, cap=free.iterations)
    assert within.status == free.status == "Solve_Succeeded" and within.capped is None
    assert np.array_equal(within.w, free.w) and within.iterations == free.iterations
    stopped = S.run(tr, IpoptOptions(), pr, w0, cap=3)
    assert stopped.status == "User_Requested_Stop" and stopped.capped == 3 and stopped.iterations == 4
    assert len(tr.solvers) == 1


def test_the_scans_integrated_starts_are_the_simulators_rollout(bsa, monkeypatch):
    """The scan's candidates start from CVODES on the modes' flows, sampled at the nodes and the collocation
    points: the event-driven simulator's rollout (densely sampled) to the integrators' tolerance; where CVODES
    fails, the simulator's own coarse rollout is the start."""
    import importlib

    S = importlib.import_module("bistiff.ocp.guesses")
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    tr = importlib.import_module("bistiff.ocp.attempt").transcription(pr, COARSE)
    d = (0.13, 0.07)
    fast = tr.unpack(S.rollout_guess(tr, pr, d, coarse=True))
    t0 = 0.0
    x = S.default_guess_x0(pr)
    from bistiff.simulate import Controls, Schedule

    for k, (st, mode, L) in enumerate(zip(fast, PAPER_MODES, tr.layouts, strict=True)):
        grid = t0 + st.T * np.arange(L.N + 1) / L.N
        traj = simulate(bsa, x, Controls(grid, np.tile([2.0, 2.0], (L.N, 1))), Schedule.of((t0, mode)),
                        samples_per_interval=400)
        tc = (grid[:-1, None] + st.T / L.N * tr.tau[None, :]).ravel()
        for i, name in enumerate(bsa.state_names):
            scale = 1.0 + np.abs(traj[name]).max()
            assert np.abs(st.X[i] - np.interp(grid, traj.t, traj[name])).max() < 1e-4 * scale
            assert np.abs(st.Xc[i] - np.interp(tc, traj.t, traj[name])).max() < 1e-4 * scale
        assert st.T == pytest.approx(d[k])
        x = st.X[:, -1]
        t0 += st.T

    def broken(*args, **kwargs):
        raise RuntimeError("CVODES failed")

    monkeypatch.setattr(tr, "rollout_function", broken)
    fallback = tr.unpack(S.rollout_guess(tr, pr, d, coarse=True))
    for st, fb in zip(fast, fallback, strict=True):  # the simulator's rollout: the same stage ends (its samples
        assert np.abs(fb.X[:, [0, -1]] - st.X[:, [0, -1]]).max() < 1e-4  # are interpolated linearly in
        assert 1e-4 < np.abs(fb.Xc - st.Xc).max() < 0.05  # between: off by up to 1e-2 in the fast spring)


def test_a_failing_scan_start_falls_back_silently(bsa, capfd):
    """CVODES failing on a candidate's start (here: a state it cannot integrate) raises and prints nothing (the
    caller then takes the simulator's rollout: test_the_scans_integrated_starts_are_the_simulators_rollout)."""
    import importlib

    S = importlib.import_module("bistiff.ocp.guesses")
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    tr = importlib.import_module("bistiff.ocp.attempt").transcription(pr, COARSE)
    F, _, _ = tr.rollout_function(0, PAPER_MODES[0], S.GUESS_RTOL, S.GUESS_ATOL)
    capfd.readouterr()
    with pytest.raises(RuntimeError):
        F(x0=np.full(tr.nx, np.nan), p=[2.0, 2.0, 0.1])
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_the_strategy_evidence_of_the_docs_is_what_the_code_gives(tmp_path):
    """Issue 28, item 5: docs/ocp.md's evidence for the strategy (written by benchmarks/studies/strategy.py: the
    scan over the switching time, one direct call, the zero guess, the barrier start, K = 120 without and with
    the trust region, the four-stage sequence) against a fresh computation, number by number."""
    import json

    from benchmarks.studies import strategy as se

    from tests.helpers.docs import drift

    fresh = tmp_path / "strategy.json"
    fresh.write_text(json.dumps(se.evidence()))
    count, moved = drift("docs/ocp.md", "build/strategy/strategy.json", fresh)
    assert not moved, moved
    assert count >= 30


def test_the_refined_two_stage_scan(bsa, monkeypatch):
    """SCAN = "refine": the four even switching fractions, then the best one's two neighbours (six pinned solves,
    not nine), landing where the nine-point grid does on Simulation 1; with none of the four solved, the rest of
    the grid."""
    from dataclasses import replace

    import bistiff.ocp.scan as S

    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=PAPER_MODES)
    grid = solve(pr, COARSE)
    assert [round(50 * h["durations"][0]) for h in grid.history if h["step"] == "scan"] == list(range(1, 10))
    monkeypatch.setattr(S, "SCAN", "refine")
    r = solve(pr, COARSE)
    scans = [h for h in r.history if h["step"] == "scan"]
    tenths = [round(50 * h["durations"][0]) for h in scans]
    assert tenths[:4] == [2, 4, 6, 8] and len(tenths) == 6
    best = tenths[min(range(4), key=lambda k: scans[k]["objective"])]
    assert sorted(tenths[4:]) == [best - 1, best + 1]
    assert r.objective == pytest.approx(grid.objective, rel=1e-10) and r.durations == pytest.approx(grid.durations)
    real = S.run

    def even_fail(tr, options, problem, w0, *, durations=None, step=""):
        out = real(tr, options, problem, w0, durations=durations, step=step)
        even = durations is not None and step.startswith("scan") and round(50 * durations[0]) % 2 == 0
        return replace(out, status="Infeasible_Problem_Detected") if even else out

    monkeypatch.setattr(S, "run", even_fail)
    r = solve(pr, COARSE)
    assert [round(50 * h["durations"][0]) for h in r.history if h["step"] == "scan"] == [2, 4, 6, 8, 1, 3, 5, 7, 9]
    assert r.success


def test_solve_finds_the_vsas_better_optimum_from_the_longer_horizon():
    """``solve()`` of Simulation 1's VSA problem, as a user's script calls it: both starts (the rollout, and the
    0.3 s optimum warm-started down), the better reported: >= 3.7149 m/s (the rollout alone: 3.1195), with a
    ``starts`` row that names both; a BSA keeps its one start."""
    from bistiff.experiments.config import shipped

    exp = shipped("sim1-vsa")
    res = solve(exp.problem(), exp.method, exp.ipopt)
    assert res.success and res.v_tcp >= 3.7149
    (row,) = [h for h in res.history if h.get("step") == "starts"]
    starts = {s["start"]: s for s in row["starts"]}
    assert starts["down from t_f = 0.3 s"]["chosen"] and not starts["rollout"]["chosen"]
    assert starts["rollout"]["v_tcp"] < res.v_tcp - 0.5
    bsa = shipped("sim1")
    assert not any(h.get("step") == "starts" for h in solve(bsa.problem(), bsa.method, bsa.ipopt).history)
