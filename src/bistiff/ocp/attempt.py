"""One Ipopt call on a transcription as an ``Attempt`` (``bistiff.nlp.attempt``), and what turns it into a result.

``run`` makes the call (the bounds of ``bounds``: pinned, windowed or free durations; a warm start from
multipliers; an iteration cap), ``record`` names it as a strategy step in the history, ``result`` makes the
``OcpResult`` of the attempt a strategy reports. ``nlp_solver`` builds one Ipopt solver per transcription and
options, whatever the caps of its calls.
"""

from __future__ import annotations

import time
from dataclasses import replace

import casadi as ca
import numpy as np

import bistiff.budget as budget
from bistiff.actuators.base import flow_call
from bistiff.errors import ConfigError
from bistiff.nlp.attempt import ACCEPTABLE, Attempt
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem, RelaxedClutches
from bistiff.ocp.progress import PROGRESS, STEP, IterationCallback
from bistiff.ocp.result import OcpResult, StageSolution
from bistiff.ocp.transcription import Transcription, transcription_for

__all__ = ["INTERRUPTED", "transcription", "nlp_solver", "bounds", "row_bounds", "run",
           "record", "result"]

INTERRUPTED = "NonIpopt_Exception_Thrown"  # what CasADi reports when a KeyboardInterrupt stops Ipopt


def transcription(problem: OcpProblem, method: Collocation) -> Transcription:
    """The (cached) transcription of a problem on a method's grid, with the problem's limit kinds."""
    kinds = () if problem.limits is None else problem.limits.kinds
    return transcription_for(problem.system, problem.modes, method, problem.objective, problem.min_duration, kinds)


def nlp_solver(tr: Transcription, options: IpoptOptions) -> ca.Function:
    """The Ipopt solver of a transcription's NLP for these options (made once, kept with the transcription)."""
    key = repr(options)
    if key not in tr.solvers:
        cb = IterationCallback(tr.nw, tr.lbg.size, tr.n_parameters)
        with budget.phase("building the NLP"):
            try:
                tr.solvers[key] = ca.nlpsol("ocp", "ipopt", tr.nlp, {"expand": tr.expand, "iteration_callback": cb,
                                                                     **options.as_dict()})
            except RuntimeError as exc:
                if "option" not in str(exc).lower():
                    raise
                raise ConfigError(f"solver: Ipopt refused the options {options.describe()} (its message above "
                                  "names the option and its range)") from None
        tr.callbacks[key] = cb  # CasADi keeps no reference of its own
    return tr.solvers[key]


