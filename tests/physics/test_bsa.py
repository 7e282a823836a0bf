"""Physics of the BSA double pendulum: eqs. (1)-(7) against invariants, in every clutch mode."""

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bistiff as b
from tests.helpers.physics import energy_rate, integrate

MODES = b.all_modes(2)
angle = st.floats(-math.pi, math.pi)
rate = st.floats(-8.0, 8.0)


@st.composite
def raw_states(draw):
    theta = [draw(st.floats(-1, 1)) for _ in range(2)]
    psi = [draw(st.floats(-1, 1)) for _ in range(2)]
    q = [draw(angle) for _ in range(2)]
    dxi = [draw(rate) for _ in range(4)]
    return np.array(theta + psi + q + dxi)


def consistent(bsa, mode, x):
    """A state that satisfies the mode's velocity constraint (the jump map's output)."""
    return np.asarray(bsa.flow(mode).g(x)[0]).ravel()


def C_of(mode):
    return mode.constraint_matrix()


def test_table_one_constraint_matrices():
    expected = {
        "DEC-DEC": [[1, 0, 0, 0], [0, 1, 0, 0]],
        "SEA-SEA": [[1, 0, -1, 0], [0, 1, 0, -1]],
        "DEC-SEA": [[1, 0, 0, 0], [0, 1, 0, -1]],
        "SEA-DEC": [[1, 0, -1, 0], [0, 1, 0, 0]],
    }
    assert {m.name for m in MODES} == set(expected)
    for name, C in expected.items():
        np.testing.assert_array_equal(b.Mode.parse(name).constraint_matrix(), C)
    assert len(b.all_modes(3)) == 8 and len(b.all_modes(4)) == 16


@pytest.mark.parametrize("mode", MODES, ids=str)
@given(x=raw_states())
def test_jump_map(bsa, mode, x):
    """Eq. (5): C dxi+ = 0; Pi (dxi+ - dxi-) in range(C^T); kinetic energy does not grow; idempotent."""
    g = bsa.flow(mode).g
    x_plus, Lam = (np.asarray(v).ravel() for v in g(x))
    C = C_of(mode)
    dxi_m, dxi_p = x[6:], x_plus[6:]
    np.testing.assert_allclose(C @ dxi_p, 0.0, atol=1e-12)
    np.testing.assert_array_equal(x_plus[:6], x[:6])  # positions and motor angles do not jump
    Pi = np.asarray(bsa.terms()(x)[0])
    momentum_change = Pi @ (dxi_p - dxi_m)
    np.testing.assert_allclose(momentum_change, C.T @ Lam, atol=1e-10)
    # momentum conserved in the free directions: any n in ker C sees no change
    null = np.linalg.svd(C)[2][C.shape[0]:]
    np.testing.assert_allclose(null @ momentum_change, 0.0, atol=1e-10)
    T = lambda v: 0.5 * v @ Pi @ v  # noqa: E731
    assert T(dxi_p) <= T(dxi_m) + 1e-12 * max(1.0, T(dxi_m))
    twice = np.asarray(g(x_plus)[0]).ravel()
    np.testing.assert_allclose(twice, x_plus, atol=1e-12)


@pytest.mark.parametrize("mode", MODES, ids=str)
@given(x=raw_states(), u=st.tuples(st.floats(-2, 2), st.floats(-2, 2)))
def test_power_balance_pointwise(bsa, mode, x, u):
    """dE/dt = sum_i K_i (theta_i - psi_i) u_i on the constraint manifold (constraint torques do no work)."""
    x = consistent(bsa, mode, x)
    f = bsa.flow(mode).f
    dE = float(energy_rate(bsa, f)(x, u))
    P = float(np.asarray(bsa.motor_power(x, u)).sum())
    K = np.array(bsa.params.stiffness)
    assert P == pytest.approx(float(np.sum(K * (x[:2] - x[2:4]) * np.array(u))), rel=1e-14, abs=1e-12)
    scale = 1.0 + abs(P) + float(np.abs(np.asarray(f(x, u))).max())
    assert abs(dE - P) <= 1e-9 * scale


@pytest.mark.parametrize("mode", MODES, ids=str)
@given(x=raw_states())
def test_flow_keeps_constraint(bsa, mode, x):
    """C ddxi = 0 pointwise, so C dxi = 0 is invariant along the flow (eq. 2 differentiated)."""
    x = consistent(bsa, mode, x)
    xdot = np.asarray(bsa.flow(mode).f(x, [0.7, -1.3])).ravel()
    Pi, bias = (np.asarray(v) for v in bsa.terms()(x))
    scale = np.abs(np.linalg.solve(Pi, bias)).max()  # size of the accelerations the constraint cancels
    np.testing.assert_allclose(C_of(mode) @ xdot[6:], 0.0, atol=1e-14 * max(1.0, scale))


