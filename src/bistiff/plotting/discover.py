"""The mode-sequence discovery's figure: the best sequences' speeds over time and the best ten as bars."""

from __future__ import annotations

from matplotlib.figure import Figure

from bistiff.plotting.style import figure, finish
from bistiff.simulate.trajectory import Trajectory

__all__ = ["fig_sequences"]

PAPER_COLOUR, OTHER_COLOUR = "#d62728", "#1f77b4"


def fig_sequences(replays: list[tuple[str, Trajectory]], top: list[dict], paper: tuple[str, ...],
                  t_f: float) -> Figure:
    """The speeds of the sequences shown over time, and the best effective sequences as bars.

    ``replays``: (label, replay) of the sequences shown; ``top``: the best effective sequences' optima (their
    ``effective_sequence`` and ``v_tcp``); ``paper``: the paper's sequence (its bar red).
    """
    fig, axes = figure(1, 2, width=11.0, height=3.6, sharex=False)
    for label, tr in replays:
        axes[0, 0].plot(tr.t, tr["v_tcp"], label=f"{label}: {tr.final('v_tcp'):.3f} m/s")
    finish(axes[0, 0], "$v_{TCP}$ [m/s]", outside=False)
    axes[0, 0].set_xlabel("time [s]")
    axes[0, 1].barh(range(len(top)), [g["v_tcp"] for g in top],
                    color=[PAPER_COLOUR if tuple(g["effective_sequence"]) == paper else OTHER_COLOUR for g in top])
    axes[0, 1].set_yticks(range(len(top)), [" → ".join(g["effective_sequence"]) for g in top], fontsize=7)
    axes[0, 1].invert_yaxis()
    axes[0, 1].set_xlabel("$v_{TCP}(t_f)$ [m/s] (red: the paper's sequence)")
    finish(axes[0, 1], "effective sequence (best 10)", legend=False)
    fig.suptitle(f"mode-sequence discovery, t_f = {t_f:g} s")
    return fig
