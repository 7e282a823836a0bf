"""``bistiff mujoco DIR``: MuJoCo's replay of every plan a results folder recorded in its ``plans.json``.

The manifest (``bistiff.engine.plans``) says what each plan is: its experiment (with the actuator values of a
design), its controls file, start, schedule and friction clutches; nothing is read off the folder's layout.
One plan writes ``OUT/mujoco/``, several ``OUT/mujoco_<plan>/`` (the contract of
``bistiff.engine.second_opinion``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from bistiff.actuators.base import System
from bistiff.engine.plans import PlanEntry, read_plans
from bistiff.engine.second_opinion import KEPT, Plan, disagreement, write_plan, write_plan_folder
from bistiff.errors import ConfigError
from bistiff.experiments.config import parse
from bistiff.files import not_a_folder
from bistiff.mujoco.model import MjcfOptions
from bistiff.params import ClutchParams
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import Schedule, load_controls_csv

__all__ = ["plans_of", "plan_of", "replay_folder", "second_opinion"]


def plan_of(folder: Path, entry: PlanEntry, system: System | None = None) -> Plan:
    """The replayable plan of one manifest entry, its controls read from its file.

    Its system is built from its experiment and values, or is ``system`` (the one the command built). The
    manifest's schedules are the clutch commands as issued: they switch the experiment's ``clutch_latency`` later.
    """
    exp = parse(entry.experiment)
    if system is None:
        system = exp.system_with(entry.values) if entry.values else exp.system()
    path = Path(folder) / entry.controls_csv
    if not path.is_file():
        raise ConfigError(f"{folder}: no {entry.controls_csv}: the controls of plan {entry.name!r} are missing")
    try:
        controls, _ = load_controls_csv(path)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    commands = None
    if entry.friction is not None:
        fr = entry.friction
        commands = ClutchCommands.from_schedule(Schedule(tuple(fr["schedule"])).shifted(exp.clutch_latency),
                                                ClutchParams(**fr["clutch"]), advance=fr["advance"])
    return Plan(entry.name, system, np.asarray(entry.x0, float)[:system.nx], controls,
                exp.acting(entry.schedule_of()), entry.v_tcp_bistiff, commands=commands)


def plans_of(folder: Path) -> list[Plan]:
    """Every plan of a results folder's ``plans.json``, with bistiff's own prediction of its final speed."""
    folder = Path(folder)
    if (why := not_a_folder(folder)) is not None:
        raise ConfigError(why)
    entries = read_plans(folder)
    if not entries:
        raise ConfigError(f"{folder}: its plans.json holds no plan to replay")
    return [plan_of(folder, e) for e in entries]


def replay_folder(folder: Path, out: Path | None = None, *, timestep: float | None = None,
                  clutch: str | None = None, progress=print) -> list[dict]:
    """Replay every plan of ``folder`` in MuJoCo into ``out`` (default ``folder``); their summaries.

    Each summary also names the ``folder`` it was written to.

    ``clutch``: ``ideal`` or ``friction`` for every plan (default: each plan's own: Simulation 3's and a
    friction ``simulate`` on friction clutches, the others ideal).
    """
    folder = Path(folder)
    out = folder if out is None else Path(out)
    plans = plans_of(folder)
    summaries = []
    for plan in plans:
        model = clutch or ("friction" if plan.commands is not None else "ideal")
        if model == "friction" and plan.commands is None:
            raise ConfigError(f"{folder}: --clutch friction: the plan {plan.name!r} was made for ideal clutches and "
                              "its folder names no friction clutches (replay it with `bistiff simulate` and a "
                              "[simulate.friction] table, or without --clutch)")
        if model == "ideal" and plan.commands is not None:  # a friction plan on ideal clutches: bistiff's ideal
            from bistiff.simulate.ideal import simulate

            v = simulate(plan.system, plan.x0, plan.controls, plan.schedule).final("v_tcp")
            plan = replace(plan, commands=None, v_tcp_bistiff=v)
        opts = MjcfOptions(clutch=model, timestep=MjcfOptions.timestep if timestep is None else timestep)
        target = out / ("mujoco" if len(plans) == 1 else f"mujoco_{plan.name}")
        s = write_plan_folder(target, plan, opts)
        clutches = f"{model} clutches" if plan.system.hybrid else "no clutches"
        progress(f"mujoco: {plan.name}: v_TCP(t_end) = {s['v_tcp_mujoco']:.4f} m/s ({clutches}), "
                 f"{s['rel_diff']:+.1e} from bistiff's {s['v_tcp_bistiff']:.4f}; wrote {target}")
        if (warning := disagreement(s)) is not None:
            progress(warning)
        summaries.append({**s, "folder": str(target)})
    return summaries


def second_opinion(d: Path, plan: Plan, progress: Callable[[str], None]) -> dict:
    """MuJoCo's replay of the plan into ``d/mujoco``; what summary.json says of it.

    A robot the export cannot express (a rigid velocity source) is skipped, with the reason.
    """
    from bistiff.mujoco.model import ExportError

    try:
        s = write_plan(d / "mujoco", plan)
    except ExportError as exc:
        progress(f"MuJoCo replay skipped: {exc}")
        return {"skipped": str(exc)}
    progress(f"MuJoCo ({s['clutch_model'] or 'no'} clutches, {s['timestep']:g} s steps): v_TCP(t_end) = "
             f"{s['v_tcp_mujoco']:.4f} m/s, {s['rel_diff']:+.1e} from bistiff's {s['v_tcp_bistiff']:.4f}")
    if (warning := disagreement(s)) is not None:
        progress(warning)
    return {k: s[k] for k in KEPT}
