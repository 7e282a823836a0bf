"""URDF import (issue 16): the paper's robot written as URDF is the TOML chain (parameters, M(q), h(q, dq)
and the optimum to 1e-12); bistiff's M and h against pinocchio's own rigid-body algorithms (CRBA, RNEA) on
the URDFs, an independent model; a 3-link URDF end to end; every malformed URDF refused with its message."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bistiff as b
from bistiff.cli import main
from bistiff.experiments.config import ConfigError, load, loads
from bistiff.model.chain import Chain
from bistiff.model.urdf import UrdfError, chain_from_urdf, pinocchio_model, pinocchio_q
from tests.helpers.paths import URDF_EXAMPLES

EXAMPLES = URDF_EXAMPLES
PAPER = EXAMPLES / "paper_arm.urdf"
THREE = EXAMPLES / "three_link_arm.urdf"

angles = st.floats(-math.pi, math.pi)
rates = st.floats(-20.0, 20.0)


def test_paper_urdf_is_the_paper_chain():
    got, want = chain_from_urdf(PAPER, "tcp"), b.paper_chain()
    assert got.gravity == want.gravity and got.n == want.n
    for a, c in zip(got.links, want.links, strict=True):
        for field in ("mass", "length", "inertia", "com_distance"):
            assert getattr(a, field) == pytest.approx(getattr(c, field), rel=1e-12, abs=1e-15), field


@settings(max_examples=25, deadline=None)
@given(st.lists(angles, min_size=2, max_size=2), st.lists(rates, min_size=2, max_size=2))
def test_paper_urdf_dynamics_equal_the_toml_chains(q, dq):
    urdf, toml = Chain(chain_from_urdf(PAPER, "tcp")), Chain(b.paper_chain())
    np.testing.assert_allclose(np.asarray(urdf.M(q)), np.asarray(toml.M(q)), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(np.asarray(urdf.h(q, dq)), np.asarray(toml.h(q, dq)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("path", [PAPER, THREE], ids=["paper", "three-link"])
@settings(max_examples=20, deadline=None)
@given(data=st.data())
def test_chain_dynamics_equal_pinocchios(path, data):
    """Pinocchio's CRBA and RNEA on the URDF itself (gravity -z, its own joint frames, the offsets along the
    axis, the tilted inertial frame) against bistiff's planar M(q) and h(q, dq) of the imported chain."""
    import pinocchio as pin

    model = pinocchio_model(path)
    pdata = model.createData()
    chain = Chain(chain_from_urdf(path, "tcp"))
    n = chain.n
    q = np.array(data.draw(st.lists(angles, min_size=n, max_size=n)))
    dq = np.array(data.draw(st.lists(rates, min_size=n, max_size=n)))
    qp = pinocchio_q(model, q)  # j1 of the three-link arm is continuous: (cos, sin) in pinocchio
    M_pin = pin.crba(model, pdata, qp)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    h_pin = pin.rnea(model, pdata, qp, dq, np.zeros(n))
    np.testing.assert_allclose(np.asarray(chain.M(q)), M_pin, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.asarray(chain.h(q, dq)).ravel(), h_pin, rtol=1e-10, atol=1e-9)
    # and the TCP's speed: pinocchio's frame velocity of "tcp" against bistiff's planar one
    pin.forwardKinematics(model, pdata, qp, dq)
    pin.updateFramePlacements(model, pdata)
    v = pin.getFrameVelocity(model, pdata, model.getFrameId("tcp"), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
    assert float(chain.tcp_velocity(q, dq)[1]) == pytest.approx(np.linalg.norm(v), rel=1e-10, abs=1e-12)


def test_urdf_experiment_has_the_tomls_optimum(tmp_path):
    """Simulation 1 from the URDF: the same optimum as the TOML chain, to 1e-12 (coarse grid)."""
    from bistiff.ocp import solve

    text = (EXAMPLES / "paper_arm.toml").read_text().replace("intervals = [40, 20]", "intervals = [8, 4]")
    a = loads(text, base_dir=EXAMPLES)
    c = loads(text.replace('urdf = "paper_arm.urdf"\ntcp_frame = "tcp"', 'preset = "paper"'))
    ra, rc = (solve(e.problem(), e.method, e.ipopt) for e in (a, c))
    assert ra.status == rc.status == "Solve_Succeeded"
    assert ra.v_tcp == pytest.approx(rc.v_tcp, rel=1e-12)
    np.testing.assert_allclose(ra.durations, rc.durations, rtol=1e-12)


def test_urdf_path_is_relative_to_the_experiment_file(tmp_path, monkeypatch):
    exp = load(EXAMPLES / "paper_arm.toml")
    monkeypatch.chdir(tmp_path)  # the working folder does not matter; workers re-read the absolute path
    assert Path(exp.source["robot"]["urdf"]).is_absolute()
    assert loads(json_to_toml(exp.source)).chain == exp.chain


def json_to_toml(d: dict) -> str:
    """Just enough TOML for the paper experiment's source (strings, numbers, lists, one level of tables)."""
    def val(v):
        return json.dumps(v) if not isinstance(v, bool) else str(v).lower()
    top = [f"{k} = {val(v)}" for k, v in d.items() if not isinstance(v, dict)]
    tables = [f"[{k}]\n" + "\n".join(f"{kk} = {val(vv)}" for kk, vv in v.items()) for k, v in d.items()
              if isinstance(v, dict)]
    return "\n".join(top) + "\n" + "\n\n".join(tables) + "\n"


def test_three_link_urdf_runs_end_to_end(tmp_path):
    text = (EXAMPLES / "three_link_arm.toml").read_text()  # as shipped: a fast arm needs its 24 + 12 intervals
    path = tmp_path / "arm.toml"
    path.write_text(text.replace('urdf = "three_link_arm.urdf"', f'urdf = "{THREE}"'))
    out = tmp_path / "o"
    assert main(["run", str(path), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["ipopt_status"] == "Solve_Succeeded" and s["v_tcp"] > 2.0
    assert s["replay_rel_error"] < 1e-3


ARM = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <joint name="j1" type="{j1_type}">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="{axis1}"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="l1">{inertial1}</link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="{origin2}"/><axis xyz="{axis2}"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="{com2}"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tcp"/><origin xyz="0 0 -0.3"/></joint>
  <link name="tcp"/>
  {extra}
</robot>
"""
INERTIAL = ('<inertial><origin xyz="0 0 -0.15"/><mass value="2.0"/>'
            '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>')
GOOD = dict(j1_type="revolute", axis1="0 1 0", inertial1=INERTIAL, origin2="0 0 -0.3", axis2="0 1 0",
            com2="0 0 -0.15", extra="")


def test_the_template_is_a_good_arm(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(ARM.format(**GOOD))
    chain = chain_from_urdf(path, "tcp")
    assert [lk.length for lk in chain.links] == pytest.approx([0.3, 0.3])


BRANCH = ('<joint name="j3" type="revolute"><parent link="l1"/><child link="l3"/><origin xyz="0 0 -0.3"/>'
          '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="l3"/>')


@pytest.mark.parametrize("change,frame,message", [
    (dict(j1_type="prismatic"), "tcp", "robot.urdf: joint 'j1' is prismatic: bistiff models revolute joints only"),
    (dict(j1_type="floating"), "tcp", "robot.urdf: joint 'j1' is floating: bistiff models revolute joints only"),
    (dict(j1_type="planar"), "tcp", "robot.urdf: joint 'j1' is planar: bistiff models revolute joints only"),
    (dict(extra=BRANCH), "tcp", "robot.urdf: link 'l1' has 2 child joints ('j2', 'j3'): bistiff models serial "
                                "chains only"),
    (dict(inertial1=""), "tcp", "robot.urdf: link 'l1' has no <inertial>: bistiff needs its mass"),
    ({}, "tip", "robot.tcp_frame = 'tip': no such frame in the URDF"),
    ({}, "l1", "robot.tcp_frame = 'l1' moves with joint 'j1', not with the last joint 'j2'"),
])
def test_malformed_urdfs_are_refused(tmp_path, change, frame, message):
    path = tmp_path / "arm.urdf"
    path.write_text(ARM.format(**{**GOOD, **change}))
    with pytest.raises(ConfigError) as exc:
        loads(f'[robot]\nurdf = "{path.name}"\ntcp_frame = "{frame}"\n[actuator]\nkind = "bsa"\n'
              '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n', base_dir=tmp_path)
    assert str(exc.value).startswith(message), str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("change,message", [
    (dict(axis2="0 1 0.2"), "joint 'j2': axis (0, 0.9806, 0.1961) is not parallel to joint 'j1''s (0, 1, 0): bistiff "
                            "models planar chains only"),
    (dict(axis2="0 -1 0"), "joint 'j2': axis (0, -1, 0) points against joint 'j1''s (0, 1, 0)"),
    (dict(axis1="0 0 1", axis2="0 0 1"), "joint 'j1': axis (0, 0, 1) is not horizontal"),
    (dict(origin2="0.1 0 -0.3"), "link 'l1': at the zero configuration joint 'j2' is not straight below joint 'j1'"),
    (dict(com2="0.05 0 -0.15"), "link 'l2': its centre of mass is 0.05 m off the line"),
])
def test_a_non_planar_urdf_is_a_spatial_arm(tmp_path, change, message):
    """The planar reader refuses what is not planar, naming why; an experiment reads the file as a spatial arm
    (issue 31), whose dynamics equal pinocchio's for the same file."""
    import pinocchio as pin

    from bistiff.model.spatial import SpatialChain
    from bistiff.model.urdf import PlanarGeometryError, pinocchio_model

    path = tmp_path / "arm.urdf"
    path.write_text(ARM.format(**{**GOOD, **change}))
    with pytest.raises(PlanarGeometryError) as exc:
        chain_from_urdf(path, "tcp")
    assert str(exc.value).startswith(message), str(exc.value)
    exp = loads(f'[robot]\nurdf = "{path.name}"\ntcp_frame = "tcp"\n[actuator]\nkind = "bsa"\n'
                '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n', base_dir=tmp_path)
    assert exp.system().spatial and exp.chain.names == ("j1", "j2")
    model = pinocchio_model(path)
    data = model.createData()
    q, dq = np.array([0.4, -0.9]), np.array([1.5, -2.0])
    ours = SpatialChain(exp.chain)
    np.testing.assert_allclose(np.asarray(ours.M(q)), pin.crba(model, data, q), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.asarray(ours.h(q, dq)).ravel(), pin.rnea(model, data, q, dq, np.zeros(2)),
                               rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("text,message", [
    (None, "robot.urdf = '{p}': no such file"),
    ("<robot", "robot.urdf = '{p}': not XML"),
    ("<robto name='x'></robto>", "robot.urdf = '{p}': "),
])
def test_unreadable_urdfs_are_refused(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    if text is not None:
        path.write_text(text)
    with pytest.raises(UrdfError) as exc:
        chain_from_urdf(path, "tcp")
    assert str(exc.value).startswith(message.format(p=path)), str(exc.value)


def test_urdf_with_preset_or_links_is_refused():
    with pytest.raises(ConfigError, match="give either robot.urdf, robot.preset or"):
        loads(f'[robot]\nurdf = "{PAPER}"\npreset = "paper"\n[actuator]\nkind = "bsa"\n[problem]\nt_f = 0.2\n')
    with pytest.raises(ConfigError, match=r"robot.tcp_frame: only with robot.urdf"):
        loads('[robot]\npreset = "paper"\ntcp_frame = "tcp"\n[actuator]\nkind = "bsa"\n[problem]\nt_f = 0.2\n')
