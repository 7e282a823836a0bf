"""The MPC's re-planner and its records: what a re-plan solves, what it gave, what the plant plays.

A ``Replanner`` (problem, method, options, ``MpcOptions``) solves the rest of the plan's problem from a measured
state: ``replan(t, x_hat, applied)`` with the remaining mode sequence fixed, the current stage's remaining
duration and the later stages' free, the same objective, bounds and limits (``bistiff.ocp.warm.resolve``: warm
from the applied plan shifted in time, primal and dual). Its records are frozen: ``Applied`` (the plan the plant
plays, from when, in which stage of the problem), ``MpcStep`` (one re-plan: when, how long, how it ended, when
its plan took over) and ``PendingPlan`` (a re-plan's plan waiting for its solve time to pass, ``realtime``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Literal, get_args

import numpy as np

from bistiff.nlp.sqp import REAL_TIME, SqpOptions
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.transcription import Transcription
from bistiff.ocp.warm import SOLVERS, SQP_SOLVERS, Solver, resolve

__all__ = ["MpcOptions", "MpcStep", "Applied", "PendingPlan", "Replanner", "Switch", "SWITCHES", "MPC_SOLVERS"]

#: the re-plans' solvers: resolve's (``bistiff.ocp.warm``) and "shooting", a real-time iteration on the
#: multiple-shooting NLP (``bistiff.control.shooting_mpc``)
MPC_SOLVERS: tuple[str, ...] = (*SOLVERS, "shooting")
Switch = Literal["plan", "state"]  # a switch when the latest plan's stage ends, or when its guard is crossed
SWITCHES: tuple[Switch, ...] = get_args(Switch)


@dataclass(frozen=True, kw_only=True)
class MpcOptions:
    """How the MPC re-plans.

    Every ``period`` s a re-plan (``solver``; ``max_iter`` SQP steps or Ipopt iterations at most where it
    converges: "sqp", "ipopt"); ``realtime``: a plan applies only after its measured solve time;
    ``min_remaining``: no re-plan with less than this left of the current stage or the horizon (s).
    """

    period: float = 0.005
    max_iter: int = 20
    realtime: bool = False
    min_remaining: float = 0.002
    switch: Switch = "plan"  # "plan": when the latest plan's stage ends; "state": when its guard is crossed
    # friction clutches: re-plan while a switch's ramps are under way (the model's clutches are ideal: it plans
    # from a slipping state as if the new mode held), or not until they have ended
    replan_in_ramps: bool = True
    # the re-solves: "shooting" (one real-time iteration of the multiple-shooting NLP, prepared before the
    # measurement: ``bistiff.control.shooting_mpc``; the collocation RTI's speeds in less time, docs/control.md),
    # "rti" (one ``bistiff.nlp.sqp`` Newton step on the collocation, its iterate applied), "sqp" (those steps to
    # convergence, at most max_iter) or one warm Ipopt call
    solver: Solver | Literal["shooting"] = "shooting"
    # re-plan on the uncertain model with its errors estimated on line from the measured motion
    # (``bistiff.control.estimate``), their prior standard deviations per kind (mass, inertia, com, stiffness,
    # spring inertia; relative), or on the nominal model
    estimate: bool = False
    # machine code (``bistiff.nlp.compiled``: the same plans): None, each part's default (the shooting blocks
    # compiled when a C compiler is present; the collocation's KKT functions and the estimator interpreted);
    # True, all of them (the collocation's need a compiler); False, none
    compiled: bool | None = None
    estimate_prior: tuple[float, ...] = (0.1, 0.1, 0.1, 0.1, 0.1)
    # the estimate also reads a spring-torque sensor with this noise (Nm, standard deviation); None: no sensor
    torque_noise: float | None = None

    @property
    def kkt_compiled(self) -> bool:
        """Whether the collocation's KKT functions and the estimator are compiled (only when asked)."""
        return bool(self.compiled)

    @property
    def blocks_compiled(self) -> bool:
        """Whether the shooting blocks are compiled (unless refused; interpreted anyway without a C compiler)."""
        return self.compiled is not False

    def __post_init__(self) -> None:
        if self.switch not in SWITCHES:
            raise ValueError(f"mpc switch = {self.switch!r}: must be one of {', '.join(SWITCHES)}")
        if self.solver not in MPC_SOLVERS:
            raise ValueError(f"mpc solver = {self.solver!r}: must be one of {', '.join(MPC_SOLVERS)}")
        if not (isinstance(self.period, (int, float)) and 0 < self.period <= 1.0):
            raise ValueError(f"mpc period = {self.period!r}: must be in (0, 1] s")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"mpc max_iter = {self.max_iter!r}: must be an integer >= 1")
        for name in ("estimate", "compiled"):
            if not isinstance(getattr(self, name), bool) and not (name == "compiled" and self.compiled is None):
                raise ValueError(f"mpc {name} = {getattr(self, name)!r}: must be true or false")
        prior = self.estimate_prior
        if not isinstance(prior, tuple) or len(prior) != 5 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in prior):
            raise ValueError(f"mpc estimate_prior = {prior!r}: five standard deviations > 0 (mass, inertia, com, "
                             "stiffness, spring inertia)")
        tn = self.torque_noise
        if tn is not None and (isinstance(tn, bool) or not isinstance(tn, (int, float)) or not 0 <= tn < math.inf
                               or not self.estimate):
            raise ValueError(f"mpc torque_noise = {tn!r}: a standard deviation >= 0 (Nm), with estimate = true")


