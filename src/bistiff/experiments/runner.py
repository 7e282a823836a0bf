"""`bistiff run`, and the writing of its results that `bistiff simulate` (``experiments.simulating``) shares.

One experiment from a TOML file, solved (or simulated), replayed, plotted and written safely (staged folder,
renamed when complete; a different experiment's results are never overwritten without --force).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bistiff.actuators.base import System
from bistiff.analysis.power import work_summary
from bistiff.engine.io import OutputRefused, check_replaceable, output_lock, save_figure, staged_dir, write_json
from bistiff.engine.plans import PlanEntry, schedule_entries, write_plans
from bistiff.engine.provenance import provenance
from bistiff.errors import SolveFailed
from bistiff.experiments.config import ConfigError, Experiment
from bistiff.experiments.hints import hint
from bistiff.experiments.plans import plan_of, second_opinion
from bistiff.experiments.reports import joint_names, position_report, task_report
from bistiff.ocp.progress import current_step
from bistiff.ocp.result import REPLAY_SAMPLES, OcpResult
from bistiff.ocp.solve import DOWN_FROM, solve
from bistiff.ocp.tighten import Held, hold_on_replay, replay_peaks
from bistiff.params import ActuatorKind, as_dict
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import (
    Controls,
    Schedule,
    control_rows,
    controls_of_rows,
    write_controls_csv,
)
from bistiff.simulate.trajectory import Trajectory

__all__ = ["run_experiment", "guard_output", "plant_timing", "plan_controls", "solve_experiment", "write_results",
           "Outcome"]

MARKER = "experiment.json"
REPLAY_WARN = 1e-3  # relative difference of replayed and optimised v_TCP above which `run` warns


def guard_output(out: Path, exp: Experiment, force: bool) -> None:
    """Check the output folder before any work.

    Refuse an output folder that bistiff did not write (never replaced, even with --force), or one holding
    results of a different experiment unless forced, or one that cannot be written.
    """
    out = Path(out)
    try:
        check_replaceable(out)
    except OutputRefused as exc:
        raise ConfigError(str(exc)) from None
    marker = out / MARKER
    if marker.exists() and not force:
        try:
            old = json.loads(marker.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("fingerprint") != exp.fingerprint():
            raise ConfigError(f"{out} holds results of another experiment ({old.get('name', '?')}); "
                              "choose another --out or pass --force")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"--out {out}: {parent} is a file, not a folder")
            break
    try:  # fail before any work if the results could not be written
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out.parent):
            pass
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


class _IpoptProgress:
    """Progress lines of a long solve: the first Ipopt iteration, then one line every ``every`` seconds."""

    def __init__(self, name: str, progress: Callable[[str], None], every: float = 2.0):
        self.name, self.progress, self.every = name, progress, every
        self.t0 = time.perf_counter()
        self.last = -np.inf

    def __call__(self, iteration: int, objective: float, seconds: float) -> None:
        now = time.perf_counter() - self.t0
        if now - self.last >= self.every:
            self.last = now
            step = current_step()
            where = f"{step}: " if step else ""
            self.progress(f"{self.name}: {where}Ipopt iteration {iteration}, objective {objective:.6g}, "
                          f"{now:.1f} s elapsed")


def solve_experiment(exp: Experiment, system, progress) -> OcpResult:
    """The experiment's optimum on ``system`` (multistart when asked), its progress told; SolveFailed if none."""
    down = DOWN_FROM.get(str(exp.kind))  # solve() also starts from a longer horizon's optimum for these kinds
    starts = "" if down is None or exp.multistart else f"; from the rollout and from t_f = {down * exp.t_f:g} s"
    progress(f"{exp.name}: solving ({exp.kind}, {exp.objective.name}, t_f = {exp.t_f:g} s{starts}) ...")
    if exp.multistart:  # from every pattern of motor directions (bistiff.ocp.directions)
        from bistiff.ocp.directions import solve_directions

        found = solve_directions(exp.problem(system), exp.method, exp.ipopt, ipopt_progress=_IpoptProgress(
            exp.name, progress), progress=lambda m: progress(f"{exp.name}: {m}"))
        res = replace(found.best, history=({"step": "multistart", "status": found.best.status,
                                            "starts": list(found.starts)}, *found.best.history))
    else:
        res = solve(exp.problem(system), exp.method, exp.ipopt, throw=False,
                    progress=_IpoptProgress(exp.name, progress))
    progress(f"{exp.name}: Ipopt {res.status}, {res.iterations} iterations, {res.solve_seconds:.2f} s, "
             f"v_TCP = {res.v_tcp:.4f} m/s")
    if not res.success:
        raise SolveFailed(res, hint(exp, res.status))
    if exp.free_durations and not res.durations_optimised:
        progress(f"{exp.name}: warning: the free-duration step did not converge; the result is the "
                 f"{res.reported_step or 'last'} step's, with durations not optimised ({res.history[-1]['status']})")
    return res


