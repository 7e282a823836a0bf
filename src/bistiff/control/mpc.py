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
that solves one problem at a time; a real-time iteration's plan (``solver = "shooting"``) applies once its feedback
phase has passed (its preparation ran before the measurement) and the next starts once its whole step has. On
friction clutches ``replan_in_ramps =
False`` makes no re-plan while a switch's ramps are under way.

The first plan is the offline optimum itself (``plan``); the re-plans start at the first MPC sample after
t = 0. No re-plan is made once less than ``min_remaining`` of the current stage or of the horizon is left
(the problem then has nothing left to choose): the latest plan finishes the motion.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.control.closed_loop import FINE, Loop, PendingSwitch, released_joint, started
from bistiff.control.lqr import Reference
from bistiff.control.plant_loop import PlantLoop
from bistiff.control.replan import SWITCHES, Applied, MpcOptions, MpcStep, PendingPlan, Replanner
from bistiff.control.steps import step_statistics
from bistiff.errors import ConfigError
from bistiff.hybrid.modes import Mode
from bistiff.ocp.result import OcpResult
from bistiff.params import ClutchParams
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Trajectory

__all__ = ["MpcOptions", "MpcController", "Replanner", "run_mpc", "run_mpc_friction", "step_statistics", "SWITCHES"]

WINDOW = 0.02  # s: the state trigger waits at most this long past the plan's instant (and looks this early)