@dataclass(frozen=True)
class MpcStep:
    """One re-plan's record.

    At t, its wall seconds, iterations, status, whether its plan is usable (``accepted``), the solver whose result
    it is and when its plan took over (``applied_at``; None if rejected, still waiting or dropped with the stage it
    planned).
    """

    t: float
    seconds: float
    iterations: int
    status: str
    accepted: bool
    solver: str
    applied_at: float | None = None
    feedback_seconds: float | None = None  # a shooting step's phase after the measurement (its QP), of seconds

    def as_dict(self) -> dict:
        """The step as ``Trajectory.meta["mpc"]`` and ``step_statistics`` read it (JSON's keys)."""
        return asdict(self)


@dataclass(frozen=True)
class Applied:
    """The plan the plant plays: the result, its start (absolute, s) and the stage of the problem it starts in."""

    plan: OcpResult
    t0: float
    stage: int = 0

    @property
    def stage_end(self) -> float:
        """When the plan's current stage ends (absolute, s): the next switch is planned then."""
        return self.t0 + self.plan.stages[0].duration


@dataclass(frozen=True)
class PendingPlan:
    """A re-plan's plan waiting for its solve time to pass (``realtime``).

    It applies at ``at`` (absolute, s); ``step``: its record's index in the controller's steps.
    """

    at: float
    applied: Applied
    step: int


