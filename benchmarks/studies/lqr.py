"""docs/control.md's "Measured" table: Simulation 1's plan under each controller, unperturbed and perturbed.

    .venv/bin/python -m benchmarks.studies.lqr --out build/lqr

Solves the shipped ``sim1`` (40 + 20 intervals), builds the hybrid LQR with the shipped robustness study's
weights, and runs the open loop and the LQR, each with time- and state-triggered clutches, on the planned
robot and on one perturbed robot (link masses +10 %, a 10 ms motor lag from rest, the switch 5 ms late);
on the perturbed robot the controllers know its motor lag (the model the plant has: the LQR designed on the
lagged motor, the state trigger's guard the lagged motion's deflection, as the robustness study does);
writes ``lqr.json`` with the provenance, for ``tools/docs/numbers.py`` (``control.lqr``).

With ``--samples N`` (default 48; 0: none) also ``versus``: the shipped robustness study on N samples (seed
``--seed``, default 7) with the open loop and both LQRs on ideal clutches, against each sample's bound, as
shipped and in variants that say why each controller lands where it does: without the clutch jitter, without
the motor lag, and with every input correcting (``lqr_hold_bounds = false``) (``control.lqr_versus``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from bistiff.control.closed_loop import Trigger

PERTURBATION = {"mass": 0.1, "motor_lag": 0.01, "clutch_jitter": 0.005}
VARIANTS: dict[str, dict[str, Any]] = {"shipped": {}, "no_jitter": {"clutch_jitter": 0.0},
                                       "no_lag": {"motor_lag": 0.0}, "every_input": {"lqr_hold_bounds": False}}
VARIANT_NAMES = {"shipped": "shipped", "no_jitter": "without the clutch jitter", "no_lag": "without the motor lag",
                 "every_input": "every input correcting (`lqr_hold_bounds = false`)"}
STUDIED = ("open_loop", "lqr_time", "lqr_state")
CONTROLLERS: tuple[tuple[str, bool, Trigger], ...] = (
    ("open loop, time-triggered", False, "time"), ("LQR, time-triggered", True, "time"),
               ("open loop, state-triggered", False, "state"), ("LQR, state-triggered", True, "state"))


def rows() -> dict:
    import bistiff as b
    from bistiff.control.closed_loop import Loop, run
    from bistiff.control.lqr import hybrid_lqr, plan_reference
    from bistiff.control.plant_loop import Disturbance
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve
    from bistiff.robustness.spec import Sample, plant_of, robustness_spec

    exp = shipped("sim1")
    system = exp.bsa_system()
    plan = solve(exp.problem(system), exp.method, exp.ipopt)
    ref = plan_reference(system, plan)
    weights = robustness_spec(shipped("robustness")).weights()
    lqr = hybrid_lqr(system, ref, weights)
    lag = PERTURBATION["motor_lag"]
    lagged_ref = plan_reference(system, plan, motor_lag=lag)  # the motion the lagged plant makes under the plan
    lagged = hybrid_lqr(system.with_motor_lag(lag), lagged_ref, weights)
    zero = dict.fromkeys(("inertia", "com", "stiffness", "spring_inertia", "torque_max"), (0.0,) * system.n)
    sample = Sample(0, {**zero, "mass": (PERTURBATION["mass"],) * system.n}, (0.0,) * system.nx, ())
    plant = plant_of(exp.chain, system.params, sample)
    assert isinstance(plant, b.BsaSystem)
    disturbed = Disturbance(motor_lag=PERTURBATION["motor_lag"], clutch_jitter=(PERTURBATION["clutch_jitter"],))
    out: list[dict[str, Any]] = [{"controller": "plan", "v_tcp": plan.v_tcp, "v_tcp_perturbed": None}]
    for name, feedback, trigger in CONTROLLERS:
        v = run(system, plan, ref, lqr if feedback else None, trigger=trigger).final("v_tcp")
        vp = run(system, plan, lagged_ref, lagged if feedback else None, trigger=trigger,
                 loop=Loop(disturbance=disturbed, plant=plant)).final("v_tcp")
        out.append({"controller": name, "v_tcp": v, "v_tcp_perturbed": vp})
        print(f"{name}: {v:.6f} / {vp:.4f} m/s", file=sys.stderr, flush=True)
    worst = max(abs(r["v_tcp"] - plan.v_tcp) / plan.v_tcp for r in out)
    return {"rows": out, "perturbation": PERTURBATION, "unperturbed_max_rel_diff": worst}


def versus(samples: int = 48, seed: int = 7, out: Path | None = None) -> dict:
    """The shipped study's open loop and LQRs against each sample's bound, per variant (module docstring)."""
    import tempfile
    import tomllib

    from bistiff.experiments.config import shipped_files
    from bistiff.robustness.run import robustness

    base = tomllib.loads(shipped_files()["robustness"].read_text())
    base.pop("simulate", None)  # ideal clutches: the bound is theirs
    table = {k: v for k, v in base["robustness"].items() if k != "torque_max"}
    result: dict[str, Any] = {"samples": samples, "seed": seed}
    with tempfile.TemporaryDirectory() as tmp:
        for name, change in VARIANTS.items():
            data = {**base, "robustness": {**table, "samples": samples, "seed": seed, "controllers": list(STUDIED),
                                           "one_factor": False, **change}}
            s = robustness(data, Path(out or tmp) / name, progress=lambda m: print(m, file=sys.stderr, flush=True))
            result[name] = {c: {k: s["oracle"]["versus"][c][k] for k in ("ratio_p5", "ratio_p50", "ratio_mean")}
                            for c in STUDIED}
    return result


def versus_table(d: dict) -> str:
    """docs/control.md's table of the open loop and the LQRs against the bound, per variant."""
    names = {"open_loop": "open loop", "lqr_time": "LQR, time-triggered", "lqr_state": "LQR, state-triggered"}
    v = d["versus"]
    lines = [f"| study ({v['samples']} samples, seed {v['seed']}) | controller | p5 | p50 | mean |",
             "|---|---|---|---|---|"]
    for key, label in VARIANT_NAMES.items():
        for c in STUDIED:
            r = v[key][c]
            lines.append(f"| {label} | {names[c]} | {100 * r['ratio_p5']:.2f} % | {100 * r['ratio_p50']:.2f} % | "
                         f"{100 * r['ratio_mean']:.2f} % |")
    return "\n".join(lines)


def table(d: dict) -> str:
    p = d["perturbation"]
    lines = [f"| controller | unperturbed v_TCP(t_f) [m/s] | link masses +{100 * p['mass']:.0f} %, "
             f"{1e3 * p['motor_lag']:.0f} ms motor lag, the switch {1e3 * p['clutch_jitter']:.0f} ms late [m/s] |",
             "|---|---|---|"]
    for r in d["rows"]:
        vp = "" if r["v_tcp_perturbed"] is None else f"{r['v_tcp_perturbed']:.4f}"
        lines.append(f"| {r['controller']} | {r['v_tcp']:.6f} | {vp} |")
    return "\n".join(lines)  # docs_numbers says where and when it was measured


def main(argv: list[str] | None = None) -> int:
    """The study from the command line (``--out DIR``)."""
    from benchmarks.studies import measured

    def compute(samples: int, seed: int) -> dict:
        out = rows()
        if samples > 0:
            out["versus"] = versus(samples, seed)
        return out

    return measured.main(__doc__, "build/lqr", "lqr.json", compute, options={"samples": 48, "seed": 7}, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
