"""The spatial chain (issue 31's model path) against pinocchio on random chains, and against the planar chain.

pinocchio (the ``pin`` wheel, its CRBA, RNEA and frame velocities) is the numeric reference: a random chain
is written as URDF and read by pinocchio's URDF parser, so the two share only the file.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bistiff as b
from bistiff.model.chain import Chain
from bistiff.model.spatial import SpatialChain, SpatialChainParams, SpatialJoint, SpatialLink, from_planar

pin = pytest.importorskip("pinocchio")


def _v(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in x)


def to_urdf(p: SpatialChainParams) -> str:
    """The chain as URDF: base, then per joint a revolute joint and its link, then a fixed TCP frame."""
    parts = ['<robot name="r">', '<link name="base"/>']
    parent = "base"
    for jt, lk in zip(p.joints, p.links, strict=True):
        inertia = np.asarray(lk.inertia)
        parts += [f'<joint name="{jt.name}" type="revolute"><parent link="{parent}"/><child link="{lk.name}"/>'
                  f'<origin xyz="{_v(jt.xyz)}" rpy="{_v(jt.rpy)}"/><axis xyz="{_v(jt.axis)}"/>'
                  '<limit lower="-10" upper="10" effort="100" velocity="100"/></joint>',
                  f'<link name="{lk.name}"><inertial><origin xyz="{_v(lk.com)}"/><mass value="{lk.mass:.17g}"/>'
                  f'<inertia ixx="{inertia[0, 0]:.17g}" ixy="{inertia[0, 1]:.17g}" ixz="{inertia[0, 2]:.17g}" '
                  f'iyy="{inertia[1, 1]:.17g}" iyz="{inertia[1, 2]:.17g}" izz="{inertia[2, 2]:.17g}"/></inertial>'
                  '</link>']
        parent = lk.name
    parts += [f'<joint name="tcp_joint" type="fixed"><parent link="{parent}"/><child link="tcp"/>'
              f'<origin xyz="{_v(p.tcp_xyz)}" rpy="{_v(p.tcp_rpy)}"/></joint>', '<link name="tcp"/>', "</robot>"]
    return "\n".join(parts)


vec = st.tuples(*[st.floats(-0.4, 0.4)] * 3)
angles = st.tuples(*[st.floats(-math.pi, math.pi)] * 3)


@st.composite
def chains(draw, n_min=1, n_max=7):
    n = draw(st.integers(n_min, n_max))
    joints, links = [], []
    for i in range(n):
        axis = draw(st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 0.2))
        joints.append(SpatialJoint(name=f"j{i}", xyz=draw(vec), rpy=draw(angles), axis=axis))
        a = np.array(draw(st.tuples(*[st.floats(-1, 1)] * 9))).reshape(3, 3)
        inertia = 0.05 * (a @ a.T) + 1e-3 * np.eye(3)
        links.append(SpatialLink(name=f"l{i}", mass=draw(st.floats(0.2, 5.0)), com=draw(vec),
                                 inertia=tuple(tuple(r) for r in inertia)))
    return SpatialChainParams(joints=tuple(joints), links=tuple(links), tcp_xyz=draw(vec), tcp_rpy=draw(angles))


def _rel(a, b_) -> float:
    """The largest difference relative to the reference's size (column vectors compared as vectors)."""
    b_ = np.asarray(b_, float)
    a = np.asarray(a, float).reshape(b_.shape)
    return float(np.abs(a - b_).max() / max(1.0, np.abs(b_).max()))


