"""Spatial arms as experiments (issue 31): the throw objective, the equilibrium start, URDF limits as bounds,
package:// paths, the Panda's dynamics against pinocchio."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from bistiff.errors import ConfigError
from bistiff.experiments.config import loads
from bistiff.model.urdf import UrdfError, resolve_package
from bistiff.ocp.objectives import MaxTcpVelocity, MaxThrowDistance, Measures, throw_distance

PANDA = "package://panda_description/urdf/panda.urdf"
READY = {"panda_joint1": 0.0, "panda_joint3": 0.0, "panda_joint5": 0.0, "panda_joint6": 1.5708, "panda_joint7": 0.7854}


def panda_toml(*, robot: str = "", actuator: str = 'kind = "bsa"', modes: str = '["SEA-SEA", "DEC-SEA"]',
               problem: str = 'objective = "max_throw_distance"') -> str:
    locked = ", ".join(f"{k} = {v}" for k, v in READY.items())
    return (f'[robot]\nurdf = "{PANDA}"\ntcp_frame = "panda_hand_tcp"\njoints = ["panda_joint2", "panda_joint4"]\n'
            f'locked = {{ {locked} }}\nq0 = [-0.7854, -2.3562]\n{robot}\n[actuator]\n{actuator}\n'
            f'[problem]\nt_f = 0.5\n{"modes = " + modes if modes else ""}\n{problem}\n')


def _flight(p, v, g, h):
    """The ball's flight integrated numerically to the plane z = h: the landing point's horizontal distance."""
    d = len(p)

    def hit(t, y):
        return y[d - 1] - h
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(lambda t, y: np.concatenate([y[d:], np.eye(d)[d - 1] * -g]), (0, 100), np.concatenate([p, v]),
                    events=hit, rtol=1e-12, atol=1e-12)
    land = sol.y_events[0][0][:d - 1]
    return float(np.linalg.norm(land))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=3, max_size=3), st.lists(st.floats(-6, 6), min_size=3, max_size=3),
       st.floats(-1.0, 0.0))
def test_throw_distance_is_the_ballistic_flight(p, v, h):
    """The objective's distance equals a numerically integrated flight to the landing plane (3-D and planar)."""
    p, v = np.array(p), np.array(v)
    p[2] = max(p[2], h + 0.05)  # released above the plane
    assert throw_distance(p, v, 9.81, h) == pytest.approx(_flight(p, v, 9.81, h), rel=1e-8, abs=1e-9)
    assert throw_distance(p[[0, 2]], v[[0, 2]], 9.81, h) == pytest.approx(_flight(p[[0, 2]], v[[0, 2]], 9.81, h),
                                                                        rel=1e-8, abs=1e-9)


def test_the_formulated_cost_is_minus_the_distance_squared():
    obj = MaxThrowDistance(landing_height=-0.3)
    P, V, par = ca.SX.sym("p", 3), ca.SX.sym("v", 3), ca.SX.sym("h", 1)
    form = obj.formulate(Measures(speed=0, effort=0, position=P, velocity=V, gravity=9.81), par)
    f = ca.Function("f", [P, V, par], [form.cost, form.constraints[0][0]])
    p, v = np.array([0.4, -0.2, 0.6]), np.array([2.0, 1.0, 3.0])
    cost, release = f(p, v, obj.parameter_values())
    assert float(cost) == pytest.approx(-obj.value(p, v, 9.81) ** 2, rel=1e-12)
    assert float(release) == pytest.approx(0.6 + 0.3) and form.constraints[0][1:] == (0.0, np.inf)
    vel = MaxTcpVelocity(direction=(3.0, 0.0, 4.0))
    assert vel.direction == pytest.approx((0.6, 0.0, 0.8))
    form = vel.formulate(Measures(speed=0, effort=0, position=P, velocity=V), ca.DM(vel.direction))
    assert float(ca.Function("g", [V], [form.cost])(v)) == pytest.approx(-(0.6 * 2.0 + 0.8 * 3.0))
    with pytest.raises(ValueError, match="direction"):
        MaxTcpVelocity(direction=(0.0, 0.0, 0.0))


def test_package_paths_resolve_through_the_installed_wheel():
    path = resolve_package(PANDA)
    assert path.is_file() and path.name == "panda.urdf" and "example-robot-data" in str(path)
    with pytest.raises(UrdfError, match="no installed package ships 'no_such_description'"):
        resolve_package("package://no_such_description/urdf/x.urdf")


