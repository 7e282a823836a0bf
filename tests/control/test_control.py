"""Closed loop (issue 13, first part): the hybrid LQR's linearisation through a jump against finite
differences of the simulator, the saltation matrix against a guard-timed finite difference, the
controllers' zero-perturbation identity, and what feedback buys against an initial offset."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bistiff.control.closed_loop import Disturbance, Loop, guard_of, lead_of, run
from bistiff.control.lqr import controllable_directions, hybrid_lqr, jump_matrix, plan_reference
from bistiff.experiments.config import shipped
from bistiff.ocp import solve
from bistiff.simulate import simulate
from bistiff.simulate.inputs import Controls, Schedule


@pytest.fixture(scope="module")
def sim1():
    exp = shipped("sim1", intervals=(20, 10))
    system = exp.system()
    plan = solve(exp.problem(), exp.method, exp.ipopt)
    ref = plan_reference(system, plan)
    return system, plan, ref, hybrid_lqr(system, ref)


def _step(system, x, u, a, b, entries):
    """The simulator's state at b from x at a under a constant input, switching as ``entries`` say."""
    tr = simulate(system, x, Controls.constant(u, b, a), Schedule(tuple(entries)), rtol=1e-12, atol=1e-12)
    return np.array([tr.final(n) for n in system.state_names])


def test_linearisation_through_the_switch_matches_the_simulator(sim1):
    """A_k, B_k of the sample interval holding the switch (pre piece, jump, post piece) against central
    differences of the event-driven simulator over that interval (a different integrator and code path)."""
    system, plan, ref, lqr = sim1
    (tau, new), = ref.switches
    k = int(np.searchsorted(ref.t, tau)) - 1
    a, b = ref.t[k], ref.t[k + 1]
    assert a < tau < b
    old = ref.mode[k]
    x, u = ref.x[k], ref.u[k]
    h = 1e-6
    A = np.zeros((system.nx, system.nx))
    for j in range(system.nx):
        e = np.zeros(system.nx)
        e[j] = h
        A[:, j] = (_step(system, x + e, u, a, b, [(a, old), (tau, new)])
                   - _step(system, x - e, u, a, b, [(a, old), (tau, new)])) / (2 * h)
    Bfd = np.zeros((system.nx, system.nu))
    for j in range(system.nu):
        e = np.zeros(system.nu)
        e[j] = h
        Bfd[:, j] = (_step(system, x, u + e, a, b, [(a, old), (tau, new)])
                     - _step(system, x, u - e, a, b, [(a, old), (tau, new)])) / (2 * h)
    scale = max(1.0, np.abs(A).max())
    np.testing.assert_allclose(lqr.A[k], A, atol=1e-6 * scale)
    np.testing.assert_allclose(lqr.B[k], Bfd, atol=1e-6 * max(1.0, np.abs(Bfd).max()))
    # and an interval without a switch
    np.testing.assert_allclose(lqr.A[k - 5][:, :], _fd_plain(system, ref, k - 5, h), atol=1e-6 * scale)


def _fd_plain(system, ref, k, h):
    a, b = ref.t[k], ref.t[k + 1]
    out = np.zeros((system.nx, system.nx))
    for j in range(system.nx):
        e = np.zeros(system.nx)
        e[j] = h
        out[:, j] = (_step(system, ref.x[k] + e, ref.u[k], a, b, [(a, ref.mode[k])])
                     - _step(system, ref.x[k] - e, ref.u[k], a, b, [(a, ref.mode[k])])) / (2 * h)
    return out