@pytest.mark.parametrize("mode", MODES, ids=str)
def test_energy_conserved_unforced(bsa, mode):
    """u = 0 for 1 s in each mode: total energy constant to 1e-8 relative, constraint still satisfied."""
    rng = np.random.default_rng(7)
    for _ in range(2):
        x0 = consistent(bsa, mode, np.concatenate([rng.uniform(-0.5, 0.5, 6), rng.uniform(-3, 3, 4)]))
        _, xs = integrate(bsa.flow(mode).f, x0, [0.0, 0.0], 1.0)
        E = np.array([bsa.total_energy(x) for x in xs])
        assert np.abs(E - E[0]).max() <= 1e-8 * max(abs(E[0]), np.abs(np.asarray(bsa.energy(x0, [0, 0]))).sum())
        np.testing.assert_allclose(C_of(mode) @ xs[-1][6:], 0.0, atol=1e-9)


def test_constraint_torque_is_reported(bsa):
    """lam_p of eq. (3) closes eq. (1): Pi ddxi + eta + tau_k = C^T lam."""
    mode = b.Mode.parse("SEA-DEC")
    x = consistent(bsa, mode, np.array([0.3, -0.2, 0.1, 0.05, 0.4, -0.6, 1.0, 2.0, 1.5, -1.0]))
    u = [1.0, 2.0]
    fl = bsa.flow(mode)
    xdot = np.asarray(fl.f(x, u)).ravel()
    lam = np.asarray(fl.extra(x, u)).ravel()
    Pi, bias = (np.asarray(v) for v in bsa.terms()(x))
    np.testing.assert_allclose(Pi @ xdot[6:] + bias.ravel(), mode.constraint_matrix().T @ lam, atol=1e-10)


def test_spring_restores(bsa):
    """The sign question of eq. (1): with theta > psi the spring accelerates psi towards theta.

    Joint 1 coupled (SEA), no gravity effect at q = 0, at rest: the spring, the spring inertia and the link
    accelerate positively. With the printed sign, K (theta - psi) on the left, they would accelerate away.
    """
    x = np.zeros(10)
    x[0] = 0.1  # theta1 > psi1 = 0
    xdot = np.asarray(bsa.flow("SEA-DEC").f(x, [0.0, 0.0])).ravel()
    assert xdot[6] > 0 and xdot[8] > 0  # ddpsi1 > 0, ddq1 > 0
    assert xdot[6] == pytest.approx(xdot[8])
    # braked joint 2 with a wound spring: the brake holds, nothing moves
    x = np.zeros(10)
    x[1] = 0.2
    xdot = np.asarray(bsa.flow("SEA-DEC").f(x, [0.0, 0.0])).ravel()
    np.testing.assert_allclose(xdot[6:], 0.0, atol=1e-10)
    lam = np.asarray(bsa.flow("SEA-DEC").extra(x, [0.0, 0.0])).ravel()
    assert lam[1] == pytest.approx(-100.0 * 0.2)  # the brake reacts the spring torque K (theta2 - psi2)


