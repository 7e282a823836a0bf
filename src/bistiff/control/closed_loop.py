"""Controllers in the ideal simulator: the plan's feedforward plus sampled feedback, saturated, delayed.

The motor commands are the plan's velocities u_ff(t) (played on the plan's own grid, as a motor's
trajectory generator would) plus a correction sampled every ``dt`` (1 kHz by default) and held (zero-order
hold): du_k = -K_k (x_hat_k - x_ref_k) from the hybrid LQR (``bistiff.control.lqr``), or none (open loop).
The measurement x_hat_k is the state ``delay`` seconds earlier (whole samples) plus Gaussian noise; the
command is saturated at the input bounds and passed through a first-order motor lag (time constant
``motor_lag``; exact: between two commands the velocity relaxes exponentially towards the held one, and
the simulators integrate that input). The plant may be another system than the one planned for
(``run(plant=...)``: model errors).

Clutch commands are

- time-triggered: at the plan's switching times (``lead`` s before them: a known lateness compensated), late by
  ``clutch_latency`` plus a per-switch jitter;
- state-triggered: when a guard on the measured state is crossed, checked at the samples: the spring
  deflection theta_i - psi_i of the joint whose spring the switch releases from its brake reaches its
  value in the plan at the switch (crossed from the side the plan approaches it). At each sample the
  guard's value is extrapolated from the last two: a crossing before the next sample sets a timer for
  the predicted instant (a switch quantised to the 1 ms samples cost Sim. 1 0.2 % of its speed). The
  brake holds the spring the motor winds; releasing it when
  the measured deflection, not the clock, says the planned energy is stored is what makes the switch
  robust to a plant that winds faster or slower than the model. If the guard is not reached within
  ``window`` of the planned time, the switch is made then. Latency and jitter apply after the trigger.

A clutch acts ``Disturbance.late`` after its command: the latency plus the switch's jitter, never before the
command (a negative sum acts at once), for every controller alike. ``lead_of`` gives the lead that puts the
planned instant in the middle of that lateness range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.control.lqr import HybridLqr, Reference
from bistiff.control.plant_loop import Disturbance, PlantLoop
from bistiff.errors import ConfigError
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.result import OcpResult
from bistiff.params import ClutchParams
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Trajectory

__all__ = ["Disturbance", "Loop", "PendingSwitch", "SampledController",
           "run", "run_friction", "Trigger", "TRIGGERS", "guard_of",
           "released_joint", "started", "lead_of"]

Trigger = Literal["time", "state"]  # when a clutch switches: at the plan's times, or on the measured state
TRIGGERS: tuple[Trigger, ...] = get_args(Trigger)
RESOLUTION = 1e-9  # rad/s: a blind controller's velocity commands are quantised to this (``played``)
FINE = 20  # breakpoints per sample near a state-triggered switch: it is made within dt / FINE of its instant


@dataclass(frozen=True, kw_only=True)
class Loop:
    """How a controller meets the plant.

    The ``disturbance``, the ``plant`` (None: the planned system), output ``samples`` per controller sample (0: only
    where the simulator stops), the ``lead`` of time-triggered switches and, on friction clutches, how far ahead
    (``advance``, s) a switch's ramps are commanded.
    """

    disturbance: Disturbance = field(default_factory=Disturbance)
    plant: System | None = None
    samples: int = 2
    lead: float = 0.0
    advance: float = 0.0


@dataclass(frozen=True)
class PendingSwitch:
    """A commanded switch waiting for its latency: the clutches act at ``at`` (absolute, s), into ``mode``."""

    at: float
    mode: Mode


def lead_of(latency: float, jitter: float) -> float:
    """The lead (s) that centres a switch on its planned instant: the middle of its lateness range.

    A clutch commanded at c acts in [c + max(0, latency - jitter), c + latency + jitter] (``Disturbance.late``
    for a jitter uniform in [-jitter, jitter]); commanded this much before the planned instant, it acts within
    half that range of it: the least worst-case timing error.
    """
    return 0.5 * (max(0.0, latency - jitter) + latency + jitter)


def released_joint(system: System, old: Mode, new: Mode) -> int:
    """The joint a switch from ``old`` to ``new`` releases: its spring from its brake into the link.

    DEC -> SEA (its deflection is the energy stored); else the first joint whose clutch changes.
    """
    changing = [j for j in range(system.n) if old.clutches[j] != new.clutches[j]]
    return next((j for j in changing if old.clutches[j] is Clutch.DEC), changing[0])


def started(plan: OcpResult, d: Disturbance, grid: np.ndarray, ff: Controls) -> tuple[Controls, np.ndarray]:
    """The feedforward ``ff`` on a controller's breakpoints ``grid`` and the initial state (offset by ``d``)."""
    controls = Controls(grid, np.array([ff(0.5 * (a + b)) for a, b in zip(grid[:-1], grid[1:], strict=True)]))
    x0 = plan.x0.copy()
    if d.x0_offset is not None:
        x0 = x0 + np.asarray(d.x0_offset, float)
    return controls, x0


