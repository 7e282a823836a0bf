"""The shrinking-horizon MPC (issue 33): the zero-perturbation identity, warm steps, the moving switch,
failures kept, real-time accounting, friction clutches, and its rows in `bistiff robustness`."""

import csv
import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.control.closed_loop import Disturbance, Loop, lead_of, run, run_friction
from bistiff.control.mpc import run_mpc, run_mpc_friction, step_statistics
from bistiff.control.replan import MpcOptions, Replanner
from bistiff.ocp.warm import resolve
from bistiff.robustness.spec import RELATIVE, Sample, plant_of
from tests.helpers.control import METHOD
from tests.helpers.paths import CONFIGS


def _plant(exp, system, name, e):
    rel = {k: ((e if k == name else 0.0),) * system.n for k in RELATIVE}
    return plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))


def test_zero_perturbation_reproduces_the_plan(study):
    """On the nominal plant the MPC re-plans every 5 ms and lands where the plan does (within 0.1 %; measured
    2e-8 on 40 + 20 intervals), switching at the plan's instant; its first plan is the offline optimum itself,
    which a re-solve from it confirms in at most two iterations; every step is warm: a few iterations."""
    exp, system, problem, plan, ref = study
    first = resolve(problem, plan, METHOD, exp.ipopt)
    assert first.iterations <= 2 and first.v_tcp == pytest.approx(plan.v_tcp, rel=1e-9)
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    assert tr.meta["switched_at"] == [pytest.approx(plan.switch_times[0], abs=1e-4)]
    steps = tr.meta["mpc"]
    assert len(steps) == 39 and steps[0]["t"] == pytest.approx(0.005)
    st = step_statistics(steps)
    assert st["step_failures"] == 0 and st["step_iterations"]["median"] <= 5 and st["step_iterations"]["max"] <= 15


def test_the_sqp_steps_land_where_ipopts_do(study):
    """``solver = "sqp"`` (``bistiff.nlp.sqp``): on the nominal plant the plan is reproduced (0.1 %) with every step
    converged in a few SQP steps, the first after the switch too (the plan's multipliers carried across it); on a
    plant with a 10 % softer spring the speed and the switch are the Ipopt-stepped MPC's (1e-6: the two meet the
    bounds differently by 1e-8)."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="sqp")), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    st = step_statistics(tr.meta["mpc"])
    assert st["step_failures"] == 0 and st["step_iterations"]["median"] <= 3
    assert st["step_solvers"] == {"sqp": st["steps"]} and st["step_iterations"]["max"] <= 4
    plant = _plant(exp, system, "stiffness", -0.1)
    a = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="ipopt")), plan, ref, Loop(plant=plant))
    b = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="sqp")), plan, ref, Loop(plant=plant))
    assert b.final("v_tcp") == pytest.approx(a.final("v_tcp"), rel=1e-6)
    assert b.meta["switched_at"] == pytest.approx(a.meta["switched_at"], abs=1e-9)
    with pytest.raises(ValueError, match="solver"):
        MpcOptions(solver="newton")


def test_real_time_iterations_apply_one_step_a_re_plan(study):
    """``solver = "rti"`` (the default is "shooting", ``tests/control/test_shooting_mpc.py``): one SQP step a
    re-plan on the collocation, its iterate applied (no step counted failed): on the nominal plant the plan (0.1 %),
    on the softer spring within 1e-4 of the converged MPC's speed."""
    exp, system, problem, plan, ref = study
    assert MpcOptions().solver == "shooting"
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="rti")), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    st = step_statistics(tr.meta["mpc"])
    assert st["step_failures"] == 0 and st["step_iterations"]["max"] == 1 and st["step_solvers"] == {"rti": st["steps"]}
    plant = _plant(exp, system, "stiffness", -0.1)
    a = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="sqp")), plan, ref, Loop(plant=plant))
    b = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="rti")), plan, ref, Loop(plant=plant))
    assert b.final("v_tcp") == pytest.approx(a.final("v_tcp"), rel=1e-4)


