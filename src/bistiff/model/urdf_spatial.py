"""A spatial chain read from a URDF file: the actuated joints of any axes, every other joint locked.

Parsed with pinocchio's URDF reader (``bistiff.model.urdf.pinocchio_model``). ``joints`` names the actuated
joints (default: every moving joint); every other joint is locked at ``locked[name]`` (default 0; a joint of
any type, e.g. a gripper's prismatic fingers) and its links merge into the link they hang from, as fixed
joints' do (pinocchio's reduced model). Refused with a message naming the element: an actuated joint that is
not revolute or continuous, a name that is no joint, actuated joints that are not one serial chain, an
actuated joint whose link (with what is locked to it) has no mass, a TCP frame that does not move with the
last actuated joint.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bistiff.model.spatial import SpatialChainParams, SpatialJoint, SpatialLink, Vec3
from bistiff.model.urdf import REVOLUTE, UrdfError, joint_axis, joint_kind, pinocchio_model

__all__ = ["spatial_from_urdf"]


def _reduced(model: Any, joints: list[str] | None, locked: dict[str, float]) -> Any:
    import pinocchio as pin

    names = list(model.names)[1:]
    for name in [*(joints or []), *locked]:
        if name not in names:
            raise UrdfError(f"robot.joints / locked: '{name}': no such moving joint in the URDF "
                            f"(joints: {', '.join(names)})")
    keep = [n for n in names if n not in locked] if joints is None else list(joints)
    both = sorted(set(keep) & set(locked))
    if both:
        raise UrdfError(f"robot.locked: '{both[0]}' is also an actuated joint")
    q = pin.neutral(model)
    lock = []
    for name in names:
        if name in keep:
            continue
        j = model.joints[model.getJointId(name)]
        value = float(locked.get(name, 0.0))
        q[j.idx_q:j.idx_q + j.nq] = [np.cos(value), np.sin(value)] if j.nq == 2 and j.nv == 1 else value
        lock.append(model.getJointId(name))
    return pin.buildReducedModel(model, lock, q) if lock else model


def _rows(m: Any) -> tuple[Vec3, Vec3, Vec3]:
    """A 3 x 3 matrix as three rows of three floats."""
    a = [tuple(float(x) for x in r) for r in np.asarray(m, float)]
    return (a[0][0], a[0][1], a[0][2]), (a[1][0], a[1][1], a[1][2]), (a[2][0], a[2][1], a[2][2])


def _finite(v: float) -> float:
    """A URDF limit, inf where the file gives none (pinocchio: a huge number or 0 for a missing velocity)."""
    v = float(v)
    return v if 0 < v < 1e15 else np.inf


def spatial_from_urdf(path: str | Path, tcp_frame: str, *, joints: list[str] | None = None,
                      locked: dict[str, float] | None = None) -> SpatialChainParams:
    """The URDF's chain of actuated joints as ``SpatialChainParams`` (module docstring)."""
    import pinocchio as pin

    model = _reduced(pinocchio_model(path), joints, dict(locked or {}))
    out_joints, out_links = [], []
    for i in range(1, model.njoints):
        name, jm = model.names[i], model.joints[i]
        if jm.shortname() not in REVOLUTE:
            raise UrdfError(f"robot.urdf: joint '{name}' is {joint_kind(jm)}: bistiff models revolute joints only "
                            "(an actuated joint must be revolute or continuous; lock it: robot.locked)")
        if model.parents[i] != i - 1:
            raise UrdfError(f"robot.urdf: joint '{name}' hangs from '{model.names[model.parents[i]]}', not from the "
                            "actuated joint before it: the actuated joints must form one serial chain")
        inertia = model.inertias[i]
        if not inertia.mass > 0:
            raise UrdfError(f"robot.urdf: the link of joint '{name}' has no mass (an <inertial> is missing)")
        placement = model.jointPlacements[i]
        out_joints.append(SpatialJoint(name=name, xyz=tuple(placement.translation),
                                       rpy=tuple(pin.rpy.matrixToRpy(placement.rotation)),
                                       axis=tuple(joint_axis(jm))))
        out_links.append(SpatialLink(name=f"{name} link", mass=float(inertia.mass), com=tuple(inertia.lever),
                                     inertia=_rows(inertia.inertia)))
    if not out_joints:
        raise UrdfError("robot.joints: no actuated joint")
    if not model.existFrame(tcp_frame):
        raise UrdfError(f"robot.tcp_frame = '{tcp_frame}': no such frame in the URDF")
    frame = model.frames[model.getFrameId(tcp_frame)]
    if frame.parentJoint != model.njoints - 1:
        raise UrdfError(f"robot.tcp_frame = '{tcp_frame}' moves with '{model.names[frame.parentJoint]}', not with "
                        f"the last actuated joint '{model.names[model.njoints - 1]}'")
    lower, upper, velocity, effort = [], [], [], []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        bounded = jm.nq == 1  # a continuous joint (cos, sin) has no position limit
        lower.append(float(model.lowerPositionLimit[jm.idx_q]) if bounded else -np.inf)
        upper.append(float(model.upperPositionLimit[jm.idx_q]) if bounded else np.inf)
        velocity.append(_finite(model.velocityLimit[jm.idx_v]))
        effort.append(_finite(model.effortLimit[jm.idx_v]))
    return SpatialChainParams(joints=tuple(out_joints), links=tuple(out_links), lower=tuple(lower),
                              upper=tuple(upper), velocity=tuple(velocity), effort=tuple(effort),
                              tcp_xyz=tuple(frame.placement.translation),
                              tcp_rpy=tuple(pin.rpy.matrixToRpy(frame.placement.rotation)),
                              gravity=tuple(model.gravity.linear), names=tuple(j.name for j in out_joints))
