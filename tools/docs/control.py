"""Print docs/control.md's tables of the shipped robustness study from its summary (no number typed by hand).

    .venv/bin/python -m tools.docs.control DIR/robustness/summary.json

The controllers' statistics on ideal and friction clutches, the re-planned bound and each controller against
it, the one-factor sweep at -2 / +2 times each error's size, and the commit the study ran on.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

NAMES = {"open_loop": "open loop", "lqr_time": "LQR, time-triggered", "lqr_state": "LQR, state-triggered",
         "mpc": "MPC, re-planned every 5 ms"}
FACTORS = {"mass": "mass", "inertia": "inertia", "com": "centre of mass", "stiffness": "stiffness",
           "spring_inertia": "spring inertia", "clutch_jitter": "clutch timing", "motor_lag": "motor lag"}


def _row(name: str, st: dict, nominal: float) -> str:
    cells = " | ".join(f"{st[k]:.4f}" for k in ("v_tcp_mean", "v_tcp_std", "v_tcp_p5", "v_tcp_p50", "v_tcp_p95"))
    return f"| {name} | {cells} | {100 * st['success_rate']:.0f} % |"


def tables(s: dict) -> str:
    nominal = s["open_loop"]["v_tcp_nominal"]
    ctrl = [c for c in NAMES if c in s]
    out = [f"Study at git {s['provenance'].get('git_revision')}, {s['spec']['samples']} samples, seed "
           f"{s['spec']['seed']}, motor start {s['spec'].get('motor_start', 'settled')!r}; nominal "
           f"{nominal:.4f} m/s.", "",
           f"| controller | mean [m/s] | std [m/s] | p5 [m/s] | p50 [m/s] | p95 [m/s] | v ≥ 95 % of {nominal:.4f} |",
           "|---|---|---|---|---|---|---|"]
    out += [_row(NAMES[c], s[c], nominal) for c in ctrl]
    if "oracle" in s:
        out.append(_row("**re-planned on the true plant (bound)**", s["oracle"], nominal))
    if "friction" in s:
        nom_f = s["friction"][ctrl[0]]["v_tcp_nominal"]
        out += [_row(f"{NAMES[c]}, friction clutches (of their nominal {nom_f:.4f})", s["friction"][c], nom_f)
                for c in ctrl]
    if "oracle" in s:
        out += ["", "| controller | p5 | p50 | mean | within 95 % of the bound |", "|---|---|---|---|---|"]
        versus = [(NAMES[c], v) for c, v in s["oracle"]["versus"].items()]
        versus += [(f"{NAMES[c]}, friction clutches", v) for c, v in s.get("friction", {}).get("versus", {}).items()]
        for name, v in versus:
            out.append(f"| {name} | {100 * v['ratio_p5']:.1f} % | {100 * v['ratio_p50']:.1f} % | "
                       f"{100 * v['ratio_mean']:.1f} % | {100 * v['success_rate']:.0f} % |")
    out += _mpc_steps(s)
    rows = s.get("one_factor") or []
    if rows:
        out += ["", "| perturbation (-2 / +2 times its size; the motor lag 0.5 / 2 times) | "
                + " | ".join(NAMES[c] for c in ctrl) + " |", "|---|" + "---|" * len(ctrl)]
        for f, label in FACTORS.items():
            mine = [r for r in rows if r["factor"] == f]
            if not mine:
                continue
            errs = sorted({r["error"] for r in mine})
            lo, hi = (errs[len(errs) // 2 - 1] if f == "motor_lag" else errs[0]), errs[-1]
            cells = []
            for c in ctrl:
                v = {r["error"]: r["v_tcp"] for r in mine if r["controller"] == c}
                cells.append(f"{v[lo]:.3f} / {v[hi]:.3f}")
            unit = " s" if f in ("clutch_jitter", "motor_lag") else " (relative)"
            out.append(f"| {label} {lo:g} / {hi:g}{unit} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def _mpc_steps(s: dict) -> list[str]:
    """The MPC's steps: how many, how long each solve took, its iterations and failures (ideal and friction)."""
    runs = [(label, st) for label, st in (("ideal clutches", s.get("mpc")),
                                          ("friction clutches", s.get("friction", {}).get("mpc")))
            if st and st.get("steps")]
    if not runs:
        return []
    out = ["", "| MPC steps | steps | solve per step: median | p99 | max | iterations: median | max | failed |",
           "|---|---|---|---|---|---|---|---|"]
    for label, st in runs:
        ms, it = st["step_solve_ms"], st["step_iterations"]
        out.append(f"| {label} | {st['steps']} | {ms['median']:.1f} ms | {ms['p99']:.1f} ms | {ms['max']:.1f} ms | "
                   f"{it['median']:g} | {it['max']} | {st['step_failures']} |")
    return out


def mpc_bench(s: dict) -> str:
    """What ``bistiff mpc-bench`` printed, from its ``mpc_bench.json`` (the speeds, the phases, the histogram)."""
    from bistiff.control.controller import histogram

    v, plan = s["v_tcp"], s["v_tcp_plan"]
    out = ["```text", f"{s['name']}: {s['steps']} MPC steps every {s['period'] * 1e3:g} ms in a {s['rate']:g} Hz loop: "
           f"v_TCP(t_f) = {v:.4f} m/s, the plan {plan:.4f} ({v / plan - 1:+.2%})"]
    for name, what in (("feedback_ms", "feedback (measurement to command)"), ("prepare_ms", "prepare (before it)")):
        st = s[name]
        out.append(f"{what}: median {st['median']:.3f} ms, p99 {st['p99']:.3f} ms, max {st['max']:.3f} ms")
    paths = s.get("qp_paths")
    if paths is not None:
        out.append(f"QPs solved in the preparation: {paths['predicted']} of {s['steps']} (the rest by the QP "
                   f"solver); derivatives {'compiled' if s.get('compiled') else 'interpreted (no C compiler)'}")
    out += ["feedback phase, ms:", *histogram(s["feedback_ms_steps"]), "```"]
    return "\n".join(out)


def main() -> int:
    print(tables(json.loads(Path(sys.argv[1]).read_text())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
