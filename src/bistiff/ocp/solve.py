"""solve(problem, method, options): rollout-based initial guess, an outer switching-time scan, Ipopt.

Strategy "auto" for a multi-stage problem with free durations (docs/ocp.md has the evidence):

1. scan: on a coarse grid (a quarter of the intervals), solve with the stage durations pinned at each
   candidate of ``scan_candidates`` (switching times at t_f/10, 2 t_f/10, ...), each from a rollout
   guess; keep the best. The free-duration problem has several local optima in the switching time
   (Sim. 1: 2.33 m/s at T_p = 0.106 s beside 3.13 m/s at 0.157 s); a local solver cannot choose between
   them, a scan can.
2. fixed: on the real grid, durations pinned at the best candidate, from its rollout guess.
3. free: the same NLP with the durations released within a trust region of +-25 % around step 2's,
   started from its solution, re-centred (and doubled, up to +-100 %) while a duration ends on the
   region's edge.

With ``initial_guess`` (a neighbouring solution, e.g. another t_f) the scan is skipped and its durations,
scaled to t_f, are used in step 2.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import replace

import casadi as ca
import numpy as np

import bistiff.budget as budget
from bistiff.actuators.base import System
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem, RelaxedClutches
from bistiff.ocp.progress import PROGRESS, IterationCallback
from bistiff.ocp.result import OcpResult, SolveFailed, StageSolution
from bistiff.ocp.transcription import Transcription, transcription_for
from bistiff.simulate.common import DEFAULT_ATOL, DEFAULT_RTOL
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["solve", "rollout_guess", "scan_candidates", "nlp_solver", "bounds"]

ACCEPTABLE = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
INTERRUPTED = "NonIpopt_Exception_Thrown"  # what CasADi reports when a KeyboardInterrupt stops Ipopt
SCAN_MAX_ITER = 150  # Ipopt iterations per candidate of the outer switching-time scan
MULTISTART_POINTS = 32  # points over the durations simplex scanned for three or more stages
MULTISTART_KEEP = 4  # best scanned candidates freed on the coarse grid (three or more stages)
# the scan candidates' rollout guesses are starts, not results: integrated to 1e-6 by CVODES at the nodes and
# collocation points (``Transcription.rollout_function``; the event-driven simulator at its default, 1e-10, made
# the rollouts 30 % of Sim. 1's solve() in the profile, docs/benchmarks.md). The final start keeps the
# simulator at its default: Sim. 2's VSA at t_f = 0.2 s, whose problem has many local optima, did not converge
# from a 1e-6 one
GUESS_RTOL, GUESS_ATOL = 1e-6, 1e-8


def _tr(problem: OcpProblem, method: Collocation) -> Transcription:
    kinds = () if problem.limits is None else problem.limits.kinds
    return transcription_for(problem.system, problem.modes, method, problem.objective, problem.min_duration, kinds)


def nlp_solver(tr: Transcription, options: IpoptOptions) -> ca.Function:
    """The Ipopt solver of a transcription's NLP for these options (made once, kept with the transcription)."""
    key = repr(options)
    if key not in tr.solvers:
        cb = IterationCallback(tr.nw, tr.lbg.size, tr.n_parameters)
        with budget.phase("building the NLP"):
            tr.solvers[key] = ca.nlpsol("ocp", "ipopt", tr.nlp, {"expand": tr.expand, "iteration_callback": cb,
                                                                 **options.as_dict()})
        tr.callbacks[key] = cb  # CasADi keeps no reference of its own
    return tr.solvers[key]


def default_guess_input(system: System) -> np.ndarray:
    """Motors at their upper velocity bound, other inputs (stiffness rates) at zero."""
    _, hi = system.input_bounds()
    u = np.zeros(system.nu)
    u[: system.n] = hi[: system.n]
    return u