def _marker(d: Path, exp: Experiment, command: str) -> None:
    write_json(d / MARKER, {"name": exp.name, "fingerprint": exp.fingerprint(), "command": command,
                            "joints": joint_names(exp.chain), "experiment": exp.source})


@dataclass(frozen=True)
class Outcome:
    """What a run or simulation gave, to be written: system, replay, plan (or controls), manifest entry."""

    system: System
    tr: Trajectory
    res: OcpResult | Controls
    entry: PlanEntry


def write_results(out: Path, exp: Experiment, command: str, summary: dict, outcome: Outcome, t0: float, *,
                   figures: dict | None = None, mujoco: bool, progress: Callable[[str], None] = print) -> Path:
    """Everything a run writes, into a staged folder renamed into place when complete.

    The controls (``outcome.res``: the plan, or the controls simulated), the sampled states, trajectory.csv / .npz (the
    ideal model's motion as a joint trajectory, ``bistiff.simulate.export``), the figures, the animation (animation.gif,
    animation_launch.png, animation.mp4 with ffmpeg; animations.json), the plan in plans.json (``entry``,
    ``bistiff.engine.plans``) and with ``mujoco`` MuJoCo's replay of it (``mujoco/``:
    ``bistiff.engine.second_opinion``), summary.json with provenance, the marker.
    """
    system, tr, res, entry = outcome.system, outcome.tr, outcome.res, outcome.entry
    commands = entry.schedule_of() if exp.clutch_latency else None  # issued ahead of the modes: their own column
    with staged_dir(out) as d:
        t_f = None if exp.t_f_bounds else exp.t_f  # a fixed horizon: the file ends at it exactly
        if isinstance(res, OcpResult) and commands is None:
            res.write_controls_csv(d / "controls.csv", t_f=t_f)
        else:  # the controls with the clutch commands as issued, as a file ``simulate`` takes back
            controls = res.controls() if isinstance(res, OcpResult) else res
            write_controls_csv(d / "controls.csv", control_rows(controls, entry.schedule_of()), t_f=t_f)
        write_plans(d, [entry])
        tr.to_csv(d / "states.csv")
        if tr.meta.get("system") != "bsa-friction":  # the motion as a joint trajectory (simulate.export)
            from bistiff.simulate.export import write_trajectory

            write_trajectory(tr, system, d, commands=commands)
        _figures(d, system, res if isinstance(res, OcpResult) else None, tr)
        from bistiff.engine.motion import write_animations

        write_animations(d, [("animation", "states.csv", system.chain_params, exp.name)])
        for stem, make in (figures or {}).items():
            save_figure(make(), d / stem)
        if mujoco:
            summary["mujoco"] = second_opinion(d, plan_of(d, entry, system), lambda m: progress(f"{exp.name}: {m}"))
        summary["provenance"] = provenance(time.perf_counter() - t0)
        write_json(d / "summary.json", summary)
        _marker(d, exp, command)
    return out


def _figures(d: Path, system, res: OcpResult | None, tr) -> None:
    from bistiff.plotting.figures import fig_bsa, fig_power, fig_sketch, fig_vsa

    ideal = tr.meta.get("system") != "bsa-friction"  # a friction replay has its own (fig_friction)
    if ideal and system.kind is ActuatorKind.BSA:  # the plan's controls, or a simulated schedule's inputs
        save_figure(fig_bsa(res, tr, system), d / "fig_results")
    elif ideal and system.kind is ActuatorKind.VSA:
        save_figure(fig_vsa(res, tr, system), d / "fig_results")
    if system.has_spring:
        save_figure(fig_power({system.kind.upper(): tr}, system.n), d / "fig_power")
    save_figure(fig_sketch({system.kind.upper(): (tr, system)}), d / "fig_sketch")


def run_experiment(exp: Experiment, out: Path, *, force: bool = False,
                   progress: Callable[[str], None] = print, mujoco: bool = True) -> Path:
    """Solve, replay, analyse and plot; write ``out`` atomically (held against other runs throughout)."""
    with output_lock(Path(out)):
        return _run_experiment(exp, out, force=force, progress=progress, mujoco=mujoco)


