"""docs/benchmarks.md's record of issue 32's steps: each measured before and after, on the same machine.

    .venv/bin/python tools/speed_study.py --out build/speed [--before COMMIT]

The tree before (``--before``, default the commit before the steps; a git worktree) and this tree, each in its
own processes, one after the other:

- ``sim3``: Simulation 3's friction-optimised plans at 30 and 60 Nm (``capacity_plans`` as ``bistiff
  reproduce sim3`` runs them): the homotopy's NLP builds and Ipopt time, its steps, the planned and the
  judged speeds (the smoothing width an NLP parameter: one NLP for every width);
- ``design``: ``bistiff design design`` (two local processes) from an empty folder: wall and CPU seconds and
  the summary's numbers (the series' solvers shared between the cases of a worker, the longest cases first);
- ``sim2``: Simulation 2's sweep (``sim2.run``, both actuators, nine horizons): wall seconds and every case's
  effort and start (the neighbour re-solved primal-dual, the fresh start only where the warm one fails);
- ``warm`` (this tree only): ``bistiff.ocp.warm.resolve`` of Simulation 1 5 ms along the plan and at
  t_f = 0.21 s, median of 7 after a warm-up, beside a cold ``solve()`` of the same problems.

Writes ``speed.json`` with both commits, for ``tools/docs_numbers.py`` (``speed.*``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEFORE = "8294dd6"

SIM3 = r"""
import json, time
from bistiff.experiments.config import shipped
from bistiff.actuators.friction import FrictionModel
from bistiff.paper.sim3 import capacity_plans
exp = shipped("sim3")
bsa = exp.bsa_system()
t = time.perf_counter()
plans, _, _ = capacity_plans(exp, (30.0, 60.0), FrictionModel(bsa), bsa.rest_state(), lambda m: None)
out = {"wall_s": time.perf_counter() - t}
for k, p in plans.items():
    f = p["friction_optimized"]
    h = f["homotopy"]
    out[k] = {"v_tcp_planned": f["v_tcp_planned"], "v_tcp_friction": f["v_tcp_friction"], "eps": f["eps"],
              "steps": len(h), "failed_steps": sum(x["status"] != "Solve_Succeeded" for x in h),
              "build_s": sum(x["build_seconds"] for x in h), "ipopt_s": sum(x["seconds"] for x in h)}
print(json.dumps(out))
"""

SIM2 = r"""
import json, time
from bistiff.paper import sim2
t = time.perf_counter()
cases = sim2.run(sim2.Sim2Config(), progress=lambda m: None)
print(json.dumps({"wall_s": time.perf_counter() - t, "cases": {
    f"{c.actuator} {c.t_f:g}": {"effort": None if c.result is None else c.result.effort, "start": c.start,
                                "iterations": sum(v["iterations"] for v in c.tried.values())} for c in cases}}))
"""

WARM = r"""
import json, statistics, time
import numpy as np
import bistiff as b
from bistiff.ocp import Collocation, MaxTcpSpeed, OcpProblem, solve
from bistiff.ocp.warm import resolve
system = b.BsaSystem(b.paper_chain(), b.paper_bsa())
pr = OcpProblem(system=system, t_f=0.2, objective=MaxTcpSpeed(), modes=("SEA-DEC", "DEC-SEA"))
m = Collocation(intervals=(40, 20))
r = solve(pr, m)
tr = r.replay(system)
x = np.array([np.interp(0.005, tr.t, tr[n]) for n in system.state_names])
out = {"plan_v_tcp": r.v_tcp}
for key, p, el in (("shifted", pr.with_(t_f=0.195, x0=x), 0.005), ("neighbour_tf", pr.with_(t_f=0.21), 0.0)):
    rows = {}
    for how, fn in (("warm", lambda: resolve(p, r, m, elapsed=el)), ("cold", lambda: solve(p, m))):
        fn()
        ts, res = [], None
        for _ in range(7):
            t = time.perf_counter(); res = fn(); ts.append(time.perf_counter() - t)
        rows[how] = {"median_s": statistics.median(ts), "iterations": res.iterations, "status": res.status,
                     "v_tcp": res.v_tcp, "ipopt_s": res.solve_seconds}
    out[key] = rows
