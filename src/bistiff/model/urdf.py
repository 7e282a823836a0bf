"""A planar serial chain read from a URDF file (``[robot] urdf = "arm.urdf"``).

Parsed with pinocchio's URDF reader (the ``pin`` wheel: urdfdom, the ROS reference parser, in C++), which
also gives an independent rigid-body model that the tests compare bistiff's M(q) and h(q, dq) with. The
file must describe what bistiff models, else it is refused with a one-line message naming the element:

- a fixed base and a serial chain of revolute (or continuous) joints, fixed joints allowed in between
  (their links are merged into the moving link they hang from); no prismatic, floating, planar or other joint,
  no branch;
- every joint axis parallel to the first one, pointing the same way, and perpendicular to the URDF's z
  (gravity is along -z, so the chain moves in a vertical plane);
- at the zero configuration (bistiff's q = 0) every link hangs straight down: the next joint (or the TCP
  frame for the last link) lies along -z from its joint, and so does the link's centre of mass;
- every moving link with an ``<inertial>`` (mass > 0).

Mapped per moving link: the mass; the length, from its joint to the next joint's origin (the last link: to
``tcp_frame``, whose speed is v_TCP); the centre of mass's distance from its joint; the inertia about the
centre of mass about the joint axis. Offsets along the joint axis do not change the planar motion and are
ignored. bistiff's angles are the URDF's (positive about the joint axis), its plane's horizontal axis is
z x axis.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.files import read_limited
from bistiff.params import ChainParams, LinkParams

__all__ = ["UrdfError", "PlanarGeometryError", "chain_from_urdf", "pinocchio_model", "pinocchio_q", "resolve_package",
           "joint_kind", "joint_axis", "REVOLUTE"]

TOL = 1e-9  # m (relative to the link's size) and rad: what counts as on the line, parallel, hanging

REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
            "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_KIND = {"PX": "prismatic", "PY": "prismatic", "PZ": "prismatic", "PrismaticUnaligned": "prismatic",
         "FreeFlyer": "floating", "Planar": "planar", "Spherical": "spherical", "SphericalZYX": "spherical",
         "Translation": "translation", "Mimic": "mimic", "Helical": "helical"}


def joint_kind(joint: Any) -> str:
    """A pinocchio joint model's kind as URDF names it ("prismatic", "floating", ...; its own name otherwise)."""
    short = joint.shortname()
    return _KIND.get(short.removeprefix("JointModel"), short)


MAX_URDF_BYTES = 50_000_000  # a URDF (meshes are separate files; the Panda's is about 30 kB)


class UrdfError(ValueError):
    """The URDF is not a chain bistiff models (the message names the element)."""


class PlanarGeometryError(UrdfError):
    """The URDF's chain is not planar (axes, offsets): the planar reader refuses it, the spatial one reads it."""