def test_saltation_matrix_matches_a_guard_timed_difference(sim1):
    """With the switch made when the released spring's deflection reaches its planned value, a perturbed
    state switches earlier or later; the saltation matrix predicts the state just after the switch to first
    order. Finite difference: integrate the pre-switch mode to the guard's crossing (root-found), jump, and
    compare at a common time after it."""
    system, plan, ref, lqr = sim1
    (tau, new), = ref.switches
    old = plan.stages[0].mode
    j, planned, sign = guard_of(system, plan, 0)
    th, ps = system.index(f"theta{j + 1}"), system.index(f"psi{j + 1}")
    grad = np.zeros(system.nx)
    grad[th], grad[ps] = 1.0, -1.0
    u = plan.stages[0].U[:, -1]
    x_minus = plan.stages[0].X[:, -1]
    t0, t1 = tau - 2e-3, tau + 2e-3  # around the switch, the input held at the pre-switch value
    # a state 2 ms before the switch on the pre-switch flow (reverse-time integration of f(x, u))
    from scipy.integrate import solve_ivp

    f = system.flow(old).f
    back = solve_ivp(lambda t, x: -np.asarray(f(x, u)).ravel(), (0, 2e-3), x_minus, rtol=1e-12, atol=1e-12)
    x0 = back.y[:, -1]

    def through(x_start):
        g = lambda t, x: sign * ((x[th] - x[ps]) - planned)  # noqa: E731
        g.terminal, g.direction = True, 1
        pre = solve_ivp(lambda t, x: np.asarray(f(x, u)).ravel(), (t0, t1), x_start, events=g, rtol=1e-12,
                        atol=1e-12)
        t_s, x_s = pre.t_events[0][0], pre.y_events[0][0]
        x_p = np.asarray(system.flow(new).g(x_s)[0]).ravel()
        post = solve_ivp(lambda t, x: np.asarray(system.flow(new).f(x, u)).ravel(), (t_s, t1), x_p, rtol=1e-12,
                         atol=1e-12)
        return post.y[:, -1], t_s

    x_end, t_s = through(x0)
    assert t_s == pytest.approx(tau, abs=1e-9)
    Xi = jump_matrix(system, new, x_minus, u, old, guard=grad)
    # the deviation map over [t0, t1]: post flow, saltation, pre flow (each from the linearised flows)
    from bistiff.control.lqr import discrete_map

    _, A_pre, _ = (np.asarray(v) for v in discrete_map(system, old)(x0, u, tau - t0))
    x_plus = np.asarray(system.flow(new).g(x_minus)[0]).ravel()
    _, A_post, _ = (np.asarray(v) for v in discrete_map(system, new)(x_plus, u, t1 - tau))
    predicted = A_post @ Xi @ A_pre
    h = 1e-6
    for jj in (system.index("theta2"), system.index("q1"), system.index("dq2")):
        e = np.zeros(system.nx)
        e[jj] = h
        fd = (through(x0 + e)[0] - through(x0 - e)[0]) / (2 * h)
        np.testing.assert_allclose(predicted[:, jj], fd, atol=2e-5 * max(1.0, np.abs(fd).max()))
    # the plain jump Jacobian (time-triggered) is not the saltation: the guard moves the switch
    G = jump_matrix(system, new, x_minus, u, old)
    assert np.abs(Xi - G).max() > 1e-3


@pytest.mark.parametrize("trigger", ["time", "state"])
@pytest.mark.parametrize("feedback", [False, True])
def test_no_perturbation_reproduces_the_plan(sim1, trigger, feedback):
    """Every controller, unperturbed, reproduces the plan's speed (goal: 0.1 %)."""
    system, plan, ref, lqr = sim1
    tr = run(system, plan, ref, lqr if feedback else None, trigger=trigger)
    assert tr.final("v_tcp") == pytest.approx(plan.v_tcp, rel=1e-4)
    (tau,) = plan.switch_times
    assert tr.meta["switched_at"][0] == pytest.approx(tau, abs=ref.dt / 20 + 1e-9)


