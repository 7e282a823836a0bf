"""A spatial serial chain of revolute joints with any axes, as CasADi SX expressions.

The robot of a URDF: per joint its fixed transform from the parent link's frame (``origin`` xyz and rpy,
URDF's convention R = Rz(yaw) Ry(pitch) Rx(roll)) and its unit axis in its own frame; per link (the child of
a joint) its mass, centre of mass and inertia about the centre of mass in the link's frame; the TCP a fixed
frame on the last link. Gravity is a vector in the base frame (URDF: along -z).

Everything is in the base (world) frame: the joint axes z_i, the joint origins o_i, the centres of mass c_i.

    M(q) = the composite-rigid-body algorithm in the links' own frames (Featherstone's CRBA)
    h(q, dq) = the recursive Newton-Euler algorithm with ddq = 0, the base accelerating against gravity

The same attributes as the planar ``Chain`` (``q``, ``dq``, ``M_expr``, ``h_expr``, the energies, the TCP
position, Jacobian and velocity, the points of the chain), in three dimensions. The tests compare them with
pinocchio's CRBA, RNEA and frame velocities on random chains, and the planar paper chain written this way
with ``Chain``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from bistiff.model.functions import ChainFunctions
from bistiff.params import ChainParams

__all__ = ["SpatialJoint", "SpatialLink", "SpatialChainParams", "SpatialChain", "rpy_matrix", "from_planar", "Vec3"]

Vec3 = tuple[float, float, float]


def rpy_matrix(rpy: Vec3) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True, kw_only=True)
class SpatialJoint:
    """A revolute joint: its frame from the parent link's (``xyz``, m; ``rpy``, rad) and its axis there."""

    name: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        a = np.asarray(self.axis, float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
            raise ValueError(f"joint {self.name!r}: axis = {self.axis}: must be a non-zero vector of 3 numbers")
        object.__setattr__(self, "axis", tuple(float(x) for x in a / np.linalg.norm(a)))


@dataclass(frozen=True, kw_only=True)
class SpatialLink:
    """A rigid link in its joint's frame: mass (kg), centre of mass (m), inertia about it (kg m^2, 3 x 3)."""

    name: str
    mass: float
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: tuple[Vec3, Vec3, Vec3] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        if not (self.mass > 0 and math.isfinite(self.mass)):
            raise ValueError(f"link {self.name!r}: mass = {self.mass}: must be > 0 kg")
        inertia = np.asarray(self.inertia, float)
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, atol=1e-12 * max(1.0, abs(inertia).max())):
            raise ValueError(f"link {self.name!r}: inertia must be a symmetric 3 x 3 matrix")
        if np.linalg.eigvalsh(inertia).min() < -1e-12 * max(1.0, abs(inertia).max()):
            raise ValueError(f"link {self.name!r}: inertia must be positive semi-definite")


@dataclass(frozen=True, kw_only=True)
class SpatialChainParams:
    """A serial chain: joint i carries link i; the TCP is ``tcp_xyz`` / ``tcp_rpy`` in the last link's frame."""

    joints: tuple[SpatialJoint, ...]
    links: tuple[SpatialLink, ...]
    tcp_xyz: Vec3 = (0.0, 0.0, 0.0)
    tcp_rpy: Vec3 = (0.0, 0.0, 0.0)
    gravity: Vec3 = (0.0, 0.0, -9.81)  # m/s^2, in the base frame
    names: tuple[str, ...] = field(default=(), compare=False)
    # the joints' limits (a URDF's <limit>; inf where none): position (rad), velocity (rad/s), effort (Nm)
    lower: tuple[float, ...] = ()
    upper: tuple[float, ...] = ()
    velocity: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not self.joints or len(self.joints) != len(self.links):
            raise ValueError(f"a chain needs one link per joint and at least one joint "
                             f"({len(self.joints)} joints, {len(self.links)} links)")
        for key, default in (("lower", -math.inf), ("upper", math.inf), ("velocity", math.inf), ("effort", math.inf)):
            values = getattr(self, key) or (default,) * self.n
            if len(values) != self.n:
                raise ValueError(f"{key}: {len(values)} limits for {self.n} joints")
            object.__setattr__(self, key, tuple(float(v) for v in values))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)


def _rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues' rotation about the unit ``axis`` by ``angle``: cos I + sin [k]x + (1 - cos) k k^T."""
    k = ca.SX(axis)
    kx = ca.vertcat(ca.horzcat(0, -axis[2], axis[1]), ca.horzcat(axis[2], 0, -axis[0]),
                    ca.horzcat(-axis[1], axis[0], 0))
    return ca.cos(angle) * ca.SX.eye(3) + ca.sin(angle) * kx + (1 - ca.cos(angle)) * (k @ k.T)


