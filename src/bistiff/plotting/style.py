"""Shared look of the figures (one place for colours and sizes)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402

JOINT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
POS, NEG = "#2ca02c", "#d62728"


def figure(rows: int, cols: int = 1, *, width: float = 7.0, height: float = 2.2, sharex: bool = True):
    fig, axes = plt.subplots(rows, cols, figsize=(width, height * rows), sharex=sharex, squeeze=False,
                             layout="constrained")
    return fig, axes


def finish(ax, ylabel: str, *, legend: bool = True):
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8, framealpha=0.8)
