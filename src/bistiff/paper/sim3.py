"""Simulation 3 (Section III-C): Simulation 1's BSA controls applied to the frictional clutch model.

The clutch commands switch ``advance`` (10 ms) before the ideal switching time; capacities ramp between 0
and M_max = 30 Nm over t_separate = t_connect = 0.02 s. Beyond the paper: the final speed over the
switching advance and M_max, as a heat map.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.actuators.friction import FrictionModel
from bistiff.engine.io import save_figure, staged_dir, write_json
from bistiff.engine.plans import PlanEntry, write_plans
from bistiff.engine.provenance import provenance
from bistiff.experiments.config import ConfigError, Experiment, shipped
from bistiff.homotopy.friction_plan import commanded_rows, plan_on_friction
from bistiff.hybrid.modes import StickSet
from bistiff.ocp.problem import Limits
from bistiff.ocp.solve import solve
from bistiff.ocp.tighten import hold_on_replay, replay_peaks
from bistiff.params import ENGAGE_READINGS
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.friction import simulate_friction
from bistiff.simulate.ideal import simulate
from bistiff.simulate.inputs import (
    Controls,
    Schedule,
    control_rows,
    controls_of_rows,
    load_controls_csv,
    write_controls_csv,
)
from bistiff.simulate.trajectory import Trajectory

__all__ = ["Sim3Config", "Sim3Result", "run", "write", "PAPER"]

PAPER = {"v_tcp": 2.7, "ratio": 0.90, "E_p2_max_below": 5.0, "T_p_friction": 0.147}


@dataclass(frozen=True, kw_only=True)
class Sim3Config:
    """What an experiment file cannot say.

    The sweep around the shipped ``sim3.toml`` (the Simulation 1 problem with its ``[simulate.friction]``
    clutches: advance, M_max and ramps are defined there).
    """

    experiment: str = "sim3"
    sweep_advance: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.0201, 0.0025), 4))
    sweep_torque: tuple[float, ...] = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
    sweep: bool = True
    plan_torques: tuple[float, ...] = (30.0, 60.0)  # M_max of the capacity-aware and friction-optimised plans

    @classmethod
    def quick(cls) -> Sim3Config:
        """Fewer sweep points and plans (smoke tests)."""
        return cls(sweep_advance=(0.0, 0.01), sweep_torque=(30.0, 60.0), plan_torques=(30.0,))

    def record(self, exp: Experiment) -> dict:
        """The settings for summary.json."""
        fr = exp.friction()
        return {"advance": fr.advance, "torque_max": fr.clutch.torque_max, "t_separate": fr.clutch.t_separate,
                "t_connect": fr.clutch.t_connect, "sweep_advance": list(self.sweep_advance),
                "sweep_torque": list(self.sweep_torque), "sweep": self.sweep, "plan_torques": list(self.plan_torques),
                "experiment": exp.source}


@dataclass(frozen=True)
class Sim3Result:
    """Simulation 3: the ideal and the frictional replay and the sweep."""

    config: Sim3Config
    experiment: Experiment
    ideal: Trajectory
    friction: Trajectory
    sweep: list[dict]
    source: str
    engage_readings: dict[str, float]  # final v_TCP with each reading of when an engaging ramp starts
    wall_seconds: float
    plans: dict[str, dict] = field(default_factory=dict)  # M_max -> plan name -> summary row (the contract)
    plan_controls: dict[str, list[dict]] = field(default_factory=dict)  # "<plan>_<M_max>" -> commanded rows
    launches: dict[str, Trajectory] = field(default_factory=dict)  # at the first plan torque: the three replays
    # the paper's plan (Simulation 1's controls) as simulated: its controls, ideal schedule and start
    controls: Controls | None = None
    schedule: Schedule | None = None
    x0: np.ndarray | None = None


def bsa_controls(exp: Experiment, sim1_dir: Path | None,
                 progress) -> tuple[Controls, Schedule, np.ndarray, str]:
    """Simulation 1's BSA controls, schedule, initial state and where they came from.

    Simulation 1's exported controls if present (what an outside tool would read), else the solution of the
    experiment's problem (the same as Simulation 1's).
    """
    if sim1_dir is not None and (sim1_dir / "bsa_controls.csv").exists():
        c, s = load_controls_csv(sim1_dir / "bsa_controls.csv")
        source = str(sim1_dir / "bsa_controls.csv")
        x0 = exp.system().rest_state()
    else:
        progress("sim3: no Simulation 1 controls on disk; solving Simulation 1 (BSA) first ...")
        res = solve(exp.problem(), exp.method, exp.ipopt)
        c, s, x0, source = res.controls(), res.schedule(), res.x0, "solved afresh"
    if s is None:
        raise ConfigError(f"{source}: the controls have no mode column (Simulation 3 needs the switching times)")
    return c, s, x0, source


def run(cfg: Sim3Config | None = None, *, sim1_dir: Path | None = None,
        progress: Callable[[str], None] = print) -> Sim3Result:
    """Simulation 1's BSA controls on the frictional clutch model, and the advance x M_max sweep."""
    cfg = Sim3Config() if cfg is None else cfg
    t0 = time.perf_counter()
    exp = shipped(cfg.experiment)
    fr = exp.friction()
    bsa = exp.bsa_system()
    controls, schedule, x0, source = bsa_controls(exp, sim1_dir, progress)
    ideal = simulate(bsa, x0, controls, schedule, samples_per_interval=10)
    model = FrictionModel(bsa)

    def fric(advance, torque, engage=fr.clutch.engage):
        clutch = replace(fr.clutch, torque_max=torque, engage=engage)
        return simulate_friction(model, x0, controls, ClutchCommands.from_schedule(schedule, clutch, advance=advance),
                                 samples_per_interval=10)

    progress(f"sim3: friction model, advance {fr.advance * 1e3:g} ms, M_max {fr.clutch.torque_max:g} Nm ...")
    tr = fric(fr.advance, fr.clutch.torque_max)
    progress(f"sim3: v_TCP = {tr.final('v_tcp'):.4f} m/s ({tr.final('v_tcp') / ideal.final('v_tcp'):.1%} of ideal)")
    readings = {e: (tr if e == fr.clutch.engage else fric(fr.advance, fr.clutch.torque_max, e)).final("v_tcp")
                for e in ENGAGE_READINGS}  # the paper's ramp sentence read both ways
    sweep = sweep_of(model, x0, controls, schedule, fr.clutch, cfg.sweep_advance, cfg.sweep_torque,
                     ideal.final("v_tcp"), progress) if cfg.sweep else []
    plans, plan_controls, launches = capacity_plans(exp, cfg.plan_torques, model, x0, progress,
                                                    cfg if cfg.sweep else None)
    if launches:
        launches = {"paper plan": fric(fr.advance, cfg.plan_torques[0]), **launches}
    return Sim3Result(config=cfg, experiment=exp, ideal=ideal, friction=tr, sweep=sweep, source=source,
                      engage_readings=readings, wall_seconds=time.perf_counter() - t0, plans=plans,
                      plan_controls=plan_controls, launches=launches, controls=controls, schedule=schedule, x0=x0)