@dataclass(frozen=True)
class Replanner:
    """Solves what remains of ``problem`` from a measured state (module docstring).

    ``t_end``: the horizon's end (absolute, s; None: the problem's t_f; the controller sets its reference's end).

    ``build`` makes every NLP solver the re-plans will use (one per number of remaining stages) before the motion,
    so a step's time is its solve's; they are cached with the system.
    """

    problem: OcpProblem
    method: Collocation = field(default_factory=Collocation)
    options: IpoptOptions = field(default_factory=IpoptOptions)
    mpc: MpcOptions = field(default_factory=MpcOptions)
    t_end: float | None = None

    @property
    def intervals(self) -> tuple[int, ...]:
        """The collocation intervals of each of the problem's stages."""
        return self.method.per_stage(self.problem.n_stages)

    @cached_property
    def shooting(self):
        """The real-time iterations of the shooting path (``bistiff.control.shooting_mpc``), built on first use."""
        from bistiff.control.shooting_mpc import ShootingReplanner

        return ShootingReplanner(self.problem, self.intervals, compiled=self.mpc.blocks_compiled)

    def build(self) -> None:
        """Every NLP solver of the re-plans, built now (cached with the system)."""
        if self.mpc.solver == "shooting":
            self.shooting.build()
            return
        from bistiff.nlp.sqp import prepare
        from bistiff.ocp.attempt import nlp_solver
        from bistiff.ocp.warm import warm_options

        for k in range(self.problem.n_stages):
            tr = self.transcription(k)
            nlp_solver(tr, warm_options(self.options))
            if self.mpc.solver in SQP_SOLVERS:
                prepare(tr, self.mpc.kkt_compiled)

    def transcription(self, k: int) -> Transcription:
        """The NLP of the problem that remains from stage ``k`` on (cached with the system)."""
        from bistiff.ocp.attempt import transcription

        rest = self.problem.from_stage(k)
        return transcription(rest, replace(self.method, intervals=tuple(self.intervals[k:])))

    def replan(self, t: float, x_hat: np.ndarray, applied: Applied, system=None) -> tuple[MpcStep, Applied | None]:
        """The re-plan from ``x_hat`` at t warm from ``applied``: its record and its plan (None if not usable).

        ``system``: the model to plan on (default the problem's; an estimating MPC's model at its estimate).
        """
        start = time.perf_counter()
        t_end = self.problem.t_f if self.t_end is None else self.t_end
        if self.mpc.solver == "shooting":
            flow = None if system is None else system.flow_parameters()  # the estimate's model errors
            plan, wall, fb, step = self.shooting.replan(applied.stage, applied.plan, t - applied.t0, x_hat,
                                                        t_end - t, flow)
            if step.path == "failed":  # the QP failed: counted, the plan in force kept
                return (MpcStep(t=t, seconds=wall, iterations=1, status=f"QP failed ({step.status})", accepted=False,
                                solver="shooting", feedback_seconds=fb), None)
            return (MpcStep(t=t, seconds=wall, iterations=1, status=plan.status, accepted=True, solver="shooting",
                            feedback_seconds=fb), Applied(plan, t, applied.stage))
        rest = self.problem.from_stage(applied.stage, system=self.problem.system if system is None else system,
                                       t_f=t_end - t, x0=x_hat)
        method = replace(self.method, intervals=tuple(self.intervals[applied.stage:]))
        r = resolve(rest, applied.plan, method, self.options, elapsed=t - applied.t0, max_iter=self.mpc.max_iter,
                    solver=self.mpc.solver, sqp=SqpOptions(compiled=self.mpc.kkt_compiled))
        wall = time.perf_counter() - start
        ok = r.success or r.status == REAL_TIME  # a real-time iteration's iterate is applied, converged or not
        step = MpcStep(t=t, seconds=wall, iterations=r.iterations, status=r.status, accepted=ok,
                       solver=r.history[-1].get("solver", "ipopt"))
        return step, (Applied(r, t, applied.stage) if ok else None)

    def dropped(self, applied: Applied) -> Applied:
        """The applied plan without its first stage (it has ended), timed from that stage's end.

        Its multipliers carried onto the NLP of the stages that remain (``carried_multipliers``), so the first
        re-plan after the switch is warm in the dual too.
        """
        from bistiff.ocp.warm import carried_multipliers

        plan = applied.plan
        carried = None
        if plan.multipliers is not None:  # a collocation plan's (a shooting plan has none to carry)
            old, new = self.transcription(applied.stage), self.transcription(applied.stage + 1)
            carried = None if plan.multipliers[0].size != old.nw else carried_multipliers(old, new, 1,
                                                                                        plan.multipliers)
        return Applied(replace(plan.after_first_stage(), multipliers=carried), applied.stage_end, applied.stage + 1)
