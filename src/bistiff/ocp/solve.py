"""solve(problem, method, options): rollout-based initial guess, Ipopt, result; see docs/ocp.md for the
convergence strategy and its evidence."""

from __future__ import annotations

import itertools
import time
from dataclasses import replace

import numpy as np

from bistiff.ocp.problem import Collocation, IpoptOptions, OcpProblem
from bistiff.ocp.result import OcpResult, SolveFailed, StageSolution
from bistiff.ocp.transcription import Transcription, transcription_for
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["solve", "rollout_guess"]

ACCEPTABLE = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
SCAN_MAX_ITER = 60  # Ipopt iterations per candidate of the outer switching-time scan


def _tr(problem: OcpProblem, method: Collocation, options: IpoptOptions, free: bool) -> Transcription:
    return transcription_for(problem.system, problem.modes, method, problem.objective.name, free,
                             problem.min_duration, options)


def default_guess_input(system) -> np.ndarray:
    """Motors at their upper velocity bound, other inputs (stiffness rates) at zero."""
    lo, hi = system.input_bounds()
    u = np.zeros(system.nu)
    u[: system.n] = hi[: system.n]
    return u


def default_guess_x0(problem: OcpProblem) -> np.ndarray:
    x0 = problem.x0.copy()
    lo, hi = problem.system.state_bounds()
    for i in problem.system.free_initial_states():
        x0[i] = 0.5 * (lo[i] + hi[i])
    return x0


def rollout_guess(tr: Transcription, problem: OcpProblem, durations, U_stages=None, x0=None) -> np.ndarray:
    """A dynamically consistent initial guess: simulate the controls stage by stage (with the jumps) and
    sample the states at the interval boundaries and collocation points."""
    system = problem.system
    x = default_guess_x0(problem) if x0 is None else np.asarray(x0, float)
    t = 0.0
    stages = []
    for k, (mode, L) in enumerate(zip(problem.modes, tr.layouts, strict=True)):
        T = float(durations[k])
        grid = t + T * np.arange(L.N + 1) / L.N
        U = np.tile(default_guess_input(system), (L.N, 1)) if U_stages is None else np.asarray(U_stages[k]).T
        traj = simulate(system, x, Controls(grid, U), Schedule.of((t, mode)) if mode is not None else None,
                        samples_per_interval=8)
        tt = traj.t
        X = np.array([np.interp(grid, tt, traj[n]) for n in system.state_names])
        tc = (grid[:-1, None] + (T / L.N) * tr.tau[None, :]).ravel()
        Xc = np.array([np.interp(tc, tt, traj[n]) for n in system.state_names])
        X[:, -1] = [traj.final(n) for n in system.state_names]
        stages.append({"T": T, "X": X, "Xc": Xc, "U": U.T})
        x = X[:, -1]
        t += T
    return tr.pack(stages)


def _bounds(tr: Transcription, problem: OcpProblem, x0: np.ndarray):
    lbw, ubw = tr.lbw.copy(), tr.ubw.copy()
    L = tr.layouts[0]
    first = np.arange(L.X.start, L.X.start + tr.nx)
    free = set(problem.system.free_initial_states())
    for i in range(tr.nx):
        if i not in free:
            lbw[first[i]] = ubw[first[i]] = x0[i]
    return lbw, ubw


def _params(problem: OcpProblem) -> np.ndarray:
    target = getattr(problem.objective, "target_speed", 0.0)
    d = problem.durations if problem.durations is not None else (problem.t_f / problem.n_stages,) * problem.n_stages
    return np.concatenate([[problem.t_f, target], d])


