"""The interface every system offers (actuators/base.py's docstring): state and input layout, the flow and jump
functions' names and shapes (users call them by keyword: ``flow.f(x=..., u=...)["xdot"]``), bounds from the
parameters, provenance, for 1 and 3 joints and parameters other than the paper's."""

import numpy as np
import pytest

import bistiff as b


def _chain(n):
    return b.ChainParams(links=tuple(b.LinkParams(mass=1.0 + i, length=0.3, inertia=0.01) for i in range(n)))


def _systems(n):
    return {
        "bsa": b.BsaSystem(_chain(n), b.BsaParams(stiffness=(70.0,) * n, spring_inertia=(2e-3,) * n,
                                                  motor_velocity_max=1.5)),
        "vsa": b.VsaSystem(_chain(n), b.VsaParams(stiffness_min=10.0, stiffness_max=80.0, stiffness_rate_max=300.0,
                                                  motor_velocity_max=1.5)),
        "sea": b.SeaSystem(_chain(n), b.SeaParams(stiffness=(70.0,) * n, motor_velocity_max=1.5)),
        "rigid": b.RigidSystem(_chain(n), motor_velocity_max=1.5),
    }


LAYOUT = {  # (states, inputs) per joint index i, in order
    "bsa": (("theta", "psi", "q", "dpsi", "dq"), ("dtheta",)),
    "vsa": (("theta", "k", "q", "dq"), ("dtheta", "dk")),
    "sea": (("theta", "q", "dq"), ("dtheta",)),
    "rigid": (("q",), ("dq",)),
}


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("kind", list(LAYOUT))
def test_layout_names_and_flow_signatures(kind, n):
    s = _systems(n)[kind]
    states, inputs = LAYOUT[kind]
    assert s.kind == kind
    assert s.state_names == tuple(f"{p}{i + 1}" for p in states for i in range(n))
    assert s.input_names == tuple(f"{p}{i + 1}" for p in inputs for i in range(n))
    assert (s.nx, s.nu) == (len(states) * n, len(inputs) * n)
    assert s.index(f"q{n}") == s.state_names.index(f"q{n}")
    with pytest.raises(KeyError, match="no state 'z1'; states are " + ", ".join(s.state_names)):
        s.index("z1")
    with pytest.raises(KeyError, match="no input 'z1'; inputs are " + ", ".join(s.input_names)):
        s.input_index("z1")
    rng = np.random.default_rng(n)
    for mode in s.modes[:3]:
        fl = s.flow(mode)
        n_c = mode.constraint_matrix().shape[0] if mode is not None else 0
        assert (fl.f.name_in(), fl.f.name_out()) == (["x", "u"], ["xdot"])
        assert (fl.g.name_in(), fl.g.name_out()) == (["x"], ["x_plus", "Lam"])
        assert (fl.extra.name_in(), fl.extra.name_out()) == (["x", "u"], ["lam"])
        x, u = rng.uniform(-0.5, 0.5, s.nx), rng.uniform(-0.5, 0.5, s.nu)
        if kind == "vsa":
            x[n:2 * n] = 40.0  # a stiffness inside its bounds
        xdot = np.asarray(fl.f(x=x, u=u)["xdot"]).ravel()
        jump = fl.g(x=x)
        assert xdot.shape == (s.nx,)
        assert np.asarray(jump["x_plus"]).shape == (s.nx, 1) and np.asarray(jump["Lam"]).shape[0] == n_c
        assert np.asarray(fl.extra(x=x, u=u)["lam"]).shape[0] == n_c
        if mode is None:  # without clutches the jump map is the identity, with nothing to transmit
            np.testing.assert_array_equal(np.asarray(jump["x_plus"]).ravel(), x)
        if kind == "rigid":  # link rates are the inputs
            np.testing.assert_array_equal(xdot, u)


@pytest.mark.parametrize("kind", list(LAYOUT))
def test_bounds_and_provenance_come_from_the_parameters(kind):
    s = _systems(2)[kind]
    lo, hi = s.input_bounds()
    expect = [1.5, 1.5] + ([300.0, 300.0] if kind == "vsa" else [])
    np.testing.assert_array_equal(hi, expect)
    np.testing.assert_array_equal(lo, -np.array(expect))
    xlo, xhi = s.state_bounds()
    k = slice(2, 4)
    if kind == "vsa":  # the stiffness stays within [k_min, k_max]; the optimiser chooses its start
        np.testing.assert_array_equal(xlo[k], [10.0, 10.0])
        np.testing.assert_array_equal(xhi[k], [80.0, 80.0])
        assert s.free_initial_states() == (2, 3)
        others = np.r_[0:2, 4:s.nx]
        assert np.all(np.isinf(xlo[others])) and np.all(np.isinf(xhi[others]))
    else:
        assert np.all(xlo == -np.inf) and np.all(xhi == np.inf) and s.free_initial_states() == ()
    d = s.describe()
    assert d["kind"] == kind and d["chain"]["links"][1]["mass"] == 2.0
    assert d[kind]["motor_velocity_max"] == 1.5
    np.testing.assert_array_equal(s.rest_state(), np.zeros(s.nx))


def test_rigid_rejects_a_zero_rate_bound():
    with pytest.raises(ValueError, match=r"rigid.motor_velocity_max = 0.0: must be > 0 rad/s"):
        b.RigidSystem(_chain(1), motor_velocity_max=0.0)