def test_the_state_triggered_switch_on_the_nominal_plant(study):
    """``switch = "state"``: the released spring reaches the latest plan's deflection at the plan's instant, so on
    the nominal plant the switch and the speed are the plan's; an unknown switch rule is refused."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(switch="state")), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    assert tr.meta["switched_at"] == [pytest.approx(plan.switch_times[0], abs=2e-4)]
    with pytest.raises(ValueError, match="switch"):
        MpcOptions(switch="clock")


def test_the_switch_moves_with_the_plant(study):
    """The switch is made when the re-planned first stage ends: a softer spring (-10 %) switches later than the
    plan, a stiffer one (+10 %) earlier, while the open loop switches at the plan's instant."""
    exp, system, problem, plan, ref = study
    at = {}
    for e in (-0.1, 0.1):
        tr = run_mpc(Replanner(problem, METHOD, exp.ipopt), plan, ref,
                     Loop(plant=_plant(exp, system, "stiffness", e)))
        at[e] = tr.meta["switched_at"][0]
    assert at[-0.1] > plan.switch_times[0] + 5e-4 and at[0.1] < plan.switch_times[0] - 5e-4


@pytest.mark.parametrize(("solver", "statuses"), [("ipopt", {"User_Requested_Stop"}),
                                                 ("sqp", {"Maximum_Iterations_Exceeded", "User_Requested_Stop"})])
def test_a_failed_step_keeps_the_previous_plan(study, solver, statuses):
    """One Ipopt iteration (one SQP step) per re-plan: no step converges, each is counted and the plan in force
    is kept, so the motion is the plan's own (the open loop's, within the inner loop's sampling). The SQP's cap
    is the step's budget (no Ipopt call after it); where an SQP fails otherwise (the first re-plan after the
    switch starts from zero multipliers), Ipopt's capped call follows."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(max_iter=1, solver=solver)), plan, ref)
    st = step_statistics(tr.meta["mpc"])
    assert st["steps"] > 30 and st["step_failures"] == st["steps"]
    assert {s["status"] for s in tr.meta["mpc"]} <= statuses
    assert tr.final("v_tcp") == pytest.approx(run(system, plan, ref, None).final("v_tcp"), rel=1e-3)
    with pytest.raises(ValueError, match="max_iter"):
        MpcOptions(max_iter=0)


def test_realtime_applies_a_plan_after_its_solve(study):
    """With ``realtime`` a plan applies at the first inner sample after its measured solve: the motion is then
    no longer the plan's exactly, but on the nominal plant hardly moves (each new plan is the old one's tail)."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(realtime=True)), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=5e-3)
    assert step_statistics(tr.meta["mpc"])["step_failures"] == 0


def test_realtime_solves_one_problem_at_a_time(study):
    """Re-planning every inner sample (1 ms), shorter than a solve: no re-plan starts before the last one's plan
    has applied, and each plan applies at the first inner sample after its measured solve, so every accepted
    plan takes over but those whose solve outlasts their stage (dropped with it) or the motion (up to b877c2c
    each re-plan superseded the one being solved: hardly a plan applied)."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(realtime=True, period=0.001, solver="rti")), plan,
                 ref,
                 Loop(plant=_plant(exp, system, "stiffness", -0.1)))
    steps = tr.meta["mpc"]
    applied = [s for s in steps if s["applied_at"] is not None]
    (switch,) = tr.meta["switched_at"]
    for s in steps:
        if s["applied_at"] is None:
            done = s["t"] + s["seconds"] + ref.dt
            assert s["accepted"] and (s["t"] <= switch <= done or done > float(ref.t[-1])), s
    assert len(applied) >= len(steps) - 3 and len(steps) >= 5  # as many as the solve times allow
    for s in applied:
        assert s["applied_at"] >= s["t"] + s["seconds"] - 1e-12
        assert s["applied_at"] - s["t"] < s["seconds"] + ref.dt + 1e-9
    for a, b in zip(steps[:-1], steps[1:], strict=True):  # the next solve starts once the last one's plan applied
        assert a["applied_at"] is None or b["t"] >= a["applied_at"] - 1e-12
    assert step_statistics(steps)["steps_applied"] == len(applied)


def test_on_friction_clutches_with_the_disturbances(study):
    """On the shipped friction clutches (30 Nm, 20 ms ramps, commanded 10 ms early) with a 10 ms motor lag the MPC
    runs to the end, its switch commanded before the plan's by the advance."""
    exp, system, problem, plan, ref = study
    fr = exp.simulate.friction
    d = Disturbance(motor_lag=0.01)
    tr = run_mpc_friction(Replanner(problem, METHOD, exp.ipopt), plan, ref, fr.clutch,
                          Loop(advance=fr.advance, disturbance=d))
    ol = run_friction(system, plan, ref, None, fr.clutch, loop=Loop(advance=fr.advance, disturbance=d))
    assert np.isfinite(tr.final("v_tcp")) and tr.final("v_tcp") > 0.9 * ol.final("v_tcp")
    assert tr.meta["switched_at"][0] < plan.switch_times[0]


