"""The uncertain BSA (``BsaSystem(..., uncertain=True)``): the relative errors of every link's mass, inertia and
centre of mass and every joint's stiffness and spring inertia as constant states. At any value of them it is
the robot built with those numbers (``robustness.spec.plant_of``), flow, jump, constraint torques, energies
and measures, for random robots, errors, modes and states; and one NLP of it solves every value. The same with
the errors as NLP parameters (``ErrorParameters``: the estimating MPC's model)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.actuators.parametric import ErrorParameters
from bistiff.model.spatial import SpatialChainParams, SpatialJoint, SpatialLink
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.attempt import transcription
from bistiff.ocp.warm import resolve
from bistiff.robustness.spec import RELATIVE, Sample, plant_of
from tests.helpers.physics import draw_bsa_case


def _errors(draw, n: int) -> dict[str, tuple[float, ...]]:
    return {k: tuple(draw(st.floats(-0.3, 0.3)) for _ in range(n)) for k in RELATIVE}


def _same_model(chain, params, rel, mode, x, u) -> None:
    """The uncertain model at the errors ``rel`` against the robot built with them, at (x, u) in ``mode``."""
    unc = b.BsaSystem(chain, params, uncertain=True)
    plant = plant_of(chain, params, Sample(0, rel, (0.0,) * x.size, (0.0,)))
    e = unc.error_state(rel)
    xe = np.concatenate([x, e])
    assert unc.nx == plant.nx + e.size == plant.nx + 5 * plant.n
    fu, fp = unc.flow(mode), plant.flow(mode)
    tol = {"rtol": 1e-9, "atol": 1e-9}
    xdot = np.asarray(fu.f(xe, u)).ravel()
    np.testing.assert_allclose(xdot[:plant.nx], np.asarray(fp.f(x, u)).ravel(), **tol)
    assert np.all(xdot[plant.nx:] == 0.0)  # constant states
    x_plus = np.asarray(fu.g(xe)[0]).ravel()
    np.testing.assert_allclose(x_plus[:plant.nx], np.asarray(fp.g(x)[0]).ravel(), **tol)
    np.testing.assert_array_equal(x_plus[plant.nx:], e)  # kept by the jump
    np.testing.assert_allclose(np.asarray(fu.extra(xe, u)).ravel(), np.asarray(fp.extra(x, u)).ravel(), **tol)
    np.testing.assert_allclose(np.asarray(unc.energy(xe, u)).ravel(), np.asarray(plant.energy(x, u)).ravel(),
                               **tol)
    np.testing.assert_allclose(float(np.asarray(unc.motor_power(xe, u)).sum()),
                               float(np.asarray(plant.motor_power(x, u)).sum()), **tol)
    for kind, fn in plant.measures(mode).items():
        np.testing.assert_allclose(np.asarray(unc.measures(mode)[kind](xe, u)).ravel(),
                                   np.asarray(fn(x, u)).ravel(), err_msg=kind, **tol)
    par = ErrorParameters(unc).at(e)  # the errors as the flows' parameter
    fe = par.flow(mode)
    np.testing.assert_allclose(np.asarray(fe.f(x, u, e)).ravel(), np.asarray(fp.f(x, u)).ravel(), **tol)
    np.testing.assert_allclose(np.asarray(fe.g(x, e)[0]).ravel(), np.asarray(fp.g(x)[0]).ravel(), **tol)
    np.testing.assert_allclose(np.asarray(fe.extra(x, u, e)).ravel(), np.asarray(fp.extra(x, u)).ravel(), **tol)
    for kind, fn in plant.measures(mode).items():
        np.testing.assert_allclose(np.asarray(par.measures(mode)[kind](x, u, e)).ravel(),
                                   np.asarray(fn(x, u)).ravel(), err_msg=kind, **tol)
    assert par.tcp_speed(x, u) == pytest.approx(plant.tcp_speed(x, u), rel=1e-12)
    assert par.flow_parameters() == tuple(e) and par.nx == plant.nx
    M_u = np.asarray(unc.chain.M(x[2 * plant.n:3 * plant.n], e[:3 * plant.n]))
    assert np.allclose(M_u, M_u.T) and np.linalg.eigvalsh(M_u).min() > 0


@st.composite
def planar_cases(draw):
    system, mode, x, u = draw_bsa_case(draw, st)
    return system, _errors(draw, system.n), mode, x, u


@settings(max_examples=25, deadline=None)
@given(planar_cases())
def test_the_uncertain_model_is_the_robot_with_those_errors(case):
    system, rel, mode, x, u = case
    _same_model(system.chain_params, system.params, rel, mode, x, u)


@settings(max_examples=10, deadline=None)
@given(st.data())
def test_the_same_on_a_spatial_chain(data):
    """Two joints with skew axes, links with full inertia tensors and offset centres of mass."""
    draw = data.draw
    links = []
    for i in range(2):
        a = np.array([[draw(st.floats(-0.05, 0.05)) for _ in range(3)] for _ in range(3)])
        links.append(SpatialLink(name=f"l{i}", mass=draw(st.floats(0.5, 5.0)),
                                 com=tuple(draw(st.floats(-0.3, 0.3)) for _ in range(3)),
                                 inertia=tuple(map(tuple, a @ a.T + 0.01 * np.eye(3)))))
    joints = (SpatialJoint(name="j0", axis=(0.0, 0.0, 1.0)),
              SpatialJoint(name="j1", xyz=(0.0, 0.0, 0.3), rpy=(0.4, 0.2, 0.0), axis=(0.0, 1.0, 0.0)))
    chain = SpatialChainParams(joints=joints, links=tuple(links), tcp_xyz=(0.0, 0.0, 0.4))
    params = b.BsaParams(stiffness=(80.0, 120.0), spring_inertia=(0.01, 0.02))
    mode = draw(st.sampled_from(b.all_modes(2)))
    x = np.array([draw(st.floats(-1.5, 1.5)) for _ in range(6)] + [draw(st.floats(-6, 6)) for _ in range(4)])
    u = np.array([draw(st.floats(-2, 2)) for _ in range(2)])
    _same_model(chain, params, _errors(draw, 2), mode, x, u)


def test_one_nlp_solves_every_value_of_the_errors():
    """Simulation 1 on the uncertain model with a sample's errors in its x0 (pinned: not free initial states)
    is the optimum of the robot built with them (the same NLP for every value: one transcription); at zero
    errors the nominal optimum."""
    chain, params = b.paper_chain(), b.paper_bsa()
    unc = b.BsaSystem(chain, params, uncertain=True)
    method = Collocation(degree=3, scheme="legendre", intervals=(20, 10))
    rel = {"mass": (0.08, -0.05), "inertia": (-0.1, 0.04), "com": (0.06, 0.09), "stiffness": (-0.07, 0.1),
           "spring_inertia": (0.1, -0.1)}
    assert unc.free_initial_states() == ()
    results = {}
    for name, r in (("nominal", {}), ("sample", rel)):
        plant = plant_of(chain, params, Sample(0, {k: r.get(k, (0.0, 0.0)) for k in RELATIVE}, (0.0,) * 10, (0.0,)))
        x0 = np.concatenate([plant.rest_state(), unc.error_state(r)])
        pu = OcpProblem(system=unc, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"), x0=x0)
        pp = OcpProblem(system=plant, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))
        ru, rp = solve(pu, method), solve(pp, method)
        assert ru.success and rp.success
        assert ru.v_tcp == pytest.approx(rp.v_tcp, rel=1e-7), name
        np.testing.assert_allclose(ru.durations, rp.durations, atol=1e-6)
        np.testing.assert_allclose(ru.x0[10:], unc.error_state(r), atol=0)  # pinned at the problem's values
        results[name] = (ru, transcription(pu, method))
    assert results["nominal"][1] is results["sample"][1]  # one NLP
    assert results["sample"][0].v_tcp != pytest.approx(results["nominal"][0].v_tcp, rel=1e-3)


def test_the_errors_as_parameters_solve_every_value_at_the_plants_size():
    """``ErrorParameters``: re-solved warm from the nominal optimum at a sample's errors (Ipopt's call and the
    SQP's steps), the optimum of the robot built with them; one transcription for every value, with the nominal
    NLP's variables and rows (the uncertain model's carries the errors at every point)."""
    chain, params = b.paper_chain(), b.paper_bsa()
    unc, nominal = b.BsaSystem(chain, params, uncertain=True), b.BsaSystem(chain, params)
    method = Collocation(degree=3, scheme="legendre", intervals=(20, 10))
    rel = {"mass": (0.08, -0.05), "inertia": (-0.1, 0.04), "com": (0.06, 0.09), "stiffness": (-0.07, 0.1),
           "spring_inertia": (0.1, -0.1)}
    plant = plant_of(chain, params, Sample(0, rel, (0.0,) * 10, (0.0,)))
    problem = OcpProblem(system=nominal, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))
    plan, bound = solve(problem, method), solve(problem.with_(system=plant), method)
    model = ErrorParameters(unc)
    at = model.at(unc.error_state(rel))
    for solver in ("ipopt", "sqp"):
        r = resolve(problem.with_(system=at), plan, method, solver=solver)
        assert r.success and r.v_tcp == pytest.approx(bound.v_tcp, rel=1e-7), solver
        np.testing.assert_allclose(r.durations, bound.durations, atol=1e-6)
    tr, tr_nominal = transcription(problem.with_(system=at), method), transcription(problem, method)
    assert tr is transcription(problem.with_(system=model), method)  # one NLP, the errors its parameters
    assert (tr.nw, tr.lbg.size) == (tr_nominal.nw, tr_nominal.lbg.size)
    assert tr.nw < transcription(problem.with_(system=unc, x0=np.zeros(unc.nx)), method).nw
    assert at.describe()["error_parameters"]["e_stiffness2"] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="uncertain BsaSystem"):
        ErrorParameters(nominal)
    with pytest.raises(ValueError, match="10 finite"):
        model.at(np.zeros(3))
    with pytest.raises(NotImplementedError, match="uncertain model"):
        model.energy  # noqa: B018  # energies depend on the errors: the uncertain model's


def test_what_the_uncertain_model_refuses_and_keeps():
    chain, params = b.paper_chain(), b.paper_bsa()
    unc = b.BsaSystem(chain, params, uncertain=True)
    assert unc.error_keys == ("mass", "inertia", "com", "stiffness", "spring_inertia")
    assert unc.state_names[10:12] == ("e_mass1", "e_mass2") and unc.state_names[-1] == "e_spring_inertia2"
    lagged = unc.with_motor_lag(0.01)
    assert lagged.uncertain and lagged.state_names[10:12] == ("omega1", "omega2") and lagged.nx == 22
    with pytest.raises(ValueError, match="not both"):
        b.BsaSystem(chain, params, b.DesignSpace(stiffness=(10.0, 500.0)), uncertain=True)
    np.testing.assert_allclose(unc.gravity_torques([0.3, -0.2]), b.BsaSystem(chain, params).gravity_torques(
        [0.3, -0.2]), rtol=1e-12)
    assert unc.describe()["error_states"] == list(unc.error_keys)
