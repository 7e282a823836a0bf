"""Replay a plan's controls and clutch schedule in MuJoCo: the second opinion on bistiff's own simulators.

The motion is stepped in segments between breakpoints (control intervals, the schedule's switches and, on
friction clutches, the capacity ramps' corners), each in equal steps no longer than the time step, so
that every switch falls on a step boundary. Per step the spring actuators get the motor angles theta(t) at the
step's midpoint (the exact integral of the piecewise-constant velocity command; with a motor lag, of the lagged
velocity, a state advanced exactly), a VSA's gains its stiffness
k(t) there, friction clutches their capacities M_j(t) there. At a switch of an ideal schedule the joint
equalities of the new mode are activated with their constants taken from the state at that instant.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.mujoco.model import ExportError, MjcfOptions, mjcf
from bistiff.params import ActuatorKind
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Segment, Trajectory

__all__ = ["MujocoReplay", "replay", "mujoco_module", "MujocoMissing", "RECORD_PER_INTERVAL"]

RECORD_PER_INTERVAL = 10  # samples written per control interval (every step is simulated)


class MujocoMissing(RuntimeError):
    """The ``mujoco`` package is not installed or does not load, or it refuses the exported model."""


def mujoco_module():
    """``import mujoco``, or MujocoMissing naming what to install."""
    try:
        import mujoco
    except Exception as exc:  # an ImportError, or a broken wheel (an OSError of its shared library)
        raise MujocoMissing(f"MuJoCo is not available ({type(exc).__name__}: {exc}); install it with "
                            "`pip install mujoco` (`make` does)") from None
    return mujoco


@dataclass(frozen=True)
class MujocoReplay:
    """What MuJoCo made of a plan: its motion, the model it ran and how."""

    trajectory: Trajectory
    xml: str
    options: MjcfOptions
    wall_seconds: float
    mujoco_version: str
    steps: int
    meta: dict = field(default_factory=dict)

    @property
    def v_tcp(self) -> float:
        """MuJoCo's final TCP speed (m/s)."""
        return self.trajectory.final("v_tcp")