def sweep_of(model: FrictionModel, x0: np.ndarray, controls: Controls, schedule: Schedule, clutch,
             advances, torques, v_ref: float, progress: Callable[[str], None]) -> list[dict]:
    """Final speed on friction clutches over the commands' advance and M_max.

    The advance is in seconds before ``schedule``'s switches; one row per pair, ``ratio`` to ``v_ref``.
    """
    rows = []
    total = len(advances) * len(torques)
    for adv in advances:
        for torque in torques:
            c = replace(clutch, torque_max=torque)
            t = simulate_friction(model, x0, controls, ClutchCommands.from_schedule(schedule, c, advance=adv),
                                  samples_per_interval=10)
            rows.append({"advance_seconds": float(adv), "torque_max": float(torque), "v_tcp": t.final("v_tcp"),
                         "ratio": t.final("v_tcp") / v_ref, "friction_loss": t.final("W_friction")})
        progress(f"  sweep {len(rows)}/{total}")
    return rows


def advanced(schedule: Schedule, advance: float) -> Schedule:
    """The commanded schedule of an ideal one: every switch commanded ``advance`` s before it."""
    return Schedule(tuple((t - (advance if k else 0.0), m) for k, (t, m) in enumerate(schedule.entries)))


def capacity_plans(exp: Experiment, torques: tuple[float, ...], model: FrictionModel, x0: np.ndarray,
                   progress: Callable[[str], None], sweep: Sim3Config | None = None) -> tuple[dict, dict, dict]:
    """Per M_max: the capacity-aware ideal plan and the plan optimised through the frictional model from it.

    The capacity-aware plan (clutch torques <= M_max) is replayed on friction clutches with the experiment's
    advance; both are rows of the plans table. Its limits hold on its ideal replay (``hold_on_replay``: the clutch
    torques within 1e-3 relative between the collocation points too); ``max_clutch_torque`` is the collocation
    peak, ``replay_max_clutch_torque`` the replay's (dense). With ``sweep``, the plans of every M_max are also
    swept over its advances and torques (``sweep`` in their rows): the capacity-aware plan's commands
    ``advance`` before its ideal switches, as the paper's; the friction-optimised plan's shifted by
    ``advance - experiment advance`` from its optimised command times (0: as planned).
    """
    fr = exp.friction()
    bsa = model.bsa
    plans: dict[str, dict] = {}
    files: dict[str, list[dict]] = {}
    launches: dict[str, Trajectory] = {}
    for M in torques:
        key = f"{M:g}"
        clutch = replace(fr.clutch, torque_max=M)
        progress(f"sim3: capacity-aware ideal plan, clutches <= {M:g} Nm ...")
        problem = exp.problem().with_(limits=Limits.of_clutch(clutch))
        held = hold_on_replay(problem, exp.method, exp.ipopt, solve(problem, exp.method, exp.ipopt, throw=False),
                              progress=progress)
        cap, peaks = held.result, replay_peaks(problem.system, held.replay)
        schedule = cap.schedule()
        if schedule is None:  # an internal invariant, not bad input
            raise AssertionError("a BSA plan has modes")
        cmd = advanced(schedule, fr.advance)
        replay = simulate_friction(model, x0, cap.controls(), ClutchCommands.from_schedule(cmd, clutch),
                                   samples_per_interval=10)
        row: dict[str, Any] = {"v_tcp_planned": cap.v_tcp, "v_tcp_friction": replay.final("v_tcp"),
               "max_clutch_torque": cap.max_clutch_torque,
               "replay_max_clutch_torque": max(max(peaks[k]) for k in ("brake_torque", "coupling_torque")),
               "limit_rounds": list(held.rounds), "ipopt_status": cap.status,
               "reported_step": cap.reported_step, "durations_optimised": cap.durations_optimised,
               "solve_seconds": cap.solve_seconds, "command_times": list(cmd.times[1:]),
               "advance_seconds": fr.advance, "torque_max": M, "t_separate": clutch.t_separate,
               "t_connect": clutch.t_connect, "engage": clutch.engage}
        progress(f"sim3: {M:g} Nm: capacity-aware {cap.v_tcp:.4f} m/s ideal, {replay.final('v_tcp'):.4f} on "
                 "friction; optimising through the friction model ...")
        plan = plan_on_friction(bsa, clutch, cmd, cap.controls(), exp.problem().t_f, x0=x0,
                                progress=progress)
        plans[key] = {"capacity_aware": row, "friction_optimized": plan.summary()}
        files[f"capacity_aware_{key}"] = commanded_rows(cap.controls(), cmd)
        files[f"friction_optimized_{key}"] = commanded_rows(plan.controls, plan.schedule)
        progress(f"sim3: {M:g} Nm: friction-optimised {plan.v_tcp_planned:.4f} m/s planned, "
                 f"{plan.v_tcp_friction:.4f} in the event-driven simulator")
        if not launches:
            if plan.judged is None:  # an internal invariant, not bad input
                raise AssertionError("expected plan.judged is not None")
            launches = {"capacity-aware plan": replay, "friction-optimised plan": plan.judged}
        if sweep is not None:
            progress(f"sim3: sweeping the {M:g} Nm plans over advance and M_max ...")
            row["sweep"] = sweep_of(model, x0, cap.controls(), schedule, clutch, sweep.sweep_advance,
                                    sweep.sweep_torque, cap.v_tcp, progress)
            shifts = tuple(float(a - fr.advance) for a in sweep.sweep_advance)
            plans[key]["friction_optimized"]["sweep"] = sweep_of(
                model, x0, plan.controls, plan.schedule, clutch, shifts, sweep.sweep_torque, cap.v_tcp, progress)
    return plans, files, launches