class MpcController:
    """The feedback of ``simulate`` (module docstring): re-plans at the MPC samples, plays the latest plan.

    The re-planning is the ``Replanner``'s; the controller keeps the plant loop's side (samples, noise, delay,
    motor lag: ``SampledController``), the plan the plant plays (``applied``), a re-plan waiting for its solve time
    (``waiting``) and every re-plan's record (``steps``).
    """

    def __init__(self, replanner: Replanner, plan: OcpResult, ref: Reference, loop: Loop | None = None, *,
                 ramp: float = 0.0):
        """The MPC of ``replanner`` from ``plan``, on ``ref``'s samples.

        ``loop``: the disturbance, the plant a torque sensor reads (default the planned system), the switches'
        ``lead`` and, on friction clutches, ``advance``; ``ramp``: how long a switch's clutch ramps last from its
        command (0: ideal clutches).
        """
        loop = loop or Loop()
        system = replanner.problem.system
        if not (isinstance(loop.lead, (int, float)) and math.isfinite(loop.lead) and loop.lead >= 0):
            raise ValueError(f"lead = {loop.lead!r}: must be a time >= 0 (s)")
        self.system, self.ref = system, ref
        self.plant_loop = PlantLoop(system, ref, loop.disturbance)  # samples, measurement, saturation, motor lag
        self.d = self.plant_loop.d
        self.advance, self.lead = loop.advance, float(loop.lead)  # the switches' commands this much early
        self.pending: PendingSwitch | None = None  # a commanded switch waiting for its latency
        self.switched_at: list[float] = []
        self.h_last: float | None = None  # the state trigger's guard at the last sample
        self.plan_times = plan.controls().times  # the offline plan's grid: where its held input changes
        self.ramp = ramp
        self.ramps_end = -math.inf  # when the ramps of the last commanded switch end
        self.replanner = replace(replanner, t_end=float(ref.t[-1]))
        self.mpc = replanner.mpc
        self.every = max(1, int(round(self.mpc.period / ref.dt)))  # inner samples per re-plan
        self.t_end = float(ref.t[-1])
        self.applied = Applied(plan, float(ref.t[0]))  # the plan played, its start (absolute), its stage
        self.waiting: PendingPlan | None = None  # realtime: the solve still under way, no re-plan meanwhile
        self.busy_until = -math.inf  # realtime: a real-time iteration's whole step ends (its plan applied sooner)
        self.commanded = False  # the clutches of the next switch are commanded, the plan's stage not yet over
        self.steps: list[MpcStep] = []  # per re-plan
        self.adapt = None
        if self.mpc.estimate:  # the uncertain model's problem and plan, and the estimator
            from bistiff.control.estimate import Adaptation, torque_sensor

            plant = system if loop.plant is None else loop.plant
            sensor = None if self.mpc.torque_noise is None else torque_sensor(plant)
            self.adapt = Adaptation(self.replanner, plan, ref.dt, noise_std=self.d.noise, sensor=sensor,
                                    seed=self.d.seed)
            self.replanner = replace(self.replanner, problem=self.adapt.problem)
            self.applied = Applied(self.adapt.plan, self.applied.t0)
        self.problem = self.replanner.problem
        self.replanner.build()

    @property
    def blind(self) -> bool:
        """Never: the MPC reads the state."""
        return False

    def __call__(self, t: float, x: np.ndarray, mode: Mode | None):
        """The input held from t on and a mode to switch to now (``simulate``'s feedback)."""
        if self.waiting is not None and t >= self.waiting.at - 1e-12:  # realtime: its solve has ended
            self.applied = self.waiting.applied
            self.steps[self.waiting.step] = replace(self.steps[self.waiting.step], applied_at=t)
            self.waiting = None
        pl = self.plant_loop
        k = pl.sample(t)
        if k is not None:
            x_hat = pl.measure(k, x)
            if self.adapt is not None:  # the measurements as the re-plans see them
                self.adapt.sense(x)
                if k >= pl.delay_k:
                    self.adapt.observe(pl.history[k - pl.delay_k], mode if mode is not None else
                                       self.problem.modes[self.applied.stage], t > self.ramps_end + self.ref.dt,
                                       k - pl.delay_k)
            if k > 0 and k % self.every == 0:
                self._replan(t, pl.delayed(k))
        new_mode = self._switch(t, x_hat if k is not None else None)
        ff = self.applied.plan.controls()
        u = pl.lagged(t, pl.saturated(ff(t - self.applied.t0 + 1e-12)))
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
        stage = self.applied.stage
        last = stage + 1 >= self.problem.n_stages
        at = None if last or self.commanded else self._command_time(t, x_hat)
        if at is not None:
            following = self.problem.modes[stage + 1]
            if not isinstance(following, Mode):
                raise ConfigError("the problem's stages must be clutch modes (a BSA problem)")
            self.pending = PendingSwitch(at + self.d.late(stage), following)
            self.commanded = True
        if self.commanded and t >= self.applied.stage_end - 1e-12:
            self.applied = self.replanner.dropped(self.applied)
            self.commanded, self.h_last = False, None
            self.waiting = None  # a plan still being solved planned the stage that has ended
        if self.pending is not None and t >= self.pending.at - 1e-12:
            new, self.pending = self.pending.mode, None
            return new
        return None

    def _command_time(self, t: float, x_hat: np.ndarray | None) -> float | None:
        """When the next switch is commanded, if now or by a timer set now; None if not yet.

        ``plan``: ``advance`` + ``lead`` before the applied plan's stage ends. ``state``: when the deflection of the
        spring the switch releases (``guard_of``'s joint) crosses the applied plan's value at that instant, checked
        at the inner samples and extrapolated to the instant between them; within ``WINDOW`` of the plan's instant,
        and at its end if the guard is not reached (a stalled spring).
        """
        planned = self.applied.stage_end - self.advance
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
        st = self.applied.plan.stages[0]
        old, new = st.mode, self.problem.modes[self.applied.stage + 1]
        if not (isinstance(old, Mode) and isinstance(new, Mode)):
            raise ConfigError("the plan's stages must be clutch modes (a BSA plan)")
        j = released_joint(self.system, old, new)
        th, ps = self.system.index(f"theta{j + 1}"), self.system.index(f"psi{j + 1}")
        s = max(0.0, 1.0 - self.advance / st.duration)
        x = st.at_normalised(np.array([max(0.0, s - 1e-3), s]))
        return j, float(x[th, 1] - x[ps, 1]), float(np.sign((x[th, 1] - x[ps, 1]) - (x[th, 0] - x[ps, 0])) or 1.0)

    def _replan(self, t: float, x_hat: np.ndarray) -> None:
        """Re-plan from ``x_hat`` at t, unless too little is left, a switch is under way or the last solve is.

        ``realtime``: a controller that solves one problem at a time starts the next at the first MPC sample after
        its plan has applied. Each solve's ``MpcStep`` in ``steps``, its ``applied_at`` set when its plan takes over.
        """
        if self.waiting is not None or t < self.busy_until - 1e-12:  # realtime: still solving
            return
        stage_left = self.applied.stage_end - t
        if self.t_end - t < self.mpc.min_remaining or self.pending is not None or self.commanded or \
                (self.applied.stage + 1 < self.problem.n_stages and stage_left < self.mpc.min_remaining) or \
                (not self.mpc.replan_in_ramps and t < self.ramps_end - 1e-12):
            return
        start = time.perf_counter()
        if x_hat.size < self.system.nx:  # a model with the motor lag as a state: the motors' encoders read it
            omega = self.plant_loop.motor_velocity(t)  # (None only before a settled motor's first command)
            x_hat = self.system.with_motor_velocity(x_hat, self.plant_loop.u_held if omega is None else omega)
        # the estimating MPC's model at the latest estimate (its time is the step's)
        system = None if self.adapt is None else self.adapt.updated()
        updating = time.perf_counter() - start
        step, plan = self.replanner.replan(t, x_hat, self.applied, system)
        step = replace(step, seconds=step.seconds + updating)
        if plan is None:
            self.steps.append(step)
            return
        if self.mpc.realtime:  # the plan from the state at t applies after its solve, on the next inner sample
            # (a prepared step: after its feedback phase, the measurement to the command)
            latency = step.seconds if step.feedback_seconds is None else step.feedback_seconds
            at = t + math.ceil(latency / self.ref.dt - 1e-9) * self.ref.dt
            self.busy_until = t + step.seconds
            self.steps.append(step)
            self.waiting = PendingPlan(at, plan, len(self.steps) - 1)
        else:
            self.applied = plan
            self.steps.append(replace(step, applied_at=t))

    def breakpoints(self) -> np.ndarray:
        """The inner samples, the plan's grid and a fine grid around the planned switches.

        The timer's instant lies between samples: a switch is made within dt / FINE of it.
        """
        grid = np.union1d(self.ref.t, self.plan_times)
        longest = self.d.clutch_latency + max(self.d.clutch_jitter, default=0.0)
        for tau, _ in self.ref.switches:
            early = tau - self.advance - self.lead
            near = np.arange(early - 0.02, early + 0.02 + longest, self.ref.dt / FINE)
            grid = np.union1d(grid, near[(near > grid[0]) & (near < grid[-1])])
        return grid