def test_no_replan_while_the_clutch_ramps_run(study):
    """``replan_in_ramps = False``: from the switch's command until its 20 ms ramps end the MPC makes no re-plan
    (it does, by default); before and after it does."""
    exp, system, problem, plan, ref = study
    fr = exp.simulate.friction
    held = run_mpc_friction(Replanner(problem, METHOD, exp.ipopt, MpcOptions(replan_in_ramps=False)), plan, ref,
                            fr.clutch, Loop(advance=fr.advance))
    t_cmd = held.meta["switched_at"][0]  # when the switch's commands start (advance before the plan's switch)
    ramps_end = t_cmd + max(fr.clutch.t_separate, fr.clutch.t_connect)
    steps = [s["t"] for s in held.meta["mpc"]]
    assert not any(t_cmd - 1e-9 <= t < ramps_end - 1e-9 for t in steps)
    assert any(t < t_cmd for t in steps) and any(t >= ramps_end - 1e-9 for t in steps)
    free = run_mpc_friction(Replanner(problem, METHOD, exp.ipopt), plan, ref, fr.clutch, Loop(advance=fr.advance))
    t_free = free.meta["switched_at"][0]
    assert any(t_free <= s["t"] < t_free + fr.clutch.t_connect for s in free.meta["mpc"])


def _small(tmp_path, extra=""):
    """The shipped study on a coarse grid: two samples, the open loop and the MPC, ideal and friction clutches."""
    text = (CONFIGS / "robustness.toml").read_text().replace("intervals = [40, 20]", "intervals = [8, 4]")
    head, friction = text.split("[robustness]")[0], text.split("[simulate.friction]")[1]
    path = tmp_path / "mpc.toml"
    path.write_text(head + "[robustness]\nmass = 0.1\nmotor_lag = 0.01\nsamples = 2\none_factor = false\n"
                    'oracle = true\ncontrollers = ["open_loop", "mpc"]\n' + extra + "\n[simulate.friction]" + friction)
    return path