def bounds(tr: Transcription, problem: OcpProblem, durations: tuple[float, ...] | None = None,
           window: float = 0.0, pinned: dict[int, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds.

    The initial state pinned (but for free components such as the VSA's k0), and with ``durations`` the step
    lengths pinned too, or with ``window`` > 0 kept within that relative distance of them (a trust region on the
    durations). ``pinned``: stage index -> duration, pinned whatever the rest (the ramps of a friction plan).
    """
    lbw, ubw = tr.lbw.copy(), tr.ubw.copy()
    first_mode = problem.modes[0]
    x0 = problem.rest_or_x0() if isinstance(first_mode, RelaxedClutches) else \
        np.asarray(flow_call(problem.system.flow(first_mode).g, np.array(problem.system.flow_parameters()),
                             problem.rest_or_x0())[0], float).ravel()
    first = tr.layouts[0].X.start
    free = set(problem.system.free_initial_states())
    design = set(range(tr.nx)[problem.system.design_slice()])
    lo_x, hi_x = problem.system.state_bounds()
    for i in design:  # constant states: bounded once, at the start (the transcription leaves the rest free)
        lbw[first + i], ubw[first + i] = lo_x[i], hi_x[i]
    for name, (lo, hi) in (problem.state_bounds or {}).items():
        i = problem.system.state_names.index(name)
        if i in design:
            lbw[first + i], ubw[first + i] = max(lbw[first + i], lo), min(ubw[first + i], hi)
            continue
        for L in tr.layouts:
            for sl in (L.X, L.Xc):
                lbw[sl.start + i:sl.stop:tr.nx] = np.maximum(lbw[sl.start + i:sl.stop:tr.nx], lo)
                ubw[sl.start + i:sl.stop:tr.nx] = np.minimum(ubw[sl.start + i:sl.stop:tr.nx], hi)
    for i in range(tr.nx):  # the pinned initial state stays pinned
        if i not in free:
            lbw[first + i] = ubw[first + i] = x0[i]
    if durations is not None:
        for L, T in zip(tr.layouts, durations, strict=True):
            lo_h = max(T * (1 - window), problem.min_duration) / L.N
            lbw[L.h], ubw[L.h] = lo_h, max(T * (1 + window) / L.N, lo_h)
    for k, T in (pinned or {}).items():
        L = tr.layouts[k]
        lbw[L.h] = ubw[L.h] = T / L.N
    if problem.first_stage_min > 0 and len(tr.layouts) > 1:  # the first switch's command issued at t >= 0
        L = tr.layouts[0]
        lbw[L.h] = np.maximum(lbw[L.h], problem.first_stage_min / L.N)
        ubw[L.h] = np.maximum(ubw[L.h], lbw[L.h])
    return lbw, ubw


def row_bounds(tr: Transcription, problem: OcpProblem, free_horizon: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The rows' bounds: the problem's limits, and with ``free_horizon`` its horizon's bounds (``t_f_bounds``)."""
    lbg, ubg = tr.lbg.copy(), tr.ubg.copy()
    if problem.limits is not None:
        tr.limit_bounds(problem.limits, lbg, ubg)
    if problem.t_f_bounds is not None and free_horizon:
        # a free horizon: sum(durations) - t_f within [lo - t_f, hi - t_f]
        lbg[tr.i_horizon] = problem.t_f_bounds[0] - problem.t_f
        ubg[tr.i_horizon] = problem.t_f_bounds[1] - problem.t_f
    return lbg, ubg


def run(tr: Transcription, options: IpoptOptions, problem: OcpProblem, w0: np.ndarray, durations=None,
        window: float = 0.0, pinned: dict[int, float] | None = None, multipliers: tuple | None = None,
        cap: int | None = None, step: str = "") -> Attempt:
    """One Ipopt call; ``multipliers`` = (lam_x, lam_g) of a neighbouring solution, for a warm start.

    ``step`` names the strategy step for the progress lines while the call runs (``progress.current_step``).

    ``cap``: stop this call after cap + 1 iterations (``IterationCallback``), below ``options.max_iter``, with
    the solver of ``options`` (building an NLP solver takes longer than most solves: one per transcription and
    options, whatever the caps of its calls). A capped call reports Ipopt's status, User_Requested_Stop, and
    ``capped`` = the cap.
    """
    budget.check("solving")
    progress = PROGRESS.get()
    lbw, ubw = bounds(tr, problem, durations, window, pinned)
    p = tr.parameters(problem.t_f, problem.objective, flow=problem.system.flow_parameters())
    solver = nlp_solver(tr, options)
    lbg, ubg = row_bounds(tr, problem, free_horizon=durations is None or window > 0)
    t = time.perf_counter()
    cb = tr.callbacks[repr(options)]
    cb.iteration, cb.interrupted, cb.out_of_time, cb.capped = 0, False, False, False
    cb.cap = cap if cap is not None and cap < options.max_iter else None
    cb.listener = None if progress is None else (lambda k, f: progress(k, f, time.perf_counter() - t))
    named = STEP.set(step)
    try:
        warm = {} if multipliers is None else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
        sol = solver(x0=np.clip(w0, lbw, ubw), p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, **warm)
    finally:
        cb.listener, cb.cap = None, None
        STEP.reset(named)
    wall = time.perf_counter() - t
    st = solver.stats()
    if st["return_status"] == INTERRUPTED or cb.interrupted:
        # CasADi catches the KeyboardInterrupt (SIGINT, or whatever the caller's handler raised) inside
        # Ipopt and returns with this status; our functions raise nothing else, so pass it on
        raise KeyboardInterrupt("Ipopt was interrupted")
    if cb.out_of_time:
        budget.check("solving")
    return Attempt(w=np.asarray(sol["x"]).ravel(), p=p, f=float(sol["f"]), status=st["return_status"],
                   iterations=int(st["iter_count"]), wall=wall, multipliers=(sol["lam_x"], sol["lam_g"]),
                   capped=cap if cb.capped else None)


def record(history: list[dict], step: str, r: Attempt, **extra) -> Attempt:
    """The attempt as the strategy step ``step``, its row appended to ``history`` (with ``extra``)."""
    capped = {"iteration_cap": r.capped} if r.capped is not None else {}
    history.append({"step": step, "status": r.status, "iterations": r.iterations, "seconds": r.wall,
                    "objective": r.f, **capped, **extra})
    return replace(r, step=step)


def result(tr: Transcription, problem: OcpProblem, run: Attempt, history: list[dict]) -> OcpResult:
    """The OcpResult of an attempt: its stages, speed, effort and peaks, and every call of ``history``."""
    stages, t = [], 0.0
    for mode, s in zip(problem.modes, tr.unpack(run.w), strict=True):
        stages.append(StageSolution(mode=None if isinstance(mode, RelaxedClutches) else mode, t_start=t,
                                    duration=s.T, X=s.X, Xc=s.Xc, U=s.U, _tau=tr.tau))
        t += s.T
    sys = problem.system
    status = run.status
    step = run.step
    return OcpResult(
        reported_step=step, durations_optimised=problem.free_durations and step == "free durations" and
        status in ACCEPTABLE,
        status=status, success=status in ACCEPTABLE, iterations=sum(h["iterations"] for h in history),
        solve_seconds=sum(h["seconds"] for h in history), objective=run.f,
        v_tcp=sys.tcp_speed(stages[-1].X[:, -1], stages[-1].U[:, -1]),
        effort=tr.effort(run.w, run.p), stages=tuple(stages), state_names=sys.state_names,
        input_names=sys.input_names, tau=tr.tau, x0=stages[0].X[:, 0].copy(), history=tuple(history),
        peaks=tr.peaks(run.w, run.p),
        multipliers=tuple(np.asarray(m, float).ravel() for m in run.multipliers))
