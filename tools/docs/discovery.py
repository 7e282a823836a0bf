"""docs/discovery.md's tables from ``benchmarks/studies/discovery.py``'s ``discovery.json`` (no number typed).

    .venv/bin/python -m tools.docs.discovery build/discovery/discovery.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from benchmarks.studies.discovery import HORIZONS, ms

ARROW = " → "


def _s(d: dict, name: str) -> dict:
    return d["studies"][name]["summary"]


def _best_per_sequence(optima: list[dict]) -> list[dict]:
    """The fastest optimum of each effective sequence, fastest first (as ranking.md lists them)."""
    seen, out = set(), []
    for g in sorted(optima, key=lambda g: -g["v_tcp"]):
        key = tuple(g["effective_sequence"])
        if key not in seen:
            seen.add(key)
            out.append(g)
    return out


def ideal_table(d: dict) -> str:
    rows = ["| t_f [s] | paper's sequence SEA-DEC → DEC-SEA [m/s] | best enumerated (L ≤ 3) | v [m/s] | "
            "distinct optima | enumeration [s] | contact-implicit sequence | polished v [m/s] | contact-implicit [s] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for t in HORIZONS:
        s = _s(d, f"ideal-{ms(t)}")
        ci = s["contact_implicit"]
        pol = ci["polished"] or {}
        rows.append(f"| {t:g} | {s['paper_sequence']['v_tcp']:.4f} | {ARROW.join(s['best']['effective_sequence'])} | "
                    f"{s['best']['v_tcp']:.4f} | {s['n_distinct_optima']} of {s['n_sequences']} | "
                    f"{s['enumeration_wall_seconds']:.0f} | {ARROW.join(ci['sequence'])} | "
                    f"{pol.get('v_tcp', float('nan')):.4f} ({pol.get('status', 'not polished')}) | "
                    f"{ci['seconds']:.0f} |")
    return "\n".join(rows)


def demands_table(d: dict) -> str:
    """What the polished contact-implicit plans ask of ideal clutches, on their replays."""
    rows = ["| t_f [s] | polished v [m/s] | peak spring energy, joint 1 / 2 [J] | peak brake torque, joint 1 / 2 [Nm] "
            "| peak coupling torque, joint 1 / 2 [Nm] |", "|---|---|---|---|---|"]
    for t in HORIZONS:
        pol = _s(d, f"ideal-{ms(t)}")["contact_implicit"]["polished"]
        p = pol["replay_peaks"]
        rows.append(f"| {t:g} | {pol['v_tcp']:.4f} | " + " | ".join(
            " / ".join(f"{x:.1f}" for x in p[k]) for k in ("spring_energy", "brake_torque", "coupling_torque")) + " |")
    return "\n".join(rows)


def multistart_table(d: dict) -> str:
    rows = ["| t_f [s] | four-stage sequence, `solve()` alone [m/s] | Ipopt | the same sequence, contact-implicit "
            "and polished [m/s] |", "|---|---|---|---|"]
    for t in HORIZONS:
        run = _s(d, f"four-stages-{ms(t)}")
        pol = _s(d, f"ideal-{ms(t)}")["contact_implicit"]["polished"]
        rows.append(f"| {t:g} | {run['v_tcp']:.4f} | {run['ipopt_status']} | {pol['v_tcp']:.4f} |")
    return "\n".join(rows)


def grid_table(d: dict) -> str:
    coarse, fine = _s(d, "ideal-200"), _s(d, "grid40-200")
    fine_v = {tuple(g["effective_sequence"]): g["v_tcp"] for g in _best_per_sequence(fine["optima"])}
    fine_rank = {k: i for i, k in enumerate(fine_v, 1)}
    rows = ["| rank (12 intervals) | effective sequence | v, 12 intervals per stage [m/s] | v, 40 intervals [m/s] | "
            "rank (40 intervals) |", "|---|---|---|---|---|"]
    for i, g in enumerate(_best_per_sequence(coarse["optima"])[:5], 1):
        key = tuple(g["effective_sequence"])
        rows.append(f"| {i} | {ARROW.join(key)} | {g['v_tcp']:.4f} | {fine_v.get(key, float('nan')):.4f} | "
                    f"{fine_rank.get(key, '-')} |")
    walls = [f"{s['enumeration_wall_seconds']:.0f} s" for s in (coarse, fine)]
    rows += ["", f"(enumeration {walls[0]} and {walls[1]} on two processes; {coarse['n_distinct_optima']} and "
             f"{fine['n_distinct_optima']} distinct optima)"]
    return "\n".join(rows)


def limited_table(d: dict) -> str:
    rows = ["| t_f [s] | paper's sequence, ideal clutches [m/s] | paper's sequence, ≤ 30 Nm [m/s] | the limit costs "
            "it | best sequence, ≤ 30 Nm | v [m/s] | gain over the paper's | its max. clutch torque at the points / "
            "replayed [Nm] | distinct optima | enumeration [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in HORIZONS:
        ideal, s = _s(d, f"ideal-{ms(t)}"), _s(d, f"30nm-{ms(t)}")
        b, paper = s["best"], s["paper_sequence"]["v_tcp"]
        unlimited = ideal["paper_sequence"]["v_tcp"]
        rows.append(f"| {t:g} | {unlimited:.4f} | {paper:.4f} | {100 * (paper / unlimited - 1):+.0f} % | "
                    f"{ARROW.join(b['effective_sequence'])} | {b['v_tcp']:.4f} | "
                    f"{100 * (b['v_tcp'] / paper - 1):+.1f} % | "
                    f"{b['max_clutch_torque']:.4f} / {b['replay_max_clutch_torque']:.4f} | "
                    f"{s['n_distinct_optima']} of {s['n_sequences']} | {s['enumeration_wall_seconds']:.0f} |")
    return "\n".join(rows)


def limited_top5(d: dict) -> str:
    cols = [_best_per_sequence(_s(d, f"30nm-{ms(t)}")["optima"])[:5] for t in HORIZONS]
    rows = ["| rank | " + " | ".join(f"t_f = {t:g} s | v [m/s]" for t in HORIZONS) + " |",
            "|---|" + "---|---|" * len(HORIZONS)]
    for i in range(max(len(c) for c in cols)):
        cells = [f"{ARROW.join(c[i]['effective_sequence'])} | {c[i]['v_tcp']:.4f}" if i < len(c) else " | "
                 for c in cols]
        rows.append(f"| {i + 1} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


TABLES = {"ideal": ideal_table, "demands": demands_table, "multistart": multistart_table, "grid": grid_table,
          "limited": limited_table, "limited_top5": limited_top5}


def main() -> int:
    d = json.loads(Path(sys.argv[1]).read_text())
    for name, fn in TABLES.items():
        print(f"## {name}\n\n{fn(d)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
