"""Optimal-control benchmarks: bistiff's solve() beside a plain CasADi Opti formulation and rockit, on the
same Simulation 1 problems and grid (Legendre collocation, degree 3), in the same run.

The peers use the package's own flow and jump Functions (the same model), so what differs is only the
formulation and the solve strategy. Each is run as a new user would write it: Opti and rockit with free
stage durations, states guessed zero, the motors guessed at +2 rad/s and the durations at t_f / stages.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import casadi as ca

import bistiff as b
from bistiff.nlp.attempt import ACCEPTABLE
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.attempt import transcription
from bistiff.ocp.scan import scan_durations

BSA_GRID = (40, 20)
VSA_GRID = 60
MAX_ITER = 3000
PEER_CPU_LIMIT_S = 150.0  # Ipopt's max_cpu_time for the peers: a stalled peer is stopped and reported so
PEER_BUDGET_S = 60.0  # a peer run slower than this is not repeated


def _stats(runs: list[dict]) -> dict:
    walls = [r["wall_s"] for r in runs]
    last = runs[-1]
    out = {"median_s": statistics.median(walls), "repeats": len(runs), "status": last["status"],
           "iterations": last["iterations"], "v_tcp": last["v_tcp"]}
    if all(r.get("ipopt_s") is not None for r in runs):  # the solver alone, without building the NLP
        out["ipopt_median_s"] = statistics.median(r["ipopt_s"] for r in runs)
    out.update({k: v for k, v in last.items() if k not in out and k not in ("wall_s", "ipopt_s")})  # the last run's
    return out


def _repeat(fn, repeats: int) -> dict:
    runs = [fn()]
    while len(runs) < repeats and runs[0]["wall_s"] < PEER_BUDGET_S:
        runs.append(fn())
    return _stats(runs)


def ours(system, modes, grid, repeats: int) -> dict:
    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    method = Collocation(intervals=grid)
    solve(pr, method, throw=False)  # build (cached) and warm up

    def one():
        t = time.perf_counter()
        r = solve(pr, method, IpoptOptions(max_iter=MAX_ITER), throw=False)
        return {"wall_s": time.perf_counter() - t, "status": r.status, "iterations": r.iterations, "v_tcp": r.v_tcp,
                "ipopt_s": r.solve_seconds}

    return _repeat(one, repeats)


def warm_resolves(system, modes, grid, repeats: int) -> dict:
    """Issue 32: re-solves from a neighbouring primal-dual solution (``bistiff.ocp.warm.resolve``).

    ``sim1_bsa_warm_resolve``: what an MPC step does, the remaining problem from the plan's own state 5 ms
    along (0.195 s left), warm from the plan shifted by 5 ms; ``sim1_bsa_neighbour_tf``: t_f = 0.21 s warm
    from the 0.2 s optimum (a sweep's next point). Both after a warm-up call (the warm solver built), each with
    Ipopt (those keys), with ``bistiff.nlp.sqp`` (``..._sqp``; ``solver``: the one whose result it is) and as a
    real-time iteration (``..._rti``: one SQP step, what an RTI-stepped MPC's re-plan does); the SQP's with its
    KKT functions compiled too (``..._sqp_compiled``, ``..._rti_compiled``; compiled at the warm-up call, or
    found in ``bistiff.nlp.compiled``'s cache).
    """
    import numpy as np

    from bistiff.nlp.sqp import SqpOptions
    from bistiff.ocp.warm import resolve

    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    method = Collocation(intervals=grid)
    r = solve(pr, method)
    traj = r.replay(system)
    shift = 0.005
    x = np.array([np.interp(shift, traj.t, traj[n]) for n in system.state_names])
    cases = {"sim1_bsa_warm_resolve": (pr.with_(t_f=0.2 - shift, x0=x), shift),
             "sim1_bsa_neighbour_tf": (pr.with_(t_f=0.21), 0.0)}
    out = {}
    for key, (problem, elapsed) in cases.items():
        for solver, suffix, compiled in (("ipopt", "", False), ("sqp", "_sqp", False), ("rti", "_rti", False),
                                         ("sqp", "_sqp_compiled", True), ("rti", "_rti_compiled", True)):
            def one(problem=problem, elapsed=elapsed, solver=solver, compiled=compiled):
                t = time.perf_counter()
                s = resolve(problem, r, method, elapsed=elapsed, solver=solver, sqp=SqpOptions(compiled=compiled))
                return {"wall_s": time.perf_counter() - t, "status": s.status, "iterations": s.iterations,
                        "v_tcp": s.v_tcp, "ipopt_s": s.solve_seconds, "solver": s.history[-1].get("solver", "ipopt")}
            one()
            out[key + suffix] = {**_repeat(one, repeats), "elapsed_s": elapsed, "t_f": problem.t_f,
                                 "plan_v_tcp": r.v_tcp}
    return out


def sqp_anatomy(problem, plan, method, repeats: int, calls: int = 20) -> dict:
    """One SQP step's parts on a warm re-solve's KKT matrix (``bistiff.nlp.kkt``), at its shifted start.

    Medians over ``repeats`` of the mean of ``calls`` calls, in s: ``check_s`` (the objective's and the
    Lagrangian's gradients, the rows), ``values_s`` (the KKT matrix's nonzeros: the Lagrangian's Hessian and the
    Jacobian), ``factorise_s`` (QDLDL's numeric LDL' on the kept ordering, of the matrix regularised as the SQP
    does until its inertia is right: ``delta_w``; a factorisation that meets a zero pivot stops there, so it is
    checked complete), ``solve_s`` (one solve with the factor; a step refines with a few); and the matrix's size
    (``rows``, ``nonzeros`` of its upper triangle, ``factor_nonzeros`` of L); ``check_compiled_s`` and
    ``values_compiled_s`` the first two compiled (``bistiff.nlp.compiled``).
    """
    import numpy as np

    from bistiff.nlp.kkt import DELTA_W, kkt
    from bistiff.nlp.sqp import DELTA_C
    from bistiff.ocp.warm import shifted_guess

    tr = transcription(problem, method)
    k = kkt(tr)
    w = shifted_guess(tr, problem, plan, 0.005)
    p = tr.parameters(problem.t_f, problem.objective, flow=problem.system.flow_parameters())
    lam_g = plan.multipliers[1]
    (values,) = k.values(w, p, lam_g)
    for dw in DELTA_W:  # as the SQP: the smallest regularisation with m negative pivots and none zero
        data = values.copy()
        data[k.diag] += np.r_[np.full(k.n, dw), np.full(k.m, -DELTA_C)]
        pivots = k.factorise(data)
        if np.count_nonzero(pivots < 0) == k.m and np.all(pivots != 0) and np.all(np.isfinite(pivots)):
            break
    else:
        raise RuntimeError("sqp_anatomy: no regularisation of DELTA_W factorises the KKT matrix")
    rhs = np.ones(k.n + k.m)

    def timed(fn) -> float:
        means = []
        for _ in range(repeats):
            t = time.perf_counter()
            for _ in range(calls):
                fn()
            means.append((time.perf_counter() - t) / calls)
        return statistics.median(means)

    out = {"check_s": timed(lambda: k.check(w, p, lam_g)), "values_s": timed(lambda: k.values(w, p, lam_g)),
           "factorise_s": timed(lambda: k.factorise(data)), "solve_s": timed(lambda: k.factor.solve(rhs))}
    check_c, values_c = k.functions(compiled=True)
    out.update(check_compiled_s=timed(lambda: check_c(w, p, lam_g)),
               values_compiled_s=timed(lambda: values_c(w, p, lam_g)))
    return {**out, "rows": k.n + k.m, "nonzeros": int(k.rows.size), "factor_nonzeros": int(k.factor.factors()[0].nnz),
            "delta_w": dw}


def sim1_shifted() -> tuple[OcpProblem, Any, Collocation]:
    """(problem, plan, method): Simulation 1's BSA re-plan 5 ms along its plan (the MPC's step; 40 + 20 intervals)."""
    import numpy as np

    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    pr = OcpProblem(system=bsa, t_f=0.2, objective=MaxTcpSpeed(), modes=(b.Mode.parse("SEA-DEC"),
                                                                         b.Mode.parse("DEC-SEA")))
    method = Collocation(intervals=BSA_GRID)
    r = solve(pr, method)
    traj = r.replay(bsa)
    x = np.array([np.interp(0.005, traj.t, traj[n]) for n in bsa.state_names])
    return pr.with_(t_f=0.195, x0=x), r, method


def sqp_benchmarks(repeats: int) -> dict:
    """Group ``sqp``: the parts of one SQP step (``sqp_anatomy``) on Simulation 1's 5 ms-shifted re-solve."""
    return {"sqp_anatomy": sqp_anatomy(*sim1_shifted(), repeats)}


def _guess_u(system) -> list[float]:
    """The peers' initial control guess: motors at +2 rad/s (zero everywhere is a stationary point of
    -v^2, where Ipopt stops at once with v = 0), stiffness rates 0; states start at zero."""
    _, hi = system.input_bounds()
    return [float(hi[i]) if i < system.n else 0.0 for i in range(system.nu)]


def _collocate(opti, f, x0, N: int, T, bounds: tuple, guess_u, start=None, d: int = 3):
    """Plain Legendre collocation (degree ``d``) of one stage of N intervals in Opti; returns the end state.

    ``bounds``: the inputs' (lo, hi); ``start``: a stage of bistiff's rollout guess (``X``, ``Xc``, ``U``) to start
    every variable from (interval j's end state from its column j + 1).
    """
    lo, hi = bounds
    nx, nu = x0.shape[0], len(lo)
    tau = ca.collocation_points(d, "legendre")
    C, D, _ = ca.collocation_coeff(tau)
    h = T / N
    x = x0
    for j in range(N):
        Xc = opti.variable(nx, d)
        U = opti.variable(nu)
        opti.subject_to(opti.bounded(lo, U, hi))
        opti.set_initial(U, guess_u if start is None else start.U[:, j])
        if start is not None:
            opti.set_initial(Xc, start.Xc[:, j * d:(j + 1) * d])
        Z = ca.horzcat(x, Xc)
        dZ = Z @ C
        for c in range(d):
            opti.subject_to(dZ[:, c] == h * f(Xc[:, c], U))
        x_next = opti.variable(nx)
        if start is not None:
            opti.set_initial(x_next, start.X[:, j + 1])
        opti.subject_to(x_next == Z @ D)
        x = x_next
    return x


def same_start(system, modes, grid) -> dict:
    """bistiff's start for Sim. 1: the switching-time scan's durations and the rollout guess there.

    Given to the peers ("fair" rows), so that they and solve() differ in formulation and implementation,
    not in the strategy that finds the basin. The scan's own time is reported beside it.
    """
    from dataclasses import replace as dc_replace
    from importlib import import_module

    S = import_module("bistiff.ocp.solve")
    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    method = Collocation(intervals=grid)
    t = time.perf_counter()
    d0 = scan_durations(pr, method, dc_replace(IpoptOptions(), max_iter=MAX_ITER), [])
    tr = transcription(pr, method)
    stages = tr.unpack(S.rollout_guess(tr, pr, d0))
    return {"durations": d0, "stages": stages, "seconds": time.perf_counter() - t}


def plain_opti_problem(system, modes, grid, start: dict | None = None) -> tuple[ca.Opti, ca.MX]:
    """Simulation 1 in plain CasADi Opti (Legendre collocation, free durations summing to 0.2 s), with its
    initial values set (``start``: ``same_start``'s durations and rollout; else the naive start): (opti, v_TCP)."""
    opti = ca.Opti()
    lo, hi = system.input_bounds()
    x = ca.DM(system.rest_state())
    Ts = []
    for k, (mode, N) in enumerate(zip(modes, grid if isinstance(grid, tuple) else (grid,), strict=True)):
        T = opti.variable()
        opti.subject_to(T >= 1e-3)
        opti.set_initial(T, 0.2 / len(modes) if start is None else start["durations"][k])
        Ts.append(T)
        fl = system.flow(mode)
        if k > 0:
            x = fl.g(x)[0]
        if system.kind == "vsa" and k == 0:
            x0 = opti.variable(system.nx)
            opti.subject_to(x0[[0, 1, 4, 5, 6, 7]] == 0)
            opti.subject_to(opti.bounded(0, x0[2:4], 100))
            x = x0
        x = _collocate(opti, fl.f, x, N, T, (lo, hi), _guess_u(system), None if start is None else start["stages"][k])
    opti.subject_to(sum(Ts) == 0.2)
    speed = system.tcp(x, ca.DM.zeros(system.nu))[2]
    opti.minimize(-speed**2)
    return opti, speed


def plain_opti(system, modes, grid, repeats: int, start: dict | None = None) -> dict:
    def one():
        opti, speed = plain_opti_problem(system, modes, grid, start)
        opti.solver("ipopt", {"expand": True, "print_time": False, "record_time": True},
                    {"max_iter": MAX_ITER, "max_cpu_time": PEER_CPU_LIMIT_S, "print_level": 0, "sb": "yes"})
        t = time.perf_counter()
        try:
            sol = opti.solve()
            st, v = sol.stats(), float(sol.value(speed))
        except RuntimeError:
            st, v = opti.stats(), float(opti.debug.value(speed))
        return {"wall_s": time.perf_counter() - t, "status": st["return_status"],
                "iterations": int(st["iter_count"]), "v_tcp": v, "ipopt_s": st.get("t_wall_total")}

    return _repeat(one, repeats)


def _stage_interpolant(stage, T: float, tau) -> ca.Function:
    """A stage of bistiff's rollout guess as a function of the stage's own time (linear between the grid and
    collocation points), so that rockit's set_initial evaluates it at its own collocation roots."""
    import numpy as np

    N = stage.U.shape[1]
    h = T / N
    ts = np.concatenate([np.arange(N + 1) * h, ((np.arange(N)[:, None] + np.asarray(tau)[None, :]) * h).ravel()])
    X = np.hstack([stage.X, stage.Xc])
    order = np.argsort(ts, kind="stable")
    ts, X = ts[order], X[:, order]
    keep = np.concatenate([[True], np.diff(ts) > 1e-12])
    return ca.interpolant("guess", "linear", [ts[keep]], X[:, keep].ravel(order="F"))


def rockit_problem(system, modes, grid, start: dict | None = None):
    """Simulation 1 in rockit's multi-stage DirectCollocation, its initial values set (``start``: ``same_start``'s
    durations, rollout states through an interpolant in the stage time, and controls, as a rockit user would
    pass them; else the naive start): (ocp, v_TCP), or None without rockit."""
    try:
        from rockit import DirectCollocation, FreeTime, Ocp
    except ImportError:
        return None
    tau = ca.collocation_points(3, "legendre")
    ocp = Ocp()
    stages: list[Any] = []
    xs: list[Any] = []
    lo, hi = system.input_bounds()
    t_start = 0.0
    for k, (mode, N) in enumerate(zip(modes, grid, strict=True)):
        T0 = 0.2 / len(modes) if start is None else start["durations"][k]
        st = ocp.stage(t0=0 if k == 0 else FreeTime(0.1 * k if start is None else t_start), T=FreeTime(T0))
        x = st.state(system.nx)
        u = st.control(system.nu)
        st.set_der(x, system.flow(mode).f(x, u))
        st.subject_to(lo <= u)
        st.subject_to(u <= hi)
        st.subject_to(st.T >= 1e-3)
        if start is None:
            st.set_initial(u, _guess_u(system))
        else:
            st.set_initial(u, start["stages"][k].U)
            st.set_initial(x, _stage_interpolant(start["stages"][k], T0, tau)(st.t - st.t0))
        t_start += T0
        st.method(DirectCollocation(N=N, degree=3, scheme="legendre"))
        if k == 0:
            ocp.subject_to(st.at_t0(x) == system.rest_state())
        else:
            ocp.subject_to(st.t0 == stages[-1].tf)
            ocp.subject_to(st.at_t0(x) == system.flow(mode).g(stages[-1].at_tf(xs[-1]))[0])
        stages.append(st)
        xs.append(x)
    ocp.subject_to(stages[-1].tf == 0.2)
    speed = system.tcp(stages[-1].at_tf(xs[-1]), ca.DM.zeros(system.nu))[2]
    ocp.add_objective(-speed**2)
    return ocp, speed


def rockit_bsa(system, modes, grid, repeats: int, start: dict | None = None) -> dict | None:
    """rockit's multi-stage DirectCollocation (``rockit_problem``), from the naive start or ``start``."""
    if rockit_problem(system, modes, grid, start) is None:
        return None

    def one():
        ocp, speed = rockit_problem(system, modes, grid, start)
        ocp.solver("ipopt", {"expand": True, "print_time": False, "record_time": True,
                             "ipopt": {"max_iter": MAX_ITER, "max_cpu_time": PEER_CPU_LIMIT_S,
                                       "print_level": 0, "sb": "yes"}})
        t = time.perf_counter()
        try:
            sol = ocp.solve()
            st = sol.stats
            v = float(sol.value(speed))
        except RuntimeError:
            st = ocp._method.opti.stats() if hasattr(ocp, "_method") else {"return_status": "error", "iter_count": -1}
            v = float("nan")
        return {"wall_s": time.perf_counter() - t, "status": st["return_status"],
                "iterations": int(st["iter_count"]), "v_tcp": v, "ipopt_s": st.get("t_wall_total")}

    return _repeat(one, repeats)


def fatrop_row(system, modes, grid, durations: tuple[float, ...], repeats: int) -> dict:
    """bistiff's own NLP (the transcription solve() builds, durations free) given to CasADi's fatrop plugin.

    Reordered node by node (``benchmarks.fatrop_bench.stagewise``: one stage as it is, several with the
    elapsed time as a state); the start is the rollout at ``durations`` (the VSA's horizon, or the BSA's scan:
    the "fair" start), fatrop's barrier and tolerance set as ours; no NLP build in the time.
    """
    from importlib import import_module

    from benchmarks.fatrop_bench import fatrop_run, fatrop_solver, stagewise

    S = import_module("bistiff.ocp.solve")
    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    tr = transcription(pr, Collocation(intervals=grid))
    sw = stagewise(tr, pr)
    solver = fatrop_solver(sw, MAX_ITER)
    w0 = S.rollout_guess(tr, pr, durations)
    par = tr.parameters(0.2, pr.objective, flow=system.flow_parameters())
    out = _repeat(lambda: fatrop_run(sw, solver, w0, par), repeats)
    out["note"] = ("CasADi's fatrop plugin on bistiff's NLP reordered by node" +
                   (", the elapsed time a state" if sw.elapsed else "") + " (no NLP build in the time)")
    out["structure"] = {"nodes": len(sw.nx), "nx": max(sw.nx), "nu": max(sw.nu), "ng": max(sw.ng)}
    return out


def fatrop_vsa(system, N: int, repeats: int) -> dict:
    """The VSA's row of ``fatrop_row``: one stage at the fixed horizon, from the rollout."""
    return fatrop_row(system, (None,), N, (0.2,), repeats)


def scan_rows(system, modes, grid, repeats: int) -> dict:
    """solve()'s two-stage scan (nine pinned-duration candidates on the coarse grid) by Ipopt, as solve() runs
    it (``scan_durations``), and by fatrop on the same NLP reordered (``fatrop_bench.fatrop_scan``)."""
    from dataclasses import replace as dc_replace

    from benchmarks.fatrop_bench import fatrop_scan, fatrop_solver, stagewise
    from bistiff.ocp.scan import SCAN_MAX_ITER, scan_candidates

    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    method = Collocation(intervals=grid)
    options = dc_replace(IpoptOptions(), max_iter=MAX_ITER)
    scan_durations(pr, method, options, [])  # build and warm up

    def ipopt():
        history: list[dict] = []
        t = time.perf_counter()
        best = scan_durations(pr, method, options, history)
        return {"wall_s": time.perf_counter() - t, "iterations": sum(h["iterations"] for h in history),
                "status": f"{sum(h['status'] in ACCEPTABLE for h in history)}"
                          f" of {len(history)} converged", "v_tcp": float("nan"), "best": list(best),
                "per_candidate_iterations": [h["iterations"] for h in history]}

    coarse = transcription(pr, Collocation(intervals=tuple(max(4, n // 4) for n in grid)))
    sw = stagewise(coarse, pr)
    solver = fatrop_solver(sw, SCAN_MAX_ITER)
    par = coarse.parameters(0.2, pr.objective, flow=system.flow_parameters())
    cands = scan_candidates(0.2, 2, pr.min_duration)
    return {"sim1_bsa_scan_ipopt": _repeat(ipopt, repeats),
            "sim1_bsa_scan_fatrop": _repeat(lambda: fatrop_scan(sw, solver, cands, par), repeats)}


def ipopt_free_row(system, modes, grid, durations: tuple[float, ...], repeats: int) -> dict:
    """Ipopt on bistiff's own NLP from the rollout at ``durations``, the durations free at once: the same start
    and NLP as ``fatrop_row``'s, so the two differ only in the solver (solve() instead pins the durations
    first and frees them in windows)."""
    from importlib import import_module

    S = import_module("bistiff.ocp.solve")
    pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=modes)
    tr = transcription(pr, Collocation(intervals=grid))
    w0 = S.rollout_guess(tr, pr, durations)
    options = IpoptOptions(max_iter=MAX_ITER)
    S.run(tr, options, pr, w0)  # build and warm up

    def one():
        t = time.perf_counter()
        r = S.run(tr, options, pr, w0)
        return {"wall_s": time.perf_counter() - t, "status": r.status, "iterations": r.iterations,
                "v_tcp": float(tr.speed_fn(r.w)), "ipopt_s": r.wall}

    return _repeat(one, repeats)


def ocp_benchmarks(repeats: int) -> dict:
    chain = b.paper_chain()
    bsa = b.BsaSystem(chain, b.paper_bsa())
    vsa = b.VsaSystem(chain, b.paper_vsa())
    modes = (b.Mode.parse("SEA-DEC"), b.Mode.parse("DEC-SEA"))
    out = {
        "sim1_bsa_ours": ours(bsa, modes, BSA_GRID, repeats),
        "sim1_vsa_ours": ours(vsa, (None,), VSA_GRID, repeats),
        "sim1_bsa_plain_opti": plain_opti(bsa, modes, BSA_GRID, repeats),
        "sim1_vsa_plain_opti": plain_opti(vsa, (None,), VSA_GRID, repeats),
    }
    start = same_start(bsa, modes, BSA_GRID)
    out["sim1_bsa_plain_opti_same_start"] = {**plain_opti(bsa, modes, BSA_GRID, repeats, start=start),
                                             "start": {"durations": list(start["durations"]),
                                                       "scan_and_rollout_s": start["seconds"]}}
    out["sim1_bsa_opti_fair"] = out["sim1_bsa_plain_opti_same_start"]  # issue 15's name for the same row
    rk = rockit_bsa(bsa, modes, BSA_GRID, repeats)
    if rk is not None:
        out["sim1_bsa_rockit"] = rk
    rk = rockit_bsa(bsa, modes, BSA_GRID, repeats, start=start)
    if rk is not None:
        out["sim1_bsa_rockit_fair"] = {**rk, "start": out["sim1_bsa_opti_fair"]["start"]}
    out["sim1_vsa_fatrop"] = fatrop_vsa(vsa, VSA_GRID, repeats)
    out.update(warm_resolves(bsa, modes, BSA_GRID, repeats))
    for actuator in ("bsa", "vsa"):
        ref = out[f"sim1_{actuator}_ours"]["median_s"]
        for peer in ("plain_opti", "plain_opti_same_start", "opti_fair", "rockit", "rockit_fair", "fatrop"):
            key = f"sim1_{actuator}_{peer}"
            if key in out:
                out[key]["ratio_to_ours"] = out[key]["median_s"] / ref
                if "ipopt_median_s" in out[key]:
                    ours_ipopt = out[f"sim1_{actuator}_ours"]["ipopt_median_s"]
                    out[key]["ipopt_ratio_to_ours"] = out[key]["ipopt_median_s"] / ours_ipopt
    out["grid"] = {"bsa": list(BSA_GRID), "vsa": VSA_GRID, "collocation": "legendre, degree 3"}
    return out





def structured_benchmarks(repeats: int) -> dict:
    """fatrop beside Ipopt on bistiff's own Sim. 1 BSA NLP (issue 32: the durations as states, measured).

    The free-duration NLP from the scan's start (``same_start``), by each; the scan itself by each; and
    ``solve()`` in the same run (what the scan is part of).
    """
    bsa = b.BsaSystem(b.paper_chain(), b.paper_bsa())
    modes = (b.Mode.parse("SEA-DEC"), b.Mode.parse("DEC-SEA"))
    start = same_start(bsa, modes, BSA_GRID)
    given = {"durations": list(start["durations"])}
    return {"sim1_bsa_ours": ours(bsa, modes, BSA_GRID, repeats),
            "sim1_bsa_ipopt_free_fair": {**ipopt_free_row(bsa, modes, BSA_GRID, start["durations"], repeats),
                                         "start": given},
            "sim1_bsa_fatrop_fair": {**fatrop_row(bsa, modes, BSA_GRID, start["durations"], repeats), "start": given},
            **scan_rows(bsa, modes, BSA_GRID, repeats), "grid": {"bsa": list(BSA_GRID)}}
