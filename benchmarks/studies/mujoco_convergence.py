"""MuJoCo against bistiff: rel_diff over the time step, the constraints' time constant and noslip (docs/mujoco.md).

    .venv/bin/python -m benchmarks.studies.mujoco_convergence --runs runs --out build/mujoco-convergence

Replays every plan of ``RUNS/sim1`` (BSA, VSA: ideal clutches) and ``RUNS/sim3`` (the paper's plan and the
capacity-aware and friction-optimised plans, friction clutches) at each setting and writes
``convergence.json`` (one row per plan and setting, with the provenance of the run) for
``tools/docs/numbers.py``'s tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

TIMESTEPS = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5)
TIME_CONSTANTS = (2.0, 10.0)  # the constraints' time constant in time steps (2: MuJoCo's floor, the default)
NOSLIP = (0, 20)


def rows(runs: Path) -> list[dict]:
    from bistiff.experiments.plans import plans_of
    from bistiff.mujoco import MjcfOptions, replay

    out = []
    for folder in ("sim1", "sim3"):
        for plan in plans_of(runs / folder):
            clutch = "friction" if plan.commands is not None else "ideal"
            for dt in TIMESTEPS:
                for tc in TIME_CONSTANTS:
                    for ns in NOSLIP if clutch == "friction" else (0,):
                        opts = MjcfOptions(timestep=dt, solref=(tc * dt, 1.0), clutch=clutch, noslip_iterations=ns)
                        t0 = time.perf_counter()
                        rep = replay(plan.system, plan.x0, plan.controls, plan.schedule, opts, commands=plan.commands)
                        out.append({"folder": folder, "plan": plan.name, "clutch": clutch, "timestep": dt,
                                    "time_constant_steps": tc, "noslip_iterations": ns,
                                    "v_tcp_bistiff": plan.v_tcp_bistiff, "v_tcp_mujoco": rep.v_tcp,
                                    "rel_diff": (rep.v_tcp - plan.v_tcp_bistiff) / plan.v_tcp_bistiff,
                                    "wall_seconds": time.perf_counter() - t0})
                        print(f"{folder}/{plan.name} dt {dt:g} tc {tc:g} dt noslip {ns}: {out[-1]['rel_diff']:+.2e}",
                              file=sys.stderr, flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("runs"))
    ap.add_argument("--out", type=Path, default=Path("build/mujoco-convergence"))
    args = ap.parse_args(argv)
    from bistiff.engine.provenance import provenance

    t0 = time.perf_counter()
    data = {"rows": rows(args.runs), "timesteps": list(TIMESTEPS), "time_constant_steps": list(TIME_CONSTANTS),
            "noslip_iterations": list(NOSLIP), "runs": str(args.runs)}
    data["provenance"] = provenance(time.perf_counter() - t0)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "convergence.json").write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {args.out / 'convergence.json'}")
    return 0


def table(d: dict, tc: float = 2.0, noslip: int = 20) -> str:
    """rel_diff per plan (rows) and time step (columns), at a time constant (in steps) and noslip."""
    steps = d["timesteps"]
    out = ["| plan | clutches | " + " | ".join(f"{dt:g} s" for dt in steps) + " |", "|---|---|" + "---|" * len(steps)]
    plans = dict.fromkeys((r["folder"], r["plan"], r["clutch"]) for r in d["rows"])
    for folder, plan, clutch in plans:
        cells = []
        for dt in steps:
            r = next((r for r in d["rows"] if (r["folder"], r["plan"]) == (folder, plan) and r["timestep"] == dt
                      and r["time_constant_steps"] == tc and r["noslip_iterations"] == (noslip if clutch == "friction"
                                                                                         else 0)), None)
            cells.append("–" if r is None else f"{r['rel_diff']:+.1e}")
        out.append(f"| {folder} {plan} | {clutch} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def wall_table(d: dict) -> str:
    """The wall time of a replay per time step (the default settings), per plan's clutch model."""
    steps = d["timesteps"]
    out = ["| clutches | " + " | ".join(f"{dt:g} s" for dt in steps) + " |", "|---|" + "---|" * len(steps)]
    for clutch, ns in (("ideal", 0), ("friction", 20)):
        cells = []
        for dt in steps:
            w = [r["wall_seconds"] for r in d["rows"] if r["clutch"] == clutch and r["timestep"] == dt
                 and r["time_constant_steps"] == 2.0 and r["noslip_iterations"] == ns]
            cells.append(f"{max(w):.2f} s" if w else "–")
        out.append(f"| {clutch} (slowest plan) | " + " | ".join(cells) + " |")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
