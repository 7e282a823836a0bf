"""Issue 33: one real-time step's QP given to the QP solvers in CasADi's wheel, beside bistiff's SQP step.

    python tools/qp_study.py --out build/qp [--repeats 3]

The MPC's re-plan 5 ms along Simulation 1's plan (40 + 20 intervals on the remaining horizon, durations free: the
problem of ``make bench``'s ``sqp`` group), at its shifted start with the plan's multipliers. The QP of one SQP
step there: the Lagrangian's Hessian plus d_w I (the SQP's regularisation, the smallest of ``DELTA_W`` with the
right inertia at this start, or 1), the rows and bounds linearised. Solved by ``bistiff.nlp.sqp`` (one real-time
step: its wall, factorisations and solves with the factor, its iterate), by hpipm (the stage-structured interior
point; the NLP node by node as ``benchmarks/fatrop_bench.py`` orders it for fatrop: a node's states, step and
elapsed time its state, its collocation states and inputs its control, its collocation defects its general rows)
in its "speed" and "robust" modes, and by qpOASES, daqp and proxqp (its sparse backend) on the same QP as given
(qpOASES capped at ``NWSR`` working-set changes: uncapped, or capped by CPU time, its dense active set on this QP
ran for over ten minutes; daqp at ``CAP_ITER`` iterations, proxqp at ``PROXQP_ITER``). Per solver: the wall
(median of ``repeats``), iterations, status, wall per iteration, the linearised rows' largest violation and the
largest distance of its iterate from the SQP's.
Writes ``qp.json``; docs/control.md's table is ``tools/docs_numbers.py``'s ``qp.table``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the benchmarks' problem and node order
NWSR = 1000  # qpOASES' cap on working-set changes
CAP_ITER = 1000  # daqp's iteration cap
PROXQP_ITER = 1  # proxqp's: its tenth iteration on this QP ended a minute after the start
HPIPM_ITER = 300  # hpipm's iteration cap
HPIPM_STATUS = {0: "converged", 1: "maximum iterations", 2: "minimum step length", 3: "NaN in the computation"}


def _step_problem():
    """(transcription, problem, plan, shifted start w, parameters, bounds) of the re-plan 5 ms along the plan."""
    from benchmarks.ocp_bench import sim1_shifted

    from bistiff.ocp.attempt import bounds, row_bounds, transcription
    from bistiff.ocp.warm import shifted_guess

    shifted, plan, method = sim1_shifted()
    rest = shifted.with_(durations=None, free_durations=True)
    tr = transcription(rest, method)
    lbw, ubw = bounds(tr, rest)
    w = np.clip(shifted_guess(tr, rest, plan, 0.005), lbw, ubw)
    p = tr.parameters(rest.t_f, rest.objective, flow=rest.system.flow_parameters())
    return tr, rest, plan, w, p, (lbw, ubw, *row_bounds(tr, rest))


class _Counting:
    """The SQP's factor with its solves and factorisations counted."""

    def __init__(self, factor):
        self.factor, self.solves, self.updates = factor, 0, 0

    def solve(self, rhs):
        self.solves += 1
        return self.factor.solve(rhs)

    def update(self, *args, **kwargs):
        self.updates += 1
        return self.factor.update(*args, **kwargs)

    def factors(self):
        return self.factor.factors()


def _sqp_row(tr, plan, w, p, bnds, repeats: int) -> tuple[dict, np.ndarray, float]:
    from bistiff.nlp.kkt import kkt
    from bistiff.nlp.sqp import SqpOptions, solve_sqp

    opts = SqpOptions(max_iter=1, real_time=True)
    k = kkt(tr)
    first = solve_sqp(tr, w, p, bnds, plan.multipliers, opts)  # the factor's ordering made, the level found
    dw = k.dw
    walls = []
    for _ in range(repeats):
        k.dw = dw
        r = solve_sqp(tr, w, p, bnds, plan.multipliers, opts)
        walls.append(r.wall)
    counting = _Counting(k.factor)
    k.factor, k.dw = counting, dw
    try:
        r = solve_sqp(tr, w, p, bnds, plan.multipliers, opts)
    finally:
        k.factor = counting.factor
    assert np.array_equal(r.w, first.w)
    row = {"solver": "bistiff.nlp.sqp", "mode": "one real-time step", "delta_w": dw, "wall_s": statistics.median(walls),
           "iterations": r.iterations, "status": r.status, "factorisations": counting.updates,
           "solves": counting.solves, "distance": 0.0}
    return row, r.w, dw


def _qp(tr, problem, w, p, lam_g):
    """The step's QP in the node order (``benchmarks.fatrop_bench.Stagewise``) at w: its data and the order."""
    import casadi as ca
    from benchmarks.fatrop_bench import stagewise

    sw = stagewise(tr, problem)
    z0 = np.clip(sw.start(w), sw.lbx, sw.ubx)
    z, par = sw.nlp["x"], sw.nlp["p"]
    lam = ca.SX.sym("lam", sw.nlp["g"].numel())
    fn = ca.Function("step_qp", [z, par, lam], [ca.hessian(sw.nlp["f"] + ca.dot(lam, sw.nlp["g"]), z)[0],
                                                ca.gradient(sw.nlp["f"], z), sw.nlp["g"],
                                                ca.jacobian(sw.nlp["g"], z)])
    lam_rows = np.array([lam_g[r[1]] if r[0] == "g" else 0.0 for r in sw.rows])  # the new rows are linear
    H, g, rows, J = fn(z0, p, lam_rows)
    rows = np.asarray(rows).ravel()
    return sw, z0, {"H": H, "g": g, "J": J, "lba": sw.lbg - rows, "uba": sw.ubg - rows, "lbx": sw.lbx - z0,
                    "ubx": sw.ubx - z0}


