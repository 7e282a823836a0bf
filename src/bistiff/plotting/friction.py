"""Figures 13 and 14 (Simulation 3) and the friction sensitivity heat map."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from bistiff.hybrid.modes import StickSet
from bistiff.plotting.style import JOINT_COLORS, figure, finish
from bistiff.simulate.trajectory import Trajectory

__all__ = ["fig_friction", "fig_transition_graph", "fig_sweep", "fig_launches"]

CLUTCH_COLORS = ("#1f77b4", "#aec7e8", "#d62728", "#ff9896")


def fig_friction(tr: Trajectory, ideal: Trajectory | None = None) -> Figure:
    """Fig. 13: motor and spring velocities, link velocities, energies, clutch torques within +-M_j(t)."""
    from matplotlib.lines import Line2D

    fig, axes = figure(4, height=2.0)
    a0, a1, a2, a3 = axes[:, 0]
    n = len(tr.meta["clutches"]) // 2  # two clutches per joint
    for i in range(n):
        c = JOINT_COLORS[i % len(JOINT_COLORS)]
        a0.plot(tr.t, tr[f"dtheta{i + 1}"], color=c, lw=1, label=f"$\\dot\\theta_{i + 1}$")
        a0.plot(tr.t, tr[f"dpsi{i + 1}"], color=c, ls="--", lw=1, label=f"$\\dot\\psi_{i + 1}$")
        a1.plot(tr.t, tr[f"dq{i + 1}"], color=c, label=f"$\\dot q_{i + 1}$ friction")
        if ideal is not None:
            a1.plot(ideal.t, ideal[f"dq{i + 1}"], color=c, ls=":", lw=1, label=f"$\\dot q_{i + 1}$ ideal")
    finish(a0, "velocity [rad/s]", outside=True)
    finish(a1, "link velocity [rad/s]", outside=True)
    a2.plot(tr.t, tr["E_link_kinetic"] + tr["E_spring_kinetic"], color="k", label="$E_k$")
    for i in range(n):
        a2.plot(tr.t, tr[f"E_spring_potential_{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], ls="--",
                label=f"$E_{{p,{i + 1}}}$")
    a2.plot(tr.t, tr["W_friction"], color="#8c564b", ls="-.", label="friction loss")
    finish(a2, "energy [J]", outside=True)
    names = tr.meta["clutches"]
    for j, nm in enumerate(names):
        colour = CLUTCH_COLORS[j % 4]
        a3.plot(tr.t, tr[f"zeta_{nm}"], color=colour, label=f"$\\zeta_{nm}$")
        for sign in (1, -1):  # the capacity bounds the transmitted torque both ways
            a3.plot(tr.t, sign * tr[f"M_{nm}"], color=colour, ls=":", lw=0.8)
    a3.set_xlabel("time [s]")
    finish(a3, "clutch torque [Nm]", legend=False)
    handles, labels = a3.get_legend_handles_labels()
    a3.legend(handles + [Line2D([], [], color="0.4", ls=":", lw=0.8)], labels + ["$\\pm M_j(t)$ capacity"],
              loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, framealpha=0.8)
    versus = f" (ideal {ideal.final('v_tcp'):.3f} m/s)" if ideal is not None else ""
    fig.suptitle(f"BSA with friction clutches: $v_{{TCP}}$ = {tr.final('v_tcp'):.3f} m/s{versus}")
    return fig


def fig_transition_graph(tr: Trajectory) -> Figure:
    """Fig. 14: the automaton of the frictional clutch model, the transitions this run took highlighted.

    Nodes: the stick sets I_s of Table II (and any other the run visited, red), in rows by how many clutches
    stick; thin edges: the transitions between them (one clutch starts or stops sticking); arrows: the ones
    taken, numbered in order with their times (an edge taken again lists each); filled: the visited ones.
    """
    from bistiff.hybrid.modes import TABLE_II

    n = len(tr.meta["clutches"]) // 2
    visited = [s.mode for s in tr.segments if isinstance(s.mode, StickSet)]
    taken = [(a.mode, b.mode, b.t_start) for a, b in zip(tr.segments[:-1], tr.segments[1:], strict=True)
             if isinstance(a.mode, StickSet) and isinstance(b.mode, StickSet) and a.mode != b.mode]
    names = tr.meta["clutches"]
    nodes: list[frozenset] = list(TABLE_II) if n == 2 else []
    for m in visited:
        key = frozenset(names[j] for j in range(2 * n) if (m.mask >> j) & 1)
        if key not in nodes:
            nodes.append(key)
    fig, axes = figure(1, 1, width=7.0, height=4.6)
    ax = axes[0, 0]
    levels: dict[int, list[frozenset]] = {}
    for node in nodes:  # layered by how many clutches stick: the edges join neighbouring levels only
        levels.setdefault(len(node), []).append(node)
    pos: dict[frozenset, tuple[float, float]] = {}
    for lv, row in levels.items():
        for k, node in enumerate(sorted(row, key=sorted)):
            pos[node] = (-1.0 + 2.0 * (k + 0.5) / len(row), 1.0 - lv)
    for i, a in enumerate(nodes):  # the automaton's edges: one clutch more or less sticking
        for b in nodes[i + 1:]:
            if len(a ^ b) == 1:
                ax.plot(*zip(pos[a], pos[b], strict=True), color="0.85", lw=0.8, zorder=1)
    key_of = {m: frozenset(names[j] for j in range(2 * n) if (m.mask >> j) & 1) for m in visited}
    seen = {key_of[m] for m in visited}
    for node in nodes:
        idx = TABLE_II.get(node) if n == 2 else None
        label = "{" + ", ".join(sorted(node)) + "}" + (f"\nmode {idx}" if idx else "\nnot in Table II")
        fc = ("#cfe2ff" if idx else "#f8d7da") if node in seen else "white"
        ax.text(*pos[node], label, ha="center", va="center", fontsize=8, zorder=3,
                bbox={"boxstyle": "round", "fc": fc, "ec": "k" if node in seen else "0.6"})
    edges: dict[tuple[frozenset, frozenset], list[str]] = {}  # an edge taken again: one arrow, its labels stacked
    for k, (src, dst, t) in enumerate(taken):
        edges.setdefault((key_of[src], key_of[dst]), []).append(f"{k + 1}: {t:.4f} s")
    for (src_key, dst_key), labels in edges.items():
        pa, pb = np.asarray(pos[src_key], float), np.asarray(pos[dst_key], float)
        ax.annotate("", xy=pa + 0.82 * (pb - pa), xytext=pa + 0.18 * (pb - pa), zorder=2,
                    arrowprops={"arrowstyle": "-|>", "color": "#d62728", "lw": 1.6,
                                "connectionstyle": "arc3,rad=0.15"})
        mid = pa + 0.5 * (pb - pa) + 0.12 * np.array([-(pb - pa)[1], (pb - pa)[0]])
        ax.text(*mid, "\n".join(labels), fontsize=7, color="#d62728", ha="center", va="center", zorder=4,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.9})
    ax.set_xlim(-1.15, 1.15)
    ax.set_ylim(min(1.0 - lv for lv in levels) - 0.35, 1.35)
    ax.axis("off")
    ax.set_title("frictional clutch automaton: sticking clutches $I_s$ (Table II); taken transitions in red",
                 fontsize=10)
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
    finish(a_v, "$v_{TCP}$ [m/s]", outside=True)
    finish(a_e, "spring energy [J]", outside=True)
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
