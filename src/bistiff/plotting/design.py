"""The design studies' figures: the Pareto fronts and the actuator map."""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from bistiff.plotting.style import figure, finish

__all__ = ["fig_pareto", "fig_actuator_map", "SERIES_STYLE", "winners", "unreached"]

OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FRONT_LABELS = {"clutch_torque": "peak clutch torque [Nm]", "spring_energy": "peak spring energy [J]",
                "stiffness": "largest stiffness $K_i$ [Nm/rad]"}
SERIES_STYLE = {  # label, colour, line style
    "bsa_paper": ("BSA, paper's sequence", "#d62728", "-"),
    "bsa_discovered": ("BSA, best sequence (<= 2 stages)", "#ff7f0e", "--"),
    "sea_fixed": ("SEA, fixed K", "#1f77b4", "-"),
    "sea_designed": ("SEA, co-optimised K", "#17becf", "--"),
    "vsa": ("VSA", "#2ca02c", "-"),
    "rigid": ("rigid (velocity source)", "#7f7f7f", ":"),
}
TASK_LABELS = {"max_speed": "maximum $v_{TCP}(t_f)$ [m/s]", "min_effort": "minimum effort at the target speed"}


def fig_pareto(points: list[dict], optimum: dict) -> Figure:
    """Final speed against each bounded measure (the epsilon-constraint fronts), the optimum marked."""
    fronts = [f for f in FRONT_LABELS if any(p["front"] == f for p in points)]
    fig, axes = figure(1, max(1, len(fronts)), width=4.0 * max(1, len(fronts)), height=3.4, sharex=False)
    peaks = optimum.get("peaks") or {}
    at_optimum = {"clutch_torque": max([*peaks.get("brake_torque", [0.0]), *peaks.get("coupling_torque", [0.0])]),
                  "spring_energy": max(peaks.get("spring_energy", [0.0])),
                  "stiffness": max(optimum.get("stiffness") or [np.nan])}
    for ax, front in zip(axes[0], fronts, strict=False):
        # the optimum is a point of every front (its own peak bounds it), so the front is drawn through it
        pts = sorted([(p["peak"], p["v_tcp"]) for p in points if p["front"] == front and p["ipopt_status"] in OK]
                     + [(at_optimum[front], optimum["v_tcp"])])
        ax.plot(*zip(*pts, strict=True), "o-", color="#1f77b4", ms=4, label=f"front ({len(pts)} points)")
        ax.plot([at_optimum[front]], [optimum["v_tcp"]], "*", color="#d62728", ms=12, label="co-design optimum")
        ax.set_xlabel(FRONT_LABELS[front])
        finish(ax, "$v_{TCP}(t_f)$ [m/s]")
    title = "Pareto fronts of the co-design (each point: motion and design optimised under the bound)"
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=10)  # ~11 characters an inch
    return fig


def winners(points: list[dict]) -> dict[tuple[str, float], tuple[str, float | None]]:
    """Per (task, t_f): the best series and its margin over the runner-up (relative; None if alone)."""
    out = {}
    for task in ("max_speed", "min_effort"):
        for t_f in sorted({p["t_f"] for p in points if p["task"] == task}):
            vals = [(p["value"], p["actuator"]) for p in points if p["task"] == task and p["t_f"] == t_f
                    and p["value"] is not None]
            if not vals:
                continue
            vals.sort(reverse=task == "max_speed")
            margin = None if len(vals) < 2 else abs(vals[0][0] - vals[1][0]) / abs(vals[1][0])
            out[(task, t_f)] = (vals[0][1], margin)
    return out


def unreached(points: list[dict], task: str) -> dict[str, float | None]:
    """Per series with a horizon where it has no value: the first horizon it reaches (None: none)."""
    out: dict[str, float | None] = {}
    for name in SERIES_STYLE:
        mine = sorted((p["t_f"], p["value"]) for p in points if p["actuator"] == name and p["task"] == task)
        if mine and any(v is None for _, v in mine):
            out[name] = next((t for t, v in mine if v is not None), None)
    return out


def _unreached_note(points: list[dict], task: str) -> str:
    """What a panel leaves out: the series that never reach the task, and those that reach it only later."""
    miss = unreached(points, task)
    lines = []
    never = [SERIES_STYLE[k][0] for k, t in miss.items() if t is None]
    if never:
        lines.append(f"out of reach at every $t_f$: {'; '.join(never)}")
    for t in sorted({t for t in miss.values() if t is not None}):
        names = "; ".join(SERIES_STYLE[k][0] for k, v in miss.items() if v == t)
        lines.append(f"reached only from $t_f$ = {t:g} s: {names}")
    return "\n".join(textwrap.fill(line, 70) for line in lines)


def fig_actuator_map(points: list[dict], target_speed: float) -> Figure:
    """Per task, each series' value over the horizons; the strip below says which wins and by how much."""
    fig = Figure(figsize=(11.0, 5.2), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(5, 1))
    win = winners(points)
    for col, task in enumerate(("max_speed", "min_effort")):
        ax = fig.add_subplot(grid[0, col])
        strip = fig.add_subplot(grid[1, col], sharex=ax)
        for name, (label, colour, ls) in SERIES_STYLE.items():
            pts = sorted((p for p in points if p["actuator"] == name and p["task"] == task and p["value"] is not None),
                         key=lambda p: p["t_f"])
            if pts:
                ax.plot([p["t_f"] for p in pts], [p["value"] for p in pts], marker="o", ms=3, ls=ls, color=colour,
                        label=label)
        if task == "min_effort":
            ax.set_yscale("log")
        title = (TASK_LABELS[task] if task == "max_speed" else
                 f"minimum effort for $v_{{TCP}}(t_f)$ = {target_speed:g} m/s")
        note = _unreached_note(points, task)
        ax.set_title(title + (f"\n{note}" if note else ""), fontsize=9)
        finish(ax, "$v_{TCP}(t_f)$ [m/s]" if task == "max_speed" else "effort (normalised inputs) [s]",
               legend=False)
        ax.tick_params(labelbottom=False)  # t_f is read off the strip below
        tfs = sorted(t for (k, t) in win if k == task)
        width = min(np.diff(tfs)) if len(tfs) > 1 else 0.1
        for t_f in tfs:
            name, margin = win[(task, t_f)]
            strip.bar(t_f, 1.0, width=0.9 * width, color=SERIES_STYLE[name][1])
            strip.text(t_f, 0.5, "–" if margin is None else f"{100 * margin:.0f}%", ha="center", va="center",
                       fontsize=7, color="white")
        strip.set_yticks([])
        strip.set_ylabel("winner", fontsize=8)
        strip.set_xlabel("$t_f$ [s]; strip: the winner (its colour) and its margin over the runner-up", fontsize=8)
    handles = [Line2D([], [], color=c, ls=ls, marker="o", ms=3, label=lab) for lab, c, ls in SERIES_STYLE.values()]
    fig.legend(handles=handles, loc="outside upper center", ncols=3, fontsize=8)
    return fig
