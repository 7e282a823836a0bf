"""Optimal-control problems, transcription methods and solver options: separate values (rockit's split).

    problem = OcpProblem(system=bsa, modes=("SEA-DEC", "DEC-SEA"), t_f=0.2, objective=MaxTcpSpeed())
    result = solve(problem, method=Collocation(degree=3, scheme="legendre", intervals=(40, 20)))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Mode

__all__ = ["OcpProblem", "MaxTcpSpeed", "MinEffort", "Collocation", "IpoptOptions"]


@dataclass(frozen=True, kw_only=True)
class MaxTcpSpeed:
    """Eq. (15): maximise the TCP speed at t_f (solved as minimising -v_TCP(t_f)^2, the same maximiser)."""

    name: str = "max_tcp_speed"


@dataclass(frozen=True, kw_only=True)
class MinEffort:
    """Eq. (16): minimise the integral of sum_i (u_i / u_i,max)^2 subject to v_TCP(t_f) = target.

    Each input is divided by its bound, so motor velocities (rad/s) and stiffness rates (Nm/(rad s)) weigh
    alike: a full-range input costs 1 per second whatever its unit.
    """

    target_speed: float  # m/s
    name: str = "min_effort"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.target_speed) and self.target_speed > 0):
            raise ValueError(f"objective.target_speed = {self.target_speed}: must be > 0 m/s")


@dataclass(frozen=True, kw_only=True)
class Collocation:
    """Direct collocation: Lagrange polynomials of ``degree`` on Legendre (or Radau) points, ``intervals``
    per stage (an int for every stage, or one per stage)."""

    degree: int = 3
    scheme: str = "legendre"
    intervals: int | tuple[int, ...] = 30

    def __post_init__(self) -> None:
        if self.scheme not in ("legendre", "radau"):
            raise ValueError(f"method.scheme = {self.scheme!r}: must be 'legendre' or 'radau'")
        if not 1 <= self.degree <= 9:
            raise ValueError(f"method.degree = {self.degree}: must be in 1..9")
        ivs = (self.intervals,) if isinstance(self.intervals, int) else tuple(self.intervals)
        if any((not isinstance(n, int)) or n < 1 for n in ivs):
            raise ValueError(f"method.intervals = {self.intervals}: must be integers >= 1")

    def per_stage(self, n_stages: int) -> tuple[int, ...]:
        if isinstance(self.intervals, int):
            return (self.intervals,) * n_stages
        if len(self.intervals) != n_stages:
            raise ValueError(f"method.intervals has {len(self.intervals)} entries for {n_stages} stages")
        return tuple(self.intervals)


@dataclass(frozen=True, kw_only=True)
class IpoptOptions:
    max_iter: int = 3000
    tol: float = 1e-8
    max_cpu_time: float = 1e6  # s
    print_level: int = 0
    linear_solver: str = "mumps"
    mu_init: float = 1e-3  # Ipopt's default 0.1 pulls bang-bang controls off their bounds first (docs/ocp.md)
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"ipopt.max_iter": self.max_iter, "ipopt.tol": self.tol, "ipopt.max_cpu_time": self.max_cpu_time,
                "ipopt.print_level": self.print_level, "ipopt.linear_solver": self.linear_solver,
                "ipopt.mu_init": self.mu_init,
                "ipopt.sb": "yes", "print_time": False, **{f"ipopt.{k}": v for k, v in self.extra.items()}}


@dataclass(frozen=True, kw_only=True)
class OcpProblem:
    """A fixed mode sequence, horizon t_f and objective for a system, starting from ``x0`` (default: rest).

    ``free_durations``: the stage durations are decision variables (>= ``min_duration``, summing to t_f);
    otherwise ``durations`` fixes them. For systems without clutches ``modes`` is ``(None,)``.
    ``t_f_bounds = (lo, hi)``: the horizon itself is free within [lo, hi] (t_f is then its initial guess).
    ``state_bounds = {"q2": (-2.0, 2.0), ...}``: extra bounds on named states at every grid and
    collocation point (on top of the system's own, e.g. the VSA's stiffness range).
    """

    system: System
    t_f: float
    objective: MaxTcpSpeed | MinEffort
    modes: tuple[Mode | None, ...] = (None,)
    x0: np.ndarray | None = None
    free_durations: bool = True
    durations: tuple[float, ...] | None = None
    min_duration: float = 1e-3  # s
    t_f_bounds: tuple[float, float] | None = None  # s
    state_bounds: dict | None = None  # state name -> (lo, hi)

    def __post_init__(self) -> None:
        modes = tuple(Mode.parse(m, self.system.n) if isinstance(m, str) else m for m in self.modes)
        if self.system.hybrid:
            if not modes or any(m is None for m in modes):
                raise ValueError(f"modes: the {self.system.kind} system needs a mode sequence such as SEA-DEC, DEC-SEA")
            for a, c in zip(modes, modes[1:], strict=False):
                if a == c:
                    raise ValueError(f"modes: {a} follows itself; merge the two stages")
        elif modes != (None,):
            raise ValueError(f"modes: the {self.system.kind} system has no clutch modes")
        object.__setattr__(self, "modes", modes)
        if not (np.isfinite(self.t_f) and self.t_f > 0):
            raise ValueError(f"t_f = {self.t_f}: must be > 0 s")
        if not self.min_duration > 0:
            raise ValueError(f"min_duration = {self.min_duration}: must be > 0 s")
        if self.min_duration * len(modes) >= self.t_f:
            raise ValueError(f"min_duration = {self.min_duration} s per stage does not fit {len(modes)} stages in t_f")
        x0 = self.system.rest_state() if self.x0 is None else np.asarray(self.x0, float).ravel()
        if x0.size != self.system.nx or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {self.system.nx} finite numbers")
        object.__setattr__(self, "x0", x0)
        if not self.free_durations:
            d = self.durations
            if d is None or len(d) != len(modes):
                raise ValueError("durations: with free_durations=False give one duration per stage")
            if any(not v > 0 for v in d) or abs(sum(d) - self.t_f) > 1e-12 * self.t_f:
                raise ValueError(f"durations {d}: must be > 0 and sum to t_f = {self.t_f}")
        elif self.durations is not None:
            if len(self.durations) != len(modes):
                raise ValueError("durations (initial guess) must have one entry per stage")
        if self.t_f_bounds is not None:
            lo, hi = self.t_f_bounds
            if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= self.t_f <= hi):
                raise ValueError(f"t_f_bounds = {self.t_f_bounds}: need 0 < lo <= t_f = {self.t_f} <= hi")
            if not self.free_durations:
                raise ValueError("t_f_bounds: a free horizon needs free_durations=True")
        for name, (lo, hi) in (self.state_bounds or {}).items():
            if name not in self.system.state_names:
                raise ValueError(f"state_bounds: no state {name!r}; states are {', '.join(self.system.state_names)}")
            if not lo <= hi:
                raise ValueError(f"state_bounds[{name!r}] = ({lo}, {hi}): need lo <= hi")

    @property
    def n_stages(self) -> int:
        return len(self.modes)

    def with_(self, **changes) -> OcpProblem:
        from dataclasses import replace

        return replace(self, **changes)
