"""Identification: a held-out recording's measured channels against the identified and the nominal model."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from bistiff.plotting.style import figure, finish

__all__ = ["fig_validation", "fig_excitation"]

UNITS = {"q": "rad", "theta": "rad", "psi": "rad", "dq": "rad/s", "dtheta": "rad/s", "dpsi": "rad/s",
         "tau_spring": "Nm"}


def fig_validation(rec: Any, channels: list[str], measured: np.ndarray, sims: dict[str, np.ndarray]) -> Figure:
    """Per channel: measured, simulated with the identified and the nominal values; below, the residuals."""
    fig, axes = figure(len(channels), 2, width=10.0, height=1.8, sharex=True)
    styles = {"identified": ("C0", "-"), "nominal": ("C3", "--")}
    for j, c in enumerate(channels):
        unit = UNITS[c.rstrip("0123456789")]
        ax, res = axes[j, 0], axes[j, 1]
        ax.plot(rec.t, measured[:, j], color="k", lw=1.0, label="measured")
        for name, sim in sims.items():
            colour, ls = styles[name]
            ax.plot(rec.t, sim[:, j], color=colour, ls=ls, lw=1.0, label=f"simulated, {name}")
            res.plot(rec.t, sim[:, j] - measured[:, j], color=colour, ls=ls, lw=1.0, label=name)
        finish(ax, f"{c} [{unit}]", legend=False)
        finish(res, f"{c} residual [{unit}]", legend=False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{rec.name}: held out, measured against simulated")
    handles, labels = axes[0, 0].get_legend_handles_labels()  # once, below the panels: inside, it covers data
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
    return fig


def fig_excitation(rec: Any) -> Figure:
    """The planned recording's commands: the motor velocities and the clutch mode, over time."""
    fig, axes = figure(2, 1, width=8.0, height=2.2)
    for i in range(rec.u.shape[1]):
        axes[0, 0].plot(rec.t, rec.u[:, i], lw=1.0, label=f"u{i + 1}")
    finish(axes[0, 0], "motor velocity command [rad/s]")
    names = sorted({m.name for m in rec.modes})
    axes[1, 0].step(rec.t, [names.index(m.name) for m in rec.modes], where="post", color="k", lw=1.0)
    axes[1, 0].set_yticks(range(len(names)), names)
    axes[1, 0].set_ylabel("clutch command")
    axes[1, 0].set_xlabel("time [s]")
    fig.suptitle("The excitation to record: motor commands and clutch schedule")
    return fig
