"""The design studies' figures: the Pareto fronts and the actuator map."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from bistiff.plotting.style import figure, finish

__all__ = ["fig_pareto", "fig_actuator_map", "SERIES_STYLE", "winners"]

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
        pts = sorted((p for p in points if p["front"] == front and p["ipopt_status"] in OK), key=lambda p: p["peak"])
        ax.plot([p["peak"] for p in pts], [p["v_tcp"] for p in pts], "o-", color="#1f77b4", ms=4, label="front")
        ax.plot([at_optimum[front]], [optimum["v_tcp"]], "*", color="#d62728", ms=12, label="co-design optimum")
        ax.set_xlabel(FRONT_LABELS[front])
        finish(ax, "$v_{TCP}(t_f)$ [m/s]")
    fig.suptitle("Pareto fronts of the co-design (each point: motion and design optimised under the bound)")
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


def fig_actuator_map(points: list[dict], target_speed: float) -> Figure:
    """Per task, each series' value over the horizons; the strip below says which wins and by how much."""
    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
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
        ax.set_title(TASK_LABELS[task] if task == "max_speed" else
                     f"minimum effort for $v_{{TCP}}(t_f)$ = {target_speed:g} m/s")
        finish(ax, "$v_{TCP}(t_f)$ [m/s]" if task == "max_speed" else "effort (normalised inputs) [s]",
               legend=col == 0)
        tfs = sorted(t for (k, t) in win if k == task)
        width = min(np.diff(tfs)) if len(tfs) > 1 else 0.1
        for t_f in tfs:
            name, margin = win[(task, t_f)]
            strip.bar(t_f, 1.0, width=0.9 * width, color=SERIES_STYLE[name][1])
            strip.text(t_f, 0.5, "–" if margin is None else f"{100 * margin:.0f}%", ha="center", va="center",
                       fontsize=7, color="white")
        strip.set_yticks([])
        strip.set_ylabel("winner", fontsize=8)
        strip.set_xlabel("$t_f$ [s] (strip: the winner's colour and its margin over the runner-up)")
    return fig
