"""``bistiff mujoco RUN_DIR``: MuJoCo's replay of every plan a results folder holds.

The folder says what it is by its files: a ``run`` folder (``controls.csv``, its summary's ``x0`` and
``experiment``), a ``simulate`` folder (the controls and schedule it simulated, from its experiment), Simulation
1 (``bsa_controls.csv``, ``vsa_controls.csv``), Simulation 3 (the paper's plan and, per M_max, the
capacity-aware and friction-optimised plans, on friction clutches), the design optimum
(``optimum_controls.csv``, on a system with its K and J_s) and discover's best sequence. One plan writes
``OUT/mujoco/``, several ``OUT/mujoco_<plan>/`` (the contract of ``bistiff.engine.second_opinion``).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from bistiff.engine.second_opinion import Plan, write_plan_folder
from bistiff.errors import ConfigError
from bistiff.experiments.config import parse, shipped
from bistiff.experiments.experiment import Experiment
from bistiff.files import not_a_folder
from bistiff.mujoco import MjcfOptions
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import load_controls_csv

__all__ = ["plans_of", "replay_folder"]


def _summary(folder: Path) -> dict:
    path = folder / "summary.json"
    if not path.is_file():
        raise ConfigError(f"{folder}: no summary.json: not a folder written by bistiff run, simulate or reproduce")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not readable as JSON ({exc})") from None


def _controls(path: Path):
    if not path.is_file():
        raise ConfigError(f"{path.parent}: no {path.name}: the folder holds no controls to replay")
    try:
        return load_controls_csv(path)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _x0(exp: Experiment, system, given) -> np.ndarray:
    return np.asarray(given, float)[:system.nx] if given is not None else system.rest_state()


def _run_plans(folder: Path, s: dict) -> list[Plan]:
    exp = parse(s["experiment"])
    system = exp.system()
    controls, schedule = _controls(folder / "controls.csv")
    return [Plan("run", system, _x0(exp, system, s.get("x0")), controls, schedule, s["replay_v_tcp"])]


def _simulate_plans(folder: Path, s: dict) -> list[Plan]:
    from bistiff.experiments.runner import controls_for

    exp = parse(s["experiment"])
    system = exp.system()
    controls, schedule, x0, _ = controls_for(exp, system, lambda m: None)
    fr = exp.simulate.friction
    cmd = None if fr is None or schedule is None else ClutchCommands.from_schedule(schedule, fr.clutch,
                                                                                   advance=fr.advance)
    return [Plan("simulate", system, x0, controls, schedule, s["v_tcp"], commands=cmd)]


def _sim1_plans(folder: Path, s: dict) -> list[Plan]:
    out = []
    sources = s["parameters"]["experiments"]
    for key in ("bsa", "vsa"):
        exp = parse(sources[key])
        system = exp.system()
        controls, schedule = _controls(folder / f"{key}_controls.csv")
        x0 = system.rest_state()
        if key == "vsa":  # the initial stiffness is a decision variable
            names = list(system.state_names)
            for i, k in enumerate(s["vsa"]["k0"], 1):
                x0[names.index(f"k{i}")] = k
        out.append(Plan(key, system, x0, controls, schedule, s[key]["replay_v_tcp"]))
    return out


def _sim3_plans(folder: Path, s: dict) -> list[Plan]:
    from bistiff.paper.sim3 import advanced, bsa_controls

    exp = parse(s["config"]["experiment"])
    fr = exp.friction()
    system = exp.bsa_system()
    x0 = system.rest_state()
    out = []
    # the paper's plan (Simulation 1's controls, as Simulation 3 took them: its file, or solved afresh as it
    # was), its commands ``advance`` early
    paper = Path(s.get("controls_source") or "")
    controls, schedule, _, _ = bsa_controls(exp, paper.parent if paper.is_file() else None, lambda m: None)
    assert schedule is not None
    cmd = advanced(schedule, fr.advance)
    out.append(Plan("paper", system, x0, controls, cmd, s["v_tcp"], ClutchCommands.from_schedule(cmd, fr.clutch)))
    for m, row in (s.get("plans") or {}).items():
        clutch = replace(fr.clutch, torque_max=float(m))
        for plan in ("capacity_aware", "friction_optimized"):
            controls, schedule = _controls(folder / f"{plan}_{m}_controls.csv")  # the commanded modes
            assert schedule is not None
            out.append(Plan(f"{plan}_{m}", system, x0, controls, schedule, row[plan]["v_tcp_friction"],
                            ClutchCommands.from_schedule(schedule, clutch)))
    return out


def _design_plans(folder: Path, s: dict) -> list[Plan]:
    exp = parse(s["experiment"]) if "experiment" in s else shipped(s["name"])
    o = s["optimum"]
    system = exp.system_with({k: o[k] for k in ("stiffness", "spring_inertia") if o.get(k) is not None})
    controls, schedule = _controls(folder / "optimum_controls.csv")
    return [Plan("optimum", system, system.rest_state(), controls, schedule, o["replay_v_tcp"])]


def _discover_plans(folder: Path, s: dict) -> list[Plan]:
    """Discover's best sequence (its controls in trajectories/), replayed on ideal clutches."""
    from bistiff.simulate import simulate

    if "experiment" not in s or not s.get("best"):
        raise ConfigError(f"{folder}: a discover folder without its experiment or a best sequence (rerun discover)")
    exp = parse(s["experiment"])
    system = exp.system()
    name = "-".join(m.replace("-", "") for m in s["best"]["sequence"])
    controls, schedule = _controls(folder / "trajectories" / f"{name}_controls.csv")
    x0 = system.rest_state()
    v = simulate(system, x0, controls, schedule).final("v_tcp")
    return [Plan("best", system, x0, controls, schedule, v)]


