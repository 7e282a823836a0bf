"""The plans manifest (``plans.json``): what a command wrote is what `bistiff mujoco DIR` replays, read from the
manifest and not from the folder's layout."""

import json

import numpy as np
import pytest

from bistiff.engine.plans import PlanEntry, read_plans, write_plans
from bistiff.errors import ConfigError
from bistiff.experiments.plans import plan_of
from bistiff.params import ClutchParams
from bistiff.simulate.inputs import Controls, Schedule, control_rows, controls_of_rows, load_controls_csv
from tests.helpers.files import paper_experiment
from tests.helpers.round_trip import assert_round_trip


def test_an_entry_round_trips_through_the_manifest(tmp_path):
    sched = Schedule.of((0.0, "SEA-DEC"), (0.157, "DEC-SEA"))
    e = PlanEntry.of("p", experiment={"name": "x"}, controls_csv="c.csv", x0=np.arange(3.0), schedule=sched,
                     v_tcp_bistiff=3.1, clutch=ClutchParams(torque_max=30.0), advance=0.01)
    write_plans(tmp_path, [e])
    (back,) = read_plans(tmp_path)
    assert back == e and back.schedule_of() == sched
    assert back.friction == {"clutch": {**back.friction["clutch"], "torque_max": 30.0},
                             "schedule": [[0.0, "SEA-DEC"], [0.157, "DEC-SEA"]], "advance": 0.01}


@pytest.mark.parametrize("text, says", [(None, "no plans.json"), ("{", "not a plans manifest"),
                                        ('{"plans": [{"name": "p"}]}', "not a plans manifest")])
def test_a_missing_or_broken_manifest_is_one_line(tmp_path, text, says):
    if text is not None:
        (tmp_path / "plans.json").write_text(text)
    with pytest.raises(ConfigError, match=says) as info:
        read_plans(tmp_path)
    assert "\n" not in str(info.value)


def test_control_rows_split_an_interval_at_a_switch_inside_it():
    """A switch between two control samples becomes a row boundary: the file gives back the schedule."""
    c = Controls(np.linspace(0.0, 0.2, 5), np.arange(8.0).reshape(4, 2))
    s = Schedule.of((0.0, "SEA-DEC"), (0.07, "DEC-SEA"))
    rows = control_rows(c, s)
    assert [r["t_start"] for r in rows] == [0.0, 0.05, 0.07, 0.1, 0.15000000000000002]
    c2, s2 = controls_of_rows(rows)
    assert s2 == s
    tt = np.linspace(0.0, 0.2, 81)
    assert np.array_equal(np.array([c(t) for t in tt]), np.array([c2(t) for t in tt]))


def test_run_and_simulate_record_their_plan_and_it_replays_from_the_manifest(tmp_path):
    """The entry names the folder's own files; the plan built from it is the one the command replayed."""
    from bistiff.cli import main

    exp = paper_experiment(tmp_path, extra='[simulate]\ncontrols = "constant"\nconstant = [1.0, 2.0]\n'
                                            'switch_times = [0.0, 0.123]\n')
    for command in ("run", "simulate"):
        out = tmp_path / command
        assert main([command, str(exp), "--out", str(out), "--no-mujoco"]) == 0
        (entry,) = read_plans(out)
        summary = json.loads((out / "summary.json").read_text())
        assert entry.name == command and (out / entry.controls_csv).is_file()
        assert entry.v_tcp_bistiff == summary["replay_v_tcp" if command == "run" else "v_tcp"]
        plan = plan_of(out, entry)
        assert plan.schedule == entry.schedule_of() and plan.system.n == 2
    _, schedule = load_controls_csv(tmp_path / "simulate" / "controls.csv")  # the switch at 0.123 s, off the grid
    assert schedule == Schedule.of((0.0, "SEA-DEC"), (0.123, "DEC-SEA"))
    for command in ("run", "simulate"):  # each plan goes back into `bistiff simulate` as it is
        assert_round_trip(tmp_path / command, tmp_path / f"{command}-back")


def test_a_plan_of_a_fixed_horizon_ends_at_it_and_a_file_may_end_within_the_tolerance(tmp_path):
    """A plan's rows end at the horizon to the solver's tolerance: written with ``t_f`` they end at it exactly;
    `simulate` takes a file that ends within ``END_TOLERANCE`` and refuses one further off, with the gap."""
    from bistiff.cli import main
    from bistiff.simulate.inputs import END_TOLERANCE, write_controls_csv

    rows = [{"t_start": 0.0, "t_end": 0.1, "mode": "SEA-DEC", "u1": 1.0, "u2": 0.5},
            {"t_start": 0.1, "t_end": 0.19999999118, "mode": "DEC-SEA", "u1": 2.0, "u2": 0.5}]
    write_controls_csv(tmp_path / "exact.csv", rows, t_f=0.2)
    controls, _ = load_controls_csv(tmp_path / "exact.csv")
    assert controls.times[-1] == 0.2
    with pytest.raises(ValueError, match="from the horizon"):
        write_controls_csv(tmp_path / "x.csv", rows, t_f=0.3)
    for name, end, code in (("near", 0.2 - 0.5 * END_TOLERANCE, 0), ("far", 0.2 - 1e-5, 2)):
        write_controls_csv(tmp_path / f"{name}.csv", [rows[0], {**rows[1], "t_end": end}])
        exp = paper_experiment(tmp_path, extra=f'[simulate]\ncontrols = "{tmp_path / name}.csv"\n', name=name)
        assert main(["simulate", str(exp), "--out", str(tmp_path / f"out-{name}"), "--no-mujoco"]) == code
