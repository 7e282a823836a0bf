"""The co-design optimum against a dense grid of fixed designs, at full size (docs/design.md).

    .venv/bin/python -m benchmarks.studies.design_grid [--experiment design] [--k 7] [--j 3] [--workers 2] \
        --out build/design-grid

Every cell (K_1, K_2, J_s,1, J_s,2 on log grids over the [design] bounds) is the motion-only optimum of a
plain system with those numbers (``bistiff.design.grid``, one cell per task, in local processes); the
co-design optimum (``co_optimise``) must be at least the best cell. Writes grid.csv and grid.json (the best
cell, the optimum, the margin, the wall time).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np


def _cell(args):
    name, values = args
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve

    exp = shipped(name)
    r = solve(exp.problem(exp.system_with(values)), exp.method, exp.ipopt, throw=False)
    return {**values, "status": r.status, "success": r.success, "v_tcp": r.v_tcp}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--experiment", default="design")
    p.add_argument("--k", type=int, default=7, help="stiffness values per joint")
    p.add_argument("--j", type=int, default=3, help="spring inertia values per joint")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    from bistiff.design import co_optimise
    from bistiff.design.table import design_study
    from bistiff.experiments.config import shipped

    exp = shipped(a.experiment)
    space, n = design_study(exp).space, exp.chain.n
    if space.stiffness is None or space.spring_inertia is None:
        raise SystemExit(f"{a.experiment}: its [design] table must bound both stiffness and spring_inertia")
    ks = np.geomspace(*space.stiffness, a.k)
    js = np.geomspace(*space.spring_inertia, a.j)
    cells = [(a.experiment, {"stiffness": [float(x) for x in K], "spring_inertia": [float(x) for x in J]})
             for K in itertools.product(ks, repeat=n) for J in itertools.product(js, repeat=n)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(_cell, cells, chunksize=4))
    grid_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    opt = co_optimise(exp)
    opt_s = time.perf_counter() - t0
    a.out.mkdir(parents=True, exist_ok=True)
    with (a.out / "grid.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*(f"K{i + 1}" for i in range(n)), *(f"Js{i + 1}" for i in range(n)), "status", "v_tcp"])
        for r in rows:
            w.writerow([*r["stiffness"], *r["spring_inertia"], r["status"], r["v_tcp"]])
    best = max((r for r in rows if r["success"]), key=lambda r: r["v_tcp"])
    out = {"cells": len(rows), "converged": sum(r["success"] for r in rows), "grid_seconds": grid_s,
           "best_cell": best, "optimum": {**opt.design, "v_tcp": opt.result.v_tcp, "status": opt.result.status,
                                          "replay_v_tcp": opt.replay_v_tcp, "seconds": opt_s},
           "margin": opt.result.v_tcp - best["v_tcp"]}
    (a.out / "grid.json").write_text(json.dumps(out, indent=2))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
