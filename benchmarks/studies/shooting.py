"""docs/control.md's multiple-shooting measurements: which integrator gives the collocation optimum.

    .venv/bin/python -m benchmarks.studies.shooting --out build/shooting

Simulation 1 (``sim1``, 40 + 20 intervals): the collocation optimum (``bistiff.ocp.solve``), then for each number
of RK4 steps per interval the multiple-shooting NLP (``bistiff.ocp.shooting``) solved by Ipopt from the
collocation optimum's commands played by that integrator: the speeds, their relative difference, the switching
times and Ipopt's iterations and time; ``rti``: the real-time iteration's prepare and feedback phases and the whole
step, its blocks interpreted and compiled (``bistiff.ocp.rti``), and the QP solver alone on the same QPs. Writes
``shooting.json`` with the provenance (``shooting.*`` generators).
"""

from __future__ import annotations

import os
import sys
import time


def substeps(counts: tuple[int, ...] = (1, 2, 4, 8)) -> dict:
    """The collocation optimum against the shooting optimum for each RK4 step count."""
    from bistiff.experiments.config import shipped
    from bistiff.ocp.shooting import Shooting
    from bistiff.ocp.solve import solve

    exp = shipped("sim1")
    problem = exp.problem()
    res = solve(problem, exp.method, exp.ipopt)
    rows = []
    for k in counts:
        ms = Shooting(problem, exp.intervals(), substeps=k)
        start = ms.rollout(problem.system.rest_state(), [st.duration for st in res.stages],
                           [st.U for st in res.stages])
        t0 = time.perf_counter()
        r = ms.solve(start)
        rows.append({"substeps": k, "status": r.status, "iterations": r.iterations,
                     "seconds": time.perf_counter() - t0, "v_rollout": ms.speed(start), "v_tcp": r.v_tcp,
                     "rel_diff": r.v_tcp / res.v_tcp - 1, "switch": r.durations[0],
                     "switch_diff": r.durations[0] - res.stages[0].duration})
    return {"collocation": {"v_tcp": res.v_tcp, "switch": res.stages[0].duration}, "rows": rows}


def _at_optimum():
    """Simulation 1's shooting NLP (40 + 20 intervals, two RK4 steps) at Ipopt's optimum: its compiled iteration,
    the optimum, its multipliers and the horizon."""
    import casadi as ca
    import numpy as np

    from bistiff.experiments.config import shipped
    from bistiff.ocp.rti import RealTimeIteration
    from bistiff.ocp.shooting import Shooting

    exp = shipped("sim1")
    problem = exp.problem()
    ms = Shooting(problem, exp.intervals(), substeps=2)
    start = ms.rollout(problem.system.rest_state(), [0.157, 0.043], [np.full((2, n), 2.0) for n in exp.intervals()])
    nlp = ca.nlpsol("s", "ipopt", ms.nlp, {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                                          "bound_relax_factor": 0.0}})
    lo, hi = ms.bounds()
    sol = nlp(x0=start, p=ms.parameters(), lbx=lo, ubx=hi, lbg=0.0, ubg=0.0)
    return (RealTimeIteration(ms, compiled=True), np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_g"]).ravel(),
            problem.t_f)


def rti_timing(steps: int = 40) -> dict:
    """The real-time iteration's phases on Simulation 1's whole horizon (40 + 20 intervals, two RK4 steps), from
    the shooting optimum, each step's measurement the node plus noise: prepare, feedback and the whole step, with
    the blocks interpreted and compiled; per step also the QP by daqp alone (the feedback's fallback) on the same
    data, and how many feedbacks the prepared solution answered."""
    import numpy as np

    from bistiff.ocp.rti import RealTimeIteration

    base, w0, lam0, t_f = _at_optimum()
    ms = base.ms
    out = {}
    for name, compiled in (("interpreted", False), ("compiled", True)):
        rti = RealTimeIteration(ms, compiled=compiled)
        rng = np.random.default_rng(0)
        w, lam = w0.copy(), lam0.copy()
        ms_of: dict[str, list[float]] = {"prepare": [], "feedback": [], "step": [], "daqp": []}
        predicted = 0
        for _ in range(steps):
            t0 = time.perf_counter()
            prep = rti.prepare(w, lam, t_f)
            t1 = time.perf_counter()
            step = rti.feedback(prep, w0[rti.y[:rti.nz]] + rng.normal(0.0, 1e-4, rti.nz))
            t2 = time.perf_counter()
            rti.qp.solve(prep.qp, step.dx0, predicted=False)
            t3 = time.perf_counter()
            for key, dt in (("prepare", t1 - t0), ("feedback", t2 - t1), ("step", t2 - t0), ("daqp", t3 - t2)):
                ms_of[key].append(dt * 1e3)
            predicted += step.path == "predicted"
            w, lam = step.w, step.lam
        out[name] = {**{f"{k}_{q}": float(np.median(v) if q == "median" else np.percentile(v, 99))
                        for k, v in ms_of.items() for q in ("median", "p99")},
                     "compiled": rti.compiled, "predicted": predicted, "steps": steps, "variables": int(rti.v.size),
                     "nodes": int(rti.y.size), "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default")}
    return out


def rti_table(d: dict) -> str:
    """The real-time iteration's phases, blocks interpreted and compiled (ms)."""
    lines = ["| blocks | prepare median | p99 | feedback median | p99 | whole step median | p99 | "
             "QP solved ahead | daqp alone: median |", "|---|---|---|---|---|---|---|---|---|"]
    for name, r in d["rti"].items():
        lines.append(f"| {name} | {r['prepare_median']:.2f} | {r['prepare_p99']:.2f} | {r['feedback_median']:.3f} | "
                     f"{r['feedback_p99']:.3f} | {r['step_median']:.2f} | {r['step_p99']:.2f} | "
                     f"{r['predicted']} of {r['steps']} | {r['daqp_median']:.3f} |")
    return "\n".join(lines)


def table(d: dict) -> str:
    """RK4 steps per interval against the collocation optimum."""
    lines = ["| RK4 steps per interval | optimum (m/s) | from the collocation's | switch moved | Ipopt |",
             "|---|---|---|---|---|"]
    for r in d["rows"]:
        lines.append(f"| {r['substeps']} | {r['v_tcp']:.10f} | {r['rel_diff']:+.1e} | {r['switch_diff'] * 1e6:+.2f} us "
                     f"| {r['iterations']} iterations, {r['seconds']:.2f} s |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The study from the command line."""
    from benchmarks.studies import measured

    return measured.main(__doc__, "build/shooting", "shooting.json",
                         lambda: {**substeps(), "rti": rti_timing(), "hpipm": hpipm()}, argv=argv)


def hpipm() -> dict:
    """The QP of one step at the shooting optimum in HPIPM's stage form against the condensed one
    (``benchmarks/studies/shooting_hpipm.py``), the measurement 1e-3 off the node."""
    import numpy as np

    from benchmarks.studies.shooting_hpipm import hpipm_timing

    rti, w0, lam0, t_f = _at_optimum()
    prep = rti.prepare(w0, lam0, t_f)
    return hpipm_timing(rti, prep, 1e-3 * np.arange(1, rti.nz + 1))


if __name__ == "__main__":
    sys.exit(main())