def _start(ctrl: MpcController, plan: OcpResult) -> tuple[Controls, np.ndarray]:
    """The feedforward on the controller's breakpoints and the plant's start (without the model's lag state)."""
    return started(plan.without_motor_velocity(ctrl.system), ctrl.d, ctrl.breakpoints(), plan.controls())


def _plant(model: System, loop: Loop) -> System:
    """The plant an MPC run simulates: ``loop.plant``, else its model (without a lag state: the loop lags itself)."""
    if loop.plant is not None:
        return loop.plant
    return model.with_motor_lag(0.0) if model.motor_lag > 0 else model


def _finished(tr: Trajectory, ctrl: MpcController, switched_at: list[float]) -> Trajectory:
    """The run's trajectory with its switches, the steps (``MpcStep.as_dict``) and the estimate in ``meta``."""
    tr.meta["switched_at"] = switched_at
    tr.meta["mpc"] = [s.as_dict() for s in ctrl.steps]
    if ctrl.adapt is not None:
        tr.meta["estimate"] = ctrl.adapt.summary()
    return tr


def run_mpc(replanner: Replanner, plan: OcpResult, ref: Reference, loop: Loop | None = None) -> Trajectory:
    """Simulate the plant (``loop.plant``, default the planned system) under the MPC in the ideal simulator.

    ``meta["switched_at"]``: the switch instants; ``meta["mpc"]``: the controller's steps (``step_statistics``).
    ``loop.lead``: each switch commanded this much before the plan's stage ends (with ``switch = "plan"``).
    """
    loop = loop or Loop()
    ctrl = MpcController(replanner, plan, ref, loop)
    controls, x0 = _start(ctrl, plan)
    schedule = plan.schedule()
    first = None if schedule is None else Schedule((schedule.entries[0],))
    tr = simulate(_plant(ctrl.system, loop), x0, controls, first, samples_per_interval=loop.samples, feedback=ctrl)
    return _finished(tr, ctrl, list(ctrl.switched_at))


def run_mpc_friction(replanner: Replanner, plan: OcpResult, ref: Reference, clutch: ClutchParams,
                     loop: Loop | None = None, *, model=None) -> Trajectory:
    """The MPC on friction clutches (``simulate_friction``; ``model``: the plant's FrictionModel, when kept).

    A switch's commands start ``loop.advance`` (+ ``lead``) before the latest plan's switch (the ramps of Section
    II-E), late by the latency and jitter. ``loop.samples`` output samples per controller sample (0: only where the
    simulator stops).
    """
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    loop = loop or Loop()
    plant = _plant(replanner.problem.system, loop)
    if not isinstance(plant, BsaSystem):
        raise ConfigError("friction clutches need a BSA plant (a system with clutches)")
    model = FrictionModel(plant) if model is None else model
    ramp = clutch.t_separate + clutch.t_connect if clutch.engage == "after_release" else \
        max(clutch.t_separate, clutch.t_connect)
    ctrl = MpcController(replanner, plan, ref, replace(loop, plant=plant), ramp=ramp)
    controls, x0 = _start(ctrl, plan)
    schedule = plan.schedule()
    if schedule is None:
        raise ConfigError("friction clutches need a BSA plan (its stages are clutch modes)")
    triggered = [schedule.entries[0]]
    advance = loop.advance

    def feedback(t, x, _stick_set):
        u, new = ctrl(t, x, None)
        if new is None:
            return u, None
        triggered.append((t + advance, new))  # the commands start now: ``advance`` before the entry
        return u, ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)

    commands = ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)
    spacing = ref.dt / loop.samples if loop.samples > 0 else math.inf
    tr = simulate_friction(model, x0, controls, commands, sample_dt=spacing, feedback=feedback)
    return _finished(tr, ctrl, [t - advance for t, _ in triggered[1:]])