def test_tcp_speed_by_hand_and_input_index():
    """One link of length L: the TCP speed is L |dq|, from the state (BSA: dq is a state) or from the input
    (rigid: the link rate is the input); inputs are found by name."""
    bsa, rigid = _systems(1)["bsa"], _systems(1)["rigid"]
    x = np.zeros(bsa.nx)
    x[bsa.index("dq1")] = -1.5
    assert bsa.tcp_speed(x) == pytest.approx(0.3 * 1.5, rel=1e-12)
    assert bsa.tcp_speed(x, [0.7]) == pytest.approx(0.3 * 1.5, rel=1e-12)  # the motor rate does not move the TCP
    assert rigid.tcp_speed(np.array([0.4]), [2.0]) == pytest.approx(0.3 * 2.0, rel=1e-12)
    assert rigid.tcp_speed(np.array([0.4])) == 0.0  # no input given: at rest
    assert bsa.input_index("dtheta1") == 0 and _systems(2)["vsa"].input_index("dk2") == 3


def test_bsa_terms_signature_and_provenance_dicts():
    """BsaSystem.terms(): x -> (Pi, bias), named; ``as_dict`` turns tuples into lists and nested parameter
    objects (even a single link) into dicts, for summary.json."""
    from bistiff.params import as_dict

    bsa = _systems(1)["bsa"]
    assert (bsa.terms().name_in(), bsa.terms().name_out()) == (["x"], ["Pi", "bias"])
    d = as_dict(_chain(1))
    assert d["links"] == [{"mass": 1.0, "length": 0.3, "inertia": 0.01, "com": None, "label": "links[0]"}]
    assert as_dict(b.BsaParams(stiffness=(70.0,), spring_inertia=(2e-3,))) == {
        "stiffness": [70.0], "spring_inertia": [2e-3], "motor_velocity_max": 2.0}


@pytest.mark.parametrize("kind", ["vsa", "sea", "rigid"])
def test_systems_without_clutches_have_empty_column_multipliers_and_no_spring_inertia(kind):
    """Without clutches the jump's Lam and the flow's lam are empty columns (0 x 1, like a BSA mode without
    constraints), and nothing carries spring-side kinetic energy (only the BSA has a spring inertia J_s)."""
    s = _systems(2)[kind]
    fl = s.flow(None)
    assert fl.g.size_out("Lam") == (0, 1) and fl.extra.size_out("lam") == (0, 1)
    rng = np.random.default_rng(3)
    k = s.energy_names.index("spring_kinetic")
    for _ in range(5):
        x, u = rng.normal(size=s.nx), rng.normal(size=s.nu)
        if kind == "vsa":
            x[2:4] = [20.0, 50.0]
        assert float(s.energy(x, u)[k]) == 0.0


def test_rigid_rate_bound_default_and_below_one():
    assert b.RigidSystem(_chain(1)).input_bounds()[1].tolist() == [2.0]  # the paper's motors' 2 rad/s
    assert b.RigidSystem(_chain(1), motor_velocity_max=0.5).input_bounds()[1].tolist() == [0.5]


def test_sea_needs_one_stiffness_per_joint():
    with pytest.raises(ValueError, match=r"^sea.stiffness has 1 entries: must have one per joint \(2\)$"):
        b.SeaSystem(_chain(2), b.SeaParams(stiffness=(70.0,)))


def test_energy_with_the_input_flows_know_their_mode_and_paper_gravity():
    """A rigid joint's kinetic energy is in its input (the link rate): total_energy(x, u) - total_energy(x) is
    1/2 J dq^2 with J the link about its joint; a BSA flow knows its mode; the paper's chain takes another
    gravity and keeps its links."""
    from bistiff.hybrid.modes import Mode

    rigid = _systems(1)["rigid"]
    J = 0.01 + 1.0 * 0.15**2
    assert rigid.total_energy(np.array([0.3]), [2.0]) - rigid.total_energy(np.array([0.3])) == pytest.approx(
        0.5 * J * 4.0, rel=1e-12)
    bsa = _systems(2)["bsa"]
    m = Mode.parse("SEA-DEC")
    assert bsa.flow(m).mode == m
    moon = b.paper_chain(gravity=1.62)
    assert moon.gravity == 1.62 and moon.links == b.paper_chain().links


def test_fast_function_refuses_sparse_outputs():
    import casadi as ca

    from bistiff.simulate.fast import FastFunction

    x = ca.SX.sym("x", 2)
    f = ca.Function("half", [x], [ca.vertcat(x[0], ca.SX(2, 1)[0])])  # the second entry structurally zero
    with pytest.raises(ValueError, match=r"^half: output 0 is sparse; FastFunction needs dense outputs$"):
        FastFunction(f)
    g = FastFunction(ca.Function("g", [x], [2 * x], ["x"], ["y"]))
    assert g.out == {"y": 0} and g(np.array([1.0, 2.0]))[0].tolist() == [2.0, 4.0]


def test_flows_by_name_and_their_refusals():
    """A mode given by name is parsed against the robot's joints; a mode of another size, a clutch mode for a
    system without clutches and a wrong number of stiffnesses are refused, each with its message."""
    from bistiff.hybrid.modes import Mode

    bsa = _systems(2)["bsa"]
    assert bsa.flow("SEA-DEC").mode == Mode.parse("SEA-DEC")
    with pytest.raises(ValueError, match=r"^mode 'SEA' names 1 joints: the robot has 2$"):
        bsa.flow("SEA")
    with pytest.raises(ValueError, match=r"^mode SEA: not a mode of the bsa system$"):
        bsa.flow(Mode.parse("SEA"))
    with pytest.raises(ValueError, match=r"^mode SEA-DEC: not a mode of the sea system$"):
        _systems(2)["sea"].flow(Mode.parse("SEA-DEC"))
    with pytest.raises(ValueError, match=r"^bsa.stiffness has 1 entries: must have one per joint \(2\)$"):
        b.BsaSystem(_chain(2), b.BsaParams(stiffness=(70.0,), spring_inertia=(2e-3,)))
