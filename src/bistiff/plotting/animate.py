"""Animations of a motion: links, springs by their deflection, clutches by their state, the TCP's trace.

Also the TCP's speed, the time and the mode in a corner.

``frames`` draws from a table of named columns (a Trajectory's, or a states CSV read back by
``bistiff.engine.motion.read_states``) and the chain's geometry (its ``link_points``, the one forward
kinematics): RGB images on matplotlib's Agg canvas, and which of them is the launch instant (the fastest
TCP sample: the end of a throw). It writes nothing: ``bistiff.engine.motion`` turns the frames into files.
The motion is slowed down ``slowdown`` times (default 10: a 0.2 s throw lasts 2 s at 50 frames a second);
the corner says so.

Clutch colours: coupled (the spring drives the link, SEA) green, braked (the spring held to the frame, DEC)
red, slipping (a friction clutch with capacity that does not stick) orange, open grey. A spring is a wedge at
its joint spanning its deflection (the motor side against the link side), scaled by ``spring_scale``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

import bistiff.budget as budget
from bistiff.model.spatial import SpatialChainParams
from bistiff.params import ChainParams
from bistiff.plotting.view import points_function
from bistiff.plotting.view import reach as chain_reach

AnyChain = ChainParams | SpatialChainParams

__all__ = ["Frames", "frames", "still", "frame_plan", "clutch_states", "COLOURS", "MAX_FRAMES"]

COLOURS = {"coupled": "#2ca02c", "braked": "#d62728", "slipping": "#ff7f0e", "open": "#7f7f7f"}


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


MAX_FRAMES = 1000  # frames of one animation (20 s of video at 50 fps; about 300 MB of RGB at 320 x 320 px)


@dataclass(frozen=True)
class Frames:
    """The rendered frames of a motion (RGB, equal sizes), the launch frame's index and the frame rate.

    ``slowdown`` is the one drawn (raised from the one asked when the frames would exceed ``MAX_FRAMES``),
    ``requested`` the number of frames the asked slowdown would have drawn.
    """

    images: list[np.ndarray]
    launch: int
    fps: int
    slowdown: float
    requested: int


def _setup(pts: np.ndarray, n: int, reach: float, size: float, dpi: int, title: str) -> tuple[Any, ...]:
    """The figure, its static background drawn once, and the artists each frame moves."""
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
    art: dict[str, Any] = {"trace": ax.plot([], [], color="#1f77b4", lw=1, alpha=0.7)[0],
           "links": ax.plot([], [], color="#333333", lw=4, solid_capstyle="round", zorder=3)[0],
           "tcp": ax.plot([], [], "o", color="#1f77b4", ms=6, zorder=4)[0]}
    r = 0.08 * reach
    joints = [Circle((0, 0), 0.5 * r, zorder=5) for _ in range(n)]
    springs = [Wedge((0, 0), r, 0, 0, width=0.5 * r, alpha=0.6, zorder=2) for _ in range(n)]
    for p in (*joints, *springs):
        ax.add_patch(p)
    art["corner"] = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=8,
                            family="monospace")
    if title:
        ax.text(0.98, 0.02, title, transform=ax.transAxes, va="bottom", ha="right", fontsize=8)
    for i, (state, colour) in enumerate(COLOURS.items()):  # the clutch colours, each in its own
        ax.text(0.02 + 0.13 * i, 0.02, state, transform=ax.transAxes, va="bottom", ha="left", fontsize=7,
                color=colour, weight="bold")
    moving = [art["trace"], art["links"], art["tcp"], *joints, *springs, art["corner"]]
    for a in moving:  # drawn over a background rendered once (blitting: the static text costs once)
        a.set_animated(True)
    canvas.draw()
    return canvas, ax, canvas.copy_from_bbox(fig.bbox), art, joints, springs, moving


def _pose(art: dict[str, Any], joints: list, springs: list, pts: np.ndarray, q: np.ndarray, k: int,
          states: list[str], deflections: list, spring_scale: float) -> None:
    """The moving artists at sample k: links, TCP and its trace, joints coloured by clutch, spring wedges."""
    p = pts[k]
    art["links"].set_data(p[:, 0], p[:, 1])
    art["tcp"].set_data([p[-1, 0]], [p[-1, 1]])
    art["trace"].set_data(pts[:k + 1, -1, 0], pts[:k + 1, -1, 1])
    phi = np.cumsum(q[k])
    for j in range(len(joints)):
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


def frame_plan(duration: float, fps: int, slowdown: float, max_frames: int = MAX_FRAMES) -> tuple[int, float, int]:
    """(frames drawn, slowdown drawn, frames asked) of a motion of ``duration`` seconds.

    At most ``max_frames``: a longer animation is drawn faster (a higher slowdown would need more frames).
    """
    asked = max(2, int(round(duration * slowdown * fps)) + 1)
    if asked <= max_frames:
        return asked, slowdown, asked
    return max_frames, slowdown * (max_frames - 1) / (asked - 1), asked


def _geometry(cols: Mapping[str, np.ndarray], chain: AnyChain, name: str) -> tuple[np.ndarray, ...]:
    """Times, link angles, the chain's points per sample (joints, TCP: ``plotting.view``), TCP speed, reach."""
    t = np.asarray(cols["t"], float)
    n = chain.n
    if t.size < 2 or not all(f"q{j + 1}" in cols for j in range(n)):
        raise ValueError(f"{name}: the states need t and q1..q{n} with two samples or more")
    q = np.column_stack([cols[f"q{j + 1}"] for j in range(n)])
    points = points_function(chain)
    pts = np.array([np.asarray(points(qk)).T for qk in q])  # (samples, n + 1, 2): joints, TCP
    speed = np.asarray(cols.get("v_tcp", np.zeros_like(t)), float)
    return t, q, pts, speed, np.asarray(chain_reach(chain))