def guard_of(system: System, plan: OcpResult, i: int, ref: Reference | None = None,
             advance: float = 0.0) -> tuple[int, float, float]:
    """The state-triggered guard of switch ``i`` (into stage i + 1): (joint, planned value, approach sign).

    The spring deflection theta_j - psi_j of the joint whose spring the switch releases from its brake
    (DEC -> SEA; else the first joint whose clutch changes), at the end of the plan's stage before the
    switch; the sign of its rate there says from which side it is approached (the guard fires on crossing
    it from that side). With ``advance`` > 0 (friction clutches commanded that early, ``ref`` needed): its
    value in the plan ``advance`` s before the switch, where the command is given. With a reference of the
    lagged motor (``plan_reference(..., motor_lag=...)``, wider than the system's state): its deflection and its
    rate just before the switch (or the command, ``advance`` earlier), the motion a lagged plant makes.
    """
    before, after = plan.stages[i], plan.stages[i + 1]
    old, new = before.mode, after.mode
    if not (isinstance(old, Mode) and isinstance(new, Mode)):
        raise ConfigError("the plan's stages must be clutch modes (a BSA plan)")
    j = released_joint(system, old, new)
    th, ps = system.index(f"theta{j + 1}"), system.index(f"psi{j + 1}")
    if ref is not None and ref.x.shape[1] > system.nx:
        # from the samples before the instant only (one past the switch would fold its kink into the value)
        at = max(float(ref.t[0]) + ref.dt, before.t_start + before.duration - advance)
        k = max(1, min(int(np.searchsorted(ref.t, at, side="right")) - 1, len(ref.t) - 1))
        defl = ref.x[:, th] - ref.x[:, ps]
        rate = (defl[k] - defl[k - 1]) / ref.dt
        return j, float(defl[k] + rate * (at - ref.t[k])), float(np.sign(rate) or 1.0)
    if advance > 0:
        if ref is None:
            raise ConfigError("guard_of: advance > 0 needs the plan's reference (ref)")
        at = max(float(ref.t[0]), before.t_start + before.duration - advance)
        defl = ref.x[:, th] - ref.x[:, ps]
        k = min(int(np.searchsorted(ref.t, at, side="right")) - 1, len(ref.t) - 2)
        value = float(np.interp(at, ref.t, defl))
        return j, value, float(np.sign(defl[k + 1] - defl[k]) or 1.0)
    x_minus, u = before.X[:, -1], before.U[:, -1]
    rate = np.asarray(system.flow(old).f(x_minus, u)).ravel()
    return j, float(x_minus[th] - x_minus[ps]), float(np.sign(rate[th] - rate[ps]) or 1.0)


