"""docs/benchmarks.md's record of the two-stage scan (issue 32): the nine-point grid against the refined scan.

    .venv/bin/python tools/scan_study.py --out build/scan [--repeat 3]

On a set of two-stage problems (where ``solve()`` scans the switching fraction): Simulation 1's BSA at
K = 60 ... 120 Nm/rad with gravity 9.81 and 0, at t_f = 0.15 ... 0.4 s, every two-stage sequence of the
paper's modes (12) on Simulation 1's problem, and Simulation 2's BSA at t_f = 0.2 and 0.3 s (minimum effort
at the target speed), each problem solved with ``bistiff.ocp.scan.SCAN = "grid"`` and ``"refine"`` in the
same process, warm (the NLPs built by a first call), the median of ``--repeat`` calls. Writes
``scan.json``: per problem and scan the objective, v_TCP, the stage durations, Ipopt's status, the scan's
solves and the wall time, for ``tools/docs_numbers.py`` (``scan.*``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANS = ("grid", "refine")


def problems():
    """(name, problem, method, options) of the set (module docstring)."""
    import bistiff as b
    from bistiff.experiments.config import shipped
    from bistiff.paper.sim1 import variant

    exp = shipped("sim1")
    out = []
    for k, g in itertools.product((60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0), (9.81, 0.0)):
        e = variant(exp, stiffness=k, gravity=g)
        out.append((f"sim1 K={k:g} g={g:g}", e.problem(), e.method, e.ipopt))
    for t_f in (0.15, 0.25, 0.3, 0.4):
        out.append((f"sim1 t_f={t_f:g}", exp.problem(t_f=t_f), exp.method, exp.ipopt))
    modes = [m.name for m in b.all_modes(2)]
    for a, c in itertools.permutations(modes, 2):
        out.append((f"sim1 {a} -> {c}", exp.problem(modes=(a, c)), exp.method, exp.ipopt))
    sim2 = shipped("sim2")
    for t_f in (0.2, 0.3):
        out.append((f"sim2 t_f={t_f:g}", sim2.problem(t_f=t_f), sim2.method, sim2.ipopt))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "scan")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    import bistiff.ocp.scan as scan
    from bistiff.engine.provenance import provenance
    from bistiff.ocp import solve

    rows = {}
    for name, problem, method, options in problems():
        row = {}
        for how in SCANS:
            scan.SCAN = how
            solve(problem, method, options, throw=False)  # the NLPs built
            ts, r = [], None
            for _ in range(args.repeat):
                t = time.perf_counter()
                r = solve(problem, method, options, throw=False)
                ts.append(time.perf_counter() - t)
            assert r is not None
            row[how] = {"objective": r.objective, "v_tcp": r.v_tcp, "durations": list(r.durations),
                        "status": r.status, "scan_solves": sum(h.get("step") == "scan" for h in r.history),
                        "median_s": statistics.median(ts)}
        rows[name] = row
        print(f"{name}: grid {row['grid']['median_s']:.3f} s, refine {row['refine']['median_s']:.3f} s, "
              f"objective {row['grid']['objective']:.10g} / {row['refine']['objective']:.10g}", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    out = {"problems": rows, "repeat": args.repeat, "provenance": provenance(0.0)}
    (args.out / "scan.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def summary_table(d: dict) -> list[str]:
    """The set's totals: solves, time, how many problems moved and by how much."""
    p = d["problems"]
    moved = [n for n, r in p.items() if _rel(r["grid"]["objective"], r["refine"]["objective"]) > 1e-8]
    worst = max(_rel(r["grid"]["objective"], r["refine"]["objective"]) for r in p.values())
    lines = ["| scan | problems | scan solves | `solve()` total (medians) | objective moved (> 1e-8) "
             "| largest change |", "|---|---|---|---|---|---|"]
    for how in SCANS:
        solves = sum(r[how]["scan_solves"] for r in p.values())
        total = sum(r[how]["median_s"] for r in p.values())
        lines.append(f"| {how} | {len(p)} | {solves} | {total:.2f} s | "
                     + ("| |" if how == "grid" else f"{len(moved)} | {worst:.1e} |"))
    return lines


def moved_table(d: dict) -> list[str]:
    """The problems whose optimum the refined scan moved: both objectives and durations."""
    lines = ["| problem | grid: objective, durations [s] | refine: objective, durations [s] |", "|---|---|---|"]
    for n, r in d["problems"].items():
        g, f = r["grid"], r["refine"]
        if _rel(g["objective"], f["objective"]) > 1e-8:
            lines.append(f"| {n} | {g['objective']:.8g}, {', '.join(f'{x:.4f}' for x in g['durations'])} | "
                         f"{f['objective']:.8g}, {', '.join(f'{x:.4f}' for x in f['durations'])} |")
    return lines if len(lines) > 2 else [*lines, "| (none) | | |"]


if __name__ == "__main__":
    sys.exit(main())