def modes_visited(tr: Trajectory) -> list[dict]:
    return [{"mode": str(s.mode), "table_ii": s.mode.table_ii if isinstance(s.mode, StickSet) else None,
             "t_start": s.t_start, "t_end": s.t_end}
            for s in tr.segments]


def plan_entries(res: Sim3Result, d: Path) -> list[PlanEntry]:
    """The plans of DIR/sim3 (``plans.json``), each on friction clutches.

    The paper's (its controls written to ``paper_controls.csv``, commanded ``advance`` early) and per M_max the
    capacity-aware and the friction-optimised plans (their commanded modes in their controls files).
    """
    exp, fr = res.experiment, res.experiment.friction()
    entries = []
    if res.controls is not None and res.schedule is not None:
        write_controls_csv(d / "paper_controls.csv", control_rows(res.controls, res.schedule), t_f=exp.t_f)
        entries.append(PlanEntry.of("paper", experiment=exp.source, controls_csv="paper_controls.csv", x0=res.x0,
                                    schedule=res.schedule, clutch=fr.clutch, advance=fr.advance,
                                    v_tcp_bistiff=res.friction.final("v_tcp")))
    for m, row in res.plans.items():
        for plan in ("capacity_aware", "friction_optimized"):
            _, schedule = controls_of_rows(res.plan_controls[f"{plan}_{m}"])  # the commanded modes
            entries.append(PlanEntry.of(f"{plan}_{m}", experiment=exp.source, controls_csv=f"{plan}_{m}_controls.csv",
                                        x0=res.x0 if res.x0 is not None else exp.bsa_system().rest_state(),
                                        schedule=schedule, clutch=replace(fr.clutch, torque_max=float(m)),
                                        v_tcp_bistiff=row[plan]["v_tcp_friction"]))
    return entries


