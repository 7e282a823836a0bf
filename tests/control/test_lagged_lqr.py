"""The LQRs on the model the plant has: a motor lag as a state of the design (the reference is the motion the
lagged plant makes under the plan), no feedback through an input the plan holds at its bound, and a state
trigger whose guard is the lagged motion's deflection, commanded ``lead`` early like the clock's switch."""

import numpy as np
import pytest

from bistiff.control.closed_loop import Disturbance, Loop, guard_of, run
from bistiff.control.lqr import LqrWeights, hybrid_lqr, plan_reference
from bistiff.experiments.config import shipped
from bistiff.ocp import solve

LAG = 0.01


@pytest.fixture(scope="module")
def sim1():
    exp = shipped("sim1", intervals=(20, 10))
    system = exp.system()
    plan = solve(exp.problem(), exp.method, exp.ipopt)
    lagged_ref = plan_reference(system, plan, motor_lag=LAG)
    return system, plan, plan_reference(system, plan), lagged_ref, hybrid_lqr(system.with_motor_lag(LAG), lagged_ref)


def test_the_lagged_reference_is_the_lagged_plants_motion(sim1):
    """Its states end with the motor velocities, at rest at t = 0 and rising towards the plan's +2 rad/s (within
    1 % after five lags); it is the open loop's motion on a lagged plant, sample by sample."""
    system, plan, ref, lagged, _ = sim1
    assert lagged.x.shape == (ref.x.shape[0], system.nx + system.n) and np.array_equal(lagged.t, ref.t)
    omega = lagged.x[:, system.design_slice().start:system.design_slice().start + system.n]
    assert np.all(omega[0] == 0.0) and np.all(np.diff(omega[lagged.t < 0.1, 1]) > 0)
    assert omega[np.searchsorted(lagged.t, 5 * LAG), 1] == pytest.approx(2.0, rel=1e-2)
    tr = run(system, plan, ref, None, loop=Loop(disturbance=Disturbance(motor_lag=LAG)))
    for name in ("q1", "q2", "dq1", "dq2", "theta2"):  # at t_f, after the switch
        assert tr.final(name) == pytest.approx(lagged.x[-1, system.index(name)], abs=1e-6), name


def test_weights_of_the_plain_states_cover_the_motor_velocities(sim1):
    system, *_ = sim1
    lagged = system.with_motor_lag(LAG)
    Q, _, _ = LqrWeights(q=(1.0,) * system.nx).matrices(lagged)
    at = system.design_slice().start
    assert Q.shape == (lagged.nx, lagged.nx) and np.allclose(np.diag(Q)[at:at + system.n], 0.01)
    with pytest.raises(ValueError, match="lqr.q has 3 entries"):
        LqrWeights(q=(1.0,) * 3).matrices(lagged)


def test_no_feedback_through_an_input_held_at_its_bound(sim1):
    """Where the plan holds a motor at its bound, its gain row is zero (a correction could only slow it); with
    ``hold_bounds = False`` it is not."""
    system, _, ref, _, _ = sim1
    held = hybrid_lqr(system, ref)
    every = hybrid_lqr(system, ref, hold_bounds=False)
    at_bound = np.abs(np.abs(ref.u) - 2.0) < 1e-6
    assert at_bound.mean() > 0.5  # a maximum-speed plan: mostly bang-bang
    assert np.abs(held.gains[at_bound]).max() == 0.0
    assert np.abs(every.gains[at_bound]).max() > 1e-3
    np.testing.assert_array_equal(held.B, every.B)  # the model's linearisation is the same


@pytest.mark.parametrize("trigger", ["time", "state"])
def test_on_the_lagged_plant_the_lagged_design_is_the_open_loop(sim1, trigger):
    """Zero-perturbation identity on a plant whose motors lag: the LQR designed on that lag corrects nothing (the
    plant is on its reference), and its state trigger switches at the plan's instant."""
    system, plan, _, lagged_ref, lqr = sim1
    loop = Loop(disturbance=Disturbance(motor_lag=LAG))
    open_loop = run(system, plan, lagged_ref, None, loop=loop)
    closed = run(system, plan, lagged_ref, lqr, trigger=trigger, loop=loop)
    assert closed.final("v_tcp") == pytest.approx(open_loop.final("v_tcp"), rel=1e-4)  # the plan's goal: 0.1 %
    (tau,) = plan.switch_times
    assert closed.meta["switched_at"][0] == pytest.approx(tau, abs=lagged_ref.dt / 20 + 1e-9)


def test_the_state_trigger_of_an_unlagged_design_misfires_on_a_lagged_plant(sim1):
    """The guard of the plan's own deflection waits for a winding the lagged motor has not done by the switch: the
    switch comes late and the speed collapses (the shipped study's state-triggered LQR fell to 80 % of the bound);
    the guard of the lagged motion switches on time."""
    system, plan, ref, lagged_ref, lqr = sim1
    loop = Loop(disturbance=Disturbance(motor_lag=LAG))
    unlagged = run(system, plan, ref, hybrid_lqr(system, ref), trigger="state", loop=loop)
    lagged = run(system, plan, lagged_ref, lqr, trigger="state", loop=loop)
    (tau,) = plan.switch_times
    assert unlagged.meta["switched_at"][0] > tau + 2e-3
    assert lagged.final("v_tcp") > unlagged.final("v_tcp") + 0.1


def test_the_state_trigger_leads_like_the_clock(sim1):
    """With a ``lead``, the guard is the reference's deflection that much before the switch: it fires that early,
    as the time-triggered switch is commanded."""
    system, plan, ref, lagged_ref, lqr = sim1
    (tau,) = plan.switch_times
    j, value, _ = guard_of(system, plan, 0, lagged_ref, 0.0025)
    defl = lagged_ref.x[:, system.index(f"theta{j + 1}")] - lagged_ref.x[:, system.index(f"psi{j + 1}")]
    assert value == pytest.approx(np.interp(tau - 0.0025, lagged_ref.t, defl))
    tr = run(system, plan, lagged_ref, lqr, trigger="state",
             loop=Loop(disturbance=Disturbance(motor_lag=LAG), lead=0.0025))
    assert tr.meta["switched_at"][0] == pytest.approx(tau - 0.0025, abs=lagged_ref.dt / 20 + 1e-9)
