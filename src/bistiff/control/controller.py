"""The controller a robot's control loop runs: the shrinking-horizon MPC as prepare / feedback calls.

``Controller(experiment, plan)`` holds the plan (the offline optimum, or one given) and the real-time iterations
of what remains of its problem (``bistiff.control.shooting_mpc``), built in the constructor. A loop calls::

    ctrl = Controller(load("sim1.toml"))
    ctrl.reset()
    for each MPC sample t:
        ctrl.prepare(t)                     # before the measurement: linearise around the plan shifted to t
        cmd = ctrl.feedback(t, x_measured)  # after it: one QP; cmd.u (motor velocity commands, rad/s),
        send(cmd.u, cmd.mode)               # cmd.mode (the clutches now), cmd.switch_at (when to command
                                            # the next stage's mode, s; None in the last stage)

With ``[actuator] clutch_latency`` L, ``switch_at`` is L before the plan's switch (the clutches act L after their
command); with ``[actuator] motor_lag`` the model's state ends with the motor velocities (``omega1..n``, as the
motors' encoders read them) and ``cmd.u`` are the lagged motors' velocity commands.

Between samples the loop holds ``cmd.u`` (or plays ``ctrl.plan`` from ``ctrl.t0``). A stage ends at
``cmd.switch_at``: the next ``prepare`` after it plans the stages that remain. No re-plan is made with less than
``MIN_REMAINING`` of the stage or the horizon left (the plan in force finishes it). ``statistics()``: the phases'
times (ms: median, p99, max), the steps made, how many of their QPs the preparation had solved ahead (``qp_paths``:
``predicted``, else ``solver``, or ``failed``: the solver failed, no step; ``bistiff.ocp.parametric_qp``) and
whether the iterations' derivatives run compiled (``compiled``: asked for by default, interpreted when there is no
C compiler).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bistiff.control.shooting_mpc import ShootingReplanner
from bistiff.hybrid.modes import Mode
from bistiff.ocp.result import OcpResult

__all__ = ["Controller", "Command", "MIN_REMAINING", "run_loop", "histogram"]

MIN_REMAINING = 0.002  # s: no re-plan with less of the current stage or of the horizon left


@dataclass(frozen=True)
class Command:
    """What the robot is told at a sample: motor velocity commands, the clutch mode, when the next switch is due."""

    u: np.ndarray
    mode: Mode
    switch_at: float | None  # s: when to command the next stage's clutches (its switch a clutch latency later)


class Controller:
    """The MPC as a robot's loop calls it (module docstring)."""

    def __init__(self, experiment: Any, plan: OcpResult | None = None, *, solver: str = "daqp",
                 compiled: bool = True):
        """The controller of ``experiment``'s problem, from ``plan`` (default the offline optimum).

        ``experiment``: an ``Experiment`` (``bistiff.experiments``: its problem, method, solver options, intervals);
        ``solver``: the QP solver when the prepared solution does not hold; ``compiled``: the derivatives as machine
        code when a C compiler is present (compiled once per machine, cached).
        """
        from bistiff.ocp.solve import solve

        self.problem = experiment.problem()
        self.latency = float(getattr(experiment, "clutch_latency", 0.0))  # s, from a clutch command to its switch
        self.offline = plan if plan is not None else solve(self.problem, experiment.method, experiment.ipopt)
        self.replanner = ShootingReplanner(self.problem, experiment.intervals(), solver=solver, compiled=compiled)
        self.replanner.build()
        self.reset()

    def reset(self) -> None:
        """Back to the offline plan at t = 0, the statistics cleared."""
        self.plan, self.t0, self.stage = self.offline, 0.0, 0
        self._prepared: tuple | None = None
        self._step: tuple | None = None
        self.prepare_ms: list[float] = []
        self.feedback_ms: list[float] = []
        self.paths: list[str] = []

    @property
    def modes(self) -> tuple[Mode, ...]:
        """The problem's mode sequence."""
        return tuple(self.problem.modes)

    def _adopt(self) -> None:
        """The last feedback's iterate as the plan in force (after the command is out)."""
        if self._step is not None:
            t, k, rti, step, x = self._step
            self.plan, self.t0 = self.replanner.result(rti.ms, step.w, x, 0.0), t
            self._step = None

    def prepare(self, t: float) -> None:
        """Linearise around the plan shifted to ``t`` (before the measurement at ``t``)."""
        start = time.perf_counter()
        self._adopt()
        while self.stage + 1 < len(self.modes) and t >= self.t0 + self.plan.stages[0].duration - 1e-12:
            # the stage has ended: plan the ones that remain
            self.t0, self.stage = self.t0 + self.plan.stages[0].duration, self.stage + 1
            self.plan = self.plan.after_first_stage()
        left = self.t0 + self.plan.stages[0].duration - t
        if left < MIN_REMAINING or self.problem.t_f - t < MIN_REMAINING:
            self._prepared = None
            return
        rti, prep = self.replanner.prepare(self.stage, self.plan, t - self.t0, self.problem.t_f - t)
        self._prepared = (t, rti, prep)
        self.prepare_ms.append((time.perf_counter() - start) * 1e3)

    def feedback(self, t: float, x: np.ndarray) -> Command:
        """The command at ``t`` from the measured state ``x`` (one QP when ``prepare(t)`` prepared one)."""
        start = time.perf_counter()
        x = np.asarray(x, float)
        n = self.problem.system.n
        if self._prepared is not None and abs(self._prepared[0] - t) < 1e-9:
            _, rti, prep = self._prepared
            step = self.replanner.feedback(self.stage, rti, prep, x)
            self._prepared, self._step = None, (t, self.stage, rti, step, x)
            T0 = float(prep.w[rti.v[0]] + step.dv[0])  # the first stage's duration (no copy of w's v-part)
            cmd = Command(step.command[:n], self.modes[self.stage],
                          t + T0 - self.latency if self.stage + 1 < len(self.modes) else None)
            self.feedback_ms.append((time.perf_counter() - start) * 1e3)
            self.paths.append(step.path)
            return cmd
        ff = self.plan.controls()
        u = ff(min(max(t - self.t0, 0.0), ff.times[-1]))
        end = self.t0 + self.plan.stages[0].duration
        return Command(np.asarray(u, float)[:n], self.modes[self.stage],
                       end - self.latency if self.stage + 1 < len(self.modes) else None)

    def statistics(self) -> dict:
        """The phases' times (ms: median, p99, max), how many steps were made, the QPs' paths, ``compiled``."""
        def stats(v: list[float]) -> dict:
            a = np.array(v)
            return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max())} \
                if a.size else {"median": None, "p99": None, "max": None}

        return {"steps": len(self.feedback_ms), "prepare_ms": stats(self.prepare_ms),
                "feedback_ms": stats(self.feedback_ms),
                "qp_paths": {p: self.paths.count(p) for p in ("predicted", "solver", "failed")},
                "compiled": self.replanner.runs_compiled}