def _run_experiment(exp: Experiment, out: Path, *, force: bool, progress: Callable[[str], None],
                    mujoco: bool) -> Path:
    guard_output(out, exp, force)
    t0 = time.perf_counter()
    system = exp.system()
    held = hold_on_replay(exp.problem(system), exp.method, exp.ipopt, solve_experiment(exp, system, progress),
                          progress=lambda m: progress(f"{exp.name}: {m}"))
    res, tr = held.result, held.replay
    issued = exp.issued(res.schedule())
    if exp.clutch_latency:  # a sample where each clutch command is issued (trajectory.csv shows it there)
        marked = replace(res.controls(), marks=issued.times[1:] if issued is not None else ())
        tr = simulate(system, res.x0, marked, res.schedule(), samples_per_interval=REPLAY_SAMPLES)
    replay_error = abs(tr.final("v_tcp") - res.v_tcp) / max(abs(res.v_tcp), 1e-12)
    if replay_error > REPLAY_WARN:
        progress(f"{exp.name}: warning: the simulator's replay gives v_TCP = {tr.final('v_tcp'):.4f} m/s, "
                 f"{replay_error:.1e} off the optimiser's: the grid is too coarse; raise method.intervals")
    work = work_summary(tr, system.n)
    summary = {
        # the horizon of the result (free within problem.t_f_bounds when given; problem.t_f is then its guess)
        "name": exp.name, "actuator": exp.kind, "objective": exp.objective.name, "t_f": res.t_f,
        "t_f_bounds": exp.t_f_bounds,
        **res.to_dict(), "replay_v_tcp": tr.final("v_tcp"), "replay_rel_error": replay_error, "x0": res.x0,
        **work.to_dict(),
        "max_clutch_torque": res.max_clutch_torque, "limits": limits_report(exp, res, system, tr, held),
        "limit_rounds": list(held.rounds), "joints": joint_names(exp.chain),
        **task_report(exp.objective, system, res, tr),
        "position_limits": position_report(exp.problem(system).state_bounds, tr, system.n),
        "parameters": {"chain": as_dict(exp.chain), "actuator": as_dict(exp.actuator)},
        **plant_timing(exp, issued), "experiment": exp.source,
    }
    entry = PlanEntry.of("run", experiment=exp.source, controls_csv="controls.csv", x0=res.x0,
                         schedule=issued, v_tcp_bistiff=tr.final("v_tcp"))
    return write_results(Path(out), exp, "run", summary, Outcome(system, tr, res, entry), t0, mujoco=mujoco,
                          progress=progress)


def plant_timing(exp: Experiment, commands: Schedule | None) -> dict:
    """What summary.json says of the plant's timing: its motor lag and clutch latency, the commands as issued."""
    out: dict = {"motor_lag": exp.motor_lag, "clutch_latency": exp.clutch_latency}
    if commands is not None:
        out["clutch_commands"] = schedule_entries(commands)
    return out


def limits_report(exp: Experiment, res: OcpResult, system, tr=None, held: Held | None = None) -> dict:
    """Per limit kind: the limit per joint, the largest magnitude per joint, and the utilisation.

    ``max`` is over the collocation points, ``replay_max`` over the replayed motion ``tr`` (densely sampled,
    with the system's own measures: what the robot would see), ``solved_with`` the bound the plan was solved
    with (tighter than the limit when the replay passed it: ``bistiff.ocp.tighten``); limit and utilisation
    are null where unlimited.
    """
    out = {}
    replayed = replay_peaks(system, tr) if tr is not None else {}
    solved = held.solved_with if held is not None else None
    for kind, peak in res.peaks.items():
        cap = exp.limits.per_joint(kind, system.n) if exp.limits is not None else np.full(system.n, np.inf)
        out[kind] = {"limit": [None if not np.isfinite(c) else float(c) for c in cap], "max": list(peak),
                     "utilisation": [None if not np.isfinite(c) else p / c for p, c in zip(peak, cap, strict=True)]}
        if kind in replayed:
            rp = replayed[kind]
            out[kind] |= {"replay_max": rp, "replay_utilisation": [None if not np.isfinite(c) else p / c
                                                                   for p, c in zip(rp, cap, strict=True)]}
        if solved is not None and kind in solved.kinds:
            out[kind]["solved_with"] = list(solved.per_joint(kind, system.n))
    return out


def plan_controls(exp: Experiment, path: Path, rows: list[dict]) -> Schedule | None:
    """A plan's control rows (``OcpResult.control_rows``) as a controls file, its clutch commands as issued.

    With ``[actuator] clutch_latency`` the mode column holds each command the latency before its switch (the file
    ``bistiff simulate`` takes back); returns the commands (None without clutches).
    """
    controls, schedule = controls_of_rows(rows)
    issued = exp.issued(schedule)
    write_controls_csv(path, control_rows(controls, issued) if exp.clutch_latency else rows,
                       t_f=None if exp.t_f_bounds else exp.t_f)
    return issued