class _Robot:
    """The compiled model, its addresses and the state of the motors (theta, a VSA's k)."""

    def __init__(self, mujoco, system: System, xml: str, x0: np.ndarray):
        self.mj, self.system, self.n = mujoco, system, system.n
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:  # not the user's input: the export or the installed MuJoCo
            raise MujocoMissing(f"MuJoCo refused the exported model ({' '.join(str(exc).split())}); MuJoCo "
                                f"{mujoco.__version__}") from None
        self.data = mujoco.MjData(self.model)
        self.bsa = system.kind == ActuatorKind.BSA
        self.vsa = system.kind == ActuatorKind.VSA
        state = dict(zip(system.state_names, np.asarray(x0, float), strict=False))
        self.theta = np.array([state[f"theta{i}"] for i in range(1, self.n + 1)])
        self.lag = system.motor_lag  # the motor velocities omega follow their commands: advanced exactly
        self.omega = np.array([state[f"omega{i}"] for i in range(1, self.n + 1)]) if self.lag > 0 else None
        self.k = np.array([state[f"k{i}"] for i in range(1, self.n + 1)]) if self.vsa else None
        idx = range(1, self.n + 1)
        joints = [f"q{i}" for i in idx] + ([f"psi{i}" for i in idx] if self.bsa else [])
        self.qadr = {j: int(self.model.jnt_qposadr[self.model.joint(j).id]) for j in joints}
        self.vadr = {j: int(self.model.jnt_dofadr[self.model.joint(j).id]) for j in joints}
        for j in joints:
            self.data.qpos[self.qadr[j]] = state[j]
            self.data.qvel[self.vadr[j]] = state["d" + j]
        self.tcp = self.model.site("tcp").id
        self.mj.mj_forward(self.model, self.data)

    def value(self, joint: str) -> float:
        return float(self.data.qpos[self.qadr[joint]])

    def rate(self, joint: str) -> float:
        return float(self.data.qvel[self.vadr[joint]])

    def engage(self, mode: Mode) -> None:
        """Activate the joint equalities of an ideal mode, their constants from the current state."""
        for i, c in enumerate(mode.clutches, 1):
            brake, coupling = self.model.equality(f"brake{i}").id, self.model.equality(f"coupling{i}").id
            self.data.eq_active[brake] = c is Clutch.DEC
            self.data.eq_active[coupling] = c is Clutch.SEA
            self.model.eq_data[brake, 0] = self.value(f"psi{i}")
            self.model.eq_data[coupling, 0] = self.value(f"q{i}") - self.value(f"psi{i}")

    def drive(self, theta: np.ndarray, k: np.ndarray | None) -> None:
        self.data.ctrl[:self.n] = theta
        if k is not None:  # a VSA: the position actuator's gain is the stiffness state
            self.model.actuator_gainprm[:self.n, 0] = k
            self.model.actuator_biasprm[:self.n, 1] = -k

    def grip(self, capacity: np.ndarray) -> None:
        """Friction clutches: brake j on psi's dof, coupling j on the tendon q - psi (order of clutch_names)."""
        for i in range(self.n):
            self.model.dof_frictionloss[self.vadr[f"psi{i + 1}"]] = capacity[2 * i]
            self.model.tendon_frictionloss[i] = capacity[2 * i + 1]

    def sample(self, u: np.ndarray) -> dict[str, float]:
        """The state as bistiff's trajectory columns name it (those MuJoCo has)."""
        out: dict[str, float] = {}
        idx = range(1, self.n + 1)
        out |= {f"theta{i}": float(self.theta[i - 1]) for i in idx}
        if self.omega is not None:
            out |= {f"omega{i}": float(self.omega[i - 1]) for i in idx}
        if self.vsa:
            if self.k is None:  # an internal invariant, not bad input
                raise AssertionError("expected self.k is not None")
            out |= {f"k{i}": float(self.k[i - 1]) for i in idx}
        if self.bsa:
            out |= {f"psi{i}": self.value(f"psi{i}") for i in idx}
        out |= {f"q{i}": self.value(f"q{i}") for i in idx}
        if self.bsa:
            out |= {f"dpsi{i}": self.rate(f"psi{i}") for i in idx}
        out |= {f"dq{i}": self.rate(f"q{i}") for i in idx}
        out |= {name: float(v) for name, v in zip(self.system.input_names, u, strict=True)}
        vel = np.zeros(6)
        self.mj.mj_objectVelocity(self.model, self.data, self.mj.mjtObj.mjOBJ_SITE, self.tcp, vel, 0)
        pos = self.data.site_xpos[self.tcp]
        if self.system.spatial:  # the URDF's frame, z up
            out |= {f"tcp_{a}": float(pos[j]) for j, a in enumerate("xyz")}
            out |= {f"tcp_v{a}": float(vel[3 + j]) for j, a in enumerate("xyz")}
            out["v_tcp"] = float(np.linalg.norm(vel[3:]))
        else:  # the plane x-z as bistiff's x-y
            out |= {"tcp_x": float(pos[0]), "tcp_y": float(pos[2]), "tcp_vx": float(vel[3]), "tcp_vy": float(vel[5]),
                    "v_tcp": float(np.hypot(vel[3], vel[5]))}
        return out


def _breakpoints(controls: Controls, schedule: Schedule | None, commands: ClutchCommands | None) -> np.ndarray:
    t0, tf = float(controls.times[0]), float(controls.times[-1])
    pts = [np.asarray(controls.times, float)]
    if schedule is not None:
        pts.append(np.asarray(schedule.times, float))
    if commands is not None:
        pts.append(commands.breakpoints())
    cuts = np.unique(np.concatenate(pts))
    cuts = cuts[(cuts >= t0) & (cuts <= tf)]
    keep = np.concatenate([[True], np.diff(cuts) > 1e-12 * max(1.0, tf)])
    return cuts[keep]


