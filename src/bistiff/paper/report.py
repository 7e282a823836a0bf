"""runs/report.md and a self-contained runs/report.html.

The paper's numbers beside ours, from the summary.json files of the three simulations (nothing typed in: every
number here is read from a run).
"""

from __future__ import annotations

import json
from pathlib import Path

from bistiff.control.steps import NAMES
from bistiff.files import atomic
from bistiff.paper.describe import ASSUMPTIONS
from bistiff.paper.energy import energy_section
from bistiff.paper.html import markdown_to_html
from bistiff.paper.tables import cell as _f
from bistiff.paper.tables import discovery_section, plans_section
from bistiff.paper.tables import mujoco_speed as _mj
from bistiff.paper.tables import pct as _pct
from bistiff.paper.tables import table as _table

__all__ = ["write_report"]


def _load(out: Path, name: str):
    p = out / name / "summary.json"
    return json.loads(p.read_text()) if p.exists() else None


def sim1_section(s1: dict) -> list[str]:
    b, v, paper = s1["bsa"], s1["vsa"], s1["paper"]
    lines = ["## Simulation 1: maximise the end-link velocity (t_f = 0.2 s)", ""]
    lines += _table(["quantity", "paper", "bistiff", "difference"], [
        ["BSA v_TCP(t_f) [m/s]", paper["bsa_v_tcp"], _f(b["v_tcp"], 4), _pct(b["v_tcp"], paper["bsa_v_tcp"])],
        ["VSA v_TCP(t_f) [m/s]", paper["vsa_v_tcp"], _f(v["v_tcp"], 4), _pct(v["v_tcp"], paper["vsa_v_tcp"])],
        ["BSA switching time T_p [s]", paper["T_p"], _f(b["switch_times"][0], 4),
         _pct(b["switch_times"][0], paper["T_p"])],
        # the paper's "energy injected" is the motors' positive work (Fig. 10, Observation 2): compare like
        # with like; the net motor work (positive + negative) is shown beside it
        ["BSA positive motor work (the paper's energy injected) [J]", paper["bsa_energy"],
         _f(b["positive_work_total"], 2), _pct(b["positive_work_total"], paper["bsa_energy"])],
        ["VSA positive motor work (the paper's energy injected) [J]", paper["vsa_energy"],
         _f(v["positive_work_total"], 2), _pct(v["positive_work_total"], paper["vsa_energy"])],
        ["BSA net motor work [J]", "–", _f(b["net_motor_work"], 2), "–"],
        ["VSA net motor work [J]", "–", _f(v["net_motor_work"], 2), "–"],
        *[[f"{k.upper()} v_TCP(t_f) replayed in MuJoCo [m/s]", "–", _f(m["v_tcp_mujoco"], 4),
           f"{m['rel_diff']:+.1e} from bistiff's"] for k, m in (s1.get("mujoco") or {}).items()],
    ])
    lines += [
        f"- BSA: mode sequence {' → '.join(b['mode_sequence'])}, Ipopt `{b['ipopt_status']}`, {b['iterations']} "
        f"iterations in {b['solve_seconds']:.2f} s; replay in the simulator {_f(b['replay_v_tcp'], 5)} m/s "
        f"(relative difference {b['replay_rel_error']:.1e}).",
        f"- VSA: initial stiffness k0 = [{', '.join(_f(k, 1) for k in v['k0'])}] Nm/rad (a decision variable), "
        f"Ipopt `{v['ipopt_status']}`, {v['iterations']} iterations in {v['solve_seconds']:.2f} s; replay "
        f"{_f(v['replay_v_tcp'], 5)} m/s.",
        "- Work per actuator (positive / negative, J): BSA "
        + ", ".join(f"joint {i + 1}: {_f(p, 2)} / {_f(n, 2)}" for i, (p, n) in
                    enumerate(zip(b["positive_work"], b["negative_work"], strict=True)))
        + "; VSA " + ", ".join(f"joint {i + 1}: {_f(p, 2)} / {_f(n, 2)}" for i, (p, n) in
                               enumerate(zip(v["positive_work"], v["negative_work"], strict=True))) + ".", ""]
    if s1.get("refinement"):
        lines += ["Grid refinement (Legendre, degree 3; relative change of v_TCP to the previous grid):", ""]
        lines += _table(["actuator", "intervals", "v_TCP [m/s]", "T_p [s]", "rel. change", "Ipopt", "iterations",
                         "seconds"], [[r["actuator"], r["intervals"], _f(r["v_tcp"], 5), _f(r["T_p"], 4),
                                       "–" if r["rel_change"] is None else f"{r['rel_change']:.2e}",
                                       r["ipopt_status"], r["iterations"], _f(r["solve_seconds"], 2)]
                                      for r in s1["refinement"]])
    if s1.get("sensitivity"):
        lines += ["Sensitivity of the BSA optimum to the unprinted stiffness K and to gravity:", ""]
        lines += _table(["K [Nm/rad]", "g [m/s²]", "v_TCP [m/s]", "T_p [s]", "Ipopt"],
                        [[_f(r["stiffness"], 0), _f(r["gravity"], 2), _f(r["v_tcp"], 4), _f(r["T_p"], 4),
                          r["ipopt_status"]] for r in s1["sensitivity"]])
    return lines


