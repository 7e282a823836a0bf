"""Objectives of the optimal-control problem.

Each owns its formulas (cost and constraints), written in the symbolic measures of a transcribed trajectory and
its own NLP parameters, so a new objective is one class.

- ``MaxTcpSpeed``: eq. (15), maximise v_TCP(t_f) (cost -v_TCP(t_f)^2, the same maximiser);
- ``MinEffort``: eq. (16), minimise int sum_i (u_i / u_i,max)^2 dt subject to v_TCP(t_f) = target;
- ``MaxTcpVelocity``: maximise the TCP velocity's component along a direction, d . v_TCP(t_f) (|d| = 1);
- ``MaxThrowDistance``: a ball released from the TCP at t_f flies ballistically (no drag) to the horizontal
  plane at ``landing_height``; maximise the horizontal distance of its landing point from the base's vertical
  axis (the number a thrower measures from where the robot stands). Released above the plane (a constraint):
  z(t) = z_f + v_z t - g t^2 / 2 reaches the height h at t* = (v_z + sqrt(v_z^2 + 2 g (z_f - h))) / g, and
  the landing point is p_h + v_h t* (the horizontal components). Planar chains: x is horizontal, y up;
  spatial: the URDF's x, y horizontal, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from bistiff.params import check_number

__all__ = ["Measures", "Formulation", "Objective", "MaxTcpSpeed", "MinEffort", "MaxTcpVelocity", "MaxThrowDistance",
           "throw_distance"]


@dataclass(frozen=True)
class Measures:
    """Symbolic quantities of a transcribed trajectory (CasADi MX) that objectives are written in."""

    speed: Any  # TCP speed at t_f, m/s
    effort: Any  # integral of sum_i (u_i / u_i,max)^2 over the horizon, s
    position: Any = None  # TCP position at t_f (2: planar x, y up; 3: spatial x, y, z up), m
    velocity: Any = None  # TCP velocity at t_f, m/s
    gravity: float = 9.81  # m/s^2, along the vertical's minus direction


@dataclass(frozen=True)
class Formulation:
    """An objective's contribution to the NLP: the cost and constraints (expression, lower, upper)."""

    cost: Any
    constraints: tuple[tuple[Any, float, float], ...] = ()


@runtime_checkable
class Objective(Protocol):
    """What the transcription asks of an objective."""

    name: ClassVar[str]

    def parameter_values(self) -> tuple[float, ...]:
        """Numeric values of the objective's NLP parameters (one solver serves every value)."""
        ...

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost and constraints in the measures ``m`` and the parameters ``p`` (MX, one per value)."""
        ...


@dataclass(frozen=True, kw_only=True)
class MaxTcpSpeed:
    """Eq. (15): maximise the TCP speed at t_f (solved as minimising -v_TCP(t_f)^2, the same maximiser)."""

    name: ClassVar[str] = "max_tcp_speed"

    def parameter_values(self) -> tuple[float, ...]:
        """No parameters."""
        return ()

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost -v_TCP(t_f)^2, no constraints."""
        return Formulation(cost=-m.speed**2)


@dataclass(frozen=True, kw_only=True)
class MinEffort:
    """Eq. (16): minimise the integral of sum_i (u_i / u_i,max)^2 subject to v_TCP(t_f) = target.

    Each input is divided by its bound, so motor velocities (rad/s) and stiffness rates (Nm/(rad s)) weigh
    alike: a full-range input costs 1 per second whatever its unit.
    """

    target_speed: float  # m/s
    name: ClassVar[str] = "min_effort"

    def __post_init__(self) -> None:
        check_number("problem", "target_speed", self.target_speed, low=0.0, unit="m/s")

    def parameter_values(self) -> tuple[float, ...]:
        """The target speed (m/s)."""
        return (self.target_speed,)

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost: the effort; constraint: v_TCP(t_f) = target."""
        return Formulation(cost=m.effort, constraints=((m.speed - p[0], 0.0, 0.0),))


def _unit(direction: tuple[float, ...]) -> tuple[float, ...]:
    norm = math.sqrt(sum(float(x) ** 2 for x in direction))
    if len(direction) not in (2, 3) or not all(math.isfinite(float(x)) for x in direction) or norm < 1e-12:
        raise ValueError(f"problem.direction = {list(direction)}: must be a non-zero vector of 2 (planar) or 3 "
                         "(spatial) numbers")
    return tuple(float(x) / norm for x in direction)


@dataclass(frozen=True, kw_only=True)
class MaxTcpVelocity:
    """Maximise the TCP velocity along ``direction`` at t_f, d . v_TCP(t_f) (``direction`` normalised)."""

    direction: tuple[float, ...]
    name: ClassVar[str] = "max_tcp_velocity"

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _unit(tuple(self.direction)))

    def parameter_values(self) -> tuple[float, ...]:
        """The unit direction (one solver serves every direction)."""
        return self.direction

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost -d . v_TCP(t_f)."""
        if m.velocity.numel() != len(self.direction):
            raise ValueError(f"problem.direction has {len(self.direction)} entries: the TCP moves in "
                             f"{m.velocity.numel()} dimensions")
        return Formulation(cost=-sum(p[i] * m.velocity[i] for i in range(len(self.direction))))

    def value(self, position: np.ndarray, velocity: np.ndarray, gravity: float) -> float:
        """The objective's measure (m/s) at a final TCP state."""
        return float(np.dot(self.direction, velocity))


def _landing(position: Any, velocity: Any, gravity: float, landing_height: Any) -> list:
    """The horizontal coordinates where a ball released at (p, v) lands (numbers or CasADi expressions)."""
    import casadi as ca

    d = position.shape[0]
    z, vz = position[d - 1], velocity[d - 1]
    t = (vz + ca.sqrt(ca.fmax(vz ** 2 + 2 * gravity * (z - landing_height), 0))) / gravity
    return [position[i] + velocity[i] * t for i in range(d - 1)]


def throw_distance(position: Any, velocity: Any, gravity: float, landing_height: float) -> float:
    """Horizontal distance (m) from the base's vertical axis to where a ball released at (p, v) lands."""
    land = _landing(np.asarray(position, float).ravel(), np.asarray(velocity, float).ravel(), gravity, landing_height)
    return float(math.sqrt(sum(float(c) ** 2 for c in land)))


@dataclass(frozen=True, kw_only=True)
class MaxThrowDistance:
    """Maximise the throw distance of a ball released from the TCP at t_f (module docstring)."""

    landing_height: float = 0.0  # m, the height of the plane the ball lands on (the base's: 0)
    name: ClassVar[str] = "max_throw_distance"

    def __post_init__(self) -> None:
        check_number("problem", "landing_height", self.landing_height, low=-1e3, high=1e3, unit="m")

    def parameter_values(self) -> tuple[float, ...]:
        """The landing height (m)."""
        return (self.landing_height,)

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost -distance^2; the release above the landing plane."""
        d = m.position.shape[0]
        land = _landing(m.position, m.velocity, m.gravity, p[0])
        return Formulation(cost=-sum(c ** 2 for c in land), constraints=((m.position[d - 1] - p[0], 0.0, np.inf),))

    def value(self, position: np.ndarray, velocity: np.ndarray, gravity: float) -> float:
        """The throw distance (m) of a release at a final TCP state."""
        return throw_distance(position, velocity, gravity, self.landing_height)