class SampledController:
    """The feedback of ``simulate``: feedforward, sampled LQR correction, saturation, lag, clutch trigger."""

    def __init__(self, system: System, plan: OcpResult, ref: Reference, lqr: HybridLqr | None, *,
                 trigger: Trigger = "time", disturbance: Disturbance | None = None, window: float = 0.02,
                 advance: float = 0.0, lead: float = 0.0):
        if trigger not in TRIGGERS:
            raise ValueError(f"trigger = {trigger!r}: must be one of {', '.join(TRIGGERS)}")
        self.system, self.ref, self.lqr, self.trigger = system, ref, lqr, trigger
        self.plant_loop = PlantLoop(system, ref, disturbance)  # samples, measurement, saturation, motor lag
        self.d = self.plant_loop.d
        self.ff = plan.controls()
        self.window = window
        self.du = np.zeros(system.nu)
        self.next_switch = 0  # state trigger: the next switch to make
        self.pending: PendingSwitch | None = None  # a triggered switch waiting for its latency
        self.advance = advance  # friction clutches: commands this early, so the guard is the plan's state then
        if not (isinstance(lead, (int, float)) and math.isfinite(lead) and lead >= 0):
            raise ValueError(f"lead = {lead!r}: must be a time >= 0 (s)")
        self.lead = float(lead)  # switches are commanded this much before the plan's instant (the lateness expected)
        self.early = self.advance + self.lead  # the state trigger's guard: the tracked motion's deflection then
        # an LQR designed on the lagged motor (``plan_reference(..., motor_lag=...)``) tracks the lagged motion,
        # its states the motor velocities too; a state trigger then fires on that motion's deflections
        self.tracked = ref if lqr is None else lqr.reference
        self.lag_at = system.design_slice().start if self.tracked.x.shape[1] > system.nx else None
        self.omegas: list[np.ndarray] = []  # the motor velocities at the samples (an LQR on the lagged motor)
        self.guards = ([guard_of(system, plan, i, self.tracked, self.early) for i in range(len(ref.switches))]
                       if trigger == "state" else [])
        self.switched_at: list[float] = []
        self.h_last: float | None = None  # the guard's value at the last sample (a crossing fires it)

    def __call__(self, t: float, x: np.ndarray, mode: Mode | None
                 ) -> tuple[np.ndarray | Callable[[float], np.ndarray], Mode | None]:
        """The input held from t on and a mode to switch to now (``simulate``'s feedback)."""
        new_mode = None
        k = self.plant_loop.sample(t)
        if k is not None and not self.blind:
            x_hat = self.plant_loop.measure(k, x)
            if self.lqr is not None:
                self.du = self._correction(t, k)
            if self.trigger == "state":
                new_mode = self._state_trigger(t, x_hat)
        if self.pending is not None and t >= self.pending.at - 1e-12:
            new_mode, self.pending = self.pending.mode, None
        u = self.plant_loop.lagged(t, self.plant_loop.saturated(self.ff(t + 1e-12) + self.du))
        if new_mode is not None:
            self.switched_at.append(t)
        return u, new_mode

    def _correction(self, t: float, k: int) -> np.ndarray:
        """The LQR's input correction at sample k, from the measurement ``delay`` earlier."""
        kd = max(0, k - self.plant_loop.delay_k)
        x = self.plant_loop.history[kd]
        if self.lag_at is not None:
            omega = self.plant_loop.motor_velocity(t)
            self.omegas.append(self.tracked.x[k, self.lag_at:self.lag_at + self.system.n] if omega is None
                               else omega[:self.system.n])
            x = np.insert(x, self.lag_at, self.omegas[min(kd, len(self.omegas) - 1)])
        return -self.lqr.gain(kd) @ (x - self.tracked.x[kd]) if self.lqr is not None else self.du

    @property
    def blind(self) -> bool:
        """True when the commands do not read the state (open loop, clutches by the clock): a function of time."""
        return self.lqr is None and self.trigger == "time"

    def played(self, times: np.ndarray) -> Controls:
        """A blind controller's inputs as Controls on ``times`` (every instant a simulator would call it).

        The saturated feedforward held, through the motor lag (``Controls.lag``, exact), and quantised to
        ``RESOLUTION`` (a plan's "zero" is +-1e-16 and its bounds 2 + 1e-8: no motor resolves that): simulated
        without feedback, intervals with the same command need no integrator restart (the same motion, faster).
        """
        if not self.blind:  # an internal invariant, not bad input
            raise AssertionError("expected self.blind")
        cmd = np.array([self.plant_loop.saturated(self.ff(t + 1e-12)) for t in times[:-1]])
        cmd = np.round(cmd / RESOLUTION) * RESOLUTION
        return Controls(times, cmd, lag=self.d.motor_lag, lag_start=self.d.motor_start)

    def _state_trigger(self, t: float, x_hat: np.ndarray) -> Mode | None:
        i = self.next_switch
        if i >= len(self.guards) or self.pending is not None:
            return None
        tau, new = self.ref.switches[i]
        j, planned, sign = self.guards[i]
        th, ps = self.system.index(f"theta{j + 1}"), self.system.index(f"psi{j + 1}")
        h = sign * (x_hat[th] - x_hat[ps] - planned)
        h_last, self.h_last = self.h_last, h
        late = self.d.late(i)
        if h >= 0 and h_last is not None and h_last < 0:  # crossed since the last sample: now
            at = t
        elif h_last is not None and h < 0 and h > h_last and h + (h - h_last) >= 0:
            at = t + self.ref.dt * (-h) / (h - h_last)  # will cross before the next sample: a timer for then
        elif h_last is not None and h < 0 and h <= h_last and t >= tau - self.early - self.window:
            at = max(t, tau - self.early)  # the spring stopped winding short of its planned deflection (a
            # slipping brake): the guard will not be reached, so the clock decides (releasing at the stall
            # was slower still on Simulation 3's clutches at 20-25 Nm, docs/control.md)
        elif t >= tau - self.early + self.window:
            at = t
        else:
            return None
        self.next_switch += 1
        self.h_last = None
        if at + late > t + 1e-12:
            self.pending = PendingSwitch(at + late, new)
            return None
        return new

    def breakpoints(self) -> np.ndarray:
        """The samples and the plan's control grid: where the held input may change."""
        return np.union1d(self.ref.t, self.ff.times)


