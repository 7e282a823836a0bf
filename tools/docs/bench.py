"""Print docs/benchmarks.md's tables from a bench.json: ``python -m tools.docs.bench [runs/bench/bench.json]``.

The tables in the docs are pasted from this output, so every number there is one that `make bench` measured.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

OCP_ROWS = [
    ("sim1_bsa_ours", "Sim. 1 BSA, bistiff `solve()` (scan, pinned, free)"),
    ("sim1_vsa_ours", "Sim. 1 VSA, bistiff `solve()`"),
    ("sim1_bsa_opti_fair", "Sim. 1 BSA, plain CasADi Opti, same start (`sim1_bsa_opti_fair`)"),
    ("sim1_bsa_rockit_fair", "Sim. 1 BSA, rockit, same start (`sim1_bsa_rockit_fair`)"),
    ("sim1_vsa_fatrop", "Sim. 1 VSA, bistiff's NLP solved by fatrop (`sim1_vsa_fatrop`)"),
    ("sim1_bsa_rockit", "Sim. 1 BSA, rockit, naive start"),
    ("sim1_bsa_plain_opti", "Sim. 1 BSA, plain Opti, naive start"),
    ("sim1_vsa_plain_opti", "Sim. 1 VSA, plain Opti, naive start"),
    ("sim1_bsa_warm_resolve", "Sim. 1 BSA, warm re-solve 5 ms along the plan (`bistiff.ocp.warm.resolve`)"),
    ("sim1_bsa_neighbour_tf", "Sim. 1 BSA, warm re-solve at t_f = 0.21 s from the 0.2 s optimum"),
    ("sim1_bsa_warm_resolve_sqp", "Sim. 1 BSA, the same 5 ms along, SQP steps (`resolve(..., solver=\"sqp\")`)"),
    ("sim1_bsa_neighbour_tf_sqp", "Sim. 1 BSA, the same at t_f = 0.21 s, SQP steps"),
    ("sim1_bsa_warm_resolve_rti", "Sim. 1 BSA, the same 5 ms along, one real-time iteration (`solver=\"rti\"`)"),
    ("sim1_bsa_warm_resolve_sqp_compiled", "Sim. 1 BSA, the same 5 ms along, SQP steps, KKT functions compiled"),
    ("sim1_bsa_neighbour_tf_sqp_compiled", "Sim. 1 BSA, the same at t_f = 0.21 s, SQP steps, compiled"),
    ("sim1_bsa_warm_resolve_rti_compiled", "Sim. 1 BSA, the same 5 ms along, one real-time iteration, compiled"),
]


def _s(x: float | None) -> str:
    if x is None:
        return ""
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def ocp_table(ocp: dict) -> list[str]:
    lines = ["| benchmark | median | repeats | status | iterations | v_TCP [m/s] | wall / ours | Ipopt / ours |",
             "|---|---|---|---|---|---|---|---|"]
    for key, label in OCP_ROWS:
        r = ocp.get(key)
        if r is None:
            continue
        ratio = f"{r['ratio_to_ours']:.1f}" if "ratio_to_ours" in r else "1"
        ipopt = f"{r['ipopt_ratio_to_ours']:.1f}" if "ipopt_ratio_to_ours" in r else ""
        lines.append(f"| {label} | {_s(r['median_s'])} | {r['repeats']} | {r['status']} | {r['iterations']} | "
                     f"{r['v_tcp']:.10f} | {ratio} | {ipopt} |")
    return lines


def simulator_table(sim: dict) -> list[str]:
    lines = ["| simulator benchmark | median | repeats |", "|---|---|---|"]
    lines += [f"| `{k}` | {_s(r['median_s'])} | {r['repeats']} |" for k, r in sim.items()]
    return lines


def _join(values, fmt: str = "{}") -> str:
    return ", ".join(fmt.format(v) for v in values)


def scaling_table(sc: dict) -> list[str]:
    head = "| study | points | seconds | Ipopt iterations | ms per iteration | slope of seconds | slope per iteration |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for kind in ("intervals", "links", "stages", "joints"):
        t = sc.get(kind)
        if t is None:
            continue
        rows = t["rows"]
        pts = [r[kind][0] if isinstance(r[kind], list) else r[kind] for r in rows]
        per = t.get("exponent_seconds_per_iteration")
        lines.append(f"| {kind} | {_join(pts)} | {_join([r['seconds'] for r in rows], '{:.2f}')} | "
                     f"{_join([r['iterations'] for r in rows])} | "
                     f"{_join([1e3 * r['seconds_per_iteration'] for r in rows], '{:.1f}')} | "
                     f"{t['exponent_seconds']:.2f} | {'' if per is None else format(per, '.2f')} |")
    d = sc.get("discover")
    if d is not None:
        lines.append(f"| discover (sequences) | {_join([r['sequences'] for r in d['rows']])} | "
                     f"{_join([r['seconds'] for r in d['rows']], '{:.1f}')} | | | {d['exponent_seconds']:.2f} | |")
    return lines


JOB_GOALS = {"sim2_sweep_s": 20.0, "discover_L4_s": 100.0, "design_s": 120.0, "reproduce_s": 150.0,
             "robustness_friction_1000_s": 60.0, "panda_throw_s": 60.0}  # issue 32's goals (the friction samples:
# issue 15's; the Panda throw: issue 31's "bistiff run cold in < 60 s"), seconds


def jobs_table(jobs: dict) -> list[str]:
    lines = ["| job | wall time | goal |", "|---|---|---|"]
    lines += [f"| `{k}` | {v:.1f} s | <= {JOB_GOALS[k]:g} s |" for k, v in jobs.items() if k in JOB_GOALS]
    return lines


def _verdict(ok: bool | None) -> str:
    return "not measured yet" if ok is None else "met" if ok else "not met"


def goals_table(d: dict) -> list[str]:
    """Issue 32's goals against this run: met, not met, or not measured (a benchmark not written yet).

    A bench.json without the optimal-control and jobs groups (another group's run alone) has none of them:
    KeyError, so that ``python -m tools.docs.numbers update`` keeps the table it has.
    """
    if "ocp" not in d and "jobs" not in d:
        raise KeyError("ocp, jobs")
    ocp, jobs = d.get("ocp", {}), d.get("jobs", {})

    def med(key: str) -> float | None:
        return (ocp.get(key) or {}).get("median_s")

    bsa, vsa, opti = med("sim1_bsa_ours"), med("sim1_vsa_ours"), (ocp.get("sim1_bsa_opti_fair") or {})
    rows = [("Sim. 1 BSA `solve()` <= 0.25 s", _s(bsa), None if bsa is None else bsa <= 0.25),
            ("... and >= 5x faster than plain Opti from the same start",
             f"{opti['ratio_to_ours']:.1f}x" if "ratio_to_ours" in opti else "",
             None if "ratio_to_ours" not in opti else opti["ratio_to_ours"] >= 5.0),
            ("Sim. 1 VSA `solve()` <= 0.5 s", _s(vsa), None if vsa is None else vsa <= 0.5)]
    for key, label in (("sim2_sweep_s", "Simulation 2 sweep"), ("discover_L4_s", "`discover` L = 4"),
                       ("design_s", "`bistiff design design`"), ("reproduce_s", "`make reproduce`")):
        v = jobs.get(key)
        rows.append((f"{label} <= {JOB_GOALS[key]:g} s", "" if v is None else f"{v:.1f} s",
                     None if v is None else v <= JOB_GOALS[key]))
    for key, label, goal in (("sim1_bsa_warm_resolve", "warm re-solve from a shifted neighbour", 5e-3),
                             ("sim1_bsa_warm_resolve_sqp", "... with SQP steps", 5e-3),
                             ("sim1_bsa_warm_resolve_rti", "... as one real-time iteration", 5e-3),
                             ("sim1_bsa_warm_resolve_sqp_compiled", "... with SQP steps, compiled", 5e-3),
                             ("sim1_bsa_warm_resolve_rti_compiled", "... as one real-time iteration, compiled", 5e-3),
                             ("sim1_bsa_neighbour_tf", "re-solve at another t_f from its neighbour", 20e-3),
                             ("sim1_bsa_neighbour_tf_sqp", "... with SQP steps", 20e-3),
                             ("sim1_bsa_neighbour_tf_sqp_compiled", "... with SQP steps, compiled", 20e-3)):
        v = med(key)
        rows.append((f"{label} <= {_s(goal)}", _s(v), None if v is None else v <= goal))
    return ["| goal (issue 32) | measured | |", "|---|---|---|"] + [f"| {g} | {m} | {_verdict(ok)} |"
                                                                    for g, m, ok in rows]


def structured_table(group: dict) -> list[str]:
    """fatrop beside Ipopt on bistiff's BSA NLP: the free durations from the scan's start, and the scan itself."""
    lines = ["| Sim. 1 BSA, bistiff's NLP | solver | median | status | iterations | ms per iteration | "
             "fatrop's search direction, per iteration | per-candidate iterations | best candidate | v_TCP [m/s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for key, what, solver in (("sim1_bsa_ours", "`solve()` (scan, pinned, free)", "Ipopt"),
                              ("sim1_bsa_ipopt_free_fair", "free durations, the scan's start", "Ipopt"),
                              ("sim1_bsa_fatrop_fair", "free durations, the scan's start", "fatrop"),
                              ("sim1_bsa_scan_ipopt", "the scan (nine pinned, coarse)", "Ipopt"),
                              ("sim1_bsa_scan_fatrop", "the scan (nine pinned, coarse)", "fatrop")):
        r = group.get(key)
        if r is None:
            continue
        sd = f"{1e3 * r['search_direction_s'] / max(r['iterations'], 1):.1f} ms" if "search_direction_s" in r else ""
        per = _join(r.get("per_candidate_iterations", []))
        best = _join(r["best"], "{:.3f}") if r.get("best") else ""
        v = "" if r["v_tcp"] != r["v_tcp"] else f"{r['v_tcp']:.10f}"  # nan: a scan's (coarse) speed is not one
        lines.append(f"| {what} | {solver} | {_s(r['median_s'])} | {r['status']} | {r['iterations']} | "
                     f"{1e3 * r['median_s'] / max(r['iterations'], 1):.1f} | {sd} | {per} | {best} | {v} |")
    return lines


def anatomy_table(sqp: dict) -> list[str]:
    """The parts of one SQP step on the warm re-solve's KKT matrix (``benchmarks.ocp_bench.sqp_anatomy``)."""
    a = sqp.get("sqp_anatomy")
    if not a:
        return []
    rows = [("the check: objective and Lagrangian gradients, rows (`Kkt.check`)", a["check_s"]),
            ("the KKT values: Lagrangian Hessian and Jacobian (`Kkt.values`)", a["values_s"]),
            (f"the numeric LDL' factorisation (QDLDL, ordering kept; regularised by {a['delta_w']:g})",
             a["factorise_s"]),
            ("one solve with the factor", a["solve_s"])]
    lines = ([f"| one SQP step's part ({a['rows']} rows, {a['nonzeros']} nonzeros, L {a['factor_nonzeros']}) "
              "| median |", "|---|---|"] + [f"| {label} | {v * 1e3:.2f} ms |" for label, v in rows]
             + [f"| check + values + factorisation + one solve | {sum(v for _, v in rows) * 1e3:.2f} ms |"])
    if "check_compiled_s" in a:  # runs before the compiled KKT functions have none
        fast = [a["check_compiled_s"], a["values_compiled_s"], a["factorise_s"], a["solve_s"]]
        lines += [f"| the check, compiled (`bistiff.nlp.compiled`) | {fast[0] * 1e3:.2f} ms |",
                  f"| the KKT values, compiled | {fast[1] * 1e3:.2f} ms |",
                  f"| the same four, check and values compiled | {sum(fast) * 1e3:.2f} ms |"]
    return lines


def main() -> None:
    path = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/bench/bench.json")
    data = json.loads(path.read_text())
    for name, fn in (("ocp", ocp_table), ("simulator", simulator_table), ("scaling", scaling_table),
                     ("jobs", jobs_table)):
        if name in data:
            print("\n".join(fn(data[name])) + "\n")
    print(f"provenance: {data.get('provenance')}")


if __name__ == "__main__":
    main()
