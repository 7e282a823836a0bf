"""MuJoCo's second opinion on one plan, written as a folder a person can open.

``Plan`` is what a replay needs: the system, the start, the controls, the (commanded) mode schedule, the
friction clutches' commands when the plan runs on friction clutches, and bistiff's own prediction of its
final TCP speed (the ideal simulator's, or the friction simulator's). ``write_plan`` replays it in MuJoCo
(``bistiff.mujoco``) and writes, into a folder:

- ``model.xml``: the stand-alone MJCF model (``python -m mujoco.viewer --mjcf model.xml`` opens it);
- ``trajectory.csv``: MuJoCo's motion, with the columns of bistiff's ``states.csv`` that MuJoCo has;
- ``summary.json``: ``v_tcp_bistiff``, ``v_tcp_mujoco``, ``rel_diff`` ((mujoco - bistiff) / bistiff),
  ``agrees`` (|rel_diff| within ``AGREEMENT``: 5e-4 on ideal clutches or none, 2e-3 on friction clutches, the
  agreement docs/mujoco.md measures at the defaults), ``tolerance``, ``clutch_model``, ``timestep``, ``solref``,
  ``noslip_iterations``, ``mujoco_version``, ``wall_seconds``.

A replay that disagrees says so (``disagreement``): a warning line with the likely cause and the remedy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bistiff.actuators.base import System
from bistiff.engine.io import RESULTS_MARKER, staged_dir, write_json
from bistiff.engine.provenance import provenance
from bistiff.files import atomic
from bistiff.mujoco import replay
from bistiff.mujoco.model import MjcfOptions
from bistiff.simulate.clutch_commands import ClutchCommands
from bistiff.simulate.inputs import Controls, Schedule

__all__ = ["Plan", "write_plan", "write_plan_folder", "summary_of", "AGREEMENT", "disagreement", "KEPT"]

AGREEMENT = {"ideal": 5e-4, "friction": 2e-3}  # |rel_diff| within which MuJoCo's replay agrees with bistiff's
KEPT = ("v_tcp_bistiff", "v_tcp_mujoco", "rel_diff", "agrees", "tolerance", "clutch_model", "timestep")  # commands'


@dataclass(frozen=True)
class Plan:
    """One plan to replay: its system, start, controls, schedule, friction commands and bistiff's speed."""

    name: str
    system: System
    x0: np.ndarray
    controls: Controls
    schedule: Schedule | None
    v_tcp_bistiff: float
    commands: ClutchCommands | None = None  # the friction clutches' capacities (None: ideal clutches)


def summary_of(plan: Plan, rep) -> dict:
    """The contract of ``DIR/mujoco/summary.json`` for one replay."""
    o = rep.options
    v_b, v_m = float(plan.v_tcp_bistiff), rep.v_tcp
    rel = (v_m - v_b) / abs(v_b) if v_b else None
    tolerance = AGREEMENT["friction" if plan.system.hybrid and o.clutch == "friction" else "ideal"]
    agrees = abs(v_m - v_b) <= tolerance * max(abs(v_b), 1e-9) if np.isfinite(v_m) else False
    return {"plan": plan.name, "v_tcp_bistiff": v_b, "v_tcp_mujoco": v_m, "rel_diff": rel, "agrees": bool(agrees),
            "tolerance": tolerance, "clutch_model": o.clutch if plan.system.hybrid else None, "timestep": o.timestep,
            "solref": list(o.solref),
            "noslip_iterations": o.noslip_iterations if o.clutch == "friction" else 0, "integrator": o.integrator,
            "mujoco_version": rep.mujoco_version, "steps": rep.steps, "wall_seconds": rep.wall_seconds,
            "provenance": provenance(rep.wall_seconds)}


def disagreement(summary: dict) -> str | None:
    """The warning line of a replay that disagrees with bistiff beyond its tolerance (None if it agrees)."""
    if summary.get("agrees", True):
        return None
    step = summary["timestep"]
    rel = summary["rel_diff"]
    off = "not finite" if rel is None or not np.isfinite(rel) else f"{rel:+.1e} from bistiff's"
    return (f"warning: MuJoCo disagrees with bistiff on {summary['plan']} ({off}, beyond the "
            f"{summary['tolerance']:g} it agrees within on {summary['clutch_model'] or 'no'} clutches): the likely "
            f"cause is MuJoCo's fixed {step:g} s step, too coarse for this motion's speeds; replay with a smaller one "
            f"(bistiff mujoco DIR --timestep {step / 10:g})")


def write_plan(folder: Path, plan: Plan, options: MjcfOptions | None = None) -> dict:
    """Replay ``plan`` in MuJoCo and write its three files into ``folder`` (made if absent); its summary."""
    opts = options or MjcfOptions(clutch="friction" if plan.commands is not None else "ideal")
    rep = replay(plan.system, plan.x0, plan.controls, plan.schedule, opts, commands=plan.commands,
                 title=f"bistiff {plan.name}")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / RESULTS_MARKER).write_text("written by bistiff; this folder may be replaced by a rerun\n")
    with atomic(folder / "model.xml") as tmp:
        tmp.write_text(rep.xml)
    rep.trajectory.to_csv(folder / "trajectory.csv")
    summary = summary_of(plan, rep)
    write_json(folder / "summary.json", summary)
    return summary


def write_plan_folder(final: Path, plan: Plan, options: MjcfOptions | None = None) -> dict:
    """``write_plan`` into ``final`` atomically (held against other runs; replaced only if bistiff wrote it)."""
    with staged_dir(Path(final)) as d:
        return write_plan(d, plan, options)
