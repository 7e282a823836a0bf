"""The robustness study's figures."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from bistiff.plotting.style import figure, finish

__all__ = ["fig_histograms", "fig_one_factor"]

LABELS = {"open_loop": "open loop", "lqr_time": "LQR, time-triggered clutches",
          "lqr_state": "LQR, state-triggered clutches", "oracle": "re-planned on the true plant (bound)"}


def fig_histograms(speeds: dict[str, np.ndarray], nominal: float, suffix: str = "") -> Figure:
    """The final speed of every sample, per controller, with the nominal plan and the 95 % line."""
    fig, axes = figure(1, len(speeds), width=3.6 * len(speeds), height=3.0, sharex=False)
    lo = min(float(v.min()) for v in speeds.values())
    hi = max(float(v.max()) for v in speeds.values())
    bins = np.linspace(min(lo, 0.9 * nominal), max(hi, nominal) + 1e-9, 25)
    for ax, (name, v) in zip(axes[0], speeds.items(), strict=True):
        ax.hist(v, bins=bins, color="#1f77b4", alpha=0.8)
        ax.axvline(nominal, color="k", lw=1, label="nominal plan")
        ax.axvline(0.95 * nominal, color="#d62728", lw=1, ls="--", label="95 %")
        ax.axvline(float(np.percentile(v, 5)), color="#ff7f0e", lw=1, ls=":", label="p5")
        ax.set_title(LABELS.get(name, name) + suffix, fontsize=9)
        ax.set_xlabel("$v_{TCP}(t_f)$ [m/s]")
        finish(ax, "samples", legend=name == next(iter(speeds)))
    return fig


def fig_one_factor(rows: list[dict], nominal: float) -> Figure:
    """Final speed against the size of each perturbation alone, per controller."""
    names = list(dict.fromkeys(r["factor"] for r in rows))
    cols = min(4, len(names))
    n_rows = -(-len(names) // cols)
    fig, axes = figure(n_rows, cols, width=3.2 * cols, height=2.6, sharex=False)
    colours = {"open_loop": "#7f7f7f", "lqr_time": "#1f77b4", "lqr_state": "#d62728"}
    for ax, name in zip(axes.ravel(), names, strict=False):
        for c, colour in colours.items():
            pts = sorted((r["error"], r["v_tcp"]) for r in rows if r["factor"] == name and r["controller"] == c)
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", ms=3, color=colour, label=LABELS[c])
        ax.axhline(0.95 * nominal, color="k", lw=0.8, ls="--")
        ax.set_xlabel(f"{name} error", fontsize=8)
        finish(ax, "$v_{TCP}(t_f)$ [m/s]", legend=name == names[0])
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    return fig
