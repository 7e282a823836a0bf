"""Shrinking-horizon model-predictive control of a clutched plan: re-plan from the measured state.

Every ``period`` (5 ms by default) the controller solves the rest of the plan's problem from the measured state:
the remaining mode sequence fixed, the current stage's remaining duration and the later stages' free, the same
objective, bounds and limits, on the nominal model (``bistiff.ocp.warm.resolve``: warm from the last plan shifted
in time, primal and dual; ``solver`` "rti", the default: a real-time iteration, one of ``bistiff.nlp.sqp``'s Newton
steps on a KKT pattern factorised once, its iterate applied; "sqp": at most ``max_iter`` of those steps, to
convergence; "ipopt": a warm Ipopt call of at most ``max_iter`` iterations; ``compiled``: the SQP's KKT functions
and estimator as machine code). Between re-plans the 1 kHz inner loop plays the latest plan's motor velocities (held,
saturated, through the motor lag of the ``Disturbance``). The clutch switch is made when the latest plan's current
stage ends (a timer at that instant, late by the clutch latency and jitter; on friction clutches commanded
``advance`` earlier; ``lead`` earlier still, to centre a known lateness on the plan's instant,
``closed_loop.lead_of``): the switch moves with the state. A step that does not converge keeps the previous plan
and is counted (``step_failures``). With ``realtime`` a new plan is applied only once its measured solve time has
passed (the plant moves on under the previous plan meanwhile) and no re-plan starts before it has, as on a robot
that solves one problem at a time. On friction clutches ``replan_in_ramps =
False`` makes no re-plan while a switch's ramps are under way.

The first plan is the offline optimum itself (``plan``); the re-plans start at the first MPC sample after
t = 0. No re-plan is made once less than ``min_remaining`` of the current stage or of the horizon is left
(the problem then has nothing left to choose): the latest plan finishes the motion.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.control.closed_loop import FINE, Disturbance, SampledController, released_joint, started
from bistiff.control.lqr import Reference
from bistiff.control.steps import step_statistics
from bistiff.errors import ConfigError
from bistiff.hybrid.modes import Mode
from bistiff.nlp.sqp import REAL_TIME, SqpOptions
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.warm import SOLVERS, SQP_SOLVERS, resolve
from bistiff.params import ClutchParams
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Trajectory

__all__ = ["MpcOptions", "MpcController", "run_mpc", "run_mpc_friction", "step_statistics", "SWITCHES"]

SWITCHES = ("plan", "state")
WINDOW = 0.02  # s: the state trigger waits at most this long past the plan's instant (and looks this early)


@dataclass(frozen=True, kw_only=True)
class MpcOptions:
    """How the MPC re-plans.

    Every ``period`` s a re-plan (``solver``; ``max_iter`` SQP steps or Ipopt iterations at most where it
    converges: "sqp", "ipopt"); ``realtime``: a plan
    applies only after its measured solve time; ``min_remaining``: no re-plan with less than this left of the
    current stage or the horizon (s).
    """

    period: float = 0.005
    max_iter: int = 20
    realtime: bool = False
    min_remaining: float = 0.002
    switch: str = "plan"  # "plan": when the latest plan's stage ends; "state": when its guard is crossed
    # friction clutches: re-plan while a switch's ramps are under way (the model's clutches are ideal: it plans
    # from a slipping state as if the new mode held), or not until they have ended
    replan_in_ramps: bool = True
    # the re-solves: "rti" (one ``bistiff.nlp.sqp`` Newton step, its iterate applied; the converged MPC's speeds
    # in less time, docs/control.md), "sqp" (those steps to convergence, at most max_iter) or one warm Ipopt call
    solver: str = "rti"
    # re-plan on the uncertain model with its errors estimated on line from the measured motion
    # (``bistiff.control.estimate``), their prior standard deviations per kind (mass, inertia, com, stiffness,
    # spring inertia; relative), or on the nominal model
    estimate: bool = False
    compiled: bool = False  # KKT functions, estimator as machine code (``bistiff.nlp.compiled``): the same plans
    estimate_prior: tuple[float, ...] = (0.1, 0.1, 0.1, 0.1, 0.1)
    # the estimate also reads a spring-torque sensor with this noise (Nm, standard deviation); None: no sensor
    torque_noise: float | None = None

    def __post_init__(self) -> None:
        if self.switch not in SWITCHES:
            raise ValueError(f"mpc switch = {self.switch!r}: must be one of {', '.join(SWITCHES)}")
        if self.solver not in SOLVERS:
            raise ValueError(f"mpc solver = {self.solver!r}: must be one of {', '.join(SOLVERS)}")
        if not (isinstance(self.period, (int, float)) and 0 < self.period <= 1.0):
            raise ValueError(f"mpc period = {self.period!r}: must be in (0, 1] s")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"mpc max_iter = {self.max_iter!r}: must be an integer >= 1")
        for name in ("estimate", "compiled"):
            if not isinstance(getattr(self, name), bool):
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


class MpcController(SampledController):
    """The feedback of ``simulate`` (module docstring): re-plans at the MPC samples, plays the latest plan."""

    def __init__(self, system: System, problem: OcpProblem, plan: OcpResult, ref: Reference, method: Collocation,
                 options: IpoptOptions | None = None, mpc: MpcOptions | None = None, *,
                 disturbance: Disturbance | None = None, advance: float = 0.0, ramp: float = 0.0,
                 lead: float = 0.0, plant: System | None = None):
        """``plant``: what a torque sensor reads (``MpcOptions.torque_noise``; default the planned system)."""
        super().__init__(system, plan, ref, None, trigger="time", disturbance=disturbance, advance=advance,
                         lead=lead)
        self.ramp = ramp  # s: how long a switch's clutch ramps last from its command (0: ideal clutches)
        self.ramps_end = -math.inf  # when the ramps of the last commanded switch end
        self.problem, self.method, self.options = problem, method, options or IpoptOptions()
        self.mpc = mpc or MpcOptions()
        self.every = max(1, int(round(self.mpc.period / ref.dt)))  # inner samples per re-plan
        self.t_end = float(ref.t[-1])
        self.intervals = method.per_stage(problem.n_stages)
        self.stage = 0  # the stage of problem.modes the plant is commanded in
        self.plan, self.t0 = plan, float(ref.t[0])  # the applied plan and the absolute time of its start
        # realtime: (apply at, plan, its start, its step's record): the solve still under way, no re-plan meanwhile
        self.waiting: tuple[float, OcpResult, float, dict] | None = None
        self.commanded = False  # the clutches of the next switch are commanded, the plan's stage not yet over
        self.steps: list[dict] = []  # per re-plan: t, wall seconds, iterations, status, accepted, solver
        self.adapt = None
        if self.mpc.estimate:  # the uncertain model's problem and plan, and the estimator
            from bistiff.control.estimate import Adaptation, torque_sensor

            sensor = None if self.mpc.torque_noise is None else torque_sensor(plant or system)
            self.adapt = Adaptation(system, problem, plan, method, self.options, ref.dt, self.mpc.estimate_prior,
                                    self.d.noise, self.mpc.compiled, sensor, self.mpc.torque_noise or 0.0,
                                    self.d.seed)
            self.problem, self.plan = self.adapt.problem, self.adapt.plan
        self._build()

    def _build(self) -> None:
        """Every NLP solver the re-plans will use, built before the motion: one per number of remaining stages.

        A controller is built before it runs, so the step times are the solves'; cached with the system.
        """
        from bistiff.nlp.sqp import prepare
        from bistiff.ocp.attempt import nlp_solver
        from bistiff.ocp.warm import warm_options

        for k in range(self.problem.n_stages):
            tr = self._transcription(k)
            nlp_solver(tr, warm_options(self.options))
            if self.mpc.solver in SQP_SOLVERS:
                prepare(tr, self.mpc.compiled)

    def _transcription(self, k: int):
        """The NLP of the problem that remains from stage ``k`` on (cached with the system)."""
        from bistiff.ocp.attempt import transcription

        rest = self.problem.with_(modes=self.problem.modes[k:], t_f=self.t_end - self.t0, durations=None,
                                  free_durations=True)
        return transcription(rest, replace(self.method, intervals=tuple(self.intervals[k:])))

    @property
    def blind(self) -> bool:
        """Never: the MPC reads the state."""
        return False

    def switch_time(self) -> float:
        """When the applied plan ends its current stage (absolute, s): the next switch is commanded then."""
        return self.t0 + self.plan.stages[0].duration

    def __call__(self, t: float, x: np.ndarray, mode: Mode | None):
        """The input held from t on and a mode to switch to now (``simulate``'s feedback)."""
        if self.waiting is not None and t >= self.waiting[0] - 1e-12:  # realtime: its solve has ended
            _, self.plan, self.t0, step = self.waiting
            step["applied_at"], self.waiting = t, None
        k = self._sample(t)
        if k is not None:
            self.k_last = k
            x_hat = x + (self.rng.normal(0.0, self.d.noise, x.size) if self.d.noise > 0 else 0.0)
            self.history.append(x_hat)
            if self.adapt is not None:  # the measurements as the re-plans see them
                self.adapt.sense(x)
                if k >= self.delay_k:
                    self.adapt.observe(self.history[k - self.delay_k], mode if mode is not None else
                                       self.problem.modes[self.stage], t > self.ramps_end + self.ref.dt,
                                       k - self.delay_k)
            if k > 0 and k % self.every == 0:
                self._replan(t, self.history[max(0, k - self.delay_k)])
        new_mode = self._switch(t, self.history[-1] if k is not None else None)
        ff = self.plan.controls()
        u = self._lagged(t, np.clip(ff(t - self.t0 + 1e-12), self.lo, self.hi))
        if new_mode is not None:
            self.switched_at.append(t)
            self.ramps_end = t + self.ramp
        return u, new_mode

    def _switch(self, t: float, x_hat: np.ndarray | None) -> Mode | None:
        """The next stage's mode when its (late) command instant has come.

        The clutches are commanded ``advance`` before the applied plan's current stage ends (late by the latency
        and jitter); when it ends, the plan goes on with its next stage (no re-plan in between: the clutches are
        switching).
        """
        last = self.stage + 1 >= self.problem.n_stages
        at = None if last or self.commanded else self._command_time(t, x_hat)
        if at is not None:
            i = self.stage
            late = self.d.late(i)
            following = self.problem.modes[i + 1]
            if not isinstance(following, Mode):
                raise ConfigError("the problem's stages must be clutch modes (a BSA problem)")
            self.pending = (at + late, following)
            self.commanded = True
        if self.commanded and t >= self.switch_time() - 1e-12:
            self.plan, self.t0 = self._dropped(self.plan, self.t0), self.switch_time()
            self.stage += 1
            self.commanded, self.h_last = False, None
            self.waiting = None  # a plan still being solved planned the stage that has ended
        if self.pending is not None and t >= self.pending[0] - 1e-12:
            new, self.pending = self.pending[1], None
            return new
        return None

    def _command_time(self, t: float, x_hat: np.ndarray | None) -> float | None:
        """When the next switch is commanded, if now or by a timer set now; None if not yet.

        ``plan``: ``advance`` + ``lead`` before the applied plan's stage ends. ``state``: when the deflection of the
        spring the switch releases (``guard_of``'s joint) crosses the applied plan's value at that instant, checked
        at the inner samples and extrapolated to the instant between them; within ``WINDOW`` of the plan's instant,
        and at its end if the guard is not reached (a stalled spring).
        """
        planned = self.switch_time() - self.advance
        if self.mpc.switch == "plan":
            planned -= self.lead
            return max(t, planned) if t >= planned - 1e-12 else None
        if t >= planned + WINDOW - 1e-12:
            return t
        if x_hat is None or t < planned - WINDOW:
            return None
        j, value, sign = self._guard()
        th, ps = self.system.index(f"theta{j + 1}"), self.system.index(f"psi{j + 1}")
        h = sign * (x_hat[th] - x_hat[ps] - value)
        h_last, self.h_last = self.h_last, h
        if h >= 0:
            return t
        if h_last is not None and h > h_last and h + (h - h_last) >= 0:
            return t + self.ref.dt * (-h) / (h - h_last)
        return None

    def _guard(self) -> tuple[int, float, float]:
        """(joint, deflection, approach sign) of the applied plan at its next switch's command instant."""
        st = self.plan.stages[0]
        old, new = st.mode, self.problem.modes[self.stage + 1]
        if not (isinstance(old, Mode) and isinstance(new, Mode)):
            raise ConfigError("the plan's stages must be clutch modes (a BSA plan)")
        j = released_joint(self.system, old, new)
        th, ps = self.system.index(f"theta{j + 1}"), self.system.index(f"psi{j + 1}")
        s = max(0.0, 1.0 - self.advance / st.duration)
        x = st.at_normalised(np.array([max(0.0, s - 1e-3), s]))
        return j, float(x[th, 1] - x[ps, 1]), float(np.sign((x[th, 1] - x[ps, 1]) - (x[th, 0] - x[ps, 0])) or 1.0)

    def _dropped(self, plan: OcpResult, t0: float) -> OcpResult:
        """The plan without its first stage (it has ended), timed from that stage's end.

        Its multipliers carried onto the NLP of the stages that remain (``carried_multipliers``), so the first
        re-plan after the switch is warm in the dual too.
        """
        from bistiff.ocp.warm import carried_multipliers

        T0 = plan.stages[0].duration
        stages = tuple(replace(st, t_start=st.t_start - T0) for st in plan.stages[1:])
        old, new = self._transcription(self.stage), self._transcription(self.stage + 1)
        carried = None if plan.multipliers is None or plan.multipliers[0].size != old.nw else \
            carried_multipliers(old, new, 1, plan.multipliers)
        return replace(plan, stages=stages, multipliers=carried)

    def _replan(self, t: float, x_hat: np.ndarray) -> None:
        """Re-plan from ``x_hat`` at t, unless too little is left, a switch is under way or the last solve is.

        ``realtime``: a controller that solves one problem at a time starts the next at the first MPC sample after
        its plan has applied. Each solve's record (``steps``): t, seconds, iterations, status, accepted, solver,
        ``applied_at`` (when its plan took over; None if rejected, or dropped with the stage it planned).
        """
        left = self.t_end - t
        if self.waiting is not None:  # realtime: still solving
            return
        if left < self.mpc.min_remaining or self.pending is not None or self.commanded or \
                (self.stage + 1 < self.problem.n_stages and self.switch_time() - t < self.mpc.min_remaining) or \
                (not self.mpc.replan_in_ramps and t < self.ramps_end - 1e-12):
            return
        start = time.perf_counter()
        # the estimating MPC's model at the latest estimate (its time is the step's)
        system = self.problem.system if self.adapt is None else self.adapt.updated()
        rest = self.problem.with_(system=system, modes=self.problem.modes[self.stage:], t_f=left, x0=x_hat,
                                  durations=None, free_durations=True)
        method = replace(self.method, intervals=tuple(self.intervals[self.stage:]))
        r = resolve(rest, self.plan, method, self.options, elapsed=t - self.t0, max_iter=self.mpc.max_iter,
                    solver=self.mpc.solver, sqp=SqpOptions(compiled=self.mpc.compiled))
        wall = time.perf_counter() - start
        ok = r.success or r.status == REAL_TIME  # a real-time iteration's iterate is applied, converged or not
        step = {"t": t, "seconds": wall, "iterations": r.iterations, "status": r.status, "accepted": ok,
                "solver": r.history[-1].get("solver", "ipopt"), "applied_at": None}
        self.steps.append(step)
        if not ok:
            return
        if self.mpc.realtime:  # the plan from the state at t applies after its solve, on the next inner sample
            at = t + math.ceil(wall / self.ref.dt - 1e-9) * self.ref.dt
            self.waiting = (at, r, t, step)
        else:
            self.plan, self.t0 = r, t
            step["applied_at"] = t

    def breakpoints(self) -> np.ndarray:
        """The inner samples, the plan's grid and a fine grid around the planned switches.

        The timer's instant lies between samples: a switch is made within dt / FINE of it.
        """
        grid = super().breakpoints()
        longest = self.d.clutch_latency + max(self.d.clutch_jitter, default=0.0)
        for tau, _ in self.ref.switches:
            early = tau - self.advance - self.lead
            near = np.arange(early - 0.02, early + 0.02 + longest, self.ref.dt / FINE)
            grid = np.union1d(grid, near[(near > grid[0]) & (near < grid[-1])])
        return grid


def _start(ctrl: MpcController, plan: OcpResult) -> tuple[Controls, np.ndarray]:
    return started(plan, ctrl.d, ctrl.breakpoints(), plan.controls())


def run_mpc(system: System, problem: OcpProblem, plan: OcpResult, ref: Reference, method: Collocation,
            options: IpoptOptions | None = None, mpc: MpcOptions | None = None, *,
            disturbance: Disturbance | None = None, plant: System | None = None,
            samples: int = 2, lead: float = 0.0) -> Trajectory:
    """Simulate the plant (default: the planned system) under the MPC in the ideal simulator.

    ``meta["switched_at"]``: the switch instants; ``meta["mpc"]``: the controller's steps (``step_statistics``).
    ``lead``: each switch commanded this much before the plan's stage ends (with ``switch = "plan"``).
    """
    ctrl = MpcController(system, problem, plan, ref, method, options, mpc, disturbance=disturbance, lead=lead,
                         plant=plant)
    controls, x0 = _start(ctrl, plan)
    schedule = plan.schedule()
    first = None if schedule is None else Schedule((schedule.entries[0],))
    tr = simulate(system if plant is None else plant, x0, controls, first, samples_per_interval=samples,
                  feedback=ctrl)
    tr.meta["switched_at"] = list(ctrl.switched_at)
    tr.meta["mpc"] = ctrl.steps
    if ctrl.adapt is not None:
        tr.meta["estimate"] = ctrl.adapt.summary()
    return tr


def run_mpc_friction(system: System, problem: OcpProblem, plan: OcpResult, ref: Reference, method: Collocation,
                     clutch: ClutchParams, options: IpoptOptions | None = None, mpc: MpcOptions | None = None, *,
                     advance: float = 0.0, disturbance: Disturbance | None = None, plant: System | None = None,
                     samples: int = 2, model=None, lead: float = 0.0) -> Trajectory:
    """The MPC on friction clutches (``simulate_friction``).

    A switch's commands start ``advance`` (+ ``lead``) before the latest plan's switch (the ramps of Section
    II-E), late by the latency and jitter.
    """
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    plant = system if plant is None else plant
    if not isinstance(plant, BsaSystem):
        raise ConfigError("friction clutches need a BSA plant (a system with clutches)")
    model = FrictionModel(plant) if model is None else model
    ramp = clutch.t_separate + clutch.t_connect if clutch.engage == "after_release" else \
        max(clutch.t_separate, clutch.t_connect)
    ctrl = MpcController(system, problem, plan, ref, method, options, mpc, disturbance=disturbance, advance=advance,
                         ramp=ramp, lead=lead, plant=plant)
    controls, x0 = _start(ctrl, plan)
    schedule = plan.schedule()
    if schedule is None:
        raise ConfigError("friction clutches need a BSA plan (its stages are clutch modes)")
    triggered = [schedule.entries[0]]

    def feedback(t, x, _stick_set):
        u, new = ctrl(t, x, None)
        if new is None:
            return u, None
        triggered.append((t + advance, new))  # the commands start now: ``advance`` before the entry
        return u, ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)

    commands = ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)
    spacing = ref.dt / samples if samples > 0 else math.inf
    tr = simulate_friction(model, x0, controls, commands, sample_dt=spacing, feedback=feedback)
    tr.meta["switched_at"] = [t - advance for t, _ in triggered[1:]]
    tr.meta["mpc"] = ctrl.steps
    if ctrl.adapt is not None:
        tr.meta["estimate"] = ctrl.adapt.summary()
    return tr
