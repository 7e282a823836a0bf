"""Print docs/benchmarks.md's tables from a bench.json: ``python tools/bench_tables.py [runs/bench/bench.json]``.

The tables in the docs are pasted from this output, so every number there is one that `make bench` measured.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

OCP_ROWS = [
    ("sim1_bsa_ours", "Sim. 1 BSA, bistiff `solve()` (scan, pinned, free)"),
    ("sim1_vsa_ours", "Sim. 1 VSA, bistiff `solve()`"),
    ("sim1_bsa_opti_fair", "Sim. 1 BSA, plain CasADi Opti, same start (`sim1_bsa_opti_fair`)"),
    ("sim1_bsa_rockit_fair", "Sim. 1 BSA, rockit, same start (`sim1_bsa_rockit_fair`)"),
    ("sim1_vsa_fatrop", "Sim. 1 VSA, bistiff's NLP solved by fatrop (`sim1_vsa_fatrop`)"),
    ("sim1_bsa_rockit", "Sim. 1 BSA, rockit, naive start"),
    ("sim1_bsa_plain_opti", "Sim. 1 BSA, plain Opti, naive start"),
    ("sim1_vsa_plain_opti", "Sim. 1 VSA, plain Opti, naive start"),
]


def _s(x: float | None) -> str:
    if x is None:
        return ""
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def ocp_table(ocp: dict) -> list[str]:
    lines = ["| benchmark | median | repeats | status | iterations | v_TCP [m/s] | wall / ours | Ipopt / ours |",
             "|---|---|---|---|---|---|---|---|"]
    for key, label in OCP_ROWS:
        r = ocp.get(key)
        if r is None:
            continue
        ratio = f"{r['ratio_to_ours']:.1f}" if "ratio_to_ours" in r else "1"
        ipopt = f"{r['ipopt_ratio_to_ours']:.1f}" if "ipopt_ratio_to_ours" in r else ""
        lines.append(f"| {label} | {_s(r['median_s'])} | {r['repeats']} | {r['status']} | {r['iterations']} | "
                     f"{r['v_tcp']:.10f} | {ratio} | {ipopt} |")
    return lines


def simulator_table(sim: dict) -> list[str]:
    lines = ["| simulator benchmark | median | repeats |", "|---|---|---|"]
    lines += [f"| `{k}` | {_s(r['median_s'])} | {r['repeats']} |" for k, r in sim.items()]
    return lines


def _join(values, fmt: str = "{}") -> str:
    return ", ".join(fmt.format(v) for v in values)


def scaling_table(sc: dict) -> list[str]:
    head = "| study | points | seconds | Ipopt iterations | ms per iteration | slope of seconds | slope per iteration |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for kind in ("intervals", "links", "stages"):
        t = sc.get(kind)
        if t is None:
            continue
        rows = t["rows"]
        pts = [r[kind][0] if isinstance(r[kind], list) else r[kind] for r in rows]
        per = t.get("exponent_seconds_per_iteration")
        lines.append(f"| {kind} | {_join(pts)} | {_join([r['seconds'] for r in rows], '{:.2f}')} | "
                     f"{_join([r['iterations'] for r in rows])} | "
                     f"{_join([1e3 * r['seconds_per_iteration'] for r in rows], '{:.1f}')} | "
                     f"{t['exponent_seconds']:.2f} | {'' if per is None else format(per, '.2f')} |")
    d = sc.get("discover")
    if d is not None:
        lines.append(f"| discover (sequences) | {_join([r['sequences'] for r in d['rows']])} | "
                     f"{_join([r['seconds'] for r in d['rows']], '{:.1f}')} | | | {d['exponent_seconds']:.2f} | |")
    return lines


def jobs_table(jobs: dict) -> list[str]:
    goals = {"sim2_sweep_s": "< 10 s", "discover_L4_s": "< 120 s", "reproduce_s": "< 60 s",
             "robustness_friction_1000_s": "< 60 s"}
    lines = ["| job | wall time | goal |", "|---|---|---|"]
    lines += [f"| `{k}` | {v:.1f} s | {goals[k]} |" for k, v in jobs.items() if k in goals]
    return lines


def main() -> None:
    path = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/bench/bench.json")
    data = json.loads(path.read_text())
    for name, fn in (("ocp", ocp_table), ("simulator", simulator_table), ("scaling", scaling_table),
                     ("jobs", jobs_table)):
        if name in data:
            print("\n".join(fn(data[name])) + "\n")
    print(f"provenance: {data.get('provenance')}")


if __name__ == "__main__":
    main()
