"""Every plan a command wrote, fed back into `bistiff simulate` as it is: its controls file, its start, its clutches."""

import copy
import json
from pathlib import Path

from bistiff.engine.plans import PlanEntry, read_plans

FRICTION_KEYS = ("torque_max", "t_separate", "t_connect", "engage")


def simulate_data(folder: Path, entry: PlanEntry) -> dict:
    """The experiment data that simulates ``entry``'s controls file from its start (on its friction clutches)."""
    data = copy.deepcopy(entry.experiment)
    data.pop("design", None)
    if entry.values:  # a design's actuator values replace the file's
        data["actuator"] = {**data.get("actuator", {}), **entry.values}
    sim: dict = {"controls": str(Path(folder) / entry.controls_csv), "x0": list(entry.x0)}
    if entry.friction is not None:
        clutch = entry.friction["clutch"]
        sim["friction"] = {**{k: clutch[k] for k in FRICTION_KEYS}, "advance": entry.friction["advance"]}
    data["simulate"] = sim
    return data


def simulated_back(folder: Path, tmp: Path) -> list[tuple[PlanEntry, float]]:
    """Each plan of ``folder``'s manifest with the final TCP speed `bistiff simulate` gives its controls file."""
    from bistiff.experiments.config import parse
    from bistiff.experiments.simulating import simulate_experiment

    out = []
    for k, entry in enumerate(read_plans(folder)):
        to = Path(tmp) / f"back-{k}"
        simulate_experiment(parse(simulate_data(folder, entry)), to, progress=lambda _m: None, mujoco=False)
        out.append((entry, json.loads((to / "summary.json").read_text())["v_tcp"]))
    return out


def assert_round_trip(folder: Path, tmp: Path, rel: float = 1e-6) -> None:
    """Every plan of ``folder`` goes back into `bistiff simulate` and gives the speed the command predicted."""
    back = simulated_back(folder, tmp)
    assert back, f"{folder}: no plans"
    for entry, v in back:
        assert abs(v - entry.v_tcp_bistiff) <= rel * abs(entry.v_tcp_bistiff), (entry.name, v, entry.v_tcp_bistiff)