def summary(res: Sim3Result) -> dict:
    tr, ideal = res.friction, res.ideal
    bal = tr["E_total"] - tr["E_total"][0] - tr["W_motor"] + tr["W_friction"] - tr["E_projections"]
    return {
        "v_tcp": tr.final("v_tcp"), "v_tcp_ideal": ideal.final("v_tcp"),
        "ratio": tr.final("v_tcp") / ideal.final("v_tcp"), "advance_seconds": res.experiment.friction().advance,
        "friction_loss": tr.final("W_friction"), "modes_visited": modes_visited(tr),
        "events": [{"t": e.t, "kind": e.kind, "detail": e.detail} for e in tr.events],
        "E_p2_max": float(np.max(tr["E_spring_potential_2"])),
        "E_p2_max_ideal": float(np.max(ideal["E_spring_potential_2"])),
        "motor_work": tr.final("W_motor"), "energy_balance_error": float(np.abs(bal).max()),
        "engage": res.experiment.friction().clutch.engage, "engage_readings": res.engage_readings,
        "controls_source": res.source, "config": res.config.record(res.experiment), "paper": PAPER, "sweep": res.sweep,
        "plans": res.plans,
        "provenance": provenance(res.wall_seconds),
    }


def write(res: Sim3Result, out: Path) -> Path:
    """Write DIR/sim3/: summary.json, the friction states CSV, Figs. 13 and 14, the sweep heat map."""
    from bistiff.engine.motion import write_animations
    from bistiff.plotting.friction import fig_friction, fig_launches, fig_sweep, fig_transition_graph

    final = Path(out) / "sim3"
    with staged_dir(final) as d:
        write_json(d / "summary.json", summary(res))
        res.friction.to_csv(d / "friction_states.csv")
        write_animations(d, [("friction_animation", "friction_states.csv", res.experiment.chain,
                              "Sim. 3, friction clutches")])
        save_figure(fig_friction(res.friction, res.ideal), d / "fig13_friction")
        save_figure(fig_transition_graph(res.friction), d / "fig14_transitions")
        if res.sweep:
            save_figure(fig_sweep(res.sweep), d / "sweep_heatmap")
        for name, rows in res.plan_controls.items():
            write_controls_csv(d / f"{name}_controls.csv", rows, t_f=res.experiment.t_f)
        write_plans(d, plan_entries(res, d))
        for key, row in res.plans.items():
            for plan, r in row.items():
                if r.get("sweep"):
                    shifted = plan == "friction_optimized"
                    save_figure(fig_sweep(r["sweep"], title=f"{plan.replace('_', ' ')} plan ({key} Nm), final TCP "
                                          "speed with friction clutches",
                                          xlabel="commands earlier than planned [ms]" if shifted else None),
                                d / f"sweep_heatmap_{plan}_{key}")
        if res.launches:
            save_figure(fig_launches(res.launches), d / "launches")
    return final