def default_guess_x0(problem: OcpProblem) -> np.ndarray:
    """The initial state of the rollout: the problem's, free components (the VSA's k0) mid-range.

    Design states keep the problem's values (its ``x0``: the start of a co-design, ``bistiff.design``).
    """
    x0 = problem.rest_or_x0().copy()
    lo, hi = problem.system.state_bounds()
    design = set(range(x0.size)[problem.system.design_slice()])
    for i in problem.system.free_initial_states():
        x0[i] = np.clip(x0[i], lo[i], hi[i]) if i in design else 0.5 * (lo[i] + hi[i])
    return x0


def rollout_guess(tr: Transcription, problem: OcpProblem, durations: tuple[float, ...], *,
                  coarse: bool = False) -> np.ndarray:
    """A dynamically consistent initial guess.

    Simulate the guess controls stage by stage (with the jumps) and sample the states at the interval boundaries
    and collocation points. ``coarse``: integrate to ``GUESS_RTOL`` only, with CVODES (the scan's candidates;
    the event-driven simulator where CVODES fails).
    """
    budget.check("simulating the initial guess")
    system = problem.system
    x = default_guess_x0(problem)
    if coarse:
        try:
            return _integrated_guess(tr, problem, durations, x)
        except RuntimeError:  # CVODES gave up (a stiff or diverging start): the event-driven simulator decides
            pass
    t = 0.0
    stages = []
    rtol, atol = (GUESS_RTOL, GUESS_ATOL) if coarse else (DEFAULT_RTOL, DEFAULT_ATOL)
    for mode, L, T in zip(problem.modes, tr.layouts, durations, strict=True):
        grid = t + T * np.arange(L.N + 1) / L.N
        U = np.tile(default_guess_input(system), (L.N, 1))
        mode = _rollout_mode(system, mode)
        traj = simulate(system, x, Controls(grid, U), Schedule.of((t, mode)) if mode is not None else None,
                        samples_per_interval=8, rtol=rtol, atol=atol)
        X = np.array([np.interp(grid, traj.t, traj[n]) for n in system.state_names])
        tc = (grid[:-1, None] + (T / L.N) * tr.tau[None, :]).ravel()
        Xc = np.array([np.interp(tc, traj.t, traj[n]) for n in system.state_names])
        X[:, -1] = [traj.final(n) for n in system.state_names]
        stages.append({"T": T, "X": X, "Xc": Xc, "U": U.T})
        x = X[:, -1]
        t += T
    return tr.pack(stages)


def _rollout_mode(system: System, mode):
    """The mode a stage's guess is simulated in: relaxed clutches are guessed all coupled."""
    return Mode((Clutch.SEA,) * system.n) if isinstance(mode, RelaxedClutches) else mode


def _integrated_guess(tr: Transcription, problem: OcpProblem, durations, x: np.ndarray) -> np.ndarray:
    """``rollout_guess`` to ``GUESS_RTOL`` with the transcription's CVODES rollouts (the scan's candidates)."""
    system = problem.system
    u = default_guess_input(system)
    stages = []
    for k, (mode, L, T) in enumerate(zip(problem.modes, tr.layouts, durations, strict=True)):
        mode = _rollout_mode(system, mode)
        x = np.asarray(system.flow(mode).g(x)[0], float).ravel()  # the mode's jump, as the simulator applies it
        F, nodes, coll = tr.rollout_function(k, mode, GUESS_RTOL, GUESS_ATOL)
        Y = np.hstack([x[:, None], np.asarray(F(x0=x, p=np.append(u, T))["xf"])])
        if not np.all(np.isfinite(Y)):
            raise RuntimeError("the rollout diverged")
        stages.append({"T": T, "X": Y[:, nodes], "Xc": Y[:, coll], "U": np.tile(u, (L.N, 1)).T})
        x = Y[:, -1]
    return tr.pack(stages)


