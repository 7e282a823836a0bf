"""Animations of a motion: links, springs by their deflection, clutches by their state, the TCP's trace.

Also the TCP's speed, the time and the mode in a corner.

``animate`` draws from a table of named columns (a Trajectory's, or a states CSV read back by
``read_states``) and the chain's geometry; it writes ``STEM.gif`` always (matplotlib's Agg canvas and
pillow), ``STEM.mp4`` when an ffmpeg is found (the PATH's or the imageio-ffmpeg wheel's), and
``STEM_launch.png``, the frame at the launch instant (the fastest TCP sample: the end of a throw), for papers.
The motion is slowed down ``slowdown`` times (default 10: a 0.2 s throw lasts 2 s at 50 frames a second);
the corner says so.

Clutch colours: coupled (the spring drives the link, SEA) green, braked (the spring held to the frame, DEC)
red, slipping (a friction clutch with capacity that does not stick) orange, open grey. A spring is a wedge at
its joint spanning its deflection (the motor side against the link side), scaled by ``spring_scale``.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

from bistiff.params import ChainParams, LinkParams

__all__ = ["animate", "read_states", "clutch_states", "write_animations", "rerender", "COLOURS", "MANIFEST"]

COLOURS = {"coupled": "#2ca02c", "braked": "#d62728", "slipping": "#ff7f0e", "open": "#7f7f7f"}


def read_states(path: str | Path) -> tuple[dict[str, np.ndarray], list[str]]:
    """A states CSV (``states.csv``, ``*_states.csv``) as columns of floats and the mode column."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path}: no samples")
    modes = [r.get("mode", "") for r in rows]
    cols: dict[str, np.ndarray] = {}
    for key in rows[0]:
        if key == "mode":
            continue
        try:
            cols[key] = np.array([float(r[key]) for r in rows])
        except ValueError:
            continue  # a text column
    return cols, modes


def clutch_states(cols: Mapping[str, np.ndarray], modes: Sequence[str], n: int, k: int) -> list[str]:
    """The state of each joint's clutch pair at sample k (module docstring's names)."""
    from bistiff.hybrid.modes import clutch_names

    names = clutch_names(n)
    if f"stick_{names[0]}" in cols:  # the friction model: which clutch sticks, which slips
        out = []
        for j in range(n):
            brake, coupling = names[2 * j], names[2 * j + 1]
            if cols[f"stick_{coupling}"][k] > 0.5:
                out.append("coupled")
            elif cols[f"stick_{brake}"][k] > 0.5:
                out.append("braked")
            elif cols[f"M_{brake}"][k] > 0 or cols[f"M_{coupling}"][k] > 0:
                out.append("slipping")
            else:
                out.append("open")
        return out
    parts = modes[k].split("-") if modes and modes[k] else []
    if len(parts) != n:  # no clutches (VSA, SEA, rigid): the spring always drives the link
        return ["coupled"] * n
    return ["coupled" if p == "SEA" else "braked" if p == "DEC" else "open" for p in parts]


def _deflection(cols: Mapping[str, np.ndarray], j: int) -> np.ndarray | None:
    """Joint j's spring deflection (motor side minus spring output), or None without a spring."""
    theta = cols.get(f"theta{j + 1}")
    if theta is None:
        return None
    out = cols.get(f"psi{j + 1}", cols.get(f"q{j + 1}"))
    return None if out is None else theta - out


def _points(chain: ChainParams, q: np.ndarray) -> np.ndarray:
    """The n + 1 points base, inner joints, TCP of the chain at angles q."""
    phi = np.cumsum(q)
    pts = [np.zeros(2)]
    for link, a in zip(chain.links, phi, strict=True):
        pts.append(pts[-1] + link.length * np.array([np.sin(a), -np.cos(a)]))
    return np.array(pts)