def plans_of(folder: Path) -> list[Plan]:
    """Every plan of a results folder, with bistiff's own prediction of its final speed."""
    folder = Path(folder)
    if (why := not_a_folder(folder)) is not None:
        raise ConfigError(why)
    s = _summary(folder)
    marker = folder / "experiment.json"
    command = json.loads(marker.read_text()).get("command") if marker.is_file() else None
    if command == "run":
        return _run_plans(folder, s)
    if command == "simulate":
        return _simulate_plans(folder, s)
    if {"bsa", "vsa", "paper"} <= set(s):
        return _sim1_plans(folder, s)
    if "plans" in s and "modes_visited" in s:
        return _sim3_plans(folder, s)
    if "optimum" in s and "actuator_map" in s:
        return _design_plans(folder, s)
    if "n_sequences" in s and "best" in s:
        return _discover_plans(folder, s)
    raise ConfigError(f"{folder}: not a folder of run, simulate, reproduce (sim1, sim3), design or discover: no "
                      "plan to replay (Simulation 2 holds many plans: replay one with run)")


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
            plan = _with_friction(plan, folder)
        if model == "ideal" and plan.commands is not None:  # a friction plan on ideal clutches: bistiff's ideal
            from bistiff.simulate import simulate

            v = simulate(plan.system, plan.x0, plan.controls, plan.schedule).final("v_tcp")
            plan = replace(plan, commands=None, v_tcp_bistiff=v)
        opts = MjcfOptions(clutch=model, timestep=MjcfOptions.timestep if timestep is None else timestep)
        target = out / ("mujoco" if len(plans) == 1 else f"mujoco_{plan.name}")
        s = write_plan_folder(target, plan, opts)
        clutches = f"{model} clutches" if plan.system.hybrid else "no clutches"
        progress(f"mujoco: {plan.name}: v_TCP(t_end) = {s['v_tcp_mujoco']:.4f} m/s ({clutches}), "
                 f"{s['rel_diff']:+.1e} from bistiff's {s['v_tcp_bistiff']:.4f}; wrote {target}")
        summaries.append({**s, "folder": str(target)})
    return summaries


def _with_friction(plan: Plan, folder: Path) -> Plan:
    """An ideal plan on friction clutches: the experiment's [simulate.friction] table, or refused."""
    raise ConfigError(f"{folder}: --clutch friction: the plan {plan.name!r} was made for ideal clutches and its "
                      "folder names no friction clutches (replay it with `bistiff simulate` and a "
                      "[simulate.friction] table, or without --clutch)")
