"""docs/control.md's MPC measurements: the shipped robustness study with the MPC, and variants that say why.

    .venv/bin/python -m benchmarks.studies.mpc --out build/mpc [--samples 48] [--seed 7]

Runs ``bistiff robustness`` (the library call, two local processes) on

- ``shipped``: the shipped `robustness` experiment as it is (every controller, the MPC among them, ideal and
  friction clutches, the re-planned bound, the one-factor sweeps);
- ``no_lag``: the same without the 10 ms motor lag (the model errors alone), no one-factor sweeps;
- ``state``: the MPC alone with its clutch switch by the state trigger (``mpc_switch = "state"``), no sweeps;
- ``realtime``: the MPC alone, each plan applied only after its measured solve time (``--realtime``), no sweeps;
  ``realtime_cost`` in mpc.json is its loss of speed against the shipped study's MPC on the same samples;
- ``hold_ramps`` (only with ``--only``): the MPC alone, no re-plan while a switch's clutch ramps are under way
  (``hold_ramps_change``: the largest change of a sample's speed on friction clutches against ``shipped``);
- ``samples200`` (only with ``--only``): the MPC alone on 200 samples, no sweeps: issue 33's 200-sample time;
- ``ipopt``: the MPC alone stepped by Ipopt (``mpc_solver = "ipopt"``; the shipped default is a real-time
  iteration of ``bistiff.nlp.sqp``), no sweeps; ``ipopt_change``: the largest change of a sample's MPC speed
  against ``shipped`` (ideal, friction);
- ``sqp``: the MPC alone with SQP steps to convergence (``mpc_solver = "sqp"``), ``sqp_change`` likewise;
- ``estimate``: the MPC alone (on the collocation) re-planning on the uncertain model with its errors estimated on line
  (``mpc_estimate = true``, ``bistiff.control.estimate``); ``samples200_estimate`` (only with ``--only``) on 200;
  ``estimate_compiled``: the same with its KKT functions and predictions compiled (``estimate_compiled_change``
  against ``estimate``); ``estimate_torque``: the estimate also reading a spring-torque sensor with 0.5 Nm of
  noise (``mpc_torque_noise``), ``samples200_torque`` (only with ``--only``) on 200; ``estimate_torque_01``,
  ``estimate_torque_2``, ``estimate_torque_5``: the same with 0.1, 2 and 5 Nm (what the sensor's quality buys);
- ``no_jitter``, ``no_jitter_no_lag``: the open loop and the MPC without the clutch jitter (and without the
  motor lag): what the timing errors cost against the bound (which has none);
- ``no_lead``: the time-triggered controllers (open loop, time-triggered LQR, MPC) commanding each switch at the
  plan's instant (``switch_lead = 0``; the shipped "auto" leads by the middle of the clutch's lateness range);
- ``alone``: the MPC alone on the collocation's real-time iterations (the shipped default until issue 52), no
  sweeps; ``compiled``: the same with its KKT
  functions compiled to machine code (``mpc_compiled = true``; ``compiled_change``: the largest change of a
  sample's speed against ``alone``, zero when the compiled code computes what the VM does); run one after the
  other, their step times compare;
- ``samples200`` is Ipopt's (a record), ``samples200_sqp`` (only with ``--only``) the same with
  ``mpc_solver = "sqp"``, ``samples200_rti`` with the default;
- ``shooting``: the MPC alone stepped by the real-time iteration on multiple shooting (``mpc_solver = "shooting"``,
  compiled: ``bistiff.ocp.rti``); ``shooting_1ms`` the same re-planning every 1 ms; ``shooting_realtime`` with
  ``--realtime`` (``shooting_realtime_cost``: its loss against ``shooting``); ``rti_1ms`` the collocation's
  iterations every 1 ms (``rti_1ms_change`` against ``shooting_1ms``, ``shooting_1ms_change`` against
  ``shooting``: the largest change of a sample's speed); ``estimate_torque_shooting`` the
  estimating MPC with the 0.5 Nm torque sensor on it; ``samples200_shooting`` (only with ``--only``) on 200
  samples;

each into ``OUT/<variant>`` (a rerun resumes its cases), and writes ``OUT/mpc.json``: per variant the summary's
controllers against the bound, the MPC's steps and the wall time, for ``tools/docs/numbers.py`` (``mpc.*``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
VARIANTS: dict[str, dict[str, Any]] = {
    "shipped": {},
    "no_lag": {"motor_lag": 0.0, "one_factor": False},
    "state": {"controllers": ["mpc"], "mpc_switch": "state", "one_factor": False},
    "realtime": {"controllers": ["mpc"], "realtime": True, "one_factor": False},
    "samples200": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_solver": "ipopt"},
    "hold_ramps": {"controllers": ["mpc"], "one_factor": False, "mpc_replan_in_ramps": False},
    "ipopt": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "ipopt"},
    "samples200_sqp": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_solver": "sqp"},
    "samples200_rti": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_solver": "rti"},
    "sqp": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "sqp"},
    "estimate": {"controllers": ["mpc"], "one_factor": False, "mpc_estimate": True, "mpc_solver": "rti"},
    "no_jitter": {"controllers": ["open_loop", "mpc"], "one_factor": False, "clutch_jitter": 0.0},
    "no_jitter_no_lag": {"controllers": ["open_loop", "mpc"], "one_factor": False, "clutch_jitter": 0.0,
                         "motor_lag": 0.0},
    "samples200_estimate": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_estimate": True},
    "no_lead": {"controllers": ["open_loop", "lqr_time", "mpc"], "one_factor": False, "switch_lead": 0.0},
    "alone": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "rti"},
    "compiled": {"controllers": ["mpc"], "one_factor": False, "mpc_compiled": True, "mpc_solver": "rti"},
    "estimate_compiled": {"controllers": ["mpc"], "one_factor": False, "mpc_estimate": True, "mpc_compiled": True,
                          "mpc_solver": "rti"},
    "estimate_torque": {"controllers": ["mpc"], "one_factor": False, "mpc_estimate": True, "mpc_torque_noise": 0.5},
    **{f"estimate_torque_{tag}": {"controllers": ["mpc"], "one_factor": False, "mpc_estimate": True,
                                   "mpc_torque_noise": noise} for tag, noise in (("01", 0.1), ("2", 2.0), ("5", 5.0))},
    "samples200_torque": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_estimate": True,
                          "mpc_torque_noise": 0.5},
    "shooting": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "shooting", "mpc_compiled": True},
    "shooting_1ms": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "shooting", "mpc_compiled": True,
                     "mpc_period": 0.001},
    "shooting_realtime": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "shooting",
                          "mpc_compiled": True, "realtime": True},
    "rti_1ms": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "rti", "mpc_period": 0.001},
    "estimate_torque_shooting": {"controllers": ["mpc"], "one_factor": False, "mpc_solver": "shooting",
                                 "mpc_estimate": True, "mpc_torque_noise": 0.5},
    "samples200_shooting": {"controllers": ["mpc"], "one_factor": False, "samples": 200, "mpc_solver": "shooting",
                            "mpc_compiled": True},
}
# variant -> the study its MPC's speeds are compared with, per sample
CHANGES = {"ipopt": "shipped", "sqp": "shipped", "compiled": "alone", "estimate_compiled": "estimate",
           "rti_1ms": "shooting_1ms", "shooting_1ms": "shooting"}
COSTS = {"realtime": "shipped", "shooting_realtime": "shooting"}  # --realtime's loss against
DEFAULT = ("shipped", "no_lead", "no_lag", "state", "realtime", "ipopt", "sqp", "estimate", "no_jitter",
           "no_jitter_no_lag", "alone", "compiled", "estimate_compiled", "estimate_torque", "estimate_torque_01",
           "estimate_torque_2", "estimate_torque_5", "shooting", "shooting_1ms", "shooting_realtime",
           "estimate_torque_shooting")  # the others
# on request
NAMES = {"open_loop": "open loop", "lqr_time": "LQR, time-triggered", "lqr_state": "LQR, state-triggered",
         "mpc": "MPC"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "mpc")
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--only", default=",".join(DEFAULT))
    args = ap.parse_args(argv)
    from bistiff.engine.provenance import provenance
    from bistiff.experiments.config import shipped_files
    from bistiff.robustness.run import robustness
    from bistiff.robustness.spec import RobustnessSpec

    base = tomllib.loads(shipped_files()["robustness"].read_text())
    path = args.out / "mpc.json"
    result = json.loads(path.read_text()) if path.exists() else {}
    for name in args.only.split(","):
        data = {**base, "name": base["name"] if name == "shipped" else f"{base['name']}-{name}",
                "robustness": {**base["robustness"], "samples": args.samples, "seed": args.seed, **VARIANTS[name]}}
        t = time.perf_counter()
        s = robustness(data, args.out / name, progress=lambda m: print(m, file=sys.stderr, flush=True))
        result[name] = {"wall_s": time.perf_counter() - t, "case_seconds": s["case_seconds"],
                        "samples": data["robustness"]["samples"], "seed": args.seed, "changes": VARIANTS[name],
                        **{k: s[k] for k in ("oracle", "friction", *NAMES) if k in s},
                        "solver": data["robustness"].get("mpc_solver", RobustnessSpec().mpc_solver),
                        "commit": _short(provenance(0.0)["git_revision"]),  # each variant its own (tables)
                        "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default")}
        for v, against in COSTS.items():  # the same samples (seed), the MPC with and without --realtime
            if v in result and against in result:
                rt, sh = result[v]["mpc"], result[against]["mpc"]
                result[f"{v}_cost"] = {k: 1.0 - rt[k] / sh[k] for k in ("v_tcp_mean", "v_tcp_p5", "v_tcp_p50")}
        on_disk = {v for v in result if (args.out / v / "robustness" / "samples.csv").is_file()}
        if {"hold_ramps", "shipped"} <= on_disk:  # sample by sample, on friction clutches
            result["hold_ramps_change"] = _largest_change(args.out / "shipped", args.out / "hold_ramps", "mpc_friction")
        for v, against in CHANGES.items():  # another solver's MPC against the shipped one's, sample by sample
            if {v, against} <= on_disk:
                result[f"{v}_change"] = {c: _largest_change(args.out / against, args.out / v, c)
                                         for c in ("mpc", "mpc_friction")}
        result["provenance"] = provenance(0.0)
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1) + "\n")
    return 0


def _largest_change(a: Path, b: Path, controller: str) -> float:
    """The largest relative difference of a controller's speed between two studies' samples.csv, per sample."""
    import csv

    def speeds(d: Path) -> dict:
        with (d / "robustness" / "samples.csv").open() as fh:
            return {r["sample"]: float(r["v_tcp"]) for r in csv.DictReader(fh) if r["controller"] == controller}

    x, y = speeds(a), speeds(b)
    return max(abs(y[k] - x[k]) / abs(x[k]) for k in x.keys() & y.keys())


def _short(rev: str) -> str:
    return rev[:7] + ("+dirty" if rev.endswith("+dirty") else "")


def versus_table(d: dict) -> list[str]:
    """Each controller against its sample's bound, per variant (ideal clutches; friction clutches)."""
    lines = ["| study | controller | p5 | p50 | mean | p5 on friction clutches | mean on friction clutches | git |",
             "|---|---|---|---|---|---|---|---|"]
    labels = {"shipped": "shipped", "no_lag": "without the motor lag", "state": "MPC, state-triggered switch",
              "realtime": "MPC, `--realtime`", "samples200": "MPC, 200 samples, Ipopt steps",
              "samples200_sqp": "MPC, 200 samples, SQP steps",
              "samples200_rti": "MPC, 200 samples, real-time iterations",
              "sqp": "MPC, SQP steps to convergence", "estimate": "MPC estimating the model errors",
              "samples200_estimate": "MPC estimating the model errors, 200 samples",
              "no_jitter": "without the clutch jitter", "no_jitter_no_lag": "without the jitter and the motor lag",
              "hold_ramps": "MPC, no re-plan during the ramps", "ipopt": "MPC, Ipopt steps",
              "no_lead": "switches commanded at the plan's instant (no lead)", "alone": "MPC alone",
              "compiled": "MPC alone, KKT functions compiled",
              "shooting": "MPC alone, multiple-shooting real-time iterations",
              "shooting_1ms": "MPC alone, multiple-shooting real-time iterations every 1 ms",
              "shooting_realtime": "MPC alone, multiple-shooting real-time iterations, `--realtime`",
              "rti_1ms": "MPC alone, the collocation's real-time iterations every 1 ms",
              "samples200_shooting": "MPC alone, multiple-shooting real-time iterations, 200 samples",
              "estimate_torque_shooting": "MPC estimating the model errors with a spring-torque sensor, 0.5 Nm, "
                                          "multiple-shooting real-time iterations",
              "estimate_compiled": "MPC estimating the model errors, compiled",
              "estimate_torque": "MPC estimating the model errors with a spring-torque sensor, 0.5 Nm",
              "samples200_torque": "MPC estimating the model errors with a spring-torque sensor, 200 samples",
              **{f"estimate_torque_{tag}": f"MPC estimating the model errors with a spring-torque sensor, {n} Nm"
                 for tag, n in (("01", "0.1"), ("2", "2"), ("5", "5"))}}
    for v, label in labels.items():
        if v not in d:
            continue
        ideal, fr = d[v]["oracle"]["versus"], d[v].get("friction", {}).get("versus", {})
        for c, name in NAMES.items():
            if c in ideal:
                f = fr.get(c)
                lines.append(f"| {label} | {name} | {100 * ideal[c]['ratio_p5']:.1f} % | "
                             f"{100 * ideal[c]['ratio_p50']:.1f} % | {100 * ideal[c]['ratio_mean']:.1f} % | "
                             + (f"{100 * f['ratio_p5']:.1f} % | {100 * f['ratio_mean']:.1f} % |" if f else "| |")
                             + f" {d[v].get('commit', '')} |")
    return lines


