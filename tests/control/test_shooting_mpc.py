"""The MPC on real-time iterations of the multiple-shooting NLP (``MpcOptions(solver="shooting")``): the identity,
the moving switch, a perturbed plant against the collocation RTI's, the timing records."""

import pytest

from bistiff.control.closed_loop import Loop
from bistiff.control.mpc import run_mpc, step_statistics
from bistiff.control.replan import MpcOptions, Replanner
from bistiff.robustness.spec import RELATIVE, Sample, plant_of
from tests.helpers.control import METHOD


def _plant(exp, system, name, e):
    rel = {k: ((e if k == name else 0.0),) * system.n for k in RELATIVE}
    return plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))


def test_on_the_nominal_plant_it_lands_on_the_plan(study):
    """The identity: every 5 ms a step from the measured state, and the motion is the plan's (0.1 %), switching
    at its instant; each step records its feedback phase."""
    exp, system, problem, plan, ref = study
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="shooting")), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    assert tr.meta["switched_at"] == [pytest.approx(plan.switch_times[0], abs=2e-4)]
    st = step_statistics(tr.meta["mpc"])
    assert st["step_failures"] == 0 and st["step_solvers"] == {"shooting": st["steps"]} and st["steps"] > 30
    assert 0 < st["feedback_ms"]["median"] <= st["step_solve_ms"]["median"]
    assert st["step_solve_ms"]["feedback_median"] == st["feedback_ms"]["median"]
    assert st["step_solve_ms"]["feedback_p99"] == st["feedback_ms"]["p99"]


def test_on_a_softer_spring_it_re_plans_the_switch_as_the_collocation_mpc_does(study):
    """A 10 % softer spring: the switch later than the plan's, and the motion the collocation real-time
    iteration's (the same speed and switch to 1e-6: the two formulations re-plan the same problem)."""
    exp, system, problem, plan, ref = study
    plant = _plant(exp, system, "stiffness", -0.1)
    ours = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="shooting")), plan, ref,
                   Loop(plant=plant))
    theirs = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="rti")), plan, ref, Loop(plant=plant))
    assert ours.meta["switched_at"][0] > plan.switch_times[0] + 5e-4
    assert ours.meta["switched_at"][0] == pytest.approx(theirs.meta["switched_at"][0], abs=1e-6)
    assert ours.final("v_tcp") == pytest.approx(theirs.final("v_tcp"), rel=1e-6)


def test_the_estimating_mpc_on_shooting_re_plans_as_the_collocation_one(study):
    """A plant whose joint-2 spring is 8 % stiffer, the estimating MPC with a spring-torque sensor (0.1 Nm): on
    shooting (the model's errors the blocks' flow parameters) it estimates the error, moves the switch and reaches
    the collocation estimating MPC's speed (1e-6) and the bound (1e-5; measured: both 1 - 4.6e-7)."""
    from bistiff.ocp import solve

    exp, system, problem, plan, ref = study
    rel = {k: ((0.0, 0.08) if k == "stiffness" else (0.0, 0.0)) for k in RELATIVE}
    plant = plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))
    bound = solve(exp.problem(plant), METHOD, exp.ipopt, initial_guess=plan).v_tcp
    ours, theirs = (run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(estimate=True, torque_noise=0.1,
                                                                             solver=solver)), plan, ref,
                            Loop(plant=plant)) for solver in ("shooting", "rti"))
    assert ours.final("v_tcp") == pytest.approx(theirs.final("v_tcp"), rel=1e-6)
    assert ours.final("v_tcp") == pytest.approx(bound, rel=1e-5)
    assert ours.meta["estimate"]["estimate"]["e_stiffness2"] == pytest.approx(0.08, abs=0.005)
    assert ours.meta["switched_at"][0] > plan.switch_times[0] + 1e-3
    assert step_statistics(ours.meta["mpc"])["step_solvers"] == {"shooting": len(ours.meta["mpc"])}


def test_realtime_applies_a_prepared_step_after_its_feedback_phase(study):
    """``realtime`` every 1 ms: a real-time iteration's plan applies at the first inner sample after its feedback
    phase (not after its whole step: the preparation ran before the measurement), and the next step starts only
    once the whole step has ended; on the softer spring the speed stays near the non-realtime MPC's (how many
    steps run depends on the machine's speed: the study measures the cost, docs/control.md)."""
    exp, system, problem, plan, ref = study
    plant = _plant(exp, system, "stiffness", -0.1)
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="shooting", realtime=True, period=0.001,
                                                                  compiled=True)), plan, ref, Loop(plant=plant))
    ideal = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(solver="shooting", period=0.001,
                                                                     compiled=True)), plan, ref, Loop(plant=plant))
    steps = [s for s in tr.meta["mpc"] if s["applied_at"] is not None]
    assert len(steps) >= 3
    for s in steps:
        assert s["feedback_seconds"] < s["seconds"]
        assert s["t"] + s["feedback_seconds"] - 1e-12 <= s["applied_at"] < s["t"] + s["feedback_seconds"] + ref.dt
    for a, b in zip(tr.meta["mpc"][:-1], tr.meta["mpc"][1:], strict=True):
        assert b["t"] >= a["t"] + a["seconds"] - 1e-12  # one step at a time
    assert tr.final("v_tcp") == pytest.approx(ideal.final("v_tcp"), rel=1e-2)
