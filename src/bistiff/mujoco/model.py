"""The MJCF model of a bistiff robot: the same equations, written for MuJoCo.

The chain lies in MuJoCo's x-z plane: link i is a body on a hinge about -y at its proximal joint, hanging
along -z at q = 0 (bistiff's ``e = (sin phi, -cos phi)`` with x to the right and z up), its centre of mass
``com`` from the joint, its mass and its inertia about the centre of mass about the hinge axis (the other two
principal moments equal to it: they carry no load in planar motion). Gravity is MuJoCo's -z at the chain's
``gravity``. The TCP is the site ``tcp`` at the last link's tip.

A BSA joint i adds its spring output psi_i as a **rotor on its own hinge fixed to the ground** (body
``rotor_i``, joint ``psi_i``) with rotational inertia J_s,i and a negligible mass on its axis. bistiff's
equations (eq. 1: Pi = blkdiag(B, M(q)), B = diag(J_s)) give the spring output a kinetic energy of
1/2 J_s dpsi^2 with dpsi relative to the ground, independently of the links: a rotor carried by link i-1
would add its mass to that link and see the link's angular velocity (Spong's reduced elastic-joint model
neglects both). A rotor on the ground matches bistiff's equations exactly; the export follows the equations,
not a hardware layout.

The spring torque K_i (theta_i - psi_i) is a ``position`` actuator on psi_i with kp = K_i whose control is
the motor angle theta_i, the integral of the velocity command, computed exactly by the replay at each step's
midpoint (a velocity-sourced motor has no dynamics of its own in bistiff's model: its angle is an input, not
a state MuJoCo should integrate). An SEA's spring is the same actuator on q_i; a VSA's has its gain k_i(t)
set at each step (eq. 10: the stiffness is a state driven by its own rate input).

Clutches, ``clutch = "ideal"``: per joint the brake is the joint equality ``brake_i`` (psi_i = constant) and the
coupling ``coupling_i`` (q_i - psi_i = constant, the constant taken at engagement), switched at the schedule's
instants (``eq_active``) with the softness ``solref``. ``clutch = "friction"`` (Section II-E): no equality;
the brake is ``frictionloss`` on psi_i and the coupling ``frictionloss`` on the fixed tendon
``coupling_i`` = q_i - psi_i, their capacities M_j(t) set at each step from the ramps, with
``noslip_iterations`` so that a sticking clutch sticks.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from bistiff.actuators.base import System
from bistiff.errors import ConfigError
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ActuatorKind

__all__ = ["MjcfOptions", "mjcf", "CLUTCH_MODELS", "ROTOR_MASS", "ExportError"]

CLUTCH_MODELS = ("ideal", "friction")
ROTOR_MASS = 1e-6  # kg, on the rotor's axis (MuJoCo needs a positive mass; on the axis gravity has no moment)
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)  # impedance of the friction constraints: nearly hard throughout
LINK_RADIUS = 0.015  # m, drawn geometry only (contacts are off)


class ExportError(ConfigError):
    """A robot or an option the MJCF export cannot express (bad input, not a bug: exit code 2)."""


@dataclass(frozen=True)
class MjcfOptions:
    """What the export leaves open: the time step, the constraints' softness, the clutch model."""

    timestep: float = 1e-4
    # the clutch constraints' time constant [s] and damping ratio; None: twice the time step, MuJoCo's floor
    solref: tuple[float, float] | None = None
    noslip_iterations: int = 20
    clutch: str = "ideal"
    integrator: str = "RK4"

    def __post_init__(self) -> None:
        if not (isinstance(self.timestep, (int, float)) and np.isfinite(self.timestep)
                and 1e-7 <= self.timestep <= 1e-2):
            raise ExportError(f"timestep = {self.timestep!r}: must be in [1e-7, 1e-2] s")
        if self.solref is None:
            object.__setattr__(self, "solref", (2.0 * self.timestep, 1.0))
        if self.clutch not in CLUTCH_MODELS:
            raise ExportError(f"clutch = {self.clutch!r}: must be one of {', '.join(CLUTCH_MODELS)}")
        if self.solref is None:  # an internal invariant, not bad input
            raise AssertionError("expected self.solref is not None")
        tc, ratio = self.solref
        if not (np.isfinite(tc) and tc >= 2 * self.timestep and np.isfinite(ratio) and ratio > 0):
            raise ExportError(f"solref = {self.solref!r}: the time constant must be >= 2 timesteps "
                              f"({2 * self.timestep:g} s; MuJoCo's own floor) and the damping ratio > 0")
        if not (isinstance(self.noslip_iterations, int) and 0 <= self.noslip_iterations <= 1000):
            raise ExportError(f"noslip_iterations = {self.noslip_iterations!r}: must be an integer in [0, 1000]")