def _resample_guess(tr: Transcription, problem: OcpProblem, res: OcpResult, durations) -> np.ndarray:
    """An OcpResult with the same number of stages (possibly another grid or horizon) as initial guess.

    Each stage mapped onto the new one by normalised time, states and controls interpolated.
    """
    if len(res.stages) != len(tr.layouts):
        return rollout_guess(tr, problem, durations)
    stages = []
    for L, src, T in zip(tr.layouts, res.stages, durations, strict=True):
        s_src, X_src = src.sample_normalised(per_interval=8)
        s_nodes = np.arange(L.N + 1) / L.N
        s_coll = (s_nodes[:-1, None] + tr.tau[None, :] / L.N).ravel()
        X = np.array([np.interp(s_nodes, s_src, X_src[i]) for i in range(tr.nx)])
        Xc = np.array([np.interp(s_coll, s_src, X_src[i]) for i in range(tr.nx)])
        mid_src = (np.arange(src.N) + 0.5) / src.N
        mid = (np.arange(L.N) + 0.5) / L.N
        U = np.array([np.interp(mid, mid_src, src.U[i]) for i in range(tr.nu)])
        stages.append({"T": T, "X": X, "Xc": Xc, "U": U})
    return tr.pack(stages)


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
        np.asarray(problem.system.flow(first_mode).g(problem.rest_or_x0())[0], float).ravel()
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
    return lbw, ubw


def _run(tr: Transcription, options: IpoptOptions, problem: OcpProblem, w0: np.ndarray, durations=None,
         window: float = 0.0, pinned: dict[int, float] | None = None, multipliers: tuple | None = None,
         cap: int | None = None) -> dict:
    """One Ipopt call; ``multipliers`` = (lam_x, lam_g) of a neighbouring solution, for a warm start.

    ``cap``: stop this call after cap + 1 iterations (``IterationCallback``), below ``options.max_iter``, with
    the solver of ``options`` (building an NLP solver takes longer than most solves: one per transcription and
    options, whatever the caps of its calls). A capped call reports Ipopt's status, User_Requested_Stop, and
    ``capped`` = the cap.
    """
    budget.check("solving")
    progress = PROGRESS.get()
    lbw, ubw = bounds(tr, problem, durations, window, pinned)
    p = tr.parameters(problem.t_f, problem.objective)
    solver = nlp_solver(tr, options)
    lbg, ubg = tr.lbg.copy(), tr.ubg.copy()
    if problem.limits is not None:
        tr.limit_bounds(problem.limits, lbg, ubg)
    if problem.t_f_bounds is not None and (durations is None or window > 0):
        # a free horizon: sum(durations) - t_f within [lo - t_f, hi - t_f]
        lbg[tr.i_horizon] = problem.t_f_bounds[0] - problem.t_f
        ubg[tr.i_horizon] = problem.t_f_bounds[1] - problem.t_f
    t = time.perf_counter()
    cb = tr.callbacks[repr(options)]
    cb.iteration, cb.interrupted, cb.out_of_time, cb.capped = 0, False, False, False
    cb.cap = cap if cap is not None and cap < options.max_iter else None
    cb.listener = None if progress is None else (lambda k, f: progress(k, f, time.perf_counter() - t))
    try:
        warm = {} if multipliers is None else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
        sol = solver(x0=np.clip(w0, lbw, ubw), p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, **warm)
    finally:
        cb.listener, cb.cap = None, None
    wall = time.perf_counter() - t
    st = solver.stats()
    if st["return_status"] == INTERRUPTED or cb.interrupted:
        # CasADi catches the KeyboardInterrupt (SIGINT, or whatever the caller's handler raised) inside
        # Ipopt and returns with this status; our functions raise nothing else, so pass it on
        raise KeyboardInterrupt("Ipopt was interrupted")
    if cb.out_of_time:
        budget.check("solving")
    return {"w": np.asarray(sol["x"]).ravel(), "p": p, "f": float(sol["f"]), "status": st["return_status"],
            "iter": int(st["iter_count"]), "wall": wall, "multipliers": (sol["lam_x"], sol["lam_g"]),
            **({"capped": cap} if cb.capped else {})}


