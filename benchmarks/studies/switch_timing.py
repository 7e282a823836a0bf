"""docs/control.md's switch-timing curves: what a switch off the MPC's own instant costs, sample by sample.

    .venv/bin/python -m benchmarks.studies.switch_timing --out build/switch [--study build/mpc/shipped] [--worst 4]

On the shipped robustness experiment's samples (48, seed 7: ``benchmarks/studies/mpc.py``'s), for the nominal plant
and the samples where the study's MPC kept the least of its bound (``--study``'s samples.csv), the MPC runs with
no jitter and its switch moved by a fixed offset (earlier: commanded that much early, ``lead``; later: a clutch
latency of that much), every other error of the sample as drawn. Each speed is divided by the sample's bound
(``bistiff.robustness.bound.oracle``: the plan re-optimised on the sample's plant). Then the same samples as
drawn (their jitter, the lead of the study) under the study's MPC and under an MPC whose model knows the
sample's joint stiffnesses (planned and re-planning on it; every other error still unknown): what knowing the
one parameter the switch's timing depends on most would buy. And how far the bound's switch moves (its first
stage's duration) with each error alone at -10 % and +10 % (``switch.sensitivity``). Writes ``OUT/switch.json`` for
``tools/docs/numbers.py`` (``switch.curves``, ``switch.known``, ``switch.sensitivity``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OFFSETS = (-0.005, -0.0025, -0.001, 0.0, 0.001, 0.0025, 0.005)  # s: the switch's offset from the MPC's instant


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "switch")
    ap.add_argument("--study", type=Path, default=ROOT / "build" / "mpc" / "shipped")
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--worst", type=int, default=4)
    args = ap.parse_args(argv)
    from bistiff.engine.provenance import provenance

    with (args.study / "robustness" / "samples.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    bound = {r["sample"]: float(r["v_tcp"]) for r in rows if r["controller"] == "oracle" and r["v_tcp"]}
    kept = sorted((float(r["v_tcp"]) / bound[r["sample"]], int(r["sample"])) for r in rows
                  if r["controller"] == "mpc" and r["v_tcp"] and r["sample"] in bound)
    chosen = [i for _, i in kept[:args.worst]]
    out = {"offsets_ms": [1e3 * e for e in OFFSETS], "samples": args.samples, "seed": args.seed,
           "curves": curves(chosen, args.samples, args.seed), "known": known(chosen, args.samples, args.seed),
           "sensitivity": sensitivity(),
           "study": str(args.study.relative_to(ROOT))
           if args.study.is_relative_to(ROOT) else str(args.study), "provenance": provenance(0.0)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "switch.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


def _study(samples: int, seed: int):
    """(exp, system, problem, plan, ref, spec, the drawn samples) of the shipped robustness experiment."""
    from bistiff.control.lqr import plan_reference
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve
    from bistiff.robustness.spec import draw, robustness_spec

    exp = shipped("robustness")
    system = exp.bsa_system()
    problem = exp.problem(system)
    plan = solve(problem, exp.method, exp.ipopt)
    ref = plan_reference(system, plan)
    spec = robustness_spec(exp).with_(samples=samples, seed=seed)
    return exp, system, problem, plan, ref, spec, draw(spec, system, len(ref.switches))


def curves(chosen: list[int], samples: int, seed: int) -> list[dict]:
    """Per plant (the nominal, then each chosen sample): its jitter as drawn and v / bound at every offset."""
    from bistiff.control.closed_loop import Loop
    from bistiff.control.mpc import run_mpc
    from bistiff.control.plant_loop import Disturbance
    from bistiff.control.replan import Replanner
    from bistiff.robustness.bound import oracle as _oracle
    from bistiff.robustness.spec import RELATIVE, Sample, plant_of

    exp, system, problem, plan, ref, spec, drawn = _study(samples, seed)
    nominal = Sample(-1, {k: (0.0,) * system.n for k in RELATIVE}, (0.0,) * system.nx, (0.0,) * len(ref.switches))
    out = []
    for s in [nominal, *(drawn[i] for i in chosen)]:
        plant = plant_of(exp.chain, exp.actuator, s)
        best = _oracle(exp, plan, plant, s, spec)["v_tcp"]
        ratios = []
        for e in OFFSETS:
            d = Disturbance(x0_offset=s.x0_offset, motor_lag=spec.motor_lag, motor_start=spec.motor_start,
                            clutch_latency=max(e, 0.0))
            tr = run_mpc(Replanner(problem, exp.method, exp.ipopt, spec.mpc()), plan, ref,
                         Loop(disturbance=d, plant=plant, lead=max(-e, 0.0)))
            ratios.append(tr.final("v_tcp") / best)
        print(f"sample {s.index}: " + " ".join(f"{1e3 * e:+.1f} ms {r:.4f}" for e, r in zip(OFFSETS, ratios,
                                                                                             strict=True)),
              file=sys.stderr, flush=True)
        out.append({"sample": s.index, "jitter_ms": [1e3 * j for j in s.clutch_jitter], "ratio": ratios})
    return out


def known(chosen: list[int], samples: int, seed: int) -> list[dict]:
    """Per chosen sample as drawn: v / bound of the study's MPC and of one whose model has its joint stiffnesses."""
    from dataclasses import replace

    from bistiff.control.closed_loop import Loop
    from bistiff.control.lqr import plan_reference
    from bistiff.control.mpc import run_mpc
    from bistiff.control.replan import Replanner
    from bistiff.ocp import solve
    from bistiff.robustness.bound import oracle as _oracle
    from bistiff.robustness.planned import disturbance_of
    from bistiff.robustness.spec import RELATIVE, plant_of

    exp, system, problem, plan, ref, spec, drawn = _study(samples, seed)
    out = []
    for i in chosen:
        s = drawn[i]
        plant = plant_of(exp.chain, exp.actuator, s)
        best = _oracle(exp, plan, plant, s, spec)["v_tcp"]
        stiff = replace(s, relative={k: s.relative[k] if k == "stiffness" else (0.0,) * system.n for k in RELATIVE})
        model = plant_of(exp.chain, exp.actuator, stiff)
        model_problem = exp.problem(model)
        model_plan = solve(model_problem, exp.method, exp.ipopt, initial_guess=plan)
        row = {"sample": i, "stiffness": list(s.relative["stiffness"]), "jitter_ms": [1e3 * j for j in s.clutch_jitter]}
        for key, (m, pr, pl) in {"nominal_model": (system, problem, plan),
                                 "known_stiffness": (model, model_problem, model_plan)}.items():
            tr = run_mpc(Replanner(pr, exp.method, exp.ipopt, spec.mpc()), pl, plan_reference(m, pl),
                         Loop(disturbance=disturbance_of(spec, s), plant=plant, lead=spec.lead()))
            row[key] = tr.final("v_tcp") / best
        print(f"sample {i}: {row}", file=sys.stderr, flush=True)
        out.append(row)
    return out


