"""The report's tables: cells, the plans of Simulation 3 (paper, capacity-aware, friction-optimised), discovery."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["cell", "pct", "table", "mujoco_speed", "plans_section", "discovery_section"]


def cell(v, nd=3, unit=""):
    """A number with nd decimals (and a unit), a dash for None, anything else as text."""
    if v is None:
        return "–"
    if isinstance(v, (int, float)):
        return f"{v:.{nd}f}{unit}"
    return str(v)


def pct(a, b):
    """(a - b) / b as a signed percentage, or a dash."""
    return "–" if a is None or b in (None, 0) else f"{(a - b) / b:+.1%}"


def table(header: list[str], rows: list[list]) -> list[str]:
    """A markdown table and a blank line."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out + [""]


def plans_section(s3: dict) -> list[str]:
    """The plans table's rows: per M_max, the paper's, the capacity-aware ideal and the friction-optimised plan."""
    plans = s3.get("plans") or {}
    if not plans:
        return []
    lines = ["", "### Plans for the clutch one has", "",
             "Per clutch capacity M_max: the paper's plan (Simulation 1, ideal clutches) replayed on friction clutches "
             "(sweep row), the capacity-aware ideal plan (every engaged clutch transmits at most M_max, "
             "replayed with its commands 10 ms early) and the plan optimised through the frictional model "
             "(smoothed Coulomb friction, judged by the event-driven simulator). Share: the judged speed over "
             "the capacity-aware ideal optimum. Clutch torques: the largest at the collocation points and on the "
             "replay (the capacity-aware plan's ideal replay, the friction-optimised plan's event-driven one).", ""]
    rows = []
    for key, row in plans.items():
        cap, fo = row["capacity_aware"], row["friction_optimized"]
        paper = [r["v_tcp"] for r in s3.get("sweep", []) if r["torque_max"] == float(key)
                 and abs(r["advance_seconds"] - s3["advance_seconds"]) < 1e-12]
        if paper:
            rows.append([key, "paper plan", cell(s3["v_tcp_ideal"], 4), cell(paper[0], 4),
                         mujoco_speed(s3, "paper", key), f"{paper[0] / cap['v_tcp_planned']:.1%}", "–", "–", "–"])
        for name, r in (("capacity-aware ideal", cap), ("friction-optimised", fo)):
            rows.append([key, name, cell(r["v_tcp_planned"], 4), cell(r["v_tcp_friction"], 4),
                         mujoco_speed(s3, "capacity_aware" if r is cap else "friction_optimized", key),
                         f"{r['v_tcp_friction'] / cap['v_tcp_planned']:.1%}", cell(r["max_clutch_torque"], 3),
                         cell(r.get("replay_max_clutch_torque"), 3),
                         f"{r['ipopt_status']}, {r['solve_seconds']:.1f} s"])
    lines += table(["M_max [Nm]", "plan", "v_TCP planned [m/s]", "v_TCP on friction [m/s]", "in MuJoCo [m/s]", "share",
                     "max. clutch torque, collocation [Nm]", "replayed [Nm]", "Ipopt"], rows)
    return lines


def mujoco_speed(s: dict, plan: str, key: str | None = None) -> str:
    """MuJoCo's final speed for a plan of a summary (``mujoco.<plan>[_<M_max>]``), or a dash."""
    m = (s.get("mujoco") or {}).get(plan if key is None or plan == "paper" else f"{plan}_{key}")
    if m is None or (plan == "paper" and key is not None and float(key) != s.get("config", {}).get("torque_max")):
        return "–"
    return cell(m["v_tcp_mujoco"], 4)


def discovery_section(out: Path) -> list[str]:
    """One row per ``bistiff discover`` folder under ``out`` (``out/discover*/summary.json``), if any."""
    found = []
    for path in sorted(out.glob("discover*/summary.json")):
        try:
            found.append((path.parent.name, json.loads(path.read_text())))
        except (OSError, ValueError):
            continue
    found = [(name, s) for name, s in found if "problem" in s and s.get("best")]
    if not found:
        return []
    lines = ["## Mode-sequence discovery", "",
             "Every sequence of up to L modes solved and ranked (`bistiff discover`; the folders under this one). "
             "Clutch limit: the largest torque any engaged clutch may transmit (none: ideal clutches).", ""]
    rows = []
    for name, s in sorted(found, key=lambda x: (x[1]["problem"]["t_f"], str(x[1]["problem"].get("limits")))):
        lim = s["problem"].get("limits") or {}
        cap = lim.get("brake_torque")
        paper, best = s.get("paper_sequence") or {}, s["best"]
        verdict = "paper's" if tuple(best["effective_sequence"]) == ("SEA-DEC", "DEC-SEA") else "discovered"
        rows.append([name, s["problem"]["t_f"], "–" if cap is None else cap, cell(paper.get("v_tcp"), 4),
                     " → ".join(best["effective_sequence"]), cell(best["v_tcp"], 4),
                     cell(best.get("max_clutch_torque"), 3), cell(best.get("replay_max_clutch_torque"), 3), verdict,
                     f"{s['n_distinct_optima']} of {s['n_sequences']}"])
    lines += table(["folder", "t_f [s]", "clutch limit [Nm]", "paper's sequence [m/s]", "best sequence",
                     "best [m/s]", "its max. clutch torque [Nm]", "replayed [Nm]", "winner", "distinct optima"], rows)
    return lines