def run_loop(ctrl: Controller, *, period: float = 0.005, rate: float = 1000.0):
    """The controller against bistiff's simulator in a ``rate`` Hz loop, an MPC step every ``period`` s.

    At each loop sample the command of ``ctrl.feedback`` is held to the next; at the MPC samples ``prepare`` comes
    first. A clutch switch is commanded at the first loop sample at or after the plan's ``switch_at`` and made at
    the first one at or after its command plus the clutch latency. The motion (a ``Trajectory``) and the
    controller's statistics.
    """
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import Controls

    t_f = ctrl.problem.t_f
    if not 0 < period <= t_f or not rate > 0:
        raise ValueError(f"period = {period!r} s, rate = {rate!r} Hz: a period within the horizon, a rate > 0")
    dt = 1.0 / rate
    every = max(1, round(period / dt))
    times = np.append(np.arange(0.0, t_f - 0.5 * dt, dt), t_f)
    system = ctrl.problem.system
    ctrl.reset()
    commanded, acts = 0, 0.0  # the stage whose clutches are commanded, and when they act

    def hook(t: float, x: np.ndarray, mode):
        nonlocal commanded, acts
        k = int(round(t / dt))
        if k % every == 0:
            ctrl.prepare(t)
        cmd = ctrl.feedback(t, x)
        commanded = max(commanded, ctrl.stage)
        if cmd.switch_at is not None and t >= cmd.switch_at - 1e-12 and commanded == ctrl.stage:
            commanded, acts = ctrl.stage + 1, t + ctrl.latency
        target = ctrl.modes[commanded if t >= acts - 1e-12 else commanded - 1]
        return cmd.u, (target if target != mode else None)

    x0 = ctrl.problem.x0 if ctrl.problem.x0 is not None else system.rest_state()
    from bistiff.simulate.inputs import Schedule

    tr = simulate(system, x0, Controls(times, np.zeros((times.size - 1, system.nu))),
                  Schedule(((0.0, ctrl.modes[0]),)), samples_per_interval=2, feedback=hook)
    return tr, ctrl.statistics()


def histogram(values: list[float], bins: int = 10, width: int = 40) -> list[str]:
    """A text histogram of times (ms), one line per bin: its range, a bar, the count."""
    a = np.asarray(values, float)
    if a.size == 0:
        return ["(no steps)"]
    counts, edges = np.histogram(a, bins=bins)
    top = max(int(counts.max()), 1)
    return [f"{lo:8.3f} - {hi:8.3f} ms | {'#' * round(width * c / top):<{width}} {c}"
            for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True)]