def _sampled(system: System, plan: OcpResult, ref: Reference, lqr: HybridLqr | None, trigger: Trigger,
             disturbance: Disturbance | None, advance: float = 0.0, fine: bool = True, lead: float = 0.0):
    """The controller, its sample grid (finer near state-triggered switches if ``fine``), feedforward on it, x0."""
    ctrl = SampledController(system, plan, ref, lqr, trigger=trigger, disturbance=disturbance, advance=advance,
                             lead=lead)
    d = ctrl.d
    grid = ctrl.ff.times if ctrl.blind else ctrl.breakpoints()  # a blind controller samples nothing
    if trigger == "state" and fine:  # the switch instant lies between samples (a timer): a finer grid near it
        longest = d.clutch_latency + max(d.clutch_jitter, default=0.0)
        for tau, _ in ref.switches:
            near = np.arange(tau - ctrl.early - ctrl.window, tau - ctrl.early + ctrl.window + longest, ref.dt / FINE)
            grid = np.union1d(grid, near[(near > grid[0]) & (near < grid[-1])])
    controls, x0 = started(plan, d, grid, ctrl.ff)
    return ctrl, controls, x0


def _late(schedule: Schedule, d: Disturbance, t_max: float, lead: float = 0.0) -> Schedule:
    """The plan's schedule with every switch commanded ``lead`` early, acting ``d.late`` after it (<= t_max)."""
    late = [d.late(i) for i in range(len(schedule.entries) - 1)]
    return Schedule((schedule.entries[0], *[(min(max(t - lead, 0.0) + dt, t_max), m) for (t, m), dt in
                                            zip(schedule.entries[1:], late, strict=True)]))


