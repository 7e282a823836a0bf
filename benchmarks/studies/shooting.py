"""docs/control.md's multiple-shooting measurements: which integrator gives the collocation optimum.

    .venv/bin/python -m benchmarks.studies.shooting --out build/shooting

Simulation 1 (``sim1``, 40 + 20 intervals): the collocation optimum (``bistiff.ocp.solve``), then for each number
of RK4 steps per interval the multiple-shooting NLP (``bistiff.ocp.shooting``) solved by Ipopt from the
collocation optimum's commands played by that integrator: the speeds, their relative difference, the switching
times and Ipopt's iterations and time. Writes ``shooting.json`` with the provenance (``shooting.*`` generators).
"""

from __future__ import annotations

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

    return measured.main(__doc__, "build/shooting", "shooting.json", lambda: substeps(), argv=argv)


if __name__ == "__main__":
    sys.exit(main())
