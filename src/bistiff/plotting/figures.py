"""The paper's figures 7-11 (Simulation 1) from replayed trajectories and optimal-control results."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bistiff.actuators.base import System
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.ocp.result import OcpResult
from bistiff.plotting.style import JOINT_COLORS, NEG, POS, figure, finish
from bistiff.plotting.view import axis_labels, points_function, project, reach
from bistiff.simulate.trajectory import Trajectory

__all__ = ["fig_bsa", "fig_vsa", "fig_power", "fig_work", "fig_sketch", "plot_energies"]


def _controls(ax: Axes, res: OcpResult | Trajectory, names: list[str], scale: float = 1.0, unit: str = "rad/s",
              label: str = "motor velocity", bound: float | None = None) -> None:
    """The motor velocities: the plan's held controls, or (a replay without a plan) the replay's inputs."""
    for i, nm in enumerate(names):
        colour = JOINT_COLORS[i % len(JOINT_COLORS)]
        if isinstance(res, Trajectory):
            ax.plot(res.t, res[f"dtheta{i + 1}"] * scale, drawstyle="steps-post", color=colour, label=nm)
            continue
        c = res.controls()
        ax.step(c.times, np.append(c.values[:, i], c.values[-1, i]) * scale, where="post", color=colour, label=nm)
    if bound is not None and np.isfinite(bound):  # the bounds in view: a control at its bound (bang-bang) reads
        ax.set_ylim(-1.15 * bound * scale, 1.15 * bound * scale)  # as such, not as 1e-9 noise about an offset
    ax.ticklabel_format(axis="y", useOffset=False)
    finish(ax, f"{label} [{unit}]", outside=True)


def _switch_times(res: OcpResult | None, tr: Trajectory) -> list[float]:
    """The plan's switching times, or (no plan) the replay's: where its mode changes."""
    if res is not None:
        return list(res.switch_times)
    segs = tr.segments
    return [b.t_start for a, b in zip(segs[:-1], segs[1:], strict=True) if a.mode != b.mode]


def _motor_bound(system: System) -> float:
    """The largest motor-velocity bound (the inputs named dtheta)."""
    _, hi = system.input_bounds()
    return float(max(h for h, nm in zip(hi, system.input_names, strict=True) if nm.startswith("dtheta")))


def _switch_lines(axes: np.ndarray, times: list[float]) -> None:
    for t in times:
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
    finish(ax, "energy [J]", outside=True)


CLUTCH_BAND = {Clutch.SEA: ("#2ca02c", "SEA: coupled"), Clutch.DEC: ("#d62728", "DEC: braked")}


def clutch_bands(ax: Axes, tr: Trajectory, n: int) -> None:
    """One band per joint, coloured by its clutch state over time (one tick label per joint, any n)."""
    from matplotlib.patches import Patch

    for seg in tr.segments:
        if not isinstance(seg.mode, Mode):
            continue
        for i, c in enumerate(seg.mode.clutches):
            ax.broken_barh([(seg.t_start, seg.t_end - seg.t_start)], (n - 1 - i - 0.35, 0.7),
                           facecolors=CLUTCH_BAND[c][0], alpha=0.8)
    ax.set_yticks(range(n), [f"joint {n - k}" for k in range(n)], fontsize=8)
    ax.set_ylim(-0.6, n - 0.4)
    ax.set_ylabel("clutch")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(handles=[Patch(color=col, label=lab) for col, lab in CLUTCH_BAND.values()], fontsize=8,
              loc="center left", bbox_to_anchor=(1.01, 0.5), framealpha=0.8)


def fig_bsa(res: OcpResult | None, tr: Trajectory, system: System) -> Figure:
    """Fig. 7: motor velocities, clutch modes, energies (``res`` None: a replay's own inputs and switches)."""
    fig, axes = figure(3)
    a0, a1, a2 = axes[:, 0]
    _controls(a0, tr if res is None else res, [f"$\\dot\\theta_{i + 1}$" for i in range(system.n)],
              bound=_motor_bound(system))
    clutch_bands(a1, tr, system.n)
    plot_energies(a2, tr, system.n)
    a2.set_xlabel("time [s]")
    times = _switch_times(res, tr)
    _switch_lines(axes[:, 0], times)
    what = "max. end-link velocity" if res is not None else "simulated"
    v = tr.final("v_tcp") if res is None else res.v_tcp
    switches = ", ".join(f"{t:.4f}" for t in times)
    fig.suptitle(f"BSA, {what}: $v_{{TCP}}$ = {v:.3f} m/s" + (f"\nswitches at {switches} s" if times else ""),
                 fontsize=10)
    return fig


def fig_vsa(res: OcpResult | None, tr: Trajectory, system: System) -> Figure:
    """Fig. 8: motor velocities, stiffness, energies (``res`` None: a replay's own inputs)."""
    fig, axes = figure(3)
    a0, a1, a2 = axes[:, 0]
    _controls(a0, tr if res is None else res, [f"$\\dot\\theta_{i + 1}$" for i in range(system.n)],
              bound=_motor_bound(system))
    for i in range(system.n):
        a1.plot(tr.t, tr[f"k{i + 1}"], color=JOINT_COLORS[i % len(JOINT_COLORS)], label=f"$K_{i + 1}$")
    finish(a1, "stiffness [Nm/rad]", outside=True)
    plot_energies(a2, tr, system.n)
    a2.set_xlabel("time [s]")
    what = "max. end-link velocity" if res is not None else "simulated"
    v = tr.final("v_tcp") if res is None else res.v_tcp
    fig.suptitle(f"VSA, {what}: $v_{{TCP}}$ = {v:.3f} m/s", fontsize=10)
    return fig


def fig_power(trajs: dict[str, Trajectory], n: int) -> Figure:
    """Fig. 9: power into each spring, positive (green) and negative (red) areas shaded."""
    fig, axes = figure(n, len(trajs), width=4.2 * len(trajs), sharex="col")
    for c, (label, tr) in enumerate(trajs.items()):
        for i in range(n):
            ax = axes[i, c]
            p = tr[f"P_in{i + 1}"]
            ax.plot(tr.t, p, color="k", lw=1)
            ax.fill_between(tr.t, p, 0, where=p >= 0, color=POS, alpha=0.5, interpolate=True, label="positive work")
            ax.fill_between(tr.t, p, 0, where=p < 0, color=NEG, alpha=0.5, interpolate=True, label="negative work")
            finish(ax, f"$P_{{{i + 1},{label}}}$ [W]", legend=False)
            if i == 0:
                ax.set_title(label)
        axes[-1, c].set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:  # once, above the panels: a legend inside one would cover its data
        fig.legend(handles[:2], labels[:2], loc="outside upper center", ncols=2, fontsize=8)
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
    lo, hi = min(0.0, *neg, *net), max(0.0, *pos, *net)
    ax.set_ylim(lo - 0.08 * (hi - lo), hi + 0.2 * (hi - lo))  # room for the value labels inside the frame
    totals = ", ".join(f"{k}: {w['energy_injected']:.2f} J" for k, w in works.items())
    ax.set_title(f"work per actuator (total injected {totals})", fontsize=10)
    finish(ax, "work [J]", outside=True)
    return fig


def fig_sketch(items: dict[str, tuple[Trajectory, System]], frames: int = 12) -> Figure:
    """Fig. 11: line sketch of the motion, links drawn at evenly spaced times (light: early, dark: late)."""
    fig, axes = figure(1, len(items), width=4.0 * len(items), height=4.0, sharex=False)
    for c, (label, (tr, system)) in enumerate(items.items()):
        ax = axes[0, c]
        pts_fn = points_function(system.chain_params)
        idx = np.unique(np.linspace(0, tr.t.size - 1, frames).astype(int))
        for k, j in enumerate(idx):
            q = [tr[f"q{i + 1}"][j] for i in range(system.n)]
            P = np.asarray(pts_fn(q))
            shade = 0.15 + 0.85 * k / max(1, len(idx) - 1)
            ax.plot(P[0], P[1], "-o", color=(0.1, 0.2, 0.6, shade), ms=3, lw=1.5)
        if system.spatial:
            path = project(np.vstack([tr["tcp_x"], tr["tcp_y"], tr["tcp_z"]]))
            v = project(np.array([[tr.final(f"tcp_v{a}")] for a in "xyz"])).ravel()
        else:
            path, v = np.vstack([tr["tcp_x"], tr["tcp_y"]]), np.array([tr.final("tcp_vx"), tr.final("tcp_vy")])
        ax.plot(path[0], path[1], color="#ff7f0e", lw=1, label="TCP path")
        ax.annotate("", xy=(path[0, -1] + 0.05 * v[0], path[1, -1] + 0.05 * v[1]), xytext=(path[0, -1], path[1, -1]),
                    arrowprops={"arrowstyle": "->", "color": "#ff7f0e", "lw": 1.5})
        r = reach(system.chain_params)
        if system.spatial:  # a square box around the drawn motion, as the planar chain's
            drawn = np.hstack([path, *[np.asarray(pts_fn([tr[f"q{i + 1}"][j] for i in range(system.n)])) for j in idx]])
            mid = 0.5 * (drawn.min(axis=1) + drawn.max(axis=1))
            ax.set_xlim(mid[0] - 0.6 * r, mid[0] + 0.6 * r)
            ax.set_ylim(mid[1] - 0.6 * r, mid[1] + 0.6 * r)
        else:
            ax.set_xlim(-0.6 * r, 0.6 * r)
            ax.set_ylim(-1.1 * r, 0.1 * r)
        ax.set_aspect("equal")
        xlabel, ylabel = axis_labels(system.chain_params)
        ax.set_xlabel(xlabel)
        ax.set_title(f"{label}: $v_{{TCP}}(t_f)$ = {tr.final('v_tcp'):.2f} m/s (arrow: 0.05 s of it)", fontsize=10)
        finish(ax, ylabel)
    return fig