@dataclass
class _Record:
    """The samples written so far: times, bistiff-named columns, the mode at each, the segments."""

    t: list[float] = field(default_factory=list)
    rows: list[dict[str, float]] = field(default_factory=list)
    labels: list = field(default_factory=list)
    segments: list[Segment] = field(default_factory=list)

    def add(self, t: float, robot: _Robot, u: np.ndarray, mode, motor: tuple) -> None:
        """A sample at ``t`` with the motor state ``motor`` there (theta, k, omega; not the segment's start's)."""
        held = robot.theta, robot.k, robot.omega
        robot.theta, robot.k, robot.omega = motor
        self.t.append(float(t))
        self.rows.append(robot.sample(u))
        self.labels.append(mode)
        robot.theta, robot.k, robot.omega = held

    def trajectory(self) -> Trajectory:
        names = list(self.rows[0])
        return Trajectory(t=np.array(self.t), columns={k: np.array([r[k] for r in self.rows]) for k in names},
                          mode=tuple(self.labels), segments=tuple(self.segments), events=(),
                          meta={"engine": "mujoco"})


def _segment(robot: _Robot, a: float, b: float, u: np.ndarray, opts: MjcfOptions, commands: ClutchCommands | None,
             mode, rec: _Record) -> int:
    """Step [a, b] with the command u held; the motor state advanced exactly; returns the steps taken."""
    n_steps = max(1, math.ceil((b - a) / opts.timestep - 1e-9))
    h = (b - a) / n_steps
    robot.model.opt.timestep = h
    every = max(1, n_steps // RECORD_PER_INTERVAL)
    ut, uk = u[:robot.n], (u[robot.n:] if robot.vsa else None)

    def motor(tau: float) -> tuple:
        """(theta, k, omega) tau after a: the command's integral, through the lag's exponential when lagged."""
        k = None if uk is None or robot.k is None else robot.k + uk * tau
        if robot.omega is None:
            return robot.theta + ut * tau, k, None
        decay = math.exp(-tau / robot.lag)
        return (robot.theta + ut * tau + (robot.omega - ut) * robot.lag * (1 - decay), k,
                ut + (robot.omega - ut) * decay)

    for s in range(n_steps):
        robot.drive(*motor((s + 0.5) * h)[:2])
        if commands is not None and opts.clutch == "friction":
            robot.grip(commands.capacity(a + (s + 0.5) * h))
        robot.mj.mj_step(robot.model, robot.data)
        if (s + 1) % every == 0 or s == n_steps - 1:
            rec.add(a + (s + 1) * h, robot, u, mode, motor((s + 1) * h))
    robot.theta, robot.k, robot.omega = motor(b - a)
    rec.segments.append(Segment(float(a), float(b), mode))
    return n_steps


def replay(system: System, x0: np.ndarray, controls: Controls, schedule: Schedule | None = None,
           options: MjcfOptions | None = None, *, commands: ClutchCommands | None = None,
           title: str = "bistiff") -> MujocoReplay:
    """Step ``system``'s MJCF model through a plan from ``x0``.

    ``controls`` are held per interval; a BSA's clutches are ``schedule``'s ideal ones (``options.clutch ==
    "ideal"``) or friction clutches with ``commands``' capacities (``"friction"``).
    """
    opts = options or MjcfOptions()
    mujoco = mujoco_module()
    if controls.hold != "constant" or controls.lag > 0:
        raise ExportError("the MuJoCo replay plays piecewise-constant commands without a motor lag")
    if system.kind == ActuatorKind.BSA and opts.clutch == "ideal" and schedule is None:
        raise ExportError("a BSA plan without a mode schedule: the ideal clutches need one")
    if opts.clutch == "friction" and commands is None:
        raise ExportError("friction clutches need their commands (ClutchCommands)")
    xml = mjcf(system, opts, title=title)
    t_wall = time.perf_counter()
    robot = _Robot(mujoco, system, xml, x0)
    rec = _Record()
    mode, steps = None, 0
    cuts = _breakpoints(controls, schedule, commands)
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        u = np.asarray(controls.values[controls.interval(0.5 * (a + b))], float)
        if schedule is not None:  # the commanded mode (ideal clutches: engaged now)
            now = schedule.modes[int(np.searchsorted(schedule.times, a, side="right")) - 1]
            if now != mode and opts.clutch == "ideal":
                robot.engage(now)
            mode = now
        if not rec.rows:
            rec.add(a, robot, u, mode, (robot.theta, robot.k, robot.omega))
        steps += _segment(robot, a, b, u, opts, commands, mode, rec)
    return MujocoReplay(trajectory=rec.trajectory(), xml=xml, options=opts,
                        wall_seconds=time.perf_counter() - t_wall, mujoco_version=str(mujoco.__version__), steps=steps)
