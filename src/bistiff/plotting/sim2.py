"""Figure 12: total potential (dashed) and kinetic (solid) energy per horizon, green to blue."""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from bistiff.plotting.style import figure, finish

__all__ = ["fig_energies"]


def fig_energies(cases: list, label: str) -> Figure:
    """Fig. 12: energies of the minimum-effort solutions over the horizons, one actuator."""
    fig, axes = figure(1, 1, width=7.0, height=3.6)
    ax = axes[0, 0]
    cmap = mpl.colors.LinearSegmentedColormap.from_list("gb", ["#2ca02c", "#1f3bb4"])
    tfs = [c.t_f for c in cases]
    norm = mpl.colors.Normalize(min(tfs), max(tfs))
    for c in cases:
        tr = c.replay
        col = cmap(norm(c.t_f))
        Ep = tr["E_gravity_potential"] - tr["E_gravity_potential"][0]
        for n in tr.names:
            if n.startswith("E_spring_potential_"):
                Ep = Ep + tr[n]
        Ek = tr["E_link_kinetic"] + tr["E_spring_kinetic"]
        ax.plot(tr.t, Ep, ls="--", color=col, lw=1.2)
        ax.plot(tr.t, Ek, ls="-", color=col, lw=1.2)
    sm = mpl.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="$t_f$ [s]", ticks=np.round(tfs, 1))
    ax.plot([], [], "k--", label="potential (springs + gravity)")
    ax.plot([], [], "k-", label="kinetic")
    ax.set_xlabel("time [s]")
    ax.set_title(f"{label}: min. effort for $v_{{TCP}}(t_f)$ = 3 m/s")
    finish(ax, "energy [J]")
    return fig