def _record(history: list[dict], step: str, r: dict, **extra) -> None:
    r["step"] = step
    capped = {"iteration_cap": r["capped"]} if "capped" in r else {}
    history.append({"step": step, "status": r["status"], "iterations": r["iter"], "seconds": r["wall"],
                    "objective": r["f"], **capped, **extra})


def _result(tr: Transcription, problem: OcpProblem, run: dict, history: list[dict]) -> OcpResult:
    stages, t = [], 0.0
    for mode, s in zip(problem.modes, tr.unpack(run["w"]), strict=True):
        stages.append(StageSolution(mode=None if isinstance(mode, RelaxedClutches) else mode, t_start=t,
                                    duration=s["T"], X=s["X"], Xc=s["Xc"], U=s["U"],
                                    _tau=tr.tau))
        t += s["T"]
    sys = problem.system
    status = run["status"]
    step = run.get("step", "")
    return OcpResult(
        reported_step=step, durations_optimised=problem.free_durations and step == "free durations" and
        status in ACCEPTABLE,
        status=status, success=status in ACCEPTABLE, iterations=sum(h["iterations"] for h in history),
        solve_seconds=sum(h["seconds"] for h in history), objective=run["f"],
        v_tcp=sys.tcp_speed(stages[-1].X[:, -1], stages[-1].U[:, -1]),
        effort=float(tr.effort_fn(run["w"], run["p"])), stages=tuple(stages), state_names=sys.state_names,
        input_names=sys.input_names, tau=tr.tau, x0=stages[0].X[:, 0].copy(), history=tuple(history),
        peaks={k: np.abs(np.asarray(v)).max(axis=1).tolist() for k, v in tr.measure_fn(w=run["w"]).items()})


def solve(problem: OcpProblem, method: Collocation | None = None, options: IpoptOptions | None = None, *,
          initial_guess: OcpResult | None = None, strategy: str = "auto", throw: bool = True,
          progress: Callable[[int, float, float], None] | None = None) -> OcpResult:
    """Solve ``problem`` by multi-stage direct collocation with Ipopt.

    strategy
        "auto" (default): scan, fixed, free (module docstring). "direct": one Ipopt call from the rollout
        guess at equal stage durations (or from ``initial_guess``).
    throw
        raise SolveFailed (carrying the best iterate) when Ipopt fails; else return it with its status.
    progress
        called after every Ipopt iteration of every strategy step as ``progress(iteration, objective,
        seconds)`` (the iteration counts within the current Ipopt call).
    """
    token = PROGRESS.set(progress)
    try:
        return _solve(problem, method, options, initial_guess=initial_guess, strategy=strategy, throw=throw)
    finally:
        PROGRESS.reset(token)


def _solve(problem: OcpProblem, method: Collocation | None, options: IpoptOptions | None, *,
           initial_guess: OcpResult | None, strategy: str, throw: bool) -> OcpResult:
    method = Collocation() if method is None else method
    options = IpoptOptions() if options is None else options
    if strategy not in ("auto", "direct"):
        raise ValueError(f"strategy = {strategy!r}: must be 'auto' or 'direct'")
    history: list[dict] = []
    tr = _tr(problem, method)
    if problem.durations is not None:
        d0 = tuple(problem.durations)
    elif initial_guess is not None and len(initial_guess.stages) == problem.n_stages:
        d0 = tuple(d * problem.t_f / initial_guess.t_f for d in initial_guess.durations)
    else:
        d0 = (problem.t_f / problem.n_stages,) * problem.n_stages
    staged = strategy == "auto" and problem.n_stages > 1
    if staged and problem.durations is None and initial_guess is None:
        d0 = _scan_durations(problem, method, options, history)
    w0 = rollout_guess(tr, problem, d0) if initial_guess is None else _resample_guess(tr, problem, initial_guess, d0)
    if not problem.free_durations:
        r = _run(tr, options, problem, w0, durations=d0)
        _record(history, "fixed durations", r, durations=list(d0))
    elif staged:
        r = _run(tr, options, problem, w0, durations=d0)
        _record(history, "fixed durations", r, durations=list(d0))
        if r["status"] in ACCEPTABLE:
            r = _free_in_windows(tr, options, problem, r, d0, history)
        else:
            r = _run(tr, options, problem, w0)
            _record(history, "free durations", r)
    else:
        r = _run(tr, options, problem, w0)
        _record(history, "free durations", r)
    res = _result(tr, problem, r, history)
    if not res.success and throw:
        raise SolveFailed(res, hint="try more intervals, a better initial guess (initial_guess=...) or fixed durations")
    return res


