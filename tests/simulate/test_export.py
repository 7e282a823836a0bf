"""The joint-trajectory export (issue 16): `run` writes trajectory.csv / .npz with the documented columns,
and `bistiff simulate` reads either back (controls held row to row, the schedule from the mode column) to the
run's own replay."""

import json

import numpy as np
import pytest

from bistiff.cli import main
from bistiff.simulate.export import is_trajectory_file, load_trajectory
from tests.helpers.runs import coarse_urdf_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return coarse_urdf_run(tmp_path_factory, "export")


def test_the_export_has_the_documented_columns(run_dir):
    out, _ = run_dir
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "mode", "clutch1", "clutch2", "q1", "q2", "dq1", "dq2", "theta1", "theta2", "dtheta1",
                      "dtheta2", "psi1", "psi2", "dpsi1", "dpsi2", "u1", "u2"]
    z = np.load(out / "trajectory.npz")
    assert list(z["columns"]) == header
    assert z["clutch1"][0] == "SEA" and z["clutch1"][-1] == "DEC" and z["clutch2"][0] == "DEC"
    np.testing.assert_array_equal(z["u1"], z["dtheta1"])  # a BSA's inputs are its motor velocities
    assert is_trajectory_file(out / "trajectory.csv") and not is_trajectory_file(out / "controls.csv")


@pytest.mark.parametrize("name", ["trajectory.csv", "trajectory.npz", "controls.csv"])
def test_simulate_reads_the_export_back(run_dir, tmp_path, name):
    """And the run's own controls.csv (its optimum lies within Ipopt's bound relaxation of the motor bound, once
    refused by simulate's bound check)."""
    out, text = run_dir
    run_summary = json.loads((out / "summary.json").read_text())
    exp = tmp_path / "replay.toml"
    exp.write_text(text + f'\n[simulate]\ncontrols = "{out / name}"\n')
    sim = tmp_path / "sim"
    assert main(["simulate", str(exp), "--out", str(sim)]) == 0
    s = json.loads((sim / "summary.json").read_text())
    assert s["v_tcp"] == pytest.approx(run_summary["replay_v_tcp"], rel=1e-9)
    if name == "controls.csv":
        return
    controls, schedule = load_trajectory(out / name)
    assert schedule is not None and [str(m) for m in schedule.modes] == ["SEA-DEC", "DEC-SEA"]
    assert schedule.times[1] == pytest.approx(run_summary["switch_times"][0], rel=1e-12)


def test_a_malformed_trajectory_is_refused(tmp_path):
    bad = tmp_path / "t.csv"
    bad.write_text("t,mode,q1\n0,SEA,0\n")
    with pytest.raises(ValueError, match="a trajectory needs the columns t and u1"):
        load_trajectory(bad)
    bad.write_text("t,mode,u1\n0.1,SEA,0\n0.0,SEA,0\n")
    with pytest.raises(ValueError, match="the times must not decrease"):
        load_trajectory(bad)