@given(chains(), st.data())
def test_dynamics_and_tcp_equal_pinocchios_on_random_spatial_chains(p, data):
    chain = SpatialChain(p)
    model = pin.buildModelFromXML(to_urdf(p))
    pdata = model.createData()
    q = np.array(data.draw(st.lists(st.floats(-math.pi, math.pi), min_size=p.n, max_size=p.n)))
    dq = np.array(data.draw(st.lists(st.floats(-5, 5), min_size=p.n, max_size=p.n)))
    M_pin = pin.crba(model, pdata, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    assert _rel(chain.M(q), M_pin) < 1e-10
    assert _rel(chain.h(q, dq), pin.rnea(model, pdata, q, dq, np.zeros(p.n))) < 1e-10
    pin.forwardKinematics(model, pdata, q, dq)
    pin.updateFramePlacements(model, pdata)
    frame = model.getFrameId("tcp")
    p_pin = pdata.oMf[frame].translation
    v_pin = pin.getFrameVelocity(model, pdata, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
    pos, _ = chain.tcp(q)
    v, speed = chain.tcp_velocity(q, dq)
    assert _rel(pos, p_pin) < 1e-10 and _rel(v, v_pin) < 1e-10
    assert abs(float(speed) - np.linalg.norm(v_pin)) < 1e-10 * max(1.0, np.linalg.norm(v_pin))
    M = np.asarray(chain.M(q))
    assert np.linalg.eigvalsh(M).min() > 0  # SPD


@given(st.lists(st.floats(-math.pi, math.pi), min_size=2, max_size=2),
       st.lists(st.floats(-5, 5), min_size=2, max_size=2))
def test_the_planar_chain_is_the_spatial_chain_in_a_plane(q, dq):
    planar_params = b.paper_chain()
    planar, spatial = Chain(planar_params), SpatialChain(from_planar(planar_params))
    assert _rel(spatial.M(q), planar.M(q)) < 1e-12
    assert _rel(spatial.h(q, dq), planar.h(q, dq)) < 1e-12
    p3, _ = spatial.tcp(q)
    p2, _ = planar.tcp(q)
    assert _rel(np.asarray(p3).ravel()[[0, 2]], np.asarray(p2).ravel()) < 1e-12 and abs(float(p3[1])) < 1e-15
    assert abs(float(spatial.tcp_velocity(q, dq)[1]) - float(planar.tcp_velocity(q, dq)[1])) < 1e-12
    ek3, ep3 = spatial.energy(q, dq)
    ek2, ep2 = planar.energy(q, dq)
    assert abs(float(ek3) - float(ek2)) < 1e-10 and abs(float(ep3) - float(ep2)) < 1e-10


def test_bad_joints_and_links_are_named():
    with pytest.raises(ValueError, match="joint 'j': axis = .*non-zero"):
        SpatialJoint(name="j", axis=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="link 'l': mass = -1"):
        SpatialLink(name="l", mass=-1.0)
    with pytest.raises(ValueError, match="link 'l': inertia must be symmetric|symmetric"):
        SpatialLink(name="l", mass=1.0, inertia=((1.0, 0.5, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))


@given(chains(n_max=5), st.data())
def test_a_urdf_reads_back_as_the_chain_it_was_written_from(tmp_path_factory, p, data):
    from bistiff.model.urdf_spatial import spatial_from_urdf

    path = tmp_path_factory.mktemp("urdf") / "r.urdf"
    path.write_text(to_urdf(p))
    read = SpatialChain(spatial_from_urdf(path, "tcp"))
    chain = SpatialChain(p)
    q = np.array(data.draw(st.lists(st.floats(-math.pi, math.pi), min_size=p.n, max_size=p.n)))
    dq = np.array(data.draw(st.lists(st.floats(-5, 5), min_size=p.n, max_size=p.n)))
    assert _rel(read.M(q), chain.M(q)) < 1e-10 and _rel(read.h(q, dq), chain.h(q, dq)) < 1e-10
    assert _rel(read.tcp(q)[0], chain.tcp(q)[0]) < 1e-10


ARM = """<robot name="arm"><link name="base"/>
<joint name="j0" type="revolute"><parent link="base"/><child link="l0"/><axis xyz="0 0 1"/>
  <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
<link name="l0"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
{slide}
<link name="s"><inertial><origin xyz="0.02 0.01 0"/><mass value="0.5"/>
  <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
<joint name="j1" type="{j1}"><parent link="s"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
  <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
<link name="l1">{inertial1}</link>
<joint name="tcp_joint" type="fixed"><parent link="l1"/><child link="tcp"/><origin xyz="0 0 -0.4"/></joint>
<link name="tcp"/></robot>"""
INERTIAL1 = """<inertial><origin xyz="0 0 -0.2"/><mass value="1"/>
  <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial>"""
SLIDE = """<joint name="slide" type="prismatic"><parent link="l0"/><child link="s"/><origin xyz="0.3 0 0"/>
  <axis xyz="1 0 0"/><limit lower="0" upper="0.1" effort="10" velocity="1"/></joint>"""


def test_a_locked_prismatic_joint_is_a_fixed_joint_at_its_value(tmp_path):
    """The Panda's fingers: locked at d, a prismatic joint is the same robot as a fixed joint d along its axis."""
    from bistiff.model.urdf_spatial import spatial_from_urdf

    (tmp_path / "locked.urdf").write_text(ARM.format(slide=SLIDE, j1="revolute", inertial1=INERTIAL1))
    fixed = SLIDE.replace('type="prismatic"', 'type="fixed"').replace('xyz="0.3 0 0"', 'xyz="0.37 0 0"')
    (tmp_path / "fixed.urdf").write_text(ARM.format(slide=fixed, j1="revolute", inertial1=INERTIAL1))
    ours = SpatialChain(spatial_from_urdf(tmp_path / "locked.urdf", "tcp", joints=["j0", "j1"],
                                          locked={"slide": 0.07}))
    model = pin.buildModelFromUrdf(str(tmp_path / "fixed.urdf"))  # the reference: pinocchio, no lock involved
    data = model.createData()
    for q, dq in (([0.3, -0.7], [1.0, 2.0]), ([2.0, 1.0], [-3.0, 0.5])):
        q, dq = np.array(q), np.array(dq)
        M = pin.crba(model, data, q)
        assert _rel(ours.M(q), np.triu(M) + np.triu(M, 1).T) < 1e-10
        assert _rel(ours.h(q, dq), pin.rnea(model, data, q, dq, np.zeros(2))) < 1e-10


@pytest.mark.parametrize("edit, kw, message", [
    ({}, {"joints": ["j0", "slide", "j1"]}, "joint 'slide' is prismatic: bistiff models revolute joints only"),
    ({}, {"joints": ["j0", "elbow"]}, "'elbow': no such moving joint in the URDF (joints: j0, slide, j1)"),
    ({}, {"joints": ["j0"], "locked": {"slide": 0.0, "j1": 0.0}},
     "robot.tcp_frame = 'tcp' moves with 'j0'"),  # all of it locked to j0: the TCP moves with j0, fine
    ({"inertial1": ""}, {"locked": {"slide": 0.0}, "joints": ["j0", "j1"]},
     "the link of joint 'j1' has no mass"),
    ({}, {"joints": ["j0", "j1"], "locked": {"j1": 0.0}}, "'j1' is also an actuated joint"),
])
def test_what_a_spatial_urdf_cannot_be_is_named(tmp_path, edit, kw, message):
    from bistiff.model.urdf import UrdfError
    from bistiff.model.urdf_spatial import spatial_from_urdf

    fields = {"slide": SLIDE, "j1": "revolute", "inertial1": INERTIAL1, **edit}
    (tmp_path / "a.urdf").write_text(ARM.format(**fields))
    if "moves with 'j0'" in message:  # not an error: with j1 locked, the TCP is on j0's link
        assert spatial_from_urdf(tmp_path / "a.urdf", "tcp", **kw).n == 1
        return
    with pytest.raises(UrdfError, match=message.replace("(", r"\(").replace(")", r"\)")):
        spatial_from_urdf(tmp_path / "a.urdf", "tcp", **kw)


CONTINUOUS = ARM.replace('type="{j1}"', 'type="continuous"').replace(
    '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>\n  <limit lower="-3" upper="3" effort="10" velocity="2"/>',
    '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>')


def _fixed_reference(tmp_path, slide: float, angle: float):
    """The ARM with the slide and j1 as fixed joints at their values: pinocchio's model, no lock involved."""
    fixed = SLIDE.replace('type="prismatic"', 'type="fixed"').replace('xyz="0.3 0 0"', f'xyz="{0.3 + slide} 0 0"')
    text = ARM.format(slide=fixed, j1="fixed", inertial1=INERTIAL1).replace(
        '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>', f'<origin xyz="0 0 0.1" rpy="0 {angle} 0"/><axis xyz="0 1 0"/>')
    (tmp_path / "ref.urdf").write_text(text)
    model = pin.buildModelFromUrdf(str(tmp_path / "ref.urdf"))
    return model, model.createData()


@pytest.mark.parametrize("j1, locked, angle", [
    ("continuous", {"slide": 0.05, "j1": 0.6}, 0.6),  # a locked continuous joint: (cos, sin) of its value
    ("revolute", {"slide": 0.05, "j1": -0.4}, -0.4),
    ("revolute", {"slide": 0.05}, 0.0),  # neither actuated nor given: locked at zero
])
def test_locked_revolute_and_continuous_joints_are_fixed_at_their_values(tmp_path, j1, locked, angle):
    from bistiff.model.urdf_spatial import spatial_from_urdf

    text = (CONTINUOUS if j1 == "continuous" else ARM).format(slide=SLIDE, j1=j1, inertial1=INERTIAL1)
    (tmp_path / "a.urdf").write_text(text)
    ours = SpatialChain(spatial_from_urdf(tmp_path / "a.urdf", "tcp", joints=["j0"], locked=locked))
    model, data = _fixed_reference(tmp_path, 0.05, angle)
    tcp = model.getFrameId("tcp")
    for q, dq in (([0.3], [1.0]), ([2.0], [-3.0])):
        q, dq = np.array(q), np.array(dq)
        assert _rel(ours.M(q), pin.crba(model, data, q)) < 1e-10
        assert _rel(ours.h(q, dq), pin.rnea(model, data, q, dq, np.zeros(1))) < 1e-10
        pin.framesForwardKinematics(model, data, q)
        assert _rel(ours.tcp(q)[0], data.oMf[tcp].translation) < 1e-10


def test_limits_read_from_the_urdf_and_inf_where_it_gives_none(tmp_path):
    """velocity / effort as written (0.5 < 1 included); a continuous joint without <limit>, or with zeros: inf."""
    from bistiff.model.urdf_spatial import spatial_from_urdf

    text = CONTINUOUS.format(slide=SLIDE, j1="continuous", inertial1=INERTIAL1).replace(
        'effort="10" velocity="2"', 'effort="0.75" velocity="0.5"', 1)
    (tmp_path / "a.urdf").write_text(text)
    p = spatial_from_urdf(tmp_path / "a.urdf", "tcp", joints=["j0", "j1"], locked={"slide": 0.0})
    assert p.velocity == (0.5, math.inf) and p.effort == (0.75, math.inf)
    assert p.lower == (-3.0, -math.inf) and p.upper == (3.0, math.inf)
    zero = text.replace('<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>',
                        '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit effort="0" velocity="0"/>')
    (tmp_path / "z.urdf").write_text(zero)  # zero written for "none", as exporters do
    p = spatial_from_urdf(tmp_path / "z.urdf", "tcp", joints=["j0", "j1"], locked={"slide": 0.0})
    assert p.velocity == (0.5, math.inf) and p.effort == (0.75, math.inf)
