"""Event-driven simulation of the BSA with friction clutches: state-dependent stick/slip transitions.

Discrete state: the stick set S (bitmask), a slip direction s_j = +-1 per slipping clutch and an "armed"
flag per slipping clutch. Transitions (all located by root finding on the dense output, to ~1e-12 s):

- stick -> slip when the holding torque a sticking clutch needs exceeds its capacity: |zeta_j| > M_j(t)
  (+ ``torque_tol``, 1e-9 Nm, the same margin as the settling below: a clutch exactly at capacity holds);
  the clutch then slips in the direction s_j = -sign(zeta_j) its insufficient torque lets it go.
- slip -> stick when g_j crosses zero and the joint solve (eq. 12, all sticking clutches together) says
  it can hold; otherwise the slip reverses. The velocities are then projected so that g_j = 0 exactly
  (the change is at the root-finding tolerance and its energy is logged).
- A slip that starts from g_j = 0 is "unarmed": its zero-crossing guard becomes active only once
  |g_j| > v_tol, and a crossing to g_j < -v_tol counts too. This hysteresis of v_tol (1e-9 rad/s by
  default) is what stops a guard that starts exactly at zero from firing again at once (no lock-up).
- A clutch whose capacity is zero over a segment is open: it exerts no torque and has no guards.

After any change the stick set is settled: sticking clutches whose torque exceeds capacity are released
one at a time (largest excess first) until the joint solve is consistent. More than ``max_events``
events, or ``zeno_events`` events within ``zeno_window`` seconds, raise ``ZenoError``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

import bistiff.budget as budget
from bistiff.actuators.friction import FrictionModel
from bistiff.errors import ZenoError, expect
from bistiff.hybrid.modes import StickSet
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.common import DEFAULT_ATOL, DEFAULT_RTOL, held
from bistiff.simulate.inputs import Controls
from bistiff.simulate.recorder import Recorder
from bistiff.simulate.stick_slip import StickSlip, Window
from bistiff.simulate.trajectory import Trajectory

__all__ = ["simulate_friction", "ZenoError"]



FrictionFeedback = Callable[[float, np.ndarray, StickSet],
                            "tuple[np.ndarray | Callable[[float], np.ndarray], ClutchCommands | None]"]


def simulate_friction(model: FrictionModel, x0, controls: Controls, commands: ClutchCommands, *,
                      t_end: float | None = None, samples_per_interval: int = 8, v_tol: float = 1e-9,
                      torque_tol: float = 1e-9, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                      max_events: int = 10_000, zeno_events: int = 200, zeno_window: float = 1e-6,
                      feedback: FrictionFeedback | None = None, sample_dt: float | None = None) -> Trajectory:
    """Simulate the frictional clutch model from ``x0`` under motor ``controls`` and clutch ``commands``.

    ``feedback``: ``(t, x, stick_set) -> (u, commands)``, called at every grid time of ``controls`` (its sample
    grid) and every breakpoint of the clutch commands: the input from t on (in place of the controls' value;
    an array, held, or a callable u(t), smooth until the next call) and, or None, new clutch commands that
    replace the old ones from t on (they must agree with them before t: a state-triggered switch adds a ramp
    that starts at t or later). ``sample_dt``: the output's sample spacing (default: the shortest control
    interval over ``samples_per_interval``; ``math.inf``: only where the pieces start and stop).

    Raises ``ZenoError`` on chattering (see the module docstring) and ``IntegrationError`` when the
    integrator fails.
    """
    expect("model", model, FrictionModel, "a FrictionModel (FrictionModel(bsa_system))")
    expect("controls", controls, Controls, "a Controls (times, values)")
    expect("commands", commands, ClutchCommands, "a ClutchCommands (ClutchCommands.from_schedule(...))")
    x = np.asarray(x0, float).ravel().copy()
    if x.size != model.bsa.nx:
        raise ValueError(f"x0 has {x.size} entries: the BSA system has {model.bsa.nx} states")
    run = StickSlip(model, controls, commands, v_tol=v_tol, torque_tol=torque_tol, max_events=max_events,
                     zeno_events=zeno_events, zeno_window=zeno_window)
    t0 = float(controls.times[0])
    t_end = float(controls.times[-1]) if t_end is None else float(t_end)
    x = run.start(t0, x)
    grid = controls.times if feedback is not None else controls.breakpoints()  # a sampled controller: every sample

    def breaks_after(a: float) -> list[float]:
        pts = np.unique(np.concatenate([[t0, t_end], grid, commands.breakpoints()]))
        return [float(t) for t in pts if a < t <= t_end]

    rec = Recorder(t0, float(np.min(np.diff(controls.times))) / samples_per_interval if sample_dt is None
                    else float(sample_dt))
    W = np.zeros(2)  # motor work, friction dissipation
    h_last = None  # carried across segments (see the ideal simulator)
    a, ahead = t0, breaks_after(t0)
    while ahead:
        b = ahead.pop(0)
        seg = Window(controls, commands, a, b)
        if feedback is not None:
            u_fb, new_commands = feedback(a, x.copy(), StickSet(run.mask, model.n))
            if new_commands is not None:
                commands = run.commands = new_commands
                ahead = breaks_after(a)
                b = ahead.pop(0)
                seg = Window(controls, commands, a, b)
            seg.u_of = u_fb if callable(u_fb) else held(np.asarray(u_fb, float).copy())
        x = run.engage(a, x, seg)
        t = a
        while t < b:
            budget.check("simulating the frictional clutches")
            x, W, t, h_last = run.piece(t, b, x, W, seg, rec, rtol=rtol, atol=atol, h_last=h_last)
        a = b
    return rec.trajectory(model, dynamics=run.F, gap=run.gap, events=run.events, rtol=rtol, atol=atol, v_tol=v_tol)