from bistiff.ocp import IpoptOptions
p, el = pr.with_(t_f=0.195, x0=x), 0.005
orders = {}
for order, name in ((7, "automatic"), (0, "AMD"), (2, "AMF"), (3, "SCOTCH"), (4, "PORD"), (5, "METIS"), (6, "QAMD")):
    opts = IpoptOptions(extra={"mumps_pivot_order": order})
    resolve(p, r, m, opts, elapsed=el)
    ts = []
    for _ in range(5):
        t = time.perf_counter(); s = resolve(p, r, m, opts, elapsed=el); ts.append(time.perf_counter() - t)
    orders[name] = {"median_s": statistics.median(ts), "iterations": s.iterations}
out["pivot_orders"] = orders
import sys
sys.stdout.flush()
resolve(p, r, m, IpoptOptions(print_level=5, extra={"print_timing_statistics": "yes"}), elapsed=el)
resolve(p, r, m, IpoptOptions(print_level=5, extra={"print_timing_statistics": "yes"}), elapsed=el)
sys.stdout.flush()
print(json.dumps(out))
"""


def _commit(tree: Path) -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True, text=True, check=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=tree, capture_output=True,
                           text=True, check=True).stdout.strip()
    return out.stdout.strip() + ("+dirty" if dirty else "")


def _timing(text: str) -> dict:
    """The wall seconds of Ipopt's timing statistics (``print_timing_statistics``) of its last call in ``text``."""
    import re

    last = text.rsplit("Timing Statistics:", 1)[-1]
    return {m[1]: float(m[2]) for m in re.finditer(r"^\s*([A-Za-z][\w ]*?)\.+:.*wall:\s*([0-9.]+)\)", last, re.M)}


def _python(tree: Path, code: str, raw: bool = False):
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    check = subprocess.run([sys.executable, "-c", "import bistiff; print(bistiff.__file__)"], cwd=tree, env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert check.startswith(str(tree / "src")), f"{tree}: bistiff imported from {check}"  # not the installed one
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, capture_output=True, text=True, check=True)
    data = json.loads(out.stdout.strip().splitlines()[-1])
    return (data, out.stdout) if raw else data


def _design(tree: Path) -> dict:
    _python(tree, "import json; print(json.dumps({}))")  # the tree's own bistiff, or an AssertionError
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    with tempfile.TemporaryDirectory() as tmp:
        before = os.times()
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "bistiff.cli", "design", "design", "--out", tmp], cwd=tree, env=env,
                       check=True, capture_output=True)
        wall, after = time.perf_counter() - t, os.times()
        s = json.loads((Path(tmp) / "design" / "summary.json").read_text())
    cells = {f"{p['actuator']} {p['task']} {p['t_f']:g}": p["value"] for p in s["actuator_map"]}
    return {"wall_s": wall, "cpu_s": (after.children_user + after.children_system) -
            (before.children_user + before.children_system), "optimum_v_tcp": s["optimum"]["v_tcp"],
            "map_cells": cells, "pareto_v_tcp": [p["v_tcp"] for p in s["pareto"]]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "speed")
    ap.add_argument("--before", default=BEFORE)
    ap.add_argument("--only", default="sim3,design,warm")
    args = ap.parse_args()
    args.out = args.out.resolve()  # the trees' processes run in the trees: their PYTHONPATH must be absolute
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "speed.json"
    result = json.loads(path.read_text()) if path.exists() else {}
    old = args.out / "before-tree"
    if not old.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(old), args.before], cwd=ROOT, check=True,
                       capture_output=True)
    trees = {"before": old, "after": ROOT}
    commits = {k: _commit(t) for k, t in trees.items()}
    result["provenance"] = {"git_revision": commits["after"], "date": time.strftime("%Y-%m-%d")}
    for what in args.only.split(","):
        if what == "warm":
            result["warm"], text = _python(ROOT, WARM, raw=True)
            result["warm"]["ipopt_timing"] = _timing(text)  # a warm call's own statistics
        else:
            code = {"sim3": SIM3, "sim2": SIM2}
            result[what] = {k: (_python(t, code[what]) if what in code else _design(t)) for k, t in trees.items()}
        result[what]["commits"] = commits  # each measurement with the trees it ran on
        own = {"git_revision": commits["after"]}
        result.setdefault("provenance_of", {}).update(
            {"warm": own, "anatomy": own} if what == "warm" else {what: own} if what == "sim2" else
            {"steps": own})  # per docs block
        print(f"speed study: {what} done", flush=True)
        path.write_text(json.dumps(result, indent=1) + "\n")
    subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT, check=False, capture_output=True)
    return 0


