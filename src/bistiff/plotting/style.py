"""Shared look of the figures (one place for colours and sizes)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.transforms import Bbox

JOINT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
POS, NEG = "#2ca02c", "#d62728"


def figure(rows: int, cols: int = 1, *, width: float = 7.0, height: float = 2.2,
           sharex: bool | Literal["col", "row", "all", "none"] = True) -> tuple[Figure, np.ndarray]:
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


UNITLESS = ("samples", "number of", "count", "winner", "clutch", "mode", "sequence")  # counts and categories


def figure_problems(fig: Figure) -> list[str]:
    """What a reader of a drawn figure would stumble on, one line each (empty: none found).

    - a title: the figure's (``suptitle``) or one of its axes';
    - every axis with numeric tick labels has a label, with its unit in brackets (``time [s]``, ``[-]``,
      ``[%]``) unless it counts or names categories (``UNITLESS``); an axis that counts has integer ticks;
    - every legend entry is an artist with something drawn inside its axes, and no legend covers data
      (line vertices, bars, markers) of the axes it sits in;
    - no two texts overlap (``text_overlaps``) and none runs over the figure's edge.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    out = [f"texts overlap: {a!r} and {b!r}" for a, b in text_overlaps(fig)[:3]]  # draws the figure
    renderer = FigureCanvasAgg(fig).get_renderer()
    edge = fig.bbox.padded(1)
    for t in _named_texts(fig):
        box = t.get_window_extent(renderer)
        if box.width > 0 and not (edge.x0 <= box.x0 and box.x1 <= edge.x1 and edge.y0 <= box.y0 and box.y1 <= edge.y1):
            out.append(f"text runs over the figure's edge: {t.get_text()[:60]!r}")
    shown = [ax for ax in fig.axes if ax.get_visible() and _has_data(ax)]
    if not fig.get_suptitle().strip() and not any(
            ax.get_title().strip() for ax in fig.axes):
        out.append("no title: neither the figure nor any of its axes has one")
    for ax in shown:
        out += [f"{_name(ax)}: {p}" for p in _axis_problems(ax)]
        out += [f"{_name(ax)}: {p}" for p in _legend_problems(ax, ax.get_legend())]
    for leg in fig.legends:
        out += [f"figure legend: {p}" for ax in shown for p in _legend_problems(ax, leg, covers_only=True)]
    return out


def _named_texts(fig: Figure) -> list:
    """The texts a reader reads as words (titles, axis labels, legends, annotations), not tick labels."""
    out = [fig._suptitle] if fig._suptitle is not None else []  # type: ignore[attr-defined]
    out += [*fig.texts, *(t for leg in fig.legends for t in leg.get_texts())]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        out += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts]  # type: ignore[attr-defined]
        leg = ax.get_legend()
        if leg is not None:
            out += leg.get_texts()
    return [t for t in out if t.get_visible() and t.get_text().strip()]


def _name(ax: Axes) -> str:
    return f"axes {ax.get_title() or ax.get_ylabel().replace(chr(10), ' ') or '(untitled)'!r}"


def _has_data(ax: Axes) -> bool:
    return bool(ax.lines or ax.patches or ax.collections or ax.images)


def _axis_problems(ax: Axes) -> list[str]:
    out: list[str] = []
    if not ax.axison:  # a drawing (an automaton, a pose), not a plot
        return out
    for which, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
        labels = [t.get_text() for t in axis.get_ticklabels() if t.get_visible() and t.get_text().strip()]
        if not labels:
            continue  # no tick labels shown (a shared axis, a strip): nothing to name
        numeric = all(_is_number(t) for t in labels)
        text = axis.get_label_text().replace("\n", " ").strip()
        if not text and numeric:  # categories (``BSA 1``, ``SEA-DEC``) name themselves
            out.append(f"{which} axis has no label")
        elif numeric and "[" not in text and not any(w in text.lower() for w in UNITLESS):
            out.append(f"{which} axis label {text!r} has no unit in brackets")
        if numeric and any(w in text.lower() for w in ("samples", "number of", "count")):
            lo, hi = sorted(axis.get_view_interval())
            ticks = [v for v in axis.get_ticklocs() if lo - 1e-9 <= v <= hi + 1e-9]
            if any(abs(v - round(v)) > 1e-9 for v in ticks):
                out.append(f"{which} axis {text!r} counts but has fractional ticks {ticks}")
    return out


