"""Print docs/results.md's and docs/ocp.md's Simulation 3 plan tables from its summary (no number typed).

    .venv/bin/python -m tools.docs.sim3 DIR/sim3/summary.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def plans_table(s: dict) -> str:
    rows = ["| M_max [Nm] | plan | v_TCP planned [m/s] | v_TCP on friction [m/s] | share | max. clutch torque [Nm] "
            "| replayed [Nm] | command time [s] | Ipopt [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for m, plans in s["plans"].items():
        cap = plans["capacity_aware"]["v_tcp_planned"]
        for key, name in (("capacity_aware", "capacity-aware ideal"), ("friction_optimized", "friction-optimised")):
            p = plans[key]
            rows.append(f"| {m} | {name} | {p['v_tcp_planned']:.4f} | {p['v_tcp_friction']:.4f} | "
                        f"{100 * p['v_tcp_friction'] / cap:.1f} % | {p['max_clutch_torque']:.4f} | "
                        f"{p['replay_max_clutch_torque']:.4f} | "
                        f"{p['command_times'][0]:.4f} | {p['solve_seconds']:.1f} |")
    return "\n".join(rows)


def homotopy_table(s: dict, m: str = "30") -> str:
    steps = s["plans"][m]["friction_optimized"]["homotopy"]
    head = " | ".join(f"{h['eps']:.3g}" + ("" if h["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                                           else " (failed)") for h in steps)
    return "\n".join([f"| eps [rad/s] | {head} |", "|---|" + "---|" * len(steps),
                      "| Ipopt iterations | " + " | ".join(str(h["iterations"]) for h in steps) + " |",
                      "| v_TCP planned [m/s] | " + " | ".join(f"{h['v_tcp']:.4f}" for h in steps) + " |"])


SWEEP_POINTS = {"capacity_aware": ("capacity-aware plan for {m} Nm, {ms} ms before its ideal switch",
                                   (0.0, 5.0, 7.5, 10.0, 15.0)),
                "friction_optimized": ("friction-optimised plan for {m} Nm, commanded {ms} ms earlier than planned",
                                       (-10.0, -5.0, 0.0, 5.0, 10.0))}


def plan_sweeps_table(s: dict) -> str:
    """Each plan's final speed around its command times, on clutches of each plan capacity (per M_max)."""
    torques = list(s["plans"])
    rows = ["| commands | " + " | ".join(f"on {c} Nm clutches" for c in torques) + " |",
            "|---|" + "---|" * len(torques)]
    for m in torques:
        for plan, (label, ms) in SWEEP_POINTS.items():
            sweep = s["plans"][m][plan].get("sweep") or []
            cells = []
            for c in torques:
                at = {round(1e3 * r["advance_seconds"], 6): r["v_tcp"] for r in sweep if r["torque_max"] == float(c)}
                cells.append(" / ".join(f"{at[x]:.3f}" if x in at else "–" for x in ms))
            points = " / ".join(f"{x:+g}" if x and plan != "capacity_aware" else f"{x:g}" for x in ms)
            rows.append(f"| {label.format(m=m, ms=points)} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


if __name__ == "__main__":
    summary = json.loads(Path(sys.argv[1]).read_text())
    print(plans_table(summary))
    print()
    print(homotopy_table(summary))