@given(x=raw_states(), u=st.tuples(st.floats(-2, 2), st.floats(-2, 2)))
def test_power_books_against_independent_formulas(bsa, x, u):
    """Section II-D for the BSA, each term against its own formula (not against the others):
    P_in = K (theta - psi) dtheta (the motor's power), dE_s = d/dt [K (theta - psi)^2 / 2] = K (theta - psi)
    (dtheta - dpsi), and P_out = K (theta - psi) dpsi: the spring's output end moves with psi, so a braked
    spring (dpsi = 0) delivers nothing however fast the link swings."""
    x = np.asarray(x, float)
    theta, psi, dpsi = x[0:2], x[2:4], x[6:8]
    K = np.array(bsa.params.stiffness)
    P_out, dEs, P_in = (np.asarray(v).ravel() for v in bsa.spring_power(x, np.array(u)))
    tau = K * (theta - psi)
    np.testing.assert_allclose(P_in, tau * np.array(u), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dEs, tau * (np.array(u) - dpsi), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(P_out, tau * dpsi, rtol=1e-12, atol=1e-12)
    braked = x.copy()
    braked[6:8] = 0.0  # both springs braked, links still moving
    assert np.all(np.asarray(bsa.spring_power(braked, np.array(u))[0]).ravel() == 0.0)


def test_three_joint_constraint_and_contact_matrices_by_hand():
    """n = 3, written out (xi = [psi1, psi2, psi3, q1, q2, q3]): the mode rows (a matrix right for n <= 2
    and wrong for n = 3 fails here), and the friction model's gap matrix, rows [brake_i; coupling_i]."""
    np.testing.assert_array_equal(b.Mode.parse("SEA-DEC-SEA").constraint_matrix(), [
        [1, 0, 0, -1, 0, 0],
        [0, 1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, -1],
    ])
    np.testing.assert_array_equal(b.Mode.parse("DEC-SEA-SEA").constraint_matrix(), [
        [1, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, -1, 0],
        [0, 0, 1, 0, 0, -1],
    ])
    from bistiff.actuators.friction import FrictionModel

    chain = b.ChainParams(links=tuple(b.LinkParams(mass=1.0, length=0.3, inertia=0.01) for _ in range(3)))
    fm = FrictionModel(b.BsaSystem(chain, b.BsaParams(stiffness=(50.0,) * 3, spring_inertia=(1e-3,) * 3)))
    np.testing.assert_array_equal(fm.Gamma, [
        [1, 0, 0, 0, 0, 0],   # A: brake 1, g = dpsi1
        [1, 0, 0, -1, 0, 0],  # B: coupling 1, g = dpsi1 - dq1
        [0, 1, 0, 0, 0, 0],   # C
        [0, 1, 0, 0, -1, 0],  # D
        [0, 0, 1, 0, 0, 0],   # E
        [0, 0, 1, 0, 0, -1],  # F
    ])
    assert fm.names == ("A", "B", "C", "D", "E", "F")


@pytest.mark.parametrize("make, message", [
    (lambda: b.LinkParams(mass=0.0, length=0.3, inertia=0.01), "link.mass = 0: must be > 0 kg"),
    (lambda: b.LinkParams(mass=1.0, length=-0.3, inertia=0.01), "link.length = -0.3: must be > 0 m"),
    (lambda: b.LinkParams(mass=1.0, length=0.3, inertia=0.01, com=0.4), "link.com = 0.4: must be <= 0.3 m"),
    (lambda: b.BsaParams(stiffness=(0.0,), spring_inertia=(1e-3,)), "bsa.stiffness[0] = 0: must be > 0"),
    (lambda: b.BsaParams(stiffness=(1.0, 2.0), spring_inertia=(1e-3,)), "one per joint"),
    (lambda: b.VsaParams(stiffness_min=50.0, stiffness_max=40.0), "vsa.stiffness_max = 40: must be > 50"),
    (lambda: b.ClutchParams(torque_max=-1.0), "clutch.torque_max = -1: must be > 0 Nm"),
    (lambda: b.ChainParams(links=()), "at least one link"),
    (lambda: b.RigidParams(motor_velocity_max=0.0), "rigid.motor_velocity_max = 0: must be > 0 rad/s"),
    (lambda: b.SeaParams(stiffness=(0.0,)), "sea.stiffness[0] = 0: must be > 0 Nm/rad"),
    (lambda: b.SeaParams(stiffness=(2e7,)), "sea.stiffness[0] = 2e+07: must be <= 1e+07 Nm/rad"),
    (lambda: b.SeaParams(stiffness=(float("nan"),)), "sea.stiffness[0] = nan: must be finite"),
    (lambda: b.SeaParams(stiffness=(100.0,), motor_velocity_max=0.0), "sea.motor_velocity_max = 0: must be > 0 rad/s"),
    (lambda: b.SeaParams(stiffness=(100.0,), motor_velocity_max=2e4),
     "sea.motor_velocity_max = 20000: must be <= 10000 rad/s"),
])
def test_python_api_validates_on_construction(make, message):
    """The parameter objects check themselves (the experiment loader relies on them, not on a copy)."""
    with pytest.raises(ValueError, match=re.escape(message)):
        make()


def test_per_joint_values_are_stored_as_float_tuples():
    assert b.SeaParams(stiffness=[100, 50]).stiffness == (100.0, 50.0)
    assert b.BsaParams(stiffness=[100, 50], spring_inertia=[1e-3, 2e-3]).stiffness == (100.0, 50.0)


@pytest.mark.parametrize("name, note", [
    ("SEA\u2010DEC", "; character 4 is U+2010 (HYPHEN), not an ASCII letter or '-'"),  # a look-alike hyphen
    ("SEA-D\x07C", "; character 6 is U+0007 (a control character), not an ASCII letter or '-'"),
    ("\u00e9EA-DEC", "; character 1 is U+00E9 (LATIN SMALL LETTER E WITH ACUTE), not an ASCII letter or '-'"),
    ("SEA-XYZ", ""),  # plain ASCII: nothing to point at
])
def test_a_mode_name_with_an_odd_character_names_it(name, note):
    """The message names the first character that is not printable ASCII, by its position and Unicode name."""
    with pytest.raises(ValueError) as err:
        b.Mode.parse(name)
    assert str(err.value) == f"mode {name!r}: each joint must be DEC or SEA, e.g. 'SEA-DEC'{note}"