WINDOW = 0.25  # relative trust region on the stage durations in the first free step
WINDOW_MAX_ITER = 500  # Ipopt iterations per trust-region step (Sim. 1's take about 100)
RETRY_SHRINK = 0.25  # the second retry of a failed trust-region step: a region this much smaller
RETRY_PIVTOL = 1e-4  # MUMPS' pivot tolerance in the retries (Ipopt's default: 1e-6)


def _strict_pivoting(options: IpoptOptions) -> IpoptOptions:
    if options.linear_solver != "mumps":
        return options
    return replace(options, extra={**options.extra, "mumps_pivtol": RETRY_PIVTOL})

MAX_WINDOWS = 8  # re-centrings; the region doubles (up to +-100 %) each time a duration ends on its edge


def _free_in_windows(tr: Transcription, options: IpoptOptions, problem: OcpProblem, r: dict, d0,
                     history: list[dict]) -> dict:
    """Free the durations within +-WINDOW of the current ones, from the current solution.

    While a duration ends on the window's edge, re-centre and go on. Unbounded, Ipopt may leave a good basin for
    a worse one (seen: Sim. 1 with K = 120 Nm/rad fell from 3.42 to 2.06 m/s); within a window it cannot, and a
    solution strictly inside the last window is a local optimum of the free problem.
    """
    d = tuple(d0)
    rho = WINDOW
    # each window starts from a converged neighbour: a window that needs more than WINDOW_MAX_ITER will not
    # converge (a cap on the calls, not other options: the solver of the pinned step serves the windows too)
    for _ in range(MAX_WINDOWS):
        r_new = _run(tr, options, problem, r["w"], durations=d, window=rho, cap=WINDOW_MAX_ITER)
        _record(history, "free durations", r_new, window=[[x * (1 - rho), x * (1 + rho)] for x in d])
        for shrink in (1.0, RETRY_SHRINK):
            if r_new["status"] in ACCEPTABLE or r["status"] not in ACCEPTABLE:
                break
            # recover from the same start with MUMPS pivoting more strictly, then also in a smaller region.
            # Seen: the 4-stage DEC-DEC, SEA-DEC, SEA-SEA, DEC-SEA at 40 intervals per stage ends in
            # Error_In_Step_Computation, Sim. 2 at t_f = 0.2 s in Restoration_Failed (after a round-off change
            # of the model); with mumps_pivtol = 1e-4 (Ipopt's default 1e-6) both converge in 15-21 iterations
            rho = rho * shrink
            r_new = _run(tr, _strict_pivoting(options), problem, r["w"], durations=d, window=rho,
                         cap=WINDOW_MAX_ITER)
            _record(history, "free durations", r_new, window=[[x * (1 - rho), x * (1 + rho)] for x in d],
                    retry=True)
        d_new = tuple(s["T"] for s in tr.unpack(r_new["w"]))
        if r_new["status"] not in ACCEPTABLE:
            return r_new if r["status"] not in ACCEPTABLE else r
        r = r_new
        on_edge = [abs(a - b) > (1 - 1e-3) * rho * b and a > problem.min_duration * (1 + 1e-3)
                   for a, b in zip(d_new, d, strict=True)]
        d = d_new
        if not any(on_edge):
            break
        rho = min(2 * rho, 1.0)  # lets a useless stage collapse to min_duration in a few steps
    return r


