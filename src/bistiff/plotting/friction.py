"""Figures 13 and 14 (Simulation 3) and the friction sensitivity heat map."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from bistiff.hybrid.modes import StickSet
from bistiff.plotting.style import JOINT_COLORS, figure, finish
from bistiff.simulate.trajectory import Trajectory

__all__ = ["fig_friction", "fig_transition_graph", "fig_sweep", "fig_launches"]

CLUTCH_COLORS = ("#1f77b4", "#aec7e8", "#d62728", "#ff9896")


def fig_friction(tr: Trajectory, ideal: Trajectory) -> Figure:
    """Fig. 13: motor and spring velocities, link velocities, energies, clutch torques."""
    fig, axes = figure(4, height=2.0)
    a0, a1, a2, a3 = axes[:, 0]
    n = len(tr.meta["clutches"]) // 2  # two clutches per joint
    for i in range(n):
        c = JOINT_COLORS[i % len(JOINT_COLORS)]
        a0.plot(tr.t, tr[f"dtheta{i + 1}"], color=c, lw=1, label=f"$\\dot\\theta_{i + 1}$")
        a0.plot(tr.t, tr[f"dpsi{i + 1}"], color=c, ls="--", lw=1, label=f"$\\dot\\psi_{i + 1}$")
        a1.plot(tr.t, tr[f"dq{i + 1}"], color=c, label=f"$\\dot q_{i + 1}$ friction")
        a1.plot(ideal.t, ideal[f"dq{i + 1}"], color=c, ls=":", lw=1, label=f"$\\dot q_{i + 1}$ ideal")
    finish(a0, "velocity [rad/s]")
    finish(a1, "link velocity [rad/s]")
    a2.plot(tr.t, tr["E_link_kinetic"] + tr["E_spring_kinetic"], color="k", label="$E_k$")
    for i in range(n):
        a2.plot(tr.t, tr[f"E_spring_potential_{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], ls="--",
                label=f"$E_{{p,{i + 1}}}$")
    a2.plot(tr.t, tr["W_friction"], color="#8c564b", ls="-.", label="friction loss")
    finish(a2, "energy [J]")
    names = tr.meta["clutches"]
    for j, nm in enumerate(names):
        a3.plot(tr.t, tr[f"zeta_{nm}"], color=CLUTCH_COLORS[j % 4], label=f"$\\zeta_{nm}$")
        a3.plot(tr.t, tr[f"M_{nm}"], color=CLUTCH_COLORS[j % 4], ls=":", lw=0.8)
    a3.set_xlabel("time [s]")
    finish(a3, "clutch torque [Nm]")
    a3.text(0.01, 0.02, "dotted: capacity $M_j(t)$", transform=a3.transAxes, fontsize=7)
    fig.suptitle(f"BSA with friction clutches: $v_{{TCP}}$ = {tr.final('v_tcp'):.3f} m/s "
                 f"(ideal {ideal.final('v_tcp'):.3f} m/s)")
    return fig


def fig_transition_graph(tr: Trajectory) -> Figure:
    """Fig. 14: the friction modes visited, in order, with the transition times."""
    segs = list(tr.segments)
    fig, axes = figure(1, 1, width=max(6.0, 1.9 * len(segs)), height=2.4)
    ax = axes[0, 0]
    for k, s in enumerate(segs):
        idx = s.mode.table_ii if isinstance(s.mode, StickSet) else None
        label = f"$I_s$ = {s.mode}" + (f"\n(Table II: {idx})" if idx else "\n(not in Table II)")
        ax.text(k, 0, label, ha="center", va="center", fontsize=9,
                bbox={"boxstyle": "round", "fc": "#e8f0fe" if idx else "#fde8e8", "ec": "k"})
        ax.text(k, -0.32, f"{s.t_start:.4f}–{s.t_end:.4f} s", ha="center", fontsize=7)
        if k:
            ax.annotate("", xy=(k - 0.38, 0), xytext=(k - 0.62, 0), arrowprops={"arrowstyle": "->"})
    ax.set_xlim(-0.6, len(segs) - 0.4)
    ax.set_ylim(-0.5, 0.4)
    ax.axis("off")
    ax.set_title("hybrid modes of the frictional clutch model, in the order visited (sticking clutches $I_s$)")
    return fig


def fig_sweep(sweep: list[dict], *, title: str = "final TCP speed with friction clutches",
              xlabel: str | None = None) -> Figure:
    """Final TCP speed over the clutch command advance (or ``xlabel``'s shift) and M_max, as a heat map."""
    adv = sorted({r["advance_seconds"] for r in sweep})
    tq = sorted({r["torque_max"] for r in sweep})
    Z = np.full((len(tq), len(adv)), np.nan)
    for r in sweep:
        Z[tq.index(r["torque_max"]), adv.index(r["advance_seconds"])] = r["v_tcp"]
    fig, axes = figure(1, 1, width=6.0, height=3.6)
    ax = axes[0, 0]
    im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis",
                   extent=(adv[0] * 1e3 - 1.25, adv[-1] * 1e3 + 1.25, tq[0] - 5, tq[-1] + 5))
    for i, t in enumerate(tq):
        for j, a in enumerate(adv):
            ax.text(a * 1e3, t, f"{Z[i, j]:.2f}", ha="center", va="center", fontsize=7, color="w")
    fig.colorbar(im, ax=ax, label="$v_{TCP}(t_f)$ [m/s]")
    ax.set_xlabel(xlabel or "switching advance [ms]")
    ax.set_ylabel("$M_{max}$ [Nm]")
    ax.set_title(title, fontsize=9)
    return fig


def fig_launches(launches: dict[str, Trajectory]) -> Figure:
    """The launches on friction clutches side by side.

    TCP speed, spring energies and, per launch, the stick set over time (one bar per clutch, coloured while it
    sticks).
    """
    k = len(launches)
    fig, axes = figure(2 + k, height=1.7)
    a_v, a_e = axes[0, 0], axes[1, 0]
    styles = ("-", "--", ":", "-.")
    for m, (name, tr) in enumerate(launches.items()):
        ls = styles[m % len(styles)]
        a_v.plot(tr.t, tr["v_tcp"], color="k", ls=ls, label=f"{name}: {tr.final('v_tcp'):.3f} m/s")
        n = len(tr.meta["clutches"]) // 2
        for i in range(n):
            a_e.plot(tr.t, tr[f"E_spring_potential_{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], ls=ls,
                     label=f"$E_{{p,{i + 1}}}$ {name}")
    finish(a_v, "$v_{TCP}$ [m/s]")
    finish(a_e, "spring energy [J]")
    for m, (name, tr) in enumerate(launches.items()):
        ax = axes[2 + m, 0]
        names = tr.meta["clutches"]
        for s in tr.segments:
            held = s.mode.clutches if isinstance(s.mode, StickSet) else frozenset()
            for j, nm in enumerate(names):
                ax.barh(j, s.t_end - s.t_start, left=s.t_start, height=0.6,
                        color=CLUTCH_COLORS[j % 4] if nm in held else "#f0f0f0", edgecolor="none")
        ax.set_yticks(range(len(names)), names)
        ax.set_ylabel("sticks")
        ax.set_title(name, fontsize=8, loc="left")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("launches on friction clutches: speed, spring energy, stick sets")
    return fig
