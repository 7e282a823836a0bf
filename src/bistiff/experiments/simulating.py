"""`bistiff simulate`: an experiment's controls and clutch commands run in the simulator, without optimising.

The controls come from ``[simulate] controls`` (a controls file, a trajectory file, a constant, or the plan of
``"optimize"``); the clutch commands from the file's mode column or ``[simulate] switch_times``. Files hold
commands as issued: with ``[actuator] clutch_latency`` L each switch happens L after its command, with
``motor_lag`` the motors follow their commands through the lag (a state from rest; friction clutches: the exact
lag of ``Controls(lag=...)``). Written like a run (``bistiff.experiments.runner``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from bistiff.engine.io import output_lock
from bistiff.engine.plans import PlanEntry
from bistiff.experiments.config import ConfigError, Experiment
from bistiff.experiments.runner import Outcome, guard_output, plant_timing, solve_experiment, write_results
from bistiff.files import regular_file
from bistiff.ocp.result import REPLAY_SAMPLES, OcpResult
from bistiff.ocp.tighten import hold_on_replay
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import END_TOLERANCE, Controls, Schedule, load_controls_csv
from bistiff.simulate.trajectory import label_name

__all__ = ["simulate_experiment", "controls_for"]

BOUND_RELAX = 1e-8  # Ipopt's default bound_relax_factor (bistiff does not change it)


def controls_for(exp: Experiment, system, progress) -> tuple[Controls, Schedule | None, np.ndarray, OcpResult | None]:
    """What ``[simulate]`` runs: the controls, the clutch commands as issued, the start state and the plan, if any.

    ConfigError for a controls file that does not fit the experiment (inputs, modes, bounds, horizon).
    """
    spec = exp.simulate
    if spec.controls == "optimize":  # the plan whose replay holds the limits (as ``run``'s)
        res = hold_on_replay(exp.problem(system), exp.method, exp.ipopt, solve_experiment(exp, system, progress),
                             progress=lambda m: progress(f"{exp.name}: {m}")).result
        return res.controls(), exp.issued(res.schedule()), res.x0, res
    if spec.controls == "constant":
        constant = spec.constant or ()  # the loader requires it with controls = "constant"
        if len(constant) != system.nu:
            raise ConfigError(f"simulate.constant has {len(constant)} values: the {exp.kind} system takes "
                              f"{system.nu} inputs")
        controls = Controls.constant(constant, exp.t_f)
        schedule = None
    else:
        controls, schedule = _controls_file(exp, system)
    if system.hybrid and (spec.switch_times is not None or schedule is None):
        if spec.switch_times is None:
            raise ConfigError("simulate.switch_times: needed with problem.modes when the controls have no modes")
        schedule = Schedule(tuple(zip(spec.switch_times, exp.modes or (), strict=True)))
    x0 = system.rest_state()
    if spec.x0 is not None:
        if len(spec.x0) != system.nx:
            raise ConfigError(f"simulate.x0 has {len(spec.x0)} values: the {exp.kind} system has {system.nx} states "
                              f"({', '.join(system.state_names)})")
        x0 = np.array(spec.x0, float)
    return controls, schedule, x0, None


def _controls_file(exp: Experiment, system) -> tuple[Controls, Schedule | None]:
    """``[simulate] controls``'s file (a controls or a trajectory file), checked against the experiment."""
    spec = exp.simulate
    from bistiff.simulate.export import is_trajectory_file, load_trajectory

    try:
        regular_file(Path(spec.controls), "simulate.controls")
        if Path(spec.controls).stat().st_size > MAX_CONTROLS_BYTES:
            raise ValueError(f"{spec.controls}: larger than {MAX_CONTROLS_BYTES / 1e6:g} MB, the most bistiff "
                             "reads of a controls file")
        read = load_trajectory if is_trajectory_file(spec.controls) else load_controls_csv
        controls, schedule = read(spec.controls)
    except FileNotFoundError:
        raise ConfigError(f"simulate.controls: {spec.controls}: no such file") from None
    except ValueError as exc:
        raise ConfigError(f"simulate.controls: {str(exc).removeprefix('simulate.controls: ')}") from None
    _check_modes(spec.controls, schedule, system)
    if controls.nu != system.nu:
        raise ConfigError(f"simulate.controls: {spec.controls} has {controls.nu} inputs: the {exp.kind} "
                          f"system takes {system.nu}")
    t_first, t_last = float(controls.times[0]), float(controls.times[-1])
    if t_first != 0.0:
        raise ConfigError(f"simulate.controls: {spec.controls} starts at t = {t_first:g} s: it must start at 0")
    lo, hi = system.input_bounds()
    slack = 2 * BOUND_RELAX  # Ipopt's optima lie within bound_relax_factor of a bound: bistiff's own files pass
    for j in range(controls.nu):
        v = controls.values[:, j]
        worst = int(np.argmax(np.maximum(v - hi[j], lo[j] - v)))
        if not lo[j] - slack * max(1.0, abs(lo[j])) <= v[worst] <= hi[j] + slack * max(1.0, abs(hi[j])):
            raise ConfigError(f"simulate.controls: {spec.controls} row {worst + 1}: {system.input_names[j]} = "
                              f"{v[worst]:g} is outside the input bounds [{lo[j]:g}, {hi[j]:g}]")
    if abs(t_last - exp.t_f) > END_TOLERANCE:
        raise ConfigError(f"simulate.controls: {spec.controls} ends at t = {t_last:.12g} s, "
                          f"{t_last - exp.t_f:+.2e} s from problem.t_f = {exp.t_f:.12g} s (a file may end within "
                          f"{END_TOLERANCE:g} s of it): make the file cover the horizon, or set problem.t_f")
    return controls, schedule


