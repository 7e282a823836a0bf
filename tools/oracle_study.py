"""Issue 32 on the robustness bound: each sample's re-plan on its plant built as a robot of its own (a new NLP
per sample, as before it), on one shared NLP with the errors as parameters
(``bistiff.robustness.bound``, what ``bistiff robustness`` does now), and from the plan's primal-dual solution
(``bistiff.ocp.warm.resolve`` on the plant's own NLP: one warm Ipopt call, durations free).

    python tools/oracle_study.py --out build/oracle [--samples 48] [--seed 7]

The shipped robustness study's samples (its plant errors, initial offsets and motor lag). Per sample: the
plant's NLP build (transcription and Ipopt solvers) and its re-plan from the plan's primal start
(``solve(..., initial_guess=plan)``, pinned durations then trust-region windows), the shared NLP's re-plan (its
one build in the first sample's wall), the primal-dual re-plan; each wall, Ipopt iterations and bound speed.
Writes ``oracle.json``; docs/benchmarks.md's table is ``tools/docs_numbers.py``'s ``oracle.table``.
"""

from __future__ import annotations

import statistics
import sys
import time
import tomllib

import numpy as np


def _problem(exp, plan, plant, s, spec):
    """The bound's problem and the plan it starts from, as ``bistiff.robustness.run._oracle`` makes them."""
    x0 = plan.x0 + np.asarray(s.x0_offset, float)
    if spec.motor_lag > 0 and spec.motor_start == "rest":
        plant = plant.with_motor_lag(spec.motor_lag)
        x0, plan = plant.with_motor_velocity(x0, np.zeros(plant.nu)), plan.with_motor_velocity(plant)
    return exp.problem(plant, x0=x0), plan


def study(samples: int, seed: int) -> dict:
    from bistiff.experiments.config import shipped_files
    from bistiff.ocp import solve
    from bistiff.ocp.attempt import nlp_solver, transcription
    from bistiff.ocp.warm import resolve, warm_options
    from bistiff.robustness.bound import oracle
    from bistiff.robustness.run import _planned
    from bistiff.robustness.spec import draw, plant_of, robustness_spec

    base = tomllib.loads(shipped_files()["robustness"].read_text())
    data = {**base, "robustness": {**base["robustness"], "samples": samples, "seed": seed}}
    exp, system, plan, ref, _ = _planned(data)
    spec = robustness_spec(exp)
    rows = []
    for k, s in enumerate(draw(spec, system, len(ref.switches))):
        plant = plant_of(exp.chain, exp.actuator, s)
        t = time.perf_counter()
        shared = oracle(exp, plan, plant, s, spec)
        ts = time.perf_counter() - t
        pr, start = _problem(exp, plan, plant, s, spec)
        t = time.perf_counter()
        tr = transcription(pr, exp.method)
        nlp_solver(tr, exp.ipopt), nlp_solver(tr, warm_options(exp.ipopt))
        build = time.perf_counter() - t
        t = time.perf_counter()
        a = solve(pr, exp.method, exp.ipopt, initial_guess=start, throw=False)
        ta = time.perf_counter() - t
        t = time.perf_counter()
        b = resolve(pr, start, exp.method, exp.ipopt)
        tb = time.perf_counter() - t
        rows.append({"sample": k, "build_s": build,
                     "built": {"wall_s": build + ta, "iterations": a.iterations, "status": a.status,
                               "v_tcp": a.v_tcp if a.success else None},
                     "shared": {"wall_s": ts, "status": shared["ipopt_status"], "v_tcp": shared["v_tcp"]},
                     "primal_dual": {"wall_s": build + tb, "iterations": b.iterations, "status": b.status,
                                     "v_tcp": b.v_tcp if b.success else None}})
        print(f"sample {k + 1}/{samples}: shared {ts:.2f} s; built {build:.2f} + {ta:.2f} s ({a.iterations}), "
              f"primal-dual {tb:.2f} s ({b.iterations})", file=sys.stderr, flush=True)
    return {"samples": samples, "seed": seed, "rows": rows, "summary": summary(rows)}


def summary(rows: list[dict]) -> dict:
    out: dict = {"build_s_total": sum(r["build_s"] for r in rows)}
    for start in ("built", "shared", "primal_dual"):
        out[start] = {"wall_s_total": sum(r[start]["wall_s"] for r in rows),
                      "wall_s_median": statistics.median(r[start]["wall_s"] for r in rows),
                      "failed": sum(r[start]["v_tcp"] is None for r in rows)}
        if "iterations" in rows[0][start]:
            out[start]["iterations_median"] = statistics.median(r[start]["iterations"] for r in rows)
        both = [(r["built"]["v_tcp"], r[start]["v_tcp"]) for r in rows
                if r["built"]["v_tcp"] is not None and r[start]["v_tcp"] is not None]
        changes = [(b - a) / a for a, b in both]
        out[start]["largest_change"] = max(changes, key=abs) if changes else None
        out[start]["moved"] = sum(abs(c) > 1e-8 for c in changes)  # another optimum than the built plant's
    return out


def table(d: dict) -> list[str]:
    """docs/benchmarks.md's table of an oracle.json."""
    s = d["summary"]
    lines = [f"| the bound's re-plans ({d['samples']} samples, seed {d['seed']}) | wall, all samples | median a "
             "sample | median Ipopt iterations | failed | speeds moved (> 1e-8) | largest change |",
             "|---|---|---|---|---|---|---|"]
    for key, label in (("built", "each plant its own NLP, primal start (as before the shared NLP)"),
                       ("shared", "one NLP, the errors its parameters (`bistiff.robustness.bound`)"),
                       ("primal_dual", "each plant its own NLP, primal-dual start (`resolve` from the plan)")):
        r = s[key]
        change = "" if key == "built" or r["largest_change"] is None else f"{r['largest_change']:.1e}"
        lines.append(f"| {label} | {r['wall_s_total']:.1f} s | {1e3 * r['wall_s_median']:.0f} ms | "
                     f"{r.get('iterations_median', '')} | {r['failed']} | {'' if key == 'built' else r['moved']} | "
                     f"{change} |")
    lines.append(f"| of which the plants' NLP builds | {s['build_s_total']:.1f} s | | | | | |")
    return lines


if __name__ == "__main__":
    import measured

    sys.exit(measured.main(__doc__, "build/oracle", "oracle.json", study, {"samples": 48, "seed": 7}))