def test_feedback_corrects_an_initial_offset(sim1):
    """An initial motor-angle offset: the LQR's final state is closer to the plan's than the open loop's (an LQR
    that may use every input: ``hold_bounds = False``)."""
    system, plan, ref, _ = sim1
    lqr = hybrid_lqr(system, ref, hold_bounds=False)
    offset = np.zeros(system.nx)
    offset[system.index("theta2")] = 0.05
    d = Disturbance(x0_offset=tuple(offset))
    names = system.state_names

    def error(tr):
        return np.linalg.norm([tr.final(n) - ref.x[-1, i] for i, n in enumerate(names) if not n.startswith("d")])

    open_loop = run(system, plan, ref, None, loop=Loop(disturbance=d))
    closed = run(system, plan, ref, lqr, loop=Loop(disturbance=d))
    assert error(closed) < 0.5 * error(open_loop)


def test_seeded_noise_is_reproducible(sim1):
    system, plan, ref, lqr = sim1
    a = run(system, plan, ref, lqr, loop=Loop(disturbance=Disturbance(noise=1e-3, seed=7)))
    b = run(system, plan, ref, lqr, loop=Loop(disturbance=Disturbance(noise=1e-3, seed=7)))
    c = run(system, plan, ref, lqr, loop=Loop(disturbance=Disturbance(noise=1e-3, seed=8)))
    assert a.final("v_tcp") == b.final("v_tcp") != c.final("v_tcp")


def test_braked_links_are_not_fully_controllable(sim1):
    """In SEA-DEC joint 2's spring output is braked and its link swings freely: the motors reach fewer
    directions than there are states, and fewer still in DEC-SEA, where joint 1's spring is braked."""
    system, plan, ref, lqr = sim1
    ranks = {r["mode"]: r["rank"] for r in controllable_directions(lqr)}
    assert set(ranks) == {"SEA-DEC", "DEC-SEA"}
    assert all(r < system.nx for r in ranks.values())


def test_unknown_trigger_refused(sim1):
    system, plan, ref, lqr = sim1
    with pytest.raises(ValueError, match="trigger = 'clock': must be one of time, state"):
        run(system, plan, ref, lqr, trigger="clock")


# the controllers on friction clutches (Simulation 3's: 30 Nm, 20 ms ramps, commands 10 ms early)
def _friction_clutch(torque_max=30.0):
    from bistiff.params import ClutchParams

    return ClutchParams(torque_max=torque_max, t_separate=0.02, t_connect=0.02)


def test_friction_feedback_hook_equals_the_plain_simulator(sim1):
    """A feedback that holds the controls' own values (and once hands back the same commands) gives the
    friction simulator's plain result: the hook changes nothing by itself."""
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    system, plan, _, _ = sim1
    fm = FrictionModel(system)
    controls = plan.controls()
    commands = ClutchCommands.from_schedule(plan.schedule(), _friction_clutch(), advance=0.01)
    plain = simulate_friction(fm, plan.x0, controls, commands)
    calls = []

    def feedback(t, x, stick_set):
        calls.append(t)
        return controls(t + 1e-12), (commands if len(calls) == 5 else None)

    hooked = simulate_friction(fm, plan.x0, controls, commands, feedback=feedback)
    assert len(calls) >= controls.times.size - 1  # every grid time (the hook runs at each)
    for name in ("v_tcp", "theta1", "q2", "dq2", "W_friction"):
        assert hooked.final(name) == pytest.approx(plain.final(name), rel=1e-8, abs=1e-10)