def steps_table(d: dict) -> list[str]:
    """Each step's job before and after, with the numbers that show the results did not move."""
    c = d["sim3"]["commits"]
    lines = [f"| step | measured | before ({c['before']}) | after ({c['after']}) |", "|---|---|---|---|"]
    assert d["design"]["commits"] == c, "measure both steps on the same trees"
    s = d["sim3"]
    for M in ("30", "60"):
        b, a = s["before"][M], s["after"][M]
        lines += [f"| the homotopy's width an NLP parameter ({M} Nm plan) | NLP builds | {b['build_s']:.1f} s | "
                  f"{a['build_s']:.1f} s |",
                  f"| | Ipopt, steps (failed) | {b['ipopt_s']:.1f} s, {b['steps']} ({b['failed_steps']}) | "
                  f"{a['ipopt_s']:.1f} s, {a['steps']} ({a['failed_steps']}) |",
                  f"| | v_TCP planned / judged [m/s] | {b['v_tcp_planned']:.10f} / {b['v_tcp_friction']:.10f} | "
                  f"{a['v_tcp_planned']:.10f} / {a['v_tcp_friction']:.10f} |"]
    lines.append(f"| | both plans, wall | {s['before']['wall_s']:.1f} s | {s['after']['wall_s']:.1f} s |")
    g = d["design"]
    b, a = g["before"], g["after"]
    same = sum(a["map_cells"].get(k) == v for k, v in b["map_cells"].items())
    lines += [f"| `bistiff design design`: a series' solvers shared by its cases in a worker, longest cases first "
              f"| wall (CPU) | {b['wall_s']:.1f} s ({b['cpu_s']:.0f} s) | {a['wall_s']:.1f} s ({a['cpu_s']:.0f} s) |",
              f"| | co-design v_TCP [m/s]; map cells equal | {b['optimum_v_tcp']:.10f} | {a['optimum_v_tcp']:.10f}; "
              f"{same} of {len(b['map_cells'])} |"]
    return lines


def sim2_table(d: dict) -> list[str]:
    """Simulation 2's sweep before and after its warm starts became primal-dual re-solves: each case's effort."""
    g = d["sim2"]
    c, b, a = g["commits"], g["before"], g["after"]
    lines = [f"| case | effort before ({c['before']}), start | after ({c['after']}), start | relative change | "
             "Ipopt iterations (all starts) before / after |", "|---|---|---|---|---|"]
    for key, x in b["cases"].items():
        y = a["cases"][key]
        rel = "–" if x["effort"] is None or y["effort"] is None else f"{(y['effort'] - x['effort']) / x['effort']:.1e}"
        lines.append(f"| {key} s | {x['effort']:.10f}, {x['start']} | {y['effort']:.10f}, {y['start']} | {rel} | "
                     f"{x['iterations']} / {y['iterations']} |")
    lines.append(f"| the sweep, wall | {b['wall_s']:.1f} s | {a['wall_s']:.1f} s | | |")
    return lines


def anatomy_table(d: dict) -> list[str]:
    """Where a warm re-solve's time goes (Ipopt's timing statistics), and the MUMPS orderings' medians."""
    w = d["warm"]
    t = w["ipopt_timing"]
    lines = ["| one warm re-solve (5 ms along the plan), Ipopt's timing statistics | wall |", "|---|---|"]
    for key in ("OverallAlgorithm", "LinearSystemSymbolicFactorization", "LinearSystemFactorization",
                "LinearSystemBackSolve", "Function Evaluations"):
        if key in t:
            lines.append(f"| `{key}` | {1e3 * t[key]:.1f} ms |")
    lines += ["", "| MUMPS ordering | median re-solve | iterations |", "|---|---|---|"]
    lines += [f"| {k} | {1e3 * v['median_s']:.1f} ms | {v['iterations']} |" for k, v in w["pivot_orders"].items()]
    return lines


def warm_table(d: dict) -> list[str]:
    """The warm re-solves beside cold solves of the same problems."""
    w = d["warm"]
    lines = ["| problem | start | median | iterations | status | v_TCP [m/s] |", "|---|---|---|---|---|---|"]
    for key, label in (("shifted", "5 ms along the plan (t_f = 0.195 s, its state then)"),
                       ("neighbour_tf", "t_f = 0.21 s")):
        for how, start in (("warm", "`resolve` from the 0.2 s plan"), ("cold", "`solve()` (scan, pinned, free)")):
            r = w[key][how]
            lines.append(f"| {label} | {start} | {1e3 * r['median_s']:.1f} ms | {r['iterations']} | {r['status']} | "
                         f"{r['v_tcp']:.10f} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
