"""Simulation 1 like with like: the best speed against the budget of positive motor work, both actuators."""

from __future__ import annotations

from matplotlib.figure import Figure

from bistiff.plotting.style import JOINT_COLORS, figure, finish

__all__ = ["fig_energy_speed"]


def fig_energy_speed(eq: dict, paper: dict) -> Figure:
    """v_TCP(t_f) of each actuator's optimum against its replayed positive motor work, per budget.

    ``eq``: summary.json's ``equal_energy`` (its ``curve`` rows); ``paper``: the paper's two points.
    """
    fig, axes = figure(1, 1, width=8.0, height=3.8)
    ax = axes[0, 0]
    for colour, kind in zip(JOINT_COLORS, ("bsa", "vsa"), strict=False):
        rows = sorted((r for r in eq["curve"] if r["actuator"] == kind), key=lambda r: r["budget"])
        ax.plot([r["positive_work"] for r in rows], [r["replay_v_tcp"] for r in rows], "o-", color=colour,
                label=f"{kind.upper()}, bistiff (budget bounds the work)")
        ax.plot(paper[f"{kind}_energy"], paper[f"{kind}_v_tcp"], "s", color=colour, mfc="none", ms=9,
                label=f"{kind.upper()}, the paper")
    for start in eq.get("vsa_starts", ()):
        if not start["chosen"] and "positive_work" in start:
            ax.plot(start["positive_work"], start["v_tcp"], "D", color=JOINT_COLORS[1], mfc="none", ms=8,
                    label=f"VSA, a local optimum (bistiff's {start['start']} start)")
    for key, marker in (("vsa_at_bsa_work", "*"), ("bsa_at_vsa_work", "X")):
        r = eq[key]
        ax.plot(r["positive_work"], r["replay_v_tcp"], marker, color="k", ms=10,
                label=f"{r['actuator'].upper()} at the other's work")
    ax.set_xlabel("positive motor work [J]")
    ax.set_title("Sim. 1: the best $v_{TCP}(t_f)$ per budget of positive motor work")
    finish(ax, "$v_{TCP}(t_f)$ [m/s]", outside=True)
    return fig
