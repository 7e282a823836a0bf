"""The paper's figures 7-11 (Simulation 1) from replayed trajectories and optimal-control results."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.result import OcpResult
from bistiff.plotting.style import JOINT_COLORS, NEG, POS, figure, finish
from bistiff.simulate.trajectory import Trajectory

__all__ = ["fig_bsa", "fig_vsa", "fig_power", "fig_work", "fig_sketch", "plot_energies"]


def _controls(ax: Axes, res: OcpResult, names: list[str], scale: float = 1.0, unit: str = "rad/s",
              label: str = "motor velocity") -> None:
    c = res.controls()
    for i, nm in enumerate(names):
        ax.step(c.times, np.append(c.values[:, i], c.values[-1, i]) * scale, where="post",
                color=JOINT_COLORS[i % len(JOINT_COLORS)], label=nm)
    finish(ax, f"{label} [{unit}]")


def _switch_lines(axes: np.ndarray, res: OcpResult) -> None:
    for t in res.switch_times:
        for ax in axes:
            ax.axvline(t, color="k", ls=":", lw=1)


def plot_energies(ax: Axes, tr: Trajectory, n: int, *, title_prefix: str = "") -> None:
    """Kinetic, spring-potential (per joint) and gravity-potential energy over time on ``ax``."""
    ax.plot(tr.t, tr["E_link_kinetic"] + tr["E_spring_kinetic"], color="k", label="$E_k$ (kinetic)")
    for i in range(n):
        ax.plot(tr.t, tr[f"E_spring_potential_{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], ls="--",
                label=f"$E_{{p,{i + 1}}}$ (spring {i + 1})")
    ax.plot(tr.t, tr["E_gravity_potential"] - tr["E_gravity_potential"][0], color="0.5", ls="-.",
            label="gravity potential (rel. start)")
    finish(ax, "energy [J]")


def fig_bsa(res: OcpResult, tr: Trajectory, system: System) -> Figure:
    """Fig. 7: motor velocities, clutch modes, energies."""
    fig, axes = figure(3)
    a0, a1, a2 = axes[:, 0]
    _controls(a0, res, [f"$\\dot\\theta_{i + 1}$" for i in range(system.n)])
    for i in range(system.n):  # joint i's clutch steps between 2 i (DEC) and 2 i + 1 (SEA): evenly spaced ticks
        state = np.array([1.0 if isinstance(m, Mode) and m.clutches[i] is Clutch.SEA else 0.0 for m in tr.mode])
        a1.step(tr.t, state + 2 * i, where="post", color=JOINT_COLORS[i % len(JOINT_COLORS)])
    a1.set_yticks([y + 2 * i for i in range(system.n) for y in (0, 1)],
                  [f"{lab} {i + 1}" for i in range(system.n) for lab in ("DEC", "SEA")], fontsize=8)
    a1.set_ylim(-0.5, 2 * system.n - 0.5)
    finish(a1, "clutch mode", legend=False)
    plot_energies(a2, tr, system.n)
    a2.set_xlabel("time [s]")
    _switch_lines(axes[:, 0], res)
    switches = ", ".join(f"{t:.4f}" for t in res.switch_times)
    fig.suptitle(f"BSA, max. end-link velocity: $v_{{TCP}}$ = {res.v_tcp:.3f} m/s, "
                 f"switches at {switches} s" if res.switch_times else "BSA")
    return fig


def fig_vsa(res: OcpResult, tr: Trajectory, system: System) -> Figure:
    """Fig. 8: motor velocities, stiffness, energies."""
    fig, axes = figure(3)
    a0, a1, a2 = axes[:, 0]
    _controls(a0, res, [f"$\\dot\\theta_{i + 1}$" for i in range(system.n)])
    for i in range(system.n):
        a1.plot(tr.t, tr[f"k{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], label=f"$K_{i + 1}$")
    finish(a1, "stiffness [Nm/rad]")
    plot_energies(a2, tr, system.n)
    a2.set_xlabel("time [s]")
    fig.suptitle(f"VSA, max. end-link velocity: $v_{{TCP}}$ = {res.v_tcp:.3f} m/s")
    return fig


def fig_power(trajs: dict[str, Trajectory], n: int) -> Figure:
    """Fig. 9: power into each spring, positive (green) and negative (red) areas shaded."""
    fig, axes = figure(n, len(trajs), width=4.2 * len(trajs), sharex=False)
    for c, (label, tr) in enumerate(trajs.items()):
        for i in range(n):
            ax = axes[i, c]
            p = tr[f"P_in{i + 1}"]
            ax.plot(tr.t, p, color="k", lw=1)
            ax.fill_between(tr.t, p, 0, where=p >= 0, color=POS, alpha=0.5, interpolate=True, label="positive work")
            ax.fill_between(tr.t, p, 0, where=p < 0, color=NEG, alpha=0.5, interpolate=True, label="negative work")
            finish(ax, f"$P_{{{i + 1},{label}}}$ [W]", legend=(i == 0))
            if i == 0:
                ax.set_title(label)
        axes[-1, c].set_xlabel("time [s]")
    return fig


def fig_work(works: dict[str, dict], n: int) -> Figure:
    """Fig. 10: positive, negative and net work per actuator."""
    fig, axes = figure(1, 1, width=6.0, height=3.2)
    ax = axes[0, 0]
    labels, pos, neg = [], [], []
    for name, w in works.items():
        for i in range(n):
            labels.append(f"{name} {i + 1}")
            pos.append(w["positive_work"][i])
            neg.append(w["negative_work"][i])
    x = np.arange(len(labels))
    ax.bar(x, pos, color=POS, label="positive")
    ax.bar(x, neg, color=NEG, label="negative")
    net = np.array(pos) + np.array(neg)
    ax.scatter(x, net, color="k", zorder=3, label="net")
    for xi, v in zip(x, net, strict=True):
        ax.annotate(f"{v:.2f} J", (xi, max(v, 0)), textcoords="offset points", xytext=(0, 4), ha="center", fontsize=8)
    ax.set_xticks(x, labels)
    ax.axhline(0, color="k", lw=0.8)
    totals = ", ".join(f"{k}: {w['energy_injected']:.2f} J" for k, w in works.items())
    ax.set_title(f"work per actuator (total injected {totals})", fontsize=10)
    finish(ax, "work [J]")
    return fig


def fig_sketch(items: dict[str, tuple[Trajectory, System]], frames: int = 12) -> Figure:
    """Fig. 11: line sketch of the motion, links drawn at evenly spaced times (light: early, dark: late)."""
    fig, axes = figure(1, len(items), width=4.0 * len(items), height=4.0, sharex=False)
    for c, (label, (tr, system)) in enumerate(items.items()):
        ax = axes[0, c]
        pts_fn = system.chain.link_points()
        idx = np.unique(np.linspace(0, tr.t.size - 1, frames).astype(int))
        for k, j in enumerate(idx):
            q = [tr[f"q{i + 1}"][j] for i in range(system.n)]
            P = np.asarray(pts_fn(q))
            shade = 0.15 + 0.85 * k / max(1, len(idx) - 1)
            ax.plot(P[0], P[1], "-o", color=(0.1, 0.2, 0.6, shade), ms=3, lw=1.5)
        ax.plot(tr["tcp_x"], tr["tcp_y"], color="#ff7f0e", lw=1, label="TCP path")
        vx, vy = tr.final("tcp_vx"), tr.final("tcp_vy")
        ax.annotate("", xy=(tr.final("tcp_x") + 0.05 * vx, tr.final("tcp_y") + 0.05 * vy),
                    xytext=(tr.final("tcp_x"), tr.final("tcp_y")),
                    arrowprops={"arrowstyle": "->", "color": "#ff7f0e", "lw": 1.5})
        reach = sum(link.length for link in system.chain_params.links)
        ax.set_xlim(-0.6 * reach, 0.6 * reach)
        ax.set_ylim(-1.1 * reach, 0.1 * reach)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_title(f"{label}: $v_{{TCP}}(t_f)$ = {tr.final('v_tcp'):.2f} m/s (arrow: 0.05 s of it)", fontsize=10)
        finish(ax, "y [m]")
    return fig
