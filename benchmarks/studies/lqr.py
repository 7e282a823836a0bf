"""docs/control.md's "Measured" table: Simulation 1's plan under each controller, unperturbed and perturbed.

    .venv/bin/python -m benchmarks.studies.lqr --out build/lqr

Solves the shipped ``sim1`` (40 + 20 intervals), builds the hybrid LQR with the shipped robustness study's
weights, and runs the open loop and the LQR, each with time- and state-triggered clutches, on the planned
robot and on one perturbed robot (link masses +10 %, a 10 ms motor lag from rest, the switch 5 ms late);
writes ``lqr.json`` with the provenance, for ``tools/docs/numbers.py`` (``control.lqr``).
"""

from __future__ import annotations

import sys
from typing import Any

from bistiff.control.closed_loop import Trigger

PERTURBATION = {"mass": 0.1, "motor_lag": 0.01, "clutch_jitter": 0.005}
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
    lqr = hybrid_lqr(system, ref, robustness_spec(shipped("robustness")).weights())
    zero = dict.fromkeys(("inertia", "com", "stiffness", "spring_inertia", "torque_max"), (0.0,) * system.n)
    sample = Sample(0, {**zero, "mass": (PERTURBATION["mass"],) * system.n}, (0.0,) * system.nx, ())
    plant = plant_of(exp.chain, system.params, sample)
    assert isinstance(plant, b.BsaSystem)
    disturbed = Disturbance(motor_lag=PERTURBATION["motor_lag"], clutch_jitter=(PERTURBATION["clutch_jitter"],))
    out: list[dict[str, Any]] = [{"controller": "plan", "v_tcp": plan.v_tcp, "v_tcp_perturbed": None}]
    for name, feedback, trigger in CONTROLLERS:
        gains = lqr if feedback else None
        v = run(system, plan, ref, gains, trigger=trigger).final("v_tcp")
        vp = run(system, plan, ref, gains, trigger=trigger,
                 loop=Loop(disturbance=disturbed, plant=plant)).final("v_tcp")
        out.append({"controller": name, "v_tcp": v, "v_tcp_perturbed": vp})
        print(f"{name}: {v:.6f} / {vp:.4f} m/s", file=sys.stderr, flush=True)
    worst = max(abs(r["v_tcp"] - plan.v_tcp) / plan.v_tcp for r in out)
    return {"rows": out, "perturbation": PERTURBATION, "unperturbed_max_rel_diff": worst}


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

    return measured.main(__doc__, "build/lqr", "lqr.json", rows, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
