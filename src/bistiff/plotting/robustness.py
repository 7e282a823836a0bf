"""The robustness study's figures."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bistiff.control.steps import NAMES
from bistiff.plotting.style import figure, finish

__all__ = ["fig_histograms", "fig_one_factor", "FACTORS"]

LABELS = {**NAMES, "oracle": "re-planned on the true plant (bound)"}
COLOURS = {"open_loop": "#7f7f7f", "lqr_time": "#1f77b4", "lqr_state": "#d62728", "mpc": "#2ca02c"}


# each perturbation's axis: its name, its unit and the factor from the study's numbers (relative errors in
# per cent, times in milliseconds)
FACTORS = {"mass": ("link mass error", "%", 100.0), "inertia": ("link inertia error", "%", 100.0),
           "com": ("centre-of-mass error", "%", 100.0), "stiffness": ("spring stiffness error", "%", 100.0),
           "spring_inertia": ("spring inertia error", "%", 100.0), "torque_max": ("clutch capacity error", "%", 100.0),
           "x0_offset": ("initial angle offset", "rad", 1.0), "motor_lag": ("motor lag", "ms", 1e3),
           "noise": ("measurement noise", "state units", 1.0), "delay": ("feedback delay", "ms", 1e3),
           "clutch_latency": ("clutch latency", "ms", 1e3), "clutch_jitter": ("clutch switch offset", "ms", 1e3)}


def _legend_below(fig: Figure, axes: Sequence[Axes]) -> None:
    """One legend for the figure, below its panels (the title is above), where it covers no data."""
    seen: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center", ncols=min(4, len(seen)), fontsize=8)


def fig_histograms(speeds: dict[str, np.ndarray], nominal: float, suffix: str = "") -> Figure:
    """The final speed of every sample, per controller, with the nominal plan, 95 % of it and the p5."""
    from matplotlib.ticker import MaxNLocator

    # at least two panels' width: the title and the one-row legend below are as wide whatever the panels
    fig, axes = figure(1, len(speeds), width=3.6 * max(2, len(speeds)), height=3.3, sharex=False)
    lo = min(float(v.min()) for v in speeds.values())
    hi = max(float(v.max()) for v in speeds.values())
    bins = np.linspace(min(lo, 0.9 * nominal), max(hi, nominal) + 1e-9, 25)
    for ax, (name, v) in zip(axes[0], speeds.items(), strict=True):
        ax.hist(v, bins=bins, color="#1f77b4", alpha=0.8, label="samples")
        ax.axvline(nominal, color="k", lw=1, label="nominal plan")
        ax.axvline(0.95 * nominal, color="#d62728", lw=1, ls="--", label="95 % of the nominal plan")
        ax.axvline(float(np.percentile(v, 5)), color="#ff7f0e", lw=1, ls=":", label="5th percentile (p5)")
        ax.set_title(LABELS.get(name, name) + suffix, fontsize=9)
        ax.set_xlabel("$v_{TCP}(t_f)$ [m/s]")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        finish(ax, "number of samples", legend=False)
    _legend_below(fig, list(axes[0]))
    n = len(next(iter(speeds.values())))
    fig.suptitle(f"Final TCP speed of each of {n} sample{'' if n == 1 else 's'}, per controller{suffix}",
                 fontsize=10)
    return fig


def fig_one_factor(rows: list[dict], nominal: float) -> Figure:
    """Final speed against the size of each perturbation alone, per controller."""
    names = list(dict.fromkeys(r["factor"] for r in rows))
    cols = min(4, len(names))
    n_rows = -(-len(names) // cols)
    # at least three panels' width: the title and the legend below (every controller) are as wide whatever the panels
    fig, axes = figure(n_rows, cols, width=3.2 * max(3, cols), height=2.6, sharex=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        label, unit, scale = FACTORS.get(name, (f"{name} error", "-", 1.0))
        for c, colour in COLOURS.items():
            pts = sorted((r["error"] * scale, r["v_tcp"]) for r in rows if r["factor"] == name and r["controller"] == c)
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", ms=3, color=colour, label=LABELS[c])
        ax.axhline(0.95 * nominal, color="k", lw=0.8, ls="--", label="95 % of the nominal plan")
        ax.set_xlabel(f"{label} [{unit}]", fontsize=8)
        finish(ax, "$v_{TCP}(t_f)$ [m/s]", legend=False)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    _legend_below(fig, list(axes.ravel()[:len(names)]))
    fig.suptitle("Each perturbation alone: the final speed against its size, per controller", fontsize=10)
    return fig