MAX_CONTROLS_BYTES = 200_000_000  # a controls or trajectory file (1 kHz for 100 s of 32 joints is about 60 MB)


def _check_modes(path: str, schedule: Schedule | None, system) -> None:
    """ConfigError unless every mode of a controls file's schedule is one of the system's."""
    if schedule is None:
        return
    if not system.hybrid:
        raise ConfigError(f"simulate.controls: {path} names clutch modes ({schedule.entries[0][1].name}, ...): the "
                          f"{system.kind} system has none; use a file without a mode column")
    for t, mode in schedule.entries:
        if mode.n != system.n:
            raise ConfigError(f"simulate.controls: {path}: mode {mode.name} at t = {t:g} s has {mode.n} joints: the "
                              f"robot has {system.n} (e.g. {'-'.join(['SEA'] * system.n)})")


def simulate_experiment(exp: Experiment, out: Path, *, force: bool = False,
                        progress: Callable[[str], None] = print, mujoco: bool = True) -> Path:
    """Run a given schedule (controls, switching times, optional friction clutches).

    Without optimising, or after optimising with ``simulate.controls = "optimize"``; ``out`` is written
    atomically and held against other runs throughout.
    """
    with output_lock(Path(out)):
        return _simulate_experiment(exp, out, force=force, progress=progress, mujoco=mujoco)


def _simulate_experiment(exp: Experiment, out: Path, *, force: bool, progress: Callable[[str], None],
                         mujoco: bool) -> Path:
    guard_output(out, exp, force)
    t0 = time.perf_counter()
    system = exp.system()
    controls, commands, x0, res = controls_for(exp, system, progress)
    schedule = exp.acting(commands)  # the switches: each clutch_latency after its command
    fr = exp.simulate.friction
    from bistiff.plotting.friction import fig_friction, fig_transition_graph

    if commands is not None and exp.clutch_latency:  # a sample where each command is issued
        controls = replace(controls, marks=commands.times[1:])
    ideal = simulate(system, x0, controls, schedule, samples_per_interval=REPLAY_SAMPLES)
    if fr is None:
        tr, extra = ideal, {}
    else:
        if schedule is None:
            raise ConfigError("simulate.friction: needs a switching schedule (problem.modes with switch_times)")
        progress(f"{exp.name}: simulating the frictional clutch model ...")
        tr = _friction(exp, system, x0, controls, schedule)
        extra = {"friction_loss": tr.final("W_friction"), "v_tcp_ideal": ideal.final("v_tcp"),
                 "modes_visited": [{"mode": str(s.mode), "t_start": s.t_start, "t_end": s.t_end} for s in tr.segments]}
    progress(f"{exp.name}: v_TCP(t_end) = {tr.final('v_tcp'):.4f} m/s")
    summary = {"name": exp.name, "actuator": exp.kind, "v_tcp": tr.final("v_tcp"),
               "mode_sequence": [label_name(m) for m in tr.mode_sequence],
               "events": [{"t": e.t, "kind": e.kind, "detail": e.detail} for e in tr.events],
               "motor_work": tr.final("W_motor"), **extra, **plant_timing(exp, commands), "experiment": exp.source}
    if res is not None:
        summary["optimised"] = res.to_dict()
    figures = {} if fr is None else {"fig_friction": lambda: fig_friction(tr, ideal),
                                     "fig_transitions": lambda: fig_transition_graph(tr)}
    entry = PlanEntry.of("simulate", experiment=exp.source, controls_csv="controls.csv", x0=x0, schedule=commands,
                         v_tcp_bistiff=tr.final("v_tcp"), clutch=None if fr is None else fr.clutch,
                         advance=0.0 if fr is None else fr.advance)
    return write_results(Path(out), exp, "simulate", summary, Outcome(system, ideal if fr is None else tr,
                                                                      controls, entry), t0,
                         figures=figures, mujoco=mujoco, progress=progress)


def _friction(exp: Experiment, system, x0: np.ndarray, controls: Controls, schedule: Schedule):
    """The frictional clutch model's motion (``simulate_friction``), its commands ``advance`` before the switches.

    A motor lag: the friction simulator's exact ``Controls(lag=...)`` on the system without the lag state, its
    motors at rest at t = 0 (a start with the motors turning is refused).
    """
    from bistiff.actuators.friction import FrictionModel
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction

    fr = exp.friction()
    bsa = exp.bsa_system()
    if exp.motor_lag:
        omega = x0[bsa.lag_slice()]
        if np.any(omega != 0):
            raise ConfigError("simulate.x0: the motors turn at t = 0 (omega = "
                              f"{', '.join(f'{w:g}' for w in omega)}); with simulate.friction and actuator.motor_lag "
                              "they start at rest")
        keep = np.ones(bsa.nx, bool)
        keep[bsa.lag_slice()] = False
        bsa, x0 = replace(exp, motor_lag=0.0).bsa_system(), x0[keep]
        controls = replace(controls, lag=exp.motor_lag, lag_start="rest")
    cmd = ClutchCommands.from_schedule(schedule, fr.clutch, advance=fr.advance)
    return simulate_friction(FrictionModel(bsa), x0, controls, cmd, samples_per_interval=REPLAY_SAMPLES)
