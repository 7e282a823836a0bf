"""On-line estimation of the model errors (``bistiff.control.estimate``) and the MPC that re-plans with it."""

import numpy as np
import pytest

import bistiff as b
from bistiff.control.closed_loop import Loop
from bistiff.control.estimate import LIMIT, RESIDUAL_FLOOR, Adaptation, ErrorEstimator, torque_sensor
from bistiff.control.mpc import MpcController, run_mpc, step_statistics
from bistiff.control.replan import MpcOptions, Replanner
from bistiff.ocp import solve
from bistiff.robustness.spec import RELATIVE, Sample, plant_of
from tests.helpers.control import METHOD, measured

PRIOR = 0.1 / np.sqrt(3.0)


def _rel(n: int, **errors) -> dict:
    return {k: errors.get(k, (0.0,) * n) for k in RELATIVE}


def _fed(system, plan, plant, stop: float):
    unc = b.BsaSystem(system.chain_params, system.params, uncertain=True)
    est = ErrorEstimator(unc, 1e-3, np.full(10, PRIOR))
    t, X, modes = measured(system, plan, plant)
    for k in range(1, t.size):
        # a pair 1 ms apart in one mode (a scheduled switch is a sample of its own, between the grid's)
        if t[k] <= stop and modes[k] == modes[k - 1] and abs(t[k] - t[k - 1] - 1e-3) < 1e-9:
            est.add(X[k - 1], X[k], modes[k - 1])
        if k % 5 == 0:  # as the MPC does: the estimate at every re-plan linearises the pairs after it
            est.update()
    return unc, est


def test_the_noise_floor_is_above_the_one_step_error_of_a_lagged_motor(study):
    """``RESIDUAL_FLOOR``: on the nominal plant with the shipped study's 10 ms motor lag (the motor's velocity
    relaxing within each 1 ms step, the estimate's input its mean), the one-step prediction at the true errors
    (zero) misses the measured states by less than the floor; without the lag by far less."""
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import Controls

    exp, system, problem, plan, ref = study
    unc = b.BsaSystem(system.chain_params, system.params, uncertain=True)
    est = ErrorEstimator(unc, 1e-3, np.full(10, PRIOR))
    times = np.arange(0.0, plan.t_f + 1e-12, 1e-3)
    u = plan.controls()
    values = np.array([u(0.5 * (a + c)) for a, c in zip(times[:-1], times[1:], strict=True)])
    worst = {}
    for lag in (0.0, 0.01):
        held, seen = Controls(times, values, lag=lag), []

        def record(t, x, mode, held=held, seen=seen):  # the exact state at every grid point (and the switch)
            seen.append((t, x.copy()))
            return held, None

        simulate(system, plan.x0, held, plan.schedule(), feedback=record, samples_per_interval=2)
        on_grid = {round(t * 1e3): x for t, x in seen if abs(t * 1e3 - round(t * 1e3)) < 1e-6}
        X = np.array([on_grid[k] for k in range(times.size - 1)])  # not at the end: no interval starts there
        errors = []
        for k in range(1, times.size - 1):
            if any(times[k - 1] < s < times[k] + 1e-12 for s in plan.switch_times):
                continue  # a switch in the step (its instant a sample of its own)
            mode = plan.stages[int(times[k - 1] >= plan.switch_times[0])].mode
            pred, _ = est._step(mode)(X[k - 1], np.zeros(10), (X[k][est.theta] - X[k - 1][est.theta]) / 1e-3)
            errors.append(np.abs(X[k][est.rows] - np.asarray(pred).ravel()[est.rows]).max())
        worst[lag] = max(errors)
    assert worst[0.01] < RESIDUAL_FLOOR and worst[0.0] < 1e-2 * RESIDUAL_FLOOR


def test_the_estimate_finds_the_plants_errors(study):
    """From the plan's motion on a plant with a softer spring 1 and a heavier link 2, the estimate after the
    first stage has the spring's error (to 0.01) and the link mass's (to 0.02); on the nominal plant every error
    stays near zero (1e-3); each is within its clip."""
    exp, system, problem, plan, ref = study
    rel = _rel(2, stiffness=(-0.08, 0.0), mass=(0.0, 0.06))
    plant = plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))
    unc, est = _fed(system, plan, plant, plan.t_f)
    e = dict(zip(unc.design_names(), est.update(), strict=True))
    assert est.pairs > 150
    assert e["e_stiffness1"] == pytest.approx(-0.08, abs=0.01)
    assert e["e_mass2"] == pytest.approx(0.06, abs=0.02)
    assert all(abs(v) <= LIMIT for v in e.values())
    _, nominal = _fed(system, plan, system, plan.t_f)
    assert np.abs(nominal.update()).max() <= 1e-3
    with pytest.raises(ValueError, match="uncertain"):
        ErrorEstimator(system, 1e-3, np.full(10, PRIOR))
    with pytest.raises(ValueError, match="prior_std"):
        ErrorEstimator(unc, 1e-3, np.full(3, PRIOR))