def resolve_package(uri: str) -> Path:
    """The file of a ``package://name/rest`` URI: in an installed wheel that ships ROS package ``name``.

    Looked up in each site-packages folder's ``cmeel.prefix/share/name`` and ``cmeel.prefix/share/*/robots/name``
    (the layout of ``example-robot-data`` and the other cmeel wheels), then in ``ROS_PACKAGE_PATH``'s folders.
    UrdfError naming the package when none ships it.
    """
    import os
    import site
    import sys

    rest = uri.removeprefix("package://")
    package, _, inside = rest.partition("/")
    roots = [Path(p) / "cmeel.prefix" / "share" for p in [*site.getsitepackages(), site.getusersitepackages(),
                                                            *sys.path] if p]
    candidates = []
    for root in dict.fromkeys(roots):
        candidates += [root / package, *sorted(root.glob(f"*/robots/{package}"))]
    candidates += [Path(d) / package for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    for folder in candidates:
        if (folder / inside).is_file():
            return folder / inside
    raise UrdfError(f"robot.urdf = '{uri}': no installed package ships '{package}' with '{inside}' (for the robots of "
                    "example-robot-data: pip install example-robot-data)")


def pinocchio_model(path: str | Path) -> Any:
    """The pinocchio Model of a URDF file (fixed base), or UrdfError."""
    import pinocchio as pin  # the pin wheel: imported only when a URDF is read

    path = Path(path)
    try:
        read_limited(path, "robot.urdf", MAX_URDF_BYTES)  # a folder, a device, a huge file: refused unread
    except FileNotFoundError:
        raise UrdfError(f"robot.urdf = '{path}': no such file") from None
    except ValueError as exc:
        raise UrdfError(f"robot.urdf = '{path}': {str(exc).split(': ', 2)[-1]}") from None
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfError(f"robot.urdf = '{path}': not XML ({exc})") from None
    parents: dict[str, str] = {}
    for j in root.findall("joint"):  # a link with two parent joints closes a loop
        child = j.find("child")
        link = child.get("link", "?") if child is not None else "?"
        if link in parents:
            raise UrdfError(f"robot.urdf: link '{link}' is the child of joints '{parents[link]}' and "
                            f"'{j.get('name', '?')}': a closed chain (bistiff models serial chains)")
        parents[link] = j.get("name", "?")
    try:
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UrdfError(f"robot.urdf = '{path}': not a URDF the parser reads ({first})") from None


def _tree(path: Path) -> ET.Element:
    root = ET.parse(path).getroot()
    if root.tag != "robot":
        raise UrdfError(f"robot.urdf = '{path}': the root element is <{root.tag}>, not <robot>")
    return root


def _check_xml(root: ET.Element) -> dict[str, str]:
    """Element-level checks pinocchio's model no longer shows; returns child link -> its joint's name."""
    children: dict[str, list[str]] = {}
    parent_of: dict[str, str] = {}
    for j in root.findall("joint"):
        name, kind = j.get("name", "?"), j.get("type", "?")
        if kind in ("prismatic", "floating", "planar"):
            raise UrdfError(f"joint '{name}' is {kind}: bistiff models revolute joints only (lock it: robot.locked)")
        if kind not in ("revolute", "continuous", "fixed"):
            raise UrdfError(f"joint '{name}' has type '{kind}': bistiff models revolute joints only")
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            raise UrdfError(f"joint '{name}': needs a <parent> and a <child> link")
        children.setdefault(p.get("link", "?"), []).append(name)
        parent_of[c.get("link", "?")] = name
    for link, joints in children.items():
        if len(joints) > 1:
            raise UrdfError(f"link '{link}' has {len(joints)} child joints ({', '.join(repr(j) for j in joints)}): "
                            "bistiff models serial chains only")
    return parent_of


def chain_from_urdf(path: str | Path, tcp_frame: str, gravity: float = 9.81) -> ChainParams:
    """The ChainParams of a planar serial chain in a URDF (module docstring), or UrdfError naming the element."""
    import pinocchio as pin

    path = Path(path)
    model = pinocchio_model(path)
    root = _tree(path)
    parent_of = _check_xml(root)
    moving = list(range(1, model.njoints))
    if not moving:
        raise UrdfError(f"robot.urdf = '{path}': no revolute joint (a chain needs at least one)")
    _check_joints(model, root, parent_of, moving)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    a = _common_axis(model, data, moving)
    tcp = _tcp(model, data, tcp_frame, moving[-1])
    origins = [data.oMi[i].translation for i in moving] + [tcp]
    child_of = {joint: link for link, joint in parent_of.items()}
    links = []
    for k, i in enumerate(moving):
        name = child_of.get(model.names[i], model.names[i])  # the moving link (frames on fixed joints merged in)
        where = f"joint '{model.names[moving[k + 1]]}'" if k + 1 < len(moving) else f"frame '{tcp_frame}'"
        links.append(_link(model, data, i, name, where, origins[k + 1] - origins[k], a))
    try:
        return ChainParams(links=tuple(links), gravity=gravity)
    except ValueError as exc:  # beyond what bistiff builds (MAX_LINKS), a gravity out of range
        raise UrdfError(f"robot.urdf = '{path}': {exc}") from None


def _check_joints(model: Any, root: Any, parent_of: dict[str, str], moving: list[int]) -> None:
    """Revolute joints in a serial chain, every moving link with an <inertial>; else UrdfError."""
    for i in moving:
        if model.joints[i].shortname() not in REVOLUTE:
            raise UrdfError(f"joint '{model.names[i]}' is {joint_kind(model.joints[i])}: bistiff models revolute "
                            "joints only (lock it: robot.locked)")
        if model.parents[i] != i - 1:
            raise UrdfError(f"joint '{model.names[i]}' hangs from joint '{model.names[model.parents[i]]}', not from "
                            f"'{model.names[i - 1]}': bistiff models serial chains only")
    moving_joints = {j.get("name") for j in root.findall("joint") if j.get("type") in ("revolute", "continuous")}
    for link in root.findall("link"):  # a moving link needs its inertia; a frame on a fixed joint (a TCP) not
        name = link.get("name", "?")
        if parent_of.get(name) in moving_joints and link.find("inertial") is None:
            raise UrdfError(f"link '{name}' has no <inertial>: bistiff needs its mass, centre of mass and inertia")


def _common_axis(model: Any, data: Any, moving: list[int]) -> np.ndarray:
    """The joints' common horizontal axis (unit), or UrdfError naming the joint that is not on it."""
    axes = [data.oMi[i].rotation @ joint_axis(model.joints[i]) for i in moving]
    a = axes[0] / np.linalg.norm(axes[0])
    if abs(a @ _Z) > TOL:
        raise PlanarGeometryError(f"joint '{model.names[1]}': axis {_vec(a)} is not horizontal (gravity is along the "
                                  "URDF's -z; the chain must move in a vertical plane)")
    for i, ax in zip(moving[1:], axes[1:], strict=True):
        ax = ax / np.linalg.norm(ax)
        if np.linalg.norm(np.cross(ax, a)) > TOL:
            raise PlanarGeometryError(f"joint '{model.names[i]}': axis {_vec(ax)} is not parallel to joint "
                            f"'{model.names[1]}''s {_vec(a)}: bistiff models planar chains only")
        if ax @ a < 0:
            raise PlanarGeometryError(f"joint '{model.names[i]}': axis {_vec(ax)} points against joint "
                                      f"'{model.names[1]}''s {_vec(a)}: flip it (and the sign of its angle)")
    return a


def _link(model: Any, data: Any, i: int, name: str, where: str, reach: np.ndarray, a: np.ndarray) -> LinkParams:
    """Joint i's link hanging straight down to ``where`` (``reach`` away), its c.o.m. on that line."""
    d = _planar(reach, a)
    length = -d @ _Z
    if length <= 0 or np.linalg.norm(d + length * _Z) > TOL * max(1.0, abs(length)):
        raise PlanarGeometryError(f"link '{name}': at the zero configuration {where} is not straight below joint "
                        f"'{model.names[i]}' (offset {_vec(d)} m in the plane; bistiff's q = 0 hangs along -z)")
    inertia = model.inertias[i]
    if inertia.mass <= 0:
        raise UrdfError(f"link '{name}': mass {inertia.mass:g} kg (bistiff needs a positive mass)")
    c = _planar(data.oMi[i].rotation @ inertia.lever, a)
    com = -c @ _Z
    if np.linalg.norm(c + com * _Z) > TOL * max(1.0, length):
        raise PlanarGeometryError(f"link '{name}': its centre of mass is {np.linalg.norm(c + com * _Z):.3g} m off "
                                  f"the line from joint '{model.names[i]}' down to {where}")
    R = data.oMi[i].rotation
    inertia_axis = float(a @ (R @ inertia.inertia @ R.T) @ a)
    try:
        com = 0.0 if abs(com) < TOL else (length if abs(com - length) < TOL else com)  # round-off at the ends
        return LinkParams(mass=float(inertia.mass), length=float(length), inertia=inertia_axis, com=float(com),
                          label=f"link '{name}'")
    except ValueError as exc:
        raise UrdfError(str(exc)) from None


_Z = np.array([0.0, 0.0, 1.0])  # the URDF's up


def pinocchio_q(model: Any, q: Any) -> np.ndarray:
    """Pinocchio's configuration vector for bistiff's joint angles q (a continuous joint is (cos q, sin q))."""
    out = []
    for i, qi in zip(range(1, model.njoints), np.asarray(q, float).ravel(), strict=True):
        out += [math.cos(qi), math.sin(qi)] if model.joints[i].nq == 2 else [qi]
    return np.array(out)


def joint_axis(joint: Any) -> np.ndarray:
    """A joint model's axis in its own frame."""
    short = joint.shortname()
    if short.endswith(("RX", "RUBX")):
        return np.array([1.0, 0.0, 0.0])
    if short.endswith(("RY", "RUBY")):
        return np.array([0.0, 1.0, 0.0])
    if short.endswith(("RZ", "RUBZ")):
        return np.array([0.0, 0.0, 1.0])
    return np.asarray(joint.extract().axis, float).ravel()


def _tcp(model: Any, data: Any, frame: str, last: int) -> np.ndarray:
    names = [f.name for f in model.frames]
    if not model.existFrame(frame):
        shown = ", ".join(repr(n) for n in names if n not in ("universe", "root_joint"))
        raise UrdfError(f"robot.tcp_frame = '{frame}': no such frame in the URDF (frames: {shown})")
    f = model.frames[model.getFrameId(frame)]
    if f.parentJoint != last:
        raise UrdfError(f"robot.tcp_frame = '{frame}' moves with joint '{model.names[f.parentJoint]}', not with the "
                        f"last joint '{model.names[last]}'")
    return data.oMf[model.getFrameId(frame)].translation


def _planar(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The vector without its component along the joint axis a (offsets along it leave the planar motion)."""
    return v - (v @ a) * a


def _vec(v: Any) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in np.asarray(v, float)) + ")"
