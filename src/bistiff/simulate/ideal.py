"""Event-driven simulation of the switched-impulsive system (eq. 8) with commanded switching times.

Each mode's flow map is integrated with an adaptive 8th-order Runge-Kutta method (DOP853) from one
breakpoint (a control-grid time or a switching time) to the next, so no discontinuity ever lies inside an
integration step; at a switching time the jump map of the new mode (eq. 7) is applied exactly once.
The motor work is integrated alongside the state, so the energy balance E(t) - E(0) = W_motor(t) +
sum(impact losses) can be checked on the output.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

import bistiff.budget as budget
from bistiff.actuators.base import System
from bistiff.errors import IntegrationError, expect
from bistiff.hybrid.modes import Mode
from bistiff.simulate.common import DEFAULT_ATOL, DEFAULT_RTOL, columns_for, held, numeric
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Event, Segment, Trajectory

__all__ = ["simulate"]


Feedback = Callable[[float, np.ndarray, "Mode | None"],
                    "tuple[np.ndarray | Callable[[float], np.ndarray], Mode | None]"]


def _switch(system: System, nm: Any, x: np.ndarray, mode: Mode | None, new: Mode | None, u: np.ndarray, t: float,
            note: str = "") -> tuple[np.ndarray, Event]:
    """The jump into ``new`` at t, and its event (with the energy the jump changes, at input u)."""
    e_before = system.total_energy(x, u)
    x = _apply_jump(nm, new, x)
    return x, Event(t=t, kind="switch", detail=f"{mode} -> {new}{note}",
                    energy_jump=system.total_energy(x, u) - e_before)


def _integrate(f: Any, u_of: Callable[[float], np.ndarray], z0: np.ndarray, a: float, b: float, nq: int,
               mode: Mode | None, *, rtol: float, atol: float, h_last: float | None) -> Any:
    """One control interval [a, b] in one mode (DOP853, dense output), or IntegrationError."""
    sol = solve_ivp(lambda t, z, f=f, u_of=u_of: f(z[:-nq], u_of(t))[0], (a, b), z0, method="DOP853",
                    rtol=rtol, atol=atol, dense_output=True,
                    first_step=None if h_last is None else min(0.5 * h_last, b - a))
    if not sol.success:
        raise IntegrationError(f"integration failed in mode {mode} on [{a:.9g}, {b:.9g}] s: {sol.message}")
    return sol


def _feedback(feedback: Feedback, system: System, nm: Any, t: float, x: np.ndarray, mode: Mode | None,
              events: list[Event]) -> tuple[Callable[[float], np.ndarray], np.ndarray, Mode | None]:
    """The controller's input on the interval from t, and the state and mode after the switch it asks for."""
    u_fb, new = feedback(t, x.copy(), mode)
    u_of = u_fb if callable(u_fb) else held(np.asarray(u_fb, float).copy())
    if new is not None and new != mode:
        x, ev = _switch(system, nm, x, mode, new, u_of(t), t, " (feedback)")
        events.append(ev)
        mode = new
    return u_of, x, mode


def _samples(sol: Any, z0: np.ndarray, a: float, b: float, n_s: int) -> tuple[np.ndarray, np.ndarray]:
    """``n_s`` samples of an interval's dense output, its ends exactly the start and the integrator's end."""
    tt = np.linspace(a, b, n_s)
    zz = sol.sol(tt).T
    zz[0], zz[-1] = z0, sol.y[:, -1]
    return tt, zz


def simulate(system: System, x0: ArrayLike, controls: Controls, schedule: Schedule | None = None, *,
             t_end: float | None = None, samples_per_interval: int = 8,
             rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL, feedback: Feedback | None = None) -> Trajectory:
    """Simulate ``system`` from ``x0`` under ``controls`` and a switching ``schedule``.

    Parameters
    ----------
    x0 : (nx,) initial state; the initial mode's jump map is applied to it (a no-op for a consistent state).
    controls : piecewise controls; their grid sets the default horizon [t_0, t_N].
    schedule : [(t, mode), ...] with the first time equal to t_0; required for clutched (BSA) systems.
    samples_per_interval : output samples inside each control interval (plus its ends).
    feedback : ``(t, x, mode) -> (u, new_mode)``, called at the start of every control interval (after a
        scheduled switch) with the state there: the input on the interval (in place of the controls' value;
        an array, held, or a callable u(t), smooth on it) and a mode to switch to at once (its jump applied,
        an event recorded), or None. A sampled controller: the controls' grid is its sample grid
        (``bistiff.control``).
    """
    expect("system", system, System, "a System (BsaSystem, VsaSystem, SeaSystem, RigidSystem)")
    expect("controls", controls, Controls, "a Controls (times, values), e.g. an OcpResult's controls()")
    expect("schedule", schedule, (Schedule, type(None)), "a Schedule or None")
    t0 = float(controls.times[0])
    t_end = float(controls.times[-1]) if t_end is None else float(t_end)
    x, switches = _checked(system, x0, controls, schedule, t0, t_end)

    nm = numeric(system)
    breaks = _breaks(controls, switches, t_end, sampled=feedback is not None)
    switch_at = {t: m for t, m in switches}
    mode = switches[0][1]
    x = _apply_jump(nm, mode, x)
    nq = len(nm.work_columns)
    work = np.zeros(nq)
    h_last = None  # carried across intervals: spares the integrator's initial step guess (and its rejections)
    ts, xs, us, modes, ws, segments, events = [], [], [], [], [], [], []
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        budget.check("simulating")
        if a in switch_at and a != t0:
            x, ev = _switch(system, nm, x, mode, switch_at[a], controls(a), a)
            events.append(ev)
            mode = switch_at[a]
        k = controls.interval(0.5 * (a + b))
        u_of = controls.on_interval(k)
        if feedback is not None:
            u_of, x, mode = _feedback(feedback, system, nm, a, x, mode, events)
        z0 = np.concatenate([x, work])
        sol = _integrate(nm.flow_with_work(mode), u_of, z0, a, b, nq, mode, rtol=rtol, atol=atol, h_last=h_last)
        n_s = max(2, int(np.ceil(samples_per_interval * (b - a) / _interval_len(controls, k))) + 1)
        tt, zz = _samples(sol, z0, a, b, n_s)
        ts.append(tt)
        xs.append(zz[:, :-nq])
        ws.append(zz[:, -nq:])
        us.append(np.array([u_of(t) for t in tt]))
        modes.extend([mode] * n_s)
        segments.append(Segment(a, b, mode))
        x, work = sol.y[:-nq, -1], sol.y[-nq:, -1]
        if sol.t.size > 2:  # the last full step (the final one may be cut short by the interval's end)
            h_last = float(sol.t[-2] - sol.t[-3]) if sol.t.size > 3 else float(sol.t[-2] - sol.t[0])

    return _trajectory(system, nm, ts, xs, us, ws, modes, segments, events, rtol=rtol, atol=atol)


