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


def finish(ax: Axes, ylabel: str, *, legend: bool = True, outside: bool = False) -> None:
    """Label, grid and (when there is something to show) legend of an axis.

    ``outside``: the legend right of the axes, where it cannot cover the data (the layout makes room).
    """
    name, bracket, unit = ylabel.rpartition(" [")
    ax.set_ylabel(f"{name}\n[{unit}" if bracket else ylabel)  # the unit on its own line: short axes keep it
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        if outside:
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, framealpha=0.8)
        else:
            ax.legend(loc="best", fontsize=8, framealpha=0.8)


def text_overlaps(fig: Figure, pad: float = 0.5) -> list[tuple[str, str]]:
    """Pairs of visible texts of a drawn figure whose boxes overlap (by more than ``pad`` pixels each way).

    Every text: titles, axis and tick labels, legend entries, annotations. Draws the figure (Agg) first.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ticks: set = set()
    shown = []
    for ax in fig.axes:  # tick labels: only those of ticks inside the view (the others are not drawn)
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            eps = 1e-9 * max(1.0, abs(hi - lo))
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                for lab in (tick.label1, tick.label2):
                    ticks.add(lab)
                    if ax.get_visible() and lab.get_visible() and lo - eps <= tick.get_loc() <= hi + eps:
                        shown.append(lab)
    for t in fig.findobj(Text):
        if t in ticks or not t.get_visible() or (t.axes is not None and not t.axes.get_visible()):
            continue
        shown.append(t)
    boxes = [(t.get_text(), t.get_window_extent(renderer).padded(-pad)) for t in shown if t.get_text().strip()]
    out = []
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i][1], boxes[j][1]
            if a.width > 0 and b.width > 0 and a.overlaps(b):
                out.append((boxes[i][0], boxes[j][0]))
    return out
