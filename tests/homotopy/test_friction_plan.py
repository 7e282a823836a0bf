"""The friction-plan formulation's pieces: phases from clutch commands, commanded control rows."""

import numpy as np
import pytest

import bistiff as b
from bistiff.homotopy.friction_plan import commanded_rows
from bistiff.homotopy.smooth_friction import SmoothFriction, phases_of
from bistiff.hybrid.modes import Mode
from bistiff.params import ClutchParams
from bistiff.simulate.inputs import Controls, Schedule


def test_phases_follow_the_judges_ramps():
    """One switch at 0.15 s with 20 ms ramps: hold, ramp (pinned, capacities from the commands), hold."""
    sched = Schedule.of((0.0, "SEA-DEC"), (0.15, "DEC-SEA"))
    phases, durations = phases_of(sched, ClutchParams(), 0.2)
    assert [p.ramp is not None for p in phases] == [False, True, False]
    assert durations == pytest.approx((0.15, 0.02, 0.03))
    # clutches A, B, C, D: SEA-DEC holds B and C; DEC-SEA holds A and D
    assert phases[0].M_start == (0.0, 30.0, 30.0, 0.0) == phases[0].M_end
    assert phases[1].M_start == (0.0, 30.0, 30.0, 0.0) and phases[1].M_end == (30.0, 0.0, 0.0, 30.0)
    assert [p.commanded.name for p in phases] == ["SEA-DEC", "DEC-SEA", "DEC-SEA"]
    after = phases_of(sched, ClutchParams(engage="after_release"), 0.2)[0]  # release, then engage
    assert [p.ramp for p in after] == [None, pytest.approx(0.02), pytest.approx(0.02), None]


def test_phases_refuse_what_the_formulation_cannot_hold():
    with pytest.raises(ValueError, match="after t_f"):
        phases_of(Schedule.of((0.0, "SEA-DEC"), (0.19, "DEC-SEA")), ClutchParams(), 0.2)
    with pytest.raises(ValueError, match="overlap"):
        phases_of(Schedule.of((0.0, "SEA-DEC"), (0.1, "DEC-SEA"), (0.11, "DEC-DEC")), ClutchParams(), 0.2)


def test_commanded_rows_split_the_interval_holding_a_command():
    c = Controls(np.array([0.0, 0.1, 0.2]), np.array([[1.0, 2.0], [-1.0, 0.5]]))
    rows = commanded_rows(c, Schedule.of((0.0, "SEA-DEC"), (0.14, "DEC-SEA")))
    assert [(r["t_start"], r["t_end"], r["mode"], r["u1"]) for r in rows] == [
        (0.0, 0.1, "SEA-DEC", 1.0), (0.1, 0.14, "SEA-DEC", -1.0), (0.14, 0.2, "DEC-SEA", -1.0)]