def scan_candidates(t_f: float, n_stages: int, min_duration: float, points: int = 9) -> list[tuple[float, ...]]:
    """Stage-duration candidates for the outer scan.

    For two stages, switching times at t_f (1..points)/(points+1); for more, the lattice of stage fractions in
    steps of 1/(n + 2).
    """
    out: list[tuple[float, ...]] = []
    if n_stages == 2:
        out = [(t_f * f, t_f * (1 - f)) for f in np.arange(1, points + 1) / (points + 1)]
    else:
        # the compositions of m = n + 2 into n positive parts (stars and bars: C(n + 1, 2) of them, where
        # enumerating all (n + 1)^(n - 1) tuples and filtering does not end for a dozen stages)
        m = n_stages + 2
        for cuts in itertools.combinations(range(1, m), n_stages - 1):
            parts = np.diff((0, *cuts, m))
            out.append(tuple(t_f * c / m for c in parts))
    return [tuple(float(x) for x in c) for c in out if min(c) > min_duration]


def simplex_points(t_f: float, n_stages: int, count: int, min_duration: float) -> list[tuple[float, ...]]:
    """Up to ``count`` stage-duration vectors spread over the simplex {d >= 0, sum d = t_f}.

    An unscrambled (deterministic) Sobol sequence in n - 1 dimensions, mapped by sorting: the spacings of
    sorted uniforms are uniform on the simplex. Points with a stage shorter than ``min_duration`` are dropped.
    """
    from scipy.stats import qmc

    m = max(1, int(np.ceil(np.log2(count))))
    u = qmc.Sobol(d=n_stages - 1, scramble=False).random_base2(m)[:count]  # the origin maps to a corner: dropped
    cuts = np.sort(u, axis=1)
    d = np.diff(np.hstack([np.zeros((len(cuts), 1)), cuts, np.ones((len(cuts), 1))]), axis=1) * t_f
    return [tuple(float(x) for x in row) for row in d if row.min() > min_duration]


def _scan_durations(problem: OcpProblem, method: Collocation, options: IpoptOptions, history: list[dict]):
    """Outer search on a coarse grid (a quarter of the intervals).

    Two stages: solve the pinned-duration problem at each candidate switching time; keep the best. Three or
    more: the candidates are the lattice and ``MULTISTART_POINTS`` points spread over the durations simplex
    (a lattice of a few equal splits does not cover a 4-stage simplex); the best ``MULTISTART_KEEP`` of them
    are then freed (trust regions, as on the real grid) and the best free optimum's durations are kept.
    """
    coarse = Collocation(degree=method.degree, scheme=method.scheme,
                         intervals=tuple(max(4, n // 4) for n in method.per_stage(problem.n_stages)))
    # infeasible candidates (a target speed out of reach with that switch) need not be proven so
    tr = _tr(problem, coarse)
    scan_options = replace(options, max_iter=min(options.max_iter, SCAN_MAX_ITER))
    cands = scan_candidates(problem.t_f, problem.n_stages, problem.min_duration)
    if problem.n_stages >= 3:
        cands += simplex_points(problem.t_f, problem.n_stages, MULTISTART_POINTS, problem.min_duration)
    runs = []
    for cand in cands:
        r = _run(tr, scan_options, problem, rollout_guess(tr, problem, cand, coarse=True), durations=cand)
        _record(history, "scan", r, durations=list(cand))
        if r["status"] in ACCEPTABLE:
            runs.append((r["f"], cand, r))
    if not runs:
        return (problem.t_f / problem.n_stages,) * problem.n_stages
    runs.sort(key=lambda x: x[0])
    if problem.n_stages < 3:
        return runs[0][1]
    best, best_obj = runs[0][1], runs[0][0]
    for _, cand, r in runs[:MULTISTART_KEEP]:
        free = _free_in_windows(tr, scan_options, problem, r, cand, history)
        if free["status"] in ACCEPTABLE and free["f"] < best_obj:
            best, best_obj = tuple(st["T"] for st in tr.unpack(free["w"])), free["f"]
    return best