def _is_number(text: str) -> bool:
    """Whether a tick label shows a number (``0.15``, ``-2``, ``13%``, a power of ten in mathtext)."""
    t = text.replace("\u2212", "-").replace("$", "").replace("\\mathdefault", "").replace("{", "").replace("}", "")
    if "10^" in t:
        return True
    try:
        float(t.strip().rstrip("%"))
    except ValueError:
        return False
    return True


def _legend_problems(ax: Axes, leg: Legend | None, covers_only: bool = False) -> list[str]:
    if leg is None or not leg.get_visible():
        return []
    out = []
    if not covers_only:
        handles, labels = ax.get_legend_handles_labels()
        drawn = dict(zip(labels, handles, strict=True))
        for text in leg.get_texts():
            label = text.get_text()
            if label in drawn and not _inside(ax, drawn[label]) and not _style_key(ax, drawn[label]):
                out.append(f"legend entry {label!r} has nothing drawn in the axes")
    box = leg.get_window_extent().padded(-2)
    covered = sorted({str(a.get_label()) for a in (*ax.lines, *ax.patches, *ax.collections) if _covers(box, ax, a)})
    if covered:
        out.append(f"legend covers data: {covered[:4]}")
    return out


def _display_points(artist: Artist) -> np.ndarray:
    """An artist's drawn vertices in display coordinates (line segments densified)."""
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D

    if isinstance(artist, Line2D):
        xy = artist.get_transform().transform(artist.get_path().vertices)
        if artist.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
            s = np.linspace(0.0, 1.0, 12)[:, None, None]
            xy = (xy[:-1][None] * (1 - s) + xy[1:][None] * s).reshape(-1, 2)
        return xy
    if isinstance(artist, Collection):
        offsets = np.asarray(artist.get_offsets())
        if len(offsets) and artist.get_paths() and len(artist.get_paths()) == 1 and len(offsets) > 1:
            return artist.get_offset_transform().transform(offsets)  # markers (scatter)
        return np.concatenate([artist.get_transform().transform(p.vertices) for p in artist.get_paths()]
                              or [np.zeros((0, 2))])
    return np.zeros((0, 2))


def _covers(box: Bbox, ax: Axes, artist: Artist) -> bool:
    """Whether ``artist`` (of ``ax``) has a bar or a drawn point inside the display box ``box``."""
    from matplotlib.patches import Rectangle

    if not artist.get_visible():
        return False
    if isinstance(artist, Rectangle):  # a bar of a histogram or a bar chart
        r = artist.get_window_extent()
        return r.width > 0 and r.height > 0 and r.overlaps(box)
    xy = _display_points(artist)
    inside_axes = ax.bbox.padded(1)
    return any(inside_axes.contains(*p) and box.contains(*p) for p in xy[np.isfinite(xy).all(axis=1)])


def _style_key(ax: Axes, handle: Any) -> bool:
    """An empty line that keys a style (``ax.plot([], [], "k--", label="potential")``) drawn by other lines."""
    from matplotlib.lines import Line2D

    if not isinstance(handle, Line2D) or np.size(handle.get_xydata()) > 0:
        return False
    return any(np.size(ln.get_xydata()) > 0 and ln.get_linestyle() == handle.get_linestyle() and _inside(ax, ln)
               for ln in ax.lines)


def _inside(ax: Axes, handle: Any) -> bool:
    """Whether a legend's artist (a line, a collection, a bar container) has something drawn inside ``ax``."""
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D

    for part in getattr(handle, "patches", None) or getattr(handle, "lines", None) or [handle]:
        if isinstance(part, Line2D | Collection):
            xy = _display_points(part)
            if any(ax.bbox.padded(1).contains(*p) for p in xy[np.isfinite(xy).all(axis=1)]):
                return True
        elif part.get_window_extent().overlaps(ax.bbox):
            return True
    return False
