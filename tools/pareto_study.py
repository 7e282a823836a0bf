"""Issue 32's primal-dual warm start on the design study's Pareto fronts: each front's next point from its
neighbour's primal solution (``bistiff.design.studies._pareto``, as the design study runs it: ``solve(...,
initial_guess=prev)``, pinned durations then trust-region windows) and from its primal-dual solution
(``bistiff.ocp.warm.from_neighbour``: one warm Ipopt call).

    python tools/pareto_study.py --out build/pareto

The shipped design experiment's co-design optimum, then every front both ways, one after the other in one
process (the same bounds, the same cold fallback where the warm start fails). Writes ``pareto.json``;
docs/benchmarks.md's table is ``tools/docs_numbers.py``'s ``pareto.table``.
"""

from __future__ import annotations

import sys
import time
import tomllib
from unittest import mock


def study() -> dict:
    from bistiff.design import studies as S
    from bistiff.experiments.config import parse, shipped_files
    from bistiff.ocp import solve
    from bistiff.ocp.attempt import ACCEPTABLE
    from bistiff.ocp.warm import from_neighbour

    data = tomllib.loads(shipped_files()["design"].read_text())
    exp = parse(data)
    t = time.perf_counter()
    optimum = S.run_case(S.DesignCase(data, "optimum"))
    print(f"the co-design optimum: {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    start = {k: optimum[k] for k in ("stiffness", "spring_inertia") if optimum.get(k) is not None}
    points = S.design_study(exp).pareto_points
    fronts = [f for f in S.FRONTS if f != "stiffness" or S.design_study(exp).space.stiffness is not None]

    def primal_dual(problem, method, options, initial_guess=None, throw=False):
        # the warm start only: a cold solve (no initial guess) stays the design study's own
        if initial_guess is None:
            return solve(problem, method, options, throw=throw)
        return from_neighbour(problem, initial_guess, method, options)

    out: dict = {"fronts": {}}
    for front in fronts:
        bounds = S.front_bounds(exp, front, optimum, points)
        row = {}
        for way in ("primal", "primal_dual"):
            t = time.perf_counter()
            if way == "primal":
                r = S._pareto(exp, front, bounds, start)
            else:
                with mock.patch.object(S, "solve", primal_dual):
                    r = S._pareto(exp, front, bounds, start)
            row[way] = {"wall_s": time.perf_counter() - t,
                        "v_tcp": [p["v_tcp"] if p["ipopt_status"] in ACCEPTABLE else None for p in r["points"]],
                        "starts": [p["start"] for p in r["points"]]}
            print(f"{front}, {way}: {row[way]['wall_s']:.1f} s", file=sys.stderr, flush=True)
        out["fronts"][front] = row
    return out


def table(d: dict) -> list[str]:
    """docs/benchmarks.md's table of a pareto.json."""
    lines = ["| front | points | wall, primal start | wall, primal-dual start | cold fallbacks (primal / primal-dual) "
             "| points moved (> 1e-8) | largest change |", "|---|---|---|---|---|---|---|"]
    for front, row in d["fronts"].items():
        a, b = row["primal"], row["primal_dual"]
        changes = [(y - x) / x for x, y in zip(a["v_tcp"], b["v_tcp"], strict=True) if x is not None and y is not None]
        big = max(changes, key=abs) if changes else None
        cold = f"{a['starts'].count('cold') - 1} / {b['starts'].count('cold') - 1}"  # the first point is always cold
        lines.append(f"| {front} | {len(a['v_tcp'])} | {a['wall_s']:.1f} s | {b['wall_s']:.1f} s | {cold} | "
                     f"{sum(abs(c) > 1e-8 for c in changes)} | {'' if big is None else f'{big:.1e}'} |")
    return lines


if __name__ == "__main__":
    import measured

    sys.exit(measured.main(__doc__, "build/pareto", "pareto.json", study))