def test_smooth_friction_tends_to_coulomb():
    """A slipping clutch (|g| >> eps) transmits M; the smooth torque is -M tanh(g / eps) exactly."""
    phases, _ = phases_of(Schedule.of((0.0, "SEA-DEC"), (0.15, "DEC-SEA")), ClutchParams(), 0.2)
    sf = SmoothFriction(b.BsaSystem(b.paper_chain(), b.paper_bsa()), eps=1e-3, phases=phases)
    assert sf.modes == phases
    x = np.zeros(11)
    x[6], x[8] = 0.5, -0.2  # dpsi1 = 0.5, dq1 = -0.2: brake A slips at +0.5, coupling B at +0.7
    zeta = np.asarray(sf.flow(phases[0]).extra(x, [0.0, 0.0], sf.eps)).ravel()
    np.testing.assert_allclose(zeta, [-0.0, -30.0, -0.0, 0.0], atol=1e-12)
    # at another width the same flows, with that width: -M tanh(g / eps) at g = 0.5, 0.7 rad/s
    wide = sf.at(0.5)
    assert wide.flow(phases[0]) is sf.flow(phases[0]) and wide.eps == 0.5 and sf.eps == 1e-3
    np.testing.assert_allclose(np.asarray(wide.flow(phases[0]).extra(x, [0.0, 0.0], wide.eps)).ravel(),
                               [-0.0, -30.0 * np.tanh(0.7 / 0.5), -0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="eps = -1"):
        sf.at(-1.0)
    with pytest.raises(ValueError, match="eps = 0"):
        SmoothFriction(sf.bsa, eps=0.0, phases=phases)
    with pytest.raises(ValueError, match="not a phase of this SmoothFriction"):
        sf.flow(Mode.parse("SEA-DEC"))


def test_short_ramps_approach_the_capacity_aware_ideal_optimum():
    """The bound: clutches that ramp in 2 ms are nearly ideal clutches of the same capacity, so the plan
    optimised through the frictional model must come within 1 % of the capacity-aware ideal optimum
    (2.8134 m/s at 30 Nm) and not beat it by more than the discretisation; the event-driven simulator
    confirms it within 1 %. Measured: 2.8064 planned, 2.8082 judged (99.8 %)."""
    from dataclasses import replace

    from bistiff.experiments.config import shipped
    from bistiff.homotopy.friction_plan import plan_on_friction
    from bistiff.ocp import solve
    from bistiff.ocp.problem import Limits

    exp = shipped("sim3")
    clutch = replace(exp.friction().clutch, torque_max=30.0, t_separate=0.002, t_connect=0.002)
    cap = solve(exp.problem().with_(limits=Limits(brake_torque=30.0, coupling_torque=30.0)), exp.method, exp.ipopt)
    sched = cap.schedule()
    cmd = Schedule(((0.0, sched.modes[0]), (sched.times[1] - 0.002, sched.modes[1])))
    plan = plan_on_friction(exp.bsa_system(), clutch, cmd, cap.controls(), 0.2)
    assert plan.result.success and plan.eps == 0.01
    assert plan.v_tcp_friction == pytest.approx(plan.v_tcp_planned, rel=0.01)  # achieved 6.6e-4
    assert 0.99 * cap.v_tcp <= plan.v_tcp_friction <= 1.001 * cap.v_tcp
    assert plan.max_clutch_torque <= 30.0 * (1 + 1e-12)


def test_simulation_3s_friction_plan_is_stable_to_its_start():
    """Simulation 3's 30 Nm plan, made for capacities ``CAPACITY_MARGIN`` below the clutch's and judged on the
    clutch itself, every converged step judged in the history: a start perturbed by 1e-7 (relative, the size of
    round-off that moved the plan between machines) gives the same judged speed within 1e-4 (without the margin
    the judge gave 2.74819 and 2.75462 m/s for plans planned alike to five digits)."""
    from dataclasses import replace

    from bistiff.experiments.config import shipped
    from bistiff.homotopy.friction_plan import CAPACITY_MARGIN, plan_on_friction
    from bistiff.ocp import solve
    from bistiff.ocp.problem import Limits
    from bistiff.paper.sim3 import advanced

    exp = shipped("sim3")
    fr = exp.friction()
    clutch = replace(fr.clutch, torque_max=30.0)
    cap = solve(exp.problem().with_(limits=Limits.of_clutch(clutch)), exp.method, exp.ipopt)
    plans = []
    for scale in (0.0, 1e-7):
        c = cap.controls()
        start = Controls(c.times, c.values * (1 + scale * np.random.default_rng(5).standard_normal(c.values.shape)))
        plans.append(plan_on_friction(exp.bsa_system(), clutch, advanced(cap.schedule(), fr.advance), start, 0.2))
    plan = plans[0]
    converged = [h for h in plan.history if h["status"] == "Solve_Succeeded"]
    assert len(converged) >= 2 and all(h["v_tcp_friction"] is not None for h in converged)
    assert plan.eps == converged[-1]["eps"] and plan.v_tcp_friction == converged[-1]["v_tcp_friction"]
    assert plan.clutch == clutch and plan.max_clutch_torque <= 30.0 * (1 - CAPACITY_MARGIN) * (1 + 1e-9)
    assert plans[1].v_tcp_friction == pytest.approx(plan.v_tcp_friction, abs=1e-4)
