"""The motor lag as a state (``motor_lag``): the same motion as the exact lag of ``Controls(lag=...)``.

A system with ``motor_lag`` tau carries the motor velocities omega as states (d omega / dt = (u - omega) / tau);
the simulators' lag relaxes the input exactly between commands. Simulated from rest under the same commands
the two must give the same trajectory, every jump included, and the power balance must hold with omega as the
motor's velocity.
"""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.sea import SeaSystem
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

TAU = 0.01
PLAIN = BsaSystem(b.paper_chain(), b.paper_bsa())
LAGGED = PLAIN.with_motor_lag(TAU)


def _commands(seed: int, n: int, intervals: int = 12, t_f: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return np.linspace(0.0, t_f, intervals + 1), rng.uniform(-2.0, 2.0, (intervals, n))


def _both(plain, lagged, times, cmd, schedule=None):
    """(x of the plain system under Controls(lag), x of the lagged one without its omega) at the same samples."""
    a = simulate(plain, plain.rest_state(), Controls(times, cmd, lag=TAU), schedule, samples_per_interval=4,
                 rtol=1e-11, atol=1e-12)
    c = simulate(lagged, lagged.rest_state(), Controls(times, cmd), schedule, samples_per_interval=4,
                 rtol=1e-11, atol=1e-12)
    np.testing.assert_array_equal(a.t, c.t)  # the same grid (the jumps' instants sampled on both sides)
    xa = np.array([a[name] for name in plain.state_names]).T
    return xa, np.array([c[name] for name in plain.state_names]).T, c


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_lagged_bsa_equals_the_exact_lag_across_switches(seed):
    plain, lagged = PLAIN, LAGGED
    assert lagged.nx == plain.nx + plain.n and lagged.state_names[10:12] == ("omega1", "omega2")
    times, cmd = _commands(seed, 2)
    schedule = Schedule(((0.0, "DEC-DEC"), (0.13, "SEA-DEC"), (0.21, "SEA-SEA")))
    xa, xc, tr = _both(plain, lagged, times, cmd, schedule)
    assert np.max(np.abs(xa - xc)) < 1e-6
    omega = np.array([tr[name] for name in lagged.lag_names()])
    assert np.all(np.abs(omega) <= 2.0 + 1e-12) and np.allclose(omega[:, 0], 0.0)


def test_lagged_sea_equals_the_exact_lag():
    plain = SeaSystem(b.paper_chain(), b.paper_sea())
    lagged = plain.with_motor_lag(TAU)
    times, cmd = _commands(3, 2)
    xa, xc, _ = _both(plain, lagged, times, cmd)
    assert np.max(np.abs(xa - xc)) < 1e-6


@settings(max_examples=20, deadline=None)
@given(x=st.lists(st.floats(-1.5, 1.5), min_size=12, max_size=12), u=st.lists(st.floats(-2, 2), min_size=2,
                                                                              max_size=2))
def test_power_balance_with_the_lag_state(x, u):
    """dE/dt along the flow = the motors' power, the motor turning at omega (the state), not at its command."""
    sys = LAGGED
    xs = ca.SX.sym("x", sys.nx)
    dE = ca.Function("dE", [xs], [ca.jacobian(ca.sum1(sys.energy(xs, ca.DM.zeros(2))), xs)])

    def power(x0, u):
        return float(np.asarray(sys.motor_power(x0, u)).sum())

    for mode in ("SEA-SEA", "DEC-SEA"):
        f = sys.flow(mode)
        x0 = np.asarray(f.g(np.array(x))[0]).ravel()
        xdot = np.asarray(f.f(x0, u)).ravel()
        rate = float(np.asarray(dE(x0)).ravel() @ xdot)
        assert rate == pytest.approx(power(x0, u), abs=1e-9)
        assert power(x0, u) == pytest.approx(power(x0, np.asarray(u) + 1.0), abs=1e-12)  # the command does not enter


def test_with_motor_velocity_inserts_before_the_design_states():
    design = b.DesignSpace(stiffness=(10.0, 1000.0))
    sys = BsaSystem(b.paper_chain(), b.paper_bsa(), design, motor_lag=TAU)
    plain = BsaSystem(b.paper_chain(), b.paper_bsa(), design)
    x = plain.rest_state() + 0.1
    lifted = sys.with_motor_velocity(x, [0.5, -0.5])
    assert sys.state_names[sys.lag_slice()] == ("omega1", "omega2")
    assert sys.state_names[sys.design_slice()] == plain.state_names[plain.design_slice()]
    np.testing.assert_array_equal(lifted[sys.lag_slice()], [0.5, -0.5])
    np.testing.assert_array_equal(np.delete(lifted, range(10, 12)), x)
    assert sys.describe()["motor_lag"] == TAU and "motor_lag" not in plain.describe()
    with pytest.raises(ValueError, match="a state of 12 values and 2 motor velocities, not 14 and 2"):
        sys.with_motor_velocity(lifted, [0.0, 0.0])  # already has its motor velocities
    np.testing.assert_array_equal(plain.with_motor_velocity(x, [9.0, 9.0]), x)  # no lag: the state as it is
    np.testing.assert_array_equal(sys.without_motor_velocity(lifted), x)  # its inverse
    np.testing.assert_array_equal(plain.without_motor_velocity(x), x)


@given(seed=st.integers(0, 10_000))
@settings(max_examples=10, deadline=None)
def test_a_plan_without_its_motor_velocities_is_the_plan_it_was_lifted_from(seed):
    """``OcpResult.without_motor_velocity`` undoes ``with_motor_velocity`` (states, collocation values, start, the
    commands); its controls are built once per result and a changed result builds its own."""
    from dataclasses import replace

    from bistiff.ocp.result import OcpResult, StageSolution

    rng = np.random.default_rng(seed)
    stages, t = [], 0.0
    for mode, N in (("SEA-DEC", 3), ("DEC-SEA", 2)):
        T = float(rng.uniform(0.05, 0.1))
        stages.append(StageSolution(mode=b.Mode.parse(mode, 2), t_start=t, duration=T,
                                    X=rng.normal(size=(PLAIN.nx, N + 1)), Xc=rng.normal(size=(PLAIN.nx, 3 * N)),
                                    U=rng.uniform(-2, 2, (2, N)), _tau=np.array([0.15, 0.5, 0.85])))
        t += T
    plan = OcpResult(status="Solve_Succeeded", success=True, iterations=0, solve_seconds=0.0, objective=0.0,
                     v_tcp=1.0, effort=0.0, x0=rng.normal(size=PLAIN.nx), stages=tuple(stages),
                     state_names=PLAIN.state_names, input_names=("u1", "u2"), tau=np.array([0.15, 0.5, 0.85]))
    lifted = plan.with_motor_velocity(LAGGED, rng.normal(size=2))
    back = lifted.without_motor_velocity(LAGGED)
    np.testing.assert_array_equal(back.x0, plan.x0)
    assert lifted.state_names == LAGGED.state_names and back.state_names == plan.state_names
    for a, c in zip(back.stages, plan.stages, strict=True):
        np.testing.assert_array_equal(a.X, c.X)
        np.testing.assert_array_equal(a.Xc, c.Xc)
        np.testing.assert_array_equal(a.U, c.U)
    assert plan.without_motor_velocity(PLAIN) is plan  # no lag state: the plan as it is
    assert lifted.controls() is lifted.controls()  # built once
    faster = replace(lifted, stages=tuple(replace(s, U=2 * s.U) for s in lifted.stages))
    np.testing.assert_array_equal(faster.controls().values, 2 * lifted.controls().values)


@pytest.mark.parametrize("bad", [-0.1, 2.0, float("nan"), True, "0.01"])
def test_motor_lag_refused(bad):
    with pytest.raises(ValueError, match="motor_lag"):
        BsaSystem(b.paper_chain(), b.paper_bsa(), motor_lag=bad)


def test_systems_without_a_lag_state_refuse_it():
    with pytest.raises(ValueError, match="no motor-lag state"):
        b.VsaSystem(b.paper_chain(), b.paper_vsa()).with_motor_lag(TAU)


def test_friction_model_refuses_the_lag_state():
    from bistiff.actuators.friction import FrictionModel

    with pytest.raises(ValueError, match="Controls\\(lag"):
        FrictionModel(BsaSystem(b.paper_chain(), b.paper_bsa(), motor_lag=TAU))