def sensitivity(size: float = 0.1) -> list[dict]:
    """The bound's first switch instant with each relative error alone at -size and +size, in ms
    from the nominal bound's, and the bound's speed; the nominal plant otherwise, its motor lag from rest."""
    from bistiff.robustness.bound import oracle as _oracle
    from bistiff.robustness.spec import RELATIVE, Sample, plant_of

    exp, system, problem, plan, ref, spec, _ = _study(1, 0)
    zero = {k: (0.0,) * system.n for k in RELATIVE}
    n_sw = len(ref.switches)

    def bound(rel: dict) -> tuple[float, float]:
        s = Sample(0, rel, (0.0,) * system.nx, (0.0,) * n_sw)
        r = _oracle(exp, plan, plant_of(exp.chain, exp.actuator, s), s, spec)
        return r["switched_at"], r["v_tcp"]

    t0, _ = bound(zero)
    out = []
    for k in RELATIVE:
        for j in range(system.n):
            row: dict = {"error": k, "joint": j + 1}
            for e in (-size, size):
                t, v = bound({**zero, k: tuple(e if i == j else 0.0 for i in range(system.n))})
                row[f"{e:+g}"] = {"dT1_ms": 1e3 * (t - t0), "v_tcp": v}
            out.append(row)
            print(f"{k}{j + 1}: {row}", file=sys.stderr, flush=True)
    return out


def sensitivity_table(d: dict) -> list[str]:
    """How far the bound's switch moves with each error alone."""
    keys = [k for k in d["sensitivity"][0] if k not in ("error", "joint")]
    lines = ["| error (link / joint) | " + " | ".join(f"switch moves at {100 * float(k):+.0f} %" for k in keys)
             + " |", "|---|" + "---|" * len(keys)]
    for r in d["sensitivity"]:
        lines.append(f"| {r['error'].replace('_', ' ')} {r['joint']} | "
                     + " | ".join(f"{r[k]['dT1_ms']:+.2f} ms" for k in keys) + " |")
    return lines


def known_table(d: dict) -> list[str]:
    """The study's MPC and the MPC that knows the sample's stiffnesses, against the sample's bound."""
    lines = ["| sample | its stiffness errors | its jitter | MPC (nominal model) | MPC knowing the stiffnesses |",
             "|---|---|---|---|---|"]
    for r in d["known"]:
        lines.append(f"| {r['sample']} | " + ", ".join(f"{100 * e:+.1f} %" for e in r["stiffness"]) + " | "
                     + ", ".join(f"{j:+.1f} ms" for j in r["jitter_ms"])
                     + f" | {100 * r['nominal_model']:.1f} % | {100 * r['known_stiffness']:.1f} % |")
    return lines


def table(d: dict) -> list[str]:
    """v / bound per plant and switch offset (ms; negative: earlier than the MPC's instant), its best offset."""
    offs = d["offsets_ms"]
    lines = ["| plant | its jitter | " + " | ".join(f"{o:+g} ms" for o in offs) + " | best offset |",
             "|---|---|" + "---|" * len(offs) + "---|"]
    for c in d["curves"]:
        name = "nominal" if c["sample"] < 0 else f"sample {c['sample']}"
        jitter = "" if c["sample"] < 0 else ", ".join(f"{j:+.1f} ms" for j in c["jitter_ms"])
        best = offs[max(range(len(offs)), key=lambda i: c["ratio"][i])]
        lines.append(f"| {name} | {jitter} | " + " | ".join(f"{100 * r:.1f} %" for r in c["ratio"])
                     + f" | {best:+g} ms |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