def _run(tr: Transcription, problem: OcpProblem, w0: np.ndarray, lam=None):
    x0 = problem.system.flow(problem.modes[0]).g(problem.x0)[0]
    x0 = np.asarray(x0, float).ravel()
    lbw, ubw = _bounds(tr, problem, x0)
    w0 = np.clip(w0, lbw, ubw)
    p = _params(problem)
    args = {"x0": w0, "p": p, "lbx": lbw, "ubx": ubw, "lbg": tr.lbg, "ubg": tr.ubg}
    solver = tr.solver
    if lam is not None:
        args["lam_g0"], args["lam_x0"] = lam
    t = time.perf_counter()
    sol = solver(**args)
    wall = time.perf_counter() - t
    st = solver.stats()
    w = np.asarray(sol["x"]).ravel()
    return {"w": w, "p": p, "f": float(sol["f"]), "status": st["return_status"], "iter": int(st["iter_count"]),
            "wall": wall, "lam": (np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel())}


def _result(tr: Transcription, problem: OcpProblem, run: dict, history: list[dict]) -> OcpResult:
    stages_raw = tr.unpack(run["w"], run["p"])
    stages, t = [], 0.0
    for mode, s in zip(problem.modes, stages_raw, strict=True):
        stages.append(StageSolution(mode=mode, t_start=t, duration=s["T"], X=s["X"], Xc=s["Xc"], U=s["U"],
                                    _tau=tr.tau))
        t += s["T"]
    x_f = stages[-1].X[:, -1]
    sys = problem.system
    v = sys.tcp_speed(x_f, stages[-1].U[:, -1])
    status = run["status"]
    return OcpResult(
        status=status, success=status in ACCEPTABLE, iterations=sum(h["iterations"] for h in history),
        solve_seconds=sum(h["seconds"] for h in history), objective=run["f"], v_tcp=v,
        effort=float(tr.effort_fn(run["w"], run["p"])), stages=tuple(stages), state_names=sys.state_names,
        input_names=sys.input_names, tau=tr.tau, x0=stages[0].X[:, 0].copy(), history=tuple(history))


def solve(problem: OcpProblem, method: Collocation | None = None, options: IpoptOptions | None = None, *,
          initial_guess: OcpResult | None = None, strategy: str = "auto", throw: bool = True) -> OcpResult:
    """Solve ``problem`` by multi-stage direct collocation with Ipopt.

    strategy
        "direct": one Ipopt call from the rollout guess (or ``initial_guess``), durations free if the
        problem says so. "auto" (default): for free durations, first solve with the durations fixed at the
        guess, then free them, warm-started from that solution (see docs/ocp.md for why).
    throw
        raise SolveFailed (carrying the best iterate) when Ipopt fails; else return it with its status.
    """
    method = Collocation() if method is None else method
    options = IpoptOptions() if options is None else options
    if strategy not in ("auto", "direct"):
        raise ValueError(f"strategy = {strategy!r}: must be 'auto' or 'direct'")
    free = problem.free_durations
    history: list[dict] = []
    if problem.durations is not None:
        d0 = tuple(problem.durations)
    elif initial_guess is not None and len(initial_guess.stages) == problem.n_stages:
        d0 = tuple(d * problem.t_f / initial_guess.t_f for d in initial_guess.durations)
    else:
        d0 = (problem.t_f / problem.n_stages,) * problem.n_stages
    guess_problem = problem.with_(durations=tuple(d0))

    def w_from(tr, res):
        if res is None:
            return rollout_guess(tr, guess_problem, d0)
        return _resample_guess(tr, guess_problem, res)

    if free and strategy == "auto" and problem.n_stages > 1:
        if problem.durations is None and initial_guess is None:
            d0 = _scan_durations(problem, method, options, history)
            guess_problem = problem.with_(durations=tuple(d0))
        fixed = guess_problem.with_(free_durations=False)
        tr_fixed = _tr(fixed, method, options, False)
        r = _run(tr_fixed, fixed, w_from(tr_fixed, initial_guess))
        history.append({"step": "fixed durations", "status": r["status"], "iterations": r["iter"],
                        "seconds": r["wall"], "durations": list(d0), "v_tcp": float(tr_fixed.speed_fn(r["w"]))})
        tr = _tr(problem, method, options, True)
        w0 = _transfer(tr_fixed, tr, r["w"], r["p"])
        r = _run(tr, problem, w0)
        history.append({"step": "free durations", "status": r["status"], "iterations": r["iter"],
                        "seconds": r["wall"]})
    else:
        tr = _tr(problem, method, options, free)
        r = _run(tr, problem, w_from(tr, initial_guess))
        history.append({"step": "free durations" if free else "fixed durations", "status": r["status"],
                        "iterations": r["iter"], "seconds": r["wall"]})
    res = _result(tr, problem, r, history)
    if not res.success and throw:
        raise SolveFailed(res, hint="try more intervals, a better initial guess (initial_guess=...) or fixed durations")
    return res