def sim2_section(s2: dict) -> list[str]:
    lines = ["## Simulation 2: minimum effort for v_TCP(t_f) = 3 m/s", ""]
    rows = [[c["actuator"].upper(), _f(c["t_f"], 1), _f(c["effort"], 4), _f(c.get("effort_upper_bound"), 4),
             c["ipopt_status"], _f(c["v_tcp"], 4), _f(c["launch_seconds"], 3), c["oscillations"], c.get("start", "")]
            for c in s2["cases"]]
    lines += _table(["actuator", "t_f [s]", "effort", "upper bound", "Ipopt", "v_TCP [m/s]", "launch [s]",
                     "oscillations before launch", "start"], rows)
    lines += ["Effort: integral of Σ (u_i/u_i,max)², each input divided by its bound (2 rad/s, 650 Nm/(rad s)). "
              "Upper bound: the least effort of a shorter horizon, which resting first (at rest, springs relaxed, "
              "zero input: free) makes reachable, so the minimum effort cannot grow with t_f. "
              "Launch: from the peak of total potential energy to t_f. Oscillations: local maxima of the total "
              "potential energy before its peak with a prominence of at least 10 % of the peak. "
              "Start: warm (re-solved from the neighbouring t_f's primal and dual solution), padded (the "
              "cheapest shorter solution with rest prepended, re-optimised), rest_then_shorter (that solution as "
              "it is: an exact solution of this horizon, replayed in the simulator) or fresh (rollout guess and, "
              "for the BSA, the switching-time scan; tried only where no warm start succeeds).", ""]
    return lines


def sim3_section(s3: dict) -> list[str]:
    p = s3["paper"]
    lines = ["## Simulation 3: Simulation 1's BSA controls on the frictional clutch model", ""]
    lines += _table(["quantity", "paper", "bistiff"], [
        ["v_TCP(t_f) with friction [m/s]", p["v_tcp"], _f(s3["v_tcp"], 4)],
        ["ratio to the ideal model", f"{p['ratio']:.0%}", f"{s3['ratio']:.1%}"],
        ["max. E_p,2 with friction [J]", f"< {p['E_p2_max_below']}", _f(s3["E_p2_max"], 3)],
        ["clutch commands advanced by [s]", 0.01, s3["advance_seconds"]],
        ["friction loss [J]", "–", _f(s3["friction_loss"], 3)],
        ["energy balance error [J]", "–", f"{s3['energy_balance_error']:.1e}"],
    ])
    if "engage_readings" in s3:
        r = s3["engage_readings"]
        lines += [f"The paper's \"engaging and disengaging the respective clutches earlier\" does not say when an "
                  f"engaging clutch's ramp starts. Read as starting with the release (`engage = \"with_release\"`, "
                  f"our default): {_f(r['with_release'], 4)} m/s; as starting once the release is complete "
                  f"(`\"after_release\"`): {_f(r['after_release'], 4)} m/s. Only the first fits the paper's "
                  f"{p['v_tcp']} m/s.", ""]
    lines += ["Modes visited (sticking clutches; Table II index):", ""]
    lines += _table(["from [s]", "to [s]", "I_s", "Table II"],
                    [[_f(m["t_start"], 5), _f(m["t_end"], 5), m["mode"], m["table_ii"] or "not listed"]
                     for m in s3["modes_visited"]])
    lines += plans_section(s3)
    return lines