@pytest.mark.parametrize("trigger", ["time", "state"])
def test_controllers_on_friction_clutches_unperturbed(sim1, trigger):
    """Unperturbed, the LQR on friction clutches stays within 0.1 % of the plan's open loop there, and a
    state-triggered command is given when the plan's state says (within 0.01 ms of the clock's time)."""
    from bistiff.control.closed_loop import run_friction

    system, plan, ref, lqr = sim1
    clutch = _friction_clutch()
    ol = run_friction(system, plan, ref, None, clutch, loop=Loop(advance=0.01))
    tr = run_friction(system, plan, ref, lqr, clutch, trigger=trigger, loop=Loop(advance=0.01))
    assert tr.final("v_tcp") == pytest.approx(ol.final("v_tcp"), rel=1e-3)
    (tau, _), = ref.switches
    assert ol.meta["switched_at"] == [pytest.approx(tau - 0.01)]  # the command instants: 10 ms early
    assert tr.meta["switched_at"][0] == pytest.approx(tau - 0.01, abs=1e-5)
    assert ol.final("v_tcp") < 0.9 * plan.v_tcp  # friction clutches cost speed (Simulation 3)
    # a lead commands the ramps that much earlier still; a negative jitter then acts at that command
    for lqr_on in (False, True):
        led = run_friction(system, plan, ref, lqr if lqr_on else None, clutch,
                           loop=Loop(advance=0.01, lead=0.002, disturbance=Disturbance(clutch_jitter=(-0.004,))))
        assert led.meta["switched_at"] == [pytest.approx(tau - 0.012, abs=1e-9)]


def test_state_trigger_falls_back_to_the_clock_when_a_slipping_brake_stalls_its_spring(sim1):
    """A 20 Nm brake cannot hold the planned deflection: the guard is never reached. Once the deflection
    stops growing (the brake slips) the state trigger commands at the plan's instant, as the clock does,
    not 20 ms later when its window closes (which costs a third of the speed)."""
    from bistiff.control.closed_loop import run_friction

    system, plan, ref, _ = sim1
    clutch = _friction_clutch(20.0)
    (tau, _), = ref.switches
    tr = run_friction(system, plan, ref, None, clutch, trigger="state", loop=Loop(advance=0.01))
    clock = run_friction(system, plan, ref, None, clutch, loop=Loop(advance=0.01))
    slips = [e.t for e in tr.events if e.kind == "slip" and e.t < tau - 0.01]
    assert slips, "the weak brake slips before the command"
    assert tr.meta["switched_at"] == [pytest.approx(tau - 0.01, abs=1e-9)]
    assert tr.final("v_tcp") == pytest.approx(clock.final("v_tcp"), rel=1e-6)
    window = run_friction(system, plan, ref, None, clutch,
                          loop=Loop(advance=0.01, disturbance=Disturbance(clutch_latency=0.02)))
    assert tr.final("v_tcp") > 1.3 * window.final("v_tcp")


@pytest.mark.parametrize("lqr_on", [False, True])
def test_motor_lag_is_an_exact_first_order_lag(sim1, lqr_on):
    """Motor 1's command drops from +2 rad/s to 0 at the switch; with a 10 ms lag its velocity decays as
    2 exp(-(t - tau) / 10 ms), at every output sample (not a staircase at the samples). (The motor settled at
    its first command, ``motor_start = "settled"``: before the drop it runs at the command.)"""
    system, plan, ref, lqr = sim1
    (tau, _), = ref.switches
    k = int(np.argmax(plan.controls().values[:, 0] < 1.0))  # the first interval whose command is 0
    t_drop = plan.controls().times[k]
    tr = run(system, plan, ref, lqr if lqr_on else None,
             loop=Loop(disturbance=Disturbance(motor_lag=0.01, motor_start="settled"), samples=4))
    after = (tr.t > t_drop + 1e-9) & (tr.t < t_drop + 0.03)
    assert after.sum() > 20
    want = 2.0 * np.exp(-(tr.t[after] - t_drop) / 0.01)
    if lqr_on:  # the correction is added to the command: compare where motor 1 is decoupled (its gain is 0)
        assert np.abs(tr["dtheta1"][after] - want).max() < 0.05
    else:
        np.testing.assert_allclose(tr["dtheta1"][after], want, atol=1e-9)
    before = tr.t < t_drop - 1e-9
    # before it, settled at the command (the plan's is 2 - 2.5e-7 on its last interval: lagged, within 1e-6)
    assert np.abs(tr["dtheta1"][before][tr.t[before] > 0.05] - 2.0).max() < 1e-6


