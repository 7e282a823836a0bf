"""Optimisation through the frictional clutch model: the best motion on the clutch one has.

The plan is a commanded mode sequence with one command time per switch. From the commands, each clutch's
capacity M_j(t) is the ramp of Section II-E (``ClutchCommands.from_schedule``, the judge's own): between
consecutive breakpoints of all ramps it is linear in time. Each such piece is a *phase* of a multi-stage
collocation problem (``bistiff.ocp.transcription``, unchanged):

- the state is the BSA's with a ramp clock r (dr/dt = 1 / T_ramp in a ramp phase, 0 in a hold; reset to 0
  by the jump into each phase), so that M_j = M_j,start + (M_j,end - M_j,start) r is linear in the phase;
- the dynamics are the frictional model's with every clutch slipping (``FrictionModel.stick(0)``, eq. 11 with
  S empty) and Coulomb's direction made smooth, s_j = tanh(g_j / eps): zeta_j = -M_j(t) tanh(g_j / eps);
- ramp phases have their durations pinned to the ramp's; hold phases are free (>= min_duration), so the
  command times (the end of each hold before a ramp) are decision variables, as are the motor velocities;
- eps follows a homotopy (``EPS``), each step started from the last; the first from the frictional simulation
  of the starting plan (usually the capacity-aware ideal plan, its commands ``advance`` before its switches).

A sticking clutch slips at |g| ~ eps atanh(|zeta| / M) in the smooth model; the event-driven simulator
(``simulate_friction``), exact stick and slip, judges every converged step's plan (the history keeps each
verdict; ``FrictionPlan.v_tcp_friction`` the plan's). The plan is the finest converged step's, made for
capacities ``CAPACITY_MARGIN`` below the clutch's: an optimum of the smooth model rides the capacity, where the
judge's stick/slip decision flips on round-off; with the margin the judged speed is stable, which choosing the
step the judge likes best is not (the coarser steps' plans, made for a smoother model, are judged erratically). Not
decision variables here: the ramp durations (the clutch's, fixed); ramps of consecutive switches must not
overlap (each hold lasts at least ``min_duration``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.friction import FrictionModel
from bistiff.homotopy.driver import Step, homotopy
from bistiff.homotopy.smooth_friction import Phase, SmoothFriction, phases_of
from bistiff.ocp.layout import StageValues
from bistiff.ocp.objectives import MaxTcpSpeed
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult
from bistiff.ocp.warm import warm_options
from bistiff.params import ClutchParams
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import Controls, Schedule
from bistiff.simulate.trajectory import Trajectory

__all__ = ["FrictionPlan", "plan_on_friction", "commanded_rows", "EPS"]

# rad/s: the smoothing homotopy of Coulomb's sign, coarse to fine (ratio ~0.7: steps of 0.5 failed now and then)
EPS = (0.1, 0.07, 0.05, 0.035, 0.025, 0.018, 0.013, 0.01)
HOLD_RATE = 250.0  # intervals per second of a hold phase (Sim. 1's grid: 200-300)
RAMP_INTERVALS = 10  # intervals per ramp phase (2 ms each for the paper's 20 ms ramps)
MAX_STEPS = 16  # Ipopt calls of the homotopy, retries included
STEP_MAX_ITER = 300  # Ipopt iterations per homotopy step (converged steps take 60-260)
STEP_TOL = 1e-6  # Ipopt tol per step: the judge, not the optimiser, decides what a plan reaches
# the plan is made for clutches this much (relative) weaker than they are: an optimum on the smooth model rides
# the capacity, where the exact simulator's stick/slip decision flips on round-off (the judged speed of plans
# equal to five digits moved in the third); a margin keeps every sticking clutch off that edge
CAPACITY_MARGIN = 3e-3


@dataclass
class FrictionPlan:
    """A plan optimised through the frictional clutch model, and the event-driven simulator's verdict."""

    schedule: Schedule  # commanded modes at their command times
    controls: Controls  # motor velocities, piecewise constant
    clutch: ClutchParams
    phases: tuple[Phase, ...]
    result: OcpResult  # the last homotopy step's collocation solution (states include the clock)
    eps: float  # the smoothing of that step
    history: list[dict] = field(default_factory=list)  # one entry per homotopy step
    judged: Trajectory | None = None  # the event-driven friction simulation of the plan
    _system: SmoothFriction = field(default=None, repr=False)  # type: ignore[assignment]  # the last step's

    @property
    def v_tcp_planned(self) -> float:
        """The optimiser's final TCP speed (m/s)."""
        return self.result.v_tcp

    @property
    def v_tcp_friction(self) -> float | None:
        """The event-driven friction simulator's final TCP speed (m/s)."""
        return None if self.judged is None else self.judged.final("v_tcp")

    @property
    def command_times(self) -> tuple[float, ...]:
        """When each switch is commanded, s."""
        return self.schedule.times[1:]

    @cached_property
    def max_clutch_torque(self) -> float:
        """The largest torque |zeta_j| any clutch transmits at a collocation point of the plan (Nm)."""
        return max(float(np.abs(v).max()) for v in self._zetas())

    @property
    def judged_max_clutch_torque(self) -> float | None:
        """The largest torque |zeta_j| any clutch transmits in the event-driven simulation of the plan (Nm)."""
        if self.judged is None:
            return None
        return max(float(np.abs(self.judged[n]).max()) for n in self.judged.names if n.startswith("zeta_"))

    def _zetas(self) -> list[np.ndarray]:
        system = self._system
        out = []
        for ph, st in zip(self.phases, self.result.stages, strict=True):
            U = np.repeat(st.U, st.Xc.shape[1] // st.N, axis=1)
            out.append(np.asarray(system.flow(ph).extra.map(st.Xc.shape[1])(st.Xc, U, system.eps)))
        return out

    def summary(self) -> dict:
        """Plain data for summary.json."""
        return {"v_tcp_planned": self.v_tcp_planned, "v_tcp_friction": self.v_tcp_friction,
                "max_clutch_torque": self.max_clutch_torque, "replay_max_clutch_torque": self.judged_max_clutch_torque,
                "ipopt_status": self.result.status,
                "reported_step": self.result.reported_step,
                "solve_seconds": sum(h["seconds"] for h in self.history), "command_times": list(self.command_times),
                "eps": self.eps, "homotopy": self.history, "torque_max": self.clutch.torque_max,
                "t_separate": self.clutch.t_separate, "t_connect": self.clutch.t_connect,
                "engage": self.clutch.engage}


def commanded_rows(controls: Controls, schedule: Schedule) -> list[dict]:
    """Controls CSV rows ``t_start,t_end,mode,u1..`` whose mode is the commanded clutch state.

    Control intervals that contain a command time are split there, so that a change of mode between rows
    is the command time at which the ramps start.
    """
    cuts = np.unique(np.concatenate([controls.times, schedule.times[1:]]))
    cuts = cuts[(cuts >= controls.times[0]) & (cuts <= controls.times[-1])]
    rows = []
    for a, c in zip(cuts[:-1], cuts[1:], strict=True):
        if c - a <= 1e-12 * max(1.0, abs(c)):
            continue
        mode = [m for t, m in schedule.entries if t <= a + 1e-12][-1]
        u = controls(0.5 * (a + c))
        rows.append({"t_start": float(a), "t_end": float(c), "mode": mode.name,
                     **{f"u{i + 1}": float(v) for i, v in enumerate(u)}})
    return rows


def _intervals(phases: Sequence[Phase], durations: Sequence[float], hold_rate: float, ramp_intervals: int):
    return tuple(ramp_intervals if p.ramp is not None else max(4, int(round(d * hold_rate)))
                 for p, d in zip(phases, durations, strict=True))


def _guess(tr, phases, durations, traj: Trajectory, controls: Controls, bsa: BsaSystem) -> np.ndarray:
    """The decision vector sampled from a trajectory of the BSA (the frictional simulation of a start plan)."""
    stages, t = [], 0.0
    for ph, L, T in zip(phases, tr.layouts, durations, strict=True):
        grid = t + T * np.arange(L.N + 1) / L.N
        tc = (grid[:-1, None] + (T / L.N) * tr.tau[None, :]).ravel()

        def sample(ts, ph=ph, t=t, T=T):
            X = np.array([np.interp(ts, traj.t, traj[n]) for n in bsa.state_names])
            clock = (ts - t) / ph.ramp if ph.ramp is not None else np.zeros_like(ts)
            return np.vstack([X, clock])

        U = np.array([controls(0.5 * (a + c)) for a, c in zip(grid[:-1], grid[1:], strict=True)]).T
        stages.append(StageValues(T=T, X=sample(grid), Xc=sample(tc), U=U))
        t += T
    return tr.pack(stages)


# MUMPS' own scaling on (Ipopt's default, which bistiff turns off elsewhere): the smoothed friction model is
# stiff and badly scaled, and without it the homotopy stalled at eps = 0.014 rad/s
DEFAULT_OPTIONS = IpoptOptions(max_iter=STEP_MAX_ITER, tol=STEP_TOL, extra={"mumps_scaling": 77})


def _commanded_schedule(res: OcpResult, phases: Sequence[Phase]) -> Schedule:
    """The clutch commands of a plan: an entry at the start of every phase whose command changes."""
    return Schedule(tuple((st.t_start, ph.commanded) for st, ph, prev in
                          zip(res.stages, phases, (None, *phases[:-1]), strict=True)
                          if prev is None or prev.commanded != ph.commanded))


def plan_on_friction(bsa: BsaSystem, clutch: ClutchParams, start_schedule: Schedule, start_controls: Controls,
                     t_f: float, *, x0=None, eps: Sequence[float] = EPS, options: IpoptOptions | None = None,
                     degree: int = 3, scheme: str = "radau", hold_rate: float = HOLD_RATE,
                     ramp_intervals: int = RAMP_INTERVALS, min_duration: float = 1e-3, judge: bool = True,
                     max_steps: int = MAX_STEPS, margin: float = CAPACITY_MARGIN, progress=None) -> FrictionPlan:
    """Maximise the final TCP speed on friction clutches of ``clutch`` (module docstring).

    ``start_schedule``, ``start_controls``: the commanded modes, command times and motor velocities to start
    from (e.g. an ideal plan's switches ``advance`` earlier). A failed step is retried from the last converged
    one half-way (geometrically) to its eps, within ``max_steps`` Ipopt calls. ``judge``: every converged step
    run in the event-driven friction simulator on ``clutch`` (each verdict in the history); the plan is the last
    converged step's (a failed first step is returned with its status), made for capacities ``margin`` below.
    """
    from bistiff.ocp.attempt import result, run
    from bistiff.ocp.transcription import transcription_for
    from bistiff.simulate.friction import simulate_friction

    options = DEFAULT_OPTIONS if options is None else options
    x0 = bsa.rest_state() if x0 is None else np.asarray(x0, float)
    planning = _weaker(clutch, margin)  # what the plan is made for; it is judged on ``clutch``
    phases, durations = phases_of(start_schedule, planning, t_f)
    method = Collocation(degree=degree, scheme=scheme,
                         intervals=_intervals(phases, durations, hold_rate, ramp_intervals))
    model = FrictionModel(bsa)
    start = simulate_friction(model, x0, start_controls, ClutchCommands.from_schedule(start_schedule, planning),
                              samples_per_interval=10)
    pinned = {k: p.ramp for k, p in enumerate(phases) if p.ramp is not None}
    history: list[dict] = []
    # after the first step, Ipopt starts from the last converged step's primal and dual solution with a small
    # barrier parameter (cold starts of eps < 0.04 rad/s did not converge in 300 iterations; warm ones do)
    warm_opts = warm_options(options)
    family = SmoothFriction(bsa, eps[0], phases)  # one model, one NLP: every step is it at its own eps

    def step(e: float, w0: np.ndarray | None, multipliers) -> Step:
        system = family.at(e)
        # a Phase is a stage of SmoothFriction (its flow); the transcription only asks system.flow(stage)
        problem = OcpProblem(system=system, t_f=t_f, objective=MaxTcpSpeed(), modes=phases,  # type: ignore[arg-type]
                             x0=np.append(x0, 0.0), min_duration=min_duration)
        tr = transcription_for(system, phases, method, problem.objective, min_duration)  # type: ignore[arg-type]
        t = time.perf_counter()
        cold = w0 is None  # the first step from the guess, the others warm from the last converged one
        r = run(tr, options if cold else warm_opts, problem,
                _guess(tr, phases, durations, start, start_controls, bsa) if w0 is None else w0, pinned=pinned,
                multipliers=None if cold else multipliers, step=f"smoothing eps {e:g}")
        res = result(tr, problem, replace(r, step=f"eps {e:g}"), [{"seconds": r.wall, "iterations": r.iterations}])
        history.append({"eps": e, "status": r.status, "iterations": r.iterations, "seconds": r.wall,
                        "build_seconds": time.perf_counter() - t - r.wall, "v_tcp": res.v_tcp})
        if progress is not None:
            progress(f"  eps {e:g} rad/s: {r.status}, {r.iterations} iterations, v_TCP {res.v_tcp:.4f} m/s")
        return Step(value=(res, system), warm=(r.w, r.multipliers), ok=r.ok)

    done = homotopy(eps, lambda e, warm: step(e, *((None, None) if warm is None else warm)), max_calls=max_steps)
    candidates = (done.converged or ((done.best, done.eps),)) if judge else ((done.best, done.eps),)  # docstring
    judged = [_judged(s, e, phases, clutch, (model, x0) if judge else None) for s, e in candidates]
    for h in history:
        h["v_tcp_friction"] = next((j.v for j in judged if j.eps == h["eps"] and h["status"] == j.res.status
                                    and np.isfinite(j.v)), None)
    best = judged[-1]  # the finest converged step: the coarser ones' plans are made for a smoother model
    return FrictionPlan(schedule=best.schedule, controls=best.res.controls(), clutch=clutch, phases=phases,
                        result=best.res, eps=best.eps, history=history, judged=best.tr, _system=best.system)


def _weaker(clutch: ClutchParams, margin: float) -> ClutchParams:
    """``clutch`` with its capacity ``margin`` (relative) lower: what a plan is made for (``CAPACITY_MARGIN``)."""
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 1.0):
        raise ValueError(f"margin = {margin!r}: must be in [0, 1)")
    return replace(clutch, torque_max=clutch.torque_max * (1.0 - margin))


@dataclass(frozen=True)
class _Judged:
    """A homotopy step's plan and the event-driven simulator's verdict on it (``v``: -inf when not judged)."""

    v: float
    eps: float
    res: OcpResult
    system: SmoothFriction
    schedule: Schedule
    tr: Trajectory | None


def _judged(step: Step, e: float, phases, clutch: ClutchParams, judge) -> _Judged:
    """Step ``step``'s plan at width ``e``, run in the friction simulator if ``judge`` = (model, x0) is given."""
    from bistiff.simulate.friction import simulate_friction

    res, system = step.value
    sched = _commanded_schedule(res, phases)
    tr = None if judge is None else simulate_friction(judge[0], judge[1], res.controls(),
                                                     ClutchCommands.from_schedule(sched, clutch),
                                                     samples_per_interval=10)
    return _Judged(-np.inf if tr is None else tr.final("v_tcp"), e, res, system, sched, tr)