def design_section(s: dict) -> list[str]:
    """The co-design optimum, the Pareto fronts and the actuator map (``bistiff design``, DIR/design)."""
    from bistiff.plotting.design import SERIES_STYLE, winners

    o = s["optimum"]
    lim = s.get("limits") or {}
    cap = lim.get("brake_torque")
    lines = ["## Design: the actuator chosen with the motion", "",
             f"`bistiff design` on `{s['name']}`: per joint K and J_s free within "
             + ", ".join(f"{k} [{lo:g}, {hi:g}]" for k, (lo, hi) in s["design_space"].items())
             + (f", every engaged clutch at most {cap} Nm" if cap is not None else ", ideal clutches") + ".", ""]
    peaks = o.get("replay_peaks") or {}
    clutch = [max(peaks[k]) for k in ("brake_torque", "coupling_torque") if k in peaks]
    lines += _table(["", "K [Nm/rad]", "J_s [kg m^2]", "v_TCP(t_f) [m/s]", "replayed [m/s]", "in MuJoCo [m/s]",
                     "replayed max. clutch torque [Nm]", "Ipopt"], [[
        "co-design optimum", " / ".join(f"{k:.1f}" for k in o.get("stiffness") or []),
        " / ".join(f"{j:.2g}" for j in o.get("spring_inertia") or []), _f(o["v_tcp"], 4),
        _f(o["replay_v_tcp"], 4), _mj(s, "optimum"), _f(max(clutch), 3) if clutch else "–",
        f"`{o['ipopt_status']}`"]])
    fixed = next((p for p in s["actuator_map"] if p["actuator"] == "bsa_paper" and p["task"] == "max_speed"
                  and abs(p["t_f"] - o["durations"][0] - o["durations"][-1]) < 1e-9 and len(o["durations"]) == 2),
                 None)
    if fixed is not None and fixed["value"] is not None:
        lines += [f"The experiment's own actuator (fixed K and J_s) reaches {fixed['value']:.4f} m/s on the same "
                  f"clutches: the co-design is {_pct(o['v_tcp'], fixed['value'])} faster.", ""]
    rows = []
    for front in ("clutch_torque", "spring_energy", "stiffness"):
        pts = sorted((p for p in s["pareto"] if p["front"] == front), key=lambda p: p["bound"])
        if pts:
            rows.append([front.replace("_", " "), " · ".join(f"{p['bound']:.3g} → {_f(p['v_tcp'], 3)}" for p in pts)])
    lines += ["Pareto fronts (the bound on the measure → the best final speed, motion and design optimised):", ""]
    lines += _table(["bounded measure", "bound → v_TCP [m/s]"], rows)
    lines += ["Actuator map: the best value of each actuator per horizon (same robot and motor limit; what reaches "
              "the link is bounded alike, the BSA's through its clutches, the SEA's and VSA's springs at the "
              "clutch capacity). Effort: the integral of the squared normalised inputs.", ""]
    pts = s["actuator_map"]
    win = winners(pts)
    for task, label in (("max_speed", "maximum speed [m/s]"), ("min_effort", "minimum effort at "
                                                                            f"{s['study']['target_speed']:g} m/s")):
        tfs = sorted({p["t_f"] for p in pts if p["task"] == task})
        header = [label, *[f"{t:g} s" for t in tfs]]
        table = []
        for name, (lab, _, _) in SERIES_STYLE.items():
            vals = {p["t_f"]: p["value"] for p in pts if p["actuator"] == name and p["task"] == task}
            if vals:
                table.append([lab, *[_f(vals.get(t), 3) for t in tfs]])
        table.append(["winner (margin)", *[f"{SERIES_STYLE[win[(task, t)][0]][0]} ({_pctm(win[(task, t)][1])})"
                                            if (task, t) in win else "–" for t in tfs]])
        lines += _table(header, table)
    lines += _claims(pts)
    return lines


def _at(horizons: list[float]) -> str:
    return f"at t_f = {', '.join(f'{t:g}' for t in horizons)} s" if horizons else "at no horizon"


def _claims(pts: list[dict]) -> list[str]:
    """The paper's follow-up claim (a BSA beats an SEA at low final times), read off the map's speeds."""
    speed = {(p["actuator"], p["t_f"]): p["value"] for p in pts if p["task"] == "max_speed" and p["value"] is not None}
    out = []
    for bsa in ("bsa_paper", "bsa_discovered"):
        for sea in ("sea_fixed", "sea_designed"):
            both = sorted(t for (a, t) in speed if a == bsa and (sea, t) in speed)
            if not both:
                continue
            wins = [t for t in both if speed[(bsa, t)] > speed[(sea, t)]]
            loses = [t for t in both if t not in wins]
            out.append(f"- {bsa} against {sea}: faster {_at(wins)}, slower {_at(loses)}.")
    if not out:
        return []
    return ["The paper's follow-up claim, that a BSA beats an SEA at low final times, against this map "
            "(maximum speed; these clutches):", "", *out, ""]