@pytest.mark.parametrize("lqr_on", [False, True])
def test_a_lagged_motor_starts_from_rest(sim1, lqr_on):
    """By default the motor is part of the plant at rest: at t = 0 it turns at 0, not at its first command, and
    rises as 2 (1 - exp(-t / 10 ms)) towards the plan's +2 rad/s (issue 28: started settled, a 10 ms lag cost
    nothing). The lag then costs speed: the rest start is slower than the settled one."""
    system, plan, ref, lqr = sim1
    gains = lqr if lqr_on else None
    rest = run(system, plan, ref, gains, loop=Loop(disturbance=Disturbance(motor_lag=0.01), samples=4))
    settled = run(system, plan, ref, gains,
                  loop=Loop(disturbance=Disturbance(motor_lag=0.01, motor_start="settled"), samples=4))
    assert abs(rest["dtheta1"][0]) < 1e-12 and abs(rest["dtheta2"][0]) < 1e-12
    early = rest.t < 0.03
    want = 2.0 * (1.0 - np.exp(-rest.t[early] / 0.01))
    np.testing.assert_allclose(rest["dtheta2"][early], want, atol=1e-6 if not lqr_on else 0.05)
    assert rest.final("v_tcp") < settled.final("v_tcp") - 1e-3


def test_the_lqr_table_of_the_docs_is_what_the_code_gives(tmp_path):
    """Issue 28, item 5: docs/control.md's table of Simulation 1 under each controller (benchmarks/studies/lqr.py),
    stale once the motor lag started from rest, against a fresh computation, number by number."""
    import json

    from benchmarks.studies import lqr as lqr_study

    from tests.helpers.docs import drift

    fresh = tmp_path / "lqr.json"
    fresh.write_text(json.dumps(lqr_study.rows()))
    count, moved = drift("docs/control.md", "build/lqr/lqr.json", fresh)
    assert not moved, moved
    assert count >= 10


@pytest.mark.parametrize("feedback", [False, True])
def test_a_clutch_never_acts_before_its_command(sim1, feedback):
    """A negative jitter beyond the latency acts at the command instant (it used to switch a scheduled plan
    early), a positive one that much after it; a ``lead`` commands the switch that much before the plan's."""
    system, plan, ref, lqr = sim1
    (tau,) = plan.switch_times
    gains = lqr if feedback else None
    for jitter, lead, at in ((-0.003, 0.0, tau), (0.004, 0.0, tau + 0.004), (0.004, 0.002, tau + 0.002),
                             (-0.003, 0.002, tau - 0.002)):
        tr = run(system, plan, ref, gains, loop=Loop(disturbance=Disturbance(clutch_jitter=(jitter,)), lead=lead))
        assert tr.meta["switched_at"] == [pytest.approx(at, abs=1e-9)], (jitter, lead)
    with pytest.raises(ValueError, match="lead"):
        run(system, plan, ref, None, loop=Loop(lead=-0.001))


@given(latency=st.floats(0.0, 0.05), jitter=st.floats(0.0, 0.05))
def test_the_lead_centres_the_lateness(latency, jitter):
    """``lead_of``: commanded that early, a clutch acting within [max(0, L - J), L + J] of its command acts within
    half that range of the planned instant, on either side (the least worst-case timing error)."""
    lo, hi = max(0.0, latency - jitter), latency + jitter
    lead = lead_of(latency, jitter)
    assert lo - lead == pytest.approx(-(hi - lead), abs=1e-15)
    assert max(abs(lo - lead), abs(hi - lead)) == pytest.approx((hi - lo) / 2, abs=1e-15)
    d = Disturbance(clutch_latency=latency, clutch_jitter=(-jitter, jitter))
    assert (d.late(0), d.late(1), d.late(2)) == (pytest.approx(lo), pytest.approx(hi), pytest.approx(latency))
