"""Print docs/design.md's actuator-map tables from a design summary (no number typed by hand).

    .venv/bin/python -m tools.docs.design DIR/design/summary.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

SERIES = {"bsa_paper": "BSA, paper's sequence", "bsa_discovered": "BSA, best sequence (≤ 2 stages)",
          "sea_fixed": "SEA, fixed K", "sea_designed": "SEA, co-optimised K", "vsa": "VSA", "rigid": "rigid"}


def tables(s: dict) -> str:
    horizons = s["study"]["horizons"]
    out = []
    for task, title in (("max_speed", "maximum speed"), ("min_effort", "minimum effort")):
        out += [f"| {title} | " + " | ".join(f"{t:g} s" for t in horizons) + " |", "|---|" + "---|" * len(horizons)]
        for key, name in SERIES.items():
            v = {p["t_f"]: p["value"] for p in s["actuator_map"] if p["actuator"] == key and p["task"] == task}
            if v:
                out.append(f"| {name} | " + " | ".join("–" if v.get(t) is None else f"{v[t]:.3f}" for t in horizons)
                           + " |")
        out.append("")
    out.append(sea_beats(s))
    return "\n".join(out)


def starts(s: dict) -> str:
    """The co-design's starts (coarse grid): each start's design, where it ended and how fast."""
    lines = ["| start K [Nm/rad] | start J_s [kg m²] | Ipopt | ended at K [Nm/rad] | J_s [kg m²] | v_TCP [m/s] |",
             "|---|---|---|---|---|---|"]
    for r in s["optimum"]["starts"]:
        st, d = r["start"], r.get("design") or {}
        lines.append(f"| {' / '.join(f'{k:.1f}' for k in st['stiffness'])} | "
                     f"{' / '.join(f'{j:.2g}' for j in st['spring_inertia'])} | {r['status']} | "
                     f"{' / '.join(f'{k:.1f}' for k in d.get('stiffness', []))} | "
                     f"{' / '.join(f'{j:.2g}' for j in d.get('spring_inertia', []))} | {r['v_tcp']:.4f} |")
    return "\n".join(lines)


def sea_beats(s: dict) -> str:
    """Where the SEA of the same K beats the best BSA of the map, and by how much."""
    beats = s.get("sea_beats_bsa", [])
    return "The SEA of the same K beats the best BSA at: " + (", ".join(
        f"{b['task']} {b['t_f']:g} s by {100 * b['by']:.1f} %" for b in beats) if beats else "no cell") + "."


if __name__ == "__main__":
    print(tables(json.loads(Path(sys.argv[1]).read_text())))