def still(cols: Mapping[str, np.ndarray], modes: Sequence[str], chain: AnyChain, *, spring_scale: float = 3.0,
          title: str = "", size: float = 4.0, name: str = "motion") -> Figure:
    """The launch instant (the fastest TCP sample) as a figure of its own, for papers: vector or any dpi."""
    t, q, pts, speed, reach = _geometry(cols, chain, name)
    n = chain.n
    k = int(np.argmax(speed))
    canvas, ax, _, art, joints, springs, moving = _setup(pts, n, float(reach), size, 100, title)
    _pose(art, joints, springs, pts, q, k, clutch_states(cols, modes, n, k),
          [_deflection(cols, j) for j in range(n)], spring_scale)
    art["corner"].set_text(f"t = {t[k]:.3f} s\n{modes[k] if modes else ''}\nv_TCP = {speed[k]:.2f} m/s")
    ax.set_position((0.02, 0.02, 0.96, 0.90))  # room for the title
    ax.set_title(f"{title + ': ' if title else ''}the launch instant", fontsize=9)
    for a in moving:  # drawn with the rest: a still is no animation
        a.set_animated(False)
    return canvas.figure


def frames(cols: Mapping[str, np.ndarray], modes: Sequence[str], chain: AnyChain, *, fps: int = 50,
           slowdown: float = 10.0, spring_scale: float = 3.0, title: str = "", size: float = 4.0,
           dpi: int = 80, name: str = "motion", max_frames: int = MAX_FRAMES,
           progress: Callable[[int, int], None] | None = None) -> Frames:
    """The frames of a motion (module docstring); ``name`` names it in errors.

    At most ``max_frames`` (``frame_plan``); ``progress(done, total)`` every 100 frames; the run's budget
    (``bistiff.budget``) is checked at every frame.
    """
    t, q, pts, speed, reach = _geometry(cols, chain, name)
    n = chain.n
    n_frames, slowdown, asked = frame_plan(float(t[-1] - t[0]), fps, slowdown, max_frames)
    frame_t = np.linspace(t[0], t[-1], n_frames)
    launch = int(np.argmax(speed))
    frame_t = np.union1d(frame_t, [t[launch]])
    canvas, ax, background, art, joints, springs, moving = _setup(pts, n, float(reach), size, dpi, title)
    deflections = [_deflection(cols, j) for j in range(n)]

    def draw(tk: float) -> np.ndarray:
        k = max(min(int(np.searchsorted(t, tk, side="right")) - 1, t.size - 1), 0)
        _pose(art, joints, springs, pts, q, k, clutch_states(cols, modes, n, k), deflections, spring_scale)
        art["corner"].set_text(f"t = {t[k]:.3f} s  (x{slowdown:g} slower)\n{modes[k] if modes else ''}\n"
                               f"v_TCP = {speed[k]:.2f} m/s")
        canvas.restore_region(background)
        for a in moving:
            ax.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    images = []
    for i, tk in enumerate(frame_t):
        budget.check("rendering an animation")
        images.append(draw(tk))
        if progress is not None and (i + 1) % 100 == 0:
            progress(i + 1, frame_t.size)
    return Frames(images=images, launch=int(np.searchsorted(frame_t, t[launch])), fps=fps, slowdown=slowdown,
                  requested=asked)