def robustness_section(s: dict) -> list[str]:
    """The Monte Carlo study (``bistiff robustness``, DIR/robustness)."""
    spec = s["spec"]
    set_ = ", ".join(f"{k} {v:g}" for k, v in spec.items()
                     if k not in ("samples", "seed") and isinstance(v, (int, float)) and not isinstance(v, bool) and v)
    if spec.get("motor_lag"):
        set_ += f" (the motor starting {'from rest' if spec.get('motor_start', 'rest') == 'rest' else 'settled'})"
    lines = ["## Robustness: the plan in closed loop over model and timing errors", "",
             f"`bistiff robustness` on `{s['name']}`: {spec['samples']} samples (seed {spec['seed']}) of {set_}; "
             f"success: v_TCP(t_f) at least {s['success_threshold']:.0%} of the nominal plan's "
             f"{s['open_loop']['v_tcp_nominal']:.4f} m/s (ideal clutches).", ""]
    names = NAMES.items()
    rows = [[name, *_robustness_cells(s[c])] for c, name in names if c in s]
    if "friction" in s:
        f = s["friction"]
        nominal = next(iter(f.values()))["v_tcp_nominal"]
        rows += [[f"{name}, friction clutches (of their nominal {nominal:.4f})", *_robustness_cells(f[c])]
                 for c, name in names if c in f]
    lines += _table(["controller", "mean [m/s]", "std", "p5", "p50", "p95", "success"], rows)
    if "oracle" in s:
        o = s["oracle"]
        lines += [f"Re-planned on each sample's true plant (same modes, bounds and limits; ideal clutches, no timing "
                  f"error): p5 {o['v_tcp_p5']:.4f} m/s = {o['v_tcp_p5'] / o['v_tcp_nominal']:.1%} of the nominal, "
                  f"success {o['success_rate']:.0%}. No controller of this plan's modes can beat its sample's "
                  "re-planned speed, so this bounds the table above. Each controller against it (v / v_re-planned, "
                  "same sample):", ""]
        lines += _table(["controller", "p5", "p50", "mean", "within 95 %"],
                        [[NAMES.get(c, c), f"{v['ratio_p5']:.1%}", f"{v['ratio_p50']:.1%}", f"{v['ratio_mean']:.1%}",
                          f"{v['success_rate']:.0%}"] for c, v in o["versus"].items()])
    return lines


def _robustness_cells(st: dict) -> list[str]:
    if not st["samples"]:
        return ["–"] * 5 + ["no sample"]
    return [*(_f(st[k], 4) for k in ("v_tcp_mean", "v_tcp_std", "v_tcp_p5", "v_tcp_p50", "v_tcp_p95")),
            f"{st['success_rate']:.0%}"]


def _pctm(m):
    return "alone" if m is None else f"{m:.0%}"


DEVIATIONS = """## Deviations and their reasons

- **Spring sign.** Eqs. (1) and (9) as printed make the spring push away from equilibrium; we use the
  restoring sign (README, tests `test_spring_restores`).
- **Unprinted parameters.** K (BSA), the centres of mass and the exact gravity set-up are not printed. With
  K = 100 Nm/rad the BSA's switching time and positive motor work come out within a fraction of a percent of the
  paper's, while the final speed is a few percent higher: the energy is the same, the speed it buys depends
  on the inertia distribution (centres of mass), which the paper does not give. We did not tune any
  parameter to meet a printed number; the sensitivity table shows how K and gravity move the result.
- **VSA.** The VSA problem is non-convex in the stiffness schedule. bistiff's VSA optimum (warm-started down
  from a longer horizon) is faster than the paper's and spends more positive motor work; from the rollout
  start it ends in a local optimum with about the paper's energy. Compared at equal positive work (the
  section above), the VSA is faster than the BSA at every budget; the paper's "comparable" held for its
  solutions, not for the optima. The VSA's motors also do negative work, which the BSA's do not.
- **Simulation 3.** Our friction run reaches a similar absolute speed to the paper's 2.7 m/s, which is a
  smaller fraction of our higher ideal speed. The cap on E_p,2 is physical: a 30 Nm brake cannot hold more
  than M²/(2K) = 4.5 J of static spring energy at K = 100 Nm/rad, so the brake slips before the launch.
"""