def test_the_pandas_dynamics_equal_pinocchios():
    """All seven joints (fingers locked), M, h and the TCP velocity at random states, to 1e-10 relative."""
    import pinocchio as pin

    from bistiff.model.spatial import SpatialChain
    from bistiff.model.urdf import pinocchio_model
    from bistiff.model.urdf_spatial import spatial_from_urdf

    path = resolve_package(PANDA)
    lock = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    ours = SpatialChain(spatial_from_urdf(path, "panda_hand_tcp", locked=lock))
    full = pinocchio_model(path)
    ref = pin.buildReducedModel(full, [full.getJointId(n) for n in lock], pin.neutral(full))
    data, frame = ref.createData(), ref.getFrameId("panda_hand_tcp")
    rng = np.random.default_rng(31)
    for _ in range(5):
        q, dq = rng.uniform(-2, 2, 7), rng.uniform(-3, 3, 7)
        M = pin.crba(ref, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(np.asarray(ours.M(q)) - M).max() < 1e-10 * np.abs(M).max()
        h = pin.rnea(ref, data, q, dq, np.zeros(7))
        assert np.abs(np.asarray(ours.h(q, dq)).ravel() - h).max() < 1e-10 * np.abs(h).max()
        pin.forwardKinematics(ref, data, q, dq)
        pin.updateFramePlacements(ref, data)
        v = pin.getFrameVelocity(ref, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        assert np.abs(np.asarray(ours.tcp_velocity(q, dq)[0]).ravel() - v).max() < 1e-10 * np.linalg.norm(v)


@pytest.mark.parametrize("actuator,modes", [('kind = "bsa"', '["SEA-SEA", "DEC-SEA"]'),
                                            ('kind = "sea"\nstiffness = 150.0', "")])
def test_the_equilibrium_start_does_not_move_without_input(actuator, modes):
    """At q0 = the ready pose the springs hold gravity: zero acceleration at t = 0 with zero input."""
    exp = loads(panda_toml(actuator=actuator, modes=modes))
    system = exp.system()
    x0 = exp.start_state()
    assert exp.start is None and np.abs(np.asarray(system.chain.h(exp.q0, [0.0, 0.0]))).max() > 1.0  # the default
    mode = exp.modes[0] if exp.modes else None
    xdot = np.asarray(system.flow(mode).f(x0, np.zeros(system.nu))).ravel()
    assert np.abs(xdot).max() < 1e-9, xdot
    rest = loads(panda_toml(robot='start = "rest"', actuator=actuator, modes=modes)).start_state()
    assert np.abs(np.asarray(system.flow(mode).f(rest, np.zeros(system.nu)))).max() > 1.0  # it would fall


def test_a_first_stage_that_frees_a_loaded_link_is_refused():
    exp = loads(panda_toml(modes='["DEC-SEA", "SEA-SEA"]'))
    with pytest.raises(ConfigError, match=r"panda_joint2 is decoupled \(DEC\) in the first stage DEC-SEA, its link "
                                          r"free, and gravity loads it with -?\d+(\.\d+)? Nm"):
        exp.problem()


def test_urdf_limits_become_bounds():
    exp = loads(panda_toml())
    prob, lim = exp.problem(), exp.limits
    assert prob.state_bounds == {"q1": (-1.7628, 1.7628), "q2": (-3.0718, -0.0698)}
    assert lim.link_speed == (2.175, 2.175) and lim.spring_torque == (87.0, 87.0)  # the defaults
    motor = loads(panda_toml(robot='urdf_limits = ["position", "motor_velocity"]'))
    assert motor.system().input_bounds()[1].tolist() == [2.175, 2.175]
    assert motor.limits is None or motor.limits.link_speed is None
    assert loads(panda_toml(robot="urdf_limits = []")).problem().state_bounds is None
    tighter = loads(panda_toml(robot='urdf_limits = ["position"]') + "[problem.state_bounds]\nq1 = [-1.0, 5.0]\n")
    assert tighter.problem().state_bounds["q1"] == (-1.0, 1.7628)  # the tighter of the user's and the file's
    for robot, message in (('urdf_limits = ["velocity", "motor_velocity"]', 'give "velocity"'),
                           ('urdf_limits = ["speed"]', r"robot.urdf_limits\[0\] = 'speed': must be one of"),
                           ('urdf_limits = ["motor_velocity"]', None)):
        if message is None:
            with pytest.raises(ConfigError, match="actuator.motor_velocity_max: robot.urdf_limits has"):
                loads(panda_toml(robot=robot, actuator='kind = "bsa"\nmotor_velocity_max = 3.0'))
        else:
            with pytest.raises(ConfigError, match=message):
                loads(panda_toml(robot=robot))


@pytest.mark.parametrize("old,new,message", [
    ('"panda_joint4"]', '"panda_finger_joint1"]', "joint 'panda_finger_joint1' is prismatic"),
    ('"panda_joint4"]', '"panda_joint9"]', "'panda_joint9': no such moving joint"),
    ("q0 = [-0.7854, -2.3562]", "q0 = [0.1]", r"robot.q0 has 1 entries: must be one number or one per joint \(2\)"),
    ("q0 = [-0.7854, -2.3562]", 'start = "hanging"', "robot.start = 'hanging': must be one of rest, equilibrium"),
])
def test_bad_spatial_robots_are_named(old, new, message):
    with pytest.raises(ConfigError, match=message):
        loads(panda_toml().replace(old, new, 1))


def test_a_planar_experiment_is_unchanged_by_the_spatial_path():
    """The paper's chain runs through the spatial model: M(q) of Table III's robot, in closed form."""
    import bistiff as b
    from bistiff.model import Chain

    p = b.paper_chain()
    chain = Chain(p)
    l1, (m1, m2), (c1, c2) = p.links[0].length, (p.links[0].mass, p.links[1].mass), \
        (p.links[0].com_distance, p.links[1].com_distance)
    J1, J2 = p.links[0].inertia, p.links[1].inertia
    q2 = 0.7
    m11 = J1 + J2 + m1 * c1 ** 2 + m2 * (l1 ** 2 + c2 ** 2 + 2 * l1 * c2 * math.cos(q2))
    assert float(chain.M([0.3, q2])[0, 0]) == pytest.approx(m11, rel=1e-14)


def test_design_refuses_an_equilibrium_start_it_would_move(tmp_path):
    from bistiff.design.run import design

    exp = loads(panda_toml() + "[design]\nstiffness = [50.0, 400.0]\nhorizons = [0.5]\n")
    with pytest.raises(ConfigError, match=r'robot.start = "equilibrium": bistiff design chooses the springs'):
        design(exp, tmp_path / "d")
    assert not (tmp_path / "d").exists()


def test_a_spatial_plant_is_perturbed_link_by_link():
    from bistiff.robustness.spec import Sample, plant_of

    exp = loads(panda_toml())
    rel = {"mass": (0.1, -0.2), "inertia": (0.3, 0.0), "com": (0.0, 0.5), "stiffness": (0.0, 0.1),
           "spring_inertia": (0.0, 0.0)}
    plant = plant_of(exp.chain, exp.actuator, Sample(0, rel, (), ()))
    for i, (lk, nominal) in enumerate(zip(plant.chain_params.links, exp.chain.links, strict=True)):
        assert lk.mass == pytest.approx(nominal.mass * (1 + rel["mass"][i]))
        np.testing.assert_allclose(lk.inertia, np.asarray(nominal.inertia) * (1 + rel["inertia"][i]))
        np.testing.assert_allclose(lk.com, np.asarray(nominal.com) * (1 + rel["com"][i]))
    assert plant.params.stiffness == pytest.approx((100.0, 110.0)) and plant.spatial


LOOP = """<robot name="r"><link name="base"/>
<joint name="a" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>{LIMIT}</joint>
<link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
</inertial></link>
<joint name="b" type="{kind}"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>{LIMIT}</joint>
<link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
</inertial></link>
<link name="tcp"/><joint name="t" type="fixed"><parent link="l2"/><child link="tcp"/></joint>{extra}
</robot>""".replace("{LIMIT}", '<limit lower="-1" upper="1" effort="1" velocity="1"/>')


@pytest.mark.parametrize("kind,extra,message", [
    ("floating", "", "robot.urdf: joint 'b' is floating: bistiff models revolute joints only"),
    ("planar", "", "robot.urdf: joint 'b' is planar: bistiff models revolute joints only"),
    ("prismatic", "", "robot.urdf: joint 'b' is prismatic: bistiff models revolute joints only"),
    ("revolute", '<joint name="c" type="revolute"><parent link="l2"/><child link="l1"/><axis xyz="0 0 1"/>'
     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
     "robot.urdf: link 'l1' is the child of joints 'a' and 'c': a closed chain"),
])
def test_each_refused_urdf_element_is_named(tmp_path, kind, extra, message):
    (tmp_path / "r.urdf").write_text(LOOP.format(kind=kind, extra=extra))
    text = ('[robot]\nurdf = "r.urdf"\ntcp_frame = "tcp"\njoints = ["a", "b"]\n[actuator]\nkind = "bsa"\n'
            '[problem]\nt_f = 0.2\nmodes = ["SEA-SEA"]\n')
    with pytest.raises(ConfigError) as exc:
        loads(text, base_dir=tmp_path)
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value), str(exc.value)