def _num(x: float) -> str:
    return f"{float(x):.17g}"


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _values(system: System, name: str) -> np.ndarray:
    """A plain system's actuator parameter per joint (a designed one has symbols: export a plain one)."""
    if system.design_parameters or system.uncertain:
        raise ExportError(f"a {system.kind} with design or error states: export the plain system with their values "
                          "(Experiment.system_with)")
    return np.asarray(getattr(getattr(system, "params"), name), float)  # noqa: B009 (each kind has its own params)


def _quat(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF's roll-pitch-yaw as MuJoCo's quaternion (w, x, y, z)."""
    import mujoco
    from bistiff.model.spatial import rpy_matrix

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, rpy_matrix(rpy).ravel())
    return q


def _el(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    """A child element, its attributes in the order given."""
    return ET.SubElement(parent, tag, attrs)


@dataclass(frozen=True)
class _Body:
    """One link's body: its frame in its parent's, its hinge, its inertial element and its drawn geometry."""

    frame: dict[str, str]
    axis: str
    inertial: dict[str, str]
    geom: dict[str, str]


def _bodies(system: System) -> tuple[list[_Body], dict[str, str]]:
    """The chain's bodies and the TCP site's attributes (in the last link's frame).

    Spatial: each body's pos and quat the URDF origin of its joint, the link's inertia about its centre of mass
    (``fullinertia``). Planar: link i hangs from the last one's tip along -z on a hinge about -y.
    """
    chain = system.chain_params
    if isinstance(chain, SpatialChainParams):
        bodies = []
        for jt, lk in zip(chain.joints, chain.links, strict=True):
            inertia = np.asarray(lk.inertia, float)
            full = _vec(inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
            bodies.append(_Body({"pos": _vec(*jt.xyz), "quat": _vec(*_quat(jt.rpy))}, _vec(*jt.axis),
                                {"pos": _vec(*lk.com), "mass": _num(lk.mass), "fullinertia": full},
                                {"type": "sphere", "size": _num(2 * LINK_RADIUS)}))
        return bodies, {"pos": _vec(*chain.tcp_xyz), "quat": _vec(*_quat(chain.tcp_rpy))}
    bodies = []
    for i, link in enumerate(chain.links):
        moment = max(float(link.inertia), 1e-12)
        bodies.append(_Body({"pos": "0 0 0" if i == 0 else _vec(0, 0, -chain.links[i - 1].length)}, "0 -1 0",
                            {"pos": _vec(0, 0, -link.com_distance), "mass": _num(link.mass),
                             "diaginertia": _vec(moment, moment, moment)},
                            {"type": "capsule", "fromto": _vec(0, 0, 0, 0, 0, -link.length),
                             "size": _num(LINK_RADIUS)}))
    return bodies, {"pos": _vec(0, 0, -chain.links[-1].length)}


def _links(world: ET.Element, system: System) -> None:
    """The chain as nested bodies ``link1..n`` on hinges ``q1..n``, the TCP site ``tcp`` in the last one."""
    bodies, tcp = _bodies(system)
    parent = world
    for i, b in enumerate(bodies, 1):
        parent = _el(parent, "body", name=f"link{i}", **b.frame)
        _el(parent, "joint", name=f"q{i}", type="hinge", axis=b.axis)
        _el(parent, "inertial", **b.inertial)
        _el(parent, "geom", **b.geom, rgba="0.3 0.4 0.7 1")
    _el(parent, "site", name="tcp", **tcp, size="0.02")


def _friction(opts: MjcfOptions) -> dict[str, str]:
    """The friction constraints' softness: the same time constant as the equalities, impedance near 1."""
    if opts.solref is None:  # an internal invariant, not bad input
        raise AssertionError("expected opts.solref is not None")
    return {"solreffriction": _vec(*opts.solref), "solimpfriction": _vec(*SOLIMP)}


def _rotors(world: ET.Element, system: System, opts: MjcfOptions) -> None:
    for i, js in enumerate(_values(system, "spring_inertia"), 1):
        body = _el(world, "body", name=f"rotor{i}", pos=_vec(0, 0.1 * i, 0))
        _el(body, "joint", name=f"psi{i}", type="hinge", axis="0 -1 0", **_friction(opts))
        _el(body, "inertial", pos="0 0 0", mass=_num(ROTOR_MASS), diaginertia=_vec(js, js, js))
        _el(body, "geom", type="cylinder", fromto="0 -0.01 0 0 0.01 0", size="0.05", rgba="0.8 0.5 0.2 1")


def _clutches(root: ET.Element, system: System, opts: MjcfOptions) -> None:
    n = system.n
    if opts.clutch == "friction":
        tendon = _el(root, "tendon")
        for i in range(1, n + 1):
            fixed = _el(tendon, "fixed", name=f"coupling{i}", **_friction(opts))
            _el(fixed, "joint", joint=f"q{i}", coef="1")
            _el(fixed, "joint", joint=f"psi{i}", coef="-1")
        return
    if opts.solref is None:  # an internal invariant, not bad input
        raise AssertionError("expected opts.solref is not None")
    soft = {"solref": _vec(*opts.solref), "solimp": _vec(*SOLIMP)}
    equality = _el(root, "equality")
    for i in range(1, n + 1):
        _el(equality, "joint", name=f"brake{i}", joint1=f"psi{i}", polycoef="0 0 0 0 0", active="false", **soft)
        _el(equality, "joint", name=f"coupling{i}", joint1=f"q{i}", joint2=f"psi{i}", polycoef="0 1 0 0 0",
            active="false", **soft)


def _actuators(root: ET.Element, system: System) -> None:
    n = system.n
    if system.kind == ActuatorKind.BSA:
        joints, gains = [f"psi{i}" for i in range(1, n + 1)], _values(system, "stiffness")
    elif system.kind == ActuatorKind.SEA:
        joints, gains = [f"q{i}" for i in range(1, n + 1)], _values(system, "stiffness")
    elif system.kind == ActuatorKind.VSA:  # the gain is the stiffness state, set at each step
        joints, gains = [f"q{i}" for i in range(1, n + 1)], np.zeros(n)
    else:
        raise ExportError(f"a {system.kind} robot: the MuJoCo export writes BSA, SEA and VSA robots (a rigid "
                          "velocity source is a kinematic input, not a force MuJoCo applies)")
    actuator = _el(root, "actuator")
    for i, (j, k) in enumerate(zip(joints, gains, strict=True), 1):
        _el(actuator, "position", name=f"spring{i}", joint=j, kp=_num(k))


def _gravity(system: System) -> str:
    g = system.chain_params.gravity
    return _vec(*g) if isinstance(g, tuple) else _vec(0, 0, -g)


def mjcf(system: System, options: MjcfOptions | None = None, *, title: str = "bistiff") -> str:
    """The stand-alone MJCF text of ``system`` (``python -m mujoco.viewer --mjcf model.xml`` opens it)."""
    opts = options or MjcfOptions()
    hybrid = system.kind == ActuatorKind.BSA
    if opts.clutch == "friction" and not hybrid:
        raise ExportError(f"clutch = 'friction' on a {system.kind}: only a BSA has clutches")
    root = ET.Element("mujoco", {"model": title})
    root.append(ET.Comment(" written by bistiff.mujoco: the robot of bistiff's equations (docs/mujoco.md) "))
    _el(root, "compiler", angle="radian", autolimits="true")
    option = _el(root, "option", timestep=_num(opts.timestep), gravity=_gravity(system), integrator=opts.integrator,
                 noslip_iterations=str(opts.noslip_iterations if opts.clutch == "friction" else 0))
    _el(option, "flag", contact="disable")
    _el(_el(root, "default"), "geom", contype="0", conaffinity="0")
    world = _el(root, "worldbody")
    _el(world, "light", pos="0 -2 1", dir="0 1 -0.5")
    _links(world, system)
    if hybrid:
        _rotors(world, system, opts)
        _clutches(root, system, opts)
    _actuators(root, system)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