def scan_candidates(t_f: float, n_stages: int, min_duration: float, points: int = 9) -> list[tuple[float, ...]]:
    """Stage-duration candidates for the outer scan: for two stages, switching times at
    t_f (1..points)/(points+1); for more, the lattice of stage fractions in steps of 1/(n + 2)."""
    if n_stages == 2:
        return [(t_f * f, t_f * (1 - f)) for f in np.arange(1, points + 1) / (points + 1)]
    m = n_stages + 2
    out = []
    for combo in itertools.product(range(1, m), repeat=n_stages - 1):
        last = m - sum(combo)
        if last >= 1:
            out.append(tuple(t_f * c / m for c in (*combo, last)))
    return [c for c in out if min(c) > min_duration]


def _scan_durations(problem: OcpProblem, method: Collocation, options: IpoptOptions, history: list[dict]):
    """Outer search: solve the fixed-duration problem on a coarse grid at each candidate; keep the best."""
    coarse = Collocation(degree=method.degree, scheme=method.scheme,
                         intervals=tuple(max(4, n // 4) for n in method.per_stage(problem.n_stages)))
    best, best_obj = None, np.inf
    # infeasible candidates (a target speed out of reach with that switch) need not be proven so
    scan_options = replace(options, max_iter=min(options.max_iter, SCAN_MAX_ITER))
    for cand in scan_candidates(problem.t_f, problem.n_stages, problem.min_duration):
        pr = problem.with_(free_durations=False, durations=cand)
        tr = _tr(pr, coarse, scan_options, False)
        r = _run(tr, pr, rollout_guess(tr, pr, cand))
        ok = r["status"] in ACCEPTABLE
        history.append({"step": "scan", "status": r["status"], "iterations": r["iter"], "seconds": r["wall"],
                        "durations": list(cand), "objective": r["f"]})
        if ok and r["f"] < best_obj:
            best, best_obj = cand, r["f"]
    if best is None:
        return (problem.t_f / problem.n_stages,) * problem.n_stages
    return best


def _transfer(src: Transcription, dst: Transcription, w: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Same grid, fixed -> free durations: copy the stages and put the fixed durations in."""
    return dst.pack(src.unpack(w, p))


def _resample_guess(tr: Transcription, problem: OcpProblem, res: OcpResult) -> np.ndarray:
    """An OcpResult with the same number of stages (possibly another grid or horizon) as initial guess:
    each stage is mapped onto the new stage by normalised time, states and controls interpolated."""
    if len(res.stages) != len(tr.layouts):
        return rollout_guess(tr, problem, problem.durations)
    stages, t = [], 0.0
    for L, src, T in zip(tr.layouts, res.stages, problem.durations, strict=True):
        s_src, X_src = src.sample_normalised(per_interval=8)
        s_nodes = np.arange(L.N + 1) / L.N
        s_coll = (s_nodes[:-1, None] + tr.tau[None, :] / L.N).ravel()
        X = np.array([np.interp(s_nodes, s_src, X_src[i]) for i in range(tr.nx)])
        Xc = np.array([np.interp(s_coll, s_src, X_src[i]) for i in range(tr.nx)])
        mid_src = (np.arange(src.N) + 0.5) / src.N
        mid = (np.arange(L.N) + 0.5) / L.N
        U = np.array([np.interp(mid, mid_src, src.U[i]) for i in range(tr.nu)])
        stages.append({"T": T, "X": X, "Xc": Xc, "U": U})
        t += T
    return tr.pack(stages)
