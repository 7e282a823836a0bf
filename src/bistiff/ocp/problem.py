"""Optimal-control problems, transcription methods and solver options: separate values (rockit's split).

problem = OcpProblem(system=bsa, modes=("SEA-DEC", "DEC-SEA"), t_f=0.2, objective=MaxTcpSpeed())
result = solve(problem, method=Collocation(degree=3, scheme="legendre", intervals=(40, 20)))
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any, TypeAlias

import numpy as np

from bistiff.actuators.base import System
from bistiff.errors import expect
from bistiff.hybrid.modes import Mode
from bistiff.ocp.objectives import MaxTcpSpeed, MinEffort, Objective
from bistiff.params import DURATION_RTOL, ClutchParams, check_number

__all__ = ["RelaxedClutches", "Stage", "OcpProblem", "MaxTcpSpeed", "MinEffort", "Collocation", "IpoptOptions",
           "check_timing", "MIN_DURATION", "Limits", "LIMIT_KINDS"]


def _integer(label: str, value: object, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{label} = {value!r}: must be an integer")
    if value < low:
        raise ValueError(f"{label} = {value}: must be >= {low}")
    if high is not None and value > high:
        raise ValueError(f"{label} = {value}: must be <= {high}")


IPOPT_INT_MAX = 2**31 - 1  # Ipopt's integer options are C ints: a larger max_iter is refused when it is built


@dataclass(frozen=True)
class RelaxedClutches:
    """A stage whose clutch states the optimiser chooses (relaxed complementarity: ``bistiff.ocp.transcription``)."""

    switch_penalty: float = 0.05  # weight of sum (c_{j+1} - c_j)^2 in the cost


Stage: TypeAlias = Mode | None | RelaxedClutches  # what a stage of a multi-stage problem is in


MAX_INTERVALS = 2000  # per stage
MIN_DURATION = 1e-3  # s, the shortest stage by default
MAX_T_F = 100.0  # s: a motion, not a lifetime (beyond it the rollout guess alone takes minutes)


@dataclass(frozen=True, kw_only=True)
class Collocation:
    """Direct collocation.

    Lagrange polynomials of ``degree`` on Legendre (or Radau) points, ``intervals`` per stage (an int for every
    stage, or one per stage).
    """

    degree: int = 3
    scheme: str = "legendre"
    intervals: int | tuple[int, ...] = 30

    def __post_init__(self) -> None:
        if self.scheme not in ("legendre", "radau"):
            raise ValueError(f"method.scheme = {self.scheme!r}: must be one of legendre, radau")
        _integer("method.degree", self.degree, 1, 9)
        if isinstance(self.intervals, int):
            _integer("method.intervals", self.intervals, 1, MAX_INTERVALS)
        else:
            object.__setattr__(self, "intervals", tuple(self.intervals))
            for i, n in enumerate(self.intervals):
                _integer(f"method.intervals[{i}]", n, 1, MAX_INTERVALS)

    def per_stage(self, n_stages: int) -> tuple[int, ...]:
        """Intervals of each of ``n_stages`` stages."""
        if isinstance(self.intervals, int):
            return (self.intervals,) * n_stages
        if len(self.intervals) != n_stages:
            raise ValueError(f"method.intervals has {len(self.intervals)} entries for {n_stages} stages")
        return tuple(self.intervals)


@dataclass(frozen=True, kw_only=True)
class IpoptOptions:
    """Options of the Ipopt solver (the ``[solver]`` table of an experiment file)."""

    max_iter: int = 3000
    tol: float = 1e-8
    max_cpu_time: float = 1e6  # s
    print_level: int = 0
    linear_solver: str = "mumps"
    mu_init: float = 1e-3  # Ipopt's default 0.1 pulls bang-bang controls off their bounds first (docs/ocp.md)
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        _integer("solver.max_iter", self.max_iter, 1, IPOPT_INT_MAX)
        check_number("solver", "tol", self.tol, low=0.0)
        check_number("solver", "max_seconds", self.max_cpu_time, low=0.0, unit="s")
        if self.linear_solver not in ("mumps", "spral", "ma27", "ma57", "ma86", "ma97"):
            raise ValueError(f"solver.linear_solver = {self.linear_solver!r}: must be mumps or spral")

    def describe(self) -> str:
        """The options as the [solver] table names them, for messages."""
        extra = "".join(f", {k} = {v!r}" for k, v in self.extra.items())
        return (f"max_iter = {self.max_iter}, tol = {self.tol:g}, max_seconds = {self.max_cpu_time:g}, "
                f"linear_solver = {self.linear_solver!r}{extra}")

    def as_dict(self) -> dict:
        """The options as CasADi's nlpsol takes them.

        With MUMPS, its own scaling is off (``mumps_scaling = 0``; Ipopt's default 77 computes one at every
        factorisation): on Sim. 1's free-duration step it took 80 % of the linear-solver time, and without
        it the step converges in 9 instead of 10 iterations, 4.6x faster (docs/benchmarks.md). ``extra``
        overrides it.
        """
        mumps = {"ipopt.mumps_scaling": 0} if self.linear_solver == "mumps" else {}
        return {"ipopt.max_iter": self.max_iter, "ipopt.tol": self.tol, "ipopt.max_cpu_time": self.max_cpu_time,
                "ipopt.print_level": self.print_level, "ipopt.linear_solver": self.linear_solver,
                "ipopt.mu_init": self.mu_init, **mumps,
                "ipopt.sb": "yes", "print_time": False, **{f"ipopt.{k}": v for k, v in self.extra.items()}}


LIMIT_KINDS = ("brake_torque", "coupling_torque", "spring_torque", "spring_energy", "link_speed")
TOTAL_KINDS = ("positive_work",)  # limits on an integral over the horizon: one value, not one per joint
_LIMIT_UNITS = {"brake_torque": "Nm", "coupling_torque": "Nm", "spring_torque": "Nm", "spring_energy": "J",
                "link_speed": "rad/s", "positive_work": "J"}


@dataclass(frozen=True, kw_only=True)
class Limits:
    """Physical limits, enforced at every collocation point of every stage (None: no limit).

    ``brake_torque`` and ``coupling_torque``: the largest torque an engaged brake (DEC) or coupling (SEA)
    transmits, |lam_i| of eq. (3) at its joint (Nm; BSA only); ``spring_torque``: |K_i (theta_i - psi_i)|
    (Nm; for an SEA or a VSA, the torque its spring puts on the link); ``spring_energy``: the spring's
    potential energy 1/2 K_i (theta_i - psi_i)^2 (J); ``link_speed``: |dq_i| (rad/s). Each is one value
    for every joint or a tuple with one per joint (``per_joint``). The impulses of the jumps between stages
    (eq. 5) are not torques and are not limited: an ideal clutch engages instantly.

    ``positive_work`` is a budget, not a pointwise limit: the motors' positive work over the horizon, summed
    over the actuators, int sum_i max(P_i, 0) dt with P_i the motor power (``System.motor_power``; the
    paper's "energy injected"), at most this (J). One number (``TOTAL_KINDS``).
    """

    brake_torque: float | tuple[float, ...] | None = None
    coupling_torque: float | tuple[float, ...] | None = None
    spring_torque: float | tuple[float, ...] | None = None
    spring_energy: float | tuple[float, ...] | None = None
    link_speed: float | tuple[float, ...] | None = None
    positive_work: float | None = None  # J, over the horizon, summed over the actuators

    def __post_init__(self) -> None:
        if self.positive_work is not None:
            check_number("limits", "positive_work", self.positive_work, low=0.0, unit="J")
        for kind in LIMIT_KINDS:
            v = getattr(self, kind)
            if v is None:
                continue
            values = v if isinstance(v, tuple) else (v,)
            for i, x in enumerate(values):
                check_number("limits", f"{kind}[{i}]" if isinstance(v, tuple) else kind, x, low=0.0,
                             unit=_LIMIT_UNITS[kind])

    @classmethod
    def of_clutch(cls, clutch: ClutchParams) -> Limits:
        """The limits that make an ideal-clutch plan true of the friction model's clutch ``clutch``.

        Each engaged brake and coupling transmits at most the clutch's capacity ``torque_max``.
        """
        return cls(brake_torque=clutch.torque_max, coupling_torque=clutch.torque_max)

    @property
    def kinds(self) -> tuple[str, ...]:
        """The limits that are set, in ``LIMIT_KINDS`` then ``TOTAL_KINDS`` order."""
        return tuple(k for k in LIMIT_KINDS + TOTAL_KINDS if getattr(self, k) is not None)

    def per_joint(self, kind: str, n: int) -> np.ndarray:
        """The limit of each of n joints (inf where unset); ValueError if a tuple has the wrong length.

        A budget of ``TOTAL_KINDS`` is one value whatever n (an array of one).
        """
        v = getattr(self, kind)
        if kind in TOTAL_KINDS:
            return np.array([np.inf if v is None else float(v)])
        if v is None:
            return np.full(n, np.inf)
        if isinstance(v, tuple):
            if len(v) != n:
                raise ValueError(f"limits.{kind} has {len(v)} entries: must be one value or one per joint ({n})")
            return np.array(v, float)
        return np.full(n, float(v))


def check_timing(*, t_f: float, n_stages: int, durations: tuple[float, ...] | None = None, free_durations: bool = True,
                 min_duration: float = MIN_DURATION, t_f_bounds: tuple[float, ...] | None = None) -> None:
    """Validate the horizon, stage durations and their bounds.

    Raises ValueError naming the field as the experiment file's ``[problem]`` table does.
    """
    check_number("problem", "t_f", t_f, low=0.0, high=MAX_T_F, unit="s")
    check_number("problem", "min_duration", min_duration, low=0.0, unit="s")
    if min_duration * n_stages >= t_f:
        raise ValueError(f"problem.min_duration = {min_duration:g}: {n_stages} stages do not fit in t_f = {t_f:g} s")
    if durations is not None:
        if len(durations) != n_stages:
            raise ValueError(f"problem.durations has {len(durations)} entries: must have one per stage ({n_stages})")
        for i, v in enumerate(durations):
            check_number("problem", f"durations[{i}]", v, low=0.0, unit="s")
        if abs(sum(durations) - t_f) > DURATION_RTOL * t_f:
            raise ValueError(f"problem.durations sum to {sum(durations):g} s: must sum to t_f = {t_f:g} s")
    elif not free_durations and n_stages > 1:
        raise ValueError("problem.free_durations = false: give problem.durations")
    if t_f_bounds is not None:
        if len(t_f_bounds) != 2:
            raise ValueError(f"problem.t_f_bounds has {len(t_f_bounds)} entries: must be [lo, hi]")
        lo, hi = t_f_bounds
        check_number("problem", "t_f_bounds[0]", lo, low=0.0, high=t_f, unit="s")
        check_number("problem", "t_f_bounds[1]", hi, low=t_f, strict=False, unit="s")
        if not free_durations:
            raise ValueError("problem.t_f_bounds: a free horizon needs free_durations = true")


@dataclass(frozen=True, kw_only=True)
class OcpProblem:
    """A fixed mode sequence, horizon t_f and objective for a system, starting from ``x0`` (default: rest).

    ``free_durations``: the stage durations are decision variables (>= ``min_duration``, summing to t_f);
    otherwise ``durations`` fixes them. For systems without clutches ``modes`` is ``(None,)``.
    ``t_f_bounds = (lo, hi)``: the horizon itself is free within [lo, hi] (t_f is then its initial guess).
    ``state_bounds = {"q2": (-2.0, 2.0), ...}``: extra bounds on named states at every grid and
    collocation point (on top of the system's own, e.g. the VSA's stiffness range).
    ``guess_input``: the constant input the rollout guess is simulated with (default: every motor at its upper
    velocity bound, other inputs zero; ``bistiff.ocp.guesses``); a multistart varies it.
    """

    system: System
    t_f: float
    objective: Objective
    modes: tuple[Stage, ...] = (None,)
    x0: np.ndarray | None = None
    free_durations: bool = True
    durations: tuple[float, ...] | None = None
    min_duration: float = MIN_DURATION  # s
    t_f_bounds: tuple[float, float] | None = None  # s
    state_bounds: dict | None = None  # state name -> (lo, hi)
    limits: Limits | None = None
    guess_input: tuple[float, ...] | None = None  # the rollout guess's constant input (default: motors at +max)
    first_stage_min: float = 0.0  # s, the first stage at least this long (a clutch latency: its command at t >= 0)

    def __post_init__(self) -> None:
        expect("system", self.system, System, "a System (BsaSystem, VsaSystem, SeaSystem, RigidSystem)")
        expect("objective", self.objective, Objective, "an Objective (MaxTcpSpeed(), MinEffort(target_speed=...))")
        expect("t_f", self.t_f, numbers.Real, "a number of seconds")
        expect("modes", self.modes, (tuple, list), "a tuple of modes ('SEA-DEC', Mode(...), or None)")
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
        check_timing(t_f=self.t_f, n_stages=len(modes), durations=self.durations,
                     free_durations=self.free_durations, min_duration=self.min_duration, t_f_bounds=self.t_f_bounds)
        self._check_first_stage(len(modes))
        x0 = self.system.rest_state() if self.x0 is None else np.asarray(self.x0, float).ravel()
        if x0.size != self.system.nx or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {self.system.nx} finite numbers")
        object.__setattr__(self, "x0", x0)
        if self.guess_input is not None and len(self.guess_input) != self.system.nu:
            raise ValueError(f"guess_input has {len(self.guess_input)} values: the system takes {self.system.nu}")
        for name, (lo, hi) in (self.state_bounds or {}).items():
            if name not in self.system.state_names:
                raise ValueError(f"state_bounds: no state {name!r}; states are {', '.join(self.system.state_names)}")
            if not lo <= hi:
                raise ValueError(f"state_bounds[{name!r}] = ({lo}, {hi}): need lo <= hi")
        if self.limits is not None:
            for kind in self.limits.kinds:
                self.limits.per_joint(kind, self.system.n)  # lengths
                if kind in ("brake_torque", "coupling_torque") and not self.system.has_clutches:
                    raise ValueError(f"limits.{kind}: only for the bsa actuator (the {self.system.kind} "
                                     "has no clutches)")
                if kind in ("spring_torque", "spring_energy") and not self.system.has_spring:
                    raise ValueError(f"limits.{kind}: the rigid actuator has no spring")

    def _check_first_stage(self, n_stages: int) -> None:
        """ValueError when ``first_stage_min`` is not a duration the stages leave room for."""
        check_number("problem", "first_stage_min", self.first_stage_min, low=0.0, strict=False, unit="s")
        if n_stages > 1 and self.first_stage_min + (n_stages - 1) * self.min_duration >= self.t_f:
            raise ValueError(f"problem.first_stage_min = {self.first_stage_min:g} s: {n_stages} stages do not fit "
                             f"in t_f = {self.t_f:g} s")
        if n_stages > 1 and self.durations is not None and self.durations[0] < self.first_stage_min:
            raise ValueError(f"problem.durations[0] = {self.durations[0]:g} s: the first stage must last at least "
                             f"{self.first_stage_min:g} s (the clutch latency: its command is issued that early)")

    def rest_or_x0(self) -> np.ndarray:
        """The initial state (``x0``, which ``__post_init__`` sets to the rest state when not given)."""
        if self.x0 is None:  # an internal invariant, not bad input
            raise AssertionError("set in __post_init__")
        return self.x0

    @property
    def n_stages(self) -> int:
        """Number of stages."""
        return len(self.modes)

    def with_(self, **changes: Any) -> OcpProblem:
        """A copy with some fields changed."""
        from dataclasses import replace

        return replace(self, **changes)

    def from_stage(self, k: int, **changes: Any) -> OcpProblem:
        """The problem that remains from stage ``k`` on (an MPC's): its durations free, ``changes`` applied.

        Without the first-stage bound: a re-plan's switch may come sooner than a clutch latency (its controller
        issues the command with its own lead, ``bistiff.control.mpc``).
        """
        return self.with_(modes=self.modes[k:], durations=None, free_durations=True, first_stage_min=0.0,
                          **changes)
