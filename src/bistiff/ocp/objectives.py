"""Objectives of the optimal-control problem.

Each owns its formulas (cost and constraints), written in the symbolic measures of a transcribed trajectory and
its own NLP parameters, so a new objective is one class. MaxTcpSpeed:  eq. (15), maximise v_TCP(t_f)
(cost -v_TCP(t_f)^2, the same maximiser) MinEffort:    eq. (16), minimise int sum_i (u_i / u_i,max)^2 dt
subject to v_TCP(t_f) = target
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

from bistiff.params import _check

__all__ = ["Measures", "Formulation", "Objective", "MaxTcpSpeed", "MinEffort"]


@dataclass(frozen=True)
class Measures:
    """Symbolic quantities of a transcribed trajectory (CasADi MX) that objectives are written in."""

    speed: Any  # TCP speed at t_f, m/s
    effort: Any  # integral of sum_i (u_i / u_i,max)^2 over the horizon, s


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
        _check("problem", "target_speed", self.target_speed, low=0.0, unit="m/s")

    def parameter_values(self) -> tuple[float, ...]:
        """The target speed (m/s)."""
        return (self.target_speed,)

    def formulate(self, m: Measures, p: Any) -> Formulation:
        """Cost: the effort; constraint: v_TCP(t_f) = target."""
        return Formulation(cost=m.effort, constraints=((m.speed - p[0], 0.0, 0.0),))