def test_a_torque_sensor_shows_the_wound_springs_stiffness(study):
    """Joint 2's spring is wound against its brake in the first stage: its stiffness moves no measured state, so
    from that stage's pairs alone its estimate stays near the prior's zero; spring-torque readings at the same
    samples (``add_torque``, noise 0.1 Nm) give it to 0.005."""
    exp, system, problem, plan, ref = study
    plant = plant_of(exp.chain, exp.actuator, Sample(0, _rel(2, stiffness=(0.0, 0.08)), (0.0,) * system.nx, (0.0,)))
    stop = plan.switch_times[0]
    unc, blind = _fed(system, plan, plant, stop)
    sensed, read, rng = ErrorEstimator(unc, 1e-3, np.full(10, PRIOR), torque_std=0.1), torque_sensor(plant), \
        np.random.default_rng(0)
    t, X, modes = measured(system, plan, plant)
    for k in range(1, t.size):
        if t[k] <= stop and modes[k] == modes[k - 1] and abs(t[k] - t[k - 1] - 1e-3) < 1e-9:
            sensed.add(X[k - 1], X[k], modes[k - 1])
            sensed.add_torque(X[k], read(X[k]) + rng.normal(0.0, 0.1, 2))
        if k % 5 == 0:
            sensed.update()
    e_blind, e_sensed = (dict(zip(unc.design_names(), est.update(), strict=True)) for est in (blind, sensed))
    assert abs(e_blind["e_stiffness2"]) < 0.01
    assert e_sensed["e_stiffness2"] == pytest.approx(0.08, abs=0.005)


def test_the_estimating_mpc_on_the_nominal_plant_is_the_plan(study):
    """``estimate = True``: on the nominal plant the estimate stays near zero, so the MPC reproduces the plan
    (0.1 %) in one real-time iteration a step, its re-plans on NLPs of the nominal's size (the errors are their
    parameters, ``ErrorParameters``); bad options are refused."""
    exp, system, problem, plan, ref = study
    sizes = [[(tr.nw, tr.lbg.size) for tr in map(c.replanner.transcription, range(problem.n_stages))]
             for c in (MpcController(Replanner(problem, METHOD, exp.ipopt, MpcOptions(estimate=e)), plan, ref)
                       for e in (False, True))]
    assert sizes[0] == sizes[1]
    tr = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(estimate=True)), plan, ref)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-3)
    st = step_statistics(tr.meta["mpc"])
    assert st["step_failures"] == 0 and st["step_iterations"]["max"] == 1
    with pytest.raises(ValueError, match="estimate_prior"):
        MpcOptions(estimate=True, estimate_prior=(0.1, 0.1))
    with pytest.raises(ValueError, match="estimate ="):
        MpcOptions(estimate=1)
    with pytest.raises(ValueError, match="plain BsaSystem"):
        Adaptation(Replanner(b.shipped_experiment("sim1-vsa").problem(), METHOD, exp.ipopt), plan, 1e-3, noise_std=0.0)


def test_the_estimating_mpc_on_a_plant_with_model_errors(study):
    """A plant with a 15 % softer spring 1 and a 10 % further centre of mass of link 2 (no timing error, no lag):
    the MPC that estimates the errors has link 2's centre of mass to 0.02 by the end of the motion and reaches
    the speed of the plan re-optimised on the true plant (the bound) within 0.1 %, as the nominal MPC does
    (measured: 99.93 % and 99.94 %: model errors alone cost an MPC little; docs/control.md)."""
    exp, system, problem, plan, ref = study
    rel = _rel(2, stiffness=(-0.15, 0.0), com=(0.0, 0.1))
    plant = plant_of(exp.chain, exp.actuator, Sample(0, rel, (0.0,) * system.nx, (0.0,)))
    bound = solve(exp.problem(plant), METHOD, exp.ipopt, initial_guess=plan).v_tcp
    adaptive = run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(estimate=True)), plan, ref, Loop(plant=plant))
    assert adaptive.meta["estimate"]["estimate"]["e_com2"] == pytest.approx(0.1, abs=0.02)
    assert adaptive.meta["estimate"]["pairs"] > 150
    assert adaptive.final("v_tcp") == pytest.approx(bound, rel=1e-3)


def test_with_a_torque_sensor_the_switch_moves_to_the_bounds(study):
    """A plant whose joint-2 spring is 8 % stiffer (no other error, no timing error): the estimating MPC alone
    cannot see it before the switch (measured: 99.73 % of the bound); with a spring-torque sensor (0.1 Nm noise)
    it has the error to 0.005, switches later than the plan and reaches the bound to 1e-5 (measured: 1 - 5e-7);
    a sensor needs the estimate."""
    exp, system, problem, plan, ref = study
    plant = plant_of(exp.chain, exp.actuator, Sample(0, _rel(2, stiffness=(0.0, 0.08)), (0.0,) * system.nx, (0.0,)))
    bound = solve(exp.problem(plant), METHOD, exp.ipopt, initial_guess=plan).v_tcp
    blind, sensed = (run_mpc(Replanner(problem, METHOD, exp.ipopt, MpcOptions(estimate=True, torque_noise=n)), plan,
                             ref, Loop(plant=plant)) for n in (None, 0.1))
    assert blind.final("v_tcp") < (1 - 1e-3) * bound
    assert sensed.final("v_tcp") == pytest.approx(bound, rel=1e-5)
    assert sensed.meta["estimate"]["estimate"]["e_stiffness2"] == pytest.approx(0.08, abs=0.005)
    assert sensed.meta["estimate"]["torque_readings"] > 150 and blind.meta["estimate"]["torque_readings"] == 0
    assert sensed.meta["switched_at"][0] > plan.switch_times[0] + 1e-3
    with pytest.raises(ValueError, match="torque_noise"):
        MpcOptions(torque_noise=0.1)
    for bad in (-1.0, float("inf"), float("nan"), "0.1"):
        with pytest.raises(ValueError, match="torque_noise"):
            MpcOptions(estimate=True, torque_noise=bad)