ANIMATIONS = (("sim1", "bsa_animation.gif"), ("sim1", "vsa_animation.gif"), ("sim3", "friction_animation.gif"))


def write_report(out: Path, wall_seconds: float | None = None) -> tuple[Path, Path]:
    """Write runs/report.md and a self-contained runs/report.html from the summaries in ``out``."""
    out = Path(out)
    s1, s2, s3 = _load(out, "sim1"), _load(out, "sim2"), _load(out, "sim3")
    lines = ["# bistiff: reproduction of Ossadnik et al., BSA, IROS 2022", ""]
    prov = (s1 or s2 or s3 or {}).get("provenance", {})
    if prov:
        lines += [f"bistiff {prov.get('bistiff')} at git `{prov.get('git_revision')}`, CasADi {prov.get('casadi')}, "
                  f"Ipopt {prov.get('ipopt')} (MUMPS), numpy {prov.get('numpy')}, scipy {prov.get('scipy')}, "
                  f"Python {prov.get('python')}, {prov.get('date')}"
                  + (f"; whole reproduction {wall_seconds:.0f} s." if wall_seconds else "."), ""]
    motions = [(d, f) for d, f in ANIMATIONS if (out / d / f).exists()]
    if motions:  # the motions first: what a reader looks at before the tables
        lines += ["## The motions", "", "Slowed down ten times; clutches coloured by state (coupled green, braked red, "
                  "slipping orange); the trace is the TCP's (`bistiff animate DIR` re-renders them).", ""]
        lines += [f"![{Path(f).stem}]({d}/{f})" for d, f in motions] + [""]
    lines += ["## Assumptions (where the paper is silent)", ""]
    lines += _table(["what", "assumption"], [[k, v] for k, v in ASSUMPTIONS.items()])
    sections, figures = _sections(out, s1, s2, s3)
    lines += sections
    lines += DEVIATIONS.splitlines() + [""]
    lines += ["## Figures", ""]
    present = [(d, f) for d, f in figures if (out / d / f"{f}.png").exists()]
    lines += [f"![{f}]({d}/{f}.png)" for d, f in present] + [""]
    md = "\n".join(lines)
    md_path, html_path = out / "report.md", out / "report.html"
    inlined = [(d, f"{f}.png") for d, f in present] + motions
    with atomic(md_path) as tmp:
        tmp.write_text(md)
    with atomic(html_path) as tmp:
        tmp.write_text(markdown_to_html(md, out, inlined))
    return md_path, html_path


def _sections(out: Path, s1: dict | None, s2: dict | None, s3: dict | None) -> tuple[list[str], list[tuple[str, str]]]:
    """The report's sections from the summaries there are, and the figures (folder, stem) they show."""
    lines: list[str] = []
    figures: list[tuple[str, str]] = []
    if s1:
        lines += sim1_section(s1)
        figures += [("sim1", f) for f in ("fig7_bsa", "fig8_vsa", "fig9_power", "fig10_work", "fig11_sketch")]
        if s1.get("equal_energy"):
            lines += energy_section(s1)
            figures.append(("sim1", "fig_energy_speed"))
    if s2:
        lines += sim2_section(s2)
        figures += [("sim2", f) for f in ("fig12_bsa", "fig12_vsa")]
    if s3:
        lines += sim3_section(s3)
        figures += [("sim3", f) for f in ("fig13_friction", "fig14_transitions", "sweep_heatmap")]
        if s3.get("plans"):
            figures.append(("sim3", "launches"))
            figures += [("sim3", f"sweep_heatmap_{plan}_{key}") for key, row in s3["plans"].items() for plan in row
                        if row[plan].get("sweep")]
    lines += discovery_section(out)
    sr = _load(out, "robustness")
    if sr:
        lines += robustness_section(sr)
        figures += [("robustness", f) for f in ("fig_speed_histograms", "fig_speed_histograms_friction",
                                                 "fig_one_factor")]
    sd = _load(out, "design")
    if sd:
        lines += design_section(sd)
        figures += [("design", f) for f in ("fig_pareto", "fig_actuator_map")]
    return lines, figures