def run(system: System, plan: OcpResult, ref: Reference, lqr: HybridLqr | None, *, trigger: Trigger = "time",
        loop: Loop | None = None) -> Trajectory:
    """Simulate the plant (``loop.plant``, default the planned system) under a SampledController; the Trajectory.

    ``loop.lead``: switches are commanded this much before the plan's: time-triggered ones by the clock, the state
    trigger's guard is the tracked motion's deflection that much before the switch.
    """
    loop = loop or Loop()
    plant = system if loop.plant is None else loop.plant
    samples = loop.samples
    ctrl, controls, x0 = _sampled(system, plan, ref, lqr, trigger, loop.disturbance, lead=loop.lead)
    schedule = plan.schedule()
    if schedule is not None:
        schedule = _late(schedule, ctrl.d, float(controls.times[-1]), ctrl.lead) if trigger == "time" else \
            Schedule((schedule.entries[0],))
    if ctrl.blind:  # the same inputs at the same instants, played as controls
        when = np.union1d(controls.times, [t for t, _ in (schedule.entries[1:] if schedule else ())])
        tr = simulate(plant, x0, ctrl.played(when[when <= controls.times[-1]]), schedule, samples_per_interval=samples)
    else:
        tr = simulate(plant, x0, controls, schedule, samples_per_interval=samples, feedback=ctrl)
    tr.meta["switched_at"] = [t for t, _ in (schedule.entries[1:] if schedule else ())] + ctrl.switched_at
    return tr


def run_friction(system: System, plan: OcpResult, ref: Reference, lqr: HybridLqr | None, clutch: ClutchParams, *,
                 trigger: Trigger = "time", loop: Loop | None = None, model=None) -> Trajectory:
    """The same controllers on friction clutches (``simulate_friction``): the plant's clutches ramp and slip.

    Time-triggered: the plan's clutch commands (``ClutchCommands.from_schedule``, ``loop.advance`` + ``lead`` s early),
    late by the latency and jitter. State-triggered: a switch's commands start when its guard fires (the guard is
    the plan's state ``advance`` s before the switch), late by the latency and jitter; a predicted crossing
    between samples starts the ramps at its instant (the clutch driver's timer), so no finer grid is needed.
    ``meta["switched_at"]``: the command instants (where the ramps start). ``model``: the plant's
    FrictionModel, when the caller keeps one (its stick sets are built once). ``loop.samples``: output samples per
    controller sample (0: only where the simulator stops, for a caller that reads the final state).
    """
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    loop = loop or Loop()
    plant = system if loop.plant is None else loop.plant
    advance, samples = loop.advance, loop.samples
    if not isinstance(plant, BsaSystem):
        raise ConfigError("friction clutches need a BSA plant (a system with clutches)")
    model = FrictionModel(plant) if model is None else model
    ctrl, controls, x0 = _sampled(system, plan, ref, lqr, trigger, loop.disturbance, advance, fine=False,
                                  lead=loop.lead)
    schedule = plan.schedule()
    if schedule is None:
        raise ConfigError("friction clutches need a BSA plan (its stages are clutch modes)")
    t_max = float(controls.times[-1])
    if trigger == "time":
        schedule = _late(schedule, ctrl.d, t_max, ctrl.lead)
    triggered = [schedule.entries[0]] if trigger == "state" else list(schedule.entries)

    def feedback(t, x, _stick_set):
        u, new = ctrl(t, x, None)
        at = t
        if new is None and ctrl.pending is not None:  # a timer: the clutch's commands start at its instant
            at, new, ctrl.pending = ctrl.pending.at, ctrl.pending.mode, None
            ctrl.switched_at.append(at)
        if new is None:
            return u, None
        triggered.append((at + advance, new))  # the commands start at ``at``: ``advance`` before the entry
        return u, ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)

    commands = ClutchCommands.from_schedule(Schedule(tuple(triggered)), clutch, advance=advance)
    spacing = ref.dt / samples if samples > 0 else math.inf
    if ctrl.blind:  # the same inputs at the same instants, played as controls
        when = np.union1d(controls.times, commands.breakpoints())
        when = when[(when >= controls.times[0]) & (when <= t_max)]
        tr = simulate_friction(model, x0, ctrl.played(when), commands, sample_dt=spacing)
    else:
        tr = simulate_friction(model, x0, controls, commands, sample_dt=spacing,
                               feedback=feedback)
    tr.meta["switched_at"] = [t - advance for t, _ in triggered[1:]]
    return tr
