"""Shared look of the figures (one place for colours and sizes)."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

JOINT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
POS, NEG = "#2ca02c", "#d62728"


def figure(rows: int, cols: int = 1, *, width: float = 7.0, height: float = 2.2,
           sharex: bool = True) -> tuple[Figure, np.ndarray]:
    """A Figure with a grid of axes (no pyplot: no backend is chosen, no global figure list is touched)."""
    fig = Figure(figsize=(width, height * rows), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def finish(ax: Axes, ylabel: str, *, legend: bool = True) -> None:
    """Label, grid and (when there is something to show) legend of an axis."""
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8, framealpha=0.8)
