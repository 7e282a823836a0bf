"""The frictional clutch model (Section II-E) against independent facts: numpy's saddle-point solutions of
eqs. (11)-(13) and of the sticking projection, Coulomb's dissipation sum M_j |g_j| and the names' contract."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.actuators.friction import FrictionModel
from bistiff.hybrid.modes import clutch_names
from tests.helpers.physics import draw_bsa


@st.composite
def cases(draw):
    """A random BSA of 1-3 joints, a state, an input, a stick set, capacities and slip directions."""
    system = draw_bsa(draw, st)
    n = system.n
    x = np.array([draw(st.floats(-1.5, 1.5)) for _ in range(3 * n)] + [draw(st.floats(-6, 6)) for _ in range(2 * n)])
    u = np.array([draw(st.floats(-2, 2)) for _ in range(n)])
    # a stick set: never both clutches of one joint (that locks psi to q and to ground, a redundant pair
    # only when q is braked too); every subset of one clutch per joint, including none and all joints
    mask = 0
    for i in range(n):
        pick = draw(st.sampled_from([None, 0, 1]))
        if pick is not None:
            mask |= 1 << (2 * i + pick)
    Mcap = np.array([draw(st.floats(0.0, 80.0)) for _ in range(2 * n)])
    s = np.array([draw(st.sampled_from([-1.0, 1.0])) for _ in range(2 * n)])
    return FrictionModel(system), x, u, mask, Mcap, s


def _saddle(Pi, G_S, rhs):
    m = G_S.shape[0]
    K = np.block([[Pi, -G_S.T], [G_S, np.zeros((m, m))]])
    sol = np.linalg.solve(K, np.concatenate([rhs, np.zeros(m)]))
    return sol[:Pi.shape[0]], sol[Pi.shape[0]:]


@settings(max_examples=40, deadline=None)
@given(cases())
def test_stick_set_dynamics_equal_the_saddle_point_solution(case):
    """Pi ddxi + eta + tau_k = Gamma_S^T zeta_S + Gamma_D^T zeta_D, Gamma_S ddxi = 0, zeta_D = -s M (eqs. 11-13),
    solved by numpy as one saddle-point system; the friction power is sum_D M_j |g_j| when s = sign(g)."""
    fm, x, u, mask, Mcap, s = case
    n = fm.n
    S = [j for j in range(2 * n) if mask >> j & 1]
    D = [j for j in range(2 * n) if j not in S]
    Pi, bias = (np.asarray(v) for v in fm.bsa.terms()(x))
    G = fm.Gamma
    x = np.asarray(fm.project(mask)(x)).ravel()  # a state on the stick set, so that g_S = 0
    g = G @ x[3 * n:]
    s = np.where(g != 0, np.sign(g), s)  # slip directions as the simulator sets them
    Pi, bias = (np.asarray(v) for v in fm.bsa.terms()(x))
    zeta_D = -s[D] * Mcap[D]
    ddxi, zeta_S = _saddle(Pi, G[S, :].reshape(len(S), 2 * n), -bias.ravel() + G[D, :].T @ zeta_D)
    z_dot, zeta, g_model = (np.asarray(v).ravel() for v in fm.stick(mask).f(x, u, Mcap, s))
    scale = max(1.0, np.abs(ddxi).max())
    np.testing.assert_allclose(z_dot[3 * n:5 * n], ddxi, atol=1e-9 * scale)  # achieved ~1e-13 relative
    np.testing.assert_allclose(z_dot[:n], u, rtol=0, atol=0)  # dtheta = u
    np.testing.assert_allclose(zeta[S], zeta_S, atol=1e-9 * max(1.0, np.abs(zeta_S).max(initial=0)))
    np.testing.assert_allclose(zeta[D], zeta_D, rtol=0, atol=0)
    np.testing.assert_allclose(g_model, g, atol=1e-12 * max(1.0, np.abs(g).max()))
    # friction power: Coulomb dissipates M_j |g_j| in every slipping clutch, nothing in a sticking one
    p_fric = z_dot[5 * n + 1]
    np.testing.assert_allclose(p_fric, np.sum(Mcap[D] * np.abs(g[D])), rtol=1e-12, atol=1e-12)
    # motor power: the spring torque times the motor rate
    K = np.asarray(fm.bsa.params.stiffness)
    np.testing.assert_allclose(z_dot[5 * n], np.sum(K * (x[:n] - x[n:2 * n]) * u), rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(cases())
def test_sticking_projection_is_the_inelastic_impact_of_eq_5(case):
    """The projection at a located zero crossing: dxi+ = argmin (d - dxi)^T Pi (d - dxi) with Gamma_S d = 0, i.e.
    Pi (dxi+ - dxi-) = Gamma_S^T Lam (the paper's eq. 5 with the stick set's rows), for every stick set."""
    fm, x, _, mask, _, _ = case
    n = fm.n
    S = [j for j in range(2 * n) if mask >> j & 1]
    Pi = np.asarray(fm.bsa.terms()(x)[0])
    G_S = fm.Gamma[S, :].reshape(len(S), 2 * n)
    dxi_p, _ = _saddle(Pi, G_S, Pi @ x[3 * n:])
    x_plus = np.asarray(fm.project(mask)(x)).ravel()
    np.testing.assert_array_equal(x_plus[:3 * n], x[:3 * n])  # positions do not jump
    np.testing.assert_allclose(x_plus[3 * n:], dxi_p, atol=1e-10 * max(1.0, np.abs(x[3 * n:]).max()))
    np.testing.assert_allclose(G_S @ x_plus[3 * n:], 0.0, atol=1e-11 * max(1.0, np.abs(x[3 * n:]).max()))


def test_all_clutches_sticking_dissipate_nothing():
    """Every clutch sticking (brake and coupling of both joints: springs and links held): nothing slips, so no
    friction power whatever the capacities and directions, and the held robot does not accelerate."""
    fm = FrictionModel(b.BsaSystem(b.paper_chain(), b.paper_bsa()))
    x = np.array([0.3, -0.2, 0.1, 0.05, 0.4, -0.3, 0.0, 0.0, 0.0, 0.0])  # at rest: every gap is zero
    z_dot = np.asarray(fm.stick(0b1111).f(x, [1.0, -1.0], [30.0] * 4, [1.0, -1.0, 1.0, -1.0])[0]).ravel()
    assert z_dot[-1] == 0.0
    np.testing.assert_allclose(z_dot[6:10], 0.0, atol=1e-12)


def test_clutch_names_beyond_the_alphabet():
    """Letters A-Z for the first 13 joints, then K26, K27, ... (unique, in clutch order)."""
    names = clutch_names(14)
    assert len(names) == 28 and len(set(names)) == 28
    assert names[:4] == ("A", "B", "C", "D") and names[25] == "Z"
    assert names[26:] == ("K26", "K27")


def test_energy_and_clutch_torques_do_not_depend_on_u():
    """The motor velocity u enters the BSA only as dtheta/dt = u: its energy, every clutch torque zeta and every
    slip velocity g are structurally independent of u (no entry of their Jacobians in u), in every stick set of
    a two- and a three-joint BSA, and the motor power is linear in u. (The friction simulator passes u where a
    function's signature asks for it; this is why any value there gives the same torques and energies.)"""
    import casadi as ca

    for n in (2, 3):
        chain = b.ChainParams(links=tuple(b.LinkParams(mass=1.0 + i, length=0.3, inertia=0.01) for i in range(n)))
        bsa = b.BsaSystem(chain, b.BsaParams(stiffness=(80.0,) * n, spring_inertia=(1e-3,) * n))
        assert bsa.energy.sparsity_jac("u", "E").nnz() == 0
        model = FrictionModel(bsa)
        for mask in range(1 << (2 * n)):
            if any((mask >> (2 * i)) & 3 == 3 for i in range(n)):
                continue  # both clutches of one joint: a redundant pair (see cases())
            f = model.stick(mask).f
            assert f.sparsity_jac("u", "zeta").nnz() == 0 and f.sparsity_jac("u", "g").nnz() == 0, mask
        x, u = bsa.x, bsa.u
        p_motor = ca.sum1(bsa.motor_power(x, u))
        assert ca.depends_on(p_motor, u) and not ca.depends_on(ca.jacobian(p_motor, u), u)


def test_stick_functions_know_their_stick_set():
    model = FrictionModel(b.BsaSystem(b.paper_chain(), b.paper_bsa()))
    assert [model.stick(m).mask for m in (0, 5, 9)] == [0, 5, 9]
    assert model.stick(5) is model.stick(5)  # made once