def _conic_row(name: str, mode: str, qp: dict, delta_w: float, opts: dict, sw, z0, w_sqp, repeats: int) -> dict:
    import casadi as ca

    H = qp["H"] + delta_w * ca.DM.eye(qp["H"].size1())
    solver = ca.conic("step_qp", name, {"h": H.sparsity(), "a": qp["J"].sparsity()}, {"error_on_fail": False, **opts})
    args = {"h": H, "g": qp["g"], "a": qp["J"], "lba": qp["lba"], "uba": qp["uba"], "lbx": qp["lbx"],
            "ubx": qp["ubx"]}
    walls = []
    for _ in range(repeats):
        t = time.perf_counter()
        try:
            sol = solver(**args)
        except RuntimeError as e:  # a solver that refuses the QP (e.g. its Hessian not positive definite)
            return {"solver": name, "mode": mode, "delta_w": delta_w, "wall_s": time.perf_counter() - t,
                    "iterations": None, "status": f"refused: {str(e).splitlines()[-1][:120]}", "distance": None,
                    "max_violation": None}
        walls.append(time.perf_counter() - t)
    st = solver.stats()
    dz = np.asarray(sol["x"]).ravel()
    r = np.asarray(ca.mtimes(qp["J"], ca.DM(dz))).ravel()
    violation = float(np.max(np.maximum(qp["lba"] - r, 0) + np.maximum(r - qp["uba"], 0)))
    status = st.get("return_status")
    if name == "hpipm":
        status = HPIPM_STATUS.get(status, f"return status {status}")
    elif not st.get("success"):
        status = f"not solved (return status {status})" if isinstance(status, int) else f"not solved: {status}"
    iterations = st.get("iter_count", st.get("n_iter"))
    iterations = None if iterations is None or iterations < 0 else iterations  # proxqp: -1
    finite = bool(np.all(np.isfinite(dz)))
    return {"solver": name, "mode": mode, "delta_w": delta_w, "wall_s": statistics.median(walls),
            "iterations": None if iterations is None else int(iterations), "status": str(status),
            "success": bool(st.get("success")), "max_violation": violation if finite else None,
            "distance": float(np.max(np.abs(sw.bistiff(z0 + dz) - w_sqp))) if finite else None}


def study(repeats: int) -> dict:
    tr, problem, plan, w, p, bnds = _step_problem()
    sqp, w_sqp, dw = _sqp_row(tr, plan, w, p, bnds, repeats)
    sw, z0, qp = _qp(tr, problem, w, p, plan.multipliers[1])
    rows = [sqp]
    for delta_w in (dw, 1.0):
        for mode in ("speed", "robust"):
            print(f"hpipm {mode}, d_w = {delta_w:g} ...", file=sys.stderr, flush=True)
            rows.append(_conic_row("hpipm", mode, qp, delta_w, {"N": len(sw.nx) - 1, "nx": sw.nx, "nu": sw.nu,
                                                                "ng": sw.ng, "hpipm": {"iter_max": HPIPM_ITER,
                                                                                       "mode": mode}},
                                   sw, z0, w_sqp, repeats))
    for name, mode, opts, n in (("qpoases", f"at most {NWSR} working-set changes", {"printLevel": "none",
                                                                                  "nWSR": NWSR}, 1),
                                ("daqp", f"at most {CAP_ITER} iterations", {"daqp": {"iter_limit": CAP_ITER}}, repeats),
                                ("proxqp", f"sparse, at most {PROXQP_ITER} iteration",
                                 {"proxqp": {"backend": "sparse", "max_iter": PROXQP_ITER}}, repeats)):
        print(f"{name} ...", file=sys.stderr, flush=True)
        rows.append(_conic_row(name, mode, qp, dw, opts, sw, z0, w_sqp, n))
    step = float(np.max(np.abs(w_sqp - w)))
    return {"rows": rows, "variables": int(tr.nw), "rows_nlp": int(tr.lbg.size), "nodes": len(sw.nx),
            "node_nx": max(sw.nx), "node_nu": max(sw.nu), "node_ng": max(sw.ng), "step": step, "nwsr": NWSR}


def table(d: dict) -> list[str]:
    """docs/control.md's table of a qp.json."""
    lines = [f"| one real-time step's QP ({d['variables']} variables, {d['rows_nlp']} rows; {d['nodes']} nodes of "
             f"{d['node_nx']} states, {d['node_nu']} controls, {d['node_ng']} rows) | d_w | wall | iterations | "
             "per iteration | status | distance from the SQP's iterate |", "|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        it = r["iterations"]
        per = "" if not it else f"{1e3 * r['wall_s'] / it:.2f} ms"
        if r["solver"] == "bistiff.nlp.sqp":
            status = f"{r['status']}: {r['factorisations']} factorisation, {r['solves']} solves with it"
        else:
            status = r["status"]
        dist = "" if r["distance"] is None else f"{r['distance']:.1e}"
        label = r["solver"] + (f" ({r['mode']})" if r["mode"] else "")
        lines.append(f"| {label} | {r['delta_w']:g} | {1e3 * r['wall_s']:.1f} ms | {'' if it is None else it} | "
                     f"{per} | {status} | {dist} |")
    lines.append(f"| the SQP's step itself (largest change of a variable) | | | | | | {d['step']:.1e} |")
    return lines


if __name__ == "__main__":
    import measured

    sys.exit(measured.main(__doc__, "build/qp", "qp.json", study, {"repeats": 3}))
