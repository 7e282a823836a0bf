"""The plans manifest: ``plans.json``, the plans a command wrote, as `bistiff mujoco DIR` replays them.

Every command that writes a plan (``run``, ``simulate``, ``reproduce``'s Simulations 1 and 3, ``design``,
``discover``) records it here, as ``animations.json`` records the animations: no reader reconstructs
another command's plans from its file names. One entry per plan::

    {"name": "bsa",                              # the plan's name (MuJoCo's folder: mujoco_<name>/)
     "experiment": {...},                        # the experiment file's data (``Experiment.source``)
     "values": {"stiffness": [...], ...},        # actuator values that replace the file's (a design), or null
     "controls_csv": "bsa_controls.csv",         # the plan's controls, relative to the folder
     "x0": [...],                                # the start state
     "schedule": [[0.0, "SEA-DEC"], ...],        # the clutch commands as issued, or null (no clutches)
     "friction": {"clutch": {...}, "schedule": [[t, mode], ...], "advance": 0.0},  # friction clutches, or null
     "v_tcp_bistiff": 3.1255}                    # bistiff's own prediction of the final TCP speed

``friction``: the clutch commands are ``ClutchCommands.from_schedule(schedule, ClutchParams(**clutch),
advance=advance)``. With the experiment's ``[actuator] clutch_latency`` L each command switches its clutch L
later (``Experiment.acting``); without it the commands are the modes' switches. This module writes and reads
the entries; ``bistiff.experiments.plans`` builds the systems and replays them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.engine.io import write_json
from bistiff.errors import ConfigError
from bistiff.params import ClutchParams
from bistiff.simulate.inputs import Schedule

__all__ = ["MANIFEST", "PlanEntry", "write_plans", "read_plans", "schedule_entries"]

MANIFEST = "plans.json"


def schedule_entries(schedule: Schedule | None) -> list[list] | None:
    """A schedule as JSON: ``[[t, "SEA-DEC"], ...]`` (None stays None)."""
    return None if schedule is None else [[float(t), m.name] for t, m in schedule.entries]


@dataclass(frozen=True)
class PlanEntry:
    """One plan of a folder, as ``plans.json`` holds it (the module docstring says each field)."""

    name: str
    experiment: dict
    controls_csv: str
    x0: list[float]
    schedule: list[list] | None
    v_tcp_bistiff: float
    values: dict[str, list[float]] | None = None
    friction: dict[str, Any] | None = None

    @classmethod
    def of(cls, name: str, *, experiment: dict, controls_csv: str, x0, schedule: Schedule | None,
           v_tcp_bistiff: float, values: dict | None = None, clutch: ClutchParams | None = None,
           advance: float = 0.0) -> PlanEntry:
        """An entry from the plan's objects.

        ``clutch``: friction clutches, commanded by ``schedule`` ``advance`` s early.
        """
        friction = None if clutch is None else {
            "clutch": asdict(clutch), "schedule": schedule_entries(schedule), "advance": float(advance)}
        return cls(name=name, experiment=experiment, controls_csv=controls_csv,
                   x0=[float(v) for v in np.asarray(x0, float).ravel()], schedule=schedule_entries(schedule),
                   v_tcp_bistiff=float(v_tcp_bistiff), values=values, friction=friction)

    def schedule_of(self) -> Schedule | None:
        """The (commanded) mode schedule."""
        return None if self.schedule is None else Schedule(tuple((t, m) for t, m in self.schedule))


def write_plans(folder: Path, entries: list[PlanEntry]) -> Path:
    """``folder/plans.json`` with ``entries`` (written atomically)."""
    path = Path(folder) / MANIFEST
    write_json(path, {"plans": [asdict(e) for e in entries]})
    return path


def read_plans(folder: Path) -> list[PlanEntry]:
    """The entries of ``folder/plans.json``; ConfigError naming the file when it is missing or malformed."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        raise ConfigError(f"{folder}: no {MANIFEST}: not a folder of a command that writes plans (run, simulate, "
                          "reproduce, design, discover), or written before bistiff recorded them (rerun it)")
    try:
        data = json.loads(path.read_text())
        return [PlanEntry(**e) for e in data["plans"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not a plans manifest ({type(exc).__name__}: {exc})") from None