def _breaks(controls: Controls, switches: list, t_end: float, *, sampled: bool) -> list:
    """The interval boundaries within [t_0, t_end]: the controls' breakpoints (sampled: every sample), switches."""
    t0 = float(controls.times[0])
    grid = np.union1d(controls.times, controls.marks) if sampled else controls.breakpoints()
    return sorted({t0, t_end, *[t for t in grid if t0 < t < t_end],
                   *[t for t, _ in switches[1:] if t < t_end]})


def _checked(system: System, x0: ArrayLike, controls: Controls, schedule: Schedule | None, t0: float,
             t_end: float) -> tuple[np.ndarray, list[tuple[float, Mode | None]]]:
    """The initial state as an array and the switches [(t, mode), ...], or ValueError naming the problem."""
    if not t_end > t0:
        raise ValueError(f"t_end = {t_end}: must be > the first control time {t0}")
    if controls.nu != system.nu:
        raise ValueError(f"controls have {controls.nu} inputs: the {system.kind} system takes {system.nu}")
    if system.hybrid:
        if schedule is None:
            raise ValueError(f"the {system.kind} system needs a switching schedule")
        if schedule.times[0] != t0:
            raise ValueError(f"schedule starts at {schedule.times[0]}: must start at the first control time {t0}")
        for t, m in schedule.entries:
            system.flow(m)  # validates the mode against the system
            if not t0 <= t <= t_end:
                raise ValueError(f"switching time {t} lies outside [{t0}, {t_end}]")
        switches: list[tuple[float, Mode | None]] = list(schedule.entries)
    else:
        if schedule is not None and len(schedule.entries) > 1:
            raise ValueError(f"the {system.kind} system has no clutches to switch")
        switches = [(t0, None)]
    x = np.asarray(x0, float).ravel()
    if x.size != system.nx:
        raise ValueError(f"x0 has {x.size} entries: the {system.kind} system has {system.nx} states")
    if not np.all(np.isfinite(x)):
        raise ValueError("x0 must be finite")

    return x, switches


def _trajectory(system: System, nm: Any, ts: list, xs: list, us: list, ws: list, modes: list, segments: list,
                events: list, **meta: Any) -> Trajectory:
    """The samples of every interval as one Trajectory with named columns, work and impact losses."""
    t = np.concatenate(ts)
    X, U = np.vstack(xs), np.vstack(us)
    cols = columns_for(system, X, U)
    W = np.vstack(ws)
    for j, name in enumerate(nm.work_columns):
        cols[name] = W[:, j]
    losses = np.zeros_like(t)
    for ev in events:
        after = t >= ev.t
        after[np.argmax(after)] = False  # the first sample at the switch instant is the pre-jump one
        losses[after] += ev.energy_jump
    cols["E_impacts"] = losses
    return Trajectory(t=t, columns=cols, mode=tuple(modes), segments=tuple(_merge(segments)),
                      events=tuple(events), meta={"system": system.kind, **meta})


def _apply_jump(nm: Any, mode: Mode | None, x: np.ndarray) -> np.ndarray:
    return nm.jump(mode)(x)[0]


def _interval_len(controls: Controls, k: int) -> float:
    return float(controls.times[k + 1] - controls.times[k])


def _merge(segments: list[Segment]) -> list[Segment]:
    out: list[Segment] = []
    for s in segments:
        if out and out[-1].mode == s.mode and out[-1].t_end == s.t_start:
            out[-1] = Segment(out[-1].t_start, s.t_end, s.mode)
        else:
            out.append(s)
    return out