def animate(cols: Mapping[str, np.ndarray], modes: Sequence[str], chain: ChainParams, stem: str | Path, *,
            fps: int = 50, slowdown: float = 10.0, spring_scale: float = 3.0, title: str = "",
            size: float = 4.0, dpi: int = 80) -> dict[str, Path]:
    """Write STEM.gif, STEM_launch.png and (with ffmpeg) STEM.mp4 of a motion; returns the paths written."""
    from PIL import Image

    stem = Path(stem)
    t = np.asarray(cols["t"], float)
    n = chain.n
    if t.size < 2 or not all(f"q{j + 1}" in cols for j in range(n)):
        raise ValueError(f"{stem.name}: the states need t and q1..q{n} with two samples or more")
    q = np.column_stack([cols[f"q{j + 1}"] for j in range(n)])
    pts = np.array([_points(chain, qk) for qk in q])
    speed = cols.get("v_tcp", np.zeros_like(t))
    reach = sum(lk.length for lk in chain.links)
    n_frames = max(2, int(round((t[-1] - t[0]) * slowdown * fps)) + 1)
    frame_t = np.linspace(t[0], t[-1], n_frames)
    launch = int(np.argmax(speed))
    frame_t = np.union1d(frame_t, [t[launch]])

    fig = Figure(figsize=(size, size), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
    lo, hi = pts.reshape(-1, 2).min(axis=0), pts.reshape(-1, 2).max(axis=0)  # the motion's extent, squared up
    mid, half = 0.5 * (lo + hi), 0.5 * max(hi - lo) + 0.25 * reach
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.plot([-0.08 * reach, 0.08 * reach], [0, 0], color="k", lw=3)  # the frame the base hangs from
    trace, = ax.plot([], [], color="#1f77b4", lw=1, alpha=0.7)
    links, = ax.plot([], [], color="#333333", lw=4, solid_capstyle="round", zorder=3)
    tcp, = ax.plot([], [], "o", color="#1f77b4", ms=6, zorder=4)
    r = 0.08 * reach
    joints = [Circle((0, 0), 0.5 * r, zorder=5) for _ in range(n)]
    springs = [Wedge((0, 0), r, 0, 0, width=0.5 * r, alpha=0.6, zorder=2) for _ in range(n)]
    for p in (*joints, *springs):
        ax.add_patch(p)
    corner = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=8, family="monospace")
    if title:
        ax.text(0.98, 0.02, title, transform=ax.transAxes, va="bottom", ha="right", fontsize=8)
    for i, (state, colour) in enumerate(COLOURS.items()):  # the clutch colours, each in its own
        ax.text(0.02 + 0.13 * i, 0.02, state, transform=ax.transAxes, va="bottom", ha="left", fontsize=7,
                color=colour, weight="bold")
    deflections = [_deflection(cols, j) for j in range(n)]
    moving = [trace, links, tcp, *joints, *springs, corner]
    for a in moving:  # drawn over a background rendered once (blitting: the static text costs once)
        a.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def draw(tk: float) -> np.ndarray:
        k = min(int(np.searchsorted(t, tk, side="right")) - 1, t.size - 1)
        k = max(k, 0)
        p = pts[k]
        links.set_data(p[:, 0], p[:, 1])
        tcp.set_data([p[-1, 0]], [p[-1, 1]])
        trace.set_data(pts[:k + 1, -1, 0], pts[:k + 1, -1, 1])
        states = clutch_states(cols, modes, n, k)
        phi = np.cumsum(q[k])
        for j in range(n):
            joints[j].center = tuple(p[j])
            joints[j].set_facecolor(COLOURS[states[j]])
            d = deflections[j]
            springs[j].set_center(tuple(p[j]))
            if d is None:
                springs[j].set_visible(False)
                continue
            along = np.degrees(phi[j]) - 90.0  # the link's direction, degrees from +x
            span = np.degrees(spring_scale * d[k])
            springs[j].set_theta1(along + min(0.0, span))
            springs[j].set_theta2(along + max(0.0, span))
            springs[j].set_facecolor(COLOURS[states[j]])
        corner.set_text(f"t = {t[k]:.3f} s  (x{slowdown:g} slower)\n{modes[k] if modes else ''}\n"
                        f"v_TCP = {speed[k]:.2f} m/s")
        canvas.restore_region(background)
        for a in moving:
            ax.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    images = [draw(tk) for tk in frame_t]
    written: dict[str, Path] = {}
    launch_png = stem.with_name(stem.name + "_launch.png")  # each file written aside, then renamed into place
    Image.fromarray(images[int(np.searchsorted(frame_t, t[launch]))]).save(_aside(launch_png), format="PNG")
    written["launch_png"] = _into_place(launch_png)
    gif = stem.with_suffix(".gif")
    frames = [Image.fromarray(im).quantize(colors=64, method=Image.Quantize.FASTOCTREE) for im in images]
    frames[0].save(_aside(gif), format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(round(1000 / fps)), loop=0, optimize=False)
    written["gif"] = _into_place(gif)
    ffmpeg = find_ffmpeg()
    if ffmpeg:
        mp4 = stem.with_suffix(".mp4")
        h, w = images[0].shape[:2]
        h2, w2 = h - h % 2, w - w % 2
        proc = subprocess.run([ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s",
                               f"{w2}x{h2}", "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-f", "mp4",
                               str(_aside(mp4))],
                              input=b"".join(im[:h2, :w2].tobytes() for im in images), capture_output=True)
        if proc.returncode == 0:
            written["mp4"] = _into_place(mp4)
        else:
            _aside(mp4).unlink(missing_ok=True)
    return written


def find_ffmpeg() -> str | None:
    """An ffmpeg executable: the PATH's, else the imageio-ffmpeg wheel's (a static build), else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        return None


def _aside(path: Path) -> Path:
    return path.with_name(path.name + ".part")


def _into_place(path: Path) -> Path:
    _aside(path).replace(path)
    return path


MANIFEST = "animations.json"


def write_animations(folder: str | Path, entries: Sequence[tuple[str, str, ChainParams, str]],
                     **options: Any) -> list[dict]:
    """Animate each (stem, states CSV, chain, title) of ``folder`` and record them in ``animations.json``.

    The manifest (the states file, the chain, the title) is what ``bistiff animate DIR`` re-renders from. The
    states are read back from the CSV just written, so a re-render draws exactly what the run drew.
    """
    import json
    from dataclasses import asdict

    folder = Path(folder)
    done = []
    for stem, states, chain, title in entries:
        cols, modes = read_states(folder / states)
        files = animate(cols, modes, chain, folder / stem, title=title, **options)
        done.append({"stem": stem, "states": states, "title": title, "chain": asdict(chain),
                     "files": sorted(p.name for p in files.values())})
    (folder / MANIFEST).write_text(json.dumps({"animations": done}, indent=2))
    return done


def rerender(folder: str | Path, **options: Any) -> list[dict]:
    """Re-render every animation a folder's ``animations.json`` lists (``bistiff animate DIR``)."""
    import json

    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise ValueError(f"{folder}: no {MANIFEST} (run, simulate, reproduce and discover write one beside their "
                         "states CSVs)")
    entries = []
    for e in json.loads(path.read_text())["animations"]:
        c = e["chain"]
        chain = ChainParams(links=tuple(LinkParams(**{k: v for k, v in lk.items() if k != "label"})
                                        for lk in c["links"]), gravity=c["gravity"])
        if not (folder / e["states"]).is_file():
            raise ValueError(f"{folder / e['states']}: missing (listed in {MANIFEST})")
        entries.append((e["stem"], e["states"], chain, e["title"]))
    return write_animations(folder, entries, **options)