def test_the_study_writes_the_mpcs_contract(tmp_path, capsys):
    """`controllers = [..., "mpc"]`: summary.json's ``mpc`` (the others' keys and the steps' statistics),
    ``oracle.versus.mpc``, ``friction.mpc`` and ``friction.versus.mpc``; samples.csv rows with controller mpc."""
    out = tmp_path / "o"
    assert main(["robustness", str(_small(tmp_path)), "--out", str(out), "--workers", "1"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    for key in ("v_tcp_mean", "v_tcp_p5", "v_tcp_p50", "success_rate", "samples"):
        assert key in s["mpc"] and key in s["friction"]["mpc"]
    # the shooting MPC (the default): its feedback phase beside the whole step, and whether its blocks ran compiled
    assert set(s["mpc"]["step_solve_ms"]) == {"median", "p99", "max", "feedback_median", "feedback_p99"}
    assert s["mpc"]["step_failures"] >= 0 and s["mpc"]["compiled"] is True  # make test installs gcc
    assert s["mpc"]["step_solve_ms"]["feedback_median"] <= s["mpc"]["step_solve_ms"]["median"]
    assert s["mpc"]["steps"] > 0 and s["friction"]["mpc"]["steps"] > 0
    for table in (s["oracle"]["versus"], s["friction"]["versus"]):
        assert set(table["mpc"]) == {"ratio_p5", "ratio_p50", "ratio_mean", "success_rate"}
    rows = list(csv.DictReader((out / "robustness" / "samples.csv").open()))
    assert sum(r["controller"] == "mpc" for r in rows) == 2 and sum(r["controller"] == "mpc_friction"
                                                                    for r in rows) == 2
    said = capsys.readouterr().out
    assert "  mpc: 95 % of the samples reach" in said and "  mpc steps: " in said
    from bistiff.paper.report import write_report

    md = write_report(out)[0].read_text()  # the report's tables have the MPC's rows as the others'
    assert "| MPC, re-planning the switch |" in md and "| MPC, re-planning the switch, friction clutches" in md
    assert md.count("| MPC, re-planning the switch |") == 2  # its speeds, and against the bound


def test_the_study_of_an_mpc_with_a_torque_sensor(tmp_path):
    """``mpc_estimate = true`` with ``mpc_torque_noise``: the study runs the sensing MPC on ideal and friction
    clutches and records the sensor's noise with the table."""
    out = tmp_path / "o"
    path = _small(tmp_path, extra="mpc_estimate = true\nmpc_torque_noise = 0.5\n")
    assert main(["robustness", str(path), "--out", str(out), "--workers", "1"]) == 0
    s = json.loads((out / "robustness" / "summary.json").read_text())
    assert s["spec"]["mpc_torque_noise"] == 0.5 and s["spec"]["mpc_estimate"] is True
    assert s["mpc"]["steps"] > 0 and s["friction"]["mpc"]["steps"] > 0 and s["mpc"]["step_failures"] == 0


def test_the_mpc_study_on_a_dask_cluster(tmp_path, dask_cluster):
    """The same speeds on a Dask cluster as on local processes (the solve times are the machine's)."""
    path = _small(tmp_path)
    a, c = tmp_path / "d", tmp_path / "l"
    assert main(["robustness", str(path), "--out", str(a), "--scheduler", dask_cluster]) == 0
    assert main(["robustness", str(path), "--out", str(c), "--workers", "1"]) == 0
    sa, sc = (json.loads((d / "robustness" / "summary.json").read_text()) for d in (a, c))
    for key in ("v_tcp_mean", "v_tcp_p5", "steps", "step_failures"):
        assert sa["mpc"][key] == sc["mpc"][key]


def test_the_lead_centres_the_switch_on_the_plan(study):
    """A 5 ms jitter about no latency makes a switch act 0 ... 5 ms after its command (never before it): the MPC
    commanding it 2.5 ms early (``lead_of``) acts within 2.5 ms of the plan either way, and its worse case is
    faster than the un-led MPC's late one (the loss grows with the timing error on either side)."""
    exp, system, problem, plan, ref = study
    tau = plan.switch_times[0]
    lead = lead_of(0.0, 0.005)
    runs = {(j, a): run_mpc(Replanner(problem, METHOD, exp.ipopt), plan, ref,
                            Loop(lead=a, disturbance=Disturbance(clutch_jitter=(j,))))
            for j, a in ((0.005, 0.0), (-0.005, lead), (0.005, lead))}
    v = {k: tr.final("v_tcp") for k, tr in runs.items()}
    at = {k: tr.meta["switched_at"][0] for k, tr in runs.items()}
    assert at[(0.005, 0.0)] == pytest.approx(tau + 0.005, abs=5e-4)
    assert at[(-0.005, lead)] == pytest.approx(tau - 0.0025, abs=5e-4)
    assert at[(0.005, lead)] == pytest.approx(tau + 0.0025, abs=5e-4)
    assert min(v[(-0.005, lead)], v[(0.005, lead)]) > v[(0.005, 0.0)] + 0.03  # measured 0.054 m/s
