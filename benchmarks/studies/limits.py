"""Simulation 1 under each kind of limit (docs/experiment-files.md): the plan, its peaks and its replay.

    .venv/bin/python -m benchmarks.studies.limits --out build/limits

Solves the shipped ``sim1`` experiment unlimited and with each of ``[limits] clutch_torque = 30``,
``spring_energy = 3`` and ``link_speed = 8``, each held on its replay (``bistiff.ocp.tighten``), and writes
``limits.json`` (one row per case: the speed, the bounded measure's peak at the collocation points and on the
replay, the re-solves, the replay's speed) with the provenance, for ``tools/docs/numbers.py``.
"""

from __future__ import annotations

import sys
from dataclasses import replace

CASES = (("unlimited", None, None), ("clutch_torque = 30", "clutch_torque", 30.0),
         ("spring_energy = 3", "spring_energy", 3.0), ("link_speed = 8", "link_speed", 8.0))
MEASURE = {"clutch_torque": ("brake_torque", "coupling_torque"), "spring_energy": ("spring_energy",),
           "link_speed": ("link_speed",), None: ("brake_torque", "coupling_torque")}


def rows() -> list[dict]:
    from bistiff.experiments.config import shipped
    from bistiff.ocp import solve
    from bistiff.ocp.problem import Limits
    from bistiff.ocp.tighten import hold_on_replay, replay_peaks

    exp = shipped("sim1")
    out = []
    for name, kind, value in CASES:
        if kind is None:
            limits = None
        elif kind == "clutch_torque":
            limits = Limits(brake_torque=value, coupling_torque=value)
        else:
            limits = Limits(**{kind: value})
        problem = replace(exp.problem(), limits=limits)
        held = hold_on_replay(problem, exp.method, exp.ipopt, solve(problem, exp.method, exp.ipopt))
        res, peaks = held.result, replay_peaks(exp.system(), held.replay)
        measures = MEASURE[kind]
        out.append({"case": name, "v_tcp": res.v_tcp, "replay_v_tcp": held.replay.final("v_tcp"),
                    "ipopt_status": res.status, "rounds": len(held.rounds),
                    "peak": max(max(res.peaks[m]) for m in measures),
                    "replay_peak": max(max(peaks[m]) for m in measures), "measure": "/".join(measures)})
        print(f"{name}: {res.v_tcp:.4f} m/s, peak {out[-1]['peak']:.4f}, replay {out[-1]['replay_peak']:.4f}",
              file=sys.stderr, flush=True)
    return out


def table(d: dict) -> str:
    lines = ["| `[limits]` | v_TCP(t_f) [m/s] | replayed [m/s] | bounded measure | peak at the points | peak on the "
             "replay | re-solves |", "|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        lines.append(f"| {r['case']} | {r['v_tcp']:.4f} | {r['replay_v_tcp']:.4f} | {r['measure']} | "
                     f"{r['peak']:.4f} | {r['replay_peak']:.4f} | {r['rounds']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """The study from the command line (``--out DIR``)."""
    from benchmarks.studies import measured

    return measured.main(__doc__, "build/limits", "limits.json", lambda: {"rows": rows()}, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