def steps_table(d: dict) -> list[str]:
    """The MPC's steps per variant: re-plans, solve time per step, iterations, failures; the study's time."""
    lines = ["| study | solver | clutches | re-plans | solve per step: median | p99 | max | iterations: median / max "
             "| failed | made by Ipopt | study wall (CPU of its cases) | git |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in VARIANTS:
        if v not in d:
            continue
        for where, st in (("ideal", d[v].get("mpc")), ("friction", d[v].get("friction", {}).get("mpc"))):
            if not st or not st.get("steps"):
                continue
            ms, it = st["step_solve_ms"], st["step_iterations"]
            solver = d[v].get("solver", "ipopt")  # recorded since the SQP came; Ipopt was the only one before
            # the steps whose plan is Ipopt's (an SQP's fallback, or every step of an Ipopt-stepped MPC); not
            # recorded before 52858b7
            by = st.get("step_solvers")
            ipopt = "" if by is None else str(by.get("ipopt", 0))
            lines.append(f"| {v} ({d[v]['samples']} samples) | {solver} | {where} | {st['steps']} | "
                         f"{ms['median']:.1f} ms | {ms['p99']:.1f} ms | {ms['max']:.1f} ms | "
                         f"{it['median']:g} / {it['max']} | "
                         f"{st['step_failures']} | {ipopt} | {d[v]['wall_s']:.0f} s ({d[v]['case_seconds']:.0f} s) | "
                         f"{d[v].get('commit', '')} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