def _spread(v: ca.SX) -> ca.SX:
    """|v|^2 I - v v^T: the inertia of a unit point mass at v about the origin."""
    return ca.dot(v, v) * ca.SX.eye(3) - v @ v.T


class SpatialChain(ChainFunctions):
    """Symbolic link-side model of a spatial chain; expressions in the symbols ``q`` and ``dq``."""

    def __init__(self, params: SpatialChainParams, uncertain: ca.SX | None = None):
        """The chain's model; ``uncertain``: symbols of relative errors (3n) it is built with.

        Mass, inertia and com per link: each link's mass, inertia tensor and centre-of-mass offset times (1 + e)
        (a robustness sample's errors: ``bistiff.robustness.spec.plant_of``); its Functions then take them after
        (q, dq) as ``e``.
        """
        self.params = params
        n = self.n = params.n
        if uncertain is not None and uncertain.numel() != 3 * n:
            raise ValueError(f"uncertain: {uncertain.numel()} symbols for {n} links: must be 3 per link")
        self._e = uncertain
        self.parameters = ca.SX(0, 1) if uncertain is None else uncertain
        self.q = ca.SX.sym("q", n)
        self.dq = ca.SX.sym("dq", n)
        R, p = ca.SX.eye(3), ca.SX.zeros(3, 1)
        self.axes, self.origins, self.coms, self.rotations = [], [], [], []
        before, angle = ca.SX.eye(3), ca.SX(0)  # the frame before the last joint's rotation, and its angle
        for i, jt in enumerate(params.joints):
            p = p + R @ ca.SX(np.asarray(jt.xyz, float))
            if i and jt.rpy == (0.0, 0.0, 0.0) and jt.axis == params.joints[i - 1].axis:
                angle = angle + self.q[i]  # parallel to the joint before: one rotation by the sum of the angles
            else:  # (exact, and the planar chain's expressions: sin(q1 + q2), not products of sines)
                before, angle = R @ ca.SX(rpy_matrix(jt.rpy)), self.q[i]
            R = before @ _rotation(np.asarray(jt.axis), angle)
            self.origins.append(p)
            self.axes.append(R @ ca.SX(np.asarray(jt.axis)))
            self.rotations.append(R)
            self.coms.append(p + R @ self._com(i))
        self.tcp_expr = ca.densify(p + R @ ca.SX(np.asarray(params.tcp_xyz, float)))
        self.tcp_rotation_expr = R @ ca.SX(rpy_matrix(params.tcp_rpy))
        self.M_expr = self._mass_matrix()
        self.h_expr = self.inverse_dynamics(ca.SX.zeros(n))
        self.kinetic_expr = 0.5 * self.dq.T @ self.M_expr @ self.dq
        g = ca.SX(np.asarray(params.gravity, float))
        self.potential_expr = sum(-self._mass(k) * ca.dot(g, c) for k, c in enumerate(self.coms))
        self.points_expr = ca.densify(ca.horzcat(*self.origins, self.tcp_expr))  # the joints, then the TCP
        self.jacobian_expr = ca.jacobian(self.tcp_expr, self.q)
        self.tcp_velocity_expr = ca.densify(self.jacobian_expr @ self.dq)

    def _mass(self, k: int) -> float | ca.SX:
        """Link k's mass (kg), times (1 + its error) when uncertain."""
        m = self.params.links[k].mass
        return m if self._e is None else m * (1 + self._e[k])

    def _own_inertia(self, k: int) -> ca.SX:
        """Link k's inertia about its centre of mass in its own frame, times (1 + its error) when uncertain."""
        inertia = ca.SX(np.asarray(self.params.links[k].inertia, float))
        return inertia if self._e is None else inertia * (1 + self._e[self.n + k])

    def _com(self, k: int) -> ca.SX:
        """Link k's centre of mass in its own frame, times (1 + its error) when uncertain."""
        c = ca.SX(np.asarray(self.params.links[k].com, float))
        return c if self._e is None else c * (1 + self._e[2 * self.n + k])

    def _inertia(self, k: int) -> ca.SX:
        R = self.rotations[k]
        return R @ self._own_inertia(k) @ R.T

    def _mass_matrix(self) -> ca.SX:
        """M(q) by the composite-rigid-body algorithm in the links' own frames (Featherstone's CRBA).

        In its own frame a link's inertia is constant and a joint's axis too; the composite of links k..n is
        kept as its mass, first moment and inertia about joint k's origin, carried to the parent's frame by the
        joint's transform. The planar chain's entries come out as the planar composite formula's (constants
        for the inertias about the joints), where the base-frame Jacobian form carries cos^2 + sin^2 terms.
        """
        n, P = self.n, self.params
        moves = [(ca.SX(rpy_matrix(jt.rpy)) @ _rotation(np.asarray(jt.axis), self.q[i]),
                  ca.SX(np.asarray(jt.xyz, float))) for i, jt in enumerate(P.joints)]  # child frame in parent's
        composite: list = [None] * n
        mass, first, inertia = 0.0, ca.SX.zeros(3, 1), ca.SX.zeros(3, 3)
        for k in reversed(range(n)):
            c, m = self._com(k), self._mass(k)
            own = self._own_inertia(k) + m * _spread(c)
            if k + 1 < n:  # the composite of links k+1..n, from joint k+1's frame to joint k's
                E, r = moves[k + 1]
                h = E @ first
                inertia = (E @ inertia @ E.T + mass * _spread(r) + 2 * ca.dot(h, r) * ca.SX.eye(3) - h @ r.T
                           - r @ h.T)
                first = h + mass * r
            mass, first, inertia = mass + m, first + m * c, inertia + own
            composite[k] = (first, inertia)
        M = ca.SX.zeros(n, n)
        for j in range(n):
            z = ca.SX(np.asarray(P.joints[j].axis))
            first, inertia = composite[j]
            force, moment = ca.cross(z, first), inertia @ z  # unit acceleration of joint j, at rest
            M[j, j] = ca.dot(z, moment)
            for i in reversed(range(j)):
                E, r = moves[i + 1]
                force = E @ force
                moment = E @ moment + ca.cross(r, force)
                M[i, j] = M[j, i] = ca.dot(ca.SX(np.asarray(P.joints[i].axis)), moment)
        return M

    def inverse_dynamics(self, ddq: ca.SX) -> ca.SX:
        """Joint torques M(q) ddq + h(q, dq), by the recursive Newton-Euler algorithm in the base frame."""
        dq = self.dq
        w, al = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
        acc = -ca.SX(np.asarray(self.params.gravity, float))  # the base accelerating against gravity
        prev = ca.SX.zeros(3, 1)
        frames = []
        for i in range(self.n):
            o, z = self.origins[i], self.axes[i]
            acc = acc + ca.cross(al, o - prev) + ca.cross(w, ca.cross(w, o - prev))  # o_i is fixed on link i - 1
            al = al + z * ddq[i] + ca.cross(w, z * dq[i])
            w = w + z * dq[i]
            r = self.coms[i] - o
            frames.append((w, al, acc + ca.cross(al, r) + ca.cross(w, ca.cross(w, r))))
            prev = o
        tau = [ca.SX(0)] * self.n
        f_next, n_next = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
        for i in reversed(range(self.n)):
            w_i, al_i, a_c = frames[i]
            o, inertia = self.origins[i], self._inertia(i)
            f = self._mass(i) * a_c
            moment = inertia @ al_i + ca.cross(w_i, inertia @ w_i) + ca.cross(self.coms[i] - o, f) + n_next
            if i + 1 < self.n:
                moment = moment + ca.cross(self.origins[i + 1] - o, f_next)
            f_next, n_next = f + f_next, moment
            tau[i] = ca.dot(self.axes[i], moment)
        return ca.vertcat(*tau)


def from_planar(chain: ChainParams) -> SpatialChainParams:
    """The planar ``ChainParams`` as a spatial chain: the plane x-z, joints about -y, q = 0 hanging along -z.

    Planar angle phi (from the downward vertical, counter-clockwise seen with x right and z up) is a rotation
    about -y in three dimensions; each link's frame has the next joint at (0, 0, -l) and its centre of mass at
    (0, 0, -c); its inertia about the joint axis is the planar J.
    """
    joints, links, z = [], [], 0.0
    for i, lk in enumerate(chain.links):
        joints.append(SpatialJoint(name=f"joint{i + 1}", xyz=(0.0, 0.0, z), axis=(0.0, -1.0, 0.0)))
        inertia = ((lk.inertia, 0.0, 0.0), (0.0, lk.inertia, 0.0), (0.0, 0.0, 0.0))
        links.append(SpatialLink(name=f"link{i + 1}", mass=lk.mass, com=(0.0, 0.0, -lk.com_distance),
                                 inertia=inertia))
        z = -lk.length
    return SpatialChainParams(joints=tuple(joints), links=tuple(links), tcp_xyz=(0.0, 0.0, z),
                              gravity=(0.0, 0.0, -chain.gravity))
